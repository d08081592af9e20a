//! Consequences at the table's values: the state matrix A that a printed
//! equation of motion implies at its equilibrium, computed numerically from
//! the printed form with the model's parameter values, against the printed
//! A downstream and the derivation's; and how much a fault in one printed
//! group changes A (or the input column of B), which sets the severity of
//! a term finding.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::{Expr, lookup};

use super::display::{eig2, fmt_mat, fmt_num};
use super::model::{ModelCtx, q_sym};
use super::precision::{entry_matches, matches_printed};
use super::printed::{printed_groups, printed_matrix, sum};
use super::{Auditor, R};
use crate::format::{Equation, PaperFile};
use crate::{CheckKind, Finding, Severity, Site};

/// The state matrix A = [[0, 1], [∂q̈/∂q, ∂q̈/∂q̇]] at q = `q0`, q̇ = 0 with
/// the inputs and `Q_<q>` zero, of a residual R(q, q̇, q̈) = 0
/// (`residual = true`, solved for q̈ from its values at q̈ = 0 and 1, so
/// taken as affine in q̈) or of q̈ = f(q, q̇); central differences with step
/// 10⁻⁶, the model's parameter values. One coordinate.
pub(super) fn linearize(mc: &ModelCtx, expr: &Expr, residual: bool, q0: f64) -> Vec<Vec<f64>> {
    let d = &mc.d;
    let mut base: BTreeMap<String, f64> = d.model.param_values();
    for s in mc.paper_units.keys() {
        base.entry(s.clone()).or_insert(f64::NAN);
    }
    for u in &d.u {
        base.insert(u.clone(), 0.0);
    }
    base.insert(q_sym(&d.q[0]), 0.0);
    let f = |q: f64, qd: f64| -> f64 {
        let mut env = base.clone();
        env.insert(d.q[0].clone(), q);
        env.insert(d.qd[0].clone(), qd);
        for (n, x) in &d.definitions {
            let v = x.eval(&|s| lookup(&env, s));
            env.insert(n.clone(), v);
        }
        if residual {
            env.insert(d.qdd[0].clone(), 0.0);
            let r0 = expr.eval(&|s| lookup(&env, s));
            env.insert(d.qdd[0].clone(), 1.0);
            let r1 = expr.eval(&|s| lookup(&env, s));
            -r0 / (r1 - r0)
        } else {
            expr.eval(&|s| lookup(&env, s))
        }
    };
    let h = 1e-6;
    let a21 = (f(q0 + h, 0.0) - f(q0 - h, 0.0)) / (2.0 * h);
    let a22 = (f(q0, h) - f(q0, -h)) / (2.0 * h);
    vec![vec![0.0, 1.0], vec![a21, a22]]
}

/// ∂q̈/∂Q at (q0, 0) of a residual or state-space form (the input column of B for Q),
/// by the difference of q̈ at Q = ±1 (exact for q̈ affine in Q).
pub(super) fn input_gain(mc: &ModelCtx, expr: &Expr, residual: bool, q0: f64) -> f64 {
    let d = &mc.d;
    let mut env: BTreeMap<String, f64> = d.model.param_values();
    for u in &d.u {
        env.insert(u.clone(), 0.0);
    }
    env.insert(d.q[0].clone(), q0);
    env.insert(d.qd[0].clone(), 0.0);
    for (n, x) in &d.definitions {
        let v = x.eval(&|s| lookup(&env, s));
        env.insert(n.clone(), v);
    }
    let mut f = |qv: f64| -> f64 {
        env.insert(q_sym(&d.q[0]), qv);
        if residual {
            env.insert(d.qdd[0].clone(), 0.0);
            let r0 = expr.eval(&|s| lookup(&env, s));
            env.insert(d.qdd[0].clone(), 1.0);
            let r1 = expr.eval(&|s| lookup(&env, s));
            -r0 / (r1 - r0)
        } else {
            expr.eval(&|s| lookup(&env, s))
        }
    };
    (f(1.0) - f(-1.0)) / 2.0
}

/// The mass M(q0) of a one-coordinate model at the model's parameter values.
pub(super) fn mass_at(mc: &ModelCtx, q0: f64) -> f64 {
    let d = &mc.d;
    let mut env: BTreeMap<String, f64> = d.model.param_values();
    env.insert(d.q[0].clone(), q0);
    for (n, x) in &d.definitions {
        let v = x.eval(&|s| lookup(&env, s));
        env.insert(n.clone(), v);
    }
    d.mass_matrix[0][0].eval(&|s| lookup(&env, s))
}

/// The derivation's linearization at the named equilibrium.
pub(super) fn lin<'m>(mc: &'m ModelCtx, name: &str) -> R<&'m lagrangen_derive::Linearization> {
    mc.d.linearizations.iter().find(|l| l.name == name).ok_or_else(|| format!("the model has no equilibrium `{name}`"))
}

/// How a fault in a residual or state-space entry changes the linearization.
///
/// The faulty form is the derived `base` plus a group's delta (printed −
/// derived), everything else as derived. If it changes A at the entry's
/// equilibrium: a wrong result when the printed downstream A follows the
/// faulty form or there is none, else an inconsistency. If A is unchanged
/// but the input column of B is not: a wrong result when the printed
/// downstream B follows the faulty form, else an inconsistency. Otherwise
/// a typo. An entry without an equilibrium has no consequence (a typo).
pub(super) fn effect_fn<'b>(file: &'b PaperFile, e: &'b Equation, mc: &'b ModelCtx, base: Expr, residual: bool) -> impl Fn(&Expr) -> (Severity, String) + 'b {
    move |delta: &Expr| {
        let Some(eqname) = e.equilibrium.as_deref() else {
            return (Severity::Typo, format!("no printed result of the paper depends on eq. {}", e.id));
        };
        let Ok(l) = lin(mc, eqname) else {
            return (Severity::Typo, String::new());
        };
        let q0 = l.q_values[0];
        let faulty = Expr::add(vec![base.clone(), delta.clone()]);
        let faulty = mc.d.inline_definitions(&faulty);
        let faulty = substitute_atoms(e, mc, &faulty, false);
        let a_f = linearize(mc, &faulty, residual, q0);
        let a_d = &l.a_values;
        let effect = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (a_f[i][j] - a_d[i][j]).abs()).fold(0.0, f64::max);
        if effect < 1e-7 * (1.0 + a_d[1][0].abs()) {
            // A is unchanged; the input column of B may not be.
            let base_full = substitute_atoms(e, mc, &mc.d.inline_definitions(&base), false);
            let b_f = input_gain(mc, &faulty, residual, q0);
            let b_d = input_gain(mc, &base_full, residual, q0);
            if (b_f - b_d).abs() > 1e-9 * b_d.abs().max(1e-300) {
                let used = format!(
                    "A at {eqname} is unchanged, but used as printed eq. {} gives ∂(q̈)/∂{} = {} there instead of the derivation's 1/M = {}",
                    e.id,
                    q_sym(&mc.d.q[0]),
                    fmt_num(b_f),
                    fmt_num(b_d)
                );
                if let Some(bid) = e.downstream_b.as_deref()
                    && let Ok((pb, dec)) = printed_matrix(file, bid)
                    && pb.len() == 2
                    && entry_matches(pb[1][0], dec[1][0], b_f)
                {
                    // Eq. {bid}'s B states its input to be an acceleration (a convention);
                    // the torque of this equation still needs 1/M.
                    return (Severity::Inconsistency, format!("{used}; the printed B of eq. {bid} ({}) has the same number, but there the input is an acceleration by convention, not the torque of eq. {}", fmt_num(pb[1][0]), e.id));
                }
                return (Severity::Inconsistency, used);
            }
            return (Severity::Typo, format!("none at {eqname}: the linearization there is unchanged (A = {})", fmt_mat(a_d)));
        }
        let used = format!("used as printed (all else as derived), eq. {} gives A = {} at {eqname}, {}; the derivation gives A = {}", e.id, fmt_mat(&a_f), eig2(&a_f), fmt_mat(a_d));
        let Some(ds) = e.downstream.as_deref() else {
            return (Severity::WrongResult, used);
        };
        match printed_matrix(file, ds) {
            Ok((pa, dec)) if matches_printed(&pa, &dec, a_d) => {
                (Severity::Inconsistency, format!("{used}; the printed eq. {ds} agrees with the derivation, not with eq. {} as printed", e.id))
            }
            Ok((pa, dec)) if matches_printed(&pa, &dec, &a_f) => (Severity::WrongResult, format!("{used}; the printed eq. {ds} follows the faulty form")),
            _ => (Severity::Inconsistency, used),
        }
    }
}

impl Auditor<'_> {
    /// The A a printed form implies at the equilibrium, against the printed downstream A.
    pub(super) fn consequence(&mut self, e: &Equation, mc: &ModelCtx, printed: &Expr, residual: bool) -> R<()> {
        let (Some(eqname), Some(ds)) = (e.equilibrium.as_deref(), e.downstream.as_deref()) else { return Ok(()) };
        let l = lin(mc, eqname)?;
        let full = substitute_atoms(e, mc, &mc.d.inline_definitions(printed), true);
        let a_p = linearize(mc, &full, residual, l.q_values[0]);
        let (pa, dec) = printed_matrix(self.file, ds)?;
        if matches_printed(&pa, &dec, &a_p) {
            return Ok(());
        }
        self.push(Finding {
            number: 0,
            depends: vec![Site { equation: e.id.clone(), group: None, position: None }],
            equation: e.id.clone(),
            group: None,
            position: None,
            check: CheckKind::Consequence,
            kind: format!("eq. {} as printed does not give the A of eq. {ds}", e.id),
            printed: format!("A = {} from eq. {} at {eqname} ({})", fmt_mat(&a_p), e.id, eig2(&a_p)),
            derived: format!("printed eq. {ds}: A = {}; derivation: A = {}", fmt_mat(&pa), fmt_mat(&l.a_values)),
            evidence: vec![format!(
                "Jacobian of eq. {} exactly as printed (solved for {} where needed) at {eqname}, q = {}, with the model's (Table 1) values, by central differences",
                e.id,
                mc.show(&Expr::sym(mc.qdd()), e),
                fmt_num(l.q_values[0])
            )],
            severity: Severity::Inconsistency,
            consequence: format!("eq. {ds} cannot have been computed from eq. {} as printed", e.id),
        });
        Ok(())
    }
}

/// Replaces the atoms of a state-space entry: by the printed sub-expression
/// (`printed` given) or by the derived one.
pub(super) fn substitute_atoms(e: &Equation, mc: &ModelCtx, x: &Expr, printed: bool) -> Expr {
    let mut out = x.clone();
    for a in &e.atoms {
        let value = match printed {
            true => match printed_groups(mc, e, false, Some(a)) {
                Ok(g) => mc.d.inline_definitions(&sum(&g.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>())),
                Err(_) => continue,
            },
            false => mc.d.inline_definitions(&mc.d.mass_matrix[0][0]),
        };
        out = out.substitute(&|s| (s == a).then(|| value.clone()));
    }
    out
}
