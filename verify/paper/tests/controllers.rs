//! The controller comparison on Fig. 6's task (verify/paper/src/controllers.rs):
//! the feedforward reproduces the reference exactly on the nominal plant,
//! the schedule's gain at P is eq. 23's, and the laws' figures.

use std::f64::consts::PI;

use lagrangen_generated::slider_crank::Model;
use lagrangen_paper::controllers::{self, Law};
use lagrangen_runtime::Mechanism;

#[test]
fn feedforward_is_the_torque_that_moves_the_engine_along_the_reference() {
    // Ground truth by the forward dynamics: with τ_u = τ_ff(t) and no
    // feedback, the nominal model's q̈ at the reference state is q̈*(t).
    let m = Model;
    let p = m.default_params();
    for i in 0..50 {
        let t = 0.1 * i as f64;
        let r = lagrangen_paper::sim::reference(t);
        let mut f = [0.0; 2];
        m.rhs(&r, &[controllers::feedforward(&m, &p, t), 0.0], &p, &mut f);
        let want = -PI * (2.0 * t).sin();
        assert!((f[1] - want).abs() < 1e-9 * want.abs().max(1.0), "t = {t}: q̈ = {} vs {want}", f[1]);
    }
}

#[test]
fn the_schedule_at_p_is_the_papers_gain_and_varies_along_the_reference() {
    let m = Model;
    let p = m.default_params();
    let Law::Scheduled { thetas, gains } = controllers::schedule(&m, &p).unwrap() else { panic!("not a schedule") };
    let mid = thetas.len() / 2;
    assert!((thetas[mid] + PI / 2.0).abs() < 1e-12);
    // At P the static point is the equilibrium: eq. 23's K = [3121.7079, 3162.8480].
    assert_eq!(format!("{:.4}", gains[mid][0]), "3121.7079");
    assert_eq!(format!("{:.4}", gains[mid][1]), "3162.8480");
    assert!((gains[0][0] - gains[mid][0]).abs() > 1.0, "the gain changes along the reference: {gains:?}");
}

#[test]
fn feedforward_beats_the_papers_lqr_on_the_nominal_plant() {
    let m = Model;
    let p = m.default_params();
    let k = [3121.7079487863343, 3162.848037639422];
    let c = controllers::compare(&m, &p, k, 8, 7).unwrap();
    let paper = &c.entries[0];
    let ff = &c.entries[1];
    // The paper's LQR on Fig. 6's task: a steady peak error of about 5.7e-3 rad
    // (the measurement of the same run, 5.66e-3 rad).
    assert!((paper.nominal.steady_peak_e1 - 5.66e-3).abs() < 0.1e-3, "{:?}", paper.nominal);
    // On the nominal plant the feedforward cancels the reference's dynamics
    // exactly; what is left is the integration error.
    assert!(ff.nominal.steady_peak_e1 < paper.nominal.steady_peak_e1 / 10.0, "{:?} vs {:?}", ff.nominal, paper.nominal);
    for e in &c.entries {
        eprintln!("{}: {:?}; with F_g {:?}; better on {:.0} % of {} plants", e.law.name(), e.nominal, e.with_gas, 100.0 * e.monte_carlo_better_fraction, c.plants);
    }
}
