//! The checks of the audit (see the module documentation of [`super`]),
//! one family a module. Everything here runs on the symbolica thread.
//!
//! - [`model`]: each model of the transcription derived by lagrangen, with
//!   the paper's names mapped onto it (the ground truth of most checks).
//! - One module per kind of printed equation ([`crate::format::Kind`]):
//!   [`residual`], [`state_space`], [`expression`], [`chain`], [`matrix`],
//!   [`linear_model`], [`gains`]; the tables in [`table`].
//! - The families of checks they share: the term-by-term comparison of
//!   printed groups ([`printed`], [`relation`], [`groups`]), units
//!   ([`units`]), consistency within the paper ([`consistency`]) and the
//!   consequences at the table's values ([`consequence`]).
//! - How numbers are compared and shown: [`precision`], [`display`].
//!
//! This module assembles the audit: findings keep the order in which the
//! checks produce them (tables first, then the equations in transcription
//! order), a unit finding takes the severity of another finding at the same
//! place ([`Auditor::units_severity`]), and they are numbered from 1.

mod approximation;
mod chain;
mod consequence;
mod consistency;
mod display;
mod expression;
mod gains;
mod groups;
mod linear_model;
mod matrix;
mod model;
mod precision;
mod printed;
mod relation;
mod residual;
mod sections;
mod state_space;
mod table;
mod units;

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_derive::algebra::expr::Expr;

use super::algebra::sub;
use super::format::{Equation, Kind, PaperFile};
use super::{Audit, EquationStatus, Finding};
use model::ModelCtx;

type R<T> = Result<T, String>;

/// The state of one audit: the transcription, its derived models, and the
/// findings and equation statuses in the order the checks produce them.
struct Auditor<'a> {
    file: &'a PaperFile,
    models: &'a BTreeMap<String, ModelCtx>,
    findings: Vec<Finding>,
    status: Vec<EquationStatus>,
}

/// Derives every model of the transcription, checks the tables and then
/// each equation in transcription order, and numbers the findings.
pub(super) fn audit_on_symbolica_thread(file: &PaperFile, root: &Path, name: &str) -> R<Audit> {
    let mut models = BTreeMap::new();
    for id in file.models.keys() {
        models.insert(id.clone(), ModelCtx::new(file, id, root)?);
    }
    let mut a = Auditor { file, models: &models, findings: vec![], status: vec![] };
    for t in &file.table {
        a.table(t)?;
    }
    for e in &file.equation {
        let before = a.findings.len();
        a.equation(e).map_err(|m| format!("equation {}: {m}", e.id))?;
        let n = a.findings.len() - before;
        if let Some(s) = a.status.iter_mut().find(|s| s.id == e.id) {
            s.findings = n;
        } else {
            a.status.push(EquationStatus {
                id: e.id.clone(),
                title: e.title.clone(),
                counterpart: e.counterpart.clone().unwrap_or_else(|| "—".into()),
                symbolic_zero: None,
                max_relative_difference: None,
                findings: n,
            });
        }
    }
    a.sections()?;
    a.units_severity();
    for (i, f) in a.findings.iter_mut().enumerate() {
        f.number = i + 1;
    }
    let errata = crate::errata::group(&a.findings);
    Ok(Audit { paper: file.paper.title.clone(), transcription: name.to_string(), equations: a.status, findings: a.findings, errata })
}

impl<'a> Auditor<'a> {
    fn push(&mut self, f: Finding) {
        self.findings.push(f);
    }

    fn model(&self, e: &Equation) -> R<&'a ModelCtx> {
        let id = e.model.as_deref().ok_or("this kind of equation needs `model`")?;
        self.models.get(id).ok_or_else(|| format!("unknown model `{id}`"))
    }

    /// Runs the check of the equation's kind.
    fn equation(&mut self, e: &Equation) -> R<()> {
        match e.kind {
            Kind::Residual => self.residual(e),
            Kind::StateSpace => self.state_space(e),
            Kind::Expression => self.expression(e),
            Kind::Chain => self.chain(e),
            Kind::Matrix => self.matrix(e),
            Kind::LinearModel => self.linear_model(e),
            Kind::Gains => self.gains(e),
        }
    }

    /// Records the whole-expression comparison of a printed equation with
    /// its derived counterpart: whether printed − derived is zero
    /// ([`crate::algebra::Space::zero`]), and the largest |printed − derived|
    /// at the sample points relative to the sum of the absolute values of
    /// the terms of both.
    fn status(&mut self, e: &Equation, mc: &ModelCtx, printed: &Expr, derived: &Expr) -> R<()> {
        let diff = sub(printed, derived);
        let zero = mc.space.zero(&diff)?;
        let mut worst: f64 = 0.0;
        let mut exprs: Vec<&Expr> = vec![printed, derived];
        exprs.extend(derived.terms().iter().chain(printed.terms()));
        for v in mc.space.at_points(&exprs) {
            let scale: f64 = v[2..].iter().map(|t| t.abs()).sum();
            worst = worst.max((v[0] - v[1]).abs() / scale.max(1e-300));
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: e.counterpart.clone().unwrap_or_else(|| "—".into()),
            symbolic_zero: Some(zero),
            max_relative_difference: Some(worst),
            findings: 0,
        });
        Ok(())
    }
}
