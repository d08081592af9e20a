//! LQR design and the nonlinear closed loop for any mechanism behind the
//! [`Mechanism`] trait (a generated module or a run-time model).
//!
//! At a named equilibrium x* = [q*, 0] (u = 0), the model's linearization
//! ẋ ≈ A(x − x*) + B·u, restricted to the chosen inputs, gives the gain
//! K = R⁻¹BᵀP of the continuous algebraic Riccati equation
//! AᵀP + PA − PBR⁻¹BᵀP + Q = 0 ([`lagrangen_numerics::riccati::care`]). The control law
//! is u = −K·(x − x_ref(t)), with x_ref = x* unless a coordinate tracks a
//! reference q_ref(t) (its velocity reference is dq_ref/dt, by central
//! differences). The closed loop is integrated on the nonlinear model with
//! Radau IIA and the closed-loop Jacobian J_x − J_u·K.
//!
//! Units: x in SI (rad, m, rad/s, m/s), u in the inputs' units (N·m, N):
//! the effort reported is the actuator's torque or force itself.

use lagrangen_runtime::{Kind, Mechanism, Parameters};

use crate::StudyError;
use nalgebra::DMatrix;

use lagrangen_numerics::ode::{self, AdaptiveOptions};
use lagrangen_numerics::riccati::{self, Lqr};
use lagrangen_numerics::timefn::TimeFn;

/// An LQR design at an equilibrium.
#[derive(Clone, Debug)]
pub struct Design {
    /// The equilibrium's name.
    pub at: String,
    /// x* = [q*, 0].
    pub x_eq: Vec<f64>,
    /// The model inputs the controller drives (indices), in order.
    pub inputs: Vec<usize>,
    /// A = ∂f/∂x at x* (nx × nx), 1/s.
    pub a: DMatrix<f64>,
    /// B = ∂f/∂u at x*, the chosen inputs' columns.
    pub b: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    /// Rank of the controllability matrix [B, AB, …].
    pub controllability_rank: usize,
    /// P, K, the closed-loop poles and the residual.
    pub lqr: Lqr,
}

/// Designs the LQR of `model` at equilibrium `at` for `inputs` with
/// weights `q` (nx × nx) and `r` (m × m).
pub fn design<M: Mechanism>(model: &M, p: &M::Params, at: &str, inputs: &[usize], q: DMatrix<f64>, r: DMatrix<f64>) -> Result<Design, StudyError> {
    let (n, nx, nu) = (model.nq(), model.nx(), model.nu());
    let mut qs = vec![0.0; n];
    let unknown = || {
        let names: Vec<&str> = (0..model.count(Kind::Equilibrium)).filter_map(|i| model.variable(Kind::Equilibrium, i)).map(|v| v.name).collect();
        StudyError::UnknownEquilibrium { name: at.to_string(), model: model.name().to_string(), known: if names.is_empty() { "none".into() } else { names.join(", ") } }
    };
    model.equilibrium(at, p, &mut qs).map_err(|_| unknown())?;
    let (mut a, mut b) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
    model.linearize(at, p, &mut a, &mut b).map_err(|_| unknown())?;
    let a = DMatrix::from_row_slice(nx, nx, &a);
    let b_all = DMatrix::from_row_slice(nx, nu, &b);
    let b = DMatrix::from_fn(nx, inputs.len(), |i, j| b_all[(i, inputs[j])]);
    let rank = riccati::controllability_rank(&a, &b, 1e-9);
    let lqr = riccati::care(&a, &b, &q, &r).map_err(|source| StudyError::NoLqr { at: at.to_string(), source, rank, states: nx })?;
    let mut x_eq = qs;
    x_eq.extend(std::iter::repeat_n(0.0, n));
    Ok(Design { at: at.to_string(), x_eq, inputs: inputs.to_vec(), a, b, q, r, controllability_rank: rank, lqr })
}

/// A closed-loop run.
#[derive(Clone, Debug)]
pub struct Run {
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    /// The reference at each time.
    pub x_ref: Vec<Vec<f64>>,
    /// The model inputs at each time (the controller's and zeros).
    pub u: Vec<Vec<f64>>,
    pub stats: ode::OdeStats,
    /// Why the integrator stopped before the end time (the run then holds
    /// what it computed up to there).
    pub stopped: Option<String>,
}

impl Run {
    /// max over the second half of the run of max_i |q_i − q_ref,i|.
    pub fn steady_error(&self, nq: usize) -> f64 {
        let k0 = self.t.len() / 2;
        (k0..self.t.len()).map(|k| (0..nq).map(|i| (self.x[k][i] - self.x_ref[k][i]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max)
    }
    /// max_i |x_i − x_ref,i| at the end.
    pub fn final_error(&self) -> f64 {
        let k = self.t.len() - 1;
        self.x[k].iter().zip(&self.x_ref[k]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }
}

/// The reference x_ref(t): x* with tracked coordinates replaced.
pub struct Reference {
    x_eq: Vec<f64>,
    tracks: Vec<(usize, TimeFn)>,
}

impl Reference {
    pub fn new(x_eq: Vec<f64>, tracks: Vec<(usize, TimeFn)>) -> Reference {
        Reference { x_eq, tracks }
    }
    pub fn at(&self, t: f64) -> Vec<f64> {
        let n = self.x_eq.len() / 2;
        let mut x = self.x_eq.clone();
        for (i, f) in &self.tracks {
            x[*i] = f.at(t);
            let h = 1e-6 * t.abs().max(1.0);
            x[n + *i] = (f.at(t + h) - f.at(t - h)) / (2.0 * h);
        }
        x
    }
    pub fn breakpoints(&self, t1: f64) -> Vec<f64> {
        let mut b: Vec<f64> = self.tracks.iter().flat_map(|(_, f)| f.breakpoints(0.0, t1)).collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

/// Runs the nonlinear closed loop of `model` (parameters `p`, which may
/// differ from the design's) under the fixed gain of `design`.
pub fn closed_loop<M: Mechanism>(model: &M, p: &M::Params, design: &Design, x0: &[f64], reference: &Reference, t_end: f64, samples: usize) -> Result<Run, StudyError> {
    closed_loop_with_tolerances(model, p, design, x0, reference, t_end, samples, (1e-9, 1e-12))
}

/// [`closed_loop`] with the integrator's (relative, absolute) tolerances.
#[allow(clippy::too_many_arguments)]
pub fn closed_loop_with_tolerances<M: Mechanism>(model: &M, p: &M::Params, design: &Design, x0: &[f64], reference: &Reference, t_end: f64, samples: usize, (rtol, atol): (f64, f64)) -> Result<Run, StudyError> {
    let (nx, nu) = (model.nx(), model.nu());
    let k = &design.lqr.k;
    let control = move |t: f64, x: &[f64]| -> Vec<f64> {
        let xr = reference.at(t);
        let mut u = vec![0.0; nu];
        for (j, &input) in design.inputs.iter().enumerate() {
            u[input] = -(0..nx).map(|c| k[(j, c)] * (x[c] - xr[c])).sum::<f64>();
        }
        u
    };
    let samples = samples.max(2);
    let grid: Vec<f64> = (0..samples).map(|i| t_end * i as f64 / (samples - 1) as f64).collect();
    // A plant that the fixed gain cannot hold diverges or rings ever faster:
    // bounded work, and the run counts as unstable.
    let opts = AdaptiveOptions::default().tolerances(rtol, atol).breakpoints(reference.breakpoints(t_end)).grid(grid).max_steps(100_000);
    let mut jx = vec![0.0; nx * nx];
    let mut ju = vec![0.0; nx * nu];
    let mut f = vec![0.0; nx];
    // The reference is evaluated just inside the current segment (see
    // `ode::Segment::inside`), so that a switching reference takes each
    // segment's value up to its ends.
    let result = ode::radau5_segmented(
        |seg: &ode::Segment, t, x: &[f64], dx: &mut [f64]| model.rhs(x, &control(seg.inside(t), x), p, dx),
        |seg: &ode::Segment, t, x: &[f64], jm: &mut DMatrix<f64>| {
            let u = control(seg.inside(t), x);
            model.rhs_and_jacobians(x, &u, p, &mut f, &mut jx, &mut ju);
            // d/dx f(x, −K(x − x_ref)) = J_x − J_u·K
            for i in 0..nx {
                for c in 0..nx {
                    let mut v = jx[i * nx + c];
                    for (j, &input) in design.inputs.iter().enumerate() {
                        v -= ju[i * nu + input] * k[(j, c)];
                    }
                    jm[(i, c)] = v;
                }
            }
        },
        0.0,
        x0,
        t_end,
        &opts,
    );
    // A loop that cannot finish keeps what it computed, and says why.
    let (sol, stopped) = match result {
        Ok(sol) => (sol, None),
        Err(e) if !e.partial.t.is_empty() && !matches!(e.kind, ode::OdeErrorKind::InvalidInput(_)) => {
            let why = e.to_string();
            (*e.partial, Some(why))
        }
        Err(e) => return Err(e.into()),
    };
    let x_ref = sol.t.iter().map(|&t| reference.at(t)).collect();
    let u = sol.t.iter().zip(&sol.x).map(|(&t, x)| control(t, x)).collect();
    Ok(Run { t: sol.t, x: sol.x, x_ref, u, stats: sol.stats, stopped })
}

/// One plant of a Monte Carlo study.
#[derive(Clone, Debug)]
pub struct Sample {
    /// The parameter values drawn, in the model's order.
    pub params: Vec<f64>,
    /// The verdict on its loop under the nominal gain: its own poles,
    /// its nonlinear run over its own horizon.
    pub verdict: crate::verdict::Verdict,
}

/// The parameter sets of a Monte Carlo study: each parameter drawn
/// uniformly within ±`spread` (a fraction) of its nominal value, in order,
/// from `seed` by the project's seeded generator
/// ([`lagrangen_runtime::rng::SplitMix64`]).
pub fn draw<P: Parameters>(nominal: &P, names: &[String], n: usize, spread: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = lagrangen_runtime::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| names.iter().map(|name| nominal.get(name).unwrap_or(f64::NAN) * (1.0 + rng.uniform(-spread, spread))).collect())
        .collect()
}

/// The verdict on the loop of plant `p` under `design`'s fixed gain:
/// the poles of its own linearization A_p − B_p·K at the design's
/// equilibrium, and its nonlinear run from `x0` over the horizon those
/// poles give (at least `t_end`); see [`crate::verdict`]. Returns the run
/// too (over the horizon, `samples` samples).
#[allow(clippy::too_many_arguments)]
pub fn judge<M: Mechanism>(model: &M, p: &M::Params, design: &Design, x0: &[f64], reference: &Reference, t_end: f64, samples: usize, tracking: bool) -> Result<(crate::verdict::Verdict, Run), StudyError> {
    let (nx, nu) = (model.nx(), model.nu());
    let (mut a, mut b) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
    model.linearize(&design.at, p, &mut a, &mut b).map_err(|_| StudyError::UnknownEquilibrium { name: design.at.clone(), model: model.name().to_string(), known: "(not at these parameter values)".into() })?;
    let a = DMatrix::from_row_slice(nx, nx, &a);
    let b_all = DMatrix::from_row_slice(nx, nu, &b);
    let b = DMatrix::from_fn(nx, design.inputs.len(), |i, j| b_all[(i, design.inputs[j])]);
    let poles = crate::verdict::closed_loop_poles(&a, &b, &design.lqr.k).unwrap_or_default();
    let horizon = crate::verdict::horizon(crate::verdict::slowest(&poles), t_end);
    let run = closed_loop(model, p, design, x0, reference, horizon, samples)?;
    let e0 = x0.iter().zip(&reference.at(0.0)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let verdict = crate::verdict::judge(&run, model.nq(), poles, horizon, e0, tracking, run.stopped.clone());
    Ok((verdict, run))
}
