//! A printed expression `lhs = …` (`kind = "expression"`): its units, and
//! its value against a derived output or definition of the model; a
//! difference with no single-term explanation is measured as an
//! approximation over the coordinate's range.

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::model::dims::dim_of;

use super::groups::Comparison;
use super::model::ModelCtx;
use super::printed::{PGroup, printed_groups, sum};
use super::relation::{Outcome, analyze};
use super::{Auditor, R};
use crate::algebra::Key;
use crate::format::Equation;
use crate::{CheckKind, EquationStatus, Severity};

impl<'a> Auditor<'a> {
    /// A printed `lhs = …`: units against the left-hand side (and table
    /// values used in it), and against its counterpart (a model output or
    /// definition) as one group, or as an approximation of it.
    pub(super) fn expression(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let groups = printed_groups(mc, e, false, None)?;
        let printed: Vec<Expr> = groups.iter().flat_map(|g| g.values.clone()).collect();
        let want = match (&e.counterpart, &e.lhs) {
            (_, Some(l)) if mc.dims.contains_key(l) || mc.map.contains_key(l) => {
                let x = mc.translate(l)?;
                dim_of(&x, &mc.dims).ok()
            }
            _ => None,
        };
        if let Some(w) = want {
            self.units(e, mc, &groups, w, &format!("the left-hand side {}", e.lhs.clone().unwrap_or_default()));
            self.table_literals(e, mc, w)?;
        }
        if let Some(c) = &e.counterpart {
            let derived = counterpart_expr(mc, c)?;
            self.status(e, mc, &sum(&printed), &derived)?;
            let all = PGroup {
                name: groups.iter().map(|g| g.name.clone()).collect::<Vec<_>>().join("+"),
                texts: groups.iter().flat_map(|g| g.texts.clone()).collect(),
                values: printed.clone(),
                key: Key::new(),
            };
            let o = analyze(&mc.space, &all.values, &derived)?;
            if let Outcome::Unexplained(diff) = &o {
                self.approximation(e, mc, &all, &derived, diff, c)?;
            } else {
                let none = |_: &Expr| (Severity::Typo, String::new());
                let cmp = Comparison { e, mc, check: CheckKind::Term, against: c, effect: &none };
                self.report_outcome(&cmp, &all, &derived, None, &o)?;
            }
        } else {
            self.status.push(EquationStatus {
                id: e.id.clone(),
                title: e.title.clone(),
                counterpart: "— (units only)".into(),
                symbolic_zero: None,
                max_relative_difference: None,
                findings: 0,
            });
        }
        Ok(())
    }
}

/// The derived counterpart named by `output:<name>` or `definition:<name>`.
fn counterpart_expr(mc: &ModelCtx, c: &str) -> R<Expr> {
    if let Some(o) = c.strip_prefix("output:") {
        return mc.d.outputs.iter().find(|x| x.name == o).map(|x| x.expr.clone()).ok_or_else(|| format!("no output `{o}`"));
    }
    if let Some(o) = c.strip_prefix("definition:") {
        return mc.d.definitions.iter().find(|x| x.0 == o).map(|x| x.1.clone()).ok_or_else(|| format!("no definition `{o}`"));
    }
    Err(format!("unknown counterpart `{c}`"))
}
