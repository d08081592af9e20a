//! The trajectories as CSV files and the figures (SVG and PNG) of the
//! report, with the data files of the parametric study and the stiffness
//! comparison. Units: s, rad, rad/s, N; U in rad/s² (an angular
//! acceleration) or N·m (a torque), as the column header says.

use lagrangen_report::{Cell, Table};

use super::ReportError;
use std::f64::consts::PI;

use lagrangen_runtime::Parameters;
use lagrangen_plot::{Figure, Heatmap, Panel, Series};

use lagrangen_report::page::FigureView;
use super::{Out, file_key, gas_label};
use crate::sim::{GasMode, Run, UMode, reference};
use crate::sweep::OneAtATime;
use crate::{Results, T_FIG, T_LONG, Variant, engine};

/// Grid samples of a run within [from, to].
fn window<P>(run: &Run<P>, from: f64, to: f64) -> (Vec<f64>, Vec<[f64; 2]>) {
    let idx: Vec<usize> = (0..run.t.len()).filter(|&i| run.t[i] >= from - 1e-12 && run.t[i] <= to + 1e-12).collect();
    (idx.iter().map(|&i| run.t[i]).collect(), idx.iter().map(|&i| run.x[i]).collect())
}

/// The unit of U in a run: rad/s² when it is an acceleration, N·m when a torque.
fn u_unit<P>(run: &Run<P>) -> &'static str {
    if run.spec.lp.u_mode == UMode::Torque { "N*m" } else { "rad/s^2" }
}

/// Writes `<run>.csv`: t, θ, θ̇, and for a closed loop the reference, the
/// errors and U; then F_g. Every `every`-th grid sample.
fn trajectory_csv<P: Parameters>(out: &mut Out, run: &Run<P>, every: usize, u_unit: &str) -> Result<String, ReportError> {
    let name = format!("{}.csv", file_key(&run.name));
    let u = run.control();
    let fg = run.gas_force();
    let controlled = run.spec.lp.k.is_some();
    let mut columns = vec![("t", "s"), ("theta", "rad"), ("theta_dot", "rad/s")];
    if controlled {
        columns.extend([("theta_ref", "rad"), ("theta_dot_ref", "rad/s"), ("e1", "rad"), ("e2", "rad/s"), ("U", u_unit)]);
    }
    columns.push(match run.spec.lp.gas {
        GasMode::Torque => ("F_g as torque", "N*m"),
        _ => ("F_g", "N"),
    });
    let mut table = Table::new(columns);
    for i in (0..run.t.len()).step_by(every.max(1)) {
        let t = run.t[i];
        let x = run.x[i];
        let mut r = vec![t, x[0], x[1]];
        if controlled {
            let xr = reference(t);
            r.extend([xr[0], xr[1], x[0] - xr[0], x[1] - xr[1], u[i]]);
        }
        r.push(fg[i]);
        table.push_numbers(r);
    }
    out.csv(&name, &table)?;
    Ok(name)
}

/// Every run's trajectory as CSV (the long explicit stiffness runs thinned).
pub fn trajectories<P: Parameters>(out: &mut Out, r: &Results<P>) -> Result<(), ReportError> {
    for f4 in &r.fig4 {
        trajectory_csv(out, &f4.run, 1, "-")?;
    }
    for v in &r.variants {
        trajectory_csv(out, &v.run, 1, u_unit(&v.run))?;
    }
    for s in &r.stiff {
        let every = if s.run.t.len() > 20_000 { 100 } else { 1 };
        trajectory_csv(out, &s.run, every, u_unit(&s.run))?;
    }
    Ok(())
}

fn fig_view(key: &str, title: &str, caption: String, svg: String) -> FigureView {
    FigureView::new(key, title, caption, &svg)
}

/// Fig. 4: the uncontrolled engine, in both ways of applying F_g.
pub fn fig4<P: Parameters>(out: &mut Out, r: &Results<P>) -> Result<FigureView, ReportError> {
    let lim = |label: &str, v: f64| Series::new(label, vec![0.0, T_FIG], vec![v, v]).dashed();
    let p = &r.fig4[0];
    let o = &r.fig4[1];
    let th = |run: &Run<P>| run.x.iter().map(|x| x[0]).collect::<Vec<f64>>();
    let fig = Figure::new(
        "Fig. 4: uncontrolled, F_g = 0.028·square(2t) + 0.028 N, θ(0) = −π/2",
        vec![
            Panel::new(format!("(a) {}: θ against the course −π/4 … −3π/4", gas_label(p.run.spec.lp.gas)), "time t [s]", "crank angle θ [rad]")
                .with(Series::new("θ", p.run.t.clone(), th(&p.run)))
                .with(lim("−π/4", -PI / 4.0))
                .with(lim("−3π/4", -3.0 * PI / 4.0)),
            Panel::new(format!("(b) {}: θ, zoomed", gas_label(p.run.spec.lp.gas)), "time t [s]", "crank angle θ [rad]").with(Series::new("θ", p.run.t.clone(), th(&p.run))),
            Panel::new(format!("(c) {}: θ against the course", gas_label(o.run.spec.lp.gas)), "time t [s]", "crank angle θ [rad]")
                .with(Series::new("θ", o.run.t.clone(), th(&o.run)))
                .with(lim("−π/4", -PI / 4.0))
                .with(lim("−3π/4", -3.0 * PI / 4.0)),
            Panel::new("(d) the air force of eq. 13", "time t [s]", "F_g [N]").with(Series::new("F_g", p.run.t.clone(), p.run.gas_force())),
        ],
    );
    let svg = out.figure("fig4", &fig)?;
    let caption = format!(
        "θ(0) = −π/2, θ̇(0) = 0, 10 s, DOPRI5 (rtol 1e-9, atol 1e-12) stepping onto the 6 switching times. (a, b) {}; (c) {}. Dashed: the course −π/4 … −3π/4 of Fig. 3.",
        gas_label(p.run.spec.lp.gas),
        gas_label(o.run.spec.lp.gas)
    );
    Ok(fig_view("fig4", "Fig. 4 — the uncontrolled engine", caption, svg))
}

/// A closed loop's name in a legend, in words.
fn legend(key: &str) -> &'static str {
    match key {
        "fig5_printed" => "eq. 18 as printed",
        "fig5_deviation" => "linearized about P",
        "fig5_deviation_gas" => "linearized about P, with F_g",
        "fig6_nonlinear" => "nonlinear",
        "fig6_nonlinear_gas" => "nonlinear, with F_g",
        "fig6_torque" => "nonlinear, U as a raw torque",
        _ => "closed loop",
    }
}

/// A figure of closed loops: θ and θ̇ with the reference, e₁ over 0–10 s,
/// e₁ and e₂ over 5–10 s.
fn closed_fig<P>(title: &str, vs: &[&Variant<P>]) -> Figure {
    let mut pa = Panel::new("(a) crank angle and reference", "time t [s]", "θ [rad]");
    let mut pb = Panel::new("(b) crank speed and reference", "time t [s]", "dθ/dt [rad/s]");
    let mut pc = Panel::new("(c) error e1 = θ − θ*, 0–10 s", "time t [s]", "e1 [rad]");
    let mut pd = Panel::new("(d) error e1 in continuous operation, 5–10 s", "time t [s]", "e1 [rad]");
    let mut pe = Panel::new("(e) error e2 = dθ/dt − x2*, 5–10 s", "time t [s]", "e2 [rad/s]");
    for v in vs {
        let (t, x) = window(&v.run, 0.0, T_FIG);
        let (t5, x5) = window(&v.run, 5.0, T_FIG);
        let er = |t: &[f64], x: &[[f64; 2]], i: usize| t.iter().zip(x).map(|(t, x)| x[i] - reference(*t)[i]).collect::<Vec<f64>>();
        let name = legend(v.key);
        pa = pa.with(Series::new(name, t.clone(), x.iter().map(|x| x[0]).collect()));
        pb = pb.with(Series::new(name, t.clone(), x.iter().map(|x| x[1]).collect()));
        pc = pc.with(Series::new(name, t.clone(), er(&t, &x, 0)));
        pd = pd.with(Series::new(name, t5.clone(), er(&t5, &x5, 0)));
        pe = pe.with(Series::new(name, t5.clone(), er(&t5, &x5, 1)));
    }
    let tr: Vec<f64> = (0..=2000).map(|i| i as f64 * T_FIG / 2000.0).collect();
    pa = pa.with(Series::new("reference θ*", tr.clone(), tr.iter().map(|t| reference(*t)[0]).collect()).dashed());
    pb = pb.with(Series::new("reference dθ*/dt", tr.clone(), tr.iter().map(|t| reference(*t)[1]).collect()).dashed());
    Figure::new(title, vec![pa, pb, pc, pd, pe])
}

/// Figs. 5 and 6, and the steady error of every closed loop.
pub fn closed_loops<P>(out: &mut Out, r: &Results<P>) -> Result<Vec<FigureView>, ReportError> {
    let mut figures = Vec::new();
    let fig5 = [r.variant("fig5_printed"), r.variant("fig5_deviation"), r.variant("fig5_deviation_gas")];
    let svg = out.figure("fig5", &closed_fig("Fig. 5: linear closed loop, U of eq. 23, x(0) = (0, 0)", &fig5))?;
    figures.push(fig_view(
        "fig5",
        "Fig. 5 — the linear closed loop",
        "fig5_printed: eq. 18 exactly as printed (absolute coordinates); fig5_deviation: the derived model linearized about P in deviation coordinates; fig5_deviation_gas: the same with F_g of eq. 13 on the piston, entering through the linearization's B column of f_g (the caption's \"for the excitation (13)\"). Radau IIA, rtol 1e-9.".into(),
        svg,
    ));
    let fig6 = [r.variant("fig6_nonlinear"), r.variant("fig6_nonlinear_gas"), r.variant("fig6_torque")];
    let svg = out.figure("fig6", &closed_fig("Fig. 6: nonlinear closed loop, U of eq. 23, x(0) = (0, 0)", &fig6))?;
    figures.push(fig_view(
        "fig6",
        "Fig. 6 — the nonlinear closed loop",
        "fig6_nonlinear: the model's rhs with θ̈ = f(θ, θ̇) + U; fig6_nonlinear_gas: the same with F_g of eq. 13 on the piston; fig6_torque: U applied as a raw crank torque τ_u = U (N·m).".into(),
        svg,
    ));
    let from = r.variants[0].metrics.steady_from;
    let mut p1 = Panel::new("e1 over the last 3 reference periods of a 30 s run", "time t [s]", "e1 [rad]");
    for var in &r.variants {
        let (t, x) = window(&var.run, from, T_LONG);
        p1 = p1.with(Series::new(legend(var.key), t.clone(), t.iter().zip(&x).map(|(t, x)| x[0] - reference(*t)[0]).collect()));
    }
    let svg = out.figure("steady_error", &Figure::new("Steady tracking error, all closed loops", vec![p1]))?;
    figures.push(fig_view("steady_error", "Steady error of every closed loop", format!("e1 over t ∈ [{from:.3}, 30] s (3 periods of the reference)."), svg));
    figures.push(effort_fig(out, &[r.variant("fig6_nonlinear"), r.variant("fig6_nonlinear_gas")])?);
    Ok(figures)
}

/// The nonlinear closed loop's control effort (U and the crank torque
/// τ_u = M(θ)·U over 5–10 s), the model's outputs (the piston's position
/// and velocity) over 0–10 s, and the phase portrait θ̇ against θ.
fn effort_fig<P>(out: &mut Out, vs: &[&Variant<P>]) -> Result<FigureView, ReportError> {
    let mut pu = Panel::new("(a) control U in continuous operation, 5–10 s", "time t [s]", "U [rad/s²]");
    let mut pt = Panel::new("(b) crank torque τ_u = M(θ)·U, 5–10 s", "time t [s]", "τ_u [N·m]");
    let n_out = vs.first().map_or(0, |v| v.signals.outputs.len());
    let letters = ["c", "d", "e", "f", "g", "h"];
    let mut po: Vec<Panel> = (0..n_out.min(letters.len() - 1))
        .map(|i| {
            let o = &vs[0].signals.outputs[i];
            Panel::new(format!("({}) {}: {}", letters[i], o.name, o.description), "time t [s]", format!("{} [{}]", o.name, o.unit))
        })
        .collect();
    let mut pp = Panel::new(format!("({}) phase portrait, 0–10 s", letters[po.len()]), "crank angle θ [rad]", "dθ/dt [rad/s]");
    let mut peaks = Vec::new();
    for (n, v) in vs.iter().enumerate() {
        let name = legend(v.key);
        // The loops nearly coincide: the later ones dashed over the first.
        let line = |s: Series| if n == 0 { s } else { s.dashed() };
        let idx: Vec<usize> = (0..v.run.t.len()).filter(|&i| v.run.t[i] <= T_FIG + 1e-12).collect();
        let steady: Vec<usize> = idx.iter().copied().filter(|&i| v.run.t[i] >= 5.0 - 1e-12).collect();
        let pick = |ix: &[usize], s: &[f64]| ix.iter().map(|&i| s[i]).collect::<Vec<f64>>();
        let (t, t5) = (pick(&idx, &v.run.t), pick(&steady, &v.run.t));
        pu = pu.with(line(Series::new(name, t5.clone(), pick(&steady, &v.signals.u))));
        pt = pt.with(line(Series::new(name, t5.clone(), pick(&steady, &v.signals.tau_u))));
        for (p, o) in po.iter_mut().zip(&v.signals.outputs) {
            p.series.push(line(Series::new(name, t.clone(), pick(&idx, &o.values))));
        }
        pp = pp.with(line(Series::new(name, idx.iter().map(|&i| v.run.x[i][0]).collect(), idx.iter().map(|&i| v.run.x[i][1]).collect())));
        let peak = |s: &[f64]| idx.iter().map(|&i| s[i].abs()).fold(0.0, f64::max);
        peaks.push(format!("{name}: max |U| = {:.4e} rad/s², max |τ_u| = {:.4e} N·m", peak(&v.signals.u), peak(&v.signals.tau_u)));
    }
    let tr: Vec<f64> = (0..=400).map(|i| i as f64 * PI / 400.0).collect();
    pp = pp.with(Series::new("reference", tr.iter().map(|t| reference(*t)[0]).collect(), tr.iter().map(|t| reference(*t)[1]).collect()).dashed());
    let mut panels = vec![pu, pt];
    panels.extend(po);
    panels.push(pp);
    let svg = out.figure("fig6_effort", &Figure::new("Fig. 6: control effort, piston motion and phase portrait", panels))?;
    let caption = format!(
        "The nonlinear closed loop of Fig. 6 without and with F_g. U is the paper's control, an angular acceleration; τ_u = M(θ)·U is the torque on the crank that produces it (the model's mass matrix). Over 0–10 s, from x(0) = (0, 0): {}. The piston's position and velocity are the model's outputs; the phase portrait ends on the reference's ellipse (dashed).",
        peaks.join("; ")
    );
    Ok(fig_view("fig6_effort", "Fig. 6 — control effort, piston and phase portrait", caption, svg))
}

/// A one-at-a-time CSV table: parameter, change (%), value (SI, the
/// parameter's unit), steady mean, amplitude, max |e₁| over 5–10 s and
/// steady peak (rad).
fn one_at_a_time_table<P: Parameters>(study: &[OneAtATime<P>]) -> Table {
    let mut table = Table::new([
        ("parameter", ""),
        ("change", "%"),
        ("value", "kg or m or N*m*s"),
        ("steady mean e1", "rad"),
        ("steady amplitude e1", "rad"),
        ("max |e1| over 5-10 s", "rad"),
        ("steady peak |e1|", "rad"),
    ]);
    for row_ in study {
        for c in &row_.results {
            let val = engine::param(&c.case.params, row_.parameter);
            let mut cells = vec![Cell::from(row_.parameter)];
            cells.extend([c.case.change_a * 100.0, val, c.metrics.steady_mean_e1, c.metrics.steady_amp_e1, c.metrics.max_e1_5_10, c.metrics.steady_peak_e1].map(Cell::Number));
            table.push(cells);
        }
    }
    table
}

/// The one-at-a-time study (both conventions of τ_u) and the l2 × m3 grid:
/// CSV files and figures.
pub fn sweep<P: Parameters>(out: &mut Out, r: &Results<P>) -> Result<Vec<FigureView>, ReportError> {
    let sw = &r.sweep;
    let mut figures = Vec::new();
    let mut pa = Panel::new("(a) steady amplitude of e1 (half peak-to-peak), τ = M_nominal·U", "parameter change [%]", "amplitude of e1 [mrad]");
    let mut pb = Panel::new("(b) steady mean of e1, τ = M_nominal·U", "parameter change [%]", "mean of e1 [mrad]");
    let mut pc = Panel::new("(c) steady amplitude of e1, τ = M_true·U", "parameter change [%]", "amplitude of e1 [mrad]");
    for row_ in &sw.one_at_a_time {
        let xs: Vec<f64> = row_.results.iter().map(|c| c.case.change_a * 100.0).collect();
        pa = pa.with(Series::new(row_.parameter, xs.clone(), row_.results.iter().map(|c| c.metrics.steady_amp_e1 * 1e3).collect()));
        pb = pb.with(Series::new(row_.parameter, xs, row_.results.iter().map(|c| c.metrics.steady_mean_e1 * 1e3).collect()));
    }
    for row_ in &sw.one_at_a_time_true_mass {
        let xs: Vec<f64> = row_.results.iter().map(|c| c.case.change_a * 100.0).collect();
        pc = pc.with(Series::new(row_.parameter, xs, row_.results.iter().map(|c| c.metrics.steady_amp_e1 * 1e3).collect()));
    }
    out.csv("sweep_one_at_a_time.csv", &one_at_a_time_table(&sw.one_at_a_time))?;
    out.csv("sweep_one_at_a_time_true_mass.csv", &one_at_a_time_table(&sw.one_at_a_time_true_mass))?;
    let svg = out.figure("sweep_one_at_a_time", &Figure::new("Parametric error: one parameter at a time, gains fixed at the nominal design", vec![pa, pb, pc]))?;
    figures.push(fig_view(
        "sweep_one_at_a_time",
        "Parametric error, one parameter at a time",
        "The nonlinear closed loop of Fig. 6 with each of m2, m3, m4, l2, l3, b changed by −20, −10, 0, +10, +20 %, gains at the nominal values. (a, b) the controller converts U into torque with the nominal mass matrix, τ_u = M_nominal(θ)·U; (c) with the plant's own, τ_u = M_true(θ)·U (U an acceleration of the true plant).".into(),
        svg,
    ));
    let z: Vec<Vec<f64>> = sw.grid.iter().map(|r| r.iter().map(|c| c.metrics.steady_amp_e1 * 1e3).collect()).collect();
    let mut grid = Table::new([("l2", "m"), ("m3", "kg"), ("steady mean e1", "rad"), ("steady amplitude e1", "rad")]);
    for (i, r_) in sw.grid.iter().enumerate() {
        for (j, c) in r_.iter().enumerate() {
            grid.push_numbers([sw.grid_l2[i], sw.grid_m3[j], c.metrics.steady_mean_e1, c.metrics.steady_amp_e1]);
        }
    }
    out.csv("sweep_l2_m3.csv", &grid)?;
    let (l2, m3) = (engine::param(&r.options.params, "l2"), engine::param(&r.options.params, "m3"));
    let map = Heatmap::new("Steady error amplitude over l2 × m3 (±20 %)", "crank length l2 [m]", "rod mass m3 [kg]", "amplitude of e1 [mrad]", sw.grid_l2.clone(), sw.grid_m3.clone(), z)
        .with_marker(l2, m3, "nominal");
    let svg = out.heatmap("sweep_l2_m3", &map)?;
    let caption = format!("{}×{} grid over ±20 % of l2 and m3, the other parameters nominal; τ_u = M_nominal(θ)·U. The ring marks the nominal design (l2 = {l2} m, m3 = {m3} kg).", sw.grid_l2.len(), sw.grid_m3.len());
    figures.push(fig_view("sweep_l2_m3", "Parametric error over l2 × m3", caption, svg));
    Ok(figures)
}

/// `stiffness.csv`: the work of every run of the stiffness comparison.
pub fn stiffness_csv<P>(out: &mut Out, r: &Results<P>) -> Result<(), ReportError> {
    let mut table = Table::new([
        ("row (see report)", "1"),
        ("accepted steps", "1"),
        ("rejected steps", "1"),
        ("RHS evaluations", "1"),
        ("Jacobian evaluations", "1"),
        ("LU decompositions", "1"),
        ("wall time", "ms"),
        ("max |dtheta| vs Radau", "rad"),
    ]);
    for (i, s) in r.stiff.iter().enumerate() {
        let st = s.run.stats;
        table.push_numbers([i as f64, st.accepted_steps as f64, st.rejected_steps as f64, st.rhs_evals as f64, st.jacobian_evals as f64, st.lu_decompositions as f64, s.run.wall.as_secs_f64() * 1e3, s.max_dtheta]);
    }
    out.csv("stiffness.csv", &table)
}

/// Beyond the paper: e₁ and the crank torque τ_u of the three control laws
/// on Fig. 6's task, over the steady window (the nominal plant, no F_g).
pub fn controllers<P>(out: &mut Out, r: &Results<P>) -> Result<FigureView, ReportError> {
    let mut pe = Panel::new("(a) error e1 = θ − θ* over the last 3 reference periods", "time t [s]", "e1 [rad]");
    let mut pt = Panel::new("(b) crank torque τ_u over the last 3 reference periods", "time t [s]", "τ_u [N·m]");
    for (n, e) in r.controllers.entries.iter().enumerate() {
        let t: Vec<f64> = e.trace.iter().map(|s| s[0]).collect();
        let line = |s: Series| if n == 0 { s } else { s.dashed() };
        pe = pe.with(line(Series::new(e.law.name(), t.clone(), e.trace.iter().map(|s| s[1]).collect())));
        pt = pt.with(line(Series::new(e.law.name(), t, e.trace.iter().map(|s| s[2]).collect())));
    }
    let fig = Figure::new("Beyond the paper: three control laws on Fig. 6's task (nonlinear, no F_g)", vec![pe, pt]);
    let svg = out.figure("controllers", &fig)?;
    Ok(fig_view(
        "controllers",
        "Three control laws on Fig. 6's task",
        "The nominal nonlinear engine from x(0) = (0, 0), Q = 10⁴·I, R = 10⁻³ on B = [0, 1]ᵀ for every law, τ_u = M_nominal(θ)·U. The feedforward's torque moves the engine exactly along the reference, so its error is that of the integration; the torques of the three laws nearly coincide (dashed over solid).".into(),
        svg,
    ))
}
