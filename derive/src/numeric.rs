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
    let flat: Vec<f64> = m.iter().flat_map(|r| r.iter().copied()).collect();
    let mut l = vec![0.0; n * n];
    cholesky_flat(&flat, n, &mut l).then(|| l.chunks(n).map(<[f64]>::to_vec).collect())
}

/// [`cholesky`] of the n×n matrix `m` stored by rows, into `l` (by rows,
/// n², its upper triangle left as it was): whether `m` is positive
/// definite. Allocates nothing, for the checks' sample loops.
pub fn cholesky_flat(m: &[f64], n: usize, l: &mut [f64]) -> bool {
    let scale = (0..n).map(|i| m[i * n + i].abs()).fold(0.0, f64::max);
    if !(scale > 0.0) || !scale.is_finite() {
        return false;
    }
    for j in 0..n {
        let mut s = m[j * n + j];
        for k in 0..j {
            s -= l[j * n + k] * l[j * n + k];
        }
        if !(s > 1e-12 * scale) {
            return false;
        }
        l[j * n + j] = s.sqrt();
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / l[j * n + j];
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_factors_by_hand_and_refuses_what_is_not_positive_definite() {
        // [[4, 2], [2, 5]] = L Lᵀ with L = [[2, 0], [1, 2]] (by hand).
        let l = cholesky(&[vec![4.0, 2.0], vec![2.0, 5.0]]).expect("positive definite");
        assert_eq!(l, vec![vec![2.0, 0.0], vec![1.0, 2.0]]);
        // The flat form writes the same factor and leaves the upper triangle.
        let mut flat = [7.0; 4];
        assert!(cholesky_flat(&[4.0, 2.0, 2.0, 5.0], 2, &mut flat));
        assert_eq!(flat, [2.0, 7.0, 1.0, 2.0]);
        // Indefinite (eigenvalues 3 and −1), singular, zero, and not finite.
        for m in [[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, 1.0, 1.0], [0.0; 4], [f64::NAN, 0.0, 0.0, 1.0]] {
            assert!(!cholesky_flat(&m, 2, &mut [0.0; 4]), "{m:?}");
            assert!(cholesky(&[m[..2].to_vec(), m[2..].to_vec()]).is_none(), "{m:?}");
        }
        // The pivot tolerance is relative: 1e-13 of the scale is singular.
        assert!(!cholesky_flat(&[1.0, 1.0, 1.0, 1.0 + 1e-13], 2, &mut [0.0; 4]));
        assert!(cholesky_flat(&[1.0, 1.0, 1.0, 1.0 + 1e-11], 2, &mut [0.0; 4]));
    }
}
