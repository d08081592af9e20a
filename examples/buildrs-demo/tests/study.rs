//! The demo's build-script model is a `lagrangen_runtime::Mechanism` like
//! any other: lagrangen-study simulates it, and it agrees with the
//! run-time model that lagrangen derives from the same file.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use lagrangen_buildrs_demo::slider_crank;
use lagrangen_interp::RuntimeModel;
use lagrangen_runtime::rng::SplitMix64;
use lagrangen_runtime::{Mechanism, Parameters};
use lagrangen_numerics::timefn::TimeFn;
use lagrangen_study::simulate::{Method, SimOptions, simulate};

fn runtime_model() -> RuntimeModel {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/slider_crank.toml");
    let d = lagrangen_derive::load_and_derive(&file).unwrap_or_else(|e| panic!("{e}"));
    RuntimeModel::new(&d).unwrap_or_else(|e| panic!("{e}"))
}

/// max |a − b| / max(1, |b|) over two equally long vectors.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f64::max)
}

#[test]
fn the_build_script_model_simulates_through_lagrangen_study_as_the_run_time_model_does() {
    let generated = slider_crank::Model;
    let runtime = runtime_model();
    let (pg, mut pr) = (generated.default_params(), runtime.default_params());
    // Away from Table 1, so that a parameter read from the wrong field shows.
    let mut pg = pg;
    for (name, v) in [("l2", 0.05), ("m3", 0.7)] {
        pg.set(name, v).unwrap();
        pr.set(name, v).unwrap();
    }
    pg.validate().unwrap();
    pr.validate().unwrap();

    // Pointwise, at random states and inputs: f and both Jacobians.
    let mut rng = SplitMix64::new(0xdec0);
    let (mut fg, mut fr) = ([0.0; 2], [0.0; 2]);
    let (mut jg, mut jr, mut ug, mut ur) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
    for _ in 0..200 {
        let x = [rng.uniform(-3.1, 3.1), rng.uniform(-20.0, 20.0)];
        let u = [rng.uniform(-1.0, 1.0), rng.uniform(-50.0, 50.0)];
        generated.rhs_and_jacobians(&x, &u, &pg, &mut fg, &mut jg, &mut ug);
        runtime.rhs_and_jacobians(&x, &u, &pr, &mut fr, &mut jr, &mut ur);
        assert!(rel(&fg, &fr) < 1e-12 && rel(&jg, &jr) < 1e-12 && rel(&ug, &ur) < 1e-12, "at {x:?}, {u:?}: {fg:?} vs {fr:?}");
    }

    // Fig. 4's engine, simulated by lagrangen-study on both.
    let inputs = [TimeFn::parse("0.02*sin(3*t)").unwrap(), TimeFn::parse("-39.6*square(2*t)").unwrap()];
    let opts = SimOptions { t_end: 2.0, method: Method::Radau, rtol: 1e-10, atol: 1e-12, samples: 201 };
    let x0 = [-FRAC_PI_2 + 0.2, 0.0];
    let a = simulate(&generated, &pg, &x0, &inputs, &opts).unwrap_or_else(|e| panic!("{e}"));
    let b = simulate(&runtime, &pr, &x0, &inputs, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(a.t, b.t);
    let worst = a.x.iter().zip(&b.x).map(|(x, y)| rel(x, y)).fold(0.0, f64::max);
    assert!(worst < 1e-12, "the two trajectories differ by {worst:e} (relative)");
    // It really moved: the square wave drives the crank round.
    let swing = a.x.iter().map(|x| (x[0] - x0[0]).abs()).fold(0.0, f64::max);
    assert!(swing > 0.5, "the crank moved only {swing} rad");
    let worst_energy = a.energy.iter().zip(&b.energy).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f64::max);
    assert!(worst_energy < 1e-12, "energies differ by {worst_energy:e}");
}
