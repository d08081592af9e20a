//! A printed chain of equalities `lhs = m₁ = m₂ = …` (`kind = "chain"`),
//! checked within itself: the members against each other (symbolically,
//! with the transcription's map) and against the unit of `lhs`.

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::algebra::sym;
use lagrangen_derive::model::dims::dim_of;
use lagrangen_derive::units::Dim;

use super::model::ModelCtx;
use super::relation::describe_ratio;
use super::{Auditor, R};
use crate::algebra::sub;
use crate::format::Equation;
use crate::{CheckKind, EquationStatus, Finding, Severity};

/// The class of each member (members whose difference is zero share one,
/// numbered in order of first appearance) and the number of classes.
fn equal_classes(mc: &ModelCtx, members: &[Expr]) -> R<(Vec<usize>, usize)> {
    let mut class = vec![usize::MAX; members.len()];
    let mut next = 0;
    for i in 0..members.len() {
        if class[i] != usize::MAX {
            continue;
        }
        class[i] = next;
        for j in i + 1..members.len() {
            if class[j] == usize::MAX && mc.space.zero(&sub(&members[i], &members[j]))? {
                class[j] = next;
            }
        }
        next += 1;
    }
    Ok((class, next))
}

impl<'a> Auditor<'a> {
    /// A printed chain `lhs = member 1 = member 2 = …`: the members that
    /// agree symbolically form classes, the first member of the largest
    /// (the first of equals) is the reference, every member outside it is a
    /// finding with its relation to the reference; every member's unit
    /// against that of `lhs`.
    pub(super) fn chain(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let lhs = e.lhs.as_deref().ok_or("a chain needs `lhs`")?;
        let want = dim_of(&mc.translate(lhs)?, &mc.dims)?;
        let members: Vec<Expr> = e.members.iter().map(|m| mc.translate(m)).collect::<R<_>>()?;
        // Classes of equal members; the largest is the reference.
        let (class, next) = equal_classes(mc, &members)?;
        let best = (0..next).max_by_key(|c| (class.iter().filter(|x| *x == c).count(), usize::MAX - c)).unwrap_or(0);
        let reference = class.iter().position(|c| *c == best).unwrap_or(0);
        let units_of: Vec<Result<Dim, String>> = members.iter().map(|m| dim_of(m, &mc.dims).map_err(String::from)).collect();
        for (i, m) in members.iter().enumerate() {
            let unit_ok = units_of[i].as_ref().is_ok_and(|d| *d == want);
            if !unit_ok {
                let got = units_of[i].clone().map(|d| d.to_string()).unwrap_or_else(|m| m);
                self.push(Finding {
                    number: 0,
                    depends: Vec::new(),
                    equation: e.id.clone(),
                    group: Some(format!("member {}", i + 1)),
                    position: None,
                    check: CheckKind::Units,
                    kind: "wrong unit".into(),
                    printed: e.members[i].clone(),
                    derived: format!("a quantity of unit {want} ({lhs})"),
                    evidence: vec![format!("the member has unit {got}; {lhs} has unit {want}")],
                    severity: Severity::Typo,
                    consequence: String::new(),
                });
            }
            if class[i] == best {
                continue;
            }
            let r = mc.space.fit_monomial(&members[reference], m);
            let (kind, derived) = match &r {
                Some(r) if mc.space.zero(&sub(&members[reference], &Expr::mul(vec![r.clone(), m.clone()])))? => {
                    (describe_ratio(r, m, &|x| mc.show(x, e)), mc.show(&sym::expand(&Expr::mul(vec![r.clone(), m.clone()]))?, e))
                }
                _ => ("differs".into(), mc.show(&members[reference], e)),
            };
            let ref_units_ok = units_of[reference].as_ref().is_ok_and(|d| *d == want);
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: e.id.clone(),
                group: Some(format!("member {}", i + 1)),
                position: None,
                check: CheckKind::Consistency,
                kind: format!("member {} ≠ member {}: {kind}", i + 1, reference + 1),
                printed: e.members[i].clone(),
                derived,
                evidence: vec![format!(
                    "members {} agree symbolically (with the transcription's map {}), member {} does not{}",
                    (0..members.len()).filter(|j| class[*j] == best).map(|j| (j + 1).to_string()).collect::<Vec<_>>().join(" and "),
                    mc.map.iter().filter(|(k, _)| e.members.iter().any(|m| m.contains(k.as_str()))).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", "),
                    i + 1,
                    if ref_units_ok && !unit_ok { "; the majority has the right unit, this member does not" } else { "" }
                )],
                severity: Severity::Typo,
                consequence: format!("the chain of equalities for {lhs} is broken at member {}", i + 1),
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: "its own members".into(),
            symbolic_zero: Some(next == 1),
            max_relative_difference: None,
            findings: 0,
        });
        Ok(())
    }
}
