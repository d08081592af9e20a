//! `lagrangen controller`: an LQR for a controller board, as a standalone
//! `no_std` crate that includes the model's generated crate.
//!
//! The straight line: derive (in a child, which holds symbolica) → the
//! model's generated crate in `DIR/model` → the LQR design at the
//! equilibrium on the run-time model of the same derivation (the gains,
//! computed here, become constants) → `DIR/Cargo.toml`, `DIR/src/lib.rs`
//! ([`lagrangen_codegen::controller`]) and `DIR/controller.json` (the
//! design, for tools). The crate is written only into a folder that is
//! new, empty, or one this command wrote (`.lagrangen-output`).

use std::path::{Path, PathBuf};

use lagrangen_codegen::controller::{Convention, ControllerSpec};
use lagrangen_interp::RuntimeModel;
use lagrangen_numerics::riccati;
use lagrangen_runtime::{Kind, Mechanism, Parameters};
use lagrangen_study::lqr;
use nalgebra::DMatrix;

use crate::{child, flags};

/// How the gains' output reaches the inputs (`--convention`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConventionArg {
    /// u = −K·(x − x_ref) in the inputs' own units.
    Input,
    /// U = −K·(x − x_ref) is an acceleration of every coordinate and the
    /// inputs are M(q)·U (the paper's B = [0, 1]ᵀ).
    Acceleration,
}

/// The control law (`--law`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LawArg {
    /// u = −K·(x − x_ref).
    Lqr,
    /// The inverse dynamics along the reference plus the LQR feedback.
    Feedforward,
}

/// What `lagrangen controller` was asked for.
pub struct Options<'a> {
    pub model: &'a Path,
    pub at: &'a str,
    pub inputs: &'a [String],
    pub q: &'a [f64],
    pub r: &'a [f64],
    pub sets: &'a [String],
    pub limits: &'a [String],
    pub convention: ConventionArg,
    pub law: LawArg,
    pub crate_dir: &'a Path,
    pub crate_name: Option<&'a str>,
}

/// The lagrangen source tree this program was built from.
fn source_tree() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `--limit NAME=MIN:MAX` for each controlled input (in their order).
fn limits(rt: &RuntimeModel, controlled: &[usize], given: &[String]) -> Result<Vec<Option<(f64, f64)>>, crate::Error> {
    let mut out = vec![None; controlled.len()];
    for s in given {
        let (name, range) = flags::name_value("--limit", s)?;
        let Some(i) = rt.index_of(Kind::Input, name) else {
            return Err(format!("--limit {s}: `{name}` is not an input of `{}`", rt.name()).into());
        };
        let Some(j) = controlled.iter().position(|&c| c == i) else {
            return Err(format!("--limit {s}: `{name}` is not a controlled input (see --inputs)").into());
        };
        let Some((lo, hi)) = range.split_once(':') else {
            return Err(format!("--limit {s}: write the range as MIN:MAX, e.g. {name}=-5:5").into());
        };
        let (lo, hi) = (flags::number("--limit", s, lo)?, flags::number("--limit", s, hi)?);
        // Written so that NaN fails it too.
        if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            return Err(format!("--limit {s}: MIN must be below MAX").into());
        }
        out[j] = Some((lo, hi));
    }
    Ok(out)
}

/// The design in the acceleration convention: A of the model at x*, B =
/// [0; I], after checking that the controlled inputs are one generalized
/// force per coordinate (B_q = M·∂q̈/∂u = I at x*).
fn acceleration_design(rt: &RuntimeModel, p: &<RuntimeModel as Mechanism>::Params, at: &str, controlled: &[usize], q: DMatrix<f64>, r: DMatrix<f64>) -> Result<lqr::Design, crate::Error> {
    let (n, nx) = (rt.nq(), rt.nx());
    let base = lqr::design(rt, p, at, controlled, q.clone(), r.clone()).map_err(|e| format!("--at {at}: {e}"))?;
    generalized_forces(rt, p, at, &base.x_eq, controlled, "--convention acceleration")?;
    let a = base.a.clone();
    let bacc = DMatrix::from_fn(nx, n, |i, j| if i == n + j { 1.0 } else { 0.0 });
    let rank = riccati::controllability_rank(&a, &bacc, 1e-9);
    let l = riccati::care(&a, &bacc, &q, &r).map_err(|e| format!("--at {at}: no LQR on B = [0; I]: {e} (controllability rank {rank} of {nx})"))?;
    Ok(lqr::Design { b: bacc, controllability_rank: rank, lqr: l, ..base })
}

/// The command as it would be typed again, every flag spelled out.
fn command_line(o: &Options) -> String {
    let mut c = format!("lagrangen controller {} --at {}", o.model.display(), o.at);
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(",");
    if !o.inputs.is_empty() {
        c += &format!(" --inputs {}", o.inputs.join(","));
    }
    if !o.q.is_empty() {
        c += &format!(" --q {}", list(o.q));
    }
    if !o.r.is_empty() {
        c += &format!(" --r {}", list(o.r));
    }
    for s in o.sets {
        c += &format!(" --set {s}");
    }
    for l in o.limits {
        c += &format!(" --limit {l}");
    }
    c += &format!(" --convention {} --law {} --crate {}", format!("{:?}", o.convention).to_lowercase(), format!("{:?}", o.law).to_lowercase(), o.crate_dir.display());
    if let Some(n) = o.crate_name {
        c += &format!(" --crate-name {n}");
    }
    c
}

/// Checks that the controlled inputs are one generalized force per
/// coordinate, in coordinate order: B_q = M·∂q̈/∂u = I at x* (what the
/// acceleration convention and the feedforward assume); `flag` names the
/// option that needs it.
fn generalized_forces(rt: &RuntimeModel, p: &<RuntimeModel as Mechanism>::Params, at: &str, x_eq: &[f64], controlled: &[usize], flag: &str) -> Result<(), crate::Error> {
    let (n, nx, nu) = (rt.nq(), rt.nx(), rt.nu());
    if controlled.len() != n {
        return Err(format!("{flag}: the controlled inputs must be one generalized force per coordinate ({n}), found {}", controlled.len()).into());
    }
    let mut m = vec![0.0; n * n];
    rt.mass_matrix(&x_eq[..n], p, &mut m);
    let (mut a, mut b) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
    rt.linearize(at, p, &mut a, &mut b).map_err(|_| format!("--at {at}: no such equilibrium"))?;
    for i in 0..n {
        for (j, &c) in controlled.iter().enumerate() {
            let bq: f64 = (0..n).map(|k| m[i * n + k] * b[(n + k) * nu + c]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            if (bq - want).abs() > 1e-9 {
                return Err(format!("{flag}: input `{}` is not the generalized force of coordinate {} (B_q[{i}][{j}] = {bq:.6e})", rt.variable(Kind::Input, c).map_or("?", |v| v.name), i + 1).into());
            }
        }
    }
    Ok(())
}

/// `lagrangen controller`.
pub fn run(o: &Options) -> Result<(), crate::Error> {
    let text = std::fs::read(o.model).map_err(|e| format!("{}: cannot read: {e}", o.model.display()))?;
    let utf8 = String::from_utf8_lossy(&text);
    let name = lagrangen_derive::Model::declared_name(&utf8, o.model).unwrap_or_else(|| "model".into());
    if let Some(why) = lagrangen_derive::ident::check_identifier(&name) {
        return Err(format!("{}: key `name`: {why}", o.model.display()).into());
    }
    let package = match o.crate_name {
        Some(n) if n.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') => n.to_string(),
        Some(n) => return Err(format!("--crate-name {n}: a package name is letters, digits, `-` and `_`, starting with a letter").into()),
        None => format!("{}-controller", name.replace('_', "-")),
    };
    // Every flag is checked on the run-time model before anything is written.
    let rt = child::runtime_model(o.model)?;
    let mut p = rt.default_params();
    flags::apply_sets(&mut p, o.sets)?;
    p.validate().map_err(|e| format!("{}: the parameter values are refused: {e}", o.model.display()))?;
    let controlled = crate::lqr::controlled_inputs(&rt, o.inputs)?;
    let nx = rt.nx();
    let q = crate::lqr::diag("--q", o.q, nx, "one per state")?;
    let r = crate::lqr::diag("--r", o.r, controlled.len(), "one per controlled input")?;
    if r.diagonal().iter().any(|x| *x <= 0.0) {
        return Err("--r: the input weights must be positive".into());
    }
    let limits = limits(&rt, &controlled, o.limits)?;
    let design = match o.convention {
        ConventionArg::Input => lqr::design(&rt, &p, o.at, &controlled, q, r).map_err(|e| format!("--at {}: {e}", o.at))?,
        ConventionArg::Acceleration => acceleration_design(&rt, &p, o.at, &controlled, q, r)?,
    };
    if o.law == LawArg::Feedforward {
        generalized_forces(&rt, &p, o.at, &design.x_eq, &controlled, "--law feedforward")?;
    }
    crate::out_dir::claim(o.crate_dir)?;
    let command = command_line(o);
    let model_pkg = format!("{package}-model");
    child::fmu_symbolic(o.model, &o.crate_dir.join("model"), &model_pkg, &o.crate_dir.join("doc"), &command)?;
    let names = |k: Kind| (0..rt.count(k)).filter_map(|i| rt.variable(k, i)).map(|v| v.name.to_string()).collect::<Vec<_>>();
    let k = &design.lqr.k;
    let spec = ControllerSpec {
        model: name.clone(),
        model_package: model_pkg,
        command: command.clone(),
        at: o.at.to_string(),
        states: names(Kind::State),
        inputs: names(Kind::Input),
        controlled: controlled.clone(),
        k: (0..k.nrows()).map(|i| (0..k.ncols()).map(|c| k[(i, c)]).collect()).collect(),
        x_eq: design.x_eq.clone(),
        convention: match o.convention {
            ConventionArg::Input => Convention::Input,
            ConventionArg::Acceleration => Convention::Acceleration,
        },
        limits: limits.clone(),
        design_params: names(Kind::Parameter).into_iter().filter_map(|n| p.get(&n).map(|v| (n, v))).collect(),
        poles: design.lqr.closed_loop_poles.iter().map(|c| (c.re, c.im)).collect(),
        runtime_path: source_tree().join("runtime").to_string_lossy().replace('\\', "/"),
        feedforward: o.law == LawArg::Feedforward,
    };
    let write = |rel: &str, text: &str| -> Result<(), crate::Error> {
        let path = o.crate_dir.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
        }
        if std::fs::read_to_string(&path).is_ok_and(|t| t == text) {
            return Ok(());
        }
        std::fs::write(&path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()).into())
    };
    write("Cargo.toml", &lagrangen_codegen::controller::cargo_toml(&package, &spec))?;
    write("src/lib.rs", &lagrangen_codegen::controller::lib_rs(&spec))?;
    let json = serde_json::json!({
        "model": name,
        "at": o.at,
        "convention": format!("{:?}", o.convention).to_lowercase(),
        "law": format!("{:?}", o.law).to_lowercase(),
        "states": spec.states,
        "controlled_inputs": controlled.iter().map(|&i| spec.inputs[i].clone()).collect::<Vec<_>>(),
        "k": spec.k,
        "x_eq": spec.x_eq,
        "limits": limits.iter().map(|l| l.map(|(a, b)| [a, b])).collect::<Vec<_>>(),
        "closed_loop_poles": spec.poles,
        "design_params": spec.design_params.iter().map(|(n, v)| serde_json::json!([n, v])).collect::<Vec<_>>(),
    });
    write("controller.json", &(serde_json::to_string_pretty(&json).map_err(|e| crate::Error::from(e.to_string()))? + "\n"))?;
    eprintln!("wrote the controller crate `{package}` in {} (the model's crate in model/, the design in controller.json)", o.crate_dir.display());
    let row: Vec<String> = spec.k.iter().map(|r| format!("[{}]", r.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", "))).collect();
    eprintln!("K = [{}]", row.join(", "));
    Ok(())
}
