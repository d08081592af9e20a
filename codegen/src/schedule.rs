//! The parallel strategy of file → code: the same module as
//! [`crate::module::module_lines`], byte for byte, built on two threads.
//!
//! The straight line is derive → lower → emit, one section after another
//! ([`crate::module::module_lines`]). This strategy runs beside it without
//! changing it: the sections of [`Section::ALL`] are taken in [`priority`]
//! order by two threads at once (the caller's and a long-lived helper),
//! each building and printing whole sections, so that only lines cross
//! threads (token streams stay where they were made); and, fed by
//! `lagrangen_derive::derive_beside`, it starts printing on the caller's
//! thread while the symbolica thread still computes the linearizations
//! ([`Partial`]), which only [`Section::Linearizations`] reads; the
//! second thread joins the moment the linearization ends.
//!
//! The wall time is that of the busier thread; the instructions executed
//! are about those of one thread.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use lagrangen_derive::{Derivation, Linearization};
use lagrangen_derive::helper_thread::HelperThread;

use crate::module::{Section, join, print_linearizations, print_section};
use crate::state_space::{Carried, Shared};

/// The order in which the threads take sections: first `rhs_and_jacobians`,
/// the costliest, whose thread also lowers the dynamics' DAG; meanwhile the
/// other thread takes the sections that do not need that DAG, the
/// linearizations first; then the other three dynamics functions, and the
/// one that waits for another ([`Section::waits_for`]: `jacobian_x` as a
/// call of `rhs_and_jacobians`) last. So neither thread waits while the
/// other has work it could share.
fn priority(d: &Derivation) -> Vec<Section> {
    use Section::*;
    let mut order = vec![RhsAndJacobians, Linearizations, MassAndEnergy, InverseDynamics, Model, Params, SizesAndNames, Outputs, Drawing, Definitions, Requirements, Imports];
    if JacobianX.waits_for(d).is_some() {
        order.extend([Rhs, JacobianU, JacobianX]);
    } else {
        order.extend([JacobianX, Rhs, JacobianU]);
    }
    order
}

/// The stack of a section-building thread, bytes: as the main thread's
/// (8 MiB), so that a model that prints on one thread prints on two.
/// Virtual memory: only the pages used are committed.
const SECTION_STACK_BYTES: usize = 8 << 20;

/// The thread that builds sections beside the caller's, started by the
/// first module and kept for the process (see [`HelperThread`]): None on a
/// host with one core, or if it cannot start (then [`beside`] starts one
/// per call).
static EMIT_THREAD: HelperThread = HelperThread::new("lagrangen-emit", SECTION_STACK_BYTES);

/// Runs `work` on this thread and on a second one at once, and returns
/// both results (the second None on a host with one core, or if no thread
/// can start). The second is [`EMIT_THREAD`] when no other module uses
/// it, else a thread started for this call, so that modules generated at
/// the same time never wait for each other. A panic on either thread is
/// passed on.
fn beside<R: Send>(work: &(impl Fn() -> R + Sync)) -> (R, Option<R>) {
    if let Some((pool, _in_use)) = EMIT_THREAD.take() {
        let theirs = std::sync::Mutex::new(None);
        let mut mine = None;
        pool.in_place_scope(|s| {
            s.spawn(|_| *theirs.lock().unwrap_or_else(|e| e.into_inner()) = Some(work()));
            mine = Some(work());
        });
        let mine = mine.expect("in_place_scope runs its closure");
        return (mine, theirs.into_inner().unwrap_or_else(|e| e.into_inner()));
    }
    if !std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2) {
        return (work(), None);
    }
    std::thread::scope(|s| {
        // If the second thread cannot start, this one does all the work.
        let other = std::thread::Builder::new().stack_size(SECTION_STACK_BYTES).spawn_scoped(s, work).ok();
        let mine = work();
        let theirs = other.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        (mine, theirs)
    })
}

/// The lines of the sections for which `wanted(s)`, in no particular
/// order, built on up to two threads ([`beside`]).
fn section_lines(shared: &Shared, wanted: impl Fn(Section) -> bool) -> Vec<(Section, Vec<String>)> {
    let order: Vec<Section> = priority(shared.d).into_iter().filter(|&s| wanted(s)).collect();
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let Some(&s) = order.get(next.fetch_add(1, Ordering::Relaxed)) else { return done };
            done.push((s, print_section(shared, s)));
        }
    };
    // One section (the linearizations', after a Partial) is not worth a
    // second thread's hand-off.
    if order.len() <= 1 {
        return work();
    }
    let (mut done, theirs) = beside(&work);
    done.extend(theirs.into_iter().flatten());
    done
}

/// The lines of the module for one model on up to two threads: the text of
/// [`crate::module::module_lines`].
pub fn module_lines(d: &Derivation) -> Vec<String> {
    join(section_lines(&Shared::new(d), |_| true))
}

/// Sections of a module printed from a derivation whose linearization is
/// still being computed (`lagrangen_derive::derive_beside`), and what they
/// computed on the way (the dynamics' DAG); [`Partial::finish`] prints the
/// rest: the linearizations' section.
pub struct Partial {
    done: Vec<(Section, Vec<String>)>,
    carried: Carried,
    /// From the start of [`Partial::new`] to the end of its last section,
    /// s (not the wait for the linearization after the work ran out).
    busy: f64,
}

impl Partial {
    /// The sections of `d`'s module (`d` is without its linearizations), in
    /// [`priority`] order (the dynamics' DAG and `rhs_and_jacobians` first,
    /// the longest chain): on this thread from the start, while the
    /// symbolica thread has the other core, and on a second thread too from
    /// the moment `linearized()` returns (it blocks until the linearization
    /// has ended), so that the core the linearization frees is used at once,
    /// even in the middle of a long section on this thread. That thread
    /// prints the linearizations' section first, from what `linearized()`
    /// gave (`None`: the linearization failed; [`Partial::finish`] is then
    /// not reached).
    pub fn new(d: &Derivation, linearized: &(dyn Fn() -> Option<Vec<Linearization>> + Sync)) -> Partial {
        let shared = Shared::new(d);
        let order: Vec<Section> = priority(d).into_iter().filter(|s| !s.needs_linearization()).collect();
        let next = AtomicUsize::new(0);
        let caller = std::thread::current().id();
        let start = std::time::Instant::now();
        let last_end_nanos = AtomicU64::new(0);
        let work = || {
            let mut done = Vec::new();
            if std::thread::current().id() != caller
                && let Some(lins) = linearized()
            {
                done.push((Section::Linearizations, print_linearizations(d, &lins)));
                last_end_nanos.fetch_max(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
            }
            while let Some(&s) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                done.push((s, print_section(&shared, s)));
                last_end_nanos.fetch_max(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
            }
            done
        };
        let (mut done, theirs) = beside(&work);
        done.extend(theirs.into_iter().flatten());
        Partial { done, carried: shared.carry(), busy: last_end_nanos.into_inner() as f64 * 1e-9 }
    }

    /// How long the sections took beside the linearization, s: from the
    /// start to the end of the last one.
    pub fn busy_seconds(&self) -> f64 {
        self.busy
    }

    /// The lines of the module: these sections and the others from `d`,
    /// the same derivation now linearized, on up to two threads; the text
    /// of [`crate::module::module_lines`].
    pub fn finish(self, d: &Derivation) -> Vec<String> {
        let Partial { mut done, carried, .. } = self;
        let printed: Vec<Section> = done.iter().map(|(s, _)| *s).collect();
        done.extend(section_lines(&Shared::resume(d, carried), |s| !printed.contains(&s)));
        join(done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn derived(file: &str) -> Derivation {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        lagrangen_derive::derive(&lagrangen_derive::Model::load(models.join(file)).unwrap()).unwrap()
    }

    /// Whenever the linearization ends (at once, or after this thread has
    /// printed a little, some or all of the sections), [`Partial::new`]
    /// prints every section once, the linearizations' from what it was
    /// given, and
    /// [`Partial::finish`] gives the text of the straight
    /// [`crate::module::module_lines`]; and so does [`module_lines`] on two
    /// threads. pendulum_8 has `jacobian_x` waiting for
    /// `rhs_and_jacobians`, which the two threads can take apart; the
    /// slider crank has requirements and outputs.
    #[test]
    fn both_strategies_give_the_straight_module_wherever_the_linearization_ends() {
        for file in ["pendulum_8.toml", "slider_crank.toml"] {
            let d = derived(file);
            let want = crate::module::module_lines(&d);
            assert!(module_lines(&d) == want, "{file}: two threads print another module than one");
            let lin = print_section(&Shared::new(&d), Section::Linearizations);
            assert!(lin.iter().any(|l| l.starts_with("pub fn linearize_")), "{file}: Section::Linearizations is not the linearizations' section");
            let mut partial_d = d.clone();
            partial_d.linearizations.clear();
            for micros in [0u64, 50, 300, 2_000, 50_000] {
                let ends = || {
                    std::thread::sleep(std::time::Duration::from_micros(micros));
                    Some(d.linearizations.clone())
                };
                let partial = Partial::new(&partial_d, &ends);
                let mut sections: Vec<Section> = partial.done.iter().map(|(s, _)| *s).collect();
                sections.sort_by_key(|s| Section::ALL.iter().position(|a| a == s));
                sections.dedup();
                assert_eq!(sections.len(), partial.done.len(), "{file}: a section printed twice beside the linearization");
                assert_eq!(partial.done.len(), Section::ALL.len(), "{file}: a section left out beside the linearization");
                assert!(partial.finish(&d) == want, "{file}: with the linearization ending after {micros} µs, the module differs");
            }
        }
    }

    /// While another module holds the kept thread, a module gets a thread
    /// of its own instead of waiting for the kept one; and panics on the
    /// second thread reach the caller.
    #[test]
    fn a_busy_helper_is_not_waited_for_and_panics_pass_on() {
        if !std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2) {
            return;
        }
        let name = || std::thread::current().name().map(str::to_owned);
        {
            // Held here (waiting while another test holds it).
            let _busy = loop {
                match EMIT_THREAD.take() {
                    Some(t) => break t,
                    None => std::thread::sleep(std::time::Duration::from_millis(1)),
                }
            };
            let (mine, theirs) = beside(&name);
            assert_eq!(mine, name());
            let theirs = theirs.expect("a second thread");
            assert_ne!(theirs.as_deref(), Some("lagrangen-emit"), "waited for the kept thread");
            assert_ne!(theirs, mine);
        }
        let calls = AtomicUsize::new(0);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            beside(&|| {
                if calls.fetch_add(1, Ordering::SeqCst) == 1 {
                    panic!("second");
                }
            })
        }));
        assert!(r.is_err(), "the panic of one thread is passed on");
        assert_eq!(calls.load(Ordering::SeqCst), 2);
    }

    /// The priority takes every section once, the costliest first, and a
    /// section after the one it waits for.
    #[test]
    fn the_priority_takes_every_section_once_and_the_awaited_one_first() {
        for file in ["pendulum_8.toml", "double_pendulum.toml"] {
            let d = derived(file);
            let order = priority(&d);
            assert_eq!(order.len(), Section::ALL.len());
            for s in Section::ALL {
                assert_eq!(order.iter().filter(|&&t| t == s).count(), 1, "{file}: {s:?} is not taken exactly once");
                if let Some(w) = s.waits_for(&d) {
                    let at = |x: Section| order.iter().position(|&t| t == x).unwrap();
                    assert!(at(w) < at(s), "{file}: {s:?} would wait for a section not yet taken");
                }
            }
            assert_eq!(order[0], Section::RhsAndJacobians, "the costliest section first");
        }
        assert!(Section::JacobianX.waits_for(&derived("pendulum_8.toml")).is_some(), "pendulum_8 shares the Jacobian");
    }
}
