//! Simulation of any mechanism behind the [`Mechanism`] trait: a generated
//! module or a run-time model, with inputs given as functions of time.
//!
//! The state is x = [q, q̇] (SI units); the integrators are those of
//! [`lagrangen_numerics::ode`] (Radau IIA with the model's Jacobian, DOPRI5, DOP853),
//! with breakpoints at the switches of `square` and `step` inputs, and
//! output on a uniform grid.
//!
//! Along the trajectory it records the outputs, the total energy E = T + V
//! (J), the input power P_in = q̇ᵀ·Q_u (W), where Q_u = B_q(q)·u is the
//! generalized force of the inputs, recovered as M·∂q̈/∂u·u (the model's
//! inputs enter linearly), and dE/dt by central differences of E on the
//! grid. Without inputs and damping, E is constant, and its drift measures
//! the integration error.

use std::path::{Path, PathBuf};

use lagrangen_runtime::{Kind, Mechanism};
use nalgebra::DMatrix;

use lagrangen_numerics::ode::{self, AdaptiveOptions};
use lagrangen_plot::{Figure, Panel, Series};
use lagrangen_numerics::timefn::TimeFn;
use lagrangen_report::Table;
use lagrangen_report::page::{Fact, FigureView, Item, Page, Section};

use crate::StudyError;

/// The integration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Radau IIA of order 5 with the model's Jacobian (stiff problems).
    Radau,
    /// Dormand–Prince 5(4).
    Dopri5,
    /// Dormand–Prince 8(5,3).
    Dop853,
}

impl Method {
    /// The method's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Radau => "radau",
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
        }
    }
}

/// What to simulate and how.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// End time, s (start at 0).
    pub t_end: f64,
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    /// Samples on the output grid, including both ends.
    pub samples: usize,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions { t_end: 10.0, method: Method::Radau, rtol: 1e-9, atol: 1e-12, samples: 1001 }
    }
}

/// A simulated trajectory on a uniform time grid.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Times, s.
    pub t: Vec<f64>,
    /// States x = [q, q̇] at each time.
    pub x: Vec<Vec<f64>>,
    /// Inputs at each time.
    pub u: Vec<Vec<f64>>,
    /// Named outputs at each time.
    pub outputs: Vec<Vec<f64>>,
    /// Total energy, J.
    pub energy: Vec<f64>,
    /// Input power q̇ᵀ·Q_u, W.
    pub input_power: Vec<f64>,
    /// dE/dt by central differences on the grid (one-sided at the ends), W.
    pub energy_rate: Vec<f64>,
    /// Right-hand side evaluations, Jacobians, steps.
    pub stats: ode::OdeStats,
}

impl Trajectory {
    /// max |E(t) − E(0)| / |E(0)|: the relative energy drift (meaningful
    /// without inputs and damping, and E(0) away from zero).
    pub fn energy_drift(&self) -> f64 {
        let e0 = self.energy[0];
        self.energy.iter().fold(0.0f64, |m, e| m.max((e - e0).abs())) / e0.abs().max(f64::MIN_POSITIVE)
    }
}

impl Trajectory {
    /// Keeps the first `len` samples only.
    pub fn truncate(&mut self, len: usize) {
        self.t.truncate(len);
        self.x.truncate(len);
        self.u.truncate(len);
        self.outputs.truncate(len);
        self.energy.truncate(len);
        self.input_power.truncate(len);
        self.energy_rate.truncate(len);
    }
}

/// Where a coordinate first lies outside its declared range.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeExit {
    /// The coordinate (its index).
    pub coordinate: usize,
    /// The first sample outside (its index).
    pub sample: usize,
    /// Its time, s.
    pub t: f64,
    /// The coordinate's value there (its SI unit).
    pub value: f64,
    /// The declared range `[low, high]`.
    pub range: [f64; 2],
}

/// The first sample at which each coordinate lies outside its range
/// (`ranges[i]`; `None`: no range), by more than 10⁻¹² of the range's
/// scale, ordered by time.
pub fn range_exits(traj: &Trajectory, ranges: &[Option<[f64; 2]>]) -> Vec<RangeExit> {
    let mut exits: Vec<RangeExit> = ranges
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let [lo, hi] = (*r)?;
            let tol = 1e-12 * lo.abs().max(hi.abs()).max(1.0);
            let k = traj.x.iter().position(|x| !(x[i] >= lo - tol && x[i] <= hi + tol))?;
            Some(RangeExit { coordinate: i, sample: k, t: traj.t[k], value: traj.x[k][i], range: [lo, hi] })
        })
        .collect();
    exits.sort_by(|a, b| a.sample.cmp(&b.sample).then(a.coordinate.cmp(&b.coordinate)));
    exits
}

/// Integrates `model` from `x0` over [0, t_end] with inputs `inputs` (one
/// per model input, in the model's order).
pub fn simulate<M: Mechanism + Sync>(
    model: &M,
    p: &M::Params,
    x0: &[f64],
    inputs: &[TimeFn],
    opts: &SimOptions,
) -> Result<Trajectory, StudyError> {
    let (n, nx, nu) = (model.nq(), model.nx(), model.nu());
    if x0.len() != nx {
        return Err(StudyError::InitialState { got: x0.len(), want: nx });
    }
    if inputs.len() != nu {
        return Err(StudyError::Inputs { got: inputs.len(), want: nu });
    }
    if !(opts.t_end > 0.0 && opts.t_end.is_finite()) {
        return Err(StudyError::EndTime(opts.t_end));
    }
    let samples = opts.samples.max(2);
    let grid: Vec<f64> = (0..samples).map(|k| opts.t_end * k as f64 / (samples - 1) as f64).collect();
    let mut breaks: Vec<f64> = inputs.iter().flat_map(|f| f.breakpoints(0.0, opts.t_end)).collect();
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let aopts = AdaptiveOptions::default().tolerances(opts.rtol, opts.atol).breakpoints(breaks).grid(grid);
    // Between two breakpoints every input is smooth; at a segment's ends a
    // switching signal takes that segment's value, and a smooth factor of
    // the same input (`step(t - 1)*sin(5*t)`) is still followed.
    let u_seg = |seg: &ode::Segment, t: f64| -> Vec<f64> {
        let t = seg.inside(t);
        inputs.iter().map(|f| f.at(t)).collect()
    };
    let rhs = |seg: &ode::Segment, t: f64, x: &[f64], dx: &mut [f64]| model.rhs(x, &u_seg(seg, t), p, dx);
    let integrate = |t0: f64, x0: &[f64], t1: f64, aopts: &AdaptiveOptions| match opts.method {
        Method::Dopri5 => ode::dopri5_segmented(rhs, t0, x0, t1, aopts),
        Method::Dop853 => ode::dop853_segmented(rhs, t0, x0, t1, aopts),
        Method::Radau => {
            let mut jx = vec![0.0; nx * nx];
            let jac = move |seg: &ode::Segment, t: f64, x: &[f64], jm: &mut DMatrix<f64>| {
                model.jacobian_x(x, &u_seg(seg, t), p, &mut jx);
                for i in 0..nx {
                    for j in 0..nx {
                        jm[(i, j)] = jx[i * nx + j];
                    }
                }
            };
            ode::radau5_segmented(rhs, jac, t0, x0, t1, aopts)
        }
    };
    let sol = if model.constraint_count() == 0 { integrate(0.0, x0, opts.t_end, &aopts)? } else { projected(model, p, x0, &aopts, integrate)? };
    // The signals on the grid (at a switching time, the value after it).
    let u: Vec<Vec<f64>> = sol.t.iter().map(|&t| inputs.iter().map(|f| f.at(t)).collect()).collect();
    let no = model.count(Kind::Output);
    let outputs: Vec<Vec<f64>> = sol.x.iter().map(|x| (0..no).map(|i| model.output(i, x, p).unwrap_or(f64::NAN)).collect()).collect();
    let energy: Vec<f64> = sol.x.iter().map(|x| model.energy(x, p)).collect();
    let mut m = vec![0.0; n * n];
    let mut ju = vec![0.0; nx * nu];
    let input_power: Vec<f64> = sol
        .x
        .iter()
        .zip(&u)
        .map(|(x, uk)| {
            if nu == 0 {
                return 0.0;
            }
            model.mass_matrix(&x[..n], p, &mut m);
            model.jacobian_u(x, uk, p, &mut ju);
            // Q_u = M·(∂q̈/∂u)·u; P = q̇ᵀ·Q_u.
            let acc: Vec<f64> = (0..n).map(|i| (0..nu).map(|j| ju[(n + i) * nu + j] * uk[j]).sum()).collect();
            (0..n).map(|i| x[n + i] * (0..n).map(|j| m[i * n + j] * acc[j]).sum::<f64>()).sum()
        })
        .collect();
    let k = sol.t.len();
    let energy_rate: Vec<f64> = (0..k)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(k - 1));
            (energy[b] - energy[a]) / (sol.t[b] - sol.t[a])
        })
        .collect();
    Ok(Trajectory { t: sol.t, x: sol.x, u, outputs, energy, input_power, energy_rate, stats: sol.stats })
}

/// A closed chain's integration: from one grid time to the next, each end
/// projected onto the constraint manifold ([`Mechanism::project`]) before
/// the next interval starts from it, so that the drift of the constraints
/// stays at the integrator's tolerance instead of growing over the run.
fn projected<M: Mechanism>(
    model: &M,
    p: &M::Params,
    x0: &[f64],
    aopts: &AdaptiveOptions,
    mut integrate: impl FnMut(f64, &[f64], f64, &AdaptiveOptions) -> Result<ode::OdeSolution, ode::OdeError>,
) -> Result<ode::OdeSolution, StudyError> {
    let ode::Output::Grid(grid) = &aopts.output else { unreachable!("simulate asks for a grid") };
    let mut x = x0.to_vec();
    model.project(&mut x, p);
    let mut sol = ode::OdeSolution { t: vec![grid[0]], x: vec![x.clone()], step_times: vec![grid[0]], stats: ode::OdeStats::default() };
    let steps = AdaptiveOptions { output: ode::Output::Steps, ..aopts.clone() };
    for w in grid.windows(2) {
        let part = integrate(w[0], &x, w[1], &steps)?;
        x = part.last().map(|(_, x)| x.to_vec()).unwrap_or(x);
        model.project(&mut x, p);
        let s = &mut sol.stats;
        let t = &part.stats;
        s.rhs_evals += t.rhs_evals;
        s.jacobian_evals += t.jacobian_evals;
        s.accepted_steps += t.accepted_steps;
        s.rejected_steps += t.rejected_steps;
        s.lu_decompositions += t.lu_decompositions;
        s.segments += t.segments;
        sol.step_times.extend(part.step_times.iter().skip(1));
        sol.t.push(w[1]);
        sol.x.push(x.clone());
    }
    Ok(sol)
}

/// The (name, unit) columns of a kind of the model's variables (a unit
/// the model leaves empty is `1`).
pub fn columns<M: Mechanism>(model: &M, kind: Kind) -> Vec<(String, String)> {
    (0..model.count(kind))
        .filter_map(|i| model.variable(kind, i))
        .map(|v| (v.name.to_string(), if v.unit.is_empty() { "1".to_string() } else { v.unit.to_string() }))
        .collect()
}

/// A table whose first column is the time, s, then `rest`.
fn timed(rest: Vec<(String, String)>) -> Table {
    Table::new(std::iter::once(("t".to_string(), "s".to_string())).chain(rest))
}

/// What [`write()`] wrote.
pub struct Written {
    pub files: Vec<PathBuf>,
}

/// Writes the trajectory (CSV with units), the outputs, the energy and the
/// power balance, figures (SVG and PNG), the mechanism in motion (with the
/// parameters `p` of the simulation, [`crate::motion`]) and a short report
/// (md and html) into `out`.
pub fn write<M: Mechanism>(model: &M, p: &M::Params, traj: &Trajectory, opts: &SimOptions, setup: &[String], out: &Path) -> Result<Written, StudyError> {
    let motion = crate::motion::write(model, p, traj, out)?;
    let mut files: Vec<PathBuf> = motion.as_ref().map(|m| m.files.clone()).unwrap_or_default();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), StudyError> {
        let path = out.join(name);
        std::fs::write(&path, bytes).map_err(|source| StudyError::Write { path: path.clone(), source })?;
        files.push(path);
        Ok(())
    };
    let mut trajectory = timed(columns(model, Kind::State).into_iter().chain(columns(model, Kind::Input)).collect());
    let mut outputs = timed(columns(model, Kind::Output));
    let mut energy = timed(["energy", "input power", "dE/dt", "dissipated power"].iter().zip(["J", "W", "W", "W"]).map(|(n, u)| (n.to_string(), u.to_string())).collect());
    for k in 0..traj.t.len() {
        trajectory.push_numbers(std::iter::once(traj.t[k]).chain(traj.x[k].iter().copied()).chain(traj.u[k].iter().copied()));
        outputs.push_numbers(std::iter::once(traj.t[k]).chain(traj.outputs[k].iter().copied()));
        energy.push_numbers([traj.t[k], traj.energy[k], traj.input_power[k], traj.energy_rate[k], traj.input_power[k] - traj.energy_rate[k]]);
    }
    put("trajectory.csv", trajectory.to_csv().as_bytes())?;
    put("outputs.csv", outputs.to_csv().as_bytes())?;
    put("energy.csv", energy.to_csv().as_bytes())?;
    // Figures.
    let n = model.nq();
    let series = |kind: Kind, col: &dyn Fn(usize, usize) -> f64, count: usize, offset: usize| -> Vec<Series> {
        (0..count)
            .map(|i| {
                let v = model.variable(kind, offset + i).unwrap();
                Series::new(format!("{} [{}]", v.name, v.unit), traj.t.clone(), (0..traj.t.len()).map(|k| col(k, offset + i)).collect())
            })
            .collect()
    };
    let mut panels = Vec::new();
    let mut coords = Panel::new("coordinates", "time t [s]", "q");
    coords.series = series(Kind::State, &|k, i| traj.x[k][i], n, 0);
    panels.push(coords);
    let mut vels = Panel::new("velocities", "time t [s]", "q̇");
    vels.series = series(Kind::State, &|k, i| traj.x[k][i], n, n);
    panels.push(vels);
    if model.nu() > 0 {
        let mut p = Panel::new("inputs", "time t [s]", "u");
        p.series = series(Kind::Input, &|k, i| traj.u[k][i], model.nu(), 0);
        panels.push(p);
    }
    if model.count(Kind::Output) > 0 {
        let mut p = Panel::new("outputs", "time t [s]", "y");
        p.series = series(Kind::Output, &|k, i| traj.outputs[k][i], model.count(Kind::Output), 0);
        panels.push(p);
    }
    panels.push(Panel::new("energy", "time t [s]", "E [J]").with(Series::new("total energy E = T + V", traj.t.clone(), traj.energy.clone())));
    panels.push(
        Panel::new("power balance", "time t [s]", "power [W]")
            .with(Series::new("input power q̇ᵀQ_u", traj.t.clone(), traj.input_power.clone()))
            .with(Series::new("dE/dt", traj.t.clone(), traj.energy_rate.clone()).dashed()),
    );
    let fig = Figure::new(format!("{}: simulation over {} s ({})", model.name(), opts.t_end, opts.method.name()), panels);
    let svg = lagrangen_plot::render_svg(&fig)?;
    let png = lagrangen_plot::render_png(&fig)?;
    put("simulation.svg", svg.as_bytes())?;
    put("simulation.png", &png)?;
    // Report: report.md and report.html from the one template family.
    let page = report_page(model, traj, opts, setup, &svg, motion.as_ref().map(|m| m.html.as_str()));
    let md = page.markdown().map_err(|e| StudyError::Template { file: "report.md", message: e.to_string() })?;
    put("report.md", md.as_bytes())?;
    let html = page.html().map_err(|e| StudyError::Template { file: "report.html", message: e.to_string() })?;
    put("report.html", html.as_bytes())?;
    Ok(Written { files })
}

/// The report of a simulation: the run's settings and work, the energy
/// balance (J), the figure and, when the model has a drawing, the mechanism
/// in motion (`motion`: the animation's HTML block, [`crate::motion`]).
fn report_page<M: Mechanism>(model: &M, traj: &Trajectory, opts: &SimOptions, setup: &[String], svg: &str, motion: Option<&str>) -> Page {
    let drift = traj.energy_drift();
    let mut facts = vec![
        Fact::new("method", format!("{} (rtol {:e}, atol {:e})", opts.method.name(), opts.rtol, opts.atol)),
        Fact::new("time", format!("0 to {} s, {} samples", opts.t_end, traj.t.len())),
    ];
    facts.extend(setup.iter().map(|s| Fact::new("setting", s.clone())));
    facts.push(Fact::new("right-hand sides", traj.stats.rhs_evals.to_string()));
    let (e0, e1) = (traj.energy[0], traj.energy[traj.energy.len() - 1]);
    let energy = vec![
        Fact::new("energy E(0), E(end)", format!("{e0:.9e} J, {e1:.9e} J")),
        Fact::new("relative energy drift max|E − E(0)|/|E(0)|", format!("{drift:.3e}")),
    ];
    let motion = motion.map(|html| {
        Section::new("motion", "The mechanism in motion")
            .with(Item::Html { html: html.to_string(), markdown: "![animation](animation.svg)\n\nFrames for print: `animation.png`.".into() })
    });
    Page {
        title: format!("Simulation of {}", model.name()),
        lead: vec![format!("Model {}, integrated through the Mechanism trait.", model.name())],
        summary: vec![Fact::new("relative energy drift", format!("{drift:.3e}")), Fact::new("time", format!("0 to {} s", opts.t_end))],
        sections: vec![
            Section::new("run", "The run").with(Item::Facts(facts)),
            Section::new("energy", "Energy balance")
                .with(Item::math("E = T + V, \\quad \\frac{dE}{dt} = \\dot{q}^{\\top} Q_{u} - P_{d}"))
                .with(Item::Para("T is the kinetic and V the potential energy; Q_u the generalized forces of the inputs; P_d the power dissipated by damping. The drift measures the integration error only without inputs and damping (b = 0, u = 0).".into()))
                .with(Item::Facts(energy)),
            Section::new("figure", "Trajectories").with(Item::Figure(FigureView::new(
                "simulation",
                "Simulation",
                "Coordinates, velocities, inputs, outputs, energy and power balance over time. Data: trajectory.csv (t, x = [q, q̇], u), outputs.csv, energy.csv (E, input power, dE/dt, dissipated power).",
                svg,
            ))),
        ]
        .into_iter()
        .chain(motion)
        .collect(),
    }
}
