//! The paper job: reproduces the whole paper on the built-in slider-crank
//! model (`lagrangen paper`, the README's main command), or runs the same
//! study on another slider-crank geometry or model file
//! (`lagrangen paper --model FILE --set NAME=VALUE`).
//!
//! [`run`] designs the LQR ([`control`]), runs the simulations of Figs. 4–6
//! and the stiffness comparison ([`sim`]), measures the tracking errors
//! ([`metrics`]), runs the parametric study ([`sweep`]) and writes CSV files,
//! SVG and PNG figures, `results.json`, `report.md` and `report.html`
//! ([`report`]) into the output folder. Progress goes to stderr; the caller
//! prints [`Outcome::summary`] on stdout and exits with 0 only when
//! [`Outcome::all_passed`].
//!
//! Everything runs on an [`Engine`]: any slider-crank behind the generated
//! `Mechanism` trait, the generated `lagrangen_generated::slider_crank` for
//! the built-in model or a run-time model of another file. The symbolic
//! derivation only contributes its LaTeX and its A, passed in through
//! [`Options::derivation`] (so this crate does not run symbolica).
//!
//! Where the parameters are Table 1's, the design is checked against the
//! paper's printed A, P and K. At another geometry those comparisons become
//! side-by-side rows ([`Results::comparisons`]), not checks, and the report
//! names the geometry.

pub mod control;
pub mod controllers;
pub mod engine;
pub mod metrics;
pub mod report;
pub mod signals;
pub mod sim;
pub mod sweep;

use std::f64::consts::PI;
use std::fmt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use lagrangen_runtime::{Kind, Mechanism, Parameters};

use control::{Design, DigitCheck};
pub use engine::Engine;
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

/// The audit of the paper by root cause (issues 5, 32), as the report
/// shows it: the counts for a summary box (N errata, k of them change a
/// published result, C consequences), the one-line verdict, the errata
/// worst first and the notes. This job does not produce it; the audit
/// passes it in.
#[derive(Debug, Clone, Default)]
pub struct AuditSummary {
    /// `16 errata, 2 of which change a published result; 12 consequences; …`.
    pub verdict: String,
    /// N: errata.
    pub errata: usize,
    /// k: errata that change a published result.
    pub changing: usize,
    /// C: consequences listed under the errata.
    pub consequences: usize,
    /// The errata, worst first.
    pub list: Vec<AuditErratum>,
    /// What is not an erratum: model inconsistencies between sections,
    /// approximations, stated conventions.
    pub notes: Vec<AuditNote>,
}

/// One erratum of the audit.
#[derive(Debug, Clone, Default)]
pub struct AuditErratum {
    /// 1-based, worst first.
    pub number: usize,
    /// `changes a published result`, `inconsistency between equations`, `typo …`.
    pub severity: String,
    /// Whether it changes a published result.
    pub changes_result: bool,
    /// `eq. 9, inertia.m4, term 3`.
    pub location: String,
    /// What is wrong.
    pub kind: String,
    /// The printed text.
    pub printed: String,
    /// The corrected text.
    pub corrected: String,
    /// The evidence, one line each (`units: …`, `derivation: …`).
    pub evidence: Vec<String>,
    /// What it does at the paper's values.
    pub effect: String,
    /// The later equations and numbers it breaks.
    pub consequences: Vec<AuditNote>,
}

/// A line of the audit with its details: a consequence or a note.
#[derive(Debug, Clone, Default)]
pub struct AuditNote {
    /// For a note: `model inconsistency between sections`, `approximation`,
    /// `convention`; empty for a consequence.
    pub category: String,
    /// `eq. 12, M.m4, term 3: extra factor 1/beta`.
    pub title: String,
    /// Details (plain text).
    pub detail: String,
}

/// Options of the paper job, for an engine with parameters `P`.
#[derive(Debug, Clone)]
pub struct Options<P> {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Fig. 4: apply F_g as a raw crank torque instead of the piston force.
    pub force_as_torque: bool,
    /// The derivation's contribution to the report.
    pub derivation: Option<DerivationInfo>,
    /// The audit by root cause; `None` when it has not run.
    pub audit: Option<AuditSummary>,
    /// Points per axis of the l2 × m3 grid of the sweep.
    pub sweep_grid: usize,
    /// Show progress (stage lines and the sweep's bar) on stderr.
    pub progress: bool,
    /// The model's parameters (default: the model file's values; Table 1
    /// for the built-in model).
    pub params: P,
}

impl<P: Default> Default for Options<P> {
    fn default() -> Self {
        Options::new(PathBuf::from("out"), P::default())
    }
}

impl<P> Options<P> {
    /// The defaults (9 × 9 sweep grid, progress on) with these parameters.
    pub fn new(out: PathBuf, params: P) -> Self {
        Options { out, force_as_torque: false, derivation: None, audit: None, sweep_grid: 9, progress: true, params }
    }
}

/// A number of the paper set beside the one computed at another geometry:
/// shown in the report, never a check.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What is compared, e.g. `A21 (eq. 17), 1/s²`.
    pub name: String,
    /// The paper's value (at Table 1).
    pub paper: f64,
    /// The value at this geometry.
    pub computed: f64,
}

/// A parameter of the geometry the study ran at.
#[derive(Debug, Clone)]
pub struct GeometryParam {
    /// Name.
    pub name: String,
    /// Value, SI.
    pub value: f64,
    /// Unit.
    pub unit: String,
    /// Table 1's value, if Table 1 has this parameter.
    pub table1: Option<f64>,
}

/// The geometry the study ran at.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The model's name.
    pub model: String,
    /// Whether every parameter is Table 1's (then the printed numbers are checks).
    pub table1: bool,
    /// Every parameter of the model.
    pub params: Vec<GeometryParam>,
}

impl Geometry {
    /// The geometry of `m` at `p`.
    pub fn of<M: Mechanism>(m: &M, p: &M::Params) -> Geometry {
        let params = (0..m.count(Kind::Parameter))
            .filter_map(|i| m.variable(Kind::Parameter, i))
            .map(|v| GeometryParam {
                name: v.name.to_string(),
                value: p.get(v.name).unwrap_or(f64::NAN),
                unit: v.unit.to_string(),
                table1: control::printed::TABLE1.iter().find(|(n, _)| *n == v.name).map(|&(_, x)| x),
            })
            .collect();
        Geometry { model: m.name().to_string(), table1: control::is_table1(p), params }
    }

    /// One line: `model slider_crank, l2 = 0.05 m (Table 1: 0.04), …`.
    pub fn describe(&self) -> String {
        let ps: Vec<String> = self
            .params
            .iter()
            .map(|g| match g.table1 {
                Some(t) if t != g.value => format!("{} = {} {} (Table 1: {t})", g.name, g.value, g.unit),
                _ => format!("{} = {} {}", g.name, g.value, g.unit),
            })
            .collect();
        let which = if self.table1 { "Table 1" } else { "not Table 1" };
        format!("model `{}`, {which}: {}", self.model, ps.join(", "))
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
pub struct StiffRow<P> {
    /// How U enters.
    pub convention: String,
    /// The integrator.
    pub method: String,
    /// The run (grid samples, statistics, wall time).
    pub run: Run<P>,
    /// max |Δθ| against the Radau run of the same convention on the grid, rad.
    pub max_dtheta: f64,
}

/// A closed-loop variant of Figs. 5 and 6, run for 30 s.
#[derive(Debug, Clone)]
pub struct Variant<P> {
    /// Short key, used in file names.
    pub key: &'static str,
    /// Description.
    pub label: String,
    /// The run.
    pub run: Run<P>,
    /// Its error metrics.
    pub metrics: ErrorMetrics,
    /// For the linear variants: the exact periodic steady state of the error.
    pub exact: Option<LinearSteadyState>,
    /// max |e − e_exact| over the steady window (linear variants), rad.
    pub exact_deviation: Option<f64>,
    /// U, τ_u and the model's outputs along the run.
    pub signals: signals::Signals,
}

/// Fig. 4 (the uncontrolled engine) in one way of applying F_g.
#[derive(Debug, Clone)]
pub struct Fig4<P> {
    /// How F_g enters.
    pub gas: GasMode,
    /// Its direction: +1 towards the crank (the model's `f_g`), −1 away.
    pub sign: f64,
    /// The run over [0, 10] s.
    pub run: Run<P>,
    /// The torque on the crank of F_g's peak (0.056) at P, N·m.
    pub torque: f64,
    /// Gravity's stiffness at P, −M(P)·A₂₁, N·m/rad.
    pub stiffness: f64,
    /// min θ, rad.
    pub theta_min: f64,
    /// max θ, rad.
    pub theta_max: f64,
}

/// Everything the job computed.
#[derive(Debug, Clone)]
pub struct Results<P> {
    /// The geometry the study ran at.
    pub geometry: Geometry,
    /// The paper's printed numbers beside this geometry's, when it is not
    /// Table 1 (empty at Table 1, where they are checks).
    pub comparisons: Vec<Comparison>,
    /// The LQR design.
    pub design: Design<P>,
    /// The printed numbers checked digit by digit.
    pub digits: Vec<DigitCheck>,
    /// The same design on the paper's printed (rounded) A of eq. 17.
    pub design_printed_a: Design<P>,
    /// The printed numbers against the design on the printed A.
    pub digits_printed_a: Vec<DigitCheck>,
    /// Fig. 4: the selected variant first, then the other.
    pub fig4: Vec<Fig4<P>>,
    /// Figs. 5–6 and the extra variant, 30 s each.
    pub variants: Vec<Variant<P>>,
    /// The stiffness comparison.
    pub stiff: Vec<StiffRow<P>>,
    /// The parametric study.
    pub sweep: sweep::Sweep<P>,
    /// Beyond the paper: its LQR, feedforward + LQR and gain-scheduled LQR
    /// on Fig. 6's task ([`controllers`]).
    pub controllers: controllers::Comparison,
    /// The checks.
    pub checks: Vec<Check>,
    /// Wall time per stage.
    pub timings: Vec<(String, Duration)>,
    /// The options.
    pub options: Options<P>,
}

impl<P> Results<P> {
    /// The closed loop with this key (`fig5_printed`, `fig6_nonlinear`, …).
    ///
    /// # Panics
    /// When no loop has that key: every key the report asks for is run.
    pub fn variant(&self, key: &str) -> &Variant<P> {
        self.variants.iter().find(|v| v.key == key).unwrap_or_else(|| panic!("the closed loop `{key}` ran"))
    }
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

/// Runs the whole paper job on `engine` into `opts.out`.
///
/// # Errors
/// [`PaperError`] when the engine is not a slider-crank as the study needs
/// ([`engine::check`]), the control design fails, a simulation blows up or
/// leaves the model's domain (the message names the run, the time and the
/// state), or a file cannot be written. Files already written are kept.
pub fn run<M: Engine>(engine: &M, opts: &Options<M::Params>) -> Result<Outcome, PaperError> {
    engine::check(engine).map_err(|e| PaperError { message: e.to_string(), files: Vec::new() })?;
    let mut out = report::Out::new(&opts.out).map_err(|e| PaperError { message: e.to_string(), files: Vec::new() })?;
    let progress = Progress { on: opts.progress, start: Instant::now() };
    match compute(engine, opts, &mut out, &progress) {
        Ok(results) => {
            progress.say("writing figures, CSV files and the report");
            let t = Instant::now();
            let mut results = results;
            report::write_all(engine, &mut out, &mut results, t).map_err(|e| PaperError { message: e.to_string(), files: out.files.clone() })?;
            progress.say(&format!("done: {} files in {}", out.files.len(), opts.out.display()));
            Ok(Outcome { checks: results.checks.clone(), files: out.files.clone(), summary: report::summary(&results) })
        }
        Err(message) => Err(PaperError { message, files: out.files.clone() }),
    }
}

/// Runs a simulation; on failure writes the partial trajectory and returns
/// the error message.
fn sim_or_save<M: Mechanism>(m: &M, out: &mut report::Out, spec: &RunSpec<M::Params>) -> Result<Run<M::Params>, String> {
    sim::simulate(m, spec).map_err(|e| save_partial(out, &e))
}

fn save_partial(out: &mut report::Out, e: &SimError) -> String {
    let file = format!("{}.partial.csv", report::file_key(&e.run));
    let p = &e.error.partial;
    let mut table = lagrangen_report::Table::new([("t", "s"), ("theta", "rad"), ("theta_dot", "rad/s")]);
    for (t, x) in p.t.iter().zip(&p.x) {
        table.push_numbers([*t, x[0], x[1]]);
    }
    let note = match out.csv(&file, &table) {
        Ok(()) => format!("; the {} samples computed before are in {}", table.rows().len(), out.dir.join(&file).display()),
        Err(w) => format!("; the partial trajectory could not be written: {w}"),
    };
    format!("{e}{note}")
}

fn compute<M: Engine>(m: &M, opts: &Options<M::Params>, out: &mut report::Out, progress: &Progress) -> Result<Results<M::Params>, String> {
    let nominal = &opts.params;
    let geometry = Geometry::of(m, nominal);
    let mut timings = Vec::new();
    if let Some(d) = &opts.derivation {
        timings.push(("symbolic derivation (symbolica)".to_string(), d.wall));
    }
    let mut checks = Vec::new();

    // --- control design -------------------------------------------------------
    progress.say("control design: linearization at P, controllability, Riccati (CARE)");
    let t0 = Instant::now();
    let design = control::design(m, nominal).map_err(|e| format!("control design failed: {e}"))?;
    let digits = control::compare_with_paper(&design);
    let design_printed_a = control::design_on(m, nominal, control::paper_a()).map_err(|e| format!("control design on the printed A failed: {e}"))?;
    let digits_printed_a = control::compare_with_paper(&design_printed_a);
    timings.push(("control design".into(), t0.elapsed()));
    let mut comparisons = Vec::new();
    design_checks(&design, opts, geometry.table1, &mut checks, &mut comparisons);

    // --- Fig. 4 --------------------------------------------------------------
    progress.say("Fig. 4: the uncontrolled engine under F_g (eq. 13)");
    let t0 = Instant::now();
    let order = if opts.force_as_torque { [GasMode::Torque, GasMode::PistonForce] } else { [GasMode::PistonForce, GasMode::Torque] };
    let mut fig4 = Vec::new();
    // The paper does not fix the direction of F_g (eqs. 11, 13): the piston
    // force is also run away from the crank, after the two readings.
    let runs = order.into_iter().map(|g| (g, 1.0)).chain([(GasMode::PistonForce, -1.0)]);
    for (gas, sign) in runs {
        let key = match (gas, sign < 0.0) {
            (GasMode::Torque, _) => "fig4 force as torque",
            (_, false) => "fig4 piston force",
            (_, true) => "fig4 piston force reversed",
        };
        let lp = Loop { gas_sign: sign, ..Loop::uncontrolled(m, nominal.clone(), gas) };
        let spec = RunSpec::new(key, lp, [-PI / 2.0, 0.0], T_FIG, Method::Dopri5, 0.001);
        let run = sim_or_save(m, out, &spec)?;
        let theta_min = run.x.iter().map(|x| x[0]).fold(f64::INFINITY, f64::min);
        let theta_max = run.x.iter().map(|x| x[0]).fold(f64::NEG_INFINITY, f64::max);
        if sign > 0.0 {
            checks.push(Check {
                name: format!("Fig. 4 ({}): the integrator stepped exactly onto every switching time of F_g", gas_name(gas)),
                passed: run.hits_every_switch() && run.switching_times.len() == 6,
                detail: format!("{} switching times in (0, 10) s, all among the step ends: {}", run.switching_times.len(), run.hits_every_switch()),
            });
        }
        let (torque, stiffness) = fig4_mechanism(m, nominal, gas, sign);
        fig4.push(Fig4 { gas, sign, run, theta_min, theta_max, torque, stiffness });
    }
    timings.push(("Fig. 4 (3 runs)".into(), t0.elapsed()));

    // --- Figs. 5 and 6, 30 s -------------------------------------------------
    progress.say("Figs. 5 and 6: the closed loops, 30 s each (Radau IIA)");
    let t0 = Instant::now();
    let variants = closed_loops(m, &design, nominal, out, &mut checks)?;
    let k = design.k;
    timings.push(("Figs. 5–6 (6 closed loops, 30 s)".into(), t0.elapsed()));
    let nl = &variants[2];
    if geometry.table1 {
        checks.push(Check {
            name: "nonlinear closed loop (Fig. 6): steady error amplitude of θ below 0.01 rad".into(),
            passed: nl.metrics.steady_amp_e1 < 0.01,
            detail: format!("half peak-to-peak of e1 over the last 3 periods = {:.3e} rad", nl.metrics.steady_amp_e1),
        });
    } else {
        comparisons.push(Comparison { name: "Fig. 6: steady amplitude (half peak-to-peak) of e1, rad; the paper's figure stays below".into(), paper: 0.01, computed: nl.metrics.steady_amp_e1 });
    }
    checks.push(convention_check(m, nominal));

    // --- stiffness comparison ------------------------------------------------
    progress.say("stiffness comparison: explicit DOPRI5/DOP853 vs Radau IIA (U as torque takes tens of millions of RHS)");
    let t0 = Instant::now();
    let stiff = stiffness(m, out, nominal, k, &mut checks, progress)?;
    timings.push(("stiffness comparison".into(), t0.elapsed()));

    // --- sweep ---------------------------------------------------------------
    let n_runs = 2 * sweep::PARAMETERS.len() * sweep::CHANGES.len() + opts.sweep_grid * opts.sweep_grid;
    progress.say(&format!("parametric sweep: {n_runs} nonlinear closed loops of 30 s on {} threads", sweep::threads()));
    let t0 = Instant::now();
    let sw = sweep::run(m, nominal, k, opts.sweep_grid, T_LONG, opts.progress).map_err(|e| save_partial(out, &e))?;
    timings.push((format!("parametric sweep ({} runs, parallel)", sw.runs), t0.elapsed()));
    let finite = sw.one_at_a_time.iter().flat_map(|r| &r.results).chain(sw.grid.iter().flatten()).all(|c| c.metrics.steady_amp_e1.is_finite());
    checks.push(Check { name: "parametric sweep: every case ran and has a finite steady error".into(), passed: finite, detail: format!("{} runs", sw.runs) });

    let t0 = Instant::now();
    let ctl = controllers::compare(m, nominal, k, CONTROLLER_PLANTS, CONTROLLER_SEED).map_err(|e| format!("controller comparison: {e}"))?;
    timings.push((format!("controller comparison (3 laws, {CONTROLLER_PLANTS} Monte Carlo plants)"), t0.elapsed()));
    Ok(Results { geometry, comparisons, design, digits, design_printed_a, digits_printed_a, fig4, variants, stiff, sweep: sw, controllers: ctl, checks, timings, options: opts.clone() })
}

/// Monte Carlo plants of the controller comparison (±10 % on every parameter).
pub const CONTROLLER_PLANTS: usize = 50;
/// Their seed.
pub const CONTROLLER_SEED: u64 = 2026;

/// A closed loop of Figs. 5–6: key, label, the loop, and for a linear loop
/// the equilibrium its exact periodic steady state is about.
struct LoopSpec<P>(&'static str, String, Loop<P>, Option<[f64; 2]>);

/// Figs. 5 and 6 and their variants, 30 s each, with the checks of the
/// linear loops against their exact periodic steady state.
fn closed_loops<M: Mechanism>(m: &M, design: &Design<M::Params>, nominal: &M::Params, out: &mut report::Out, checks: &mut Vec<Check>) -> Result<Vec<Variant<M::Params>>, String> {
    let k = design.k;
    let closed = |plant, k, gas| Loop::closed(m, plant, k, UMode::Acceleration, gas, nominal.clone());
    let nonlinear = || Plant::Nonlinear { plant: nominal.clone() };
    let specs: Vec<LoopSpec<M::Params>> = vec![
        LoopSpec(
            "fig5_printed",
            "Fig. 5, eq. 18 as printed (absolute coordinates, printed A and K)".into(),
            closed(Plant::PrintedLinear, control::paper_k(), GasMode::Off),
            Some([0.0, 0.0]),
        ),
        LoopSpec(
            "fig5_deviation",
            "Fig. 5, the linearization about P in deviation coordinates".into(),
            closed(Plant::LinearDeviation { a: design.a }, k, GasMode::Off),
            Some(X_EQ),
        ),
        LoopSpec(
            "fig6_nonlinear",
            "Fig. 6, the nonlinear model (generated rhs), U as angular acceleration".into(),
            closed(nonlinear(), k, GasMode::Off),
            None,
        ),
        LoopSpec(
            "fig6_nonlinear_gas",
            "Fig. 6 variant: nonlinear, with F_g (eq. 13) on the piston as well".into(),
            closed(nonlinear(), k, GasMode::PistonForce),
            None,
        ),
        LoopSpec(
            "fig5_deviation_gas",
            "Fig. 5 variant: the linearization about P, with F_g (eq. 13) on the piston (B_f·F_g), as the paper's caption says".into(),
            closed(Plant::LinearDeviation { a: design.a }, k, GasMode::PistonForce),
            None,
        ),
        LoopSpec(
            "fig6_torque",
            "Fig. 6 variant: nonlinear, U applied as a raw crank torque τ_u = U (N·m)".into(),
            Loop::closed(m, nonlinear(), k, UMode::Torque, GasMode::Off, nominal.clone()),
            None,
        ),
    ];
    let mut variants = Vec::new();
    let model = m;
    for LoopSpec(key, label, lp, eq) in specs {
        let kk = lp.k.unwrap_or([0.0, 0.0]);
        let spec = RunSpec::new(key, lp, [0.0, 0.0], T_LONG, Method::Radau5, DT);
        let run = sim_or_save(m, out, &spec)?;
        let m = metrics::metrics(&run);
        let (exact, exact_deviation) = match eq {
            Some(x_eq) => {
                let a = if key == "fig5_printed" { control::paper_a() } else { design.a };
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
        let signals = signals::of(model, nominal, &run);
        variants.push(Variant { key, label, run, metrics: m, exact, exact_deviation, signals });
    }
    Ok(variants)
}

/// What explains Fig. 4: the torque on the crank of F_g's peak (0.056, in
/// the reading `gas`, direction `sign`) at P, M(P)·Δθ̈ in N·m, and gravity's
/// stiffness there, −M(P)·A₂₁ in N·m/rad.
fn fig4_mechanism<M: Mechanism>(m: &M, p: &M::Params, gas: GasMode, sign: f64) -> (f64, f64) {
    let x = [X_EQ[0], X_EQ[1]];
    let peak = sign * 2.0 * lagrangen_numerics::signal::PAPER_GAS_FORCE_HALF;
    let u = match gas {
        GasMode::Off => [0.0, 0.0],
        GasMode::PistonForce => [0.0, peak],
        GasMode::Torque => [peak, 0.0],
    };
    let mp = engine::mass(m, x[0], p);
    let torque = mp * (engine::rhs(m, &x, u, p)[1] - engine::rhs(m, &x, [0.0, 0.0], p)[1]);
    let (a, _) = engine::linearize_p(m, p);
    (torque, -mp * a[1][0])
}

fn gas_name(g: GasMode) -> &'static str {
    match g {
        GasMode::Off => "no air force",
        GasMode::PistonForce => "F_g on the piston",
        GasMode::Torque => "F_g as a raw torque",
    }
}

/// The design's checks; the comparisons with eqs. 17 and 23 are checks at
/// Table 1 and side-by-side rows at another geometry.
fn design_checks<P>(d: &Design<P>, opts: &Options<P>, table1: bool, checks: &mut Vec<Check>, comparisons: &mut Vec<Comparison>) {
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
    if table1 {
        checks.push(Check { name: "A within 1e-4 of eq. 17".into(), passed: da <= 1e-4, detail: format!("max |ΔA| = {da:.2e}") });
        checks.push(Check { name: "K within a relative 1e-4 of eq. 23".into(), passed: dk <= 1e-4, detail: format!("max |ΔK/K| = {dk:.2e}") });
    } else {
        let pp = control::paper_p();
        for (name, paper, computed) in [
            ("A21 (eq. 17), 1/s²", pa[1][0], d.a[1][0]),
            ("A22 (eq. 17), 1/s", pa[1][1], d.a[1][1]),
            ("P11 (eq. 22, as printed)", pp[0][0], d.p[0][0]),
            ("P12 (eq. 22)", pp[0][1], d.p[0][1]),
            ("P22 (eq. 22)", pp[1][1], d.p[1][1]),
            ("K1 (eq. 23), 1/s²", pk[0], d.k[0]),
            ("K2 (eq. 23), 1/s", pk[1], d.k[1]),
        ] {
            comparisons.push(Comparison { name: name.into(), paper, computed });
        }
    }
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
fn convention_check<M: Mechanism>(m: &M, p: &M::Params) -> Check {
    let mut worst: f64 = 0.0;
    for i in 0..64 {
        let th = -PI + 2.0 * PI * i as f64 / 64.0;
        let om = (i as f64 * 0.37).sin() * 3.0;
        let u = 100.0 * (i as f64 * 0.71).cos();
        let mass = engine::mass(m, th, p);
        let a = engine::rhs(m, &[th, om], [mass * u, 0.0], p)[1];
        let b = engine::rhs(m, &[th, om], [0.0, 0.0], p)[1] + u;
        worst = worst.max((a - b).abs() / b.abs().max(1.0));
    }
    Check {
        name: "U as angular acceleration: rhs(x, [M(θ)·U, 0]) = rhs(x, 0) + U".into(),
        passed: worst <= 1e-12,
        detail: format!("max relative difference over 64 states = {worst:.1e}"),
    }
}

fn stiffness<M: Mechanism>(m: &M, out: &mut report::Out, nominal: &M::Params, k: [f64; 2], checks: &mut Vec<Check>, progress: &Progress) -> Result<Vec<StiffRow<M::Params>>, String> {
    let mut rows = Vec::new();
    for (conv, u_mode) in [("U as angular acceleration (paper)", UMode::Acceleration), ("U as raw torque τ_u = U", UMode::Torque)] {
        let lp = Loop::closed(m, Plant::Nonlinear { plant: nominal.clone() }, k, u_mode, GasMode::Off, nominal.clone());
        let methods: &[Method] = if u_mode == UMode::Acceleration { &[Method::Radau5, Method::Dopri5, Method::Dop853] } else { &[Method::Radau5, Method::Dopri5] };
        let mut reference: Option<Run<M::Params>> = None;
        for &method in methods {
            progress.say(&format!("  {conv}: {}", method.name()));
            let name = format!("stiff {} {}", if u_mode == UMode::Torque { "torque" } else { "accel" }, method.name().split(' ').next().unwrap_or(""));
            let spec = RunSpec::new(&name, lp.clone(), [0.0, 0.0], T_FIG, method, 0.01);
            let run = sim_or_save(m, out, &spec)?;
            let max_dtheta = match &reference {
                None => 0.0,
                Some(r) => r.x.iter().zip(&run.x).map(|(a, b)| (a[0] - b[0]).abs()).fold(0.0, f64::max),
            };
            if reference.is_some() {
                checks.push(Check {
                    name: format!("{conv}: {} agrees with Radau IIA", method.name()),
                    passed: max_dtheta <= 1e-6,
                    detail: format!("max |Δθ| on a 0.01 s grid over [0, 10] s = {max_dtheta:.2e} rad (limit 1e-6)"),
                });
            }
            rows.push(StiffRow { convention: conv.to_string(), method: method.name().to_string(), run: run.clone(), max_dtheta });
            if reference.is_none() {
                reference = Some(run);
            }
        }
        if u_mode == UMode::Acceleration {
            // The controller sampled at 10 kHz (zero-order hold), fixed-step RK4.
            let h = 1e-4;
            progress.say(&format!("  {conv}: RK4, controller sampled at {:.0} kHz", 1e-3 / h));
            let run = sim::simulate_sampled(m, "stiff accel rk4 sampled", lp, [0.0, 0.0], T_FIG, h).map_err(|e| save_partial(out, &e))?;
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
