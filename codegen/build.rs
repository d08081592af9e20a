//! The generator's build id: a hash of the sources that decide what the
//! generator emits (this crate's `src/` and `templates/`, and, when they
//! sit beside this crate as in the workspace, `lagrangen-derive`'s and
//! `lagrangen-ir`'s `src/`). It is a cache key only: the `Builder` writes
//! it into a build script's `OUT_DIR` (`mechanisms.rs`) to know the
//! modules there as its own, and never into a committed file, whose
//! headers name the version alone, so that a change of the generator's
//! source that leaves its output alone changes no generated file.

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
    let dirs = [root.join("src"), root.join("templates"), root.join("../derive/src"), root.join("../ir/src")];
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
    println!("cargo:rustc-env=LAGRANGEN_GENERATOR_BUILD={h:016x}");
}
