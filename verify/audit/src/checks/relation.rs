//! How a printed group relates to its derived counterpart, term by term.
//!
//! The ground truth is the derived group. The term a printed term should
//! have been is `derived group − (printed group − printed term)`; its
//! relation to the printed term (zero: an extra term; a monomial ratio:
//! sign, numeric factor, powers, or a swapped symbol) is found by a
//! monomial fit at the sample points ([`Space::fit_monomial`]) and proved
//! by the zero test ([`Space::zero`]). The same is tried with the derived
//! group negated (the rest of the printed group has the opposite sign),
//! and for a derived term that the printed group lacks.

use std::ops::Neg;

use lagrangen_derive::algebra::expr::{Expr, Rational};
use lagrangen_derive::algebra::sym;

use super::R;
use super::printed::sum;
use crate::algebra::{Space, neg, sub};

/// How a printed group relates to its derived counterpart.
#[derive(Debug, Clone)]
pub(super) enum Outcome {
    /// printed − derived = 0.
    Match,
    /// derived = ratio × printed, for the whole group.
    Scaled(Expr),
    /// One printed term is wrong; `flipped`: the rest of the group has the opposite sign.
    Term { flipped: bool, index: usize, fault: Fault },
    /// The printed group lacks this derived term.
    Dropped { flipped: bool, term: Expr },
    /// No single-term explanation; the difference printed − derived.
    Unexplained(Expr),
}

/// What is wrong with one printed term.
#[derive(Debug, Clone)]
pub(super) enum Fault {
    /// The printed term should not be there.
    Extra,
    /// should = ratio × printed.
    Related { ratio: Expr, should: Expr },
    /// should = printed with `from` replaced by `to`.
    Swapped { from: Expr, to: Expr, should: Expr },
    /// should, with no simple relation to the printed term.
    Replaced { should: Expr },
}

/// Compares the printed terms of one group with the derived group value.
pub(super) fn analyze(sp: &Space, printed: &[Expr], derived: &Expr) -> R<Outcome> {
    let total = sum(printed);
    if sp.zero(&sub(&total, derived))? {
        return Ok(Outcome::Match);
    }
    if !total.is_zero()
        && !derived.is_zero()
        && let Some(r) = sp.fit_monomial(derived, &total)
        && sp.zero(&sub(derived, &Expr::mul(vec![r.clone(), total.clone()])))?
    {
        return Ok(Outcome::Scaled(r));
    }
    for flipped in [false, true] {
        let d = if flipped { neg(derived) } else { derived.clone() };
        let mut related = Vec::new();
        let mut replaced = Vec::new();
        for i in 0..printed.len() {
            let others: Vec<Expr> = printed.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, t)| t.clone()).collect();
            let should = sub(&d, &sum(&others));
            if sp.zero(&should)? {
                related.push((i, Fault::Extra));
                continue;
            }
            if let Some(r) = sp.fit_monomial(&should, &printed[i]) {
                let cand = Expr::mul(vec![r.clone(), printed[i].clone()]);
                if sp.zero(&sub(&should, &cand))? {
                    let should = sym::expand(&cand)?;
                    related.push((i, classify_swap(sp, &printed[i], &r, &should)?));
                    continue;
                }
            }
            if let Some(m) = sp.fit_monomial(&should, &Expr::num(1))
                && sp.zero(&sub(&should, &m))?
            {
                replaced.push((i, Fault::Replaced { should: m }));
            }
        }
        let extra: Vec<usize> = related.iter().filter(|(_, f)| matches!(f, Fault::Extra)).map(|(i, _)| *i).collect();
        if extra.len() == 1 {
            return Ok(Outcome::Term { flipped, index: extra[0], fault: Fault::Extra });
        }
        if related.len() == 1 {
            let (index, fault) = related.pop().unwrap();
            return Ok(Outcome::Term { flipped, index, fault });
        }
        let rest = sub(&d, &total);
        if let Some(m) = sp.fit_monomial(&rest, &Expr::num(1))
            && sp.zero(&sub(&rest, &m))?
        {
            return Ok(Outcome::Dropped { flipped, term: m });
        }
        if related.is_empty() && replaced.len() == 1 {
            let (index, fault) = replaced.pop().unwrap();
            return Ok(Outcome::Term { flipped, index, fault });
        }
    }
    Ok(Outcome::Unexplained(sub(&total, derived)))
}

/// A relation `should = r·printed` where r = (b/a)^k and printed[a → b] = should is a swap.
pub(super) fn classify_swap(sp: &Space, printed: &Expr, r: &Expr, should: &Expr) -> R<Fault> {
    let fs = r.factors();
    let non_num: Vec<&Expr> = fs.iter().filter(|f| !matches!(f, Expr::Num(_))).collect();
    let num_ok = fs.iter().all(|f| !matches!(f, Expr::Num(_)));
    if num_ok && non_num.len() == 2 {
        let (base_exp, other) = (split_pow(non_num[0]), split_pow(non_num[1]));
        if base_exp.1.to_f64() * other.1.to_f64() < 0.0 {
            let (from, to) = if base_exp.1.num < 0 { (base_exp.0, other.0) } else { (other.0, base_exp.0) };
            let swapped = printed.replace(&from, &to);
            if sp.zero(&sub(should, &swapped))? {
                return Ok(Fault::Swapped { from, to, should: should.clone() });
            }
            // Both present: exchanged.
            let tmp = Expr::sym("swap__tmp");
            let exchanged = printed.replace(&from, &tmp).replace(&to, &from).replace(&tmp, &to);
            if sp.zero(&sub(should, &exchanged))? {
                return Ok(Fault::Swapped { from, to, should: should.clone() });
            }
        }
    }
    Ok(Fault::Related { ratio: r.clone(), should: should.clone() })
}

/// A power as (base, exponent); anything else as (itself, 1).
fn split_pow(e: &Expr) -> (Expr, Rational) {
    match e {
        Expr::Pow(b, p) => ((**b).clone(), *p),
        other => (other.clone(), Rational::ONE),
    }
}

/// The power of `atom` in a monomial (sin, cos, symbols; a root definition counts in its own powers).
fn power_in(t: &Expr, atom: &Expr) -> Rational {
    let (base, unit) = split_pow(atom);
    let mut p = Rational::ZERO;
    for f in t.factors() {
        let (b, e) = split_pow(f);
        if b == base {
            p = p.checked_add(e).unwrap_or(p);
        }
    }
    // In units of the atom (√β counts β^(1/2) as 1).
    Rational::new(p.num * unit.den, p.den * unit.num)
}

/// A readable description of `should = ratio × printed`.
pub(super) fn describe_ratio(ratio: &Expr, printed: &Expr, names: &dyn Fn(&Expr) -> String) -> String {
    let mut c = Rational::ONE;
    let mut atoms = Vec::new();
    for f in ratio.factors() {
        match f {
            Expr::Num(r) => c = *r,
            other => atoms.push(split_pow(other)),
        }
    }
    let mut parts = Vec::new();
    if c.num < 0 {
        parts.push("sign flipped".to_string());
        c = c.neg();
    }
    if !c.is_one() {
        parts.push(format!("wrong numeric factor (should be multiplied by {c})"));
    }
    for (a, e) in &atoms {
        let (base, unit) = match a {
            Expr::Pow(b, u) => ((**b).clone(), *u),
            other => (other.clone(), Rational::ONE),
        };
        let e_base = e.checked_mul(unit).unwrap_or(*e);
        let have = power_in(printed, &Expr::pow(base.clone(), Rational::ONE));
        let want = have.checked_add(e_base).unwrap_or(have);
        let bn = names(&base);
        if have.is_zero() {
            parts.push(format!("missing factor {}", names(&Expr::pow(base.clone(), e_base))));
        } else if want.is_zero() {
            parts.push(format!("extra factor {}", names(&Expr::pow(base.clone(), have))));
        } else {
            parts.push(format!("wrong power of {bn} (printed {bn}^{have}, derived {bn}^{want})"));
        }
    }
    if parts.is_empty() { "differs".into() } else { parts.join(", ") }
}
