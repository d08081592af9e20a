//! Two crates whose build scripts both call the codegen `Builder`, built in
//! one `cargo build -j 2`: cargo runs their build scripts at the same time,
//! and unlicensed symbolica allows one instance per user. Both must build,
//! one after the other, through the queue (derive/src/queue.rs).
//!
//! The scratch workspace shares this workspace's target folder, so that
//! symbolica and the codegen crate are not built again. To make the two
//! build scripts meet for certain, the test holds the user's queue until
//! both are running, then lets them go: both wait, and both succeed. (The
//! real queue: symbolica's allowance is per user, so a private queue could
//! not keep out another lagrangen of the same user.)

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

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

/// A crate whose build.rs generates `model` into OUT_DIR.
fn scratch_crate(dir: &Path, name: &str, model: &str) {
    let (codegen, runtime) = (root().join("codegen"), root().join("runtime"));
    write(
        &dir.join("Cargo.toml"),
        &format!(
            "[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2024\"\npublish = false\n\n\
             [dependencies]\nlagrangen-runtime = {{ path = {:?} }}\n\n\
             [build-dependencies]\nlagrangen-codegen = {{ path = {:?} }}\n",
            runtime.display().to_string(),
            codegen.display().to_string()
        ),
    );
    std::fs::copy(root().join("models").join(model), dir.join(model)).unwrap();
    write(
        &dir.join("build.rs"),
        &format!(
            "fn main() {{\n    let out = std::env::var(\"OUT_DIR\").unwrap();\n    \
             if let Err(e) = lagrangen_codegen::Builder::new().model({model:?}).out_dir(out).skip_unchanged(false).generate() {{\n        \
             eprintln!(\"error: {{e}}\");\n        std::process::exit(1);\n    }}\n}}\n"
        ),
    );
    write(&dir.join("src/lib.rs"), "include!(concat!(env!(\"OUT_DIR\"), \"/mechanisms.rs\"));\n");
}

/// Pids of the running build scripts of packages named `prefix…` (Linux /proc).
fn build_scripts(prefix: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        let cmd = String::from_utf8_lossy(&cmd);
        if cmd.contains("build-script-build") && cmd.contains(prefix) {
            out.push(pid);
        }
    }
    out
}

#[test]
#[cfg(target_os = "linux")]
fn two_build_scripts_with_builder_build_in_one_cargo_build() {
    let ws = Path::new(env!("CARGO_TARGET_TMPDIR")).join("buildrs-queue");
    let _ = std::fs::remove_dir_all(&ws);
    write(&ws.join("Cargo.toml"), "[workspace]\nresolver = \"3\"\nmembers = [\"queue-demo-a\", \"queue-demo-b\"]\n");
    std::fs::copy(root().join("Cargo.lock"), ws.join("Cargo.lock")).unwrap();
    scratch_crate(&ws.join("queue-demo-a"), "queue-demo-a", "slider_crank.toml");
    scratch_crate(&ws.join("queue-demo-b"), "queue-demo-b", "double_pendulum.toml");
    // Hold the queue, as a running lagrangen would.
    let lock = lagrangen_derive::queue::wait_for_lock(&lagrangen_derive::queue::lock_path(), Duration::from_secs(1800)).unwrap();
    let mut cargo = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "-j", "2", "--offline", "--target-dir"])
        .arg(target_dir())
        .current_dir(&ws)
        .env_remove("LAGRANGEN_QUEUE_DIR")
        .env_remove("SYMBOLICA_LICENSE")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Both build scripts running (and waiting in the queue) at once.
    let t0 = Instant::now();
    while build_scripts("queue-demo-").len() < 2 {
        if cargo.try_wait().unwrap().is_some() {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(900), "the two build scripts never ran together");
        std::thread::sleep(Duration::from_millis(50));
    }
    let together = build_scripts("queue-demo-").len();
    drop(lock);
    let o = cargo.wait_with_output().unwrap();
    assert!(o.status.success(), "cargo build failed:\n{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(together, 2, "the build scripts did not run at the same time");
    // Each generated its model.
    let mut generated = 0;
    for e in std::fs::read_dir(target_dir().join("debug/build")).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with("queue-demo-") && e.path().join("out/mechanisms.rs").is_file() {
            generated += 1;
        }
    }
    assert!(generated >= 2, "expected both crates' generated code in target/debug/build");
}
