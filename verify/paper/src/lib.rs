//! The paper job: reproduces the whole paper on the built-in slider-crank
//! model (`lagrangen paper`, the README's main command).
//!
//! [`run`] designs the LQR ([`control`]), runs the simulations of Figs. 4–6
//! and the stiffness comparison ([`sim`]), measures the tracking errors
//! ([`metrics`]), runs the parametric study ([`sweep`]) and writes CSV files,
//! SVG and PNG figures, `results.json`, `report.md` and `report.html`
//! ([`report`]) into the output folder. Progress goes to stderr; the caller
//! prints [`Outcome::summary`] on stdout and exits with 0 only when
//! [`Outcome::all_passed`].
//!
//! Everything runs on the generated code (`lagrangen_generated::slider_crank`);
//! the symbolic derivation only contributes its LaTeX and its A, passed in
//! through [`Options::derivation`] (so this crate does not run symbolica).

pub mod control;
pub mod metrics;
pub mod report;
pub mod sim;
pub mod sweep;

use std::f64::consts::PI;
use std::fmt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use lagrangen_generated::slider_crank::{self, Params};

use control::{Design, DigitCheck};
use metrics::{ErrorMetrics, LinearSteadyState};
use sim::{GasMode, Loop, Method, Plant, Run, RunSpec, SimError, UMode, X_EQ};

/// What the symbolic derivation contributes to the report.
#[derive(Debug, Clone, Default)]
pub struct DerivationInfo {
    /// The model's name.
    pub model: String,
    /// The derived equations in LaTeX (`lagrangen_derive::report::latex`).
    pub latex: String,
    /// A at P from the symbolic linearization (numerically), if any.
    pub a: Option<[[f64; 2]; 2]>,
    /// Wall time of the derivation.
    pub wall: Duration,
}

/// One finding of the audit of the paper (issue 5), shown in the report's
/// audit section. This job does not produce them; the audit passes them in.
#[derive(Debug, Clone)]
pub struct AuditFinding {
    /// Severity or category, e.g. `error`, `warning`, `note`.
    pub severity: String,
    /// One-line title.
    pub title: String,
    /// Details (plain text).
    pub detail: String,
}

/// Options of the paper job.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Fig. 4: apply F_g as a raw crank torque instead of the piston force.
    pub force_as_torque: bool,
    /// The derivation's contribution to the report.
    pub derivation: Option<DerivationInfo>,
    /// Audit findings (issue 5); `None` until the audit exists.
    pub audit: Option<Vec<AuditFinding>>,
    /// Points per axis of the l2 × m3 grid of the sweep.
    pub sweep_grid: usize,
    /// Show progress (stage lines and the sweep's bar) on stderr.
    pub progress: bool,
    /// The model's parameters (default: Table 1, the model file's values).
    pub params: Params,
}

impl Default for Options {
    fn default() -> Self {
        Options { out: PathBuf::from("out"), force_as_torque: false, derivation: None, audit: None, sweep_grid: 9, progress: true, params: Params::default() }
    }
}

/// One pass/fail check of the job.
#[derive(Debug, Clone)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// The measured value and the limit.
    pub detail: String,
}

/// One row of the stiffness comparison.
#[derive(Debug, Clone)]
pub struct StiffRow {
    /// How U enters.
    pub convention: String,
    /// The integrator.
    pub method: String,
    /// The run (grid samples, statistics, wall time).
    pub run: Run,
    /// max |Δθ| against the Radau run of the same convention on the grid, rad.
    pub max_dtheta: f64,
}

/// A closed-loop variant of Figs. 5 and 6, run for 30 s.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Short key, used in file names.
    pub key: &'static str,
    /// Description.
    pub label: String,
    /// The run.
    pub run: Run,
    /// Its error metrics.
    pub metrics: ErrorMetrics,
    /// For the linear variants: the exact periodic steady state of the error.
    pub exact: Option<LinearSteadyState>,
    /// max |e − e_exact| over the steady window (linear variants), rad.
    pub exact_deviation: Option<f64>,
}

/// Fig. 4 (the uncontrolled engine) in one way of applying F_g.
#[derive(Debug, Clone)]
pub struct Fig4 {
    /// How F_g enters.
    pub gas: GasMode,
    /// The run over [0, 10] s.
    pub run: Run,
    /// min θ, rad.
    pub theta_min: f64,
    /// max θ, rad.
    pub theta_max: f64,
}

/// Everything the job computed.
#[derive(Debug, Clone)]
pub struct Results {
    /// The LQR design.
    pub design: Design,
    /// The printed numbers checked digit by digit.
    pub digits: Vec<DigitCheck>,
    /// The same design on the paper's printed (rounded) A of eq. 17.
    pub design_printed_a: Design,
    /// The printed numbers against the design on the printed A.
    pub digits_printed_a: Vec<DigitCheck>,
    /// Fig. 4: the selected variant first, then the other.
    pub fig4: Vec<Fig4>,
    /// Figs. 5–6 and the extra variant, 30 s each.
    pub variants: Vec<Variant>,
    /// The stiffness comparison.
    pub stiff: Vec<StiffRow>,
    /// The parametric study.
    pub sweep: sweep::Sweep,
    /// The checks.
    pub checks: Vec<Check>,
    /// Wall time per stage.
    pub timings: Vec<(String, Duration)>,
    /// The options.
    pub options: Options,
}

/// What [`run`] returns.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The checks.
    pub checks: Vec<Check>,
    /// Every file written.
    pub files: Vec<PathBuf>,
    /// The summary table (for stdout).
    pub summary: String,
}

impl Outcome {
    /// Whether every check passed.
    pub fn all_passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }
}

/// A failure of the job. Files written before it are kept and listed.
#[derive(Debug, Clone)]
pub struct PaperError {
    /// What went wrong (for a simulation: the run, the time and the state).
    pub message: String,
    /// Files written before the failure (including a partial trajectory).
    pub files: Vec<PathBuf>,
}

impl fmt::Display for PaperError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.message)?;
        if !self.files.is_empty() {
            write!(f, " ({} files written before the failure are kept)", self.files.len())?;
        }
        Ok(())
    }
}

impl std::error::Error for PaperError {}

/// Length of the closed-loop runs, s.
pub const T_LONG: f64 = 30.0;
/// Length of Fig. 4 and of the stiffness runs, s.
pub const T_FIG: f64 = 10.0;
/// Grid spacing of the closed-loop runs, s.
pub const DT: f64 = 0.002;

struct Progress {
    on: bool,
    start: Instant,
}

impl Progress {
    fn say(&self, msg: &str) {
        if self.on {
            eprintln!("[{:7.2} s] {msg}", self.start.elapsed().as_secs_f64());
        }
    }
}

/// Runs the whole paper job into `opts.out`.
///
/// # Errors
/// [`PaperError`] when the control design fails, a simulation blows up or
/// leaves the model's domain (the message names the run, the time and the
/// state), or a file cannot be written. Files already written are kept.
pub fn run(opts: &Options) -> Result<Outcome, PaperError> {
    let mut out = report::Out::new(&opts.out).map_err(|e| PaperError { message: e, files: Vec::new() })?;
    let progress = Progress { on: opts.progress, start: Instant::now() };
    match compute(opts, &mut out, &progress) {
        Ok(results) => {
            progress.say("writing figures, CSV files and the report");
            let t = Instant::now();
            let mut results = results;
            report::write_all(&mut out, &mut results, t).map_err(|message| PaperError { message, files: out.files.clone() })?;
            progress.say(&format!("done: {} files in {}", out.files.len(), opts.out.display()));
            Ok(Outcome { checks: results.checks.clone(), files: out.files.clone(), summary: report::summary(&results) })
        }
        Err(message) => Err(PaperError { message, files: out.files.clone() }),
    }
}

/// Runs a simulation; on failure writes the partial trajectory and returns
/// the error message.
fn sim_or_save(out: &mut report::Out, spec: &RunSpec) -> Result<Run, String> {
    sim::simulate(spec).map_err(|e| save_partial(out, &e))
}

fn save_partial(out: &mut report::Out, e: &SimError) -> String {
    let file = format!("{}.partial.csv", report::file_key(&e.run));
    let p = &e.error.partial;
    let rows: Vec<Vec<f64>> = p.t.iter().zip(&p.x).map(|(t, x)| vec![*t, x[0], x[1]]).collect();
    let note = match out.csv(&file, &["t [s]", "theta [rad]", "theta_dot [rad/s]"], &rows) {
        Ok(()) => format!("; the {} samples computed before are in {}", rows.len(), out.dir.join(&file).display()),
        Err(w) => format!("; the partial trajectory could not be written: {w}"),
    };
    format!("{e}{note}")
}

fn compute(opts: &Options, out: &mut report::Out, progress: &Progress) -> Result<Results, String> {
    let nominal = opts.params;
    let mut timings = Vec::new();
    if let Some(d) = &opts.derivation {
        timings.push(("symbolic derivation (symbolica)".to_string(), d.wall));
    }
    let mut checks = Vec::new();

    // --- control design -------------------------------------------------------
    progress.say("control design: linearization at P, controllability, Riccati (CARE)");
    let t0 = Instant::now();
    let design = control::design(&nominal).map_err(|e| format!("control design failed: {e}"))?;
    let digits = control::compare_with_paper(&design);
    let design_printed_a = control::design_on(&nominal, control::paper_a()).map_err(|e| format!("control design on the printed A failed: {e}"))?;
    let digits_printed_a = control::compare_with_paper(&design_printed_a);
    timings.push(("control design".into(), t0.elapsed()));
    design_checks(&design, opts, &mut checks);

    // --- Fig. 4 --------------------------------------------------------------
    progress.say("Fig. 4: the uncontrolled engine under F_g (eq. 13)");
    let t0 = Instant::now();
    let order = if opts.force_as_torque { [GasMode::Torque, GasMode::PistonForce] } else { [GasMode::PistonForce, GasMode::Torque] };
    let mut fig4 = Vec::new();
    for gas in order {
        let key = if gas == GasMode::Torque { "fig4 force as torque" } else { "fig4 piston force" };
        let spec = RunSpec::new(key, Loop::uncontrolled(nominal, gas), [-PI / 2.0, 0.0], T_FIG, Method::Dopri5, 0.001);
        let run = sim_or_save(out, &spec)?;
        let theta_min = run.x.iter().map(|x| x[0]).fold(f64::INFINITY, f64::min);
        let theta_max = run.x.iter().map(|x| x[0]).fold(f64::NEG_INFINITY, f64::max);
        checks.push(Check {
            name: format!("Fig. 4 ({}): the integrator stepped exactly onto every switching time of F_g", gas_name(gas)),
            passed: run.hits_every_switch() && run.switching_times.len() == 6,
            detail: format!("{} switching times in (0, 10) s, all among the step ends: {}", run.switching_times.len(), run.hits_every_switch()),
        });
        fig4.push(Fig4 { gas, run, theta_min, theta_max });
    }
    timings.push(("Fig. 4 (2 runs)".into(), t0.elapsed()));

    // --- Figs. 5 and 6, 30 s -------------------------------------------------
    progress.say("Figs. 5 and 6: the closed loops, 30 s each (Radau IIA)");
    let t0 = Instant::now();
    let k = design.k;
    let specs: Vec<(&'static str, String, Loop, Option<[f64; 2]>)> = vec![
        (
            "fig5_printed",
            "Fig. 5, eq. 18 as printed (absolute coordinates, printed A and K)".into(),
            Loop::closed(Plant::PrintedLinear, control::paper_k(), UMode::Acceleration, GasMode::Off, nominal),
            Some([0.0, 0.0]),
        ),
        (
            "fig5_deviation",
            "Fig. 5, the linearization about P in deviation coordinates".into(),
            Loop::closed(Plant::LinearDeviation { a: design.a }, k, UMode::Acceleration, GasMode::Off, nominal),
            Some(X_EQ),
        ),
        (
            "fig6_nonlinear",
            "Fig. 6, the nonlinear model (generated rhs), U as angular acceleration".into(),
            Loop::closed(Plant::Nonlinear { plant: nominal }, k, UMode::Acceleration, GasMode::Off, nominal),
            None,
        ),
        (
            "fig6_nonlinear_gas",
            "Fig. 6 variant: nonlinear, with F_g (eq. 13) on the piston as well".into(),
            Loop::closed(Plant::Nonlinear { plant: nominal }, k, UMode::Acceleration, GasMode::PistonForce, nominal),
            None,
        ),
    ];
    let mut variants = Vec::new();
    for (key, label, lp, eq) in specs {
        let spec = RunSpec::new(key, lp, [0.0, 0.0], T_LONG, Method::Radau5, DT);
        let run = sim_or_save(out, &spec)?;
        let m = metrics::metrics(&run);
        let (exact, exact_deviation) = match eq {
            Some(x_eq) => {
                let a = if key == "fig5_printed" { control::paper_a() } else { design.a };
                let kk = lp.k.unwrap_or([0.0, 0.0]);
                let ss = metrics::linear_steady_state(a, kk, x_eq);
                let e = metrics::errors(&run);
                let dev = run
                    .t
                    .iter()
                    .zip(&e)
                    .filter(|(t, _)| **t >= m.steady_from)
                    .map(|(t, e)| {
                        let x = ss.at(*t);
                        (e[0] - x[0]).abs()
                    })
                    .fold(0.0, f64::max);
                (Some(ss), Some(dev))
            }
            None => (None, None),
        };
        if let Some(dev) = exact_deviation {
            checks.push(Check {
                name: format!("{label}: the simulation matches the exact periodic steady state"),
                passed: dev <= 1e-7,
                detail: format!("max |e1 − e1_exact| over the last 3 periods = {dev:.2e} rad (limit 1e-7)"),
            });
        }
        variants.push(Variant { key, label, run, metrics: m, exact, exact_deviation });
    }
    timings.push(("Figs. 5–6 (4 closed loops, 30 s)".into(), t0.elapsed()));
    let nl = &variants[2];
    checks.push(Check {
        name: "nonlinear closed loop (Fig. 6): steady error amplitude of θ below 0.01 rad".into(),
        passed: nl.metrics.steady_amp_e1 < 0.01,
        detail: format!("half peak-to-peak of e1 over the last 3 periods = {:.3e} rad", nl.metrics.steady_amp_e1),
    });
    checks.push(convention_check(&nominal));

    // --- stiffness comparison ------------------------------------------------
    progress.say("stiffness comparison: explicit DOPRI5/DOP853 vs Radau IIA (U as torque takes tens of millions of RHS)");
    let t0 = Instant::now();
    let stiff = stiffness(out, &nominal, k, &mut checks, progress)?;
    timings.push(("stiffness comparison".into(), t0.elapsed()));

    // --- sweep ---------------------------------------------------------------
    let n_runs = sweep::PARAMETERS.len() * sweep::CHANGES.len() + opts.sweep_grid * opts.sweep_grid;
    progress.say(&format!("parametric sweep: {n_runs} nonlinear closed loops of 30 s on {} threads", sweep::threads()));
    let t0 = Instant::now();
    let sw = sweep::run(nominal, k, opts.sweep_grid, T_LONG, opts.progress).map_err(|e| save_partial(out, &e))?;
    timings.push((format!("parametric sweep ({} runs, parallel)", sw.runs), t0.elapsed()));
    let finite = sw.one_at_a_time.iter().flat_map(|r| &r.results).chain(sw.grid.iter().flatten()).all(|c| c.metrics.steady_amp_e1.is_finite());
    checks.push(Check { name: "parametric sweep: every case ran and has a finite steady error".into(), passed: finite, detail: format!("{} runs", sw.runs) });

    Ok(Results { design, digits, design_printed_a, digits_printed_a, fig4, variants, stiff, sweep: sw, checks, timings, options: opts.clone() })
}

fn gas_name(g: GasMode) -> &'static str {
    match g {
        GasMode::Off => "no air force",
        GasMode::PistonForce => "F_g on the piston",
        GasMode::Torque => "F_g as a raw torque",
    }
}

fn design_checks(d: &Design, opts: &Options, checks: &mut Vec<Check>) {
    let pa = control::paper_a();
    let pk = control::paper_k();
    let da = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (d.a[i][j] - pa[i][j]).abs()).fold(0.0, f64::max);
    let dk = (0..2).map(|j| ((d.k[j] - pk[j]) / pk[j]).abs()).fold(0.0, f64::max);
    checks.push(Check { name: "controllability: rank [B, AB] = 2".into(), passed: d.controllability_rank == 2, detail: format!("rank {}", d.controllability_rank) });
    checks.push(Check {
        name: "Riccati equation (eq. 16): relative residual ≤ 1e-10".into(),
        passed: d.lqr.relative_residual <= 1e-10,
        detail: format!("{:.2e}", d.lqr.relative_residual),
    });
    checks.push(Check {
        name: "closed loop A − BK is stable".into(),
        passed: d.lqr.closed_loop_poles.iter().all(|p| p.re < 0.0),
        detail: d.lqr.closed_loop_poles.iter().map(|p| format!("{:.6}", p.re)).collect::<Vec<_>>().join(", "),
    });
    checks.push(Check { name: "A within 1e-4 of eq. 17".into(), passed: da <= 1e-4, detail: format!("max |ΔA| = {da:.2e}") });
    checks.push(Check { name: "K within a relative 1e-4 of eq. 23".into(), passed: dk <= 1e-4, detail: format!("max |ΔK/K| = {dk:.2e}") });
    if let Some(a) = opts.derivation.as_ref().and_then(|d| d.a) {
        let dd = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (d.a[i][j] - a[i][j]).abs()).fold(0.0, f64::max);
        checks.push(Check {
            name: "A of the symbolic derivation equals the generated closed form".into(),
            passed: dd <= 1e-12 * 40.0,
            detail: format!("max |ΔA| = {dd:.2e}"),
        });
    }
}

/// The paper's convention: θ̈ = f + U is the torque τ_u = M(θ)·U.
fn convention_check(p: &Params) -> Check {
    let mut worst: f64 = 0.0;
    for i in 0..64 {
        let th = -PI + 2.0 * PI * i as f64 / 64.0;
        let om = (i as f64 * 0.37).sin() * 3.0;
        let u = 100.0 * (i as f64 * 0.71).cos();
        let m = slider_crank::mass_matrix(&[th], p)[0][0];
        let a = slider_crank::rhs(&[th, om], &[m * u, 0.0], p)[1];
        let b = slider_crank::rhs(&[th, om], &[0.0, 0.0], p)[1] + u;
        worst = worst.max((a - b).abs() / b.abs().max(1.0));
    }
    Check {
        name: "U as angular acceleration: rhs(x, [M(θ)·U, 0]) = rhs(x, 0) + U".into(),
        passed: worst <= 1e-12,
        detail: format!("max relative difference over 64 states = {worst:.1e}"),
    }
}

fn stiffness(out: &mut report::Out, nominal: &Params, k: [f64; 2], checks: &mut Vec<Check>, progress: &Progress) -> Result<Vec<StiffRow>, String> {
    let mut rows = Vec::new();
    for (conv, u_mode) in [("U as angular acceleration (paper)", UMode::Acceleration), ("U as raw torque τ_u = U", UMode::Torque)] {
        let lp = Loop::closed(Plant::Nonlinear { plant: *nominal }, k, u_mode, GasMode::Off, *nominal);
        let methods: &[Method] = if u_mode == UMode::Acceleration { &[Method::Radau5, Method::Dopri5, Method::Dop853] } else { &[Method::Radau5, Method::Dopri5] };
        let mut reference: Option<Run> = None;
        for &m in methods {
            progress.say(&format!("  {conv}: {}", m.name()));
            let name = format!("stiff {} {}", if u_mode == UMode::Torque { "torque" } else { "accel" }, m.name().split(' ').next().unwrap_or(""));
            let spec = RunSpec::new(&name, lp, [0.0, 0.0], T_FIG, m, 0.01);
            let run = sim_or_save(out, &spec)?;
            let max_dtheta = match &reference {
                None => 0.0,
                Some(r) => r.x.iter().zip(&run.x).map(|(a, b)| (a[0] - b[0]).abs()).fold(0.0, f64::max),
            };
            if reference.is_some() {
                checks.push(Check {
                    name: format!("{conv}: {} agrees with Radau IIA", m.name()),
                    passed: max_dtheta <= 1e-6,
                    detail: format!("max |Δθ| on a 0.01 s grid over [0, 10] s = {max_dtheta:.2e} rad (limit 1e-6)"),
                });
            }
            rows.push(StiffRow { convention: conv.to_string(), method: m.name().to_string(), run: run.clone(), max_dtheta });
            if reference.is_none() {
                reference = Some(run);
            }
        }
        if u_mode == UMode::Acceleration {
            // The controller sampled at 10 kHz (zero-order hold), fixed-step RK4.
            let h = 1e-4;
            progress.say(&format!("  {conv}: RK4, controller sampled at {:.0} kHz", 1e-3 / h));
            let run = sim::simulate_sampled("stiff accel rk4 sampled", lp, [0.0, 0.0], T_FIG, h).map_err(|e| save_partial(out, &e))?;
            let r = reference.as_ref().expect("Radau ran first");
            // Compare at the reference grid (every 100th sample).
            let max_dtheta = r
                .t
                .iter()
                .zip(&r.x)
                .map(|(t, a)| {
                    let i = (t / h).round() as usize;
                    (a[0] - run.x[i.min(run.x.len() - 1)][0]).abs()
                })
                .fold(0.0, f64::max);
            rows.push(StiffRow { convention: conv.to_string(), method: format!("RK4, fixed h = {h} s, controller sampled (ZOH) at 10 kHz"), run, max_dtheta });
        }
    }
    Ok(rows)
}
