//! A printed expression `lhs = …` (`kind = "expression"`): its units, and
//! its value against a derived output or definition of the model; a
//! difference with no single-term explanation is measured as an
//! approximation over the coordinate's range.

use std::collections::BTreeSet;
use std::f64::consts::PI;

use lagrangen_derive::algebra::expr::{Expr, lookup};
use lagrangen_derive::algebra::sym;
use lagrangen_derive::model::dims::dim_of;

use super::display::fmt_num;
use super::groups::Comparison;
use super::model::{ModelCtx, table_values};
use super::printed::{PGroup, printed_groups, sum};
use super::relation::{Outcome, analyze};
use super::{Auditor, R};
use crate::algebra::Key;
use crate::format::Equation;
use crate::{CheckKind, EquationStatus, Finding, Severity};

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

    /// An expression that differs from its counterpart by more than one term:
    /// the part with symbols that have no value, and the size of the rest.
    fn approximation(&mut self, e: &Equation, mc: &ModelCtx, g: &PGroup, derived: &Expr, diff: &Expr, against: &str) -> R<()> {
        let x = sym::expand(diff)?;
        let no_value: BTreeSet<String> = mc.paper_units.keys().filter(|k| !table_values(self.file, e.model.as_deref().unwrap_or("")).contains_key(*k)).cloned().collect();
        let (free, rest): (Vec<Expr>, Vec<Expr>) = x.terms().to_vec().into_iter().partition(|t| t.symbols().iter().any(|s| no_value.contains(s)));
        let rest = Expr::add(rest);
        let d = &mc.d;
        let c = &d.model.coordinates[0];
        let (lo, hi) = if c.range_declared { c.range } else { (-PI, PI) };
        let mut worst: (f64, f64) = (0.0, lo);
        let mut scale: f64 = 0.0;
        for k in 0..=720 {
            let q = lo + (hi - lo) * k as f64 / 720.0;
            let mut env = d.model.param_values();
            env.insert(d.q[0].clone(), q);
            for (n, xx) in &d.definitions {
                let v = xx.eval(&|s| lookup(&env, s));
                env.insert(n.clone(), v);
            }
            let v = rest.eval(&|s| lookup(&env, s)).abs();
            scale = scale.max(derived.eval(&|s| lookup(&env, s)).abs());
            if v > worst.0 {
                worst = (v, q);
            }
        }
        let mut evidence = vec![format!("printed − derived ({against}) = {} ≠ 0 symbolically", mc.show(&x, e))];
        if !free.is_empty() {
            evidence.push(format!("the terms {} use symbols with no value in the paper (an offset of the reference point)", mc.show(&Expr::add(free.clone()), e)));
        }
        evidence.push(format!(
            "the remaining difference is at most {} at {} = {} over [{}, {}] with the model's (Table 1) values, {:.2e} of the largest |derived| ({})",
            fmt_num(worst.0),
            mc.show(&Expr::sym(&d.q[0]), e),
            fmt_num(worst.1),
            fmt_num(lo),
            fmt_num(hi),
            worst.0 / scale.max(1e-300),
            fmt_num(scale)
        ));
        let small = worst.0 <= 1e-3 * scale;
        self.push(Finding {
            number: 0,
            equation: e.id.clone(),
            group: None,
            position: None,
            check: CheckKind::Term,
            kind: if small { "approximation of the exact expression".into() } else { "differs from the exact expression".into() },
            printed: g.texts.join(" + "),
            derived: mc.show(derived, e),
            evidence,
            severity: if small { Severity::Typo } else { Severity::WrongResult },
            consequence: if small {
                format!("an approximation (error ≤ {}) and a shifted origin; no printed result depends on eq. {}", fmt_num(worst.0), e.id)
            } else {
                "the printed expression is not the exact one".into()
            },
        });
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
