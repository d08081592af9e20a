//! The algebra of lagrangen: one expression type and what is done with it.
//!
//! # Contract
//!
//! * [`expr::Expr`] is the only expression type outside this module. It is
//!   immutable, `Send` and `Sync`: children are shared (`Arc`), so a clone
//!   costs a reference count whatever the size, and symbols are interned
//!   ([`expr::Symbol`]: one copy of each name per process, compared by
//!   address for equality and by name for order). Its constructors flatten sums and products, fold
//!   numbers and sort by names and structure only, so the order in which
//!   an expression was built never shows, and everything printed or
//!   generated from it is deterministic. They do not combine like terms or
//!   like factors (`x²·x³` stays two factors): expanded, combined forms
//!   come from [`poly`] or symbolica, and only they are compared for
//!   equality.
//!   Numbers are exact [`expr::Rational`]s in 64 bits (128-bit
//!   intermediates); an overflow is a
//!   sticky flag ([`expr::take_overflow`]), never a wrong number.
//! * **The home-made algebra does the polynomial bulk** of a derivation:
//!   [`poly`] multiplies, collects like terms and differentiates expanded
//!   sums of monomials whose bases are symbols and sin/cos of symbols, and
//!   expands products that also hold roots and reciprocals of such sums;
//!   [`trig`] applies sin² + cos² = 1 and folds sin and cos at rational
//!   multiples of π; [`diff`] differentiates any expression but `tan`
//!   (unexpanded: its callers expand); [`poly::cancel_polynomial`] (a
//!   polynomial of one sign) and [`poly::constant_multiple`] (a quotient
//!   that is a monomial) cancel as symbolica's `cancel` does for those
//!   shapes. Their results, expanded, are
//!   exactly the forms symbolica's `expand` and `cancel` give
//!   (`derive/tests/algebra.rs` compares them on random expressions).
//!   Anything they do not cover, they decline (`None`) instead of guessing.
//! * **Symbolica** ([`sym`], the only module that names it) parses the
//!   model's expressions, expands what is not within [`poly`]'s shapes,
//!   differentiates what [`diff`] declines, cancels the rational functions
//!   that [`poly`] does not, and serves as
//!   the oracle in tests. It runs on one symbolica thread behind a per-user
//!   queue ([`sym::run`]); its atoms never leave that thread.
//! * **Numbers:** [`expr::Expr::eval`] walks a tree with a symbol lookup
//!   ([`expr::lookup`]: `pi` is π, unknown names NaN), for messages and
//!   tests; what is evaluated many times is lowered into lagrangen-ir's
//!   DAG ([`crate::lower`]) and run on its one tape.
//! * Lookup-only maps (pairs in [`trig`], the lowering's memo and the DAG's
//!   hash-consing) use `rustc_hash::FxHashMap`; none is iterated to
//!   produce output, so the hasher never decides an order.
//!
//! Nothing in here knows about mechanisms: the modules above it (model,
//! calculus, Lagrange) give the symbols their meaning.

pub mod diff;
pub mod expr;
pub mod minimal;
pub mod poly;
mod printing;
pub mod rational;
pub mod symbol;
pub mod sym;
pub mod trig;
