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

impl Auditor<'_> {
    /// Matches printed groups to derived groups and reports every difference.
    /// `effect` gives severity and consequence of a group delta (printed − derived).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn compare_groups(
        &mut self,
        e: &Equation,
        mc: &ModelCtx,
        printed: &[PGroup],
        derived: &BTreeMap<Key, Expr>,
        check: CheckKind,
        against: &str,
        effect: &dyn Fn(&Expr) -> (Severity, String),
    ) -> R<()> {
        let mut used: BTreeSet<Key> = BTreeSet::new();
        let mut pending = Vec::new();
        for (gi, g) in printed.iter().enumerate() {
            if let Some(d) = derived.get(&g.key)
                && !used.contains(&g.key)
            {
                used.insert(g.key.clone());
                let o = analyze(&mc.space, &g.values, d)?;
                self.report_outcome(e, mc, g, d, None, &o, check, against, effect)?;
            } else {
                pending.push(gi);
            }
        }
        // Groups whose printed factor differs from every derived one: pair each
        // with the unused derived group that explains it most simply.
        for gi in pending {
            let g = &printed[gi];
            let mut best: Option<(usize, Key, Expr, Vec<Expr>, Outcome, Expr)> = None;
            let cands: Vec<(Key, Expr)> = derived.iter().filter(|(k, _)| !used.contains(*k)).map(|(k, v)| (k.clone(), v.clone())).collect();
            for (k, d) in cands {
                let kr = key_ratio(&k, &g.key);
                let rho = key_expr(&kr);
                let scaled: Vec<Expr> = g.values.iter().map(|v| sym::expand(&Expr::mul(vec![rho.clone(), v.clone()]))).collect::<R<_>>()?;
                let o = analyze(&mc.space, &scaled, &d)?;
                let score = match &o {
                    Outcome::Match => 0,
                    Outcome::Term { .. } | Outcome::Dropped { .. } => 100,
                    Outcome::Scaled(r) => 200 + 10 * r.factors().iter().filter(|f| !matches!(f, Expr::Num(_))).count(),
                    Outcome::Unexplained(_) => continue,
                } + kr.values().map(|e| e.unsigned_abs() as usize).sum::<usize>();
                if best.as_ref().is_none_or(|b| score < b.0) {
                    best = Some((score, k, d, scaled, o, rho));
                }
            }
            let Some((_, k, d, scaled, o, rho)) = best else {
                let delta = sum(&g.values);
                let (severity, consequence) = effect(&delta);
                self.push(Finding {
                    number: 0,
                    equation: e.id.clone(),
                    group: Some(g.name.clone()),
                    position: None,
                    check,
                    kind: "extra group (no derived counterpart)".into(),
                    printed: g.texts.join(" + "),
                    derived: "0".into(),
                    evidence: vec![format!("{against} has no group with the factor {}", mc.show(&key_expr(&g.key), e))],
                    severity,
                    consequence,
                });
                continue;
            };
            used.insert(k.clone());
            let pk = key_expr(&g.key);
            let dk = key_expr(&k);
            // The whole relation of the group: the key ratio times a group-level factor.
            let (ratio, whole) = match &o {
                Outcome::Match => (rho.clone(), true),
                Outcome::Scaled(r) => (sym::expand(&Expr::mul(vec![rho.clone(), r.clone()]))?, true),
                _ => (rho.clone(), false),
            };
            let kind = match classify_swap(&mc.space, &pk, &ratio, &dk)? {
                Fault::Swapped { from, to, .. } => {
                    format!("swapped symbol in the group's factor: {} printed where the derivation has {}", mc.show(&from, e), mc.show(&to, e))
                }
                _ => format!("group factor: {}", describe_ratio(&ratio, &sum(&g.values), &|x| mc.show(x, e))),
            };
            let delta = sub(&sum(&g.values), &d);
            let (severity, consequence) = effect(&delta);
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(g.name.clone()),
                position: None,
                check,
                kind,
                printed: g.texts.join(" + "),
                derived: mc.show(&sym::expand(&d)?, e),
                evidence: vec![format!(
                    "{against} = ({}) × printed group, proved symbolically (printed factor {}, derived {})",
                    mc.show(&ratio, e),
                    mc.show(&pk, e),
                    mc.show(&dk, e)
                )],
                severity,
                consequence,
            });
            if !whole {
                let g2 = PGroup { name: g.name.clone(), texts: g.texts.clone(), values: scaled, key: k.clone() };
                self.report_outcome(e, mc, &g2, &d, Some(&g.values), &o, check, against, effect)?;
            }
        }
        for (k, d) in derived {
            if used.contains(k) || d.is_zero() {
                continue;
            }
            let (severity, consequence) = effect(&neg(d));
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: None,
                position: None,
                check,
                kind: "dropped group".into(),
                printed: "0".into(),
                derived: mc.show(d, e),
                evidence: vec![format!("{against} has this group and the printed equation has none with the factor {}", mc.show(&key_expr(k), e))],
                severity,
                consequence,
            });
        }
        Ok(())
    }

    /// Reports one printed group's [`Outcome`] against the derived group `d`
    /// (nothing for a match); `original`: the printed values before a group
    /// factor was corrected, for the severity of the whole group's delta.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn report_outcome(
        &mut self,
        e: &Equation,
        mc: &ModelCtx,
        g: &PGroup,
        d: &Expr,
        original: Option<&[Expr]>,
        o: &Outcome,
        check: CheckKind,
        against: &str,
        effect: &dyn Fn(&Expr) -> (Severity, String),
    ) -> R<()> {
        let show = |x: &Expr| mc.show(x, e);
        let point = &mc.space.points[0];
        let at = |x: &Expr| mc.space.eval(x, point);
        let orig = original.unwrap_or(&g.values);
        let group_delta = sub(&sum(orig), d);
        let (kind, position, printed, derived, mut evidence) = match o {
            Outcome::Match => return Ok(()),
            Outcome::Scaled(r) => {
                let desc = describe_ratio(r, &sum(&g.values), &show);
                let full = sym::expand(d)?;
                (
                    format!("whole group: {desc}"),
                    None,
                    g.texts.join(" + "),
                    show(&full),
                    vec![format!("{against} = ({}) × printed group, proved symbolically", show(r))],
                )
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
                let ev = vec![
                    format!(
                        "should-be term = derived group − (printed group − this term) = {}; (printed group with it) − derived group = 0 symbolically",
                        show(&should)
                    ),
                    format!("numerically at the sample point ({}): printed term {}, should-be {}", point_text(mc, point, &sum(&g.values)), fmt_num(at(p)), fmt_num(at(&should))),
                ];
                (format!("{prefix}{kind}"), Some(i + 1), g.texts[i].clone(), show(&should), ev)
            }
            Outcome::Dropped { flipped, term } => {
                let prefix = if *flipped { "the group has the opposite sign; " } else { "" };
                (
                    format!("{prefix}dropped term"),
                    Some(g.values.len() + 1),
                    "(absent)".into(),
                    show(term),
                    vec![format!("derived group − printed group = {} symbolically", show(term))],
                )
            }
            Outcome::Unexplained(diff) => {
                let n = mc.space.normal(diff)?;
                (
                    "group differs (no single-term explanation)".into(),
                    None,
                    g.texts.join(" + "),
                    show(&sym::expand(d)?),
                    vec![
                        format!("printed − derived ≠ 0: its reduced numerator has {} terms", n.terms().len()),
                        format!("numerically at the sample point ({}): printed {}, derived {}", point_text(mc, point, diff), fmt_num(at(&sum(&g.values))), fmt_num(at(d))),
                    ],
                )
            }
        };
        evidence.push(format!("compared with {against}"));
        let (severity, consequence) = effect(&group_delta);
        self.push(Finding {
            number: 0,
            equation: e.id.clone(),
            group: Some(g.name.clone()),
            position,
            check,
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
