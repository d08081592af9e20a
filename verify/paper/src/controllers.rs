//! Beyond the paper: three control laws on Fig. 6's task (the nonlinear
//! engine from x(0) = [0, 0] tracking x₁* = π/4·sin 2t − π/2 for
//! [`T_END`] s), each with Q = 10⁴·I and R = 10⁻³ in the paper's
//! acceleration convention (U in rad/s², the crank torque τ_u = M_nom(θ)·U
//! with the controller's nominal mass):
//!
//! * **the paper's LQR:** U = −K·(x − x*(t)), K of eq. 23 (designed at P);
//! * **feedforward + LQR:** τ_u = τ_ff(t) + M_nom(θ)·(−K·(x − x*(t))), with
//!   τ_ff(t) = M(q*)·q̈* + h(q*, q̇*) at the nominal parameters — the
//!   model's inverse dynamics ([`Mechanism::inverse_dynamics`]) along the
//!   reference (q̈* = −π·sin 2t). The air force F_g is not known to it: it
//!   is a disturbance for the feedback, as for the other laws;
//! * **gain-scheduled LQR:** U = −K(θ*)·(x − x*(t)), with K(θ) the LQR of
//!   the model linearized at the static points (θ, 0) held by their gravity
//!   torque, on a grid of [`SCHEDULE_POINTS`] angles over the reference's
//!   range [−3π/4, −π/4], interpolated linearly in θ* (the reference angle,
//!   so that ∂U/∂x = −K and the closed loop's Jacobian is exact).
//!
//! Each law runs on the nominal plant with and without F_g, and on
//! Monte Carlo plants (every parameter uniform within ±[`SPREAD`] of its
//! nominal value, seeded): the fraction of plants on which it has a lower
//! steady peak |e₁| than the paper's LQR. "Steady" is the last three
//! reference periods (3π s), sampled every [`DT`] s with both ends on the
//! grid.

use std::f64::consts::PI;

use lagrangen_numerics::ode::{self, AdaptiveOptions, Segment};
use lagrangen_numerics::riccati;
use lagrangen_numerics::signal;
use lagrangen_runtime::{Kind, Mechanism, Parameters};
use nalgebra::DMatrix;

use crate::engine;
use crate::sim::reference;

/// The length of every run, s (as Figs. 5–6).
pub const T_END: f64 = 30.0;
/// The output grid's step, s.
pub const DT: f64 = 1e-3;
/// Angles of the gain schedule.
pub const SCHEDULE_POINTS: usize = 17;
/// Half-width of the Monte Carlo spread, relative.
pub const SPREAD: f64 = 0.10;
/// The weights of eqs. 20–21.
const Q: f64 = 1e4;
const R: f64 = 1e-3;

/// A control law of the comparison.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    /// U = −K·(x − x*(t)).
    PaperLqr { k: [f64; 2] },
    /// τ_ff(t) + M_nom(θ)·(−K·(x − x*(t))).
    FeedforwardLqr { k: [f64; 2] },
    /// U = −K(θ*)·(x − x*(t)), K(θ) at `thetas` (rad, increasing).
    Scheduled { thetas: Vec<f64>, gains: Vec<[f64; 2]> },
}

impl Law {
    /// The law's name in results.json and the report.
    pub fn name(&self) -> &'static str {
        match self {
            Law::PaperLqr { .. } => "paper LQR",
            Law::FeedforwardLqr { .. } => "feedforward + LQR",
            Law::Scheduled { .. } => "gain-scheduled LQR",
        }
    }

    /// The gain at reference angle `theta_ref`, 1/s² and 1/s.
    fn gain(&self, theta_ref: f64) -> [f64; 2] {
        match self {
            Law::PaperLqr { k } | Law::FeedforwardLqr { k } => *k,
            Law::Scheduled { thetas, gains } => {
                let n = thetas.len();
                if theta_ref <= thetas[0] {
                    return gains[0];
                }
                if theta_ref >= thetas[n - 1] {
                    return gains[n - 1];
                }
                let i = thetas.partition_point(|&t| t <= theta_ref).clamp(1, n - 1);
                let s = (theta_ref - thetas[i - 1]) / (thetas[i] - thetas[i - 1]);
                [gains[i - 1][0] + s * (gains[i][0] - gains[i - 1][0]), gains[i - 1][1] + s * (gains[i][1] - gains[i - 1][1])]
            }
        }
    }

    /// The crank torque τ_u (N·m) at time `t` and state `x`, the
    /// controller's model at `nominal`; and ∂τ_u/∂x without the derivative
    /// of M_nom(θ) (what the integrator's Newton iteration needs).
    fn torque<M: Mechanism>(&self, m: &M, nominal: &M::Params, t: f64, x: &[f64]) -> (f64, [f64; 2]) {
        let r = reference(t);
        let k = self.gain(r[0]);
        let mass = engine::mass(m, x[0], nominal);
        let u = -(k[0] * (x[0] - r[0]) + k[1] * (x[1] - r[1]));
        let ff = match self {
            Law::FeedforwardLqr { .. } => feedforward(m, nominal, t),
            _ => 0.0,
        };
        (ff + mass * u, [-mass * k[0], -mass * k[1]])
    }
}

/// τ_ff(t) = M(q*)·q̈* + h(q*, q̇*) at `nominal`, N·m: the torque that
/// moves the nominal engine exactly along the reference (without F_g).
pub fn feedforward<M: Mechanism>(m: &M, nominal: &M::Params, t: f64) -> f64 {
    let r = reference(t);
    let qdd = -PI * (2.0 * t).sin();
    let mut tau = [0.0];
    m.inverse_dynamics(&r, &[qdd], nominal, &mut tau);
    tau[0]
}

/// The gain schedule: the LQR (Q = 10⁴·I, R = 10⁻³, B = [0, 1]ᵀ) of the
/// model linearized at each static point (θ, 0), held by the torque
/// h(θ, 0) of gravity, for θ on [`SCHEDULE_POINTS`] angles over
/// [−3π/4, −π/4].
///
/// # Errors
/// When the Riccati equation has no stabilizing solution at an angle.
pub fn schedule<M: Mechanism>(m: &M, nominal: &M::Params) -> Result<Law, String> {
    let mut thetas = Vec::new();
    let mut gains = Vec::new();
    for i in 0..SCHEDULE_POINTS {
        let theta = -0.75 * PI + 0.5 * PI * i as f64 / (SCHEDULE_POINTS - 1) as f64;
        let mut hold = [0.0];
        m.inverse_dynamics(&[theta, 0.0], &[0.0], nominal, &mut hold);
        let (jx, _) = engine::jacobians(m, &[theta, 0.0], [hold[0], 0.0], nominal);
        let a = DMatrix::from_row_slice(2, 2, &[jx[0][0], jx[0][1], jx[1][0], jx[1][1]]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let lqr = riccati::care(&a, &b, &(DMatrix::identity(2, 2) * Q), &DMatrix::from_element(1, 1, R)).map_err(|e| format!("gain schedule at theta = {theta:.4} rad: {e}"))?;
        thetas.push(theta);
        gains.push([lqr.k[(0, 0)], lqr.k[(0, 1)]]);
    }
    Ok(Law::Scheduled { thetas, gains })
}

/// What a law achieves on one plant, over the last three reference periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// max |e₁|, rad.
    pub steady_peak_e1: f64,
    /// RMS of e₁, rad.
    pub steady_rms_e1: f64,
    /// max |τ_u|, N·m.
    pub steady_peak_torque: f64,
    /// RMS of τ_u, N·m.
    pub steady_rms_torque: f64,
    /// max |τ_u| over the whole run (the start from [0, 0] included), N·m.
    pub peak_torque: f64,
}

/// Runs `law` on the plant `plant` (the controller at `nominal`), with F_g
/// on the piston when `gas`, and measures it.
///
/// # Errors
/// When the integration fails (the message names the law and the time).
pub fn run<M: Mechanism>(m: &M, law: &Law, nominal: &M::Params, plant: &M::Params, gas: bool) -> Result<Outcome, String> {
    run_traced(m, law, nominal, plant, gas).map(|(o, _)| o)
}

/// [`run`], and the steady window's samples (t in s, e₁ in rad, τ_u in
/// N·m), every tenth grid point.
///
/// # Errors
/// As [`run`].
pub fn run_traced<M: Mechanism>(m: &M, law: &Law, nominal: &M::Params, plant: &M::Params, gas: bool) -> Result<(Outcome, Vec<[f64; 3]>), String> {
    let switching: Vec<f64> = if gas { signal::square_switching_times(signal::PAPER_GAS_FORCE_OMEGA, 0.0, T_END).into_iter().filter(|&t| t > 0.0 && t < T_END).collect() } else { Vec::new() };
    let steps = (T_END / DT).round() as usize;
    let grid: Vec<f64> = (0..=steps).map(|i| T_END * i as f64 / steps as f64).collect();
    let opts = AdaptiveOptions::default().tolerances(1e-9, 1e-12).breakpoints(switching).grid(grid).max_steps(2_000_000);
    let fg = move |seg: &Segment| if gas { signal::paper_gas_force_on_segment(seg.t_start, seg.t_end) } else { 0.0 };
    let f = |seg: &Segment, t: f64, x: &[f64], dx: &mut [f64]| {
        let (tau, _) = law.torque(m, nominal, t, x);
        m.rhs(x, &[tau, fg(seg)], plant, dx);
    };
    let jac = |seg: &Segment, t: f64, x: &[f64], jm: &mut DMatrix<f64>| {
        let (tau, dtau) = law.torque(m, nominal, t, x);
        let (jx, ju) = engine::jacobians(m, &[x[0], x[1]], [tau, fg(seg)], plant);
        for r in 0..2 {
            for c in 0..2 {
                jm[(r, c)] = jx[r][c] + ju[r][0] * dtau[c];
            }
        }
    };
    let sol = ode::radau5_segmented(f, jac, 0.0, &[0.0, 0.0], T_END, &opts).map_err(|e| format!("{}: {e}", law.name()))?;
    let from = T_END - 3.0 * crate::sim::REF_PERIOD;
    let (mut peak, mut sq, mut tpeak, mut tsq, mut n, mut all_peak) = (0.0f64, 0.0, 0.0f64, 0.0, 0usize, 0.0f64);
    let mut trace = Vec::new();
    for (t, x) in sol.t.iter().zip(&sol.x) {
        let (tau, _) = law.torque(m, nominal, *t, x);
        all_peak = all_peak.max(tau.abs());
        if *t >= from - 1e-9 {
            let e = x[0] - reference(*t)[0];
            peak = peak.max(e.abs());
            sq += e * e;
            tpeak = tpeak.max(tau.abs());
            tsq += tau * tau;
            if n % 10 == 0 {
                trace.push([*t, e, tau]);
            }
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    Ok((Outcome { steady_peak_e1: peak, steady_rms_e1: (sq / n).sqrt(), steady_peak_torque: tpeak, steady_rms_torque: (tsq / n).sqrt(), peak_torque: all_peak }, trace))
}

/// One law of the comparison.
#[derive(Clone, Debug)]
pub struct Entry {
    /// The law.
    pub law: Law,
    /// On the nominal plant without F_g (Fig. 6).
    pub nominal: Outcome,
    /// On the nominal plant with F_g on the piston.
    pub with_gas: Outcome,
    /// The fraction of the Monte Carlo plants (without F_g) on which its
    /// steady peak |e₁| is below the paper's LQR's (NaN for the paper's own).
    pub monte_carlo_better_fraction: f64,
    /// The nominal run's steady window: t (s), e₁ (rad), τ_u (N·m).
    pub trace: Vec<[f64; 3]>,
}

/// The comparison of the three laws.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub entries: Vec<Entry>,
    /// Monte Carlo plants.
    pub plants: usize,
    /// The seed of the plants' draw.
    pub seed: u64,
}

impl Comparison {
    /// The targets of issue 33, each with whether it is met and the
    /// measured figures: feedforward + LQR with a steady peak |e₁| at least
    /// 10× below the paper's LQR's at most 1.5× its steady peak torque, on
    /// the nominal plant; and better on at least 95 % of the Monte Carlo
    /// plants. Reported whatever they turn out to be, not checks.
    pub fn targets(&self) -> Vec<(String, bool, String)> {
        let (paper, ff) = (&self.entries[0], &self.entries[1]);
        let ratio = paper.nominal.steady_peak_e1 / ff.nominal.steady_peak_e1;
        let torque = ff.nominal.steady_peak_torque / paper.nominal.steady_peak_torque;
        vec![
            (
                "feedforward + LQR: steady peak |e1| at least 10x lower than the paper's LQR, peak torque at most 1.5x".into(),
                ratio >= 10.0 && torque <= 1.5,
                format!("{:.3e} rad vs {:.3e} rad ({ratio:.3e}x lower), peak |tau_u| {torque:.4}x", ff.nominal.steady_peak_e1, paper.nominal.steady_peak_e1),
            ),
            (
                format!("feedforward + LQR better than the paper's LQR on at least 95 % of {} plants within ±10 %", self.plants),
                ff.monte_carlo_better_fraction >= 0.95,
                format!("{:.1} %", 100.0 * ff.monte_carlo_better_fraction),
            ),
        ]
    }
}

/// Runs the comparison at `nominal` with the paper's gain `k` (U = −K·e),
/// on `plants` Monte Carlo plants drawn from `seed`.
///
/// # Errors
/// When a design or a run fails.
pub fn compare<M: Mechanism>(m: &M, nominal: &M::Params, k: [f64; 2], plants: usize, seed: u64) -> Result<Comparison, String> {
    let laws = vec![Law::PaperLqr { k }, Law::FeedforwardLqr { k }, schedule(m, nominal)?];
    let names: Vec<String> = (0..m.count(Kind::Parameter)).filter_map(|i| m.variable(Kind::Parameter, i)).map(|v| v.name.to_string()).collect();
    let mut rng = lagrangen_runtime::rng::SplitMix64::new(seed);
    let draws: Vec<M::Params> = (0..plants)
        .map(|_| {
            let mut p = nominal.clone();
            for n in &names {
                let v = p.get(n).unwrap_or(f64::NAN) * (1.0 + rng.uniform(-SPREAD, SPREAD));
                let _ = p.set(n, v);
            }
            p
        })
        .collect();
    let mut mc: Vec<Vec<f64>> = Vec::new();
    let mut entries = Vec::new();
    for law in &laws {
        let (nominal_run, trace) = run_traced(m, law, nominal, nominal, false)?;
        let gas_run = run(m, law, nominal, nominal, true)?;
        let peaks: Vec<f64> = draws.iter().map(|p| run(m, law, nominal, p, false).map(|o| o.steady_peak_e1).unwrap_or(f64::INFINITY)).collect();
        mc.push(peaks);
        entries.push(Entry { law: law.clone(), nominal: nominal_run, with_gas: gas_run, monte_carlo_better_fraction: 0.0, trace });
    }
    for (i, e) in entries.iter_mut().enumerate() {
        let better = (0..plants).filter(|&j| mc[i][j] < mc[0][j]).count();
        e.monte_carlo_better_fraction = if plants == 0 || i == 0 { f64::NAN } else { better as f64 / plants as f64 };
    }
    Ok(Comparison { entries, plants, seed })
}
