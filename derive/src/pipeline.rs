//! The derivation as one straight line ([`derive()`]): definitions → body
//! Jacobians → M(q), V → ∂M/∂q, Coriolis terms, ∂V/∂q, ∂D/∂q̇ → h, B_q, Q →
//! energies, Jacobians, outputs, the N = 1 closed form → checks →
//! linearization, with the wall time of each phase ([`Timings`]). The
//! symbolic steps run as jobs on the symbolica thread
//! ([`crate::algebra::sym::run`]); the checks are numeric and run on the
//! caller's.
//!
//! [`derive_beside`] is the parallel strategy beside it, with the same
//! result: the linearization runs on the symbolica thread while the checks,
//! and then whatever the caller gives it (code generation), run on the
//! caller's; the checks' errors come first, as if they had run before.

use std::sync::{Arc, Condvar, Mutex};

use crate::algebra::expr::Expr;
use crate::algebra::sym;
use crate::calculus::Ctx;
use crate::derivation::{Derivation, Linearization, Timings};
use crate::error::{ErrorKind, ModelError, Result};
use crate::lagrange::{self, OneCoordinate};
use crate::model::Model;

/// Derives the equations of motion of a validated model: the equations,
/// then the checks, then the linearizations, one after another.
pub fn derive(model: &Model) -> Result<Derivation> {
    let model = model.clone();
    let file = model.file.clone();
    let unavailable = |e: sym::Unavailable| ModelError::new(ErrorKind::Symbolica, &file, "", None, e.0);
    let d = sym::run(move || equations_on_symbolica_thread(model)).map_err(unavailable)??;
    let t = std::time::Instant::now();
    crate::checks::check_dimensions(&d)?;
    crate::checks::check_domain(&d)?;
    let checks = t.elapsed().as_secs_f64();
    let (mut d, linearized) = sym::run(move || {
        let t = std::time::Instant::now();
        let l = crate::linearize::linearize_all(&d);
        (d, l, t.elapsed().as_secs_f64())
    })
    .map(|(d, l, secs)| (d, l.map(|l| (l, secs))))
    .map_err(unavailable)?;
    let (linearizations, linearize) = linearized?;
    d.linearizations = linearizations;
    d.timings.checks = checks;
    d.timings.linearize = linearize;
    Ok(d)
}

/// The symbolica thread's linearization, for the caller's work beside it:
/// [`Linearized::wait`] blocks (without using the core) until it has ended
/// and gives the linearizations, or `None` when it failed (the error
/// reaches the caller of [`derive_beside`]).
#[derive(Default)]
pub struct Linearized {
    result: Mutex<Option<Option<Vec<Linearization>>>>,
    ended: Condvar,
}

impl Linearized {
    /// Blocks until the linearization has ended; its linearizations, or
    /// `None` when it failed.
    pub fn wait(&self) -> Option<Vec<Linearization>> {
        let mut r = self.result.lock().unwrap_or_else(|e| e.into_inner());
        while r.is_none() {
            r = self.ended.wait(r).unwrap_or_else(|e| e.into_inner());
        }
        r.clone().flatten()
    }

    fn set(&self, linearizations: Option<Vec<Linearization>>) {
        let mut r = self.result.lock().unwrap_or_else(|e| e.into_inner());
        if r.is_none() {
            *r = Some(linearizations);
        }
        self.ended.notify_all();
    }
}

/// Ends [`Linearized`]'s wait when dropped (with no linearizations, unless
/// they were set), so that a panicking linearization ends it too.
struct SetOnDrop(Arc<Linearized>);

impl Drop for SetOnDrop {
    fn drop(&mut self) {
        self.0.set(None);
    }
}

/// [`derive()`] by the parallel strategy, and `beside(d, linearized)` on
/// the caller's thread while the symbolica thread linearizes: `d` is the
/// derivation with everything but its `linearizations` (empty), after the
/// checks have passed, and `linearized` says when the linearization has
/// ended (so that `beside` can take the core it frees). So a caller can
/// start on what does not need the linearization (code generation) while
/// the second core computes it. `beside` is not called when the checks fail.
pub fn derive_beside<T>(model: &Model, beside: impl FnOnce(&Derivation, &Linearized) -> T) -> Result<(Derivation, T)> {
    let model = model.clone();
    let file = model.file.clone();
    let unavailable = |e: sym::Unavailable| ModelError::new(ErrorKind::Symbolica, &file, "", None, e.0);
    let d = Arc::new(sym::run(move || equations_on_symbolica_thread(model)).map_err(unavailable)??);
    let done = Arc::new(Linearized::default());
    let linearized = {
        let (d, ended) = (Arc::clone(&d), SetOnDrop(Arc::clone(&done)));
        sym::spawn(move || {
            let t = std::time::Instant::now();
            let l = crate::linearize::linearize_all(&d);
            drop(d);
            ended.0.set(l.as_ref().ok().cloned());
            (l, t.elapsed().as_secs_f64())
        })
        .map_err(unavailable)?
    };
    let t = std::time::Instant::now();
    let checked = crate::checks::check_dimensions(&d).and_then(|()| crate::checks::check_domain(&d));
    let checks = t.elapsed().as_secs_f64();
    let besides = checked.is_ok().then(|| beside(&d, &done));
    let (linearizations, linearize) = linearized.wait().map_err(unavailable)?;
    checked?;
    let mut d = Arc::try_unwrap(d).unwrap_or_else(|shared| (*shared).clone());
    d.linearizations = linearizations?;
    d.timings.checks = checks;
    d.timings.linearize = linearize;
    Ok((d, besides.expect("the checks passed")))
}

/// Everything up to the checks: the equations of motion and what is
/// derived from them, with the timings of those phases.
fn equations_on_symbolica_thread(model: Model) -> Result<Derivation> {
    let n = model.nq();
    let q: Vec<String> = model.coordinates.iter().map(|c| c.name.clone()).collect();
    let qd: Vec<String> = model.coordinates.iter().map(|c| c.velocity()).collect();
    let qdd: Vec<String> = model.coordinates.iter().map(|c| c.acceleration()).collect();
    let u: Vec<String> = model.inputs.iter().map(|c| c.name.clone()).collect();
    let t0 = std::time::Instant::now();
    let mut ctx = Ctx::new(&model);
    lagrange::definitions(&mut ctx)?;
    let ctx = ctx;

    // The equations of motion M q̈ + h = Q.
    let jacobians = lagrange::body_jacobians(&ctx)?;
    let mass = lagrange::mass_matrix(&ctx, &jacobians)?;
    let potential = lagrange::potential_energy(&ctx, &jacobians)?;
    let rayleigh = model.rayleigh.as_ref().map(|r| r.expr.clone()).unwrap_or_else(Expr::zero);
    let dmass = lagrange::mass_derivatives(&ctx, &mass)?;
    let coriolis = lagrange::coriolis(&ctx, &dmass, &qd)?;
    let potential_forces = ctx.grad_q(&potential)?;
    let dissipative_forces = ctx.grad(&rayleigh, &qd)?;
    let bias = ctx.rows(n, |ctx, i| {
        ctx.simplify_sum(vec![coriolis[i].clone(), potential_forces[i].clone(), dissipative_forces[i].clone()])
    })?;
    let input_matrix = lagrange::input_matrix(&ctx)?;
    let gen_forces = lagrange::generalized_forces(&input_matrix, &u);
    let equations = t0.elapsed().as_secs_f64();

    // What is derived from them.
    let body_energies = lagrange::body_energies(&ctx, &jacobians, &qd)?;
    ctx.at("body (the Jacobians of h and Q)");
    let dbias_dq = ctx.rows(n, |ctx, i| ctx.grad_q(&bias[i]))?;
    let dbias_dqd = ctx.rows(n, |ctx, i| ctx.grad(&bias[i], &qd))?;
    let dforce_dq = gen_forces.iter().map(|f| ctx.grad_q(f)).collect::<Result<Vec<_>>>()?;
    let kinetic = lagrange::kinetic_energy(&ctx, &mass, &qd)?;
    let energy = Expr::add(vec![kinetic.clone(), potential.clone()]);
    let outputs = lagrange::outputs(&ctx, &qd)?;
    let closed_form = (n == 1).then(|| {
        lagrange::closed_form(OneCoordinate {
            mass: &mass[0][0],
            dmass_dq: &dmass[0][0][0],
            bias: &bias[0],
            dbias_dq: &dbias_dq[0][0],
            dbias_dqd: &dbias_dqd[0][0],
            force: &gen_forces[0],
            dforce_dq: &dforce_dq[0][0],
            input_row: &input_matrix[0],
        })
    });

    ctx.at("constraint (J = ∂φ/∂q and J̇·q̇)");
    let (constraints, constraint_jacobian, constraint_bias) = lagrange::constraints(&ctx, &qd)?;

    let tree = crate::tree::kinematic_tree(&ctx, &gen_forces, &dissipative_forces)?;

    let mut d = Derivation {
        model: model.clone(),
        q,
        qd,
        qdd,
        u,
        definitions: ctx.defs.clone(),
        definition_gradients: ctx.def_grad.clone(),
        body_energies,
        kinetic,
        potential,
        rayleigh,
        mass_matrix: mass,
        coriolis,
        potential_forces,
        dissipative_forces,
        bias,
        input_matrix,
        gen_forces,
        dmass_dq: dmass,
        dbias_dq,
        dbias_dqd,
        dforce_dq,
        energy,
        outputs,
        drawing: crate::derivation::Drawing::of(&model),
        closed_form,
        linearizations: vec![],
        constraints,
        constraint_jacobian,
        constraint_bias,
        tree,
        timings: Timings::default(),
    };
    ctx.within_limits(&Expr::zero())?;
    let simplify = ctx.simplify_time.get();
    d.timings = Timings {
        equations,
        derive: t0.elapsed().as_secs_f64() - simplify,
        simplify,
        checks: 0.0,
        linearize: 0.0,
        peak_expanded_terms: ctx.peak_terms.get(),
    };
    Ok(d)
}
