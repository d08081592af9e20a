//! Symbolic differentiation, natively: ∂e/∂x by the sum, product, power
//! and chain rules, for every shape of the expression language except
//! `tan` (whose derivative symbolica writes in a form of its own).
//!
//! The result is a correct derivative but not a simplified one: it is
//! neither expanded nor collected, and it may hold zero terms that the
//! constructors do not see (`0·…` folds, `x − x` does not). Every caller
//! expands it afterwards ([`crate::algebra::poly::expand`], or symbolica's
//! `expand` where that declines), and the expansion is what is compared
//! with symbolica's (`derive/tests/algebra.rs`).

use super::expr::{Expr, Func, Rational};

/// ∂e/∂x, unexpanded, or None when `e` holds a `tan` of an expression that
/// contains `x`. A sub-expression without `x` differentiates to zero
/// without being walked twice.
pub fn derivative(e: &Expr, x: &str) -> Option<Expr> {
    Some(d(e, x)?.unwrap_or_else(Expr::zero))
}

/// ∂e/∂x, with `Some(None)` for a derivative that is zero because `e` does
/// not contain `x`.
fn d(e: &Expr, x: &str) -> Option<Option<Expr>> {
    Some(match e {
        Expr::Num(_) => None,
        Expr::Sym(s) => (s == x).then(|| Expr::num(1)),
        Expr::Add(v) => {
            let terms: Vec<Expr> = v.iter().map(|t| d(t, x)).collect::<Option<Vec<_>>>()?.into_iter().flatten().collect();
            (!terms.is_empty()).then(|| Expr::add(terms))
        }
        Expr::Mul(v) => {
            // Σ_i f_i′ · Π_{j≠i} f_j.
            let mut terms = Vec::new();
            for (i, f) in v.iter().enumerate() {
                if let Some(df) = d(f, x)? {
                    let mut p: Vec<Expr> = Vec::with_capacity(v.len());
                    p.extend(v.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, g)| g.clone()));
                    p.push(df);
                    terms.push(Expr::mul(p));
                }
            }
            (!terms.is_empty()).then(|| Expr::add(terms))
        }
        Expr::Pow(b, p) => {
            // (b^p)′ = p · b^(p−1) · b′ for a rational p.
            let Some(db) = d(b, x)? else { return Some(None) };
            let lower = p.checked_add(Rational::int(-1))?;
            Some(Expr::mul(vec![Expr::rat(*p), Expr::pow((**b).clone(), lower), db]))
        }
        Expr::Fun(f, a) => {
            let Some(da) = d(a, x)? else { return Some(None) };
            let a = (**a).clone();
            // 1 ∓ a², for the inverse functions: expanded where the native
            // expansion can (as symbolica's expansion leaves a root's base),
            // so that the root is one factor that it can take later.
            let one_and_square = |sign: i64| {
                let s = Expr::add(vec![Expr::num(1), Expr::mul(vec![Expr::num(sign), Expr::pow(a.clone(), Rational::int(2))])]);
                super::poly::expand(&s).unwrap_or(s)
            };
            let one_minus_square = || one_and_square(-1);
            let outer = match f {
                Func::Sin => Expr::fun(Func::Cos, a),
                Func::Cos => Expr::mul(vec![Expr::num(-1), Expr::fun(Func::Sin, a)]),
                Func::Tan => return None,
                Func::Asin => Expr::pow(one_minus_square(), Rational::new(-1, 2)),
                Func::Acos => Expr::mul(vec![Expr::num(-1), Expr::pow(one_minus_square(), Rational::new(-1, 2))]),
                Func::Atan => Expr::pow(one_and_square(1), Rational::int(-1)),
                Func::Exp => Expr::fun(Func::Exp, a),
                Func::Log => Expr::pow(a, Rational::int(-1)),
            };
            Some(Expr::mul(vec![outer, da]))
        }
    })
}
