//! The forms of a derivation that people read: each coefficient grouped by
//! the bodies' mass parameters, as a textbook groups it, and each group in
//! its minimal form modulo the model's side relations
//! ([`crate::algebra::minimal`]: sin² + cos² = 1 for every angle, the angle
//! sums, and every polynomial definition such as β = l3² − l2²·sin²θ).
//!
//! Only what is printed (the reports and the generated code's doc
//! comments) uses these forms; the code computes with the derived
//! expressions themselves. `derive/tests/readable.rs` proves every printed
//! form equal to the derived one, exactly, with symbolica.

use std::collections::BTreeMap;

use crate::algebra::expr::Expr;
use crate::algebra::minimal::{Budget, Relation, minimal, relations_for};
use crate::derivation::Derivation;
use crate::units::Dim;

/// Sums with more terms than this are printed as derived (a large model's
/// entries; the doc comments show only their first 600 characters).
pub const MAX_TERMS: usize = 400;

/// What the minimal forms of one derivation are taken modulo, and which
/// parameters group the terms.
#[derive(Clone, Debug)]
pub struct Readable {
    definitions: Vec<Relation>,
    masses: Vec<String>,
    budget: Budget,
}

impl Readable {
    /// The side relations and mass parameters of `d`.
    pub fn new(d: &Derivation) -> Readable {
        let definitions = d.definitions.iter().filter_map(|(n, e)| Relation::definition(n, e)).collect();
        Readable { definitions, masses: mass_parameters(d), budget: Budget::default() }
    }

    /// `e` as a sum of mass groups, each in its minimal form.
    pub fn form(&self, e: &Expr) -> Expr {
        Expr::add(self.groups(e).into_iter().map(|(k, c)| Expr::mul(vec![k, c])).collect())
    }

    /// `e` without grouping, in its minimal form.
    pub fn minimal(&self, e: &Expr) -> Expr {
        if e.terms().len() > MAX_TERMS {
            return e.clone();
        }
        minimal(e, &relations_for(e, &self.definitions), self.budget)
    }

    /// The mass groups of `e` (key monomial of mass parameters, minimal
    /// coefficient), in canonical order; the mass-free terms under the key
    /// `1`. Groups whose coefficient is zero in minimal form are left out.
    pub fn groups(&self, e: &Expr) -> Vec<(Expr, Expr)> {
        group_by(e, &|s| self.masses.iter().any(|m| m == s))
            .into_iter()
            .map(|(k, c)| (k, self.minimal(&c)))
            .filter(|(_, c)| !c.is_zero())
            .collect()
    }
}

/// Names of the mass-like parameters: those with unit kg or kg·m².
pub fn mass_parameters(d: &Derivation) -> Vec<String> {
    d.model
        .parameters
        .iter()
        .filter(|p| p.dim == Dim::MASS || p.dim == Dim([1, 2, 0]))
        .map(|p| p.name.clone())
        .collect()
}

/// Splits a sum into groups by the factors that are `keys` symbols (or
/// positive integer powers of them). Returns (key monomial, coefficient),
/// in canonical order, with the key-free terms under the key `1`.
pub fn group_by(e: &Expr, keys: &dyn Fn(&str) -> bool) -> Vec<(Expr, Expr)> {
    let mut groups: BTreeMap<Expr, Vec<Expr>> = BTreeMap::new();
    for t in e.terms() {
        let is_key = |f: &Expr| match f {
            Expr::Sym(s) => keys(s),
            Expr::Pow(b, p) => p.is_integer() && p.num > 0 && matches!(&**b, Expr::Sym(s) if keys(s)),
            _ => false,
        };
        let (k, rest): (Vec<Expr>, Vec<Expr>) = t.factors().iter().cloned().partition(is_key);
        groups.entry(Expr::mul(k)).or_default().push(Expr::mul(rest));
    }
    groups.into_iter().map(|(k, v)| (k, Expr::add(v))).collect()
}
