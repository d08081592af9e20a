//! `lagrangen simulate` end to end: any mechanism file on the run-time
//! model, checked against ground truth computed here: the energy of the
//! written states evaluated by the generated code (an independent
//! evaluator of E), the CSV header against the model file read as TOML,
//! and clear errors for bad flags.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod support;

fn lagrangen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("simulate").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The header and rows of a CSV file written by `simulate`.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect::<Vec<_>>();
    let rows = lines.map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap_or_else(|_| panic!("not a number: {c}"))).collect::<Vec<_>>()).collect::<Vec<_>>();
    assert!(rows.iter().all(|r| r.len() == header.len()), "ragged CSV {}", path.display());
    (header, rows)
}

#[test]
fn double_pendulum_without_damping_conserves_energy() {
    use lagrangen_generated::double_pendulum as dp;
    let out = tmp("double");
    let o = lagrangen(&[
        "simulate", "models/double_pendulum.toml", "--set", "b1=0", "--x0", "theta1=1.0,theta2=-0.5,theta2_dot=0.3",
        "--method", "dop853", "--t-end", "10", "--out", out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (header, rows) = csv(&out.join("trajectory.csv"));
    // The header, with units, from the model file read independently.
    let raw: toml::Value = toml::from_str(&std::fs::read_to_string("models/double_pendulum.toml").unwrap()).unwrap();
    let mut want = vec!["t [s]".to_string()];
    let coords: Vec<(String, String)> = raw["coordinate"].as_array().unwrap().iter().map(|c| (c["name"].as_str().unwrap().to_string(), c["unit"].as_str().unwrap().to_string())).collect();
    want.extend(coords.iter().map(|(n, u)| format!("{n} [{u}]")));
    want.extend(coords.iter().map(|(n, u)| format!("{n}_dot [{u}/s]")));
    want.extend(raw["input"].as_array().unwrap().iter().map(|i| format!("{} [{}]", i["name"].as_str().unwrap(), i["unit"].as_str().unwrap())));
    assert_eq!(header, want);
    assert_eq!(rows.len(), 1001);
    assert!((rows.last().unwrap()[0] - 10.0).abs() < 1e-12);
    assert_eq!(rows[0][1..5], [1.0, -0.5, 0.0, 0.3]);
    // E along the written states, by the generated code (b does not enter E).
    let p = dp::Params { b1: 0.0, ..Default::default() };
    let e: Vec<f64> = rows.iter().map(|r| dp::energy(&[r[1], r[2], r[3], r[4]], &p)).collect();
    let drift = e.iter().fold(0.0f64, |m, v| m.max((v - e[0]).abs())) / e[0].abs();
    assert!(drift <= 1e-8, "relative energy drift {drift:e} over 10 s");
    assert!(e[0].abs() > 1.0, "a state with energy well away from zero: {}", e[0]);
    // The reported drift agrees.
    let stdout = String::from_utf8_lossy(&o.stdout);
    let reported: f64 = stdout.split("relative drift ").nth(1).and_then(|s| s.split_whitespace().next()?.parse().ok()).unwrap_or_else(|| panic!("{stdout}"));
    // The number comes with its meaning, in lines under 100 columns.
    assert!(stdout.contains("the drift is the integration error only without damping and inputs (b = 0, u = 0)"), "{stdout}");
    for l in stdout.lines().filter(|l| !l.contains('│') && !l.contains('─')) {
        assert!(l.chars().count() < 100, "stdout line of {} columns: {l}", l.chars().count());
    }
    assert!((reported - drift).abs() <= 1e-3 * drift.max(1e-15) + 1e-15, "reported {reported:e}, computed {drift:e}");
    for f in ["outputs.csv", "energy.csv", "simulation.svg", "simulation.png", "report.md", "report.html"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    roxmltree::Document::parse(&std::fs::read_to_string(out.join("simulation.svg")).unwrap()).expect("the SVG parses");
}

#[test]
fn every_committed_model_and_a_generated_family_file_simulate() {
    let fam = tmp("family");
    std::fs::create_dir_all(&fam).unwrap();
    let file = fam.join("pendulum_4.toml");
    let o = lagrangen(&["model", "pendulum", "--links", "4", "-o", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut models: Vec<PathBuf> = std::fs::read_dir("models").unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
    models.sort();
    models.push(file);
    for m in &models {
        let out = tmp(&format!("all-{}", m.file_stem().unwrap().to_string_lossy()));
        let o = lagrangen(&["simulate", m.to_str().unwrap(), "--t-end", "0.5", "--samples", "51", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}: {}", m.display(), String::from_utf8_lossy(&o.stderr));
        let (_, rows) = csv(&out.join("trajectory.csv"));
        assert_eq!(rows.len(), 51, "{}", m.display());
        assert!(rows.iter().flatten().all(|v| v.is_finite()), "{}: non-finite samples", m.display());
    }
}

#[test]
fn the_power_balance_holds_without_damping() {
    // With b = 0, dE/dt = q̇ᵀQ_u: the slider crank under Fig. 4's square-wave F_g.
    let out = tmp("power");
    let o = lagrangen(&[
        "simulate", "models/slider_crank.toml", "--set", "b=0", "--x0", "theta=-pi/2", "--input", "f_g=-39.6*square(2*t)",
        "--t-end", "1", "--samples", "20001", "--out", out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, rows) = csv(&out.join("energy.csv"));
    assert_eq!(h, ["t [s]", "energy [J]", "input power [W]", "dE/dt [W]", "dissipated power [W]"]);
    let scale = rows.iter().fold(0.0f64, |m, r| m.max(r[2].abs()));
    // Central differences on a 50 µs grid; the samples next to a switch of F_g are left out.
    let worst = rows[1..rows.len() - 1]
        .iter()
        .filter(|r| (r[0] - std::f64::consts::FRAC_PI_2).abs() > 1e-3)
        .fold(0.0f64, |m, r| m.max((r[3] - r[2]).abs()));
    assert!(scale > 1.0 && worst <= 1e-3 * scale, "dE/dt − P_in up to {worst} W against {scale} W");
}

#[test]
fn an_input_with_a_switch_and_a_smooth_factor_is_followed() {
    // A pendulum driven by tau1 = step(t − 0.5)·sin(5t): the written input
    // and the motion follow the smooth factor after the switch (the double
    // pendulum with its one input; b1 = 0 so that the energy balance is exact).
    let out = tmp("mixed");
    let o = lagrangen(&[
        "simulate", "models/double_pendulum.toml", "--set", "b1=0", "--input", "tau1=step(t - 0.5)*sin(5*t)", "--t-end", "2", "--samples", "2001",
        "--out", out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, rows) = csv(&out.join("trajectory.csv"));
    for r in &rows {
        let want = if r[0] >= 0.5 { (5.0 * r[0]).sin() } else { 0.0 };
        assert!((r[5] - want).abs() < 1e-12, "u at t = {}: {} vs {want}", r[0], r[5]);
    }
    // The energy gained equals the work of the input, ∫ q̇ᵀQ_u dt (trapezoids
    // on a 1 ms grid): wrong if the integrator saw the input frozen per segment.
    let (_, e) = csv(&out.join("energy.csv"));
    let work: f64 = e.windows(2).map(|w| 0.5 * (w[0][2] + w[1][2]) * (w[1][0] - w[0][0])).sum();
    let gained = e.last().unwrap()[1] - e[0][1];
    assert!(gained.abs() > 1e-3 && (gained - work).abs() <= 1e-3 * gained.abs(), "energy gained {gained} vs work {work}");
}

#[test]
fn bad_flags_name_the_flag_and_the_value() {
    let out = tmp("bad");
    let o_str = out.to_str().unwrap();
    for (args, want) in [
        (vec!["--set", "l9=1"], "--set l9=1"),
        (vec!["--set", "l2=abc"], "--set l2=abc"),
        (vec!["--set", "l2=0.3"], "the rod cannot reach"),
        (vec!["--set", "l2"], "--set l2: expected NAME=VALUE"),
        (vec!["--input", "f_x=1"], "--input f_x=1: `f_x` is not an input"),
        (vec!["--input", "f_g=sin(x)"], "--input f_g=sin(x): unknown name `x`"),
        (vec!["--input", "f_g=foo(t)"], "unknown function `foo`"),
        (vec!["--x0", "phi=1"], "--x0 phi=1: `phi` is not a state"),
        (vec!["--x0", "theta=t"], "not a finite constant"),
        (vec!["--t-end", "-1"], "--t-end -1"),
        (vec!["--rtol", "0"], "--rtol 0"),
    ] {
        let mut a = vec!["simulate", "models/slider_crank.toml", "--out", o_str];
        a.extend(args.iter());
        let o = lagrangen(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected `{want}` in: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn simulate_writes_the_mechanism_in_motion_where_the_trajectory_puts_it() {
    let out = tmp("motion");
    let o = lagrangen(&["simulate", "models/double_pendulum.toml", "--x0", "theta1=2,theta2=-1", "--t-end", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The rod lengths from the model file, read as TOML here.
    let raw: toml::Value = toml::from_str(&std::fs::read_to_string("models/double_pendulum.toml").unwrap()).unwrap();
    let param = |n: &str| raw["parameter"].as_array().unwrap().iter().find(|p| p["name"].as_str() == Some(n)).unwrap()["value"].as_float().unwrap();
    let (l1, l2) = (param("l1"), param("l2"));
    let (_, rows) = csv(&out.join("trajectory.csv"));
    let svg = std::fs::read_to_string(out.join("animation.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("animation.svg parses");
    let frames: Vec<_> = doc.descendants().filter(|n| n.attribute("class") == Some("anim-f")).collect();
    assert!(frames.len() >= 200, "{} frames", frames.len());
    for f in &frames {
        let label = f.descendants().find(|n| n.has_tag_name("text")).unwrap().text().unwrap();
        let t: f64 = label.trim_start_matches("t = ").trim_end_matches(" s").parse().unwrap();
        let row = rows.iter().find(|r| (r[0] - t).abs() < 5e-4).unwrap_or_else(|| panic!("no sample at {t} s"));
        let (a, b) = (row[1], row[2]);
        let want = [0.0, 0.0, l1 * a.sin(), -l1 * a.cos(), l1 * a.sin() + l2 * b.sin(), -l1 * a.cos() - l2 * b.cos()];
        let pts: Vec<f64> = f.descendants().find(|n| n.has_tag_name("polyline")).unwrap().attribute("points").unwrap().split([' ', ',']).map(|v| v.parse().unwrap()).collect();
        assert_eq!(pts.len(), 6);
        for (g, w) in pts.iter().zip(want) {
            assert!((g - w).abs() <= 6e-8, "at {t} s: drawn {pts:?}, by hand {want:?}");
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<input type=\"checkbox\" id=\"anim-pause\"/>") && html.contains("class=\"anim-f\""), "report.html does not inline the animation");
    assert!(!html.contains("<script"));
    assert!(out.join("animation.png").is_file());
}

/// report.html and report.md come from the one template family: the shared
/// style sheet (the file itself, read here), the energy balance typeset as
/// MathML in Chromium (and not without it), nothing outside the page.
#[test]
fn the_report_is_typeset_with_the_shared_templates() {
    let out = tmp("report");
    let o = lagrangen(&["simulate", "models/double_pendulum.toml", "--t-end", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let css = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("verify/report/templates/report.css")).unwrap();
    assert!(html.contains(css.trim()), "report.html does not carry the shared style sheet");
    roxmltree::Document::parse_with_options(&html, roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() }).unwrap_or_else(|e| panic!("report.html does not parse: {e}"));
    assert!(!html.contains("<script") && html.contains("<math display=\"block\">") && html.contains("<svg"), "self-contained, with math and the figure");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("```math\n") && md.contains("](simulation.svg)"), "{md}");
    let Some(chrome) = support::chromium::require("the_report_is_typeset_with_the_shared_templates") else { return };
    // dE/dt is a fraction; q̇ᵀ a superscript.
    support::chromium::assert_typeset(&chrome, &html, &Path::new(env!("CARGO_TARGET_TMPDIR")).join("chromium-math-simulate"), 1, 1);
}

/// A pendulum on a cart pushed by a constant 2 N leaves the rail's
/// declared range [−1, 1] m: roughly at t = √(2·1 m·2 kg / 2 N) ≈ 1.4 s
/// (the whole 2 kg accelerates at f/(mc + m1), the rod's swing aside),
/// and exactly at the first row of trajectory.csv with |s| > 1.
#[test]
fn a_coordinate_leaving_its_declared_range_is_reported_or_stops_the_run() {
    let dir = tmp("range");
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("pc1.toml");
    let o = lagrangen(&["model", "pendulum", "--links", "1", "--cart", "--force", "-o", model.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&model).unwrap().contains("range = [\"-1\", \"1\"]"), "the cart's declared range");
    let warned_at = |stdout: &str| -> f64 {
        let l = stdout.lines().find(|l| l.starts_with("warning: s left its declared range [-1, 1] m at t = ")).unwrap_or_else(|| panic!("no warning: {stdout}"));
        l.split("at t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap()
    };
    // Warn and go on.
    let out = dir.join("warn");
    let o = lagrangen(&["simulate", model.to_str().unwrap(), "--input", "f=2", "--t-end", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let t = warned_at(&stdout);
    let (_, rows) = csv(&out.join("trajectory.csv"));
    let first = rows.iter().find(|r| r[1].abs() > 1.0).expect("the cart leaves [-1, 1] within 3 s");
    assert!((first[0] - t).abs() < 1e-6, "warned at {t}, first row outside at {}", first[0]);
    assert!((1.2..1.7).contains(&t), "t = {t}, physically about 1.4 s");
    assert!((rows.last().unwrap()[0] - 3.0).abs() < 1e-12, "the run goes on to the end");
    // Stop there.
    let out = dir.join("stop");
    let o = lagrangen(&["simulate", model.to_str().unwrap(), "--input", "f=2", "--t-end", "3", "--stop-outside-range", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(warned_at(&stdout), t);
    assert!(stdout.contains("stopped there (--stop-outside-range)"), "{stdout}");
    let (_, rows) = csv(&out.join("trajectory.csv"));
    let (last, before) = rows.split_last().unwrap();
    assert!((last[0] - t).abs() < 1e-6 && last[1] > 1.0, "the last row is the first outside: {last:?}");
    assert!(before.iter().all(|r| r[1].abs() <= 1.0), "every earlier row inside");
    // Without a declared range, no warning.
    let free = dir.join("free.toml");
    std::fs::write(&free, std::fs::read_to_string(&model).unwrap().replace("range = [\"-1\", \"1\"]\n", "")).unwrap();
    let o = lagrangen(&["simulate", free.to_str().unwrap(), "--input", "f=2", "--t-end", "3", "--out", dir.join("free").to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("warning:"));
    let _ = std::fs::remove_dir_all(&dir);
}
