//! Small numeric tools of the checks: a deterministic sample generator and
//! a Cholesky test of positive definiteness. Plain `f64`, no symbols.

/// A deterministic generator of sample points (no external crates).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Cholesky factor L (lower) of a symmetric matrix, or None when it is not
/// positive definite (relative pivot tolerance 1e-12).
pub fn cholesky(m: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = m.len();
    let scale = (0..n).map(|i| m[i][i].abs()).fold(0.0, f64::max);
    if !(scale > 0.0) || !scale.is_finite() {
        return None;
    }
    let mut l = vec![vec![0.0; n]; n];
    for j in 0..n {
        let mut s = m[j][j];
        for k in 0..j {
            s -= l[j][k] * l[j][k];
        }
        if !(s > 1e-12 * scale) {
            return None;
        }
        l[j][j] = s.sqrt();
        for i in j + 1..n {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / l[j][j];
        }
    }
    Some(l)
}
