//! How numbers, matrices, eigenvalues and sample points are written in the
//! evidence of a finding.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::{Expr, lookup};
use nalgebra::DMatrix;

use super::model::ModelCtx;

/// A number in the evidence: six decimals without trailing zeros for
/// 10⁻³ ≤ |v| < 10⁵, else scientific with six.
pub(super) fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) { format!("{v:.6}").trim_end_matches('0').trim_end_matches('.').to_string() } else { format!("{v:.6e}") }
}

/// A matrix as `[[a, b], [c, d]]`, entries by [`fmt_num`].
pub(super) fn fmt_mat(m: &[Vec<f64>]) -> String {
    let rows: Vec<String> = m.iter().map(|r| format!("[{}]", r.iter().map(|v| fmt_num(*v)).collect::<Vec<_>>().join(", "))).collect();
    format!("[{}]", rows.join(", "))
}

/// The eigenvalues of a square matrix and whether all have a negative
/// real part (`stable`).
pub(super) fn eig2(a: &[Vec<f64>]) -> String {
    let m = DMatrix::from_fn(a.len(), a.len(), |i, j| a[i][j]);
    let ev = m.complex_eigenvalues();
    let parts: Vec<String> = ev
        .iter()
        .map(|z| if z.im.abs() < 1e-12 { fmt_num(z.re) } else { format!("{} {} {}i", fmt_num(z.re), if z.im < 0.0 { "-" } else { "+" }, fmt_num(z.im.abs())) })
        .collect();
    let stable = ev.iter().all(|z| z.re < 0.0);
    format!("eigenvalues {} ({})", parts.join(", "), if stable { "stable" } else { "unstable" })
}

/// The values at a sample point of the symbols of `e` (through the
/// definitions it uses), in the paper's names.
pub(super) fn point_text(mc: &ModelCtx, env: &BTreeMap<String, f64>, e: &Expr) -> String {
    let mut syms: Vec<String> = e.symbols().into_iter().filter(|s| s != "pi").collect();
    for (n, x) in &mc.d.definitions {
        if syms.contains(n) {
            syms.extend(x.symbols());
        }
    }
    syms.sort();
    syms.dedup();
    syms.iter()
        .filter(|s| !mc.d.definitions.iter().any(|(n, _)| n == *s))
        .map(|s| format!("{} = {}", mc.names.get(s).unwrap_or(s), fmt_num(lookup(env, s))))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A number to six decimals without trailing zeros.
pub(super) fn fmt_full(v: f64) -> String {
    format!("{v:.6}").trim_end_matches('0').trim_end_matches('.').to_string()
}
