//! A printed state-space row q̈ = f(q, q̇) (`kind = "state_space"`), against
//! the derivation solved for the acceleration and against the printed
//! equation of motion it claims to solve (one coordinate, the mass as at
//! most one atom).

use lagrangen_derive::algebra::expr::{Expr, Rational};
use lagrangen_derive::algebra::sym;
use lagrangen_derive::units::Dim;

use super::consequence::effect_fn;
use super::groups::Comparison;
use super::model::{ModelCtx, derived_residual, q_sym};
use super::printed::{PGroup, derived_groups, printed_groups, sum};
use super::{Auditor, R};
use crate::algebra::{neg, sub};
use crate::format::Equation;
use crate::algebra::Key;
use crate::{CheckKind, Severity, Site};

impl<'a> Auditor<'a> {
    /// A printed q̈ = f(q, q̇) against the derivation solved for the
    /// acceleration, (Q − h)/M, with the printed mass M as an atom on both
    /// sides: the printed M against the derived one, the right-hand side
    /// term by term, units (of an acceleration), the structure against the
    /// printed equation of motion it `solves`, and the A it implies.
    pub(super) fn state_space(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        if mc.d.nq() != 1 || e.atoms.len() > 1 {
            return Err("state_space entries are supported for one coordinate and at most one atom (the mass)".into());
        }
        let start = self.findings.len();
        let m_atom = e.atoms.first().cloned();
        let minv = match &m_atom {
            Some(a) => Expr::pow(Expr::sym(a), Rational::int(-1)),
            None => Expr::pow(mc.d.mass_matrix[0][0].clone(), Rational::int(-1)),
        };
        let q_gen = Expr::sym(&q_sym(&mc.d.q[0]));
        let derived = sym::expand(&Expr::mul(vec![sub(&q_gen, &mc.d.bias[0]), minv.clone()]))?;
        let rhs_groups = printed_groups(mc, e, true, None)?;
        let printed: Vec<Expr> = rhs_groups.iter().flat_map(|g| g.values.clone()).collect();
        // The mass under 1/( ).
        if let Some(a) = &m_atom {
            let mg = printed_groups(mc, e, false, Some(a))?;
            let dm = derived_groups(mc, &mc.d.mass_matrix[0][0])?;
            let base = derived_residual(mc);
            let eff = effect_fn(self.file, e, mc, base, true);
            let eff2 = |delta: &Expr| eff(&Expr::mul(vec![delta.clone(), Expr::sym(mc.qdd())]));
            let cmp = Comparison { e, mc, check: CheckKind::Term, against: "the derivation's M (lagrangen)", effect: &eff2 };
            self.compare_groups(&cmp, &mg, &dm)?;
            self.units(e, mc, &mg, mc.dims[a], "the mass M");
        }
        // The right-hand side, with M as an atom on both sides.
        self.status(e, mc, &sum(&printed), &derived)?;
        let dg = derived_groups(mc, &derived)?;
        let eff = effect_fn(self.file, e, mc, derived.clone(), false);
        let cmp = Comparison { e, mc, check: CheckKind::Term, against: "the derivation solved for the acceleration (lagrangen)", effect: &eff };
        self.compare_groups(&cmp, &rhs_groups, &dg)?;
        let cd = mc.d.model.coordinates[0].dim;
        self.units(e, mc, &rhs_groups, cd / Dim::TIME.powi(2), &format!("the acceleration {}", e.lhs.clone().unwrap_or_default()));
        // Structure: the printed equation of motion solved for the highest derivative.
        if let Some(sid) = &e.solves {
            let se = self.file.equation(sid).ok_or_else(|| format!("solves: no equation `{sid}`"))?;
            let sg = printed_groups(mc, se, false, None)?;
            let qdd = mc.qdd().to_string();
            let (inertia, rest): (Vec<&PGroup>, Vec<&PGroup>) = sg.iter().partition(|g| g.key.get(&qdd) == Some(&1));
            let rest_sum = sum(&rest.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>());
            let solved = sym::expand(&Expr::mul(vec![neg(&rest_sum), minv.clone()]))?;
            let sgd = derived_groups(mc, &solved)?;
            let none = |_: &Expr| (Severity::Inconsistency, format!("eq. {} is not eq. {sid} solved for the highest derivative", e.id));
            let against = format!("the printed eq. {sid} solved for {}", mc.show(&Expr::sym(&qdd), se));
            let cmp = Comparison { e, mc, check: CheckKind::Structure, against: &against, effect: &none };
            self.compare_groups(&cmp, &rhs_groups, &sgd)?;
            if let Some(a) = &m_atom {
                let mg = printed_groups(mc, e, false, Some(a))?;
                let inertia_m = sym::expand(&Expr::mul(vec![sum(&inertia.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>()), Expr::pow(Expr::sym(&qdd), Rational::int(-1))]))?;
                let img = derived_groups(mc, &inertia_m)?;
                let against = format!("the printed inertia of eq. {sid}");
                let cmp = Comparison { e, mc, check: CheckKind::Structure, against: &against, effect: &none };
                self.compare_groups(&cmp, &mg, &img)?;
            }
            self.inherited(e, mc, start, &sg, &rhs_groups)?;
        }
        self.consequence(e, mc, &sum(&printed), false)?;
        Ok(())
    }

    /// A difference from the derivation (a term finding since `start`) that
    /// no structure finding with the same fault explains at its place is
    /// inherited from the printed equation it solves: it depends on the
    /// group of that equation with the same masses, velocities and inputs
    /// (the inertia groups for the mass `M.*`; the atoms and q̈ left out).
    fn inherited(&mut self, e: &Equation, mc: &ModelCtx, start: usize, solved: &[PGroup], rhs: &[PGroup]) -> R<()> {
        let Some(sid) = &e.solves else { return Ok(()) };
        let qdd = mc.qdd().to_string();
        let core = |k: &Key| -> Key { k.iter().filter(|(s, _)| !e.atoms.contains(s) && **s != qdd).map(|(s, p)| (s.clone(), *p)).collect() };
        let atom_groups = match e.atoms.first() {
            Some(a) => printed_groups(mc, e, false, Some(a))?,
            None => Vec::new(),
        };
        for i in start..self.findings.len() {
            let f = &self.findings[i];
            if f.check != CheckKind::Term || f.equation != e.id {
                continue;
            }
            let Some(gname) = f.group.clone() else { continue };
            let explained = self.findings[start..].iter().any(|s| s.check == CheckKind::Structure && s.group == f.group && (s.position == f.position || s.position.is_none()) && s.kind == f.kind);
            if explained {
                continue;
            }
            let (own, inertia) = match (atom_groups.iter().find(|g| g.name == gname), rhs.iter().find(|g| g.name == gname)) {
                (Some(g), _) => (g, true),
                (None, Some(g)) => (g, false),
                _ => continue,
            };
            let want = core(&own.key);
            let depends: Vec<Site> = solved
                .iter()
                .filter(|g| (g.key.get(&qdd) == Some(&1)) == inertia && core(&g.key) == want)
                .map(|g| Site { equation: sid.clone(), group: Some(g.name.clone()), position: None })
                .collect();
            self.findings[i].depends.extend(depends);
        }
        Ok(())
    }
}
