//! A printed equation of motion in the form "… = 0" (`kind = "residual"`),
//! against lagrangen's derived residual M q̈ + h − Q (one coordinate).

use lagrangen_derive::algebra::expr::Expr;

use super::consequence::effect_fn;
use super::groups::Comparison;
use super::model::{ModelCtx, derived_residual, q_sym};
use super::printed::{derived_groups, printed_groups, sum};
use super::{Auditor, R};
use crate::CheckKind;
use crate::format::Equation;

impl<'a> Auditor<'a> {
    /// A printed equation of motion "… = 0" against the derived residual
    /// M q̈ + h − Q: term by term, units (of a generalized force), ½·dM/dθ,
    /// and the A it implies at its equilibrium.
    pub(super) fn residual(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        if mc.d.nq() != 1 {
            return Err("residual entries are supported for one coordinate".into());
        }
        let derived = derived_residual(mc);
        let groups = printed_groups(mc, e, false, None)?;
        let printed: Vec<Expr> = groups.iter().flat_map(|g| g.values.clone()).collect();
        self.status(e, mc, &sum(&printed), &derived)?;
        let dg = derived_groups(mc, &derived)?;
        let effect = effect_fn(self.file, e, mc, derived.clone(), true);
        let cmp = Comparison { e, mc, check: CheckKind::Term, against: "the derivation (lagrangen)", effect: &effect };
        self.compare_groups(&cmp, &groups, &dg)?;
        let want = mc.dims[&q_sym(&mc.d.q[0])];
        self.units(e, mc, &groups, want, "the generalized force");
        self.velocity_consistency(e, mc, &groups)?;
        self.consequence(e, mc, &sum(&printed), true)?;
        Ok(())
    }
}
