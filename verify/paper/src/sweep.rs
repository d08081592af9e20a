//! The parametric error study: the gains stay those designed at the nominal
//! parameters, while the plant's m2, m3, m4, l2, l3 and b are changed by
//! ±10 % and ±20 %, one at a time, and over a 2-D grid of l2 × m3.
//!
//! U becomes a torque in two ways, and the one-at-a-time study runs both:
//! τ_u = M_nominal(θ)·U (the controller's model; the grid uses this one)
//! and τ_u = M_true(θ)·U (the paper's reading: U an acceleration of the true
//! plant). Which parameters matter most differs between them.
//! Each case is the nonlinear closed loop of Fig. 6 run for 30 s; its steady
//! error is measured over the last 3 reference periods. The cases run in
//! parallel (rayon) with a progress bar on stderr (indicatif).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lagrangen_runtime::Mechanism;
use rayon::prelude::*;

use crate::engine::{self, Engine};

use super::metrics::{self, ErrorMetrics};
use super::sim::{GasMode, Loop, Method, Plant, RunSpec, SimError, UMode, simulate};

/// The parameters varied one at a time.
pub const PARAMETERS: [&str; 6] = engine::SWEPT;
/// The relative changes of the one-at-a-time study.
pub const CHANGES: [f64; 5] = [-0.2, -0.1, 0.0, 0.1, 0.2];

/// One case of the sweep.
#[derive(Debug, Clone)]
pub struct Case<P> {
    /// The plant's parameters.
    pub params: P,
    /// Relative change of the first varied parameter (0 for nominal).
    pub change_a: f64,
    /// Relative change of the second (grid) parameter.
    pub change_b: f64,
}

/// The result of one case.
#[derive(Debug, Clone)]
pub struct CaseResult<P> {
    /// The case.
    pub case: Case<P>,
    /// Its metrics.
    pub metrics: ErrorMetrics,
}

/// One row of the one-at-a-time table.
#[derive(Debug, Clone)]
pub struct OneAtATime<P> {
    /// Parameter name.
    pub parameter: &'static str,
    /// Nominal value (SI).
    pub nominal: f64,
    /// One result per entry of [`CHANGES`].
    pub results: Vec<CaseResult<P>>,
}

/// The whole sweep.
#[derive(Debug, Clone)]
pub struct Sweep<P> {
    /// One row per parameter of [`PARAMETERS`].
    pub one_at_a_time: Vec<OneAtATime<P>>,
    /// The l2 grid (m).
    pub grid_l2: Vec<f64>,
    /// The m3 grid (kg).
    pub grid_m3: Vec<f64>,
    /// `grid[i][j]` at (`l2[i]`, `m3[j]`).
    pub grid: Vec<Vec<CaseResult<P>>>,
    /// Number of simulations of the study above (τ_u = M_nominal·U).
    pub runs: usize,
    /// The one-at-a-time study with τ_u = M_true(θ)·U.
    pub one_at_a_time_true_mass: Vec<OneAtATime<P>>,
}

impl<P> Sweep<P> {
    /// The parameters ranked by their effect under a convention, largest
    /// first: the spread (max − min) of the steady amplitude of e₁ over
    /// ±20 %, rad.
    pub fn ranking(rows: &[OneAtATime<P>]) -> Vec<(&'static str, f64)> {
        let mut r: Vec<(&'static str, f64)> = rows
            .iter()
            .map(|o| {
                let a = o.results.iter().map(|c| c.metrics.steady_amp_e1);
                (o.parameter, a.clone().fold(f64::NEG_INFINITY, f64::max) - a.fold(f64::INFINITY, f64::min))
            })
            .collect();
        r.sort_by(|x, y| y.1.total_cmp(&x.1));
        r
    }
}

/// The run of one case: the nonlinear loop of Fig. 6 at the plant `params`
/// with the nominal gain `k` and nominal controller, 30 s from (0, 0).
pub fn case_spec<M: Mechanism>(m: &M, name: &str, params: M::Params, nominal: M::Params, k: [f64; 2], u_mode: UMode, t_end: f64) -> RunSpec<M::Params> {
    let lp = Loop::closed(m, Plant::Nonlinear { plant: params }, k, u_mode, GasMode::Off, nominal);
    RunSpec::new(name, lp, [0.0, 0.0], t_end, Method::Radau5, 0.002)
}

/// Worker threads of the sweep: `RAYON_NUM_THREADS` if set, else the
/// available parallelism.
pub fn threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Checks, before anything runs or is written, that every plant of the
/// sweep is a real mechanism: each parameter of [`PARAMETERS`] changed by
/// each of [`CHANGES`] alone, and the `n × n` grid over ±20 % of l2 × m3,
/// through the parameters' `validate` (bounds, requirements, domain). The
/// error names the first case refused and why. Parameters the model lacks
/// are left to [`engine::check`].
pub fn check_cases<P: lagrangen_runtime::Parameters>(nominal: &P, n_grid: usize) -> Result<(), String> {
    let refused = |case: String, p: &P| p.validate().map_err(|e| format!("the parametric sweep's case {case} is refused: {e}"));
    let set = |p: &P, name: &str, v: f64| -> Result<P, String> {
        let mut q = p.clone();
        q.set(name, v).map_err(|e| format!("the parametric sweep cannot set `{name}` = {v}: {e}"))?;
        Ok(q)
    };
    for name in PARAMETERS {
        let Some(v0) = nominal.get(name) else { continue };
        for &c in &CHANGES {
            refused(format!("{name} {:+.0}% ({name} = {})", c * 100.0, v0 * (1.0 + c)), &set(nominal, name, v0 * (1.0 + c))?)?;
        }
    }
    let (Some(l2), Some(m3)) = (nominal.get("l2"), nominal.get("m3")) else { return Ok(()) };
    for i in 0..n_grid {
        let a = if n_grid == 1 { 0.0 } else { -0.2 + 0.4 * i as f64 / (n_grid - 1) as f64 };
        for j in 0..n_grid {
            let b = if n_grid == 1 { 0.0 } else { -0.2 + 0.4 * j as f64 / (n_grid - 1) as f64 };
            let p = set(&set(nominal, "l2", l2 * (1.0 + a))?, "m3", m3 * (1.0 + b))?;
            refused(format!("l2 {:+.1}% m3 {:+.1}% (l2 = {}, m3 = {})", a * 100.0, b * 100.0, l2 * (1.0 + a), m3 * (1.0 + b)), &p)?;
        }
    }
    Ok(())
}

/// Runs the sweep with an `n × n` grid over ±20 % of l2 × m3.
///
/// # Errors
/// The first failed simulation.
pub fn run<M: Engine>(m: &M, nominal: &M::Params, k: [f64; 2], n_grid: usize, t_end: f64, progress: bool) -> Result<Sweep<M::Params>, SimError> {
    let (l2, m3) = (engine::param(nominal, "l2"), engine::param(nominal, "m3"));
    let mut cases: Vec<(String, Case<M::Params>, UMode)> = Vec::new();
    let one_at_a_time = |cases: &mut Vec<(String, Case<M::Params>, UMode)>, u_mode: UMode, tag: &str| {
        for name in PARAMETERS {
            for &c in &CHANGES {
                let v = engine::param(nominal, name) * (1.0 + c);
                cases.push((format!("sweep{tag} {name} {:+.0}%", c * 100.0), Case { params: engine::with(nominal, name, v), change_a: c, change_b: 0.0 }, u_mode));
            }
        }
    };
    one_at_a_time(&mut cases, UMode::Acceleration, "");
    let steps: Vec<f64> = (0..n_grid).map(|i| if n_grid == 1 { 0.0 } else { -0.2 + 0.4 * i as f64 / (n_grid - 1) as f64 }).collect();
    for &a in &steps {
        for &b in &steps {
            let p = engine::with(&engine::with(nominal, "l2", l2 * (1.0 + a)), "m3", m3 * (1.0 + b));
            cases.push((format!("sweep l2 {:+.1}% m3 {:+.1}%", a * 100.0, b * 100.0), Case { params: p, change_a: a, change_b: b }, UMode::Acceleration));
        }
    }
    let runs = cases.len();
    one_at_a_time(&mut cases, UMode::TrueAcceleration, " true mass");
    let pb = if progress { ProgressBar::with_draw_target(Some(cases.len() as u64), ProgressDrawTarget::stderr()) } else { ProgressBar::hidden() };
    pb.set_style(ProgressStyle::with_template("  sweep [{bar:40}] {pos}/{len} runs, {elapsed}, eta {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    let work = || -> Vec<Result<CaseResult<M::Params>, SimError>> {
        cases
            .par_iter()
            .map(|(name, case, u_mode)| {
                let spec = case_spec(m, name, case.params.clone(), nominal.clone(), k, *u_mode, t_end);
                let r = simulate(m, &spec).map(|run| CaseResult { case: case.clone(), metrics: metrics::metrics(&run) });
                pb.inc(1);
                r
            })
            .collect()
    };
    // A pool of our own: rayon's global pool may already be limited to one
    // thread in this process (symbolica, used by the derivation, sets it up
    // that way). No symbolica code runs in these threads.
    let threads = threads();
    let results = match rayon::ThreadPoolBuilder::new().num_threads(threads).thread_name(|i| format!("sweep-{i}")).build() {
        Ok(pool) => pool.install(work),
        Err(_) => work(),
    };
    pb.finish_and_clear();
    let mut results = results.into_iter().collect::<Result<Vec<_>, _>>()?.into_iter();
    let rows = |results: &mut dyn Iterator<Item = CaseResult<M::Params>>| -> Vec<OneAtATime<M::Params>> {
        PARAMETERS.iter().map(|&name| OneAtATime { parameter: name, nominal: engine::param(nominal, name), results: (&mut *results).take(CHANGES.len()).collect() }).collect()
    };
    let one_at_a_time = rows(&mut results);
    let mut grid = Vec::new();
    for _ in &steps {
        grid.push(results.by_ref().take(steps.len()).collect());
    }
    let one_at_a_time_true_mass = rows(&mut results);
    Ok(Sweep {
        one_at_a_time,
        grid_l2: steps.iter().map(|a| l2 * (1.0 + a)).collect(),
        grid_m3: steps.iter().map(|b| m3 * (1.0 + b)).collect(),
        grid,
        runs,
        one_at_a_time_true_mass,
    })
}
