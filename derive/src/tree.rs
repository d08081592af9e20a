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
use crate::error::{ModelError, Result};
use crate::model::Body;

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
    match recover(ctx, gen_forces, dissipative_forces) {
        Ok(tree) => Ok(Ok(tree)),
        Err(Stop::NotATree(why)) => Ok(Err(why)),
        Err(Stop::Failed(e)) => Err(e),
    }
}

/// Why the recovery stops early: the first test that the bodies fail, or
/// a failure of symbolica. One error type, so that `?` serves both.
enum Stop {
    NotATree(NotATree),
    Failed(ModelError),
}

impl From<NotATree> for Stop {
    fn from(why: NotATree) -> Stop {
        Stop::NotATree(why)
    }
}

impl From<ModelError> for Stop {
    fn from(e: ModelError) -> Stop {
        Stop::Failed(e)
    }
}

/// [`kinematic_tree`], stopping at the first test that fails: one body per
/// coordinate, rigid and distinct bodies ([`rigid_and_distinct`]), then
/// the joints parents first ([`joints`]) and the forces the tree does not
/// produce ([`applied_forces`]).
fn recover(ctx: &Ctx<'_>, gen_forces: &[Expr], dissipative_forces: &[Expr]) -> Result<KinematicTree, Stop> {
    let n = ctx.model.nq();
    let bodies = &ctx.model.bodies;
    if bodies.len() != n {
        return Err(NotATree::BodyCount { bodies: bodies.len(), coordinates: n }.into());
    }
    ctx.at("body (the kinematic tree)");
    let sets = moved_coordinates(ctx);
    rigid_and_distinct(ctx, &sets)?;
    let joints = joints(ctx, &sets)?;
    let applied = applied_forces(ctx, gen_forces, dissipative_forces)?;
    Ok(KinematicTree { joints, applied })
}

/// The coordinates each body moves with: those its position and angle
/// depend on (through definitions), by body.
fn moved_coordinates(ctx: &Ctx<'_>) -> Vec<BTreeSet<usize>> {
    ctx.model
        .bodies
        .iter()
        .map(|b| {
            let mut s = coordinates_of(ctx, &b.position[0].expr);
            s.extend(coordinates_of(ctx, &b.position[1].expr));
            s.extend(coordinates_of(ctx, &b.angle.expr));
            s
        })
        .collect()
}

/// Checks that every body's mass and inertia are free of the coordinates
/// and that no two bodies move with the same coordinates (`sets`, by
/// body); `Err` for the first body, in file order, that fails either.
fn rigid_and_distinct(ctx: &Ctx<'_>, sets: &[BTreeSet<usize>]) -> std::result::Result<(), NotATree> {
    let bodies = &ctx.model.bodies;
    for (b, body) in bodies.iter().enumerate() {
        let params_only = coordinates_of(ctx, &body.mass.expr).is_empty() && coordinates_of(ctx, &body.inertia.expr).is_empty();
        if !params_only {
            return Err(NotATree::VariableInertia { body: body.name.clone() });
        }
        if let Some(o) = (0..b).find(|&o| sets[o] == sets[b]) {
            return Err(NotATree::SameCoordinates { first: bodies[o].name.clone(), second: body.name.clone() });
        }
    }
    Ok(())
}

/// The joints of the tree, parents first (the bodies by the number of
/// coordinates they move with, `sets`): for each body its parent
/// ([`parent_body`]), the one coordinate it adds to the parent's (its own,
/// which no other body may own), its joint variable ([`joint_variable`])
/// and its offset and axis ([`offset_and_axis`]).
fn joints(ctx: &Ctx<'_>, sets: &[BTreeSet<usize>]) -> Result<Vec<Joint>, Stop> {
    let bodies = &ctx.model.bodies;
    let n = ctx.model.nq();
    let mut order: Vec<usize> = (0..bodies.len()).collect();
    order.sort_by_key(|&b| (sets[b].len(), b));
    let mut joint_of_body: Vec<Option<usize>> = vec![None; bodies.len()];
    let mut owner: Vec<Option<usize>> = vec![None; n];
    let mut joints: Vec<Joint> = Vec::with_capacity(n);
    for &b in &order {
        let body = &bodies[b];
        let parent_body = parent_body(bodies, sets, b)?;
        let parent = parent_body.map(|p| joint_of_body[p].expect("parents come first"));
        let inherited = parent_body.map(|p| sets[p].clone()).unwrap_or_default();
        let own = match sets[b].difference(&inherited).collect::<Vec<_>>().as_slice() {
            [k] => **k,
            _ => return Err(NotATree::NoOwnCoordinate { body: body.name.clone() }.into()),
        };
        if let Some(o) = owner[own] {
            return Err(NotATree::SharedCoordinate {
                coordinate: ctx.q[own].clone(),
                first: bodies[joints[o].body].name.clone(),
                second: body.name.clone(),
            }
            .into());
        }
        let parent_body = parent_body.map(|p| &bodies[p]);
        let JointVariable { kind, row, a_own } = joint_variable(ctx, body, parent_body, own, &inherited)?;
        let (offset, axis) = offset_and_axis(ctx, body, parent_body, own, a_own)?;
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
    Ok(joints)
}

/// The parent of body `b`: `None` (the ground) when it moves with one
/// coordinate, else the one body that moves with all of its coordinates
/// (`sets`, by body) but one.
fn parent_body(bodies: &[Body], sets: &[BTreeSet<usize>], b: usize) -> std::result::Result<Option<usize>, NotATree> {
    if sets[b].len() == 1 {
        return Ok(None);
    }
    let cands: Vec<usize> = (0..bodies.len()).filter(|&p| sets[p].len() + 1 == sets[b].len() && sets[p].is_subset(&sets[b])).collect();
    match cands.as_slice() {
        [p] => Ok(Some(*p)),
        [] => Err(NotATree::NoParent { body: bodies[b].name.clone() }),
        _ => Err(NotATree::SeveralParents { body: bodies[b].name.clone() }),
    }
}

/// A joint variable σ = Σ a_k q_k (see [`Joint::row`]).
struct JointVariable {
    kind: JointKind,
    row: Vec<(usize, Rational)>,
    /// The coefficient of the joint's own coordinate.
    a_own: Rational,
}

/// The joint variable of `body` on `parent` (`None`: the ground), whose
/// own coordinate is `own` and whose ancestors own `inherited`: σ = φ_b −
/// φ_P, revolute, when that is linear in q with rational coefficients and
/// not constant; σ = q_own, prismatic, when it is constant. σ must use the
/// own coordinate, and no coordinate but the ancestors'.
fn joint_variable(
    ctx: &Ctx<'_>,
    body: &Body,
    parent: Option<&Body>,
    own: usize,
    inherited: &BTreeSet<usize>,
) -> Result<JointVariable, Stop> {
    let parent_angle = parent.map_or_else(Expr::zero, |p| p.angle.expr.clone());
    let rel_angle = ctx.simplify(&Expr::add(vec![body.angle.expr.clone(), neg(&parent_angle)]))?;
    let grad = ctx.grad_q(&rel_angle)?;
    let mut row: Vec<(usize, Rational)> = Vec::new();
    for (k, g) in grad.iter().enumerate() {
        match g.as_num() {
            Some(r) if r.is_zero() => {}
            Some(r) => row.push((k, r)),
            None => return Err(NotATree::NonlinearAngle { body: body.name.clone() }.into()),
        }
    }
    let kind = if row.is_empty() { JointKind::Prismatic } else { JointKind::Revolute };
    if row.is_empty() {
        row.push((own, Rational::int(1)));
    }
    // σ_b may use b's own coordinate and its ancestors' only, and must use its own.
    let a_own = match row.iter().find(|(k, _)| *k == own) {
        Some((_, a)) => *a,
        None => return Err(NotATree::JointWithoutOwn { body: body.name.clone(), coordinate: ctx.q[own].clone() }.into()),
    };
    if let Some((k, _)) = row.iter().find(|(k, _)| *k != own && !inherited.contains(k)) {
        return Err(NotATree::NotAnAncestor { body: body.name.clone(), coordinate: ctx.q[*k].clone() }.into());
    }
    Ok(JointVariable { kind, row, a_own })
}

/// The offset r_b − r_P of `body` from `parent` (`None`: the ground's
/// origin) and its axis ∂(r_b − r_P)/∂q_own / a_own ([`Joint::axis`]), for
/// the own coordinate `own` with coefficient `a_own` in the joint variable.
fn offset_and_axis(ctx: &Ctx<'_>, body: &Body, parent: Option<&Body>, own: usize, a_own: Rational) -> Result<([Expr; 2], [Expr; 2]), Stop> {
    let parent_pos = match parent {
        Some(p) => [p.position[0].expr.clone(), p.position[1].expr.clone()],
        None => [Expr::zero(), Expr::zero()],
    };
    let rel = |c: usize| ctx.simplify_sum(vec![body.position[c].expr.clone(), neg(&parent_pos[c])]);
    let offset = [rel(0)?, rel(1)?];
    let Some(inv) = a_own.recip().map(Expr::rat) else {
        return Err(NotATree::NoReciprocal { body: body.name.clone(), coefficient: a_own, coordinate: ctx.q[own].clone() }.into());
    };
    let axis_of = |c: usize| ctx.dq(&offset[c], own).and_then(|g| ctx.simplify(&Expr::mul(vec![inv.clone(), g])));
    let axis = [axis_of(0)?, axis_of(1)?];
    Ok((offset, axis))
}

/// The generalized forces that the tree does not produce itself, per
/// coordinate: inputs Q (`gen_forces`), springs (−∂V_s/∂q) and damping
/// (−∂D/∂q̇, `dissipative_forces`); gravity enters as the acceleration of
/// the ground.
fn applied_forces(ctx: &Ctx<'_>, gen_forces: &[Expr], dissipative_forces: &[Expr]) -> Result<Vec<Expr>> {
    let springs = Expr::add(ctx.model.potentials.iter().map(|(_, p)| p.expr.clone()).collect());
    let spring_forces = ctx.grad_q(&springs)?;
    (0..ctx.model.nq())
        .map(|i| ctx.simplify(&Expr::add(vec![gen_forces[i].clone(), neg(&spring_forces[i]), neg(&dissipative_forces[i])])))
        .collect()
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
