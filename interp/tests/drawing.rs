//! The mechanism's drawing (`[[drawing]]`, `Mechanism::drawing`) against
//! hand-written kinematics, and the run-time model's drawing against the
//! generated code's and against its own model file read back.
//!
//! The hand formulas are written here from the geometry of each mechanism,
//! not taken from the model files: for the slider-crank the crank pin at
//! l2·(cos θ, sin θ) and the piston at l2·cos θ + √(l3² − l2²·sin² θ) on the
//! axis; for the pendulums each joint at the previous one plus
//! lᵢ·(sin θᵢ, −cos θᵢ).

use std::path::Path;

use lagrangen_derive::{Model, derive};
use lagrangen_interp::{Mechanism, RuntimeModel, Shape, ShapeKind};
use lagrangen_runtime::rng::SplitMix64 as Rng;

fn runtime(file: &str) -> RuntimeModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(file);
    RuntimeModel::new(&derive(&Model::load(&path).unwrap()).unwrap()).unwrap()
}

fn shapes<M: Mechanism>(m: &M) -> Vec<Shape<'_>> {
    (0..m.shape_count()).map(|i| m.shape(i).unwrap()).collect()
}

fn drawn<M: Mechanism>(m: &M, q: &[f64], p: &M::Params) -> Vec<[f64; 2]> {
    let mut out = vec![0.0; 2 * m.drawing_len()];
    m.drawing(q, p, &mut out);
    out.chunks(2).map(|c| [c[0], c[1]]).collect()
}

#[track_caller]
fn near(a: [f64; 2], b: [f64; 2], what: &str) {
    let e = (a[0] - b[0]).abs().max((a[1] - b[1]).abs());
    assert!(e <= 1e-14, "{what}: drawn {a:?}, by hand {b:?}");
}

#[test]
fn the_slider_crank_is_drawn_where_its_kinematics_put_it() {
    let m = lagrangen_generated::slider_crank::Model;
    let p = m.default_params();
    let (l2, l3) = (p.get("l2").unwrap(), p.get("l3").unwrap());
    let kinds: Vec<(ShapeKind, &str, usize)> = shapes(&m).iter().map(|s| (s.kind, s.label, s.points)).collect();
    assert_eq!(
        kinds,
        [(ShapeKind::Segment, "cylinder axis", 2), (ShapeKind::Segment, "crank", 2), (ShapeKind::Segment, "rod", 2), (ShapeKind::Point, "piston", 1)]
    );
    let piston_x = m.index_of(lagrangen_runtime::Kind::Output, "piston_x").unwrap();
    let mut rng = Rng::new(41);
    for _ in 0..500 {
        let th = rng.uniform(-7.0, 7.0);
        let pts = drawn(&m, &[th], &p);
        let pin = [l2 * th.cos(), l2 * th.sin()];
        let piston = [l2 * th.cos() + (l3 * l3 - l2 * l2 * th.sin().powi(2)).sqrt(), 0.0];
        near(pts[0], [l3 - l2, 0.0], "axis start");
        near(pts[1], [l3 + l2, 0.0], "axis end");
        near(pts[2], [0.0, 0.0], "crank pivot");
        near(pts[3], pin, "crank pin");
        near(pts[4], pin, "rod at the pin");
        near(pts[5], piston, "rod at the piston");
        near(pts[6], piston, "piston");
        // The rod keeps its length, and the piston is the model's output.
        let rod = (pts[5][0] - pts[4][0]).hypot(pts[5][1] - pts[4][1]);
        assert!((rod - l3).abs() < 1e-14, "rod length {rod} at θ = {th}");
        let out = m.output(piston_x, &[th, 0.0], &p).unwrap();
        assert!((out - pts[6][0]).abs() < 1e-15, "piston_x {out} but drawn at {}", pts[6][0]);
    }
}

/// The joints of a chain of rods hanging from `origin`, angles from the
/// downward vertical.
fn chain(origin: [f64; 2], lengths: &[f64], angles: &[f64]) -> Vec<[f64; 2]> {
    let mut at = origin;
    let mut out = vec![at];
    for (l, th) in lengths.iter().zip(angles) {
        at = [at[0] + l * th.sin(), at[1] - l * th.cos()];
        out.push(at);
    }
    out
}

#[test]
fn the_pendulums_are_drawn_joint_by_joint() {
    let mut rng = Rng::new(42);
    let dp = lagrangen_generated::double_pendulum::Model;
    let p = dp.default_params();
    let (l1, l2) = (p.get("l1").unwrap(), p.get("l2").unwrap());
    let tip_x = dp.index_of(lagrangen_runtime::Kind::Output, "tip_x").unwrap();
    for _ in 0..300 {
        let q = [rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)];
        let pts = drawn(&dp, &q, &p);
        let hand = chain([0.0, 0.0], &[l1, l2], &q);
        assert_eq!(pts.len(), 3);
        for (k, (a, b)) in pts.iter().zip(&hand).enumerate() {
            near(*a, *b, &format!("double pendulum joint {k}"));
        }
        assert!((dp.output(tip_x, &[q[0], q[1], 0.0, 0.0], &p).unwrap() - pts[2][0]).abs() < 1e-15);
    }
    // The 6-link pendulum on a cart: the rods from the cart, and the cart.
    let pc = lagrangen_generated::pendulum_cart_6::Model;
    let p = pc.default_params();
    let lengths: Vec<f64> = (1..=6).map(|i| p.get(&format!("l{i}")).unwrap()).collect();
    for _ in 0..100 {
        let q: Vec<f64> = (0..7).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let pts = drawn(&pc, &q, &p);
        let hand = chain([q[0], 0.0], &lengths, &q[1..]);
        assert_eq!(pts.len(), 8);
        for (k, b) in hand.iter().enumerate() {
            near(pts[k], *b, &format!("cart pendulum joint {k}"));
        }
        near(pts[7], [q[0], 0.0], "cart");
    }
}

/// Generated and run-time drawings: the same shapes, and points within
/// 1e-13 of each other (relative to the drawing's size) at random q.
fn agree<G: Mechanism>(g: G, file: &str) {
    let rt = runtime(file);
    assert_eq!(shapes(&rt), shapes(&g), "{file}: shapes");
    assert_eq!(rt.drawing_len(), g.drawing_len(), "{file}");
    assert!(g.drawing_len() > 0, "{file}: no drawing");
    let back = RuntimeModel::from_json(&rt.to_json()).unwrap();
    assert_eq!(shapes(&back), shapes(&g), "{file}: shapes read back");
    let (gp, rp, bp) = (g.default_params(), rt.default_params(), back.default_params());
    let mut rng = Rng::new(file.len() as u64);
    for _ in 0..200 {
        let q: Vec<f64> = (0..g.nq()).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let (a, b, c) = (drawn(&g, &q, &gp), drawn(&rt, &q, &rp), drawn(&back, &q, &bp));
        let scale = a.iter().flatten().fold(1e-300f64, |m, v| m.max(v.abs()));
        for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
            assert!((x - y).abs() <= 1e-13 * scale, "{file} at {q:?}: generated {x}, run-time {y}");
        }
        assert_eq!(b, c, "{file}: the model read back draws differently");
    }
}

#[test]
fn the_run_time_drawing_agrees_with_the_generated_one() {
    use lagrangen_generated as g;
    agree(g::slider_crank::Model, "slider_crank.toml");
    agree(g::prbm::Model, "prbm.toml");
    agree(g::double_pendulum::Model, "double_pendulum.toml");
    agree(g::triple_pendulum::Model, "triple_pendulum.toml");
    agree(g::pendulum_cart_6::Model, "pendulum_cart_6.toml");
    agree(g::pendulum_8::Model, "pendulum_8.toml");
    agree(g::hygiene::Model, "hygiene.toml");
}

#[test]
fn a_damaged_drawing_in_a_model_file_is_refused() {
    let text = runtime("slider_crank.toml").to_json();
    let damaged = text.replacen("[\"point\",\"piston\",1]", "[\"point\",\"piston\",2]", 1);
    assert_ne!(damaged, text, "the test's anchor is not in the file");
    let e = RuntimeModel::from_json(&damaged).unwrap_err().to_string();
    assert!(e.contains("shapes[3]") && e.contains("a point cannot have 2 points"), "{e}");
    let huge = text.replacen("[\"point\",\"piston\",1]", "[\"polyline\",\"piston\",18446744073709551615]", 1);
    let e = RuntimeModel::from_json(&huge).unwrap_err().to_string();
    assert!(e.contains("drawing"), "{e}");
}
