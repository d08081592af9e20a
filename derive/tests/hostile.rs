//! Hostile and mistaken input: every class of defect found by running a
//! few hundred malformed mechanism files through the pipeline has a test
//! here, and a seeded mutation fuzzer runs a bounded number of new cases.
//! Each case must end in a clear error that names the file and the key (or
//! in a valid derivation), never in a panic, a crash or a hang.
//!
//! Hangs are excluded by bounds on size and work ([`lagrangen_derive::limits`]),
//! tested as bounds, not as wall-clock times.

use std::path::{Path, PathBuf};

use lagrangen_derive::{ErrorKind, Model, ModelError, derive, limits};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

fn slider_crank() -> String {
    std::fs::read_to_string(models_dir().join("slider_crank.toml")).unwrap()
}

/// `slider_crank.toml` with `old` replaced by `new` (which must occur).
fn with(old: &str, new: &str) -> String {
    let base = slider_crank();
    assert!(base.contains(old), "the test's anchor `{old}` is not in slider_crank.toml");
    base.replacen(old, new, 1)
}

const PISTON: &str = "mass = \"m4\"\nposition = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]";

/// Loads and derives `text`: the derivation or the first error.
fn run(text: &str) -> Result<lagrangen_derive::Derivation, ModelError> {
    let path = Path::new("hostile.toml");
    let m = Model::from_str(text, path)?;
    derive(&m)
}

/// The error of `text`, checked to name the file, `key` and `message`.
#[track_caller]
fn fails(text: &str, key: &str, message: &str) -> ModelError {
    let e = match run(text) {
        Ok(_) => panic!("accepted; expected an error at `{key}` saying `{message}`"),
        Err(e) => e,
    };
    let shown = e.to_string();
    assert!(shown.starts_with("hostile.toml"), "the error does not name the file: {shown}");
    assert!(e.key.contains(key), "error at key `{}`, expected `{key}`: {shown}", e.key);
    assert!(shown.contains(message), "expected `{message}` in: {shown}");
    assert_ne!(e.kind, ErrorKind::Symbolica, "an internal error: {shown}");
    e
}

#[test]
fn rational_overflow_is_an_error_with_the_key() {
    // 1e7·m4 at 1e7·l2·cos θ: the kinetic energy's coefficient is 1e21 > 2^63.
    let text = with(PISTON, "mass = \"1e7*m4\"\nposition = [\"1e7*l2*cos(theta) + sqrt(beta)\", \"0\"]");
    let e = fails(&text, "body[2]", "64-bit");
    assert_eq!(e.kind, ErrorKind::Unsupported);
    // And exact integers in the file are read exactly: 10^13 is not a float.
    run(&with(PISTON, "mass = \"1e13*m4/10000000000000\"\nposition = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]")).unwrap();
}

#[test]
fn overflow_inside_exact_arithmetic_never_panics() {
    use lagrangen_derive::{Expr, Rational, algebra::expr};
    let big = Expr::rat(Rational::int(i64::MAX / 2 + 1));
    expr::take_overflow();
    let p = Expr::mul(vec![big.clone(), big.clone(), Expr::sym("x")]);
    assert!(expr::take_overflow(), "the overflow was not recorded");
    // The unfolded product keeps its value: both numbers are still there.
    assert!(matches!(&p, Expr::Mul(v) if v.len() == 3), "{p}");
    let s = Expr::add(vec![big.clone(), big.clone(), big]);
    assert!(expr::take_overflow());
    assert!(matches!(&s, Expr::Add(v) if v.len() >= 2), "{s}");
}

#[test]
fn deep_nesting_of_each_kind_is_bounded() {
    let calls = format!("{}theta{}", "sin(".repeat(300), ")".repeat(300));
    fails(&with(PISTON, &format!("mass = \"m4\"\nposition = [\"l2*{calls}\", \"0\"]")), "body[2].position[0]", "nested more than 32 levels");
    let sums = format!("{}m4{}", "m4*(1/2 + ".repeat(200), ")".repeat(200));
    fails(&with("mass = \"m4\"", &format!("mass = \"{sums}\"")), "body[2].mass", "nested more than 32 levels");
    let hundred = format!("{}sin(theta){}", "(1/2 + ".repeat(100), ")".repeat(100));
    fails(&with(PISTON, &format!("mass = \"m4\"\nposition = [\"l2*{hundred}\", \"0\"]")), "body[2].position[0]", "nested");
    let powers = vec!["l2"; 100].join("^");
    fails(&with("expr = \"l3 - l2\"", &format!("expr = \"l3 - {powers}\"")), "requirement[0].expr", "nested");
    let signs = format!("{}l2", "-".repeat(100));
    fails(&with("expr = \"l3 - l2\"", &format!("expr = \"l3 + {signs}\"")), "requirement[0].expr", "nested");
}

#[test]
fn large_expressions_are_bounded_by_size_not_time() {
    // A thousand distinct terms: refused by the node bound before any algebra.
    let wide = (1..=1000).map(|k| format!("cos({k}*theta)")).collect::<Vec<_>>().join("+");
    assert!(wide.len() <= limits::MAX_EXPR_CHARS, "this case must reach the node bound, not the text bound");
    fails(&with("position = [\"0\", \"0\"]", &format!("position = [\"l2*({wide})\", \"0\"]")), "body[0].position[0]", "too large");
    // 200 000 terms: refused by the text bound, without parsing.
    let huge = (1..=200_000).map(|k| format!("cos({k}*theta)/{k}")).collect::<Vec<_>>().join(" + ");
    let e = fails(&with("position = [\"0\", \"0\"]", &format!("position = [\"l2*({huge})\", \"0\"]")), "body[0].position[0]", "characters long");
    assert!(e.to_string().len() < 2_000, "the error quotes the whole expression");
    // An expansion that would explode: refused by the bound on expanded terms.
    let sum = (1..=12).map(|k| format!("l2*cos({k}*theta)/{k}")).collect::<Vec<_>>().join(" + ");
    let e = fails(&with(PISTON, &format!("mass = \"m4\"\nposition = [\"({sum})^6/l2^5\", \"0\"]")), "body[2]", "terms");
    assert_eq!(e.kind, ErrorKind::Limit);
}

#[test]
fn huge_exponents_and_the_exponent_wrap_are_refused() {
    fails(&with(PISTON, "mass = \"m4\"\nposition = [\"l2*(2 + cos(theta))^-1000000\", \"0\"]"), "body[2].position[0]", "exponent `-1000000`");
    // 2^32 + 1 once wrapped to 1 in the unit check.
    fails(&with("expr = \"l3 - l2\"", "expr = \"l3 - l2^4294967297\""), "requirement[0].expr", "exponent `4294967297`");
    // In units too: powers are bounded before any arithmetic on them.
    fails(&with("unit = \"kg\"\npositive = true\ndescription = \"crank mass\"", "unit = \"kg^2147483647*kg\"\npositive = true\ndescription = \"crank mass\""), "parameter[0].unit", "out of range");
    fails(&with("unit = \"kg\"\npositive = true\ndescription = \"crank mass\"", "unit = \"kg^4294967297\"\npositive = true\ndescription = \"crank mass\""), "parameter[0].unit", "not an integer power");
    // A product of powers within the bound that symbolica combines beyond it.
    fails(&with("expr = \"l3 - l2\"", "expr = \"l3 - ((l2^60)^60)^(1/3600)\""), "requirement[0].expr", "exponent");
}

#[test]
fn directions_must_be_finite_unit_vectors() {
    fails(&with("direction = [0.0, -1.0]", "direction = [nan, nan]"), "gravity.direction", "unit vector");
    fails(&with("direction = [0.0, -1.0]", "direction = [inf, 0.0]"), "gravity.direction", "unit vector");
    fails(&with("direction = [0.0, -1.0]", "direction = [0.0, -1.0, 0.0]"), "gravity.direction", "exactly two entries");
    fails(&with("direction = [\"-1\", \"0\"]", "direction = [\"0\", \"0\"]"), "input[1].direction", "its length is 0");
    fails(&with("direction = [\"-1\", \"0\"]", "direction = [\"-2\", \"0\"]"), "input[1].direction", "its length is 2");
    // A direction that turns with the mechanism is fine when it is a unit vector…
    run(&with("direction = [\"-1\", \"0\"]", "direction = [\"-cos(theta)\", \"sin(theta)\"]")).unwrap();
    // …and refused where it is not.
    fails(&with("direction = [\"-1\", \"0\"]", "direction = [\"cos(theta)\", \"cos(theta)\"]"), "input[1].direction", "unit vector");
}

#[test]
fn arrays_have_exactly_their_length() {
    fails(&with("position = [\"0\", \"0\"]", "position = [\"0\", \"0\", \"l2\"]"), "body[0].position", "found 3");
    fails(&with("position = [\"0\", \"0\"]", "position = [\"0\"]"), "body[0].position", "found 1");
    fails(&with("point = [\"l2*cos(theta) + sqrt(beta)\", \"0\"]", "point = [\"l2\", \"0\", \"0\"]"), "input[1].point", "found 3");
    fails(&with("q = [\"-pi/2\"]", "q = [\"-pi/2\", \"0\"]"), "equilibrium[0].q", "");
}

#[test]
fn each_non_finite_literal_is_reported_as_what_it_is() {
    for (lit, message) in [
        ("1/0", "division by zero in `1/0`"),
        ("0^-1", "division by zero in `0^-1`"),
        ("0/0", "`0/0` is undefined"),
        ("tan(pi/2)", "`tan(pi/2)` is infinite"),
        ("log(0)", "`log(0)` is -infinity"),
        ("1e400", "the number `1e400` is out of range"),
        ("sqrt(-1)", "`sqrt(-1)` is not real"),
    ] {
        let text = with("inertia = \"m3*l3^2/12\"", &format!("inertia = \"m3*l3^2/12 + {lit}*m3*l3^2\""));
        let e = fails(&text, "body[1].inertia", message);
        let shown = e.to_string();
        for dump in ["Infinity", "Float(", "Serialized", "Indeterminate", "use exact rationals"] {
            assert!(!shown.contains(dump), "{lit}: an internal dump in the message: {shown}");
        }
    }
    // Division by zero that only appears once simplified.
    fails(&with("inertia = \"m3*l3^2/12\"", "inertia = \"m3*l3^2/(l3 - l3)\""), "body[1].inertia", "divides by zero");
    // Non-finite values in TOML numbers.
    fails(&with("value = 1.0", "value = inf"), "parameter[0].value", "non-finite");
    fails(&with("value = 1.0", "value = nan"), "parameter[0].value", "non-finite");
    // An infinite range.
    let ranged = with("unit = \"rad\"\ndescription = \"crank angle", "unit = \"rad\"\nrange = [\"0\", \"1e400\"]\ndescription = \"crank angle");
    fails(&ranged, "coordinate[0].range", "out of range");
}

#[test]
fn equilibria_are_judged_relative_to_their_magnitudes() {
    // −π/2 − 2π·10¹² is P: accepted, at any angle offset.
    let d = run(&with("q = [\"-pi/2\"]", "q = [\"-pi/2 - 2*pi*10^12\"]")).unwrap();
    let a = &d.linearizations[0].a_values;
    // The same A as at −π/2 (independently: at −π/2 alone).
    let d0 = run(&slider_crank()).unwrap();
    for (r, r0) in a.iter().zip(&d0.linearizations[0].a_values) {
        for (x, x0) in r.iter().zip(r0) {
            assert!((x - x0).abs() <= 1e-9 * x0.abs().max(1.0), "A at the far offset: {x} vs {x0}");
        }
    }
    // 0.1 rad away from it is not an equilibrium, at the same offset.
    fails(&with("q = [\"-pi/2\"]", "q = [\"-pi/2 + 1/10 - 2*pi*10^12\"]"), "equilibrium[0].q", "is not an equilibrium");
    // Nor 1e-6 rad away, near the origin.
    fails(&with("q = [\"-pi/2\"]", "q = [\"-pi/2 + 1/1000000\"]"), "equilibrium[0].q", "is not an equilibrium");
}

#[test]
fn control_characters_and_bidi_overrides_are_rejected_in_names_and_escaped_in_text() {
    fails(&with("name = \"m2\"", "name = \"m2\\u202e\""), "parameter[0].name", "");
    fails(&with("name = \"m2\"", "name = \"m\\u001b2\""), "parameter[0].name", "");
    // In descriptions: kept, escaped.
    let m = Model::from_str(&with("description = \"crank mass\"", "description = \"crank \\u202emass\\u001b[31m\""), Path::new("x.toml")).unwrap();
    let p = m.parameters.iter().find(|p| p.name == "m2").unwrap();
    assert_eq!(p.description, "crank \\u{202e}mass\\u{001b}[31m");
    assert!(!p.description.chars().any(lagrangen_derive::text::is_unsafe));
    // In a requirement's message, which reaches the terminal.
    let text = with("expr = \"l3 - l2\"", "expr = \"l2 - l3\"").replace("message = \"the rod", "message = \"\\u001b[31mRED\\u001b[0m the rod");
    let e = fails(&text, "requirement[0]", "RED");
    assert!(!e.to_string().contains('\u{1b}'), "a raw escape reaches the terminal: {e}");
}

#[test]
fn real_mechanisms_stay_far_inside_the_limits() {
    // The 20-link pendulum on a cart: every input expression and every
    // expansion of its derivation within a small fraction of the bounds.
    let text = lagrangen_derive::model::pendulum::n_link_pendulum(20, true).unwrap();
    let raw: toml::Value = toml::from_str(&text).unwrap();
    let mut exprs = Vec::new();
    collect_strings(&raw, &mut exprs);
    let (mut nodes, mut depth) = (0, 0);
    for s in &exprs {
        if let Ok((n, d)) = limits::text_size(s) {
            nodes = nodes.max(n);
            depth = depth.max(d);
        }
    }
    assert!(nodes > 0 && nodes * 4 <= limits::MAX_EXPR_NODES, "largest expression: {nodes} nodes");
    assert!(depth * 4 <= limits::MAX_NESTING, "deepest expression: {depth} levels");
    let d = run(&text).unwrap();
    let peak = d.timings.peak_expanded_terms;
    eprintln!(
        "20-link pendulum on a cart: largest expression {nodes} nodes (limit {}), nesting {depth} (limit {}), \
         peak expansion bound {peak:.0} terms (limit {:.0})",
        limits::MAX_EXPR_NODES,
        limits::MAX_NESTING,
        limits::MAX_EXPANDED_TERMS
    );
    assert!(peak > 100.0 && peak * 20.0 <= limits::MAX_EXPANDED_TERMS, "peak expansion bound {peak}");
}

fn collect_strings(v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::String(s) => out.push(s.clone()),
        toml::Value::Array(a) => a.iter().for_each(|x| collect_strings(x, out)),
        toml::Value::Table(t) => t.values().for_each(|x| collect_strings(x, out)),
        _ => {}
    }
}

/// The project's seeded generator, so that every failure is reproducible
/// from its seed.
use lagrangen_runtime::rng::SplitMix64 as Rng;

/// Fragments that have broken parsers and algebra before.
const HOSTILE: &[&str] = &[
    "1/0", "0/0", "0^-1", "tan(pi/2)", "log(0)", "1e400", "1e-400", "1e13", "sqrt(-1)", "asin(2)", "nan", "inf",
    "^4294967297", "^-1000000", "^(1/3)", "((((", "))))", "sin(sin(sin(sin(theta))))", "*", "--", "**", ",", "",
    "theta_dot", "x", "pi", "e", "exp(1000)", "l2^64", "(l3-l3)", "\u{202e}", "\u{1b}[2J", "\"", "\\", "\n",
    "[", "]", "=", "99999999999999999999999999999999999999999", "0.000000000000000000000000000000000001",
];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut s = text.to_string();
    for _ in 0..1 + rng.below(3) {
        match rng.below(5) {
            // Replace the content of a quoted string with a hostile fragment.
            0 | 1 => {
                let quotes: Vec<usize> = s.match_indices('"').map(|(i, _)| i).collect();
                if quotes.len() >= 2 {
                    let k = rng.below(quotes.len() / 2) * 2;
                    let (a, b) = (quotes[k] + 1, quotes[k + 1]);
                    let frag = HOSTILE[rng.below(HOSTILE.len())];
                    let keep = if rng.below(2) == 0 { s[a..b].to_string() } else { String::new() };
                    s.replace_range(a..b, &format!("{keep}{frag}"));
                }
            }
            // Insert a fragment at a random character boundary.
            2 => {
                let mut at = rng.below(s.len() + 1);
                while !s.is_char_boundary(at) {
                    at -= 1;
                }
                s.insert_str(at, HOSTILE[rng.below(HOSTILE.len())]);
            }
            // Delete or duplicate a line.
            3 => {
                let mut lines: Vec<&str> = s.lines().collect();
                if !lines.is_empty() {
                    let k = rng.below(lines.len());
                    if rng.below(2) == 0 {
                        lines.remove(k);
                    } else {
                        lines.insert(k, lines[k]);
                    }
                }
                s = lines.join("\n");
            }
            // Change a number.
            _ => {
                let digits: Vec<usize> = s.char_indices().filter(|(_, c)| c.is_ascii_digit()).map(|(i, _)| i).collect();
                if !digits.is_empty() {
                    let at = digits[rng.below(digits.len())];
                    let rep = ["0", "9", "-1", "1e30", "nan"][rng.below(5)];
                    s.replace_range(at..at + 1, rep);
                }
            }
        }
    }
    s
}

/// Seeded mutations of every committed model through parse and derive:
/// each must give a derivation or a clear error, never a panic (which
/// [`lagrangen_derive::algebra::sym::run`] would turn into an internal error). A
/// crash it finds becomes a case in the tests above.
#[test]
fn seeded_mutation_fuzz() {
    let cases: usize = std::env::var("LAGRANGEN_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(240);
    let seed: u64 = std::env::var("LAGRANGEN_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5EED);
    let mut files: Vec<(String, String)> = std::fs::read_dir(models_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    files.sort();
    let mut rng = Rng::new(seed);
    let (mut ok, mut errors) = (0, 0);
    for case in 0..cases {
        let (name, text) = &files[rng.below(files.len())];
        let mutated = mutate(text, &mut rng);
        match run(&mutated) {
            Ok(_) => ok += 1,
            Err(e) => {
                errors += 1;
                let shown = e.to_string();
                assert!(
                    e.kind != ErrorKind::Symbolica,
                    "case {case} (seed {seed}, from {name}): an internal error:\n{shown}\n--- input ---\n{mutated}"
                );
                assert!(shown.starts_with("hostile.toml"), "case {case}: the error does not name the file: {shown}");
                assert!(!shown.contains('\u{1b}') && !shown.contains('\u{202e}'), "case {case}: raw control text: {shown}");
                assert!(
                    !e.key.is_empty() || matches!(e.kind, ErrorKind::Toml | ErrorKind::Structure),
                    "case {case} (from {name}): no key in: {shown}\n--- input ---\n{mutated}"
                );
            }
        }
    }
    // Both outcomes occur: the mutations are neither all fatal nor all harmless.
    assert!(ok > cases / 20 && errors > cases / 2, "{ok} derived, {errors} refused");
}

/// A file that is not UTF-8 is refused with the line, the column and the
/// byte offset of its first bad byte, and the byte, not with the standard
/// library's "stream did not contain valid UTF-8".
#[test]
fn a_file_that_is_not_utf8_names_the_line_column_and_byte() {
    let dir = std::env::temp_dir().join(format!("lagrangen-hostile-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.toml");
    // "description = \"Kolben\xfcberhitzung\"" on line 2 (Latin-1 ü), after a
    // line with two-byte UTF-8 characters so that columns count characters.
    let mut bytes = "name = \"m\" # Ü é\n".as_bytes().to_vec();
    bytes.extend_from_slice(b"description = \"Kolben\xfcberhitzung\"\n");
    std::fs::write(&path, &bytes).unwrap();
    let e = Model::load(&path).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Io);
    assert_eq!(e.file, path);
    let offset = "name = \"m\" # Ü é\n".len() + "description = \"Kolben".len();
    for part in ["not UTF-8", "0xfc", "line 2", "column 22", &format!("byte offset {offset}")] {
        assert!(e.message.contains(part), "`{part}` missing from: {e}");
    }
    assert!(!e.to_string().contains("stream did not contain"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A body position with a pole inside the coordinate's range (tan at
/// θ = ±π/2, inside the crank's full turn) is refused by the domain check
/// with the key, the expression and the angle of the pole, not by the
/// exact arithmetic later with neither.
#[test]
fn a_pole_of_tan_in_a_body_position_names_the_key_and_the_angle() {
    let e = fails(&with(PISTON, "mass = \"m4\"\nposition = [\"l2*tan(theta)\", \"0\"]"), "body[2].position[0]", "tan is infinite");
    assert_eq!(e.kind, ErrorKind::Domain);
    assert_eq!(e.expr.as_deref(), Some("l2*tan(theta)"));
    let shown = e.to_string();
    assert!(shown.contains("theta = -1.570796"), "the angle of the first pole in the sweep from -π: {shown}");
    assert!(!shown.contains("1/(l2 - l2)"), "{shown}");
    // With the range short of the poles, the domain check passes, and the
    // equilibrium P at θ = −π/2 sits on one: the exact arithmetic there is
    // refused at the equilibrium's key, naming the quantity.
    let limited = with(PISTON, "mass = \"m4\"\nposition = [\"l2*tan(theta)\", \"0\"]").replacen("name = \"theta\"\n", "name = \"theta\"\nrange = [\"-1\", \"1\"]\n", 1);
    let e = fails(&limited, "equilibrium[0].q", "at the equilibrium `p`");
    assert_eq!(e.expr.as_deref(), Some("[\"-pi/2\"]"));
    assert!(e.message.contains("M[0][0]") && e.message.contains("infinite"), "{e}");
}

/// The crank's `[[drawing]]` of slider_crank.toml, the anchor of the
/// drawing cases.
const CRANK_DRAWING: &str = "kind = \"segment\"\nlabel = \"crank\"\npoints = [[\"0\", \"0\"], [\"l2*cos(theta)\", \"l2*sin(theta)\"]]";

#[test]
fn hostile_drawings_name_the_key_and_the_expression() {
    let draw = |body: &str| with(CRANK_DRAWING, body);
    // An unknown kind names the kinds there are.
    let e = fails(&draw("kind = \"circle\"\npoints = [[\"0\", \"0\"]]"), "drawing[1].kind", "expected one of point, segment, polyline");
    assert_eq!(e.expr.as_deref(), Some("circle"));
    // Each kind takes its number of points.
    fails(&draw("kind = \"segment\"\npoints = [[\"0\", \"0\"]]"), "drawing[1].points", "a segment takes exactly two points, this one has 1");
    fails(&draw("kind = \"point\"\npoints = []"), "drawing[1].points", "a point takes exactly one point, this one has 0");
    fails(&draw("kind = \"polyline\"\npoints = [[\"0\", \"0\"]]"), "drawing[1].points", "two or more points");
    // A point is [x, y].
    fails(&draw("kind = \"point\"\npoints = [[\"0\", \"0\", \"0\"]]"), "drawing[1].points[0]", "exactly two entries [x, y]");
    // Its entries are lengths: an angle, a mass or a velocity is refused, naming the expression.
    let e = fails(&draw("kind = \"point\"\npoints = [[\"theta\", \"0\"]]"), "drawing[1].points[0][0]", "a drawn point must have unit m");
    assert_eq!(e.expr.as_deref(), Some("theta"));
    assert_eq!(e.kind, ErrorKind::Dimension);
    fails(&draw("kind = \"point\"\npoints = [[\"l2\", \"l2 + m3\"]]"), "drawing[1].points[0][1]", "the term `m3` has unit");
    fails(&draw("kind = \"point\"\npoints = [[\"l2*theta_dot\", \"0\"]]"), "drawing[1].points[0][0]", "unknown symbol `theta_dot`");
    fails(&draw("kind = \"point\"\npoints = [[\"l2*sin(\", \"0\"]]"), "drawing[1].points[0][0]", "");
    fails(&draw("kind = \"point\"\npoints = [[\"nope\", \"0\"]]"), "drawing[1].points[0][0]", "unknown symbol `nope`");
    // A missing or unknown field is the TOML reader's error, naming the table.
    fails(&draw("points = [[\"0\", \"0\"]]"), "", "kind");
    fails(&draw("kind = \"point\"\npoints = [[\"0\", \"0\"]]\ncolour = \"red\""), "", "colour");
    // The whole drawing is bounded.
    let many = vec!["[\"0\", \"0\"]"; limits::MAX_DRAWING_POINTS + 1].join(", ");
    fails(&draw(&format!("kind = \"polyline\"\npoints = [{many}]")), "drawing", "more than the limit");
    // A label is free text: control characters are made inert, not refused.
    let d = run(&draw("kind = \"point\"\nlabel = \"a\\u001b[31mred\"\npoints = [[\"0\", \"0\"]]")).unwrap();
    assert!(!d.drawing.shapes[1].label.contains('\u{1b}'), "{:?}", d.drawing.shapes[1].label);
}

#[test]
fn a_model_without_a_drawing_draws_each_body_at_its_centre() {
    let base = slider_crank();
    let cut = base.find("\n# The drawing").expect("slider_crank.toml ends with its drawing");
    let d = run(&base[..cut]).unwrap();
    assert!(!d.drawing.declared);
    let labels: Vec<&str> = d.drawing.shapes.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["crank", "rod", "piston"]);
    assert!(d.drawing.shapes.iter().all(|s| s.kind == lagrangen_runtime::ShapeKind::Point && s.points.len() == 1));
}

#[test]
fn parameter_bounds_are_checked_and_named() {
    // l2 is parameter[3] of slider_crank.toml, declared positive.
    fails(&with("value = 0.04", "value = -0.04"), "parameter[3].value", "parameter `l2` = -0.04: must be positive");
    fails(&with("value = 0.04", "value = 0"), "parameter[3].value", "must be positive");
    fails(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmin = 0.05"), "parameter[3].value", "must be above min = 0.05");
    fails(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmax = 0.01"), "parameter[3].value", "must be below max = 0.01");
    fails(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmin = 0.1\nmax = 0.02"), "parameter[3].min", "no value lies above 0.1 and below 0.02");
    fails(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmin = nan"), "parameter[3].min", "not a finite number");
    fails(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmax = -inf"), "parameter[3].max", "not a finite number");
    // positive with a max at or below zero is empty.
    fails(&with("value = 9.8", "value = 9.8\npositive = true\nmax = 0"), "parameter[5].max", "no value lies above 0 and below 0");
    // A bound of the wrong type is a TOML error naming the line.
    let e = run(&with("value = 9.8", "value = 9.8\npositive = \"yes\"")).unwrap_err();
    assert!(e.to_string().contains("(line 66)") && e.to_string().contains("expected a boolean"), "{e}");
    // Bounds become requirements, in order, before the file's own.
    let m = Model::from_str(&with("value = 0.04\nunit = \"m\"", "value = 0.04\nunit = \"m\"\nmin = 0.01\nmax = 0.1"), Path::new("hostile.toml")).unwrap();
    let texts: Vec<String> = m.requirements.iter().map(|r| r.message.clone()).collect();
    assert_eq!(
        texts[..7],
        [
            "parameter `m2` must be positive",
            "parameter `m3` must be positive",
            "parameter `m4` must be positive",
            "parameter `l2` must be positive",
            "parameter `l2` must be above 0.01 m",
            "parameter `l2` must be below 0.1 m",
            "parameter `l3` must be positive",
        ],
        "{texts:?}"
    );
}

fn closed(file: &str) -> String {
    std::fs::read_to_string(models_dir().join("closed").join(file)).unwrap()
}

/// Loads `text` (no derivation): the model's first error, checked to name
/// the file, `key` and `message`.
#[track_caller]
fn refused(text: &str, key: &str, message: &str) -> ModelError {
    let e = Model::from_str(text, Path::new("hostile.toml")).expect_err("accepted");
    let shown = e.to_string();
    assert!(shown.starts_with("hostile.toml"), "the error does not name the file: {shown}");
    assert!(e.key.contains(key), "error at key `{}`, expected `{key}`: {shown}", e.key);
    assert!(shown.contains(message), "expected `{message}` in: {shown}");
    e
}

#[test]
fn constraints_and_their_marking_are_checked() {
    let sc = closed("slider_crank_closed.toml");
    let f = |old: &str, new: &str| {
        assert!(sc.contains(old), "anchor `{old}`");
        sc.replacen(old, new, 1)
    };
    // Both committed closed chains load.
    Model::from_str(&sc, Path::new("hostile.toml")).unwrap();
    Model::from_str(&closed("four_bar.toml"), Path::new("hostile.toml")).unwrap();
    // As many dependent coordinates as constraints.
    let independent_phi = f("dependent = true\n", "").replacen("start = \"0\"\n", "", 1);
    refused(&independent_phi, "constraint", "1 constraints but 0 dependent coordinates (none)");
    refused(&f("[[constraint]]\nname = \"pin_on_axis\"", "[[constraint]]\nname = \"again\"\nexpr = \"phi\"\n\n[[constraint]]\nname = \"pin_on_axis\""), "constraint", "2 constraints but 1 dependent coordinates (phi)");
    // The expression: its symbols, its syntax and one unit.
    let e = refused(&f("expr = \"l2*sin(theta) + l3*sin(phi)\"", "expr = \"l2*sin(theta) + phi_dot\""), "constraint[0].expr", "unknown symbol `phi_dot`");
    assert_eq!(e.expr.as_deref(), Some("l2*sin(theta) + phi_dot"));
    refused(&f("expr = \"l2*sin(theta) + l3*sin(phi)\"", "expr = \"l2*sin(theta) + (phi\""), "constraint[0].expr", "");
    let e = refused(&f("expr = \"l2*sin(theta) + l3*sin(phi)\"", "expr = \"l2*sin(theta) + phi\""), "constraint[0].expr", "");
    assert_eq!(e.kind, ErrorKind::Dimension, "{e}");
    // Names share the namespace; keys are known.
    refused(&f("name = \"pin_on_axis\"", "name = \"theta\""), "constraint[0].name", "already used");
    refused(&f("start = \"0\"", "start = \"0\"\nstiff = true"), "", "stiff");
    // A start only on a dependent coordinate, finite.
    refused(&f("description = \"crank angle from the cylinder axis (theta_2 in the paper)\"", "description = \"crank\"\nstart = \"1\""), "coordinate[0].start", "only a dependent coordinate");
    refused(&f("start = \"0\"", "start = \"1/0*l2\""), "coordinate[1].start", "");
    // Equilibria need the tangent-space linearization, not there yet.
    refused(&format!("{sc}\n[[equilibrium]]\nname = \"p\"\nq = [\"0\", \"0\"]\n"), "equilibrium", "cannot declare [[equilibrium]]s yet");
    // Marking the crank dependent: sin(phi) = -l2/l3 sin(theta) has no solution
    // theta for the rod's angles beyond asin(l2/l3); the configuration is named.
    let swapped = independent_phi.replacen("unit = \"rad\"\ndescription = \"crank angle", "unit = \"rad\"\ndependent = true\ndescription = \"crank angle", 1);
    let e = refused(&swapped, "constraint[0].expr", "cannot be solved near theta = ");
    assert!(e.to_string().contains("`pin_on_axis`"), "{e}");
}

#[test]
fn a_four_bar_at_a_change_point_is_refused_with_the_configuration() {
    // b - c = d - a: at theta2 = 0 the coupler and rocker fold onto one line.
    let fb = closed("four_bar.toml").replacen("value = 0.25\nunit = \"m\"\ndescription = \"rocker length\"", "value = 0.15\nunit = \"m\"\ndescription = \"rocker length\"", 1);
    // The Grashof requirement says so first.
    refused(&fb, "requirement[1].expr", "Grashof: the coupler and rocker fold");
    // Without it, the marking's check finds the singular configuration.
    let without = fb.replacen("[[requirement]]\nexpr = \"d - a - b + c\"", "[[requirement]]\nexpr = \"1 + 0*(d - a - b + c)\"", 1);
    let e = refused(&without, "constraint[", "is singular at theta2 = 0.000000");
    assert!(e.to_string().contains("dependent coordinates (theta3, theta4)"), "{e}");
}
