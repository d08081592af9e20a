//! The symbolic work of a command, done in a child process.
//!
//! Unlicensed symbolica allows one instance per user, and a process that
//! has used it counts as one until it exits. So `lagrangen simulate`,
//! `lqr` and `paper` derive in a child (`lagrangen __derive` or
//! `__paper-symbolic`), which takes the per-user queue, writes what it
//! computed as JSON into a file and exits; the parent simulates for as
//! long as it likes without holding symbolica, and another lagrangen can
//! derive meanwhile.
//!
//! The child writes `{"error": message}` when it fails, so the parent
//! reports the child's own message (naming the file, the key and the
//! expression) as its error.

use std::path::{Path, PathBuf};

use lagrangen_interp::RuntimeModel;
use serde_json::{Value, json};

/// A new, empty scratch file for a child's answer, created here (never an
/// existing file or link that someone else put in the temporary folder).
fn answer_file(what: &str) -> Result<PathBuf, crate::Error> {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir();
    loop {
        let n = N.fetch_add(1, Ordering::Relaxed);
        let path = dir.join(format!("lagrangen-{what}-{}-{n}.json", std::process::id()));
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(_) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1000 => continue,
            Err(e) => return Err(format!("{}: cannot create a scratch file for the symbolic part: {e}", path.display()).into()),
        }
    }
}

/// Runs `lagrangen ARGS --out FILE` and returns what it wrote.
fn run(args: &[&std::ffi::OsStr], what: &str) -> Result<Value, crate::Error> {
    let file = answer_file(what)?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program to run its symbolic part: {e}"))?;
    let status = std::process::Command::new(exe)
        .args(args)
        .arg("--out")
        .arg(&file)
        .status()
        .map_err(|e| format!("cannot start the symbolic part ({what}): {e}"))?;
    let text = std::fs::read_to_string(&file);
    let _ = std::fs::remove_file(&file);
    let v: Option<Value> = text.ok().and_then(|t| serde_json::from_str(&t).ok());
    match v {
        Some(v) if v.get("error").is_some() => Err(v["error"].as_str().unwrap_or("the symbolic part failed").into()),
        Some(v) if status.success() => Ok(v),
        _ => Err(format!("the symbolic part ({what}) failed ({status}); see the messages above").into()),
    }
}

/// Writes the child's answer: `result`'s value, or `{"error": …}`.
pub fn answer(out: &Path, result: Result<Value, crate::Error>) -> Result<(), crate::Error> {
    let (v, outcome) = match result {
        Ok(v) => (v, Ok(())),
        Err(e) => (json!({ "error": e.to_string() }), Err(e)),
    };
    std::fs::write(out, v.to_string() + "\n").map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    outcome
}

/// The child of [`runtime_model`]: derives `model` and returns the
/// run-time model as JSON (`lagrangen_interp::file`).
pub fn derive_runtime_model(model: &Path) -> Result<Value, crate::Error> {
    let m = lagrangen_derive::Model::load(model).map_err(|e| crate::Error::from(e.to_string()))?;
    let d = lagrangen_derive::derive(&m).map_err(|e| crate::Error::from(e.to_string()))?;
    let rt = RuntimeModel::new(&d)?;
    serde_json::from_str(&rt.to_json()).map_err(|e| crate::Error::from(e.to_string()))
}

/// The run-time model of the mechanism file `model`, derived in a child.
///
/// # Errors
/// The child's error (a bad model file names the file, the key and the
/// expression), or a failure to start it.
pub fn runtime_model(model: &Path) -> Result<RuntimeModel, crate::Error> {
    let v = run(&[std::ffi::OsStr::new("__derive"), model.as_os_str()], "derive")?;
    Ok(RuntimeModel::from_json(&v.to_string())?)
}

/// What the paper job's symbolic part returns.
pub struct PaperSymbolic {
    /// The derivation's contribution to the report.
    pub derivation: lagrangen_paper::DerivationInfo,
    /// The audit by root cause.
    pub audit: lagrangen_paper::AuditSummary,
    /// The run-time model of `--model FILE`, when one was given.
    pub model: Option<RuntimeModel>,
}

/// Runs `__paper-symbolic` for the model file `model` (the built-in model
/// when `None`) with the parameter values `sets` (`NAME=VALUE`, already
/// validated by the parent).
pub fn paper_symbolic(model: Option<&Path>, sets: &[String], quiet: bool) -> Result<PaperSymbolic, crate::Error> {
    use std::ffi::OsStr;
    let mut args: Vec<&OsStr> = vec![OsStr::new("__paper-symbolic")];
    if let Some(m) = model {
        args.extend([OsStr::new("--model"), m.as_os_str()]);
    }
    for s in sets {
        args.extend([OsStr::new("--set"), OsStr::new(s)]);
    }
    if quiet {
        args.push(OsStr::new("--quiet"));
    }
    let v = run(&args, "paper")?;
    let s = |v: &Value| v.as_str().unwrap_or_default().to_string();
    let a = v["a"].as_array().and_then(|rows| {
        let f = |i: usize, j: usize| rows.get(i)?.get(j)?.as_f64();
        Some([[f(0, 0)?, f(0, 1)?], [f(1, 0)?, f(1, 1)?]])
    });
    let derivation = lagrangen_paper::DerivationInfo {
        model: s(&v["model"]),
        latex: s(&v["latex"]),
        a,
        wall: std::time::Duration::from_secs_f64(v["wall_s"].as_f64().unwrap_or(0.0).max(0.0)),
    };
    let audit = crate::paper::audit_summary(&v["audit"]);
    let model = match v.get("runtime_model") {
        Some(m) if !m.is_null() => Some(RuntimeModel::from_json(&m.to_string())?),
        _ => None,
    };
    Ok(PaperSymbolic { derivation, audit, model })
}

/// The child of [`fmu_symbolic`]: derives `model` once for its
/// documentation (`derivation.txt`, `derivation.tex` in `docs`), generates
/// the standalone model crate `crate_name` in `crate_dir` (depending on the
/// runtime by path), and returns the run-time model as JSON.
pub fn derive_for_fmu(model: &Path, crate_dir: &Path, crate_name: &str, docs: &Path, command: &str) -> Result<Value, crate::Error> {
    let m = lagrangen_derive::Model::load(model).map_err(|e| crate::Error::from(e.to_string()))?;
    let d = lagrangen_derive::derive(&m).map_err(|e| crate::Error::from(e.to_string()))?;
    std::fs::create_dir_all(docs).map_err(|e| format!("{}: cannot create the folder: {e}", docs.display()))?;
    for (file, text) in [("derivation.txt", lagrangen_derive::report::text(&d)), ("derivation.tex", lagrangen_derive::report::latex(&d))] {
        let p = docs.join(file);
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
    lagrangen_codegen::Builder::new()
        .model(model)
        .layout(lagrangen_codegen::Layout::Crate { name: crate_name.to_string() })
        .out_dir(crate_dir)
        .command(command)
        .skip_unchanged(false)
        .cargo_directives(false)
        .generate()
        .map_err(|e| crate::Error::from(e.to_string()))?;
    let rt = RuntimeModel::new(&d)?;
    serde_json::from_str(&rt.to_json()).map_err(|e| crate::Error::from(e.to_string()))
}

/// Runs `__fmu-symbolic` (see [`derive_for_fmu`]) and returns the run-time model.
pub fn fmu_symbolic(model: &Path, crate_dir: &Path, crate_name: &str, docs: &Path, command: &str) -> Result<RuntimeModel, crate::Error> {
    use std::ffi::OsStr;
    let v = run(
        &[OsStr::new("__fmu-symbolic"), model.as_os_str(), OsStr::new("--crate"), crate_dir.as_os_str(), OsStr::new("--crate-name"), OsStr::new(crate_name), OsStr::new("--docs"), docs.as_os_str(), OsStr::new("--command"), OsStr::new(command)],
        "fmu",
    )?;
    Ok(RuntimeModel::from_json(&v.to_string())?)
}
