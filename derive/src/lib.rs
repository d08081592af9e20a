//! # lagrangen-derive
//!
//! Reads a planar mechanism file, forms T, V and L for every body, and
//! derives the Euler–Lagrange equations M(q)·q̈ + h(q, q̇) = Q(q, u), the
//! state-space right-hand side f(x, u) with x = [q, q̇], its Jacobians, and
//! the linearization at named equilibria. [symbolica](https://symbolica.io),
//! on a single symbolica thread ([`algebra::sym::run`]), parses, cancels
//! rational functions, and expands and differentiates what the native
//! algebra declines; [`algebra::poly`] does the polynomial bulk natively
//! with symbolica's forms, [`algebra::diff`] differentiates every shape but
//! `tan`, and `simplify` applies sin² + cos² = 1.
//!
//! The pipeline is a straight line: [`Model::load`] (parse and validate) →
//! [`derive()`] (derive and simplify) → [`Derivation`] (the result, in the
//! owned [`Expr`] form that the code generator consumes).

// `!(x > 0.0)` is how a check is written so that NaN fails it; the
// partial_cmp form the lint suggests hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Matrix code indexes as its formulas do (M[i][j], ∂M_ij/∂q_k).
#![allow(clippy::needless_range_loop)]

pub mod algebra;
pub mod calculus;
pub mod checks;
pub mod derivation;
pub mod error;
pub mod ident;
pub mod helper_thread;
pub mod lagrange;
pub mod limits;
pub mod linearize;
pub mod lower;
pub mod model;
pub mod pipeline;
pub mod queue;
pub mod readable;
pub mod report;
pub mod text;
pub mod tree;
pub mod units;

pub use error::{ErrorKind, ModelError};
pub use algebra::expr::{Expr, Func, Rational, Symbol};
pub use derivation::{Derivation, Joint, JointKind, KinematicTree, Linearization, Stability};
pub use pipeline::{Linearized, derive, derive_beside};
pub use model::{Model, read_text as read_model_text};

/// Loads a mechanism file and derives its equations of motion.
pub fn load_and_derive(path: impl AsRef<std::path::Path>) -> Result<Derivation, ModelError> {
    derive(&Model::load(path)?)
}
