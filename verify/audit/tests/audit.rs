//! Tests of the audit (issue 5), in-process (symbolica runs on its engine
//! thread inside this test binary; the tests of this file share it).
//!
//! 1. A corrected eq. 9 (its groups written out by hand below, from
//!    ½·dM/dθ of the rod and piston kinetic energies) and eq. 17 give no
//!    findings; each planted fault is found at its equation, group and
//!    position, with its kind, and nothing else is reported.
//! 2. Every finding on the real transcription is checked against an
//!    expectation computed here by hand, not copied from the tool.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use lagrangen_audit::{self as audit, Audit, CheckKind, Finding, Severity};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const HEADER: &str = r#"
[paper]
title = "test"

[models.slider_crank]
file = "models/slider_crank.toml"

[models.slider_crank.symbols]
theta2 = "theta"
theta2_dot = "theta_dot"
theta2_ddot = "theta_ddot"
beta = "beta"
l2 = "l2"
l3 = "l3"
m2 = "m2"
m3 = "m3"
m4 = "m4"
g = "g"
b2 = "b"
tau_U = "Q_theta"
"#;

/// The groups of a correct eq. 9, by hand: name, factor, terms.
fn correct_eq9() -> Vec<(&'static str, &'static str, Vec<&'static str>)> {
    vec![
        (
            "velocity.m3",
            "m3*theta2_dot^2",
            vec![
                "l2^5*sin(theta2)^3*cos(theta2)^2/(2*beta^(3/2))",
                "l2^4*l3^2*sin(theta2)*cos(theta2)^3/(3*beta^2)",
                "-l2^3*sin(theta2)^3/(2*beta^(1/2))",
                "l2^3*sin(theta2)*cos(theta2)^2/beta^(1/2)",
                "-l2^2*l3^2*sin(theta2)*cos(theta2)/(3*beta)",
                "l2^2*sin(theta2)*cos(theta2)",
            ],
        ),
        (
            "velocity.m4",
            "m4*theta2_dot^2",
            vec![
                "l2^6*sin(theta2)^3*cos(theta2)^3/beta^2",
                "l2^5*sin(theta2)^3*cos(theta2)^2/beta^(3/2)",
                "-l2^4*sin(theta2)^3*cos(theta2)/beta",
                "l2^4*sin(theta2)*cos(theta2)^3/beta",
                "2*l2^3*sin(theta2)*cos(theta2)^2/beta^(1/2)",
                "-l2^3*sin(theta2)^3/beta^(1/2)",
                "l2^2*sin(theta2)*cos(theta2)",
            ],
        ),
        ("inertia.m2", "m2*theta2_ddot", vec!["l2^2/2"]),
        (
            "inertia.m3",
            "m3*theta2_ddot",
            vec!["l2^3*sin(theta2)^2*cos(theta2)/beta^(1/2)", "l2^2*l3^2*cos(theta2)^2/(3*beta)", "l2^2", "-l2^2*cos(theta2)^2"],
        ),
        (
            "inertia.m4",
            "m4*theta2_ddot",
            vec!["l2^4*sin(theta2)^2*cos(theta2)^2/beta", "2*l2^3*sin(theta2)^2*cos(theta2)/beta^(1/2)", "l2^2*sin(theta2)^2"],
        ),
        ("gravity", "m3", vec!["g*l2*cos(theta2)/2"]),
        ("damping", "1", vec!["b2*theta2_dot"]),
        ("input", "1", vec!["-tau_U"]),
    ]
}

fn transcription(groups: &[(&str, &str, Vec<String>)], a21: &str) -> String {
    let mut s = HEADER.to_string();
    s.push_str("\n[[equation]]\nid = \"9\"\nkind = \"residual\"\nmodel = \"slider_crank\"\ncounterpart = \"residual\"\nequilibrium = \"p\"\ndownstream = \"17\"\n");
    for (name, factor, terms) in groups {
        s.push_str(&format!("[[equation.group]]\nname = \"{name}\"\nfactor = \"{factor}\"\nterms = [{}]\n", terms.iter().map(|t| format!("\"{t}\"")).collect::<Vec<_>>().join(", ")));
    }
    s.push_str(&format!(
        "\n[[equation]]\nid = \"17\"\nkind = \"matrix\"\nmodel = \"slider_crank\"\ncounterpart = \"linearization:p:A\"\nrows = [[\"0\", \"1\"], [\"{a21}\", \"-0.4167\"]]\n"
    ));
    s
}

/// eq. 9 with `edit` applied to the group `group`.
fn planted(group: &str, edit: impl Fn(&mut Vec<String>)) -> String {
    let mut gs: Vec<(&str, &str, Vec<String>)> =
        correct_eq9().into_iter().map(|(n, f, t)| (n, f, t.into_iter().map(String::from).collect())).collect();
    for g in gs.iter_mut().filter(|g| g.0 == group) {
        edit(&mut g.2);
    }
    transcription(&gs, "-40.8333")
}

fn run_text(text: &str) -> Audit {
    audit::audit_str(text, &root()).unwrap_or_else(|e| panic!("audit failed: {e}"))
}

fn describe(a: &Audit) -> String {
    a.findings.iter().map(|f| format!("  {} [{}]", f.one_line(), f.check)).collect::<Vec<_>>().join("\n")
}

/// Checks that the term finding is at (group, position) with `kind`, and that
/// every other finding is at the same term (its unit) or a consistency
/// finding on `consistency_group` (the velocity group that ½·dM/dθ of a
/// faulty inertia group no longer matches).
fn expect_only(a: &Audit, group: &str, position: Option<usize>, kind: &str, consistency_group: Option<&str>) {
    let term: Vec<&Finding> = a.findings.iter().filter(|f| f.check == CheckKind::Term).collect();
    assert_eq!(term.len(), 1, "exactly one term finding expected:\n{}", describe(a));
    let f = term[0];
    assert_eq!(f.equation, "9");
    assert_eq!(f.group.as_deref(), Some(group), "{}", describe(a));
    assert_eq!(f.position, position, "{}", describe(a));
    assert!(f.kind.contains(kind), "kind `{}` does not contain `{kind}`", f.kind);
    for g in &a.findings {
        let same_term = g.group.as_deref() == Some(group) && g.position == position;
        let consistency = g.check == CheckKind::Consistency && g.group.as_deref() == consistency_group;
        assert!(same_term || consistency, "unexpected finding {} [{}]\n{}", g.one_line(), g.check, describe(a));
    }
}

#[test]
fn corrected_eq9_has_no_findings() {
    let a = run_text(&planted("none", |_| {}));
    assert!(a.findings.is_empty(), "{}", describe(&a));
    let s9 = a.equations.iter().find(|e| e.id == "9").unwrap();
    assert_eq!(s9.symbolic_zero, Some(true));
    assert!(s9.max_relative_difference.unwrap() < 1e-12);
}

#[test]
fn planted_wrong_power_of_a_denominator() {
    let a = run_text(&planted("inertia.m3", |t| t[1] = "l2^2*l3^2*cos(theta2)^2/(3*beta^2)".into()));
    expect_only(&a, "inertia.m3", Some(2), "wrong power of beta (printed beta^-2, derived beta^-1)", Some("velocity.m3"));
    // β² instead of β changes the unit: a units finding at the same term.
    assert!(a.findings.iter().any(|f| f.check == CheckKind::Units && f.position == Some(2)));
}

#[test]
fn planted_flipped_sign() {
    let a = run_text(&planted("velocity.m4", |t| t[2] = "l2^4*sin(theta2)^3*cos(theta2)/beta".into()));
    expect_only(&a, "velocity.m4", Some(3), "sign flipped", Some("velocity.m4"));
}

#[test]
fn planted_missing_factor() {
    let a = run_text(&planted("velocity.m3", |t| t[4] = "-l2^2*sin(theta2)*cos(theta2)/(3*beta)".into()));
    expect_only(&a, "velocity.m3", Some(5), "missing factor l3^2", Some("velocity.m3"));
    assert!(a.findings.iter().any(|f| f.check == CheckKind::Units && f.position == Some(5)), "{}", describe(&a));
}

#[test]
fn planted_missing_numeric_factor() {
    let a = run_text(&planted("inertia.m4", |t| t[1] = "l2^3*sin(theta2)^2*cos(theta2)/beta^(1/2)".into()));
    expect_only(&a, "inertia.m4", Some(2), "wrong numeric factor (should be multiplied by 2)", Some("velocity.m4"));
}

#[test]
fn planted_dropped_term() {
    let a = run_text(&planted("inertia.m4", |t| {
        t.remove(0);
    }));
    // The dropped term is reported after the printed ones, with the term it should have been.
    expect_only(&a, "inertia.m4", Some(3), "dropped term", Some("velocity.m4"));
    let f = a.findings.iter().find(|f| f.check == CheckKind::Term).unwrap();
    for part in ["m4", "l2^4", "theta2_ddot", "sin(theta2)^2", "cos(theta2)^2", "/beta"] {
        assert!(f.derived.contains(part), "{}", f.derived);
    }
}

#[test]
fn planted_extra_term() {
    let a = run_text(&planted("velocity.m3", |t| t.push("l2^2*sin(theta2)^3".into())));
    expect_only(&a, "velocity.m3", Some(7), "extra term", Some("velocity.m3"));
}

#[test]
fn planted_swapped_symbol() {
    let a = run_text(&planted("velocity.m3", |t| t[5] = "l3^2*sin(theta2)*cos(theta2)".into()));
    expect_only(&a, "velocity.m3", Some(6), "swapped symbol: l3 printed where the derivation has l2", Some("velocity.m3"));
}

#[test]
fn planted_swapped_sin_and_cos() {
    let a = run_text(&planted("inertia.m3", |t| t[0] = "l2^3*cos(theta2)^2*sin(theta2)/beta^(1/2)".into()));
    expect_only(&a, "inertia.m3", Some(1), "swapped symbol", Some("velocity.m3"));
}

#[test]
fn planted_misprinted_digit_in_a_matrix_entry() {
    let gs: Vec<(&str, &str, Vec<String>)> =
        correct_eq9().into_iter().map(|(n, f, t)| (n, f, t.into_iter().map(String::from).collect())).collect();
    let a = run_text(&transcription(&gs, "-40.8383"));
    // The digit, and (seen from eq. 9) that eq. 9 no longer gives the printed A: nothing else.
    assert_eq!(a.findings.len(), 2, "{}", describe(&a));
    let f = a.findings.iter().find(|f| f.equation == "17").unwrap();
    assert_eq!((f.group.as_deref(), f.check), (Some("[2][1]"), CheckKind::Digits));
    // −40.8333… : the 7th character is '3', printed '8'.
    assert!(f.kind.contains("misprinted digit: character 7 is '8', should be '3'"), "{}", f.kind);
    let c = a.findings.iter().find(|f| f.equation == "9").unwrap();
    assert_eq!(c.check, CheckKind::Consequence);
}

// ----------------------------------------------------------------- the real paper

fn paper() -> &'static Audit {
    static A: OnceLock<Audit> = OnceLock::new();
    A.get_or_init(|| {
        let opts = audit::AuditOptions {
            paper: root().join(audit::DEFAULT_PAPER),
            out: Some(Path::new(env!("CARGO_TARGET_TMPDIR")).join("audit-paper")),
        };
        audit::run(&opts).unwrap_or_else(|e| panic!("{e}"))
    })
}

fn find<'a>(eq: &str, group: Option<&str>, position: Option<usize>, check: CheckKind) -> Vec<&'a Finding> {
    paper()
        .findings
        .iter()
        .filter(|f| f.equation == eq && f.group.as_deref() == group && f.position == position && f.check == check)
        .collect()
}

fn one<'a>(eq: &str, group: Option<&str>, position: Option<usize>, check: CheckKind) -> &'a Finding {
    let v = find(eq, group, position, check);
    assert_eq!(v.len(), 1, "expected one {check} finding at eq. {eq} {group:?} {position:?}:\n{}", describe(paper()));
    v[0]
}

/// The numbers in a text.
fn numbers(s: &str) -> Vec<f64> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for c in s.chars().chain(std::iter::once(' ')) {
        if c.is_ascii_digit() || c == '.' || c == 'e' || (c == '-' && (cur.is_empty() || cur.ends_with('e'))) {
            cur.push(c);
        } else {
            if let Ok(v) = cur.parse::<f64>() {
                out.push(v);
            }
            cur.clear();
        }
    }
    out
}

fn has_number(s: &str, want: f64, rel: f64) -> bool {
    numbers(s).iter().any(|v| (v - want).abs() <= rel * want.abs().max(1e-12))
}

// Table 1 values, by hand.
const M2: f64 = 1.0;
const M3: f64 = 0.5;
const M4: f64 = 0.5;
const L2: f64 = 0.04;
const L3: f64 = 0.2;
const G: f64 = 9.8;
const B: f64 = 0.001;

#[test]
fn paper_eq9_terms() {
    // inertia.m3, term 2: l2²l3²cos²/(3β) is what ½-m3 kinetic energy gives
    // (l2²cos²/4 + l2²l3²cos²/(12β) + l2⁴sin²cos²/(4β) = l2²l3²cos²/(3β)).
    let f = one("9", Some("inertia.m3"), Some(2), CheckKind::Term);
    assert!(f.kind.contains("wrong power of beta (printed beta^-1/2, derived beta^-1)"), "{}", f.kind);
    assert_eq!(f.derived, "m3*theta2_ddot*l2^2*l3^2*cos(theta2)^2/(3*beta)");
    assert_eq!(f.severity, Severity::Typo, "cos = 0 at P: no effect there");
    // inertia.m4, term 3: the piston's x' = -l2 sin θ (1 + l2 cos θ/√β) θ̇ gives l2² sin², no 1/β.
    let f = one("9", Some("inertia.m4"), Some(3), CheckKind::Term);
    assert!(f.kind.contains("extra factor 1/beta"), "{}", f.kind);
    assert_eq!(f.derived, "m4*theta2_ddot*l2^2*sin(theta2)^2");
    assert_eq!(f.severity, Severity::Inconsistency);
    // Used as printed: M(P) = m2 l2²/2 + m3 l2² + m4 l2²/β(P), A21 = −m3 g l2 / (2 M(P)).
    let beta_p = L3 * L3 - L2 * L2;
    let m_faulty = M2 * L2 * L2 / 2.0 + M3 * L2 * L2 + M4 * L2 * L2 / beta_p;
    assert!(has_number(&f.consequence, -M3 * G * L2 / (2.0 * m_faulty), 1e-5), "{}", f.consequence);
    // velocity.m4, term 7: ½ d/dθ (m4 l2² sin²) = m4 l2² sin cos.
    let f = one("9", Some("velocity.m4"), Some(7), CheckKind::Term);
    assert!(f.kind.contains("wrong power of cos(theta2) (printed cos(theta2)^2, derived cos(theta2)^1)"), "{}", f.kind);
    assert_eq!(f.derived, "m4*l2^2*theta2_dot^2*sin(theta2)*cos(theta2)");
    // gravity: V = m3 g l2 sin θ / 2, ∂V/∂θ = +m3 g l2 cos θ / 2.
    let f = one("9", Some("gravity"), None, CheckKind::Term);
    assert!(f.kind.contains("sign flipped"), "{}", f.kind);
    assert_eq!(f.derived, "g*l2*m3*cos(theta2)/2");
    // With the printed sign, P is a saddle: A21 = +m3 g l2 / (2 M(P)) = +40.8333.
    let m_p = L2 * L2 * (M2 + 2.0 * M3 + 2.0 * M4) / 2.0;
    assert!(has_number(&f.consequence, M3 * G * L2 / (2.0 * m_p), 1e-5), "{}", f.consequence);
    assert!(f.consequence.contains("unstable"));
    // Units of the two faulty inertia terms: kg·m³·s⁻² and kg·s⁻² instead of N·m.
    assert!(one("9", Some("inertia.m3"), Some(2), CheckKind::Units).evidence[0].contains("kg·m^3·s^-2"));
    assert!(one("9", Some("inertia.m4"), Some(3), CheckKind::Units).evidence[0].contains("unit kg·s^-2"));
    // Consistency without derivation: the printed θ̇² groups are not ½ dM/dθ of the printed M.
    one("9", Some("velocity.m3"), None, CheckKind::Consistency);
    one("9", Some("velocity.m4"), None, CheckKind::Consistency);
    // Eq. 9 as printed at P: M_faulty, the printed gravity sign.
    let f = one("9", None, None, CheckKind::Consequence);
    assert!(has_number(&f.printed, M3 * G * L2 / (2.0 * m_faulty), 1e-5), "{}", f.printed);
    assert!(has_number(&f.printed, -B / m_faulty, 1e-4), "{}", f.printed);
    assert_eq!(find("9", None, None, CheckKind::Term).len(), 0);
    // Nine findings and the crank's model, which differs from eq. 6's.
    assert_eq!(paper().findings.iter().filter(|f| f.equation == "9").count(), 10, "{}", describe(paper()));
}

#[test]
fn paper_eq12() {
    // The mass under 1/( ) has the misprints of eq. 9.
    assert!(one("12", Some("M.m3"), Some(2), CheckKind::Term).kind.contains("wrong power of beta"));
    assert!(one("12", Some("M.m4"), Some(3), CheckKind::Term).kind.contains("extra factor 1/beta"));
    // Solved for θ̈, the velocity terms are −C/M: the printed +C has the wrong sign, against the derivation and eq. 9.
    for g in ["velocity.m3", "velocity.m4"] {
        let s = one("12", Some(g), None, CheckKind::Structure);
        assert!(s.kind.contains("sign flipped"), "{}", s.kind);
    }
    assert!(one("12", Some("velocity.m3"), None, CheckKind::Term).kind.contains("sign flipped"));
    let f = one("12", Some("velocity.m4"), Some(7), CheckKind::Term);
    assert!(f.kind.contains("opposite sign") && f.kind.contains("wrong power of cos(x1)"), "{}", f.kind);
    // Gravity, damping and input are not divided by M.
    let f = one("12", Some("gravity"), None, CheckKind::Term);
    assert!(f.kind.contains("sign flipped, missing factor 1/M"), "{}", f.kind);
    assert_eq!(f.derived, "-g*l2*m3*cos(x1)/(2*M)");
    for g in ["damping", "input"] {
        assert!(one("12", Some(g), None, CheckKind::Term).kind.contains("missing factor 1/M"));
        assert!(one("12", Some(g), None, CheckKind::Structure).kind.contains("missing factor 1/M"));
        assert!(one("12", Some(g), Some(1), CheckKind::Units).evidence[0].contains("unit kg·m^2·s^-2; the acceleration x2_dot has unit s^-2"));
    }
    assert!(one("12", Some("gravity"), None, CheckKind::Structure).kind.contains("missing factor 1/M"));
    // τ_U undivided: ∂ẋ2/∂τ_U = 1 instead of 1/M(P) = 2/(l2²(m2 + 2m3 + 2m4)); eq. 19's B = [0, 1]ᵀ
    // has the same 1, but there U is an acceleration by convention: an inconsistency, not a result.
    let f = one("12", Some("input"), None, CheckKind::Term);
    assert_eq!(f.severity, Severity::Inconsistency);
    assert!(has_number(&f.consequence, 2.0 / (L2 * L2 * (M2 + 2.0 * M3 + 2.0 * M4)), 1e-6), "{}", f.consequence);
    assert!(f.consequence.contains("eq. 19"));
    // As printed, at P: ∂/∂x1 (m3 g l2 cos x1 / 2) = +m3 g l2 / 2 = 0.098, ∂/∂x2 (−b x2) = −b.
    let f = one("12", None, None, CheckKind::Consequence);
    assert!(has_number(&f.printed, M3 * G * L2 / 2.0, 1e-6) && has_number(&f.printed, -B, 1e-6), "{}", f.printed);
    assert!(f.printed.contains("unstable"));
}

#[test]
fn paper_eq6() {
    // θ̈₂² printed where a velocity-product term needs θ̇₂², in both mass groups.
    for g in ["velocity.m3", "velocity.m_s"] {
        let f = one("6", Some(g), None, CheckKind::Term);
        assert!(f.kind.contains("swapped symbol in the group's factor: theta2_ddot printed where the derivation has theta2_dot"), "{}", f.kind);
        // kg·m²·s⁻⁴ (θ̈²) where N·m = kg·m²·s⁻² is needed.
        assert!(one("6", Some(g), None, CheckKind::Units).evidence[0].contains("have unit kg·m^2·s^-4"));
    }
    assert!(one("6", Some("inertia.m3"), Some(2), CheckKind::Term).kind.contains("wrong power of alpha"));
    assert!(one("6", Some("inertia.m_s"), Some(3), CheckKind::Term).kind.contains("extra factor 1/alpha"));
    assert!(one("6", Some("velocity.m_s"), Some(7), CheckKind::Term).kind.contains("wrong power of cos(theta2)"));
    // The spring term k θk r2 cos θ/√α is right.
    assert!(find("6", Some("spring"), None, CheckKind::Term).is_empty());
    assert!(paper().findings.iter().filter(|f| f.equation == "6").all(|f| f.severity != Severity::WrongResult));
}

#[test]
fn paper_eq2_eq3_eq13_and_table() {
    // eq. 2: l2 cos + l3 − l2² sin²/(2 l3) (+ l4) approximates l2 cos + √(l3² − l2² sin²); worst at sin² = 1.
    let f = one("2", None, None, CheckKind::Term);
    let worst = ((L3 * L3 - L2 * L2).sqrt() - (L3 - L2 * L2 / (2.0 * L3))).abs();
    assert!(has_number(&f.evidence.join(" "), worst, 1e-4), "{:?}", f.evidence);
    assert!(f.evidence.iter().any(|e| e.contains("l4")));
    // eq. 3: γKEI/l with γ = r3/l is r3KEI/l², so the middle member r3KEI/l has an extra length.
    assert!(one("3", Some("member 2"), None, CheckKind::Units).evidence[0].contains("kg·m^3·s^-2"));
    assert!(one("3", Some("member 2"), None, CheckKind::Consistency).kind.contains("wrong power of l (printed l^-1, derived l^-2)"));
    // eq. 13: 0.056 is Table 1's x4, a length: F_g would be in m.
    let f = one("13", Some("rhs"), None, CheckKind::Units);
    assert!(f.kind.contains("0.056 is Table 1's x4 [m]") && f.evidence[0].contains("unit m,"), "{:?}", f);
    // Table 1's b: N.m/s = kg·m²·s⁻³; b θ̇ must be a torque, so b is N·m·s.
    let f = one("Table 1", Some("b"), None, CheckKind::Units);
    assert!(f.evidence[0].contains("kg·m^2·s^-3") && f.evidence[0].contains("kg·m^2·s^-1"), "{:?}", f.evidence);
}

#[test]
fn paper_linear_design() {
    // eq. 17 agrees with the derivation: no finding.
    assert!(paper().findings.iter().all(|f| f.equation != "17"));
    // eq. 19: the torque column of B is 1/M(P) = 2/(l2²(m2 + 2m3 + 2m4)).
    let f = one("19", Some("[2][1]"), None, CheckKind::Digits);
    assert!(has_number(&f.derived, 2.0 / (L2 * L2 * (M2 + 2.0 * M3 + 2.0 * M4)), 1e-6), "{}", f.derived);
    // eq. 22 by hand: with B = [0, 1]ᵀ the Riccati equation is three scalar equations.
    let (a, bb, r, q) = (-40.8333f64, -0.4167f64, 1e-3f64, 1e4f64);
    let p2 = r * (a + (a * a + q / r).sqrt());
    let p3 = r * (bb + (bb * bb + (2.0 * p2 + q) / r).sqrt());
    let p1 = p2 * p3 / r - a * p3 - bb * p2;
    let f = one("22", Some("[1][1]"), None, CheckKind::Digits);
    assert!(has_number(&f.derived, p1, 1e-7), "{} vs {p1}", f.derived);
    assert!(f.kind.contains("a digit dropped: '3'"), "{}", f.kind);
    let f = one("22", Some("[1][2] and [2][1]"), None, CheckKind::Digits);
    assert!(f.kind.contains("truncated instead of rounded"), "{}", f.kind);
    assert_eq!(f.severity, Severity::Typo, "7e-4 on 3.1217");
    assert!(has_number(&f.derived, p2, 1e-4));
    assert!(find("22", Some("[2][2]"), None, CheckKind::Digits).is_empty());
    // The printed P in eq. 16: the (1,2) entry is a p3 + p1 + b p2 − p2 p3 / r.
    let (pp1, pp2, pp3) = (1000.9381, 3.121, 3.1628);
    let res12 = a * pp3 + pp1 + bb * pp2 - pp2 * pp3 / r;
    let f = one("22", None, None, CheckKind::Consistency);
    assert!(has_number(&f.evidence[0], res12, 1e-6), "{} vs {res12}", f.evidence[0]);
    // eq. 23: R⁻¹BᵀP of the printed P is 1000·3.121 = 3121 (±0.5), not 3121.7079.
    let f = one("23", Some("K[1]"), None, CheckKind::Consistency);
    assert!(has_number(&f.derived, pp2 / r, 1e-9), "{}", f.derived);
    assert!(find("23", Some("K[2]"), None, CheckKind::Consistency).is_empty(), "K2 = 3162.848 is within the rounding of P22 = 3.1628");
    // eq. 18 is in the absolute angle but linearized at −π/2: constant term −A21·(−π/2) missing.
    let f = one("18", None, None, CheckKind::Structure);
    let c = -a * (-std::f64::consts::FRAC_PI_2);
    assert!(has_number(&f.derived, -c.abs(), 1e-5) || has_number(&f.derived, c, 1e-5), "{}", f.derived);
    // Steady offset with the gains of eq. 23: δ1 = −Δc2 / (A21 − K1) (δ2 = 0).
    let k1 = 3121.7079;
    // c_derived = −A x* with x1* = −π/2; c_printed = 0.
    let cd2 = -(-40.833333333f64) * -std::f64::consts::FRAC_PI_2;
    let dc2 = 0.0 - cd2;
    let delta1 = -dc2 / (a - k1);
    assert!(has_number(&f.consequence, delta1.abs(), 1e-3) || has_number(&f.consequence, delta1, 1e-3), "{} vs {delta1}", f.consequence);
}

#[test]
fn paper_reports_are_written() {
    let a = paper();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("audit-paper");
    let md = std::fs::read_to_string(dir.join("audit.md")).unwrap();
    assert!(md.contains(&format!("## Findings ({})", a.findings.len())));
    let js: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("audit.json")).unwrap()).unwrap();
    assert_eq!(js["findings"].as_array().unwrap().len(), a.findings.len());
    for (i, f) in a.findings.iter().enumerate() {
        assert_eq!(f.number, i + 1);
        assert!(!f.evidence.is_empty(), "{}", f.one_line());
    }
    // Every printed equation that matches stays silent.
    for id in ["7", "10", "17", "20", "21"] {
        assert!(a.findings.iter().all(|f| f.equation != id), "eq. {id}");
    }
}

/// The complete list of findings on the paper, written out by hand from a
/// referee's reading (see the other `paper_*` tests for their evidence):
/// nothing is missing and nothing else is reported.
#[test]
fn paper_findings_are_exactly_these() {
    use CheckKind::*;
    let mut want: Vec<(&str, Option<&str>, Option<usize>, CheckKind)> = vec![
        ("Table 1", Some("b"), None, Units),
        ("2", None, None, Term),
        ("3", Some("member 2"), None, Units),
        ("3", Some("member 2"), None, Consistency),
        // eq. 6: θ̈² for θ̇² (both groups, and their units), α powers, cos², ½dM/dθ.
        ("6", Some("velocity.m3"), None, Term),
        ("6", Some("velocity.m_s"), None, Term),
        ("6", Some("velocity.m3"), None, Units),
        ("6", Some("velocity.m_s"), None, Units),
        ("6", Some("velocity.m_s"), Some(7), Term),
        ("6", Some("inertia.m3"), Some(2), Term),
        ("6", Some("inertia.m3"), Some(2), Units),
        ("6", Some("inertia.m_s"), Some(3), Term),
        ("6", Some("inertia.m_s"), Some(3), Units),
        ("6", Some("velocity.m3"), None, Consistency),
        ("6", Some("velocity.m_s"), None, Consistency),
        // eq. 9: the same three misprints, the gravity sign, ½dM/dθ, the A it implies.
        ("9", Some("velocity.m4"), Some(7), Term),
        ("9", Some("inertia.m3"), Some(2), Term),
        ("9", Some("inertia.m3"), Some(2), Units),
        ("9", Some("inertia.m4"), Some(3), Term),
        ("9", Some("inertia.m4"), Some(3), Units),
        ("9", Some("gravity"), None, Term),
        ("9", Some("velocity.m3"), None, Consistency),
        ("9", Some("velocity.m4"), None, Consistency),
        ("9", None, None, Consequence),
        // eq. 12: M as in eq. 9; +C instead of −C; gravity, damping, τ_U without 1/M.
        ("12", Some("M.m3"), Some(2), Term),
        ("12", Some("M.m3"), Some(2), Units),
        ("12", Some("M.m4"), Some(3), Term),
        ("12", Some("M.m4"), Some(3), Units),
        ("12", Some("velocity.m3"), None, Term),
        ("12", Some("velocity.m4"), Some(7), Term),
        ("12", Some("velocity.m3"), None, Structure),
        ("12", Some("velocity.m4"), None, Structure),
        ("12", None, None, Consequence),
    ];
    for g in ["gravity", "damping", "input"] {
        want.push(("12", Some(g), None, Term));
        want.push(("12", Some(g), None, Structure));
        want.push(("12", Some(g), Some(1), Units));
    }
    want.extend([
        ("13", Some("rhs"), None, Units),
        ("18", None, None, Structure),
        ("19", Some("[2][1]"), None, Digits),
        ("22", None, None, Consistency),
        ("22", Some("[1][1]"), None, Digits),
        ("22", Some("[1][2] and [2][1]"), None, Digits),
        ("23", Some("K[1]"), None, Consistency),
        // The crank: m2·r2²/3 in eq. 6, m2·l2²/2 in eq. 9.
        ("9", Some("inertia.m2"), None, Model),
    ]);
    let mut got: Vec<(String, Option<String>, Option<usize>, String)> =
        paper().findings.iter().map(|f| (f.equation.clone(), f.group.clone(), f.position, f.check.to_string())).collect();
    let mut want: Vec<(String, Option<String>, Option<usize>, String)> =
        want.into_iter().map(|(e, g, p, c)| (e.to_string(), g.map(String::from), p, c.to_string())).collect();
    got.sort();
    want.sort();
    assert_eq!(got, want, "\n{}", describe(paper()));
}
