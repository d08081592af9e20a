//! The number scanner against literals worked out by hand: value, digits,
//! scale and spans, and the runs that are not numbers.

use lagrangen_syntax::{Exponent, Literal, Malformed, Notation, Problem, Span, scan};

fn lit(text: &str, at: usize, notation: Notation) -> Literal {
    match scan(text, at, notation) {
        Some(Ok(l)) => l,
        other => panic!("`{text}` at {at}: {other:?}"),
    }
}

fn malformed(text: &str, at: usize, notation: Notation) -> Malformed {
    match scan(text, at, notation) {
        Some(Err(m)) => m,
        other => panic!("`{text}` at {at}: {other:?}"),
    }
}

const fn span(start: usize, end: usize) -> Span {
    Span::new(start, end)
}

/// (text, whole span, integer, fraction, exponent (span, power), value, digits, scale)
type Case = (&'static str, Span, Span, Option<Span>, Option<(Span, Option<i64>)>, f64, &'static str, Option<i64>);

#[test]
fn literals_worked_by_hand() {
    let cases: &[Case] = &[
        ("12", span(0, 2), span(0, 2), None, None, 12.0, "12", Some(0)),
        ("0.04", span(0, 4), span(0, 1), Some(span(2, 4)), None, 0.04, "004", Some(-2)),
        ("2.5e-3", span(0, 6), span(0, 1), Some(span(2, 3)), Some((span(3, 6), Some(-3))), 0.0025, "25", Some(-4)),
        ("7E+2", span(0, 4), span(0, 1), None, Some((span(1, 4), Some(2))), 700.0, "7", Some(2)),
        ("1e13", span(0, 4), span(0, 1), None, Some((span(1, 4), Some(13))), 1.0e13, "1", Some(13)),
        (".5", span(0, 2), span(0, 0), Some(span(1, 2)), None, 0.5, "5", Some(-1)),
        ("5.", span(0, 2), span(0, 1), Some(span(2, 2)), None, 5.0, "5", Some(0)),
        ("1.e5", span(0, 4), span(0, 1), Some(span(2, 2)), Some((span(2, 4), Some(5))), 1.0e5, "1", Some(5)),
        ("007", span(0, 3), span(0, 3), None, None, 7.0, "007", Some(0)),
        ("12.50", span(0, 5), span(0, 2), Some(span(3, 5)), None, 12.5, "1250", Some(-2)),
        ("1e400", span(0, 5), span(0, 1), None, Some((span(1, 5), Some(400))), f64::INFINITY, "1", Some(400)),
        ("1e-400", span(0, 6), span(0, 1), None, Some((span(1, 6), Some(-400))), 0.0, "1", Some(-400)),
        // 10^20 does not fit in i64: no power, no scale; the value is infinite.
        ("1e99999999999999999999", span(0, 22), span(0, 1), None, Some((span(1, 22), None)), f64::INFINITY, "1", None),
    ];
    for &(text, whole, integer, fraction, exponent, value, digits, scale) in cases {
        let l = lit(text, 0, Notation::CODE);
        assert_eq!(l.span, whole, "{text}");
        assert_eq!(l.integer, integer, "{text}");
        assert_eq!(l.fraction, fraction, "{text}");
        assert_eq!(l.exponent, exponent.map(|(span, power)| Exponent { span, power }), "{text}");
        assert_eq!(l.value, value, "{text}");
        assert_eq!(l.digits(text), digits, "{text}");
        assert_eq!(l.scale(), scale, "{text}");
    }
}

#[test]
fn the_literal_ends_where_the_number_does() {
    // An `e` without digits is not an exponent: `2e` is 2 and the name e,
    // `2exp(y)` is 2 and exp(y).
    for text in ["2e", "2e+", "2exp(y)", "2E-x", "2*x", "2 x", "2)"] {
        assert_eq!(lit(text, 0, Notation::CODE).span, span(0, 1), "{text}");
    }
    // After the exponent a point begins the next number: `1e5.3`.
    assert_eq!(lit("1e5.3", 0, Notation::CODE).span, span(0, 3));
    // At a position inside a text, after a two-byte character.
    let text = "θ = 12.50*y";
    let l = lit(text, 5, Notation::CODE);
    assert_eq!((l.span, l.span.of(text), l.value), (span(5, 10), "12.50", 12.5));
    // Without exponents, the digits and points only.
    let plain = Notation { exponent: false, ..Notation::CODE };
    assert_eq!(lit("1.5e3", 0, plain).span, span(0, 3));
    assert_eq!(lit("1.5e3", 0, plain).value, 1.5);
}

#[test]
fn printed_numbers_may_have_a_decimal_comma() {
    let l = lit("0,056", 0, Notation::PRINTED);
    assert_eq!((l.value, l.digits("0,056"), l.scale(), l.fraction), (0.056, "0056".to_string(), Some(-3), Some(span(2, 5))));
    assert_eq!(lit("1,0 kg", 0, Notation::PRINTED).value, 1.0);
    assert_eq!(lit("9,8e1", 0, Notation::PRINTED).value, 98.0);
    // In code a comma separates arguments: `0,056` is 0, then the rest.
    assert_eq!(lit("0,056", 0, Notation::CODE).span, span(0, 1));
    // A point and a comma are two separators.
    assert_eq!(malformed("1,000.5", 0, Notation::PRINTED), Malformed { span: span(0, 7), problem: Problem::SecondSeparator });
}

#[test]
fn malformed_runs_are_one_error_with_their_span() {
    for (text, whole, problem) in [
        ("1.2.3", span(0, 5), Problem::SecondSeparator),
        ("1..2", span(0, 4), Problem::SecondSeparator),
        ("1.2.3e4", span(0, 7), Problem::SecondSeparator),
        ("..", span(0, 2), Problem::SecondSeparator),
        (".", span(0, 1), Problem::NoDigits),
        (".e5", span(0, 3), Problem::NoDigits),
        (".+1", span(0, 1), Problem::NoDigits),
    ] {
        assert_eq!(malformed(text, 0, Notation::CODE), Malformed { span: whole, problem }, "{text}");
    }
}

#[test]
fn no_number_where_none_begins() {
    for (text, at) in [("", 0), ("x", 0), ("-1", 0), ("+1", 0), ("e5", 0), (" 1", 0), ("1", 1), ("1", 7), ("θ", 1)] {
        assert_eq!(scan(text, at, Notation::CODE), None, "`{text}` at {at}");
    }
    assert_eq!(scan(",5", 0, Notation::CODE), None);
    assert_eq!(lit(",5", 0, Notation::PRINTED).value, 0.5);
}
