//! # lagrangen-ir
//!
//! The equations of a mechanism as data, between the symbolic derivation
//! and everything that runs or prints them: lagrangen-derive lowers its
//! expressions into a [`Dag`] of machine operations (hash-consed, so a
//! subexpression shared by several entries of M, h or their Jacobians is
//! one node), names the roots in a [`Program`], and
//! - lagrangen-codegen prints the DAG as Rust;
//! - lagrangen-interp runs it on a [`Tape`] (the run-time model);
//! - the derivation's own domain check runs it on a [`Tape`] too, several
//!   points at once and with every operation checked for its real domain.
//!
//! [`forward`] differentiates nodes in forward mode, inside the same DAG.
//!
//! Nothing here knows symbols, units or models: a [`Node::Var`] is a name
//! that the caller maps to a value. No dependency on any other lagrangen
//! crate, and none on symbolica.

pub mod dag;
pub mod forward;
pub mod func;
pub mod program;
pub mod tape;

pub use dag::{Dag, Id, Node, reachable};
pub use func::Func;
pub use program::Program;
pub use tape::{DomainLeft, Plan, Slot, Tape, UnknownVar};
