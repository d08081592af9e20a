//! lagrangen-numerics: the numerical methods of simulation and control,
//! on nalgebra (and lagrangen-syntax, which reads functions of time).
//!
//! - [`ode`]: adaptive DOPRI5 and DOP853 (explicit), Radau IIA of order 5
//!   (implicit, for stiff closed loops) and fixed-step RK4, with dense
//!   output, breakpoints where the right-hand side switches, and step
//!   statistics. Each method has its own module.
//! - [`riccati`]: the continuous algebraic Riccati equation (CARE) and the
//!   LQR gain, controllability, residuals.
//! - [`signal`]: the square wave of the paper's air force (eq. 13) and its
//!   switching times.
//! - [`timefn`]: functions of time `t` (seconds) parsed from text, as the
//!   command line's `--input` and `--track` take them.
//!
//! Nothing here knows about mechanisms: the right-hand sides are closures
//! of `(t, x)`. Simulation of a `Mechanism` lives in `lagrangen-study`.

pub mod ode;
pub mod riccati;
pub mod signal;
pub mod timefn;
