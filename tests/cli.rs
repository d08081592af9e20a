//! End-to-end tests of the `lagrangen` command line. Symbolica prints a
//! licence notice on stdout at first use, so stdout is searched, not
//! compared whole; machine-readable output is read from files.

use std::path::Path;
use std::process::Command;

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
        // Concurrent runs queue themselves for symbolica (derive/src/queue.rs).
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
    assert!(s.contains("\\documentclass") && s.contains("\\begin{aligned}") && s.contains("\\beta"), "{s}");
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
        let sum = |keys: &[&str]| -> f64 { keys.iter().map(|k| p[k]["median"].as_f64().unwrap()).sum() };
        assert!(total > 0.0 && p["total"]["runs"] == 2, "{p}");
        // The phases are measured inside the total (medians of each, so
        // allow slack), on two chains: the caller's thread (the checks,
        // then code generation, which starts beside the linearization) and
        // the engine's (the linearization), after the same derivation.
        for chain in [&["parse", "derive", "simplify", "checks", "emit"][..], &["parse", "derive", "simplify", "linearize"]] {
            let parts = sum(chain);
            assert!(parts <= 1.5 * total + 1e-3, "phases {chain:?}: {parts} s against total {total} s");
        }
    }
    // The reported size is the size of the code `lagrangen gen` writes (by
    // the CLI: symbolica must not run in this process beside the CLI's).
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::copy(out.join("scratch/models/pendulum_3.toml"), models.join("pendulum_3.toml")).unwrap();
    let o = lagrangen().args(["gen", "--models"]).arg(&models).arg("--out").arg(dir.join("gen")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let src = std::fs::read_to_string(dir.join("gen/models/pendulum_3.rs")).unwrap();
    let p3 = &v["pipeline"][3];
    assert_eq!(p3["lines"].as_u64().unwrap() as usize, src.lines().count());
    // Only the header's second line differs: it names the command that made
    // the file, and the benchmark's says `lagrangen gen`.
    let second = src.lines().nth(1).unwrap();
    let bench_second = "// Do not edit: regenerate with `lagrangen gen`.";
    assert_eq!(p3["bytes"].as_u64().unwrap() as usize + second.len(), src.len() + bench_second.len());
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

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The slider-crank model file under another model name.
fn slider_crank_named(name: &str) -> String {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/slider_crank.toml")).unwrap();
    text.replace("name = \"slider_crank\"", &format!("name = \"{name}\""))
}

/// Every file below `dir`, as (relative path, content).
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(dir).unwrap().display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn gen_refuses_two_models_with_one_name_before_writing() {
    let dir = tmp("cli-gen-dup");
    std::fs::write(dir.join("a.toml"), slider_crank_named("engine")).unwrap();
    std::fs::write(dir.join("b.toml"), slider_crank_named("engine")).unwrap();
    let out = dir.join("out");
    let o = lagrangen().arg("gen").arg(dir.join("a.toml")).arg(dir.join("b.toml")).arg("--out").arg(&out).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("a.toml") && e.contains("b.toml") && e.contains("`engine`") && e.contains("nothing was written"), "{e}");
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn gen_never_overwrites_a_file_it_did_not_write() {
    let dir = tmp("cli-gen-foreign");
    std::fs::write(dir.join("engine.toml"), slider_crank_named("engine")).unwrap();
    let out = dir.join("src");
    std::fs::create_dir_all(&out).unwrap();
    let mine = "//! My own crate root, which lagrangen must not touch.\npub fn mine() {}\n";
    std::fs::write(out.join("lib.rs"), mine).unwrap();
    let o = lagrangen().arg("gen").arg(dir.join("engine.toml")).arg("--out").arg(&out).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("lib.rs") && e.contains("--force") && e.contains("nothing was written"), "{e}");
    assert_eq!(tree(&out), vec![("lib.rs".to_string(), mine.as_bytes().to_vec())], "the folder must be as it was");
    // With --force it is replaced, and a second run (now over our own files) needs none.
    let o = lagrangen().arg("gen").arg(dir.join("engine.toml")).arg("--out").arg(&out).arg("--force").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let lib = std::fs::read_to_string(out.join("lib.rs")).unwrap();
    assert!(lib.starts_with("// @generated by lagrangen-codegen") && lib.contains("pub mod engine"), "{lib}");
    let o = lagrangen().arg("gen").arg(dir.join("engine.toml")).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn gen_check_fails_on_a_stale_file_and_passes_on_fresh_ones() {
    // The committed generated code: what CI checks.
    let o = lagrangen().args(["gen", "--check"]).output().unwrap();
    assert!(o.status.success(), "the committed generated code is stale:\n{}", stderr(&o));
    let dir = tmp("cli-gen-check");
    std::fs::write(dir.join("engine.toml"), slider_crank_named("engine")).unwrap();
    let out = dir.join("src");
    let run_gen = |check: bool| {
        let mut c = lagrangen().arg("gen").arg(dir.join("engine.toml")).arg("--out").arg(&out);
        if check {
            c = c.arg("--check");
        }
        c.output().unwrap()
    };
    // Before anything is generated, everything is missing.
    let o = run_gen(true);
    assert!(!o.status.success() && stderr(&o).contains("missing"), "{}", stderr(&o));
    assert!(!out.exists(), "--check writes nothing");
    assert!(run_gen(false).status.success());
    let o = run_gen(true);
    assert!(o.status.success(), "{}", stderr(&o));
    // The header names the command that made the file.
    let module = out.join("models/engine.rs");
    let text = std::fs::read_to_string(&module).unwrap();
    let second = text.lines().nth(1).unwrap();
    assert!(second.contains(&format!("regenerate with `lagrangen gen {} --out {}`", dir.join("engine.toml").display(), out.display())), "{second}");
    // A hand edit makes it stale: named, with a diff, and left as it is.
    let edited = text.replacen("pub const NQ: usize = 1;", "pub const NQ: usize = 2;", 1);
    std::fs::write(&module, &edited).unwrap();
    let o = run_gen(true);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("engine.rs") && e.contains("-pub const NQ: usize = 2;") && e.contains("+pub const NQ: usize = 1;"), "{e}");
    assert_eq!(std::fs::read_to_string(&module).unwrap(), edited, "--check writes nothing");
    // A model edit makes it stale too.
    assert!(run_gen(false).status.success());
    std::fs::write(dir.join("engine.toml"), slider_crank_named("engine").replace("value = 0.04", "value = 0.05")).unwrap();
    let o = run_gen(true);
    assert!(!o.status.success() && stderr(&o).contains("engine.rs"), "{}", stderr(&o));
}

/// Runs cargo on a crate outside the workspace, offline first (the crates
/// are in the local registry cache after the workspace build), then online.
fn cargo_build(dir: &Path, args: &[&str]) -> std::process::Output {
    let run = |offline: bool| {
        let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        c.arg("build").args(args).arg("--target-dir").arg(dir.join("target")).current_dir(dir);
        c.env_remove("RUSTFLAGS").env_remove("CARGO_ENCODED_RUSTFLAGS").env_remove("CARGO_TARGET_DIR");
        if offline {
            c.arg("--offline");
        }
        c.output().unwrap()
    };
    let o = run(true);
    if o.status.success() { o } else { run(false) }
}

/// Models named `lib`, `m` and `main` (the crate root, the old math shim,
/// a binary's root) are ordinary modules of a standalone crate, which builds
/// outside the workspace with std and with no_std + libm, and computes what
/// the committed slider-crank module computes.
#[test]
fn gen_crate_builds_standalone_with_std_and_no_std_whatever_the_model_names() {
    let dir = tmp("cli-gen-crate");
    for name in ["lib", "m", "main"] {
        std::fs::write(dir.join(format!("{name}.toml")), slider_crank_named(name)).unwrap();
    }
    let krate = dir.join("engines");
    let o = lagrangen()
        .arg("gen")
        .args(["lib", "m", "main"].map(|n| dir.join(format!("{n}.toml"))))
        .arg("--crate")
        .arg(&krate)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["Cargo.toml", "src/lib.rs", "src/models/lib.rs", "src/models/m.rs", "src/models/main.rs"] {
        assert!(krate.join(f).is_file(), "{f}");
    }
    // The crate depends on the one runtime crate, by a path relative to it
    // that leads to this workspace's `runtime/`.
    let manifest: toml::Table = std::fs::read_to_string(krate.join("Cargo.toml")).unwrap().parse().unwrap();
    let rel = manifest["dependencies"]["lagrangen-runtime"]["path"].as_str().unwrap().to_string();
    assert!(!Path::new(&rel).is_absolute(), "{rel}");
    assert_eq!(krate.join(&rel).canonicalize().unwrap(), Path::new(env!("CARGO_MANIFEST_DIR")).join("runtime").canonicalize().unwrap());
    // A runtime folder that does not exist is refused, naming it and the
    // flag, before anything is written.
    let elsewhere = dir.join("elsewhere");
    let o = lagrangen().arg("gen").arg(dir.join("m.toml")).arg("--crate").arg(&elsewhere).arg("--runtime").arg(dir.join("no-such-runtime")).output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no-such-runtime") && stderr(&o).contains("--runtime"), "{}", stderr(&o));
    assert!(!elsewhere.exists(), "nothing may be written");
    assert!(!krate.join("src/main.rs").exists(), "a model named main must not become a binary");
    // A probe of the user's: rhs of each module at fixed states, printed exactly.
    std::fs::create_dir_all(krate.join("src/bin")).unwrap();
    std::fs::write(
        krate.join("src/bin/probe.rs"),
        r#"use engines::{lib, m, main as mn, Mechanism};
fn main() {
    let p = lib::Params::default();
    for k in 0..7 {
        let x = [-3.0 + k as f64, 0.5 * k as f64 - 1.0];
        let u = [0.3, -1.2];
        let a = lib::rhs(&x, &u, &p);
        let b = m::rhs(&x, &u, &m::Params::default());
        let mut c = [0.0; 2];
        mn::Model.rhs(&x, &u, &mn::Params::default(), &mut c);
        println!("{:?} {:?} {:?} {:?} {:?}", x[0], x[1], a[1], b[1], c[1]);
    }
}
"#,
    )
    .unwrap();
    let o = cargo_build(&krate, &["--quiet", "--bin", "probe"]);
    assert!(o.status.success(), "std build failed:\n{}", stderr(&o));
    let out = Command::new(krate.join("target/debug/probe")).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let p = lagrangen_generated::slider_crank::Params::default();
    let mut lines = 0;
    for l in text.lines() {
        let v: Vec<f64> = l.split_whitespace().map(|s| s.parse().unwrap()).collect();
        let want = lagrangen_generated::slider_crank::rhs(&[v[0], v[1]], &[0.3, -1.2], &p)[1];
        for got in &v[2..] {
            assert!((got - want).abs() <= 1e-15 * want.abs().max(1.0), "{got} vs committed {want}");
        }
        lines += 1;
    }
    assert_eq!(lines, 7);
    let o = cargo_build(&krate, &["--quiet", "--lib", "--no-default-features", "--features", "libm"]);
    assert!(o.status.success(), "no_std build failed:\n{}", stderr(&o));
    let lib = std::fs::read_to_string(krate.join("src/lib.rs")).unwrap();
    assert!(lib.contains("#![cfg_attr(not(feature = \"std\"), no_std)]"));
    // A Cargo.toml of the user's own is kept; the sources are regenerated.
    let manifest = std::fs::read_to_string(krate.join("Cargo.toml")).unwrap().replacen("# @generated", "# edited, was generated", 1);
    std::fs::write(krate.join("Cargo.toml"), &manifest).unwrap();
    let o = lagrangen().arg("gen").args(["lib", "m", "main"].map(|n| dir.join(format!("{n}.toml")))).arg("--crate").arg(&krate).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("kept"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(krate.join("Cargo.toml")).unwrap(), manifest);
}
