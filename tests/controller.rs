//! `lagrangen controller`: the paper's gains, the generated controller in
//! closed loop with the generated plant against the study's closed loop,
//! saturation, a `no_std` build, clippy, and refused input.

use std::path::{Path, PathBuf};
use std::process::Command;

use lagrangen_runtime::{Kind, Mechanism};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

fn lagrangen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(root()).output().unwrap()
}

fn controller(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["controller", "models/slider_crank.toml", "--at", "p", "--inputs", "tau_u", "--crate", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = lagrangen(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&std::fs::read_to_string(dir.join("controller.json")).unwrap()).unwrap()
}

/// One cargo target folder for every crate these tests build.
fn cargo(dir: &Path, args: &[&str]) -> std::process::Output {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    Command::new(cargo).args(args).current_dir(dir).env("CARGO_TARGET_DIR", Path::new(env!("CARGO_TARGET_TMPDIR")).join("controller-target")).output().unwrap()
}

/// A binary crate `name` in a scratch folder that depends on the
/// controller crate in `ctl` (as `ctl`), with `main_rs` as its main.
fn harness(name: &str, ctl: &Path, main_rs: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::create_dir_all(dir.join("src")).unwrap();
    let manifest = format!("[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2021\"\n\n[dependencies]\nctl = {{ package = \"slider-crank-controller\", path = {:?} }}\n\n[workspace]\n", ctl.to_str().unwrap());
    std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
    std::fs::write(dir.join("src/main.rs"), main_rs).unwrap();
    dir
}

/// RK4 steps of `x' = f(t, x)` in the harnesses' Rust, `h` s each.
const RK4: &str = r#"
fn rk4(f: &mut impl FnMut(f64, &[f64; 2]) -> [f64; 2], t: f64, x: &mut [f64; 2], h: f64) {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &[x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
    let k3 = f(t + 0.5 * h, &[x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
    let k4 = f(t + h, &[x[0] + h * k3[0], x[1] + h * k3[1]]);
    for i in 0..2 {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}
"#;

#[test]
fn acceleration_convention_reproduces_the_papers_gains() {
    let dir = scratch("paper");
    let j = controller(&dir, &["--q", "1e4,1e4", "--r", "1e-3", "--convention", "acceleration"]);
    let k = j["k"][0].as_array().unwrap();
    // Eq. 23 of the paper, as printed: K = [3121.7079, 3162.8480].
    assert_eq!(format!("{:.4}", k[0].as_f64().unwrap()), "3121.7079");
    assert_eq!(format!("{:.4}", k[1].as_f64().unwrap()), "3162.8480");
    let lib = std::fs::read_to_string(dir.join("src/lib.rs")).unwrap();
    assert!(lib.contains("@generated") && lib.contains("M(q)"), "{lib}");
}

#[test]
fn generated_controller_closes_the_loop_like_the_study() {
    let dir = scratch("loop");
    let j = controller(&dir, &["--q", "100,1", "--r", "1"]);
    // A harness crate: RK4 (h = 1e-4 s) on the generated plant under the
    // generated controller, from θ = −π/2 + 0.1, for 2 s.
    let main_rs = format!(
        "{RK4}{}",
        r#"
use ctl::{plant, Controller, X_EQ};
fn main() {
    let p = plant::Params::default();
    let mut c = Controller::new(p.clone());
    let mut f = |t: f64, x: &[f64; 2]| plant::rhs(x, &c.update(t, x, &X_EQ).u, &p);
    let mut x = [X_EQ[0] + 0.1, 0.0];
    let h = 1e-4;
    let mut out = String::new();
    for step in 0..20000 {
        rk4(&mut f, step as f64 * h, &mut x, h);
        if (step + 1) % 5000 == 0 {
            out += &format!("{:?} {:?} {:?}\n", (step + 1) as f64 * h, x[0], x[1]);
        }
    }
    std::fs::write("trajectory.txt", out).unwrap();
}
"#
    );
    let harness = harness("loop-harness", &dir, &main_rs);
    let out = cargo(&harness, &["run", "--release", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(harness.join("trajectory.txt")).unwrap();
    // The study's closed loop on the committed generated model of the same
    // file, with the gains of controller.json, Radau IIA at rtol 1e-12. (Not
    // derived here: a test process that takes symbolica's per-user queue
    // holds it until it exits, and this file's other tests run `lagrangen`
    // children that queue for it.)
    let rt = lagrangen_generated::slider_crank::Model;
    let p = rt.default_params();
    let tau = rt.index_of(Kind::Input, "tau_u").unwrap();
    let design = lagrangen_study::lqr::design(&rt, &p, "p", &[tau], nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![100.0, 1.0])), nalgebra::DMatrix::identity(1, 1)).unwrap();
    for c in 0..2 {
        let (kd, kc) = (design.lqr.k[(0, c)], j["k"][0][c].as_f64().unwrap());
        assert!((kd - kc).abs() <= 1e-12 * kd.abs(), "the crate's K is the study's: {kc} vs {kd}");
    }
    let x0 = vec![design.x_eq[0] + 0.1, 0.0];
    let reference = lagrangen_study::lqr::Reference::new(design.x_eq.clone(), vec![]);
    let run = lagrangen_study::lqr::closed_loop_with_tolerances(&rt, &p, &design, &x0, &reference, 2.0, 5, (1e-12, 1e-14)).unwrap();
    let mut compared = 0;
    for line in text.lines() {
        let v: Vec<f64> = line.split(' ').map(|s| s.parse().unwrap()).collect();
        let k = run.t.iter().position(|t| (t - v[0]).abs() < 1e-9).unwrap_or_else(|| panic!("no sample at t = {} in {:?}", v[0], run.t));
        for i in 0..2 {
            let err = (run.x[k][i] - v[1 + i]).abs();
            assert!(err < 1e-9, "t = {}: state {i}: study {} vs generated {} ({err:e})", v[0], run.x[k][i], v[1 + i]);
        }
        compared += 1;
    }
    assert_eq!(compared, 4);
    // It regulates: after 2 s the error is a small part of the initial 0.1 rad.
    let last = run.x.last().unwrap();
    assert!((last[0] - design.x_eq[0]).abs() < 0.05, "{last:?}");
}

#[test]
fn limits_saturate_and_the_crate_builds_without_std_and_under_clippy() {
    let dir = scratch("limits");
    controller(&dir, &["--q", "1e4,1e4", "--r", "1e-3", "--convention", "acceleration", "--limit", "tau_u=-0.5:0.5"]);
    let out = cargo(&dir, &["build", "--quiet", "--no-default-features", "--features", "libm"]);
    assert!(out.status.success(), "no_std build: {}", String::from_utf8_lossy(&out.stderr));
    if cargo(&dir, &["clippy", "--version"]).status.success() {
        let out = cargo(&dir, &["clippy", "--quiet", "--all-targets", "--", "-D", "warnings"]);
        assert!(out.status.success(), "clippy: {}", String::from_utf8_lossy(&out.stderr));
    }
    // Saturation, checked by hand: at θ = −π/2 + 0.1 the unclamped torque is
    // M(θ)·(−K·e) with K·e ≈ 312 rad/s² and M ≈ 2.4e-3 kg·m²: about −0.75 N·m,
    // beyond the −0.5 limit; at the equilibrium it is 0.
    let harness = harness(
        "limits-harness",
        &dir,
        "use ctl::{plant, Controller, X_EQ};\nfn main() {\n    let mut c = Controller::new(plant::Params::default());\n    let a = c.update(0.0, &[X_EQ[0] + 0.1, 0.0], &X_EQ);\n    let b = c.update(0.0, &X_EQ, &X_EQ);\n    let n = c.update(0.0, &[f64::NAN, 0.0], &X_EQ);\n    std::fs::write(\"out.txt\", format!(\"{:?} {} {} {} {}\", a.u[0], a.saturated[0], b.u[0] == 0.0, b.saturated[0], n.u[0].is_nan())).unwrap();\n}\n",
    );
    let out = cargo(&harness, &["run", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(harness.join("out.txt")).unwrap();
    assert_eq!(text, "-0.5 true true false true", "saturated at the limit, free at rest, NaN passed through without a panic");
}

#[test]
fn bad_requests_are_refused_before_anything_is_written() {
    let dir = scratch("bad");
    let d = dir.to_str().unwrap();
    for (args, needle) in [
        (vec!["--inputs", "f_g", "--convention", "acceleration"], "f_g"),
        (vec!["--inputs", "tau_u", "--limit", "tau_u=3:1"], "MIN must be below MAX"),
        (vec!["--inputs", "tau_u", "--limit", "f_g=-1:1"], "not a controlled input"),
        (vec!["--inputs", "nope"], "--inputs nope"),
        (vec!["--inputs", "tau_u", "--r", "0"], "positive"),
        (vec!["--inputs", "tau_u", "--set", "l2=0.3"], "l3 - l2"),
    ] {
        let mut a = vec!["controller", "models/slider_crank.toml", "--at", "p", "--crate", d];
        a.extend(args.iter());
        let out = lagrangen(&a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(needle), "{args:?}: {err}");
        assert!(!dir.exists(), "{args:?}: the crate folder was created");
    }
    // A folder that lagrangen did not write is never written into.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("mine.txt"), "user data").unwrap();
    let out = lagrangen(&["controller", "models/slider_crank.toml", "--at", "p", "--inputs", "tau_u", "--crate", d]);
    assert!(!out.status.success());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "nothing was added");
}

#[test]
fn feedforward_controller_tracks_a_reference_the_model_can_follow() {
    let dir = scratch("feedforward");
    controller(&dir, &["--q", "1e4,1e4", "--r", "1e-3", "--convention", "acceleration", "--law", "feedforward"]);
    // θ*(t) = −π/2 + 0.3·sin 2t, with its exact velocity and acceleration,
    // from x(0) = x*(0), on the nominal generated plant (RK4, h = 1e-4 s, 3 s).
    let main_rs = format!(
        "{RK4}{}",
        r#"
use ctl::{plant, Controller, X_EQ};
fn reference(t: f64) -> ([f64; 2], [f64; 1]) {
    ([X_EQ[0] + 0.3 * (2.0 * t).sin(), 0.6 * (2.0 * t).cos()], [-1.2 * (2.0 * t).sin()])
}
fn main() {
    let p = plant::Params::default();
    let h = 1e-4;
    // With the feedforward: update_tracking with the reference's acceleration.
    let mut c = Controller::new(p.clone());
    let mut with = |t: f64, x: &[f64; 2]| {
        let (r, a) = reference(t);
        plant::rhs(x, &c.update_tracking(t, x, &r, &a).u, &p)
    };
    // The same gains without it: the law's torque less the feedforward's.
    let mut d = Controller::new(p.clone());
    let mut without = |t: f64, x: &[f64; 2]| {
        let (r, _) = reference(t);
        let tau = d.update(t, x, &r).u[0] - plant::inverse_dynamics(&r, &[0.0], &p)[0];
        plant::rhs(x, &[tau, 0.0], &p)
    };
    let (mut x, mut y) = (reference(0.0).0, reference(0.0).0);
    let (mut worst, mut worst_fb) = (0.0f64, 0.0f64);
    for step in 0..30000 {
        let t = step as f64 * h;
        rk4(&mut with, t, &mut x, h);
        rk4(&mut without, t, &mut y, h);
        worst = worst.max((x[0] - reference(t + h).0[0]).abs());
        worst_fb = worst_fb.max((y[0] - reference(t + h).0[0]).abs());
    }
    std::fs::write("out.txt", format!("{worst:e} {worst_fb:e}")).unwrap();
}
"#
    );
    let harness = harness("feedforward-harness", &dir, &main_rs);
    let out = cargo(&harness, &["run", "--release", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(harness.join("out.txt")).unwrap();
    let v: Vec<f64> = text.split(' ').map(|s| s.parse().unwrap()).collect();
    assert!(v[0] < 1e-6, "with feedforward the tracking error stays below 1e-6 rad: {}", v[0]);
    assert!(v[1] > 100.0 * v[0], "the feedback alone lags the reference: {} vs {}", v[1], v[0]);
    // The feedforward needs one generalized force per coordinate.
    let bad = scratch("feedforward-bad");
    let out = lagrangen(&["controller", "models/slider_crank.toml", "--at", "p", "--inputs", "f_g", "--law", "feedforward", "--crate", bad.to_str().unwrap()]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--law feedforward"), "{}", String::from_utf8_lossy(&out.stderr));
}
