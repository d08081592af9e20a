//! The number scanner: the literal that begins at a position of a text.
//!
//! A literal is a run of digits with at most one decimal separator, then
//! an optional exponent: `12`, `0.04`, `.5`, `5.`, `2.5e-3`, `7E+2`, and in
//! printed numbers also `0,056`. The run is taken whole, so `1.2.3` is one
//! malformed number, not `1.2` followed by `.3`. An `e` that no digit
//! follows is not an exponent: `2e` is the literal `2` and then the name `e`.
//!
//! Besides its span and its nearest `f64`, a literal gives its exact
//! decimal value as digits and a power of ten ([`Literal::digits`],
//! [`Literal::scale`]): `0.04` is 004 × 10⁻², `2.5e-3` is 25 × 10⁻⁴.

use crate::span::Span;

/// What a literal may contain besides digits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Notation {
    /// A comma is a decimal separator too (`0,056`).
    pub decimal_comma: bool,
    /// An exponent may follow the digits (`2.5e-3`).
    pub exponent: bool,
}

impl Notation {
    /// Numbers in expressions: a decimal point and exponents.
    pub const CODE: Notation = Notation { decimal_comma: false, exponent: true };
    /// Numbers as printed in a paper: a decimal point or comma, and exponents.
    pub const PRINTED: Notation = Notation { decimal_comma: true, exponent: true };

    fn is_separator(self, b: u8) -> bool {
        b == b'.' || (self.decimal_comma && b == b',')
    }
}

/// A well-formed literal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Literal {
    /// The whole literal: `12.5e-3`.
    pub span: Span,
    /// The digits before the separator: `12` (empty in `.5`).
    pub integer: Span,
    /// The digits after the separator: `5`; `None` without a separator,
    /// empty in `5.`.
    pub fraction: Option<Span>,
    /// The exponent, `None` without one.
    pub exponent: Option<Exponent>,
    /// The nearest `f64`: infinite or zero beyond its range (`1e400`,
    /// `1e-400`).
    pub value: f64,
}

/// The exponent of a literal: `e-3`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Exponent {
    /// From the `e` or `E` to the last digit.
    pub span: Span,
    /// The power of ten as written, `None` when it is beyond `i64`.
    pub power: Option<i64>,
}

/// Why a run of digits and separators is not a literal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Problem {
    /// Separators without a digit: `.`, `.e5`.
    NoDigits,
    /// More than one decimal separator: `1.2.3`.
    SecondSeparator,
}

/// A run of digits and separators that is not a literal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Malformed {
    /// The run, and the exponent after it if there is one.
    pub span: Span,
    /// What is wrong with it.
    pub problem: Problem,
}

impl Literal {
    /// The digits before the exponent as written, separator left out
    /// (leading zeros kept): `0.04` → `004`. `text` is the scanned text.
    pub fn digits(&self, text: &str) -> String {
        let mut d = self.integer.of(text).to_owned();
        if let Some(f) = self.fraction {
            d.push_str(f.of(text));
        }
        d
    }

    /// The power of ten that makes [`Literal::digits`] the exact value:
    /// the exponent less the number of fraction digits (`0.04` → −2,
    /// `2.5e-3` → −4, `1e13` → 13), saturating; `None` when the exponent is
    /// beyond `i64`.
    pub fn scale(&self) -> Option<i64> {
        let power = match self.exponent {
            Some(e) => e.power?,
            None => 0,
        };
        let fraction = self.fraction.map_or(0, Span::len);
        Some(power.saturating_sub(i64::try_from(fraction).unwrap_or(i64::MAX)))
    }
}

/// The literal that begins at byte `at` of `text`: `None` when no digit or
/// separator is there, a [`Malformed`] run when the digits and separators
/// there are not a number.
pub fn scan(text: &str, at: usize, notation: Notation) -> Option<Result<Literal, Malformed>> {
    let b = text.as_bytes();
    let is_run = |c: u8| c.is_ascii_digit() || notation.is_separator(c);
    if !b.get(at).copied().is_some_and(is_run) {
        return None;
    }
    let mut end = at;
    let mut separator = None;
    let mut second = false;
    while end < b.len() && is_run(b[end]) {
        if notation.is_separator(b[end]) {
            second |= separator.is_some();
            separator.get_or_insert(end);
        }
        end += 1;
    }
    let run_end = end;
    let exponent = if notation.exponent { exponent_at(text, run_end) } else { None };
    if let Some(e) = exponent {
        end = e.span.end;
    }
    let span = Span::new(at, end);
    if second {
        return Some(Err(Malformed { span, problem: Problem::SecondSeparator }));
    }
    if run_end - at == usize::from(separator.is_some()) {
        return Some(Err(Malformed { span, problem: Problem::NoDigits }));
    }
    let integer = Span::new(at, separator.unwrap_or(run_end));
    let fraction = separator.map(|s| Span::new(s + 1, run_end));
    let written = span.of(text);
    // Well-formed by now: `str::parse` reads every such literal (`5.`, `.5`
    // and `1.e5` included), to the nearest f64.
    let value = if written.contains(',') { written.replace(',', ".").parse() } else { written.parse() };
    Some(Ok(Literal { span, integer, fraction, exponent, value: value.unwrap_or(f64::NAN) }))
}

/// The exponent `[eE][+-]?digits` at byte `at`, if there is one.
fn exponent_at(text: &str, at: usize) -> Option<Exponent> {
    let b = text.as_bytes();
    if !matches!(b.get(at), Some(b'e' | b'E')) {
        return None;
    }
    let mut end = at + 1;
    if matches!(b.get(end), Some(b'+' | b'-')) {
        end += 1;
    }
    let digits = end;
    while end < b.len() && b[end].is_ascii_digit() {
        end += 1;
    }
    if end == digits {
        return None;
    }
    let power = text[at + 1..end].parse().ok();
    Some(Exponent { span: Span::new(at, end), power })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exponent_needs_a_digit() {
        assert_eq!(exponent_at("e", 0), None);
        assert_eq!(exponent_at("e+", 0), None);
        assert_eq!(exponent_at("E-7", 0), Some(Exponent { span: Span::new(0, 3), power: Some(-7) }));
    }
}
