//! Internal consistency of the printed equations, with no derivation: the
//! θ̇² coefficient of a printed equation of motion against ½·dM/dθ of its
//! own printed M (one kinetic energy gives both), and a printed Riccati
//! solution P against its printed Riccati equation.

use lagrangen_derive::algebra::expr::{Expr, Rational};
use lagrangen_derive::algebra::sym;
use nalgebra::DMatrix;

use super::display::{eig2, fmt_mat, fmt_num, point_text};
use super::model::ModelCtx;
use super::precision::round_to;
use super::printed::{PGroup, derived_groups, sum};
use super::{Auditor, R};
use crate::algebra::{Key, key_expr, key_ratio, sub};
use crate::format::Equation;
use crate::{CheckKind, Finding, Severity, Site};

impl Auditor<'_> {
    /// The θ̇² coefficient of a printed equation of motion must be ½·dM/dθ of its printed M.
    pub(super) fn velocity_consistency(&mut self, e: &Equation, mc: &ModelCtx, groups: &[PGroup]) -> R<()> {
        let q = mc.d.q[0].clone();
        let qd = mc.d.qd[0].clone();
        let qdd = mc.d.qdd[0].clone();
        let inertia: Vec<&PGroup> = groups.iter().filter(|g| g.key.get(&qdd) == Some(&1)).collect();
        let velocity: Vec<&PGroup> =
            groups.iter().filter(|g| g.key.get(&qd) == Some(&2) || g.key.get(&qdd) == Some(&2)).collect();
        if inertia.is_empty() || velocity.is_empty() {
            return Ok(());
        }
        let m_p = sym::expand(&Expr::mul(vec![sum(&inertia.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>()), Expr::pow(Expr::sym(&qdd), Rational::int(-1))]))?;
        let half_dm = sym::expand(&Expr::mul(vec![Expr::rat(Rational::HALF), mc.space.dq(&m_p, &q)?]))?;
        let refg = derived_groups(mc, &half_dm)?;
        for g in velocity {
            let vel_part: Key = g.key.iter().filter(|(s, _)| **s == qd || **s == qdd).map(|(s, e)| (s.clone(), *e)).collect();
            let inv = key_expr(&key_ratio(&Key::new(), &vel_part));
            let coef: Vec<Expr> = g.values.iter().map(|v| sym::expand(&Expr::mul(vec![v.clone(), inv.clone()])).map_err(String::from)).collect::<R<_>>()?;
            let mass_key = key_ratio(&g.key, &vel_part);
            let Some(r) = refg.get(&mass_key) else { continue };
            if mc.space.zero(&sub(&sum(&coef), r))? {
                continue;
            }
            let point = &mc.space.points[0];
            let inertia_names: Vec<String> = inertia.iter().map(|g| g.name.clone()).collect();
            // It uses the printed inertia of this mass and the terms (not the factor) of this group.
            let same_mass: Vec<&&PGroup> = inertia.iter().filter(|i| key_ratio(&i.key, &Key::from([(qdd.clone(), 1)])) == mass_key).collect();
            let mut depends: Vec<Site> = (if same_mass.is_empty() { inertia.iter().collect() } else { same_mass })
                .iter()
                .map(|i| Site { equation: e.id.clone(), group: Some(i.name.clone()), position: None })
                .collect();
            depends.extend((1..=g.values.len()).map(|p| Site { equation: e.id.clone(), group: Some(g.name.clone()), position: Some(p) }));
            self.push(Finding {
                number: 0,
                depends,
                equation: e.id.clone(),
                group: Some(g.name.clone()),
                position: None,
                check: CheckKind::Consistency,
                kind: "velocity coefficient is not ½·dM/dθ of the printed M".into(),
                printed: g.texts.join(" + "),
                derived: format!("½·d/d{}({}) = {}", mc.show(&Expr::sym(&q), e), inertia_names.join(" + "), mc.show(r, e)),
                evidence: vec![
                    format!(
                        "no derivation needed: with the printed M (groups {}), printed − ½·dM/dθ ≠ 0 symbolically; at the sample point ({}): printed {}, ½·dM/dθ {}",
                        inertia_names.join(", "),
                        point_text(mc, point, r),
                        fmt_num(mc.space.eval(&sum(&coef), point)),
                        fmt_num(mc.space.eval(r, point))
                    ),
                ],
                severity: Severity::Inconsistency,
                consequence: "the printed inertia and velocity terms cannot both come from one kinetic energy".into(),
            });
        }
        Ok(())
    }

    /// The printed P in its own Riccati equation (16),
    /// AᵀP + PA − PBR⁻¹BᵀP + Q = 0 with the printed A, B, Q, R: a finding
    /// when its relative residual is more than ten times that of the true
    /// solution `p_true` rounded to the printed decimals (or than 10⁻¹¹,
    /// whichever is larger).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn riccati_residual(
        &mut self,
        e: &Equation,
        pv: &[Vec<f64>],
        dec: &[Vec<u32>],
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        p_true: &[Vec<f64>],
    ) -> R<()> {
        let n = pv.len();
        let p = DMatrix::from_fn(n, n, |i, j| pv[i][j]);
        let res_p = lagrangen_numerics::riccati::care_relative_residual(a, b, q, r, &p);
        // What rounding alone would give: the true P rounded to the printed decimals.
        let rounded = DMatrix::from_fn(n, n, |i, j| round_to(p_true[i][j], dec[i][j]));
        let res_r = lagrangen_numerics::riccati::care_relative_residual(a, b, q, r, &rounded);
        let rinv = r.clone().try_inverse().ok_or("R is singular")?;
        let full = a.transpose() * &p + &p * a - &p * b * &rinv * b.transpose() * &p + q;
        let pd = p.clone().symmetric_eigen().eigenvalues.iter().all(|x| *x > 0.0);
        let k = &rinv * b.transpose() * &p;
        let cl = a - b * &k;
        let clv: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| cl[(i, j)]).collect()).collect();
        if res_p > 10.0 * res_r.max(1e-12) {
            let resm: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| full[(i, j)]).collect()).collect();
            self.push(Finding {
                number: 0,
                depends: vec![Site { equation: e.id.clone(), group: None, position: None }],
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Consistency,
                kind: "the printed P does not satisfy its Riccati equation (16)".into(),
                printed: fmt_mat(pv),
                derived: fmt_mat(p_true),
                evidence: vec![
                    format!("AᵀP + PA − PBR⁻¹BᵀP + Q with the printed A, B, Q, R and P = {} (relative residual {:.2e}; the true P rounded to the printed digits gives {:.2e})", fmt_mat(&resm), res_p, res_r),
                    format!("the printed P is {}positive definite; A − BR⁻¹BᵀP has {}", if pd { "" } else { "not " }, eig2(&clv)),
                ],
                severity: Severity::WrongResult,
                consequence: "the printed P is not the solution of eq. 16".into(),
            });
        }
        Ok(())
    }
}
