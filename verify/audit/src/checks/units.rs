//! Units of the printed terms, against the unit the equation requires (a
//! generalized force, an acceleration, the mass, its left-hand side). The
//! ground truth is the unit of every symbol in the model file and the units
//! the transcription gives the paper's own symbols; a printed number that
//! is one of the table's values is read as that quantity, in the table's
//! unit. A unit finding takes the severity of another finding at its place.

use std::collections::BTreeMap;

use lagrangen_derive::model::dims::dim_of;
use lagrangen_derive::units::{Dim, parse_unit};
use lagrangen_syntax::{Notation, scan};

use super::model::{ModelCtx, parse_paper};
use super::printed::PGroup;
use super::{Auditor, R};
use crate::format::{Equation, printed_number};
use crate::{CheckKind, Finding, Severity};

/// Table-literal hits of one group: positions, terms, symbol, unit, table, unit found.
type LiteralHits = (Vec<usize>, Vec<String>, String, String, String, String);

impl Auditor<'_> {
    /// Unit of every printed term against `want`; a group whose terms all have
    /// the same wrong unit is one finding.
    pub(super) fn units(&mut self, e: &Equation, mc: &ModelCtx, groups: &[PGroup], want: Dim, what: &str) {
        for g in groups {
            let mut bad = Vec::new();
            for (i, v) in g.values.iter().enumerate() {
                let syms = v.symbols();
                if syms.iter().all(|s| mc.dims.get(s).is_none_or(|d| d.is_dimensionless())) {
                    continue; // a pure number
                }
                match dim_of(v, &mc.dims) {
                    Ok(d) if d == want => {}
                    Ok(d) => bad.push((i, d.to_string())),
                    Err(m) => bad.push((i, m.0)),
                }
            }
            let whole = bad.len() > 1 && bad.len() == g.values.len() && bad.iter().all(|b| b.1 == bad[0].1);
            let items: Vec<(Option<usize>, String, String)> = if whole {
                vec![(None, g.texts.join(" + "), format!("all {} terms of the group have unit {}", bad.len(), bad[0].1))]
            } else {
                bad.iter().map(|(i, u)| (Some(i + 1), g.texts[*i].clone(), format!("the term has unit {u}"))).collect()
            };
            for (position, printed, has) in items {
                self.push(Finding {
                    number: 0,
                    depends: Vec::new(),
                    equation: e.id.clone(),
                    group: Some(g.name.clone()),
                    position,
                    check: CheckKind::Units,
                    kind: "wrong unit".into(),
                    printed,
                    derived: format!("a term of unit {want}"),
                    evidence: vec![format!("{has}; {what} has unit {want} (units of the model and of the transcription)")],
                    severity: Severity::Typo,
                    consequence: "the printed equation is dimensionally inconsistent".into(),
                });
            }
        }
    }

    /// A unit finding takes the severity of the first finding of another
    /// check at the same place: the same equation and group, and the same
    /// term or the whole group.
    pub(super) fn units_severity(&mut self) {
        let others: Vec<(String, Option<String>, Option<usize>, Severity)> = self
            .findings
            .iter()
            .filter(|f| f.check != CheckKind::Units)
            .map(|f| (f.equation.clone(), f.group.clone(), f.position, f.severity))
            .collect();
        for f in self.findings.iter_mut().filter(|f| f.check == CheckKind::Units) {
            if let Some(s) = others
                .iter()
                .find(|o| o.0 == f.equation && o.1 == f.group && (o.2 == f.position || o.2.is_none()))
                .map(|o| o.3)
            {
                f.severity = s;
            }
        }
    }

    /// Printed numbers that are a table's values: the term's unit with them taken as that quantity.
    pub(super) fn table_literals(&mut self, e: &Equation, mc: &ModelCtx, want: Dim) -> R<()> {
        let Some(model) = e.model.as_deref() else { return Ok(()) };
        let rows: Vec<(String, f64, String, String)> = self
            .file
            .table
            .iter()
            .filter(|t| t.model == model)
            .flat_map(|t| t.rows.iter().map(move |r| (t.id.clone(), r)))
            .filter_map(|(tid, r)| printed_number(&r.value).map(|(v, _)| (r.symbol.clone(), v, r.unit.clone(), tid)))
            .collect();
        let mut found: BTreeMap<(String, String), LiteralHits> = BTreeMap::new();
        for g in &e.groups {
            for (i, t) in g.terms.iter().enumerate() {
                for lit in decimal_literals(t) {
                    let Some((v, _)) = printed_number(&lit) else { continue };
                    let hits: Vec<&(String, f64, String, String)> = rows.iter().filter(|r| (r.1 - v).abs() <= 1e-12 * v.abs().max(1.0)).collect();
                    if hits.len() != 1 {
                        continue;
                    }
                    let (sy, _, unit, tid) = hits[0];
                    let Ok(ud) = parse_unit(unit) else { continue };
                    if ud.is_dimensionless() {
                        continue;
                    }
                    let text = format!("({})*({})", g.factor, t.replacen(&lit, "lit__", 1));
                    let x = parse_paper(&text)?;
                    let mut dims = mc.dims.clone();
                    dims.insert("lit__".into(), ud);
                    let x = x.substitute(&|s| mc.map.get(s).cloned());
                    let d = dim_of(&x, &dims);
                    if d.as_ref().is_ok_and(|d| *d == want) {
                        continue;
                    }
                    let got = d.map(|d| d.to_string()).unwrap_or_else(|m| m.0);
                    let entry = found.entry((g.name.clone(), lit.clone())).or_insert_with(|| (vec![], vec![], sy.clone(), unit.clone(), tid.clone(), got.clone()));
                    entry.0.push(i + 1);
                    entry.1.push(t.clone());
                }
            }
        }
        for ((group, lit), (positions, terms, sy, unit, tid, got)) in found {
            let lhs = e.lhs.clone().unwrap_or_default();
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: e.id.clone(),
                group: Some(group),
                position: (positions.len() == 1).then(|| positions[0]),
                check: CheckKind::Units,
                kind: format!("a table value used as a different quantity: {lit} is Table {tid}'s {sy} [{unit}]"),
                printed: terms.join(" + "),
                derived: format!("terms of unit {want}"),
                evidence: vec![format!(
                    "the only entry of Table {tid} with the value {lit} is {sy} [{unit}]; read as {sy}, term{} {} of the group ha{} unit {got}, but {lhs} has unit {want}",
                    if positions.len() > 1 { "s" } else { "" },
                    positions.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(" and "),
                    if positions.len() > 1 { "ve" } else { "s" }
                )],
                severity: Severity::Inconsistency,
                consequence: format!("the amplitude of {lhs} is a length of Table {tid} used as a force: its size in newtons is unfounded"),
            });
        }
        Ok(())
    }
}

/// The decimal literals of a printed expression (`0.056`): the numbers with
/// a decimal point, read by [`scan`] without exponents (in `1.5e3`, `1.5`),
/// where no letter, digit or `_` precedes them.
fn decimal_literals(t: &str) -> Vec<String> {
    let digits_and_point = Notation { exponent: false, ..Notation::CODE };
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(c) = t[i..].chars().next() {
        let after_name = t[..i].chars().next_back().is_some_and(|p| p.is_alphanumeric() || p == '_');
        if c.is_ascii_digit() && !after_name {
            match scan(t, i, digits_and_point) {
                Some(Ok(lit)) => {
                    if lit.fraction.is_some() {
                        out.push(lit.span.of(t).to_owned());
                    }
                    i = lit.span.end;
                    continue;
                }
                Some(Err(malformed)) => {
                    i = malformed.span.end;
                    continue;
                }
                None => {}
            }
        }
        i += c.len_utf8();
    }
    out
}
