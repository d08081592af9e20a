//! The per-user queue in front of symbolica: a wait, not a crash.
//!
//! Unlicensed, symbolica allows one running instance per user; a second
//! process that starts it aborts (exit 134) with a sentence on stdout.
//! Two `lagrangen` commands, a `cargo test` elsewhere, or two build
//! scripts that call the codegen `Builder` in one `cargo build` would meet
//! exactly that. Before symbolica's first use, every lagrangen process
//! therefore takes an exclusive lock on one file per user ([`lock_path`]).
//! If another process holds it, this one says so once on stderr, naming
//! the holder's pid, and waits, up to a timeout ([`timeout`]) that ends in
//! a clear error. The operating system releases the lock when the holder
//! ends, however it ends (a crash too), so a stale lock cannot exist.
//!
//! Symbolica keeps its allowance until the process exits, so the lock is
//! held until then too. Jobs that need symbolica only briefly (the paper
//! job) do their symbolic work in a short-lived child process.
//!
//! - `SYMBOLICA_LICENSE` set (a licensed user): no queue, symbolica allows
//!   several instances.
//! - `LAGRANGEN_QUEUE_TIMEOUT`: the wait in seconds (default 1800).
//! - `LAGRANGEN_QUEUE_DIR`: the folder of the lock file (default: the
//!   system's temporary folder).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Why the queue could not be joined.
#[derive(Debug, thiserror::Error)]
pub enum QueueError {
    /// `LAGRANGEN_QUEUE_TIMEOUT` is not a whole number of seconds.
    #[error("LAGRANGEN_QUEUE_TIMEOUT={value}: expected a whole number of seconds")]
    BadTimeout {
        /// The variable's value.
        value: String,
    },
    /// The lock file could not be opened.
    #[error("{}: cannot open the symbolica queue's lock file: {source}", path.display())]
    Open {
        /// The lock file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The lock could not be taken for another reason than a holder.
    #[error("{}: cannot lock the symbolica queue's lock file: {source}", path.display())]
    Lock {
        /// The lock file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// Another process held the lock for the whole wait.
    #[error(
        "gave up after waiting {} s for another lagrangen ({holder}) that holds symbolica (unlicensed, one instance at a time per user; queue {}). Let it finish, raise LAGRANGEN_QUEUE_TIMEOUT, or set SYMBOLICA_LICENSE if you hold a licence",
        waited.as_secs(),
        path.display()
    )]
    GaveUp {
        /// The lock file.
        path: PathBuf,
        /// How long it waited.
        waited: Duration,
        /// The holder, as `pid N` or `pid unknown`.
        holder: String,
    },
}

/// The lock, held for the rest of the process once taken.
static HELD: Mutex<Option<File>> = Mutex::new(None);

/// The default wait for another lagrangen, seconds.
pub const DEFAULT_TIMEOUT_SECS: u64 = 1800;

/// The lock file: `lagrangen-symbolica-<user>.lock` in `LAGRANGEN_QUEUE_DIR`
/// or the temporary folder.
pub fn lock_path() -> PathBuf {
    let dir = std::env::var_os("LAGRANGEN_QUEUE_DIR").map(PathBuf::from).unwrap_or_else(std::env::temp_dir);
    dir.join(format!("lagrangen-symbolica-{}.lock", user_id()))
}

/// The user, as the lock is per user: the uid on Unix, else `USERNAME`.
fn user_id() -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata("/proc/self") {
            return m.uid().to_string();
        }
    }
    std::env::var("USER").or_else(|_| std::env::var("USERNAME")).unwrap_or_else(|_| "user".into())
}

/// The wait before giving up: `LAGRANGEN_QUEUE_TIMEOUT` seconds, or the default.
pub fn timeout() -> Result<Duration, QueueError> {
    match std::env::var("LAGRANGEN_QUEUE_TIMEOUT") {
        Ok(s) => s.trim().parse::<u64>().map(Duration::from_secs).map_err(|_| QueueError::BadTimeout { value: s }),
        Err(_) => Ok(Duration::from_secs(DEFAULT_TIMEOUT_SECS)),
    }
}

/// True when symbolica runs licensed (a key in `SYMBOLICA_LICENSE`), so
/// that no queue is needed.
pub fn licensed() -> bool {
    std::env::var_os("SYMBOLICA_LICENSE").is_some_and(|v| !v.is_empty())
}

/// Takes this user's symbolica lock for the rest of the process, waiting
/// for another holder if there is one. Idempotent; a no-op when licensed.
pub fn acquire() -> Result<(), QueueError> {
    if licensed() {
        return Ok(());
    }
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    if held.is_some() {
        return Ok(());
    }
    let file = wait_for_lock(&lock_path(), timeout()?)?;
    *held = Some(file);
    Ok(())
}

/// Opens `path` and locks it exclusively, waiting up to `limit`; on success
/// the file holds this process's pid. For [`acquire`], and for tests that
/// hold the queue themselves.
pub fn wait_for_lock(path: &std::path::Path, limit: Duration) -> Result<File, QueueError> {
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|source| QueueError::Open { path: path.to_path_buf(), source })?;
    let start = Instant::now();
    let mut told = false;
    loop {
        match file.try_lock() {
            Ok(()) => break,
            Err(TryLockError::WouldBlock) => {
                if !told {
                    told = true;
                    // The holder writes its pid just after taking the lock: give it a moment.
                    let mut pid = holder_pid(&mut file);
                    for _ in 0..20 {
                        if pid.is_some() {
                            break;
                        }
                        std::thread::sleep(Duration::from_millis(10));
                        pid = holder_pid(&mut file);
                    }
                    let holder = pid.map_or_else(|| "pid unknown".to_string(), |p| format!("pid {p}"));
                    eprintln!(
                        "lagrangen: waiting for another lagrangen ({holder}) to finish: unlicensed symbolica runs one \
                         instance at a time per user. A licensed user sets SYMBOLICA_LICENSE to skip this wait. \
                         (queue: {}; gives up after {} s, LAGRANGEN_QUEUE_TIMEOUT)",
                        path.display(),
                        limit.as_secs()
                    );
                }
                if start.elapsed() >= limit {
                    let holder = holder_pid(&mut file).map_or_else(|| "pid unknown".to_string(), |p| format!("pid {p}"));
                    return Err(QueueError::GaveUp { path: path.to_path_buf(), waited: limit, holder });
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(TryLockError::Error(e)) => {
                return Err(QueueError::Lock { path: path.to_path_buf(), source: e });
            }
        }
    }
    // Ours now: record our pid for whoever waits next.
    let pid = std::process::id().to_string();
    let _ = file.set_len(0).and_then(|()| file.seek(SeekFrom::Start(0)).map(|_| ())).and_then(|()| file.write_all(pid.as_bytes()));
    Ok(file)
}

/// The pid that the holder wrote into the lock file, if readable.
fn holder_pid(file: &mut File) -> Option<u32> {
    let mut s = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.read_to_string(&mut s).ok()?;
    s.trim().parse().ok()
}
