//! Recovers a kinematic tree from the bodies' positions and angles, for the
//! recursive (articulated-body) form of the equations of motion.
//!
//! A mechanism file gives each body's centre of gravity r_b(q) and angle
//! φ_b(q) in the world frame, not its joints. The bodies form a tree of
//! one-degree-of-freedom joints when they can be ordered so that
//!
//! - each body b depends on exactly one coordinate more than its parent P
//!   (the ground, or the body whose coordinates are those of b but one):
//!   that coordinate is b's own, and every coordinate is exactly one body's;
//! - φ_b − φ_P is linear in q with rational coefficients: the joint is
//!   revolute with joint variable σ_b = φ_b − φ_P when that is not
//!   constant, and prismatic with σ_b = q_own when it is;
//! - mass and inertia do not depend on q.
//!
//! Then σ = A q with A triangular in tree order (ancestors first), and the
//! body's motion relative to its parent per unit σ̇_b is the relative
//! velocity of its centre of gravity, ∂(r_b − r_P)/∂q_own / A_b,own
//! ([`Joint::axis`], m per unit of σ), with angular rate 1 (revolute) or 0
//! (prismatic). This module proposes the tree from the symbols alone; the
//! code generator evaluates the recursive form at random states against
//! M(q)⁻¹(Q − h) and uses it only when the two agree, so a mechanism that
//! passes these tests but is not a tree (a joint axis that slides on its
//! parent, say) falls back to the mass-matrix form.

use std::collections::BTreeSet;

use crate::algebra::expr::{Expr, Rational, inline_definitions};
use crate::calculus::Ctx;
use crate::derivation::{Joint, JointKind, KinematicTree, NotATree};
use crate::error::Result;

/// −e.
fn neg(e: &Expr) -> Expr {
    Expr::mul(vec![Expr::num(-1), e.clone()])
}

/// The coordinates (indices) that `e` depends on, through definitions.
fn coordinates_of(ctx: &Ctx<'_>, e: &Expr) -> BTreeSet<usize> {
    let syms = inline_definitions(e, &ctx.defs).symbols();
    (0..ctx.q.len()).filter(|&k| syms.contains(&ctx.q[k])).collect()
}

/// The kinematic tree of the bodies of `ctx.model`, with the generalized
/// forces Q (`gen_forces`) and ∂D/∂q̇ (`dissipative_forces`) of its
/// derivation, or why they do not form one (`Ok(Err(reason))`); `Err` only
/// for a failure of symbolica.
pub(crate) fn kinematic_tree(
    ctx: &Ctx<'_>,
    gen_forces: &[Expr],
    dissipative_forces: &[Expr],
) -> Result<std::result::Result<KinematicTree, NotATree>> {
    let model = ctx.model;
    let n = model.nq();
    let bodies = &model.bodies;
    if bodies.len() != n {
        return Ok(Err(NotATree::BodyCount { bodies: bodies.len(), coordinates: n }));
    }
    ctx.at("body (the kinematic tree)");
    // Coordinates each body moves with.
    let sets: Vec<BTreeSet<usize>> = bodies
        .iter()
        .map(|b| {
            let mut s = coordinates_of(ctx, &b.position[0].expr);
            s.extend(coordinates_of(ctx, &b.position[1].expr));
            s.extend(coordinates_of(ctx, &b.angle.expr));
            s
        })
        .collect();
    for (b, body) in bodies.iter().enumerate() {
        let params_only = coordinates_of(ctx, &body.mass.expr).is_empty() && coordinates_of(ctx, &body.inertia.expr).is_empty();
        if !params_only {
            return Ok(Err(NotATree::VariableInertia { body: body.name.clone() }));
        }
        if let Some(o) = (0..b).find(|&o| sets[o] == sets[b]) {
            return Ok(Err(NotATree::SameCoordinates { first: bodies[o].name.clone(), second: body.name.clone() }));
        }
    }
    // Parents first: by the number of coordinates a body moves with.
    let mut order: Vec<usize> = (0..bodies.len()).collect();
    order.sort_by_key(|&b| (sets[b].len(), b));
    let mut joint_of_body: Vec<Option<usize>> = vec![None; bodies.len()];
    let mut owner: Vec<Option<usize>> = vec![None; n];
    let mut joints: Vec<Joint> = Vec::with_capacity(n);
    for &b in &order {
        let body = &bodies[b];
        let parent_body = if sets[b].len() == 1 {
            None
        } else {
            let cands: Vec<usize> =
                (0..bodies.len()).filter(|&p| sets[p].len() + 1 == sets[b].len() && sets[p].is_subset(&sets[b])).collect();
            match cands.as_slice() {
                [p] => Some(*p),
                [] => return Ok(Err(NotATree::NoParent { body: body.name.clone() })),
                _ => return Ok(Err(NotATree::SeveralParents { body: body.name.clone() })),
            }
        };
        let parent = parent_body.map(|p| joint_of_body[p].expect("parents come first"));
        let inherited = parent_body.map(|p| sets[p].clone()).unwrap_or_default();
        let own = match sets[b].difference(&inherited).collect::<Vec<_>>().as_slice() {
            [k] => **k,
            _ => return Ok(Err(NotATree::NoOwnCoordinate { body: body.name.clone() })),
        };
        if let Some(o) = owner[own] {
            return Ok(Err(NotATree::SharedCoordinate {
                coordinate: ctx.q[own].clone(),
                first: bodies[joints[o].body].name.clone(),
                second: body.name.clone(),
            }));
        }
        let (parent_angle, parent_pos) = match parent_body {
            Some(p) => (bodies[p].angle.expr.clone(), [bodies[p].position[0].expr.clone(), bodies[p].position[1].expr.clone()]),
            None => (Expr::zero(), [Expr::zero(), Expr::zero()]),
        };
        let rel_angle = ctx.simplify(&Expr::add(vec![body.angle.expr.clone(), neg(&parent_angle)]))?;
        let grad = ctx.grad_q(&rel_angle)?;
        let mut row: Vec<(usize, Rational)> = Vec::new();
        for (k, g) in grad.iter().enumerate() {
            match g.as_num() {
                Some(r) if r.is_zero() => {}
                Some(r) => row.push((k, r)),
                None => return Ok(Err(NotATree::NonlinearAngle { body: body.name.clone() })),
            }
        }
        let kind = if row.is_empty() { JointKind::Prismatic } else { JointKind::Revolute };
        if row.is_empty() {
            row.push((own, Rational::int(1)));
        }
        // σ_b may use b's own coordinate and its ancestors' only, and must use its own.
        let a_own = match row.iter().find(|(k, _)| *k == own) {
            Some((_, a)) => *a,
            None => return Ok(Err(NotATree::JointWithoutOwn { body: body.name.clone(), coordinate: ctx.q[own].clone() })),
        };
        if let Some((k, _)) = row.iter().find(|(k, _)| *k != own && !inherited.contains(k)) {
            return Ok(Err(NotATree::NotAnAncestor { body: body.name.clone(), coordinate: ctx.q[*k].clone() }));
        }
        let rel = |c: usize| ctx.simplify_sum(vec![body.position[c].expr.clone(), neg(&parent_pos[c])]);
        let offset = [rel(0)?, rel(1)?];
        let Some(inv) = a_own.recip().map(Expr::rat) else {
            return Ok(Err(NotATree::NoReciprocal { body: body.name.clone(), coefficient: a_own, coordinate: ctx.q[own].clone() }));
        };
        let axis_of = |c: usize| ctx.dq(&offset[c], own).and_then(|g| ctx.simplify(&Expr::mul(vec![inv.clone(), g])));
        let axis = [axis_of(0)?, axis_of(1)?];
        owner[own] = Some(joints.len());
        joint_of_body[b] = Some(joints.len());
        joints.push(Joint {
            body: b,
            parent,
            own,
            kind,
            row,
            offset,
            axis,
            mass: body.mass.expr.clone(),
            inertia: body.inertia.expr.clone(),
        });
    }
    // The generalized forces that the tree does not produce itself: inputs,
    // springs (−∂V_s/∂q) and damping (−∂D/∂q̇); gravity enters as the
    // acceleration of the ground.
    let springs = Expr::add(model.potentials.iter().map(|(_, p)| p.expr.clone()).collect());
    let spring_forces = ctx.grad_q(&springs)?;
    let applied = (0..n)
        .map(|i| ctx.simplify(&Expr::add(vec![gen_forces[i].clone(), neg(&spring_forces[i]), neg(&dissipative_forces[i])])))
        .collect::<Result<Vec<_>>>()?;
    Ok(Ok(KinematicTree { joints, applied }))
}

impl std::fmt::Display for NotATree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotATree::BodyCount { bodies, coordinates } => write!(
                f,
                "{bodies} bodies for {coordinates} coordinate(s): a tree of one-degree-of-freedom joints has one body per coordinate"
            ),
            NotATree::VariableInertia { body } => write!(f, "the mass or inertia of body `{body}` depends on the coordinates"),
            NotATree::SameCoordinates { first, second } => write!(f, "bodies `{first}` and `{second}` move with the same coordinates"),
            NotATree::NoParent { body } => {
                write!(f, "body `{body}` has no parent: no body moves with all of its coordinates but one")
            }
            NotATree::SeveralParents { body } => write!(f, "body `{body}` has several parents (a closed loop)"),
            NotATree::NoOwnCoordinate { body } => write!(f, "body `{body}` does not move with exactly one coordinate of its own"),
            NotATree::SharedCoordinate { coordinate, first, second } => {
                write!(f, "coordinate `{coordinate}` moves both `{first}` and `{second}`")
            }
            NotATree::NonlinearAngle { body } => {
                write!(f, "the angle of body `{body}` relative to its parent is not linear in the coordinates")
            }
            NotATree::JointWithoutOwn { body, coordinate } => {
                write!(f, "the joint of body `{body}` does not move with its own coordinate `{coordinate}`")
            }
            NotATree::NotAnAncestor { body, coordinate } => {
                write!(f, "the joint of body `{body}` moves with `{coordinate}`, which is not an ancestor's")
            }
            NotATree::NoReciprocal { body, coefficient, coordinate } => write!(
                f,
                "the joint of body `{body}` has a coefficient {coefficient} of `{coordinate}` with no 64-bit reciprocal"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each reason reads as the sentence that the generated docs quote.
    #[test]
    fn reasons_read_as_sentences() {
        let name = |s: &str| s.to_string();
        let cases = [
            (
                NotATree::BodyCount { bodies: 3, coordinates: 1 },
                "3 bodies for 1 coordinate(s): a tree of one-degree-of-freedom joints has one body per coordinate",
            ),
            (NotATree::VariableInertia { body: name("rod") }, "the mass or inertia of body `rod` depends on the coordinates"),
            (
                NotATree::SameCoordinates { first: name("a"), second: name("b") },
                "bodies `a` and `b` move with the same coordinates",
            ),
            (NotATree::NoParent { body: name("rod") }, "body `rod` has no parent: no body moves with all of its coordinates but one"),
            (NotATree::SeveralParents { body: name("rod") }, "body `rod` has several parents (a closed loop)"),
            (NotATree::NoOwnCoordinate { body: name("rod") }, "body `rod` does not move with exactly one coordinate of its own"),
            (
                NotATree::SharedCoordinate { coordinate: name("theta"), first: name("a"), second: name("b") },
                "coordinate `theta` moves both `a` and `b`",
            ),
            (
                NotATree::NonlinearAngle { body: name("rod") },
                "the angle of body `rod` relative to its parent is not linear in the coordinates",
            ),
            (
                NotATree::JointWithoutOwn { body: name("rod"), coordinate: name("theta") },
                "the joint of body `rod` does not move with its own coordinate `theta`",
            ),
            (
                NotATree::NotAnAncestor { body: name("rod"), coordinate: name("phi") },
                "the joint of body `rod` moves with `phi`, which is not an ancestor's",
            ),
            (
                NotATree::NoReciprocal { body: name("rod"), coefficient: Rational::new(3, 2), coordinate: name("theta") },
                "the joint of body `rod` has a coefficient 3/2 of `theta` with no 64-bit reciprocal",
            ),
        ];
        for (why, text) in cases {
            assert_eq!(why.to_string(), text);
        }
    }
}
