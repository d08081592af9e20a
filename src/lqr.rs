//! `lagrangen lqr`: the LQR design at an equilibrium of any mechanism file,
//! its nonlinear closed loop on the run-time model, and a Monte Carlo
//! robustness study with the controller fixed at the nominal design.

use std::fmt::Write as _;
use std::path::Path;

use lagrangen_runtime::{Kind, Mechanism, Parameters};
use lagrangen_interp::RuntimeModel;
use lagrangen_study::lqr::{self, Design, Reference, Run};
use lagrangen_plot::{Figure, Panel, Series};
use lagrangen_numerics::timefn::TimeFn;
use nalgebra::DMatrix;
use lagrangen_report::mathml;
use lagrangen_report::page::{Fact, FigureView, Item, Page, Section};

/// The command's options, as parsed by clap in main.rs.
pub struct Options<'a> {
    pub model: &'a Path,
    pub at: &'a str,
    pub inputs: &'a [String],
    pub q: &'a [f64],
    pub r: &'a [f64],
    pub track: &'a [String],
    pub sets: &'a [String],
    pub x0: &'a [String],
    pub t_end: f64,
    pub monte_carlo: usize,
    pub spread: f64,
    pub seed: u64,
    pub out: &'a Path,
}

pub(crate) fn diag(flag: &str, v: &[f64], n: usize, what: &str) -> Result<DMatrix<f64>, crate::Error> {
    if v.is_empty() {
        return Ok(DMatrix::identity(n, n));
    }
    if v.len() != n {
        return Err(format!("{flag} {}: expected {n} diagonal entries ({what}), found {}", join(v), v.len()).into());
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
        return Err(format!("{flag} {}: the weights must be finite and non-negative, found {x}", join(v)).into());
    }
    Ok(DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(v)))
}

fn join(v: &[f64]) -> String {
    v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",")
}

fn matrix(m: &DMatrix<f64>) -> String {
    let mut s = String::new();
    for i in 0..m.nrows() {
        let row: Vec<String> = (0..m.ncols()).map(|j| format!("{:>13.6e}", m[(i, j)])).collect();
        let _ = writeln!(s, "  [{}]", row.join(" "));
    }
    s
}

fn json_matrix(m: &DMatrix<f64>) -> serde_json::Value {
    serde_json::Value::Array((0..m.nrows()).map(|i| serde_json::json!((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())).collect())
}

/// The names of the model's variables of a kind, in order.
fn names(rt: &RuntimeModel, k: Kind) -> Vec<String> {
    (0..rt.count(k)).filter_map(|i| rt.variable(k, i)).map(|v| v.name.to_string()).collect()
}

/// The inputs `--inputs` names (default: all), by index; refused when the
/// model has none.
pub(crate) fn controlled_inputs(rt: &RuntimeModel, given: &[String]) -> Result<Vec<usize>, crate::Error> {
    let inputs: Vec<usize> = if given.is_empty() {
        (0..rt.nu()).collect()
    } else {
        given
            .iter()
            .map(|s| rt.index_of(Kind::Input, s).ok_or_else(|| format!("--inputs {s}: not an input of `{}`; its inputs are {}", rt.name(), names(rt, Kind::Input).join(", "))))
            .collect::<Result<_, _>>()?
    };
    if inputs.is_empty() {
        return Err(format!("`{}` has no inputs: there is nothing to control", rt.name()).into());
    }
    Ok(inputs)
}

/// The initial state: the equilibrium `x_eq` plus the perturbations of
/// `--x0 NAME=V` (default +0.05 on the first coordinate), SI units.
fn initial_state(rt: &RuntimeModel, x_eq: &[f64], given: &[String]) -> Result<Vec<f64>, crate::Error> {
    let mut x0 = x_eq.to_vec();
    if given.is_empty() {
        x0[0] += 0.05;
    }
    for s in given {
        let (name, value) = crate::flags::name_value("--x0", s)?;
        let i = rt.index_of(Kind::State, name).ok_or_else(|| format!("--x0 {s}: `{name}` is not a state; the states are {}", names(rt, Kind::State).join(", ")))?;
        x0[i] += crate::flags::number("--x0", s, value)?;
    }
    Ok(x0)
}

/// The references of `--track NAME=EXPR`: (coordinate, function of t).
fn tracks(rt: &RuntimeModel, given: &[String]) -> Result<Vec<(usize, TimeFn)>, crate::Error> {
    let mut tracks = Vec::new();
    for s in given {
        let (name, text) = crate::flags::name_value("--track", s)?;
        let i = rt.index_of(Kind::Coordinate, name).ok_or_else(|| format!("--track {s}: `{name}` is not a coordinate; the coordinates are {}", names(rt, Kind::Coordinate).join(", ")))?;
        tracks.push((i, TimeFn::parse(text).map_err(|e| format!("--track {s}: {e}"))?));
    }
    Ok(tracks)
}

/// The Monte Carlo study's line of the report (added to `s`), its
/// `montecarlo.csv` and its summary for lqr.json.
fn monte_carlo_summary(rt: &RuntimeModel, mc: &[lqr::Sample], o: &Options, s: &mut String) -> Result<serde_json::Value, crate::Error> {
    let stable_n = mc.iter().filter(|s| s.stable).count();
    let mut errs: Vec<f64> = mc.iter().filter(|s| s.stable).map(|s| s.steady_error).collect();
    errs.sort_by(f64::total_cmp);
    let pct = |q: f64| if errs.is_empty() { f64::NAN } else { errs[((errs.len() - 1) as f64 * q).round() as usize] };
    let _ = writeln!(
        s,
        "Monte Carlo: {} plants within ±{}% (seed {}): {} stable ({:.1} %); steady error p5 {:.3e}, p50 {:.3e}, p95 {:.3e}",
        mc.len(),
        o.spread,
        o.seed,
        stable_n,
        100.0 * stable_n as f64 / mc.len() as f64,
        pct(0.05),
        pct(0.5),
        pct(0.95)
    );
    let summary = serde_json::json!({"plants": mc.len(), "spread_percent": o.spread, "seed": o.seed, "stable": stable_n,
        "steady_error_p5": pct(0.05), "steady_error_p50": pct(0.5), "steady_error_p95": pct(0.95)});
    // max |q − q_ref| over the coordinates: their unit when they share
    // one, else each in its own SI unit.
    let units: Vec<&str> = (0..rt.nq()).filter_map(|i| rt.variable(Kind::Coordinate, i)).map(|v| v.unit).collect();
    let steady_unit = if units.windows(2).all(|w| w[0] == w[1]) { units.first().copied().unwrap_or("1").to_string() } else { "SI".to_string() };
    let columns = lagrangen_study::simulate::columns(rt, Kind::Parameter).into_iter().chain([("stable".to_string(), "1".to_string()), ("steady_error".to_string(), steady_unit)]);
    let mut table = lagrangen_report::Table::new(columns);
    for smp in mc {
        table.push_numbers(smp.params.iter().copied().chain([f64::from(u8::from(smp.stable)), smp.steady_error]));
    }
    std::fs::write(o.out.join("montecarlo.csv"), table.to_csv()).map_err(|e| format!("{}: {e}", o.out.display()))?;
    Ok(summary)
}

pub fn run(o: &Options) -> Result<(), crate::Error> {
    let rt = crate::child::runtime_model(o.model)?;
    let (n, nx) = (rt.nq(), rt.nx());
    let mut p = rt.default_params();
    crate::flags::apply_sets(&mut p, o.sets)?;
    let names = |k: Kind| names(&rt, k);
    let inputs = controlled_inputs(&rt, o.inputs)?;
    let q = diag("--q", o.q, nx, "one per state")?;
    let r = diag("--r", o.r, inputs.len(), "one per controlled input")?;
    if r.diagonal().iter().any(|x| *x <= 0.0) {
        return Err(format!("--r {}: the input weights must be positive", join(o.r)).into());
    }
    let design = lqr::design(&rt, &p, o.at, &inputs, q, r).map_err(|e| format!("--at {}: {e}", o.at))?;
    let x0 = initial_state(&rt, &design.x_eq, o.x0)?;
    let tracks = tracks(&rt, o.track)?;
    let tracking = !tracks.is_empty();
    let reference = Reference::new(design.x_eq.clone(), tracks);
    if !(o.t_end > 0.0 && o.t_end.is_finite()) {
        return Err(format!("--t-end {}: the end time must be positive and finite", o.t_end).into());
    }
    crate::out_dir::claim(o.out)?;
    let x0_error = x0.iter().zip(&reference.at(0.0)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let nominal = lqr::closed_loop(&rt, &p, &design, &x0, &reference, o.t_end, 2001)?;
    let stable = if tracking { nominal.x.iter().flatten().all(|v| v.is_finite()) } else { lqr::is_stable(&nominal, x0_error) };
    // The report.
    let mut s = format!("LQR of `{}` at `{}` (inputs {})\n", rt.name(), o.at, inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect::<Vec<_>>().join(", "));
    let _ = write!(s, "A =\n{}B =\n{}", matrix(&design.a), matrix(&design.b));
    let _ = writeln!(s, "controllability: rank {} of {}{}", design.controllability_rank, nx, if design.controllability_rank == nx { " (controllable)" } else { " (not controllable)" });
    let _ = write!(s, "P =\n{}K =\n{}", matrix(&design.lqr.p), matrix(&design.lqr.k));
    let poles: Vec<String> = design.lqr.closed_loop_poles.iter().map(|c| format!("{:.6}{:+.6}i", c.re, c.im)).collect();
    let _ = writeln!(s, "closed-loop poles: {}", poles.join(", "));
    let _ = writeln!(s, "CARE relative residual: {:.3e}", design.lqr.relative_residual);
    let effort = nominal.u.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let _ = writeln!(
        s,
        "nonlinear closed loop over {} s: final error {:.3e} (initial {:.3e}), steady error {:.3e}, peak effort {:.4e}, {}",
        o.t_end,
        nominal.final_error(),
        x0_error,
        nominal.steady_error(n),
        effort,
        if stable { "converges" } else { "does not converge" }
    );
    let closed = ClosedLoop { t_end: o.t_end, final_error: nominal.final_error(), x0_error, steady_error: nominal.steady_error(n), effort, stable };
    let mut json = serde_json::json!({
        "model": rt.name(), "at": o.at, "inputs": inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect::<Vec<_>>(),
        "a": json_matrix(&design.a), "b": json_matrix(&design.b), "q": json_matrix(&design.q), "r": json_matrix(&design.r),
        "controllability_rank": design.controllability_rank, "p": json_matrix(&design.lqr.p), "k": json_matrix(&design.lqr.k),
        "poles": design.lqr.closed_loop_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "care_relative_residual": design.lqr.relative_residual,
        "closed_loop": {"final_error": nominal.final_error(), "initial_error": x0_error, "steady_error": nominal.steady_error(n), "peak_effort": effort, "converges": stable},
    });
    write_run(&rt, &nominal, o.out)?;
    let before_mc = s.len();
    if o.monte_carlo > 0 {
        let mc = monte_carlo(&rt, &p, &design, &x0, &reference, o, x0_error, nominal.steady_error(n), tracking)?;
        json["monte_carlo"] = monte_carlo_summary(&rt, &mc, o, &mut s)?;
    }
    let mc_line = s[before_mc..].trim().to_string();
    std::fs::write(o.out.join("lqr.json"), serde_json::to_string_pretty(&json).map_err(|e| crate::Error::from(e.to_string()))? + "\n").map_err(|e| format!("{}: {e}", o.out.display()))?;
    let svg = std::fs::read_to_string(o.out.join("closed_loop.svg")).map_err(|e| format!("{}: {e}", o.out.join("closed_loop.svg").display()))?;
    let input_names: Vec<String> = inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect();
    let page = report_page(&rt, o, &design, &input_names, &closed, &mc_line, &svg);
    for (file, text) in [("report.md", page.markdown()), ("report.html", page.html())] {
        let text = text.map_err(|e| format!("{file}: {e}"))?;
        std::fs::write(o.out.join(file), text).map_err(|e| format!("{}: {e}", o.out.join(file).display()))?;
    }
    print!("{s}");
    eprintln!("wrote lqr.json, closed_loop.csv, closed_loop.svg/png, report.md, report.html{} in {}", if o.monte_carlo > 0 { ", montecarlo.csv" } else { "" }, o.out.display());
    Ok(())
}

/// The nominal closed loop's figures of merit (the state's SI units).
struct ClosedLoop {
    t_end: f64,
    final_error: f64,
    x0_error: f64,
    steady_error: f64,
    effort: f64,
    stable: bool,
}

/// report.md and report.html of `lagrangen lqr` (lagrangen-report's one
/// template family): the design as typeset matrices, the closed loop, the
/// Monte Carlo line and the figure.
fn report_page(rt: &RuntimeModel, o: &Options, d: &Design, inputs: &[String], c: &ClosedLoop, mc_line: &str, svg: &str) -> Page {
    let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> { (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect() };
    let mat = |name: &str, m: &DMatrix<f64>| Item::math(format!("{name} = {}", mathml::matrix(&rows(m), 6)));
    let nx = rt.nx();
    let poles: Vec<String> = d.lqr.closed_loop_poles.iter().map(|p| format!("{:.6}{:+.6}i", p.re, p.im)).collect();
    let verdict = if c.stable { "converges" } else { "does not converge" };
    let mut design = Section::new("design", format!("Design at the equilibrium {}", o.at))
        .with(Item::Para(format!("ẋ = A·(x − x*) + B·u about the equilibrium {}, inputs {}; u = −K·(x − x_ref) minimizes ∫ (xᵀQx + uᵀRu) dt.", o.at, inputs.join(", "))))
        .with(Item::math("\\dot{x} = A \\left(x - x^{*}\\right) + B u, \\quad u = -K \\left(x - x_{\\mathrm{ref}}\\right), \\quad K = R^{-1} B^{\\top} P"));
    for (name, m) in [("A", &d.a), ("B", &d.b), ("Q", &d.q), ("R", &d.r), ("P", &d.lqr.p), ("K", &d.lqr.k)] {
        design = design.with(mat(name, m));
    }
    design = design.with(Item::Facts(vec![
        Fact::new("controllability", format!("rank {} of {}{}", d.controllability_rank, nx, if d.controllability_rank == nx { " (controllable)" } else { " (not controllable)" })),
        Fact::new("closed-loop poles (eigenvalues of A − BK) [1/s]", poles.join(", ")),
        Fact::new("relative residual of the Riccati equation", format!("{:.3e}", d.lqr.relative_residual)),
    ]));
    let closed = Section::new("closed-loop", "Nonlinear closed loop")
        .with(Item::Facts(vec![
            Fact::new("time", format!("0 to {} s", c.t_end)),
            Fact::new("initial error max|x(0) − x_ref(0)|", format!("{:.3e}", c.x0_error)),
            Fact::new("final error", format!("{:.3e}", c.final_error)),
            Fact::new("steady error", format!("{:.3e}", c.steady_error)),
            Fact::new("peak effort max|u|", format!("{:.4e}", c.effort)),
            Fact::new("verdict", verdict),
        ]))
        .with(Item::Figure(FigureView::new("closed_loop", "The closed loop", "States, errors x − x_ref and the control effort u on the run-time model. Data: closed_loop.csv.", svg)));
    let mut sections = vec![design, closed];
    if !mc_line.is_empty() {
        sections.push(Section::new("monte-carlo", "Monte Carlo robustness").with(Item::Para(format!("{mc_line}. The gains stay at the nominal design; data: montecarlo.csv."))));
    }
    Page {
        title: format!("LQR of {}", rt.name()),
        lead: vec![format!("Model {}, the design at the equilibrium {} and its nonlinear closed loop on the run-time model.", rt.name(), o.at)],
        summary: vec![
            Fact::new("closed loop", format!("{verdict} over {} s; steady error {:.3e}", c.t_end, c.steady_error)),
            Fact::new("slowest closed-loop pole", format!("real part {:.4} 1/s", d.lqr.closed_loop_poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max))),
            Fact::new("Riccati residual", format!("{:.3e}", d.lqr.relative_residual)),
        ],
        sections,
    }
}

fn write_run(rt: &RuntimeModel, run: &Run, out: &Path) -> Result<(), crate::Error> {
    let (n, nx, nu) = (rt.nq(), rt.nx(), rt.nu());
    let var = |k: Kind, i: usize| rt.variable(k, i).expect("in range");
    let states = lagrangen_study::simulate::columns(rt, Kind::State);
    let refs: Vec<(String, String)> = states.iter().map(|(n, u)| (format!("{n}_ref"), u.clone())).collect();
    let columns = std::iter::once(("t".to_string(), "s".to_string())).chain(states).chain(refs).chain(lagrangen_study::simulate::columns(rt, Kind::Input));
    let mut table = lagrangen_report::Table::new(columns);
    for k in 0..run.t.len() {
        table.push_numbers(std::iter::once(run.t[k]).chain(run.x[k].iter().copied()).chain(run.x_ref[k].iter().copied()).chain(run.u[k].iter().copied()));
    }
    std::fs::write(out.join("closed_loop.csv"), table.to_csv()).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut states = Panel::new("states", "time t [s]", "x");
    let mut errors = Panel::new("errors x − x_ref", "time t [s]", "error");
    for i in 0..nx {
        let v = var(Kind::State, i);
        states.series.push(Series::new(format!("{} [{}]", v.name, v.unit), run.t.clone(), run.x.iter().map(|x| x[i]).collect()));
        if i < n || nx <= 4 {
            errors.series.push(Series::new(format!("{} error [{}]", v.name, v.unit), run.t.clone(), run.x.iter().zip(&run.x_ref).map(|(x, r)| x[i] - r[i]).collect()));
        }
    }
    let mut effort = Panel::new("control effort (the actuators' torques or forces)", "time t [s]", "u");
    for j in 0..nu {
        let v = var(Kind::Input, j);
        effort.series.push(Series::new(format!("{} [{}]", v.name, v.unit), run.t.clone(), run.u.iter().map(|u| u[j]).collect()));
    }
    let fig = Figure::new(format!("{}: LQR closed loop", rt.name()), vec![states, errors, effort]);
    lagrangen_plot::write_svg_and_png(&fig, &out.join("closed_loop.svg"), &out.join("closed_loop.png")).map_err(|e| crate::Error::from(e.to_string()))
}

#[allow(clippy::too_many_arguments)]
fn monte_carlo(rt: &RuntimeModel, nominal: &lagrangen_interp::RuntimeParams, design: &Design, x0: &[f64], reference: &Reference, o: &Options, x0_error: f64, nominal_steady: f64, tracking: bool) -> Result<Vec<lqr::Sample>, crate::Error> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use rayon::prelude::*;
    if !(o.spread >= 0.0 && o.spread < 100.0) {
        return Err(format!("--spread {}: a percentage in [0, 100)", o.spread).into());
    }
    let names: Vec<String> = (0..rt.count(Kind::Parameter)).filter_map(|i| rt.variable(Kind::Parameter, i)).map(|v| v.name.to_string()).collect();
    let draws = lqr::draw(nominal, &names, o.monte_carlo, o.spread / 100.0, o.seed);
    let pb = ProgressBar::with_draw_target(Some(draws.len() as u64), ProgressDrawTarget::stderr());
    pb.set_style(ProgressStyle::with_template("  monte carlo [{bar:40}] {pos}/{len} plants, {elapsed}, eta {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    let out: Vec<lqr::Sample> = draws
        .par_iter()
        .map(|values| {
            let mut p = nominal.clone();
            for (name, v) in names.iter().zip(values) {
                let _ = p.set(name, *v);
            }
            let run = lqr::closed_loop(rt, &p, design, x0, reference, o.t_end, 401);
            pb.inc(1);
            match run {
                Ok(run) => {
                    let steady = run.steady_error(rt.nq());
                    let stable = if tracking { run.x.iter().flatten().all(|v| v.is_finite()) && steady <= 10.0 * nominal_steady.max(1e-12) } else { lqr::is_stable(&run, x0_error) };
                    lqr::Sample { params: values.clone(), stable, steady_error: steady }
                }
                Err(_) => lqr::Sample { params: values.clone(), stable: false, steady_error: f64::INFINITY },
            }
        })
        .collect();
    pb.finish_and_clear();
    Ok(out)
}
