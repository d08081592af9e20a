//! `inverse_dynamics`, generated and run-time: Q = M(q)·q̈ + h(q, q̇)
//! against the derivation's own M and h evaluated term by term (an
//! independent evaluator, `Expr::eval`), and against the forward dynamics:
//! the forces that give rhs's q̈ under inputs u are B_q·u.

// The checks index as the equations do (Q[i], B_q[i][j]).
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_derive::algebra::expr::{Expr, lookup};
use lagrangen_runtime::rng::SplitMix64;
use lagrangen_runtime::{Kind, Mechanism, Parameters};

fn derivation(name: &str) -> lagrangen_derive::Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(format!("{name}.toml"));
    lagrangen_derive::derive(&lagrangen_derive::Model::load(&path).unwrap()).unwrap()
}

/// The values of the parameters (the model file's), the state `x` and the
/// definitions, for evaluating the derivation's expressions.
fn values(d: &lagrangen_derive::Derivation, x: &[f64]) -> BTreeMap<String, f64> {
    let n = d.nq();
    let mut env: BTreeMap<String, f64> = d.model.parameters.iter().map(|p| (p.name.clone(), p.value)).collect();
    for i in 0..n {
        env.insert(d.q[i].clone(), x[i]);
        env.insert(d.qd[i].clone(), x[n + i]);
    }
    for (name, e) in &d.definitions {
        let v = e.eval(&|s| lookup(&env, s));
        env.insert(name.clone(), v);
    }
    env
}

/// M·q̈ + h from the derivation's expressions, at the model file's values.
fn by_hand(d: &lagrangen_derive::Derivation, x: &[f64], qdd: &[f64]) -> Vec<f64> {
    let n = d.nq();
    let env = values(d, x);
    let ev = |e: &Expr| e.eval(&|s| lookup(&env, s));
    (0..n).map(|i| (0..n).map(|j| ev(&d.mass_matrix[i][j]) * qdd[j]).sum::<f64>() + ev(&d.bias[i])).collect()
}

/// Checks `m` at random states inside the model's domain.
fn check<M: Mechanism>(m: &M, d: &lagrangen_derive::Derivation, seed: u64) {
    let (n, nu) = (m.nq(), m.nu());
    let p = m.default_params();
    p.validate().unwrap();
    let mut rng = SplitMix64::new(seed);
    let mut checked = 0;
    while checked < 25 {
        let x: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform(-20.0, 20.0)).collect();
        let mut tau = vec![0.0; n];
        m.inverse_dynamics(&x, &qdd, &p, &mut tau);
        let want = by_hand(d, &x, &qdd);
        if want.iter().any(|v| !v.is_finite()) {
            continue;
        }
        for i in 0..n {
            let scale = want.iter().map(|v| v.abs()).fold(1.0, f64::max);
            assert!((tau[i] - want[i]).abs() <= 1e-12 * scale, "{}: Q[{i}] = {} vs M·q̈ + h = {} at x = {x:?}", m.name(), tau[i], want[i]);
        }
        // Forward then inverse: the forces that give rhs's q̈ under u are B_q·u.
        let u: Vec<f64> = (0..nu).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let mut f = vec![0.0; 2 * n];
        m.rhs(&x, &u, &p, &mut f);
        m.inverse_dynamics(&x, &f[n..], &p, &mut tau);
        let env = values(d, &x);
        for i in 0..n {
            let q: f64 = (0..nu).map(|j| d.input_matrix[i][j].eval(&|s| lookup(&env, s)) * u[j]).sum();
            let scale = want.iter().map(|v| v.abs()).fold(1.0, f64::max);
            assert!((tau[i] - q).abs() <= 1e-9 * scale, "{}: inverse of rhs: Q[{i}] = {} vs B_q·u = {q}", m.name(), tau[i]);
        }
        checked += 1;
    }
    assert_eq!(m.count(Kind::Coordinate), n);
}

#[test]
fn generated_inverse_dynamics_is_m_qdd_plus_h() {
    check(&lagrangen_generated::slider_crank::Model, &derivation("slider_crank"), 1);
    check(&lagrangen_generated::double_pendulum::Model, &derivation("double_pendulum"), 2);
    check(&lagrangen_generated::pendulum_cart_6::Model, &derivation("pendulum_cart_6"), 3);
}

#[test]
fn run_time_inverse_dynamics_is_m_qdd_plus_h() {
    for (name, seed) in [("slider_crank", 4), ("prbm", 5), ("triple_pendulum", 6)] {
        let d = derivation(name);
        let rt = lagrangen_interp::RuntimeModel::new(&d).unwrap();
        check(&rt, &d, seed);
    }
}
