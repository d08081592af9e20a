//! The printed forms (`lagrangen derive`, the LaTeX document, the generated
//! doc comments): their term counts against the textbook forms, and an
//! exact proof, independent of the minimizer, that each printed form
//! equals the derived expression.
//!
//! The proof maps both sides onto a parametrization of the side
//! relations' variety, where the relations hold identically:
//! sin x = 2t/(1 + t²), cos x = (1 − t²)/(1 + t²) for every angle x (angle
//! sums expanded first), √d = R for every polynomial definition d (so d =
//! R²), and the parameter p that d holds as a pure square (l3² in
//! β = l3² − l2²·sin²θ) eliminated by p² = R² + (p² − d)(t), which needs
//! only even powers of p. symbolica's `together().cancel()` of the
//! difference must then give exactly 0.

use std::path::Path;

use lagrangen_derive::readable::{Readable, group_by};
use lagrangen_derive::report::latex::{LINE_EM, equations, tex_width};
use lagrangen_derive::{Derivation, Expr, Func, Model, Rational, algebra::sym, derive};

fn load(name: &str) -> Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(format!("{name}.toml"));
    derive(&Model::load(&path).unwrap()).unwrap()
}

fn from_text(text: &str) -> Derivation {
    derive(&Model::from_str(text, Path::new("arm.toml")).unwrap_or_else(|e| panic!("{e}"))).unwrap()
}

fn parse(s: &str) -> Expr {
    sym::parse_expr(s).unwrap()
}

/// Terms of each mass group of `e` in its printed form, by mass name.
fn counts(r: &Readable, e: &Expr) -> Vec<(String, usize)> {
    r.groups(e).into_iter().map(|(k, c)| (k.to_string(), c.terms().len())).collect()
}

// ---- the independent proof -------------------------------------------------

/// sin and cos of sums and negations in single angles (test-local).
fn angles_apart(e: &Expr) -> Expr {
    fn trig(f: Func, a: &Expr) -> Expr {
        match a {
            Expr::Add(v) => {
                let (x, y) = (&v[0], Expr::add(v[1..].to_vec()));
                let (sx, cx, sy, cy) = (trig(Func::Sin, x), trig(Func::Cos, x), trig(Func::Sin, &y), trig(Func::Cos, &y));
                if f == Func::Sin {
                    Expr::add(vec![Expr::mul(vec![sx, cy]), Expr::mul(vec![cx, sy])])
                } else {
                    Expr::add(vec![Expr::mul(vec![cx, cy]), Expr::mul(vec![Expr::num(-1), sx, sy])])
                }
            }
            Expr::Mul(v) if matches!(&v[0], Expr::Num(r) if r.num < 0) => {
                let Expr::Num(r) = &v[0] else { unreachable!() };
                let mut f2 = v.to_vec();
                f2[0] = Expr::rat(Rational::new(-r.num, r.den));
                let x = Expr::mul(f2);
                if f == Func::Sin { Expr::mul(vec![Expr::num(-1), trig(Func::Sin, &x)]) } else { trig(Func::Cos, &x) }
            }
            other => Expr::fun(f, other.clone()),
        }
    }
    match e {
        Expr::Add(v) => Expr::add(v.iter().map(angles_apart).collect()),
        Expr::Mul(v) => Expr::mul(v.iter().map(angles_apart).collect()),
        Expr::Pow(b, p) => Expr::pow(angles_apart(b), *p),
        Expr::Fun(f @ (Func::Sin | Func::Cos), a) => trig(*f, a),
        Expr::Fun(f, a) => Expr::fun(*f, angles_apart(a)),
        other => other.clone(),
    }
}

/// The variety's parametrization (see the module documentation).
struct Variety {
    /// Definition name, its root symbol, the eliminated parameter and its square in t and R.
    defs: Vec<(String, Expr, String, Expr)>,
}

impl Variety {
    fn new(d: &Derivation) -> Variety {
        let mut defs = Vec::new();
        for (name, value) in &d.definitions {
            // A polynomial definition with a term c·p² (p a parameter).
            let Some(value) = lagrangen_derive::algebra::poly::expand(value) else { continue };
            let pure = value.terms().iter().find_map(|t| match t {
                Expr::Pow(b, e) if *e == Rational::int(2) => match &**b {
                    Expr::Sym(p) if d.model.parameters.iter().any(|x| x.name == p.as_str()) => Some((p.to_string(), Rational::ONE)),
                    _ => None,
                },
                _ => None,
            });
            let Some((p, _)) = pure else { continue };
            let root = Expr::sym(&format!("zz_root_{name}"));
            // p² = R² − (value − p²).
            let square = Expr::pow(Expr::sym(&p), Rational::int(2));
            let rest = Expr::add(value.terms().iter().filter(|t| **t != square).cloned().collect());
            let p2 = Expr::add(vec![Expr::pow(root.clone(), Rational::int(2)), Expr::mul(vec![Expr::num(-1), rest])]);
            defs.push((name.clone(), root, p, p2));
        }
        Variety { defs }
    }

    /// `e` on the parametrization.
    fn map(&self, e: &Expr) -> Expr {
        let e = angles_apart(e);
        let e = self.map_defs(&e);
        let e = map_trig(&e);
        self.eliminate(&e)
    }

    fn map_defs(&self, e: &Expr) -> Expr {
        let root_of = |s: &str| self.defs.iter().find(|(n, ..)| n == s).map(|(_, r, ..)| r.clone());
        match e {
            Expr::Sym(s) => match root_of(s.as_str()) {
                Some(r) => Expr::pow(r, Rational::int(2)),
                None => e.clone(),
            },
            Expr::Pow(b, p) => match &**b {
                Expr::Sym(s) if root_of(s.as_str()).is_some() => Expr::pow(root_of(s.as_str()).unwrap(), Rational::new(2 * p.num, p.den)),
                _ => Expr::pow(self.map_defs(b), *p),
            },
            Expr::Add(v) => Expr::add(v.iter().map(|x| self.map_defs(x)).collect()),
            Expr::Mul(v) => Expr::mul(v.iter().map(|x| self.map_defs(x)).collect()),
            Expr::Fun(f, a) => Expr::fun(*f, self.map_defs(a)),
            Expr::Num(_) => e.clone(),
        }
    }

    fn eliminate(&self, e: &Expr) -> Expr {
        match e {
            Expr::Sym(s) if self.defs.iter().any(|(_, _, p, _)| p == s.as_str()) => panic!("odd power of {s}: the proof needs even powers"),
            Expr::Pow(b, p) => match &**b {
                Expr::Sym(s) if self.defs.iter().any(|(_, _, q, _)| q == s.as_str()) => {
                    assert!(p.den == 1 && p.num % 2 == 0, "odd power of {s}");
                    let (.., sq) = self.defs.iter().find(|(_, _, q, _)| q == s.as_str()).unwrap();
                    Expr::pow(self.eliminate(&map_trig(sq)), Rational::int(p.num / 2))
                }
                _ => Expr::pow(self.eliminate(b), *p),
            },
            Expr::Add(v) => Expr::add(v.iter().map(|x| self.eliminate(x)).collect()),
            Expr::Mul(v) => Expr::mul(v.iter().map(|x| self.eliminate(x)).collect()),
            Expr::Fun(f, a) => Expr::fun(*f, self.eliminate(a)),
            _ => e.clone(),
        }
    }

    /// Exactly zero on the variety: symbolica's `together().cancel()`.
    fn prove_equal(&self, printed: &Expr, derived: &Expr, what: &str) {
        let diff = Expr::add(vec![self.map(printed), Expr::mul(vec![Expr::num(-1), self.map(derived)])]);
        let c = sym::cancel(&diff).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(c.is_zero(), "{what}: printed {printed} differs from derived {derived}: {c}");
    }
}

/// sin x → 2t/(1 + t²), cos x → (1 − t²)/(1 + t²) with t = `zz_t_x` for a
/// symbol x.
fn map_trig(e: &Expr) -> Expr {
    match e {
        Expr::Fun(f @ (Func::Sin | Func::Cos), a) if matches!(**a, Expr::Sym(_)) => {
            let Expr::Sym(x) = &**a else { unreachable!() };
            let t = Expr::sym(&format!("zz_t_{x}"));
            let t2 = Expr::pow(t.clone(), Rational::int(2));
            let den = Expr::pow(Expr::add(vec![Expr::num(1), t2.clone()]), Rational::int(-1));
            if *f == Func::Sin {
                Expr::mul(vec![Expr::num(2), t, den])
            } else {
                Expr::mul(vec![Expr::add(vec![Expr::num(1), Expr::mul(vec![Expr::num(-1), t2])]), den])
            }
        }
        Expr::Add(v) => Expr::add(v.iter().map(map_trig).collect()),
        Expr::Mul(v) => Expr::mul(v.iter().map(map_trig).collect()),
        Expr::Pow(b, p) => Expr::pow(map_trig(b), *p),
        Expr::Fun(f, a) => Expr::fun(*f, map_trig(a)),
        _ => e.clone(),
    }
}

/// Proves every printed form of `d` equal to its derived expression.
fn prove_all(d: &Derivation) -> usize {
    let r = Readable::new(d);
    let v = Variety::new(d);
    let mut proved = 0;
    let n = d.nq();
    // Group by group (a group printed as derived needs no proof; prbm's
    // spring term holds r3 to odd powers, which the parametrization
    // cannot take, and is printed as derived).
    let masses = lagrangen_derive::readable::mass_parameters(d);
    let mut check = |printed: Expr, derived: &Expr, what: String| {
        let printed_groups = group_by(&printed, &|s| masses.iter().any(|m| m == s));
        for (k, c) in group_by(derived, &|s| masses.iter().any(|m| m == s)) {
            let p = printed_groups.iter().find(|(pk, _)| *pk == k).map(|(_, pc)| pc.clone()).unwrap_or_else(Expr::zero);
            if p != c {
                v.prove_equal(&p, &c, &format!("{what}, group {k}"));
                proved += 1;
            }
        }
    };
    for i in 0..n {
        for j in i..n {
            check(r.form(&d.mass_matrix[i][j]), &d.mass_matrix[i][j], format!("M[{i}][{j}]"));
        }
        for (k, c) in group_by(&d.coriolis[i], &|s| d.qd.iter().any(|v| v == s)) {
            check(r.form(&c), &c, format!("coefficient of {k} in h[{i}]"));
        }
        check(r.form(&d.potential_forces[i]), &d.potential_forces[i], format!("dV/dq[{i}]"));
        check(r.minimal(&d.gen_forces[i]), &d.gen_forces[i], format!("Q[{i}]"));
        check(r.form(&d.bias[i]), &d.bias[i], format!("h[{i}]"));
    }
    for o in &d.outputs {
        check(r.minimal(&o.expr), &o.expr, format!("output {}", o.name));
    }
    proved
}

// ---- the tests --------------------------------------------------------------

#[test]
fn proof_detects_a_wrong_form() {
    // The proof must be able to fail: a form that differs by a term that
    // vanishes only where sin θ = 0 is refused, and one that uses the
    // relations correctly is accepted.
    let d = load("slider_crank");
    let v = Variety::new(&d);
    let derived = parse("l2^2*sin(theta)^2 + l2^2*cos(theta)^2");
    v.prove_equal(&parse("l2^2"), &derived, "Pythagorean");
    v.prove_equal(&parse("beta + l2^2*sin(theta)^2"), &parse("l3^2"), "definition");
    let wrong = std::panic::catch_unwind(|| v.prove_equal(&parse("l2^2 + l2^2*sin(theta)^3"), &derived, "wrong"));
    assert!(wrong.is_err(), "a wrong form passed the proof");
}

#[test]
fn slider_crank_prints_the_textbook_forms_and_they_are_proved() {
    let d = load("slider_crank");
    let r = Readable::new(&d);
    // M: m2·l2²/2 + m3·(3 terms) + m4·(3 terms).
    assert_eq!(counts(&r, &d.mass_matrix[0][0]), vec![("m2".into(), 1), ("m3".into(), 3), ("m4".into(), 3)]);
    let m3 = r.groups(&d.mass_matrix[0][0]).into_iter().find(|(k, _)| k.to_string() == "m3").unwrap().1;
    // The textbook's three terms, by hand: l2²s² + l2³s²c/√β + l2²l3²c²/(3β).
    let hand = parse("l2^2*sin(theta)^2 + l2^3*sin(theta)^2*cos(theta)/sqrt(beta) + l2^2*l3^2*cos(theta)^2/(3*beta)");
    assert_eq!(sym::expand(&m3).unwrap(), sym::expand(&hand).unwrap(), "m3 group");
    // θ̇² coefficient: at most eq. 9's 6 + 7 terms per mass group.
    let (_, c) = group_by(&d.coriolis[0], &|s| s == "theta_dot").into_iter().next().unwrap();
    for (mass, terms) in counts(&r, &c) {
        let printed_in_eq9 = if mass == "m3" { 6 } else { 7 };
        assert!(terms <= printed_in_eq9, "{mass}: {terms} terms in the theta_dot^2 coefficient");
    }
    assert!(prove_all(&d) >= 5, "the m3 group of M, and the m3 and m4 groups of the velocity terms and of h, are proved");
}

#[test]
fn prbm_prints_short_forms_and_they_are_proved() {
    let d = load("prbm");
    let r = Readable::new(&d);
    assert_eq!(counts(&r, &d.mass_matrix[0][0]), vec![("m2".into(), 1), ("m3".into(), 3), ("m_s".into(), 3)]);
    prove_all(&d);
}

#[test]
fn pendulums_print_short_forms_and_they_are_proved() {
    // Absolute angles: the link-2 coupling is one cosine of the difference.
    let d = load("double_pendulum");
    let r = Readable::new(&d);
    assert_eq!(counts(&r, &d.mass_matrix[0][1]), vec![("m2".into(), 1)]);
    let hand = parse("l1*l2*cos(theta1 - theta2)/2");
    let (_, m01) = r.groups(&d.mass_matrix[0][1]).pop().unwrap();
    assert_eq!(m01, sym::expand(&hand).unwrap(), "M01's m2 group");
    prove_all(&d);
    let d = load("triple_pendulum");
    let r = Readable::new(&d);
    for i in 0..3 {
        for j in i..3 {
            for (mass, terms) in counts(&r, &d.mass_matrix[i][j]) {
                assert_eq!(terms, 1, "M[{i}][{j}], {mass}: {}", r.form(&d.mass_matrix[i][j]));
            }
        }
    }
    prove_all(&d);
}

/// A 2-link arm with relative joint angles q1, q2 and uniform rods.
const ARM: &str = r#"
name = "arm"
[[coordinate]]
name = "q1"
unit = "rad"
[[coordinate]]
name = "q2"
unit = "rad"
[[parameter]]
name = "m1"
value = 1.0
unit = "kg"
[[parameter]]
name = "m2"
value = 1.0
unit = "kg"
[[parameter]]
name = "l1"
value = 1.0
unit = "m"
[[parameter]]
name = "l2"
value = 1.0
unit = "m"
[[body]]
name = "upper"
mass = "m1"
inertia = "m1*l1^2/12"
position = ["l1*cos(q1)/2", "l1*sin(q1)/2"]
angle = "q1"
[[body]]
name = "fore"
mass = "m2"
inertia = "m2*l2^2/12"
position = ["l1*cos(q1) + l2*cos(q1 + q2)/2", "l1*sin(q1) + l2*sin(q1 + q2)/2"]
angle = "q1 + q2"
"#;

#[test]
fn two_link_arm_with_relative_angles_prints_the_textbook_m11() {
    let d = from_text(ARM);
    let r = Readable::new(&d);
    let groups = r.groups(&d.mass_matrix[0][0]);
    let (_, m2) = groups.iter().find(|(k, _)| k.to_string() == "m2").unwrap();
    // By hand: m2·(l1² + l1·l2·cos q2 + l2²/3).
    assert_eq!(*m2, sym::expand(&parse("l1^2 + l1*l2*cos(q2) + l2^2/3")).unwrap(), "printed {m2}");
    prove_all(&d);
}

#[test]
fn text_report_fits_100_columns_and_reads_signs_as_operators() {
    for name in ["slider_crank", "prbm", "double_pendulum", "triple_pendulum", "pendulum_cart_6", "hygiene"] {
        let d = load(name);
        let text = lagrangen_derive::report::text(&d);
        for l in text.lines() {
            assert!(l.chars().count() <= 100, "{name}: {} columns: {l}", l.chars().count());
            assert!(!l.contains("+ -") && !l.contains("+-"), "{name}: {l}");
            assert!(!l.contains("*1 ") && !l.ends_with("*1"), "{name}: a factor 1 printed: {l}");
        }
        assert!(!text.contains("Stable") && !text.contains("Unstable"), "verdict in words: {name}");
    }
    let d = load("slider_crank");
    let text = lagrangen_derive::report::text(&d);
    assert!(text.contains("1/2*dM[0][0]/dtheta"), "the theta_dot^2 coefficient is said to be 1/2 dM/dtheta");
    assert!(text.contains("stability: asymptotically stable"), "{text}");
}

#[test]
fn latex_lines_fit_the_width_bound_and_use_one_based_indices() {
    for name in ["slider_crank", "prbm", "double_pendulum", "pendulum_cart_6", "pendulum_8", "hygiene"] {
        let d = load(name);
        for e in equations(&d) {
            for line in e.tex.split("\\\\\n") {
                let w = tex_width(line);
                assert!(w <= LINE_EM, "{name}, {}: {w:.1} em: {line}", e.title);
            }
        }
        let doc = lagrangen_derive::report::latex(&d);
        assert!(doc.contains("\\documentclass") && doc.trim_end().ends_with("\\end{document}"), "{name}");
        assert!(doc.contains("M_{11}") && !doc.contains("M_{00}"), "1-based: {name}");
        for needle in ["\\paragraph{Notation}", "Damping of equation 1", "Generalized force of equation 1", "The equations of motion"] {
            assert!(doc.contains(needle), "{name} lacks {needle}");
        }
    }
    let doc = lagrangen_derive::report::latex(&load("slider_crank"));
    assert!(doc.contains("B_{12}"), "the input matrix is printed");
    assert!(doc.contains("(1/2 dM11/dtheta)") && !doc.contains("(?"), "the theta_dot^2 coefficient's heading says 1/2 dM/dtheta");
}

#[test]
fn latex_documents_compile_without_overfull_lines() {
    // pdflatex is the ground truth for "fits an A4 page": `.ci/run`
    // installs it (Debian's texlive-latex-base); without it, the width
    // bound above is what holds.
    let Ok(status) = std::process::Command::new("pdflatex").arg("--version").output() else {
        eprintln!("pdflatex is not installed: only the width bound is checked");
        return;
    };
    assert!(status.status.success());
    let dir = std::env::temp_dir().join(format!("lagrangen-tex-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["slider_crank", "prbm", "double_pendulum", "pendulum_cart_6", "pendulum_8", "hygiene"] {
        let tex = dir.join(format!("{name}.tex"));
        std::fs::write(&tex, lagrangen_derive::report::latex(&load(name))).unwrap();
        let out = std::process::Command::new("pdflatex").args(["-interaction=nonstopmode", "-halt-on-error"]).arg(&tex).current_dir(&dir).output().unwrap();
        let log = std::fs::read_to_string(dir.join(format!("{name}.log"))).unwrap_or_default();
        assert!(out.status.success(), "{name}: pdflatex failed:\n{}", &log[log.len().saturating_sub(3000)..]);
        assert!(!log.contains("Overfull \\hbox"), "{name}: a line is wider than the page:\n{}", log.lines().filter(|l| l.contains("Overfull")).collect::<Vec<_>>().join("\n"));
        assert!(dir.join(format!("{name}.pdf")).is_file());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
