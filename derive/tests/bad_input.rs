//! Every kind of bad input gets a clear error naming the file, the key and
//! the expression, never a panic.

use std::path::{Path, PathBuf};

use lagrangen_derive::{ErrorKind, Model, ModelError, derive};

fn base() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/slider_crank.toml")).unwrap()
}

fn file() -> PathBuf {
    PathBuf::from("bad/slider_crank_variant.toml")
}

/// Loads and derives a variant; returns the error.
fn fails(text: &str) -> ModelError {
    let r = Model::from_str(text, &file()).and_then(|m| derive(&m));
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.starts_with("bad/slider_crank_variant.toml"), "names the file: {shown}");
            e
        }
    }
}

fn replace(from: &str, to: &str) -> String {
    let b = base();
    assert!(b.contains(from), "fixture text `{from}` not in the model");
    b.replacen(from, to, 1)
}

#[test]
fn toml_syntax_error() {
    let e = fails(&replace("name = \"m3\"", "name = \"m3"));
    assert_eq!(e.kind, ErrorKind::Toml);
    assert!(e.message.contains("line"), "{e}");
}

#[test]
fn expression_parse_error() {
    let e = fails(&replace("inertia = \"m3*l3^2/12\"", "inertia = \"m3*(l3^2/12\""));
    assert_eq!(e.kind, ErrorKind::Parse);
    assert_eq!(e.key, "body[1].inertia");
    assert_eq!(e.expr.as_deref(), Some("m3*(l3^2/12"));
}

#[test]
fn unknown_symbol() {
    let e = fails(&replace("mass = \"m4\"", "mass = \"m5\""));
    assert_eq!(e.kind, ErrorKind::UnknownSymbol);
    assert_eq!(e.key, "body[2].mass");
    assert!(e.message.contains("`m5`"), "{e}");
}

#[test]
fn unknown_function() {
    let e = fails(&replace("angle = \"-asin(l2*sin(theta)/l3)\"", "angle = \"-arcsinh(l2*sin(theta)/l3)\""));
    assert_eq!(e.kind, ErrorKind::Parse);
    assert_eq!(e.key, "body[1].angle");
}

#[test]
fn duplicate_name() {
    let e = fails(&replace("name = \"m4\"", "name = \"m3\""));
    assert_eq!(e.kind, ErrorKind::DuplicateName);
    assert!(e.message.contains("already used"), "{e}");
}

#[test]
fn injected_identifier() {
    let e = fails(&replace("name = \"m2\"", "name = \"m2; std::process::exit(1)\""));
    assert_eq!(e.kind, ErrorKind::InvalidIdentifier);
    assert_eq!(e.key, "parameter[0].name");
    assert_eq!(e.expr.as_deref(), Some("m2; std::process::exit(1)"));
}

#[test]
fn keyword_identifier() {
    let e = fails(&replace("name = \"piston_x\"", "name = \"fn\""));
    assert_eq!(e.kind, ErrorKind::InvalidIdentifier);
    assert!(e.message.contains("Rust keyword"), "{e}");
}

#[test]
fn dimension_mismatch() {
    // A position that adds a length and an angle.
    let e = fails(&replace("position = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]", "position = [\"l2*cos(theta) + theta\", \"0\"]"));
    assert_eq!(e.kind, ErrorKind::Dimension);
    assert_eq!(e.key, "body[2].position[0]");
    assert!(e.message.contains("theta"), "{e}");
    // A mass with the unit of a length.
    let e = fails(&replace("mass = \"m4\"", "mass = \"l2\""));
    assert_eq!(e.kind, ErrorKind::Dimension);
    // An inconsistent spring: k·θ² with k in N (not N·m).
    let e = fails(&format!("{}\n[[potential]]\nname = \"spring\"\nexpr = \"m2*theta^2\"\n", base()));
    assert_eq!(e.kind, ErrorKind::Dimension);
    assert_eq!(e.key, "potential[0].expr");
}

#[test]
fn bad_unit_string() {
    let e = fails(&replace("unit = \"m/s^2\"", "unit = \"mm/s^2\""));
    assert_eq!(e.kind, ErrorKind::Dimension);
    assert!(e.message.contains("mm"), "{e}");
}

#[test]
fn no_coordinates() {
    let t = base().replace(
        "[[coordinate]]\nname = \"theta\"\nunit = \"rad\"\ndescription = \"crank angle from the cylinder axis (theta_2 in the paper)\"\n",
        "",
    );
    let e = fails(&t);
    assert_eq!(e.kind, ErrorKind::Structure);
    assert!(e.message.contains("no generalized coordinates"), "{e}");
}

#[test]
fn no_bodies() {
    let t = "name = \"empty\"\n[[coordinate]]\nname = \"q1\"\nunit = \"m\"\n";
    let e = fails(t);
    assert_eq!(e.kind, ErrorKind::Structure);
    assert!(e.message.contains("no bodies"), "{e}");
}

#[test]
fn equilibrium_that_is_not_one() {
    let e = fails(&replace("q = [\"-pi/2\"]", "q = [\"-pi/4\"]"));
    assert_eq!(e.kind, ErrorKind::NotAnEquilibrium);
    assert_eq!(e.key, "equilibrium[0].q");
    assert!(e.message.contains("not an equilibrium"), "{e}");
}

#[test]
fn singular_mass_matrix() {
    // A second coordinate that moves no mass.
    let t = base().replacen(
        "[[parameter]]",
        "[[coordinate]]\nname = \"phi\"\nunit = \"rad\"\n\n[[parameter]]",
        1,
    );
    let t = t.replace("q = [\"-pi/2\"]", "q = [\"-pi/2\", \"0\"]");
    let e = fails(&t);
    assert_eq!(e.kind, ErrorKind::MassMatrix);
    assert!(e.message.contains("singular or not positive definite"), "{e}");
}

/// Six sliders driven through a sine: each mass moves as l·sin(qᵢ), so M
/// is diagonal with entries m·l²·cos²qᵢ, singular at qᵢ = ±π/2 only. Random
/// points never hit that; the sweep of each coordinate must (its intervals
/// are a multiple of 12 at any size, so ±π/2 is a sample).
#[test]
fn singular_mass_matrix_at_a_quarter_turn_of_one_of_many_coordinates() {
    let n = 6;
    let mut t = String::from("name = \"sines\"\ndescription = \"six masses on sines\"\n");
    for i in 1..=n {
        t += &format!("[[coordinate]]\nname = \"q{i}\"\nunit = \"rad\"\n\n");
    }
    t += "[[parameter]]\nname = \"m\"\nvalue = 1.0\nunit = \"kg\"\n\n[[parameter]]\nname = \"l\"\nvalue = 0.5\nunit = \"m\"\n\n";
    for i in 1..=n {
        t += &format!("[[body]]\nname = \"b{i}\"\nmass = \"m\"\ninertia = \"0\"\nposition = [\"l*sin(q{i})\", \"0\"]\nangle = \"0\"\n\n");
    }
    assert!(lagrangen_derive::checks::sweep_intervals(n).is_multiple_of(12));
    let e = fails(&t);
    assert_eq!(e.kind, ErrorKind::MassMatrix, "{e}");
    assert!(e.message.contains("singular or not positive definite") && e.message.contains("1.570796"), "{e}");
}

#[test]
fn rod_shorter_than_crank() {
    // l2 ≥ l3: the requirement explains it.
    let e = fails(&replace("value = 0.2", "value = 0.03"));
    assert_eq!(e.kind, ErrorKind::Requirement);
    assert!(e.message.contains("cannot reach the cylinder axis"), "{e}");
    // Without the declared requirement the domain check still finds it, and
    // names the definition and the failing expression.
    let t = replace("value = 0.2", "value = 0.03");
    let t = t.replace("[[requirement]]\nexpr = \"l3 - l2\"", "[[requirement]]\nexpr = \"l3 + l2\"");
    let e = fails(&t);
    assert_eq!(e.kind, ErrorKind::Domain);
    assert!(e.message.contains("impossible geometry"), "{e}");
    assert!(e.expr.is_some());
}

/// The domain check names the first sample of the sweep that leaves the
/// domain, wherever it falls among the points that are evaluated together.
/// By hand: θ is swept over [−π, π] in 720 intervals, and √β with
/// β = l3² − l2² sin²θ first fails at the first sample with
/// |sin θ| > l3/l2. The rod lengths put that sample at each position of a
/// group of 4 and of 8.
#[test]
fn the_domain_error_names_the_first_failing_sample() {
    let l2: f64 = 0.04;
    let mut positions = std::collections::BTreeSet::new();
    for l3 in [0.039, 0.037, 0.035, 0.033, 0.03, 0.027, 0.025, 0.02, 0.015, 0.01, 0.005] {
        let first = (0..=720)
            .find(|&s| {
                let th = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * s as f64 / 720.0;
                l3 * l3 - l2 * l2 * th.sin().powi(2) < 0.0
            })
            .expect("the rod is shorter than the crank");
        positions.insert(first % 8);
        let theta = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * first as f64 / 720.0;
        let t = replace("value = 0.2", &format!("value = {l3}"));
        let t = t.replace("[[requirement]]\nexpr = \"l3 - l2\"", "[[requirement]]\nexpr = \"l3 + l2\"");
        let e = fails(&t);
        assert_eq!(e.kind, ErrorKind::Domain, "l3 = {l3}: {e}");
        assert!(e.message.contains(&format!("impossible geometry at theta = {theta:.6}:")), "l3 = {l3}, first failing sample {first} (theta = {theta:.6}): {e}");
    }
    assert!(positions.len() >= 5, "the first failing samples sit at too few positions of a group: {positions:?}");
}

#[test]
fn unreadable_file() {
    let e = Model::load("/nonexistent/model.toml").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Io);
    assert!(e.to_string().contains("/nonexistent/model.toml"));
}

#[test]
fn unknown_key_is_rejected() {
    let e = fails(&replace("mass = \"m4\"", "mas = \"m4\""));
    assert_eq!(e.kind, ErrorKind::Toml);
    assert!(e.message.contains("mas"), "{e}");
}

#[test]
fn long_decimal_literals_that_outgrow_exact_arithmetic() {
    // Squared in the kinetic energy, a 15-digit decimal gives rationals of
    // about 30 digits, beyond 64 bits (18): a clear error, not a panic or
    // a float.
    let e = fails(&replace(
        "position = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]",
        "position = [\"l2*cos(theta) + sqrt(beta) + 0.000123456789123*l2*sin(theta)^3\", \"0\"]",
    ));
    assert!(e.message.contains("64-bit") && e.message.contains("fewer digits"), "{e}");
    // A decimal of 6 digits over 10⁷ stays within 64 bits (its square is
    // a 12-digit number over 10¹⁴) and derives exactly.
    let text = replace(
        "position = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]",
        "position = [\"l2*cos(theta) + sqrt(beta) + 0.0123456*l2*sin(theta)^3\", \"0\"]",
    );
    Model::from_str(&text, &file()).and_then(|m| derive(&m)).unwrap();
}

#[test]
fn a_derived_quantity_that_leaves_its_domain_is_named() {
    // Every expression of the file is real over the range of theta, but
    // the potential k·(theta + 2)^(3/2) has the force ∂V/∂θ = (3/2)·k·(theta + 2)^(1/2),
    // which is not real for theta < −2 (the default range is [−π, π]). The
    // potential itself is not sampled; its derivative in h is.
    let t = base().replacen("[[body]]", "[[potential]]\nname = \"spring\"\nexpr = \"l2*m2*g*(theta + 2)^(3/2)\"\n\n[[body]]", 1);
    let e = fails(&t);
    assert_eq!(e.kind, ErrorKind::Domain, "{e}");
    assert_eq!(e.key, "equations of motion", "{e}");
    assert!(e.message.contains("bias h[0] leaves its domain"), "{e}");
    assert!(e.message.contains("theta = -"), "at a sample below −2: {e}");
}
