//! The committed generated code depends on what the generator emits, not on
//! its source text: a scratch copy of lagrangen-codegen with comments
//! changed (a different build id, so the change reached the compiler)
//! regenerates every model byte for byte as `generated/src/` holds it.
//!
//! The copy is built as the build-dependency of a scratch crate whose
//! build script runs the copy's `Builder`, in a scratch workspace that
//! shares this workspace's target folder and lock file, like
//! tests/buildrs_queue.rs: symbolica and lagrangen-derive are not built
//! again, only the copy.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The target folder of this build (the parent of `CARGO_TARGET_TMPDIR`),
/// wherever `CARGO_TARGET_DIR` put it.
fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).parent().expect("CARGO_TARGET_TMPDIR is <target>/tmp").to_path_buf()
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// Copies the files of `from` into `to`, recursively.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_tree(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// The files under `dir`, as paths relative to it, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_comment_only_change_in_the_generator_changes_no_generated_file() {
    let ws = Path::new(env!("CARGO_TARGET_TMPDIR")).join("comment-only-change");
    let _ = std::fs::remove_dir_all(&ws);
    let copy = ws.join("codegen-copy");
    for part in ["src", "templates"] {
        copy_tree(&root().join("codegen").join(part), &copy.join(part));
    }
    std::fs::copy(root().join("codegen/build.rs"), copy.join("build.rs")).unwrap();
    // Its path dependencies (`path = "../derive"`, …) made absolute.
    let manifest = std::fs::read_to_string(root().join("codegen/Cargo.toml")).unwrap();
    let manifest: String = manifest
        .split("path = \"../")
        .enumerate()
        .map(|(i, part)| if i == 0 { part.to_string() } else { format!("path = \"{}/{part}", root().display()) })
        .collect();
    assert!(!manifest.contains("\"../"), "{manifest}");
    write(&copy.join("Cargo.toml"), &manifest);
    // The change: comments and doc comments only, in several files.
    for (file, note) in [("src/dag.rs", "// A comment that the generated code must not see.\n"), ("src/module.rs", "/// A doc comment that the generated code must not see.\nconst _NOTE: () = ();\n")] {
        let p = copy.join(file);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, format!("{text}\n{note}")).unwrap();
    }
    let lib = copy.join("src/lib.rs");
    let text = std::fs::read_to_string(&lib).unwrap().replacen("//! # lagrangen-codegen", "//! # lagrangen-codegen (a scratch copy, comments changed)", 1);
    std::fs::write(&lib, text).unwrap();

    // A crate whose build script regenerates generated/src from models/
    // with the copy, as `lagrangen gen` does, into out/src.
    let out = ws.join("out/src");
    let probe = ws.join("probe");
    write(
        &probe.join("Cargo.toml"),
        "[package]\nname = \"comment-probe\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n[build-dependencies]\nlagrangen-codegen = { path = \"../codegen-copy\" }\n",
    );
    write(
        &probe.join("build.rs"),
        &format!(
            "fn main() {{\n    \
             let b = lagrangen_codegen::Builder::new().models_in({models:?}).unwrap()\n        \
             .layout(lagrangen_codegen::Layout::CrateSrc).out_dir({out:?})\n        \
             .command(\"lagrangen gen --models models --out generated/src\").skip_unchanged(false).cargo_directives(false);\n    \
             if let Err(e) = b.generate() {{\n        eprintln!(\"error: {{e}}\");\n        std::process::exit(1);\n    }}\n    \
             std::fs::write({id:?}, lagrangen_codegen::BUILD_ID).unwrap();\n}}\n",
            models = root().join("models").display().to_string(),
            out = out.display().to_string(),
            id = ws.join("out/build-id").display().to_string(),
        ),
    );
    write(&probe.join("src/lib.rs"), "");
    write(
        &ws.join("Cargo.toml"),
        "[workspace]\nresolver = \"3\"\nmembers = [\"probe\", \"codegen-copy\"]\n\n[workspace.package]\nedition = \"2024\"\nrust-version = \"1.95\"\nversion = \"0.1.0\"\nlicense = \"MIT OR Apache-2.0\"\n",
    );
    std::fs::copy(root().join("Cargo.lock"), ws.join("Cargo.lock")).unwrap();
    let o = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "--offline", "-p", "comment-probe", "--target-dir"])
        .arg(target_dir())
        .current_dir(&ws)
        .env_remove("LAGRANGEN_QUEUE_DIR")
        .output()
        .unwrap();
    assert!(o.status.success(), "building the scratch copy failed:\n{}", String::from_utf8_lossy(&o.stderr));

    // The copy is another build of the generator ...
    let id = std::fs::read_to_string(ws.join("out/build-id")).unwrap();
    assert_ne!(id, lagrangen_codegen::BUILD_ID, "the scratch copy's comments did not reach its build");
    // ... and its output is the committed code, byte for byte.
    let committed = root().join("generated/src");
    assert_eq!(files(&out), files(&committed), "the copy generated other files");
    for f in files(&committed) {
        let (a, b) = (std::fs::read_to_string(committed.join(&f)).unwrap(), std::fs::read_to_string(out.join(&f)).unwrap());
        assert!(a == b, "{} differs after a comment-only change of the generator:\n{}", f.display(), lagrangen_codegen::short_diff(&a, &b));
    }
}
