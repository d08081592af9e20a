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
//! ([`Partial`]), which only [`Section::Linearizations`] reads.
//!
//! The wall time is that of the busier thread; the instructions executed
//! are about those of one thread.

use std::sync::atomic::{AtomicUsize, Ordering};

use lagrangen_derive::Derivation;
use lagrangen_derive::helper_thread::HelperThread;

use crate::module::{Section, join, print_section};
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
    let mut order = vec![RhsAndJacobians, Linearizations, MassAndEnergy, Model, Params, SizesAndNames, Outputs, Definitions, Requirements, Imports];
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
/// rest, the linearizations' among them.
pub struct Partial {
    done: Vec<(Section, Vec<String>)>,
    carried: Carried,
}

impl Partial {
    /// Sections of `d`'s module that do not need the linearizations (`d`
    /// may be without them), on this thread alone, while the symbolica
    /// thread has the other core, until `stop()`: first the short ones, then
    /// the dynamics functions in [`priority`] order.
    ///
    /// `stop()` is asked between sections, so a section started just before
    /// the linearization ends runs to its end alone while the other core
    /// idles. Taking `rhs_and_jacobians` (with the lowering of the dynamics'
    /// DAG, the longest chain) first made that overshoot as long as it can
    /// be: when the linearization ended early, the module took about 1.4
    /// times as long as with nothing printed beside it (pendulum_4). The
    /// short sections first keep the overshoot short and leave the long
    /// chain to [`Partial::finish`], where the other thread shares the rest.
    pub fn new(d: &Derivation, stop: &dyn Fn() -> bool) -> Partial {
        let shared = Shared::new(d);
        let mut done = Vec::new();
        let order = priority(d);
        let (dynamics, short): (Vec<Section>, Vec<Section>) = order.into_iter().partition(|s| s.needs_dynamics());
        for s in short.into_iter().chain(dynamics) {
            if s.needs_linearization() {
                continue;
            }
            if stop() {
                break;
            }
            done.push((s, print_section(&shared, s)));
        }
        Partial { done, carried: shared.carry() }
    }

    /// The lines of the module: these sections and the others from `d`,
    /// the same derivation now linearized, on up to two threads; the text
    /// of [`crate::module::module_lines`].
    pub fn finish(self, d: &Derivation) -> Vec<String> {
        let Partial { mut done, carried } = self;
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

    /// The sections printed beside the linearization are the short ones,
    /// then the dynamics functions, `rhs_and_jacobians` first; and wherever
    /// the linearization's end cuts them, [`Partial::finish`] gives the text
    /// of the straight [`crate::module::module_lines`]: before any section, after each
    /// number of them, and never; and so does [`module_lines`] on two
    /// threads. pendulum_8 has `jacobian_x` waiting for
    /// `rhs_and_jacobians`, which a cut after one section leaves on the two
    /// sides; the slider crank has requirements and outputs.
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
            for after in [0, 1, 2, 3, 5, 8, 12, usize::MAX] {
                let taken = AtomicUsize::new(0);
                let stop = || taken.fetch_add(1, Ordering::SeqCst) >= after;
                let partial = Partial::new(&partial_d, &stop);
                assert!(partial.done.iter().all(|(s, _)| !s.needs_linearization()), "{file}: the linearizations need the linearized derivation");
                assert_eq!(partial.done.len(), after.min(Section::ALL.len() - 1), "{file}: stopped after {after}, a section was left out before the stop or taken after it");
                let first_dynamics = partial.done.iter().position(|(s, _)| s.needs_dynamics()).unwrap_or(partial.done.len());
                assert!(partial.done[first_dynamics..].iter().all(|(s, _)| s.needs_dynamics()), "{file}: a short section after a dynamics function");
                if first_dynamics < partial.done.len() {
                    assert_eq!(partial.done[first_dynamics].0, Section::RhsAndJacobians, "{file}: of the dynamics, the longest chain first");
                }
                assert!(partial.finish(&d) == want, "{file}: stopped after {after} sections, the module differs");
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
