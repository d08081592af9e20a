//! The crates are layered: each depends only on the crates below it, so
//! imports point one way (derive/tests/layers.rs does the same for derive's
//! modules). `cargo metadata` gives the graph; this test fails on a
//! dependency between our crates that the table below does not allow, and
//! on a crate missing from it.
//!
//! Two rules matter most: the runtime and the IR depend on nothing of
//! ours, so that generated code, FMUs and run-time models never reach the
//! derivation (or symbolica); and the run-time model does not depend on
//! the code generator, nor on its token crates (proc-macro2, quote, syn)
//! or its templates (askama) other than inside the procedural macros that
//! its dependencies use at compile time (serde's derive).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Our crates and the ones each may depend on (normal and build
/// dependencies; dev-dependencies are the tests' business).
const ALLOWED: &[(&str, &[&str])] = &[
    ("lagrangen-runtime", &[]),
    ("lagrangen-ir", &[]),
    ("lagrangen-syntax", &[]),
    ("lagrangen-derive", &["lagrangen-runtime", "lagrangen-ir", "lagrangen-syntax"]),
    ("lagrangen-codegen", &["lagrangen-derive", "lagrangen-ir", "lagrangen-runtime"]),
    ("lagrangen-generated", &["lagrangen-runtime"]),
    ("lagrangen-interp", &["lagrangen-derive", "lagrangen-ir", "lagrangen-runtime"]),
    ("lagrangen-numerics", &["lagrangen-syntax"]),
    // The FMI layer: compiled into FMU binaries, so it reaches no symbolica.
    ("lagrangen-fmi", &["lagrangen-runtime", "lagrangen-numerics"]),
    // The animation reads a mechanism's drawing through the trait.
    ("lagrangen-plot", &["lagrangen-runtime"]),
    ("lagrangen-report", &[]),
    ("lagrangen-study", &["lagrangen-numerics", "lagrangen-plot", "lagrangen-report", "lagrangen-runtime"]),
    ("lagrangen-paper", &["lagrangen-numerics", "lagrangen-plot", "lagrangen-report", "lagrangen-runtime"]),
    ("lagrangen-audit", &["lagrangen-derive", "lagrangen-ir", "lagrangen-numerics", "lagrangen-runtime", "lagrangen-syntax"]),
    ("lagrangen-bench", &["lagrangen-derive", "lagrangen-codegen", "lagrangen-paper", "lagrangen-generated", "lagrangen-runtime"]),
    ("lagrangen-buildrs-demo", &["lagrangen-runtime", "lagrangen-codegen"]),
    (
        "lagrangen",
        &[
            "lagrangen-runtime", "lagrangen-ir", "lagrangen-derive", "lagrangen-codegen", "lagrangen-generated", "lagrangen-interp",
            "lagrangen-numerics", "lagrangen-plot", "lagrangen-report", "lagrangen-study", "lagrangen-paper", "lagrangen-audit", "lagrangen-bench",
            "lagrangen-fmi",
        ],
    ),
];

/// Crates that the run-time model must not reach, directly or not.
const NOT_UNDER_INTERP: &[&str] = &["lagrangen-codegen", "proc-macro2", "quote", "syn", "askama"];

struct Graph {
    /// Package id → name.
    names: BTreeMap<String, String>,
    /// The ids of procedural-macro packages (compile-time code).
    proc_macros: BTreeSet<String>,
    /// Package id → ids of its normal and build dependencies.
    deps: BTreeMap<String, Vec<String>>,
    members: Vec<String>,
}

fn graph() -> Graph {
    let o = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["metadata", "--format-version", "1", "--locked", "--manifest-path"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let packages = v["packages"].as_array().unwrap();
    let names = packages.iter().map(|p| (p["id"].as_str().unwrap().to_string(), p["name"].as_str().unwrap().to_string())).collect();
    let proc_macros = packages
        .iter()
        .filter(|p| p["targets"].as_array().unwrap().iter().any(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "proc-macro")))
        .map(|p| p["id"].as_str().unwrap().to_string())
        .collect();
    let mut deps = BTreeMap::new();
    for n in v["resolve"]["nodes"].as_array().unwrap() {
        let list = n["deps"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].as_str() != Some("dev")))
            .map(|d| d["pkg"].as_str().unwrap().to_string())
            .collect();
        deps.insert(n["id"].as_str().unwrap().to_string(), list);
    }
    let members = v["workspace_members"].as_array().unwrap().iter().map(|m| m.as_str().unwrap().to_string()).collect();
    Graph { names, proc_macros, deps, members }
}

#[test]
fn each_crate_depends_only_on_the_crates_below_it() {
    let g = graph();
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED.iter().copied().collect();
    let ours: BTreeSet<&str> = g.members.iter().map(|m| g.names[m].as_str()).collect();
    for name in &ours {
        assert!(allowed.contains_key(name), "crate `{name}` is missing from the layering table in tests/layers.rs (and from ARCHITECTURE.md?)");
    }
    for m in &g.members {
        let name = g.names[m].as_str();
        for d in &g.deps[m] {
            let dep = g.names[d].as_str();
            if ours.contains(dep) {
                assert!(allowed[name].contains(&dep), "`{name}` depends on `{dep}`, which the layers do not allow");
            }
        }
    }
}

#[test]
fn the_runtime_model_reaches_neither_the_code_generator_nor_its_token_crates() {
    let g = graph();
    let interp = g.members.iter().find(|m| g.names[*m] == "lagrangen-interp").expect("lagrangen-interp is a member");
    let mut seen = BTreeSet::new();
    let mut stack = vec![interp.clone()];
    while let Some(id) = stack.pop() {
        // A procedural macro runs in the compiler; what it uses is not linked.
        if !g.proc_macros.contains(&id) && seen.insert(id.clone()) {
            stack.extend(g.deps[&id].iter().cloned());
        }
    }
    let reached: BTreeSet<&str> = seen.iter().map(|id| g.names[id].as_str()).collect();
    for bad in NOT_UNDER_INTERP {
        assert!(!reached.contains(bad), "lagrangen-interp reaches `{bad}`");
    }
    // And the base crates reach nothing of ours.
    for base in ["lagrangen-runtime", "lagrangen-ir"] {
        let id = g.members.iter().find(|m| g.names[*m] == base).unwrap();
        let ours: Vec<&str> = g.deps[id].iter().map(|d| g.names[d].as_str()).filter(|n| n.starts_with("lagrangen")).collect();
        assert!(ours.is_empty(), "{base} depends on {ours:?}");
    }
}
