//! Forcing signals used by the paper.
//!
//! The paper drives the piston with a compressed-air force written in MATLAB as
//!
//! ```text
//! F_g(t) = 0.028 · square(2 t) + 0.028        (in N)
//! ```
//!
//! i.e. a square wave of period π s between 0 N and 0.056 N that switches every
//! π/2 s. [`square`] reproduces MATLAB's `square` (default 50 % duty cycle) and
//! [`square_switching_times`] lists the discontinuities, which an adaptive
//! integrator must step onto exactly (see [`crate::ode::AdaptiveOptions::breakpoints`]).
//!
//! # Behaviour exactly at a switch
//!
//! MATLAB computes `square(x)` as `+1` if `mod(x, 2π) < π` and `−1` otherwise, so at
//! a switch `x = kπ` it returns the value of the half period that *starts* there
//! (right-continuous). Here that rule is applied robustly in floating point: an
//! argument within a few ulps of `kπ` (for example `2 · (k·π/2)` computed in `f64`)
//! counts as lying exactly on the switch. Without this, `square(ω · t_k)` at a
//! switching time `t_k` returned by [`square_switching_times`] would give either value
//! depending on rounding.
//!
//! # Using the square wave with a breakpoint integrator
//!
//! On an integration segment `[t_k, t_{k+1}]` between two switches, a Runge–Kutta
//! method also evaluates the right-hand side at the segment end `t_{k+1}`, where
//! `square` already returns the value of the *next* half period. For an exact
//! piecewise-smooth solution evaluate the forcing per segment, e.g. with
//! [`square_on_segment`] and the segment-aware integrators such as
//! [`crate::ode::dopri5_segmented`].

use std::f64::consts::PI;

/// Relative distance (in units of the machine epsilon) from `kπ` within which an
/// argument counts as lying exactly on a switch.
const SWITCH_SNAP_ULPS: f64 = 4.0;

/// MATLAB's `square(x)`: period 2π in `x`, `+1` on `[2kπ, (2k+1)π)`, `−1` on
/// `[(2k+1)π, (2k+2)π)` (dimensionless).
///
/// Exactly at a switch `x = kπ` the value of the interval that starts there is
/// returned (`+1` for even `k`, `−1` for odd `k`); arguments within 4 ulps
/// (relative) of `kπ` are treated as lying on the switch. A non-finite argument
/// gives `NaN`.
pub fn square(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let q = x / PI;
    let n = q.round();
    let k = if (q - n).abs() <= SWITCH_SNAP_ULPS * f64::EPSILON * q.abs() {
        n
    } else {
        q.floor()
    };
    if k.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 }
}

/// Switching times of `square(ω t)` in the closed interval `[t0, t1]`, sorted.
///
/// `square(ω t)` switches where `ω t = kπ`, i.e. at `t_k = k π / |ω|` for integer `k`
/// (same set for negative `ω`). Times are returned as `k·π/|ω|` in `f64`; endpoints
/// equal to a switching time are included. `ω` in rad/s, times in s. Returns an
/// empty list for `ω = 0`, non-finite input or `t1 < t0`.
///
/// For the paper (`square(2t)`), switches lie at multiples of π/2 s.
pub fn square_switching_times(omega: f64, t0: f64, t1: f64) -> Vec<f64> {
    if omega == 0.0 || !omega.is_finite() || !t0.is_finite() || !t1.is_finite() || t1 < t0 {
        return Vec::new();
    }
    let period_half = PI / omega.abs();
    let time_of = |k: f64| k * PI / omega.abs();
    // Candidate index range, widened by one on each side and then filtered exactly.
    let k_lo = (t0 / period_half).floor() - 1.0;
    let k_hi = (t1 / period_half).ceil() + 1.0;
    let mut out = Vec::new();
    let mut k = k_lo;
    while k <= k_hi {
        let t = time_of(k);
        if t >= t0 && t <= t1 {
            out.push(t);
        }
        k += 1.0;
    }
    out
}

/// Value of `square(ω t)` on the open segment `(t_start, t_end)` between two
/// consecutive switching times, evaluated at the segment midpoint.
///
/// Use this inside a segment-aware right-hand side so that the stage evaluations at
/// both segment ends see the value belonging to the segment.
pub fn square_on_segment(omega: f64, t_start: f64, t_end: f64) -> f64 {
    square(omega * 0.5 * (t_start + t_end))
}

/// Angular frequency of the paper's air-force square wave, `square(2t)` [rad/s].
pub const PAPER_GAS_FORCE_OMEGA: f64 = 2.0;

/// Half amplitude (and offset) of the paper's air force, `0.056/2` (in N).
pub const PAPER_GAS_FORCE_HALF: f64 = 0.056 / 2.0;

/// The paper's air force (eq. 13): `F_g(t) = 0.028 · square(2t) + 0.028` (in N)
/// (`0.056 N` on `[kπ, kπ + π/2)`, `0 N` on `[kπ + π/2, (k+1)π)`).
pub fn paper_gas_force(t: f64) -> f64 {
    PAPER_GAS_FORCE_HALF * square(PAPER_GAS_FORCE_OMEGA * t) + PAPER_GAS_FORCE_HALF
}

/// The paper's air force on one segment between switches (see [`square_on_segment`]) (in N).
pub fn paper_gas_force_on_segment(t_start: f64, t_end: f64) -> f64 {
    PAPER_GAS_FORCE_HALF * square_on_segment(PAPER_GAS_FORCE_OMEGA, t_start, t_end)
        + PAPER_GAS_FORCE_HALF
}
