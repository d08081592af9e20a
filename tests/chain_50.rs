//! The 50-link pendulum, the largest model the issue ships, end to end
//! through the derivation and the run-time model:
//! - M(q) at random states equals the hand-derived mass matrix of a chain
//!   of uniform rods (below), and is symmetric positive definite;
//! - without damping or input the energy is conserved: DOP853 over 10 s,
//!   relative drift of E = T + V at most 1e-8 of the energy scale.
//!
//! Hand derivation (absolute angles θ_i from the downward vertical, rod i of
//! mass m_i, length l_i, CG at its middle, J_i = m_i l_i²/12): the CG of rod
//! i moves with v_i = Σ_{k<i} l_k θ̇_k e(θ_k) + (l_i/2) θ̇_i e(θ_i), where
//! e(θ) = (cos θ, sin θ), and e(θ_i)·e(θ_j) = cos(θ_i − θ_j). Collecting
//! ½ Σ m_i |v_i|² + ½ J_i θ̇_i² gives
//!
//! ```text
//! M_ii = l_i² (m_i/3 + Σ_{k>i} m_k)
//! M_ij = l_i l_j cos(θ_i − θ_j) (m_j/2 + Σ_{k>j} m_k),  i < j
//! ```

use lagrangen_derive::model::pendulum::n_link_pendulum;
use lagrangen_derive::{Model, derive};
use lagrangen_interp::{Mechanism, Parameters, RuntimeModel};
use lagrangen_numerics::ode::{AdaptiveOptions, dop853};

const N: usize = 50;

/// Reproducible uniform samples (the project's seeded generator).
use lagrangen_runtime::rng::SplitMix64 as Rng;

/// The hand-derived M (module documentation) for masses `m` and lengths `l`.
fn hand_mass_matrix(q: &[f64], m: &[f64], l: &[f64]) -> Vec<f64> {
    let n = q.len();
    let below = |j: usize| -> f64 { m[j + 1..].iter().sum() };
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        out[i * n + i] = l[i] * l[i] * (m[i] / 3.0 + below(i));
        for j in i + 1..n {
            let v = l[i] * l[j] * (q[i] - q[j]).cos() * (m[j] / 2.0 + below(j));
            out[i * n + j] = v;
            out[j * n + i] = v;
        }
    }
    out
}

#[test]
fn the_50_link_pendulum_has_the_hand_derived_mass_matrix_and_conserves_energy() {
    let text = n_link_pendulum(N, false).unwrap();
    let model = Model::from_str(&text, std::path::Path::new("pendulum_50.toml")).unwrap();
    let d = derive(&model).unwrap();
    let rt = RuntimeModel::new(&d).unwrap();
    assert_eq!(rt.nq(), N);
    // Masses and lengths away from 1, so that a swapped index shows.
    let mut p = rt.default_params();
    let mut rng = Rng::new(50);
    let (mut m, mut l) = (vec![0.0; N], vec![0.0; N]);
    for i in 0..N {
        m[i] = rng.uniform(0.5, 2.0);
        l[i] = rng.uniform(0.2, 1.5);
        p.set(&format!("m{}", i + 1), m[i]).unwrap();
        p.set(&format!("l{}", i + 1), l[i]).unwrap();
    }

    // M at random states: the hand derivation, symmetric, positive definite.
    let mut mm = vec![0.0; N * N];
    for _ in 0..20 {
        let q: Vec<f64> = (0..N).map(|_| rng.uniform(-std::f64::consts::PI, std::f64::consts::PI)).collect();
        rt.mass_matrix(&q, &p, &mut mm);
        let want = hand_mass_matrix(&q, &m, &l);
        let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let err = mm.iter().zip(&want).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(err <= 1e-12 * scale, "M differs from the hand derivation by {err:e} (scale {scale})");
        for i in 0..N {
            for j in 0..i {
                assert_eq!(mm[i * N + j], mm[j * N + i], "M[{i}][{j}] is not symmetric");
            }
        }
        let chol = nalgebra::DMatrix::from_row_slice(N, N, &mm).cholesky();
        let chol = chol.expect("M is positive definite");
        let min_pivot = (0..N).map(|i| chol.l_dirty()[(i, i)]).fold(f64::INFINITY, f64::min);
        assert!(min_pivot > 0.0, "a zero pivot: {min_pivot}");
    }

    // Energy with b = 0 (the family has no damping) and no input, from a
    // moderate swing: θ_i = 0.3·sin(i), θ̇ = 0.
    let mut x0 = vec![0.0; 2 * N];
    for (i, v) in x0.iter_mut().take(N).enumerate() {
        *v = 0.3 * ((i + 1) as f64).sin();
    }
    let u = vec![0.0; rt.nu()];
    let e0 = rt.energy(&x0, &p);
    let opts = AdaptiveOptions::default().tolerances(1e-12, 1e-12);
    let sol = dop853(|_, x, f| rt.rhs(x, &u, &p, f), 0.0, &x0, 10.0, &opts).expect("the integration runs to 10 s");
    let (t_end, x_end) = sol.last().unwrap();
    assert_eq!(t_end, 10.0);
    // The scale of the energy: |T| + |V| at the start (T = 0 there), and
    // the largest kinetic energy met, so that a near-zero E is not divided by.
    let mut ke = |x: &[f64]| {
        let q = &x[..N];
        rt.mass_matrix(q, &p, &mut mm);
        let qd = &x[N..];
        0.5 * (0..N).map(|i| (0..N).map(|j| qd[i] * mm[i * N + j] * qd[j]).sum::<f64>()).sum::<f64>()
    };
    let mut scale = e0.abs();
    let mut drift = 0.0f64;
    for x in sol.x.iter() {
        let (t, e) = (ke(x), rt.energy(x, &p));
        scale = scale.max(t).max((e - t).abs());
        drift = drift.max((e - e0).abs());
    }
    let rel = drift / scale;
    eprintln!(
        "50-link pendulum: {} steps, {} evaluations, E0 = {e0:.9} J, max |E − E0| = {drift:.3e} J, relative {rel:.3e}, end state norm {:.3}",
        sol.stats.accepted_steps,
        sol.stats.rhs_evals,
        x_end.iter().map(|v| v * v).sum::<f64>().sqrt()
    );
    assert!(rel <= 1e-8, "energy drift {rel:e} of the energy scale {scale} J (max |E − E0| = {drift:e} J)");
}
