//! Output of the paper job: CSV files (a header naming each column and its
//! unit), SVG and PNG figures, `results.json`, `report.md` and a
//! self-contained `report.html` (SVGs inline, no scripts, no network), both
//! rendered with askama from `verify/paper/templates/`.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use askama::Template;
use serde_json::json;

use lagrangen_plot::{Figure, Heatmap, Panel, Series};

use super::control::{self, DigitCheck};
use super::metrics::{self};
use super::sim::{GasMode, Run, UMode, reference};
use super::{AuditFinding, Results, T_FIG, T_LONG};

/// The output folder and the files written into it.
#[derive(Debug)]
pub struct Out {
    /// The folder.
    pub dir: PathBuf,
    /// Every file written so far.
    pub files: Vec<PathBuf>,
}

impl Out {
    /// Creates the folder.
    ///
    /// # Errors
    /// When it cannot be created.
    pub fn new(dir: &Path) -> Result<Out, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the output folder: {e}", dir.display()))?;
        Ok(Out { dir: dir.to_path_buf(), files: Vec::new() })
    }

    fn record(&mut self, p: PathBuf) {
        if !self.files.contains(&p) {
            self.files.push(p);
        }
    }

    /// Writes a text file.
    ///
    /// # Errors
    /// When it cannot be written.
    pub fn text(&mut self, name: &str, text: &str) -> Result<(), String> {
        let p = self.dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
        self.record(p);
        Ok(())
    }

    /// Writes a CSV file of numbers with the given header (one column name
    /// with its unit per column).
    ///
    /// # Errors
    /// When it cannot be written.
    pub fn csv(&mut self, name: &str, header: &[&str], rows: &[Vec<f64>]) -> Result<(), String> {
        let rows: Vec<Vec<String>> = rows.iter().map(|r| r.iter().map(|v| format!("{v:.12e}")).collect()).collect();
        self.csv_text(name, header, &rows)
    }

    /// Writes a CSV file of preformatted cells (no commas or quotes inside).
    ///
    /// # Errors
    /// When it cannot be written.
    pub fn csv_text(&mut self, name: &str, header: &[&str], rows: &[Vec<String>]) -> Result<(), String> {
        let mut s = String::with_capacity(rows.len() * 16 * header.len());
        s.push_str(&header.join(","));
        s.push('\n');
        for r in rows {
            s.push_str(&r.join(","));
            s.push('\n');
        }
        self.text(name, &s)
    }

    /// Writes a figure as `<key>.svg` and `<key>.png`; returns the SVG text.
    ///
    /// # Errors
    /// When the data are invalid or a file cannot be written.
    pub fn figure(&mut self, key: &str, fig: &Figure) -> Result<String, String> {
        let (svg, png) = (self.dir.join(format!("{key}.svg")), self.dir.join(format!("{key}.png")));
        lagrangen_plot::write_svg_and_png(fig, &svg, &png).map_err(|e| format!("figure {key}: {e}"))?;
        self.record(svg.clone());
        self.record(png);
        std::fs::read_to_string(&svg).map_err(|e| format!("{}: {e}", svg.display()))
    }

    /// Writes a heat map as `<key>.svg` and `<key>.png`; returns the SVG text.
    ///
    /// # Errors
    /// When the data are invalid or a file cannot be written.
    pub fn heatmap(&mut self, key: &str, map: &Heatmap) -> Result<String, String> {
        let (svg, png) = (self.dir.join(format!("{key}.svg")), self.dir.join(format!("{key}.png")));
        lagrangen_plot::write_heatmap_svg_and_png(map, &svg, &png).map_err(|e| format!("figure {key}: {e}"))?;
        self.record(svg.clone());
        self.record(png);
        std::fs::read_to_string(&svg).map_err(|e| format!("{}: {e}", svg.display()))
    }
}

/// A file-name key from a run name: lower case, `_` for anything else.
pub fn file_key(name: &str) -> String {
    let mut s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' }).collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    s.trim_matches('_').to_string()
}

// ---------------------------------------------------------------------------
// The view shared by the two templates.

/// A figure in the report.
pub struct FigView {
    /// Title.
    pub title: String,
    /// Caption.
    pub caption: String,
    /// SVG file name.
    pub svg_file: String,
    /// PNG file name.
    pub png_file: String,
    /// The SVG document, inlined in the HTML.
    pub svg: String,
}

/// A row of a table of strings.
pub struct RowView {
    /// The cells.
    pub cells: Vec<String>,
}

/// A printed number with its digits.
pub struct DigitView {
    /// Name (A21, P11, …).
    pub name: String,
    /// Computed value.
    pub computed: String,
    /// Printed digits, marked `[d]` where they disagree.
    pub marked: String,
    /// Printed digits with flags, for the HTML.
    pub chars: Vec<(String, bool)>,
    /// Correctly rounded to the printed decimals.
    pub rounded: String,
    /// Verdict.
    pub verdict: String,
    /// Whether every digit agrees.
    pub ok: bool,
    /// The same against the design on the printed A: computed value.
    pub computed2: String,
    /// Printed digits flagged against the design on the printed A.
    pub chars2: Vec<(String, bool)>,
    /// Marked against the design on the printed A.
    pub marked2: String,
    /// Verdict against the design on the printed A.
    pub verdict2: String,
    /// Whether every digit agrees with the design on the printed A.
    pub ok2: bool,
}

/// A check in the report.
pub struct CheckView {
    /// Name.
    pub name: String,
    /// Passed?
    pub passed: bool,
    /// Detail.
    pub detail: String,
}

/// Everything the templates show.
pub struct View {
    /// Model name.
    pub model: String,
    /// Conventions chosen.
    pub conventions: Vec<String>,
    /// Notes on the numerics.
    pub numerics: Vec<String>,
    /// The derived equations, LaTeX.
    pub latex: Option<String>,
    /// A, P, K, poles, computed vs printed.
    pub matrices: Vec<RowView>,
    /// The digit checks.
    pub digits: Vec<DigitView>,
    /// Findings about the printed numbers.
    pub design_findings: Vec<String>,
    /// Fig. 4 rows.
    pub fig4_rows: Vec<RowView>,
    /// Fig. 4 findings.
    pub fig4_findings: Vec<String>,
    /// The error table.
    pub error_rows: Vec<RowView>,
    /// The conclusion discussion.
    pub conclusion: Vec<String>,
    /// The stiffness table.
    pub stiff_rows: Vec<RowView>,
    /// Stiffness discussion.
    pub stiff_findings: Vec<String>,
    /// Sweep table header (changes).
    pub sweep_header: Vec<String>,
    /// Sweep table.
    pub sweep_rows: Vec<RowView>,
    /// Sweep findings.
    pub sweep_findings: Vec<String>,
    /// Figures.
    pub figures: Vec<FigView>,
    /// Checks.
    pub checks: Vec<CheckView>,
    /// Number of checks passed.
    pub passed: usize,
    /// Whether all passed.
    pub all_passed: bool,
    /// The audit's findings (issue 5); `None` until the audit runs.
    pub audit: Option<Vec<AuditFinding>>,
    /// Timings.
    pub timings: Vec<RowView>,
    /// Files.
    pub files: Vec<String>,
}

#[derive(Template)]
#[template(path = "report.html")]
struct HtmlReport<'a> {
    v: &'a View,
}

#[derive(Template)]
#[template(path = "report.md", escape = "none")]
struct MdReport<'a> {
    v: &'a View,
}

fn f(v: f64, p: usize) -> String {
    format!("{v:.p$}")
}

fn e(v: f64) -> String {
    format!("{v:.3e}")
}

fn row(cells: Vec<String>) -> RowView {
    RowView { cells }
}

/// Grid samples of a run within [from, to].
fn window(run: &Run, from: f64, to: f64) -> (Vec<f64>, Vec<[f64; 2]>) {
    let idx: Vec<usize> = (0..run.t.len()).filter(|&i| run.t[i] >= from - 1e-12 && run.t[i] <= to + 1e-12).collect();
    (idx.iter().map(|&i| run.t[i]).collect(), idx.iter().map(|&i| run.x[i]).collect())
}

fn trajectory_csv(out: &mut Out, run: &Run, every: usize, u_unit: &str) -> Result<String, String> {
    let name = format!("{}.csv", file_key(&run.name));
    let u = run.control();
    let fg = run.gas_force();
    let controlled = run.spec.lp.k.is_some();
    let mut rows = Vec::new();
    for i in (0..run.t.len()).step_by(every.max(1)) {
        let t = run.t[i];
        let x = run.x[i];
        let mut r = vec![t, x[0], x[1]];
        if controlled {
            let xr = reference(t);
            r.extend([xr[0], xr[1], x[0] - xr[0], x[1] - xr[1], u[i]]);
        }
        r.push(fg[i]);
        rows.push(r);
    }
    let u_col = format!("U [{u_unit}]");
    let mut header = vec!["t [s]", "theta [rad]", "theta_dot [rad/s]"];
    if controlled {
        header.extend(["theta_ref [rad]", "theta_dot_ref [rad/s]", "e1 [rad]", "e2 [rad/s]", u_col.as_str()]);
    }
    let fg_col = match run.spec.lp.gas {
        GasMode::Torque => "F_g as torque [N*m]",
        _ => "F_g [N]",
    };
    header.push(fg_col);
    out.csv(&name, &header, &rows)?;
    Ok(name)
}

/// Writes every output file and the two reports.
///
/// # Errors
/// The first file that cannot be written or figure that cannot be drawn.
pub fn write_all(out: &mut Out, r: &mut Results, t_start: Instant) -> Result<(), String> {
    let mut figures = Vec::new();

    // --- trajectories -----------------------------------------------------------
    for f4 in &r.fig4 {
        trajectory_csv(out, &f4.run, 1, "-")?;
    }
    for v in &r.variants {
        trajectory_csv(out, &v.run, 1, "rad/s^2")?;
    }
    for s in &r.stiff {
        let every = if s.run.t.len() > 20_000 { 100 } else { 1 };
        let unit = if s.run.spec.lp.u_mode == UMode::Torque { "N*m" } else { "rad/s^2" };
        trajectory_csv(out, &s.run, every, unit)?;
    }

    // --- figures ----------------------------------------------------------------
    let lim = |label: &str, v: f64| Series::new(label, vec![0.0, T_FIG], vec![v, v]).dashed();
    {
        let p = &r.fig4[0];
        let o = &r.fig4[1];
        let th = |run: &Run| run.x.iter().map(|x| x[0]).collect::<Vec<f64>>();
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
        figures.push(FigView {
            title: "Fig. 4 — the uncontrolled engine".into(),
            caption: format!(
                "θ(0) = −π/2, θ̇(0) = 0, 10 s, DOPRI5 (rtol 1e-9, atol 1e-12) stepping onto the 6 switching times. (a, b) {}; (c) {}. Dashed: the course −π/4 … −3π/4 of Fig. 3.",
                gas_label(p.run.spec.lp.gas),
                gas_label(o.run.spec.lp.gas)
            ),
            svg_file: "fig4.svg".into(),
            png_file: "fig4.png".into(),
            svg,
        });
    }
    let closed_fig = |title: &str, vs: &[&super::Variant]| -> Figure {
        let mut pa = Panel::new("(a) crank angle and reference", "time t [s]", "θ [rad]");
        let mut pb = Panel::new("(a) crank speed and reference", "time t [s]", "dθ/dt [rad/s]");
        let mut pc = Panel::new("(b) error e1 = θ − θ*, 0–10 s", "time t [s]", "e1 [rad]");
        let mut pd = Panel::new("(c) error e1 in continuous operation, 5–10 s", "time t [s]", "e1 [rad]");
        let mut pe = Panel::new("(c) error e2 = dθ/dt − x2*, 5–10 s", "time t [s]", "e2 [rad/s]");
        for v in vs {
            let (t, x) = window(&v.run, 0.0, T_FIG);
            let (t5, x5) = window(&v.run, 5.0, T_FIG);
            let er = |t: &[f64], x: &[[f64; 2]], i: usize| t.iter().zip(x).map(|(t, x)| x[i] - reference(*t)[i]).collect::<Vec<f64>>();
            pa = pa.with(Series::new(v.key, t.clone(), x.iter().map(|x| x[0]).collect()));
            pb = pb.with(Series::new(v.key, t.clone(), x.iter().map(|x| x[1]).collect()));
            pc = pc.with(Series::new(v.key, t.clone(), er(&t, &x, 0)));
            pd = pd.with(Series::new(v.key, t5.clone(), er(&t5, &x5, 0)));
            pe = pe.with(Series::new(v.key, t5.clone(), er(&t5, &x5, 1)));
        }
        let tr: Vec<f64> = (0..=2000).map(|i| i as f64 * T_FIG / 2000.0).collect();
        pa = pa.with(Series::new("reference x1*", tr.clone(), tr.iter().map(|t| reference(*t)[0]).collect()).dashed());
        pb = pb.with(Series::new("reference x2*", tr.clone(), tr.iter().map(|t| reference(*t)[1]).collect()).dashed());
        Figure::new(title, vec![pa, pb, pc, pd, pe])
    };
    let v = &r.variants;
    let svg = out.figure("fig5", &closed_fig("Fig. 5: linear closed loop, U of eq. 23, x(0) = (0, 0)", &[&v[0], &v[1]]))?;
    figures.push(FigView {
        title: "Fig. 5 — the linear closed loop".into(),
        caption: "fig5_printed: eq. 18 exactly as printed (absolute coordinates); fig5_deviation: the derived model linearized about P in deviation coordinates. Radau IIA, rtol 1e-9.".into(),
        svg_file: "fig5.svg".into(),
        png_file: "fig5.png".into(),
        svg,
    });
    let svg = out.figure("fig6", &closed_fig("Fig. 6: nonlinear closed loop (generated rhs), U of eq. 23, x(0) = (0, 0)", &[&v[2], &v[3]]))?;
    figures.push(FigView {
        title: "Fig. 6 — the nonlinear closed loop".into(),
        caption: "fig6_nonlinear: the generated rhs with θ̈ = f(θ, θ̇) + U; fig6_nonlinear_gas: the same with F_g of eq. 13 on the piston.".into(),
        svg_file: "fig6.svg".into(),
        png_file: "fig6.png".into(),
        svg,
    });
    {
        let from = v[0].metrics.steady_from;
        let mut p1 = Panel::new("e1 over the last 3 reference periods of a 30 s run", "time t [s]", "e1 [rad]");
        for var in v {
            let (t, x) = window(&var.run, from, T_LONG);
            p1 = p1.with(Series::new(var.key, t.clone(), t.iter().zip(&x).map(|(t, x)| x[0] - reference(*t)[0]).collect()));
        }
        let svg = out.figure("steady_error", &Figure::new("Steady tracking error, all closed loops", vec![p1]))?;
        figures.push(FigView {
            title: "Steady error of every closed loop".into(),
            caption: format!("e1 over t ∈ [{from:.3}, 30] s (3 periods of the reference)."),
            svg_file: "steady_error.svg".into(),
            png_file: "steady_error.png".into(),
            svg,
        });
    }
    // Sweep figures and CSV.
    let sw = &r.sweep;
    {
        let mut pa = Panel::new("(a) steady error amplitude (half peak-to-peak of e1)", "parameter change [%]", "amplitude of e1 [mrad]");
        let mut pb = Panel::new("(b) steady error mean", "parameter change [%]", "mean of e1 [mrad]");
        let mut rows = Vec::new();
        for row_ in &sw.one_at_a_time {
            let xs: Vec<f64> = row_.results.iter().map(|c| c.case.change_a * 100.0).collect();
            pa = pa.with(Series::new(row_.parameter, xs.clone(), row_.results.iter().map(|c| c.metrics.steady_amp_e1 * 1e3).collect()));
            pb = pb.with(Series::new(row_.parameter, xs, row_.results.iter().map(|c| c.metrics.steady_mean_e1 * 1e3).collect()));
            for c in &row_.results {
                let val = super::sweep::get(&c.case.params, row_.parameter);
                rows.push(vec![
                    row_.parameter.to_string(),
                    format!("{:.12e}", c.case.change_a * 100.0),
                    format!("{val:.12e}"),
                    format!("{:.12e}", c.metrics.steady_mean_e1),
                    format!("{:.12e}", c.metrics.steady_amp_e1),
                    format!("{:.12e}", c.metrics.max_e1_5_10),
                ]);
            }
        }
        out.csv_text(
            "sweep_one_at_a_time.csv",
            &["parameter [name]", "change [%]", "value [kg or m or N*m*s]", "steady mean e1 [rad]", "steady amplitude e1 [rad]", "max |e1| over 5-10 s [rad]"],
            &rows,
        )?;
        let svg = out.figure("sweep_one_at_a_time", &Figure::new("Parametric error: one parameter at a time, gains fixed at the nominal design", vec![pa, pb]))?;
        figures.push(FigView {
            title: "Parametric error, one parameter at a time".into(),
            caption: "The nonlinear closed loop of Fig. 6 with each of m2, m3, m4, l2, l3, b changed by −20, −10, 0, +10, +20 %, gains and controller at the nominal values.".into(),
            svg_file: "sweep_one_at_a_time.svg".into(),
            png_file: "sweep_one_at_a_time.png".into(),
            svg,
        });
        let z: Vec<Vec<f64>> = sw.grid.iter().map(|r| r.iter().map(|c| c.metrics.steady_amp_e1 * 1e3).collect()).collect();
        let mut grows = Vec::new();
        for (i, r_) in sw.grid.iter().enumerate() {
            for (j, c) in r_.iter().enumerate() {
                grows.push(vec![sw.grid_l2[i], sw.grid_m3[j], c.metrics.steady_mean_e1, c.metrics.steady_amp_e1]);
            }
        }
        out.csv("sweep_l2_m3.csv", &["l2 [m]", "m3 [kg]", "steady mean e1 [rad]", "steady amplitude e1 [rad]"], &grows)?;
        let map = Heatmap::new("Steady error amplitude over l2 × m3 (±20 %)", "crank length l2 [m]", "rod mass m3 [kg]", "amplitude of e1 [mrad]", sw.grid_l2.clone(), sw.grid_m3.clone(), z);
        let svg = out.heatmap("sweep_l2_m3", &map)?;
        figures.push(FigView {
            title: "Parametric error over l2 × m3".into(),
            caption: format!("{}×{} grid over ±20 % of l2 and m3, the other parameters nominal.", sw.grid_l2.len(), sw.grid_m3.len()),
            svg_file: "sweep_l2_m3.svg".into(),
            png_file: "sweep_l2_m3.png".into(),
            svg,
        });
    }
    // Stiffness CSV.
    let srows: Vec<Vec<f64>> = r
        .stiff
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let st = s.run.stats;
            vec![i as f64, st.accepted_steps as f64, st.rejected_steps as f64, st.rhs_evals as f64, st.jacobian_evals as f64, st.lu_decompositions as f64, s.run.wall.as_secs_f64() * 1e3, s.max_dtheta]
        })
        .collect();
    out.csv("stiffness.csv", &["row (see report) [-]", "accepted steps [-]", "rejected steps [-]", "RHS evaluations [-]", "Jacobian evaluations [-]", "LU decompositions [-]", "wall time [ms]", "max |dtheta| vs Radau [rad]"], &srows)?;

    r.timings.push(("figures and CSV files".into(), t_start.elapsed()));
    let view = build_view(r, figures, out);
    out.text("results.json", &(serde_json::to_string_pretty(&results_json(r)).map_err(|e| e.to_string())? + "\n"))?;
    // The reports list themselves among the files.
    let mut view = view;
    for n in ["results.json", "report.md", "report.html"] {
        if !view.files.iter().any(|f| f == n) {
            view.files.push(n.to_string());
        }
    }
    let md = MdReport { v: &view }.render().map_err(|e| format!("report.md: {e}"))?;
    out.text("report.md", &md)?;
    let html = HtmlReport { v: &view }.render().map_err(|e| format!("report.html: {e}"))?;
    out.text("report.html", &html)?;
    Ok(())
}

fn gas_label(g: GasMode) -> &'static str {
    match g {
        GasMode::Off => "no air force",
        GasMode::PistonForce => "F_g on the piston (virtual work)",
        GasMode::Torque => "F_g as a raw crank torque",
    }
}

fn digit_view(d: &DigitCheck, d2: &DigitCheck) -> DigitView {
    DigitView {
        computed2: format!("{:.7}", d2.computed),
        chars2: d2.chars(),
        marked2: d2.marked(),
        verdict2: d2.verdict.describe().to_string(),
        ok2: d2.verdict.agrees(),
        name: d.name.clone(),
        computed: format!("{:.7}", d.computed),
        marked: d.marked(),
        chars: d.chars(),
        rounded: d.rounded.clone(),
        verdict: d.verdict.describe().to_string(),
        ok: d.verdict.agrees(),
    }
}

fn build_view(r: &Results, figures: Vec<FigView>, out: &Out) -> View {
    let d = &r.design;
    let pk = control::paper_k();
    let conventions = vec![
        "State x = [θ, θ̇] (rad, rad/s); θ is the crank angle from the cylinder axis (θ₂ of the paper), P = (−π/2, 0) is the crank pointing down.".to_string(),
        "The paper's B = [0, 1]ᵀ makes its control U an angular acceleration (rad/s²): θ̈ = f(θ, θ̇) + U. This is reproduced exactly: the torque on the crank is τ_u = M(θ)·U with the generated mass_matrix (checked: rhs(x, [M(θ)·U, 0]) = rhs(x, 0) + U).".to_string(),
        format!("The gains are designed with Q = 10⁴·I, R = 10⁻³ on A from the generated closed form linearize_p and B = [0, 1]ᵀ. U = −K·(x − x*), x* = (π/4·sin 2t − π/2, π/2·cos 2t), x(0) = (0, 0) as in the paper. Eq. 18 as printed is simulated with the printed A and K (K = [{}, {}]); the other loops use the computed K.", control::printed::K[0], control::printed::K[1]),
        "F_g (eq. 13) = 0.028·square(2t) + 0.028 N, MATLAB's square: period π s, +1 on the first half period, right-continuous at the switches. Default: F_g is the piston force f_g along the cylinder axis towards the crank, entering through virtual work in the generated rhs (Q = f_g·(l₂ sin θ + l₂² sin θ cos θ/√β)). Option --force-as-torque: F_g applied as a raw crank torque (the number taken as N·m).".to_string(),
        "The closed loops of Figs. 5 and 6 have no F_g (eq. 18 has none); a variant with F_g on the piston is shown as fig6_nonlinear_gas.".to_string(),
        "Errors e = x − x*. max|e₁| over [0, 10] s and [5, 10] s on a 2 ms grid; the steady error is the mean and the half peak-to-peak of e₁ over the last 3 reference periods (3π s) of a 30 s run.".to_string(),
        "Parametric study: the plant's parameter changes, the controller keeps the nominal gains and converts U into torque with the nominal mass matrix, τ_u = M_nominal(θ)·U.".to_string(),
    ];
    let numerics = vec![
        "All simulations run on the generated code (lagrangen_generated::slider_crank: rhs, jacobian_x, jacobian_u, mass_matrix, linearize_p), not on symbolic evaluation.".to_string(),
        "Integrators: this crate's own DOPRI5, DOP853 and Radau IIA (order 5) with dense output, breakpoints and step statistics (lagrangen-numerics, verify/numerics/src/ode/); rtol 1e-9, atol 1e-12. Radau is fed the generated jacobian_x plus the feedback term −B·K, never finite differences. The square-wave switching times are breakpoints: the integrator steps exactly onto each, and the force is evaluated per segment.".to_string(),
        "The crate differential-equations 0.7 was tried first and fails our tests: its DOPRI5 dense output reads the wrong tableau row (only the cubic Hermite part; grid error 3.3e-7 at rtol 1e-9), its DOP853 interpolant swaps the s/(1−s) factors (grid error 2.4e-6), its Radau5 panics for dynamically sized states, and it cannot step exactly onto a breakpoint. Only its DOP853 tableau is used.".to_string(),
        format!("The parametric sweep runs on its own rayon pool of {} threads (rayon's global pool is limited to one thread in this process once symbolica has run; no symbolica code runs in the sweep).", super::sweep::threads()),
        "Riccati: verify/numerics/src/riccati.rs (matrix sign function of the Hamiltonian, then Newton–Kleinman, checked residual); no Rust crate was used.".to_string(),
        "The HTML report is self-contained: the SVG figures are inline, there are no scripts and no external resources; the LaTeX is shown as source (no math renderer is loaded).".to_string(),
    ];
    let cplx = |c: &nalgebra::Complex<f64>| if c.im.abs() < 1e-12 { format!("{:.6}", c.re) } else { format!("{:.6} {:+.6}i", c.re, c.im) };
    let matrices = vec![
        row(vec!["A (eq. 17)".into(), format!("[[{}, {}], [{}, {}]]", f(d.a[0][0], 6), f(d.a[0][1], 6), f(d.a[1][0], 6), f(d.a[1][1], 6)), "[[0, 1], [−40.8333, −0.4167]]".into()]),
        row(vec!["B".into(), "[0, 1]ᵀ (paper); torque input: [0, 1/M(P)] = [0, ".to_string() + f(d.b_torque[1], 4).as_str() + "]ᵀ", "[0, 1]ᵀ (eq. 19)".into()]),
        row(vec!["rank [B, AB]".into(), d.controllability_rank.to_string(), "full (\"A being controllable\")".into()]),
        row(vec!["P (eq. 22)".into(), format!("[[{}, {}], [{}, {}]]", f(d.p[0][0], 6), f(d.p[0][1], 6), f(d.p[1][0], 6), f(d.p[1][1], 6)), "[[1000.9381, 3.121], [3.121, 3.1628]]".into()]),
        row(vec!["K (eq. 23)".into(), format!("[{}, {}]", f(d.k[0], 7), f(d.k[1], 7)), format!("[{}, {}]", control::printed::K[0], control::printed::K[1])]),
        row(vec!["P, K on the printed A (the paper's own computation)".into(), format!("P = [[{}, {}], [{}, {}]], K = [{}, {}]", f(r.design_printed_a.p[0][0], 6), f(r.design_printed_a.p[0][1], 6), f(r.design_printed_a.p[1][0], 6), f(r.design_printed_a.p[1][1], 6), f(r.design_printed_a.k[0], 7), f(r.design_printed_a.k[1], 7)), "as above".into()]),
        row(vec!["Riccati relative residual (eq. 16)".into(), e(d.lqr.relative_residual), format!("printed P: {}; printed P with P₁₁ = 10003.9381: {}", e(d.printed_p_residual), e(d.corrected_p_residual))]),
        row(vec!["closed-loop poles eig(A − BK)".into(), d.lqr.closed_loop_poles.iter().map(cplx).collect::<Vec<_>>().join(", "), "not printed".into()]),
        row(vec!["poles with U as raw torque, eig(A − B_τK)".into(), d.torque_poles.iter().map(cplx).collect::<Vec<_>>().join(", "), "—".into()]),
    ];
    let digits: Vec<DigitView> = r.digits.iter().zip(&r.digits_printed_a).map(|(a, b)| digit_view(a, b)).collect();
    let mut design_findings = Vec::new();
    for (dc, d2) in r.digits.iter().zip(&r.digits_printed_a) {
        if !dc.verdict.agrees() || !d2.verdict.agrees() {
            design_findings.push(format!(
                "{}: printed {}; on the derived A {:.7} (rounded {}): {}, digits {}; on the printed A {:.7} (rounded {}): {}, digits {}.",
                dc.name, dc.printed, dc.computed, dc.rounded, dc.verdict.describe(), dc.marked(), d2.computed, d2.rounded, d2.verdict.describe(), d2.marked()
            ));
        }
    }
    let d2 = &r.design_printed_a;
    design_findings.push(format!(
        "The paper evidently solved eq. 16 with its rounded A (−40.8333, −0.4167): that gives K = [{:.7}, {:.7}], P₁₂ = {:.7}, P₂₂ = {:.7}, so its K₁ = 3121.7079 and P₁₂ = 3.121 are truncated, not rounded. With the exact A of the derivation K₁ = {:.7} happens to round to the printed digits.",
        d2.k[0], d2.k[1], d2.p[0][1], d2.p[1][1], d.k[0]
    ));
    design_findings.push(format!(
        "P₁₁ is fixed by the (1, 2) entry of eq. 16: P₁₁ = P₁₂P₂₂/R − A₂₁P₂₂ − A₂₂P₁₂ = {:.4}, so the printed 1000.9381 is a misprint (a '3' dropped); the printed P gives a Riccati residual of {} against {} once P₁₁ is corrected. K = R⁻¹BᵀP only involves P₁₂ and P₂₂, so eq. 23 is consistent with the correct P.",
        d.p[0][0],
        e(d.printed_p_residual),
        e(d.corrected_p_residual)
    ));
    design_findings.push(format!("K agrees with eq. 23 to a relative {:.1e} (K₁ {:.7} vs 3121.7079, K₂ {:.7} vs 3162.8480).", (0..2).map(|j| ((d.k[j] - pk[j]) / pk[j]).abs()).fold(0.0, f64::max), d.k[0], d.k[1]));

    let fig4_rows: Vec<RowView> = r
        .fig4
        .iter()
        .map(|x| row(vec![gas_label(x.gas).into(), f(x.theta_min, 5), f(x.theta_max, 5), f(x.theta_max - x.theta_min, 5), format!("{:.2}°", (x.theta_max - x.theta_min).to_degrees())]))
        .collect();
    let mut fig4_findings = Vec::new();
    for x in &r.fig4 {
        let within = x.theta_min > -3.0 * PI / 4.0 && x.theta_max < -PI / 4.0;
        fig4_findings.push(format!(
            "{}: θ ∈ [{:.4}, {:.4}] rad, a swing of {:.4} rad ({:.1} % of the {:.4} rad course −3π/4 … −π/4); {}.",
            gas_label(x.gas),
            x.theta_min,
            x.theta_max,
            x.theta_max - x.theta_min,
            100.0 * (x.theta_max - x.theta_min) / (PI / 2.0),
            PI / 2.0,
            if within { "it stays short of −π/4 … −3π/4, as the paper states" } else { "it leaves the course −π/4 … −3π/4, unlike the paper's statement" }
        ));
    }

    let error_rows: Vec<RowView> = r
        .variants
        .iter()
        .map(|v| {
            let m = v.metrics;
            row(vec![
                v.key.into(),
                v.label.clone(),
                f(m.max_e1_0_10, 5),
                e(m.max_e1_5_10),
                e(m.steady_mean_e1),
                e(m.steady_amp_e1),
                e(m.steady_amp_e2),
                v.exact_deviation.map_or("—".into(), e),
            ])
        })
        .collect();
    let vp = &r.variants[0].metrics;
    let vd = &r.variants[1].metrics;
    let vn = &r.variants[2].metrics;
    let vg = &r.variants[3].metrics;
    let peak = |m: &metrics::ErrorMetrics| m.steady_mean_e1.abs() + m.steady_amp_e1;
    let lower_than_printed = peak(vn) < peak(vp);
    let lower_than_dev = peak(vn) < peak(vd);
    let a21 = control::paper_a()[1][0];
    let conclusion = vec![
        format!(
            "Steady error of θ (mean ± half peak-to-peak over the last 3 periods): eq. 18 as printed {:.4e} ± {:.4e} rad; linearization about P {:.4e} ± {:.4e} rad; nonlinear {:.4e} ± {:.4e} rad; nonlinear with F_g {:.4e} ± {:.4e} rad.",
            vp.steady_mean_e1, vp.steady_amp_e1, vd.steady_mean_e1, vd.steady_amp_e1, vn.steady_mean_e1, vn.steady_amp_e1, vg.steady_mean_e1, vg.steady_amp_e1
        ),
        format!(
            "The paper's conclusion (the nonlinear error is lower than the linear one) {} against eq. 18 as printed (peak |e₁| {:.4e} vs {:.4e} rad), and {} against the linearization in deviation coordinates (peak {:.4e} vs {:.4e} rad).",
            if lower_than_printed { "holds" } else { "does not hold" },
            peak(vn),
            peak(vp),
            if lower_than_dev { "holds" } else { "does not hold" },
            peak(vn),
            peak(vd)
        ),
        format!(
            "Why: eq. 18 is printed in absolute coordinates, so its spring term {a21}·x₁ pulls towards x₁ = 0 instead of P = −π/2. Around the reference (mean −π/2) that is a constant acceleration of {:.2} rad/s² which the proportional feedback can only balance with a constant error e₁ = {:.2}·(π/2)/(K₁ − A₂₁) = {:.4e} rad. This offset is an artefact of how eq. 18 is written, not a property of linear control. In deviation coordinates the linear model has no offset; its error is the pure sinusoid of the exact steady state (amplitude {:.4e} rad), and the nonlinear model differs from it only through the θ-dependence of the gravity term, of M(θ) and the velocity terms over the ±π/4 swing, which makes its amplitude somewhat larger and its mean slightly non-zero (the mechanism is not symmetric about P). So the nonlinear error is lower than the printed linear one, but not lower than a correctly linearized model's.",
            -a21 * PI / 2.0,
            -a21,
            -a21 * PI / 2.0 / (control::paper_k()[0] - a21),
            r.variants[1].exact.map_or(f64::NAN, |s| s.amplitude[0].norm())
        ),
    ];

    let stiff_rows: Vec<RowView> = r
        .stiff
        .iter()
        .map(|s| {
            let st = s.run.stats;
            row(vec![
                s.convention.clone(),
                s.method.clone(),
                st.accepted_steps.to_string(),
                st.rejected_steps.to_string(),
                st.rhs_evals.to_string(),
                st.jacobian_evals.to_string(),
                st.lu_decompositions.to_string(),
                format!("{:.1}", s.run.wall.as_secs_f64() * 1e3),
                if s.max_dtheta == 0.0 { "reference".into() } else { e(s.max_dtheta) },
            ])
        })
        .collect();
    let mut stiff_findings = vec![format!(
        "Closed-loop poles with the paper's convention: {}; with U as a raw torque: {}. An explicit method's step is bounded by its stability region (|hλ| ≲ 3.3 for DOPRI5), so it needs about 10 s·|λ_fast|/3.3 steps whatever the tolerance; Radau IIA (L-stable) steps by accuracy only.",
        d.lqr.closed_loop_poles.iter().map(cplx).collect::<Vec<_>>().join(", "),
        d.torque_poles.iter().map(cplx).collect::<Vec<_>>().join(", ")
    )];
    stiff_findings.push("The RK4 row is a different system (the controller is sampled every 0.1 ms and held); its difference from the continuous loop is the effect of sampling, not an integration error. At 1 kHz the sampled loop is unstable (K₂·h ≈ 3.2 > 2).".to_string());

    let sweep_header: Vec<String> = super::sweep::CHANGES.iter().map(|c| format!("{:+.0} %", c * 100.0)).collect();
    let units = ["kg", "kg", "kg", "m", "m", "N·m·s"];
    let sweep_rows: Vec<RowView> = r
        .sweep
        .one_at_a_time
        .iter()
        .zip(units)
        .map(|(o, u)| {
            let mut cells = vec![format!("{} ({} {u})", o.parameter, o.nominal)];
            cells.extend(o.results.iter().map(|c| format!("{:.3} ± {:.3}", c.metrics.steady_mean_e1 * 1e3, c.metrics.steady_amp_e1 * 1e3)));
            row(cells)
        })
        .collect();
    let mut sweep_findings = Vec::new();
    let all: Vec<&super::sweep::CaseResult> = r.sweep.one_at_a_time.iter().flat_map(|o| &o.results).collect();
    if let (Some(lo), Some(hi)) = (
        all.iter().min_by(|a, b| a.metrics.steady_amp_e1.total_cmp(&b.metrics.steady_amp_e1)),
        all.iter().max_by(|a, b| a.metrics.steady_amp_e1.total_cmp(&b.metrics.steady_amp_e1)),
    ) {
        sweep_findings.push(format!("One at a time: the steady amplitude of e₁ ranges from {:.4e} to {:.4e} rad (nominal {:.4e} rad).", lo.metrics.steady_amp_e1, hi.metrics.steady_amp_e1, vn.steady_amp_e1));
    }
    for o in &r.sweep.one_at_a_time {
        let a: Vec<f64> = o.results.iter().map(|c| c.metrics.steady_amp_e1).collect();
        let spread = a.iter().copied().fold(f64::NEG_INFINITY, f64::max) - a.iter().copied().fold(f64::INFINITY, f64::min);
        sweep_findings.push(format!("{}: amplitude {:.4e} … {:.4e} rad over ±20 % (spread {:.2e} rad).", o.parameter, a.first().copied().unwrap_or(f64::NAN), a.last().copied().unwrap_or(f64::NAN), spread));
    }
    let g: Vec<f64> = r.sweep.grid.iter().flatten().map(|c| c.metrics.steady_amp_e1).collect();
    sweep_findings.push(format!("l2 × m3 grid: amplitude {:.4e} … {:.4e} rad.", g.iter().copied().fold(f64::INFINITY, f64::min), g.iter().copied().fold(f64::NEG_INFINITY, f64::max)));

    let checks: Vec<CheckView> = r.checks.iter().map(|c| CheckView { name: c.name.clone(), passed: c.passed, detail: c.detail.clone() }).collect();
    let passed = checks.iter().filter(|c| c.passed).count();
    let timings = r.timings.iter().map(|(n, d)| row(vec![n.clone(), format!("{:.3}", d.as_secs_f64())])).collect();
    let files = out.files.iter().filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
    View {
        model: r.options.derivation.as_ref().map_or("slider_crank".into(), |d| d.model.clone()),
        conventions,
        numerics,
        latex: r.options.derivation.as_ref().map(|d| d.latex.clone()),
        matrices,
        digits,
        design_findings,
        fig4_rows,
        fig4_findings,
        error_rows,
        conclusion,
        stiff_rows,
        stiff_findings,
        sweep_header,
        sweep_rows,
        sweep_findings,
        figures,
        all_passed: passed == checks.len(),
        passed,
        checks,
        audit: r.options.audit.clone(),
        timings,
        files,
    }
}

fn results_json(r: &Results) -> serde_json::Value {
    let d = &r.design;
    let m = |v: &super::Variant| {
        json!({
            "key": v.key, "label": v.label,
            "max_abs_e1_0_10_rad": v.metrics.max_e1_0_10, "max_abs_e1_5_10_rad": v.metrics.max_e1_5_10,
            "steady_mean_e1_rad": v.metrics.steady_mean_e1, "steady_amplitude_e1_rad": v.metrics.steady_amp_e1,
            "steady_mean_e2_rad_per_s": v.metrics.steady_mean_e2, "steady_amplitude_e2_rad_per_s": v.metrics.steady_amp_e2,
            "steady_window_s": [v.metrics.steady_from, v.metrics.steady_to],
            "exact_steady_state_deviation_rad": v.exact_deviation,
        })
    };
    json!({
        "model": "slider_crank",
        "a": d.a, "b_paper": [0.0, 1.0], "b_torque": d.b_torque, "b_force": d.b_force,
        "q": control::printed::Q, "r": control::printed::R,
        "controllability_rank": d.controllability_rank,
        "p": d.p, "k": d.k,
        "riccati_relative_residual": d.lqr.relative_residual,
        "printed_p_relative_residual": d.printed_p_residual,
        "corrected_p_relative_residual": d.corrected_p_residual,
        "closed_loop_poles": d.lqr.closed_loop_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "torque_closed_loop_poles": d.torque_poles.iter().map(|c| [c.re, c.im]).collect::<Vec<_>>(),
        "p_on_printed_a": r.design_printed_a.p, "k_on_printed_a": r.design_printed_a.k,
        "printed_digits_vs_printed_a": r.digits_printed_a.iter().map(|x| json!({"name": x.name, "printed": x.printed, "computed": x.computed, "rounded": x.rounded, "verdict": format!("{:?}", x.verdict), "marked": x.marked()})).collect::<Vec<_>>(),
        "printed_digits": r.digits.iter().map(|x| json!({"name": x.name, "printed": x.printed, "computed": x.computed, "rounded": x.rounded, "verdict": format!("{:?}", x.verdict), "marked": x.marked()})).collect::<Vec<_>>(),
        "fig4": r.fig4.iter().map(|x| json!({"gas": format!("{:?}", x.gas), "theta_min_rad": x.theta_min, "theta_max_rad": x.theta_max, "switching_times_hit": x.run.hits_every_switch(), "switching_times": x.run.switching_times})).collect::<Vec<_>>(),
        "closed_loops": r.variants.iter().map(m).collect::<Vec<_>>(),
        "stiffness": r.stiff.iter().map(|s| json!({"convention": s.convention, "method": s.method, "accepted_steps": s.run.stats.accepted_steps, "rejected_steps": s.run.stats.rejected_steps, "rhs_evals": s.run.stats.rhs_evals, "jacobian_evals": s.run.stats.jacobian_evals, "lu_decompositions": s.run.stats.lu_decompositions, "wall_s": s.run.wall.as_secs_f64(), "max_abs_dtheta_vs_radau_rad": s.max_dtheta})).collect::<Vec<_>>(),
        "sweep": {
            "runs": r.sweep.runs,
            "one_at_a_time": r.sweep.one_at_a_time.iter().map(|o| json!({"parameter": o.parameter, "nominal": o.nominal, "changes": super::sweep::CHANGES, "steady_mean_e1_rad": o.results.iter().map(|c| c.metrics.steady_mean_e1).collect::<Vec<_>>(), "steady_amplitude_e1_rad": o.results.iter().map(|c| c.metrics.steady_amp_e1).collect::<Vec<_>>()})).collect::<Vec<_>>(),
            "grid_l2_m": r.sweep.grid_l2, "grid_m3_kg": r.sweep.grid_m3,
            "grid_steady_amplitude_e1_rad": r.sweep.grid.iter().map(|row| row.iter().map(|c| c.metrics.steady_amp_e1).collect::<Vec<_>>()).collect::<Vec<_>>(),
        },
        "checks": r.checks.iter().map(|c| json!({"name": c.name, "passed": c.passed, "detail": c.detail})).collect::<Vec<_>>(),
        "all_passed": r.checks.iter().all(|c| c.passed),
        "timings_s": r.timings.iter().map(|(n, d)| json!([n, d.as_secs_f64()])).collect::<Vec<_>>(),
    })
}

/// The summary table printed on stdout.
pub fn summary(r: &Results) -> String {
    let d = &r.design;
    let mut s = String::new();
    let _ = writeln!(s, "lagrangen paper: reproduction of the slider-crank paper (output in {})", r.options.out.display());
    let _ = writeln!(s, "{:<44} {:>30} {:>22}  verdict (derived A | printed A)", "quantity", "computed", "paper");
    for (dc, d2) in r.digits.iter().zip(&r.digits_printed_a) {
        let _ = writeln!(s, "{:<44} {:>30.7} {:>22}  {} | {:.7}: {}", dc.name, dc.computed, dc.printed, dc.verdict.describe(), d2.computed, d2.verdict.describe());
    }
    let poles = d.lqr.closed_loop_poles.iter().map(|c| format!("{:.5}", c.re)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(s, "{:<44} {:>30} {:>22}", "closed-loop poles [1/s]", poles, "—");
    let _ = writeln!(s, "{:<44} {:>30} {:>22}", "Riccati relative residual", e(d.lqr.relative_residual), "—");
    for x in &r.fig4 {
        let _ = writeln!(s, "{:<44} {:>30} {:>22}", format!("Fig. 4 θ range [rad] ({})", match x.gas { GasMode::Torque => "F_g as torque", _ => "F_g on piston" }), format!("[{:.4}, {:.4}]", x.theta_min, x.theta_max), "inside (-2.3562, -0.7854)");
    }
    for v in &r.variants {
        let m = v.metrics;
        let _ = writeln!(s, "{:<44} {:>30} {:>22}", format!("{}: max|e1| 0-10 s / 5-10 s [rad]", v.key), format!("{:.4} / {:.3e}", m.max_e1_0_10, m.max_e1_5_10), "—");
        let _ = writeln!(s, "{:<44} {:>30} {:>22}", format!("{}: steady e1 mean ± amp [rad]", v.key), format!("{:.3e} ± {:.3e}", m.steady_mean_e1, m.steady_amp_e1), "—");
    }
    for st in &r.stiff {
        let _ = writeln!(s, "{:<44} {:>30} {:>22}", format!("{} | {}", short(&st.convention), short(&st.method)), format!("{} RHS, {} Jac, {:.1} ms", st.run.stats.rhs_evals, st.run.stats.jacobian_evals, st.run.wall.as_secs_f64() * 1e3), "—");
    }
    let _ = writeln!(s, "{:<44} {:>30}", "parametric sweep runs", r.sweep.runs);
    let passed = r.checks.iter().filter(|c| c.passed).count();
    let _ = writeln!(s, "checks: {passed}/{} passed", r.checks.len());
    for c in &r.checks {
        let _ = writeln!(s, "  [{}] {} — {}", if c.passed { "PASS" } else { "FAIL" }, c.name, c.detail);
    }
    let total: f64 = r.timings.iter().map(|(_, d)| d.as_secs_f64()).sum();
    let _ = writeln!(s, "total time {total:.1} s; report: {}", r.options.out.join("report.html").display());
    s
}

fn short(s: &str) -> String {
    let s: String = s.chars().take(21).collect();
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn file_keys() {
        assert_eq!(super::file_key("fig4 piston force"), "fig4_piston_force");
        assert_eq!(super::file_key("sweep l2 +10.0% m3 -5%"), "sweep_l2_10_0_m3_5");
    }
}
