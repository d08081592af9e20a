//! Numerical ground-truth tests for `riccati`, `ode` and `signal`.
//!
//! Every check compares against something computed independently of the code under
//! test: closed-form Riccati solutions, residuals and eigenvalues recomputed here,
//! exact ODE solutions, or matrix exponentials.

use std::f64::consts::PI;

use lagrangen_numerics::ode::{
    self, AdaptiveOptions, NonFiniteQuantity, OdeErrorKind, Output, Segment,
};
use lagrangen_numerics::riccati::{self, RiccatiError};
use lagrangen_numerics::signal;
use nalgebra::{Complex, DMatrix, DVector};

// ---------------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------------

/// The project's seeded generator (lagrangen_runtime::rng).
use lagrangen_runtime::rng::SplitMix64 as Rng;

/// An r×c matrix with entries uniform in [−s, s).
trait RandomMatrix {
    fn matrix(&mut self, r: usize, c: usize, s: f64) -> DMatrix<f64>;
}

impl RandomMatrix for Rng {
    fn matrix(&mut self, r: usize, c: usize, s: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.uniform(-s, s))
    }
}

fn m(rows: usize, cols: usize, data: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, data)
}

fn residual_here(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    // Independent recomputation with an explicit inverse of R.
    let rinv = r.clone().try_inverse().unwrap();
    let atp = a.transpose() * p;
    let pa = p * a;
    let pgp = p * b * rinv * b.transpose() * p;
    let res = &atp + &pa - &pgp + q;
    res.norm() / (atp.norm() + pa.norm() + pgp.norm() + q.norm())
}

fn max_real_eig(x: &DMatrix<f64>) -> f64 {
    x.complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Closed-form stabilizing CARE solution for the companion pair
/// `A = [[0, 1], [−a0, −a1]]`, `B = [0; 1]`, `Q = diag(q1, q2)`, `R = r`.
/// Entries: (1,1) ⇒ p2, (2,2) ⇒ p3, (1,2) ⇒ p1.
fn companion_closed_form(a0: f64, a1: f64, q1: f64, q2: f64, r: f64) -> (DMatrix<f64>, [f64; 2]) {
    let p2 = r * (-a0 + (a0 * a0 + q1 / r).sqrt());
    let p3 = r * (-a1 + (a1 * a1 + (2.0 * p2 + q2) / r).sqrt());
    let p1 = a0 * p3 + a1 * p2 + p2 * p3 / r;
    (m(2, 2, &[p1, p2, p2, p3]), [p2 / r, p3 / r])
}

// ---------------------------------------------------------------------------------
// CARE: closed forms
// ---------------------------------------------------------------------------------

#[test]
fn care_scalar_closed_form() {
    // 2 a p − b² p² / r + q = 0  ⇒  p = r (a + sqrt(a² + b² q / r)) / b²
    for &(a, b, q, r) in &[
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.1),
        (0.0, 2.0, 5.0, 7.0),
        (10.0, 1.0, 1e-6, 1.0), // unstable, almost no state weight: p ≈ 2 a r / b²
        (-1.0, 1.0, 0.0, 1.0),  // stable, Q = 0 ⇒ p = 0
    ] {
        let sol = riccati::care(
            &m(1, 1, &[a]),
            &m(1, 1, &[b]),
            &m(1, 1, &[q]),
            &m(1, 1, &[r]),
        )
        .unwrap();
        let p_exact = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        let p = sol.p[(0, 0)];
        assert!(
            (p - p_exact).abs() <= 1e-12 * p_exact.abs().max(1e-300) + 1e-300,
            "a={a}: p={p}, exact={p_exact}"
        );
        let k_exact = b * p_exact / r;
        assert!((sol.k[(0, 0)] - k_exact).abs() <= 1e-12 * k_exact.abs().max(1.0));
        let pole = a - b * k_exact;
        assert!((sol.closed_loop_poles[0].re - pole).abs() <= 1e-12 * pole.abs().max(1.0));
        assert!(sol.closed_loop_poles[0].re < 0.0);
    }
}

#[test]
fn care_double_integrator_closed_form() {
    // A = [[0,1],[0,0]]: p2 = sqrt(q1 r), p3 = sqrt(r (2 p2 + q2)), p1 = p2 p3 / r.
    for &(q1, q2, r) in &[
        (1.0, 1.0, 1.0),
        (4.0, 0.0, 1.0),
        (1e4, 1e4, 1e-3),
        (0.5, 3.0, 20.0),
    ] {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = m(2, 2, &[q1, 0.0, 0.0, q2]);
        let rr = m(1, 1, &[r]);
        let sol = riccati::care(&a, &b, &q, &rr).unwrap();
        let p2 = (q1 * r).sqrt();
        let p3 = (r * (2.0 * p2 + q2)).sqrt();
        let p1 = p2 * p3 / r;
        let exact = m(2, 2, &[p1, p2, p2, p3]);
        assert!(
            (&sol.p - &exact).norm() <= 1e-11 * exact.norm(),
            "q1={q1} q2={q2} r={r}: {} vs {exact}",
            sol.p
        );
        assert!(rel_err(sol.k[(0, 0)], p2 / r) < 1e-11);
        assert!(rel_err(sol.k[(0, 1)], p3 / r) < 1e-11);
        assert!(sol.relative_residual < 1e-13);
        // Independently: closed-loop characteristic polynomial s² + k2 s + k1.
        let (k1, k2) = (p2 / r, p3 / r);
        let disc = Complex::new(k2 * k2 - 4.0 * k1, 0.0).sqrt();
        let mut roots = [(-k2 - disc) * 0.5, (-k2 + disc) * 0.5];
        roots.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        for (got, want) in sol.closed_loop_poles.iter().zip(roots) {
            assert!((got - want).norm() <= 1e-9 * want.norm(), "{got} vs {want}");
        }
    }
}

#[test]
fn care_paper_case() {
    // Paper eqs. (17)-(23).
    let (a0, a1) = (40.8333, 0.4167);
    let a = m(2, 2, &[0.0, 1.0, -a0, -a1]);
    let b = m(2, 1, &[0.0, 1.0]);
    let q = m(2, 2, &[1e4, 0.0, 0.0, 1e4]);
    let r = m(1, 1, &[1e-3]);
    assert_eq!(riccati::controllability_rank(&a, &b, 0.0), 2);

    let sol = riccati::care(&a, &b, &q, &r).unwrap();
    println!("paper CARE: P = {}", sol.p);
    println!("paper CARE: K = {}", sol.k);
    println!(
        "paper CARE: closed-loop poles = {:?}",
        sol.closed_loop_poles
    );
    println!(
        "paper CARE: relative residual = {:e}",
        sol.relative_residual
    );

    let (p_exact, k_exact) = companion_closed_form(a0, a1, 1e4, 1e4, 1e-3);
    println!("closed form: P = {p_exact}, K = {k_exact:?}");
    assert!((&sol.p - &p_exact).norm() <= 1e-11 * p_exact.norm());
    assert!(rel_err(sol.k[(0, 0)], k_exact[0]) < 1e-11);
    assert!(rel_err(sol.k[(0, 1)], k_exact[1]) < 1e-11);
    assert!(residual_here(&a, &b, &q, &r, &sol.p) < 1e-13);
    assert!(max_real_eig(&(&a - &b * &sol.k)) < 0.0);

    // The paper prints K = [3121.7079, 3162.8480]: both agree with our values
    // truncated (not rounded) to 4 decimals.
    let trunc4 = |v: f64| (v * 1e4).trunc() / 1e4;
    assert_eq!(trunc4(sol.k[(0, 0)]), 3121.7079, "K1 = {}", sol.k[(0, 0)]);
    assert_eq!(trunc4(sol.k[(0, 1)]), 3162.8480, "K2 = {}", sol.k[(0, 1)]);
    // Printed P = [[1000.9381, 3.121], [3.121, 3.1628]]: P12 (truncated) and P22 agree;
    // P11 = 1000.9381 contradicts the (1,2) entry of the Riccati equation, which forces
    // P11 = a0 P22 + a1 P12 + P12 P22 / r = 10003.93819…, i.e. the paper's digits
    // with one "3" dropped (1000|3.9381); we assert the closed-form value.
    assert!((sol.p[(0, 1)] - 3.121).abs() < 1e-3);
    assert!((sol.p[(1, 1)] - 3.1628).abs() < 5e-5);
    assert_eq!(trunc4(sol.p[(0, 0)]), 10003.9381);
    assert!(rel_err(sol.p[(0, 0)], 1000.9381) > 1.0);
    // Closed-loop poles: roots of s² + (a1 + K2) s + (a0 + K1).
    let (c1, c0) = (a1 + k_exact[1], a0 + k_exact[0]);
    let disc = (c1 * c1 - 4.0 * c0).sqrt();
    let roots = [(-c1 - disc) / 2.0, (-c1 + disc) / 2.0];
    for (got, want) in sol.closed_loop_poles.iter().zip(roots) {
        assert!(
            got.im == 0.0 && rel_err(got.re, want) < 1e-9,
            "{got} vs {want}"
        );
    }
}

#[test]
fn care_companion_closed_form_sweep() {
    let mut rng = Rng::new(7);
    for _ in 0..20 {
        let a0 = rng.uniform(-50.0, 50.0);
        let a1 = rng.uniform(-5.0, 5.0);
        let q1 = 10f64.powf(rng.uniform(-2.0, 4.0));
        let q2 = 10f64.powf(rng.uniform(-2.0, 4.0));
        let r = 10f64.powf(rng.uniform(-3.0, 2.0));
        let a = m(2, 2, &[0.0, 1.0, -a0, -a1]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = m(2, 2, &[q1, 0.0, 0.0, q2]);
        let sol = riccati::care(&a, &b, &q, &m(1, 1, &[r])).unwrap();
        let (p_exact, k_exact) = companion_closed_form(a0, a1, q1, q2, r);
        assert!(
            (&sol.p - &p_exact).norm() <= 1e-9 * p_exact.norm(),
            "{} vs {p_exact}",
            sol.p
        );
        assert!(rel_err(sol.k[(0, 0)], k_exact[0]) < 1e-9);
        assert!(rel_err(sol.k[(0, 1)], k_exact[1]) < 1e-9);
    }
}

// ---------------------------------------------------------------------------------
// CARE: random systems
// ---------------------------------------------------------------------------------

#[test]
fn care_random_stabilizable_systems() {
    let mut rng = Rng::new(0x5EED_2024);
    let mut count = 0;
    let mut worst = 0.0f64;
    for case in 0..70 {
        let n = 2 + case % 7; // 2..=8
        let m_in = 1 + rng.below(n.min(3));
        let scale = 10f64.powf(rng.uniform(-1.0, 1.0));
        let (a, b) = if case % 5 == 4 && n >= 3 {
            // Stabilizable but not controllable: an uncontrollable, stable block,
            // hidden by a random similarity transform.
            let n2 = 1 + rng.below(n - 2);
            let n1 = n - n2;
            let mut at = rng.matrix(n, n, scale);
            at.view_mut((n1, 0), (n2, n1)).fill(0.0);
            // Make the uncontrollable block Hurwitz: shift its diagonal.
            let a22 = at.view((n1, n1), (n2, n2)).clone_owned();
            let shift = max_real_eig(&a22) + 0.5 * scale;
            for i in n1..n {
                at[(i, i)] -= shift;
            }
            let mut bt = rng.matrix(n, m_in, 1.0);
            bt.view_mut((n1, 0), (n2, m_in)).fill(0.0);
            let t = rng.matrix(n, n, 1.0) + DMatrix::identity(n, n) * 2.0;
            let ti = t.clone().try_inverse().unwrap();
            let a = &t * at * &ti;
            let b = &t * bt;
            assert!(riccati::controllability_rank(&a, &b, 1e-10) < n);
            (a, b)
        } else {
            (rng.matrix(n, n, scale), rng.matrix(n, m_in, 1.0))
        };
        // Q: full rank or C'C with fewer rows (detectable for generic C).
        let q = if case % 3 == 0 {
            let rows = 1 + rng.below(n);
            let c = rng.matrix(rows, n, 1.0);
            c.transpose() * c
        } else {
            let c = rng.matrix(n, n, 1.0);
            c.transpose() * c + DMatrix::identity(n, n) * 0.1
        };
        let rr = {
            let c = rng.matrix(m_in, m_in, 1.0);
            c.transpose() * c + DMatrix::identity(m_in, m_in) * 0.5
        };
        let sol = riccati::care(&a, &b, &q, &rr)
            .unwrap_or_else(|e| panic!("case {case} (n={n}, m={m_in}): {e}"));
        let res = residual_here(&a, &b, &q, &rr, &sol.p);
        worst = worst.max(res);
        assert!(res <= 1e-10, "case {case}: residual {res:e}");
        assert!(sol.relative_residual <= 1e-10, "case {case} (n={n}, m={m_in}): the solver reports a relative residual of {:e} (here {res:e})", sol.relative_residual);
        assert!((&sol.p - sol.p.transpose()).norm() <= 1e-12 * sol.p.norm());
        let min_eig_p = sol.p.clone().symmetric_eigenvalues().min();
        assert!(
            min_eig_p >= -1e-9 * sol.p.norm(),
            "case {case}: P not PSD ({min_eig_p:e})"
        );
        // K = R⁻¹ Bᵀ P, recomputed.
        let k = rr.clone().try_inverse().unwrap() * b.transpose() * &sol.p;
        assert!((&k - &sol.k).norm() <= 1e-9 * k.norm().max(1e-300));
        // A − BK Hurwitz, with eigenvalues recomputed here.
        let ac = &a - &b * &sol.k;
        assert!(max_real_eig(&ac) < 0.0, "case {case}: not Hurwitz");
        assert_eq!(sol.closed_loop_poles.len(), n);
        count += 1;
    }
    println!("random CARE: {count} systems, worst relative residual {worst:e}");
    assert!(count >= 50);
}

#[test]
fn controllability() {
    let a = m(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1.0, -2.0, -3.0]);
    let b = m(3, 1, &[0.0, 0.0, 1.0]);
    let c = riccati::controllability_matrix(&a, &b);
    assert_eq!(c.shape(), (3, 3));
    // [B, AB, A²B] by hand.
    let expect = m(3, 3, &[0.0, 0.0, 1.0, 0.0, 1.0, -3.0, 1.0, -3.0, 7.0]);
    assert_eq!(c, expect);
    assert_eq!(riccati::controllability_rank(&a, &b, 1e-12), 3);
    // Decoupled second mode without input: rank 1.
    let a2 = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
    let b2 = m(2, 1, &[1.0, 0.0]);
    assert_eq!(riccati::controllability_rank(&a2, &b2, 1e-12), 1);
    // Two inputs.
    let b3 = m(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    assert_eq!(riccati::controllability_matrix(&a2, &b3).shape(), (2, 4));
    assert_eq!(riccati::controllability_rank(&a2, &b3, 0.0), 2);
}

// ---------------------------------------------------------------------------------
// CARE: error cases
// ---------------------------------------------------------------------------------

#[test]
fn care_errors() {
    let a = m(2, 2, &[0.0, 1.0, -1.0, -1.0]);
    let b = m(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = m(1, 1, &[1.0]);
    let err = |res: Result<riccati::Lqr, RiccatiError>| res.expect_err("expected an error");

    assert!(matches!(
        err(riccati::care(&a, &m(3, 1, &[0.0, 1.0, 0.0]), &q, &r)),
        RiccatiError::DimensionMismatch(_)
    ));
    assert!(matches!(
        err(riccati::care(&m(2, 3, &[0.0; 6]), &b, &q, &r)),
        RiccatiError::DimensionMismatch(_)
    ));
    assert!(matches!(
        err(riccati::care(&a, &b, &DMatrix::identity(3, 3), &r)),
        RiccatiError::DimensionMismatch(_)
    ));
    assert!(matches!(
        err(riccati::care(&a, &b, &q, &DMatrix::identity(2, 2))),
        RiccatiError::DimensionMismatch(_)
    ));
    assert!(matches!(
        err(riccati::care(
            &a,
            &DMatrix::zeros(2, 0),
            &q,
            &DMatrix::zeros(0, 0)
        )),
        RiccatiError::DimensionMismatch(_)
    ));

    assert!(matches!(
        err(riccati::care(&a, &b, &q, &m(1, 1, &[0.0]))),
        RiccatiError::RNotPositiveDefinite
    ));
    assert!(matches!(
        err(riccati::care(&a, &b, &q, &m(1, 1, &[-1.0]))),
        RiccatiError::RNotPositiveDefinite
    ));
    let b2 = m(2, 2, &[1.0, 0.0, 0.0, 1.0]);
    assert!(matches!(
        err(riccati::care(&a, &b2, &q, &m(2, 2, &[1.0, 0.0, 0.0, -1.0]))),
        RiccatiError::RNotPositiveDefinite
    ));

    assert!(matches!(
        err(riccati::care(&a, &b, &m(2, 2, &[1.0, 0.5, 0.0, 1.0]), &r)),
        RiccatiError::NotSymmetric("Q")
    ));
    assert!(matches!(
        err(riccati::care(&a, &b, &m(2, 2, &[1.0, 0.0, 0.0, -1.0]), &r)),
        RiccatiError::QNotPositiveSemidefinite { .. }
    ));
    assert!(matches!(
        err(riccati::care(
            &m(2, 2, &[f64::NAN, 1.0, 0.0, 0.0]),
            &b,
            &q,
            &r
        )),
        RiccatiError::NonFiniteInput("A")
    ));

    // Unstabilizable: unstable mode λ = 2 not reached by the input.
    let e = err(riccati::care(
        &m(2, 2, &[1.0, 0.0, 0.0, 2.0]),
        &m(2, 1, &[1.0, 0.0]),
        &q,
        &r,
    ));
    match e {
        RiccatiError::Unstabilizable { eigenvalue } => assert!((eigenvalue.re - 2.0).abs() < 1e-12),
        other => panic!("expected Unstabilizable, got {other:?}"),
    }
    // Same, hidden by a similarity transform.
    let t = m(2, 2, &[1.0, 2.0, -1.0, 1.0]);
    let ti = t.clone().try_inverse().unwrap();
    let ah = &t * m(2, 2, &[1.0, 0.0, 0.0, 2.0]) * &ti;
    let bh = &t * m(2, 1, &[1.0, 0.0]);
    assert!(matches!(
        err(riccati::care(&ah, &bh, &q, &r)),
        RiccatiError::Unstabilizable { .. }
    ));

    // Stabilizable but no stabilizing solution: undamped oscillator, Q = 0 (modes ±i
    // unobservable ⇒ Hamiltonian eigenvalues on the imaginary axis).
    let osc = m(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let e = err(riccati::care(&osc, &b, &DMatrix::zeros(2, 2), &r));
    assert!(
        matches!(
            e,
            RiccatiError::NoStabilizingSolution(_) | RiccatiError::NotConverged { .. }
        ),
        "got {e:?}"
    );
    println!("oscillator with Q = 0: {e}");
}

// ---------------------------------------------------------------------------------
// ODE: convergence order
// ---------------------------------------------------------------------------------

/// x' = −x + sin t, x(0) = x0: x(t) = (x0 + 1/2) e^{−t} + (sin t − cos t)/2.
fn forced_decay_exact(x0: f64, t: f64) -> f64 {
    (x0 + 0.5) * (-t).exp() + 0.5 * (t.sin() - t.cos())
}

fn forced_decay(t: f64, x: &[f64], dx: &mut [f64]) {
    dx[0] = -x[0] + t.sin();
}

/// Harmonic oscillator x'' = −x, x(0) = 1, x'(0) = 0.
fn oscillator(_t: f64, x: &[f64], dx: &mut [f64]) {
    dx[0] = x[1];
    dx[1] = -x[0];
}

#[test]
fn rk4_fourth_order() {
    let t_end = 5.0;
    let mut errors = Vec::new();
    for &n in &[25usize, 50, 100, 200] {
        let h = t_end / n as f64;
        let sol = ode::rk4(forced_decay, 0.0, &[2.0], h, n).unwrap();
        let (t, x) = sol.last().unwrap();
        assert_eq!(t, t_end);
        assert_eq!(sol.t.len(), n + 1);
        assert_eq!(sol.stats.rhs_evals, 4 * n);
        assert_eq!(sol.stats.accepted_steps, n);
        errors.push((x[0] - forced_decay_exact(2.0, t_end)).abs());
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (3.8..4.3).contains(&order),
            "RK4 observed order {order} ({errors:?})"
        );
    }
    println!("RK4 errors for h = 0.2, 0.1, 0.05, 0.025: {errors:?}");
}

/// Fixed steps through the adaptive drivers (huge tolerance, h0 = h_max = h) to
/// measure the order of the underlying formula.
type Rhs = fn(f64, &[f64], &mut [f64]);
type OdeResult = Result<ode::OdeSolution, ode::OdeError>;
type Integrator = fn(Rhs, f64, &[f64], f64, &AdaptiveOptions) -> OdeResult;

fn fixed_step_errors(method: Integrator, steps: &[usize]) -> Vec<f64> {
    let t_end = 10.0;
    steps
        .iter()
        .map(|&n| {
            let h = t_end / n as f64;
            let mut opts = AdaptiveOptions::default().tolerances(1e6, 1e6).h_max(h);
            opts.h0 = Some(h);
            let sol = method(oscillator, 0.0, &[1.0, 0.0], t_end, &opts).unwrap();
            assert_eq!(sol.stats.accepted_steps, n, "expected exactly {n} steps");
            let (_, x) = sol.last().unwrap();
            ((x[0] - t_end.cos()).powi(2) + (x[1] + t_end.sin()).powi(2)).sqrt()
        })
        .collect()
}

fn dopri5_fn(f: Rhs, t0: f64, x0: &[f64], t1: f64, o: &AdaptiveOptions) -> OdeResult {
    ode::dopri5(f, t0, x0, t1, o)
}
fn dop853_fn(f: Rhs, t0: f64, x0: &[f64], t1: f64, o: &AdaptiveOptions) -> OdeResult {
    ode::dop853(f, t0, x0, t1, o)
}

#[test]
fn dopri5_fifth_order_fixed_steps() {
    let errors = fixed_step_errors(dopri5_fn, &[40, 80, 160, 320]);
    println!("DOPRI5 fixed-step errors: {errors:?}");
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (4.7..5.5).contains(&order),
            "DOPRI5 observed order {order} ({errors:?})"
        );
    }
}

#[test]
fn dop853_eighth_order_fixed_steps() {
    let errors = fixed_step_errors(dop853_fn, &[20, 30, 40, 60]);
    println!("DOP853 fixed-step errors: {errors:?}");
    let ns = [20.0f64, 30.0, 40.0, 60.0];
    for i in 0..3 {
        let order = (errors[i] / errors[i + 1]).ln() / (ns[i + 1] / ns[i]).ln();
        assert!(
            (7.5..9.0).contains(&order),
            "DOP853 observed order {order} ({errors:?})"
        );
    }
}

#[test]
fn dopri5_error_tracks_tolerance() {
    let t_end = 10.0;
    let mut prev_err = f64::INFINITY;
    let mut prev_evals = 0;
    for &tol in &[1e-4, 1e-6, 1e-8, 1e-10] {
        let opts = AdaptiveOptions::default().tolerances(tol, tol);
        let sol = ode::dopri5(forced_decay, 0.0, &[2.0], t_end, &opts).unwrap();
        let (_, x) = sol.last().unwrap();
        let err = (x[0] - forced_decay_exact(2.0, t_end)).abs();
        // Global error within a modest factor of the tolerance, decreasing with it.
        assert!(err <= 50.0 * tol, "tol {tol:e}: error {err:e}");
        assert!(err < prev_err);
        // Work grows roughly like tol^(-1/5): a factor 10^(2/5) ≈ 2.5 per 100×.
        if prev_evals > 0 {
            let ratio = sol.stats.rhs_evals as f64 / prev_evals as f64;
            assert!((1.5..5.0).contains(&ratio), "evals ratio {ratio}");
        }
        println!(
            "DOPRI5 tol {tol:e}: error {err:e}, {} steps, {} rhs",
            sol.stats.accepted_steps, sol.stats.rhs_evals
        );
        prev_err = err;
        prev_evals = sol.stats.rhs_evals;
    }
}

#[test]
fn dopri5_dense_output_on_grid() {
    let t_end = 10.0;
    let grid: Vec<f64> = (0..=200).map(|i| i as f64 * t_end / 200.0).collect();
    let opts = AdaptiveOptions::default().grid(grid.clone());
    let sol = ode::dopri5(forced_decay, 0.0, &[2.0], t_end, &opts).unwrap();
    assert_eq!(sol.t, grid);
    // far fewer steps than grid points: values really come from the interpolant
    assert!(
        sol.stats.accepted_steps < 200,
        "{} steps",
        sol.stats.accepted_steps
    );
    let max_err = sol
        .t
        .iter()
        .zip(&sol.x)
        .map(|(&t, x)| (x[0] - forced_decay_exact(2.0, t)).abs())
        .fold(0.0, f64::max);
    println!(
        "DOPRI5 dense output: {} steps, max grid error {max_err:e}",
        sol.stats.accepted_steps
    );
    assert!(max_err < 1e-8, "dense output error {max_err:e}");
}

#[test]
fn dop853_dense_output_on_grid() {
    let t_end = 10.0;
    let grid: Vec<f64> = (0..=200).map(|i| i as f64 * t_end / 200.0).collect();
    let opts = AdaptiveOptions::default().grid(grid.clone());
    let sol = ode::dop853(forced_decay, 0.0, &[2.0], t_end, &opts).unwrap();
    assert_eq!(sol.t, grid);
    assert!(
        sol.stats.accepted_steps < 100,
        "{} steps",
        sol.stats.accepted_steps
    );
    let max_err = sol
        .t
        .iter()
        .zip(&sol.x)
        .map(|(&t, x)| (x[0] - forced_decay_exact(2.0, t)).abs())
        .fold(0.0, f64::max);
    println!(
        "DOP853 dense output: {} steps, max grid error {max_err:e}",
        sol.stats.accepted_steps
    );
    assert!(max_err < 1e-8, "dense output error {max_err:e}");
}

/// Max error of the dense output at step midpoints with fixed steps `10/n`.
fn dense_midpoint_errors(method: Integrator, steps: &[usize]) -> Vec<f64> {
    let t_end = 10.0;
    steps
        .iter()
        .map(|&n| {
            let h = t_end / n as f64;
            let grid: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * h).collect();
            let mut opts = AdaptiveOptions::default()
                .tolerances(1e6, 1e6)
                .h_max(h)
                .grid(grid);
            opts.h0 = Some(h);
            let sol = method(forced_decay, 0.0, &[2.0], t_end, &opts).unwrap();
            assert_eq!(sol.stats.accepted_steps, n);
            sol.t
                .iter()
                .zip(&sol.x)
                .map(|(&t, x)| (x[0] - forced_decay_exact(2.0, t)).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}

#[test]
fn dense_output_orders() {
    // Local interpolation error O(h^{p+1}) for a dense output of order p: DOPRI5 p = 4,
    // DOP853 p = 7, Radau IIA (collocation polynomial) p = 3 at interior points.
    let cases: [(&str, Integrator, &[usize], f64); 3] = [
        ("DOPRI5", dopri5_fn, &[20, 40, 80, 160], 5.0),
        ("DOP853", dop853_fn, &[10, 20, 40], 8.0),
        ("Radau IIA", radau5_scalar_fn, &[20, 40, 80, 160], 4.0),
    ];
    for (name, method, steps, expected) in cases {
        let errors = dense_midpoint_errors(method, steps);
        println!("{name} dense-output midpoint errors: {errors:?}");
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (expected - 0.4..expected + 0.6).contains(&order),
                "{name}: dense order {order}, expected {expected} ({errors:?})"
            );
        }
    }
}

fn radau5_scalar_fn(f: Rhs, t0: f64, x0: &[f64], t1: f64, o: &AdaptiveOptions) -> OdeResult {
    ode::radau5(f, |_, _, j| j[(0, 0)] = -1.0, t0, x0, t1, o)
}

#[test]
fn dop853_energy_conservation() {
    // Pendulum θ'' = −(g/l) sin θ; energy E = θ'²/2 − (g/l) cos θ is conserved.
    let w2 = 9.8 / 0.2;
    let energy = |x: &[f64]| 0.5 * x[1] * x[1] - w2 * x[0].cos();
    let opts = AdaptiveOptions::default().tolerances(1e-12, 1e-12);
    let x0 = [2.5, 0.0];
    let sol = ode::dop853(
        |_, x, dx| {
            dx[0] = x[1];
            dx[1] = -w2 * x[0].sin();
        },
        0.0,
        &x0,
        50.0,
        &opts,
    )
    .unwrap();
    let e0 = energy(&x0);
    let drift = sol
        .x
        .iter()
        .map(|x| (energy(x) - e0).abs())
        .fold(0.0, f64::max)
        / e0.abs();
    println!(
        "DOP853 pendulum 50 s: relative energy drift {drift:e}, {} steps, {} rhs",
        sol.stats.accepted_steps, sol.stats.rhs_evals
    );
    assert!(drift < 1e-9, "energy drift {drift:e}");
}

// ---------------------------------------------------------------------------------
// ODE: breakpoints
// ---------------------------------------------------------------------------------

/// Paper's linear model (18) without control, driven by F_g.
const A0: f64 = 40.8333;
const A1: f64 = 0.4167;

#[test]
fn breakpoints_hit_exactly_and_match_exact_solution() {
    let (t0, t1) = (0.0, 10.0);
    let switches = signal::square_switching_times(signal::PAPER_GAS_FORCE_OMEGA, t0, t1);
    assert_eq!(switches.len(), 7); // 0, π/2, …, 3π
    let interior: Vec<f64> = switches
        .iter()
        .copied()
        .filter(|&t| t > t0 && t < t1)
        .collect();
    let opts = AdaptiveOptions::default().breakpoints(switches.clone());
    let x0 = [-PI / 2.0, 0.0];
    let sol = ode::dopri5_segmented(
        |seg: &Segment, _t, x, dx| {
            let fg = signal::paper_gas_force_on_segment(seg.t_start, seg.t_end);
            dx[0] = x[1];
            dx[1] = -A0 * x[0] - A1 * x[1] + fg;
        },
        t0,
        &x0,
        t1,
        &opts,
    )
    .unwrap();
    for &s in &interior {
        assert!(
            sol.step_times.contains(&s),
            "breakpoint {s} not an accepted step time"
        );
        assert!(sol.t.contains(&s));
    }
    assert_eq!(sol.stats.segments, interior.len() + 1);
    assert_eq!(*sol.step_times.last().unwrap(), t1);
    assert_eq!(sol.step_times.len(), sol.stats.accepted_steps + 1);

    // Exact: piecewise-constant forcing ⇒ x(t_{k+1}) = e^{AΔ}(x_k − x_ss) + x_ss.
    let a = m(2, 2, &[0.0, 1.0, -A0, -A1]);
    let mut bounds = vec![t0];
    bounds.extend(&interior);
    bounds.push(t1);
    let mut x = DVector::from_column_slice(&x0);
    for w in bounds.windows(2) {
        let fg = signal::paper_gas_force(0.5 * (w[0] + w[1]));
        let x_ss = DVector::from_column_slice(&[fg / A0, 0.0]);
        x = (&a * (w[1] - w[0])).exp() * (&x - &x_ss) + &x_ss;
        let i = sol.t.iter().position(|&t| t == w[1]).unwrap();
        let err = ((sol.x[i][0] - x[0]).powi(2) + (sol.x[i][1] - x[1]).powi(2)).sqrt();
        assert!(err < 1e-8, "error {err:e} at t = {}", w[1]);
    }
    println!(
        "breakpoints: {} segments, {} accepted, {} rejected, {} rhs",
        sol.stats.segments, sol.stats.accepted_steps, sol.stats.rejected_steps, sol.stats.rhs_evals
    );
}

#[test]
fn breakpoints_plain_rhs_and_grid_and_radau() {
    // Non-segmented closure plus an output grid: steps still land on breakpoints,
    // the grid is returned as requested.
    let bps = vec![0.3, 0.7, 0.7, 2.0, -1.0, 5.0]; // unsorted, duplicate, out of range
    let grid: Vec<f64> = (0..=20).map(|i| i as f64 * 0.1).collect();
    let opts = AdaptiveOptions::default()
        .breakpoints(bps)
        .grid(grid.clone());
    let sol = ode::dopri5(forced_decay, 0.0, &[1.0], 2.0, &opts).unwrap();
    assert_eq!(sol.t, grid);
    for s in [0.3, 0.7] {
        assert!(sol.step_times.contains(&s));
    }
    assert_eq!(sol.stats.segments, 3);
    for (t, x) in sol.t.iter().zip(&sol.x) {
        assert!((x[0] - forced_decay_exact(1.0, *t)).abs() < 1e-9);
    }
    let sol = ode::dop853(forced_decay, 0.0, &[1.0], 2.0, &opts).unwrap();
    assert_eq!(sol.t, grid);
    for s in [0.3, 0.7] {
        assert!(sol.step_times.contains(&s));
    }
    for (t, x) in sol.t.iter().zip(&sol.x) {
        assert!((x[0] - forced_decay_exact(1.0, *t)).abs() < 1e-9);
    }
    let sol = ode::radau5(
        forced_decay,
        |_, _, j| j[(0, 0)] = -1.0,
        0.0,
        &[1.0],
        2.0,
        &opts,
    )
    .unwrap();
    assert_eq!(sol.t, grid);
    for s in [0.3, 0.7] {
        assert!(sol.step_times.contains(&s));
    }
    for (t, x) in sol.t.iter().zip(&sol.x) {
        assert!((x[0] - forced_decay_exact(1.0, *t)).abs() < 1e-8);
    }
}

// ---------------------------------------------------------------------------------
// ODE: stiff
// ---------------------------------------------------------------------------------

/// A = T diag(−1, −λ) T⁻¹ with T = [[1, 1], [1, −1]] (T⁻¹ = T/2).
fn stiff_matrix(lambda: f64) -> [[f64; 2]; 2] {
    let (l1, l2) = (-1.0, -lambda);
    [
        [(l1 + l2) / 2.0, (l1 - l2) / 2.0],
        [(l1 - l2) / 2.0, (l1 + l2) / 2.0],
    ]
}

fn stiff_exact(lambda: f64, x0: [f64; 2], t: f64) -> [f64; 2] {
    // modes: c1 = (x0 + y0)/2 along [1,1], c2 = (x0 − y0)/2 along [1,−1]
    let c1 = 0.5 * (x0[0] + x0[1]) * (-t).exp();
    let c2 = 0.5 * (x0[0] - x0[1]) * (-lambda * t).exp();
    [c1 + c2, c1 - c2]
}

#[test]
fn stiff_radau_vs_dopri() {
    let lambda = 1e4;
    let a = stiff_matrix(lambda);
    let x0 = [1.0, 0.0];
    let t_end = 5.0;
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| {
        dx[0] = a[0][0] * x[0] + a[0][1] * x[1];
        dx[1] = a[1][0] * x[0] + a[1][1] * x[1];
    };
    let jac = |_t: f64, _x: &[f64], j: &mut DMatrix<f64>| {
        for r in 0..2 {
            for c in 0..2 {
                j[(r, c)] = a[r][c];
            }
        }
    };
    let opts = AdaptiveOptions::default().tolerances(1e-8, 1e-10);
    let stiff = ode::radau5(f, jac, 0.0, &x0, t_end, &opts).unwrap();
    let explicit = ode::dopri5(f, 0.0, &x0, t_end, &opts).unwrap();
    let exact = stiff_exact(lambda, x0, t_end);
    let err = |x: &[f64]| ((x[0] - exact[0]).powi(2) + (x[1] - exact[1]).powi(2)).sqrt();
    let (e_stiff, e_expl) = (
        err(stiff.last().unwrap().1),
        err(explicit.last().unwrap().1),
    );
    println!(
        "stiff λ = −1e4, [0, {t_end}]: radau5 {:?}, error {e_stiff:e}",
        stiff.stats
    );
    println!(
        "stiff λ = −1e4, [0, {t_end}]: dopri5 {:?}, error {e_expl:e}",
        explicit.stats
    );
    assert!(e_stiff < 1e-7 && e_expl < 1e-7);
    // Both match each other at the end.
    let (xs, xe) = (stiff.last().unwrap().1, explicit.last().unwrap().1);
    assert!((xs[0] - xe[0]).abs() < 1e-7 && (xs[1] - xe[1]).abs() < 1e-7);
    // Far fewer steps for the L-stable method.
    assert!(
        50 * stiff.stats.accepted_steps < explicit.stats.accepted_steps,
        "radau {} vs dopri {} steps",
        stiff.stats.accepted_steps,
        explicit.stats.accepted_steps
    );
    assert!(stiff.stats.rhs_evals * 10 < explicit.stats.rhs_evals);
    assert!(stiff.stats.jacobian_evals >= 1);
    assert!(stiff.stats.lu_decompositions >= 1);
    assert_eq!(explicit.stats.jacobian_evals, 0);
    assert_eq!(explicit.stats.lu_decompositions, 0);

    // λ = −1e6: far beyond what the explicit method can do cheaply; Radau is as cheap.
    let a6 = stiff_matrix(1e6);
    let sol6 = ode::radau5(
        |_t, x, dx| {
            dx[0] = a6[0][0] * x[0] + a6[0][1] * x[1];
            dx[1] = a6[1][0] * x[0] + a6[1][1] * x[1];
        },
        |_t, _x, j| {
            for r in 0..2 {
                for c in 0..2 {
                    j[(r, c)] = a6[r][c];
                }
            }
        },
        0.0,
        &x0,
        t_end,
        &opts,
    )
    .unwrap();
    let exact6 = stiff_exact(1e6, x0, t_end);
    let x6 = sol6.last().unwrap().1;
    println!("stiff λ = −1e6: radau5 {:?}", sol6.stats);
    assert!((x6[0] - exact6[0]).abs() < 1e-7 && (x6[1] - exact6[1]).abs() < 1e-7);
    assert!(sol6.stats.accepted_steps < 200);
}

fn radau5_fn(f: Rhs, t0: f64, x0: &[f64], t1: f64, o: &AdaptiveOptions) -> OdeResult {
    ode::radau5(
        f,
        |_, _, j| {
            j[(0, 1)] = 1.0;
            j[(1, 0)] = -1.0;
        },
        t0,
        x0,
        t1,
        o,
    )
}

#[test]
fn radau5_fifth_order_fixed_steps() {
    let errors = fixed_step_errors(radau5_fn, &[20, 40, 80, 160]);
    println!("Radau IIA fixed-step errors: {errors:?}");
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (4.7..5.5).contains(&order),
            "Radau observed order {order} ({errors:?})"
        );
    }
}

#[test]
fn radau_error_tracks_tolerance() {
    // Non-stiff: the harmonic oscillator.
    let t_end = 10.0;
    let mut prev = f64::INFINITY;
    for &tol in &[1e-4, 1e-6, 1e-8, 1e-10] {
        let opts = AdaptiveOptions::default().tolerances(tol, tol);
        let sol = radau5_fn(oscillator, 0.0, &[1.0, 0.0], t_end, &opts).unwrap();
        let x = sol.last().unwrap().1;
        let e = ((x[0] - t_end.cos()).powi(2) + (x[1] + t_end.sin()).powi(2)).sqrt();
        println!(
            "radau5 oscillator tol {tol:e}: error {e:e}, {:?}",
            sol.stats
        );
        assert!(e < 50.0 * tol, "tol {tol:e}: error {e:e}");
        assert!(e < prev);
        prev = e;
    }
    // Stiff Prothero–Robinson problem x' = −1e3 (x − cos t) − sin t, x(0) = 1 ⇒
    // x = cos t. Radau IIA suffers order reduction here (stage order 3), so the
    // global error follows the internally mapped tolerance 0.1·tol^{2/3} (RADAU5's
    // mapping) rather than tol itself.
    let mut errs = Vec::new();
    for &tol in &[1e-4, 1e-6, 1e-8, 1e-10] {
        let opts = AdaptiveOptions::default().tolerances(tol, tol);
        let sol = ode::radau5(
            |t, x, dx| dx[0] = -1e3 * (x[0] - t.cos()) - t.sin(),
            |_, _, j| j[(0, 0)] = -1e3,
            0.0,
            &[1.0],
            3.0,
            &opts,
        )
        .unwrap();
        let e = sol
            .t
            .iter()
            .zip(&sol.x)
            .map(|(t, x)| (x[0] - t.cos()).abs())
            .fold(0.0, f64::max);
        println!(
            "radau5 Prothero-Robinson tol {tol:e}: max error {e:e}, {:?}",
            sol.stats
        );
        assert!(
            e < 10.0 * 0.1 * tol.powf(2.0 / 3.0),
            "tol {tol:e}: error {e:e}"
        );
        errs.push(e);
    }
    // Tightening the tolerance by 10⁶ still buys > 100× (order reduction).
    assert!(errs[3] < errs[2] && errs[2] < errs[1], "{errs:?}");
    assert!(errs[3] < 1e-2 * errs[0], "{errs:?}");
}

// ---------------------------------------------------------------------------------
// ODE: failures
// ---------------------------------------------------------------------------------

#[test]
fn nan_derivative_stops_with_partial_samples() {
    // f becomes NaN for t > 1 (sqrt of a negative number).
    let f = |t: f64, _x: &[f64], dx: &mut [f64]| dx[0] = (1.0 - t).sqrt();
    let e = ode::dopri5(f, 0.0, &[0.0], 2.0, &AdaptiveOptions::default()).unwrap_err();
    match &e.kind {
        OdeErrorKind::NonFinite { quantity, t, x } => {
            assert_eq!(*quantity, NonFiniteQuantity::Derivative);
            assert!(*t > 1.0 && *t <= 2.0, "t = {t}");
            assert_eq!(x.len(), 1);
            assert!(x[0].is_finite());
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    assert!(!e.partial.t.is_empty());
    assert!(e.partial.t.iter().all(|&t| t <= 1.0 + 1e-12));
    assert!(e.partial.stats.rhs_evals > 0);
    let msg = e.to_string();
    assert!(msg.contains("non-finite") && msg.contains("t = "), "{msg}");
    println!("{msg}");

    // Same through DOP853, Radau and RK4.
    let e = ode::dop853(f, 0.0, &[0.0], 2.0, &AdaptiveOptions::default()).unwrap_err();
    assert!(
        matches!(
            e.kind,
            OdeErrorKind::NonFinite {
                quantity: NonFiniteQuantity::Derivative,
                ..
            }
        ),
        "{e}"
    );
    assert!(!e.partial.t.is_empty() && e.partial.t.iter().all(|&t| t <= 1.0 + 1e-12));
    // A NaN Jacobian is reported as such.
    let e = ode::radau5(
        |_, x, dx| dx[0] = -x[0],
        |_, _, j| j[(0, 0)] = f64::NAN,
        0.0,
        &[1.0],
        1.0,
        &AdaptiveOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e.kind, OdeErrorKind::NonFinite { quantity: NonFiniteQuantity::Jacobian, t, .. } if t == 0.0),
        "{e}"
    );
    let e = ode::radau5(
        f,
        |t, _, j| j[(0, 0)] = (1.0 - t).sqrt() * 0.0,
        0.0,
        &[0.0],
        2.0,
        &AdaptiveOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(e.kind, OdeErrorKind::NonFinite { .. }), "{e}");
    assert!(!e.partial.t.is_empty());
    let e = ode::rk4(f, 0.0, &[0.0], 0.3, 10).unwrap_err();
    match &e.kind {
        OdeErrorKind::NonFinite { t, .. } => assert!(*t > 1.0),
        other => panic!("{other:?}"),
    }
    assert_eq!(e.partial.t.len(), 4); // t = 0, 0.3, 0.6, 0.9
}

#[test]
fn blow_up_is_reported() {
    // x' = x², x(0) = 1 blows up at t = 1: fixed-step RK4 overflows to inf.
    let e = ode::rk4(|_, x, dx| dx[0] = x[0] * x[0], 0.0, &[1.0], 0.25, 40).unwrap_err();
    match &e.kind {
        OdeErrorKind::NonFinite { t, .. } => assert!(*t >= 1.0, "t = {t}"),
        other => panic!("{other:?}"),
    }
    assert!(e.partial.x.iter().all(|x| x[0].is_finite()));
    // The adaptive method cannot pass t = 1: some error, never a panic or a hang.
    let e = ode::dopri5(
        |_, x, dx| dx[0] = x[0] * x[0],
        0.0,
        &[1.0],
        2.0,
        &AdaptiveOptions::default(),
    )
    .unwrap_err();
    println!("dopri5 through a blow-up: {e}");
    assert!(e.partial.t.last().unwrap() < &1.0);
}

#[test]
fn invalid_inputs() {
    let o = AdaptiveOptions::default();
    assert!(matches!(
        ode::dopri5(forced_decay, 1.0, &[1.0], 1.0, &o)
            .unwrap_err()
            .kind,
        OdeErrorKind::InvalidInput(_)
    ));
    assert!(matches!(
        ode::dopri5(forced_decay, 0.0, &[], 1.0, &o)
            .unwrap_err()
            .kind,
        OdeErrorKind::InvalidInput(_)
    ));
    let bad_grid = AdaptiveOptions::default().grid(vec![0.5, 0.2]);
    assert!(matches!(
        ode::dopri5(forced_decay, 0.0, &[1.0], 1.0, &bad_grid)
            .unwrap_err()
            .kind,
        OdeErrorKind::InvalidInput(_)
    ));
    let out_grid = AdaptiveOptions {
        output: Output::Grid(vec![2.0]),
        ..AdaptiveOptions::default()
    };
    assert!(matches!(
        ode::dop853(forced_decay, 0.0, &[1.0], 1.0, &out_grid)
            .unwrap_err()
            .kind,
        OdeErrorKind::InvalidInput(_)
    ));
    assert!(matches!(
        ode::rk4(forced_decay, 0.0, &[1.0], -0.1, 3)
            .unwrap_err()
            .kind,
        OdeErrorKind::InvalidInput(_)
    ));
    let e = ode::dopri5(forced_decay, 0.0, &[f64::NAN], 1.0, &o).unwrap_err();
    assert!(matches!(
        e.kind,
        OdeErrorKind::NonFinite {
            quantity: NonFiniteQuantity::State,
            ..
        }
    ));
    let few = AdaptiveOptions::default().max_steps(5);
    assert!(matches!(
        ode::dopri5(forced_decay, 0.0, &[1.0], 100.0, &few)
            .unwrap_err()
            .kind,
        OdeErrorKind::MaxSteps { .. }
    ));
}

#[test]
fn rk4_sampled_zero_order_hold() {
    // ẋ = u with u_k = −x_k held over each step: RK4 is exact for a constant
    // derivative, so x_{k+1} = (1 − h) x_k.
    let h = 0.1;
    let r = ode::rk4_sampled(
        |_, _x, u, dx| dx[0] = u[0],
        |_, x, u| u[0] = -x[0],
        1,
        0.0,
        &[1.0],
        h,
        30,
    )
    .unwrap();
    assert_eq!(r.u.len(), 30);
    for (k, x) in r.solution.x.iter().enumerate() {
        assert!((x[0] - (1.0 - h).powi(k as i32)).abs() < 1e-14);
        assert_eq!(r.solution.t[k], k as f64 * h);
    }
}

// ---------------------------------------------------------------------------------
// signal
// ---------------------------------------------------------------------------------

#[test]
fn square_matches_matlab_definition() {
    // MATLAB: +1 where mod(x, 2π) < π, else −1.
    let matlab = |x: f64| {
        if x.rem_euclid(2.0 * PI) < PI {
            1.0
        } else {
            -1.0
        }
    };
    let mut rng = Rng::new(99);
    for _ in 0..2000 {
        let x = rng.uniform(-50.0, 50.0);
        assert_eq!(signal::square(x), matlab(x), "x = {x}");
    }
    assert_eq!(signal::square(0.0), 1.0);
    assert_eq!(signal::square(PI / 2.0), 1.0);
    assert_eq!(signal::square(PI), -1.0);
    assert_eq!(signal::square(1.5 * PI), -1.0);
    assert_eq!(signal::square(2.0 * PI), 1.0);
    assert_eq!(signal::square(-0.1), -1.0);
    assert_eq!(signal::square(-PI), -1.0); // mod(−π, 2π) = π
    assert!(signal::square(f64::NAN).is_nan());
}

#[test]
fn square_switching_times_paper() {
    let ts = signal::square_switching_times(2.0, 0.0, 20.0);
    // multiples of π/2 in [0, 20]: k = 0..=12
    assert_eq!(ts.len(), 13);
    for (k, &t) in ts.iter().enumerate() {
        assert!((t - k as f64 * PI / 2.0).abs() <= 1e-15 * t.max(1.0));
        // At the switch: value of the half period that starts there.
        let expect = if k % 2 == 0 { 1.0 } else { -1.0 };
        assert_eq!(signal::square(2.0 * t), expect, "k = {k}");
        assert_eq!(
            signal::paper_gas_force(t),
            if k % 2 == 0 { 0.056 } else { 0.0 }
        );
        // Just inside the previous half period the other value.
        if k > 0 {
            assert_eq!(signal::square(2.0 * (t - 1e-9)), -expect);
        }
    }
    // Endpoints included, open range excluded correctly, negative ω, empty cases.
    assert_eq!(signal::square_switching_times(2.0, PI / 2.0, PI).len(), 2);
    assert_eq!(signal::square_switching_times(2.0, 0.1, 1.5).len(), 0);
    assert_eq!(
        signal::square_switching_times(-2.0, 0.0, 3.2),
        signal::square_switching_times(2.0, 0.0, 3.2)
    );
    assert_eq!(signal::square_switching_times(2.0, -1.6, 0.0).len(), 2);
    assert!(signal::square_switching_times(0.0, 0.0, 1.0).is_empty());
    assert!(signal::square_switching_times(2.0, 1.0, 0.0).is_empty());
    // Segment helper: both segment ends see the segment's value.
    assert_eq!(signal::square_on_segment(2.0, PI / 2.0, PI), -1.0);
    assert_eq!(signal::paper_gas_force_on_segment(0.0, PI / 2.0), 0.056);
}
