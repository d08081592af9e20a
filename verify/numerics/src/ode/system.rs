//! The right-hand side as the methods see it: [`System`] wraps the user's
//! `f` (and Jacobian), passes them the current segment, counts their calls
//! and records the first non-finite value ([`Fault`]) instead of passing it
//! on.

use std::cell::{Cell, RefCell};

use super::*;

/// A non-finite value: which quantity, and the time and state of the
/// evaluation where it appeared.
#[derive(Clone)]
pub(super) struct Fault {
    pub(super) quantity: NonFiniteQuantity,
    pub(super) t: f64,
    pub(super) x: Vec<f64>,
}

impl From<Fault> for OdeErrorKind {
    fn from(fl: Fault) -> Self {
        OdeErrorKind::NonFinite {
            quantity: fl.quantity,
            t: fl.t,
            x: fl.x,
        }
    }
}

/// The user's `f` and Jacobian (if any) with the segment being integrated,
/// the numbers of their calls and the first non-finite value met.
pub(super) struct System<F, J> {
    f: RefCell<F>,
    jac: Option<RefCell<J>>,
    pub(super) segment: Cell<Segment>,
    rhs_evals: Cell<usize>,
    jac_evals: Cell<usize>,
    fault: RefCell<Option<Fault>>,
}

impl<F, J> System<F, J>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    pub(super) fn new(f: F, jac: Option<J>) -> Self {
        Self {
            f: RefCell::new(f),
            jac: jac.map(RefCell::new),
            segment: Cell::new(Segment {
                index: 0,
                t_start: 0.0,
                t_end: 0.0,
            }),
            rhs_evals: Cell::new(0),
            jac_evals: Cell::new(0),
            fault: RefCell::new(None),
        }
    }

    pub(super) fn set_fault(&self, quantity: NonFiniteQuantity, t: f64, x: &[f64]) {
        let mut fl = self.fault.borrow_mut();
        if fl.is_none() {
            *fl = Some(Fault {
                quantity,
                t,
                x: x.to_vec(),
            });
        }
    }

    pub(super) fn faulted(&self) -> bool {
        self.fault.borrow().is_some()
    }

    /// `Err` with the recorded non-finite value, if there is one.
    pub(super) fn check_fault(&self) -> Result<(), OdeErrorKind> {
        match self.fault.borrow().as_ref() {
            Some(fl) => Err(fl.clone().into()),
            None => Ok(()),
        }
    }

    /// Copies the numbers of calls of `f` and of the Jacobian into `stats`.
    pub(super) fn count_calls(&self, stats: &mut OdeStats) {
        stats.rhs_evals = self.rhs_evals.get();
        stats.jacobian_evals = self.jac_evals.get();
    }

    /// The error that ends an integration, keeping `partial` with the call
    /// counts: a recorded non-finite value takes precedence over `kind`.
    pub(super) fn failure(&self, kind: OdeErrorKind, mut partial: OdeSolution) -> OdeError {
        self.count_calls(&mut partial.stats);
        let kind = self.check_fault().err().unwrap_or(kind);
        OdeError {
            kind,
            partial: Box::new(partial),
        }
    }

    /// `dy = f(t, y)`; after a fault it only writes zeros (the caller stops).
    pub(super) fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy.iter_mut().for_each(|v| *v = 0.0);
        if self.faulted() {
            return;
        }
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        if y.iter().any(|v| !v.is_finite()) {
            self.set_fault(NonFiniteQuantity::State, t, y);
            return;
        }
        let seg = self.segment.get();
        (self.f.borrow_mut())(&seg, t, y, dy);
        if dy.iter().any(|v| !v.is_finite()) {
            self.set_fault(NonFiniteQuantity::Derivative, t, y);
            dy.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    /// `jm = ∂f/∂y (t, y)` from the user Jacobian (zeros if none or after a fault).
    pub(super) fn jacobian_into(&self, t: f64, y: &[f64], jm: &mut DMatrix<f64>) {
        jm.fill(0.0);
        if self.faulted() {
            return;
        }
        let Some(jac) = &self.jac else {
            return;
        };
        self.jac_evals.set(self.jac_evals.get() + 1);
        if y.iter().any(|v| !v.is_finite()) {
            self.set_fault(NonFiniteQuantity::State, t, y);
            return;
        }
        let seg = self.segment.get();
        (jac.borrow_mut())(&seg, t, y, jm);
        if jm.iter().any(|v| !v.is_finite()) {
            self.set_fault(NonFiniteQuantity::Jacobian, t, y);
            jm.fill(0.0);
        }
    }
}
