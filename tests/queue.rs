//! The per-user queue in front of symbolica (derive/src/queue.rs): two
//! lagrangen processes that meet wait for each other instead of crashing.
//!
//! The tests use the real per-user queue: symbolica's allowance is per user,
//! so a private queue could not keep out another lagrangen of the same
//! user. Holding the queue, a test stops the user's other lagrangen runs
//! for a moment, as any lagrangen would; this test binary never runs
//! symbolica itself, and its scenarios run in order, in one test, so that
//! each sees only its own holders and waiters.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use lagrangen_derive::queue;

/// A folder for one test's logs.
fn queue_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("queue").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Holds the user's queue, as another lagrangen would (waiting, if one runs).
fn hold() -> std::fs::File {
    queue::wait_for_lock(&queue::lock_path(), Duration::from_secs(1800)).unwrap()
}

/// `lagrangen derive [model]` with the queue in `dir`, stderr to `dir/<tag>.err`.
fn derive(dir: &Path, tag: &str, model: Option<&str>) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lagrangen"));
    c.arg("derive").current_dir(env!("CARGO_MANIFEST_DIR")).env_remove("LAGRANGEN_QUEUE_DIR").env_remove("SYMBOLICA_LICENSE");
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
fn the_queue_makes_lagrangen_runs_wait_for_each_other() {
    two_derives_started_together_both_succeed_one_after_the_other();
    a_held_queue_is_waited_for_and_then_taken();
    the_wait_ends_in_a_clear_error_at_the_timeout();
}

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
    // One of them waited for the other and named it (both wait when another
    // lagrangen of this user held the queue when they started).
    let waited: Vec<(&str, u32)> = [(ea.as_str(), b.id()), (eb.as_str(), a.id())].into_iter().filter(|(e, _)| e.contains(WAITING)).collect();
    assert!(!waited.is_empty(), "neither waited: they did not meet\nA: {ea}\nB: {eb}");
    // The message names the holder: the other of the two, unless a third
    // lagrangen of this user (a process this test does not control) held
    // the queue when the waiter looked.
    let named = |msg: &str| msg.split("(pid ").nth(1).and_then(|r| r.split(')').next()).and_then(|p| p.parse::<u32>().ok());
    let ours = [a.id(), b.id()];
    assert!(
        waited.iter().any(|(msg, other)| msg.contains(&format!("pid {other}"))) || waited.len() == 2 || waited.iter().all(|(msg, _)| named(msg).is_some_and(|p| !ours.contains(&p))),
        "the waiting message does not name the other process:\nA: {ea}\nB: {eb}"
    );
    for (msg, _) in &waited {
        assert_eq!(msg.matches(WAITING).count(), 1, "the waiting message is printed once: {msg}");
        assert!(msg.contains("SYMBOLICA_LICENSE"), "the message says how a licensed user skips the wait: {msg}");
    }
}

fn a_held_queue_is_waited_for_and_then_taken() {
    let dir = queue_dir("held");
    // This test holds the queue, as another lagrangen would.
    let lock = hold();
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

fn the_wait_ends_in_a_clear_error_at_the_timeout() {
    let _lock = hold();
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen"))
        .arg("derive")
        .env_remove("LAGRANGEN_QUEUE_DIR")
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
        .env_remove("LAGRANGEN_QUEUE_DIR")
        .env("LAGRANGEN_QUEUE_TIMEOUT", "soon")
        .env_remove("SYMBOLICA_LICENSE")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&bad.stderr).contains("LAGRANGEN_QUEUE_TIMEOUT=soon"), "{}", String::from_utf8_lossy(&bad.stderr));
}
