//! Integrators for `ẋ = f(t, x)`, `x ∈ ℝⁿ`, with statistics and explicit failure
//! reporting.
//!
//! | function | method | implementation |
//! |---|---|---|
//! | [`dopri5`], [`dopri5_segmented`] | Dormand–Prince 5(4), adaptive (PI control), dense output of order 4 | this module (after Hairer's DOPRI5) |
//! | [`dop853`], [`dop853_segmented`] | Dormand–Prince 8(5,3), adaptive, dense output of order 7 | this module (after Hairer's DOP853), coefficients from `differential-equations` 0.7 (`ButcherTableau::dop853`) |
//! | [`radau5`], [`radau5_segmented`] | Radau IIA, 3 stages, order 5, L-stable, simplified Newton with the user Jacobian | this module (after Hairer's RADAU5) |
//! | [`rk4`], [`rk4_sampled`] | classical fixed-step Runge–Kutta 4 | this module |
//!
//! Why the steppers of `differential-equations` 0.7 are not used (each fails a test
//! in `tests/numerics.rs`):
//! - DOPRI5: the dense-output coefficients sit in row 0 of its tableau (`bi[0]`) but
//!   are read from row 4, so the "dense output" is only the cubic Hermite part
//!   (grid error 3.3e-7 at rtol 1e-9 where the step values are good to ~1e-10).
//! - DOP853: its interpolant swaps the `s` / `1 − s` factors of the higher-order part
//!   (compared with Hairer's CONTD8), grid error 2.4e-6 at rtol 1e-9. Its tableau is
//!   correct and is used here.
//! - Radau5: panics on the first step for dynamically sized states (`Vec`,
//!   `DVector`): it resets the stage vectors with `Y::zeros()`, which is empty.
//! - No "tstop": the crate cannot step exactly onto a breakpoint.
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

use differential_equations::tableau::ButcherTableau;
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
/// from `differential-equations`' `ButcherTableau::dop853()`; stepping, error
/// control and dense output after Hairer's DOP853. Same options and behaviour as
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

// ----------------------------------------------------------------------------------
// Fixed-step RK4
// ----------------------------------------------------------------------------------

/// Classical 4th-order Runge–Kutta with fixed step `h` for `n_steps` steps; the
/// sample times are `t_k = t0 + k·h` (computed by multiplication, no drift). Samples
/// every step (`n_steps + 1` samples). Global error `O(h⁴)`.
///
/// # Errors
/// [`OdeErrorKind::InvalidInput`] for non-positive/non-finite `h`, empty or
/// non-finite `x0`; [`OdeErrorKind::NonFinite`] with the samples so far.
pub fn rk4<F>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    h: f64,
    n_steps: usize,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let r = rk4_sampled(
        |t, x, _u: &[f64], dx| f(t, x, dx),
        |_, _, _: &mut [f64]| {},
        0,
        t0,
        x0,
        h,
        n_steps,
    )?;
    Ok(r.solution)
}

/// Solution of [`rk4_sampled`]: the state samples and the held inputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampledSolution {
    /// States at `t_k = t0 + k·h`, `k = 0..=n_steps`, and statistics.
    pub solution: OdeSolution,
    /// `u[k]` is the input held on `[t_k, t_{k+1})`, `k = 0..n_steps`.
    pub u: Vec<Vec<f64>>,
}

/// Fixed-step RK4 for a plant `ẋ = f(t, x, u)` under a controller sampled at the step
/// rate: at each sample `t_k = t0 + k·h` the controller computes
/// `u_k = controller(t_k, x_k)` (written into a zeroed buffer of length `nu`), which is
/// held constant (zero-order hold) during the RK4 step to `t_{k+1}`.
///
/// # Errors
/// As [`rk4`]; the partial solution keeps the samples so far (the held inputs are
/// not kept in the error).
pub fn rk4_sampled<F, C>(
    mut f: F,
    mut controller: C,
    nu: usize,
    t0: f64,
    x0: &[f64],
    h: f64,
    n_steps: usize,
) -> Result<SampledSolution, OdeError>
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]),
    C: FnMut(f64, &[f64], &mut [f64]),
{
    let n = x0.len();
    let mut out = SampledSolution::default();
    if n == 0 {
        return Err(invalid("empty initial state", out.solution));
    }
    if !(h.is_finite() && h > 0.0 && t0.is_finite()) {
        return Err(invalid(
            "step h must be finite and positive, t0 finite",
            out.solution,
        ));
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return Err(OdeError {
            kind: OdeErrorKind::NonFinite {
                quantity: NonFiniteQuantity::State,
                t: t0,
                x: x0.to_vec(),
            },
            partial: Box::new(out.solution),
        });
    }
    let sol = &mut out.solution;
    sol.stats.segments = 1;
    sol.push(t0, x0);
    sol.step_times.push(t0);
    let mut x = x0.to_vec();
    let mut u = vec![0.0; nu];
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut xs = vec![0.0; n];
    for k in 0..n_steps {
        let t = t0 + k as f64 * h;
        let t_next = t0 + (k + 1) as f64 * h;
        let hk = t_next - t;
        u.iter_mut().for_each(|v| *v = 0.0);
        controller(t, &x, &mut u);
        // Stage evaluation with non-finite checks.
        let mut eval = |ts: f64, xin: &[f64], kout: &mut [f64], sol: &mut OdeSolution| {
            sol.stats.rhs_evals += 1;
            kout.iter_mut().for_each(|v| *v = 0.0);
            f(ts, xin, &u, kout);
            if xin.iter().any(|v| !v.is_finite()) {
                Err((NonFiniteQuantity::State, ts, xin.to_vec()))
            } else if kout.iter().any(|v| !v.is_finite()) {
                Err((NonFiniteQuantity::Derivative, ts, xin.to_vec()))
            } else {
                Ok(())
            }
        };
        let step = (|| {
            eval(t, &x, &mut k1, sol)?;
            for i in 0..n {
                xs[i] = x[i] + 0.5 * hk * k1[i];
            }
            eval(t + 0.5 * hk, &xs, &mut k2, sol)?;
            for i in 0..n {
                xs[i] = x[i] + 0.5 * hk * k2[i];
            }
            eval(t + 0.5 * hk, &xs, &mut k3, sol)?;
            for i in 0..n {
                xs[i] = x[i] + hk * k3[i];
            }
            eval(t_next, &xs, &mut k4, sol)?;
            for i in 0..n {
                xs[i] = x[i] + hk / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if xs.iter().any(|v| !v.is_finite()) {
                return Err((NonFiniteQuantity::State, t_next, xs.clone()));
            }
            Ok(())
        })();
        if let Err((quantity, t, x)) = step {
            return Err(OdeError {
                kind: OdeErrorKind::NonFinite { quantity, t, x },
                partial: Box::new(out.solution),
            });
        }
        x.copy_from_slice(&xs);
        sol.stats.accepted_steps += 1;
        sol.push(t_next, &x);
        sol.step_times.push(t_next);
        out.u.push(u.clone());
    }
    Ok(out)
}

// ----------------------------------------------------------------------------------
// The right-hand side wrapper (counting, fault detection)
// ----------------------------------------------------------------------------------

struct Fault {
    quantity: NonFiniteQuantity,
    t: f64,
    x: Vec<f64>,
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

/// Integrates segment by segment, recording steps and grid samples.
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
    let mut sol = OdeSolution::default();
    let n = x0.len();
    // ---- validation ----
    if n == 0 {
        return Err(invalid("empty initial state", sol));
    }
    if !(t0.is_finite() && t1.is_finite()) || t1 <= t0 {
        return Err(invalid(
            format!("need finite t0 < t1, got t0 = {t0}, t1 = {t1}"),
            sol,
        ));
    }
    if !(opts.rtol.is_finite() && opts.rtol > 0.0 && opts.atol.is_finite() && opts.atol > 0.0) {
        return Err(invalid("rtol and atol must be finite and positive", sol));
    }
    if let Some(h) = opts.h0
        && !(h.is_finite() && h > 0.0)
    {
        return Err(invalid("h0 must be finite and positive", sol));
    }
    if opts.h_max.is_some_and(|h| h.is_nan() || h <= 0.0) {
        return Err(invalid("h_max must be positive", sol));
    }
    if opts.breakpoints.iter().any(|b| !b.is_finite()) {
        return Err(invalid("breakpoints must be finite", sol));
    }
    let snap = snap_distance(t0, t1);
    let grid: &[f64] = match &opts.output {
        Output::Steps => &[],
        Output::Grid(g) => {
            if g.iter().any(|v| !v.is_finite()) || g.windows(2).any(|w| w[1] < w[0]) {
                return Err(invalid("output grid must be finite and sorted", sol));
            }
            if g.first().is_some_and(|&v| v < t0 - snap) || g.last().is_some_and(|&v| v > t1 + snap)
            {
                return Err(invalid("output grid must lie within [t0, t1]", sol));
            }
            g
        }
    };
    let record_steps = matches!(opts.output, Output::Steps);

    // ---- segments ----
    let mut bounds = vec![t0];
    let mut bps: Vec<f64> = opts
        .breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 + snap && b < t1 - snap)
        .collect();
    bps.sort_by(f64::total_cmp);
    // Merge breakpoints closer than the snap distance (no sliver segments).
    for b in bps {
        if b - bounds[bounds.len() - 1] > snap {
            bounds.push(b);
        }
    }
    bounds.push(t1);

    let finish = |sol: &mut OdeSolution| {
        sol.stats.rhs_evals = sys.rhs_evals.get();
        sol.stats.jacobian_evals = sys.jac_evals.get();
    };
    let fail = |kind: OdeErrorKind, mut sol: OdeSolution| -> OdeError {
        finish(&mut sol);
        // A recorded fault takes precedence over whatever the method reported.
        let kind = match sys.fault.borrow().as_ref() {
            Some(fl) => OdeErrorKind::NonFinite {
                quantity: fl.quantity,
                t: fl.t,
                x: fl.x.clone(),
            },
            None => kind,
        };
        OdeError {
            kind,
            partial: Box::new(sol),
        }
    };
    let fault_kind = || OdeErrorKind::Method {
        t: f64::NAN,
        message: "non-finite value".into(),
    };

    if x0.iter().any(|v| !v.is_finite()) {
        sys.set_fault(NonFiniteQuantity::State, t0, x0);
        return Err(fail(fault_kind(), sol));
    }
    sol.step_times.push(t0);
    if record_steps {
        sol.push(t0, x0);
    }
    let mut gi = 0usize;
    while gi < grid.len() && grid[gi] <= t0 {
        sol.push(grid[gi], x0);
        gi += 1;
    }

    let mut x = x0.to_vec();
    let mut attempts = 0usize;
    for (index, w) in bounds.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        sys.segment.set(Segment {
            index,
            t_start: a,
            t_end: b,
        });
        sol.stats.segments += 1;
        let started = stepper.start(sys, a, b, &x);
        if sys.faulted() {
            return Err(fail(fault_kind(), sol));
        }
        match started {
            Ok(lu) => sol.stats.lu_decompositions += lu,
            Err(kind) => return Err(fail(kind, sol)),
        }
        loop {
            if attempts >= opts.max_steps {
                let kind = OdeErrorKind::MaxSteps {
                    t: stepper.t(),
                    max_steps: opts.max_steps,
                };
                return Err(fail(kind, sol));
            }
            let t = stepper.t();
            let h = stepper.h();
            // Land exactly on the segment end; stretch a step that would leave a sliver.
            if t + 1.01 * h >= b {
                stepper.set_h(b - t);
            }
            attempts += 1;
            let res = stepper.attempt(sys);
            if sys.faulted() {
                return Err(fail(fault_kind(), sol));
            }
            let attempt = match res {
                Ok(at) => at,
                Err(kind) => return Err(fail(kind, sol)),
            };
            sol.stats.lu_decompositions += attempt.lu;
            if !attempt.accepted {
                sol.stats.rejected_steps += 1;
                continue;
            }
            sol.stats.accepted_steps += 1;
            let t_method = stepper.t();
            let done = b - t_method <= snap;
            let t_rec = if done { b } else { t_method };
            let y = stepper.y().to_vec();
            if y.iter().any(|v| !v.is_finite()) {
                sys.set_fault(NonFiniteQuantity::State, t_rec, &y);
                return Err(fail(fault_kind(), sol));
            }
            // Dense output on the requested grid.
            while gi < grid.len() && grid[gi] <= t_rec {
                let tg = grid[gi];
                if tg >= t_method {
                    sol.push(tg, &y);
                } else {
                    let tc = tg.max(stepper.t_prev());
                    match stepper.dense(tc) {
                        Ok(yg) => sol.push(tg, &yg),
                        Err(kind) => return Err(fail(kind, sol)),
                    }
                }
                gi += 1;
            }
            sol.step_times.push(t_rec);
            if record_steps {
                sol.push(t_rec, &y);
            }
            if done {
                x = y;
                break;
            }
        }
    }
    // Grid points within rounding above t1.
    while gi < grid.len() {
        sol.push(grid[gi], &x);
        gi += 1;
    }
    finish(&mut sol);
    Ok(sol)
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

// ----------------------------------------------------------------------------------
// DOPRI5 (after Hairer, Nørsett & Wanner, Solving ODEs I, and their code DOPRI5)
// ----------------------------------------------------------------------------------

mod dp5 {
    pub const C2: f64 = 0.2;
    pub const C3: f64 = 0.3;
    pub const C4: f64 = 0.8;
    pub const C5: f64 = 8.0 / 9.0;
    pub const A21: f64 = 0.2;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    pub const A71: f64 = 35.0 / 384.0;
    pub const A73: f64 = 500.0 / 1113.0;
    pub const A74: f64 = 125.0 / 192.0;
    pub const A75: f64 = -2187.0 / 6784.0;
    pub const A76: f64 = 11.0 / 84.0;
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
    pub const D1: f64 = -12715105075.0 / 11282082432.0;
    pub const D3: f64 = 87487479700.0 / 32700410799.0;
    pub const D4: f64 = -10690763975.0 / 1880347072.0;
    pub const D5: f64 = 701980252875.0 / 199316789632.0;
    pub const D6: f64 = -1453857185.0 / 822651844.0;
    pub const D7: f64 = 69997945.0 / 29380423.0;
}

struct Dopri5 {
    rtol: f64,
    atol: f64,
    h0: Option<f64>,
    h_max_opt: Option<f64>,
    h_max: f64,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    h_last: f64,
    y: Vec<f64>,
    k: [Vec<f64>; 7],
    ys: Vec<f64>,
    y1: Vec<f64>,
    cont: [Vec<f64>; 5],
    facold: f64,
    reject: bool,
}

impl Dopri5 {
    const SAFE: f64 = 0.9;
    const BETA: f64 = 0.04;
    const FAC_MIN: f64 = 0.2;
    const FAC_MAX: f64 = 10.0;

    fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            rtol: opts.rtol,
            atol: opts.atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_last: 0.0,
            y: Vec::new(),
            k: Default::default(),
            ys: Vec::new(),
            y1: Vec::new(),
            cont: Default::default(),
            facold: 1e-4,
            reject: false,
        }
    }
}

impl<F, J> Stepper<F, J> for Dopri5
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind> {
        let n = x.len();
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y = x.to_vec();
        for k in &mut self.k {
            *k = vec![0.0; n];
        }
        for c in &mut self.cont {
            *c = vec![0.0; n];
        }
        self.ys = vec![0.0; n];
        self.y1 = vec![0.0; n];
        self.facold = 1e-4;
        self.reject = false;
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
        let mut k1 = std::mem::take(&mut self.k[0]);
        sys.rhs(a, x, &mut k1);
        self.k[0] = k1;
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(sys, a, x, &self.k[0], 5.0, self.rtol, self.atol, self.h_max),
        };
        self.h_last = self.h;
        Ok(0)
    }

    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        use dp5::*;
        let n = self.y.len();
        let (t, h) = (self.t, self.h);
        if h.is_nan()
            || h <= 0.0
            || (h < 10.0 * f64::EPSILON * t.abs().max(1.0) && t + h < self.t_end)
        {
            return Err(OdeErrorKind::StepSizeTooSmall { t });
        }
        let y = &self.y;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let ys = &mut self.ys;
        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, ys, k2);
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, ys, k3);
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, ys, k4);
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, ys, k5);
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        let t_new = if (t + h - self.t_end).abs() <= snap_distance(t, self.t_end) {
            self.t_end
        } else {
            t + h
        };
        sys.rhs(t_new, ys, k6);
        let y1 = &mut self.y1;
        for i in 0..n {
            y1[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        sys.rhs(t_new, y1, k7);
        if sys.faulted() {
            return Ok(Attempt {
                accepted: false,
                lu: 0,
            });
        }
        // Error estimate (RMS over components).
        let mut err = 0.0;
        for i in 0..n {
            let sk = self.atol + self.rtol * y[i].abs().max(y1[i].abs());
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            err += (e / sk).powi(2);
        }
        let err = (err / n as f64).sqrt();
        if !err.is_finite() {
            return Err(OdeErrorKind::Method {
                t,
                message: "non-finite error estimate".into(),
            });
        }
        // PI step-size control (Hairer's DOPRI5 defaults).
        let expo1 = 0.2 - Self::BETA * 0.75;
        let fac11 = err.powf(expo1);
        let fac = (fac11 / self.facold.powf(Self::BETA) / Self::SAFE)
            .clamp(1.0 / Self::FAC_MAX, 1.0 / Self::FAC_MIN);
        let mut h_new = h / fac;
        if err <= 1.0 {
            self.facold = err.max(1e-4);
            // Dense output coefficients.
            for i in 0..n {
                let ydiff = y1[i] - y[i];
                let bspl = h * k1[i] - ydiff;
                self.cont[0][i] = y[i];
                self.cont[1][i] = ydiff;
                self.cont[2][i] = bspl;
                self.cont[3][i] = ydiff - h * k7[i] - bspl;
                self.cont[4][i] = h
                    * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            }
            std::mem::swap(k1, k7);
            std::mem::swap(&mut self.y, &mut self.y1);
            self.t_prev = t;
            self.t = t_new;
            self.h_last = h;
            h_new = h_new.min(self.h_max);
            if self.reject {
                h_new = h_new.min(h);
            }
            self.reject = false;
            self.h = h_new;
            Ok(Attempt {
                accepted: true,
                lu: 0,
            })
        } else {
            h_new = h / (fac11 / Self::SAFE).min(1.0 / Self::FAC_MIN);
            self.reject = true;
            self.h = h_new;
            Ok(Attempt {
                accepted: false,
                lu: 0,
            })
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn set_h(&mut self, h: f64) {
        self.h = h;
    }
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind> {
        let s = ((t - self.t_prev) / self.h_last).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let c = &self.cont;
        Ok((0..self.y.len())
            .map(|i| c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i]))))
            .collect())
    }
}

// ----------------------------------------------------------------------------------
// DOP853 (after Hairer's DOP853; coefficients from differential-equations' tableau)
// ----------------------------------------------------------------------------------

struct Dop853 {
    tab: ButcherTableau<f64, 12, 16>,
    rtol: f64,
    atol: f64,
    h0: Option<f64>,
    h_max_opt: Option<f64>,
    h_max: f64,
    dense_wanted: bool,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    h_last: f64,
    y: Vec<f64>,
    /// 12 stages, f at the new point (index 12), 3 dense-output stages (13..16).
    k: Vec<Vec<f64>>,
    ys: Vec<f64>,
    y1: Vec<f64>,
    cont: [Vec<f64>; 8],
    facold: f64,
    reject: bool,
}

impl Dop853 {
    const SAFE: f64 = 0.9;
    const FAC_MIN: f64 = 0.333;
    const FAC_MAX: f64 = 6.0;

    fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            tab: ButcherTableau::<f64, 12, 16>::dop853(),
            rtol: opts.rtol,
            atol: opts.atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            dense_wanted: matches!(opts.output, Output::Grid(_)),
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_last: 0.0,
            y: Vec::new(),
            k: Vec::new(),
            ys: Vec::new(),
            y1: Vec::new(),
            cont: Default::default(),
            facold: 1e-4,
            reject: false,
        }
    }

    /// `ys = y + h Σ_{j<i} a[i][j] k[j]`.
    fn stage_state(&mut self, i: usize, h: f64) {
        let n = self.y.len();
        for (m, v) in self.ys.iter_mut().enumerate().take(n) {
            let mut acc = 0.0;
            for j in 0..i {
                let aij = self.tab.a[i][j];
                if aij != 0.0 {
                    acc += aij * self.k[j][m];
                }
            }
            *v = self.y[m] + h * acc;
        }
    }
}

impl<F, J> Stepper<F, J> for Dop853
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind> {
        let n = x.len();
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y = x.to_vec();
        self.k = vec![vec![0.0; n]; 16];
        for c in &mut self.cont {
            *c = vec![0.0; n];
        }
        self.ys = vec![0.0; n];
        self.y1 = vec![0.0; n];
        self.facold = 1e-4;
        self.reject = false;
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
        sys.rhs(a, x, &mut self.k[0]);
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(sys, a, x, &self.k[0], 8.0, self.rtol, self.atol, self.h_max),
        };
        self.h_last = self.h;
        Ok(0)
    }

    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        let n = self.y.len();
        let (t, h) = (self.t, self.h);
        if h.is_nan()
            || h <= 0.0
            || (h < 10.0 * f64::EPSILON * t.abs().max(1.0) && t + h < self.t_end)
        {
            return Err(OdeErrorKind::StepSizeTooSmall { t });
        }
        let t_new = if (t + h - self.t_end).abs() <= snap_distance(t, self.t_end) {
            self.t_end
        } else {
            t + h
        };
        for i in 1..12 {
            self.stage_state(i, h);
            let ti = if i == 11 {
                t_new
            } else {
                t + self.tab.c[i] * h
            };
            let mut ki = std::mem::take(&mut self.k[i]);
            sys.rhs(ti, &self.ys, &mut ki);
            self.k[i] = ki;
        }
        // 8th-order solution and its increment direction Σ b_j k_j.
        let mut yseg = vec![0.0; n];
        for (m, v) in yseg.iter_mut().enumerate() {
            *v = (0..12).map(|j| self.tab.b[j] * self.k[j][m]).sum();
            self.y1[m] = self.y[m] + h * *v;
        }
        let mut k12 = std::mem::take(&mut self.k[12]);
        sys.rhs(t_new, &self.y1, &mut k12);
        self.k[12] = k12;
        if sys.faulted() {
            return Ok(Attempt {
                accepted: false,
                lu: 0,
            });
        }
        // Error estimate: 5th-order (er) and 3rd-order (bh) embedded estimates.
        let er = self.tab.er.expect("dop853 has error coefficients");
        let bh = self.tab.bh.expect("dop853 has embedded weights");
        let (mut err, mut err2) = (0.0, 0.0);
        for (m, &seg) in yseg.iter().enumerate() {
            let sk = self.atol + self.rtol * self.y[m].abs().max(self.y1[m].abs());
            let e3 = seg - (0..12).map(|j| bh[j] * self.k[j][m]).sum::<f64>();
            let e5: f64 = (0..12).map(|j| er[j] * self.k[j][m]).sum();
            err2 += (e3 / sk).powi(2);
            err += (e5 / sk).powi(2);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let err = h * err * (1.0 / (n as f64 * deno)).sqrt();
        if !err.is_finite() {
            return Err(OdeErrorKind::Method {
                t,
                message: "non-finite error estimate".into(),
            });
        }
        let fac11 = err.powf(1.0 / 8.0);
        let fac = (fac11 / Self::SAFE).clamp(1.0 / Self::FAC_MAX, 1.0 / Self::FAC_MIN);
        let mut h_new = h / fac;
        if err <= 1.0 {
            self.facold = err.max(1e-4);
            if self.dense_wanted {
                // Three extra stages for the 7th-order continuous extension.
                for i in 13..16 {
                    self.stage_state(i, h);
                    let mut ki = std::mem::take(&mut self.k[i]);
                    sys.rhs(t + self.tab.c[i] * h, &self.ys, &mut ki);
                    self.k[i] = ki;
                }
                if sys.faulted() {
                    return Ok(Attempt {
                        accepted: false,
                        lu: 0,
                    });
                }
                let bi = self.tab.bi.expect("dop853 has dense coefficients");
                for m in 0..n {
                    let ydiff = self.y1[m] - self.y[m];
                    let bspl = h * self.k[0][m] - ydiff;
                    self.cont[0][m] = self.y[m];
                    self.cont[1][m] = ydiff;
                    self.cont[2][m] = bspl;
                    self.cont[3][m] = ydiff - h * self.k[12][m] - bspl;
                    for (r, row) in bi.iter().enumerate().take(8).skip(4) {
                        self.cont[r][m] = h * (0..16).map(|j| row[j] * self.k[j][m]).sum::<f64>();
                    }
                }
            }
            self.k.swap(0, 12);
            std::mem::swap(&mut self.y, &mut self.y1);
            self.t_prev = t;
            self.t = t_new;
            self.h_last = h;
            h_new = h_new.min(self.h_max);
            if self.reject {
                h_new = h_new.min(h);
            }
            self.reject = false;
            self.h = h_new;
            Ok(Attempt {
                accepted: true,
                lu: 0,
            })
        } else {
            h_new = h / (fac11 / Self::SAFE).min(1.0 / Self::FAC_MIN);
            self.reject = true;
            self.h = h_new;
            Ok(Attempt {
                accepted: false,
                lu: 0,
            })
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn set_h(&mut self, h: f64) {
        self.h = h;
    }
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind> {
        if !self.dense_wanted {
            return Err(OdeErrorKind::Method {
                t,
                message: "dense output was not prepared".into(),
            });
        }
        let s = ((t - self.t_prev) / self.h_last).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let c = &self.cont;
        Ok((0..self.y.len())
            .map(|i| {
                let conpar = c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]));
                c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * conpar)))
            })
            .collect())
    }
}

// ----------------------------------------------------------------------------------
// Radau IIA, 3 stages, order 5 (after Hairer & Wanner, Solving ODEs II, and RADAU5)
// ----------------------------------------------------------------------------------

mod rd5 {
    const S6: f64 = 2.449_489_742_783_178; // √6
    pub const C1: f64 = (4.0 - S6) / 10.0;
    pub const C2: f64 = (4.0 + S6) / 10.0;
    pub const C1M1: f64 = C1 - 1.0;
    pub const C2M1: f64 = C2 - 1.0;
    pub const C1MC2: f64 = C1 - C2;
    /// Butcher matrix of Radau IIA (order 5).
    pub const A: [[f64; 3]; 3] = [
        [
            (88.0 - 7.0 * S6) / 360.0,
            (296.0 - 169.0 * S6) / 1800.0,
            (-2.0 + 3.0 * S6) / 225.0,
        ],
        [
            (296.0 + 169.0 * S6) / 1800.0,
            (88.0 + 7.0 * S6) / 360.0,
            (-2.0 - 3.0 * S6) / 225.0,
        ],
        [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0],
    ];
    /// Error-estimate coefficients (RADAU5: DD1, DD2, DD3).
    pub const DD1: f64 = -(13.0 + 7.0 * S6) / 3.0;
    pub const DD2: f64 = (-13.0 + 7.0 * S6) / 3.0;
    pub const DD3: f64 = -1.0 / 3.0;
}

struct Radau5 {
    // settings
    rtol: f64,
    atol: f64,
    h0: Option<f64>,
    h_max_opt: Option<f64>,
    h_max: f64,
    fnewt: f64,
    u1: f64,
    // state
    n: usize,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    h_old: f64,
    y: Vec<f64>,
    f0: Vec<f64>,
    z: Vec<f64>, // 3n stage increments
    cont: [Vec<f64>; 4],
    has_cont: bool,
    jac: DMatrix<f64>,
    jac_fresh: bool,
    need_jac: bool,
    lu_newton: Option<LU<f64, Dyn, Dyn>>,
    lu_err: Option<LU<f64, Dyn, Dyn>>,
    h_lu: f64,
    first: bool,
    reject: bool,
    faccon: f64,
    theta: f64,
    hacc: f64,
    erracc: f64,
    n_accepted: usize,
    n_singular: usize,
}

impl Radau5 {
    const NIT: usize = 7;
    const SAFE: f64 = 0.9;
    const THET: f64 = 0.001;
    const FACL: f64 = 5.0;
    const FACR: f64 = 0.125;
    const QUOT1: f64 = 1.0;
    const QUOT2: f64 = 1.2;

    fn new(opts: &AdaptiveOptions, n: usize) -> Self {
        // Tolerance mapping as in RADAU5.
        let rtol = 0.1 * opts.rtol.powf(2.0 / 3.0);
        let atol = rtol * (opts.atol / opts.rtol);
        let uround = f64::EPSILON / 2.0;
        let fnewt = (10.0 * uround / rtol).max(0.03f64.min(rtol.sqrt()));
        // u1 = 1/γ, γ the real eigenvalue of A.
        let cbrt81 = 81f64.cbrt();
        let cbrt9 = 9f64.cbrt();
        let u1 = 30.0 / (6.0 + cbrt81 - cbrt9);
        Self {
            rtol,
            atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            fnewt,
            u1,
            n,
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_old: 0.0,
            y: vec![0.0; n],
            f0: vec![0.0; n],
            z: vec![0.0; 3 * n],
            cont: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            has_cont: false,
            jac: DMatrix::zeros(n, n),
            jac_fresh: false,
            need_jac: true,
            lu_newton: None,
            lu_err: None,
            h_lu: f64::NAN,
            first: true,
            reject: false,
            faccon: 1.0,
            theta: 1.0,
            hacc: 0.0,
            erracc: 0.0,
            n_accepted: 0,
            n_singular: 0,
        }
    }

    fn scal(&self) -> Vec<f64> {
        self.y
            .iter()
            .map(|v| self.atol + self.rtol * v.abs())
            .collect()
    }

    /// Newton failure: halve the step and retry (Jacobian refreshed if it is old).
    fn unexpected_rejection(&mut self) -> Attempt {
        self.h *= 0.5;
        self.reject = true;
        if !self.jac_fresh {
            self.need_jac = true;
        }
        Attempt {
            accepted: false,
            lu: 0,
        }
    }

    /// Factorizes `I − h (A ⊗ J)` and `(u1/h) I − J`; `false` if singular.
    fn factorize(&mut self) -> bool {
        let n = self.n;
        let h = self.h;
        let mut m = DMatrix::<f64>::identity(3 * n, 3 * n);
        for (bi, arow) in rd5::A.iter().enumerate() {
            for (bj, &aij) in arow.iter().enumerate() {
                for r in 0..n {
                    for c in 0..n {
                        m[(bi * n + r, bj * n + c)] -= h * aij * self.jac[(r, c)];
                    }
                }
            }
        }
        let mut e1 = -self.jac.clone();
        for i in 0..n {
            e1[(i, i)] += self.u1 / h;
        }
        let lu_n = m.lu();
        let lu_e = e1.lu();
        self.h_lu = h;
        let ok = lu_n.is_invertible() && lu_e.is_invertible();
        self.lu_newton = Some(lu_n);
        self.lu_err = Some(lu_e);
        ok
    }
}

impl<F, J> Stepper<F, J> for Radau5
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind> {
        let n = self.n;
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y.copy_from_slice(x);
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
        sys.rhs(a, x, &mut self.f0);
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(sys, a, x, &self.f0, 5.0, self.rtol, self.atol, self.h_max),
        };
        self.z = vec![0.0; 3 * n];
        self.has_cont = false;
        self.need_jac = true;
        self.jac_fresh = false;
        self.lu_newton = None;
        self.lu_err = None;
        self.h_lu = f64::NAN;
        self.first = true;
        self.reject = false;
        self.faccon = 1.0;
        self.theta = 1.0;
        self.n_accepted = 0;
        self.n_singular = 0;
        Ok(0)
    }

    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        use rd5::*;
        let n = self.n;
        let t = self.t;
        if self.h.is_nan()
            || self.h <= 0.0
            || (self.h < 10.0 * f64::EPSILON * t.abs().max(1.0) && t + self.h < self.t_end)
        {
            return Err(OdeErrorKind::StepSizeTooSmall { t });
        }
        let mut lu_count = 0;
        if self.need_jac {
            let mut jm = std::mem::replace(&mut self.jac, DMatrix::zeros(0, 0));
            sys.jacobian_into(t, &self.y, &mut jm);
            self.jac = jm;
            self.jac_fresh = true;
            self.need_jac = false;
            self.h_lu = f64::NAN;
            if sys.faulted() {
                return Ok(Attempt {
                    accepted: false,
                    lu: 0,
                });
            }
        }
        if self.h != self.h_lu || self.lu_newton.is_none() {
            lu_count += 2;
            if !self.factorize() {
                self.n_singular += 1;
                if self.n_singular >= 5 {
                    return Err(OdeErrorKind::Method {
                        t,
                        message: "singular iteration matrix in Radau IIA (5 times in a row)".into(),
                    });
                }
                let mut at = self.unexpected_rejection();
                at.lu = lu_count;
                return Ok(at);
            }
            self.n_singular = 0;
        }
        let h = self.h;
        let scal = self.scal();
        let scal3: Vec<f64> = (0..3 * n).map(|i| scal[i % n]).collect();

        // Starting values: extrapolated collocation polynomial, or zero.
        if self.first || !self.has_cont {
            self.z.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let c3q = h / self.h_old;
            let cq = [C1 * c3q, C2 * c3q, c3q];
            for (s, &q) in cq.iter().enumerate() {
                for i in 0..n {
                    let (ak1, ak2, ak3) = (self.cont[1][i], self.cont[2][i], self.cont[3][i]);
                    self.z[s * n + i] = q * (ak1 + (q - C2M1) * (ak2 + (q - C1M1) * ak3));
                }
            }
        }

        // Simplified Newton iteration on Z − h (A ⊗ I) F(Z) = 0.
        self.faccon = self.faccon.max(f64::EPSILON / 2.0).powf(0.8);
        self.theta = Self::THET.abs();
        let lu_newton = self.lu_newton.as_ref().expect("factorized");
        let mut newt = 0usize;
        let mut dynold = 0.0f64;
        let mut thqold = 0.0f64;
        let mut fz = vec![0.0; 3 * n];
        let mut ys = vec![0.0; n];
        let tc = [t + C1 * h, t + C2 * h, t + h];
        loop {
            if newt >= Self::NIT {
                let mut at = self.unexpected_rejection();
                at.lu = lu_count;
                return Ok(at);
            }
            for s in 0..3 {
                for (i, v) in ys.iter_mut().enumerate() {
                    *v = self.y[i] + self.z[s * n + i];
                }
                sys.rhs(tc[s], &ys, &mut fz[s * n..(s + 1) * n]);
            }
            if sys.faulted() {
                return Ok(Attempt {
                    accepted: false,
                    lu: lu_count,
                });
            }
            // rhs = −(Z − h (A ⊗ I) F)
            let mut rhs = DVector::<f64>::zeros(3 * n);
            for s in 0..3 {
                for i in 0..n {
                    let af: f64 = (0..3).map(|q| A[s][q] * fz[q * n + i]).sum();
                    rhs[s * n + i] = h * af - self.z[s * n + i];
                }
            }
            let Some(dz) = lu_newton.solve(&rhs) else {
                let mut at = self.unexpected_rejection();
                at.lu = lu_count;
                return Ok(at);
            };
            newt += 1;
            let dyno = rms_scaled(dz.as_slice(), &scal3);
            if !dyno.is_finite() {
                let mut at = self.unexpected_rejection();
                at.lu = lu_count;
                return Ok(at);
            }
            if newt > 1 && newt < Self::NIT {
                let thq = dyno / dynold;
                self.theta = if newt == 2 {
                    thq
                } else {
                    (thq * thqold).sqrt()
                };
                thqold = thq;
                if self.theta < 0.99 {
                    self.faccon = self.theta / (1.0 - self.theta);
                    let remaining = (Self::NIT - 1 - newt) as i32;
                    let dyth = self.faccon * dyno * self.theta.powi(remaining) / self.fnewt;
                    if dyth >= 1.0 {
                        // Convergence too slow for this step: shrink it.
                        let qnewt = dyth.clamp(1e-4, 20.0);
                        let hhfac = 0.8 * qnewt.powf(-1.0 / (4.0 + remaining as f64));
                        self.h *= hhfac;
                        self.reject = true;
                        return Ok(Attempt {
                            accepted: false,
                            lu: lu_count,
                        });
                    }
                } else {
                    let mut at = self.unexpected_rejection();
                    at.lu = lu_count;
                    return Ok(at);
                }
            }
            dynold = dyno.max(f64::EPSILON / 2.0);
            for (zi, dzi) in self.z.iter_mut().zip(dz.iter()) {
                *zi += dzi;
            }
            if self.faccon * dyno <= self.fnewt {
                break;
            }
        }

        // Error estimate: err = ((u1/h) I − J)⁻¹ (f0 + (DD1 z1 + DD2 z2 + DD3 z3)/h).
        let lu_err = self.lu_err.as_ref().expect("factorized");
        let f2: Vec<f64> = (0..n)
            .map(|i| (DD1 * self.z[i] + DD2 * self.z[n + i] + DD3 * self.z[2 * n + i]) / h)
            .collect();
        let estimate = |base: &[f64]| -> Option<(DVector<f64>, f64)> {
            let v = DVector::from_iterator(n, (0..n).map(|i| base[i] + f2[i]));
            let e = lu_err.solve(&v)?;
            let err = rms_scaled(e.as_slice(), &scal).max(1e-10);
            Some((e, err))
        };
        let Some((e, mut err)) = estimate(&self.f0) else {
            let mut at = self.unexpected_rejection();
            at.lu = lu_count;
            return Ok(at);
        };
        if err >= 1.0 && (self.first || self.reject) {
            let yt: Vec<f64> = (0..n).map(|i| self.y[i] + e[i]).collect();
            let mut f1 = vec![0.0; n];
            sys.rhs(t, &yt, &mut f1);
            if sys.faulted() {
                return Ok(Attempt {
                    accepted: false,
                    lu: lu_count,
                });
            }
            match estimate(&f1) {
                Some((_, e2)) => err = e2,
                None => {
                    let mut at = self.unexpected_rejection();
                    at.lu = lu_count;
                    return Ok(at);
                }
            }
        }
        if !err.is_finite() {
            let mut at = self.unexpected_rejection();
            at.lu = lu_count;
            return Ok(at);
        }

        // Step-size proposal.
        let cfac = Self::SAFE * (1.0 + 2.0 * Self::NIT as f64);
        let fac = Self::SAFE.min(cfac / (newt as f64 + 2.0 * Self::NIT as f64));
        let mut quot = (err.powf(0.25) / fac).clamp(Self::FACR, Self::FACL);
        let mut h_new = h / quot;
        if err < 1.0 {
            // Accepted.
            self.first = false;
            self.n_accepted += 1;
            if self.n_accepted > 1 {
                // Predictive controller of Gustafsson.
                let facgus = ((self.hacc / h) * (err * err / self.erracc).powf(0.25) / Self::SAFE)
                    .clamp(Self::FACR, Self::FACL);
                quot = quot.max(facgus);
                h_new = h / quot;
            }
            self.hacc = h;
            self.erracc = err.max(1e-2);
            let t_new = if (t + h - self.t_end).abs() <= snap_distance(t, self.t_end) {
                self.t_end
            } else {
                t + h
            };
            // New state and collocation polynomial (dense output).
            for i in 0..n {
                let (z1, z2, z3) = (self.z[i], self.z[n + i], self.z[2 * n + i]);
                self.y[i] += z3;
                let c1 = (z2 - z3) / C2M1;
                let ak = (z1 - z2) / C1MC2;
                let acont3 = (ak - z1 / C1) / C2;
                let c2 = (ak - c1) / C1M1;
                self.cont[0][i] = self.y[i];
                self.cont[1][i] = c1;
                self.cont[2][i] = c2;
                self.cont[3][i] = c2 - acont3;
            }
            self.has_cont = true;
            self.h_old = h;
            self.t_prev = t;
            self.t = t_new;
            self.jac_fresh = false;
            let mut f0 = std::mem::take(&mut self.f0);
            sys.rhs(t_new, &self.y, &mut f0);
            self.f0 = f0;
            h_new = h_new.min(self.h_max);
            if self.reject {
                h_new = h_new.min(h);
            }
            self.reject = false;
            let qt = h_new / h;
            if self.theta <= Self::THET && (Self::QUOT1..=Self::QUOT2).contains(&qt) {
                // Keep h, Jacobian and LU.
            } else {
                self.h = h_new;
                if self.theta > Self::THET {
                    self.need_jac = true;
                }
            }
            Ok(Attempt {
                accepted: true,
                lu: lu_count,
            })
        } else {
            // Rejected by the error test.
            self.reject = true;
            if self.first {
                self.h *= 0.1;
            } else {
                self.h = h_new;
            }
            if !self.jac_fresh {
                self.need_jac = true;
            }
            Ok(Attempt {
                accepted: false,
                lu: lu_count,
            })
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn set_h(&mut self, h: f64) {
        self.h = h;
    }
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind> {
        use rd5::*;
        let s = ((t - self.t) / self.h_old).clamp(-1.0, 0.0);
        let c = &self.cont;
        Ok((0..self.n)
            .map(|i| c[0][i] + s * (c[1][i] + (s - C2M1) * (c[2][i] + (s - C1M1) * c[3][i])))
            .collect())
    }
}
