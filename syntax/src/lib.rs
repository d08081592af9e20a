//! # lagrangen-syntax
//!
//! The one number scanner and the one expression reader of lagrangen's
//! text languages, so that a number or an expression means the same
//! wherever lagrangen reads one.
//!
//! - [`scan`]: the literal at a position of a text (`12`, `0.04`,
//!   `2.5e-3`, and with [`Notation::PRINTED`] `0,056`), with its span, its
//!   nearest `f64` and its exact value as decimal digits and a power of ten.
//! - [`read`]: text → [`Tree`], the syntax tree of numbers, names, signs,
//!   `+ - * / ^` (usual precedence, `^` right-associative and above the
//!   signs: `-2^2` is `-(2^2)`), parentheses and calls `name(arg, …)`, with
//!   the byte span of every node; bounded in depth and size by the caller
//!   ([`Bounds`]), so that hostile text can neither overflow the stack nor
//!   run long; its error ([`ReadError`]) says what is wrong and where.
//!   [`read_checked`] applies the caller's own rules ([`Check`]) to each
//!   part as it is read.
//!
//! The languages that use them, and what each adds on top:
//!
//! - **Expressions of a mechanism file** (lagrangen-derive): `limits` reads
//!   them with juxtaposition as a product and calls of several arguments
//!   (the grammar of symbolica's parser, which parses the text afterwards),
//!   nested at most 32 levels and 2 048 nodes, and adds the bounds on
//!   exponents and literal digits and the evaluation of every constant
//!   subexpression, reporting a non-finite one ("division by zero in
//!   `1/0`"); `algebra::sym` rewrites every decimal literal as the exact
//!   rational of its digits and scale before symbolica sees it.
//! - **Functions of time** (lagrangen-numerics, `timefn`): one-argument
//!   calls and no juxtaposition, 64 levels; adds the name `t`, the
//!   functions `square` and `step`, evaluation, and the switching times of
//!   `square` and `step` (breakpoints).
//! - **Numbers as printed in a paper** (lagrangen-audit): the scanner with
//!   a decimal comma; the audit adds signs, `a^b` and `a/b`, and the printed
//!   precision (the number of decimals).
//!
//! No dependencies.

mod error;
mod number;
mod read;
mod span;
mod token;
mod tree;

pub use error::{ErrorKind, ReadError, Rejected};
pub use number::{Exponent, Literal, Malformed, Notation, Problem, scan};
pub use read::{Bounds, Check, Grammar, read, read_checked};
pub use span::Span;
pub use token::first_foreign_char;
pub use tree::{BinaryOp, Kind, Node, NodeId, Tree, UnaryOp};
