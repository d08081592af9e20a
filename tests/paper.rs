//! End-to-end test of `lagrangen paper`: runs the main job into a temporary
//! folder and checks its results against independent ground truth (the
//! closed-form 2×2 Riccati solution, the exact periodic steady state of the
//! linear loops, an independent fixed-step integration of Fig. 4), that every
//! output file exists and parses, and that report.html renders in headless
//! Chromium.
//!
//! The job runs once per test binary (the tests share the run through a
//! `OnceLock`), with a `lagrangen derive` beside it during its simulations.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use lagrangen_generated::slider_crank as sc;
use nalgebra::Matrix2;
use serde_json::Value;

mod support;

struct Job {
    dir: PathBuf,
    output: Output,
    results: Value,
    /// `lagrangen derive`, started while the paper job simulated.
    beside: Output,
    /// Whether the paper job was still running when that derive ended.
    paper_still_running: bool,
}

/// Runs `lagrangen paper --out DIR` once, and a `lagrangen derive` while
/// it simulates: the paper job holds symbolica only in the child process
/// of its symbolic part, so the derive neither waits nor aborts.
fn job() -> &'static Job {
    static JOB: OnceLock<Job> = OnceLock::new();
    JOB.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-e2e");
        let _ = std::fs::remove_dir_all(&dir);
        let logs = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-e2e-logs");
        std::fs::create_dir_all(&logs).unwrap();
        let (out_log, err_log) = (logs.join("stdout"), logs.join("stderr"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_lagrangen"))
            .arg("paper")
            .arg("--out")
            .arg(&dir)
            .stdout(std::fs::File::create(&out_log).unwrap())
            .stderr(std::fs::File::create(&err_log).unwrap())
            .spawn()
            .expect("runs the binary");
        // Wait for the simulations to start (the first progress line after the symbolic part).
        let t0 = std::time::Instant::now();
        while !std::fs::read_to_string(&err_log).unwrap_or_default().contains("Fig. 4:") {
            assert!(child.try_wait().unwrap().is_none(), "the paper job ended before its simulations:\n{}", std::fs::read_to_string(&err_log).unwrap_or_default());
            assert!(t0.elapsed().as_secs() < 900, "the paper job never reached its simulations");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let beside = Command::new(env!("CARGO_BIN_EXE_lagrangen")).arg("derive").output().expect("runs the binary");
        let paper_still_running = child.try_wait().unwrap().is_none();
        let status = child.wait().unwrap();
        let output = Output { status, stdout: std::fs::read(&out_log).unwrap(), stderr: std::fs::read(&err_log).unwrap() };
        let results = std::fs::read_to_string(dir.join("results.json")).map(|s| serde_json::from_str(&s).expect("results.json is JSON")).unwrap_or(Value::Null);
        Job { dir, output, results, beside, paper_still_running }
    })
}

#[test]
fn a_derive_during_the_simulations_neither_waits_nor_aborts() {
    let j = job();
    let err = String::from_utf8_lossy(&j.beside.stderr);
    assert!(j.beside.status.success(), "derive beside the paper job: exit {:?}\n{err}", j.beside.status.code());
    assert!(String::from_utf8_lossy(&j.beside.stdout).contains("M[0][0]"), "derive printed no equations");
    assert!(!err.contains("waiting for another lagrangen"), "derive waited for the paper job: {err}");
    assert!(j.paper_still_running, "the paper job ended before the derive did; the overlap was not tested");
    assert!(j.output.status.success(), "the paper job: {}", String::from_utf8_lossy(&j.output.stderr));
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn mat2(v: &Value) -> Matrix2<f64> {
    Matrix2::new(num(&v[0][0]), num(&v[0][1]), num(&v[1][0]), num(&v[1][1]))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A at P by hand from the model file (Table 1): at θ = −π/2 the crank is
/// vertical, M(P) = l2²·(m2/2 + m3 + m4) (disc crank, rod and piston moving
/// with the crank pin horizontally), the gravity stiffness is g·l2·m3/2 (the
/// rod's CG at half the pin's height) and the damping is b.
fn a_by_hand() -> (f64, f64) {
    a_by_hand_at(1.0, 0.5, 0.5, 0.04, 9.8, 0.001)
}

/// The same at any geometry (kg, kg, kg, m, m/s², N·m·s).
fn a_by_hand_at(m2: f64, m3: f64, m4: f64, l2: f64, g: f64, b: f64) -> (f64, f64) {
    let m = l2 * l2 * (m2 / 2.0 + m3 + m4);
    (-(g * l2 * m3 / 2.0) / m, -b / m)
}

/// The CARE for A = [[0, 1], [a, c]], B = [0, 1]ᵀ, Q = diag(q, q), R = r in
/// closed form: entry (1,1) gives P12, (2,2) gives P22, (1,2) gives P11.
fn lqr_closed_form(a: f64, c: f64, q: f64, r: f64) -> (Matrix2<f64>, [f64; 2]) {
    let p12 = r * (a + (a * a + q / r).sqrt());
    let p22 = r * (c + (c * c + (2.0 * p12 + q) / r).sqrt());
    let p11 = p12 * p22 / r - a * p22 - c * p12;
    (Matrix2::new(p11, p12, p12, p22), [p12 / r, p22 / r])
}

#[test]
fn the_paper_job_reproduces_the_paper() {
    let j = job();
    let stdout = String::from_utf8_lossy(&j.output.stdout);
    let stderr = String::from_utf8_lossy(&j.output.stderr);
    assert!(j.output.status.success(), "exit {:?}\nstdout:\n{stdout}\nstderr:\n{stderr}", j.output.status.code());
    // The summary table is on stdout (after symbolica's licence box).
    assert!(stdout.contains("checks: ") && stdout.contains(" passed"), "{stdout}");
    assert!(!stdout.contains("[FAIL]"), "{stdout}");
    let r = &j.results;
    assert_eq!(r["all_passed"], Value::Bool(true));

    // A within 1e-4 of eq. 17, and equal to the hand linearization.
    let a = mat2(&r["a"]);
    let eq17 = Matrix2::new(0.0, 1.0, -40.8333, -0.4167);
    assert!((a - eq17).abs().max() <= 1e-4, "A = {a}");
    let (a21, a22) = a_by_hand();
    assert!(rel(a[(1, 0)], a21) < 1e-12 && rel(a[(1, 1)], a22) < 1e-12, "A = {a}, by hand {a21} {a22}");

    // K within a relative 1e-4 of eq. 23.
    let k = [num(&r["k"][0]), num(&r["k"][1])];
    assert!(rel(k[0], 3121.7079) < 1e-4 && rel(k[1], 3162.8480) < 1e-4, "K = {k:?}");

    // P and K equal the closed-form solution; the Riccati residual holds.
    let (p_cf, k_cf) = lqr_closed_form(a21, a22, 1e4, 1e-3);
    let p = mat2(&r["p"]);
    assert!((p - p_cf).abs().max() / p_cf.abs().max() < 1e-10, "P = {p}, closed form {p_cf}");
    assert!(rel(k[0], k_cf[0]) < 1e-10 && rel(k[1], k_cf[1]) < 1e-10, "K = {k:?}, closed form {k_cf:?}");
    assert!((p[(0, 0)] - 10003.9382).abs() < 1e-3, "P11 = {}", p[(0, 0)]);
    let b = nalgebra::Vector2::new(0.0, 1.0);
    let g = b * b.transpose() / 1e-3;
    let q = Matrix2::identity() * 1e4;
    let res = a.transpose() * p + p * a - p * g * p + q;
    let scale = (a.transpose() * p).norm() + (p * a).norm() + (p * g * p).norm() + q.norm();
    assert!(res.norm() / scale <= 1e-10, "relative residual {}", res.norm() / scale);
    assert!(num(&r["riccati_relative_residual"]) <= 1e-10);
    // The closed-loop poles: s² + (K2 − a22)s + (K1 − a21) = 0.
    let (tr, det) = (k[1] - a22, k[0] - a21);
    let disc = (tr * tr - 4.0 * det).sqrt();
    let poles = [(-tr - disc) / 2.0, (-tr + disc) / 2.0];
    for (i, pole) in poles.iter().enumerate() {
        assert!(rel(num(&r["closed_loop_poles"][i][0]), *pole) < 1e-9, "pole {i}: {} vs {pole}", r["closed_loop_poles"][i]);
    }
    // The printed digits: P11 is a misprint, P12 truncated.
    let digits = r["printed_digits"].as_array().unwrap();
    let verdict = |n: &str| digits.iter().find(|d| d["name"] == n).map(|d| d["verdict"].as_str().unwrap().to_string()).unwrap();
    assert_eq!(verdict("P11"), "DigitDropped");
    assert_eq!(verdict("P12"), "Truncated");
    assert_eq!(verdict("K2"), "Rounded");

    // The closed loops against the exact periodic steady state.
    let loops = r["closed_loops"].as_array().unwrap();
    let lp = |key: &str| loops.iter().find(|l| l["key"] == key).unwrap_or_else(|| panic!("no loop {key}"));
    let w = 2.0;
    // e1'' + (K2 − c)e1' + (K1 − a)e1 = F(t) with F = a·(x1* − x1_eq) + c·x2* − ẋ2*.
    let steady = |a: f64, c: f64, kk: [f64; 2], offset_x1: f64| -> (f64, f64) {
        let f_hat = nalgebra::Complex::new(c * PI / 2.0, -(a * PI / 4.0 + PI));
        let den = nalgebra::Complex::new(kk[0] - a - w * w, w * (kk[1] - c));
        let amp = (f_hat / den).norm();
        let mean = a * offset_x1 / (kk[0] - a);
        (mean, amp)
    };
    let (_, amp_dev) = steady(a21, a22, k, 0.0);
    let dev = lp("fig5_deviation");
    assert!(rel(num(&dev["steady_amplitude_e1_rad"]), amp_dev) < 1e-4, "{dev} vs {amp_dev}");
    assert!(num(&dev["steady_mean_e1_rad"]).abs() < 1e-5, "{dev}");
    // Eq. 18 as printed: absolute coordinates, so x1* − 0 has the mean −π/2.
    let (mean_pr, amp_pr) = steady(-40.8333, -0.4167, [3121.7079, 3162.8480], -PI / 2.0);
    let pr = lp("fig5_printed");
    assert!(rel(num(&pr["steady_amplitude_e1_rad"]), amp_pr) < 1e-4, "{pr} vs {amp_pr}");
    assert!(rel(num(&pr["steady_mean_e1_rad"]), mean_pr) < 1e-4, "{pr} vs {mean_pr}");

    // The nonlinear closed loop: steady error amplitude below 0.01 rad, and
    // the metrics agree with the trajectory in the CSV file.
    let nl = lp("fig6_nonlinear");
    let amp_nl = num(&nl["steady_amplitude_e1_rad"]);
    assert!(amp_nl < 0.01, "{nl}");
    let (header, rows) = read_csv(&j.dir.join("fig6_nonlinear.csv"));
    assert_eq!(header[0], "t [s]");
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap_or_else(|| panic!("no column {name}"));
    let (ct, cth, ce1) = (col("t "), col("theta "), col("e1 "));
    let t_end = rows.last().unwrap()[ct];
    assert!((t_end - 30.0).abs() < 1e-12);
    let window: Vec<&Vec<f64>> = rows.iter().filter(|r| r[ct] >= t_end - 3.0 * PI).collect();
    let e1: Vec<f64> = window.iter().map(|r| r[cth] - (PI / 4.0 * (2.0 * r[ct]).sin() - PI / 2.0)).collect();
    for (r, e) in window.iter().zip(&e1) {
        assert!((r[ce1] - e).abs() < 1e-11, "e1 column disagrees with θ − θ* at t = {}", r[ct]);
    }
    let half_p2p = 0.5 * (e1.iter().copied().fold(f64::MIN, f64::max) - e1.iter().copied().fold(f64::MAX, f64::min));
    assert!(rel(half_p2p, amp_nl) < 1e-9, "{half_p2p} vs {amp_nl}");

    // Fig. 4: every switching time hit; θ(10) against an independent RK4
    // integration of the generated rhs, segment by segment between switches.
    for f in r["fig4"].as_array().unwrap() {
        assert_eq!(f["switching_times_hit"], Value::Bool(true), "{f}");
        assert_eq!(f["switching_times"].as_array().unwrap().len(), 6);
    }
    let (h4, rows4) = read_csv(&j.dir.join("fig4_piston_force.csv"));
    assert!(h4.iter().any(|h| h == "F_g [N]"), "{h4:?}");
    let last = rows4.last().unwrap();
    assert!((last[0] - 10.0).abs() < 1e-12);
    let theta10 = rk4_fig4(10.0, 1.0);
    assert!((last[1] - theta10[0]).abs() < 1e-7, "θ(10) = {} vs independent {}", last[1], theta10[0]);
    let fmin = rows4.iter().map(|r| r[1]).fold(f64::MAX, f64::min);
    let fig4p = r["fig4"].as_array().unwrap().iter().find(|f| f["gas"] == "PistonForce").unwrap();
    assert!(rel(fmin, num(&fig4p["theta_min_rad"])) < 1e-11, "{fmin} vs {}", fig4p["theta_min_rad"]);
    // The direction the text does not fix: F_g away from the crank, against the same
    // independent integration with the force negated; it swings to the other side of P.
    let (_, rows_r) = read_csv(&j.dir.join("fig4_piston_force_reversed.csv"));
    let theta10_r = rk4_fig4(10.0, -1.0);
    assert!((rows_r.last().unwrap()[1] - theta10_r[0]).abs() < 1e-7, "θ(10) = {} vs independent {}", rows_r.last().unwrap()[1], theta10_r[0]);
    let fig4r = &r["fig4_reversed"][0];
    assert_eq!(fig4r["direction"], "away from the crank");
    assert_eq!(fig4r["switching_times_hit"], Value::Bool(true));
    let (lo_t, hi_t) = (num(&fig4p["theta_min_rad"]) + PI / 2.0, num(&fig4p["theta_max_rad"]) + PI / 2.0);
    let (lo_a, hi_a) = (num(&fig4r["theta_min_rad"]) + PI / 2.0, num(&fig4r["theta_max_rad"]) + PI / 2.0);
    assert!(-lo_t > hi_t && hi_a > -lo_a, "towards the crank θ goes below P, away above: [{lo_t}, {hi_t}] vs [{lo_a}, {hi_a}]");
    // The mechanism: at P the peak 0.056 N on the piston is 0.056·l2 N·m on the crank (dx/dθ = ∓l2 at
    // θ = −π/2), against gravity's stiffness m3·g·l2/2 = 0.098 N·m/rad.
    assert!(rel(num(&fig4p["torque_at_p_n_m"]).abs(), 0.056 * 0.04) < 1e-9, "{}", fig4p["torque_at_p_n_m"]);
    assert!(rel(num(&fig4p["stiffness_at_p_n_m_per_rad"]), 0.5 * 9.8 * 0.04 / 2.0) < 1e-6, "{}", fig4p["stiffness_at_p_n_m_per_rad"]);

    // Stiffness: the explicit method crawls, the implicit one does not.
    let st = r["stiffness"].as_array().unwrap();
    let evals = |conv: &str, method: &str| {
        st.iter().find(|s| s["convention"].as_str().unwrap().contains(conv) && s["method"].as_str().unwrap().starts_with(method)).map(|s| s["rhs_evals"].as_u64().unwrap()).unwrap_or_else(|| panic!("no row {conv} {method}"))
    };
    assert!(evals("acceleration", "DOPRI5") > 100_000);
    assert!(evals("torque", "DOPRI5") > 10_000_000);
    assert!(evals("acceleration", "Radau") < 20_000 && evals("torque", "Radau") < 20_000);
}

/// θ(t_end) of Fig. 4 (F_g on the piston, times `sign`) by classical RK4
/// with the generated rhs, stepping exactly onto the switches of
/// 0.028·square(2t) + 0.028.
fn rk4_fig4(t_end: f64, sign: f64) -> [f64; 2] {
    let p = sc::Params::default();
    let mut x = [-PI / 2.0, 0.0];
    let mut t0 = 0.0;
    let mut k = 0;
    while t0 < t_end {
        let t1 = (f64::from(k + 1) * PI / 2.0).min(t_end);
        let fg = if k % 2 == 0 { sign * 0.056 } else { 0.0 };
        let n = 4000;
        let h = (t1 - t0) / f64::from(n);
        let f = |x: [f64; 2]| sc::rhs(&x, &[0.0, fg], &p);
        for _ in 0..n {
            let k1 = f(x);
            let k2 = f([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
            let k3 = f([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
            let k4 = f([x[0] + h * k3[0], x[1] + h * k3[1]]);
            for i in 0..2 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        t0 = t1;
        k += 1;
    }
    x
}

/// Reads a CSV file of numbers: a header whose every column names its unit
/// in brackets, then rows of finite numbers of the same width.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or_else(|| panic!("{}: empty", path.display())).split(',').map(str::to_string).collect();
    // A column of numbers names its unit in brackets; a column without one
    // holds identifiers (the parameter of the sweep), which must not be numbers.
    let names: Vec<bool> = header.iter().map(|h| !(h.contains(" [") && h.ends_with(']'))).collect();
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{}: row {} has {} fields", path.display(), i + 2, cells.len());
        let r: Vec<f64> = cells
            .iter()
            .zip(&names)
            .map(|(v, &is_name)| {
                if is_name {
                    assert!(!v.is_empty() && v.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'), "{}: row {}: bad name `{v}`", path.display(), i + 2);
                    assert!(v.parse::<f64>().is_err(), "{}: row {}: `{v}` is a number in a column without a unit", path.display(), i + 2);
                    0.0
                } else {
                    v.parse::<f64>().unwrap_or_else(|e| panic!("{}: row {}: `{v}`: {e}", path.display(), i + 2))
                }
            })
            .collect();
        assert_eq!(r.len(), header.len(), "{}: row {} has {} fields", path.display(), i + 2, r.len());
        assert!(r.iter().all(|v| v.is_finite()), "{}: row {} is not finite", path.display(), i + 2);
        rows.push(r);
    }
    assert!(!rows.is_empty(), "{}: no rows", path.display());
    (header, rows)
}

#[test]
fn every_output_file_exists_and_parses() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let expected = [
        "fig4_piston_force.csv",
        "fig4_force_as_torque.csv",
        "fig4_piston_force_reversed.csv",
        "fig5_printed.csv",
        "fig5_deviation.csv",
        "fig6_nonlinear.csv",
        "fig6_nonlinear_gas.csv",
        "stiffness.csv",
        "sweep_one_at_a_time.csv",
        "sweep_one_at_a_time_true_mass.csv",
        "fig5_deviation_gas.csv",
        "fig6_torque.csv",
        "sweep_l2_m3.csv",
        "fig4.svg",
        "fig5.svg",
        "fig6.svg",
        "steady_error.svg",
        "sweep_one_at_a_time.svg",
        "sweep_l2_m3.svg",
        "results.json",
        "report.md",
        "report.html",
    ];
    for f in expected {
        assert!(j.dir.join(f).is_file(), "{f} is missing");
    }
    let mut n_csv = 0;
    let mut svgs = Vec::new();
    for entry in std::fs::read_dir(&j.dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => {
                read_csv(&path);
                n_csv += 1;
            }
            Some("svg") => {
                let text = std::fs::read_to_string(&path).unwrap();
                let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{name}: not XML: {e}"));
                assert_eq!(doc.root_element().tag_name().name(), "svg", "{name}");
                assert!(j.dir.join(name.replace(".svg", ".png")).is_file(), "{name} has no PNG");
                svgs.push(name);
            }
            Some("png") => {
                let (w, h, _) = decode_png(&path);
                assert!(w >= 100 && h >= 100, "{name}: {w}×{h}");
            }
            _ => {}
        }
    }
    assert!(n_csv >= 9, "{n_csv} CSV files");
    // The HTML is well-formed (polyglot XHTML), self-contained and inlines every figure.
    let html = std::fs::read_to_string(j.dir.join("report.html")).unwrap();
    let doc = roxmltree::Document::parse_with_options(&html, roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() }).unwrap_or_else(|e| panic!("report.html does not parse: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "html");
    let inline = doc.descendants().filter(|n| n.tag_name().name() == "svg").count();
    assert_eq!(inline, svgs.len(), "inline SVGs in report.html vs SVG files {svgs:?}");
    for bad in ["<script", "<link", "src=\"http", "href=\"http", "@import", "url(http", "<img"] {
        assert!(!html.contains(bad), "report.html references `{bad}`");
    }
    for needle in ["10003.938", "3121.70", "3162.84", "−3π/4", "Audit of the paper", "Stiffness", "Parametric error", "angular acceleration", "dop853.f", "steady peak", "τ_u = M_true(θ)·U", "fig5_deviation_gas", "fig6_torque", "are Table 1's"] {
        assert!(html.contains(needle), "report.html lacks `{needle}`");
    }
    let md = std::fs::read_to_string(j.dir.join("report.md")).unwrap();
    // The audit section: the verdict (the counts from a reading of the paper, see
    // verify/audit/tests/errata.rs), worst first, consequences nested under their erratum.
    let verdict = "16 errata, 2 of which change a published result; 12 consequences";
    assert!(html.contains(verdict) && md.contains(&format!("**{verdict}")), "the audit's verdict is missing");
    let (e1, e2, k1) = (md.find("1. **[changes a published result] eq. 18").unwrap(), md.find("2. **[changes a published result] eq. 22, [1][1]").unwrap(), md.find("**eq. 23, K[1]").unwrap());
    assert!(e1 < e2 && md[..k1].rfind("eq. 22, [1][2] and [2][1]: truncated") > Some(e2), "the gain K1 is under the P12 erratum");
    assert!(md.contains("away from the crank") && md.contains("The text does not fix the direction of F_g"), "Fig. 4 with both directions of F_g");
    for needle in ["## Control design", "## Fig. 4", "## Tracking errors", "## Stiffness", "## Parametric error", "## Audit of the paper", "## Checks", "## Timings", "](fig5.svg)", "```math\n"] {
        assert!(md.contains(needle), "report.md lacks `{needle}`");
    }
    // results.json has every section.
    for key in ["a", "p", "k", "closed_loop_poles", "fig4", "fig4_reversed", "closed_loops", "stiffness", "sweep", "controllers", "controllers_targets", "checks", "timings_s"] {
        assert!(!j.results[key].is_null(), "results.json lacks {key}");
    }
    // The controller comparison: one entry per law, with its figures.
    let laws: Vec<&str> = j.results["controllers"].as_array().unwrap().iter().map(|e| e["name"].as_str().unwrap()).collect();
    assert_eq!(laws, ["paper LQR", "feedforward + LQR", "gain-scheduled LQR"]);
    for e in j.results["controllers"].as_array().unwrap() {
        for key in ["steady_peak_e1", "steady_rms_e1", "peak_torque", "rms_torque"] {
            assert!(e[key].as_f64().is_some_and(|v| v.is_finite() && v >= 0.0), "controllers: {key} of {e}");
        }
    }
    let runs = j.results["sweep"]["runs"].as_u64().unwrap();
    assert_eq!(runs, 6 * 5 + 9 * 9);
}

fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()].chunks(ch).map(|c| if ch >= 3 { [c[0], c[1], c[2]] } else { [c[0], c[0], c[0]] }).collect();
    (info.width, info.height, px)
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let Some(chrome) = support::chromium::require("the_report_renders_in_headless_chromium") else { return };
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let base = Path::new(env!("CARGO_TARGET_TMPDIR")).join("chromium-test");
    let _ = std::fs::remove_dir_all(&base);
    let profile = base.join("profile");
    std::fs::create_dir_all(&profile).unwrap();
    let shot = base.join("report.png");
    let report = std::fs::canonicalize(j.dir.join("report.html")).unwrap();
    let o = Command::new(&chrome)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic", "--no-first-run", "--disable-component-update", "--disable-sync"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1280,2000")
        .arg(format!("file://{}", report.display()))
        .output()
        .unwrap();
    assert!(shot.is_file(), "no screenshot; chromium exit {:?}\n{}", o.status.code(), String::from_utf8_lossy(&o.stderr));
    let (w, h, px) = decode_png(&shot);
    assert_eq!((w, h), (1280, 2000));
    let non_white = px.iter().filter(|p| p.iter().any(|&c| c < 240)).count();
    let mut colours: Vec<[u8; 3]> = px.clone();
    colours.sort_unstable();
    colours.dedup();
    assert!(non_white as f64 > 0.02 * px.len() as f64, "screenshot is blank: {non_white} non-white pixels");
    assert!(colours.len() > 32, "screenshot has only {} colours", colours.len());
    // The green "all checks passed" banner (#e6f4ea) is on the first screen.
    assert!(px.contains(&[0xe6, 0xf4, 0xea]), "the pass banner is not rendered");
}

/// Every equation of report.html is typeset by Chromium's MathML (fractions
/// stacked, superscripts raised; the same page with `<math>` renamed is not),
/// and no formula, table or figure sticks out of the page, on a wide screen
/// and at the width of an A4 page.
#[test]
fn the_report_shows_typeset_math_within_the_page() {
    let Some(chrome) = support::chromium::require("the_report_shows_typeset_math_within_the_page") else { return };
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let html = std::fs::read_to_string(j.dir.join("report.html")).unwrap();
    // The derivation's LaTeX is shown as MathML, not as source.
    // (only the formulas' annotations, which browsers do not show, keep it).
    let mut shown = html.clone();
    while let (Some(a), Some(b)) = (shown.find("<annotation"), shown.find("</annotation>")) {
        shown.replace_range(a..b + "</annotation>".len(), "");
    }
    assert!(!shown.contains("\\begin{align") && !shown.contains("\\frac{") && !shown.contains("\\theta"), "LaTeX source shown in report.html");
    let n_displays = html.matches("<math display=\"block\">").count();
    // One displayed formula per environment of `lagrangen derive --format latex`.
    let tex_file = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-derivation.tex");
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(["derive", "--format", "latex", "--force", "-o"]).arg(&tex_file).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tex = std::fs::read_to_string(&tex_file).unwrap();
    // (`aligned` sits inside a display; `align` is one.)
    let envs = tex.matches("\\begin{equation").count() + tex.matches("\\begin{align}").count() + tex.matches("\\begin{align*}").count() + tex.matches("\\[").count();
    assert!(n_displays >= envs && envs > 0, "{n_displays} displayed formulas for {envs} environments");
    assert!(n_displays >= 5, "{n_displays} displayed formulas");
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("chromium-math-paper");
    // The derived M and the θ̇² coefficient have more than 10 fractions and superscripts.
    support::chromium::assert_typeset(&chrome, &html, &work, 10, 10);
}

/// Relative difference with a floor of 1e-300 (so two zeros agree).
fn same(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

/// Walks `want` (the reference) and checks every number in it against the
/// same place in `got`. Objects may gain keys; lists of objects with a
/// `name` or `key` are matched by it, so new rows may be added; other lists
/// must keep their length. Strings and booleans must be equal, except the
/// `detail` texts of checks (their wording may change; the numbers behind
/// them are compared where they are results). Wall times are not compared.
fn compare(path: &str, want: &Value, got: &Value, diffs: &mut Vec<String>) {
    match (want, got) {
        (Value::Number(w), Value::Number(g)) => {
            let (w, g) = (w.as_f64().unwrap(), g.as_f64().unwrap());
            if !same(w, g) {
                diffs.push(format!("{path}: {w:e} before, {g:e} now"));
            }
        }
        (Value::Object(w), Value::Object(g)) => {
            for (k, wv) in w {
                if k == "wall_s" || k == "timings_s" || k == "detail" {
                    continue;
                }
                match g.get(k) {
                    Some(gv) => compare(&format!("{path}.{k}"), wv, gv, diffs),
                    None => diffs.push(format!("{path}.{k}: missing now")),
                }
            }
        }
        (Value::Array(w), Value::Array(g)) => {
            let id = |v: &Value| v.get("name").or_else(|| v.get("key")).and_then(Value::as_str).map(str::to_string);
            if w.iter().all(|v| id(v).is_some()) && !w.is_empty() {
                for wv in w {
                    let k = id(wv).unwrap();
                    match g.iter().find(|gv| id(gv).as_deref() == Some(&k)) {
                        Some(gv) => compare(&format!("{path}[{k}]"), wv, gv, diffs),
                        None => diffs.push(format!("{path}[{k}]: missing now")),
                    }
                }
            } else if w.len() != g.len() {
                diffs.push(format!("{path}: {} entries before, {} now", w.len(), g.len()));
            } else {
                for (i, (wv, gv)) in w.iter().zip(g).enumerate() {
                    compare(&format!("{path}[{i}]"), wv, gv, diffs);
                }
            }
        }
        (w, g) if w == g => {}
        (w, g) => diffs.push(format!("{path}: {w} before, {g} now")),
    }
}

/// The paper job's numbers and figures' data are those it gave before
/// verify/ was split into crates (tests/reference/paper/README.md).
#[test]
fn the_output_equals_the_output_from_before_the_split() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/paper");
    let want: Value = serde_json::from_str(&std::fs::read_to_string(reference.join("results.json")).unwrap()).unwrap();
    let mut diffs = Vec::new();
    compare("results", &want, &j.results, &mut diffs);
    let samples: Value = serde_json::from_str(&std::fs::read_to_string(reference.join("csv_sample.json")).unwrap()).unwrap();
    let mut rows_compared = 0;
    for (file, s) in samples.as_object().unwrap() {
        let text = std::fs::read_to_string(j.dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let lines: Vec<&str> = text.lines().collect();
        // Columns are matched by name: new columns may be added.
        let want_cols: Vec<&str> = s["header"].as_str().unwrap().split(',').collect();
        let got_cols: Vec<&str> = lines[0].split(',').collect();
        let Some(at) = want_cols.iter().map(|c| got_cols.iter().position(|g| g == c)).collect::<Option<Vec<usize>>>() else {
            diffs.push(format!("{file}: header `{}` now lacks a column of `{}`", lines[0], want_cols.join(",")));
            continue;
        };
        let n = s["rows"].as_u64().unwrap() as usize;
        if lines.len() - 1 != n {
            diffs.push(format!("{file}: {} rows now, {n} before", lines.len() - 1));
            continue;
        }
        for (i, row) in s["sample"].as_object().unwrap() {
            let i: usize = i.parse().unwrap();
            let got: Vec<&str> = lines[i + 1].split(',').collect();
            for ((w, &c), name) in row.as_str().unwrap().split(',').zip(&at).zip(&want_cols) {
                let g = got[c];
                let ok = name.contains("wall") || w == g || matches!((w.parse::<f64>(), g.parse::<f64>()), (Ok(a), Ok(b)) if same(a, b));
                if !ok {
                    diffs.push(format!("{file} row {} column `{name}`: `{w}` before, `{g}` now", i + 2));
                }
            }
            rows_compared += 1;
        }
    }
    assert!(rows_compared > 800, "only {rows_compared} rows compared");
    assert!(diffs.is_empty(), "{} differences from the output before the split:\n{}", diffs.len(), diffs.iter().take(40).cloned().collect::<Vec<_>>().join("\n"));
}

/// `lagrangen paper --set l2=0.05 --set m4=1`: the whole study runs at the
/// new geometry; its A is the hand-derived one at that geometry, the
/// paper's printed A, P and K become side-by-side rows instead of failed
/// checks, and the report names the geometry. Bad values are refused
/// before anything is written.
#[test]
fn the_paper_study_runs_at_another_geometry() {
    // After the main job: its symbolic part would hold the queue while the
    // main job's simulations run, and `lagrangen derive` run beside them
    // (a_derive_during_the_simulations_neither_waits_nor_aborts) would wait.
    let _ = job();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-geometry");
    let _ = std::fs::remove_dir_all(&dir);
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen"))
        .args(["paper", "--quiet", "--sweep-grid", "2", "--set", "l2=0.05", "--set", "m4=1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    let (a21, a22) = a_by_hand_at(1.0, 0.5, 1.0, 0.05, 9.8, 0.001);
    let a = mat2(&r["a"]);
    assert!(rel(a[(1, 0)], a21) < 1e-12 && rel(a[(1, 1)], a22) < 1e-12, "A = {a}, by hand [{a21}, {a22}]");
    assert!((a[(0, 0)], a[(0, 1)]) == (0.0, 1.0), "{a}");
    // The LQR on that A, in closed form.
    let (p, k) = lqr_closed_form(a21, a22, 1e4, 1e-3);
    let pk = mat2(&r["p"]);
    assert!((pk - p).abs().max() <= 1e-9 * p.abs().max(), "P = {pk}, closed form {p}");
    assert!(rel(num(&r["k"][0]), k[0]) < 1e-9 && rel(num(&r["k"][1]), k[1]) < 1e-9);
    // The geometry is named, and the paper's numbers are rows, not checks.
    assert_eq!(r["geometry"]["table1"], Value::Bool(false));
    let l2 = r["geometry"]["parameters"].as_array().unwrap().iter().find(|p| p["name"] == "l2").unwrap();
    assert_eq!((num(&l2["value"]), num(&l2["table1"])), (0.05, 0.04));
    let rows = r["paper_vs_this_geometry"].as_array().unwrap();
    let row = |name: &str| rows.iter().find(|x| x["name"].as_str().unwrap().starts_with(name)).unwrap_or_else(|| panic!("no row {name}"));
    assert_eq!(num(&row("A21")["paper"]), -40.8333);
    assert!(rel(num(&row("A21")["computed"]), a21) < 1e-12);
    assert!(rel(num(&row("K1")["computed"]), k[0]) < 1e-9);
    let checks = r["checks"].as_array().unwrap();
    assert!(checks.iter().all(|c| c["passed"] == Value::Bool(true)), "{checks:?}");
    assert!(!checks.iter().any(|c| c["name"].as_str().unwrap().contains("eq. 17")), "A against eq. 17 must not be a check here");
    assert!(checks.iter().any(|c| c["name"].as_str().unwrap().contains("symbolic derivation equals")), "the derivation ran at the new geometry");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("l2 = 0.05 m (Table 1: 0.04)") && md.contains("m4 = 1 kg (Table 1: 0.5)") && md.contains("**not** Table 1's"), "the report names the geometry");
    assert!(stdout.contains("not Table 1"), "{stdout}");
    // Every figure of the study was drawn.
    for f in ["fig4.svg", "fig5.svg", "fig6.svg", "steady_error.svg", "sweep_one_at_a_time.svg", "sweep_l2_m3.svg", "report.html"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // Bad values name the flag and the value, and nothing is written.
    for (args, want) in [
        (vec!["--set", "l2=0.3"], "--set l2=0.3"),
        (vec!["--set", "nope=1"], "--set nope=1"),
        (vec!["--set", "l2"], "expected NAME=VALUE"),
        (vec!["--set", "m3=abc"], "--set m3=abc"),
        (vec!["--model", "models/double_pendulum.toml"], "2 coordinates"),
    ] {
        let bad = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-bad-set");
        let _ = std::fs::remove_dir_all(&bad);
        let o = Command::new(env!("CARGO_BIN_EXE_lagrangen")).current_dir(env!("CARGO_MANIFEST_DIR")).arg("paper").arg("--quiet").args(&args).arg("--out").arg(&bad).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(want), "{args:?}: {err}");
        if !args.contains(&"--model") {
            assert!(!bad.exists(), "{args:?}: wrote {}", bad.display());
        }
    }
}

/// The steady peak is the true max |e1| over the steady window, read here
/// from the trajectory file, and it differs from |mean| + amplitude for the
/// asymmetric nonlinear error; the parametric study's ranking under both
/// torque conventions is recomputed from its CSV files.
#[test]
fn the_steady_peak_and_the_ranking_of_the_parameters_follow_from_the_data() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let loops = j.results["closed_loops"].as_array().unwrap();
    for key in ["fig6_nonlinear", "fig5_deviation", "fig6_torque"] {
        let v = loops.iter().find(|v| v["key"] == key).unwrap();
        let (h, rows) = read_csv(&j.dir.join(format!("{key}.csv")));
        let (t, e1) = (h.iter().position(|c| c == "t [s]").unwrap(), h.iter().position(|c| c == "e1 [rad]").unwrap());
        let from = 30.0 - 3.0 * PI;
        let peak = rows.iter().filter(|r| r[t] >= from).map(|r| r[e1].abs()).fold(0.0, f64::max);
        let got = num(&v["steady_peak_abs_e1_rad"]);
        assert!(rel(got, peak) < 1e-9, "{key}: peak {got} vs {peak} from the CSV");
        if key == "fig6_nonlinear" {
            let quoted = num(&v["steady_mean_e1_rad"]).abs() + num(&v["steady_amplitude_e1_rad"]);
            assert!(peak > 1.01 * quoted, "the nonlinear error is asymmetric: peak {peak} vs |mean| + amplitude {quoted}");
        }
    }
    for (file, key) in [("sweep_one_at_a_time.csv", "sweep"), ("sweep_one_at_a_time_true_mass.csv", "sweep_true_mass")] {
        let text = std::fs::read_to_string(j.dir.join(file)).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let amp = header.iter().position(|c| c.starts_with("steady amplitude e1")).unwrap();
        let mut spread: Vec<(String, f64, f64)> = Vec::new();
        for l in lines {
            let cells: Vec<&str> = l.split(',').collect();
            let a: f64 = cells[amp].parse().unwrap();
            match spread.iter_mut().find(|s| s.0 == cells[0]) {
                Some(s) => (s.1, s.2) = (s.1.min(a), s.2.max(a)),
                None => spread.push((cells[0].to_string(), a, a)),
            }
        }
        let mut by_hand: Vec<(String, f64)> = spread.into_iter().map(|(n, lo, hi)| (n, hi - lo)).collect();
        by_hand.sort_by(|x, y| y.1.total_cmp(&x.1));
        let ranking = j.results[key]["ranking"].as_array().unwrap();
        assert_eq!(ranking.len(), 6, "{key}");
        for (r, (name, s)) in ranking.iter().zip(&by_hand) {
            assert_eq!(r[0].as_str().unwrap(), name, "{key}: {ranking:?} vs {by_hand:?}");
            assert!((num(&r[1]) - *s).abs() < 1e-14, "{key}: {name}: {} vs {s} from the CSV (printed to 13 digits)", num(&r[1]));
        }
    }
    // The nominal plant is the same under both conventions; a changed
    // mass is not.
    let row = |key: &str, p: &str| j.results[key]["one_at_a_time"].as_array().unwrap().iter().find(|o| o["parameter"] == p).unwrap()["steady_amplitude_e1_rad"].clone();
    assert_eq!(row("sweep", "m3")[2], row("sweep_true_mass", "m3")[2]);
    assert!(rel(num(&row("sweep", "m3")[4]), num(&row("sweep_true_mass", "m3")[4])) > 1e-3);
}

/// The summary on stdout fits 100 columns, reads verdicts as words (no
/// `Debug` names of enums), and says of each Fig. 4 range whether it stays
/// within the course [−3π/4, −π/4] or leaves it, as the range itself shows.
#[test]
fn the_stdout_summary_fits_100_columns_and_reads_as_words() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let out = String::from_utf8_lossy(&j.output.stdout);
    for l in out.lines() {
        assert!(l.chars().count() <= 100, "{} columns: {l}", l.chars().count());
    }
    for debug in ["AsymptoticallyStable", "Marginal", "Unstable", "PistonForce", "Torque,", "DigitDropped", "Truncated", "Rounded", "Some(", "None"] {
        assert!(!out.contains(debug), "stdout shows `{debug}`:\n{out}");
    }
    assert!(!out.contains(" inside ("), "the old misleading \"range inside band\" line:\n{out}");
    // No development comments left in the reports.
    for file in ["report.md", "report.html"] {
        let text = std::fs::read_to_string(j.dir.join(file)).unwrap();
        assert!(!text.contains("<!--") && !text.contains("TODO") && !text.contains("{#"), "{file} has a development comment");
    }
    let (lo, hi) = (-3.0 * PI / 4.0, -PI / 4.0);
    let ranges: Vec<(f64, f64)> = ["fig4", "fig4_reversed"].iter().flat_map(|k| j.results[*k].as_array().unwrap().iter()).map(|x| (num(&x["theta_min_rad"]), num(&x["theta_max_rad"]))).collect();
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("Fig. 4,")).collect();
    assert_eq!(lines.len(), ranges.len(), "{out}");
    for ((min, max), line) in ranges.iter().zip(&lines) {
        assert!(line.contains(&format!("[{min:.4}, {max:.4}]")), "{line}");
        let within = *min > lo && *max < hi;
        let word = if within { ", within [-3π/4, -π/4]" } else { ", leaves [-3π/4, -π/4]" };
        assert!(line.contains(word), "θ ∈ [{min}, {max}] against [{lo}, {hi}]: {line}");
    }
    // Both cases occur: on the piston the swing stays inside, as a raw torque it leaves.
    assert!(lines.iter().any(|l| l.contains("within")) && lines.iter().any(|l| l.contains("leaves")), "{lines:?}");
    // The derivation's stability line, in words (`lagrangen derive`, run beside the job).
    let beside = String::from_utf8_lossy(&j.beside.stdout);
    let stability: Vec<&str> = beside.lines().filter(|l| l.trim_start().starts_with("stability:")).collect();
    assert!(!stability.is_empty() && stability.iter().all(|l| l.contains("stable") && !l.contains("Stable")), "{stability:?}");
}

/// The steady window is exactly 3π s (three periods of the reference), so
/// the linear loop in deviation coordinates, whose periodic steady state is
/// a pure sinusoid (A·(x* − P) has no constant part when x* has mean P), has
/// steady means of e₁ and e₂ at zero to the integration's accuracy. A window
/// cut at the 2 ms grid (0.78 ms short) biased them by 2.4e-7 rad and
/// 4.8e-7 rad/s.
#[test]
fn the_steady_window_is_three_reference_periods_exactly() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let loops = j.results["closed_loops"].as_array().unwrap();
    for l in loops {
        let w = l["steady_window_s"].as_array().unwrap();
        assert!((num(&w[1]) - num(&w[0]) - 3.0 * PI).abs() < 1e-12, "{}: window {w:?}", l["key"]);
    }
    let dev = loops.iter().find(|l| l["key"] == "fig5_deviation").unwrap();
    let (m1, m2) = (num(&dev["steady_mean_e1_rad"]), num(&dev["steady_mean_e2_rad_per_s"]));
    assert!(m1.abs() < 1e-8 && m2.abs() < 1e-8, "steady means of the deviation loop {m1:e} rad, {m2:e} rad/s (exactly 0 over whole periods)");
}

/// The figures speak words: no legend shows an internal run key, every
/// panel label ((a), (b), …) appears once per figure, the heat map marks
/// the nominal design, and the new panels exist (U and τ_u, the model's
/// piston outputs, the phase portrait).
#[test]
fn the_figures_have_word_legends_unique_panel_labels_and_the_new_panels() {
    let j = job();
    assert!(j.output.status.success(), "{}", String::from_utf8_lossy(&j.output.stderr));
    let texts = |file: &str| -> Vec<String> {
        let svg = std::fs::read_to_string(j.dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let doc = roxmltree::Document::parse(&svg).unwrap();
        doc.descendants().filter(|n| n.tag_name().name() == "text").map(|n| n.descendants().filter(|t| t.is_text()).filter_map(|t| t.text()).collect::<String>().trim().to_string()).collect()
    };
    let keys = ["fig5_printed", "fig5_deviation", "fig5_deviation_gas", "fig6_nonlinear", "fig6_nonlinear_gas", "fig6_torque", "x1*", "x2*"];
    for file in ["fig4.svg", "fig5.svg", "fig6.svg", "steady_error.svg", "fig6_effort.svg", "sweep_one_at_a_time.svg"] {
        let t = texts(file);
        for k in keys {
            assert!(!t.iter().any(|s| s.trim() == k), "{file}: a legend reads `{k}`");
        }
        let mut labels: Vec<&str> = t.iter().filter_map(|s| s.strip_prefix('(').and_then(|r| r.get(..2)).filter(|l| l.ends_with(')'))).collect();
        let n = labels.len();
        assert!(n >= 3 || file == "steady_error.svg", "{file}: {n} panel labels");
        labels.sort_unstable();
        labels.dedup();
        assert_eq!(labels.len(), n, "{file}: a panel label appears twice: {t:?}");
    }
    let fig5 = texts("fig5.svg");
    for words in ["eq. 18 as printed", "linearized about P"] {
        assert!(fig5.iter().any(|s| s == words), "fig5.svg has no legend `{words}`");
    }
    let effort = texts("fig6_effort.svg").join("\n");
    for needle in ["τ_u", "N·m", "piston_x", "piston_v", "phase portrait", "nonlinear, with F_g"] {
        assert!(effort.contains(needle), "fig6_effort.svg lacks `{needle}`");
    }
    assert!(texts("sweep_l2_m3.svg").iter().any(|s| s == "nominal"), "the heat map does not mark the nominal design");
    // Beyond the paper: the three laws in the figure's legend and in the report.
    let laws = texts("controllers.svg");
    for name in ["paper LQR", "feedforward + LQR", "gain-scheduled LQR"] {
        assert!(laws.iter().any(|s| s == name), "controllers.svg has no legend `{name}`");
    }
    let html = std::fs::read_to_string(j.dir.join("report.html")).unwrap();
    assert!(html.contains("Beyond the paper: three control laws") && html.contains("beats the paper") && html.contains("met: feedforward + LQR"), "the report's controller section");
}
