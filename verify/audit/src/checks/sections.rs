//! Model inconsistencies between sections: the same printed group (the
//! same factor, e.g. `m2·θ̈₂`) in the equations of motion of two models,
//! each a single term of the same shape (the same powers of symbols of the
//! same units) but with different numbers, models one body two ways; the
//! number names the body (m·L²/3 a bar pivoted at its end, m·L²/2 a disc
//! about its centre, …). Found from the printed terms alone.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::{Expr, Rational};
use lagrangen_derive::algebra::sym;
use lagrangen_derive::model::dims::dim_of;

use super::model::{ModelCtx, parse_paper};
use super::{Auditor, R};
use crate::format::{Equation, Kind};
use crate::{CheckKind, Finding, Severity};

/// A monomial's number and its shape: the powers of its symbols, each
/// symbol named by its unit (so that `r2` and `l2` are alike).
type Shape = (Rational, Vec<(String, Rational)>);

/// The number and shape of a printed single-term group in the paper's
/// names, with the units of `mc`; `None` if it is not a monomial.
fn shape(mc: &ModelCtx, factor: &str, term: &str) -> R<Option<Shape>> {
    let x = sym::expand(&parse_paper(&format!("({factor})*({term})"))?)?;
    if x.terms().len() != 1 {
        return Ok(None);
    }
    let mut coef = Rational::int(1);
    let mut powers: Vec<(String, Rational)> = Vec::new();
    for f in x.factors() {
        let (s, p) = match f {
            Expr::Num(r) => {
                coef = *r;
                continue;
            }
            Expr::Sym(s) => (s.to_string(), Rational::int(1)),
            Expr::Pow(b, p) => match &**b {
                Expr::Sym(s) => (s.to_string(), *p),
                _ => return Ok(None),
            },
            _ => return Ok(None),
        };
        let Ok(m) = mc.translate(&s) else { return Ok(None) };
        let unit = dim_of(&m, &mc.dims).map(|d| d.to_string()).unwrap_or_else(|_| s.clone());
        powers.push((unit, p));
    }
    powers.sort();
    Ok(Some((coef, powers)))
}

/// The body a coefficient c of m·L² describes.
fn body(c: Rational) -> &'static str {
    match (c.num, c.den) {
        (1, 3) => "a uniform bar of that length pivoted at its end (J = m·L²/3)",
        (1, 2) => "a uniform disc of that radius about its centre (J = m·L²/2)",
        (1, 12) => "a uniform bar of that length about its centre (J = m·L²/12)",
        (1, 1) => "a point mass (or a thin ring) at that distance (J = m·L²)",
        (2, 5) => "a uniform sphere of that radius about its centre (J = 2m·L²/5)",
        _ => "another body",
    }
}

impl Auditor<'_> {
    /// Every pair of printed equations of motion of two models with a
    /// group of the same printed factor that is one term of the same shape
    /// in both, but with different numbers.
    pub(super) fn sections(&mut self) -> R<()> {
        let eqs: Vec<&Equation> = self.file.equation.iter().filter(|e| e.kind == Kind::Residual && e.model.is_some()).collect();
        for (i, a) in eqs.iter().enumerate() {
            for b in &eqs[i + 1..] {
                if a.model == b.model {
                    continue;
                }
                let (ma, mb) = (self.model(a)?, self.model(b)?);
                let gb: BTreeMap<&str, _> = b.groups.iter().map(|g| (g.factor.as_str(), g)).collect();
                for ga in &a.groups {
                    let Some(gb) = gb.get(ga.factor.as_str()) else { continue };
                    if ga.terms.len() != 1 || gb.terms.len() != 1 || ga.factor == "1" {
                        continue;
                    }
                    let (Some((ca, sa)), Some((cb, sb))) = (shape(ma, &ga.factor, &ga.terms[0])?, shape(mb, &gb.factor, &gb.terms[0])?) else { continue };
                    if sa != sb || ca == cb {
                        continue;
                    }
                    self.push(Finding {
                        number: 0,
                        depends: Vec::new(),
                        equation: b.id.clone(),
                        group: Some(gb.name.clone()),
                        position: None,
                        check: CheckKind::Model,
                        kind: format!("the same body modelled differently in eq. {} and eq. {}", a.id, b.id),
                        printed: format!("eq. {}: {}*{}", b.id, gb.factor, gb.terms[0]),
                        derived: format!("eq. {}: {}*{}", a.id, ga.factor, ga.terms[0]),
                        evidence: vec![
                            format!("eq. {} ({}, {}): coefficient {ca} of m·L², {}", a.id, a.title, ma.d.model.file.display(), body(ca)),
                            format!("eq. {} ({}, {}): coefficient {cb} of m·L², {}", b.id, b.title, mb.d.model.file.display(), body(cb)),
                            "both terms have the same factor and the same powers of symbols of the same units; only the number differs".into(),
                        ],
                        severity: Severity::Inconsistency,
                        consequence: format!("the two sections do not describe one mechanism: the inertia of this body differs by the factor {}", fmt_ratio(cb, ca)),
                    });
                }
            }
        }
        Ok(())
    }
}

fn fmt_ratio(a: Rational, b: Rational) -> String {
    let (n, d) = (a.num * b.den, a.den * b.num);
    let g = gcd(n.abs(), d.abs()).max(1);
    if d / g == 1 { format!("{}", n / g) } else { format!("{}/{}", n / g, d / g) }
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}
