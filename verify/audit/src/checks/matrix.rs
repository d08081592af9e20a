//! A printed matrix (`kind = "matrix"`), entry by entry at its printed
//! precision, against the derivation's linearization (`A` or the input
//! columns of `B` at an equilibrium) or against the stabilizing solution of
//! the Riccati equation with the printed A, B, Q, R.

use lagrangen_derive::algebra::expr::Expr;
use nalgebra::DMatrix;

use super::consequence::{lin, mass_at};
use super::display::{fmt_full, fmt_num};
use super::model::ModelCtx;
use super::precision::{digit_kind, entry_matches, half_unit};
use super::printed::printed_matrix;
use super::{Auditor, R};
use crate::format::Equation;
use crate::{CheckKind, EquationStatus, Finding, Severity};

/// What the entries of a printed matrix are compared with.
struct Reference {
    /// The reference matrix.
    values: Vec<Vec<f64>>,
    /// A matrix an entry may agree with instead (the Riccati solution with
    /// the derivation's unrounded A).
    alternative: Option<Vec<Vec<f64>>>,
    /// What the reference is, for the evidence.
    what: String,
    /// Evidence added to the finding of every entry.
    extra_evidence: Vec<String>,
}

/// A printed matrix as a dense one; an error if it is empty or ragged.
pub(super) fn dense(file: &crate::format::PaperFile, id: &str) -> R<DMatrix<f64>> {
    let (m, _) = printed_matrix(file, id)?;
    let cols = m.first().map_or(0, Vec::len);
    if cols == 0 || m.iter().any(|r| r.len() != cols) {
        return Err(format!("eq. {id}: the matrix needs rows of the same, non-zero length"));
    }
    Ok(DMatrix::from_fn(m.len(), cols, |i, j| m[i][j]))
}

/// The sizes of a printed LQR problem agree: A n×n, B n×m, Q n×n, R m×m
/// (and P n×n when given); else an error naming the entries.
pub(super) fn lqr_sizes(e: &Equation, a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, p: Option<&DMatrix<f64>>) -> R<()> {
    let n = a.nrows();
    let m = b.ncols();
    let ok = a.ncols() == n && b.nrows() == n && q.shape() == (n, n) && r.shape() == (m, m) && p.is_none_or(|p| p.shape() == (n, n));
    if ok {
        Ok(())
    } else {
        Err(format!("eq. {}: the sizes of matrices {:?} do not agree (A {:?}, B {:?}, Q {:?}, R {:?})", e.id, e.matrices, a.shape(), b.shape(), q.shape(), r.shape()))
    }
}

/// A dense matrix as rows.
fn rows_of(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

impl<'a> Auditor<'a> {
    /// A printed matrix entry by entry against its reference, at the
    /// printed precision.
    pub(super) fn matrix(&mut self, e: &Equation) -> R<()> {
        let (pv, dec) = printed_matrix(self.file, &e.id)?;
        let Some(c) = e.counterpart.clone() else { return Ok(()) };
        let reference = if let Some(rest) = c.strip_prefix("linearization:") {
            self.linearization_reference(e, rest)?
        } else if c == "riccati" {
            let get = |k: &str| -> R<DMatrix<f64>> {
                let id = e.matrices.get(k).ok_or_else(|| format!("riccati needs matrices.{k}"))?;
                dense(self.file, id)
            };
            let (a, b, q, r) = (get("a")?, get("b")?, get("q")?, get("r")?);
            lqr_sizes(e, &a, &b, &q, &r, Some(&DMatrix::from_fn(pv.len(), pv.first().map_or(0, Vec::len), |i, j| pv[i][j])))?;
            let reference = self.riccati_reference(e, &a, &b, &q, &r)?;
            self.riccati_residual(e, &pv, &dec, &a, &b, &q, &r, &reference.values)?;
            reference
        } else {
            return Err(format!("unknown counterpart `{c}`"));
        };
        let before = self.findings.len();
        self.entries(e, &pv, &dec, &reference);
        // Consequences of the printed P: its gains do not depend on every entry.
        if c == "riccati" {
            for f in &mut self.findings[before..] {
                f.consequence = "the printed P does not solve eq. 16; the gains R⁻¹BᵀP use only the row of P selected by B (see eq. 23)".into();
            }
        }
        if c.starts_with("linearization:") && c.ends_with(":B") {
            // The printed B is the derived one times M at the equilibrium: it
            // states that its input is the torque divided by M, an acceleration.
            let mc: &'a ModelCtx = self.model(e)?;
            let eqname = c.trim_start_matches("linearization:").split(':').next().unwrap_or("");
            let m = lin(mc, eqname).map(|l| mass_at(mc, l.q_values[0]))?;
            let scaled = pv.iter().flatten().zip(dec.iter().flatten()).zip(reference.values.iter().flatten()).all(|((p, d), r)| entry_matches(*p, *d, r * m));
            for f in &mut self.findings[before..] {
                if scaled {
                    f.severity = Severity::Convention;
                    f.kind = format!("convention: the input {} is an angular acceleration (the torque divided by M = {}), as B states", e.input.join(", "), fmt_num(m));
                    f.consequence = format!("not an erratum: with this B the control {} of the linear design is an acceleration; as a torque it is M·{} (M = {} at {eqname})", e.input.join(", "), e.input.join(", "), fmt_num(m));
                } else {
                    f.severity = Severity::Inconsistency;
                    f.consequence = "the printed B is neither the derived column nor that column times M: its input is neither the torque nor the acceleration".into();
                }
            }
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: c,
            symbolic_zero: None,
            max_relative_difference: Some(
                pv.iter().flatten().zip(reference.values.iter().flatten()).map(|(a, b)| (a - b).abs() / b.abs().max(1e-300)).fold(0.0, f64::max),
            ),
            findings: 0,
        });
        Ok(())
    }

    /// The derivation's A, or the columns of its B for the entry's inputs,
    /// at the equilibrium of `counterpart = "linearization:<equilibrium>:A|B"`
    /// (`rest` is `<equilibrium>:A|B`).
    fn linearization_reference(&self, e: &Equation, rest: &str) -> R<Reference> {
        let mc: &'a ModelCtx = self.model(e)?;
        let (name, which) = rest.split_once(':').ok_or("counterpart linearization:<equilibrium>:A|B")?;
        let l = lin(mc, name)?;
        let values = match which {
            "A" => l.a_values.clone(),
            "B" => {
                let cols: Vec<usize> = e
                    .input
                    .iter()
                    .map(|u| {
                        let m = mc.translate(u)?;
                        mc.d.u.iter().position(|x| Expr::sym(x) == m).ok_or_else(|| format!("input `{u}` is not an input of the model"))
                    })
                    .collect::<R<_>>()?;
                l.b_values.iter().map(|r| cols.iter().map(|&j| r[j]).collect()).collect()
            }
            other => return Err(format!("unknown matrix `{other}`")),
        };
        let what = format!("the derivation's linearization at {name} ({})", fmt_num(l.q_values[0]));
        let mut extra_evidence = Vec::new();
        if which == "B" {
            let (Some(u0), true) = (e.input.first(), l.b_values.len() == 2) else {
                return Err("a printed B needs `input` and a model with one coordinate".into());
            };
            let col = mc.d.u.iter().position(|x| Some(Expr::sym(x)) == mc.translate(u0).ok()).ok_or_else(|| format!("input `{u0}` is not an input of the model"))?;
            extra_evidence.push(format!(
                "the derived column is ∂(q̈)/∂{} = 1/M at {name}; B = [0, 1]ᵀ holds only if {} is an acceleration (the torque divided by M = {})",
                mc.translate(u0)?,
                u0,
                fmt_num(1.0 / l.b_values[1][col])
            ));
        }
        Ok(Reference { values, alternative: None, what, extra_evidence })
    }

    /// The stabilizing solution P of the Riccati equation (16) with the
    /// printed A, B, Q, R; the alternative is the same with the
    /// derivation's unrounded A, if the printed A has one.
    fn riccati_reference(&self, e: &Equation, a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> R<Reference> {
        let lqr = lagrangen_numerics::riccati::care(a, b, q, r).map_err(|x| format!("{x:?}"))?;
        let values = rows_of(&lqr.p);
        let what = format!("the stabilizing solution of eq. 16 with the printed A, B, Q, R (eqs. {})", ["a", "b", "q", "r"].iter().filter_map(|k| e.matrices.get(*k).cloned()).collect::<Vec<_>>().join(", "));
        let mut alternative = None;
        // The same with the unrounded A of the derivation, if the printed A has one.
        if let Some(ad) = self.derived_a(&e.matrices["a"])
            && let Ok(l2) = lagrangen_numerics::riccati::care(&ad, b, q, r)
        {
            alternative = Some(rows_of(&l2.p));
        }
        Ok(Reference { values, alternative, what, extra_evidence: Vec::new() })
    }

    /// A finding for every printed entry that agrees with neither the
    /// reference nor its alternative at the printed precision; of a
    /// symmetric printed matrix, the upper triangle only.
    fn entries(&mut self, e: &Equation, pv: &[Vec<f64>], dec: &[Vec<u32>], reference: &Reference) {
        let Reference { values, alternative, what, extra_evidence } = reference;
        for (i, row) in pv.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = values[i][j];
                if entry_matches(*v, dec[i][j], want) || alternative.as_ref().is_some_and(|alt| entry_matches(*v, dec[i][j], alt[i][j])) {
                    continue;
                }
                // A symmetric matrix: the lower triangle repeats the upper one.
                let symmetric = pv.len() == row.len() && (0..pv.len()).all(|a| (0..pv.len()).all(|b| e.rows[a][b] == e.rows[b][a]));
                if symmetric && i > j {
                    continue;
                }
                let printed = e.rows[i][j].clone();
                let kind = if dec[i][j] == 0 { "differs from the derivation".to_string() } else { digit_kind(&printed, dec[i][j], want) };
                let mut evidence = vec![format!("{what}: {}; printed {printed} differs by {} (precision of the print: ±{})", fmt_full(want), fmt_num(v - want), half_unit(dec[i][j]))];
                if let Some(alt) = alternative {
                    evidence.push(format!("with the unrounded A of the derivation instead: {}", fmt_full(alt[i][j])));
                }
                evidence.extend(extra_evidence.iter().cloned());
                self.push(Finding {
                    number: 0,
                    depends: Vec::new(),
                    equation: e.id.clone(),
                    group: Some(if symmetric && i != j { format!("[{}][{}] and [{}][{}]", i + 1, j + 1, j + 1, i + 1) } else { format!("[{}][{}]", i + 1, j + 1) }),
                    position: None,
                    check: CheckKind::Digits,
                    kind,
                    printed,
                    derived: format!("{:.*}", dec[i][j].max(4) as usize, want),
                    evidence,
                    severity: if (v - want).abs() <= 1e-3 * want.abs() { Severity::Typo } else { Severity::WrongResult },
                    consequence: String::new(),
                });
            }
        }
    }

    /// The derived A behind a printed A entry (`counterpart = "linearization:<eq>:A"`).
    pub(super) fn derived_a(&self, id: &str) -> Option<DMatrix<f64>> {
        let e = self.file.equation(id)?;
        let c = e.counterpart.as_deref()?.strip_prefix("linearization:")?;
        let (name, which) = c.split_once(':')?;
        if which != "A" {
            return None;
        }
        let mc = self.models.get(e.model.as_deref()?)?;
        let l = lin(mc, name).ok()?;
        let n = l.a_values.len();
        Some(DMatrix::from_fn(n, n, |i, j| l.a_values[i][j]))
    }
}
