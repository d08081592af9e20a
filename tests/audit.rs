//! `lagrangen audit` end to end: the numbered list on stdout, audit.md and
//! audit.json in --out, the exit code with and without --report-only.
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
fn audit_lists_findings_writes_reports_and_fails() {
    let dir = tmp("cli-audit");
    let o = lagrangen(&["audit", "--out", dir.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "findings make the command fail\n{stderr}");
    assert!(stderr.contains("findings (see"), "{stderr}");
    let js: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("audit.json")).unwrap()).unwrap();
    let findings = js["findings"].as_array().unwrap();
    assert!(!findings.is_empty());
    // The numbered list on stdout (after symbolica's notice), one entry per finding.
    for f in findings {
        let n = f["number"].as_u64().unwrap();
        assert!(stdout.contains(&format!("\n{n}. [")) || stdout.starts_with(&format!("{n}. [")), "finding {n} missing from stdout");
    }
    let md = std::fs::read_to_string(dir.join("audit.md")).unwrap();
    assert!(md.contains(&format!("## Findings ({})", findings.len())));
    // No JSON on stdout.
    assert!(!stdout.contains("\"findings\""));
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
file = "models/slider_crank.toml"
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
"#,
    )
    .unwrap();
    let out = tmp("cli-audit-clean-out");
    let o = lagrangen(&["audit", "--paper", paper.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("No findings"));
    // A folder of the user's (not written by lagrangen) is never written into.
    let o = lagrangen(&["audit", "--paper", paper.to_str().unwrap(), "--out", clean.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("was not written by lagrangen"));
    assert!(!clean.join("audit.md").exists());
}
