//! The recursive (articulated-body) form of q̈ against the symbolic
//! derivation, for chains of 1 to 50 links with and without a cart:
//! - the kinematic tree is recovered from the mechanism file: one joint
//!   per coordinate, the cart prismatic, the rods revolute;
//! - at random states and random masses and lengths, q̈ of the recursive
//!   form equals the solution of M(q) q̈ = Q − h, with M, Q and h the
//!   derivation's expressions evaluated directly (not the code generator's
//!   lowering of them): the residual M q̈ − (Q − h) is within 1e-12 of
//!   |M||q̈| + |Q − h| row by row, and q̈ is within 1e-12 of the largest
//!   |q̈| of the Cholesky solution, times cond(M)/100 when M is worse
//!   conditioned than that (both solutions then carry cond(M)·ε of
//!   rounding);
//! - its Jacobians (forward-mode derivatives of the recursion) equal
//!   M⁻¹(∂(Q − h)/∂q − (∂M/∂q) q̈), −M⁻¹ ∂h/∂q̇ and M⁻¹ B from the
//!   derivation's symbolic derivatives;
//! - a tree with a wrong joint is refused by the generator's own check,
//!   and mechanisms that are not trees say why.

use std::collections::BTreeMap;

use lagrangen_codegen::dag::{Dag, Id};
use lagrangen_codegen::recursive;
use lagrangen_ir::forward;
use lagrangen_derive::algebra::expr::lookup;
use lagrangen_derive::model::pendulum::n_link_pendulum;
use lagrangen_runtime::rng::SplitMix64 as Lcg;
use lagrangen_derive::{Derivation, Expr, JointKind, Model, derive};

fn pendulum(links: usize, cart: bool) -> Derivation {
    let text = n_link_pendulum(links, cart).unwrap();
    let model = Model::from_str(&text, std::path::Path::new("pendulum.toml")).unwrap();
    derive(&model).unwrap()
}

/// A random state, input and parameter set: masses in [0.5, 2] kg and
/// lengths in [0.2, 1.5] m (so that a swapped index shows), angles in
/// [−π, π], the cart in [−1, 1] m, velocities and inputs in [−2, 2].
fn random_env(d: &Derivation, rng: &mut Lcg) -> BTreeMap<String, f64> {
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    let mut vars = BTreeMap::new();
    for p in &d.model.parameters {
        let v = match p.name.chars().next() {
            Some('m') => u(0.5, 2.0),
            Some('l') => u(0.2, 1.5),
            _ => p.value,
        };
        vars.insert(p.name.clone(), v);
    }
    for c in &d.model.coordinates {
        let v = if c.unit == "rad" { u(-std::f64::consts::PI, std::f64::consts::PI) } else { u(-1.0, 1.0) };
        vars.insert(c.name.clone(), v);
        vars.insert(c.velocity(), u(-2.0, 2.0));
    }
    for name in &d.u {
        vars.insert(name.clone(), u(-2.0, 2.0));
    }
    d.env(&vars)
}

/// Solves M z = b by Cholesky (M symmetric positive definite).
fn solve(m: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut mm = nalgebra::DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            mm[(i, j)] = m[i][j];
        }
    }
    let chol = mm.cholesky().expect("M is positive definite");
    chol.solve(&nalgebra::DVector::from_column_slice(b)).iter().copied().collect()
}

/// The symbolic derivation at `env`: M, r = Q − h, q̈ = M⁻¹r, the
/// condition number of M, and (when `jacobians`) ∂q̈/∂[q, q̇, u], `[i][j]`.
struct MassMatrixForm {
    m: Vec<Vec<f64>>,
    r: Vec<f64>,
    qdd: Vec<f64>,
    cond: f64,
    jac: Vec<Vec<f64>>,
}

fn mass_matrix_form(d: &Derivation, env: &BTreeMap<String, f64>, jacobians: bool) -> MassMatrixForm {
    let n = d.nq();
    let ev = |e: &Expr| e.eval(&|s| lookup(env, s));
    let m: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| ev(&d.mass_matrix[i][j])).collect()).collect();
    let r: Vec<f64> = (0..n).map(|i| ev(&d.gen_forces[i]) - ev(&d.bias[i])).collect();
    let qdd = solve(&m, &r);
    let eig = nalgebra::DMatrix::from_fn(n, n, |i, j| m[i][j]).symmetric_eigen().eigenvalues;
    let cond = eig.max() / eig.min();
    let mut out = MassMatrixForm { m, r, qdd, cond, jac: vec![] };
    if !jacobians {
        return out;
    }
    let (m, qdd) = (&out.m, &out.qdd);
    let nu = d.nu();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for k in 0..n {
        let b: Vec<f64> = (0..n)
            .map(|i| {
                let dm: f64 = (0..n).filter(|&j| !d.dmass_dq[k][i][j].is_zero()).map(|j| ev(&d.dmass_dq[k][i][j]) * qdd[j]).sum();
                ev(&d.dforce_dq[i][k]) - ev(&d.dbias_dq[i][k]) - dm
            })
            .collect();
        cols.push(solve(m, &b));
    }
    for k in 0..n {
        let b: Vec<f64> = (0..n).map(|i| -ev(&d.dbias_dqd[i][k])).collect();
        cols.push(solve(m, &b));
    }
    for j in 0..nu {
        let b: Vec<f64> = (0..n).map(|i| ev(&d.input_matrix[i][j])).collect();
        cols.push(solve(m, &b));
    }
    out.jac = (0..n).map(|i| cols.iter().map(|c| c[i]).collect()).collect();
    out
}

/// The recursive form lowered into a DAG of its own: q̈ and its Jacobian
/// with respect to [q, q̇, u], `[i][j]`.
struct Recursive {
    dag: Dag,
    qdd: Vec<Id>,
    jac: Vec<Vec<Id>>,
}

fn recursive_form(d: &Derivation) -> Recursive {
    let tree = d.tree.as_ref().expect("a chain is a tree");
    let params: Vec<String> = d.model.parameters.iter().map(|p| p.name.clone()).collect();
    let mut dag = Dag::new(&d.definitions, &params);
    let qdd = recursive::lower_recursive(d, tree, &mut dag).qdd;
    let vars: Vec<Id> = d.q.iter().chain(&d.qd).chain(&d.u).map(|s| dag.var(s)).collect();
    let jac = forward::jacobian(&mut dag, &qdd, &vars);
    Recursive { dag, qdd, jac }
}

/// The value of every node of `dag`, by id, with the names valued by `var`
/// (lagrangen-ir's one evaluator).
fn eval_all(dag: &Dag, var: &dyn Fn(&str) -> f64) -> Vec<f64> {
    let all: Vec<Id> = (0..dag.nodes.len()).collect();
    lagrangen_ir::tape::eval_roots(&dag.nodes, &all, var)
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Checks one chain: its tree, q̈ at `states` states, and (when
/// `jacobians`) its Jacobians at the first two.
fn check_chain(links: usize, cart: bool, states: usize, jacobians: bool) {
    let d = pendulum(links, cart);
    let what = format!("{links} links{}", if cart { " on a cart" } else { "" });
    let tree = d.tree.as_ref().unwrap_or_else(|why| panic!("{what}: no tree: {why}"));
    assert_eq!(tree.joints.len(), d.nq(), "{what}: one joint per coordinate");
    for (j, joint) in tree.joints.iter().enumerate() {
        let body = &d.model.bodies[joint.body].name;
        let want = if body == "cart" { JointKind::Prismatic } else { JointKind::Revolute };
        assert_eq!(joint.kind, want, "{what}: the joint of `{body}`");
        // A chain: each body's parent is the one before it.
        assert_eq!(joint.parent, j.checked_sub(1), "{what}: the parent of `{body}`");
    }
    let rec = recursive_form(&d);
    let mut rng = Lcg::new(0x7ee5 + links as u64 * 2 + cart as u64);
    for s in 0..states {
        let env = random_env(&d, &mut rng);
        let v = eval_all(&rec.dag, &|name| lookup(&env, name));
        let with_jac = jacobians && s < 2;
        let want = mass_matrix_form(&d, &env, with_jac);
        let got: Vec<f64> = rec.qdd.iter().map(|&i| v[i]).collect();
        // Backward error: M q̈ − r, relative to |M||q̈| + |r| (row by row),
        // which rounding alone keeps near 1e-16 whatever M's condition.
        let n = d.nq();
        for i in 0..n {
            let mq: Vec<f64> = (0..n).map(|j| want.m[i][j] * got[j]).collect();
            let res = mq.iter().sum::<f64>() - want.r[i];
            let size = mq.iter().map(|x| x.abs()).sum::<f64>() + want.r[i].abs();
            assert!(res.abs() <= 1e-12 * size, "{what}: row {i} of M q̈ − (Q − h) = {res:e} (size {size:e})");
        }
        // Forward error against the Cholesky solution: 1e-12 of |q̈| per
        // unit of M's condition number over 100 (both solutions carry
        // rounding of order cond(M)·ε).
        let scale = max_abs(want.qdd.iter().copied()).max(1.0);
        let err = max_abs(got.iter().zip(&want.qdd).map(|(a, b)| a - b));
        let allowed = 1e-12 * scale * (want.cond / 100.0).max(1.0);
        assert!(err <= allowed, "{what}: q̈ differs from M⁻¹(Q − h) by {err:e} (|q̈| {scale:e}, cond(M) {:.3e})", want.cond);
        if with_jac {
            let got: Vec<Vec<f64>> = rec.jac.iter().map(|row| row.iter().map(|&i| v[i]).collect()).collect();
            let scale = max_abs(want.jac.iter().flatten().copied()).max(1.0);
            let err = max_abs(got.iter().flatten().zip(want.jac.iter().flatten()).map(|(a, b)| a - b));
            let allowed = 1e-12 * scale * (want.cond / 100.0).max(1.0);
            assert!(err <= allowed, "{what}: ∂q̈/∂x differs from the mass-matrix form by {err:e} (scale {scale:e}, cond(M) {:.3e})", want.cond);
        }
    }
}

#[test]
fn chains_of_1_to_20_links_with_and_without_a_cart() {
    for links in 1..=20 {
        for cart in [false, true] {
            check_chain(links, cart, 8, true);
        }
    }
}

#[test]
fn chains_of_24_to_50_links_with_and_without_a_cart() {
    for links in [24, 32, 40, 50] {
        for cart in [false, true] {
            check_chain(links, cart, 4, links <= 32);
        }
    }
}

#[test]
fn a_wrong_joint_fails_the_generators_check() {
    let mut d = pendulum(3, true);
    let params: Vec<String> = d.model.parameters.iter().map(|p| p.name.clone()).collect();
    // The joint point of rod 2 moved: its centre of gravity a quarter of a
    // rod further out than the mechanism file says.
    if let Ok(tree) = &mut d.tree {
        let j = &mut tree.joints[2];
        j.axis[0] = Expr::mul(vec![Expr::rat(lagrangen_derive::Rational::new(5, 4)), j.axis[0].clone()]);
    }
    let mut dag = Dag::new(&d.definitions, &params);
    let n = d.nq();
    let m: Vec<Vec<Id>> = (0..n).map(|i| (0..n).map(|j| dag.lower(&d.mass_matrix[i][j])).collect()).collect();
    let r: Vec<Id> = (0..n)
        .map(|i| {
            let rhs = Expr::add(vec![d.gen_forces[i].clone(), Expr::mul(vec![Expr::num(-1), d.bias[i].clone()])]);
            dag.lower(&rhs)
        })
        .collect();
    let err = recursive::recursive_roots(&d, &mut dag, &m, &r).err().expect("the check refuses the wrong joint").to_string();
    assert!(err.contains("disagrees with M⁻¹(Q − h)"), "{err}");
}

#[test]
fn mechanisms_that_are_not_trees_say_why() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = lagrangen_derive::load_and_derive(root.join("models/slider_crank.toml")).unwrap();
    let why = d.tree.as_ref().expect_err("the slider crank is a closed loop").to_string();
    assert!(why.contains("3 bodies for 1 coordinate"), "{why}");
}

/// A branching tree with every kind of joint and force: an arm on a pivot
/// (absolute angle θ), a slider along the arm (prismatic, r), and two rods
/// on the arm's tip, one by its angle relative to the arm (φ1) and one by
/// its absolute angle (φ2); a spring on the slider, damping on the pivot,
/// a torque on the pivot and a horizontal force on the tip of rod 1.
const BRANCHING: &str = r#"
name = "branching"
description = "an arm with a slider and two rods on its tip"

[[coordinate]]
name = "theta"
unit = "rad"
[[coordinate]]
name = "r"
unit = "m"
range = ["0.2", "0.8"]
[[coordinate]]
name = "phi1"
unit = "rad"
[[coordinate]]
name = "phi2"
unit = "rad"

[[parameter]]
name = "ma"
value = 1.3
unit = "kg"
[[parameter]]
name = "la"
value = 1.1
unit = "m"
[[parameter]]
name = "ms"
value = 0.7
unit = "kg"
[[parameter]]
name = "js"
value = 0.01
unit = "kg*m^2"
[[parameter]]
name = "m1"
value = 0.9
unit = "kg"
[[parameter]]
name = "l1"
value = 0.6
unit = "m"
[[parameter]]
name = "m2"
value = 1.7
unit = "kg"
[[parameter]]
name = "l2"
value = 0.8
unit = "m"
[[parameter]]
name = "k"
value = 40.0
unit = "N/m"
[[parameter]]
name = "r0"
value = 0.5
unit = "m"
[[parameter]]
name = "b"
value = 0.3
unit = "N*m*s/rad"
[[parameter]]
name = "g"
value = 9.81
unit = "m/s^2"

[gravity]
parameter = "g"
direction = [0.0, -1.0]

[[body]]
name = "arm"
mass = "ma"
inertia = "ma*la^2/12"
position = ["la*sin(theta)/2", "-la*cos(theta)/2"]
angle = "theta"

[[body]]
name = "slider"
mass = "ms"
inertia = "js"
position = ["r*sin(theta)", "-r*cos(theta)"]
angle = "theta"

[[body]]
name = "rod1"
mass = "m1"
inertia = "m1*l1^2/12"
position = ["la*sin(theta) + l1*sin(theta + phi1)/2", "-la*cos(theta) - l1*cos(theta + phi1)/2"]
angle = "theta + phi1"

[[body]]
name = "rod2"
mass = "m2"
inertia = "m2*l2^2/12"
position = ["la*sin(theta) + l2*sin(phi2)/2", "-la*cos(theta) - l2*cos(phi2)/2"]
angle = "phi2"

[[potential]]
name = "spring"
expr = "k*(r - r0)^2/2"

[[damping]]
coordinate = "theta"
coefficient = "b"

[[input]]
name = "tau"
unit = "N*m"
coordinate = "theta"

[[input]]
name = "push"
unit = "N"
point = ["la*sin(theta) + l1*sin(theta + phi1)", "-la*cos(theta) - l1*cos(theta + phi1)"]
direction = ["1", "0"]
"#;

#[test]
fn a_branching_tree_with_a_slider_springs_damping_and_point_forces() {
    let model = Model::from_str(BRANCHING, std::path::Path::new("branching.toml")).unwrap();
    let d = derive(&model).unwrap();
    let tree = d.tree.as_ref().unwrap_or_else(|why| panic!("no tree: {why}"));
    let by_body = |name: &str| tree.joints.iter().position(|j| d.model.bodies[j.body].name == name).unwrap();
    let arm = by_body("arm");
    for (body, kind) in [("slider", JointKind::Prismatic), ("rod1", JointKind::Revolute), ("rod2", JointKind::Revolute)] {
        let j = &tree.joints[by_body(body)];
        assert_eq!((j.kind, j.parent), (kind, Some(arm)), "the joint of `{body}`");
    }
    assert_eq!(tree.joints[arm].parent, None);
    let rec = recursive_form(&d);
    let mut rng = Lcg::new(0xb4a);
    for _ in 0..20 {
        let mut vars = BTreeMap::new();
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        for (name, lo, hi) in [("theta", -3.0, 3.0), ("r", 0.2, 0.8), ("phi1", -3.0, 3.0), ("phi2", -3.0, 3.0)] {
            vars.insert(name.to_string(), u(lo, hi));
            vars.insert(format!("{name}_dot"), u(-2.0, 2.0));
        }
        vars.insert("tau".into(), u(-2.0, 2.0));
        vars.insert("push".into(), u(-2.0, 2.0));
        let env = d.env(&vars);
        let v = eval_all(&rec.dag, &|name| lookup(&env, name));
        let want = mass_matrix_form(&d, &env, true);
        let scale = max_abs(want.qdd.iter().copied()).max(1.0);
        let err = max_abs(rec.qdd.iter().zip(&want.qdd).map(|(&i, b)| v[i] - b));
        assert!(err <= 1e-12 * scale * (want.cond / 100.0).max(1.0), "q̈ differs by {err:e} (|q̈| {scale:e})");
        let jscale = max_abs(want.jac.iter().flatten().copied()).max(1.0);
        let jerr = max_abs(rec.jac.iter().flatten().zip(want.jac.iter().flatten()).map(|(&i, b)| v[i] - b));
        assert!(jerr <= 1e-12 * jscale * (want.cond / 100.0).max(1.0), "the Jacobian differs by {jerr:e} (scale {jscale:e})");
    }
}
