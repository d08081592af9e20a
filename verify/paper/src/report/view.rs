//! The view the two report templates render: every table and paragraph of
//! the report, computed from [`Results`]. Angles in rad, rates in rad/s,
//! times in s; the tables say their units.

use std::f64::consts::PI;

use lagrangen_report::mathml::{self, Block};
use lagrangen_report::page::{Fact, FigureView};
use lagrangen_runtime::Parameters;

use super::{e, f, gas_label, row};
use crate::control::{self, DigitCheck};
use crate::sweep::{self, CaseResult, OneAtATime, Sweep};
use crate::sim::GasMode;
use crate::{AuditSummary, Fig4, Results, X_EQ};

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
    /// The geometry in one line (model, parameters, Table 1 or not).
    pub geometry: String,
    /// Whether the geometry is Table 1's.
    pub table1: bool,
    /// The parameters: name, value, unit, Table 1's value.
    pub geometry_rows: Vec<RowView>,
    /// At another geometry: the paper's numbers beside this geometry's.
    pub comparisons: Vec<RowView>,
    /// Conventions chosen.
    pub conventions: Vec<String>,
    /// Notes on the numerics.
    pub numerics: Vec<String>,
    /// The summary box: checks, the audit, three headline numbers.
    pub summary: Vec<Fact>,
    /// The derived equations (`lagrangen derive --format latex`) as
    /// headings, paragraphs and formulas; `None` when the derivation did not run.
    pub equations: Option<Vec<Block>>,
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
    /// Sweep table, τ_u = M_nominal(θ)·U.
    pub sweep_rows: Vec<RowView>,
    /// Sweep table, τ_u = M_true(θ)·U.
    pub sweep_rows_true_mass: Vec<RowView>,
    /// The parameters ranked under each convention: rank, then for each
    /// convention the parameter and its spread of the steady amplitude.
    pub ranking_rows: Vec<RowView>,
    /// Sweep findings.
    pub sweep_findings: Vec<String>,
    /// Beyond the paper: one row per control law.
    pub controller_rows: Vec<RowView>,
    /// The targets of the comparison, met or not, with their figures.
    pub controller_targets: Vec<String>,
    /// Figures, each shown in the section that discusses it ([`View::figs`]).
    pub figures: Vec<FigureView>,
    /// Checks.
    pub checks: Vec<CheckView>,
    /// Number of checks passed.
    pub passed: usize,
    /// Whether all passed.
    pub all_passed: bool,
    /// The audit by root cause; `None` when it has not run.
    pub audit: Option<AuditSummary>,
    /// The audit's verdict in one line (its counts).
    pub audit_line: String,
    /// Timings.
    pub timings: Vec<RowView>,
    /// Files.
    pub files: Vec<String>,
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

/// The conventions the study chose, in words.
fn conventions() -> Vec<String> {
    vec![
        "State x = [θ, θ̇] (rad, rad/s); θ is the crank angle from the cylinder axis (θ₂ of the paper), P = (−π/2, 0) is the crank pointing down.".to_string(),
        "The paper's B = [0, 1]ᵀ makes its control U an angular acceleration (rad/s²): θ̈ = f(θ, θ̇) + U. This is reproduced exactly: the torque on the crank is τ_u = M(θ)·U with the model's mass_matrix (checked: rhs(x, [M(θ)·U, 0]) = rhs(x, 0) + U).".to_string(),
        format!("The gains are designed with Q = 10⁴·I, R = 10⁻³ on A from the model's linearization at P and B = [0, 1]ᵀ. U = −K·(x − x*), x* = (π/4·sin 2t − π/2, π/2·cos 2t), x(0) = (0, 0) as in the paper. Eq. 18 as printed is simulated with the printed A and K (K = [{}, {}]); the other loops use the computed K.", control::printed::K[0], control::printed::K[1]),
        "F_g (eq. 13) = 0.028·square(2t) + 0.028 N, MATLAB's square: period π s, +1 on the first half period, right-continuous at the switches. Default: F_g is the piston force f_g along the cylinder axis towards the crank, entering through virtual work in the model's rhs (Q = f_g·(l₂ sin θ + l₂² sin θ cos θ/√β)). Option --force-as-torque: F_g applied as a raw crank torque (the number taken as N·m).".to_string(),
        "Eq. 18 has no F_g, but Fig. 5 is said to be \"for the excitation (13)\": both are shown, fig5_deviation without and fig5_deviation_gas with F_g on the piston; fig6_nonlinear_gas is the same for Fig. 6, and fig6_torque applies U as a raw torque.".to_string(),
        "Errors e = x − x*. max|e₁| over [0, 10] s and [5, 10] s on a 2 ms grid. Over the last 3 reference periods (3π s) of a 30 s run: the steady mean of e₁, its amplitude (half peak-to-peak) and its peak (the true max |e₁|).".to_string(),
        "Parametric study: the plant's parameter changes, the controller keeps the nominal gains. U becomes a torque in two ways: τ_u = M_nominal(θ)·U (the controller's model) and τ_u = M_true(θ)·U (the paper's reading, U an acceleration of the true plant).".to_string(),
    ]
}

/// Notes on the numerics.
fn numerics<P>(r: &Results<P>) -> Vec<String> {
    vec![
        format!("All simulations run on the model `{}` behind the Mechanism trait (rhs, jacobian_x, jacobian_u, mass_matrix, linearize): the generated code for the built-in model, a run-time model for another file; never on symbolic evaluation.", r.geometry.model),
        "Integrators: lagrangen's own DOPRI5, DOP853 (coefficients transcribed from Hairer's dop853.f) and Radau IIA (order 5) with dense output, breakpoints and step statistics (lagrangen-numerics, verify/numerics/src/ode/); rtol 1e-9, atol 1e-12. Radau is fed the model's jacobian_x plus the feedback term −B·K, never finite differences. The square-wave switching times are breakpoints: the integrator steps exactly onto each, and the force is evaluated per segment.".to_string(),
        format!("The parametric sweep runs on its own rayon pool of {} threads; no symbolica code runs in the study.", sweep::threads()),
        "Riccati: verify/numerics/src/riccati.rs (matrix sign function of the Hamiltonian, then Newton–Kleinman, checked residual); no Rust crate was used.".to_string(),
        "The HTML report is self-contained: the SVG figures are inline, there are no scripts and no external resources; the LaTeX is shown as source (no math renderer is loaded).".to_string(),
    ]
}

fn cplx(c: &nalgebra::Complex<f64>) -> String {
    if c.im.abs() < 1e-12 { format!("{:.6}", c.re) } else { format!("{:.6} {:+.6}i", c.re, c.im) }
}

/// A, B, P, K and the poles, computed beside the printed values.
fn matrices<P>(r: &Results<P>) -> Vec<RowView> {
    let d = &r.design;
    let d2 = &r.design_printed_a;
    vec![
        row(vec!["A (eq. 17)".into(), format!("[[{}, {}], [{}, {}]]", f(d.a[0][0], 6), f(d.a[0][1], 6), f(d.a[1][0], 6), f(d.a[1][1], 6)), "[[0, 1], [−40.8333, −0.4167]]".into()]),
        row(vec!["B".into(), "[0, 1]ᵀ (paper); torque input: [0, 1/M(P)] = [0, ".to_string() + f(d.b_torque[1], 4).as_str() + "]ᵀ", "[0, 1]ᵀ (eq. 19)".into()]),
        row(vec!["rank [B, AB]".into(), d.controllability_rank.to_string(), "full (\"A being controllable\")".into()]),
        row(vec!["P (eq. 22)".into(), format!("[[{}, {}], [{}, {}]]", f(d.p[0][0], 6), f(d.p[0][1], 6), f(d.p[1][0], 6), f(d.p[1][1], 6)), "[[1000.9381, 3.121], [3.121, 3.1628]]".into()]),
        row(vec!["K (eq. 23)".into(), format!("[{}, {}]", f(d.k[0], 7), f(d.k[1], 7)), format!("[{}, {}]", control::printed::K[0], control::printed::K[1])]),
        row(vec!["P, K on the printed A (the paper's own computation)".into(), format!("P = [[{}, {}], [{}, {}]], K = [{}, {}]", f(d2.p[0][0], 6), f(d2.p[0][1], 6), f(d2.p[1][0], 6), f(d2.p[1][1], 6), f(d2.k[0], 7), f(d2.k[1], 7)), "as above".into()]),
        row(vec!["Riccati relative residual (eq. 16)".into(), e(d.lqr.relative_residual), format!("printed P: {}; printed P with P₁₁ = 10003.9381: {}", e(d.printed_p_residual), e(d.corrected_p_residual))]),
        row(vec!["closed-loop poles eig(A − BK)".into(), d.lqr.closed_loop_poles.iter().map(cplx).collect::<Vec<_>>().join(", "), "not printed".into()]),
        row(vec!["poles with U as raw torque, eig(A − B_τK)".into(), d.torque_poles.iter().map(cplx).collect::<Vec<_>>().join(", "), "—".into()]),
    ]
}

/// What the printed digits of eqs. 17, 22 and 23 show.
fn design_findings<P>(r: &Results<P>) -> Vec<String> {
    let d = &r.design;
    let pk = control::paper_k();
    let mut out = Vec::new();
    if !r.geometry.table1 {
        out.push("This geometry is not Table 1's, so the printed A, P and K are not expected to agree; the digit table and the side-by-side rows show by how much the geometry changes them.".to_string());
    }
    for (dc, d2) in r.digits.iter().zip(&r.digits_printed_a) {
        if !dc.verdict.agrees() || !d2.verdict.agrees() {
            out.push(format!(
                "{}: printed {}; on the derived A {:.7} (rounded {}): {}, digits {}; on the printed A {:.7} (rounded {}): {}, digits {}.",
                dc.name, dc.printed, dc.computed, dc.rounded, dc.verdict.describe(), dc.marked(), d2.computed, d2.rounded, d2.verdict.describe(), d2.marked()
            ));
        }
    }
    let d2 = &r.design_printed_a;
    out.push(format!(
        "The paper evidently solved eq. 16 with its rounded A (−40.8333, −0.4167): that gives K = [{:.7}, {:.7}], P₁₂ = {:.7}, P₂₂ = {:.7}, so its K₁ = 3121.7079 and P₁₂ = 3.121 are truncated, not rounded. With the exact A of the derivation K₁ = {:.7} happens to round to the printed digits.",
        d2.k[0], d2.k[1], d2.p[0][1], d2.p[1][1], d.k[0]
    ));
    out.push(format!(
        "P₁₁ is fixed by the (1, 2) entry of eq. 16: P₁₁ = P₁₂P₂₂/R − A₂₁P₂₂ − A₂₂P₁₂ = {:.4}, so the printed 1000.9381 is a misprint (a '3' dropped); the printed P gives a Riccati residual of {} against {} once P₁₁ is corrected. K = R⁻¹BᵀP only involves P₁₂ and P₂₂, so eq. 23 is consistent with the correct P.",
        d.p[0][0],
        e(d.printed_p_residual),
        e(d.corrected_p_residual)
    ));
    out.push(format!("K agrees with eq. 23 to a relative {:.1e} (K₁ {:.7} vs 3121.7079, K₂ {:.7} vs 3162.8480).", (0..2).map(|j| ((d.k[j] - pk[j]) / pk[j]).abs()).fold(0.0, f64::max), d.k[0], d.k[1]));
    out
}

/// The label of a Fig. 4 run: the reading of F_g and, when reversed, its direction.
fn fig4_label<P>(x: &Fig4<P>) -> String {
    if x.sign < 0.0 { format!("{}, away from the crank", gas_label(x.gas)) } else { gas_label(x.gas).to_string() }
}

/// Fig. 4's table and findings: each run's swing against the course, the
/// mechanism behind it in numbers (the torque of F_g at P against
/// gravity's stiffness there), and what the direction of F_g, which the
/// text does not fix, does to it.
fn fig4_section<P>(r: &Results<P>) -> (Vec<RowView>, Vec<String>) {
    let rows = r
        .fig4
        .iter()
        .map(|x| row(vec![fig4_label(x), f(x.theta_min, 5), f(x.theta_max, 5), f(x.theta_max - x.theta_min, 5), format!("{:.2}°", (x.theta_max - x.theta_min).to_degrees())]))
        .collect();
    let mut findings: Vec<String> = r
        .fig4
        .iter()
        .map(|x| {
            let within = x.theta_min > -3.0 * PI / 4.0 && x.theta_max < -PI / 4.0;
            let delta = x.torque / x.stiffness;
            format!(
                "{}: θ ∈ [{:.4}, {:.4}] rad, a swing of {:.4} rad ({:.1} % of the {:.4} rad course −3π/4 … −π/4); {}. Why: at P the peak of F_g (0.056) is a torque of {:.4e} N·m on the crank, against gravity's stiffness there −M(P)·A₂₁ = {:.4e} N·m/rad: a static deflection of {:.4e} rad, and a step of F_g from rest swings up to about twice that, {:.4e} rad (linear, undamped), against the margin of π/4 = {:.4} rad from P to either end of the course.",
                fig4_label(x),
                x.theta_min,
                x.theta_max,
                x.theta_max - x.theta_min,
                100.0 * (x.theta_max - x.theta_min) / (PI / 2.0),
                PI / 2.0,
                if within { "it stays short of −π/4 … −3π/4, as the paper states" } else { "it leaves the course −π/4 … −3π/4, unlike the paper's statement" },
                x.torque,
                x.stiffness,
                delta,
                2.0 * delta.abs(),
                PI / 4.0
            )
        })
        .collect();
    let piston: Vec<&Fig4<P>> = r.fig4.iter().filter(|x| x.gas == GasMode::PistonForce).collect();
    if let [to, away] = piston[..]
        && to.sign > 0.0
        && away.sign < 0.0
    {
        let side = |x: &Fig4<P>| if x.theta_max - X_EQ[0] > X_EQ[0] - x.theta_min { "towards −π/4 (θ above P)" } else { "towards −3π/4 (θ below P)" };
        findings.push(format!(
            "The text does not fix the direction of F_g (eq. 11 subtracts its torque, eq. 13 gives only its size): towards the crank (the model's f_g) θ ∈ [{:.4}, {:.4}] rad, swinging {}; away from the crank θ ∈ [{:.4}, {:.4}] rad, swinging {}. The swings are {:.4} and {:.4} rad: the direction moves Fig. 4 to the other side of P, not its size, and either way it stays {} the course.",
            to.theta_min,
            to.theta_max,
            side(to),
            away.theta_min,
            away.theta_max,
            side(away),
            to.theta_max - to.theta_min,
            away.theta_max - away.theta_min,
            if [to, away].iter().all(|x| x.theta_min > -3.0 * PI / 4.0 && x.theta_max < -PI / 4.0) { "short of" } else { "not within" }
        ));
    }
    (rows, findings)
}

/// The error table: every metric of every closed loop.
fn error_rows<P>(r: &Results<P>) -> Vec<RowView> {
    r.variants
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
                e(m.steady_peak_e1),
                e(m.steady_amp_e2),
                v.exact_deviation.map_or("—".into(), e),
            ])
        })
        .collect()
}

/// Does the paper's conclusion hold? Compared by the true peak of |e₁|.
fn conclusion<P>(r: &Results<P>) -> Vec<String> {
    let vp = r.variant("fig5_printed").metrics;
    let vd = r.variant("fig5_deviation").metrics;
    let vn = r.variant("fig6_nonlinear").metrics;
    let vg = r.variant("fig6_nonlinear_gas").metrics;
    let vt = r.variant("fig6_torque").metrics;
    let a21 = control::paper_a()[1][0];
    let exact = r.variant("fig5_deviation").exact;
    vec![
        format!(
            "Steady error of θ over the last 3 periods, as mean, amplitude (half peak-to-peak) and peak (max |e₁|): eq. 18 as printed {:.4e}, {:.4e}, {:.4e} rad; linearization about P {:.4e}, {:.4e}, {:.4e} rad; nonlinear {:.4e}, {:.4e}, {:.4e} rad; nonlinear with F_g {:.4e}, {:.4e}, {:.4e} rad; nonlinear with U as a raw torque {:.4e}, {:.4e}, {:.4e} rad.",
            vp.steady_mean_e1, vp.steady_amp_e1, vp.steady_peak_e1, vd.steady_mean_e1, vd.steady_amp_e1, vd.steady_peak_e1, vn.steady_mean_e1, vn.steady_amp_e1, vn.steady_peak_e1, vg.steady_mean_e1, vg.steady_amp_e1, vg.steady_peak_e1, vt.steady_mean_e1, vt.steady_amp_e1, vt.steady_peak_e1
        ),
        format!(
            "The nonlinear error is not symmetric about its mean: |mean| + amplitude = {:.4e} rad, the true peak {:.4e} rad ({:+.1} %). The comparisons below use the true peak.",
            vn.steady_mean_e1.abs() + vn.steady_amp_e1,
            vn.steady_peak_e1,
            100.0 * (vn.steady_mean_e1.abs() + vn.steady_amp_e1 - vn.steady_peak_e1) / vn.steady_peak_e1
        ),
        format!(
            "The paper's conclusion (the nonlinear error is lower than the linear one) {} against eq. 18 as printed (peak |e₁| {:.4e} vs {:.4e} rad), and {} against the linearization in deviation coordinates (peak {:.4e} vs {:.4e} rad).",
            if vn.steady_peak_e1 < vp.steady_peak_e1 { "holds" } else { "does not hold" },
            vn.steady_peak_e1,
            vp.steady_peak_e1,
            if vn.steady_peak_e1 < vd.steady_peak_e1 { "holds" } else { "does not hold" },
            vn.steady_peak_e1,
            vd.steady_peak_e1
        ),
        format!(
            "Why: eq. 18 is printed in absolute coordinates, so its spring term {a21}·x₁ pulls towards x₁ = 0 instead of P = −π/2. Around the reference (mean −π/2) that is a constant acceleration of {:.2} rad/s² which the proportional feedback can only balance with a constant error e₁ = {:.2}·(π/2)/(K₁ − A₂₁) = {:.4e} rad. This offset is an artefact of how eq. 18 is written, not a property of linear control. In deviation coordinates the linear model has no offset; its error is the pure sinusoid of the exact steady state (amplitude {:.4e} rad), and the nonlinear model differs from it only through the θ-dependence of the gravity term, of M(θ) and the velocity terms over the ±π/4 swing, which makes its amplitude somewhat larger and its mean slightly non-zero (the mechanism is not symmetric about P). So the nonlinear error is lower than the printed linear one, but not lower than a correctly linearized model's.",
            -a21 * PI / 2.0,
            -a21,
            -a21 * PI / 2.0 / (control::paper_k()[0] - a21),
            exact.map_or(f64::NAN, |s| s.amplitude[0].norm())
        ),
        format!(
            "With U applied as a raw torque (fig6_torque, τ_u = U in N·m instead of M(θ)·U), the same gains act 1/M(P) = {:.1} times more strongly at P and the loop is stiff (poles {}): its steady error has the peak {:.4e} rad against {:.4e} rad with the paper's convention.",
            r.design.b_torque[1],
            r.design.torque_poles.iter().map(cplx).collect::<Vec<_>>().join(", "),
            vt.steady_peak_e1,
            vn.steady_peak_e1
        ),
    ]
}

/// The stiffness table and its discussion.
fn stiffness_section<P>(r: &Results<P>) -> (Vec<RowView>, Vec<String>) {
    let d = &r.design;
    let rows = r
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
    let findings = vec![
        format!(
            "Closed-loop poles with the paper's convention: {}; with U as a raw torque: {}. An explicit method's step is bounded by its stability region (|hλ| ≲ 3.3 for DOPRI5), so it needs about 10 s·|λ_fast|/3.3 steps whatever the tolerance; Radau IIA (L-stable) steps by accuracy only.",
            d.lqr.closed_loop_poles.iter().map(cplx).collect::<Vec<_>>().join(", "),
            d.torque_poles.iter().map(cplx).collect::<Vec<_>>().join(", ")
        ),
        "The RK4 row is a different system (the controller is sampled every 0.1 ms and held); its difference from the continuous loop is the effect of sampling, not an integration error. At 1 kHz the sampled loop is unstable (K₂·h ≈ 3.2 > 2).".to_string(),
    ];
    (rows, findings)
}

/// One row per parameter: its nominal value and the steady mean ± amplitude
/// of e₁ (mrad) at each change.
fn sweep_table<P>(study: &[OneAtATime<P>]) -> Vec<RowView> {
    let units = ["kg", "kg", "kg", "m", "m", "N·m·s"];
    study
        .iter()
        .zip(units)
        .map(|(o, u)| {
            let mut cells = vec![format!("{} ({} {u})", o.parameter, o.nominal)];
            cells.extend(o.results.iter().map(|c| format!("{:.3} ± {:.3}", c.metrics.steady_mean_e1 * 1e3, c.metrics.steady_amp_e1 * 1e3)));
            row(cells)
        })
        .collect()
}

/// The ranking of the parameters under both conventions, side by side.
fn ranking_rows<P>(sw: &Sweep<P>) -> Vec<RowView> {
    let nominal = Sweep::ranking(&sw.one_at_a_time);
    let true_mass = Sweep::ranking(&sw.one_at_a_time_true_mass);
    nominal
        .iter()
        .zip(&true_mass)
        .enumerate()
        .map(|(i, (a, b))| row(vec![(i + 1).to_string(), a.0.to_string(), e(a.1), b.0.to_string(), e(b.1)]))
        .collect()
}

/// What the parametric study shows, under both conventions.
fn sweep_findings<P>(r: &Results<P>) -> Vec<String> {
    let sw = &r.sweep;
    let vn = r.variant("fig6_nonlinear").metrics;
    let mut out = Vec::new();
    let all: Vec<&CaseResult<P>> = sw.one_at_a_time.iter().flat_map(|o| &o.results).collect();
    if let (Some(lo), Some(hi)) = (
        all.iter().min_by(|a, b| a.metrics.steady_amp_e1.total_cmp(&b.metrics.steady_amp_e1)),
        all.iter().max_by(|a, b| a.metrics.steady_amp_e1.total_cmp(&b.metrics.steady_amp_e1)),
    ) {
        out.push(format!("One at a time, τ_u = M_nominal(θ)·U: the steady amplitude of e₁ ranges from {:.4e} to {:.4e} rad (nominal {:.4e} rad).", lo.metrics.steady_amp_e1, hi.metrics.steady_amp_e1, vn.steady_amp_e1));
    }
    for (label, study) in [("M_nominal", &sw.one_at_a_time), ("M_true", &sw.one_at_a_time_true_mass)] {
        for o in study.iter() {
            let a: Vec<f64> = o.results.iter().map(|c| c.metrics.steady_amp_e1).collect();
            let spread = a.iter().copied().fold(f64::NEG_INFINITY, f64::max) - a.iter().copied().fold(f64::INFINITY, f64::min);
            out.push(format!("τ_u = {label}(θ)·U, {}: amplitude {:.4e} … {:.4e} rad over −20 … +20 % (spread {:.2e} rad).", o.parameter, a.first().copied().unwrap_or(f64::NAN), a.last().copied().unwrap_or(f64::NAN), spread));
        }
    }
    let (rn, rt) = (Sweep::ranking(&sw.one_at_a_time), Sweep::ranking(&sw.one_at_a_time_true_mass));
    let names = |r: &[(&str, f64)]| r.iter().map(|x| x.0).collect::<Vec<_>>().join(" > ");
    out.push(format!(
        "Ranking by the spread of the amplitude: with τ_u = M_nominal·U {}; with τ_u = M_true·U {}. {}",
        names(&rn),
        names(&rt),
        if rn.first().map(|x| x.0) == rt.first().map(|x| x.0) {
            "The same parameter dominates under both.".to_string()
        } else {
            format!(
                "The dominant parameter changes ({} with τ_u = M_nominal·U, {} with M_true·U): converting U with the nominal mass matrix makes the plant's acceleration M_nominal/M_true·U, so every parameter of M(θ) also scales the loop gain, which the paper's reading (U an acceleration of the true plant) leaves out.",
                rn.first().map_or("?", |x| x.0),
                rt.first().map_or("?", |x| x.0)
            )
        }
    ));
    let g: Vec<f64> = sw.grid.iter().flatten().map(|c| c.metrics.steady_amp_e1).collect();
    out.push(format!("l2 × m3 grid (τ_u = M_nominal·U): amplitude {:.4e} … {:.4e} rad.", g.iter().copied().fold(f64::INFINITY, f64::min), g.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
    out
}

/// The geometry's parameters and, away from Table 1, the side-by-side rows.
fn geometry_section<P>(r: &Results<P>) -> (Vec<RowView>, Vec<RowView>) {
    let params = r
        .geometry
        .params
        .iter()
        .map(|g| row(vec![g.name.clone(), format!("{}", g.value), g.unit.clone(), g.table1.map_or("—".into(), |t| format!("{t}"))]))
        .collect();
    let comparisons = r.comparisons.iter().map(|c| row(vec![c.name.clone(), format!("{:.7}", c.paper), format!("{:.7}", c.computed), format!("{:.4}", c.computed / c.paper)])).collect();
    (params, comparisons)
}

/// Everything the templates show.
pub fn build<P: Parameters>(r: &Results<P>, figures: Vec<FigureView>, files: Vec<String>) -> View {
    let digits: Vec<DigitView> = r.digits.iter().zip(&r.digits_printed_a).map(|(a, b)| digit_view(a, b)).collect();
    let (fig4_rows, fig4_findings) = fig4_section(r);
    let (stiff_rows, stiff_findings) = stiffness_section(r);
    let (geometry_rows, comparisons) = geometry_section(r);
    let checks: Vec<CheckView> = r.checks.iter().map(|c| CheckView { name: c.name.clone(), passed: c.passed, detail: c.detail.clone() }).collect();
    let passed = checks.iter().filter(|c| c.passed).count();
    View {
        model: r.options.derivation.as_ref().map_or(r.geometry.model.clone(), |d| d.model.clone()),
        geometry: r.geometry.describe(),
        table1: r.geometry.table1,
        geometry_rows,
        comparisons,
        conventions: conventions(),
        numerics: numerics(r),
        summary: summary(r, passed, checks.len()),
        equations: r.options.derivation.as_ref().map(|d| mathml::blocks(&d.latex)),
        matrices: matrices(r),
        digits,
        design_findings: design_findings(r),
        fig4_rows,
        fig4_findings,
        error_rows: error_rows(r),
        conclusion: conclusion(r),
        stiff_rows,
        stiff_findings,
        sweep_header: sweep::CHANGES.iter().map(|c| format!("{:+.0} %", c * 100.0)).collect(),
        sweep_rows: sweep_table(&r.sweep.one_at_a_time),
        sweep_rows_true_mass: sweep_table(&r.sweep.one_at_a_time_true_mass),
        ranking_rows: ranking_rows(&r.sweep),
        sweep_findings: sweep_findings(r),
        controller_rows: controller_rows(r),
        controller_targets: r.controllers.targets().iter().map(|(what, met, got)| format!("{}: {what} — {got}", if *met { "met" } else { "not met" })).collect(),
        figures,
        all_passed: passed == checks.len(),
        passed,
        checks,
        audit: r.options.audit.clone(),
        audit_line: audit_line(r.options.audit.as_ref()),
        timings: r.timings.iter().map(|(n, d)| row(vec![n.clone(), format!("{:.3}", d.as_secs_f64())])).collect(),
        files,
    }
}

/// Beyond the paper: law, steady peak |e₁|, steady RMS e₁, steady peak and
/// RMS |τ_u|, the steady peak |e₁| with F_g, and the share of Monte Carlo
/// plants on which the law beats the paper's LQR.
fn controller_rows<P>(r: &Results<P>) -> Vec<RowView> {
    r.controllers
        .entries
        .iter()
        .map(|c| {
            row(vec![
                c.law.name().to_string(),
                e(c.nominal.steady_peak_e1),
                e(c.nominal.steady_rms_e1),
                format!("{:.4}", c.nominal.steady_peak_torque),
                format!("{:.4}", c.nominal.steady_rms_torque),
                e(c.with_gas.steady_peak_e1),
                if c.monte_carlo_better_fraction.is_finite() { format!("{:.0} % of {}", 100.0 * c.monte_carlo_better_fraction, r.controllers.plants) } else { "—".into() },
            ])
        })
        .collect()
}

/// The section a figure is shown in, by its file key.
fn section_of(key: &str) -> &'static str {
    match key {
        "fig4" => "fig4",
        "controllers" => "controllers",
        k if k.starts_with("sweep") => "parametric",
        _ => "tracking",
    }
}

impl View {
    /// The figures of a section (`fig4`, `tracking`, `parametric`), in order.
    pub fn figs(&self, section: &str) -> Vec<&FigureView> {
        self.figures.iter().filter(|f| section_of(&f.key) == section).collect()
    }

    /// One figure by its file key.
    pub fn fig(&self, key: &str) -> Option<&FigureView> {
        self.figures.iter().find(|f| f.key == key)
    }
}

/// The audit's verdict in one line: N errata, k of which change a
/// published result, C consequences (the audit's own counts).
fn audit_line(audit: Option<&AuditSummary>) -> String {
    match audit {
        None => "the audit of the paper did not run".into(),
        Some(a) => format!("{} errata, {} of which change a published result; {} consequences", a.errata, a.changing, a.consequences),
    }
}

/// The summary box: the checks, the audit and three headline numbers (the
/// gains against eq. 23, the nonlinear loop's steady error, the poles).
fn summary<P>(r: &Results<P>, passed: usize, total: usize) -> Vec<Fact> {
    let d = &r.design;
    let pk = control::paper_k();
    let k_rel = (0..2).map(|j| ((d.k[j] - pk[j]) / pk[j]).abs()).fold(0.0, f64::max);
    let vn = r.variant("fig6_nonlinear").metrics;
    let poles = d.lqr.closed_loop_poles.iter().map(cplx).collect::<Vec<_>>().join(", ");
    vec![
        Fact::new("checks", if passed == total { format!("all {total} passed") } else { format!("{passed} of {total} passed, {} failed", total - passed) }),
        Fact::new("audit of the paper", audit_line(r.options.audit.as_ref())),
        Fact::new("LQR gains K against eq. 23", format!("K = [{:.4}, {:.4}], within a relative {k_rel:.1e} of the printed [{}, {}]", d.k[0], d.k[1], pk[0], pk[1])),
        Fact::new("steady tracking error, nonlinear loop (Fig. 6)", format!("peak max abs e₁ = {:.3e} rad, mean {:.3e} rad over the last 3π s", vn.steady_peak_e1, vn.steady_mean_e1)),
        Fact::new("closed-loop poles eig(A − BK) at P", format!("{poles} (1/s): {}", if d.lqr.closed_loop_poles.iter().all(|p| p.re < 0.0) { "asymptotically stable" } else { "not asymptotically stable" })),
    ]
}
