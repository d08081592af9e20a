//! The Euler–Lagrange equations, one function per quantity.
//!
//! For bodies with centre of gravity r_b(q), orientation φ_b(q), mass m_b and
//! moment of inertia J_b about the centre of gravity,
//!
//! ```text
//! T = Σ_b ½ m_b |v_b|² + ½ J_b ω_b²,  v_b = Σ_j ∂r_b/∂q_j q̇_j,  ω_b = Σ_j ∂φ_b/∂q_j q̇_j
//!   = ½ q̇ᵀ M(q) q̇,                   M_jk = Σ_b m_b ∂r_b/∂q_j·∂r_b/∂q_k + J_b ∂φ_b/∂q_j ∂φ_b/∂q_k
//! ```
//!
//! The velocities enter through the body Jacobians (the chain rule), so T is
//! never expanded as a whole. With L = T − V and the Rayleigh function D,
//! d/dt ∂L/∂q̇_i − ∂L/∂q_i + ∂D/∂q̇_i = Q_i becomes
//!
//! ```text
//! Σ_k M_ik q̈_k + h_i(q, q̇) = Q_i(q, u),
//! h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k + ∂V/∂q_i + ∂D/∂q̇_i
//! ```
//!
//! which is the Euler–Lagrange equation term by term: d/dt(M q̇)_i gives
//! M q̈ + Σ ∂M_ij/∂q_k q̇_j q̇_k, and ∂T/∂q_i gives ½ Σ ∂M_jk/∂q_i q̇_j q̇_k.
//! Definitions (named intermediate expressions such as β) stay symbols; a
//! derivative with respect to q_k goes through them by the chain rule.

use crate::algebra::expr::{Expr, Rational, float_to_rational};
use crate::calculus::Ctx;
use crate::derivation::{ClosedForm, DerivedOutput};
use crate::error::Result;
use crate::model::{Body, InputKind};

/// A body's velocity Jacobians ∂x/∂q, ∂y/∂q and ∂φ/∂q of its centre of
/// gravity and orientation (m/rad or 1, per coordinate unit), through
/// definitions, and its gravitational potential energy (J), unsimplified.
pub(crate) struct BodyJacobian {
    pub name: String,
    pub jx: Vec<Expr>,
    pub jy: Vec<Expr>,
    pub jw: Vec<Expr>,
    pub gravity_potential: Expr,
}

/// Adds every definition d to the context with its gradient ∂d/∂q_k
/// (through the definitions before it), so that later derivatives go
/// through d by the chain rule.
pub(crate) fn definitions(ctx: &mut Ctx<'_>) -> Result<()> {
    let model = ctx.model;
    for (di, d) in model.definitions.iter().enumerate() {
        ctx.at(format!("definition[{di}] (`{}`, its gradient)", d.name));
        let grad = (0..model.nq()).map(|k| ctx.dq(&d.src.expr, k).and_then(|g| ctx.simplify(&g))).collect::<Result<Vec<_>>>()?;
        ctx.defs.push((d.name.clone(), d.src.expr.clone()));
        ctx.def_grad.push(grad);
    }
    Ok(())
}

/// The velocity Jacobians and gravitational potential of every body.
pub(crate) fn body_jacobians(ctx: &Ctx<'_>) -> Result<Vec<BodyJacobian>> {
    let n = ctx.model.nq();
    let mut out = Vec::new();
    for (bi, b) in ctx.model.bodies.iter().enumerate() {
        ctx.at(format!("body[{bi}] (`{}`, its velocity Jacobian)", b.name));
        let jx = (0..n).map(|k| ctx.dq(&b.position[0].expr, k)).collect::<Result<Vec<_>>>()?;
        let jy = (0..n).map(|k| ctx.dq(&b.position[1].expr, k)).collect::<Result<Vec<_>>>()?;
        let jw = (0..n).map(|k| ctx.dq(&b.angle.expr, k)).collect::<Result<Vec<_>>>()?;
        out.push(BodyJacobian { name: b.name.clone(), jx, jy, jw, gravity_potential: gravity_potential(ctx, b) });
    }
    Ok(out)
}

/// V_b = −m_b g (d · r_b) for the gravity direction d (a unit vector), J;
/// zero without gravity.
fn gravity_potential(ctx: &Ctx<'_>, b: &Body) -> Expr {
    let Some((g, [dx, dy])) = &ctx.model.gravity else { return Expr::zero() };
    let d = |v: f64| Expr::rat(float_to_rational(v));
    Expr::mul(vec![
        Expr::num(-1),
        b.mass.expr.clone(),
        Expr::sym(g),
        Expr::add(vec![
            Expr::mul(vec![d(*dx), b.position[0].expr.clone()]),
            Expr::mul(vec![d(*dy), b.position[1].expr.clone()]),
        ]),
    ])
}

/// Body b's term of M_ij: m_b (∂x/∂q_i ∂x/∂q_j + ∂y/∂q_i ∂y/∂q_j) + J_b ∂φ/∂q_i ∂φ/∂q_j.
fn body_mass_term(b: &Body, jac: &BodyJacobian, i: usize, j: usize) -> Expr {
    Expr::add(vec![
        Expr::mul(vec![b.mass.expr.clone(), jac.jx[i].clone(), jac.jx[j].clone()]),
        Expr::mul(vec![b.mass.expr.clone(), jac.jy[i].clone(), jac.jy[j].clone()]),
        Expr::mul(vec![b.inertia.expr.clone(), jac.jw[i].clone(), jac.jw[j].clone()]),
    ])
}

/// The mass matrix M(q), symmetric, kg·(unit of q_i)⁻¹(unit of q_j)⁻¹·m².
/// When simplifying an entry fails, each body's term of it is simplified
/// alone, so that the error names the body at fault.
pub(crate) fn mass_matrix(ctx: &Ctx<'_>, jacobians: &[BodyJacobian]) -> Result<Vec<Vec<Expr>>> {
    let n = ctx.model.nq();
    let bodies = &ctx.model.bodies;
    // Row i: M[i][i..n], by [`Ctx::rows`].
    let upper = ctx.rows(n, |ctx, i| {
        (i..n)
            .map(|j| {
                let terms = bodies.iter().zip(jacobians).map(|(b, jac)| body_mass_term(b, jac, i, j));
                let sum = terms.fold(Expr::zero(), |acc, t| Expr::add(vec![acc, t]));
                ctx.at(format!("body (the mass matrix M[{i}][{j}])"));
                ctx.simplify(&sum).or_else(|e| {
                    for (bi, (b, jac)) in bodies.iter().zip(jacobians).enumerate() {
                        ctx.at(format!("body[{bi}] (`{}`, its terms of the mass matrix M[{i}][{j}])", b.name));
                        ctx.simplify(&body_mass_term(b, jac, i, j))?;
                    }
                    Err(e)
                })
            })
            .collect::<Result<Vec<Expr>>>()
    })?;
    let mut mass = vec![vec![Expr::zero(); n]; n];
    for (i, row) in upper.into_iter().enumerate() {
        for (j, m) in (i..n).zip(row) {
            mass[j][i] = m.clone();
            mass[i][j] = m;
        }
    }
    Ok(mass)
}

/// The potential energy V: gravity on every body plus the declared
/// potentials, J.
pub(crate) fn potential_energy(ctx: &Ctx<'_>, jacobians: &[BodyJacobian]) -> Result<Expr> {
    let mut terms: Vec<Expr> = jacobians.iter().map(|j| j.gravity_potential.clone()).collect();
    terms.extend(ctx.model.potentials.iter().map(|(_, p)| p.expr.clone()));
    ctx.at("body and potential (the potential energy V)");
    ctx.simplify(&Expr::add(terms))
}

/// `[k][i][j]` = ∂M_ij/∂q_k.
pub(crate) fn mass_derivatives(ctx: &Ctx<'_>, mass: &[Vec<Expr>]) -> Result<Vec<Vec<Vec<Expr>>>> {
    let n = mass.len();
    ctx.at("body (∂M/∂q and the velocity terms)");
    // Row i: ∇_q M[i][j] for j in i..n, by [`Ctx::rows`].
    let rows = ctx.rows(n, |ctx, i| (i..n).map(|j| ctx.grad_q(&mass[i][j])).collect::<Result<Vec<_>>>())?;
    let mut dmass = vec![vec![vec![Expr::zero(); n]; n]; n];
    for (i, row) in rows.into_iter().enumerate() {
        for (j, grad) in (i..n).zip(row) {
            for (k, d) in grad.into_iter().enumerate() {
                dmass[k][i][j] = d.clone();
                dmass[k][j][i] = d;
            }
        }
    }
    Ok(dmass)
}

/// The velocity-product terms Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k,
/// distributed term by term, in the unit of the generalized force.
pub(crate) fn coriolis(ctx: &Ctx<'_>, dmass: &[Vec<Vec<Expr>>], qd: &[String]) -> Result<Vec<Expr>> {
    let n = dmass.len();
    // One row per coordinate, by [`Ctx::rows`].
    ctx.rows(n, |ctx, i| {
        let mut t = Vec::new();
        for j in 0..n {
            for k in 0..n {
                for (dm, c) in [(&dmass[k][i][j], Rational::ONE), (&dmass[i][j][k], Rational::new(-1, 2))] {
                    if !dm.is_zero() {
                        t.push(times_velocities(dm, c, &qd[j], &qd[k]));
                    }
                }
            }
        }
        ctx.simplify_sum(t)
    })
}

/// B_q(q) = ∂Q/∂u by virtual work: 1 for a generalized force on its
/// coordinate, d · ∂p/∂q_i for a force of unit direction d on a point p.
pub(crate) fn input_matrix(ctx: &Ctx<'_>) -> Result<Vec<Vec<Expr>>> {
    let model = ctx.model;
    let mut input_matrix = vec![vec![Expr::zero(); model.nu()]; model.nq()];
    for (j, inp) in model.inputs.iter().enumerate() {
        ctx.at(format!("input[{j}] (`{}`, its generalized force)", inp.name));
        match &inp.kind {
            InputKind::Generalized { coordinate } => input_matrix[*coordinate][j] = Expr::num(1),
            InputKind::PointForce { point, direction } => {
                for (i, row) in input_matrix.iter_mut().enumerate() {
                    let w = Expr::add(vec![
                        Expr::mul(vec![direction[0].expr.clone(), ctx.dq(&point[0].expr, i)?]),
                        Expr::mul(vec![direction[1].expr.clone(), ctx.dq(&point[1].expr, i)?]),
                    ]);
                    row[j] = ctx.simplify(&w)?;
                }
            }
        }
    }
    Ok(input_matrix)
}

/// Q_i = Σ_j B_ij u_j.
pub(crate) fn generalized_forces(input_matrix: &[Vec<Expr>], u: &[String]) -> Vec<Expr> {
    input_matrix
        .iter()
        .map(|row| Expr::add(row.iter().zip(u).map(|(b, s)| Expr::mul(vec![b.clone(), Expr::sym(s)])).collect()))
        .collect()
}

/// Per body, for display: (name, T_b = ½ m |v|² + ½ J ω², V_b from gravity), J.
pub(crate) fn body_energies(ctx: &Ctx<'_>, jacobians: &[BodyJacobian], qd: &[String]) -> Result<Vec<(String, Expr, Expr)>> {
    let n = qd.len();
    let (two, half) = (Rational::int(2), Expr::rat(Rational::HALF));
    ctx.at("body (the kinetic energy of each body)");
    // One row per body, by [`Ctx::rows`].
    ctx.rows(jacobians.len(), |ctx, bi| {
        let (jac, b) = (&jacobians[bi], &ctx.model.bodies[bi]);
        let vel = |j: &Vec<Expr>| Expr::add((0..n).map(|k| Expr::mul(vec![j[k].clone(), Expr::sym(&qd[k])])).collect());
        let t = Expr::add(vec![
            Expr::mul(vec![half.clone(), b.mass.expr.clone(), Expr::pow(vel(&jac.jx), two)]),
            Expr::mul(vec![half.clone(), b.mass.expr.clone(), Expr::pow(vel(&jac.jy), two)]),
            Expr::mul(vec![half.clone(), b.inertia.expr.clone(), Expr::pow(vel(&jac.jw), two)]),
        ]);
        Ok((jac.name.clone(), ctx.simplify(&t)?, ctx.simplify(&jac.gravity_potential)?))
    })
}

/// T = ½ q̇ᵀ M q̇, J.
pub(crate) fn kinetic_energy(ctx: &Ctx<'_>, mass: &[Vec<Expr>], qd: &[String]) -> Result<Expr> {
    let mut kin = Vec::new();
    for (i, row) in mass.iter().enumerate() {
        for (j, m) in row.iter().enumerate() {
            kin.push(times_velocities(m, Rational::HALF, &qd[i], &qd[j]));
        }
    }
    ctx.simplify_sum(kin)
}

/// The declared outputs; a `derivative_of` output is d/dt of its base,
/// Σ_k ∂y/∂q_k q̇_k.
pub(crate) fn outputs(ctx: &Ctx<'_>, qd: &[String]) -> Result<Vec<DerivedOutput>> {
    let mut outputs = Vec::new();
    for (oi, o) in ctx.model.outputs.iter().enumerate() {
        ctx.at(format!("output[{oi}] (`{}`)", o.name));
        let expr = if o.is_derivative {
            let mut t = Vec::new();
            for (k, v) in qd.iter().enumerate() {
                t.push(Expr::mul(vec![ctx.dq(&o.src.expr, k)?, Expr::sym(v)]));
            }
            ctx.simplify(&Expr::add(t))?
        } else {
            o.src.expr.clone()
        };
        outputs.push(DerivedOutput { name: o.name.clone(), unit: o.unit.clone(), description: o.description.clone(), expr });
    }
    Ok(outputs)
}

/// The pieces of one coordinate's equation M q̈ + h = Q that its closed
/// form is built from.
pub(crate) struct OneCoordinate<'a> {
    pub mass: &'a Expr,
    pub dmass_dq: &'a Expr,
    pub bias: &'a Expr,
    pub dbias_dq: &'a Expr,
    pub dbias_dqd: &'a Expr,
    pub force: &'a Expr,
    pub dforce_dq: &'a Expr,
    pub input_row: &'a [Expr],
}

/// For one coordinate: q̈ = (Q − h)/M and, by the quotient rule on pieces
/// already derived, ∂q̈/∂q = (∂Q/∂q − ∂h/∂q − q̈·∂M/∂q)/M,
/// ∂q̈/∂q̇ = −(∂h/∂q̇)/M and ∂q̈/∂u_j = B_j/M.
pub(crate) fn closed_form(e: OneCoordinate<'_>) -> ClosedForm {
    let neg = |x: &Expr| Expr::mul(vec![Expr::num(-1), x.clone()]);
    let num = Expr::add(vec![e.force.clone(), neg(e.bias)]);
    let qdd = Expr::mul(vec![num, Expr::pow(e.mass.clone(), Rational::int(-1))]);
    let inv_m = Expr::pow(e.mass.clone(), Rational::int(-1));
    let over_m = |x: Expr| Expr::mul(vec![x, inv_m.clone()]);
    let jac_x = vec![
        over_m(Expr::add(vec![
            e.dforce_dq.clone(),
            neg(e.dbias_dq),
            Expr::mul(vec![Expr::num(-1), qdd.clone(), e.dmass_dq.clone()]),
        ])),
        over_m(neg(e.dbias_dqd)),
    ];
    let jac_u = e.input_row.iter().map(|b| over_m(b.clone())).collect();
    ClosedForm { qdd, jac_x, jac_u }
}

/// `e·c·a·b` for velocity symbols a and b (a² when they are one), with the
/// product distributed over the terms of `e` where it can be
/// ([`crate::algebra::poly::times_monomial`]).
fn times_velocities(e: &Expr, c: Rational, a: &str, b: &str) -> Expr {
    let mono = if a == b {
        Expr::mul(vec![Expr::rat(c), Expr::pow(Expr::sym(a), Rational::int(2))])
    } else {
        Expr::mul(vec![Expr::rat(c), Expr::sym(a), Expr::sym(b)])
    };
    match crate::algebra::poly::times_monomial(e, &mono) {
        Some(v) => Expr::add(v),
        None => Expr::mul(vec![e.clone(), mono]),
    }
}

/// φ, J = ∂φ/∂q (`[constraint][k]`) and J̇·q̇ of a closed chain.
pub(crate) type Constraints = (Vec<Expr>, Vec<Vec<Expr>>, Vec<Expr>);

/// The constraints φ(q) of a closed chain, J = ∂φ/∂q (through definitions)
/// and J̇·q̇ = Σ_k ∂(J·q̇)/∂q_k·q̇_k: differentiating J·q̇ = 0 in time
/// gives J·q̈ = −J̇·q̇. All three empty for a model without constraints.
pub(crate) fn constraints(ctx: &Ctx<'_>, qd: &[String]) -> Result<Constraints> {
    let phi: Vec<Expr> = ctx.model.constraints.iter().map(|c| c.src.expr.clone()).collect();
    let jac = phi.iter().map(|p| ctx.grad_q(p)).collect::<Result<Vec<_>>>()?;
    let mut bias = Vec::with_capacity(phi.len());
    for row in &jac {
        let jqd = Expr::add(row.iter().zip(qd).map(|(j, v)| Expr::mul(vec![j.clone(), Expr::sym(v)])).collect());
        let mut t = Vec::new();
        for (k, v) in qd.iter().enumerate() {
            t.push(Expr::mul(vec![ctx.dq(&jqd, k)?, Expr::sym(v)]));
        }
        bias.push(ctx.simplify(&Expr::add(t))?);
    }
    Ok((phi, jac, bias))
}
