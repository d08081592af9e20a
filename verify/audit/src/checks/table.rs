//! The paper's tables against the model file: each row's printed value
//! against the parameter's value (at the printed precision), and its
//! printed unit against the parameter's unit, with the printed terms whose
//! unit the printed one would change.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::model::dims::dim_of;
use lagrangen_derive::units::parse_unit;

use super::display::fmt_full;
use super::model::ModelCtx;
use super::precision::entry_matches;
use super::{Auditor, R};
use crate::format::{Table, printed_number};
use crate::{CheckKind, Finding, Severity};

impl<'a> Auditor<'a> {
    /// Every row of a printed table whose symbol maps to a parameter of the
    /// model: its value at the printed precision, and its unit (with the
    /// terms whose unit a wrong printed unit would change).
    pub(super) fn table(&mut self, t: &Table) -> R<()> {
        let models: &'a BTreeMap<String, ModelCtx> = self.models;
        let mc = models.get(&t.model).ok_or_else(|| format!("table {}: unknown model `{}`", t.id, t.model))?;
        for r in &t.rows {
            let Some(target) = mc.map.get(&r.symbol) else { continue };
            let Expr::Sym(ms) = target else { continue };
            let Some(p) = mc.d.model.parameters.iter().find(|p| &p.name == ms) else { continue };
            let printed_dim = parse_unit(&r.unit).map_err(|m| format!("Table {}: {m}", t.id))?;
            if let Some((v, dec)) = printed_number(&r.value)
                && !entry_matches(v, dec, p.value)
            {
                self.push(Finding {
                    number: 0,
                    depends: Vec::new(),
                    equation: format!("Table {}", t.id),
                    group: Some(r.symbol.clone()),
                    position: None,
                    check: CheckKind::Digits,
                    kind: "value differs from the model".into(),
                    printed: r.value.clone(),
                    derived: fmt_full(p.value),
                    evidence: vec![format!("{} = {} in {}", p.name, p.value, mc.d.model.file.display())],
                    severity: Severity::WrongResult,
                    consequence: String::new(),
                });
            }
            if printed_dim == p.dim {
                continue;
            }
            // Where does it enter, and what unit does that term get with the printed unit?
            let mut dims = mc.dims.clone();
            dims.insert(ms.to_string(), printed_dim);
            let mut uses = Vec::new();
            for e in self.file.equation.iter().filter(|e| e.model.as_deref() == Some(t.model.as_str())) {
                for g in &e.groups {
                    for (i, term) in g.terms.iter().enumerate() {
                        let Ok(x) = mc.translate(&format!("({})*({})", g.factor, term)) else { continue };
                        if !x.symbols().contains(ms.as_str()) {
                            continue;
                        }
                        if let (Ok(with_model), Ok(with_table)) = (dim_of(&x, &mc.dims), dim_of(&x, &dims))
                            && with_model != with_table
                        {
                            uses.push(format!("eq. {}, {}, term {} `{}` has unit {} with the printed unit instead of {}", e.id, g.name, i + 1, term, with_table, with_model));
                        }
                    }
                }
            }
            self.push(Finding {
                number: 0,
                depends: Vec::new(),
                equation: format!("Table {}", t.id),
                group: Some(r.symbol.clone()),
                position: None,
                check: CheckKind::Units,
                kind: "wrong unit".into(),
                printed: format!("{} {}", r.value, r.unit),
                derived: format!("{} {} ({})", fmt_full(p.value), p.unit, p.dim),
                evidence: std::iter::once(format!("the printed unit {} is {}; the equations need {} ({})", r.unit, printed_dim, p.dim, p.unit)).chain(uses).collect(),
                severity: Severity::Typo,
                consequence: format!("the terms with {} are dimensionally inconsistent with the printed unit; the value is used in {}", r.symbol, p.unit),
            });
        }
        Ok(())
    }
}
