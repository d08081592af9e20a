//! End-to-end tests of the `lagrangen` command line. Symbolica prints a
//! licence notice on stdout at first use, so stdout is searched, not
//! compared whole; machine-readable output is read from files.

use std::path::Path;
use std::process::Command;

/// Unlicensed, symbolica allows one running instance per user: a second
/// concurrent process aborts. The tests of this file therefore run the
/// binary one at a time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

struct Cmd(Command);

impl Cmd {
    fn args<I: IntoIterator<Item = S>, S: AsRef<std::ffi::OsStr>>(mut self, a: I) -> Cmd {
        self.0.args(a);
        self
    }
    fn arg(mut self, a: impl AsRef<std::ffi::OsStr>) -> Cmd {
        self.0.arg(a);
        self
    }
    fn cwd(mut self, d: &Path) -> Cmd {
        self.0.current_dir(d);
        self
    }
    fn output(mut self) -> std::io::Result<std::process::Output> {
        let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        self.0.output()
    }
}

fn lagrangen() -> Cmd {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lagrangen"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    Cmd(c)
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn derive_writes_json_to_a_file() {
    let dir = tmp("cli-json");
    let out = dir.join("slider_crank.json");
    let o = lagrangen().args(["derive", "models/slider_crank.toml", "--format", "json", "-o"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["model"], "slider_crank");
    let a = &v["linearizations"][0]["a_values"];
    assert!((a[1][0].as_f64().unwrap() + 40.8333).abs() < 1e-4);
    assert!((a[1][1].as_f64().unwrap() + 0.4167).abs() < 1e-4);
    // An existing file is not overwritten without --force.
    let o = lagrangen().args(["derive", "models/slider_crank.toml", "--format", "json", "-o"]).arg(&out).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    let o = lagrangen().args(["derive", "models/slider_crank.toml", "--format", "json", "--force", "-o"]).arg(&out).output().unwrap();
    assert!(o.status.success());
}

#[test]
fn json_on_stdout_is_refused() {
    let o = lagrangen().args(["derive", "--format", "json"]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("-o FILE"));
}

#[test]
fn default_run_is_the_paper_job() {
    // With no subcommand the paper job runs and writes to ./out.
    let dir = tmp("cli-default");
    let o = lagrangen().cwd(&dir).arg("--quiet").output().unwrap();
    // `--quiet` is an option of `paper`, so it is refused without the
    // subcommand; the plain default run is tested next.
    assert!(!o.status.success());
    let o = lagrangen().cwd(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("lagrangen paper: reproduction") && s.contains("checks: "), "{s}");
    assert!(dir.join("out/report.html").is_file() && dir.join("out/results.json").is_file());
    // Progress went to stderr.
    assert!(String::from_utf8_lossy(&o.stderr).contains("parametric sweep"));
}

#[test]
fn derive_prints_the_builtin_model() {
    let o = lagrangen().arg("derive").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("Model `slider_crank`"));
    assert!(s.contains("-40.833333"), "{s}");
}

#[test]
fn paper_into_an_unwritable_folder_is_a_clear_error() {
    let dir = tmp("cli-paper-bad");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let o = lagrangen().args(["paper", "--quiet", "--out"]).arg(file.join("sub")).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("a-file") && e.contains("cannot create the output folder"), "{e}");
}

#[test]
fn latex_output() {
    let o = lagrangen().args(["derive", "models/slider_crank.toml", "--format", "latex"]).output().unwrap();
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("\\begin{align*}") && s.contains("\\beta"), "{s}");
}

#[test]
fn bad_model_gives_a_clear_error_and_exit_code() {
    let dir = tmp("cli-bad");
    let f = dir.join("bad.toml");
    std::fs::write(&f, "[[coordinate]]\nname = \"q1\"\nunit = \"m\"\n[[body]]\nname = \"b\"\nmass = \"mm\"\nposition = [\"q1\", \"0\"]\n").unwrap();
    let o = lagrangen().arg("derive").arg(&f).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.toml") && e.contains("body[0].mass") && e.contains("`mm`"), "{e}");
}

#[test]
fn paper_refuses_a_folder_it_did_not_write() {
    let dir = tmp("cli-foreign-out");
    let keep = dir.join("thesis.tex");
    std::fs::write(&keep, "my work").unwrap();
    let o = lagrangen().args(["paper", "--quiet", "--out"]).arg(&dir).output().unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("was not written by lagrangen"), "{e}");
    assert_eq!(std::fs::read_to_string(&keep).unwrap(), "my work");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "nothing else was written");
}

#[test]
fn model_command_writes_a_derivable_pendulum() {
    let dir = tmp("cli-model");
    let f = dir.join("p4.toml");
    let o = lagrangen().args(["model", "pendulum", "--links", "4", "--cart", "-o"]).arg(&f).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = lagrangen().arg("derive").arg(&f).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("Coordinates: s, theta1, theta2, theta3, theta4"), "{s}");
    // Not overwritten without --force.
    let o = lagrangen().args(["model", "pendulum", "--links", "2", "-o"]).arg(&f).output().unwrap();
    assert!(!o.status.success());
    let o = lagrangen().args(["model", "pendulum", "--links", "0", "--force", "-o"]).arg(&f).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--links"));
}

/// `lagrangen bench` writes its JSON and Markdown to the output folder (not
/// to stdout), times every phase, and reports code sizes that match the
/// code the generator actually produces; a folder it did not write is
/// refused, and a bad family size is a clear error.
#[test]
fn bench_writes_consistent_figures_to_its_folder() {
    let dir = tmp("cli-bench");
    let out = dir.join("out");
    let o = lagrangen()
        .args(["bench", "--links", "2,3", "--repeat", "2", "--build-repeat", "1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| pendulum_3 | 3 |"), "{stdout}");
    assert!(!stdout.contains("\"pipeline\""), "JSON must not be on stdout");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("lagrangen.json")).unwrap()).unwrap();
    let models: Vec<&str> = v["pipeline"].as_array().unwrap().iter().map(|p| p["model"].as_str().unwrap()).collect();
    assert_eq!(models, ["slider_crank", "prbm", "pendulum_2", "pendulum_3"]);
    for p in v["pipeline"].as_array().unwrap() {
        let total = p["total"]["median"].as_f64().unwrap();
        let parts: f64 = ["parse", "derive", "simplify", "checks", "linearize", "emit"].iter().map(|k| p[k]["median"].as_f64().unwrap()).sum();
        assert!(total > 0.0 && p["total"]["runs"] == 2, "{p}");
        // The phases are measured inside the total (medians of each, so allow slack).
        assert!(parts <= 1.5 * total + 1e-3, "phases {parts} s against total {total} s");
    }
    // The reported size is the size of the code `lagrangen gen` writes (by
    // the CLI: symbolica must not run in this process beside the CLI's).
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::copy(out.join("scratch/models/pendulum_3.toml"), models.join("pendulum_3.toml")).unwrap();
    let o = lagrangen().args(["gen", "--models"]).arg(&models).arg("--out").arg(dir.join("gen")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let src = std::fs::read_to_string(dir.join("gen/pendulum_3.rs")).unwrap();
    let p3 = &v["pipeline"][3];
    assert_eq!(p3["lines"].as_u64().unwrap() as usize, src.lines().count());
    assert_eq!(p3["bytes"].as_u64().unwrap() as usize, src.len());
    // Builds and calls: every model, finite positive figures.
    let b = v["build"].as_array().unwrap();
    assert_eq!(b.len(), 4);
    for r in b {
        for k in ["debug_build_s", "release_build_s", "rhs_ns", "jacobian_x_ns", "rhs_and_jacobians_ns"] {
            let x = r[k]["median"].as_f64().unwrap();
            assert!(x.is_finite() && x > 0.0, "{k} of {}: {x}", r["model"]);
        }
    }
    let cl = v["closed_loop"].as_array().unwrap();
    assert!(cl[0]["rhs_evaluations"].as_u64().unwrap() > 1000);
    // A folder lagrangen did not write is refused and left alone.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let o = lagrangen().args(["bench", "--links", "1", "--repeat", "1", "--build-repeat", "0", "--out"]).arg(&foreign).output().unwrap();
    assert!(!o.status.success());
    assert_eq!(std::fs::read_to_string(foreign.join("notes.txt")).unwrap(), "mine");
    let o = lagrangen().args(["bench", "--links", "0", "--out"]).arg(dir.join("zero")).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--links"), "{}", String::from_utf8_lossy(&o.stderr));
}
