//! A small, immutable expression tree with shared children and interned
//! symbols: the interchange format between symbolica and the
//! code generator.
//!
//! Symbolica parses the model's expressions, cancels rational functions,
//! and expands and differentiates what the native algebra declines;
//! derivatives ([`crate::algebra::diff`]) and the polynomial bulk
//! (products, like terms, partial derivatives of expanded sums,
//! [`crate::algebra::poly`]) are native, with exactly the forms symbolica's
//! `expand` gives. Symbolica's results are
//! converted into [`Expr`] and put in a canonical order that depends only
//! on names and structure, never on the order in which symbols were
//! created. That makes everything downstream (printing, code
//! generation, hashing) deterministic.
//!
//! The language is deliberately small: rational numbers, named symbols,
//! sums, products, powers with rational exponents, and the unary functions of
//! [`Func`]. A square root is `Pow(x, 1/2)`.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Neg;
use std::sync::Arc;

pub use super::rational::{Rational, float_to_rational, note_overflow, numeric_content, take_overflow};
pub use super::symbol::Symbol;

/// The unary functions of the expression language (lagrangen-ir's, so
/// that expressions and the lowered DAG share them).
pub use lagrangen_ir::Func;

/// An expression. Build it with the constructors, which keep it canonical:
/// sums and products are flattened and sorted, numbers are folded.
///
/// Children are shared (`Arc`), so a clone is a reference count, whatever
/// the size; symbols are interned ([`Symbol`]).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    Num(Rational),
    Sym(Symbol),
    Add(Arc<[Expr]>),
    Mul(Arc<[Expr]>),
    Pow(Arc<Expr>, Rational),
    Fun(Func, Arc<Expr>),
}

/// The canonical order: by variant (numbers, symbols, sums, products,
/// powers, functions), then by contents, children lexicographically; the
/// order a derived `Ord` would give, with shared children compared by
/// address first.
impl Ord for Expr {
    fn cmp(&self, o: &Expr) -> std::cmp::Ordering {
        use std::cmp::Ordering::Equal;
        fn rank(e: &Expr) -> u8 {
            match e {
                Expr::Num(_) => 0,
                Expr::Sym(_) => 1,
                Expr::Add(_) => 2,
                Expr::Mul(_) => 3,
                Expr::Pow(..) => 4,
                Expr::Fun(..) => 5,
            }
        }
        fn shared<T: Ord + ?Sized>(a: &Arc<T>, b: &Arc<T>) -> std::cmp::Ordering {
            if Arc::ptr_eq(a, b) { Equal } else { (**a).cmp(&**b) }
        }
        match (self, o) {
            (Expr::Num(a), Expr::Num(b)) => a.cmp(b),
            (Expr::Sym(a), Expr::Sym(b)) => a.cmp(b),
            (Expr::Add(a), Expr::Add(b)) | (Expr::Mul(a), Expr::Mul(b)) => shared(a, b),
            (Expr::Pow(a, p), Expr::Pow(b, q)) => shared(a, b).then_with(|| p.cmp(q)),
            (Expr::Fun(f, a), Expr::Fun(g, b)) => f.cmp(g).then_with(|| shared(a, b)),
            _ => rank(self).cmp(&rank(o)),
        }
    }
}

impl PartialOrd for Expr {
    fn partial_cmp(&self, o: &Expr) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

/// Where an expression leaves its real domain.
#[derive(Clone, Debug, PartialEq)]
pub struct DomainViolation {
    /// What happened, e.g. "square root of a negative number (-0.0016)".
    pub what: String,
    /// The sub-expression at fault.
    pub subexpr: String,
}

/// How close to a pole of `tan` (in |cos x|, about the distance to the
/// pole in radians) the checked evaluators count as the pole itself.
pub const TAN_POLE: f64 = lagrangen_ir::tape::TAN_POLE;

impl Expr {
    pub fn num(n: i64) -> Expr {
        Expr::Num(Rational::int(n))
    }
    pub fn rat(r: Rational) -> Expr {
        Expr::Num(r)
    }
    pub fn sym(s: &str) -> Expr {
        Expr::Sym(Symbol::new(s))
    }
    pub fn zero() -> Expr {
        Expr::num(0)
    }
    pub fn is_zero(&self) -> bool {
        matches!(self, Expr::Num(r) if r.is_zero())
    }
    pub fn as_num(&self) -> Option<Rational> {
        match self {
            Expr::Num(r) => Some(*r),
            _ => None,
        }
    }

    /// A canonical sum: flattened, numbers folded, zeros dropped, sorted.
    pub fn add(terms: Vec<Expr>) -> Expr {
        // In the given order (a sorted input stays sorted, and sorting it
        // again costs one comparison per term), sums spliced in.
        fn push(t: Expr, flat: &mut Vec<Expr>, c: &mut Rational) {
            match t {
                Expr::Add(inner) => inner.iter().for_each(|x| push(x.clone(), flat, c)),
                Expr::Num(r) => match c.checked_add(r) {
                    Some(s) => *c = s,
                    None => {
                        note_overflow();
                        flat.push(Expr::Num(r));
                    }
                },
                t => flat.push(t),
            }
        }
        let mut flat = Vec::with_capacity(terms.len());
        let mut c = Rational::ZERO;
        for t in terms {
            push(t, &mut flat, &mut c);
        }
        if !c.is_zero() {
            flat.push(Expr::Num(c));
        }
        flat.sort();
        match flat.len() {
            0 => Expr::zero(),
            1 => flat.pop().unwrap(),
            _ => Expr::Add(flat.into()),
        }
    }

    /// A canonical product: flattened, numbers folded, ones dropped, sorted.
    pub fn mul(factors: Vec<Expr>) -> Expr {
        // In the given order, as in `add`, products spliced in.
        fn push(t: Expr, flat: &mut Vec<Expr>, c: &mut Rational) {
            match t {
                Expr::Mul(inner) => inner.iter().for_each(|x| push(x.clone(), flat, c)),
                Expr::Num(r) => match c.checked_mul(r) {
                    Some(s) => *c = s,
                    None => {
                        note_overflow();
                        flat.push(Expr::Num(r));
                    }
                },
                t => flat.push(t),
            }
        }
        let mut flat = Vec::with_capacity(factors.len());
        let mut c = Rational::ONE;
        for t in factors {
            push(t, &mut flat, &mut c);
        }
        if c.is_zero() {
            return Expr::zero();
        }
        if !c.is_one() {
            flat.push(Expr::Num(c));
        }
        flat.sort();
        match flat.len() {
            0 => Expr::num(1),
            1 => flat.pop().unwrap(),
            _ => Expr::Mul(flat.into()),
        }
    }

    pub fn pow(base: Expr, e: Rational) -> Expr {
        if e.is_zero() {
            return Expr::num(1);
        }
        if e.is_one() {
            return base;
        }
        match base {
            Expr::Num(r) if e.is_integer() && e.num.abs() <= 64 => {
                let mut acc = Rational::ONE;
                let inv = if e.num < 0 {
                    if r.is_zero() {
                        return Expr::Pow(Arc::new(Expr::Num(r)), e);
                    }
                    Rational::new(r.den, r.num)
                } else {
                    r
                };
                for _ in 0..e.num.abs() {
                    match acc.checked_mul(inv) {
                        Some(a) => acc = a,
                        None => return Expr::Pow(Arc::new(Expr::Num(r)), e),
                    }
                }
                Expr::Num(acc)
            }
            Expr::Pow(b, e2) => match e2.checked_mul(e) {
                // (b^e2)^e = b^(e2 e) holds for integer e, or for e2 integer-odd
                // free cases; we only merge when e is an integer.
                Some(p) if e.is_integer() => Expr::pow(Arc::unwrap_or_clone(b), p),
                _ => Expr::Pow(Arc::new(Expr::Pow(b, e2)), e),
            },
            base => Expr::Pow(Arc::new(base), e),
        }
    }

    pub fn fun(f: Func, arg: Expr) -> Expr {
        Expr::Fun(f, Arc::new(arg))
    }
    /// The top-level terms of a sum: the summands of `Add`, nothing for 0,
    /// else the expression itself.
    pub fn terms(&self) -> &[Expr] {
        match self {
            Expr::Add(v) => v,
            e if e.is_zero() => &[],
            other => std::slice::from_ref(other),
        }
    }

    /// The factors of a product: the factors of `Mul`, else the expression itself.
    pub fn factors(&self) -> &[Expr] {
        match self {
            Expr::Mul(v) => v,
            other => std::slice::from_ref(other),
        }
    }

    /// Every occurrence of the subexpression `from` replaced by `to`
    /// (structurally, on the canonical form).
    pub fn replace(&self, from: &Expr, to: &Expr) -> Expr {
        if self == from {
            return to.clone();
        }
        match self {
            Expr::Add(v) => Expr::add(v.iter().map(|t| t.replace(from, to)).collect()),
            Expr::Mul(v) => Expr::mul(v.iter().map(|t| t.replace(from, to)).collect()),
            Expr::Pow(b, p) => Expr::pow(b.replace(from, to), *p),
            Expr::Fun(f, a) => Expr::fun(*f, a.replace(from, to)),
            other => other.clone(),
        }
    }

    /// All symbol names that occur.
    pub fn symbols(&self) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        self.visit(&mut |e| {
            if let Expr::Sym(s) = e {
                out.insert(s.to_string());
            }
        });
        out
    }

    /// Calls `f` on every node, parents before children.
    pub fn visit<'a>(&'a self, f: &mut impl FnMut(&'a Expr)) {
        f(self);
        match self {
            Expr::Add(v) | Expr::Mul(v) => v.iter().for_each(|c| c.visit(f)),
            Expr::Pow(b, _) => b.visit(f),
            Expr::Fun(_, a) => a.visit(f),
            _ => {}
        }
    }

    /// Number of nodes, a measure of size.
    pub fn size(&self) -> usize {
        let mut n = 0;
        self.visit(&mut |_| n += 1);
        n
    }

    /// Evaluates with IEEE semantics (NaN where the domain is left).
    pub fn eval(&self, env: &dyn Fn(&str) -> f64) -> f64 {
        match self {
            Expr::Num(r) => r.to_f64(),
            Expr::Sym(s) => env(s),
            Expr::Add(v) => v.iter().map(|c| c.eval(env)).sum(),
            Expr::Mul(v) => v.iter().map(|c| c.eval(env)).product(),
            Expr::Pow(b, e) => pow_f64(b.eval(env), *e),
            Expr::Fun(f, a) => f.apply(a.eval(env)),
        }
    }

    /// Evaluates and reports the first place where the real domain is left:
    /// a square root (or other even root) of a negative number, a division by
    /// zero, `asin`/`acos` outside [−1, 1], `log` of a non-positive number.
    ///
    /// `tan` counts as leaving its domain within [`TAN_POLE`] of a pole
    /// (|cos x| ≤ 1e-12): the sweeps of the domain check land on ±π/2
    /// exactly, where the float tan is a huge finite number but the exact
    /// one is infinite.
    pub fn eval_checked(&self, env: &dyn Fn(&str) -> f64) -> Result<f64, DomainViolation> {
        let tol = 1e-12;
        match self {
            Expr::Num(r) => Ok(r.to_f64()),
            Expr::Sym(s) => Ok(env(s)),
            Expr::Add(v) => v.iter().map(|c| c.eval_checked(env)).sum(),
            Expr::Mul(v) => v.iter().map(|c| c.eval_checked(env)).product(),
            Expr::Pow(b, e) => {
                let x = b.eval_checked(env)?;
                if e.den % 2 == 0 && x < 0.0 {
                    return Err(DomainViolation {
                        what: format!("square (or even) root of a negative number ({x:.6e})"),
                        subexpr: b.to_string(),
                    });
                }
                if e.num < 0 && x.abs() <= f64::MIN_POSITIVE {
                    return Err(DomainViolation {
                        what: "division by zero".into(),
                        subexpr: b.to_string(),
                    });
                }
                Ok(pow_f64(x, *e))
            }
            Expr::Fun(f, a) => {
                let x = a.eval_checked(env)?;
                match f {
                    Func::Asin | Func::Acos if x.abs() > 1.0 + tol => {
                        return Err(DomainViolation {
                            what: format!("{} of {x:.6e}, outside [-1, 1]", f.name()),
                            subexpr: a.to_string(),
                        });
                    }
                    Func::Log if x <= 0.0 => {
                        return Err(DomainViolation {
                            what: format!("log of a non-positive number ({x:.6e})"),
                            subexpr: a.to_string(),
                        });
                    }
                    Func::Tan if x.cos().abs() <= TAN_POLE => {
                        return Err(DomainViolation {
                            what: format!("tan is infinite (a pole: its argument is {x:.6}, an odd multiple of π/2)"),
                            subexpr: self.to_string(),
                        });
                    }
                    _ => {}
                }
                let x = if matches!(f, Func::Asin | Func::Acos) { x.clamp(-1.0, 1.0) } else { x };
                Ok(f.apply(x))
            }
        }
    }

    /// Replaces symbols by expressions (one pass, not recursive into the
    /// replacements).
    pub fn substitute(&self, map: &dyn Fn(&str) -> Option<Expr>) -> Expr {
        self.substituted(map).unwrap_or_else(|| self.clone())
    }

    /// [`Expr::substitute`], or None where nothing was replaced: an
    /// unchanged subtree is shared, not rebuilt and sorted again.
    fn substituted(&self, map: &dyn Fn(&str) -> Option<Expr>) -> Option<Expr> {
        match self {
            Expr::Num(_) => None,
            Expr::Sym(s) => map(s),
            Expr::Add(v) | Expr::Mul(v) => {
                let mut out: Option<Vec<Expr>> = None;
                for (i, c) in v.iter().enumerate() {
                    match (c.substituted(map), out.as_mut()) {
                        (Some(n), Some(o)) => o.push(n),
                        (Some(n), None) => {
                            let mut o = Vec::with_capacity(v.len());
                            o.extend_from_slice(&v[..i]);
                            o.push(n);
                            out = Some(o);
                        }
                        (None, Some(o)) => o.push(c.clone()),
                        (None, None) => {}
                    }
                }
                out.map(|o| if matches!(self, Expr::Add(_)) { Expr::add(o) } else { Expr::mul(o) })
            }
            Expr::Pow(b, e) => b.substituted(map).map(|b| Expr::pow(b, *e)),
            Expr::Fun(f, a) => a.substituted(map).map(|a| Expr::fun(*f, a)),
        }
    }

}

pub(crate) fn pow_f64(x: f64, e: Rational) -> f64 {
    if e.is_integer() && e.num.abs() < i64::from(i32::MAX) {
        x.powi(e.num as i32)
    } else if e == Rational::HALF {
        x.sqrt()
    } else if e == Rational::new(-1, 2) {
        1.0 / x.sqrt()
    } else {
        x.powf(e.to_f64())
    }
}

/// Whether a factor belongs below the fraction line: a negative power.
fn in_denominator(f: &Expr) -> bool {
    matches!(f, Expr::Pow(_, p) if p.num < 0)
}

/// Whether the product `e` (or the single factor) has a denominator: a
/// factor that [`split_fraction`] puts below the line.
pub fn has_denominator(e: &Expr) -> bool {
    e.factors().iter().any(in_denominator)
}

/// Splits a product into its numeric coefficient, the factors of the
/// numerator and those of the denominator (negative powers, made positive).
pub fn split_fraction(e: &Expr) -> (Rational, Vec<Expr>, Vec<Expr>) {
    let factors: Vec<&Expr> = match e {
        Expr::Mul(v) => v.iter().collect(),
        other => vec![other],
    };
    let mut c = Rational::ONE;
    let (mut num, mut den) = (Vec::new(), Vec::new());
    for f in factors {
        match f {
            Expr::Num(r) => c = c.checked_mul(*r).unwrap_or(c),
            Expr::Pow(b, p) if in_denominator(f) => den.push(Expr::pow((**b).clone(), p.neg())),
            other => num.push(other.clone()),
        }
    }
    (c, num, den)
}

/// Replaces every definition by its expression, last first, so that a
/// definition that uses earlier ones is expanded down to coordinates,
/// velocities, inputs and parameters. `defs` is in dependency order (each
/// may use the ones before it).
pub fn inline_definitions(e: &Expr, defs: &[(String, Expr)]) -> Expr {
    let mut out = e.clone();
    for (name, d) in defs.iter().rev() {
        out = out.substitute(&|s| (s == name).then(|| d.clone()));
    }
    out
}

/// Looks a symbol up; `pi` is π; unknown names are NaN.
pub fn lookup(env: &BTreeMap<String, f64>, s: &str) -> f64 {
    if s == "pi" {
        return std::f64::consts::PI;
    }
    env.get(s).copied().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::rational::gcd_u64;

    #[test]
    fn canonical_order_is_structural() {
        let a = Expr::add(vec![Expr::sym("b"), Expr::sym("a"), Expr::num(2), Expr::num(-2)]);
        let b = Expr::add(vec![Expr::sym("a"), Expr::sym("b")]);
        assert_eq!(a, b);
        assert_eq!(a.to_string(), "a + b");
    }

    /// Euclid in 128-bit arithmetic throughout: the reference for `gcd_u64`
    /// and for the reduction in the checks below.
    fn gcd_reference(a: i128, b: i128) -> i128 {
        let (mut a, mut b) = (a.abs(), b.abs());
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    }

    /// `n/d` reduced in 128 bits, if it fits in 64: the reference rational.
    fn reference(n: i128, d: i128) -> Option<(i64, i64)> {
        let g = gcd_reference(n, d).max(1);
        let s = if d < 0 { -1 } else { 1 };
        Some((i64::try_from(s * n / g).ok()?, i64::try_from(s * d / g).ok()?))
    }

    /// Values across the magnitudes where 64-bit results stop fitting:
    /// small, near 2³¹, 2³² and 2⁶³, and i64's extremes; both signs.
    fn samples() -> Vec<i64> {
        let mut v = vec![0, 1, -1, 2, 6, -35, 1 << 31, 1 << 32, (1 << 32) + 1, 3_037_000_499, 3_037_000_500, i64::MAX, i64::MIN, i64::MIN + 1, i64::MAX - 1, -(1 << 62)];
        let mut rng = lagrangen_runtime::rng::SplitMix64::new(0x2545f4914f6cdd1d);
        for k in 0..200 {
            let x = rng.next_u64();
            let shift = (k * 7) % 44;
            let m = (x % 1_000_003) as i64 * (1i64 << shift) * if k % 3 == 0 { -1 } else { 1 };
            v.push(m);
        }
        v
    }

    #[test]
    fn gcd_agrees_with_128_bit_euclid() {
        let v = samples();
        for &a in &v {
            for &b in &v {
                let want = gcd_reference(i128::from(a), i128::from(b));
                let got = gcd_u64(a.unsigned_abs(), b.unsigned_abs());
                assert_eq!(i128::from(got), want, "gcd({a}, {b})");
            }
        }
    }

    /// The content against a 128-bit reference over pairs and triples of
    /// the samples as numerators, with small denominators.
    #[test]
    fn numeric_content_is_the_signed_gcd_over_the_lcm() {
        let v = samples();
        let dens = [1i64, 2, 3, 10, 12, 1 << 40];
        let mut checked = 0;
        for (k, &a) in v.iter().enumerate() {
            for (j, &b) in v.iter().enumerate().step_by(3) {
                if a == 0 || b == 0 {
                    continue;
                }
                let (da, db) = (dens[k % dens.len()], dens[j % dens.len()]);
                let (ra, rb) = (Rational::new(a, da), Rational::new(b, db));
                let g = gcd_reference(i128::from(ra.num), i128::from(rb.num));
                let l = i128::from(ra.den) / gcd_reference(i128::from(ra.den), i128::from(rb.den)) * i128::from(rb.den);
                let want = if ra.num < 0 && rb.num < 0 { -g } else { g };
                let got = numeric_content([ra, rb]);
                match Rational::checked_new(want, l) {
                    Some(w) => assert_eq!(got, Some(w), "content of {ra:?}, {rb:?}"),
                    None => assert_eq!(got, None, "content of {ra:?}, {rb:?}"),
                }
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        let r = |n: i64, d: i64| Rational::new(n, d);
        assert_eq!(numeric_content([r(6, 5), r(9, 10)]), Some(r(3, 10)));
        assert_eq!(numeric_content([r(-2, 1), r(-4, 1)]), Some(r(-2, 1)));
        assert_eq!(numeric_content([r(-2, 1), r(4, 1)]), Some(r(2, 1)));
        // A gcd of 2⁶³ keeps its sign (the signed gcd cannot hold it).
        assert_eq!(numeric_content([r(i64::MIN, 1), r(i64::MIN, 3)]), Some(r(i64::MIN, 3)));
        assert_eq!(numeric_content([]), None);
        assert_eq!(numeric_content([Rational::ZERO]), None);
    }

    #[test]
    fn rational_arithmetic_is_exact_canonical_and_fails_only_beyond_64_bits() {
        // Every pair of operands built from the samples, including
        // products and sums whose reduced value does not fit: the checked
        // operations must give the 128-bit reference exactly, or `None`
        // exactly when the reference does not fit in 64 bits.
        let v = samples();
        let mut rationals = Vec::new();
        for w in v.windows(2) {
            if let Some(r) = Rational::checked_new(i128::from(w[0]), i128::from(w[1])) {
                assert_eq!(Some((r.num, r.den)), reference(i128::from(w[0]), i128::from(w[1])));
                rationals.push(r);
            }
        }
        let (mut fits, mut overflows) = (0, 0);
        for x in &rationals {
            for y in rationals.iter().step_by(7) {
                let (a, b, c, d) = (i128::from(x.num), i128::from(x.den), i128::from(y.num), i128::from(y.den));
                for (got, n, m) in [(x.checked_mul(*y), a * c, b * d), (x.checked_add(*y), a * d + c * b, b * d)] {
                    let want = reference(n, m);
                    assert_eq!(got.map(|r| (r.num, r.den)), want, "{x} and {y}: n/m = {n}/{m}");
                    if want.is_some() { fits += 1 } else { overflows += 1 }
                }
            }
            if let Some(inv) = x.recip() {
                assert_eq!(x.checked_mul(inv), Some(Rational::ONE), "1/{x} = {inv}");
            }
        }
        assert!(fits > 1000 && overflows > 1000, "{fits} results fit, {overflows} overflow: the samples miss a side");
        // The constructor that cannot fail flags what does not fit.
        take_overflow();
        assert_eq!(Rational::new(i64::MIN, -1), Rational::ZERO);
        assert!(take_overflow());
        assert_eq!(Rational::new(6, -4), Rational { num: -3, den: 2 });
        assert!(!take_overflow());
    }

    #[test]
    fn domain_violation_is_reported() {
        let e = Expr::pow(Expr::add(vec![Expr::sym("a"), Expr::num(-1)]), Rational::HALF);
        let r = e.eval_checked(&|_| 0.5);
        assert!(r.unwrap_err().what.contains("negative"));
    }
}
