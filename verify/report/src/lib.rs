//! # lagrangen-report
//!
//! What the studies (`lagrangen simulate`, `lagrangen lqr`, the paper job)
//! write for people and programs to read, written one way everywhere:
//! - [`csv`]: tables with every number at full precision (the shortest
//!   decimal that reads back to the same `f64`) and every column's unit in
//!   its header.

pub mod csv;
pub mod mathml;
pub mod page;

pub use csv::{Cell, Table};
