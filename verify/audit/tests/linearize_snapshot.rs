//! Throwaway: writes the linearizations that lagrangen-derive gives for every
//! model file and for slider-crank variants (or their errors) into
//! `$LINEARIZE_SNAPSHOT_DIR`, to diff before and after a refactoring of
//! derive/src/linearize.rs.

use std::path::{Path, PathBuf};

use lagrangen_derive::{Model, derive};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

#[test]
#[ignore]
fn linearize_snapshot() {
    let dir = PathBuf::from(std::env::var("LINEARIZE_SNAPSHOT_DIR").unwrap_or_else(|_| "/tmp/h2-linearize-snapshot".into()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut cases: Vec<(String, String)> = Vec::new();
    let mut names: Vec<String> = std::fs::read_dir(models()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".toml")).collect();
    names.sort();
    for n in &names {
        if std::env::var("LINEARIZE_SKIP").is_ok_and(|s| s.split(',').any(|x| x == n)) {
            continue;
        }
        cases.push((n.clone(), std::fs::read_to_string(models().join(n)).unwrap()));
    }
    let base = std::fs::read_to_string(models().join("slider_crank.toml")).unwrap();
    for (label, q) in [
        ("not_equilibrium", "[\"-pi/4\"]"),
        ("far_not_equilibrium", "[\"-pi/2 + 1/10 - 2*pi*10^12\"]"),
        ("near_not_equilibrium", "[\"-pi/2 + 1/1000000\"]"),
        ("far_equilibrium", "[\"-pi/2 - 2*pi*10^12\"]"),
        ("top", "[\"pi/2\"]"),
    ] {
        assert!(base.contains("q = [\"-pi/2\"]"));
        cases.push((format!("slider_crank_{label}"), base.replacen("q = [\"-pi/2\"]", &format!("q = {q}"), 1)));
    }
    let no_damping = base.replacen("value = 0.001", "value = 0.0", 1);
    cases.push(("slider_crank_no_damping".into(), no_damping));
    for (name, text) in cases {
        eprintln!("linearize {name}");
        let out = match Model::from_str(&text, Path::new("snapshot/model.toml")).and_then(|m| derive(&m)) {
            Ok(d) => format!("{:#?}\n", d.linearizations),
            Err(e) => format!("error {:?} at {}: {e}\n", e.kind, e.key),
        };
        std::fs::write(dir.join(format!("{name}.txt")), out).unwrap();
    }
}
