//! The bounds on everything that a mechanism file can make lagrangen do,
//! and the check of an expression's text before symbolica parses it.
//!
//! Every resource that input can drive is bounded here, far above any real
//! mechanism (the 20-link pendulum on a cart uses a few percent of each; the
//! test `derive/tests/hostile.rs` measures it), so that hostile or mistaken
//! input fails within seconds with an error that names the file, the key
//! and the limit, instead of a crash, a stack overflow or a hang:
//!
//! | bound | value | what it stops |
//! |---|---|---|
//! | [`MAX_EXPR_CHARS`] | 16 384 | a pasted expression of 200 000 terms |
//! | [`MAX_EXPR_NODES`] | 2 048 | an expression of thousands of distinct terms |
//! | [`MAX_NESTING`] | 32 | `sin(sin(…))` or `m*(1/2 + m*(…))` hundreds deep (stack overflow) |
//! | [`MAX_EXPONENT`] | 64 | `(2 + cos θ)^-1000000` (never ends), `l2^4294967297` (wraps) |
//! | [`MAX_LITERAL_DIGITS`] | 18 | `1e400`, numbers beyond 64-bit rationals |
//! | [`MAX_EXPANDED_TERMS`] | 100 000 | an expansion whose result would not fit in memory or time |
//! | [`MAX_DRAWING_POINTS`] | 1 024 | a drawing of millions of points (each one evaluated every frame) |
//! | [`SYMBOLICA_STACK_BYTES`] | 256 MiB | the symbolica thread's stack (reserved, not committed) |
//!
//! The text check ([`check_text`]) reads the expression with the reader of
//! [`lagrangen_syntax`], in the grammar of symbolica's parser (numbers,
//! names, `+ - * / ^`, parentheses, calls, and juxtaposition as a product),
//! never deeper than [`MAX_NESTING`] levels nor beyond [`MAX_EXPR_NODES`]
//! nodes. As each part is read it bounds the literals and the exponents,
//! evaluates every constant subexpression in floating point, and reports a
//! non-finite one as what it is, quoting its text: "division by zero in
//! `1/0`", "`0/0` is undefined", "`tan(pi/2)` is infinite"; the first
//! error in the text is the one reported. It decides nothing about
//! meaning: symbolica parses the text afterwards.

use lagrangen_syntax::{BinaryOp, Bounds, Check, ErrorKind, Grammar, Kind, Literal, NodeId, ReadError, Rejected, Tree, UnaryOp};

/// Characters in one expression.
pub const MAX_EXPR_CHARS: usize = 16_384;
/// Nodes (numbers, names, operators, calls) in one parsed expression.
pub const MAX_EXPR_NODES: usize = 2_048;
/// Nesting depth of one expression: parentheses, function calls, unary
/// signs and powers each add a level.
pub const MAX_NESTING: usize = 32;
/// The largest |p| of an exponent `x^p` (input or derived).
pub const MAX_EXPONENT: i64 = 64;
/// Significant digits of a numerator or denominator in a literal (64-bit
/// rationals hold 18).
pub const MAX_LITERAL_DIGITS: usize = 18;
/// An upper bound on the number of terms that one expansion may produce
/// (products of sums multiplied out, before like terms combine). The
/// derivation's cost follows the largest such bound it meets: measured
/// (release build, 2 cores), the 20-link pendulum on a cart meets 3 101
/// and derives in 0.5 s, the 50-link one 44 251 in 13 s; at this bound
/// the cost is that of a pendulum of about 75 links, tens of seconds.
pub const MAX_EXPANDED_TERMS: f64 = 1.0e5;
/// Points in a model's whole drawing (`[[drawing]]`), over all its shapes.
pub const MAX_DRAWING_POINTS: usize = 1_024;
/// The stack of the symbolica thread, bytes. Virtual memory: only the
/// pages used are committed.
pub const SYMBOLICA_STACK_BYTES: usize = 256 << 20;

/// The grammar of symbolica's parser, which parses the text after the
/// check: juxtaposition is a product (`2 x`), calls take several arguments.
const GRAMMAR: Grammar = Grammar { implicit_product: true, multiple_arguments: true };

/// Why [`check_text`] refuses an expression. Its text quotes the part at
/// fault.
#[derive(Clone, Debug, PartialEq)]
pub enum TextError {
    /// More than [`MAX_EXPR_CHARS`] characters (bytes).
    TooLong { chars: usize },
    /// A character that is no part of the expression language.
    Character(char),
    /// Not an expression.
    Syntax(ReadError),
    /// More than [`MAX_EXPR_NODES`] nodes.
    TooLarge,
    /// Nested more than [`MAX_NESTING`] levels deep.
    TooDeep,
    /// A number whose exponent is beyond 64 bits.
    MalformedNumber(String),
    /// A number with more than [`MAX_LITERAL_DIGITS`] digits in its
    /// numerator or denominator.
    NumberOutOfRange(String),
    /// A constant exponent beyond [`MAX_EXPONENT`], and the power.
    ExponentOutOfRange { exponent: String, power: String },
    /// `0/0`.
    ZeroByZero(String),
    /// A division by a constant zero.
    DivisionByZero(String),
    /// Zero to a negative power.
    ZeroToNegativePower(String),
    /// A negative number to a fractional power.
    NegativeToFractionalPower(String),
    /// `tan` or `sec` at an odd multiple of π/2.
    Pole(String),
    /// `asin` or `acos` of a number outside [-1, 1], and the function.
    OutsideArcDomain { call: String, function: String },
    /// `log(0)`.
    LogOfZero(String),
    /// The logarithm of a negative number.
    LogOfNegative(String),
    /// The square root of a negative number.
    SqrtOfNegative(String),
    /// A function whose value is beyond the floating-point numbers.
    Overflow(String),
    /// A sum, product or power whose value is not finite.
    NotFinite(String),
}

impl std::fmt::Display for TextError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TextError::TooLong { chars } => write!(
                f,
                "the expression is {chars} characters long, more than the limit of {MAX_EXPR_CHARS}: split it into [[definition]]s"
            ),
            TextError::Character(c) => write!(
                f,
                "unexpected character {} (expressions use + - * / ^, parentheses, numbers, names and functions)",
                crate::text::quoted_char(*c)
            ),
            TextError::Syntax(e) => e.fmt(f),
            TextError::TooLarge => write!(
                f,
                "the expression is too large: more than {MAX_EXPR_NODES} numbers, names and operators (the limit); \
                 split it into [[definition]]s"
            ),
            TextError::TooDeep => write!(
                f,
                "the expression is nested more than {MAX_NESTING} levels deep (the limit; parentheses, function calls, \
                 signs and powers each count): name the inner parts as [[definition]]s"
            ),
            TextError::MalformedNumber(s) => write!(f, "malformed number `{s}`"),
            TextError::NumberOutOfRange(s) => write!(
                f,
                "the number `{s}` is out of range: exact numbers have at most {MAX_LITERAL_DIGITS} significant \
                 digits (64-bit rationals); make it a parameter in other units"
            ),
            TextError::ExponentOutOfRange { exponent, power } => {
                write!(f, "the exponent `{exponent}` in `{power}` is out of range: lagrangen accepts exponents p with |p| ≤ {MAX_EXPONENT}")
            }
            TextError::ZeroByZero(s) => write!(f, "`{s}` is undefined (zero divided by zero)"),
            TextError::DivisionByZero(s) => write!(f, "division by zero in `{s}`"),
            TextError::ZeroToNegativePower(s) => write!(f, "division by zero in `{s}` (zero to a negative power)"),
            TextError::NegativeToFractionalPower(s) => write!(f, "`{s}` is not a real number (a negative number to a fractional power)"),
            TextError::Pole(s) => write!(f, "`{s}` is infinite (its argument is an odd multiple of pi/2)"),
            TextError::OutsideArcDomain { call, function } => {
                write!(f, "`{call}` is not real: the argument of {function} must lie in [-1, 1]")
            }
            TextError::LogOfZero(s) => write!(f, "`{s}` is -infinity (the logarithm of zero)"),
            TextError::LogOfNegative(s) => write!(f, "`{s}` is not real (the logarithm of a negative number)"),
            TextError::SqrtOfNegative(s) => write!(f, "`{s}` is not real (the square root of a negative number)"),
            TextError::Overflow(s) => write!(f, "`{s}` overflows: its value is beyond the range of floating-point numbers"),
            TextError::NotFinite(s) => write!(f, "`{s}` is not finite (its value overflows)"),
        }
    }
}

impl std::error::Error for TextError {}

impl From<ReadError> for TextError {
    /// The reader's bounds are this module's: their errors name these limits.
    fn from(e: ReadError) -> TextError {
        match e.kind {
            ErrorKind::TooDeep { .. } => TextError::TooDeep,
            ErrorKind::TooLarge { .. } => TextError::TooLarge,
            _ => TextError::Syntax(e),
        }
    }
}

/// The constant value of each node read so far, `None` where it depends on
/// a name other than `pi`; refuses a literal beyond the bounds and a
/// constant part without a finite real value as soon as it is read.
#[derive(Default)]
struct Constants {
    values: Vec<Option<f64>>,
}

impl Check for Constants {
    type Error = TextError;

    fn node(&mut self, tree: &Tree<'_>, id: NodeId) -> Result<(), TextError> {
        let value = self.value(tree, id)?;
        // A sum, product or power must be finite; a node beyond
        // MAX_EXPR_NODES is left to the reader, which refuses it as too
        // large right after this check.
        if let (Kind::Binary { .. }, Some(v)) = (&tree[id].kind, value)
            && !v.is_finite()
            && id.index() < MAX_EXPR_NODES
        {
            return Err(TextError::NotFinite(quoted(tree, id)));
        }
        self.values.push(value);
        Ok(())
    }
}

/// A node's text for an error message.
fn quoted(tree: &Tree<'_>, id: NodeId) -> String {
    tree.source(id).trim().to_owned()
}

impl Constants {
    fn of(&self, id: NodeId) -> Option<f64> {
        self.values[id.index()]
    }

    fn value(&self, tree: &Tree<'_>, id: NodeId) -> Result<Option<f64>, TextError> {
        Ok(match &tree[id].kind {
            Kind::Number(lit) => Some(literal(tree.text(), lit)?),
            Kind::Name => (tree.source(id) == "pi").then_some(std::f64::consts::PI),
            Kind::Unary { op, operand } => self.of(*operand).map(|v| if *op == UnaryOp::Minus { -v } else { v }),
            Kind::Group(inner) => self.of(*inner),
            Kind::Binary { op, left, right } => {
                let (a, b) = (self.of(*left), self.of(*right));
                match op {
                    BinaryOp::Div => match (a, b) {
                        (Some(a), Some(b)) if b == 0.0 && a == 0.0 => return Err(TextError::ZeroByZero(quoted(tree, id))),
                        (_, Some(0.0)) => return Err(TextError::DivisionByZero(quoted(tree, id))),
                        _ => {}
                    },
                    BinaryOp::Pow => power(tree, id, *right, a, b)?,
                    BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul => {}
                }
                a.zip(b).map(|(a, b)| match op {
                    BinaryOp::Add => a + b,
                    BinaryOp::Sub => a - b,
                    BinaryOp::Mul => a * b,
                    BinaryOp::Div => a / b,
                    BinaryOp::Pow => a.powf(b),
                })
            }
            Kind::Call { name, args } => match args[..] {
                [arg] => match self.of(arg) {
                    Some(x) => call(name.of(tree.text()), x, &quoted(tree, id))?,
                    None => None,
                },
                _ => None,
            },
        })
    }
}

/// The value of a literal, refused when its numerator or denominator has
/// more than [`MAX_LITERAL_DIGITS`] significant digits (`1e400`, `1e-400`).
fn literal(text: &str, lit: &Literal) -> Result<f64, TextError> {
    let s = lit.span.of(text);
    let scale = lit.scale().ok_or_else(|| TextError::MalformedNumber(s.to_owned()))?;
    let significant = lit.digits(text).trim_start_matches('0').len();
    let (num_digits, den_digits) = if significant == 0 {
        (0, 0)
    } else if scale >= 0 {
        (significant.saturating_add(usize::try_from(scale).unwrap_or(usize::MAX)), 0)
    } else {
        (significant, usize::try_from(scale.unsigned_abs()).unwrap_or(usize::MAX).saturating_add(1))
    };
    if num_digits.max(den_digits) > MAX_LITERAL_DIGITS {
        return Err(TextError::NumberOutOfRange(s.to_owned()));
    }
    Ok(lit.value)
}

/// The checks of a power `b^p` (node `id`, exponent `exponent`) with a
/// constant exponent: within [`MAX_EXPONENT`], and real and finite when the
/// base is constant too.
fn power(tree: &Tree<'_>, id: NodeId, exponent: NodeId, b: Option<f64>, p: Option<f64>) -> Result<(), TextError> {
    let Some(p) = p else { return Ok(()) };
    if !(p.abs() <= MAX_EXPONENT as f64) {
        return Err(TextError::ExponentOutOfRange { exponent: quoted(tree, exponent), power: quoted(tree, id) });
    }
    match b {
        Some(b) if b == 0.0 && p < 0.0 => Err(TextError::ZeroToNegativePower(quoted(tree, id))),
        Some(b) if b < 0.0 && p.fract() != 0.0 => Err(TextError::NegativeToFractionalPower(quoted(tree, id))),
        _ => Ok(()),
    }
}

/// The value of the one-argument function `name` at a constant argument, or
/// an error at a pole or outside the real domain (`s`: the call's text).
/// `None`: an unknown function (symbolica reports it).
fn call(name: &str, x: f64, s: &str) -> Result<Option<f64>, TextError> {
    // cos of an odd multiple of π/2 is ~6e-17 in floating point: a pole
    // of tan and sec within rounding of the argument.
    let at_pole = |x: f64| x.cos().abs() <= 4.0 * f64::EPSILON * x.abs().max(1.0);
    let v = match name {
        "sin" => x.sin(),
        "cos" => x.cos(),
        "tan" | "sec" if at_pole(x) => return Err(TextError::Pole(s.to_owned())),
        "tan" => x.tan(),
        "sec" => 1.0 / x.cos(),
        "asin" | "acos" if x.abs() > 1.0 => return Err(TextError::OutsideArcDomain { call: s.to_owned(), function: name.to_owned() }),
        "asin" => x.asin(),
        "acos" => x.acos(),
        "atan" => x.atan(),
        "exp" => x.exp(),
        "log" if x == 0.0 => return Err(TextError::LogOfZero(s.to_owned())),
        "log" if x < 0.0 => return Err(TextError::LogOfNegative(s.to_owned())),
        "log" => x.ln(),
        "sqrt" if x < 0.0 => return Err(TextError::SqrtOfNegative(s.to_owned())),
        "sqrt" => x.sqrt(),
        _ => return Ok(None),
    };
    if !v.is_finite() {
        return Err(TextError::Overflow(s.to_owned()));
    }
    Ok(Some(v))
}

/// Checks an expression's text against the bounds above and for constant
/// subexpressions that are not finite, before symbolica parses it. The
/// error says what is wrong and quotes the offending part.
pub fn check_text(text: &str) -> Result<(), TextError> {
    text_size(text).map(|_| ())
}

/// The size of an expression's text as (nodes, nesting depth), after the
/// checks of [`check_text`]: how close it comes to [`MAX_EXPR_NODES`] and
/// [`MAX_NESTING`].
pub fn text_size(text: &str) -> Result<(usize, usize), TextError> {
    if text.len() > MAX_EXPR_CHARS {
        return Err(TextError::TooLong { chars: text.len() });
    }
    if let Some((_, c)) = lagrangen_syntax::first_foreign_char(text) {
        return Err(TextError::Character(c));
    }
    let bounds = Bounds { max_depth: MAX_NESTING, max_nodes: MAX_EXPR_NODES };
    let tree = lagrangen_syntax::read_checked(text, GRAMMAR, bounds, &mut Constants::default()).map_err(|r| match r {
        Rejected::Syntax(e) => TextError::from(e),
        Rejected::Check(e) => e,
    })?;
    Ok((tree.len(), tree.depth()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_expressions_pass() {
        for s in [
            "l2*cos(theta) + sqrt(beta)/2",
            "-asin(l2*sin(theta)/l3)",
            "m3*l3^2/12",
            "x^-1",
            "2*pi",
            "(1/2)*m*v^2",
            "0.04",
            "1e13*m2",
            "sin(pi/2)",
        ] {
            check_text(s).unwrap_or_else(|e| panic!("{s}: {e}"));
        }
    }

    #[test]
    fn each_non_finite_literal_is_named() {
        for (s, want) in [
            ("1/0", "division by zero in `1/0`"),
            ("m*(1/0)", "division by zero in `1/0`"),
            ("x/0", "division by zero in `x/0`"),
            ("0/0", "`0/0` is undefined"),
            ("0^-1", "division by zero in `0^-1`"),
            ("tan(pi/2)", "`tan(pi/2)` is infinite"),
            ("tan(3*pi/2)", "`tan(3*pi/2)` is infinite"),
            ("log(0)", "`log(0)` is -infinity"),
            ("sqrt(-1)", "`sqrt(-1)` is not real"),
            ("asin(2)", "`asin(2)` is not real"),
            ("1e400", "the number `1e400` is out of range"),
            ("1e-400", "the number `1e-400` is out of range"),
            ("exp(1000)", "`exp(1000)` overflows"),
            ("l2^4294967297", "the exponent `4294967297` in `l2^4294967297` is out of range"),
            ("(2 + cos(theta))^-1000000", "the exponent `-1000000`"),
        ] {
            let e = check_text(s).expect_err(s).to_string();
            assert!(e.contains(want), "{s}: got `{e}`, want `{want}`");
        }
    }

    #[test]
    fn nesting_and_size_are_bounded() {
        let deep = format!("{}theta{}", "sin(".repeat(300), ")".repeat(300));
        assert!(check_text(&deep).unwrap_err().to_string().contains("nested more than 32 levels"));
        let sums = format!("{}m4{}", "m4*(1/2 + ".repeat(200), ")".repeat(200));
        assert!(check_text(&sums).unwrap_err().to_string().contains("nested more than 32 levels"));
        let signs = format!("{}x", "-".repeat(100_000));
        assert!(check_text(&signs).unwrap_err().to_string().contains("characters long"));
        let signs = format!("{}x", "-".repeat(100));
        assert!(check_text(&signs).unwrap_err().to_string().contains("nested"));
        let powers = (0..100).map(|_| "x").collect::<Vec<_>>().join("^");
        assert!(check_text(&powers).unwrap_err().to_string().contains("nested"));
        let wide = (1..1000).map(|k| format!("cos({k}*theta)")).collect::<Vec<_>>().join("+");
        assert!(check_text(&wide).unwrap_err().to_string().contains("too large"));
        // Just inside the bounds.
        let ok = format!("{}theta{}", "sin(".repeat(15), ")".repeat(15));
        check_text(&ok).unwrap();
    }
}
