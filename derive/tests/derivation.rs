//! Derivation tests against independent ground truth: hand derivations,
//! textbook equations, finite differences and energy balance.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use lagrangen_runtime::rng::SplitMix64 as Lcg;
use lagrangen_derive::model::dims::{dim_of, symbol_dims};
use lagrangen_derive::units::Dim;
use lagrangen_derive::{Derivation, Expr, Model, Rational, algebra::sym, derive};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn load(name: &str) -> Derivation {
    let m = Model::load(models_dir().join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"));
    derive(&m).unwrap_or_else(|e| panic!("{e}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn state(d: &Derivation, q: &[f64], qd: &[f64]) -> BTreeMap<String, f64> {
    let mut v = BTreeMap::new();
    for (i, n) in d.q.iter().enumerate() {
        v.insert(n.clone(), q[i]);
        v.insert(d.qd[i].clone(), qd[i]);
    }
    for u in &d.u {
        v.insert(u.clone(), 0.0);
    }
    v
}

/// The slider-crank mass matrix by hand, from the geometry alone:
/// x4 = l2 c + √β, r3 = (l2 c + √β/2, l2 s/2), φ3 = −asin(l2 s/l3).
fn hand_mass_slider_crank(th: f64, p: &BTreeMap<String, f64>) -> f64 {
    let (m2, m3, m4, l2, l3) = (p["m2"], p["m3"], p["m4"], p["l2"], p["l3"]);
    let (s, c) = th.sin_cos();
    let beta = l3 * l3 - l2 * l2 * s * s;
    let dbeta = -2.0 * l2 * l2 * s * c;
    let dx4 = -l2 * s + dbeta / (2.0 * beta.sqrt());
    let dx3 = -l2 * s + dbeta / (4.0 * beta.sqrt());
    let dy3 = l2 * c / 2.0;
    // dφ/dθ = −(l2 c / l3) / √(1 − (l2 s / l3)²)
    let u = l2 * s / l3;
    let dphi = -(l2 * c / l3) / (1.0 - u * u).sqrt();
    m2 * l2 * l2 / 2.0 + m3 * (dx3 * dx3 + dy3 * dy3) + m3 * l3 * l3 / 12.0 * dphi * dphi + m4 * dx4 * dx4
}

#[test]
fn slider_crank_mass_matrix_matches_hand_derivation() {
    let d = load("slider_crank");
    let p = d.model.param_values();
    let mut rng = Lcg::new(42);
    for _ in 0..50 {
        let th = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * rng.next_f64();
        let m = d.eval(&d.mass_matrix[0][0], &state(&d, &[th], &[0.0]));
        let h = hand_mass_slider_crank(th, &p);
        assert!(rel(m, h) <= 1e-12, "theta = {th}: derived {m}, hand {h}");
    }
}

#[test]
fn slider_crank_velocity_coefficient_is_half_dm_dtheta() {
    let d = load("slider_crank");
    let p = d.model.param_values();
    let mut rng = Lcg::new(7);
    for _ in 0..50 {
        let th = -3.0 + 6.0 * rng.next_f64();
        // Coefficient of θ̇²: the velocity terms at θ̇ = 1.
        let c = d.eval(&d.coriolis[0], &state(&d, &[th], &[1.0]));
        // ½ dM/dθ by a central difference of the hand-derived M.
        let e = 1e-5;
        let dm = (hand_mass_slider_crank(th + e, &p) - hand_mass_slider_crank(th - e, &p)) / (2.0 * e);
        assert!((c - dm / 2.0).abs() <= 1e-7 * dm.abs().max(1e-6), "theta = {th}: {c} vs {}", dm / 2.0);
    }
}

#[test]
fn residuals_have_units_of_generalized_force() {
    for name in ["slider_crank", "prbm", "double_pendulum", "triple_pendulum"] {
        let d = load(name);
        let dims = symbol_dims(&d.model);
        for (i, c) in d.model.coordinates.iter().enumerate() {
            let r = d.residual(i);
            let Expr::Add(terms) = &r else { panic!("residual is a sum") };
            for t in terms.iter() {
                let dim = dim_of(t, &dims).unwrap();
                assert_eq!(dim, Dim::ENERGY / c.dim, "{name}: term {t}");
            }
        }
        // An angle's generalized force is a torque, N·m = kg·m²·s⁻².
        assert_eq!(Dim::ENERGY / d.model.coordinates[0].dim, Dim([1, 2, -2]));
    }
}

/// dE/dt = Qᵀq̇ − q̇ᵀ∂D/∂q̇ along the motion, computed symbolically from E
/// (definitions inlined) and evaluated with q̈ = M⁻¹(Q − h).
fn check_power_balance(d: &Derivation, with_damping: bool) {
    let n = d.nq();
    let energy = d.inline_definitions(&d.energy);
    let (de_dq, de_dqd): (Vec<Expr>, Vec<Expr>) = {
        let e = energy.clone();
        let q = d.q.clone();
        let qd = d.qd.clone();
        sym::run(move || {
            (
                q.iter().map(|s| sym::derivative(&e, s).unwrap()).collect(),
                qd.iter().map(|s| sym::derivative(&e, s).unwrap()).collect(),
            )
        })
        .unwrap()
    };
    let mut rng = Lcg::new(99);
    for _ in 0..40 {
        let q: Vec<f64> = (0..n).map(|_| -2.5 + 5.0 * rng.next_f64()).collect();
        let qd: Vec<f64> = (0..n).map(|_| -3.0 + 6.0 * rng.next_f64()).collect();
        let mut vars = state(d, &q, &qd);
        if !with_damping {
            for p in &d.model.parameters {
                if p.name.starts_with('b') {
                    vars.insert(p.name.clone(), 0.0);
                }
            }
        }
        let env = d.env(&vars);
        let ev = |e: &Expr| e.eval(&|s| lagrangen_derive::algebra::expr::lookup(&env, s));
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| ev(&d.mass_matrix[i][j]));
        let rhs = nalgebra::DVector::from_fn(n, |i, _| ev(&d.gen_forces[i]) - ev(&d.bias[i]));
        let qdd = m.cholesky().unwrap().solve(&rhs);
        let mut terms = Vec::new();
        for k in 0..n {
            terms.push(ev(&de_dq[k]) * qd[k]);
            terms.push(ev(&de_dqd[k]) * qdd[k]);
            terms.push(ev(&d.dissipative_forces[k]) * qd[k]);
        }
        let scale: f64 = terms.iter().map(|t| t.abs()).sum();
        let sum: f64 = terms.iter().sum();
        assert!(sum.abs() <= 1e-12 * scale.max(1e-30) * 10.0, "{}: dE/dt + q̇ᵀ∂D/∂q̇ = {sum} (scale {scale})", d.model.name);
        if !with_damping {
            let diss: f64 = (0..n).map(|k| ev(&d.dissipative_forces[k])).map(f64::abs).sum();
            assert_eq!(diss, 0.0);
        }
    }
}

#[test]
fn energy_is_conserved_without_damping_and_inputs() {
    for name in ["slider_crank", "prbm", "double_pendulum", "triple_pendulum"] {
        let d = load(name);
        check_power_balance(&d, false);
        check_power_balance(&d, true);
    }
}

#[test]
fn double_pendulum_matches_textbook_equations() {
    // Compound double pendulum, absolute angles from the downward vertical:
    // M11 = (m1/3 + m2) l1², M12 = m2 l1 l2/2 cos(θ1 − θ2), M22 = m2 l2²/3,
    // h1 = m2 l1 l2/2 sin(θ1 − θ2) θ̇2² + (m1/2 + m2) g l1 sin θ1 + b1 θ̇1,
    // h2 = −m2 l1 l2/2 sin(θ1 − θ2) θ̇1² + m2 g l2/2 sin θ2.
    let d = load("double_pendulum");
    let p = d.model.param_values();
    let (m1, m2, l1, l2, g, b1) = (p["m1"], p["m2"], p["l1"], p["l2"], p["g"], p["b1"]);
    let mut rng = Lcg::new(3);
    for _ in 0..50 {
        let q = [-3.0 + 6.0 * rng.next_f64(), -3.0 + 6.0 * rng.next_f64()];
        let qd = [-4.0 + 8.0 * rng.next_f64(), -4.0 + 8.0 * rng.next_f64()];
        let v = state(&d, &q, &qd);
        let delta = q[0] - q[1];
        let want_m = [
            [(m1 / 3.0 + m2) * l1 * l1, m2 * l1 * l2 / 2.0 * delta.cos()],
            [m2 * l1 * l2 / 2.0 * delta.cos(), m2 * l2 * l2 / 3.0],
        ];
        let want_h = [
            m2 * l1 * l2 / 2.0 * delta.sin() * qd[1] * qd[1] + (m1 / 2.0 + m2) * g * l1 * q[0].sin() + b1 * qd[0],
            -m2 * l1 * l2 / 2.0 * delta.sin() * qd[0] * qd[0] + m2 * g * l2 / 2.0 * q[1].sin(),
        ];
        for (i, row) in want_m.iter().enumerate() {
            for (j, want) in row.iter().enumerate() {
                let got = d.eval(&d.mass_matrix[i][j], &v);
                assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "M[{i}][{j}]");
            }
            let got = d.eval(&d.bias[i], &v);
            assert!((got - want_h[i]).abs() <= 1e-12 * want_h[i].abs().max(1.0), "h[{i}]: {got} vs {}", want_h[i]);
        }
    }
}

#[test]
fn triple_pendulum_mass_matrix_is_symmetric_positive_definite() {
    let d = load("triple_pendulum");
    let mut rng = Lcg::new(11);
    for _ in 0..100 {
        let q: Vec<f64> = (0..3).map(|_| -3.2 + 6.4 * rng.next_f64()).collect();
        let v = state(&d, &q, &[0.0; 3]);
        let m = nalgebra::DMatrix::from_fn(3, 3, |i, j| d.eval(&d.mass_matrix[i][j], &v));
        assert!((m.clone() - m.transpose()).norm() <= 1e-14 * m.norm());
        let eig = m.symmetric_eigen().eigenvalues;
        assert!(eig.iter().all(|&e| e > 0.0), "eigenvalues {eig}");
    }
}

/// Replaces each parameter by the exact rational of its decimal value and
/// simplifies with symbolica.
fn exact_at_table_values(d: &Derivation, e: &Expr) -> Expr {
    let vals: BTreeMap<String, Rational> = d
        .model
        .parameters
        .iter()
        .map(|p| (p.name.clone(), lagrangen_derive::algebra::expr::float_to_rational(p.value)))
        .collect();
    let e = e.substitute(&|s| vals.get(s).map(|r| Expr::rat(*r)));
    sym::run(move || sym::cancel(&e).unwrap()).unwrap()
}

#[test]
fn slider_crank_closed_form_a_is_exact_with_table_1() {
    let d = load("slider_crank");
    let l = &d.linearizations[0];
    assert_eq!(l.name, "p");
    let a = l.a.as_ref().expect("closed-form A");
    // The closed form names the parameters...
    let a21 = &a[1][0];
    for s in ["m2", "m3", "m4", "l2", "g"] {
        assert!(a21.symbols().contains(s), "A21 = {a21} should contain {s}");
    }
    // ...and reduces to −m3 g l2 / (2 (m2/2 + m3 + m4) l2²) = −245/6 and
    // −b / ((m2/2 + m3 + m4) l2²) = −5/12 with Table 1.
    assert_eq!(exact_at_table_values(&d, a21), Expr::rat(Rational::new(-245, 6)));
    assert_eq!(exact_at_table_values(&d, &a[1][1]), Expr::rat(Rational::new(-5, 12)));
    assert_eq!(exact_at_table_values(&d, &a[0][1]), Expr::num(1));
    assert!((l.a_values[1][0] + 40.8333).abs() < 1e-4);
    assert!((l.a_values[1][1] + 0.4167).abs() < 1e-4);
    assert_eq!(l.stability, lagrangen_derive::Stability::AsymptoticallyStable);
    // Eigenvalues of [[0, 1], [−245/6, −5/12]]: −5/24 ± i √(245/6 − (5/24)²).
    let im = (245.0 / 6.0 - (5.0f64 / 24.0).powi(2)).sqrt();
    assert!((l.eigenvalues[0].0 + 5.0 / 24.0).abs() < 1e-12 && (l.eigenvalues[1].1 - im).abs() < 1e-9);
}

#[test]
fn unstable_equilibrium_is_classified() {
    let d = load("double_pendulum");
    let up = d.linearizations.iter().find(|l| l.name == "up").unwrap();
    assert_eq!(up.stability, lagrangen_derive::Stability::Unstable);
}

#[test]
fn derive_prints_compact_form_with_beta() {
    let d = load("slider_crank");
    let text = lagrangen_derive::report::text(&d);
    let m_section = text.split("M[0][0] =").nth(1).unwrap().split("Equation of").next().unwrap();
    assert!(m_section.contains("beta"), "{m_section}");
    assert!(!m_section.contains("l3^2 - l2^2"), "β must not be expanded: {m_section}");
    assert!(m_section.contains("m3*(") && m_section.contains("m4*("), "grouped by mass: {m_section}");
    assert!(m_section.len() < 500, "compact: {} chars", m_section.len());
    let grav = text.lines().find(|l| l.contains("potential force dV/dtheta")).unwrap();
    assert!(grav.contains("m3*g*l2*cos(theta)/2"), "{grav}");
}

#[test]
fn n_link_pendulum_family_derives_and_matches_the_double_pendulum() {
    use lagrangen_derive::model::pendulum::n_link_pendulum;
    // The 2-link member is the double pendulum of models/ with unit rods.
    for (links, cart) in [(1, false), (2, false), (3, true), (5, false)] {
        let text = n_link_pendulum(links, cart).unwrap();
        let m = Model::from_str(&text, Path::new("family.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let d = derive(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.nq(), links + usize::from(cart));
        check_power_balance(&d, false);
        let mut rng = Lcg::new(5);
        for _ in 0..20 {
            let q: Vec<f64> = (0..d.nq()).map(|_| -3.0 + 6.0 * rng.next_f64()).collect();
            let v = state(&d, &q, &vec![0.0; d.nq()]);
            let mm = nalgebra::DMatrix::from_fn(d.nq(), d.nq(), |i, j| d.eval(&d.mass_matrix[i][j], &v));
            assert!(mm.clone().cholesky().is_some(), "M not positive definite for {links} links");
        }
    }
    // Compound double pendulum with unit masses and lengths: M11 = 4/3, M22 = 1/3.
    let d = derive(&Model::from_str(&n_link_pendulum(2, false).unwrap(), Path::new("p2.toml")).unwrap()).unwrap();
    let v = state(&d, &[0.3, -0.4], &[0.0, 0.0]);
    assert!((d.eval(&d.mass_matrix[0][0], &v) - 4.0 / 3.0).abs() < 1e-14);
    assert!((d.eval(&d.mass_matrix[1][1], &v) - 1.0 / 3.0).abs() < 1e-14);
    assert!((d.eval(&d.mass_matrix[0][1], &v) - 0.5 * (0.7f64).cos()).abs() < 1e-14);
    assert!(n_link_pendulum(0, false).is_err());
}
