//! Trigonometric rules on expanded sums, exact and purely structural.
//!
//! * [`pythagorean`]: sin²x + cos²x = 1 on matching pairs of terms.
//! * [`fold_trig`]: exact values of sin and cos at rational multiples of
//!   π/2, π/3, π/4 and π/6.
//!
//! Neither needs the CAS: both rewrite [`Expr`] trees in place of the
//! matching subexpressions and leave everything else alone, so printed forms
//! stay recognizable.

use crate::algebra::expr::{Expr, Func, Rational};
use rustc_hash::FxHashMap;

/// sin²x + cos²x = 1 in an expanded sum: a pair of terms `c·sin(x)²·R` and
/// `c·cos(x)²·R` (the same c and R) becomes `c·R`, repeatedly. This is
/// what keeps |v|² of a rod on a chain from carrying l²(sin² + cos²) into
/// the mass matrix and everything derived from it. Exact; other sums are
/// left alone (no 1 − sin² rewriting, so printed forms stay recognizable).
pub fn pythagorean(e: &Expr) -> Expr {
    let Expr::Add(terms) = e else { return e.clone() };
    let has = |f: Func| terms.iter().any(|t| has_square(t, f));
    if !has(Func::Sin) || !has(Func::Cos) {
        return e.clone();
    }
    let mut terms: Vec<Option<Expr>> = terms.iter().cloned().map(Some).collect();
    let mut changed = false;
    loop {
        // The sin² squares by (x, hash of the rest), in order: (term, factor).
        // A rest is only built for a sin² and a cos² square whose keys
        // match, to confirm; so the first sin² square with a rest equal to
        // a cos² square's is found, as if the rests were the keys.
        let mut sin2: FxHashMap<(&Expr, u64), Vec<(usize, usize)>> = FxHashMap::default();
        for (i, t) in terms.iter().enumerate() {
            let Some(t) = t else { continue };
            for (k, x, key) in square_keys(t, Func::Sin) {
                sin2.entry((x, key)).or_default().push((i, k));
            }
        }
        let mut found: Vec<(usize, usize, Expr)> = Vec::new();
        let mut used = vec![false; terms.len()];
        for (j, t) in terms.iter().enumerate() {
            let Some(t) = t else { continue };
            for (k, x, key) in square_keys(t, Func::Cos) {
                let Some(candidates) = sin2.get(&(x, key)) else { continue };
                let rest = rest_of(t, k);
                let first = candidates.iter().find(|(i, ki)| terms[*i].as_ref().is_some_and(|s| rest_of(s, *ki) == rest));
                if let Some(&(i, _)) = first
                    && i != j
                    && !used[i]
                    && !used[j]
                {
                    used[i] = true;
                    used[j] = true;
                    found.push((i, j, rest));
                    break;
                }
            }
        }
        if found.is_empty() {
            break;
        }
        changed = true;
        for (i, j, rest) in found {
            terms[i] = Some(rest);
            terms[j] = None;
        }
    }
    if !changed {
        return e.clone();
    }
    Expr::add(terms.into_iter().flatten().collect())
}

/// The hash of one factor, for [`square_keys`]' sums.
fn factor_hash(f: &Expr) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = rustc_hash::FxHasher::default();
    f.hash(&mut h);
    h.finish()
}

/// For each factor f(x)^k, k ≥ 2, of a product: its index, x, and a hash
/// of the product with f(x)² divided out. The hash is the sum of the
/// factors' hashes, so that it does not depend on their order: the rest's
/// canonical form is its factors sorted (`Expr::mul` merges no like
/// factors), so equal rests have equal keys.
fn square_keys(t: &Expr, f: Func) -> Vec<(usize, &Expr, u64)> {
    let factors = t.factors();
    let mut out = Vec::new();
    let mut total: Option<u64> = None;
    for (k, fac) in factors.iter().enumerate() {
        if let Expr::Pow(b, _) = fac
            && let Some((_, x, n)) = square_of(fac, f)
        {
            let all = *total.get_or_insert_with(|| factors.iter().fold(0u64, |s, g| s.wrapping_add(factor_hash(g))));
            let residual = match n - 2 {
                0 => 0,
                1 => factor_hash(b),
                m => factor_hash(&Expr::Pow(b.clone(), Rational::int(m))),
            };
            out.push((k, x, all.wrapping_sub(factor_hash(fac)).wrapping_add(residual)));
        }
    }
    out
}

/// The product `t` with f(x)² divided out of its factor `k`, f(x)^n.
fn rest_of(t: &Expr, k: usize) -> Expr {
    let factors = t.factors();
    let Expr::Pow(b, p) = &factors[k] else { unreachable!("square_keys gives the index of a power") };
    let mut rest: Vec<Expr> = factors.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, e)| e.clone()).collect();
    rest.push(Expr::pow((**b).clone(), Rational::int(p.num - 2)));
    Expr::mul(rest)
}

/// For a factor f(x)^k with k ≥ 2: f(x), x and k.
fn square_of(fac: &Expr, f: Func) -> Option<(&Expr, &Expr, i64)> {
    if let Expr::Pow(b, p) = fac
        && let Expr::Fun(g, x) = &**b
        && *g == f
        && p.is_integer()
        && p.num >= 2
    {
        Some((b, x, p.num))
    } else {
        None
    }
}

/// The rule as first written, with every rest built: the reference for
/// [`pythagorean`]'s keys in the tests.
#[cfg(test)]
fn pythagorean_by_rests(e: &Expr) -> Expr {
    let Expr::Add(terms) = e else { return e.clone() };
    let has = |f: Func| terms.iter().any(|t| has_square(t, f));
    if !has(Func::Sin) || !has(Func::Cos) {
        return e.clone();
    }
    let mut terms: Vec<Option<Expr>> = terms.iter().cloned().map(Some).collect();
    let mut changed = false;
    loop {
        // (x, rest) → index, for the sin² and the cos² terms.
        let mut sin2: FxHashMap<(Expr, Expr), usize> = FxHashMap::default();
        let mut found: Vec<(usize, usize, Expr)> = Vec::new();
        for (i, t) in terms.iter().enumerate() {
            let Some(t) = t else { continue };
            for (x, rest) in squares_of(t, Func::Sin) {
                sin2.entry((x, rest)).or_insert(i);
            }
        }
        let mut used = vec![false; terms.len()];
        for (j, t) in terms.iter().enumerate() {
            let Some(t) = t else { continue };
            for (x, rest) in squares_of(t, Func::Cos) {
                if let Some(&i) = sin2.get(&(x, rest.clone()))
                    && i != j
                    && !used[i]
                    && !used[j]
                {
                    used[i] = true;
                    used[j] = true;
                    found.push((i, j, rest));
                    break;
                }
            }
        }
        if found.is_empty() {
            break;
        }
        changed = true;
        for (i, j, rest) in found {
            terms[i] = Some(rest);
            terms[j] = None;
        }
    }
    if !changed {
        return e.clone();
    }
    Expr::add(terms.into_iter().flatten().collect())
}


fn has_square(t: &Expr, f: Func) -> bool {
    t.factors().iter().any(|fac| square_of(fac, f).is_some())
}

/// For each factor f(x)^k, k ≥ 2, of a product: (x, the product with f(x)² divided out).
#[cfg(test)]
fn squares_of(t: &Expr, f: Func) -> Vec<(Expr, Expr)> {
    let factors = t.factors();
    let mut out = Vec::new();
    for (k, fac) in factors.iter().enumerate() {
        if let Some((b, x, p)) = square_of(fac, f) {
            let mut rest: Vec<Expr> = factors.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, e)| e.clone()).collect();
            rest.push(Expr::pow(b.clone(), Rational::int(p - 2)));
            out.push((x.clone(), Expr::mul(rest)));
        }
    }
    out
}

/// Whether `e` has a sin or cos of a rational multiple of π.
fn has_trig_of_pi(e: &Expr) -> bool {
    match e {
        Expr::Num(_) | Expr::Sym(_) => false,
        Expr::Add(v) | Expr::Mul(v) => v.iter().any(has_trig_of_pi),
        Expr::Pow(b, _) => has_trig_of_pi(b),
        Expr::Fun(f, a) => (matches!(f, Func::Sin | Func::Cos) && pi_multiple(a).is_some()) || has_trig_of_pi(a),
    }
}

/// sin(kπ/n) and cos(kπ/n) for n ∈ {1, 2, 3, 4, 6} as exact numbers.
pub fn fold_trig(e: &Expr) -> Expr {
    if !has_trig_of_pi(e) {
        return e.clone();
    }
    fold_trig_inner(e)
}

/// [`fold_trig`], or `None` when `e` has no sin or cos of a multiple of π
/// to fold.
pub fn fold_trig_changed(e: &Expr) -> Option<Expr> {
    has_trig_of_pi(e).then(|| fold_trig_inner(e))
}

fn fold_trig_inner(e: &Expr) -> Expr {
    match e {
        Expr::Add(v) => Expr::add(v.iter().map(fold_trig).collect()),
        Expr::Mul(v) => Expr::mul(v.iter().map(fold_trig).collect()),
        Expr::Pow(b, p) => Expr::pow(fold_trig(b), *p),
        Expr::Fun(f, a) => {
            let a = fold_trig(a);
            if matches!(f, Func::Sin | Func::Cos)
                && let Some(c) = pi_multiple(&a)
                && let Some(v) = exact_trig(*f, c)
            {
                return v;
            }
            Expr::fun(*f, a)
        }
        other => other.clone(),
    }
}

fn pi_multiple(a: &Expr) -> Option<Rational> {
    match a {
        Expr::Num(r) if r.is_zero() => Some(Rational::ZERO),
        Expr::Sym(s) if s == "pi" => Some(Rational::ONE),
        Expr::Mul(v) if v.len() == 2 => match (&v[0], &v[1]) {
            (Expr::Num(r), Expr::Sym(s)) | (Expr::Sym(s), Expr::Num(r)) if s == "pi" => Some(*r),
            _ => None,
        },
        _ => None,
    }
}

fn exact_trig(f: Func, c: Rational) -> Option<Expr> {
    // Angle in units of π/6 or π/4.
    let sqrt = |n: i64| Expr::pow(Expr::num(n), Rational::HALF);
    let half = |e: Expr| Expr::mul(vec![Expr::rat(Rational::HALF), e]);
    let shift = if f == Func::Cos { Rational::HALF } else { Rational::ZERO };
    // cos(x) = sin(x + π/2).
    let c = c.checked_add(shift)?;
    if (c.den == 1 || c.den == 2 || c.den == 3 || c.den == 6) && 6 % c.den == 0 {
        let k = (c.num * (6 / c.den)).rem_euclid(12); // units of π/6
        let table = [
            Expr::num(0),
            half(Expr::num(1)),
            half(sqrt(3)),
            Expr::num(1),
            half(sqrt(3)),
            half(Expr::num(1)),
            Expr::num(0),
        ];
        let (idx, sign) = if k <= 6 { (k, 1) } else { (k - 6, -1) };
        return Some(Expr::mul(vec![Expr::num(sign), table[idx as usize].clone()]));
    }
    if c.den == 4 {
        let k = c.num.rem_euclid(8); // odd units of π/4
        let sign = if k < 4 { 1 } else { -1 };
        return Some(Expr::mul(vec![Expr::num(sign), half(sqrt(2))]));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pythagorean_pairs() {
        let x = || Expr::sym("x");
        let sin2 = Expr::pow(Expr::fun(Func::Sin, x()), Rational::int(2));
        let cos2 = Expr::pow(Expr::fun(Func::Cos, x()), Rational::int(2));
        let (a, b) = (Expr::sym("a"), Expr::sym("b"));
        // a·sin²x·b + a·cos²x·b + 3 → a·b + 3
        let e = Expr::add(vec![
            Expr::mul(vec![a.clone(), sin2.clone(), b.clone()]),
            Expr::mul(vec![a.clone(), cos2.clone(), b.clone()]),
            Expr::num(3),
        ]);
        assert_eq!(pythagorean(&e), Expr::add(vec![Expr::mul(vec![a.clone(), b.clone()]), Expr::num(3)]));
        // Different coefficients: unchanged.
        let e = Expr::add(vec![Expr::mul(vec![a.clone(), sin2.clone()]), Expr::mul(vec![b.clone(), cos2.clone()])]);
        assert_eq!(pythagorean(&e), e);
        // sin⁴x + sin²x·cos²x → sin²x, at random points equal to the input.
        let e = Expr::add(vec![Expr::pow(Expr::fun(Func::Sin, x()), Rational::int(4)), Expr::mul(vec![sin2.clone(), cos2.clone()])]);
        let r = pythagorean(&e);
        assert_eq!(r, sin2);
        for v in [0.3, 1.7, -2.2] {
            let env = |s: &str| if s == "x" { v } else { f64::NAN };
            assert!((r.eval(&env) - e.eval(&env)).abs() < 1e-15);
        }
    }

    /// The keyed pairing gives what building every rest gives, on random
    /// sums whose terms share rests (so that pairs, chains of pairs over
    /// several passes, and several candidates for one key all occur).
    #[test]
    fn keyed_pairs_are_the_pairs_of_the_built_rests() {
        let mut r = lagrangen_runtime::rng::SplitMix64::new(0x9e7a_90a5);
        let mut pick = |n: usize| (r.next_f64() * n as f64) as usize;
        let trig = |f: Func, x: &str, k: i64| Expr::pow(Expr::fun(f, Expr::sym(x)), Rational::int(k));
        let (mut changed, mut cases) = (0, 0);
        for _ in 0..500 {
            // Monomials c·s·sin(x)^i·cos(x)^j·sin(y)^k·cos(y)^l: for each of a
            // few rests, its sin²x and cos²x multiples (each most of the
            // time), and some other terms.
            let monomial = |c: i64, two: bool, e: [i64; 4]| {
                let mut f = vec![Expr::num(c), Expr::sym("a")];
                if two {
                    f.push(Expr::sym("b"));
                }
                for ((func, x), k) in [(Func::Sin, "x"), (Func::Cos, "x"), (Func::Sin, "y"), (Func::Cos, "y")].into_iter().zip(e) {
                    if k > 0 {
                        f.push(trig(func, x, k));
                    }
                }
                Expr::mul(f)
            };
            let mut terms = Vec::new();
            for _ in 0..1 + pick(4) {
                let (c, two) = ([1, 3][pick(2)], pick(2) == 0);
                let e = [pick(3) as i64, pick(3) as i64, [0, 2][pick(2)], [0, 2][pick(2)]];
                // A second sin²x multiple is a second candidate for one key.
                for (u, v, chance) in [(2, 0, 4), (0, 2, 4), (2, 0, 1)] {
                    if pick(5) < chance {
                        terms.push(monomial(c, two, [e[0] + u, e[1] + v, e[2], e[3]]));
                    }
                }
            }
            for _ in 0..pick(3) {
                terms.push(monomial([1, 3][pick(2)], pick(2) == 0, [pick(5) as i64, pick(5) as i64, 0, 2]));
            }
            let e = Expr::add(terms);
            let want = pythagorean_by_rests(&e);
            assert_eq!(pythagorean(&e), want, "{e}");
            cases += 1;
            changed += usize::from(want != e);
        }
        assert!(changed > 100, "only {changed} of {cases} sums had a pair");
    }

    #[test]
    fn exact_trig_values() {
        let sin = |c| exact_trig(Func::Sin, c).unwrap().eval(&|_| f64::NAN);
        let cos = |c| exact_trig(Func::Cos, c).unwrap().eval(&|_| f64::NAN);
        for (n, d) in [(-1, 2), (1, 3), (1, 4), (5, 6), (7, 4), (0, 1), (3, 2), (-7, 6)] {
            let c = Rational::new(n, d);
            let x = c.to_f64() * std::f64::consts::PI;
            assert!((sin(c) - x.sin()).abs() < 1e-15, "sin {n}/{d}");
            assert!((cos(c) - x.cos()).abs() < 1e-15, "cos {n}/{d}");
        }
    }
}
