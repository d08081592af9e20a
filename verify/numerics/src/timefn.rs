//! Input signals written as functions of time, in the mechanism file's
//! expression syntax: `tau_u=0.5*sin(2*t)`, `f_g=-39.6*square(2*t)`,
//! `u=step(t - 1)`.
//!
//! The language: numbers, `t` (time, s), `pi`, `+ - * / ^`, parentheses,
//! `sin cos tan asin acos atan exp log sqrt abs`, and two discontinuous
//! signals:
//! - `square(x)`: +1 on [2kπ, (2k+1)π), −1 on [(2k+1)π, (2k+2)π) (eq. 13 of
//!   the paper is `F_g = −39.6·square(2t)`), see [`crate::signal::square`];
//! - `step(x)`: 0 for x < 0, 1 for x ≥ 0.
//!
//! The text is read by the reader of [`lagrangen_syntax`] (one-argument
//! calls, no juxtaposition), bounded in depth and size like the mechanism
//! file's (64 levels, 4 096 operations), and built into a tree of its own
//! as it is read; evaluation is a walk of that tree, with no symbolica.
//! Where the argument of `square` or `step` is affine in t,
//! [`TimeFn::breakpoints`] gives the switching times, so that the
//! integrators step exactly onto them.

use std::f64::consts::PI;

use lagrangen_syntax::{BinaryOp, Bounds, Check, ErrorKind, Grammar, Kind, NodeId, ReadError, Rejected, Span, Tree, UnaryOp};

/// A parsed function of time.
#[derive(Clone, Debug)]
pub struct TimeFn {
    text: String,
    root: Node,
}

#[derive(Clone, Debug)]
enum Node {
    Num(f64),
    T,
    Neg(Box<Node>),
    Bin(u8, Box<Node>, Box<Node>),
    Call(Fun, Box<Node>),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Fun {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Square,
    Step,
}

impl Fun {
    /// The function called `name`, if the language has one.
    fn named(name: &str) -> Option<Fun> {
        Some(match name {
            "sin" => Fun::Sin,
            "cos" => Fun::Cos,
            "tan" => Fun::Tan,
            "asin" => Fun::Asin,
            "acos" => Fun::Acos,
            "atan" => Fun::Atan,
            "exp" => Fun::Exp,
            "log" => Fun::Log,
            "sqrt" => Fun::Sqrt,
            "abs" => Fun::Abs,
            "square" => Fun::Square,
            "step" => Fun::Step,
            _ => return None,
        })
    }
}

const MAX_CHARS: usize = 16_384;
const MAX_DEPTH: usize = 64;
/// Operations: numbers, `t`, `pi`, operators, signs `-` and calls (not
/// parentheses nor a sign `+`).
const MAX_NODES: usize = 4096;
/// No juxtaposition (`2 t` is an error), one argument per call.
const GRAMMAR: Grammar = Grammar { implicit_product: false, multiple_arguments: false };
/// The reader's own bounds. A tree has at most one node per byte of its
/// text, so its bound on nodes never binds before [`MAX_NODES`], which
/// [`Builder`] counts.
const BOUNDS: Bounds = Bounds { max_depth: MAX_DEPTH, max_nodes: MAX_CHARS };

/// Why a text is not a function of time. Its text says what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub enum ParseError {
    /// Longer than 16 384 characters (bytes).
    TooLong,
    /// A character that is not printable ASCII.
    Character(char),
    /// `**` for a power.
    DoubleStar,
    /// Not an expression.
    Syntax(ReadError),
    /// More text after a whole expression: the text from there on.
    Trailing(String),
    /// A function other than those of the language.
    UnknownFunction(String),
    /// A name other than `t` and `pi`.
    UnknownName(String),
    /// A number beyond the range of `f64`.
    NumberOutOfRange(String),
    /// More than 4 096 operations.
    TooLarge,
}

impl std::fmt::Display for ParseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParseError::TooLong => write!(f, "the expression is longer than 16 384 characters"),
            ParseError::Character(c) => write!(f, "unexpected character U+{:04X}", *c as u32),
            ParseError::DoubleStar => write!(f, "use `^` for powers, not `**`"),
            ParseError::Syntax(ReadError { kind: ErrorKind::Empty, .. }) => write!(f, "the expression ends too early"),
            ParseError::Syntax(e) => e.fmt(f),
            ParseError::Trailing(rest) => write!(f, "unexpected text at `{rest}`"),
            ParseError::UnknownFunction(name) => {
                write!(f, "unknown function `{name}` (supported: sin cos tan asin acos atan exp log sqrt abs square step)")
            }
            ParseError::UnknownName(name) => write!(f, "unknown name `{name}`: an input signal is a function of `t` (time, s) only"),
            ParseError::NumberOutOfRange(s) => write!(f, "the number `{s}` is out of range"),
            ParseError::TooLarge => write!(f, "the expression is too large (more than {MAX_NODES} operations)"),
        }
    }
}

impl std::error::Error for ParseError {}

/// Builds the [`Node`] of each part as the reader completes it, refusing
/// what is not a function of time.
#[derive(Default)]
struct Builder {
    /// The node built for each node of the tree read so far; each is the
    /// operand of one later node, which moves it out.
    built: Vec<Node>,
    operations: usize,
}

impl Builder {
    fn take(&mut self, id: NodeId) -> Box<Node> {
        Box::new(std::mem::replace(&mut self.built[id.index()], Node::Num(0.0)))
    }
}

impl Check for Builder {
    type Error = ParseError;

    fn call(&mut self, tree: &Tree<'_>, name: Span) -> Result<(), ParseError> {
        let name = name.of(tree.text());
        Fun::named(name).map(|_| ()).ok_or_else(|| ParseError::UnknownFunction(name.to_owned()))
    }

    fn node(&mut self, tree: &Tree<'_>, id: NodeId) -> Result<(), ParseError> {
        let (node, counts) = match &tree[id].kind {
            Kind::Number(lit) if !lit.value.is_finite() => return Err(ParseError::NumberOutOfRange(tree.source(id).to_owned())),
            Kind::Number(lit) => (Node::Num(lit.value), true),
            Kind::Name => match tree.source(id) {
                "t" => (Node::T, true),
                "pi" => (Node::Num(PI), true),
                name => return Err(ParseError::UnknownName(name.to_owned())),
            },
            Kind::Unary { op: UnaryOp::Minus, operand } => (Node::Neg(self.take(*operand)), true),
            Kind::Unary { op: UnaryOp::Plus, operand: inner } | Kind::Group(inner) => (*self.take(*inner), false),
            Kind::Binary { op, left, right } => {
                let op = match op {
                    BinaryOp::Add => b'+',
                    BinaryOp::Sub => b'-',
                    BinaryOp::Mul => b'*',
                    BinaryOp::Div => b'/',
                    BinaryOp::Pow => b'^',
                };
                (Node::Bin(op, self.take(*left), self.take(*right)), true)
            }
            Kind::Call { name, args } => {
                let name = name.of(tree.text());
                let f = Fun::named(name).ok_or_else(|| ParseError::UnknownFunction(name.to_owned()))?;
                (Node::Call(f, self.take(args[0])), true)
            }
        };
        if counts {
            self.operations += 1;
            if self.operations > MAX_NODES {
                return Err(ParseError::TooLarge);
            }
        }
        self.built.push(node);
        Ok(())
    }
}

fn eval(n: &Node, t: f64) -> f64 {
    match n {
        Node::Num(v) => *v,
        Node::T => t,
        Node::Neg(a) => -eval(a, t),
        Node::Bin(op, a, b) => {
            let (x, y) = (eval(a, t), eval(b, t));
            match op {
                b'+' => x + y,
                b'-' => x - y,
                b'*' => x * y,
                b'/' => x / y,
                _ => x.powf(y),
            }
        }
        Node::Call(f, a) => {
            let x = eval(a, t);
            match f {
                Fun::Sin => x.sin(),
                Fun::Cos => x.cos(),
                Fun::Tan => x.tan(),
                Fun::Asin => x.asin(),
                Fun::Acos => x.acos(),
                Fun::Atan => x.atan(),
                Fun::Exp => x.exp(),
                Fun::Log => x.ln(),
                Fun::Sqrt => x.sqrt(),
                Fun::Abs => x.abs(),
                Fun::Square => crate::signal::square(x),
                Fun::Step => {
                    if x >= 0.0 {
                        1.0
                    } else if x < 0.0 {
                        0.0
                    } else {
                        f64::NAN
                    }
                }
            }
        }
    }
}

impl TimeFn {
    /// Parses `text`; the error says what is wrong.
    pub fn parse(text: &str) -> Result<TimeFn, ParseError> {
        if text.len() > MAX_CHARS {
            return Err(ParseError::TooLong);
        }
        if let Some(c) = text.chars().find(|c| !c.is_ascii() || c.is_ascii_control()) {
            return Err(ParseError::Character(c));
        }
        if text.contains("**") {
            return Err(ParseError::DoubleStar);
        }
        let mut builder = Builder::default();
        let tree = lagrangen_syntax::read_checked(text, GRAMMAR, BOUNDS, &mut builder).map_err(|r| match r {
            Rejected::Check(e) => e,
            Rejected::Syntax(e) => match e.kind {
                ErrorKind::Trailing { .. } | ErrorKind::UnmatchedClose => ParseError::Trailing(text[e.span.start..].to_owned()),
                _ => ParseError::Syntax(e),
            },
        })?;
        let root = builder.take(tree.root());
        Ok(TimeFn { text: text.to_string(), root: *root })
    }

    /// The value at time `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        eval(&self.root, t)
    }

    /// The text it was parsed from.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The times in [t0, t1] where a `square` or `step` whose argument is
    /// affine in t switches, sorted. Other discontinuities are left to the
    /// integrators' step-size control.
    pub fn breakpoints(&self, t0: f64, t1: f64) -> Vec<f64> {
        let mut out = Vec::new();
        collect_breakpoints(&self.root, t0, t1, &mut out);
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }
}

/// `(a, b)` when `n(t) = a·t + b` (checked at three points, relative 1e-12).
fn affine(n: &Node) -> Option<(f64, f64)> {
    let (y0, y1, y2) = (eval(n, 0.0), eval(n, 1.0), eval(n, 2.0));
    let (a, b) = (y1 - y0, y0);
    let ok = |y: f64, want: f64| (y - want).abs() <= 1e-12 * want.abs().max(1.0);
    (a.is_finite() && b.is_finite() && ok(y2, 2.0 * a + b) && ok(eval(n, 0.37), 0.37 * a + b)).then_some((a, b))
}

fn collect_breakpoints(n: &Node, t0: f64, t1: f64, out: &mut Vec<f64>) {
    match n {
        Node::Num(_) | Node::T => {}
        Node::Neg(a) => collect_breakpoints(a, t0, t1, out),
        Node::Bin(_, a, b) => {
            collect_breakpoints(a, t0, t1, out);
            collect_breakpoints(b, t0, t1, out);
        }
        Node::Call(f, a) => {
            collect_breakpoints(a, t0, t1, out);
            let Some((k, c)) = affine(a) else { return };
            if k == 0.0 {
                return;
            }
            match f {
                // a·t + b = mπ
                Fun::Square => {
                    let (lo, hi) = ((k * t0 + c) / PI, (k * t1 + c) / PI);
                    let (lo, hi) = (lo.min(hi).ceil(), lo.max(hi).floor());
                    if hi - lo > 1e6 {
                        return;
                    }
                    let mut m = lo;
                    while m <= hi {
                        out.push((m * PI - c) / k);
                        m += 1.0;
                    }
                }
                Fun::Step => {
                    let s = -c / k;
                    if s >= t0 && s <= t1 {
                        out.push(s);
                    }
                }
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_and_finds_switches() {
        let f = TimeFn::parse("-39.6*square(2*t)").unwrap();
        assert_eq!(f.at(0.1), -39.6);
        assert_eq!(f.at(2.0), 39.6);
        let b = f.breakpoints(0.0, 3.2);
        assert_eq!(b.len(), 3, "{b:?}");
        assert!((b[1] - PI / 2.0).abs() < 1e-15 && (b[2] - PI).abs() < 1e-15);
        let s = TimeFn::parse("2*step(t - 1.5) + 0.5*sin(t)^2").unwrap();
        assert_eq!(s.breakpoints(0.0, 10.0), vec![1.5]);
        assert!((s.at(2.0) - (2.0 + 0.5 * 2f64.sin().powi(2))).abs() < 1e-15);
        assert_eq!(s.at(1.0), 0.5 * 1f64.sin().powi(2));
    }

    #[test]
    fn errors_say_what_is_wrong() {
        for (text, want) in [
            ("x + t", "unknown name `x`"),
            ("foo(t)", "unknown function `foo`"),
            ("sin(t", "missing `)`"),
            ("2**t", "`^`"),
            ("1e999", "out of range"),
            ("t +", "ends too early"),
        ] {
            let e = TimeFn::parse(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        let deep = format!("{}t{}", "sin(".repeat(100), ")".repeat(100));
        assert!(TimeFn::parse(&deep).unwrap_err().to_string().contains("nested"));
    }
}
