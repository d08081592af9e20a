//! The home-made algebra against symbolica on random expressions.
//!
//! `algebra::poly` must give exactly the forms symbolica's `expand` gives
//! (structural equality of the canonical `Expr`), `algebra::trig` must keep
//! the value, and the helpers the audit shares with the derivation
//! (`calculus::total_derivative`, `expr::inline_definitions`,
//! `Expr::replace`, `expr::lookup`) must agree with symbolica differentiating
//! the fully inlined expression, at random points. `algebra::diff`'s
//! derivatives, once expanded, must be symbolica's exactly.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::{Expr, Func, Rational, inline_definitions, lookup};
use lagrangen_derive::algebra::{diff, poly, sym, trig};
use lagrangen_derive::calculus::total_derivative;
use lagrangen_runtime::rng::SplitMix64 as Lcg;

const SYMS: [&str; 5] = ["x", "y", "a", "b", "qd"];

/// A random atom: a small rational, a symbol, or sin/cos of a symbol.
fn atom(r: &mut Lcg) -> Expr {
    let s = |r: &mut Lcg| Expr::sym(SYMS[(r.next_f64() * SYMS.len() as f64) as usize]);
    match (r.next_f64() * 5.0) as u32 {
        0 => Expr::rat(Rational::new((r.next_f64() * 9.0) as i64 - 4, 1 + (r.next_f64() * 3.0) as i64)),
        1 | 2 => s(r),
        3 => Expr::fun(Func::Sin, s(r)),
        _ => Expr::fun(Func::Cos, s(r)),
    }
}

/// A random monomial of up to four atoms, each to a power 1–3.
fn monomial(r: &mut Lcg) -> Expr {
    let k = 1 + (r.next_f64() * 4.0) as usize;
    Expr::mul((0..k).map(|_| Expr::pow(atom(r), Rational::int(1 + (r.next_f64() * 3.0) as i64))).collect())
}

/// A random sum of up to five monomials.
fn sum(r: &mut Lcg) -> Expr {
    let k = 1 + (r.next_f64() * 5.0) as usize;
    Expr::add((0..k).map(|_| monomial(r)).collect())
}

/// A random product of sums (and an integer power of one), which
/// `poly::expand` handles.
fn polynomial(r: &mut Lcg) -> Expr {
    let k = 1 + (r.next_f64() * 3.0) as usize;
    let mut f: Vec<Expr> = (0..k).map(|_| sum(r)).collect();
    if r.next_f64() < 0.3 {
        f.push(Expr::pow(sum(r), Rational::int(2)));
    }
    Expr::add(vec![Expr::mul(f), monomial(r)])
}

/// A random point: every symbol in (0.3, 2.0) with a random sign.
fn point(r: &mut Lcg) -> BTreeMap<String, f64> {
    SYMS.iter()
        .chain(&["l", "k", "w"])
        .map(|s| {
            let sign = if r.next_f64() < 0.5 { -1.0 } else { 1.0 };
            (s.to_string(), sign * (0.3 + 1.7 * r.next_f64()))
        })
        .collect()
}

/// |u − v| within `tol` of the scale of u and v.
fn close(u: f64, v: f64, tol: f64) -> bool {
    (u - v).abs() <= tol * (1.0 + u.abs().max(v.abs()))
}

#[test]
fn native_polynomial_algebra_gives_symbolicas_forms_exactly() {
    let report = sym::run(|| {
        let mut r = Lcg::new(0x0a1e_b7a5);
        let mut checked = [0usize; 4];
        for case in 0..150 {
            let e = polynomial(&mut r);
            let want = sym::expand(&e).unwrap();
            // Expansion; a power of a product is a shape it declines.
            if let Some(native) = poly::expand(&e) {
                assert_eq!(native, want, "case {case}: expand {e}");
                checked[0] += 1;
            }
            // Partial derivatives of the expanded form.
            let xs = ["x", "y", "qd"];
            let grad = poly::gradient(&want, &xs).unwrap_or_else(|| panic!("case {case}: gradient declined {want}"));
            for (x, g) in xs.iter().zip(&grad) {
                let d = sym::expand(&sym::derivative(&want, x).unwrap()).unwrap();
                assert_eq!(*g, d, "case {case}: d/d{x} of {want}");
                checked[1] += 1;
            }
            // Like terms of two expanded sums, and a product with a monomial.
            let other = sym::expand(&polynomial(&mut r)).unwrap();
            let both = poly::collect([want.clone(), other.clone()]).expect("expanded sums");
            assert_eq!(both, sym::expand(&Expr::add(vec![want.clone(), other])).unwrap(), "case {case}: collect");
            let mono = monomial(&mut r);
            if let Some(v) = poly::times_monomial(&want, &mono) {
                let prod = poly::collect(v).expect("expanded terms");
                assert_eq!(prod, sym::expand(&Expr::mul(vec![want.clone(), mono.clone()])).unwrap(), "case {case}: times {mono}");
                checked[2] += 1;
            }
            // sin² + cos² = 1 keeps the value and never adds terms.
            let p = trig::pythagorean(&want);
            assert!(p.terms().len() <= want.terms().len());
            for _ in 0..3 {
                let env = point(&mut r);
                let (u, v) = (want.eval(&|s| lookup(&env, s)), p.eval(&|s| lookup(&env, s)));
                assert!(close(u, v, 1e-9), "case {case}: pythagorean changed the value, {u} vs {v}: {want} -> {p}");
            }
            checked[3] += 1;
        }
        checked
    })
    .unwrap();
    assert!(report[0] >= 120, "poly::expand handled only {} of 150 cases", report[0]);
    assert_eq!(report[1], 450);
    assert!(report[2] >= 100, "times_monomial handled only {} cases", report[2]);
    // The identity is actually applied on a sum built to contain it.
    let e = Expr::add(vec![
        Expr::mul(vec![Expr::sym("a"), Expr::pow(Expr::fun(Func::Sin, Expr::sym("x")), Rational::int(2))]),
        Expr::mul(vec![Expr::sym("a"), Expr::pow(Expr::fun(Func::Cos, Expr::sym("x")), Rational::int(2))]),
    ]);
    assert_eq!(trig::pythagorean(&e), Expr::sym("a"));
}

/// A root or a reciprocal of a sum among the factors (the slider crank's
/// `(l3² − l2²·sin²θ)^(−1/2)`), repeated so that like factors merge (√B·√B
/// is B, multiplied out; √B/B is B^(−1/2)), and inside a squared sum:
/// `poly::expand` gives exactly symbolica's form, or declines.
#[test]
fn native_expansion_with_roots_and_reciprocals_of_sums_gives_symbolicas_forms() {
    let (handled, merged, spread) = sym::run(|| {
        let mut r = Lcg::new(0x5a_d1ca1);
        let powers = [Rational::new(1, 2), Rational::new(-1, 2), Rational::int(-1), Rational::new(3, 2), Rational::new(-3, 2)];
        let (mut handled, mut merged, mut spread) = (0usize, 0usize, 0usize);
        for case in 0..300 {
            // Radicands as the CAS has them: expanded, like terms combined.
            let mut radicand = || loop {
                let b = sym::expand(&sum(&mut r)).unwrap();
                if matches!(b, Expr::Add(_)) {
                    return b;
                }
            };
            let (b1, b2) = (radicand(), radicand());
            let pick = |r: &mut Lcg| powers[(r.next_f64() * powers.len() as f64) as usize];
            let p1 = pick(&mut r);
            let mut f = vec![sum(&mut r), Expr::pow(b1.clone(), p1)];
            let repeated = r.next_f64() < 0.5;
            if repeated {
                let p2 = pick(&mut r);
                f.push(Expr::pow(b1.clone(), p2));
            }
            if r.next_f64() < 0.4 {
                let p3 = pick(&mut r);
                let inner = Expr::add(vec![monomial(&mut r), Expr::mul(vec![monomial(&mut r), Expr::pow(b2.clone(), p3)])]);
                f.push(Expr::pow(inner, Rational::int(2)));
            }
            // An integer power of a product with a root in it, (a·√B)^k.
            let product_power = r.next_f64() < 0.4;
            if product_power {
                let k = [2, -1, -2, 3][(r.next_f64() * 4.0) as usize];
                let p4 = pick(&mut r);
                f.push(Expr::pow(Expr::mul(vec![monomial(&mut r), Expr::pow(b1.clone(), p4)]), Rational::int(k)));
            }
            let e = Expr::add(vec![Expr::mul(f), monomial(&mut r)]);
            // A random factor may be 0 (a coefficient), its reciprocal infinite.
            let Ok(want) = sym::expand(&e) else { continue };
            if let Some(native) = poly::expand(&e) {
                assert_eq!(native, want, "case {case}: expand {e}");
                handled += 1;
                merged += usize::from(repeated);
                spread += usize::from(product_power);
            }
        }
        (handled, merged, spread)
    })
    .unwrap();
    assert!(handled >= 150, "poly::expand handled only {handled} of 300 cases");
    assert!(merged >= 50, "only {merged} handled cases with a repeated root");
    assert!(spread >= 30, "only {spread} handled cases with a power of a product");
}

#[test]
fn derivatives_through_definitions_agree_with_symbolica_on_the_inlined_form() {
    // What the audit and the derivation share: definitions that use the
    // ones before them, the chain rule through them, inlining, lookup.
    let failures = sym::run(|| {
        let mut r = Lcg::new(0xdef5);
        let mut failures = Vec::new();
        for case in 0..60 {
            // β = l² − k²·sin(x)² (under a root), γ = β·cos(y) + a, δ = asin(k·sin(x)/l).
            let defs = vec![
                ("w".to_string(), sym::parse_expr("l^2 - k^2*sin(x)^2").unwrap()),
                ("gam".to_string(), Expr::add(vec![Expr::mul(vec![Expr::sym("w"), Expr::fun(Func::Cos, Expr::sym("y"))]), Expr::sym("a")])),
                ("del".to_string(), sym::parse_expr("asin(k*sin(x)/l)").unwrap()),
            ];
            let e = Expr::add(vec![
                Expr::mul(vec![sum(&mut r), Expr::pow(Expr::sym("w"), Rational::new(1 + 2 * (case % 3) as i64, 2))]),
                Expr::mul(vec![monomial(&mut r), Expr::sym("gam")]),
                Expr::mul(vec![monomial(&mut r), Expr::fun(Func::Sin, Expr::sym("del"))]),
            ]);
            for x in ["x", "y", "a"] {
                let through = total_derivative(&e, x, &defs).unwrap();
                let inlined = sym::derivative(&inline_definitions(&e, &defs), x).unwrap();
                let mut env = point(&mut r);
                // A point in the domain: |k·sin x| < l.
                env.insert("l".into(), 2.0 + env["l"].abs());
                env.insert("k".into(), env["k"].abs());
                for (name, d) in &defs {
                    let v = d.eval(&|s| lookup(&env, s));
                    env.insert(name.clone(), v);
                }
                let u = inline_definitions(&through, &defs).eval(&|s| lookup(&env, s));
                let v = inlined.eval(&|s| lookup(&env, s));
                let w = through.eval(&|s| lookup(&env, s));
                if !(u.is_finite() && close(u, v, 1e-10) && close(w, v, 1e-10)) {
                    failures.push(format!("case {case}, d/d{x}: {u} and {w} (through definitions) vs {v} (inlined) for {e}"));
                }
            }
            // Replacing a subexpression and substituting it back is the identity.
            let sx = Expr::fun(Func::Sin, Expr::sym("x"));
            let back = e.replace(&sx, &Expr::sym("s_x")).substitute(&|s| (s == "s_x").then(|| sx.clone()));
            if back != e {
                failures.push(format!("case {case}: replace then substitute gave {back} for {e}"));
            }
        }
        failures
    })
    .unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A random expression of every shape `diff` takes: sums and products of
/// monomials, rational powers of sums, and each function of a sum or a
/// monomial, nested up to `depth`.
fn any_shape(r: &mut Lcg, depth: u32) -> Expr {
    let pick = (r.next_f64() * 10.0) as u32;
    let inner = |r: &mut Lcg| if depth == 0 { sum(r) } else { any_shape(r, depth - 1) };
    match pick {
        0 | 1 => Expr::add(vec![monomial(r), Expr::mul(vec![monomial(r), inner(r)])]),
        2 => Expr::pow(inner(r), [Rational::HALF, Rational::new(-1, 2), Rational::int(-1), Rational::new(3, 2), Rational::int(2)][(r.next_f64() * 5.0) as usize]),
        3 => Expr::fun(Func::Sin, inner(r)),
        4 => Expr::fun(Func::Cos, inner(r)),
        5 => Expr::fun(Func::Asin, Expr::mul(vec![Expr::rat(Rational::new(1, 3)), monomial(r)])),
        6 => Expr::fun(Func::Acos, Expr::mul(vec![Expr::rat(Rational::new(1, 4)), monomial(r)])),
        7 => Expr::fun(Func::Atan, inner(r)),
        8 => Expr::fun(Func::Exp, monomial(r)),
        _ => Expr::fun(Func::Log, Expr::pow(sum(r), Rational::int(2))),
    }
}

#[test]
fn native_derivatives_expand_to_symbolicas_forms() {
    let (checked, failures) = sym::run(|| {
        let mut r = Lcg::new(0xd1ff);
        let (mut checked, mut failures) = (0usize, Vec::new());
        for case in 0..200 {
            let e = Expr::mul(vec![any_shape(&mut r, 1), Expr::add(vec![any_shape(&mut r, 0), monomial(&mut r)])]);
            // A random reciprocal of a sum that cancels to zero is infinite
            // for symbolica: no case.
            if sym::expand(&e).is_err() {
                continue;
            }
            for x in ["x", "y", "qd"] {
                let native = diff::derivative(&e, x).unwrap_or_else(|| panic!("case {case}: declined d/d{x} of {e}"));
                let mine = sym::expand(&native).unwrap();
                let want = sym::expand(&sym::derivative(&e, x).unwrap()).unwrap();
                if mine != want {
                    failures.push(format!("case {case}, d/d{x} of {e}:\n  native  {mine}\n  symbolica {want}"));
                }
                checked += 1;
            }
        }
        // `tan` is declined, not guessed.
        let t = Expr::fun(Func::Tan, Expr::sym("x"));
        assert!(diff::derivative(&t, "x").is_none());
        assert_eq!(diff::derivative(&t, "y"), Some(Expr::zero()));
        (checked, failures)
    })
    .unwrap();
    assert!(failures.is_empty(), "{} of {checked} differ:\n{}", failures.len(), failures[..failures.len().min(5)].join("\n"));
    assert!(checked >= 540, "only {checked} derivatives checked");
}

/// A random polynomial in the symbols only: a sum of up to five terms, each
/// a rational of the given sign (both signs when `sign` is 0) times up to
/// three symbols to powers 1–3, sometimes times a sum of such terms.
fn symbol_polynomial(r: &mut Lcg, sign: i64) -> Expr {
    let term = |r: &mut Lcg| {
        let s = if sign != 0 { sign } else if r.next_f64() < 0.5 { -1 } else { 1 };
        let c = Rational::new(s * (1 + (r.next_f64() * 12.0) as i64), 1 + (r.next_f64() * 6.0) as i64);
        let k = 1 + (r.next_f64() * 3.0) as usize;
        let mut f = vec![Expr::rat(c)];
        f.extend((0..k).map(|_| Expr::pow(Expr::sym(SYMS[(r.next_f64() * SYMS.len() as f64) as usize]), Rational::int(1 + (r.next_f64() * 3.0) as i64))));
        Expr::mul(f)
    };
    let k = 1 + (r.next_f64() * 5.0) as usize;
    let mut terms: Vec<Expr> = (0..k).map(|_| term(r)).collect();
    if r.next_f64() < 0.3 {
        // A product of two same-signed sums keeps the sign.
        let (a, b) = (term(r), term(r));
        terms.push(Expr::mul(vec![Expr::add(vec![a, term(r)]), Expr::add(vec![b, term(r)])]));
    }
    Expr::add(terms)
}

#[test]
fn native_cancel_of_one_signed_polynomials_gives_symbolicas_form() {
    let (native, declined) = sym::run(|| {
        let mut r = Lcg::new(0xca_9ce1);
        let (mut native, mut declined) = (0usize, 0usize);
        for case in 0..300 {
            let sign = [1, -1, 0][case % 3];
            let e = symbol_polynomial(&mut r, sign);
            let want = sym::cancel(&e).unwrap();
            match poly::cancel_polynomial(&e) {
                Some(c) => {
                    assert_eq!(c, want, "case {case}: cancel of {e}");
                    native += 1;
                }
                None => {
                    // Only polynomials whose expansion has terms of both signs.
                    let x = sym::expand(&e).unwrap();
                    let signs: std::collections::BTreeSet<bool> =
                        x.terms().iter().map(|t| t.factors().iter().find_map(|f| f.as_num()).is_none_or(|c| c.num > 0)).collect();
                    assert_eq!(signs.len(), 2, "case {case}: declined {e} = {x}");
                    declined += 1;
                }
            }
        }
        // Shapes other than powers of symbols are declined.
        assert!(poly::cancel_polynomial(&sym::parse_expr("a*sin(x) + b").unwrap()).is_none());
        assert!(poly::cancel_polynomial(&sym::parse_expr("a/(b + 1) + 2").unwrap()).is_none());
        (native, declined)
    })
    .unwrap();
    assert!(native >= 180 && declined >= 60, "{native} native, {declined} declined");
}

/// A random monomial free of the coordinates x and y: a nonzero rational
/// times up to three of a, b and qd to integer powers −2…3 (possibly 0).
fn constant_monomial(r: &mut Lcg) -> Expr {
    let c = Rational::new((1 + (r.next_f64() * 9.0) as i64) * if r.next_f64() < 0.5 { -1 } else { 1 }, 1 + (r.next_f64() * 5.0) as i64);
    let mut f = vec![Expr::rat(c)];
    for _ in 0..(r.next_f64() * 4.0) as usize {
        let s = ["a", "b", "qd"][(r.next_f64() * 3.0) as usize];
        f.push(Expr::pow(Expr::sym(s), Rational::int((r.next_f64() * 6.0) as i64 - 2)));
    }
    Expr::mul(f)
}

/// `poly::constant_multiple` (the definition recognizer's proof that a
/// radicand is a constant multiple of a definition) gives symbolica's
/// `together().cancel()` of the quotient exactly whenever it answers, and
/// answers for every monomial multiple of a polynomial; it declines a
/// quotient that depends on a coordinate, and one that is not a monomial.
#[test]
fn native_constant_multiples_give_symbolicas_cancel_exactly() {
    let counts = sym::run(|| {
        let mut r = Lcg::new(0xc0_457a);
        let qs = ["x", "y"];
        let (mut proved, mut refused, mut declined) = (0usize, 0usize, 0usize);
        for case in 0..240 {
            let den = Expr::add(vec![sum(&mut r), monomial(&mut r)]);
            let c = constant_monomial(&mut r);
            let mut num = sym::expand(&Expr::mul(vec![c.clone(), den.clone()])).unwrap();
            let kind = case % 4;
            match kind {
                // A term that depends on a coordinate: no constant multiple.
                1 => num = Expr::add(vec![num, Expr::mul(vec![Expr::sym("a"), Expr::fun(Func::Sin, Expr::sym("x"))])]),
                // A quotient that is a sum, not a monomial.
                2 => num = sym::expand(&Expr::mul(vec![Expr::add(vec![Expr::sym("a"), Expr::num(1)]), num])).unwrap(),
                _ => {}
            }
            if den.is_zero() || num.is_zero() {
                continue;
            }
            let quotient = Expr::mul(vec![num.clone(), Expr::pow(den.clone(), Rational::int(-1))]);
            let want = sym::cancel(&quotient).unwrap();
            let free = !want.symbols().iter().any(|s| qs.contains(&s.as_str()));
            match poly::constant_multiple(&num, &den, &qs) {
                Some(native) => {
                    assert_eq!(native, want, "case {case}: ({num}) / ({den})");
                    proved += 1;
                }
                None if kind == 0 || kind == 3 => {
                    // The constructed monomial multiple must be found.
                    panic!("case {case}: declined ({num}) / ({den}), symbolica gives {want}");
                }
                None if free => declined += 1,
                None => refused += 1,
            }
        }
        (proved, refused, declined)
    })
    .unwrap();
    let (proved, refused, declined) = counts;
    assert!(proved >= 100 && refused >= 40 && declined >= 40, "{proved} proved, {refused} refused, {declined} declined");
}
