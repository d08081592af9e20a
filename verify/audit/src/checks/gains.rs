//! Printed feedback gains (`kind = "gains"`), against two ground truths:
//! K = R⁻¹BᵀP of the printed P (within the rounding of its printed digits)
//! and the LQR gains of the stabilizing Riccati solution with the printed
//! A, B, Q, R (or with the derivation's unrounded A).

use nalgebra::DMatrix;

use super::display::{eig2, fmt_full, fmt_mat, fmt_num};
use super::precision::entry_matches;
use super::printed::printed_matrix;
use super::{Auditor, R};
use crate::format::{Equation, printed_number};
use crate::{CheckKind, EquationStatus, Finding, Severity, Site};

impl Auditor<'_> {
    /// Printed gains against R⁻¹BᵀP of the printed P and against the LQR
    /// gains of the printed A, B, Q, R.
    pub(super) fn gains(&mut self, e: &Equation) -> R<()> {
        let get = |k: &str| -> R<DMatrix<f64>> {
            let id = e.matrices.get(k).ok_or_else(|| format!("gains need matrices.{k}"))?;
            super::matrix::dense(self.file, id)
        };
        let (a, b, q, r, p) = (get("a")?, get("b")?, get("q")?, get("r")?, get("p")?);
        super::matrix::lqr_sizes(e, &a, &b, &q, &r, Some(&p))?;
        if b.ncols() != 1 || e.gains.len() != a.nrows() {
            return Err(format!("eq. {}: {} printed gains for a state of {} and {} inputs (one input is supported)", e.id, e.gains.len(), a.nrows(), b.ncols()));
        }
        let printed: Vec<(f64, u32)> = e.gains.iter().map(|g| printed_number(g).ok_or_else(|| format!("`{g}` is not a number"))).collect::<R<_>>()?;
        let rinv = r.clone().try_inverse().ok_or("R is singular")?;
        let k_from_p = &rinv * b.transpose() * &p;
        let lqr = lagrangen_numerics::riccati::care(&a, &b, &q, &r).map_err(|x| format!("{x:?}"))?;
        let alt = self.derived_a(&e.matrices["a"]).and_then(|ad| lagrangen_numerics::riccati::care(&ad, &b, &q, &r).ok());
        let pid = &e.matrices["p"];
        let (_, pdec) = printed_matrix(self.file, pid)?;
        let g = &rinv * b.transpose();
        for (j, (v, dec)) in printed.iter().enumerate() {
            let kp = k_from_p[(0, j)];
            let kt = lqr.k[(0, j)];
            // The printed P carries its own rounding: ±half a unit of each entry's last digit.
            let tol_p = 0.5 * 10f64.powi(-(*dec as i32)) + (0..g.ncols()).map(|i| g[(0, i)].abs() * 0.5 * 10f64.powi(-(pdec[i][j] as i32))).sum::<f64>();
            let with_p = (v - kp).abs() <= tol_p * (1.0 + 1e-9);
            let with_true = entry_matches(*v, *dec, kt) || alt.as_ref().is_some_and(|l| entry_matches(*v, *dec, l.k[(0, j)]));
            if with_p && with_true {
                continue;
            }
            let closed: Vec<Vec<f64>> = {
                let cl = &a - &b * &k_from_p;
                (0..cl.nrows()).map(|i| (0..cl.ncols()).map(|c| cl[(i, c)]).collect()).collect()
            };
            // K[j] = Σᵢ (R⁻¹Bᵀ)ᵢ P[i][j]: it uses the entries of P that R⁻¹Bᵀ selects.
            let depends = (0..g.ncols()).filter(|&i| g[(0, i)] != 0.0).map(|i| Site { equation: pid.clone(), group: Some(format!("[{}][{}]", i + 1, j + 1)), position: None }).collect();
            self.push(Finding {
                number: 0,
                depends,
                equation: e.id.clone(),
                group: Some(format!("K[{}]", j + 1)),
                position: None,
                check: if with_true { CheckKind::Consistency } else { CheckKind::Digits },
                kind: if with_true {
                    format!("the gain is not R⁻¹BᵀP of the printed P (eq. {pid}), but it is that of the true P")
                } else if with_p {
                    "the gain is R⁻¹BᵀP of the printed P but not of the true solution".into()
                } else {
                    "the gain is neither R⁻¹BᵀP of the printed P nor of the true P".into()
                },
                printed: e.gains[j].clone(),
                derived: format!("{} (printed P), {} (true P)", fmt_full(kp), fmt_full(kt)),
                evidence: vec![
                    format!("K = R⁻¹BᵀP with the printed R, B (eqs. {}, {}) and P (eq. {pid}) = {}", e.matrices["r"], e.matrices["b"], fmt_mat(&[k_from_p.iter().copied().collect()])),
                    format!("K of the stabilizing solution of eq. 16 with the printed A, B, Q, R = {}{}", fmt_mat(&[lqr.k.iter().copied().collect()]), alt.as_ref().map(|l| format!(" (with the unrounded A of the derivation: {})", fmt_mat(&[l.k.iter().copied().collect()]))).unwrap_or_default()),
                    format!("the printed P, with ±half a unit of its last printed digits, allows K[{}] = {} ± {}", j + 1, fmt_full(kp), fmt_num(tol_p)),
                    format!("closed loop A − BK with K from the printed P: {}", eig2(&closed)),
                ],
                severity: if with_true { Severity::Inconsistency } else { Severity::WrongResult },
                consequence: if with_true {
                    format!("eq. {} was computed from an unrounded P; the printed P of eq. {pid} would give {}", e.id, fmt_full(kp))
                } else {
                    "the printed control law is not the LQR of the printed problem".into()
                },
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: "R⁻¹BᵀP".into(),
            symbolic_zero: None,
            max_relative_difference: Some(
                printed.iter().enumerate().map(|(j, (v, _))| (v - lqr.k[(0, j)]).abs() / lqr.k[(0, j)].abs().max(1e-300)).fold(0.0, f64::max),
            ),
            findings: 0,
        });
        Ok(())
    }
}
