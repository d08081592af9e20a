//! The audit by root cause (issue 32), in-process.
//!
//! 1. The summary counts on the real paper, written here from a reading of
//!    the paper (`/work/shared/paper/`), one comment per erratum saying where
//!    it is; and which consequence goes under which cause.
//! 2. Each kind of fault planted again in a copy of the transcription (a
//!    sign error, a swapped symbol, a dropped term, each copied into eq. 12
//!    as the paper copies eq. 9's terms; a misprinted P with the gains
//!    computed from it; a wrong unit): exactly one new erratum at the
//!    planted place, with the copies and symptoms under it.
//! 3. Eq. 2 as an approximation: its bound against an independent
//!    computation, its 0.056 as √2·l2; the crank's model between eq. 6 and
//!    eq. 9; B = [0, 1]ᵀ as a convention.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use lagrangen_audit::errata::Erratum;
use lagrangen_audit::{self as audit, Audit, Severity};

/// The transcription's folder: its model paths are relative to it.
fn papers() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("papers")
}

fn transcription() -> String {
    std::fs::read_to_string(papers().join("slider_crank_engine.toml")).unwrap()
}

fn run(text: &str) -> Audit {
    audit::audit_str(text, &papers()).unwrap_or_else(|e| panic!("audit failed: {e}"))
}

fn paper() -> &'static Audit {
    static A: OnceLock<Audit> = OnceLock::new();
    A.get_or_init(|| run(&transcription()))
}

/// The errata, one line each, with their consequences.
fn describe(a: &Audit) -> String {
    let mut s = format!("{}\n", a.errata.verdict);
    for e in &a.errata.errata {
        s.push_str(&format!("{}. [{:?}] {}: {}\n", e.number, e.severity, e.location(), e.kind));
        for c in &e.consequences {
            s.push_str(&format!("     -> {}: {}\n", c.location, c.kind));
        }
    }
    s
}

/// The erratum at a location (one of its places starts with `loc`).
fn at<'a>(a: &'a Audit, loc: &str) -> &'a Erratum {
    let v: Vec<&Erratum> = a.errata.errata.iter().filter(|e| e.locations.iter().any(|l| l == loc)).collect();
    assert_eq!(v.len(), 1, "one erratum at `{loc}`:\n{}", describe(a));
    v[0]
}

/// The locations of an erratum's consequences, sorted.
fn consequences(e: &Erratum) -> Vec<String> {
    let mut v: Vec<String> = e.consequences.iter().map(|c| c.location.clone()).collect();
    v.sort();
    v
}

/// Replaces exactly one occurrence of `from`, after the line `after`.
fn replace_after(text: &str, after: &str, from: &str, to: &str) -> String {
    let start = text.find(after).unwrap_or_else(|| panic!("`{after}` not in the transcription"));
    let at = start + text[start..].find(from).unwrap_or_else(|| panic!("`{from}` not after `{after}`"));
    format!("{}{}{}", &text[..at], to, &text[at + from.len()..])
}

// ------------------------------------------------------------ the real paper

#[test]
fn the_paper_by_root_cause_counted_by_hand() {
    let a = paper();
    // From a reading of the paper, worst first:
    //  changes a published result
    //  1. eq. 18: the linear model is linearized at P = (−π/2, 0) but written
    //     in the absolute angle x1, without the offset −A·x* (Fig. 5 is eq. 18).
    //  2. eq. 22: P11 printed 1000.9381, the Riccati solution is 10003.9382.
    //  inconsistencies between equations
    //  3. eq. 9, m4 inertia, 3rd term: l2²sin²θ/β has an extra 1/β (unit kg).
    //  4. eq. 9: −m3(g l2 cosθ/2) has the wrong sign (P would be unstable;
    //     eq. 17 has the stable A of the right sign).
    //  5. eq. 12: +(1/M)(…)x2², the θ̇² terms solved for θ̈ are −C/M.
    //  6. eq. 12: the bracket 1/( ) stops before m3(g l2 cos x1/2) − b x2 + τ_U,
    //     which are not divided by M (one misprint at three places).
    //  7. eq. 13: F_g's amplitude 0,056 is Table 1's x4, a length.
    //  typos (no effect on the results)
    //  8. Table 1: b in N.m/s; b·θ̇ is a torque, so N·m·s.
    //  9. eq. 3: the middle member r3 Kθ E I / l lacks a power of l.
    // 10. eq. 6, m3 inertia, 2nd term: r2²r3²cos²θ/(3α^½), should be /(3α).
    // 11. eq. 6, m_s inertia, 3rd term: r2²sin²θ/α, should be r2²sin²θ.
    // 12. eq. 6: the θ̇² bracket is printed with θ̈₂² (one factor, two mass groups).
    // 13. eq. 6, m_s velocity bracket, last term: cos²θ, should be cosθ.
    // 14. eq. 9, m4 velocity bracket, last term: cos²θ, should be cosθ.
    // 15. eq. 9, m3 inertia, 2nd term: /(3β^½), should be /(3β).
    // 16. eq. 22: P12 = P21 printed 3.121, the solution is 3.1217 (truncated).
    // Consequences (later equations and numbers each breaks):
    //  2 → P does not solve eq. 16 (1);
    //  3 → eq. 12 copies the term, ½dM/dθ of the m4 group, eq. 9's A at P (3);
    //  4 → eq. 12's gravity inherits the sign (1);
    //  6 → eq. 12's A at P (1);
    // 10 → ½dM/dθ of eq. 6's m3 group (1);  11 → the same of its m_s group (1);
    // 14 → eq. 12 copies the cos² (1);
    // 15 → eq. 12 copies the term, ½dM/dθ of eq. 9's m3 group (2);
    // 16 → K1 = 3121.7079 is not R⁻¹BᵀP = 1000·3.121 (1).
    // Total 12. Not errata: eq. 2 (an approximation), B = [0, 1]ᵀ (a stated
    // convention), the crank as a bar in eq. 6 and a disc in eq. 9.
    let c = a.errata.counts;
    assert_eq!((c.errata, c.changing, c.consequences), (16, 2, 12), "\n{}", describe(a));
    assert_eq!((c.model_inconsistencies, c.approximations, c.conventions), (1, 1, 1), "\n{}", describe(a));
    assert!(a.errata.verdict.starts_with("16 errata, 2 of which change a published result; 12 consequences"), "{}", a.errata.verdict);
    // Worst first: the two that change a result lead.
    let sev: Vec<Severity> = a.errata.errata.iter().map(|e| e.severity).collect();
    assert!(sev.windows(2).all(|w| w[0].rank() <= w[1].rank()), "{sev:?}");
    assert_eq!(at(a, "eq. 18").number, 1);
    assert_eq!(at(a, "eq. 22, [1][1]").number, 2);
    assert!(at(a, "eq. 22, [1][1]").changes_result() && at(a, "eq. 18").changes_result());
    // Each consequence under its cause.
    assert_eq!(consequences(at(a, "eq. 22, [1][1]")), ["eq. 22"]);
    assert_eq!(consequences(at(a, "eq. 22, [1][2] and [2][1]")), ["eq. 23, K[1]"]);
    assert_eq!(consequences(at(a, "eq. 9, inertia.m4, term 3")), ["eq. 12, M.m4, term 3", "eq. 9", "eq. 9, velocity.m4"]);
    assert_eq!(consequences(at(a, "eq. 9, inertia.m3, term 2")), ["eq. 12, M.m3, term 2", "eq. 9, velocity.m3"]);
    assert_eq!(consequences(at(a, "eq. 9, gravity")), ["eq. 12, gravity"]);
    assert_eq!(consequences(at(a, "eq. 9, velocity.m4, term 7")), ["eq. 12, velocity.m4, term 7"]);
    assert_eq!(consequences(at(a, "eq. 6, inertia.m3, term 2")), ["eq. 6, velocity.m3"]);
    assert_eq!(consequences(at(a, "eq. 6, inertia.m_s, term 3")), ["eq. 6, velocity.m_s"]);
    assert_eq!(consequences(at(a, "eq. 12, gravity")), ["eq. 12"]);
    // One misprint at several places.
    let e = at(a, "eq. 12, gravity");
    let mut places = e.locations.clone();
    places.sort();
    assert_eq!(places, ["eq. 12, damping", "eq. 12, gravity", "eq. 12, input"]);
    assert_eq!(at(a, "eq. 6, velocity.m3").locations, ["eq. 6, velocity.m3", "eq. 6, velocity.m_s"]);
    assert_eq!(at(a, "eq. 12, velocity.m3").locations, ["eq. 12, velocity.m3", "eq. 12, velocity.m4"]);
    // The unit findings at a misprint's place are its evidence, not errata of their own.
    let e = at(a, "eq. 9, inertia.m4, term 3");
    assert!(e.evidence.iter().any(|x| x.kind == "units" && x.text.contains("kg·s^-2")), "{:?}", e.evidence);
    // Every finding is in exactly one erratum or note.
    let mut all: Vec<usize> = a.errata.errata.iter().flat_map(|e| e.findings.clone()).collect();
    all.extend(a.errata.approximations.iter().chain(&a.errata.conventions).chain(&a.errata.model_inconsistencies).map(|n| n.finding));
    all.sort_unstable();
    assert_eq!(all, (1..=a.findings.len()).collect::<Vec<_>>());
}

#[test]
fn eq2_is_a_correct_approximation_with_its_bound() {
    let a = paper();
    assert!(a.errata.errata.iter().all(|e| !e.locations.iter().any(|l| l == "eq. 2")), "eq. 2 is not an erratum");
    let n = &a.errata.approximations[0];
    assert_eq!(n.location, "eq. 2");
    // Independently: x4 − (l2 cos θ + √β) with the offset l3 + l4 − l3 removed is
    // l3 − l2² sin²θ/(2 l3) − √(l3² − l2² sin²θ), largest at sin²θ = 1 (θ = −π/2,
    // inside the course [−3π/4, −π/4]); the binomial remainder ≈ (l2 sinθ)⁴/(8 l3³).
    let (l2, l3) = (0.04f64, 0.2f64);
    let err = |t: f64| (l3 - l2 * l2 * t.sin().powi(2) / (2.0 * l3) - (l3 * l3 - l2 * l2 * t.sin().powi(2)).sqrt()).abs();
    let course = (0..=10_000).map(|k| -3.0 * std::f64::consts::FRAC_PI_4 + std::f64::consts::FRAC_PI_2 * k as f64 / 10_000.0);
    let bound = course.map(err).fold(0.0, f64::max);
    assert!((bound - l2.powi(4) / (8.0 * l3.powi(3))).abs() < 0.05 * bound, "{bound}");
    let text = n.evidence.join("\n");
    let shown = format!("at most {}", fmt6(bound));
    assert!(text.contains(&shown), "`{shown}` not in\n{text}");
    // Table 1's 0,056 is the stroke over the course: x4(−π/4) − x4(−3π/4) = √2·l2 = 0.056569.
    assert!((2f64.sqrt() * l2 - 0.056569).abs() < 5e-7);
    assert!(text.contains("= 0.056569 = √2·l2"), "{text}");
}

/// Seven significant digits, as the audit prints numbers (`4.082058e-5`).
fn fmt6(x: f64) -> String {
    let e = x.abs().log10().floor() as i32;
    format!("{:.6}e{}", x / 10f64.powi(e), e)
}

#[test]
fn b_is_a_convention_and_the_crank_is_modelled_twice() {
    let a = paper();
    let c = &a.errata.conventions[0];
    assert_eq!(c.location, "eq. 19, [2][1]");
    // U is the torque over M(P) = l2²(m2 + 2m3 + 2m4)/2 = 0.0024 kg·m².
    assert!(c.kind.contains("angular acceleration") && c.kind.contains("0.0024"), "{}", c.kind);
    let m = &a.errata.model_inconsistencies[0];
    assert!(m.evidence.iter().any(|x| x.contains("eq. 6") && x.contains("1/3") && x.contains("pivoted at its end")), "{:?}", m.evidence);
    assert!(m.evidence.iter().any(|x| x.contains("eq. 9") && x.contains("1/2") && x.contains("disc")), "{:?}", m.evidence);
    // Detected from the printed terms: the same number in both sections is no finding,
    // another one is named.
    let same = replace_after(&transcription(), "name = \"inertia.m2\"", "terms = [\"r2^2/3\"]", "terms = [\"r2^2/2\"]");
    assert!(run(&same).errata.model_inconsistencies.is_empty());
    let bar = replace_after(&transcription(), "id = \"9\"", "terms = [\"(l2^2/2)\"]", "terms = [\"(l2^2/12)\"]");
    let b = run(&bar);
    assert!(b.errata.model_inconsistencies[0].evidence.iter().any(|x| x.contains("1/12") && x.contains("about its centre")), "{:?}", b.errata.model_inconsistencies);
}

// ------------------------------------------------------------ planted faults

/// Plants `edits` (after, from, to) into the transcription and returns the
/// audit and the errata that are new (by their first place).
fn planted(edits: &[(&str, &str, &str)]) -> (Audit, Vec<Erratum>) {
    let mut text = transcription();
    for (after, from, to) in edits {
        text = replace_after(&text, after, from, to);
    }
    let a = run(&text);
    let old: Vec<String> = paper().errata.errata.iter().flat_map(|e| e.locations.clone()).collect();
    let new: Vec<Erratum> = a.errata.errata.iter().filter(|e| e.locations.iter().all(|l| !old.contains(l))).cloned().collect();
    (a, new)
}

const EQ9_M3_VELOCITY: &str = "id = \"9\"";
const EQ12: &str = "id = \"12\"";

#[test]
fn planted_sign_error_copied_into_eq12_is_one_erratum() {
    // eq. 9's m3 velocity bracket, 3rd term with a plus, and eq. 12's copy of it.
    let (a, new) = planted(&[(EQ9_M3_VELOCITY, "\"-l2^3*sin(theta2)^3/(2", "\"l2^3*sin(theta2)^3/(2"), (EQ12, "\"-l2^3*sin(x1)^3/(2", "\"l2^3*sin(x1)^3/(2")]);
    assert_eq!(new.len(), 1, "\n{}", describe(&a));
    let e = &new[0];
    assert_eq!(e.locations, ["eq. 9, velocity.m3, term 3"]);
    assert!(e.kind.contains("sign flipped"), "{}", e.kind);
    // The copy in eq. 12 and the ½·dM/dθ test of the group are under it.
    assert_eq!(consequences(e), ["eq. 12, velocity.m3, term 3", "eq. 9, velocity.m3"], "\n{}", describe(&a));
    assert_eq!(a.errata.counts.errata, paper().errata.counts.errata + 1);
}

#[test]
fn planted_swapped_symbol_copied_into_eq12_is_one_erratum() {
    // eq. 9's m3 velocity bracket, last term l2² → l3², and eq. 12's copy.
    let (a, new) = planted(&[(EQ9_M3_VELOCITY, "\"l2^2*sin(theta2)*cos(theta2)\",", "\"l3^2*sin(theta2)*cos(theta2)\","), (EQ12, "\"l2^2*sin(x1)*cos(x1)\",", "\"l3^2*sin(x1)*cos(x1)\",")]);
    assert_eq!(new.len(), 1, "\n{}", describe(&a));
    assert_eq!(new[0].locations, ["eq. 9, velocity.m3, term 6"]);
    assert!(new[0].kind.contains("swapped symbol"), "{}", new[0].kind);
    // The copy in eq. 12, and the ½·dM/dθ test of the group (its first cause in report order).
    assert_eq!(consequences(&new[0]), ["eq. 12, velocity.m3, term 6", "eq. 9, velocity.m3"], "\n{}", describe(&a));
    // eq. 12's own sign misprint stays one erratum, now found by the structure check alone.
    assert_eq!(at(&a, "eq. 12, velocity.m3").locations, ["eq. 12, velocity.m3", "eq. 12, velocity.m4"]);
}

#[test]
fn planted_dropped_term_copied_into_eq12_is_one_erratum() {
    // eq. 9's m3 velocity bracket loses its 4th term, and eq. 12's copy too.
    let (a, new) = planted(&[(EQ9_M3_VELOCITY, "  \"l2^3*sin(theta2)*cos(theta2)^2/beta^(1/2)\",\n", ""), (EQ12, "  \"l2^3*sin(x1)*cos(x1)^2/beta^(1/2)\",\n", "")]);
    assert_eq!(new.len(), 1, "\n{}", describe(&a));
    assert!(new[0].locations[0].starts_with("eq. 9, velocity.m3") && new[0].kind.contains("dropped term"), "{:?} {}", new[0].locations, new[0].kind);
    assert!(consequences(&new[0]).iter().any(|c| c.starts_with("eq. 12, velocity.m3")), "\n{}", describe(&a));
}

#[test]
fn planted_misprinted_p_with_its_gains_is_one_erratum() {
    // P22 3.1628 → 3.1682 and the gain K2 computed from it, 1000·3.1682.
    let (a, new) = planted(&[("id = \"22\"", "\"3.1628\"", "\"3.1682\""), ("id = \"23\"", "\"3162.8480\"", "\"3168.2000\"")]);
    assert_eq!(new.len(), 1, "\n{}", describe(&a));
    assert_eq!(new[0].locations, ["eq. 22, [2][2]"]);
    assert_eq!(consequences(&new[0]), ["eq. 23, K[2]"], "the gain is a symptom of the P misprint\n{}", describe(&a));
}

#[test]
fn planted_wrong_unit_is_one_erratum_with_its_evidence() {
    let (a, new) = planted(&[("symbol = \"g\"", "unit = \"m/s^2\"", "unit = \"m/s\"")]);
    assert_eq!(new.len(), 1, "\n{}", describe(&a));
    assert_eq!(new[0].locations, ["Table 1, g"]);
    assert_eq!(new[0].severity, Severity::Typo);
    assert!(new[0].evidence.iter().any(|x| x.kind == "units" && x.text.contains("gravity")), "{:?}", new[0].evidence);
    assert_eq!(a.errata.counts.consequences, paper().errata.counts.consequences);
}

// ------------------------------------------------------------ bad input

#[test]
fn malformed_matrices_are_errors_not_panics() {
    let t = transcription();
    let err = |text: &str| audit::audit_str(text, &papers()).err().map(|e| e.to_string()).unwrap_or_else(|| panic!("no error"));
    // Three gains for a state of two.
    let e = err(&replace_after(&t, "id = \"23\"", "gains = [\"3121.7079\", \"3162.8480\"]", "gains = [\"3121.7079\", \"3162.8480\", \"1\"]"));
    assert!(e.contains("equation 23") && e.contains("3 printed gains"), "{e}");
    // A Q of the wrong size.
    let e = err(&replace_after(&t, "id = \"20\"", "rows = [[\"10^4\", \"0\"], [\"0\", \"10^4\"]]", "rows = [[\"10^4\"]]"));
    assert!(e.contains("do not agree"), "{e}");
    // An empty R.
    let e = err(&replace_after(&t, "id = \"21\"", "rows = [[\"10^-3\"]]", "rows = [[]]"));
    assert!(e.contains("eq. 21") && e.contains("non-zero length"), "{e}");
    // A printed B without its input.
    let e = err(&replace_after(&t, "id = \"19\"", "input = [\"U\"]\n", ""));
    assert!(e.contains("equation 19") && e.contains("needs `input`"), "{e}");
}
