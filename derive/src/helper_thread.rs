//! A helper thread kept for the process and lent by turns: the derivation
//! shares its rows with one (`calculus::Ctx::rows`), and code
//! generation prints sections on another (`lagrangen_codegen::schedule`).
//!
//! Kept rather than spawned per call, because a new thread took 0.05 to
//! over 1 ms to start, and began with a cold heap: for the smallest models
//! that was more than the second thread could save.

use std::sync::{Mutex, MutexGuard, OnceLock, TryLockError};

/// One named helper thread (a one-thread rayon pool), started on the first
/// [`HelperThread::take`].
pub struct HelperThread {
    name: &'static str,
    stack_bytes: usize,
    pool: OnceLock<Option<rayon_core::ThreadPool>>,
    in_use: Mutex<()>,
}

impl HelperThread {
    /// A thread named `name` with a stack of `stack_bytes` (virtual memory:
    /// only the pages used are committed), not started yet.
    pub const fn new(name: &'static str, stack_bytes: usize) -> HelperThread {
        HelperThread { name, stack_bytes, pool: OnceLock::new(), in_use: Mutex::new(()) }
    }

    /// The thread, and a guard that keeps it for the caller until dropped.
    /// None on a host with one core, if the thread cannot start, or while
    /// another caller holds it: a caller goes on without it rather than
    /// wait. A caller that panicked while holding it does not keep it from
    /// the next.
    pub fn take(&self) -> Option<(&rayon_core::ThreadPool, MutexGuard<'_, ()>)> {
        let pool = self
            .pool
            .get_or_init(|| {
                let two = std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2);
                two.then(|| {
                    let name = self.name;
                    rayon_core::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .stack_size(self.stack_bytes)
                        .thread_name(move |_| name.into())
                        .build()
                        .ok()
                })
                .flatten()
            })
            .as_ref()?;
        let guard = match self.in_use.try_lock() {
            Ok(g) => g,
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => return None,
        };
        Some((pool, guard))
    }
}
