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
mod driver;
mod explicit;
mod radau5;
mod rk4;
mod step_size;
mod system;

use dop853::Dop853;
use dopri5::Dopri5;
use driver::{Attempt, Stepper, drive, invalid};
use radau5::Radau5;
pub use rk4::{SampledSolution, rk4, rk4_sampled};
use step_size::{check_step_size, initial_step, rms_scaled, snap_distance, step_end};
use system::{Fault, System};
