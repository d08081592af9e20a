//! `cargo bench -p lagrangen-generated`: ns per call of the generated `rhs`,
//! `jacobian_x` and `rhs_and_jacobians` of every model through the
//! `Mechanism` trait, the slider-crank `rhs` through the trait against the
//! free function, and the generated
//! slider-crank `rhs` against a hand-written one measured in the same run.
//!
//! A small self-contained harness (std only, `harness = false`): each
//! function runs over 1024 fixed pseudo-random states per sample; 25
//! samples; min / median / max of ns per call are printed.
//!
//! The three slider-crank functions are compared by turns: each sample
//! times all three back to back, in an order that rotates from sample to
//! sample, and each is called through a `black_box`ed function pointer, so
//! that every one is an out-of-line call, as a simulator makes it. A closure
//! timed in its own loop would let the compiler inline the bench crate's own
//! `hand_rhs` into the loop and hoist its parameter-only terms (l2², the
//! rod's inertia) out of it, which the generated crate's function, compiled
//! in another crate, cannot get; the loop, not the function, would be
//! timed. The ratios printed are medians of the per-sample ratios.

use std::hint::black_box;
use std::time::Instant;

use lagrangen_generated as g;
use lagrangen_generated::Mechanism;


/// The slider-crank right-hand side written by hand from the geometry
/// (M, ½M'θ̇², gravity, damping, virtual work of f_g), as an engineer would.
fn hand_rhs(x: &[f64; 2], u: &[f64; 2], p: &g::slider_crank::Params) -> [f64; 2] {
    let (th, w) = (x[0], x[1]);
    let (s, c) = th.sin_cos();
    let (l2, l3) = (p.l2, p.l3);
    let l22 = l2 * l2;
    let beta = l3 * l3 - l22 * s * s;
    let r = beta.sqrt();
    let ir = 1.0 / r;
    let r1 = -l22 * s * c * ir; // dr/dθ
    let r2 = -l22 * (c * c - s * s) * ir - l22 * l22 * s * s * c * c * ir * ir * ir; // d²r/dθ²
    let dx4 = -l2 * s + r1;
    let ddx4 = -l2 * c + r2;
    let dx3 = -l2 * s + 0.5 * r1;
    let ddx3 = -l2 * c + 0.5 * r2;
    let dy3 = 0.5 * l2 * c;
    let ddy3 = -0.5 * l2 * s;
    let dphi = -l2 * c * ir;
    let ddphi = l2 * s * ir - l22 * l2 * s * c * c * ir * ir * ir;
    let j3 = p.m3 * l3 * l3 / 12.0;
    let m = 0.5 * p.m2 * l22 + p.m3 * (dx3 * dx3 + dy3 * dy3) + j3 * dphi * dphi + p.m4 * dx4 * dx4;
    let dm = 2.0 * p.m3 * (dx3 * ddx3 + dy3 * ddy3) + 2.0 * j3 * dphi * ddphi + 2.0 * p.m4 * dx4 * ddx4;
    let h = 0.5 * dm * w * w + 0.5 * p.m3 * p.g * l2 * c + p.b * w;
    let q = u[0] - u[1] * dx4;
    [w, (q - h) / m]
}

/// The project's seeded generator, uniform in [0, 1).
struct Lcg(lagrangen_runtime::rng::SplitMix64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0.next_f64()
    }
}

const STATES: usize = 1024;
const SAMPLES: usize = 25;

/// (min, median, max) ns per call of `f` over `xs`.
fn measure<X, R>(xs: &[X], mut f: impl FnMut(&X) -> R) -> (f64, f64, f64) {
    // Warm up and pick an iteration count of about 2 ms per sample.
    let mut reps = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..reps {
            for x in xs {
                black_box(f(black_box(x)));
            }
        }
        if t.elapsed().as_secs_f64() > 2e-3 || reps > 1 << 20 {
            break;
        }
        reps *= 2;
    }
    let mut ns: Vec<f64> = (0..SAMPLES)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                for x in xs {
                    black_box(f(black_box(x)));
                }
            }
            t.elapsed().as_secs_f64() * 1e9 / (reps * xs.len()) as f64
        })
        .collect();
    ns.sort_by(f64::total_cmp);
    (ns[0], ns[SAMPLES / 2], ns[SAMPLES - 1])
}

type SliderState = ([f64; 2], [f64; 2]);

/// One slider-crank `rhs` under test, as the out-of-line call a simulator
/// makes: state and inputs in, the second state derivative (rad/s²) out.
type SliderFn = fn(&SliderState, &g::slider_crank::Params) -> f64;

#[inline(never)]
fn call_hand(s: &SliderState, p: &g::slider_crank::Params) -> f64 {
    hand_rhs(&s.0, &s.1, p)[1]
}

#[inline(never)]
fn call_generated(s: &SliderState, p: &g::slider_crank::Params) -> f64 {
    g::slider_crank::rhs(&s.0, &s.1, p)[1]
}

#[inline(never)]
fn call_trait(s: &SliderState, p: &g::slider_crank::Params) -> f64 {
    let mut f = [0.0; 2];
    g::slider_crank::Model.rhs(&s.0, &s.1, p, &mut f);
    f[1]
}

/// ns per call of `f` over `xs`, `reps` times, `f` called through a
/// pointer the optimizer cannot see through.
fn time_calls(xs: &[SliderState], p: &g::slider_crank::Params, f: SliderFn, reps: usize) -> f64 {
    let f = black_box(f);
    let t = Instant::now();
    for _ in 0..reps {
        for x in xs {
            black_box(f(black_box(x), black_box(p)));
        }
    }
    t.elapsed().as_secs_f64() * 1e9 / (reps * xs.len()) as f64
}

fn min_med_max(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2], v[v.len() - 1])
}

/// The hand-written, generated and trait slider-crank `rhs`, sampled by
/// turns (the order rotates each sample): their (min, median, max) ns per
/// call, and the per-sample ratios generated / hand-written and trait /
/// generated.
fn slider_by_turns(xs: &[SliderState], p: &g::slider_crank::Params) -> [(f64, f64, f64); 5] {
    let fns: [SliderFn; 3] = [call_hand, call_generated, call_trait];
    // About 2 ms per function and sample, calibrated on the slowest.
    let mut reps = 1usize;
    while fns.iter().map(|&f| time_calls(xs, p, f, reps)).fold(0.0, f64::max) * (reps * xs.len()) as f64 <= 2e6
        && reps <= 1 << 20
    {
        reps *= 2;
    }
    let mut ns = [Vec::new(), Vec::new(), Vec::new()];
    for s in 0..SAMPLES {
        for k in 0..3 {
            let i = (s + k) % 3;
            ns[i].push(time_calls(xs, p, fns[i], reps));
        }
    }
    let ratio = |a: usize, b: usize| ns[a].iter().zip(&ns[b]).map(|(x, y)| x / y).collect::<Vec<_>>();
    let (r_hand, r_trait) = (ratio(1, 0), ratio(2, 1));
    let [h, g_, t] = ns;
    [min_med_max(h), min_med_max(g_), min_med_max(t), min_med_max(r_hand), min_med_max(r_trait)]
}

fn row(name: &str, (lo, med, hi): (f64, f64, f64)) {
    println!("| {name:<40} | {lo:>9.1} | {med:>9.1} | {hi:>9.1} |");
}

/// ns per call of one model's dynamics through the `Mechanism` trait
/// (slices, as any simulator generic over the trait calls them).
fn bench_model<M: Mechanism>(m: M) {
    let p = m.default_params();
    let (nq, nx, nu) = (m.nq(), m.nx(), m.nu());
    let mut rng = Lcg(lagrangen_runtime::rng::SplitMix64::new(1));
    let xs: Vec<(Vec<f64>, Vec<f64>)> = (0..STATES)
        .map(|_| {
            let x = (0..nx).map(|i| if i < nq { -3.0 + 6.0 * rng.next() } else { -2.0 + 4.0 * rng.next() }).collect();
            let u = (0..nu).map(|_| rng.next()).collect();
            (x, u)
        })
        .collect();
    let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
    let name = m.name().to_string();
    row(&format!("{name}::rhs"), measure(&xs, |(x, u)| { m.rhs(x, u, &p, &mut f); f[nx - 1] }));
    row(&format!("{name}::jacobian_x"), measure(&xs, |(x, u)| { m.jacobian_x(x, u, &p, &mut jx); jx[nx * nx - 1] }));
    row(&format!("{name}::rhs_and_jacobians"), measure(&xs, |(x, u)| { m.rhs_and_jacobians(x, u, &p, &mut f, &mut jx, &mut ju); f[nx - 1] }));
}

fn main() {
    // `cargo test` runs benches in test mode with --bench absent; do nothing then.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    println!("| function                                 |  min ns   | median ns |  max ns   |");
    println!("|------------------------------------------|-----------|-----------|-----------|");
    let p = g::slider_crank::Params::default();
    let mut rng = Lcg(lagrangen_runtime::rng::SplitMix64::new(7));
    let xs: Vec<([f64; 2], [f64; 2])> =
        (0..STATES).map(|_| ([-3.0 + 6.0 * rng.next(), -20.0 + 40.0 * rng.next()], [rng.next(), rng.next()])).collect();
    // Same answer first: the comparison is only meaningful if both agree.
    for (x, u) in &xs {
        let (a, b) = (g::slider_crank::rhs(x, u, &p), hand_rhs(x, u, &p));
        assert!((a[1] - b[1]).abs() <= 1e-9 * a[1].abs().max(1.0), "hand-written rhs disagrees: {a:?} vs {b:?}");
    }
    let [hand, gen_, via_trait, r_hand, r_trait] = slider_by_turns(&xs, &p);
    row("slider_crank rhs, hand-written", hand);
    row("slider_crank rhs, generated", gen_);
    row("slider_crank rhs, via Mechanism", via_trait);
    // For reference only: the hand-written function inlined into its own
    // timing loop, with its parameter-only terms hoisted out of the loop.
    let inlined = measure(&xs, |(x, u)| hand_rhs(x, u, &p)[1]);
    row("slider_crank rhs, hand-written, inlined", inlined);
    bench_model(g::slider_crank::Model);
    bench_model(g::prbm::Model);
    bench_model(g::double_pendulum::Model);
    bench_model(g::triple_pendulum::Model);
    bench_model(g::pendulum_cart_6::Model);
    println!();
    println!(
        "ratio generated/hand-written slider_crank rhs (median of {SAMPLES} per-sample ratios, by turns): {:.3} (min {:.3}, max {:.3})",
        r_hand.1, r_hand.0, r_hand.2
    );
    println!(
        "ratio via Mechanism/free function slider_crank rhs (median of {SAMPLES} per-sample ratios, by turns): {:.3} (min {:.3}, max {:.3})",
        r_trait.1, r_trait.0, r_trait.2
    );
    println!(
        "for reference: generated (out of line) / hand-written inlined into the timing loop (medians, consecutive samples): {:.3}",
        gen_.1 / inlined.1
    );
}
