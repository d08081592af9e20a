//! `lagrangen lqr`: the LQR design at an equilibrium of any mechanism file,
//! its nonlinear closed loop on the run-time model, and a Monte Carlo
//! robustness study with the controller fixed at the nominal design.

use std::fmt::Write as _;
use std::path::Path;

use lagrangen_runtime::{Kind, Mechanism, Parameters};
use lagrangen_interp::RuntimeModel;
use lagrangen_study::lqr::{self, Design, Reference, Run};
use lagrangen_study::verdict::{self, Behaviour, Reason, Verdict};
use lagrangen_report::Cell;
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
    pub perturb: &'a [String],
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

/// Items joined by ", " into lines of at most `width` columns.
fn wrapped(items: impl IntoIterator<Item = String>, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for item in items {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 2 + item.chars().count() <= width => {
                l.push_str(", ");
                l.push_str(&item);
            }
            _ => lines.push(item),
        }
    }
    lines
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

/// The initial state: the equilibrium `x_eq`, with the absolute values of
/// `--x0 NAME=V` and the deviations of `--perturb NAME=V` from the
/// equilibrium (neither: +0.05 on the first coordinate), SI units. A state
/// named twice is refused.
fn initial_state(rt: &RuntimeModel, x_eq: &[f64], x0_flags: &[String], perturb: &[String]) -> Result<Vec<f64>, crate::Error> {
    let mut x0 = x_eq.to_vec();
    if x0_flags.is_empty() && perturb.is_empty() {
        x0[0] += 0.05;
    }
    let mut seen: Vec<(usize, String)> = Vec::new();
    for (flag, given, absolute) in [("--x0", x0_flags, true), ("--perturb", perturb, false)] {
        for s in given {
            let (name, value) = crate::flags::name_value(flag, s)?;
            let i = rt.index_of(Kind::State, name).ok_or_else(|| format!("{flag} {s}: `{name}` is not a state; the states are {}", names(rt, Kind::State).join(", ")))?;
            if let Some((_, first)) = seen.iter().find(|(j, _)| *j == i) {
                return Err(format!("{flag} {s}: `{name}` is already given by {first}").into());
            }
            seen.push((i, format!("{flag} {s}")));
            let v = crate::flags::number(flag, s, value)?;
            x0[i] = if absolute { v } else { x_eq[i] + v };
        }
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

/// The unit of max |q − q_ref| over the coordinates: theirs when they
/// share one, else `SI` (each in its own SI unit).
fn steady_unit(rt: &RuntimeModel) -> String {
    let units: Vec<&str> = (0..rt.nq()).filter_map(|i| rt.variable(Kind::Coordinate, i)).map(|v| v.unit).collect();
    if units.windows(2).all(|w| w[0] == w[1]) { units.first().copied().filter(|u| !u.is_empty()).unwrap_or("1").to_string() } else { "SI".to_string() }
}

/// Whether a verdict counts as stable: asymptotically stable (regulation),
/// or bounded with every pole in the left half plane (tracking).
fn counts_as_stable(v: &Verdict) -> bool {
    matches!(v.reason, Reason::Settled | Reason::Tracking)
}

/// The Monte Carlo study's lines of the report (added to `s`), its
/// `montecarlo.csv` (one row per plant: its parameters, slowest pole,
/// horizon, steady error, verdict and reason) and its summary for lqr.json
/// (the counts by behaviour and by reason).
fn monte_carlo_summary(rt: &RuntimeModel, mc: &[lqr::Sample], o: &Options, s: &mut String) -> (serde_json::Value, lagrangen_report::Table) {
    let unit = steady_unit(rt);
    let stable_n = mc.iter().filter(|m| counts_as_stable(&m.verdict)).count();
    let mut errs: Vec<f64> = mc.iter().filter(|m| counts_as_stable(&m.verdict)).map(|m| m.verdict.steady_error).collect();
    errs.sort_by(f64::total_cmp);
    let pct = |q: f64| if errs.is_empty() { f64::NAN } else { errs[((errs.len() - 1) as f64 * q).round() as usize] };
    let range = |f: &dyn Fn(&Verdict) -> f64| mc.iter().map(|m| f(&m.verdict)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (h0, h1) = range(&|v| v.horizon);
    let (p0, p1) = range(&|v| v.slowest.re);
    let count = |b: Behaviour| mc.iter().filter(|m| m.verdict.behaviour() == b).count();
    let (asym, bounded, diverges) = (count(Behaviour::AsymptoticallyStable), count(Behaviour::Bounded), count(Behaviour::Diverges));
    let _ = writeln!(s, "Monte Carlo: {} plants within ±{} % (seed {}), fixed nominal K; each plant judged", mc.len(), o.spread, o.seed);
    let _ = writeln!(s, "  over {} time constants of its own slowest pole, at least --t-end: {h0:.4} to {h1:.4} s", verdict::HORIZON_TIME_CONSTANTS);
    let _ = writeln!(s, "  {stable_n} stable ({:.1} %; settled, or tracking with every pole stable):", 100.0 * stable_n as f64 / mc.len() as f64);
    let _ = writeln!(s, "    {asym} asymptotically stable, {bounded} bounded, {diverges} diverge");
    let by_reason: Vec<(Reason, usize)> = Reason::ALL.iter().map(|&r| (r, mc.iter().filter(|m| m.verdict.reason == r).count())).filter(|(_, n)| *n > 0).collect();
    let _ = writeln!(s, "  by reason: {}", by_reason.iter().map(|(r, n)| format!("{} {n}", r.key())).collect::<Vec<_>>().join(", "));
    let _ = writeln!(s, "  slowest pole's real part over the plants: {p0:.4} to {p1:.4} 1/s");
    let _ = writeln!(s, "  steady error of the stable plants (max |q − q_ref|, 2nd half of each run), {unit}:");
    let _ = writeln!(s, "    p5 {:.3e}, p50 {:.3e}, p95 {:.3e}", pct(0.05), pct(0.5), pct(0.95));
    let reasons: serde_json::Map<String, serde_json::Value> = Reason::ALL.iter().map(|&r| (r.key().to_string(), serde_json::json!(mc.iter().filter(|m| m.verdict.reason == r).count()))).collect();
    let summary = serde_json::json!({"plants": mc.len(), "spread_percent": o.spread, "seed": o.seed, "stable": stable_n,
        "asymptotically_stable": asym, "bounded": bounded, "diverges": diverges, "by_reason": reasons,
        "horizon_time_constants": verdict::HORIZON_TIME_CONSTANTS, "horizon_min": h0, "horizon_max": h1,
        "slowest_pole_re_min": p0, "slowest_pole_re_max": p1,
        "steady_error_unit": unit, "steady_error_p5": pct(0.05), "steady_error_p50": pct(0.5), "steady_error_p95": pct(0.95)});
    let extra = [("slowest_pole_re", "1/s"), ("slowest_pole_im", "1/s"), ("horizon", "s"), ("steady_error", unit.as_str()), ("stable", "1"), ("verdict", "1"), ("reason", "1")];
    let columns = lagrangen_study::simulate::columns(rt, Kind::Parameter).into_iter().chain(extra.iter().map(|(n, u)| (n.to_string(), u.to_string())));
    let mut table = lagrangen_report::Table::new(columns);
    for m in mc {
        let v = &m.verdict;
        let mut row: Vec<Cell> = m.params.iter().map(|&x| Cell::Number(x)).collect();
        row.extend([Cell::Number(v.slowest.re), Cell::Number(v.slowest.im), Cell::Number(v.horizon), Cell::Number(v.steady_error), Cell::Number(f64::from(u8::from(counts_as_stable(v))))]);
        row.extend([Cell::Text(v.words(&unit)), Cell::Text(v.reason.key().to_string())]);
        table.push(row);
    }
    (summary, table)
}

/// The nominal loop's lines of the report (added to `s`) and its entry
/// in lqr.json.
fn nominal_summary(rt: &RuntimeModel, run: &Run, v: &Verdict, x0_error: f64, t_end: f64, s: &mut String) -> serde_json::Value {
    let unit = steady_unit(rt);
    let effort = run.u.iter().flatten().fold(0.0f64, |m, u| m.max(u.abs()));
    let extended = if v.horizon > t_end { format!(" (--t-end {t_end} extended: {} × slowest time constant)", verdict::HORIZON_TIME_CONSTANTS) } else { String::new() };
    let _ = writeln!(s, "nonlinear closed loop over {:.4} s{extended}:", v.horizon);
    let _ = writeln!(s, "  {}", v.words(&unit));
    let _ = writeln!(s, "  final error {:.3e}, initial {x0_error:.3e} (max |x − x_ref| over the states, SI units)", run.final_error());
    let _ = writeln!(s, "  steady error {:.3e} {unit} (max |q − q_ref| over the run's second half)", v.steady_error);
    let _ = writeln!(s, "  peak effort {effort:.4e} (max |u|, in the inputs' units)");
    if let Some(why) = &run.stopped {
        let _ = writeln!(s, "  the integrator stopped at t = {:.4} s; closed_loop.csv holds the run up to there:", run.t.last().copied().unwrap_or(0.0));
        let _ = writeln!(s, "  {why}");
    }
    serde_json::json!({"final_error": run.final_error(), "initial_error": x0_error, "steady_error": v.steady_error, "steady_error_unit": unit,
        "peak_effort": effort, "converges": v.reason == Reason::Settled, "horizon": v.horizon, "t_end": t_end,
        "slowest_pole": [v.slowest.re, v.slowest.im], "verdict": v.words(&unit), "behaviour": v.behaviour().name(), "reason": v.reason.key(),
        "settled_within": v.settled.map(|(tol, _)| tol), "settled_after": v.settled.map(|(_, t)| t), "diverged_at": v.diverged_at, "stopped": run.stopped})
}

pub fn run(o: &Options) -> Result<(), crate::Error> {
    let rt = crate::child::runtime_model(o.model)?;
    let nx = rt.nx();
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
    let x0 = initial_state(&rt, &design.x_eq, o.x0, o.perturb)?;
    let tracks = tracks(&rt, o.track)?;
    let tracking = !tracks.is_empty();
    let reference = Reference::new(design.x_eq.clone(), tracks);
    if !(o.t_end > 0.0 && o.t_end.is_finite()) {
        return Err(format!("--t-end {}: the end time must be positive and finite", o.t_end).into());
    }
    if o.monte_carlo > 0 && !(o.spread >= 0.0 && o.spread < 100.0) {
        return Err(format!("--spread {}: a percentage in [0, 100)", o.spread).into());
    }
    let x0_error = x0.iter().zip(&reference.at(0.0)).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // Everything is computed before the output folder is made: a study
    // that fails leaves no folder behind.
    let (verdict, nominal) = lqr::judge(&rt, &p, &design, &x0, &reference, o.t_end, 2001, tracking)?;
    let mut s = format!("LQR of `{}` at `{}` (inputs {})\n", rt.name(), o.at, inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect::<Vec<_>>().join(", "));
    let _ = write!(s, "A =\n{}B =\n{}", matrix(&design.a), matrix(&design.b));
    let _ = writeln!(s, "controllability: rank {} of {}{}", design.controllability_rank, nx, if design.controllability_rank == nx { " (controllable)" } else { " (not controllable)" });
    let _ = write!(s, "P =\n{}K =\n{}", matrix(&design.lqr.p), matrix(&design.lqr.k));
    let _ = writeln!(s, "closed-loop poles (A − BK, 1/s):");
    for line in wrapped(design.lqr.closed_loop_poles.iter().map(|c| format!("{:.6}{:+.6}i", c.re, c.im)), 90) {
        let _ = writeln!(s, "  {line}");
    }
    let _ = writeln!(s, "CARE relative residual: {:.3e}", design.lqr.relative_residual);
    let closed = nominal_summary(&rt, &nominal, &verdict, x0_error, o.t_end, &mut s);
    let closed_loop = ClosedLoop { horizon: verdict.horizon, final_error: nominal.final_error(), x0_error, steady_error: verdict.steady_error, effort: nominal.u.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())), verdict: verdict.words(&steady_unit(&rt)) };
    let mut json = serde_json::json!({
        "model": rt.name(), "at": o.at, "inputs": inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect::<Vec<_>>(),
        "a": json_matrix(&design.a), "b": json_matrix(&design.b), "q": json_matrix(&design.q), "r": json_matrix(&design.r),
        "controllability_rank": design.controllability_rank, "p": json_matrix(&design.lqr.p), "k": json_matrix(&design.lqr.k),
        "poles": design.lqr.closed_loop_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "care_relative_residual": design.lqr.relative_residual,
        "x0": x0, "closed_loop": closed,
    });
    let mut mc_table = None;
    let before_mc = s.len();
    if o.monte_carlo > 0 {
        let mc = monte_carlo(&rt, &p, &design, &x0, &reference, o, tracking)?;
        let (summary, table) = monte_carlo_summary(&rt, &mc, o, &mut s);
        json["monte_carlo"] = summary;
        mc_table = Some((table, mc));
    }
    let mc_line = s[before_mc..].trim().to_string();
    crate::out_dir::claim(o.out)?;
    let put = |name: &str, text: String| std::fs::write(o.out.join(name), text).map_err(|e| crate::Error::from(format!("{}: {e}", o.out.join(name).display())));
    write_run(&rt, &nominal, o.out)?;
    if let Some((t, mc)) = mc_table {
        put("montecarlo.csv", t.to_csv())?;
        write_monte_carlo_figure(&rt, &design, &mc, o.out)?;
    }
    put("lqr.json", serde_json::to_string_pretty(&json).map_err(|e| crate::Error::from(e.to_string()))? + "\n")?;
    let svg = std::fs::read_to_string(o.out.join("closed_loop.svg")).map_err(|e| format!("{}: {e}", o.out.join("closed_loop.svg").display()))?;
    let input_names: Vec<String> = inputs.iter().map(|&j| names(Kind::Input)[j].clone()).collect();
    let mc_svg = if o.monte_carlo > 0 { Some(std::fs::read_to_string(o.out.join("montecarlo.svg")).map_err(|e| format!("{}: {e}", o.out.join("montecarlo.svg").display()))?) } else { None };
    let page = report_page(&rt, o, &design, &input_names, &closed_loop, &mc_line, &svg, mc_svg.as_deref());
    for (file, text) in [("report.md", page.markdown()), ("report.html", page.html())] {
        let text = text.map_err(|e| format!("{file}: {e}"))?;
        put(file, text)?;
    }
    print!("{s}");
    eprintln!("wrote lqr.json, closed_loop.csv, closed_loop.svg/png, report.md, report.html{} in {}", if o.monte_carlo > 0 { ", montecarlo.csv, montecarlo.svg/png" } else { "" }, o.out.display());
    Ok(())
}

/// The nominal closed loop's figures of merit (the state's SI units) and
/// its verdict in words.
struct ClosedLoop {
    /// The horizon it was judged over, s (at least --t-end).
    horizon: f64,
    final_error: f64,
    x0_error: f64,
    steady_error: f64,
    effort: f64,
    verdict: String,
}

/// report.md and report.html of `lagrangen lqr` (lagrangen-report's one
/// template family): the design as typeset matrices, the closed loop, the
/// Monte Carlo line and the figure.
#[allow(clippy::too_many_arguments)]
fn report_page(rt: &RuntimeModel, o: &Options, d: &Design, inputs: &[String], c: &ClosedLoop, mc_line: &str, svg: &str, mc_svg: Option<&str>) -> Page {
    let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> { (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect() };
    let mat = |name: &str, m: &DMatrix<f64>| Item::math(format!("{name} = {}", mathml::matrix(&rows(m), 6)));
    let nx = rt.nx();
    let poles: Vec<String> = d.lqr.closed_loop_poles.iter().map(|p| format!("{:.6}{:+.6}i", p.re, p.im)).collect();
    let verdict = c.verdict.as_str();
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
            Fact::new("time", format!("0 to {:.4} s (at least --t-end; 10 time constants of the slowest pole)", c.horizon)),
            Fact::new("initial error max|x(0) − x_ref(0)|", format!("{:.3e}", c.x0_error)),
            Fact::new("final error", format!("{:.3e}", c.final_error)),
            Fact::new("steady error", format!("{:.3e}", c.steady_error)),
            Fact::new("peak effort max|u|", format!("{:.4e}", c.effort)),
            Fact::new("verdict", verdict),
        ]))
        .with(Item::Figure(FigureView::new("closed_loop", "The closed loop", "States, errors x − x_ref and the control effort u on the run-time model. Data: closed_loop.csv.", svg)));
    let mut sections = vec![design, closed];
    if !mc_line.is_empty() {
        let mut mc = Section::new("monte-carlo", "Monte Carlo robustness").with(Item::Para(format!("{mc_line}. The gains stay at the nominal design; data: montecarlo.csv (each plant's slowest pole, horizon, verdict and reason).")));
        if let Some(svg) = mc_svg {
            mc = mc.with(Item::Figure(FigureView::new("montecarlo", "The plants of the Monte Carlo study", "The steady error's empirical distribution over the plants that did not diverge, and every plant's closed-loop poles (A_i − B_i·K) with the nominal ones in the complex plane.", svg)));
        }
        sections.push(mc);
    }
    Page {
        title: format!("LQR of {}", rt.name()),
        lead: vec![format!("Model {}, the design at the equilibrium {} and its nonlinear closed loop on the run-time model.", rt.name(), o.at)],
        summary: vec![
            Fact::new("closed loop", format!("{verdict}, judged over {:.4} s", c.horizon)),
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

/// The Monte Carlo figure (`montecarlo.svg`/`.png`): the steady error's
/// empirical distribution over the plants that did not diverge (the
/// fraction of them whose steady error is at most x; the number left out
/// in the title), and the closed-loop poles of every plant (A_i − B_i·K) and
/// of the nominal loop in the complex plane, 1/s.
fn write_monte_carlo_figure(rt: &RuntimeModel, design: &Design, mc: &[lqr::Sample], out: &Path) -> Result<(), crate::Error> {
    let unit = steady_unit(rt);
    let mut errs: Vec<f64> = mc.iter().filter(|m| m.verdict.behaviour() != Behaviour::Diverges).map(|m| m.verdict.steady_error).filter(|e| e.is_finite()).collect();
    errs.sort_by(f64::total_cmp);
    let left_out = mc.len() - errs.len();
    let n = errs.len().max(1) as f64;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for (k, e) in errs.iter().enumerate() {
        x.extend([*e, *e]);
        y.extend([k as f64 / n, (k + 1) as f64 / n]);
    }
    let title = if left_out > 0 { format!("steady error over the plants ({left_out} diverged, left out)") } else { "steady error over the plants".to_string() };
    let mut panels = Vec::new();
    if !x.is_empty() {
        panels.push(Panel::new(title, format!("steady error max |q − q_ref| [{unit}]"), "fraction of plants ≤ x").with(Series::new("empirical distribution", x, y)));
    }
    let (re, im): (Vec<f64>, Vec<f64>) = mc.iter().flat_map(|m| m.verdict.poles.iter().map(|p| (p.re, p.im))).unzip();
    let nominal = &design.lqr.closed_loop_poles;
    let mut poles = Panel::new("closed-loop poles in the complex plane", "Re λ [1/s]", "Im λ [1/s]");
    if !re.is_empty() {
        poles.series.push(Series::new(format!("each plant's A_i − B_i·K ({} plants)", mc.len()), re, im).markers());
    }
    poles.series.push(Series::new("nominal A − B·K", nominal.iter().map(|p| p.re).collect(), nominal.iter().map(|p| p.im).collect()).markers());
    let span = mc.iter().flat_map(|m| m.verdict.poles.iter()).chain(nominal).map(|p| p.im.abs()).fold(1e-3, f64::max);
    poles.series.push(Series::new("imaginary axis (Re λ = 0)", vec![0.0, 0.0], vec![-span, span]).dashed());
    panels.push(poles);
    let fig = Figure::new(format!("{}: Monte Carlo of the nominal LQR", rt.name()), panels);
    lagrangen_plot::write_svg_and_png(&fig, &out.join("montecarlo.svg"), &out.join("montecarlo.png")).map_err(|e| crate::Error::from(e.to_string()))
}

/// The verdicts on `o.monte_carlo` plants drawn within ±`o.spread` % of
/// `nominal`, each under the nominal design's fixed gain.
fn monte_carlo(rt: &RuntimeModel, nominal: &lagrangen_interp::RuntimeParams, design: &Design, x0: &[f64], reference: &Reference, o: &Options, tracking: bool) -> Result<Vec<lqr::Sample>, crate::Error> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use rayon::prelude::*;
    let names: Vec<String> = (0..rt.count(Kind::Parameter)).filter_map(|i| rt.variable(Kind::Parameter, i)).map(|v| v.name.to_string()).collect();
    let draws = lqr::draw(nominal, &names, o.monte_carlo, o.spread / 100.0, o.seed);
    let pb = ProgressBar::with_draw_target(Some(draws.len() as u64), ProgressDrawTarget::stderr());
    pb.set_style(ProgressStyle::with_template("  monte carlo [{bar:40}] {pos}/{len} plants, {elapsed}, eta {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    let out: Result<Vec<lqr::Sample>, String> = draws
        .par_iter()
        .enumerate()
        .map(|(i, values)| {
            let mut p = nominal.clone();
            for (name, v) in names.iter().zip(values) {
                let _ = p.set(name, *v);
            }
            let judged = lqr::judge(rt, &p, design, x0, reference, o.t_end, 401, tracking);
            pb.inc(1);
            let (verdict, _) = judged.map_err(|e| format!("Monte Carlo plant {} of {}: {e}", i + 1, draws.len()))?;
            Ok(lqr::Sample { params: values.clone(), verdict })
        })
        .collect();
    pb.finish_and_clear();
    Ok(out?)
}
