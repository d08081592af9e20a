//! Native algebra on expanded sums of monomials.
//!
//! Most of a derivation's expressions are expanded sums of monomials
//! `c·Π bᵢ^eᵢ` whose bases are symbols and `sin`/`cos` of symbols. For
//! those, products with monomials, sums with like terms combined, and
//! partial derivatives are computed here in Rust, without a round trip
//! through the CAS (which converts the whole expression each way). The
//! results are the same canonical expanded forms symbolica's `expand`
//! gives: the distributive law and like-term combination only, no
//! identities such as sin² + cos² = 1 (see [`super::trig::pythagorean`]).
//!
//! [`expand`] also takes a root or a reciprocal of such a sum as one
//! factor, as the CAS does (the `(l3² − l2²·sin²θ)^(−1/2)` of a slider
//! crank), merging like factors first (√B·√B = B is multiplied out) and
//! spreading integer powers of products. Anything else (other functions of
//! a coordinate, other powers of sums, …) is left to symbolica: [`expand`]
//! and [`gradient`] return `None` for it.

use std::ops::Neg;

use crate::algebra::expr::{Expr, Func, Rational};

/// A monomial's bases with their exponents: sorted by base, each base once.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Bases(Vec<(Expr, Rational)>);

impl Bases {
    /// The exponent of `base`, if it occurs.
    pub fn get(&self, base: &Expr) -> Option<&Rational> {
        self.0.binary_search_by(|(b, _)| b.cmp(base)).ok().map(|i| &self.0[i].1)
    }
    /// The bases with their exponents, in order.
    pub fn iter(&self) -> std::slice::Iter<'_, (Expr, Rational)> {
        self.0.iter()
    }
    /// The bases, in order.
    pub fn keys(&self) -> impl Iterator<Item = &Expr> {
        self.0.iter().map(|(b, _)| b)
    }
    /// Multiplies by `base^e` (an overflowing exponent is flagged and left).
    fn merge(&mut self, base: Expr, e: Rational) {
        match self.0.binary_search_by(|(b, _)| b.cmp(&base)) {
            Ok(i) => match self.0[i].1.checked_add(e) {
                Some(x) => self.0[i].1 = x,
                None => crate::algebra::expr::note_overflow(),
            },
            Err(i) => self.0.insert(i, (base, e)),
        }
    }
    /// Without the bases whose exponent is zero.
    fn without_zeros(mut self) -> Bases {
        self.0.retain(|(_, e)| !e.is_zero());
        self
    }
}

impl IntoIterator for Bases {
    type Item = (Expr, Rational);
    type IntoIter = std::vec::IntoIter<(Expr, Rational)>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

impl<'a> IntoIterator for &'a Bases {
    type Item = &'a (Expr, Rational);
    type IntoIter = std::slice::Iter<'a, (Expr, Rational)>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.iter()
    }
}

/// A monomial: its rational coefficient and its bases with exponents.
pub type Mono = (Rational, Bases);

/// A product taken apart: its rational coefficient and each base with its
/// exponent (repeated bases merged).
pub fn monomial(t: &Expr) -> Mono {
    let mut c = Rational::ONE;
    let mut m = Bases(Vec::with_capacity(t.factors().len()));
    for f in t.factors() {
        match f {
            Expr::Num(r) => match c.checked_mul(*r) {
                Some(x) => c = x,
                None => crate::algebra::expr::note_overflow(),
            },
            Expr::Pow(b, p) => m.merge((**b).clone(), *p),
            other => m.merge(other.clone(), Rational::ONE),
        }
    }
    (c, m)
}

/// The monomial `c·Π bᵢ^eᵢ` as a canonical product: what `Expr::mul` of
/// `c` and each `Expr::pow(bᵢ, eᵢ)` gives.
///
/// Bases that those constructors leave as they are (symbols, functions,
/// a sum or a non-integer power of a number under a power other than 1)
/// are put in canonical order without comparisons. `Expr`'s order puts the
/// number first, then symbols, then powers (ordered by their base, and
/// the bases are distinct and sorted), then functions; the bases come in
/// that same order within each of those kinds. Any other base goes
/// through the constructors.
fn rebuild(c: Rational, m: Bases) -> Expr {
    if !m.0.iter().all(|(b, e)| plain_base(b, e)) {
        return rebuild_by_constructors(c, m);
    }
    if c.is_zero() {
        return Expr::zero();
    }
    let mut f = Vec::with_capacity(m.0.len() + 1);
    if !c.is_one() {
        f.push(Expr::Num(c));
    }
    let present = || m.0.iter().filter(|(_, e)| !e.is_zero());
    f.extend(present().filter(|(b, e)| e.is_one() && matches!(b, Expr::Sym(_))).map(|(b, _)| b.clone()));
    f.extend(present().filter(|(_, e)| !e.is_one()).map(|(b, e)| Expr::Pow(std::sync::Arc::new(b.clone()), *e)));
    f.extend(present().filter(|(b, e)| e.is_one() && matches!(b, Expr::Fun(..))).map(|(b, _)| b.clone()));
    match f.len() {
        0 => Expr::num(1),
        1 => f.pop().expect("one factor"),
        _ => Expr::Mul(f.into()),
    }
}

fn rebuild_by_constructors(c: Rational, m: Bases) -> Expr {
    let mut f = Vec::with_capacity(m.0.len() + 1);
    f.push(Expr::rat(c));
    for (b, e) in m {
        if !e.is_zero() {
            f.push(Expr::pow(b, e));
        }
    }
    Expr::mul(f)
}

/// An upper bound on the number of terms of `e` multiplied out, before
/// like terms combine: sums add, products multiply, a positive integer
/// power of a sum multiplies it with itself. Saturates at infinity.
pub fn expanded_terms(e: &Expr) -> f64 {
    match e {
        Expr::Add(v) => v.iter().map(expanded_terms).sum(),
        Expr::Mul(v) => v.iter().map(expanded_terms).product(),
        Expr::Pow(b, p) if p.is_integer() && p.num > 0 => expanded_terms(b).powf(p.to_f64()),
        _ => 1.0,
    }
}


/// Whether a monomial is in the expanded form the CAS gives, so that the
/// algebra here agrees with it exactly: at most one numeric base (√2·√3
/// would stay apart here but not in the CAS), no product as a base, and a
/// sum as a base only under a power that `expand` keeps ([`opaque_power`]).
fn handled(m: &Bases) -> bool {
    m.keys().filter(|b| matches!(b, Expr::Num(_))).count() <= 1
        && m.iter().all(|(b, e)| match b {
            Expr::Mul(_) => false,
            Expr::Add(_) => opaque_power(*e),
            _ => true,
        })
}

/// Whether the CAS's `expand` keeps a sum under the power `p` as one
/// factor instead of multiplying it out: a root (a non-integer power) or
/// a reciprocal.
fn opaque_power(p: Rational) -> bool {
    !p.is_integer() || p.num == -1
}

/// Whether `b` can stand under an [`opaque_power`] as one factor of an
/// expanded monomial: a sum of products of basic atoms ([`basic_atom`])
/// with its like terms combined, as the CAS would have it.
fn opaque_base(b: &Expr) -> bool {
    matches!(b, Expr::Add(_))
        && b.terms().iter().all(|t| t.factors().iter().all(basic_atom))
        && collect([b.clone()]).as_ref() == Some(b)
}

/// A term of an expanded sum taken apart, or None when it is a sum itself
/// or a monomial this module does not handle.
fn handled_monomial(t: &Expr) -> Option<Mono> {
    if matches!(t, Expr::Add(_)) {
        return None;
    }
    let m = monomial(t);
    handled(&m.1).then_some(m)
}

/// Whether `e` is an expanded sum of monomials that this module handles
/// (at most one numeric factor per term, no product as a base, a sum as a
/// base only under a non-integer power), checked on the factors without
/// building the monomials.
pub fn is_expanded(e: &Expr) -> bool {
    e.terms().iter().all(|t| {
        let factors: &[Expr] = match t {
            Expr::Mul(v) => v,
            Expr::Add(_) => return false,
            other => std::slice::from_ref(other),
        };
        let mut numeric_bases = 0;
        for f in factors {
            let (b, e) = match f {
                Expr::Pow(b, p) => (&**b, *p),
                Expr::Num(_) => continue,
                other => (other, Rational::ONE),
            };
            match b {
                Expr::Num(_) => numeric_bases += 1,
                Expr::Mul(_) => return false,
                Expr::Add(_) if !opaque_power(e) => return false,
                _ => {}
            }
        }
        // Repeated bases would merge in `monomial`; canonical products have none
        // except through powers, which the full check handles.
        numeric_bases <= 1 && (factors.windows(2).all(|w| base_of(&w[0]) != base_of(&w[1])) || handled(&monomial(t).1))
    })
}

fn base_of(f: &Expr) -> &Expr {
    match f {
        Expr::Pow(b, _) => b,
        other => other,
    }
}

/// Σ of monomials with like terms combined (zero terms dropped), or None
/// when a term is not a monomial this module handles.
pub fn collect(terms: impl IntoIterator<Item = Expr>) -> Option<Expr> {
    // Order does not matter here: `Expr::add` sorts the terms.
    let mut acc: rustc_hash::FxHashMap<Bases, Rational> = Default::default();
    for t in terms {
        for t in t.terms() {
            let (c, m) = handled_monomial(t)?;
            let slot = acc.entry(m.without_zeros()).or_insert(Rational::ZERO);
            *slot = slot.checked_add(c)?;
        }
    }
    Some(Expr::add(acc.into_iter().filter(|(_, c)| !c.is_zero()).map(|(m, c)| rebuild(c, m)).collect()))
}

/// Symbolica's `together().cancel()` of a polynomial in symbols, natively:
/// expanded, with its numeric content c = ±gcd(numerators)/lcm(denominators)
/// taken out, c · Σ (t / c) (`(3·m2·l1² + m1·l1²)/3`, `−(m1 + m2)`); a
/// monomial or zero stays as it is. Only for terms that are a rational
/// times positive integer powers of symbols, all of one sign: with both
/// signs, the sign of symbolica's content follows its internal order of
/// variables, so this declines (None), as it does for any other shape.
pub fn cancel_polynomial(e: &Expr) -> Option<Expr> {
    let e = expand(e)?;
    let terms = e.terms();
    let mut sign = 0i64;
    let mut coefficients = Vec::with_capacity(terms.len());
    for t in terms {
        let mut c = Rational::ONE;
        for f in t.factors() {
            match f {
                Expr::Num(r) => c = *r,
                Expr::Sym(_) => {}
                Expr::Pow(b, p) if p.is_integer() && p.num > 0 && matches!(**b, Expr::Sym(_)) => {}
                _ => return None,
            }
        }
        match (sign, c.num.signum()) {
            (0, s) => sign = s,
            (a, s) if a != s => return None,
            _ => {}
        }
        coefficients.push(c);
    }
    if terms.len() < 2 {
        return Some(e);
    }
    // All of one sign: negative content exactly when they are negative.
    let content = crate::algebra::expr::numeric_content(coefficients)?;
    let inv = content.recip()?;
    let inner = terms
        .iter()
        .map(|t| {
            let (c, m) = monomial(t);
            Some(rebuild(c.checked_mul(inv)?, m))
        })
        .collect::<Option<Vec<_>>>()?;
    Some(Expr::mul(vec![Expr::rat(content), Expr::add(inner)]))
}

/// The factor c with `num = c·den` and c free of the coordinates `qs`,
/// natively, in the form symbolica's `together().cancel()` of `num / den`
/// gives it, or None when it is not shown here (the caller then asks the
/// CAS).
///
/// Both sides are expanded ([`expand`]) and their terms grouped by their
/// factors that contain a coordinate. A candidate c is the quotient of a
/// term of `num` by a term of `den` in the same group, taken only when it
/// is a rational times integer powers of symbols (a monomial, so that its
/// canonical form is the CAS's). It is then checked group by group:
/// `num`'s part must be, after expansion, c times `den`'s part, exactly. That is an identity of polynomials in the grouped
/// factors, so a c returned is proved; a multiple that holds only through
/// identities such as sin² + cos² = 1 is not found here.
pub fn constant_multiple(num: &Expr, den: &Expr, qs: &[&str]) -> Option<Expr> {
    type Groups = std::collections::BTreeMap<Bases, Vec<Mono>>;
    let group = |e: &Expr| -> Option<Groups> {
        let mut out = Groups::new();
        for t in expand(e)?.terms() {
            let (c, m) = handled_monomial(t)?;
            let (moving, fixed): (Vec<_>, Vec<_>) =
                m.without_zeros().into_iter().partition(|(b, _)| qs.iter().any(|x| contains(b, x)));
            out.entry(Bases(moving)).or_default().push((c, Bases(fixed)));
        }
        Some(out)
    };
    let (num, den) = (group(num)?, group(den)?);
    if num.len() != den.len() || !num.keys().eq(den.keys()) {
        return None;
    }
    // The candidates: one term of num over each term of den at the same
    // coordinate factors (the group with the fewest terms of den), as
    // monomials of symbols; each checked in full.
    let (a, b) = num.values().zip(den.values()).min_by_key(|(_, b)| b.len())?;
    let (cn, mn) = a.first()?;
    let rebuilt = |part: &[Mono]| part.iter().map(|(c, m)| rebuild(*c, m.clone())).collect::<Vec<_>>();
    let num_parts: Vec<Expr> = num.values().map(|a| collect(rebuilt(a))).collect::<Option<_>>()?;
    'candidates: for (cd, md) in b {
        let Some(coefficient) = cd.recip().and_then(|r| cn.checked_mul(r)) else { continue };
        let mut bases = mn.clone();
        for (b, e) in md {
            bases.merge(b.clone(), -*e);
        }
        let bases = bases.without_zeros();
        if coefficient.is_zero() || !bases.iter().all(|(b, e)| matches!(b, Expr::Sym(_)) && e.is_integer()) {
            continue;
        }
        let c = rebuild(coefficient, bases);
        // Proof: each of num's parts is c times den's part at the same factors.
        for (want, b) in num_parts.iter().zip(den.values()) {
            match times_monomial(&Expr::add(rebuilt(b)), &c).and_then(collect) {
                Some(scaled) if &scaled == want => {}
                _ => continue 'candidates,
            }
        }
        return Some(c);
    }
    None
}

/// `sum · monomial`, distributed, as a list of monomials (None when `sum`
/// is not a sum of handled monomials).
pub fn times_monomial(sum: &Expr, mono: &Expr) -> Option<Vec<Expr>> {
    let (c2, m2) = monomial(mono);
    if !handled(&m2) {
        return None;
    }
    let factor = (c2, m2);
    sum.terms()
        .iter()
        .map(|t| {
            let term = handled_monomial(t)?;
            if let Some((c, m)) = product(&term, &factor) {
                return Some(rebuild(c, m));
            }
            // An overflow: the coefficient's declines, an exponent's is
            // flagged (and the exponent left), as by merging one by one.
            let (c, mut m) = term;
            for (b, e) in &factor.1 {
                m.merge(b.clone(), *e);
            }
            Some(rebuild(c.checked_mul(factor.0)?, m))
        })
        .collect()
}

/// ∂e/∂x of an expanded sum of monomials, expanded, or None when some
/// factor that contains `x` is not `x^k`, `sin(x)^k` or `cos(x)^k`.
#[cfg(test)]
pub fn derivative(e: &Expr, x: &str) -> Option<Expr> {
    gradient(e, &[x]).map(|mut v| v.pop().expect("one variable"))
}

/// ∂e/∂x for each x of `xs`, expanded, of an expanded sum of monomials, or
/// None when some factor that contains an x is not `x^k`, `sin(x)^k` or
/// `cos(x)^k`; each term is taken apart once.
pub fn gradient(e: &Expr, xs: &[&str]) -> Option<Vec<Expr>> {
    // Per variable: the symbol, sin and cos of it.
    let vars: Vec<(Expr, Expr, Expr)> = xs
        .iter()
        .map(|x| (Expr::sym(x), Expr::fun(Func::Sin, Expr::sym(x)), Expr::fun(Func::Cos, Expr::sym(x))))
        .collect();
    let mut out: Vec<Vec<Mono>> = vec![Vec::new(); xs.len()];
    for t in e.terms() {
        let (c, m) = handled_monomial(t)?;
        for (b, k) in &m {
            for (v, x) in xs.iter().enumerate() {
                if !contains(b, x) {
                    continue;
                }
                let (xs_, sin, cos) = &vars[v];
                // d(b^k) = k b^(k−1) b′
                let (coef, extra): (Rational, Option<&Expr>) = if b == xs_ {
                    (*k, None)
                } else if b == sin {
                    (*k, Some(cos))
                } else if b == cos {
                    (k.neg(), Some(sin))
                } else {
                    return None;
                };
                let mut m2 = m.clone();
                m2.merge(b.clone(), Rational::int(-1));
                if let Some(f) = extra {
                    m2.merge(f.clone(), Rational::ONE);
                }
                out[v].push((c.checked_mul(coef)?, m2.without_zeros()));
            }
        }
    }
    out.into_iter().map(collect_monomials).collect()
}

/// `t` with each integer power of a product among its factors spread over
/// the product's factors, `(a·b)²` as `a²·b²`, as the CAS normalizes it.
fn spread_integer_powers(t: &Expr) -> Expr {
    let spreads = |f: &Expr| matches!(f, Expr::Pow(b, k) if k.is_integer() && matches!(**b, Expr::Mul(_)));
    let spread = |f: &Expr| match f {
        Expr::Pow(b, k) if spreads(f) => power_of_product(b, *k),
        other => other.clone(),
    };
    match t {
        Expr::Mul(v) if v.iter().any(spreads) => Expr::mul(v.iter().map(spread).collect()),
        Expr::Pow(..) => spread(t),
        other => other.clone(),
    }
}

/// `(c·d)^p`, as `c^p · d^p` for an integer p (the form symbolica's
/// expansion gives, so that [`expand`] can take it); a root of a product
/// stays one factor, as symbolica keeps it (`sqrt(alpha/r3^2)`).
pub fn power_of_product(base: &Expr, p: Rational) -> Expr {
    if p.is_integer() && matches!(base, Expr::Mul(_)) {
        Expr::mul(base.factors().iter().map(|f| Expr::pow(f.clone(), p)).collect())
    } else {
        Expr::pow(base.clone(), p)
    }
}

/// Whether a factor is a basic atom: a number, a symbol, or sin/cos of a
/// symbol (raised to any power).
fn basic_atom(e: &Expr) -> bool {
    match e {
        Expr::Num(_) | Expr::Sym(_) => true,
        Expr::Fun(Func::Sin | Func::Cos, a) => matches!(**a, Expr::Sym(_)),
        Expr::Pow(b, _) => basic_atom(b) && !matches!(**b, Expr::Num(_)),
        _ => false,
    }
}

/// Whether a factor is an atom here: a basic atom, or a sum of them under
/// a root or a reciprocal ([`opaque_power`], [`opaque_base`]), such as the
/// `(l3² − l2²·sin²θ)^(−1/2)` of a slider crank.
fn atom(e: &Expr) -> bool {
    basic_atom(e) || matches!(e, Expr::Pow(b, p) if opaque_power(*p) && opaque_base(b))
}

/// The expansion of sums of products of sums of atoms (numbers, symbols,
/// `sin`/`cos` of symbols, to any power, and sums of those under a root or
/// a reciprocal), as symbolica's `expand` would give it, or None for any
/// other shape (other powers of sums, other functions, functions of
/// non-symbols).
///
/// Like factors of a term are merged first, as the CAS does when it builds
/// the product: √B·√B is B, which is then multiplied out, and √B/B is
/// B^(−1/2).
pub fn expand(e: &Expr) -> Option<Expr> {
    match expand_monomials(e) {
        Some(result) => result,
        None => expand_by_exprs(e),
    }
}

/// Whether a monomial's bases are ones that [`rebuild`] puts in order
/// directly and [`monomial`] takes back as they are, and that this module
/// handles: then a monomial can stay taken apart between two products.
fn regular(m: &Bases) -> bool {
    handled(m) && m.iter().all(|(b, e)| !e.is_zero() && plain_base(b, e))
}

/// Whether `Expr::pow(b, e)` leaves base `b` as it is: a symbol or a
/// function always, a sum under a power other than 1, a number under a
/// non-integer power; never a product or a power.
fn plain_base(b: &Expr, e: &Rational) -> bool {
    match b {
        Expr::Sym(_) | Expr::Fun(..) => true,
        Expr::Add(_) => !e.is_one(),
        Expr::Num(_) => !e.is_integer(),
        Expr::Mul(_) | Expr::Pow(..) => false,
    }
}

/// The product of two monomials: coefficients multiplied, the sorted bases
/// merged in one pass with their exponents added (zero exponents left
/// out). None on an overflow.
fn product((c1, m1): &Mono, (c2, m2): &Mono) -> Option<Mono> {
    let mut out = Vec::with_capacity(m1.0.len() + m2.0.len());
    let (mut i, mut j) = (0, 0);
    while i < m1.0.len() && j < m2.0.len() {
        let ((a, ea), (b, eb)) = (&m1.0[i], &m2.0[j]);
        match a.cmp(b) {
            std::cmp::Ordering::Less => {
                out.push((a.clone(), *ea));
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push((b.clone(), *eb));
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                let e = ea.checked_add(*eb)?;
                if !e.is_zero() {
                    out.push((a.clone(), e));
                }
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&m1.0[i..]);
    out.extend_from_slice(&m2.0[j..]);
    Some((c1.checked_mul(*c2)?, Bases(out)))
}

/// Σ of monomials with like terms combined (zero terms dropped): what
/// [`collect`] gives for them rebuilt, without rebuilding and taking apart
/// again the ones that are [`regular`] (for those, the two are the same).
/// None on an overflow, or when `collect` declines a rebuilt monomial.
fn collect_monomials(monomials: Vec<Mono>) -> Option<Expr> {
    if !monomials.iter().all(|(_, m)| regular(m)) {
        return collect(monomials.into_iter().map(|(c, m)| rebuild(c, m)));
    }
    let mut sums: rustc_hash::FxHashMap<Bases, Rational> = rustc_hash::FxHashMap::with_capacity_and_hasher(monomials.len(), Default::default());
    for (c, m) in monomials {
        if c.is_zero() {
            continue;
        }
        let slot = sums.entry(m).or_insert(Rational::ZERO);
        *slot = slot.checked_add(c)?;
    }
    Some(Expr::add(sums.into_iter().filter(|(_, c)| !c.is_zero()).map(|(m, c)| rebuild(c, m)).collect()))
}

/// A term's base `b` to the power `k` as the factor [`expand`] distributes
/// and how many times: a positive integer power of a sum is that many
/// factors of the sum, anything else one factor `b^k`. None (declined)
/// beyond the eighth power of a sum.
fn distributed_factor(b: &Expr, k: Rational) -> Option<(Expr, usize)> {
    match b {
        Expr::Add(_) if k.is_integer() && k.num > 0 => (k.num <= 8).then(|| (b.clone(), k.num as usize)),
        _ => Some((Expr::pow(b.clone(), k), 1)),
    }
}

/// [`expand_by_exprs`] with the running products kept taken apart
/// ([`Mono`]) instead of rebuilt as `Expr` and taken apart again at each
/// factor: the same result, whenever every monomial on the way is
/// [`regular`] (for those, taking apart a rebuilt monomial gives it back).
/// `None` when one is not, or on an overflow: the caller then expands by
/// `Expr`s, which decides those cases as before.
fn expand_monomials(e: &Expr) -> Option<Option<Expr>> {
    let mut out: Vec<Mono> = Vec::new();
    for t in e.terms() {
        let (c, bases) = monomial(&spread_integer_powers(t));
        let mut acc: Vec<Mono> = vec![(c, Bases::default())];
        for (b, k) in bases {
            if k.is_zero() {
                continue;
            }
            let Some((factor, reps)) = distributed_factor(&b, k) else { return Some(None) };
            let parts = factor.terms();
            if !parts.iter().all(|p| p.factors().iter().all(atom)) {
                return Some(None);
            }
            let parts: Vec<Mono> = parts.iter().map(monomial).collect();
            if !parts.iter().all(|(_, m)| regular(m)) {
                return None;
            }
            for _ in 0..reps {
                let mut next = Vec::with_capacity(acc.len() * parts.len());
                for a in &acc {
                    if a.0.is_zero() {
                        continue;
                    }
                    for p in &parts {
                        let m = product(a, p)?;
                        if !regular(&m.1) {
                            return None;
                        }
                        next.push(m);
                    }
                }
                acc = next;
            }
        }
        out.extend(acc);
    }
    Some(Some(collect_monomials(out)?))
}

/// [`expand`], rebuilding each running product as an `Expr`.
fn expand_by_exprs(e: &Expr) -> Option<Expr> {
    let mut out: Vec<Expr> = Vec::new();
    for t in e.terms() {
        let (c, bases) = monomial(&spread_integer_powers(t));
        // Distribute: the running list of monomials times each factor.
        let mut acc: Vec<Expr> = vec![Expr::rat(c)];
        for (b, k) in bases {
            if k.is_zero() {
                continue;
            }
            let (factor, reps) = distributed_factor(&b, k)?;
            let parts = factor.terms();
            if !parts.iter().all(|p| p.factors().iter().all(atom)) {
                return None;
            }
            for _ in 0..reps {
                let mut next = Vec::with_capacity(acc.len() * parts.len());
                for a in &acc {
                    for p in parts {
                        next.extend(times_monomial(a, p)?);
                    }
                }
                acc = next;
            }
        }
        out.extend(acc);
    }
    collect(out)
}

fn contains(e: &Expr, x: &str) -> bool {
    match e {
        Expr::Sym(s) => s == x,
        Expr::Num(_) => false,
        Expr::Add(v) | Expr::Mul(v) => v.iter().any(|c| contains(c, x)),
        Expr::Pow(b, _) | Expr::Fun(_, b) => contains(b, x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::sym;

    fn p(s: &str) -> Expr {
        sym::parse_expr(s).unwrap()
    }

    fn cas(f: impl FnOnce() -> Result<Expr, String> + Send + 'static) -> Expr {
        sym::run(f).unwrap().unwrap()
    }

    #[test]
    fn matches_the_cas() {
        let cases = [
            "a*sin(x)^2*cos(y) - 3/4*b*cos(x)*sin(x)*cos(y)^3 + x^2*y*cos(x) + 7",
            "l1*l2*m3*sin(x)*sin(y)*qd^2 + l1*l2*m3*cos(x)*cos(y)*qd^2 - x^(1/2)*sin(y)",
            "g*m1*l1*cos(x)/2 + sin(x)^3",
        ];
        for c in cases {
            let e = cas({
                let e = p(c);
                move || sym::expand(&e).map_err(String::from)
            });
            for x in ["x", "y", "qd", "a"] {
                let native = derivative(&e, x).expect("handled");
                let want = cas({
                    let e = e.clone();
                    let x = x.to_string();
                    move || {
                        let d = sym::derivative(&e, &x)?;
                        sym::expand(&d).map_err(String::from)
                    }
                });
                assert_eq!(native, want, "d/d{x} of {c}");
            }
            // Products with a monomial and like-term collection.
            let mono = p("qd^2*b*sin(x)");
            let native = collect(times_monomial(&e, &mono).unwrap()).unwrap();
            let want = cas({
                let prod = Expr::mul(vec![e.clone(), mono.clone()]);
                move || sym::expand(&prod).map_err(String::from)
            });
            assert_eq!(native, want, "{c} times {mono}");
        }
        // Products of sums.
        for c in ["(a*sin(x) + b*cos(y))*(a*sin(x) - 2*cos(x)*qd) + 3*(x + y)*x", "m1*(l1*sin(x)/2 + l2*sin(y))*(l1*sin(x) + l2*sin(y)) + qd^2*(a + b)"] {
            let e = p(c);
            let native = expand(&e).expect("handled");
            let want = cas({
                let e = e.clone();
                move || sym::expand(&e).map_err(String::from)
            });
            assert_eq!(native, want, "expand {c}");
        }
        let e = p("(a*sin(x) + b*cos(x)*qd)^2*m/2 + (l*cos(y))^2");
        let want = cas({
            let e = e.clone();
            move || sym::expand(&e).map_err(String::from)
        });
        assert_eq!(expand(&e), Some(want));
        // A root or a reciprocal of a sum stays one factor, as in the CAS;
        // other powers of sums are declined.
        for c in ["(a + b)^(1/2)*(a + x)", "x/(a + b*sin(x)) + (a + b)^(3/2)"] {
            let e = p(c);
            let want = cas({
                let e = e.clone();
                move || sym::expand(&e).map_err(String::from)
            });
            assert_eq!(expand(&e), Some(want), "expand {c}");
        }
        assert_eq!(expand(&p("(a + b)^(-2)")), None);
        assert_eq!(expand(&p("(a + sin(x + y))^(1/2)")), None);
        assert_eq!(expand(&p("sin(x + y)*a")), None);
        // Terms that cancel.
        let e = collect([p("2*a*x"), p("-2*x*a"), p("b")]).unwrap();
        assert_eq!(e, p("b"));
    }

    /// The direct canonical product of `rebuild` is what the constructors
    /// give, for every kind of base: symbols, sin/cos, sums under roots and
    /// reciprocals, numbers under roots, and nested powers and products
    /// (which take the constructors' path).
    #[test]
    fn monomials_rebuilt_directly_are_the_constructors_products() {
        let mut r = lagrangen_runtime::rng::SplitMix64::new(0x5eed_0b5e);
        let mut pick = |n: usize| (r.next_f64() * n as f64) as usize;
        let bases = [
            p("x"),
            p("a"),
            p("qd"),
            p("sin(x)"),
            p("cos(a)"),
            p("a + b*sin(x)"),
            p("l3^2 - l2^2*sin(x)^2"),
            Expr::num(2),
            Expr::num(3),
            p("x^(1/2)"),
            p("a*b"),
        ];
        let exponents = [1, 2, 3, -1, -2].map(Rational::int).into_iter().chain([Rational::HALF, Rational::new(-3, 2), Rational::ZERO]).collect::<Vec<_>>();
        let coefficients = [Rational::ONE, Rational::int(-1), Rational::new(3, 4), Rational::ZERO, Rational::int(12)];
        let mut direct = 0;
        for case in 0..400 {
            let mut m = Bases::default();
            for _ in 0..1 + pick(5) {
                m.merge(bases[pick(bases.len())].clone(), exponents[pick(exponents.len())]);
            }
            let c = coefficients[pick(coefficients.len())];
            let want = rebuild_by_constructors(c, m.clone());
            let simple = m.iter().all(|(b, e)| match b {
                Expr::Sym(_) | Expr::Fun(..) => true,
                Expr::Add(_) => !e.is_one(),
                Expr::Num(_) => !e.is_integer(),
                _ => false,
            });
            direct += usize::from(simple);
            assert_eq!(rebuild(c, m.clone()), want, "case {case}: {c:?} · {m:?}");
        }
        assert!(direct > 100, "the direct path was taken in {direct} of 400 cases");
    }

    /// Expansion with the running products taken apart gives what the
    /// expansion by `Expr`s gives, and is the path taken for the shapes of
    /// a derivation (sums of monomials, roots and reciprocals of sums);
    /// shapes it does not keep taken apart go the other way.
    #[test]
    fn expansion_by_monomials_is_the_expansion_by_exprs() {
        let taken = [
            "(a*sin(x) + b*cos(y))*(a*sin(x) - 2*cos(x)*qd) + 3*(x + y)*x",
            "m1*(l1*sin(x)/2 + l2*sin(y))^2*(l1*sin(x) + l2*sin(y)) + qd^2*(a + b)",
            "(l3^2 - l2^2*sin(x)^2)^(-1/2)*(l2*cos(x) + l3)*(l3^2 - l2^2*sin(x)^2)^(1/2)",
            "x/(a + b*sin(x)) + (a + b)^(3/2)*(a - b)",
            "(a*x^-1 + b)*(x - a^2)*(x + 2^(1/2))",
            "(a + b)^8 - (a - b)^3",
        ];
        for c in taken {
            let e = p(c);
            assert_eq!(expand_monomials(&e), Some(expand_by_exprs(&e)), "{c}");
        }
        // √B·√B = B is a sum to the power 1, which a monomial does not
        // keep: the other path (which declines it).
        let e = p("((a + b)^(1/2)*x + 1)*((a + b)^(1/2)*y + 1)");
        assert_eq!(expand_monomials(&e), None);
        assert_eq!(expand(&e), expand_by_exprs(&e));
        // Declined by both.
        for c in ["(a + b)^9", "sin(x + y)*(a + b)"] {
            assert_eq!(expand_monomials(&p(c)), Some(None), "{c}");
            assert_eq!(expand_by_exprs(&p(c)), None, "{c}");
        }
    }

    #[test]
    fn unhandled_shapes_fall_back() {
        assert_eq!(derivative(&p("sin(2*x)"), "x"), None);
        assert_eq!(derivative(&p("(x + a)^(1/2)"), "x"), None);
        // A factor without x is fine whatever its shape.
        assert!(derivative(&p("(a + b)^(1/2)*x"), "x").is_some());
    }
}
