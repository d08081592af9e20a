//! Tracking-error metrics: e = x − x*, max|e₁| over time windows, and the
//! steady error (mean and half peak-to-peak over the last reference periods).
//! Also the exact periodic steady state of a linear closed loop, against
//! which the linear simulations are checked.

use std::f64::consts::PI;

use nalgebra::{Complex, Matrix2, Vector2};

use super::sim::{REF_OMEGA, REF_PERIOD, Run, X_EQ, reference};

/// The tracking error e = x − x*(t) of a run on its grid.
pub fn errors<P>(run: &Run<P>) -> Vec<[f64; 2]> {
    run.t
        .iter()
        .zip(&run.x)
        .map(|(&t, x)| {
            let r = reference(t);
            [x[0] - r[0], x[1] - r[1]]
        })
        .collect()
}

/// The samples of e_i on the window [`from`, `to`] (s): the grid points
/// strictly inside it, and at each end the value at exactly `from` and `to`,
/// linearly interpolated between the two grid points around it (or the end
/// sample where the window reaches past the grid). So the window is exactly
/// `to − from` long whatever the grid.
fn window(t: &[f64], e: &[[f64; 2]], i: usize, from: f64, to: f64) -> Vec<(f64, f64)> {
    let at = |s: f64| -> Option<f64> {
        let k = t.partition_point(|&tk| tk < s);
        match k {
            _ if t.is_empty() => None,
            0 => Some(e[0][i]),
            k if k == t.len() => Some(e[k - 1][i]),
            k if t[k] == s => Some(e[k][i]),
            k => {
                let w = (s - t[k - 1]) / (t[k] - t[k - 1]);
                Some(e[k - 1][i] + w * (e[k][i] - e[k - 1][i]))
            }
        }
    };
    let (lo, hi) = (from.max(*t.first().unwrap_or(&from)), to.min(*t.last().unwrap_or(&to)));
    if lo > hi {
        return Vec::new();
    }
    let mut v = Vec::new();
    v.extend(at(lo).map(|x| (lo, x)));
    v.extend(t.iter().zip(e).filter(|(t, _)| **t > lo && **t < hi).map(|(&t, e)| (t, e[i])));
    if hi > lo {
        v.extend(at(hi).map(|x| (hi, x)));
    }
    v
}

/// max |e_i| over `from ≤ t ≤ to` (the grid points inside and the values
/// interpolated at both ends).
pub fn max_abs(t: &[f64], e: &[[f64; 2]], i: usize, from: f64, to: f64) -> f64 {
    window(t, e, i, from, to).iter().map(|(_, v)| v.abs()).fold(0.0, f64::max)
}

/// Mean and half peak-to-peak of e_i over `from ≤ t ≤ to`: the mean is the
/// trapezoidal integral over exactly [from, to] (the ends interpolated onto
/// the window's bounds, not the nearest grid points) divided by `to − from`.
pub fn mean_and_half_p2p(t: &[f64], e: &[[f64; 2]], i: usize, from: f64, to: f64) -> (f64, f64) {
    let v = window(t, e, i, from, to);
    let (Some(first), Some(last)) = (v.first(), v.last()) else {
        return (f64::NAN, f64::NAN);
    };
    let span = last.0 - first.0;
    let mean = if span > 0.0 { v.windows(2).map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0)).sum::<f64>() / span } else { first.1 };
    let hi = v.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let lo = v.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    (mean, 0.5 * (hi - lo))
}

/// The error metrics of one closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorMetrics {
    /// max |e₁| over [0, 10] s, rad.
    pub max_e1_0_10: f64,
    /// max |e₁| over [5, 10] s, rad.
    pub max_e1_5_10: f64,
    /// Mean of e₁ over the last 3 reference periods, rad.
    pub steady_mean_e1: f64,
    /// Half peak-to-peak of e₁ over the last 3 reference periods, rad (an
    /// amplitude: for an error that is not symmetric about its mean, the
    /// peak is not |mean| + amplitude, see `steady_peak_e1`).
    pub steady_amp_e1: f64,
    /// The true peak: max |e₁| over the last 3 reference periods, rad.
    pub steady_peak_e1: f64,
    /// Mean of e₂ over the last 3 reference periods, rad/s.
    pub steady_mean_e2: f64,
    /// Half peak-to-peak of e₂ over the last 3 reference periods, rad/s.
    pub steady_amp_e2: f64,
    /// Start of the steady window, s.
    pub steady_from: f64,
    /// End of the steady window (the run's end), s.
    pub steady_to: f64,
}

/// Number of reference periods in the steady window.
pub const STEADY_PERIODS: f64 = 3.0;

/// The metrics of a run that ends at `t_end` ≥ 10 s.
pub fn metrics<P>(run: &Run<P>) -> ErrorMetrics {
    let e = errors(run);
    steady_metrics(&run.t, &e)
}

/// The metrics from samples `t`, `e`.
pub fn steady_metrics(t: &[f64], e: &[[f64; 2]]) -> ErrorMetrics {
    let t_end = *t.last().unwrap_or(&0.0);
    let from = t_end - STEADY_PERIODS * REF_PERIOD;
    let (m1, a1) = mean_and_half_p2p(t, e, 0, from, t_end);
    let (m2, a2) = mean_and_half_p2p(t, e, 1, from, t_end);
    ErrorMetrics {
        max_e1_0_10: max_abs(t, e, 0, 0.0, 10.0),
        max_e1_5_10: max_abs(t, e, 0, 5.0, 10.0),
        steady_mean_e1: m1,
        steady_amp_e1: a1,
        steady_peak_e1: max_abs(t, e, 0, from, t_end),
        steady_mean_e2: m2,
        steady_amp_e2: a2,
        steady_from: from,
        steady_to: t_end,
    }
}

/// The exact periodic steady state of the error of a linear closed loop
/// ė = A_cl·e + c + s·sin ωt + k·cos ωt (ω = 2 rad/s): e(t) = e₀ + Re(E·e^{iωt}).
#[derive(Debug, Clone, Copy)]
pub struct LinearSteadyState {
    /// The constant part e₀ (rad, rad/s).
    pub offset: [f64; 2],
    /// The complex amplitude E.
    pub amplitude: [Complex<f64>; 2],
}

impl LinearSteadyState {
    /// e(t) in the periodic steady state.
    pub fn at(&self, t: f64) -> [f64; 2] {
        let w = Complex::new(0.0, REF_OMEGA * t).exp();
        [self.offset[0] + (self.amplitude[0] * w).re, self.offset[1] + (self.amplitude[1] * w).re]
    }
}

/// The periodic steady state of the error of ż = A·z + [0, 1]ᵀ·U,
/// U = −K·(x − x*), with z = x − x_eq: the error obeys
/// ė = (A − BK)·e + A·(x* − x_eq) − ẋ*.
///
/// `x_eq` is P for the deviation form and the origin for eq. 18 as printed
/// (which is in absolute coordinates).
pub fn linear_steady_state(a: [[f64; 2]; 2], k: [f64; 2], x_eq: [f64; 2]) -> LinearSteadyState {
    let acl = Matrix2::new(a[0][0], a[0][1], a[1][0] - k[0], a[1][1] - k[1]);
    let am = Matrix2::new(a[0][0], a[0][1], a[1][0], a[1][1]);
    // x* − x_eq = [−π/2 − x_eq1, −x_eq2] + [π/4, 0]·sin + [0, π/2]·cos;
    // ẋ* = [0, −π]·sin + [π/2, 0]·cos.
    let c0 = am * Vector2::new(-PI / 2.0 - x_eq[0], -x_eq[1]);
    let s = am * Vector2::new(PI / 4.0, 0.0) - Vector2::new(0.0, -PI);
    let kc = am * Vector2::new(0.0, PI / 2.0) - Vector2::new(PI / 2.0, 0.0);
    let offset = -(acl.try_inverse().expect("A − BK is invertible") * c0);
    // Forcing s·sin + k·cos = Re(F e^{iωt}) with F = k − i·s.
    let f = kc.map(|v| Complex::new(v, 0.0)) - s.map(|v| Complex::new(0.0, v));
    let m = Matrix2::<Complex<f64>>::identity() * Complex::new(0.0, REF_OMEGA) - acl.map(|v| Complex::new(v, 0.0));
    let amp = m.try_inverse().expect("iω is not a pole") * f;
    LinearSteadyState { offset: [offset[0], offset[1]], amplitude: [amp[0], amp[1]] }
}

/// The equilibrium used by [`linear_steady_state`] for the deviation form.
pub const DEVIATION_EQ: [f64; 2] = X_EQ;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_amplitude_of_a_sinusoid() {
        let t: Vec<f64> = (0..=10000).map(|k| k as f64 * 3.0 * PI / 10000.0).collect();
        let e: Vec<[f64; 2]> = t.iter().map(|&t| [0.3 + 0.02 * (2.0 * t + 0.4).sin(), 0.0]).collect();
        let (m, a) = mean_and_half_p2p(&t, &e, 0, 0.0, 3.0 * PI);
        assert!((m - 0.3).abs() < 1e-9 && (a - 0.02).abs() < 1e-7, "{m} {a}");
    }

    /// The job's grid (2 ms over [0, 30] s) does not hit 30 − 3π s: the
    /// window must still be exactly 3π s long. e₁ = 2t + 1 has the mean
    /// (from + to) + 1 over [from, to], exactly; e₂ = 0.3 + 0.02·sin(2t + 0.4)
    /// has the mean 0.3 over any whole number of periods π.
    #[test]
    fn steady_window_is_exactly_three_periods_on_a_grid_that_misses_its_start() {
        let t: Vec<f64> = (0..=15000).map(|k| k as f64 * 0.002).collect();
        let from = 30.0 - 3.0 * PI;
        // The first grid point in the window is 0.78 ms after its start.
        let first_inside = t.iter().copied().find(|&t| t >= from).unwrap();
        assert!((first_inside - from - 7.78e-4).abs() < 1e-6, "{}", first_inside - from);
        let e: Vec<[f64; 2]> = t.iter().map(|&t| [2.0 * t + 1.0, 0.3 + 0.02 * (2.0 * t + 0.4).sin()]).collect();
        let m = steady_metrics(&t, &e);
        assert_eq!((m.steady_from, m.steady_to), (from, 30.0));
        let want = from + 30.0 + 1.0;
        assert!((m.steady_mean_e1 - want).abs() < 1e-10, "mean e1 {} want {want}", m.steady_mean_e1);
        // Half peak-to-peak of the line: (to − from), from the interpolated ends.
        assert!((m.steady_amp_e1 - 3.0 * PI).abs() < 1e-10, "amp e1 {}", m.steady_amp_e1);
        assert!((m.steady_peak_e1 - 61.0).abs() < 1e-10);
        // The grid's trapezoidal error on the sinusoid is ~h²·|e''|/12 ≈ 3e-8 at
        // each end; the window cut at the grid point would bias it by ~1.6e-6.
        assert!((m.steady_mean_e2 - 0.3).abs() < 1e-9, "mean e2 {}", m.steady_mean_e2);
    }
}
