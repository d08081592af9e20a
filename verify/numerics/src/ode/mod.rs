//! Integrators for `ẋ = f(t, x)`, `x ∈ ℝⁿ`, with statistics and explicit failure
//! reporting.
//!
//! | function | method | implementation |
//! |---|---|---|
//! | [`dopri5`], [`dopri5_segmented`] | Dormand–Prince 5(4), adaptive (PI control), dense output of order 4 | this module (after Hairer's DOPRI5) |
//! | [`dop853`], [`dop853_segmented`] | Dormand–Prince 8(5,3), adaptive, dense output of order 7 | this module (after Hairer's DOP853), coefficients transcribed from `dop853.f` and checked by the order conditions (`dop853_tableau`) |
//! | [`radau5`], [`radau5_segmented`] | Radau IIA, 3 stages, order 5, L-stable, simplified Newton with the user Jacobian | this module (after Hairer's RADAU5) |
//! | [`rk4`], [`rk4_sampled`] | classical fixed-step Runge–Kutta 4 | this module |
//!
//! Every method is this crate's own, each in its module, with no ODE crate
//! underneath. (The steppers of `differential-equations` 0.7 were tried and
//! each failed a test of `tests/numerics.rs`: its DOPRI5 dense output read the
//! wrong row of its tableau, its DOP853 interpolant swapped the `s`/`1 − s`
//! factors of CONTD8, its Radau5 panicked on dynamically sized states, and it
//! cannot step exactly onto a breakpoint.)
//!
//! The right-hand side is a closure `FnMut(t, x, dxdt)` writing `f(t, x)` into
//! `dxdt` (which is zeroed before every call); the stiff method also takes the
//! Jacobian `∂f/∂x` as a closure `FnMut(t, x, J)` writing into an n×n
//! [`DMatrix`] (zeroed before every call). Time is in the caller's unit (s in this
//! project).
//!
//! # Error control
//!
//! Per component `sk_i = atol + rtol·max(|x_i|, |x_i,new|)`; a step is accepted when
//! the RMS of `err_i / sk_i` is ≤ 1. Radau maps the tolerances as RADAU5 does
//! (`rtol' = 0.1·rtol^{2/3}`, `atol' = rtol'·atol/rtol`).
//!
//! # Breakpoints
//!
//! The adaptive integrators step **exactly** onto every breakpoint in
//! [`AdaptiveOptions::breakpoints`] (e.g. the switching times of a square-wave force,
//! [`crate::signal::square_switching_times`]) instead of stepping over them: the
//! interval `[t0, t1]` is cut into segments at the breakpoints, the last step of a
//! segment is shortened (or slightly stretched) to end on the breakpoint, and the
//! method is restarted on the next segment (new initial step, new first stage /
//! Jacobian), so no step straddles a discontinuity. Each breakpoint is an accepted
//! step end time, stored bit-exactly in [`OdeSolution::step_times`].
//!
//! A Runge–Kutta step on `[t_k, t_{k+1}]` also evaluates `f` at the segment end
//! `t_{k+1}`, where a right-continuous forcing already has its *next* value. The
//! `*_segmented` variants therefore pass the current [`Segment`] to the closure so
//! that piecewise-constant forcing can be evaluated for the segment (e.g.
//! [`crate::signal::square_on_segment`]).
//!
//! # Failure
//!
//! Every integrator returns [`OdeSolution`] (samples and [`OdeStats`]) or an
//! [`OdeError`] that keeps the samples computed so far in [`OdeError::partial`]. A
//! non-finite state, derivative or Jacobian entry (NaN/±∞) stops the integration with
//! [`OdeErrorKind::NonFinite`] naming the time and the state at which it appeared —
//! also when it appears in a trial stage of a step that would have been rejected.

use std::cell::{Cell, RefCell};
use std::fmt;

use nalgebra::{DMatrix, DVector, Dyn, LU};

/// One integration segment between consecutive breakpoints (or `t0`/`t1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// 0-based index of the segment.
    pub index: usize,
    /// Segment start time (`t0` or a breakpoint).
    pub t_start: f64,
    /// Segment end time (a breakpoint or `t1`).
    pub t_end: f64,
}

impl Segment {
    /// Midpoint `(t_start + t_end)/2`, a safe time at which to evaluate
    /// piecewise-constant forcing for this segment.
    pub fn midpoint(&self) -> f64 {
        0.5 * (self.t_start + self.t_end)
    }

    /// `t` moved just inside the segment (by a few ulps from either end):
    /// the time at which to evaluate forcing that switches at the
    /// segment's ends, so that at an end it takes this segment's value
    /// while a smooth part of it is still followed.
    pub fn inside(&self, t: f64) -> f64 {
        let ulps = |end: f64| 8.0 * f64::EPSILON * end.abs().max(1.0);
        let (lo, hi) = (self.t_start + ulps(self.t_start), self.t_end - ulps(self.t_end));
        if lo < hi { t.clamp(lo, hi) } else { self.midpoint() }
    }
}

/// Work statistics of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OdeStats {
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps (error test or, for Radau, Newton failure).
    pub rejected_steps: usize,
    /// Calls of the right-hand side `f` (including initial step-size estimates).
    pub rhs_evals: usize,
    /// Calls of the user Jacobian.
    pub jacobian_evals: usize,
    /// LU factorizations. Radau IIA factors the 3n×3n simplified-Newton matrix
    /// `I − h (A ⊗ J)` and the n×n error-estimate matrix `(γ/h) I − J`, counted
    /// separately (two per refactorization).
    pub lu_decompositions: usize,
    /// Number of segments integrated (1 + number of interior breakpoints reached).
    pub segments: usize,
}

/// Samples of a solution and the work it took.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OdeSolution {
    /// Sample times: `t0` and every accepted step end ([`Output::Steps`]) or the
    /// requested grid ([`Output::Grid`]).
    pub t: Vec<f64>,
    /// States at the sample times (`x[i]` belongs to `t[i]`).
    pub x: Vec<Vec<f64>>,
    /// `t0` followed by the end time of every accepted step (breakpoints exactly).
    pub step_times: Vec<f64>,
    /// Work statistics.
    pub stats: OdeStats,
}

impl OdeSolution {
    /// Last sample `(t, x)`, if any.
    pub fn last(&self) -> Option<(f64, &[f64])> {
        Some((*self.t.last()?, self.x.last()?.as_slice()))
    }

    fn push(&mut self, t: f64, x: &[f64]) {
        self.t.push(t);
        self.x.push(x.to_vec());
    }
}

/// What was non-finite in [`OdeErrorKind::NonFinite`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NonFiniteQuantity {
    /// The initial state or a state reached by a step.
    State,
    /// The derivative `f(t, x)` returned for a finite state.
    Derivative,
    /// The Jacobian returned for a finite state.
    Jacobian,
}

/// Reason of an [`OdeError`].
#[derive(Debug, Clone, PartialEq)]
pub enum OdeErrorKind {
    /// Bad arguments (dimensions, times, tolerances, output grid, …).
    InvalidInput(String),
    /// NaN or ±∞ appeared.
    NonFinite {
        /// Which quantity was non-finite.
        quantity: NonFiniteQuantity,
        /// Time of the evaluation.
        t: f64,
        /// State at which it appeared (the argument of `f` / the Jacobian, or the
        /// offending state itself).
        x: Vec<f64>,
    },
    /// The maximum number of step attempts ([`AdaptiveOptions::max_steps`]) was used.
    MaxSteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// The step size collapsed (the method could not meet the tolerance).
    StepSizeTooSmall {
        /// Time reached.
        t: f64,
    },
    /// Any other failure reported by the underlying method (e.g. a singular
    /// iteration matrix, or the explicit method's stiffness detector).
    Method {
        /// Time reached.
        t: f64,
        /// Description.
        message: String,
    },
}

/// Failure of an integrator; keeps what was computed before the failure.
#[derive(Debug, Clone, PartialEq)]
pub struct OdeError {
    /// What went wrong.
    pub kind: OdeErrorKind,
    /// Samples and statistics up to the failure (boxed to keep `Result` small).
    pub partial: Box<OdeSolution>,
}

impl fmt::Display for OdeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            OdeErrorKind::InvalidInput(s) => write!(f, "ODE: invalid input: {s}"),
            OdeErrorKind::NonFinite { quantity, t, x } => {
                let what = match quantity {
                    NonFiniteQuantity::State => "state",
                    NonFiniteQuantity::Derivative => "derivative f(t, x)",
                    NonFiniteQuantity::Jacobian => "Jacobian ∂f/∂x",
                };
                write!(f, "ODE: non-finite {what} at t = {t:e}, x = {x:?}")
            }
            OdeErrorKind::MaxSteps { t, max_steps } => {
                write!(
                    f,
                    "ODE: maximum of {max_steps} step attempts reached at t = {t:e}"
                )
            }
            OdeErrorKind::StepSizeTooSmall { t } => {
                write!(f, "ODE: step size became too small at t = {t:e}")
            }
            OdeErrorKind::Method { t, message } => {
                write!(f, "ODE: failure at t = {t:e}: {message}")
            }
        }?;
        write!(f, " ({} samples kept)", self.partial.t.len())
    }
}

impl std::error::Error for OdeError {}

/// Which samples an adaptive integrator returns.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Output {
    /// `t0` and every accepted step.
    #[default]
    Steps,
    /// The given sorted (non-decreasing) times in `[t0, t1]`, from the method's dense
    /// output (exact step values where a grid time coincides with a step end).
    Grid(Vec<f64>),
}

/// Options of the adaptive integrators.
///
/// Error control per component: `|err_i| ≤ atol + rtol·|x_i|` (RMS over components).
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptiveOptions {
    /// Relative tolerance (default 1e-9).
    pub rtol: f64,
    /// Absolute tolerance, in state units (default 1e-12).
    pub atol: f64,
    /// Initial step size; `None` = automatic per segment.
    pub h0: Option<f64>,
    /// Maximum step size; `None` = unlimited.
    pub h_max: Option<f64>,
    /// Maximum number of step attempts (accepted + rejected) over the whole
    /// interval (default 10 000 000).
    pub max_steps: usize,
    /// Times the integrator must step exactly onto (sorted internally; points outside
    /// the open interval `(t0, t1)` are ignored).
    pub breakpoints: Vec<f64>,
    /// Returned samples.
    pub output: Output,
}

impl Default for AdaptiveOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-12,
            h0: None,
            h_max: None,
            max_steps: 10_000_000,
            breakpoints: Vec::new(),
            output: Output::Steps,
        }
    }
}

impl AdaptiveOptions {
    /// Sets `rtol` and `atol`.
    pub fn tolerances(mut self, rtol: f64, atol: f64) -> Self {
        self.rtol = rtol;
        self.atol = atol;
        self
    }

    /// Sets the breakpoints.
    pub fn breakpoints(mut self, breakpoints: Vec<f64>) -> Self {
        self.breakpoints = breakpoints;
        self
    }

    /// Requests output on a grid.
    pub fn grid(mut self, grid: Vec<f64>) -> Self {
        self.output = Output::Grid(grid);
        self
    }

    /// Sets the maximum step size.
    pub fn h_max(mut self, h_max: f64) -> Self {
        self.h_max = Some(h_max);
        self
    }

    /// Sets the maximum number of step attempts.
    pub fn max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = max_steps;
        self
    }
}

// ----------------------------------------------------------------------------------
// Public adaptive integrators
// ----------------------------------------------------------------------------------

type NoJac = fn(&Segment, f64, &[f64], &mut DMatrix<f64>);

/// Dormand–Prince 5(4) (DOPRI5) on `[t0, t1]` from `x0` (requires `t0 < t1`), with
/// PI step-size control and the 4th-order continuous extension for grid output; see
/// the [module docs](self). No stiffness detection: on a stiff problem it just takes
/// many small steps (use [`radau5`]).
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn dopri5<F>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    dopri5_segmented(move |_: &Segment, t, x, dx| f(t, x, dx), t0, x0, t1, opts)
}

/// [`dopri5`] with the current [`Segment`] passed to the right-hand side.
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn dopri5_segmented<F>(
    f: F,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
{
    let sys = System::<F, NoJac>::new(f, None);
    let mut stepper = Dopri5::new(opts);
    drive(&sys, t0, x0, t1, opts, &mut stepper)
}

/// Dormand–Prince 8(5,3) (DOP853) for high-accuracy runs such as energy-conservation
/// checks: order 8, embedded 5th/3rd-order error estimate, dense output of order 7
/// (3 extra stages per step, computed only when a grid is requested). Coefficients
/// transcribed from Hairer's `dop853.f` (module `dop853_tableau`, with its
/// order-condition tests); stepping, error control and dense output after it. Same options and behaviour as
/// [`dopri5`] (no stiffness detection).
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn dop853<F>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    dop853_segmented(move |_: &Segment, t, x, dx| f(t, x, dx), t0, x0, t1, opts)
}

/// [`dop853`] with the current [`Segment`] passed to the right-hand side.
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn dop853_segmented<F>(
    f: F,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
{
    let sys = System::<F, NoJac>::new(f, None);
    let mut stepper = Dop853::new(opts);
    drive(&sys, t0, x0, t1, opts, &mut stepper)
}

/// Radau IIA (3 stages, order 5, L-stable) for stiff systems, with the user-supplied
/// Jacobian `jac(t, x, J)` writing `J = ∂f/∂x` (n×n, zeroed before each call); no
/// finite differences are used. Simplified Newton iterations on the 3n×3n stage
/// system `I − h (A ⊗ J)` (one real LU, fine for the small n here), Hairer's error
/// estimate, predictive (Gustafsson) step control, Jacobian and LU reuse, and the
/// collocation polynomial as dense output. Options as for [`dopri5`].
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn radau5<F, J>(
    mut f: F,
    mut jac: J,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
    J: FnMut(f64, &[f64], &mut DMatrix<f64>),
{
    radau5_segmented(
        move |_: &Segment, t, x, dx| f(t, x, dx),
        move |_: &Segment, t, x, jm: &mut DMatrix<f64>| jac(t, x, jm),
        t0,
        x0,
        t1,
        opts,
    )
}

/// [`radau5`] with the current [`Segment`] passed to the right-hand side and Jacobian.
///
/// # Errors
/// [`OdeError`] with the samples computed so far.
pub fn radau5_segmented<F, J>(
    f: F,
    jac: J,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    let sys = System::new(f, Some(jac));
    let mut stepper = Radau5::new(opts, x0.len());
    drive(&sys, t0, x0, t1, opts, &mut stepper)
}

mod dop853;
mod dop853_tableau;
mod dopri5;
mod explicit;
mod radau5;
mod rk4;

use dop853::Dop853;
use dopri5::Dopri5;
use radau5::Radau5;
pub use rk4::{SampledSolution, rk4, rk4_sampled};

// ----------------------------------------------------------------------------------
// The right-hand side wrapper (counting, fault detection)
// ----------------------------------------------------------------------------------

/// A non-finite value: which quantity, and the time and state of the
/// evaluation where it appeared.
#[derive(Clone)]
struct Fault {
    quantity: NonFiniteQuantity,
    t: f64,
    x: Vec<f64>,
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

struct System<F, J> {
    f: RefCell<F>,
    jac: Option<RefCell<J>>,
    segment: Cell<Segment>,
    rhs_evals: Cell<usize>,
    jac_evals: Cell<usize>,
    fault: RefCell<Option<Fault>>,
}

impl<F, J> System<F, J>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    fn new(f: F, jac: Option<J>) -> Self {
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

    fn set_fault(&self, quantity: NonFiniteQuantity, t: f64, x: &[f64]) {
        let mut fl = self.fault.borrow_mut();
        if fl.is_none() {
            *fl = Some(Fault {
                quantity,
                t,
                x: x.to_vec(),
            });
        }
    }

    fn faulted(&self) -> bool {
        self.fault.borrow().is_some()
    }

    /// `Err` with the recorded non-finite value, if there is one.
    fn check_fault(&self) -> Result<(), OdeErrorKind> {
        match self.fault.borrow().as_ref() {
            Some(fl) => Err(fl.clone().into()),
            None => Ok(()),
        }
    }

    /// Copies the numbers of calls of `f` and of the Jacobian into `stats`.
    fn count_calls(&self, stats: &mut OdeStats) {
        stats.rhs_evals = self.rhs_evals.get();
        stats.jacobian_evals = self.jac_evals.get();
    }

    /// The error that ends an integration, keeping `partial` with the call
    /// counts: a recorded non-finite value takes precedence over `kind`.
    fn failure(&self, kind: OdeErrorKind, mut partial: OdeSolution) -> OdeError {
        self.count_calls(&mut partial.stats);
        let kind = self.check_fault().err().unwrap_or(kind);
        OdeError {
            kind,
            partial: Box::new(partial),
        }
    }

    /// `dy = f(t, y)`; after a fault it only writes zeros (the caller stops).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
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
    fn jacobian_into(&self, t: f64, y: &[f64], jm: &mut DMatrix<f64>) {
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

// ----------------------------------------------------------------------------------
// Segment driver
// ----------------------------------------------------------------------------------

/// One step attempt's outcome.
struct Attempt {
    accepted: bool,
    lu: usize,
}

/// A one-step method as seen by [`drive`].
trait Stepper<F, J> {
    /// Starts on the segment `[a, b]` at state `x`; returns the LU count.
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind>;
    /// One step attempt with the current step size.
    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind>;
    /// Time of the last accepted step.
    fn t(&self) -> f64;
    /// State at [`Stepper::t`].
    fn y(&self) -> &[f64];
    /// Start time of the last accepted step.
    fn t_prev(&self) -> f64;
    /// Proposed size of the next step.
    fn h(&self) -> f64;
    /// Overrides the next step size.
    fn set_h(&mut self, h: f64);
    /// Dense output inside the last accepted step.
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind>;
}

fn invalid(msg: impl Into<String>, partial: OdeSolution) -> OdeError {
    OdeError {
        kind: OdeErrorKind::InvalidInput(msg.into()),
        partial: Box::new(partial),
    }
}

/// Distance below which a step end counts as having reached a segment end.
fn snap_distance(a: f64, b: f64) -> f64 {
    64.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0)
}

/// End time of a step of size `h` from `t`: `t + h`, or exactly the segment
/// end `t_end` when it lies within the snap distance of it.
fn step_end(t: f64, h: f64, t_end: f64) -> f64 {
    if (t + h - t_end).abs() <= snap_distance(t, t_end) {
        t_end
    } else {
        t + h
    }
}

/// Fails with [`OdeErrorKind::StepSizeTooSmall`] for a step size `h` at `t`
/// that is NaN, not positive, or below 10 ulps of `t` without reaching the
/// segment end `t_end`.
fn check_step_size(t: f64, h: f64, t_end: f64) -> Result<(), OdeErrorKind> {
    if h.is_nan() || h <= 0.0 || (h < 10.0 * f64::EPSILON * t.abs().max(1.0) && t + h < t_end) {
        return Err(OdeErrorKind::StepSizeTooSmall { t });
    }
    Ok(())
}

/// Integrates from `x0` at `t0` to `t1` with `stepper`, segment by segment
/// between the breakpoints, recording the samples `opts.output` asks for, the
/// step times and the statistics.
fn drive<F, J, S>(
    sys: &System<F, J>,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
    stepper: &mut S,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    S: Stepper<F, J>,
{
    let grid =
        check_inputs(t0, x0, t1, opts).map_err(|msg| invalid(msg, OdeSolution::default()))?;
    let snap = snap_distance(t0, t1);
    let bounds = segment_bounds(t0, t1, &opts.breakpoints, snap);
    let mut rec = Recorder::new(&opts.output, grid);

    if x0.iter().any(|v| !v.is_finite()) {
        sys.set_fault(NonFiniteQuantity::State, t0, x0);
    }
    if let Err(kind) = sys.check_fault() {
        return Err(sys.failure(kind, rec.sol));
    }
    rec.start(t0, x0);
    let mut x = x0.to_vec();
    for (index, w) in bounds.windows(2).enumerate() {
        let segment = Segment {
            index,
            t_start: w[0],
            t_end: w[1],
        };
        match integrate_segment(sys, stepper, segment, &x, snap, opts.max_steps, &mut rec) {
            Ok(x_end) => x = x_end,
            Err(kind) => return Err(sys.failure(kind, rec.sol)),
        }
    }
    let mut sol = rec.finish(&x);
    sys.count_calls(&mut sol.stats);
    Ok(sol)
}

/// Checks the arguments of an adaptive integration and returns the output
/// grid (empty for [`Output::Steps`]), or says what is wrong: `x0` must not
/// be empty, `t0 < t1` finite, the tolerances finite and positive, `h0`
/// finite and positive and `h_max` positive if given, the breakpoints
/// finite, and the grid finite, sorted and inside `[t0, t1]` (up to the snap
/// distance).
fn check_inputs<'o>(
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &'o AdaptiveOptions,
) -> Result<&'o [f64], String> {
    if x0.is_empty() {
        return Err("empty initial state".into());
    }
    if !(t0.is_finite() && t1.is_finite()) || t1 <= t0 {
        return Err(format!("need finite t0 < t1, got t0 = {t0}, t1 = {t1}"));
    }
    if !(opts.rtol.is_finite() && opts.rtol > 0.0 && opts.atol.is_finite() && opts.atol > 0.0) {
        return Err("rtol and atol must be finite and positive".into());
    }
    if let Some(h) = opts.h0
        && !(h.is_finite() && h > 0.0)
    {
        return Err("h0 must be finite and positive".into());
    }
    if opts.h_max.is_some_and(|h| h.is_nan() || h <= 0.0) {
        return Err("h_max must be positive".into());
    }
    if opts.breakpoints.iter().any(|b| !b.is_finite()) {
        return Err("breakpoints must be finite".into());
    }
    let snap = snap_distance(t0, t1);
    match &opts.output {
        Output::Steps => Ok(&[]),
        Output::Grid(g) => {
            if g.iter().any(|v| !v.is_finite()) || g.windows(2).any(|w| w[1] < w[0]) {
                return Err("output grid must be finite and sorted".into());
            }
            if g.first().is_some_and(|&v| v < t0 - snap) || g.last().is_some_and(|&v| v > t1 + snap)
            {
                return Err("output grid must lie within [t0, t1]".into());
            }
            Ok(g)
        }
    }
}

/// The segment ends from `t0` to `t1`: `t0`, the breakpoints farther than
/// `snap` inside `(t0, t1)` in increasing order, and `t1`. A breakpoint
/// within `snap` of the previous end is dropped, so no segment is a sliver
/// of `snap` or less.
fn segment_bounds(t0: f64, t1: f64, breakpoints: &[f64], snap: f64) -> Vec<f64> {
    let mut bounds = vec![t0];
    let mut bps: Vec<f64> = breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 + snap && b < t1 - snap)
        .collect();
    bps.sort_by(f64::total_cmp);
    for b in bps {
        if b - bounds[bounds.len() - 1] > snap {
            bounds.push(b);
        }
    }
    bounds.push(t1);
    bounds
}

/// Steps `stepper` across `segment` from the state `x` at its start, until a
/// step ends within `snap` of the segment end; the last step is shortened
/// (or stretched by up to 1 %) to land on the end. Every attempt is counted
/// and every accepted step recorded in `rec`. Returns the state at the
/// segment end.
fn integrate_segment<F, J, S>(
    sys: &System<F, J>,
    stepper: &mut S,
    segment: Segment,
    x: &[f64],
    snap: f64,
    max_steps: usize,
    rec: &mut Recorder<'_>,
) -> Result<Vec<f64>, OdeErrorKind>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    S: Stepper<F, J>,
{
    let (a, b) = (segment.t_start, segment.t_end);
    sys.segment.set(segment);
    rec.sol.stats.segments += 1;
    let started = stepper.start(sys, a, b, x);
    sys.check_fault()?;
    rec.sol.stats.lu_decompositions += started?;
    loop {
        let stats = &mut rec.sol.stats;
        // Every attempt so far was accepted or rejected: the others end the integration.
        if stats.accepted_steps + stats.rejected_steps >= max_steps {
            return Err(OdeErrorKind::MaxSteps {
                t: stepper.t(),
                max_steps,
            });
        }
        let t = stepper.t();
        let h = stepper.h();
        // Land exactly on the segment end; stretch a step that would leave a sliver.
        if t + 1.01 * h >= b {
            stepper.set_h(b - t);
        }
        let attempt = stepper.attempt(sys);
        sys.check_fault()?;
        let attempt = attempt?;
        stats.lu_decompositions += attempt.lu;
        if !attempt.accepted {
            stats.rejected_steps += 1;
            continue;
        }
        stats.accepted_steps += 1;
        let t_method = stepper.t();
        let done = b - t_method <= snap;
        let t_rec = if done { b } else { t_method };
        let y = stepper.y().to_vec();
        if y.iter().any(|v| !v.is_finite()) {
            sys.set_fault(NonFiniteQuantity::State, t_rec, &y);
        }
        sys.check_fault()?;
        let t_prev = stepper.t_prev();
        rec.accepted_step(t_method, t_rec, &y, t_prev, |t| stepper.dense(t))?;
        if done {
            return Ok(y);
        }
    }
}

/// The solution being recorded: the samples [`Output`] asks for, the step
/// end times and the step statistics.
struct Recorder<'g> {
    sol: OdeSolution,
    /// The output grid (empty for [`Output::Steps`]).
    grid: &'g [f64],
    /// Index of the first grid time not sampled yet.
    next: usize,
    /// Every accepted step is a sample ([`Output::Steps`]).
    every_step: bool,
}

impl<'g> Recorder<'g> {
    fn new(output: &Output, grid: &'g [f64]) -> Self {
        Self {
            sol: OdeSolution::default(),
            grid,
            next: 0,
            every_step: matches!(output, Output::Steps),
        }
    }

    /// Records the initial state: `t0` is the first step time, and a sample
    /// for step output and for every grid time at or before `t0`.
    fn start(&mut self, t0: f64, x0: &[f64]) {
        self.sol.step_times.push(t0);
        if self.every_step {
            self.sol.push(t0, x0);
        }
        while self.next < self.grid.len() && self.grid[self.next] <= t0 {
            self.sol.push(self.grid[self.next], x0);
            self.next += 1;
        }
    }

    /// Records an accepted step from `t_prev` that the method ended at
    /// `t_method` with state `y`, recorded as ending at `t_end` (`t_method`,
    /// or the segment end it lies within the snap distance of). Grid times up
    /// to `t_end` are sampled first: from `dense` inside the step, as `y` at
    /// and after `t_method`.
    fn accepted_step(
        &mut self,
        t_method: f64,
        t_end: f64,
        y: &[f64],
        t_prev: f64,
        mut dense: impl FnMut(f64) -> Result<Vec<f64>, OdeErrorKind>,
    ) -> Result<(), OdeErrorKind> {
        while self.next < self.grid.len() && self.grid[self.next] <= t_end {
            let tg = self.grid[self.next];
            if tg >= t_method {
                self.sol.push(tg, y);
            } else {
                self.sol.push(tg, &dense(tg.max(t_prev))?);
            }
            self.next += 1;
        }
        self.sol.step_times.push(t_end);
        if self.every_step {
            self.sol.push(t_end, y);
        }
        Ok(())
    }

    /// The recorded solution, with the grid times left after the last step
    /// (within rounding above `t1`) sampled as the final state `x`.
    fn finish(mut self, x: &[f64]) -> OdeSolution {
        for &tg in &self.grid[self.next..] {
            self.sol.push(tg, x);
        }
        self.sol
    }
}

// ----------------------------------------------------------------------------------
// Shared helpers of the own methods
// ----------------------------------------------------------------------------------

/// RMS norm of `v_i / s_i`.
fn rms_scaled(v: &[f64], s: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    (v.iter().zip(s).map(|(a, b)| (a / b).powi(2)).sum::<f64>() / n).sqrt()
}

/// Initial step size after Hairer's HINIT (`order` = order of the method).
#[allow(clippy::too_many_arguments)]
fn initial_step<F, J>(
    sys: &System<F, J>,
    t: f64,
    y: &[f64],
    f0: &[f64],
    order: f64,
    rtol: f64,
    atol: f64,
    h_max: f64,
) -> f64
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    let n = y.len();
    let sk: Vec<f64> = y.iter().map(|v| atol + rtol * v.abs()).collect();
    let dnf: f64 = f0.iter().zip(&sk).map(|(f, s)| (f / s).powi(2)).sum();
    let dny: f64 = y.iter().zip(&sk).map(|(v, s)| (v / s).powi(2)).sum();
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(h_max);
    let y1: Vec<f64> = (0..n).map(|i| y[i] + h * f0[i]).collect();
    let mut f1 = vec![0.0; n];
    sys.rhs(t + h, &y1, &mut f1);
    let der2 = (0..n)
        .map(|i| ((f1[i] - f0[i]) / sk[i]).powi(2))
        .sum::<f64>()
        .sqrt()
        / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    (100.0 * h).min(h1).min(h_max)
}

#[cfg(test)]
mod tests {
    use super::{segment_bounds, snap_distance};

    /// Bounds worked out by hand from the rule: keep the breakpoints
    /// farther than the snap distance (64 ε · max(|t0|, |t1|, 1)) inside
    /// `(t0, t1)`, sorted, each farther than it from the last one kept.
    #[test]
    fn segment_bounds_sort_drop_and_merge_breakpoints() {
        let snap = snap_distance(0.0, 1.0);
        assert_eq!(snap, 64.0 * f64::EPSILON);
        assert_eq!(segment_bounds(0.0, 1.0, &[], snap), [0.0, 1.0]);
        // Unsorted; outside or at the ends; within d < snap of 0.5, of t0
        // and of t1.
        let d = 1e-15;
        let bps = [
            0.75,
            -1.0,
            0.25,
            0.5,
            0.5 + d,
            1.0,
            0.0,
            2.0,
            d / 10.0,
            1.0 - d,
        ];
        assert_eq!(
            segment_bounds(0.0, 1.0, &bps, snap),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
        // 0.3 + 1e-14 is within snap ≈ 1.42e-14 of 0.3 and dropped;
        // 0.3 + 2e-14 is compared with 0.3, the last one kept, and stays.
        let cluster = [0.3 + 2e-14, 0.3, 0.3 + 1e-14];
        assert_eq!(
            segment_bounds(0.0, 1.0, &cluster, snap),
            [0.0, 0.3, 0.3 + 2e-14, 1.0]
        );
        // The snap distance grows with |t|: 1e-12 is within 64 ε · 200 ≈ 2.8e-12.
        let snap = snap_distance(100.0, 200.0);
        assert_eq!(
            segment_bounds(100.0, 200.0, &[150.0 + 1e-12, 150.0, 199.0], snap),
            [100.0, 150.0, 199.0, 200.0]
        );
    }
}
