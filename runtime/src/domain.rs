//! The domain rule: when do parameter values give a real mechanism?
//!
//! A model's equations can leave their real domain for some parameter
//! values: a connecting rod shorter than its crank puts a square root of a
//! negative number into the slider crank, a massless link makes the mass
//! matrix singular. One rule decides it, for the generated
//! `Params::validate`, for the run-time model's, and for the derivation's
//! own check at the model file's values, so that the same values pass or
//! fail everywhere:
//!
//! at every configuration q of [`Samples`] over the coordinates' ranges
//! (the model file's, a full turn for an angle without one; SI units),
//! 1. the mass matrix M(q) is symmetric positive definite: its Cholesky
//!    factorization has every pivot above 10⁻¹² times the largest diagonal
//!    entry of M ([`positive_definite`]), and
//! 2. the right-hand side f(x, u) is finite at x = [q, q̇] with every
//!    velocity [`VELOCITY`] and u = 0 (no square root of a negative, no
//!    division by zero, no `asin` outside [−1, 1]).
//!
//! Sampling cannot prove that no configuration between the samples fails;
//! the samples are dense where mechanisms are usually singular (see
//! [`sweep_intervals`]).

use core::fmt;

use crate::parameters::ParamError;
use crate::rng::SplitMix64;

/// What went wrong where the equations left their real domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DomainProblem {
    /// The mass matrix M(q) is not symmetric positive definite (or not
    /// finite): the mechanism has no valid configuration there.
    MassMatrix,
    /// The right-hand side is not finite at rest (q̇ = 0.7, u = 0): a square
    /// root of a negative, a division by zero or an `asin` outside [−1, 1].
    Equations,
}

impl fmt::Display for DomainProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DomainProblem::MassMatrix => "the mass matrix is not positive definite",
            DomainProblem::Equations => "the equations of motion are not finite",
        })
    }
}

/// The velocity of every coordinate in rule 2, in the coordinate's unit
/// per second: not zero, so that velocity terms are evaluated too.
pub const VELOCITY: f64 = 0.7;

/// The relative pivot tolerance of [`positive_definite`].
pub const PIVOT_TOLERANCE: f64 = 1e-12;

/// The pseudo-random configurations after the sweeps, for more than one
/// coordinate (uniform in the box of the ranges).
pub const RANDOM_SAMPLES: usize = 300;

/// The seed of the random configurations ([`SplitMix64`]).
pub const SEED: u64 = 0x5eed;

/// Intervals of the sweep of each coordinate, for `nq` coordinates: 720
/// for one, 120 each for up to four, then 480/nq rounded down to a
/// multiple of 12, at least 24, so that the sweeps cost about the same
/// number of points at any size. Always a multiple of 12, so that a range
/// symmetric about 0 is sampled at 0, at its ends and at its quarters (0,
/// ±π/2, ±π for angles), where singular configurations usually sit.
pub const fn sweep_intervals(nq: usize) -> usize {
    match nq {
        1 => 720,
        0..=4 => 120,
        _ => {
            let d = 480 / nq / 12 * 12;
            if d < 24 {
                24
            } else {
                d
            }
        }
    }
}

/// The configurations of the rule, in order: a sweep of each coordinate
/// over its range, lo to hi in [`sweep_intervals`] equal steps, with the
/// others at mid-range; then, for more than one coordinate,
/// [`RANDOM_SAMPLES`] points drawn uniformly in the box of the ranges by
/// [`SplitMix64`] from [`SEED`]. Written into a caller's buffer, so that
/// nothing allocates.
#[derive(Clone, Debug)]
pub struct Samples<'r> {
    ranges: &'r [[f64; 2]],
    dense: usize,
    k: usize,
    rng: SplitMix64,
}

impl<'r> Samples<'r> {
    /// The samples over `ranges` (`[low, high]` of each coordinate, SI units).
    pub fn new(ranges: &'r [[f64; 2]]) -> Samples<'r> {
        Samples { ranges, dense: sweep_intervals(ranges.len()), k: 0, rng: SplitMix64::new(SEED) }
    }

    /// How many configurations there are in all.
    pub fn count(&self) -> usize {
        let n = self.ranges.len();
        n * (self.dense + 1) + if n > 1 { RANDOM_SAMPLES } else { 0 }
    }

    /// Writes the next configuration into `q` (length: the number of
    /// ranges); false, and `q` unchanged, after the last one.
    ///
    /// # Panics
    /// When `q` does not have one entry per range.
    pub fn next_into(&mut self, q: &mut [f64]) -> bool {
        assert_eq!(q.len(), self.ranges.len(), "a domain sample has one entry per coordinate");
        let k = self.k;
        if k >= self.count() {
            return false;
        }
        self.k += 1;
        let sweep = self.ranges.len() * (self.dense + 1);
        if k < sweep {
            let (c, s) = (k / (self.dense + 1), k % (self.dense + 1));
            for (i, (qi, &[lo, hi])) in q.iter_mut().zip(self.ranges).enumerate() {
                *qi = if i == c { lo + (hi - lo) * s as f64 / self.dense as f64 } else { (lo + hi) / 2.0 };
            }
        } else {
            for (qi, &[lo, hi]) in q.iter_mut().zip(self.ranges) {
                *qi = lo + (hi - lo) * self.rng.next_f64();
            }
        }
        true
    }
}

/// Rule 1: whether the symmetric n×n matrix `m` (row-major) is positive
/// definite, by a Cholesky factorization into `l` (row-major, n×n; its
/// lower triangle receives the factor as far as it got, its upper
/// triangle is left alone). Every pivot must exceed [`PIVOT_TOLERANCE`]
/// times the largest diagonal entry of `m` in magnitude; false for any NaN
/// or infinity.
///
/// # Panics
/// When `m` or `l` has fewer than n² entries.
pub fn positive_definite(m: &[f64], n: usize, l: &mut [f64]) -> bool {
    assert!(m.len() >= n * n && l.len() >= n * n, "positive_definite needs n² entries");
    let mut scale = 0.0f64;
    for i in 0..n {
        scale = scale.max(m[i * n + i].abs());
    }
    if scale.is_nan() || scale <= 0.0 || scale.is_infinite() {
        return n == 0;
    }
    for j in 0..n {
        let mut s = m[j * n + j];
        for k in 0..j {
            s -= l[j * n + k] * l[j * n + k];
        }
        // NaN fails too.
        if s.is_nan() || s <= PIVOT_TOLERANCE * scale || s.is_infinite() {
            return false;
        }
        let d = crate::math::sqrt(s);
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if !s.is_finite() {
                return false;
            }
            l[i * n + j] = s / d;
        }
    }
    true
}

/// The rule for a model of any size, on the caller's buffers:
/// `at(q, m)` writes M(q) into `m` (row-major, n×n) and returns whether
/// f([q, VELOCITY…], 0) is finite. `q`, `m` and `l` have n, n² and n²
/// entries; on an error, `q` holds the first configuration that failed.
///
/// # Panics
/// When a buffer has the wrong length.
pub fn check_with(
    ranges: &[[f64; 2]],
    q: &mut [f64],
    m: &mut [f64],
    l: &mut [f64],
    mut at: impl FnMut(&[f64], &mut [f64]) -> bool,
) -> Result<(), DomainProblem> {
    let n = ranges.len();
    assert!(m.len() == n * n && l.len() == n * n, "check_with needs n² entries in m and l");
    let mut samples = Samples::new(ranges);
    while samples.next_into(q) {
        let finite = at(q, m);
        if !positive_definite(m, n, l) {
            return Err(DomainProblem::MassMatrix);
        }
        if !finite {
            return Err(DomainProblem::Equations);
        }
    }
    Ok(())
}

/// The rule for a generated model of `NQ` coordinates and `NX` = 2·NQ
/// states: `mass_matrix(q)` is M(q), `rhs(x)` is f(x, 0). The error names
/// the configuration where it failed.
pub fn check<const NQ: usize, const NX: usize>(
    ranges: [[f64; 2]; NQ],
    coordinates: &'static [&'static str],
    mass_matrix: impl Fn(&[f64; NQ]) -> [[f64; NQ]; NQ],
    rhs: impl Fn(&[f64; NX]) -> [f64; NX],
) -> Result<(), ParamError<NQ>> {
    let mut q = [0.0; NQ];
    let mut l = [[0.0; NQ]; NQ];
    let mut samples = Samples::new(&ranges);
    while samples.next_into(&mut q) {
        let m = mass_matrix(&q);
        if !positive_definite(m.as_flattened(), NQ, l.as_flattened_mut()) {
            return Err(ParamError::Domain { problem: DomainProblem::MassMatrix, coordinates, q });
        }
        let mut x = [VELOCITY; NX];
        x[..NQ].copy_from_slice(&q);
        if !rhs(&x).iter().all(|v| v.is_finite()) {
            return Err(ParamError::Domain { problem: DomainProblem::Equations, coordinates, q });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_samples_sweep_each_coordinate_then_draw_points() {
        let ranges = [[-1.0, 1.0], [0.0, 2.0]];
        let mut s = Samples::new(&ranges);
        assert_eq!(s.count(), 2 * 121 + 300);
        let mut q = [0.0; 2];
        let mut all = [[0.0; 2]; 542];
        let mut k = 0;
        while s.next_into(&mut q) {
            all[k] = q;
            k += 1;
        }
        assert_eq!(k, 542);
        // The first sweep: q0 from -1 to 1 in 120 steps, q1 at mid-range 1.
        assert_eq!(all[0], [-1.0, 1.0]);
        assert_eq!(all[60], [0.0, 1.0]);
        assert_eq!(all[120], [1.0, 1.0]);
        // The second: q0 at 0, q1 from 0 to 2.
        assert_eq!(all[121], [0.0, 0.0]);
        assert_eq!(all[241], [0.0, 2.0]);
        // Then points inside the box, not on a sweep.
        for p in &all[242..] {
            assert!((-1.0..1.0).contains(&p[0]) && (0.0..2.0).contains(&p[1]), "{p:?}");
        }
        assert!(all[242] != all[243]);
        // One coordinate: its sweep only, 720 intervals.
        assert_eq!(Samples::new(&[[0.0, 1.0]]).count(), 721);
        assert_eq!(sweep_intervals(8), 60);
        assert_eq!(sweep_intervals(50), 24);
    }

    #[test]
    fn positive_definite_by_hand() {
        // [[4, 2], [2, 5]] = L·Lᵀ with L = [[2, 0], [1, 2]] (by hand).
        let mut l = [7.0; 4];
        assert!(positive_definite(&[4.0, 2.0, 2.0, 5.0], 2, &mut l));
        assert_eq!(l, [2.0, 7.0, 1.0, 2.0]);
        // Indefinite (eigenvalues 3 and −1), singular, zero, not finite.
        for m in [[1.0, 2.0, 2.0, 1.0], [1.0, 1.0, 1.0, 1.0], [0.0; 4], [f64::NAN, 0.0, 0.0, 1.0], [1.0, f64::INFINITY, f64::INFINITY, 1.0]] {
            assert!(!positive_definite(&m, 2, &mut [0.0; 4]), "{m:?}");
        }
        // The tolerance is relative: a pivot of 1e-13 of the scale fails.
        assert!(!positive_definite(&[1.0, 1.0, 1.0, 1.0 + 1e-13], 2, &mut [0.0; 4]));
        assert!(positive_definite(&[1.0, 1.0, 1.0, 1.0 + 1e-11], 2, &mut [0.0; 4]));
        assert!(positive_definite(&[1e-20, 0.0, 0.0, 1e-20], 2, &mut [0.0; 4]), "scale-free");
    }

    #[test]
    fn the_rule_names_the_first_failing_configuration() {
        // M = [[1 + q]] on q ∈ [-2, 0]: singular from q = -1 down; the
        // sweep starts at -2, which fails first.
        let (mut q, mut m, mut l) = ([0.0], [0.0], [0.0]);
        let r = check_with(&[[-2.0, 0.0]], &mut q, &mut m, &mut l, |q, m| {
            m[0] = 1.0 + q[0];
            true
        });
        assert_eq!(r, Err(DomainProblem::MassMatrix));
        assert_eq!(q, [-2.0]);
        // Equations not finite beyond q = 0.5 (the 361st of 721 samples).
        let r = check_with(&[[0.0, 1.0]], &mut q, &mut m, &mut l, |q, m| {
            m[0] = 1.0;
            q[0] <= 0.5
        });
        assert_eq!(r, Err(DomainProblem::Equations));
        assert!((q[0] - 361.0 / 720.0).abs() < 1e-15, "{q:?}");
        // The const-generic form agrees.
        let e = check::<1, 2>([[-2.0, 0.0]], &["q"], |q| [[1.0 + q[0]]], |x| *x).unwrap_err();
        assert_eq!(e, ParamError::Domain { problem: DomainProblem::MassMatrix, coordinates: &["q"], q: [-2.0] });
    }
}
