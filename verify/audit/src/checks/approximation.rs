//! A printed expression that differs from its exact counterpart by more
//! than one term: an approximation when the difference (offsets by symbols
//! without a value aside) is small over the coordinate's course, with its
//! bound computed over the course the table prints and over a full turn;
//! and what a table value of its left-hand side is (its stroke over the
//! course, named as √k times a parameter when it is one).

use std::collections::BTreeSet;
use std::f64::consts::PI;

use lagrangen_derive::algebra::expr::{Expr, lookup};
use lagrangen_derive::algebra::sym;

use super::display::fmt_num;
use super::model::{ModelCtx, parse_paper, table_values};
use super::printed::PGroup;
use super::{Auditor, R};
use crate::format::{Equation, printed_number};
use crate::{CheckKind, Finding, Severity};

/// Largest |x| over `[lo, hi]` of the coordinate (721 points), with the
/// model's values and definitions; and where.
fn worst_over(mc: &ModelCtx, x: &Expr, lo: f64, hi: f64) -> (f64, f64) {
    let mut worst = (0.0, lo);
    for k in 0..=720 {
        let q = lo + (hi - lo) * k as f64 / 720.0;
        let v = at(mc, x, q).abs();
        if v > worst.0 {
            worst = (v, q);
        }
    }
    worst
}

/// `x` at the coordinate value `q`, the model's values, symbols without a value 0.
fn at(mc: &ModelCtx, x: &Expr, q: f64) -> f64 {
    let d = &mc.d;
    let mut env = d.model.param_values();
    env.insert(d.q[0].clone(), q);
    for (n, xx) in &d.definitions {
        let v = xx.eval(&|s| lookup(&env, s));
        env.insert(n.clone(), v);
    }
    x.eval(&|s| if s == "pi" || env.contains_key(s) { lookup(&env, s) } else { 0.0 })
}

/// The course of the coordinate that a table prints as a range (`-pi/4 a
/// -3pi/4`, "a" the Portuguese "to"), as (low, high).
fn table_course(a: &Auditor, e: &Equation, mc: &ModelCtx) -> Option<(f64, f64)> {
    let model = e.model.as_deref()?;
    let q = &mc.d.q[0];
    let row = a.file.table.iter().filter(|t| t.model == model).flat_map(|t| t.rows.iter()).find(|r| mc.map.get(&r.symbol) == Some(&Expr::sym(q)))?;
    let (x, y) = row.value.split_once(" a ")?;
    let val = |t: &str| -> Option<f64> {
        let t = t.trim().replace("3pi", "3*pi").replace(',', ".");
        let v = parse_paper(&t).ok()?.eval(&|s| if s == "pi" { PI } else { f64::NAN });
        v.is_finite().then_some(v)
    };
    let (x, y) = (val(x)?, val(y)?);
    Some((x.min(y), x.max(y)))
}

/// `v / p` is √k (k = 2, 3, 5, 6, 7, 8, 10) or an integer k ≤ 10: the text `√k·name` or `k·name`.
fn as_multiple(v: f64, p: f64, name: &str) -> Option<String> {
    let r = v / p;
    for k in 1..=10u32 {
        if (r - f64::from(k)).abs() <= 1e-9 * r.abs() {
            return Some(format!("{k}·{name}"));
        }
        let s = f64::from(k).sqrt();
        if s.fract() != 0.0 && (r - s).abs() <= 1e-9 * r.abs() {
            return Some(format!("√{k}·{name}"));
        }
    }
    None
}

impl Auditor<'_> {
    /// An expression that differs from its counterpart by more than one term:
    /// the part with symbols that have no value, the size of the rest over
    /// the course and a full turn, and what the table's value of the
    /// left-hand side is.
    pub(super) fn approximation(&mut self, e: &Equation, mc: &ModelCtx, g: &PGroup, derived: &Expr, diff: &Expr, against: &str) -> R<()> {
        let x = sym::expand(diff)?;
        let values = table_values(self.file, e.model.as_deref().unwrap_or(""));
        let no_value: BTreeSet<String> = mc.paper_units.keys().filter(|k| !values.contains_key(*k)).cloned().collect();
        let (free, rest): (Vec<Expr>, Vec<Expr>) = x.terms().to_vec().into_iter().partition(|t| t.symbols().iter().any(|s| no_value.contains(s)));
        let rest = Expr::add(rest);
        let d = &mc.d;
        let qname = mc.show(&Expr::sym(&d.q[0]), e);
        let course = table_course(self, e, mc);
        let (lo, hi) = course.unwrap_or(if d.model.coordinates[0].range_declared { d.model.coordinates[0].range } else { (-PI, PI) });
        let worst = worst_over(mc, &rest, lo, hi);
        let turn = worst_over(mc, &rest, -PI, PI);
        let scale = worst_over(mc, derived, lo, hi).0;
        let mut evidence = vec![format!("printed − derived ({against}) = {} ≠ 0 symbolically", mc.show(&x, e))];
        if !free.is_empty() {
            evidence.push(format!("the terms {} use symbols with no value in the paper (an offset of the reference point)", mc.show(&Expr::add(free.clone()), e)));
        }
        evidence.push(format!(
            "the remaining difference is at most {} (at {qname} = {}) over the course {qname} ∈ [{}, {}]{}, {:.2e} of the largest |derived| ({}); at most {} over a full turn",
            fmt_num(worst.0),
            fmt_num(worst.1),
            fmt_num(lo),
            fmt_num(hi),
            if course.is_some() { " (the table's range)" } else { "" },
            worst.0 / scale.max(1e-300),
            fmt_num(scale),
            fmt_num(turn.0)
        ));
        if let Some(s) = self.stroke_note(e, mc, g, course)? {
            evidence.push(s);
        }
        let small = worst.0 <= 1e-3 * scale;
        self.push(Finding {
            number: 0,
            depends: Vec::new(),
            equation: e.id.clone(),
            group: None,
            position: None,
            check: CheckKind::Term,
            kind: if small { "a correct approximation of the exact expression".into() } else { "differs from the exact expression".into() },
            printed: g.texts.join(" + "),
            derived: mc.show(derived, e),
            evidence,
            severity: if small { Severity::Approximation } else { Severity::WrongResult },
            consequence: if small {
                format!("not an erratum: an approximation (error ≤ {} over the course) and a shifted origin; no printed result depends on eq. {}", fmt_num(worst.0), e.id)
            } else {
                "the printed expression is not the exact one".into()
            },
        });
        Ok(())
    }

    /// The table's value of the left-hand side, if it is the printed
    /// expression's stroke over the course (within one unit of its last
    /// printed digit): the stroke, and the parameter it is a multiple of.
    fn stroke_note(&self, e: &Equation, mc: &ModelCtx, g: &PGroup, course: Option<(f64, f64)>) -> R<Option<String>> {
        let (Some(lhs), Some((lo, hi)), Some(model)) = (e.lhs.as_deref(), course, e.model.as_deref()) else { return Ok(None) };
        let Some((tid, row)) = self.file.table.iter().filter(|t| t.model == model).flat_map(|t| t.rows.iter().map(move |r| (&t.id, r))).find(|(_, r)| r.symbol == lhs) else {
            return Ok(None);
        };
        let Some((v, dec)) = printed_number(&row.value) else { return Ok(None) };
        let printed = Expr::add(g.values.clone());
        let stroke = (at(mc, &printed, hi) - at(mc, &printed, lo)).abs();
        if (stroke - v).abs() > 10f64.powi(-(dec as i32)) {
            return Ok(None);
        }
        let named = mc.d.model.parameters.iter().find_map(|p| as_multiple(stroke, p.value, &mc.show(&Expr::sym(&p.name), e)));
        Ok(Some(format!(
            "Table {tid}'s {lhs} = {} is not a position but the stroke of eq. {} over the course: {lhs}({}) − {lhs}({}) = {}{} ({} to {} decimals)",
            row.value,
            e.id,
            fmt_num(hi),
            fmt_num(lo),
            fmt_num(stroke),
            named.map(|n| format!(" = {n}")).unwrap_or_default(),
            if (stroke - v).abs() <= 0.5 * 10f64.powi(-(dec as i32)) { "rounded" } else { "truncated" },
            dec
        )))
    }
}
