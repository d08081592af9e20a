//! Generated equations of motion for every model in `models/`, one module
//! per model. Regenerate with `cargo run -- gen`; a test fails when the
//! committed files are stale.
//!
//! No dependencies; builds as `#![no_std]` with
//! `--no-default-features --features libm`.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

mod m;

pub mod double_pendulum;
pub mod pendulum_cart_6;
pub mod prbm;
pub mod slider_crank;
pub mod triple_pendulum;
