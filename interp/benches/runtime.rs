//! `cargo bench -p lagrangen-interp`: ns per `rhs` and `rhs_and_jacobians`
//! call of the run-time model against the generated code of the same
//! model, measured alternately in one run (the machines are shared and
//! noisy: the ratio is the figure, not the times). The target is at most
//! 3× the generated `rhs`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use lagrangen_interp::{Mechanism, RuntimeModel};

/// Median ns per call of `f` over `rounds` rounds of `calls` calls.
fn ns_per_call(calls: usize, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..calls {
        f();
    }
    t.elapsed().as_nanos() as f64 / calls as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn compare<G: Mechanism>(generated: G, file: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(file);
    let d = lagrangen_derive::derive(&lagrangen_derive::Model::load(&path).unwrap()).unwrap();
    let rt = RuntimeModel::new(&d).unwrap();
    let (n, nu) = (rt.nq(), rt.nu());
    let (gp, rp) = (generated.default_params(), rt.default_params());
    let x: Vec<f64> = (0..2 * n).map(|i| 0.1 + 0.07 * i as f64).collect();
    let u = vec![0.3; nu];
    let mut f = vec![0.0; 2 * n];
    let mut jx = vec![0.0; 4 * n * n];
    let mut ju = vec![0.0; 2 * n * nu];
    let calls = (2_000_000 / (n * n + 4)).max(10_000);
    let (mut rhs_g, mut rhs_r, mut all_g, mut all_r, mut ratio_rhs, mut ratio_all) = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for _ in 0..9 {
        let g = ns_per_call(calls, || generated.rhs(black_box(&x), black_box(&u), &gp, black_box(&mut f)));
        let r = ns_per_call(calls, || rt.rhs(black_box(&x), black_box(&u), &rp, black_box(&mut f)));
        let ga = ns_per_call(calls / 4, || generated.rhs_and_jacobians(black_box(&x), black_box(&u), &gp, &mut f, &mut jx, &mut ju));
        let ra = ns_per_call(calls / 4, || rt.rhs_and_jacobians(black_box(&x), black_box(&u), &rp, &mut f, &mut jx, &mut ju));
        ratio_rhs.push(r / g);
        ratio_all.push(ra / ga);
        rhs_g.push(g);
        rhs_r.push(r);
        all_g.push(ga);
        all_r.push(ra);
    }
    let ops = rt.operations();
    println!(
        "| {} | {} / {} | {:.1} | {:.1} | {:.2} | {:.0} | {:.0} | {:.2} |",
        d.model.name,
        ops[0],
        ops[1],
        median(rhs_g),
        median(rhs_r),
        median(ratio_rhs),
        median(all_g),
        median(all_r),
        median(ratio_all)
    );
}

fn main() {
    use lagrangen_generated as g;
    println!("| model | tape operations, rhs / all | rhs generated, ns | rhs run-time, ns | ratio | rhs+jacobians generated, ns | run-time, ns | ratio |");
    println!("|---|---|---|---|---|---|---|---|");
    compare(g::slider_crank::Model, "slider_crank.toml");
    compare(g::double_pendulum::Model, "double_pendulum.toml");
    compare(g::triple_pendulum::Model, "triple_pendulum.toml");
    compare(g::pendulum_cart_6::Model, "pendulum_cart_6.toml");
    compare(g::pendulum_8::Model, "pendulum_8.toml");
}
