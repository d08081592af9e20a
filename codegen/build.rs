//! The generator fingerprint: a hash of the sources that decide what the
//! generator emits (this crate's `src/`, `runtime/` and `templates/`, and
//! `lagrangen-derive`'s `src/` when it sits beside this crate, as in the
//! workspace). It is written in every generated header, so that the
//! `Builder` can tell an up-to-date output from one made by another
//! generator without deriving, and so that a change of the generator shows
//! in the committed files. A published crate has no sibling `derive/`, and
//! its version alone identifies it.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let dirs = [root.join("src"), root.join("runtime"), root.join("templates"), root.join("../derive/src")];
    let mut all = Vec::new();
    for d in &dirs {
        if d.is_dir() {
            println!("cargo:rerun-if-changed={}", d.display());
            files(d, &mut all);
        }
    }
    let mut keyed: Vec<(String, PathBuf)> = all
        .into_iter()
        .map(|p| (p.strip_prefix(&root).unwrap_or(&p).to_string_lossy().replace('\\', "/"), p))
        .collect();
    keyed.sort();
    // FNV-1a, 64 bits, over (relative path, NUL, content, NUL) of every file.
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for (key, path) in &keyed {
        eat(key.as_bytes());
        eat(&[0]);
        eat(&std::fs::read(path).unwrap_or_default());
        eat(&[0]);
    }
    println!("cargo:rustc-env=LAGRANGEN_GENERATOR_FINGERPRINT={h:016x}");
}
