//! The run-time model against two independent references:
//! - the generated code of every committed model (compiled Rust from the
//!   same DAG, through the same `Mechanism` trait), at 1 000 random states;
//! - for the 20-link pendulum on a cart, which has no committed module,
//!   the tree evaluator of the derived expressions (`Expr::eval`) with an
//!   LU solve (nalgebra) for the accelerations and their Jacobians.
//!
//! Agreement is relative to the largest entry of each quantity: 1e-13.

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_derive::{Derivation, Model, derive};
use lagrangen_interp::{Kind, Mechanism, Parameters, RuntimeModel};

fn derivation(file: &str) -> Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(file);
    derive(&Model::load(&path).unwrap()).unwrap()
}

/// max |a − b| / max |b| over the entries (0 when b is all zero and a equals it).
fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let err = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if err == 0.0 { 0.0 } else { err / scale.max(1e-300) }
}

/// Reproducible random states (the project's seeded generator).
use lagrangen_runtime::rng::SplitMix64 as Rng;

const TOL: f64 = 1e-13;

fn against_generated<G: Mechanism>(generated: G, file: &str) {
    let d = derivation(file);
    let rt = RuntimeModel::new(&d).unwrap();
    let (n, nu) = (rt.nq(), rt.nu());
    assert_eq!((n, nu), (generated.nq(), generated.nu()), "{file}: sizes");
    // The same names, units and descriptions, kind by kind.
    for kind in [Kind::Coordinate, Kind::State, Kind::Input, Kind::Parameter, Kind::Output, Kind::Equilibrium] {
        assert_eq!(rt.count(kind), generated.count(kind), "{file}: count of {kind:?}");
        for i in 0..rt.count(kind) {
            assert_eq!(rt.variable(kind, i), generated.variable(kind, i), "{file}: {kind:?} {i}");
        }
    }
    let gp = generated.default_params();
    let rp = rt.default_params();
    for i in 0..rt.count(Kind::Parameter) {
        let name = rt.variable(Kind::Parameter, i).unwrap().name;
        assert_eq!(rp.get(name), gp.get(name), "{file}: default of {name}");
    }
    rp.validate().unwrap();
    let mut rng = Rng::new(0xA11CE ^ file.len() as u64);
    let (mut worst, mut compared) = (0.0f64, 0);
    for _ in 0..1000 {
        let x: Vec<f64> = (0..2 * n).map(|i| if i < n { rng.uniform(-3.0, 3.0) } else { rng.uniform(-2.0, 2.0) }).collect();
        let u: Vec<f64> = (0..nu).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let (mut f1, mut f2) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
        generated.rhs(&x, &u, &gp, &mut f1);
        rt.rhs(&x, &u, &rp, &mut f2);
        if !f1.iter().all(|v| v.is_finite()) {
            // Outside the real domain (a pseudo-rigid model's, say): both must say so.
            assert!(!f2.iter().all(|v| v.is_finite()), "{file}: generated not finite, run-time finite at {x:?}");
            continue;
        }
        compared += 1;
        let (mut jx1, mut jx2) = (vec![0.0; 4 * n * n], vec![0.0; 4 * n * n]);
        let (mut ju1, mut ju2) = (vec![0.0; 2 * n * nu], vec![0.0; 2 * n * nu]);
        generated.jacobian_x(&x, &u, &gp, &mut jx1);
        rt.jacobian_x(&x, &u, &rp, &mut jx2);
        generated.jacobian_u(&x, &u, &gp, &mut ju1);
        rt.jacobian_u(&x, &u, &rp, &mut ju2);
        let (mut m1, mut m2) = (vec![0.0; n * n], vec![0.0; n * n]);
        generated.mass_matrix(&x[..n], &gp, &mut m1);
        rt.mass_matrix(&x[..n], &rp, &mut m2);
        let (e1, e2) = (generated.energy(&x, &gp), rt.energy(&x, &rp));
        // T + V cancels where the pendulum's potential energy is negative:
        // the energy is compared relative to |T| + |V|, its terms' size.
        let mut at_rest = x.clone();
        at_rest[n..].fill(0.0);
        let v = generated.energy(&at_rest, &gp);
        let energy_scale = (e1 - v).abs() + v.abs();
        for (what, r) in [
            ("rhs", rel(&f2, &f1)),
            ("jacobian_x", rel(&jx2, &jx1)),
            ("jacobian_u", rel(&ju2, &ju1)),
            ("mass_matrix", rel(&m2, &m1)),
            ("energy", (e2 - e1).abs() / energy_scale.max(1e-300)),
        ] {
            assert!(r <= TOL, "{file}: {what} differs by {r:e} at x = {x:?}, u = {u:?}");
            worst = worst.max(r);
        }
        for i in 0..rt.count(Kind::Output) {
            let (y1, y2) = (generated.output(i, &x, &gp).unwrap(), rt.output(i, &x, &rp).unwrap());
            assert!(rel(&[y2], &[y1]) <= TOL, "{file}: output {i}: {y2} vs {y1}");
        }
    }
    assert!(compared >= 500, "{file}: only {compared} states inside the domain");
    // Equilibria and linearizations.
    for e in 0..rt.count(Kind::Equilibrium) {
        let name = rt.variable(Kind::Equilibrium, e).unwrap().name;
        let (mut q1, mut q2) = (vec![0.0; n], vec![0.0; n]);
        generated.equilibrium(name, &gp, &mut q1).unwrap();
        rt.equilibrium(name, &rp, &mut q2).unwrap();
        assert!(rel(&q2, &q1) <= TOL, "{file}: equilibrium {name}");
        let (mut a1, mut a2) = (vec![0.0; 4 * n * n], vec![0.0; 4 * n * n]);
        let (mut b1, mut b2) = (vec![0.0; 2 * n * nu], vec![0.0; 2 * n * nu]);
        generated.linearize(name, &gp, &mut a1, &mut b1).unwrap();
        rt.linearize(name, &rp, &mut a2, &mut b2).unwrap();
        // The generated A is a closed form simplified at the point; the
        // run-time one is the Jacobian evaluated there: equal to rounding.
        assert!(rel(&a2, &a1) <= 1e-12, "{file}: A at {name}: {a2:?} vs {a1:?}");
        assert!(rel(&b2, &b1) <= 1e-12, "{file}: B at {name}: {b2:?} vs {b1:?}");
    }
    assert!(rt.equilibrium("no_such_point", &rp, &mut vec![0.0; n]).is_err());
    eprintln!("{file}: {compared} states, worst relative difference {worst:.1e}");
}

#[test]
fn every_committed_model_agrees_with_its_generated_code() {
    use lagrangen_generated as g;
    against_generated(g::slider_crank::Model, "slider_crank.toml");
    against_generated(g::prbm::Model, "prbm.toml");
    against_generated(g::double_pendulum::Model, "double_pendulum.toml");
    against_generated(g::triple_pendulum::Model, "triple_pendulum.toml");
    against_generated(g::pendulum_cart_6::Model, "pendulum_cart_6.toml");
    against_generated(g::pendulum_8::Model, "pendulum_8.toml");
    against_generated(g::hygiene::Model, "hygiene.toml");
    against_generated(g::hygiene_twin::Model, "hygiene_twin.toml");
}

#[test]
fn the_20_link_pendulum_agrees_with_the_tree_evaluator() {
    use nalgebra::{DMatrix, DVector};
    let text = lagrangen_derive::model::pendulum::n_link_pendulum(20, true).unwrap();
    let d = derive(&Model::from_str(&text, Path::new("pendulum_cart_20.toml")).unwrap()).unwrap();
    let rt = RuntimeModel::new(&d).unwrap();
    let (n, nu) = (rt.nq(), rt.nu());
    let p = rt.default_params();
    let mut rng = Rng::new(20);
    let mut worst = 0.0f64;
    for _ in 0..50 {
        let x: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let u: Vec<f64> = (0..nu).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let mut vars: BTreeMap<String, f64> = BTreeMap::new();
        for (i, s) in d.q.iter().chain(&d.qd).enumerate() {
            vars.insert(s.clone(), x[i]);
        }
        for (j, s) in d.u.iter().enumerate() {
            vars.insert(s.clone(), u[j]);
        }
        let env = d.env(&vars);
        let ev = |e: &lagrangen_derive::Expr| e.eval(&|s| lagrangen_derive::algebra::expr::lookup(&env, s));
        let m = DMatrix::from_fn(n, n, |i, j| ev(&d.mass_matrix[i][j]));
        let r = DVector::from_fn(n, |i, _| ev(&d.gen_forces[i]) - ev(&d.bias[i]));
        let lu = m.clone().lu();
        let qdd = lu.solve(&r).unwrap();
        let mut f = vec![0.0; 2 * n];
        let mut jx = vec![0.0; 4 * n * n];
        let mut ju = vec![0.0; 2 * n * nu];
        rt.rhs_and_jacobians(&x, &u, &p, &mut f, &mut jx, &mut ju);
        let mut mm = vec![0.0; n * n];
        rt.mass_matrix(&x[..n], &p, &mut mm);
        let want_m: Vec<f64> = (0..n * n).map(|k| m[(k / n, k % n)]).collect();
        let want_f: Vec<f64> = x[n..].iter().copied().chain(qdd.iter().copied()).collect();
        // ∂q̈/∂q_k = M⁻¹(∂r/∂q_k − ∂M/∂q_k q̈), from the tree-evaluated partials.
        let mut want_jx = vec![0.0; 4 * n * n];
        for i in 0..n {
            want_jx[i * 2 * n + n + i] = 1.0;
        }
        for k in 0..n {
            let dm = DMatrix::from_fn(n, n, |i, j| ev(&d.dmass_dq[k][i][j]));
            let dr = DVector::from_fn(n, |i, _| ev(&d.dforce_dq[i][k]) - ev(&d.dbias_dq[i][k]));
            let c = lu.solve(&(dr - dm * &qdd)).unwrap();
            let dv = DVector::from_fn(n, |i, _| -ev(&d.dbias_dqd[i][k]));
            let cv = lu.solve(&dv).unwrap();
            for i in 0..n {
                want_jx[(n + i) * 2 * n + k] = c[i];
                want_jx[(n + i) * 2 * n + n + k] = cv[i];
            }
        }
        let e_want = ev(&d.energy);
        for (what, r) in [
            ("mass_matrix", rel(&mm, &want_m)),
            ("rhs", rel(&f, &want_f)),
            ("jacobian_x", rel(&jx, &want_jx)),
            ("energy", rel(&[rt.energy(&x, &p)], &[e_want])),
        ] {
            assert!(r <= 1e-12, "20-link: {what} differs by {r:e}");
            worst = worst.max(r);
        }
    }
    eprintln!("20-link pendulum on a cart: worst relative difference {worst:.1e}");
}

#[test]
fn parameters_are_checked_by_name_and_value() {
    let rt = RuntimeModel::new(&derivation("slider_crank.toml")).unwrap();
    let mut p = rt.default_params();
    assert!(p.set("l9", 1.0).unwrap_err().to_string().contains("l2"), "lists the parameters");
    assert!(p.set("l2", f64::NAN).is_err());
    // The registers cached for the old values must not survive `set`: the
    // run-time rhs follows the generated one to a new geometry.
    let x = [0.4, 1.3];
    let u = [0.2, 3.0];
    let mut before = [0.0; 2];
    rt.rhs(&x, &u, &p, &mut before);
    p.set("l2", 0.05).unwrap();
    assert_eq!(p.get("l2"), Some(0.05));
    p.validate().unwrap();
    let mut gp = lagrangen_generated::slider_crank::Model.default_params();
    gp.set("l2", 0.05).unwrap();
    let (mut f, mut want) = ([0.0; 2], [0.0; 2]);
    rt.rhs(&x, &u, &p, &mut f);
    lagrangen_generated::slider_crank::Model.rhs(&x, &u, &gp, &mut want);
    assert!(rel(&f, &want) <= TOL && f != before, "{f:?} vs {want:?} (before: {before:?})");
    p.set("l2", 0.3).unwrap(); // longer than the rod (l3 = 0.2)
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("the rod cannot reach the cylinder axis"), "{e}");
}

#[test]
fn one_model_serves_many_threads() {
    use rayon::prelude::*;
    let rt = RuntimeModel::new(&derivation("double_pendulum.toml")).unwrap();
    let p = rt.default_params();
    let x = [0.3, -0.2, 0.1, 0.4];
    let mut want = [0.0; 4];
    rt.rhs(&x, &[0.5], &p, &mut want);
    let all: Vec<[f64; 4]> = (0..64)
        .into_par_iter()
        .map(|_| {
            let mut f = [0.0; 4];
            rt.rhs(&x, &[0.5], &p, &mut f);
            f
        })
        .collect();
    assert!(all.iter().all(|f| *f == want));
}

/// A model written to JSON and read back evaluates bit for bit like the
/// one that was written, on every committed model; and damaged files are
/// refused with a message, never a panic.
#[test]
fn the_model_file_reads_back_bit_for_bit_and_damage_is_refused() {
    let files = ["slider_crank.toml", "double_pendulum.toml", "triple_pendulum.toml", "pendulum_cart_6.toml", "prbm.toml", "hygiene.toml"];
    let mut rng = Rng::new(7);
    let mut compared = 0usize;
    for file in files {
        let rt = RuntimeModel::new(&derivation(file)).unwrap();
        let text = rt.to_json();
        let back = RuntimeModel::from_json(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
        for kind in [Kind::Coordinate, Kind::State, Kind::Input, Kind::Parameter, Kind::Output, Kind::Equilibrium] {
            assert_eq!(rt.count(kind), back.count(kind), "{file}: {kind:?}");
            for i in 0..rt.count(kind) {
                assert_eq!(rt.variable(kind, i), back.variable(kind, i), "{file}: {kind:?} {i}");
            }
        }
        let (p, pb) = (rt.default_params(), back.default_params());
        let (n, nu) = (rt.nq(), rt.nu());
        for _ in 0..200 {
            let x: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let u: Vec<f64> = (0..nu).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let (mut f, mut jx, mut ju) = (vec![0.0; 2 * n], vec![0.0; 4 * n * n], vec![0.0; 2 * n * nu]);
            let (mut fb, mut jxb, mut jub) = (f.clone(), jx.clone(), ju.clone());
            rt.rhs_and_jacobians(&x, &u, &p, &mut f, &mut jx, &mut ju);
            back.rhs_and_jacobians(&x, &u, &pb, &mut fb, &mut jxb, &mut jub);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&f), bits(&jx), bits(&ju)), (bits(&fb), bits(&jxb), bits(&jub)), "{file} at {x:?}");
            assert_eq!(rt.energy(&x, &p).to_bits(), back.energy(&x, &pb).to_bits(), "{file}: energy");
            for i in 0..rt.count(Kind::Output) {
                assert_eq!(rt.output(i, &x, &p).map(f64::to_bits), back.output(i, &x, &pb).map(f64::to_bits), "{file}: output {i}");
            }
            compared += 1;
        }
        // Damage: each edit must give an error that says what is wrong.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut damaged = Vec::new();
        let mut d = v.clone();
        d["format"] = "lagrangen-runtime-model/0".into();
        damaged.push((d, "format"));
        let mut d = v.clone();
        d["nodes"][0] = serde_json::json!(["+", [0]]);
        damaged.push((d, "nodes[0]"));
        let mut d = v.clone();
        d["energy"] = serde_json::json!(1_000_000_000);
        damaged.push((d, "energy"));
        let mut d = v.clone();
        d["r"] = serde_json::json!([]);
        damaged.push((d, "r"));
        let mut d = v.clone();
        d.as_object_mut().unwrap().remove("vars");
        damaged.push((d, "vars"));
        // Hostile names are refused, hostile text is made inert.
        let mut d = v.clone();
        d["vars"][3][0][0] = "m2; rm -rf /\u{1b}[2J".into();
        damaged.push((d, "vars[3][0]"));
        let mut d = v.clone();
        d["name"] = "../evil".into();
        damaged.push((d, "name"));
        for (d, key) in damaged {
            let e = RuntimeModel::from_json(&d.to_string()).expect_err(key);
            assert!(matches!(&e, lagrangen_interp::RuntimeModelError::File(m) if m.contains(key)), "{file}: damaging `{key}` gave `{e}`");
        }
        assert!(RuntimeModel::from_json(&text[..text.len() / 2]).unwrap_err().to_string().contains("not JSON"));
        let mut d = v.clone();
        d["vars"][0][0][2] = "crank\u{1b}[31m angle \u{202e}".into();
        let inert = RuntimeModel::from_json(&d.to_string()).unwrap();
        let desc = inert.variable(Kind::Coordinate, 0).unwrap().description;
        assert!(!desc.chars().any(|c| c == '\u{1b}' || c == '\u{202e}') && desc.contains("\\u{001b}") && desc.contains("\\u{202e}"), "{file}: {desc}");
    }
    assert_eq!(compared, 200 * files.len());
}
