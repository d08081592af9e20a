//! A printed linear model ẋ = rhs (`kind = "linear_model"`), against the
//! derivation's linearization at its equilibrium written in the same
//! absolute state: its A against the printed A, its constant term against
//! −A·x*, and what a wrong constant term does to the printed closed loop.

use std::f64::consts::PI;

use lagrangen_derive::Linearization;
use lagrangen_derive::algebra::expr::Expr;
use nalgebra::DMatrix;

use super::consequence::lin;
use super::display::{fmt_mat, fmt_num};
use super::model::{ModelCtx, parse_paper};
use super::precision::matches_printed;
use super::printed::printed_matrix;
use super::{Auditor, R};
use crate::format::{Equation, printed_number};
use crate::{CheckKind, EquationStatus, Finding, Severity};

/// A linear model ẋ = c + A x + B u as numbers.
struct Affine {
    /// The constant term.
    c: Vec<f64>,
    /// ∂ẋ/∂x, `[row][column]`.
    a: Vec<Vec<f64>>,
    /// ∂ẋ/∂u, `[row][column]`.
    b: Vec<Vec<f64>>,
}

/// The printed model read off its right-hand sides: c at x = 0, u = 0, and
/// each column of A and B as the change at a unit vector of (x, u), exact
/// for right-hand sides affine in x and u. Symbols other than the state,
/// the inputs and `pi` are NaN.
fn printed_affine(e: &Equation) -> R<Affine> {
    let n = e.state.len();
    let rhs: Vec<Expr> = e.rhs.iter().map(|r| parse_paper(r)).collect::<R<_>>()?;
    let syms: Vec<String> = e.state.iter().chain(&e.input).cloned().collect();
    let at = |x: &Expr, vals: &[f64]| -> f64 {
        x.eval(&|s| syms.iter().position(|t| t == s).map(|i| vals[i]).unwrap_or(if s == "pi" { PI } else { f64::NAN }))
    };
    let zero = vec![0.0; syms.len()];
    let c: Vec<f64> = rhs.iter().map(|r| at(r, &zero)).collect();
    let col = |j: usize| -> Vec<f64> {
        let mut v = zero.clone();
        v[j] = 1.0;
        rhs.iter().zip(&c).map(|(r, c)| at(r, &v) - c).collect()
    };
    let a: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| col(j)[i]).collect()).collect();
    let b: Vec<Vec<f64>> = (0..n).map(|i| (n..syms.len()).map(|j| col(j)[i]).collect()).collect();
    Ok(Affine { c, a, b })
}

/// The equilibrium x* in a state of `n` entries (the coordinates at the
/// equilibrium, then zeros for the velocities), and the constant term −A x*
/// of the derived linearization ẋ = A(x − x*) + Bu written in that
/// absolute state.
fn derived_constant(l: &Linearization, n: usize) -> (Vec<f64>, Vec<f64>) {
    let xs: Vec<f64> = l.q_values.iter().copied().chain(std::iter::repeat_n(0.0, n - l.q_values.len())).collect();
    let c_d: Vec<f64> = (0..n).map(|i| -(0..n).map(|j| l.a_values[i][j] * xs[j]).sum::<f64>()).collect();
    (xs, c_d)
}

impl<'a> Auditor<'a> {
    /// A printed linear model ẋ = rhs against the derivation's
    /// linearization at its equilibrium: a constant term that differs from
    /// the derived one (by more than 10⁻⁶ of max |A_ij x*_j|, at least
    /// 10⁻⁶) is a missing offset, its evidence including an A that differs
    /// from the printed A (`matrices.a`); without one, such an A is a
    /// finding of its own.
    pub(super) fn linear_model(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let eqname = e.equilibrium.as_deref().ok_or("a linear model needs `equilibrium`")?;
        let l = lin(mc, eqname)?;
        let n = e.state.len();
        let printed = printed_affine(e)?;
        // The derived linear model in the same (absolute) state: ẋ = A (x − x*) + B u.
        let (xs, c_d) = derived_constant(l, n);
        let (c_p, a_p) = (&printed.c, &printed.a);
        let mut evidence = Vec::new();
        if let Some(aid) = e.matrices.get("a") {
            let (pa, dec) = printed_matrix(self.file, aid)?;
            if !matches_printed(&pa, &dec, a_p) {
                evidence.push(format!("its A {} differs from the printed eq. {aid} {}", fmt_mat(a_p), fmt_mat(&pa)));
            }
        }
        let off = (0..n).map(|i| (c_p[i] - c_d[i]).abs()).fold(0.0, f64::max);
        let scale = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| (l.a_values[i][j] * xs[j]).abs()).fold(0.0, f64::max);
        if off > 1e-6 * scale.max(1.0) {
            let consequence = self.steady_offset(e, &printed, &c_d);
            evidence.insert(
                0,
                format!(
                    "written in the absolute state ({}), the linearization at {eqname} ({} = {}) is ẋ = A(x − x*) + Bu, whose constant term is {}; the printed model has {}",
                    e.state.join(", "),
                    e.state[0],
                    fmt_num(xs[0]),
                    fmt_mat(std::slice::from_ref(&c_d)),
                    fmt_mat(std::slice::from_ref(c_p))
                ),
            );
            evidence.push(format!("the printed model's equilibrium (u = 0) is x = 0, not x* = {}", fmt_mat(std::slice::from_ref(&xs))));
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Structure,
                kind: "the linear model is linearized about the equilibrium but written in the absolute state (missing offset)".into(),
                printed: e.rhs.join("; "),
                // The printed rows with the derived constant term: A(x − x*) + Bu.
                derived: format!(
                    "{}, i.e. A(x − x*) + Bu with x* = {} (constant term {})",
                    e.rhs.iter().zip(&c_d).map(|(r, c)| if c.abs() > 0.0 { format!("{r} + ({})", fmt_num(*c)) } else { r.clone() }).collect::<Vec<_>>().join("; "),
                    fmt_mat(std::slice::from_ref(&xs)),
                    fmt_mat(std::slice::from_ref(&c_d))
                ),
                evidence,
                // The printed model is what the paper simulates (its figures of the
                // linear closed loop): with a steady offset they change.
                severity: if consequence.is_empty() { Severity::Inconsistency } else { Severity::WrongResult },
                consequence,
            });
        } else if !evidence.is_empty() {
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Consistency,
                kind: "the linear model does not use the printed A".into(),
                printed: e.rhs.join("; "),
                derived: fmt_mat(&l.a_values),
                evidence,
                severity: Severity::Inconsistency,
                consequence: String::new(),
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: format!("linearization:{eqname}"),
            symbolic_zero: None,
            max_relative_difference: None,
            findings: 0,
        });
        Ok(())
    }

    /// What a wrong constant term does with the printed gains K of
    /// `matrices.gains`: the printed closed loop ẋ = c_p + (A − BK)x settles
    /// δx = −(A − BK)⁻¹(c_printed − c_derived) away from the derived one (A, B
    /// the printed model's, one input). Empty without gains, with a gain
    /// count other than the state's, or with A − BK singular.
    fn steady_offset(&self, e: &Equation, printed: &Affine, c_d: &[f64]) -> String {
        let n = e.state.len();
        let Affine { c: c_p, a: a_p, b: b_p } = printed;
        let mut consequence = String::new();
        if let Some(gid) = e.matrices.get("gains")
            && let Some(ge) = self.file.equation(gid)
        {
            let k: Vec<f64> = ge.gains.iter().filter_map(|g| printed_number(g).map(|x| x.0)).collect();
            if k.len() == n && b_p.iter().all(|r| r.len() == 1) {
                let acl = DMatrix::from_fn(n, n, |i, j| a_p[i][j] - b_p[i][0] * k[j]);
                let dc = nalgebra::DVector::from_fn(n, |i, _| c_p[i] - c_d[i]);
                if let Some(inv) = acl.try_inverse() {
                    let shift = -(inv * dc);
                    consequence = format!(
                        "with the gains of eq. {gid}, the closed loop of eq. {} settles {} rad away from that of the derived linear model (steady offset of the tracking error, δx = −(A − BK)⁻¹(c_printed − c_derived) = {})",
                        e.id,
                        fmt_num(shift[0]),
                        fmt_mat(&[shift.iter().copied().collect()])
                    );
                }
            }
        }
        consequence
    }
}
