//! The term-by-term comparison of an equation's printed groups with the
//! groups of its counterpart (the derivation, or another printed equation).
//!
//! Printed and derived groups meet by key (the powers of masses,
//! velocities, accelerations and inputs, [`super::printed`]); a printed
//! group with a key that no derived group has is paired with the unused
//! derived group that explains it most simply (a wrong group factor), and
//! derived groups left over are dropped groups. Each pair is compared by
//! [`analyze`] and every difference becomes a finding, its severity and
//! consequence given by the caller's `effect` of the group's delta.

use std::collections::{BTreeMap, BTreeSet};

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::algebra::sym;

use super::display::{fmt_num, point_text};
use super::model::ModelCtx;
use super::printed::{PGroup, sum};
use super::relation::{Fault, Outcome, analyze, classify_swap, describe_ratio};
use super::{Auditor, R};
use crate::algebra::{Key, key_expr, key_ratio, neg, sub};
use crate::format::Equation;
use crate::{CheckKind, Finding, Severity};

/// One comparison of printed groups with their counterpart: the equation
/// and its model, the check its findings belong to, what the groups are
/// compared with (named in the evidence), and the severity and consequence
/// of a group's delta (printed − derived).
pub(super) struct Comparison<'c> {
    pub(super) e: &'c Equation,
    pub(super) mc: &'c ModelCtx,
    pub(super) check: CheckKind,
    pub(super) against: &'c str,
    pub(super) effect: &'c dyn Fn(&Expr) -> (Severity, String),
}

impl Comparison<'_> {
    /// An expression in the paper's names of the equation.
    fn show(&self, x: &Expr) -> String {
        self.mc.show(x, self.e)
    }
}

/// A printed group paired with the derived group of another key that
/// explains it most simply.
struct Pairing {
    /// The derived group's key.
    key: Key,
    /// The derived group.
    derived: Expr,
    /// ρ = derived key / printed key.
    rho: Expr,
    /// The printed values times ρ.
    scaled: Vec<Expr>,
    /// The rescaled printed group against the derived one.
    outcome: Outcome,
}

/// What a finding on one group says, before its severity.
struct Described {
    kind: String,
    position: Option<usize>,
    printed: String,
    derived: String,
    evidence: Vec<String>,
}

impl Auditor<'_> {
    /// Matches printed groups to derived groups and reports every difference.
    pub(super) fn compare_groups(&mut self, c: &Comparison, printed: &[PGroup], derived: &BTreeMap<Key, Expr>) -> R<()> {
        let mut used: BTreeSet<Key> = BTreeSet::new();
        let pending = self.compare_same_keys(c, printed, derived, &mut used)?;
        // Groups whose printed factor differs from every derived one: pair each
        // with the unused derived group that explains it most simply.
        for g in pending {
            match closest_group(c.mc, g, derived, &used)? {
                None => self.extra_group(c, g),
                Some(p) => {
                    used.insert(p.key.clone());
                    self.group_factor(c, g, p)?;
                }
            }
        }
        self.dropped_groups(c, derived, &used);
        Ok(())
    }

    /// Compares each printed group with the derived group of its key, the
    /// first printed group of a key only; the others are returned.
    fn compare_same_keys<'p>(&mut self, c: &Comparison, printed: &'p [PGroup], derived: &BTreeMap<Key, Expr>, used: &mut BTreeSet<Key>) -> R<Vec<&'p PGroup>> {
        let mut pending = Vec::new();
        for g in printed {
            if let Some(d) = derived.get(&g.key)
                && !used.contains(&g.key)
            {
                used.insert(g.key.clone());
                let o = analyze(&c.mc.space, &g.values, d)?;
                self.report_outcome(c, g, d, None, &o)?;
            } else {
                pending.push(g);
            }
        }
        Ok(pending)
    }

    /// A printed group with no derived counterpart at all.
    fn extra_group(&mut self, c: &Comparison, g: &PGroup) {
        let delta = sum(&g.values);
        let (severity, consequence) = (c.effect)(&delta);
        self.push(Finding {
            number: 0,
            depends: Vec::new(),
            equation: c.e.id.clone(),
            group: Some(g.name.clone()),
            position: None,
            check: c.check,
            kind: "extra group (no derived counterpart)".into(),
            printed: g.texts.join(" + "),
            derived: "0".into(),
            evidence: vec![format!("{} has no group with the factor {}", c.against, c.show(&key_expr(&g.key)))],
            severity,
            consequence,
        });
    }

    /// A printed group paired with a derived group of another key: the
    /// relation of the whole group (the key ratio, times a group-level
    /// factor if there is one) is one finding; what is left within the
    /// rescaled group is reported term by term.
    fn group_factor(&mut self, c: &Comparison, g: &PGroup, p: Pairing) -> R<()> {
        let Pairing { key: k, derived: d, rho, scaled, outcome: o } = p;
        let pk = key_expr(&g.key);
        let dk = key_expr(&k);
        // The whole relation of the group: the key ratio times a group-level factor.
        let (ratio, whole) = match &o {
            Outcome::Match => (rho.clone(), true),
            Outcome::Scaled(r) => (sym::expand(&Expr::mul(vec![rho.clone(), r.clone()]))?, true),
            _ => (rho.clone(), false),
        };
        let kind = match classify_swap(&c.mc.space, &pk, &ratio, &dk)? {
            Fault::Swapped { from, to, .. } => {
                format!("swapped symbol in the group's factor: {} printed where the derivation has {}", c.show(&from), c.show(&to))
            }
            _ => format!("group factor: {}", describe_ratio(&ratio, &sum(&g.values), &|x| c.show(x))),
        };
        let delta = sub(&sum(&g.values), &d);
        let (severity, consequence) = (c.effect)(&delta);
        self.push(Finding {
            number: 0,
            depends: Vec::new(),
            equation: c.e.id.clone(),
            group: Some(g.name.clone()),
            position: None,
            check: c.check,
            kind,
            printed: g.texts.join(" + "),
            derived: c.show(&sym::expand(&d)?),
            evidence: vec![format!(
                "{} = ({}) × printed group, proved symbolically (printed factor {}, derived {})",
                c.against,
                c.show(&ratio),
                c.show(&pk),
                c.show(&dk)
            )],
            severity,
            consequence,
        });
        if !whole {
            let g2 = PGroup { name: g.name.clone(), texts: g.texts.clone(), values: scaled, key: k.clone() };
            self.report_outcome(c, &g2, &d, Some(&g.values), &o)?;
        }
        Ok(())
    }

    /// The derived groups (not zero) that no printed group was paired with.
    fn dropped_groups(&mut self, c: &Comparison, derived: &BTreeMap<Key, Expr>, used: &BTreeSet<Key>) {
        for (k, d) in derived {
            if used.contains(k) || d.is_zero() {
                continue;
            }
            let (severity, consequence) = (c.effect)(&neg(d));
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: c.e.id.clone(),
                group: None,
                position: None,
                check: c.check,
                kind: "dropped group".into(),
                printed: "0".into(),
                derived: c.show(d),
                evidence: vec![format!("{} has this group and the printed equation has none with the factor {}", c.against, c.show(&key_expr(k)))],
                severity,
                consequence,
            });
        }
    }

    /// Reports one printed group's [`Outcome`] against the derived group `d`
    /// (nothing for a match); `original`: the printed values before a group
    /// factor was corrected, for the severity of the whole group's delta.
    pub(super) fn report_outcome(&mut self, c: &Comparison, g: &PGroup, d: &Expr, original: Option<&[Expr]>, o: &Outcome) -> R<()> {
        let orig = original.unwrap_or(&g.values);
        let group_delta = sub(&sum(orig), d);
        let Some(Described { kind, position, printed, derived, mut evidence }) = describe_outcome(c, g, d, o)? else {
            return Ok(());
        };
        evidence.push(format!("compared with {}", c.against));
        let (severity, consequence) = (c.effect)(&group_delta);
        self.push(Finding {
            number: 0,
            depends: Vec::new(),
            equation: c.e.id.clone(),
            group: Some(g.name.clone()),
            position,
            check: c.check,
            kind,
            printed,
            derived,
            evidence,
            severity,
            consequence,
        });
        Ok(())
    }
}

/// The unused derived group that explains the printed group `g` most
/// simply once `g` is rescaled by the ratio of the keys: a match before one
/// wrong or dropped term before a group-level factor (the fewer symbols in
/// it the better), then the smaller key ratio; the first of equals in key
/// order. `None` when no derived group explains it.
fn closest_group(mc: &ModelCtx, g: &PGroup, derived: &BTreeMap<Key, Expr>, used: &BTreeSet<Key>) -> R<Option<Pairing>> {
    let mut best: Option<(usize, Pairing)> = None;
    let cands: Vec<(Key, Expr)> = derived.iter().filter(|(k, _)| !used.contains(*k)).map(|(k, v)| (k.clone(), v.clone())).collect();
    for (k, d) in cands {
        let kr = key_ratio(&k, &g.key);
        let rho = key_expr(&kr);
        let scaled: Vec<Expr> = g.values.iter().map(|v| sym::expand(&Expr::mul(vec![rho.clone(), v.clone()])).map_err(String::from)).collect::<R<_>>()?;
        let o = analyze(&mc.space, &scaled, &d)?;
        let score = match &o {
            Outcome::Match => 0,
            Outcome::Term { .. } | Outcome::Dropped { .. } => 100,
            Outcome::Scaled(r) => 200 + 10 * r.factors().iter().filter(|f| !matches!(f, Expr::Num(_))).count(),
            Outcome::Unexplained(_) => continue,
        } + kr.values().map(|e| e.unsigned_abs() as usize).sum::<usize>();
        if best.as_ref().is_none_or(|b| score < b.0) {
            best = Some((score, Pairing { key: k, derived: d, rho, scaled, outcome: o }));
        }
    }
    Ok(best.map(|(_, p)| p))
}

/// The kind, position, printed and derived text and the evidence of a
/// finding on one group's outcome; `None` for a match.
fn describe_outcome(c: &Comparison, g: &PGroup, d: &Expr, o: &Outcome) -> R<Option<Described>> {
    let show = |x: &Expr| c.show(x);
    let mc = c.mc;
    let point = &mc.space.points[0];
    let at = |x: &Expr| mc.space.eval(x, point);
    Ok(Some(match o {
        Outcome::Match => return Ok(None),
        Outcome::Scaled(r) => {
            let desc = describe_ratio(r, &sum(&g.values), &show);
            let full = sym::expand(d)?;
            Described {
                kind: format!("whole group: {desc}"),
                position: None,
                printed: g.texts.join(" + "),
                derived: show(&full),
                evidence: vec![format!("{} = ({}) × printed group, proved symbolically", c.against, show(r))],
            }
        }
        Outcome::Term { flipped, index, fault } => {
            let i = *index;
            let prefix = if *flipped { "the rest of the group has the opposite sign; " } else { "" };
            let p = &g.values[i];
            let (kind, should) = match fault {
                Fault::Extra => ("extra term".to_string(), Expr::zero()),
                Fault::Related { ratio, should } => (describe_ratio(ratio, p, &show), should.clone()),
                Fault::Swapped { from, to, should } => (format!("swapped symbol: {} printed where the derivation has {}", show(from), show(to)), should.clone()),
                Fault::Replaced { should } => ("wrong term".to_string(), should.clone()),
            };
            let evidence = vec![
                format!(
                    "should-be term = derived group − (printed group − this term) = {}; (printed group with it) − derived group = 0 symbolically",
                    show(&should)
                ),
                format!("numerically at the sample point ({}): printed term {}, should-be {}", point_text(mc, point, &sum(&g.values)), fmt_num(at(p)), fmt_num(at(&should))),
            ];
            Described { kind: format!("{prefix}{kind}"), position: Some(i + 1), printed: g.texts[i].clone(), derived: show(&should), evidence }
        }
        Outcome::Dropped { flipped, term } => {
            let prefix = if *flipped { "the group has the opposite sign; " } else { "" };
            Described {
                kind: format!("{prefix}dropped term"),
                position: Some(g.values.len() + 1),
                printed: "(absent)".into(),
                derived: show(term),
                evidence: vec![format!("derived group − printed group = {} symbolically", show(term))],
            }
        }
        Outcome::Unexplained(diff) => {
            let n = mc.space.normal(diff)?;
            Described {
                kind: "group differs (no single-term explanation)".into(),
                position: None,
                printed: g.texts.join(" + "),
                derived: show(&sym::expand(d)?),
                evidence: vec![
                    format!("printed − derived ≠ 0: its reduced numerator has {} terms", n.terms().len()),
                    format!("numerically at the sample point ({}): printed {}, derived {}", point_text(mc, point, diff), fmt_num(at(&sum(&g.values))), fmt_num(at(d))),
                ],
            }
        }
    }))
}
