//! The parametric error study: the gains stay those designed at the nominal
//! parameters (and so does the controller's conversion of U into a torque,
//! τ_u = M_nominal(θ)·U), while the plant's m2, m3, m4, l2, l3 and b are
//! changed by ±10 % and ±20 %, one at a time, and over a 2-D grid of l2 × m3.
//! Each case is the nonlinear closed loop of Fig. 6 run for 30 s; its steady
//! error is measured over the last 3 reference periods. The cases run in
//! parallel (rayon) with a progress bar on stderr (indicatif).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lagrangen_generated::slider_crank::Params;
use rayon::prelude::*;

use super::metrics::{self, ErrorMetrics};
use super::sim::{GasMode, Loop, Method, Plant, RunSpec, SimError, UMode, simulate};

/// The parameters varied one at a time.
pub const PARAMETERS: [&str; 6] = ["m2", "m3", "m4", "l2", "l3", "b"];
/// The relative changes of the one-at-a-time study.
pub const CHANGES: [f64; 5] = [-0.2, -0.1, 0.0, 0.1, 0.2];

/// One case of the sweep.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// The plant's parameters.
    pub params: Params,
    /// Relative change of the first varied parameter (0 for nominal).
    pub change_a: f64,
    /// Relative change of the second (grid) parameter.
    pub change_b: f64,
}

/// The result of one case.
#[derive(Debug, Clone, Copy)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Its metrics.
    pub metrics: ErrorMetrics,
}

/// One row of the one-at-a-time table.
#[derive(Debug, Clone)]
pub struct OneAtATime {
    /// Parameter name.
    pub parameter: &'static str,
    /// Nominal value (SI).
    pub nominal: f64,
    /// One result per entry of [`CHANGES`].
    pub results: Vec<CaseResult>,
}

/// The whole sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// One row per parameter of [`PARAMETERS`].
    pub one_at_a_time: Vec<OneAtATime>,
    /// The l2 grid (m).
    pub grid_l2: Vec<f64>,
    /// The m3 grid (kg).
    pub grid_m3: Vec<f64>,
    /// `grid[i][j]` at (l2[i], m3[j]).
    pub grid: Vec<Vec<CaseResult>>,
    /// Number of simulations.
    pub runs: usize,
}

/// Reads parameter `name` of `p`.
pub fn get(p: &Params, name: &str) -> f64 {
    match name {
        "m2" => p.m2,
        "m3" => p.m3,
        "m4" => p.m4,
        "l2" => p.l2,
        "l3" => p.l3,
        "b" => p.b,
        "g" => p.g,
        _ => panic!("unknown parameter {name}"),
    }
}

/// `p` with parameter `name` set to `v`.
pub fn with(p: &Params, name: &str, v: f64) -> Params {
    let mut q = *p;
    match name {
        "m2" => q.m2 = v,
        "m3" => q.m3 = v,
        "m4" => q.m4 = v,
        "l2" => q.l2 = v,
        "l3" => q.l3 = v,
        "b" => q.b = v,
        "g" => q.g = v,
        _ => panic!("unknown parameter {name}"),
    }
    q
}

/// The run of one case: the nonlinear loop of Fig. 6 at the plant `params`
/// with the nominal gain `k` and nominal controller, 30 s from (0, 0).
pub fn case_spec(name: &str, params: Params, nominal: Params, k: [f64; 2], t_end: f64) -> RunSpec {
    let lp = Loop::closed(Plant::Nonlinear { plant: params }, k, UMode::Acceleration, GasMode::Off, nominal);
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

/// Runs the sweep with an `n × n` grid over ±20 % of l2 × m3.
///
/// # Errors
/// The first failed simulation.
pub fn run(nominal: Params, k: [f64; 2], n_grid: usize, t_end: f64, progress: bool) -> Result<Sweep, SimError> {
    let mut cases: Vec<(String, Case)> = Vec::new();
    for name in PARAMETERS {
        for &c in &CHANGES {
            let v = get(&nominal, name) * (1.0 + c);
            cases.push((format!("sweep {name} {:+.0}%", c * 100.0), Case { params: with(&nominal, name, v), change_a: c, change_b: 0.0 }));
        }
    }
    let steps: Vec<f64> = (0..n_grid).map(|i| if n_grid == 1 { 0.0 } else { -0.2 + 0.4 * i as f64 / (n_grid - 1) as f64 }).collect();
    for &a in &steps {
        for &b in &steps {
            let p = with(&with(&nominal, "l2", nominal.l2 * (1.0 + a)), "m3", nominal.m3 * (1.0 + b));
            cases.push((format!("sweep l2 {:+.1}% m3 {:+.1}%", a * 100.0, b * 100.0), Case { params: p, change_a: a, change_b: b }));
        }
    }
    let pb = if progress { ProgressBar::with_draw_target(Some(cases.len() as u64), ProgressDrawTarget::stderr()) } else { ProgressBar::hidden() };
    pb.set_style(ProgressStyle::with_template("  sweep [{bar:40}] {pos}/{len} runs, {elapsed}, eta {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    let work = || -> Vec<Result<CaseResult, SimError>> {
        cases
            .par_iter()
            .map(|(name, case)| {
                let r = simulate(&case_spec(name, case.params, nominal, k, t_end)).map(|run| CaseResult { case: *case, metrics: metrics::metrics(&run) });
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
    let mut one_at_a_time = Vec::new();
    for name in PARAMETERS {
        one_at_a_time.push(OneAtATime { parameter: name, nominal: get(&nominal, name), results: results.by_ref().take(CHANGES.len()).collect() });
    }
    let mut grid = Vec::new();
    for _ in &steps {
        grid.push(results.by_ref().take(steps.len()).collect());
    }
    Ok(Sweep {
        one_at_a_time,
        grid_l2: steps.iter().map(|a| nominal.l2 * (1.0 + a)).collect(),
        grid_m3: steps.iter().map(|b| nominal.m3 * (1.0 + b)).collect(),
        grid,
        runs: cases.len(),
    })
}
