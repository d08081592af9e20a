//! # lagrangen-runtime
//!
//! The run-time support of the equations of motion that lagrangen
//! generates, as `prost` is to `prost-build`: every generated module, in
//! the committed `lagrangen-generated` crate, in a crate written by
//! `lagrangen gen --crate` or in a build script's `OUT_DIR`, implements the
//! traits of this one crate, so that every tool written against them
//! (simulation, control, FMUs) accepts any model, a user's included.
//!
//! - [`Mechanism`]: the equations M(q)·q̈ + h(q, q̇) = Q(q, u) in state-space
//!   form ẋ = f(x, u), x = [q, q̇], with their exact Jacobians, mass matrix,
//!   energy, outputs and linearizations; [`Kind`] and [`Variable`] name
//!   what the slices hold.
//! - [`Parameters`]: a model's parameter values, by name, with
//!   [`ParamError`] for the values it refuses.
//! - [`domain`]: the one rule by which `Params::validate` (generated or run
//!   time) and the derivation's own check decide that parameter values give
//!   a real mechanism over the coordinates' ranges.
//! - [`math`]: the math functions the generated code calls (std's, or libm's
//!   with the `libm` feature), and [`linalg`], the solves with the mass
//!   matrix that larger generated models run in loops.
//! - [`rng`]: the one seeded random generator of the project (domain
//!   samples, Monte Carlo draws, tests).
//!
//! No dependencies but the optional `libm`, no allocation, no `unsafe`;
//! `no_std` (the `std` feature, on by default, only selects std's math).
//! It never depends on symbolica, and neither does anything that uses it.
//!
//! Names: every item is CamelCase or snake_case in a module of its own;
//! generated modules refer to this crate as `::lagrangen_runtime`, which no
//! model name can shadow.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

#[cfg(not(any(feature = "std", feature = "libm")))]
compile_error!("lagrangen-runtime needs its `std` feature (the default) or its `libm` feature for the math functions");

pub mod domain;
pub mod linalg;
pub mod math;
mod mechanism;
mod parameters;
pub mod rng;
pub mod slices;

pub use domain::DomainProblem;
pub use mechanism::{Kind, Mechanism, Shape, ShapeKind, UnknownName, Variable};
pub use parameters::{ParamError, Parameters};

/// The version of this crate, which generated code is written against.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
