//! Closed kinematic chains (`[[constraint]]`, models/closed/) on the
//! run-time model, against independent ground truth:
//! - `slider_crank_closed` (θ and the rod angle φ, the loop closure as a
//!   constraint) against the hand-eliminated `slider_crank`: the same θ(t);
//! - its multiplier and accelerations against Newton's laws on the crank,
//!   the rod and the piston, by hand formulas, at random states;
//! - `four_bar` against a formulation in the crank angle alone, the coupler
//!   and rocker angles in closed form by loop closure and differentiated
//!   numerically; its energy with no damping and no input; its residuals.

// The hand formulas index as the equations do (q[i], inertia[i]).
#![allow(clippy::needless_range_loop)]

use std::path::Path;

use lagrangen_derive::{Model, derive};
use lagrangen_interp::{Mechanism, Parameters, RuntimeModel};
use lagrangen_numerics::ode::{AdaptiveOptions, dop853};
use lagrangen_runtime::rng::SplitMix64 as Rng;

fn model(path: &str) -> RuntimeModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(path);
    RuntimeModel::new(&derive(&Model::load(&path).unwrap()).unwrap()).unwrap()
}

const RTOL: f64 = 1e-12;
const ATOL: f64 = 1e-14;

/// The largest |φ| and |J·q̇| at `x`.
fn residual<M: Mechanism>(m: &M, x: &[f64], p: &M::Params) -> f64 {
    let mut r = vec![0.0; 2 * m.constraint_count()];
    m.constraint_residuals(x, p, &mut r);
    r.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// x at `samples` equally spaced times on [0, t_end] under constant inputs
/// `u`, by DOP853 from one sample to the next, each sample projected onto
/// the constraint manifold; and the largest residual before projection.
fn run<M: Mechanism>(m: &M, p: &M::Params, x0: &[f64], u: &[f64], t_end: f64, samples: usize) -> (Vec<Vec<f64>>, f64) {
    let mut x = x0.to_vec();
    assert!(m.project(&mut x, p), "the initial state cannot be projected");
    let mut out = vec![x.clone()];
    let mut worst: f64 = 0.0;
    let opts = AdaptiveOptions::default().tolerances(RTOL, ATOL);
    for k in 1..samples {
        let (t0, t1) = (t_end * (k - 1) as f64 / (samples - 1) as f64, t_end * k as f64 / (samples - 1) as f64);
        let sol = dop853(|_, x, f| m.rhs(x, u, p, f), t0, &x, t1, &opts).unwrap();
        x = sol.last().unwrap().1.to_vec();
        worst = worst.max(residual(m, &x, p));
        assert!(m.project(&mut x, p));
        out.push(x.clone());
    }
    (out, worst)
}

#[test]
fn the_closed_slider_crank_gives_the_theta_of_the_eliminated_one() {
    let (open, closed) = (model("slider_crank.toml"), model("closed/slider_crank_closed.toml"));
    assert_eq!((closed.nq(), closed.constraint_count(), closed.dof()), (2, 1, 1));
    assert!(closed.is_dependent(1) && !closed.is_dependent(0));
    assert_eq!(closed.constraint(0).unwrap().unit, "N");
    let (mut po, mut pc) = (open.default_params(), closed.default_params());
    // A constant torque spins the crank up through many turns, against ten
    // times the file's damping (a steady speed near 15 rad/s).
    po.set("b", 0.01).unwrap();
    pc.set("b", 0.01).unwrap();
    let u = [0.15, 0.0];
    let (a, _) = run(&open, &po, &[1.0, 0.3], &u, 10.0, 201);
    let (b, worst) = run(&closed, &pc, &[1.0, 0.0, 0.3, 0.0], &u, 10.0, 201);
    let mut err: f64 = 0.0;
    for (xa, xb) in a.iter().zip(&b) {
        err = err.max((xa[0] - xb[0]).abs());
        // The rod angle is the hand-eliminated file's −asin(l2 sin θ / l3).
        let phi = -(0.04 * xb[0].sin() / 0.2).asin();
        assert!((xb[1] - phi).abs() < 1e-12, "φ = {} against {phi}", xb[1]);
    }
    let turns = a.last().unwrap()[0] / std::f64::consts::TAU;
    eprintln!("slider crank: max |θ_closed − θ_eliminated| = {err:.3e} rad over {turns:.1} turns; largest residual before projection {worst:.3e}");
    assert!(turns > 5.0, "the crank turned only {turns} times");
    assert!(err <= 1e-8, "θ differs by {err} rad");
    assert!(worst <= 1e-10, "the constraint residual reached {worst}");
}

/// cross(r, F) in the plane, N·m.
fn cross(r: [f64; 2], f: [f64; 2]) -> f64 {
    r[0] * f[1] - r[1] * f[0]
}

#[test]
fn the_slider_crank_multiplier_satisfies_newtons_laws_on_each_body() {
    let m = model("closed/slider_crank_closed.toml");
    let p = m.default_params();
    let g = |n: &str| p.get(n).unwrap();
    let (m2, m3, m4, l2, l3, grav, b) = (g("m2"), g("m3"), g("m4"), g("l2"), g("l3"), g("g"), g("b"));
    let (j2, j3) = (m2 * l2 * l2 / 2.0, m3 * l3 * l3 / 12.0);
    let mut rng = Rng::new(34);
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let th = rng.uniform(-3.1, 3.1);
        let mut x = vec![th, 0.0, rng.uniform(-30.0, 30.0), 0.0];
        assert!(m.project(&mut x, &p));
        let u = [rng.uniform(-1.0, 1.0), rng.uniform(-50.0, 50.0)];
        let (mut f, mut lam) = (vec![0.0; 4], vec![0.0; 1]);
        m.rhs(&x, &u, &p, &mut f);
        m.constraint_forces(&x, &u, &p, &mut lam);
        let (th, ph, wt, wp, at, ap) = (x[0], x[1], x[2], x[3], f[2], f[3]);
        // Points and accelerations by hand: the crank pin A, the rod's CG G, the piston pin B.
        let pa = [l2 * th.cos(), l2 * th.sin()];
        let aa = [-l2 * (th.sin() * at + th.cos() * wt * wt), l2 * (th.cos() * at - th.sin() * wt * wt)];
        let rel = |d: f64| [d * ph.cos(), d * ph.sin()];
        let rel_acc = |d: f64| [-d * (ph.sin() * ap + ph.cos() * wp * wp), d * (ph.cos() * ap - ph.sin() * wp * wp)];
        let (pg, ag) = ([pa[0] + rel(l3 / 2.0)[0], pa[1] + rel(l3 / 2.0)[1]], [aa[0] + rel_acc(l3 / 2.0)[0], aa[1] + rel_acc(l3 / 2.0)[1]]);
        let (pb, ab) = ([pa[0] + rel(l3)[0], pa[1] + rel(l3)[1]], [aa[0] + rel_acc(l3)[0], aa[1] + rel_acc(l3)[1]]);
        assert!(pb[1].abs() < 1e-12 && ab[1].abs() < 1e-9 * (1.0 + wt * wt), "the piston pin leaves the axis");
        // The piston: m4·ẍ_B = −F_Bx − f_g along the axis; the wall's force
        // on the pin is −λ along y, and the pin passes it to the rod.
        let fb = [-m4 * ab[0] - u[1], -lam[0]];
        // The rod: m3·a_G = F_A + F_B + m3·g, which gives the crank pin's force F_A.
        let fa = [m3 * ag[0] - fb[0], m3 * ag[1] + m3 * grav - fb[1]];
        // Its rotation about G, and the crank's about its pivot (−F_A acts on the crank).
        let rod = j3 * ap - cross([pa[0] - pg[0], pa[1] - pg[1]], fa) - cross([pb[0] - pg[0], pb[1] - pg[1]], fb);
        let crank = j2 * at - (u[0] - b * wt + cross(pa, [-fa[0], -fa[1]]));
        let scale = fa[0].abs().max(fa[1].abs()).max(fb[0].abs()).max(fb[1].abs()) * l3 + u[0].abs() + 1e-3;
        worst = worst.max(rod.abs().max(crank.abs()) / scale);
    }
    eprintln!("slider crank: Newton's laws hold to {worst:.3e} (relative to the moments of the joint forces)");
    assert!(worst < 1e-10, "Newton's laws are off by {worst}");
}

/// The four-bar in its crank angle alone: the coupler and rocker angles by
/// loop closure (the assembly with the rocker above the ground link), M(θ2)
/// and V(θ2) from the bodies' positions, whose derivatives in θ2 are
/// seven-point differences.
struct FourBarByHand {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    m: [f64; 3],
    g: f64,
    bd: f64,
}

impl FourBarByHand {
    /// The bodies' CG positions and angles: [x, y, angle] of crank, coupler, rocker.
    fn bodies(&self, t2: f64) -> [[f64; 3]; 3] {
        let (a, b, c, d) = (self.a, self.b, self.c, self.d);
        let pa = [a * t2.cos(), a * t2.sin()];
        let (ex, ey) = (d - pa[0], -pa[1]);
        let e = ex.hypot(ey);
        let t3 = ey.atan2(ex) + ((b * b + e * e - c * c) / (2.0 * b * e)).acos();
        let pb = [pa[0] + b * t3.cos(), pa[1] + b * t3.sin()];
        let t4 = pb[1].atan2(pb[0] - d);
        [[pa[0] / 2.0, pa[1] / 2.0, t2], [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0, t3], [(d + pb[0]) / 2.0, pb[1] / 2.0, t4]]
    }

    /// The step of the differences, rad.
    const H: f64 = 1e-2;

    /// Seven-point central first difference (error O(h⁶)).
    fn d1(f: impl Fn(f64) -> f64, t: f64) -> f64 {
        let h = Self::H;
        let v = |k: f64| f(t + k * h);
        (-v(-3.0) + 9.0 * v(-2.0) - 45.0 * v(-1.0) + 45.0 * v(1.0) - 9.0 * v(2.0) + v(3.0)) / (60.0 * h)
    }

    /// Seven-point central second difference (error O(h⁶)).
    fn d2(f: impl Fn(f64) -> f64, t: f64) -> f64 {
        let h = Self::H;
        let v = |k: f64| f(t + k * h);
        (2.0 * v(-3.0) - 27.0 * v(-2.0) + 270.0 * v(-1.0) - 490.0 * v(0.0) + 270.0 * v(1.0) - 27.0 * v(2.0) + 2.0 * v(3.0)) / (180.0 * h * h)
    }

    /// M(θ2) and dM/dθ2 = 2 Σ m (r'·r'' + k² φ'φ''), kg·m².
    fn mass(&self, t2: f64) -> (f64, f64) {
        let inertia = [self.a * self.a / 12.0, self.b * self.b / 12.0, self.c * self.c / 12.0];
        let (mut m, mut dm) = (0.0, 0.0);
        for i in 0..3 {
            let d: Vec<f64> = (0..3).map(|k| Self::d1(|t| self.bodies(t)[i][k], t2)).collect();
            let dd: Vec<f64> = (0..3).map(|k| Self::d2(|t| self.bodies(t)[i][k], t2)).collect();
            m += self.m[i] * (d[0] * d[0] + d[1] * d[1] + inertia[i] * d[2] * d[2]);
            dm += 2.0 * self.m[i] * (d[0] * dd[0] + d[1] * dd[1] + inertia[i] * d[2] * dd[2]);
        }
        (m, dm)
    }

    fn potential(&self, t2: f64) -> f64 {
        let p = self.bodies(t2);
        (0..3).map(|i| self.m[i] * self.g * p[i][1]).sum()
    }

    /// [θ̇2, θ̈2] from M θ̈ + ½ M' θ̇² + V' = τ − b θ̇.
    fn rhs(&self, x: &[f64], tau: f64, f: &mut [f64]) {
        let (t, w) = (x[0], x[1]);
        let (m, dm) = self.mass(t);
        let dv = Self::d1(|s| self.potential(s), t);
        f[0] = w;
        f[1] = (tau - self.bd * w - 0.5 * dm * w * w - dv) / m;
    }
}

#[test]
fn the_four_bar_agrees_with_its_crank_angle_formulation_and_conserves_energy() {
    let fb = model("closed/four_bar.toml");
    assert_eq!((fb.nq(), fb.constraint_count(), fb.dof()), (3, 2, 1));
    let mut p = fb.default_params();
    p.set("bd", 0.05).unwrap();
    let g = |p: &lagrangen_interp::RuntimeParams, n: &str| p.get(n).unwrap();
    let hand = FourBarByHand {
        a: g(&p, "a"),
        b: g(&p, "b"),
        c: g(&p, "c"),
        d: g(&p, "d"),
        m: [g(&p, "ma"), g(&p, "mb"), g(&p, "mc")],
        g: g(&p, "g"),
        bd: g(&p, "bd"),
    };
    // Driven and damped: the crank turns, the rocker rocks.
    let tau = 1.0;
    let (xs, worst) = run(&fb, &p, &[0.3, 0.8, 1.4, 2.0, 0.0, 0.0], &[tau], 10.0, 201);
    let opts = AdaptiveOptions::default().tolerances(RTOL, ATOL).grid((0..201).map(|k| 10.0 * k as f64 / 200.0).collect());
    let reference = dop853(|_, x, f| hand.rhs(x, tau, f), 0.0, &[0.3, 2.0], 10.0, &opts).unwrap();
    let mut err: f64 = 0.0;
    for (x, r) in xs.iter().zip(&reference.x) {
        err = err.max((x[0] - r[0]).abs());
        let by_hand = hand.bodies(x[0]);
        assert!((x[1] - by_hand[1][2]).abs() < 1e-9 && (x[2] - by_hand[2][2]).abs() < 1e-9, "another assembly: {x:?}");
    }
    let turns = xs.last().unwrap()[0] / std::f64::consts::TAU;
    eprintln!("four-bar: max |θ2 − θ2_by_hand| = {err:.3e} rad over {turns:.1} turns; largest residual before projection {worst:.3e}");
    assert!(turns > 3.0, "the crank turned only {turns} times");
    assert!(err <= 1e-8, "θ2 differs by {err} rad");
    assert!(worst <= 1e-10, "the constraint residual reached {worst}");
    // Free and undamped: the energy stays.
    p.set("bd", 0.0).unwrap();
    let (xs, worst) = run(&fb, &p, &[0.3, 0.8, 1.4, 6.0, 0.0, 0.0], &[0.0], 10.0, 201);
    let e: Vec<f64> = xs.iter().map(|x| fb.energy(x, &p)).collect();
    let drift = e.iter().fold(0.0f64, |m, v| m.max((v - e[0]).abs())) / e[0].abs();
    eprintln!("four-bar: relative energy drift {drift:.3e} over 10 s (E = {:.6} J); largest residual before projection {worst:.3e}", e[0]);
    assert!(drift <= 1e-8, "energy drift {drift}");
    assert!(worst <= 1e-10, "the constraint residual reached {worst}");
}

#[test]
fn a_closed_chain_survives_the_run_time_model_file_bit_for_bit() {
    let m = model("closed/four_bar.toml");
    let back = RuntimeModel::from_json(&m.to_json()).unwrap();
    let (p, q) = (m.default_params(), back.default_params());
    assert_eq!((back.constraint_count(), back.is_dependent(1), back.is_dependent(0)), (2, true, false));
    assert_eq!(back.constraint(1).unwrap().name, "loop_y");
    let mut x = vec![0.0, 0.0, 0.0, 3.0, 0.0, 0.0];
    assert!(back.close_from_starts(&mut x, &q));
    let (mut f, mut g, mut la, mut lb) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 2], vec![0.0; 2]);
    m.rhs(&x, &[0.5], &p, &mut f);
    back.rhs(&x, &[0.5], &q, &mut g);
    m.constraint_forces(&x, &[0.5], &p, &mut la);
    back.constraint_forces(&x, &[0.5], &q, &mut lb);
    assert_eq!((f, la), (g, lb));
}
