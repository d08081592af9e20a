//! The per-user queue in front of symbolica (derive/src/queue.rs): two
//! lagrangen processes that meet wait for each other instead of crashing.
//!
//! Each test uses a private queue folder (`LAGRANGEN_QUEUE_DIR`), so that
//! it can hold the lock itself without stopping other symbolica users on
//! the machine; this test binary never runs symbolica itself.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use lagrangen_derive::queue;

fn queue_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("queue").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `lagrangen derive [model]` with the queue in `dir`, stderr to `dir/<tag>.err`.
fn derive(dir: &Path, tag: &str, model: Option<&str>) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lagrangen"));
    c.arg("derive").current_dir(env!("CARGO_MANIFEST_DIR")).env("LAGRANGEN_QUEUE_DIR", dir).env_remove("SYMBOLICA_LICENSE");
    if let Some(m) = model {
        c.arg(m);
    }
    c.stdout(std::fs::File::create(dir.join(format!("{tag}.out"))).unwrap());
    c.stderr(std::fs::File::create(dir.join(format!("{tag}.err"))).unwrap());
    c.stdin(Stdio::null());
    c.spawn().expect("runs the binary")
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_default()
}

fn wait_for(dir: &Path, file: &str, text: &str, child: &mut Child) {
    let t0 = Instant::now();
    while !read(dir, file).contains(text) {
        assert!(child.try_wait().unwrap().is_none(), "{file}: ended without `{text}`:\n{}", read(dir, file));
        assert!(t0.elapsed() < Duration::from_secs(120), "{file}: no `{text}` after 120 s:\n{}", read(dir, file));
        std::thread::sleep(Duration::from_millis(20));
    }
}

const WAITING: &str = "waiting for another lagrangen";

#[test]
fn two_derives_started_together_both_succeed_one_after_the_other() {
    let dir = queue_dir("together");
    // A model that takes long enough to derive that the two overlap.
    let model = "models/pendulum_cart_6.toml";
    let mut a = derive(&dir, "a", Some(model));
    let mut b = derive(&dir, "b", Some(model));
    let (sa, sb) = (a.wait().unwrap(), b.wait().unwrap());
    let (ea, eb) = (read(&dir, "a.err"), read(&dir, "b.err"));
    assert!(sa.success() && sb.success(), "exits {sa:?} {sb:?}\nA: {ea}\nB: {eb}");
    for tag in ["a", "b"] {
        assert!(read(&dir, &format!("{tag}.out")).contains("M[0][0]"), "{tag} printed no equations");
    }
    // Exactly one of them waited for the other, and named it.
    let waited: Vec<(&str, u32)> = [(ea.as_str(), b.id()), (eb.as_str(), a.id())].into_iter().filter(|(e, _)| e.contains(WAITING)).collect();
    assert_eq!(waited.len(), 1, "expected exactly one to wait:\nA: {ea}\nB: {eb}");
    let (msg, other) = waited[0];
    assert!(msg.contains(&format!("pid {other}")), "the waiting message does not name the other process ({other}): {msg}");
    assert_eq!(msg.matches(WAITING).count(), 1, "the waiting message is printed once: {msg}");
    assert!(msg.contains("SYMBOLICA_LICENSE"), "the message says how a licensed user skips the wait: {msg}");
}

#[test]
fn a_held_queue_is_waited_for_and_then_taken() {
    let dir = queue_dir("held");
    // This test holds the queue, as another lagrangen would.
    let lock = queue::wait_for_lock(&dir.join(queue::lock_path().file_name().unwrap()), Duration::from_secs(5)).unwrap();
    let mut a = derive(&dir, "a", None);
    let mut b = derive(&dir, "b", None);
    wait_for(&dir, "a.err", WAITING, &mut a);
    wait_for(&dir, "b.err", WAITING, &mut b);
    let me = format!("pid {}", std::process::id());
    assert!(read(&dir, "a.err").contains(&me), "{}", read(&dir, "a.err"));
    drop(lock);
    let (sa, sb) = (a.wait().unwrap(), b.wait().unwrap());
    assert!(sa.success() && sb.success(), "A: {}\nB: {}", read(&dir, "a.err"), read(&dir, "b.err"));
}

#[test]
fn the_wait_ends_in_a_clear_error_at_the_timeout() {
    let dir = queue_dir("timeout");
    let _lock = queue::wait_for_lock(&dir.join(queue::lock_path().file_name().unwrap()), Duration::from_secs(5)).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen"))
        .arg("derive")
        .env("LAGRANGEN_QUEUE_DIR", &dir)
        .env("LAGRANGEN_QUEUE_TIMEOUT", "1")
        .env_remove("SYMBOLICA_LICENSE")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("gave up after waiting 1 s"), "{err}");
    assert!(err.contains(&format!("pid {}", std::process::id())), "{err}");
    // Nothing from symbolica: it never started.
    assert!(!String::from_utf8_lossy(&o.stdout).contains("Symbolica"), "symbolica started: {}", String::from_utf8_lossy(&o.stdout));
    let bad = Command::new(env!("CARGO_BIN_EXE_lagrangen"))
        .arg("derive")
        .env("LAGRANGEN_QUEUE_DIR", &dir)
        .env("LAGRANGEN_QUEUE_TIMEOUT", "soon")
        .env_remove("SYMBOLICA_LICENSE")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&bad.stderr).contains("LAGRANGEN_QUEUE_TIMEOUT=soon"), "{}", String::from_utf8_lossy(&bad.stderr));
}
