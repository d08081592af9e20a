//! `lagrangen audit` end to end: the verdict and the errata on stdout,
//! audit.md and audit.json in --out, the exit code with and without
//! --report-only, and the transcription's model paths resolved relative to
//! it from any folder.
//! (The findings themselves are tested in verify/audit/tests/audit.rs.)

use std::path::Path;
use std::process::{Command, Output};

/// Runs the binary. Concurrent runs queue themselves for symbolica
/// (derive/src/queue.rs), so the tests of this file run in parallel.
fn lagrangen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn audit_lists_errata_writes_reports_and_fails() {
    let dir = tmp("cli-audit");
    let o = lagrangen(&["audit", "--out", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "errata make the command fail\n{stderr}");
    assert!(stderr.contains("errata, ") && stderr.contains("(see"), "{stderr}");
    let js: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("audit.json")).unwrap()).unwrap();
    assert!(!js["findings"].as_array().unwrap().is_empty());
    let errata = js["errata"]["errata"].as_array().unwrap();
    assert!(!errata.is_empty());
    // The verdict on the first line after symbolica's notice, then one entry per erratum,
    // worst first, with its consequences nested under it.
    let verdict = js["errata"]["verdict"].as_str().unwrap();
    assert!(stdout.contains(&format!("Audit: {verdict}\n")), "{stdout}");
    let mut last = 0;
    for e in errata {
        let n = e["number"].as_u64().unwrap();
        let at = stdout.find(&format!("\n{n}. [")).unwrap_or_else(|| panic!("erratum {n} missing from stdout"));
        assert!(at > last, "errata out of order");
        last = at;
    }
    assert!(stdout.contains("consequences ("));
    let md = std::fs::read_to_string(dir.join("audit.md")).unwrap();
    assert!(md.contains(&format!("**{verdict}**")));
    assert!(md.contains(&format!("## Findings ({}), as the checks produce them", js["findings"].as_array().unwrap().len())));
    // No JSON on stdout.
    assert!(!stdout.contains("\"findings\""));
}

/// Copies the paper's transcription and its two models into `dir`, as
/// `dir/transcription/paper.toml` with `dir/mechanisms/*.toml`, the model
/// paths rewritten relative to the copy.
fn copy_transcription(dir: &Path) -> std::path::PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(dir.join("transcription")).unwrap();
    std::fs::create_dir_all(dir.join("mechanisms")).unwrap();
    for m in ["slider_crank", "prbm"] {
        std::fs::copy(src.join(format!("models/{m}.toml")), dir.join(format!("mechanisms/{m}.toml"))).unwrap();
    }
    let text = std::fs::read_to_string(src.join("verify/audit/papers/slider_crank_engine.toml")).unwrap();
    let text = text.replace("\"../../../models/", "\"../mechanisms/");
    assert_eq!(text.matches("../mechanisms/").count(), 2);
    let p = dir.join("transcription/paper.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn audit_works_from_any_folder() {
    let base = tmp("cli-audit-elsewhere");
    let paper = copy_transcription(&base.join("copy"));
    let cwd = base.join("somewhere/else");
    std::fs::create_dir_all(&cwd).unwrap();
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(&cwd).output().unwrap();
    // A copied transcription: its model paths resolve relative to it, not to the current folder.
    let o = run(&["audit", "--report-only", "--paper", paper.to_str().unwrap(), "--out", "out1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let js: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(cwd.join("out1/audit.json")).unwrap()).unwrap();
    // The same errata as from the workspace (the hand count is in verify/audit/tests/errata.rs).
    let home = tmp("cli-audit-home");
    let o = lagrangen(&["audit", "--report-only", "--out", home.to_str().unwrap()]);
    assert!(o.status.success());
    let js_home: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(home.join("audit.json")).unwrap()).unwrap();
    assert_eq!(js["errata"]["counts"], js_home["errata"]["counts"]);
    assert!(js["errata"]["counts"]["errata"].as_u64().unwrap() > 0);
    // A relative --paper, from its own folder.
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(["audit", "--report-only", "--paper", "paper.toml", "--out", "../out2"]).current_dir(paper.parent().unwrap()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Without --paper, from a folder that is not the workspace: the built-in transcription.
    let o = run(&["audit", "--report-only", "--out", "out3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A model path that does not resolve: the error names the key, the path and the folder.
    let bad = base.join("copy/transcription/bad.toml");
    std::fs::write(&bad, std::fs::read_to_string(&paper).unwrap().replace("../mechanisms/prbm.toml", "../nowhere/prbm.toml")).unwrap();
    let o = run(&["audit", "--paper", bad.to_str().unwrap(), "--out", "out4"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("models.prbm.file = \"../nowhere/prbm.toml\"") && err.contains("relative to the transcription's folder"), "{err}");
}

#[test]
fn audit_report_only_succeeds_and_a_clean_transcription_passes() {
    let dir = tmp("cli-audit-report-only");
    let o = lagrangen(&["audit", "--report-only", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("audit.json").exists());
    // A transcription that agrees with the derivation: no findings, exit 0.
    let clean = tmp("cli-audit-clean");
    std::fs::create_dir_all(&clean).unwrap();
    let paper = clean.join("clean.toml");
    std::fs::write(
        &paper,
        r#"
[paper]
title = "clean"
[models.slider_crank]
file = "MODEL"
[models.slider_crank.symbols]
theta2 = "theta"
l2 = "l2"
l3 = "l3"
[[equation]]
id = "10"
kind = "expression"
model = "slider_crank"
lhs = "beta"
counterpart = "definition:beta"
[[equation.group]]
name = "rhs"
terms = ["l3^2", "-l2^2*sin(theta2)^2"]
[[equation]]
id = "17"
kind = "matrix"
model = "slider_crank"
counterpart = "linearization:p:A"
rows = [["0", "1"], ["-40.8333", "-0.4167"]]
"#
        .replace("MODEL", &Path::new(env!("CARGO_MANIFEST_DIR")).join("models/slider_crank.toml").display().to_string()),
    )
    .unwrap();
    let out = tmp("cli-audit-clean-out");
    let o = lagrangen(&["audit", "--paper", paper.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("No errata"));
    // A folder of the user's (not written by lagrangen) is never written into.
    let o = lagrangen(&["audit", "--paper", paper.to_str().unwrap(), "--out", clean.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("was not written by lagrangen"));
    assert!(!clean.join("audit.md").exists());
}
