//! `lagrangen lqr` end to end on the triple pendulum at its upright
//! (unstable) equilibrium, checked against ground truth computed here: A
//! against the generated closed-form linearization, the closed-loop poles
//! of A − BK by nalgebra, and the Monte Carlo count of stable plants by an
//! independent closed loop (the generated code, fixed-step RK4).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use lagrangen_generated::triple_pendulum as tp;
use nalgebra::DMatrix;
use serde_json::Value;

mod support;

fn lagrangen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("lqr").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn mat(v: &Value) -> DMatrix<f64> {
    let rows = v.as_array().unwrap();
    let c = rows[0].as_array().unwrap().len();
    DMatrix::from_fn(rows.len(), c, |i, j| rows[i][j].as_f64().unwrap())
}

/// The generated model's closed loop under u = −K(x − x*), RK4 with h = 1 ms:
/// true when the final error is at most 10⁻³ of the initial one (the
/// settling bound of lagrangen's verdicts).
fn stable_by_rk4(p: &tp::Params, k: &DMatrix<f64>, x_eq: &[f64; 6], x0: [f64; 6], t_end: f64) -> bool {
    let f = |x: &[f64; 6]| {
        let u: f64 = -(0..6).map(|c| k[(0, c)] * (x[c] - x_eq[c])).sum::<f64>();
        tp::rhs(x, &[u], p)
    };
    let h = 1e-3;
    let mut x = x0;
    for _ in 0..(t_end / h).round() as usize {
        let k1 = f(&x);
        let k2 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
        let k3 = f(&std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
        let k4 = f(&std::array::from_fn(|i| x[i] + h * k3[i]));
        x = std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        if !x.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
            return false;
        }
    }
    let e0 = (0..6).map(|i| (x0[i] - x_eq[i]).abs()).fold(0.0, f64::max);
    (0..6).map(|i| (x[i] - x_eq[i]).abs()).fold(0.0, f64::max) <= 1e-3 * e0
}

#[test]
fn triple_pendulum_upright_is_stabilized_and_robust() {
    let out = tmp("up");
    let o = lagrangen(&["lqr", "models/triple_pendulum.toml", "--at", "up", "--monte-carlo", "24", "--spread", "10", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: Value = serde_json::from_str(&std::fs::read_to_string(out.join("lqr.json")).unwrap()).unwrap();
    // A and B against the generated closed form at the upright point.
    let p = tp::Params::default();
    let (a_cf, b_cf) = tp::linearize_up(&p);
    let (a, b, k) = (mat(&j["a"]), mat(&j["b"]), mat(&j["k"]));
    for r in 0..6 {
        for c in 0..6 {
            assert!((a[(r, c)] - a_cf[r][c]).abs() <= 1e-10 * a_cf[r][c].abs().max(1.0), "A[{r}][{c}]: {} vs {}", a[(r, c)], a_cf[r][c]);
        }
        assert!((b[(r, 0)] - b_cf[r][0]).abs() <= 1e-10 * b_cf[r][0].abs().max(1.0), "B[{r}]");
    }
    // The upright point is unstable open loop, stable closed loop.
    let open = a.clone().complex_eigenvalues();
    assert!(open.iter().any(|z| z.re > 0.1), "the upright point should be unstable: {open:?}");
    let closed = (&a - &b * &k).complex_eigenvalues();
    assert!(closed.iter().all(|z| z.re < -1e-3), "A − BK not Hurwitz: {closed:?}");
    assert_eq!(j["controllability_rank"], 6);
    assert!(j["care_relative_residual"].as_f64().unwrap() < 1e-10);
    // The nonlinear loop from +0.05 rad on theta1 converges.
    assert_eq!(j["closed_loop"]["converges"], true, "{j}");
    let csv = std::fs::read_to_string(out.join("closed_loop.csv")).unwrap();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|c| c.parse().unwrap()).collect();
    let pi = std::f64::consts::PI;
    let x_eq = [pi, pi, pi, 0.0, 0.0, 0.0];
    for i in 0..6 {
        assert!((last[1 + i] - x_eq[i]).abs() < 1e-4, "state {i} at the end: {}", last[1 + i]);
    }
    // The Monte Carlo count, independently: each drawn plant's closed loop
    // with the generated code and RK4, under the same fixed gain, over the
    // plant's horizon (10 time constants of its slowest pole, at least 10 s).
    let mc = std::fs::read_to_string(out.join("montecarlo.csv")).unwrap();
    assert!(mc.lines().next().unwrap().contains("m1 [kg]"), "the header has no units: {}", mc.lines().next().unwrap());
    let (header, rows) = mc_rows(&out);
    let header: Vec<&str> = header.iter().map(|h| h.as_str()).collect();
    let horizon_col = header.iter().position(|h| *h == "horizon").unwrap();
    let mut mine = 0;
    let mut plants = 0;
    for row in rows {
        let cells: Vec<f64> = row.iter().map(|c| c.parse().unwrap_or(f64::NAN)).collect();
        let horizon = cells[horizon_col];
        assert!(horizon >= 10.0, "horizon {horizon}");
        let mut pp = tp::Params::default();
        for (name, v) in header.iter().zip(&cells) {
            if let Ok(()) = lagrangen_generated::Parameters::set(&mut pp, name, *v) {}
        }
        for name in ["m1", "l1", "g"] {
            let i = header.iter().position(|h| *h == name).unwrap();
            assert!((cells[i] / lagrangen_generated::Parameters::get(&p, name).unwrap() - 1.0).abs() <= 0.1 + 1e-12, "{name} outside ±10 %");
        }
        // The plant's own slowest closed-loop pole, from the generated
        // closed-form linearization at its parameters and nalgebra.
        let (a_i, b_i) = tp::linearize_up(&pp);
        let a_i = DMatrix::from_fn(6, 6, |r, c| a_i[r][c]);
        let b_i = DMatrix::from_fn(6, 1, |r, _| b_i[r][0]);
        let slowest = (&a_i - &b_i * &k).complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let re = cells[header.iter().position(|h| *h == "slowest_pole_re").unwrap()];
        assert!((re - slowest).abs() <= 1e-8 * slowest.abs().max(1.0), "plant slowest pole: lagrangen {re}, independent {slowest}");
        assert!((horizon - 10.0f64.max(10.0 / slowest.abs())).abs() <= 1e-6 * horizon, "horizon {horizon} for slowest pole {slowest}");
        let x0 = [pi + 0.05, pi, pi, 0.0, 0.0, 0.0];
        if stable_by_rk4(&pp, &k, &x_eq, x0, horizon) {
            mine += 1;
        }
        plants += 1;
    }
    assert_eq!(plants, 24);
    assert_eq!(j["monte_carlo"]["stable"].as_u64().unwrap(), mine, "stable plants: lagrangen {} vs independent {mine}", j["monte_carlo"]["stable"]);
    assert!(out.join("closed_loop.svg").is_file() && out.join("closed_loop.png").is_file() && out.join("report.md").is_file());
    // The Monte Carlo figure: one cross per pole, every plant's and the
    // nominal ones (24·6 + 6), in the complex plane.
    let svg = std::fs::read_to_string(out.join("montecarlo.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("montecarlo.svg parses");
    let crosses = |colour: &str| doc.descendants().filter(|n| n.has_tag_name("line") && n.attribute("stroke").is_some_and(|s| s.eq_ignore_ascii_case(colour)) && n.attribute("opacity").is_none_or(|o| o == "1")).count() / 2;
    let plant_colour = hex(lagrangen_plot::series_colour(0));
    let nominal_colour = hex(lagrangen_plot::series_colour(1));
    // The legend draws one more cross of each.
    assert_eq!(crosses(&plant_colour), 24 * 6 + 1, "the plants' crosses ({plant_colour})");
    assert_eq!(crosses(&nominal_colour), 6 + 1, "the nominal crosses ({nominal_colour})");
    assert!(out.join("montecarlo.png").is_file());
}

#[test]
fn bad_flags_name_the_flag_and_the_value() {
    let out = tmp("bad");
    let o_str = out.to_str().unwrap();
    for (args, want) in [
        (vec!["--at", "sideways"], "--at sideways: `sideways` is not an equilibrium"),
        (vec!["--at", "up", "--inputs", "tau9"], "--inputs tau9"),
        (vec!["--at", "up", "--q", "1,2"], "--q 1,2: expected 6 diagonal entries"),
        (vec!["--at", "up", "--r", "0"], "--r 0"),
        (vec!["--at", "up", "--set", "m1=-nan"], "--set m1=-nan"),
        (vec!["--at", "up", "--track", "theta9=t"], "--track theta9=t"),
    ] {
        let mut a = vec!["lqr", "models/triple_pendulum.toml", "--out", o_str];
        a.extend(args.iter());
        let o = lagrangen(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected `{want}` in: {err}");
    }
}

/// `lqr` writes report.html too, from the same templates as the paper job:
/// the shared style sheet, the design as typeset matrices (MathML measured
/// in Chromium), nothing outside the page; report.md has math blocks.
#[test]
fn the_report_is_typeset_with_the_shared_templates() {
    let out = tmp("report");
    let o = lagrangen(&["lqr", "models/triple_pendulum.toml", "--at", "up", "--t-end", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let css = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("verify/report/templates/report.css")).unwrap();
    assert!(html.contains(css.trim()), "report.html does not carry the shared style sheet");
    roxmltree::Document::parse_with_options(&html, roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() }).unwrap_or_else(|e| panic!("report.html does not parse: {e}"));
    // A, B, Q, R, P, K: six matrices, each a table of its entries (6 × 6 for A).
    let j: Value = serde_json::from_str(&std::fs::read_to_string(out.join("lqr.json")).unwrap()).unwrap();
    let nx = j["a"].as_array().unwrap().len();
    assert_eq!(html.matches("<mtable>").count(), 6, "one table per matrix");
    assert!(html.matches("<mtr>").count() >= 4 * nx, "{} matrix rows", html.matches("<mtr>").count());
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("```math\nK = \\begin{bmatrix}"), "{md}");
    let Some(chrome) = support::chromium::require("the_report_is_typeset_with_the_shared_templates") else { return };
    // R⁻¹, Bᵀ, x*: superscripts.
    support::chromium::assert_typeset(&chrome, &html, &Path::new(env!("CARGO_TARGET_TMPDIR")).join("chromium-math-lqr"), 0, 3);
}

/// A 2-link pendulum on a cart (written by `lagrangen model`), with its
/// upright equilibrium added: a model whose slowest closed-loop pole is
/// slow (Re λ ≈ −0.44 1/s, so 10 time constants ≈ 23 s > 10 s).
fn cart_pendulum(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let model = dir.join("pc2.toml");
    let o = lagrangen(&["model", "pendulum", "--links", "2", "--cart", "--force", "-o", model.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut text = std::fs::read_to_string(&model).unwrap();
    text.push_str("\n[[equilibrium]]\nname = \"up\"\nq = [\"0\", \"pi\", \"pi\"]\ndescription = \"inverted\"\n");
    std::fs::write(&model, text).unwrap();
    model
}

/// montecarlo.csv as (header names, rows of cells).
fn mc_rows(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(out.join("montecarlo.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(|h| h.split(" [").next().unwrap().to_string()).collect();
    // Cells are numbers, except the quoted verdict (it holds commas).
    let rows = lines
        .map(|l| {
            let mut cells = Vec::new();
            let (mut cur, mut quoted) = (String::new(), false);
            for ch in l.chars() {
                match ch {
                    '"' => quoted = !quoted,
                    ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            cells.push(cur);
            cells
        })
        .collect();
    (header, rows)
}

#[test]
fn monte_carlo_verdicts_do_not_depend_on_the_end_time() {
    let dir = tmp("horizon");
    let model = cart_pendulum(&dir);
    let mut runs = Vec::new();
    for t_end in ["10", "40"] {
        let out = dir.join(format!("t{t_end}"));
        let o = lagrangen(&["lqr", model.to_str().unwrap(), "--at", "up", "--monte-carlo", "50", "--spread", "10", "--seed", "1", "--t-end", t_end, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout).to_string();
        for l in stdout.lines().filter(|l| !l.contains('│') && !l.contains('─')) {
            assert!(l.chars().count() < 100, "stdout line of {} columns: {l}", l.chars().count());
        }
        let j: Value = serde_json::from_str(&std::fs::read_to_string(out.join("lqr.json")).unwrap()).unwrap();
        // The nominal slowest pole, independently: eigenvalues of A − BK by
        // nalgebra from the printed matrices.
        let (a, b, k) = (mat(&j["a"]), mat(&j["b"]), mat(&j["k"]));
        let slow = (&a - &b * &k).complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let cl = &j["closed_loop"];
        assert!((cl["slowest_pole"][0].as_f64().unwrap() - slow).abs() < 1e-9, "{cl}");
        assert!(slow < 0.0 && 10.0 / -slow > 10.0, "the model should have a slow pole: {slow}");
        let t: f64 = t_end.parse().unwrap();
        let horizon = cl["horizon"].as_f64().unwrap();
        assert!((horizon - t.max(10.0 / -slow)).abs() < 1e-9, "horizon {horizon} for --t-end {t_end}, slowest pole {slow}");
        // Poles all stable: the nominal verdict must not say otherwise.
        assert_eq!(cl["behaviour"], "asymptotically stable", "{cl}");
        assert!(cl["verdict"].as_str().unwrap().starts_with("asymptotically stable (slowest pole -0.44"), "{cl}");
        let (header, rows) = mc_rows(&out);
        let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}: {header:?}"));
        assert_eq!(rows.len(), 50);
        for r in &rows {
            let re: f64 = r[col("slowest_pole_re")].parse().unwrap();
            let h: f64 = r[col("horizon")].parse().unwrap();
            assert!((h - t.max(10.0 / -re)).abs() < 1e-9 * h, "horizon {h} for pole {re}");
            assert!(re < 0.0, "{r:?}");
            // No verdict contradicts its poles.
            assert_eq!(r[col("reason")], "settled", "{r:?}");
            assert!(r[col("verdict")].starts_with(&format!("asymptotically stable (slowest pole {re:.4}")), "{r:?}");
        }
        assert_eq!(j["monte_carlo"]["by_reason"]["settled"], 50, "{}", j["monte_carlo"]);
        runs.push((j["monte_carlo"]["stable"].as_u64().unwrap(), rows.iter().map(|r| (r[..col("slowest_pole_im") + 1].to_vec(), r[col("reason")].clone())).collect::<Vec<_>>()));
    }
    assert_eq!(runs[0].0, runs[1].0, "stable plants: {} with --t-end 10, {} with --t-end 40", runs[0].0, runs[1].0);
    assert_eq!(runs[0].1, runs[1].1, "the same plants, poles and reasons for both end times");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn x0_is_absolute_and_a_run_that_cannot_finish_keeps_its_samples() {
    let dir = tmp("x0");
    let model = cart_pendulum(&dir);
    let m = model.to_str().unwrap();
    let pi = std::f64::consts::PI;
    let x0_of = |args: &[&str], name: &str| -> Value {
        let out = dir.join(name);
        let mut a = vec!["lqr", m, "--at", "up", "--out", out.to_str().unwrap()];
        a.extend(args);
        let o = lagrangen(&a);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_str(&std::fs::read_to_string(out.join("lqr.json")).unwrap()).unwrap()
    };
    let j = x0_of(&["--x0", "theta1=3.2"], "abs");
    assert_eq!(j["x0"][1].as_f64().unwrap(), 3.2);
    assert_eq!(j["x0"][2].as_f64().unwrap(), pi, "a state not given starts at the equilibrium");
    let j = x0_of(&["--perturb", "theta1=-0.05"], "dev");
    assert_eq!(j["x0"][1].as_f64().unwrap(), pi - 0.05);
    // 3.2 rad from upright: the loop falls; the run keeps what it computed.
    let out = dir.join("fall");
    let o = lagrangen(&["lqr", m, "--at", "up", "--perturb", "theta1=3.2", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("  diverges at t = "), "{stdout}");
    let j: Value = serde_json::from_str(&std::fs::read_to_string(out.join("lqr.json")).unwrap()).unwrap();
    assert_eq!(j["closed_loop"]["behaviour"], "diverges");
    let csv = std::fs::read_to_string(out.join("closed_loop.csv")).unwrap();
    assert!(csv.lines().count() > 10, "the partial run is written");
    // Refused before anything is written: no folder left behind.
    let out = dir.join("twice");
    let o = lagrangen(&["lqr", m, "--at", "up", "--x0", "theta1=3.2", "--perturb", "theta1=1", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--perturb theta1=1: `theta1` is already given by --x0 theta1=3.2"));
    assert!(!out.exists(), "a refused run leaves no folder");
    let _ = std::fs::remove_dir_all(&dir);
}
