//! Minimal forms of sums modulo side relations: the shortest of the
//! equivalent forms that a reader should see.
//!
//! A derived coefficient is an expanded sum of monomials
//! `c·Π bᵢ^eᵢ` (bases: parameters, `sin`/`cos` of angles, definition symbols
//! such as β with rational exponents). Many sums are equal once the model's
//! side relations are used, each a polynomial identity `Σ cⱼ·mⱼ = 0`:
//!
//! * sin²x + cos²x − 1 = 0 for every angle x that occurs
//!   ([`Relation::pythagorean`]);
//! * d − e(d) = 0 for every named definition d whose expression is a
//!   polynomial (β − l3² + l2²·sin²θ = 0, so l3² = β + l2²·sin²θ and
//!   l2²·sin²θ = l3² − β) ([`Relation::definition`]).
//!
//! [`minimal`] searches the sums reachable by rewriting one term with one
//! relation at a time (a monomial `mₖ` of a relation that divides the term
//! is replaced by `−Σ_{j≠k} cⱼ mⱼ / cₖ`, like terms combined) for the one
//! with the fewest terms, then the smallest exponents: a beam search of
//! bounded width and depth, so its cost is bounded whatever the input.
//! Every step adds an exact multiple of a relation (64-bit rationals; an
//! overflow abandons the step), so the result equals the input wherever the
//! relations hold; `derive/tests/readable.rs` proves the printed forms
//! equal to the derived ones with symbolica.
//!
//! Angle sums: [`expand_angle_sums`] writes sin(a + b) and cos(a + b) in
//! sines and cosines of single angles, and [`contract_angle_sums`] folds
//! `k·cos a·cos b ± k·sin a·sin b` and `k·sin a·cos b ± k·cos a·sin b`
//! back into one cosine or sine of a sum or difference. [`minimal`] tries
//! the sum as it is and with its angle sums expanded, and keeps the shorter.

use std::collections::{BTreeMap, HashSet};

use crate::algebra::expr::{Expr, Func, Rational};
use crate::algebra::poly::{expand, monomial};

/// A monomial's bases (atoms of type `K`) with their exponents, sorted by
/// base, no zeros.
type MonOf<K> = Vec<(K, Rational)>;
/// A monomial over expressions.
type Mon = MonOf<Expr>;

/// A sum of monomials: each monomial once, with its nonzero coefficient.
type PolyOf<K> = BTreeMap<MonOf<K>, Rational>;
/// A sum over expressions.
type Poly = PolyOf<Expr>;

/// Atoms as small integers for the search: hashing and comparing them
/// costs a word, where an expression's costs its whole tree. The numbering
/// is by first appearance in the canonical input, so it is deterministic.
type Atom = u32;

/// A side relation `Σ cⱼ·mⱼ = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Relation {
    terms: Vec<(Rational, Mon)>,
}

impl Relation {
    /// sin²x + cos²x − 1 = 0.
    pub fn pythagorean(x: &Expr) -> Relation {
        let sq = |f| vec![(Expr::fun(f, x.clone()), Rational::int(2))];
        Relation { terms: vec![(Rational::ONE, sq(Func::Sin)), (Rational::ONE, sq(Func::Cos)), (Rational::int(-1), Vec::new())] }
    }

    /// `name − value = 0` for a definition whose value expands to a sum of
    /// monomials in symbols and `sin`/`cos` with nonnegative integer
    /// exponents; None for any other value (a root, an arcsine, …), which
    /// gives no polynomial relation.
    pub fn definition(name: &str, value: &Expr) -> Option<Relation> {
        let value = expand(value)?;
        let mut terms = vec![(Rational::ONE, vec![(Expr::sym(name), Rational::ONE)])];
        for t in value.terms() {
            let (c, m) = monomial(t);
            let ok = m.iter().all(|(b, e)| {
                e.is_integer() && e.num > 0 && (matches!(b, Expr::Sym(_)) || matches!(b, Expr::Fun(Func::Sin | Func::Cos, _)))
            });
            if !ok || m.get(&Expr::sym(name)).is_some() {
                return None;
            }
            terms.push((-c, m.into_iter().collect()));
        }
        Some(Relation { terms })
    }
}

/// The side relations of a model: the Pythagorean identity of every angle
/// in `e`, and the given relations (definitions).
pub fn relations_for(e: &Expr, definitions: &[Relation]) -> Vec<Relation> {
    let mut angles = std::collections::BTreeSet::new();
    e.visit(&mut |x| {
        if let Expr::Fun(Func::Sin | Func::Cos, a) = x {
            angles.insert((**a).clone());
        }
    });
    angles.iter().map(Relation::pythagorean).chain(definitions.iter().cloned()).collect()
}

/// How far [`minimal`] searches.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// States kept at each depth.
    pub width: usize,
    /// Rewrites in a row.
    pub depth: usize,
    /// Depths without a better form before the search stops.
    pub patience: usize,
    /// Sums with more terms than this are only contracted, not searched.
    pub max_terms: usize,
}

impl Default for Budget {
    fn default() -> Self {
        Budget { width: 4, depth: 6, patience: 2, max_terms: 48 }
    }
}

/// The shortest form found of `e` modulo `relations` (see the module
/// documentation): fewest terms, then the smallest total of exponents.
/// Returns `e` itself when it is not a sum of monomials or nothing shorter
/// is found.
pub fn minimal(e: &Expr, relations: &[Relation], budget: Budget) -> Expr {
    let mut best: Option<(Cost, Poly)> = None;
    let mut consider = |p: Poly| {
        let c = cost(&p);
        if best.as_ref().is_none_or(|(b, _)| c < *b) {
            best = Some((c, p));
        }
    };
    let Some(direct) = to_poly(e) else { return e.clone() };
    consider(contract_poly(&search(direct.clone(), relations, budget)));
    consider(direct);
    if let Some(expanded) = expand(&expand_angle_sums(e)).and_then(|x| to_poly(&x)) {
        let angles = relations_for(&from_poly(&expanded), &[]);
        let mut rels = relations.to_vec();
        rels.extend(angles.into_iter().filter(|r| !relations.contains(r)));
        consider(contract_poly(&search(expanded, &rels, budget)));
    }
    match best {
        Some((c, p)) if c < cost(&to_poly(e).unwrap_or_default()) => from_poly(&p),
        _ => e.clone(),
    }
}

/// (terms, total |exponent|, printed length): what "shorter" means.
type Cost = (usize, u64, usize);

fn cost<K>(p: &PolyOf<K>) -> Cost {
    let weight: u64 = p.keys().flat_map(|m| m.iter()).map(|(_, e)| (e.num.unsigned_abs()).div_ceil(e.den as u64)).sum();
    (p.len(), weight, 0)
}

fn to_poly(e: &Expr) -> Option<Poly> {
    let mut p = Poly::new();
    for t in e.terms() {
        let (c, m) = monomial(t);
        if m.iter().any(|(b, _)| matches!(b, Expr::Num(_))) {
            return None;
        }
        add_term(&mut p, m.into_iter().filter(|(_, e)| !e.is_zero()).collect(), c)?;
    }
    Some(p)
}

fn from_poly(p: &Poly) -> Expr {
    Expr::add(p.iter().map(|(m, c)| term(*c, m)).collect())
}

fn term(c: Rational, m: &Mon) -> Expr {
    let mut f = vec![Expr::rat(c)];
    f.extend(m.iter().map(|(b, e)| Expr::pow(b.clone(), *e)));
    Expr::mul(f)
}

/// p += c·m; None on an overflow.
fn add_term<K: Ord>(p: &mut PolyOf<K>, m: MonOf<K>, c: Rational) -> Option<()> {
    match p.entry(m) {
        std::collections::btree_map::Entry::Vacant(v) => {
            if !c.is_zero() {
                v.insert(c);
            }
        }
        std::collections::btree_map::Entry::Occupied(mut o) => {
            let s = o.get().checked_add(c)?;
            if s.is_zero() {
                o.remove();
            } else {
                *o.get_mut() = s;
            }
        }
    }
    Some(())
}

fn sub(a: Rational, b: Rational) -> Option<Rational> {
    a.checked_add(-b)
}

/// `t / r` when every base of `r` occurs in `t` with at least its exponent.
fn divide<K: Ord + Clone>(t: &MonOf<K>, r: &MonOf<K>) -> Option<MonOf<K>> {
    let mut out = t.clone();
    for (b, e) in r {
        let i = out.iter().position(|(x, _)| x == b)?;
        let left = sub(out[i].1, *e)?;
        if left.num < 0 {
            return None;
        }
        if left.is_zero() {
            out.remove(i);
        } else {
            out[i].1 = left;
        }
    }
    Some(out)
}

fn times<K: Ord + Clone>(a: &MonOf<K>, b: &MonOf<K>) -> Option<MonOf<K>> {
    let mut out = a.clone();
    for (x, e) in b {
        match out.binary_search_by(|(y, _)| y.cmp(x)) {
            Ok(i) => {
                let s = out[i].1.checked_add(*e)?;
                if s.is_zero() {
                    out.remove(i);
                } else {
                    out[i].1 = s;
                }
            }
            Err(i) => out.insert(i, (x.clone(), *e)),
        }
    }
    Some(out)
}

/// A relation over atoms: Σ cⱼ·mⱼ = 0.
type Rel = Vec<(Rational, MonOf<Atom>)>;

/// Every sum that one rewrite of one term of `p` gives.
fn neighbours(p: &PolyOf<Atom>, relations: &[Rel]) -> Vec<PolyOf<Atom>> {
    let mut out = Vec::new();
    for (m, c) in p {
        for r in relations {
            for (k, (ck, mk)) in r.iter().enumerate() {
                if mk.is_empty() {
                    continue;
                }
                let Some(rest) = divide(m, mk) else { continue };
                if let Some(q) = rewrite(p, m, *c, &rest, r, k, *ck) {
                    out.push(q);
                }
            }
        }
    }
    out
}

/// `p` with its term `c·m` (= c·rest·mₖ) replaced by `−c/cₖ · Σ_{j≠k} cⱼ·rest·mⱼ`.
fn rewrite(p: &PolyOf<Atom>, m: &MonOf<Atom>, c: Rational, rest: &MonOf<Atom>, r: &Rel, k: usize, ck: Rational) -> Option<PolyOf<Atom>> {
    let mut q = p.clone();
    q.remove(m);
    let factor = (-c).checked_mul(ck.recip()?)?;
    for (j, (cj, mj)) in r.iter().enumerate() {
        if j != k {
            add_term(&mut q, times(rest, mj)?, factor.checked_mul(*cj)?)?;
        }
    }
    Some(q)
}

/// The atoms of the search: each distinct base once, numbered in order of
/// first appearance.
#[derive(Default)]
struct Atoms {
    list: Vec<Expr>,
    ids: std::collections::HashMap<Expr, Atom>,
}

impl Atoms {
    fn id(&mut self, e: &Expr) -> Atom {
        if let Some(&i) = self.ids.get(e) {
            return i;
        }
        let i = self.list.len() as Atom;
        self.list.push(e.clone());
        self.ids.insert(e.clone(), i);
        i
    }
    fn mon(&mut self, m: &Mon) -> MonOf<Atom> {
        let mut out: MonOf<Atom> = m.iter().map(|(b, e)| (self.id(b), *e)).collect();
        out.sort_by_key(|(a, _)| *a);
        out
    }
    fn back(&self, m: &MonOf<Atom>) -> Mon {
        sorted(m.iter().map(|(a, e)| (self.list[*a as usize].clone(), *e)).collect())
    }
}

/// The beam search of [`minimal`], on atoms.
fn search(start: Poly, relations: &[Relation], budget: Budget) -> Poly {
    if start.len() > budget.max_terms || relations.is_empty() {
        return start;
    }
    let mut atoms = Atoms::default();
    let first: PolyOf<Atom> = start.iter().map(|(m, c)| (atoms.mon(m), *c)).collect();
    let rels: Vec<Rel> = relations.iter().map(|r| r.terms.iter().map(|(c, m)| (*c, atoms.mon(m))).collect()).collect();
    let best = search_atoms(first, &rels, budget);
    best.iter().map(|(m, c)| (atoms.back(m), *c)).collect()
}

fn search_atoms(start: PolyOf<Atom>, relations: &[Rel], budget: Budget) -> PolyOf<Atom> {
    let limit = 2 * start.len() + 4;
    let mut best = start.clone();
    let mut seen: HashSet<PolyOf<Atom>> = HashSet::from([start.clone()]);
    let mut beam = vec![start];
    let mut stale = 0;
    for _ in 0..budget.depth {
        let mut next: Vec<(Cost, PolyOf<Atom>)> = Vec::new();
        for s in &beam {
            for q in neighbours(s, relations) {
                if q.len() <= limit && seen.insert(q.clone()) {
                    next.push((cost(&q), q));
                }
            }
        }
        if next.is_empty() {
            break;
        }
        next.sort();
        next.truncate(budget.width);
        if next[0].0 < cost(&best) {
            best = next[0].1.clone();
            stale = 0;
        } else {
            stale += 1;
            if stale >= budget.patience {
                break;
            }
        }
        beam = next.into_iter().map(|(_, q)| q).collect();
    }
    best
}

/// sin and cos of a sum of two or more terms in sines and cosines of the
/// terms (sin(a + b) = sin a·cos b + cos a·sin b, cos(a + b) = cos a·cos b −
/// sin a·sin b), and of a negated term by parity, recursively; unexpanded.
pub fn expand_angle_sums(e: &Expr) -> Expr {
    match e {
        Expr::Add(v) => Expr::add(v.iter().map(expand_angle_sums).collect()),
        Expr::Mul(v) => Expr::mul(v.iter().map(expand_angle_sums).collect()),
        Expr::Pow(b, p) => Expr::pow(expand_angle_sums(b), *p),
        Expr::Fun(f @ (Func::Sin | Func::Cos), a) => trig_of(*f, a),
        Expr::Fun(f, a) => Expr::fun(*f, expand_angle_sums(a)),
        other => other.clone(),
    }
}

fn trig_of(f: Func, a: &Expr) -> Expr {
    if let Expr::Add(v) = a {
        let (x, rest) = (v[0].clone(), Expr::add(v[1..].to_vec()));
        let (sx, cx) = (trig_of(Func::Sin, &x), trig_of(Func::Cos, &x));
        let (sr, cr) = (trig_of(Func::Sin, &rest), trig_of(Func::Cos, &rest));
        let prod = |a: &Expr, b: &Expr| Expr::mul(vec![a.clone(), b.clone()]);
        return match f {
            Func::Sin => Expr::add(vec![prod(&sx, &cr), prod(&cx, &sr)]),
            _ => Expr::add(vec![prod(&cx, &cr), Expr::mul(vec![Expr::num(-1), sx, sr])]),
        };
    }
    if let Some(x) = negated(a) {
        return match f {
            Func::Sin => Expr::mul(vec![Expr::num(-1), trig_of(Func::Sin, &x)]),
            _ => trig_of(Func::Cos, &x),
        };
    }
    Expr::fun(f, a.clone())
}

/// The first term of a sum (the expression itself otherwise).
fn leading(e: &Expr) -> &Expr {
    e.terms().first().unwrap_or(e)
}

/// `x` for `a = −x` (a product with a negative number).
fn negated(a: &Expr) -> Option<Expr> {
    let Expr::Mul(v) = a else { return None };
    let Expr::Num(r) = &v[0] else { return None };
    if r.num >= 0 {
        return None;
    }
    let mut f = v.to_vec();
    f[0] = Expr::rat(-*r);
    Some(Expr::mul(f))
}

/// The contraction of angle sums (see `contract_poly`) on an expression (unchanged if it is not a sum of
/// monomials).
pub fn contract_angle_sums(e: &Expr) -> Expr {
    match to_poly(e) {
        Some(p) => from_poly(&contract_poly(&p)),
        None => e.clone(),
    }
}

/// Folds pairs of terms into one sine or cosine of a sum or difference of
/// angles, repeatedly:
/// `k·cos a·cos b + k·sin a·sin b = k·cos(a − b)`,
/// `k·cos a·cos b − k·sin a·sin b = k·cos(a + b)`,
/// `k·sin a·cos b + k·cos a·sin b = k·sin(a + b)`,
/// `k·sin a·cos b − k·cos a·sin b = k·sin(a − b)`,
/// where each of sin a, cos a, sin b, cos b occurs to the first power.
fn contract_poly(p: &Poly) -> Poly {
    let mut p = p.clone();
    if p.len() > 120 {
        return p;
    }
    'outer: loop {
        let keys: Vec<Mon> = p.keys().cloned().collect();
        for m in &keys {
            for (i, (bi, ei)) in m.iter().enumerate() {
                let Expr::Fun(fa, a) = bi else { continue };
                if !ei.is_one() || !matches!(fa, Func::Sin | Func::Cos) {
                    continue;
                }
                for (bj, ej) in m.iter().skip(i + 1) {
                    let Expr::Fun(fb, b) = bj else { continue };
                    if !ej.is_one() || !matches!(fb, Func::Sin | Func::Cos) || a == b {
                        continue;
                    }
                    if let Some(q) = contract_pair(&p, m, (*fa, a), (*fb, b)) {
                        p = q;
                        continue 'outer;
                    }
                }
            }
        }
        return p;
    }
}

/// The contraction of the term `m` (holding f(a)·g(b)) with its partner,
/// if the partner is in `p`.
fn contract_pair(p: &Poly, m: &Mon, (fa, a): (Func, &Expr), (fb, b): (Func, &Expr)) -> Option<Poly> {
    let c = *p.get(m)?;
    let fun = |f: Func, x: &Expr| (Expr::fun(f, x.clone()), Rational::ONE);
    let rest = divide(m, &sorted(vec![fun(fa, a), fun(fb, b)]))?;
    let swap = |f: Func| if f == Func::Sin { Func::Cos } else { Func::Sin };
    let partner = times(&rest, &sorted(vec![fun(swap(fa), a), fun(swap(fb), b)]))?;
    let cp = *p.get(&partner)?;
    let same = if cp == c {
        true
    } else if cp == -c {
        false
    } else {
        return None;
    };
    let diff = |x: &Expr, y: &Expr| Expr::add(vec![x.clone(), Expr::mul(vec![Expr::num(-1), y.clone()])]);
    let sum = |x: &Expr, y: &Expr| Expr::add(vec![x.clone(), y.clone()]);
    // (function, argument, coefficient) of the folded term.
    let (f, arg, coef) = if fa == fb {
        // cc·cos a·cos b ± cc·sin a·sin b = cc·cos(a ∓ b).
        let cc = if fa == Func::Cos { c } else { cp };
        (Func::Cos, if same { diff(a, b) } else { sum(a, b) }, cc)
    } else {
        // c·sin x·cos y ± c·cos x·sin y = c·sin(x ± y).
        let (x, y) = if fa == Func::Sin { (a, b) } else { (b, a) };
        (Func::Sin, if same { sum(x, y) } else { diff(x, y) }, c)
    };
    // The argument with like terms combined, and its sign taken out
    // (cos is even, sin odd): q1 − (q1 + q2) is −q2, so cos q2.
    let arg = expand(&arg)?;
    let (arg, coef) = match negated(leading(&arg)) {
        Some(_) => {
            let flipped = expand(&Expr::mul(vec![Expr::num(-1), arg]))?;
            (flipped, if f == Func::Sin { -coef } else { coef })
        }
        None => (arg, coef),
    };
    let folded = match (f, arg.is_zero()) {
        (Func::Cos, true) => Vec::new(),
        (Func::Sin, true) => {
            let mut q = p.clone();
            q.remove(m);
            q.remove(&partner);
            return Some(q);
        }
        _ => vec![(Expr::fun(f, arg), Rational::ONE)],
    };
    let mut q = p.clone();
    q.remove(m);
    q.remove(&partner);
    add_term(&mut q, times(&rest, &folded)?, coef)?;
    Some(q)
}

fn sorted(mut m: Mon) -> Mon {
    m.sort_by(|x, y| x.0.cmp(&y.0));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Expr {
        crate::algebra::sym::parse_expr(s).expect("parses")
    }

    #[test]
    fn pythagorean_collapses() {
        let e = expand(&parse("a*sin(x)^2 + a*cos(x)^2 + b")).unwrap();
        let r = relations_for(&e, &[]);
        assert_eq!(minimal(&e, &r, Budget::default()).to_string(), "a + b");
    }
}
