//! The verdict on one closed loop, on its merits: the poles of its own
//! linearization under the fixed gain, and its nonlinear run judged over a
//! horizon chosen from the slowest of those poles, never over whatever
//! end time the user happened to ask for.
//!
//! - Poles: the eigenvalues of A_i − B_i·K (1/s), where A_i, B_i are the
//!   plant's linearization at the equilibrium and K the nominal gain.
//! - Horizon: [`HORIZON_TIME_CONSTANTS`] time constants 1/|Re λ| of the
//!   slowest pole (the one with the largest real part), at least the
//!   requested end time, at most [`HORIZON_CAP`] s.
//! - Regulation: asymptotically stable when every pole has Re λ < 0 and
//!   the nonlinear error max_i |x_i − x_ref,i| ends within
//!   [`SETTLE_FRACTION`] of its initial value; the time after which it
//!   stays there is reported.
//! - Tracking: bounded, with its steady error (max |q − q_ref| over the
//!   run's second half, in the coordinates' units).
//! - Diverges: the state became non-finite, the error exceeded
//!   [`ESCAPE_FACTOR`] times max(initial error, 10⁻²), or the integrator
//!   stopped; the time is reported.
//!
//! No verdict contradicts the poles: a plant with a pole at Re λ ≥ 0 is
//! never called asymptotically stable.

use nalgebra::{Complex, DMatrix};

use crate::lqr::Run;

/// The horizon in time constants of the slowest closed-loop pole: after
/// 10 of them its mode has decayed by e⁻¹⁰ ≈ 4.5·10⁻⁵.
pub const HORIZON_TIME_CONSTANTS: f64 = 10.0;
/// The longest horizon, s (a pole within 10/HORIZON_CAP of the imaginary
/// axis is judged over this).
pub const HORIZON_CAP: f64 = 2000.0;
/// Settled: the error stays within this fraction of the initial error.
pub const SETTLE_FRACTION: f64 = 1e-3;
/// Escaped: the error exceeds this many times max(initial error, 10⁻²).
pub const ESCAPE_FACTOR: f64 = 1e3;

/// What the closed loop did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Behaviour {
    /// Poles in the open left half plane and the error settled.
    AsymptoticallyStable,
    /// Finite and within the escape bound, but not settled (or tracking).
    Bounded,
    /// Non-finite, escaped, or the integrator stopped.
    Diverges,
}

impl Behaviour {
    /// The word printed.
    pub fn name(self) -> &'static str {
        match self {
            Behaviour::AsymptoticallyStable => "asymptotically stable",
            Behaviour::Bounded => "bounded",
            Behaviour::Diverges => "diverges",
        }
    }
}

/// Why the verdict is what it is; each reason belongs to one behaviour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reason {
    /// Poles in the left half plane; the error settled.
    Settled,
    /// A tracking run: poles in the left half plane, finite, bounded.
    Tracking,
    /// Poles in the left half plane, bounded, but the error did not settle
    /// within the horizon (the start lies outside the region of
    /// attraction, or the loop found another equilibrium).
    NotSettled,
    /// A pole with Re λ ≥ 0, but the run stayed bounded over the horizon.
    PoleNotInLeftHalfPlane,
    /// The error exceeded the escape bound.
    Escaped,
    /// The state or its derivative became non-finite, or the integrator
    /// stopped (the message says why).
    IntegratorStopped,
}

impl Reason {
    /// Every reason, in the order of the counts.
    pub const ALL: [Reason; 6] = [Reason::Settled, Reason::Tracking, Reason::NotSettled, Reason::PoleNotInLeftHalfPlane, Reason::Escaped, Reason::IntegratorStopped];

    /// The key in lqr.json and montecarlo.csv.
    pub fn key(self) -> &'static str {
        match self {
            Reason::Settled => "settled",
            Reason::Tracking => "tracking",
            Reason::NotSettled => "not_settled",
            Reason::PoleNotInLeftHalfPlane => "pole_not_in_left_half_plane",
            Reason::Escaped => "escaped",
            Reason::IntegratorStopped => "integrator_stopped",
        }
    }

    /// The behaviour this reason implies.
    pub fn behaviour(self) -> Behaviour {
        match self {
            Reason::Settled => Behaviour::AsymptoticallyStable,
            Reason::Tracking | Reason::NotSettled | Reason::PoleNotInLeftHalfPlane => Behaviour::Bounded,
            Reason::Escaped | Reason::IntegratorStopped => Behaviour::Diverges,
        }
    }
}

/// The poles of A − B·K (1/s), sorted by real part, then imaginary part;
/// `None` when the eigenvalue iteration fails or a pole is non-finite.
pub fn closed_loop_poles(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let ac = a - b * k;
    let n = ac.nrows();
    let schur = nalgebra::linalg::Schur::try_new(ac, f64::EPSILON, 1000 * n.max(1))?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    if ev.iter().any(|l| !(l.re.is_finite() && l.im.is_finite())) {
        return None;
    }
    ev.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    Some(ev)
}

/// The slowest pole: the one with the largest real part (the last of
/// [`closed_loop_poles`]'s order; of a complex pair, the one with Im ≥ 0).
pub fn slowest(poles: &[Complex<f64>]) -> Complex<f64> {
    let re = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    poles.iter().filter(|p| p.re == re).max_by(|a, b| a.im.total_cmp(&b.im)).copied().unwrap_or(Complex::new(f64::NAN, 0.0))
}

/// Whether every pole lies in the open left half plane (Re λ below
/// −10⁻⁹·max(1, max |λ|)).
pub fn hurwitz(poles: &[Complex<f64>]) -> bool {
    let scale = poles.iter().map(|p| p.norm()).fold(1.0, f64::max);
    !poles.is_empty() && poles.iter().all(|p| p.re < -1e-9 * scale)
}

/// The horizon over which a loop with slowest pole `slowest` is judged,
/// s: [`HORIZON_TIME_CONSTANTS`]/|Re λ|, capped at [`HORIZON_CAP`], and
/// never shorter than `t_end`.
pub fn horizon(slowest: Complex<f64>, t_end: f64) -> f64 {
    let re = slowest.re.abs();
    let h = if re > 0.0 && re.is_finite() { (HORIZON_TIME_CONSTANTS / re).min(HORIZON_CAP) } else { 0.0 };
    h.max(t_end)
}

/// The verdict on one loop.
#[derive(Clone, Debug)]
pub struct Verdict {
    /// The poles of A_i − B_i·K, 1/s.
    pub poles: Vec<Complex<f64>>,
    /// The slowest of them, 1/s.
    pub slowest: Complex<f64>,
    /// The horizon the run was judged over, s.
    pub horizon: f64,
    /// Why: the reason, which implies the behaviour.
    pub reason: Reason,
    /// max |q − q_ref| over the run's second half (coordinates' units).
    pub steady_error: f64,
    /// Settled: the error bound (SETTLE_FRACTION × the initial error)
    /// and the time after which the error stays within it, s.
    pub settled: Option<(f64, f64)>,
    /// Diverges: the time, s.
    pub diverged_at: Option<f64>,
    /// The escape bound on max_i |x_i − x_ref,i| (SI units).
    pub escape_bound: f64,
    /// The integrator's message when it stopped.
    pub stopped: Option<String>,
}

impl Verdict {
    /// The behaviour.
    pub fn behaviour(&self) -> Behaviour {
        self.reason.behaviour()
    }

    /// The verdict in words, e.g. "asymptotically stable (slowest pole
    /// -0.09 1/s; within 5e-5 after 112 s)", "bounded, steady error 0.09
    /// rad", "diverges at t = 3.1 s (error above 50)".
    pub fn words(&self, unit: &str) -> String {
        let pole = format_pole(self.slowest);
        match self.reason {
            Reason::Settled => {
                let (tol, t) = self.settled.unwrap_or((f64::NAN, f64::NAN));
                format!("asymptotically stable (slowest pole {pole} 1/s; within {tol:.1e} after {t:.3} s)")
            }
            Reason::Tracking => format!("bounded, steady error {:.3e} {unit} (slowest pole {pole} 1/s)", self.steady_error),
            Reason::NotSettled => format!("bounded, steady error {:.3e} {unit}: not settled in {:.4} s although every pole is stable (slowest {pole} 1/s)", self.steady_error, self.horizon),
            Reason::PoleNotInLeftHalfPlane => format!("bounded, steady error {:.3e} {unit}; not asymptotically stable: pole {pole} 1/s", self.steady_error),
            Reason::Escaped => format!("diverges at t = {:.4} s (error above {:.1e}; slowest pole {pole} 1/s)", self.diverged_at.unwrap_or(f64::NAN), self.escape_bound),
            Reason::IntegratorStopped => format!("diverges at t = {:.4} s ({})", self.diverged_at.unwrap_or(f64::NAN), self.stopped.as_deref().unwrap_or("the integrator stopped")),
        }
    }
}

/// A pole as `-0.0912` or `-0.0912±1.2i`.
pub fn format_pole(p: Complex<f64>) -> String {
    if p.im.abs() > 1e-12 * p.norm().max(1e-300) {
        format!("{:.4}±{:.4}i", p.re, p.im.abs())
    } else {
        format!("{:.4}", p.re)
    }
}

/// Judges `run` (over its whole length, which is the horizon) given the
/// loop's poles, the initial error e₀ = max_i |x_i(0) − x_ref,i(0)| and
/// whether it tracks a reference; `stopped` is the integrator's message
/// when it stopped before the horizon.
pub fn judge(run: &Run, nq: usize, poles: Vec<Complex<f64>>, horizon: f64, initial_error: f64, tracking: bool, stopped: Option<String>) -> Verdict {
    let slowest = slowest(&poles);
    let stable_poles = hurwitz(&poles);
    let err: Vec<f64> = run.x.iter().zip(&run.x_ref).map(|(x, r)| x.iter().zip(r).map(|(a, b)| (a - b).abs()).fold(0.0, |m: f64, e| if m.is_nan() || e.is_nan() { f64::NAN } else { m.max(e) })).collect();
    let steady_error = run.steady_error(nq);
    let bound = ESCAPE_FACTOR * initial_error.max(1e-2);
    let mut v = Verdict { poles, slowest, horizon, reason: Reason::Settled, steady_error, settled: None, diverged_at: None, escape_bound: bound, stopped: None };
    if let Some(k) = err.iter().position(|e| !(e.is_finite() && *e <= bound)) {
        v.reason = if err[k].is_finite() { Reason::Escaped } else { Reason::IntegratorStopped };
        v.diverged_at = Some(run.t[k]);
        return v;
    }
    if let Some(msg) = stopped {
        v.reason = Reason::IntegratorStopped;
        v.diverged_at = run.t.last().copied();
        v.stopped = Some(msg);
        return v;
    }
    if !stable_poles {
        v.reason = Reason::PoleNotInLeftHalfPlane;
        return v;
    }
    if tracking {
        v.reason = Reason::Tracking;
        return v;
    }
    let tol = SETTLE_FRACTION * initial_error;
    // The first sample after which the error stays within tol.
    let after = err.iter().rposition(|e| *e > tol).map_or(0, |k| k + 1);
    if after < err.len() {
        v.settled = Some((tol, run.t[after]));
    } else {
        v.reason = Reason::NotSettled;
    }
    v
}
