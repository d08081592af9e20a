//! lagrangen-study: simulation and LQR control of any mechanism behind the
//! generated `Mechanism` trait, a generated module or a run-time model alike.
//!
//! - [`simulate`]: a trajectory under inputs that are functions of time,
//!   its outputs, energy and power balance, written as CSV with units,
//!   SVG/PNG figures and a report (`lagrangen simulate`), with the
//!   mechanism in motion ([`motion`]: an animated SVG and a strip of frames).
//! - [`lqr`]: the LQR design at a named equilibrium, the nonlinear closed
//!   loop from a perturbed state or tracking a reference, and Monte Carlo
//!   robustness over perturbed plants (`lagrangen lqr`).
//! - [`verdict`]: whether a loop is asymptotically stable, bounded or
//!   diverges, from its own poles and a run over a horizon they choose.
//!
//! The numerics are `lagrangen-numerics`, the figures `lagrangen-plot`.

mod error;
pub mod lqr;
pub mod motion;
pub mod simulate;
pub mod verdict;

pub use error::StudyError;
