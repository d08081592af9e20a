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
//! | [`SYMBOLICA_STACK_BYTES`] | 256 MiB | the symbolica thread's stack (reserved, not committed) |
//!
//! The text check ([`check_text`]) is a small recursive-descent parser of
//! the expression language (numbers, names, `+ - * / ^`, parentheses and
//! one-argument functions). It never recurses deeper than [`MAX_NESTING`]
//! levels, it evaluates every constant subexpression in floating point, and
//! it reports a non-finite one as what it is, quoting its text: "division
//! by zero in `1/0`", "`0/0` is undefined", "`tan(pi/2)` is infinite". It
//! decides nothing about meaning: symbolica parses the text afterwards.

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
/// The stack of the symbolica thread, bytes. Virtual memory: only the
/// pages used are committed.
pub const SYMBOLICA_STACK_BYTES: usize = 256 << 20;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Tok {
    Num(usize, usize),
    Name(usize, usize),
    Op(u8),
    Open,
    Close,
    Comma,
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<(Tok, usize)>,
    pos: usize,
    nodes: usize,
    depth: usize,
    max_depth: usize,
}

/// A parsed node: its source span and, when it holds no names other than
/// `pi`, its value.
#[derive(Clone, Copy)]
struct Node {
    start: usize,
    end: usize,
    value: Option<f64>,
}

fn tokenize(text: &str) -> Result<Vec<(Tok, usize)>, String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        match c {
            b' ' | b'\t' => {
                i += 1;
                continue;
            }
            b'0'..=b'9' | b'.' => {
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                // An exponent: `1e13`, `2.5E-3`.
                if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                    let mut j = i + 1;
                    if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                        j += 1;
                    }
                    if j < b.len() && b[j].is_ascii_digit() {
                        while j < b.len() && b[j].is_ascii_digit() {
                            j += 1;
                        }
                        i = j;
                    }
                }
                out.push((Tok::Num(start, i), start));
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                out.push((Tok::Name(start, i), start));
            }
            b'+' | b'-' | b'*' | b'/' | b'^' => {
                out.push((Tok::Op(c), start));
                i += 1;
            }
            b'(' => {
                out.push((Tok::Open, start));
                i += 1;
            }
            b')' => {
                out.push((Tok::Close, start));
                i += 1;
            }
            b',' => {
                out.push((Tok::Comma, start));
                i += 1;
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('?');
                return Err(format!(
                    "unexpected character {} (expressions use + - * / ^, parentheses, numbers, names and functions)",
                    crate::text::quoted_char(ch)
                ));
            }
        }
    }
    Ok(out)
}

/// The exact value of a decimal literal as (numerator digits, denominator
/// digits), or an error when it is malformed.
fn literal(s: &str) -> Result<(f64, usize, usize), String> {
    let (mant, exp) = match s.find(['e', 'E']) {
        Some(k) => (&s[..k], s[k + 1..].parse::<i64>().map_err(|_| format!("malformed number `{s}`"))?),
        None => (s, 0),
    };
    let mut parts = mant.split('.');
    let int = parts.next().unwrap_or("");
    let frac = parts.next().unwrap_or("");
    if parts.next().is_some() || (int.is_empty() && frac.is_empty()) {
        return Err(format!("malformed number `{s}`"));
    }
    let digits = format!("{int}{frac}");
    let significant = digits.trim_start_matches('0').len();
    let scale = exp.saturating_sub(frac.len() as i64);
    let (num_digits, den_digits) = if significant == 0 {
        (0, 0)
    } else if scale >= 0 {
        (significant.saturating_add(usize::try_from(scale).unwrap_or(usize::MAX)), 0)
    } else {
        (significant, usize::try_from(scale.unsigned_abs()).unwrap_or(usize::MAX).saturating_add(1))
    };
    let value: f64 = s.parse().map_err(|_| format!("malformed number `{s}`"))?;
    Ok((value, num_digits, den_digits))
}

impl Parser<'_> {
    fn peek(&self) -> Option<Tok> {
        self.toks.get(self.pos).map(|t| t.0)
    }
    fn at(&self) -> usize {
        self.toks.get(self.pos).map_or(self.text.len(), |t| t.1)
    }
    fn src(&self, n: Node) -> &str {
        self.text[n.start..n.end].trim()
    }
    fn node(&mut self, start: usize, end: usize, value: Option<f64>) -> Result<Node, String> {
        self.nodes += 1;
        if self.nodes > MAX_EXPR_NODES {
            return Err(format!(
                "the expression is too large: more than {MAX_EXPR_NODES} numbers, names and operators (the limit); \
                 split it into [[definition]]s"
            ));
        }
        Ok(Node { start, end, value })
    }
    fn enter(&mut self) -> Result<(), String> {
        self.depth += 1;
        self.max_depth = self.max_depth.max(self.depth);
        if self.depth > MAX_NESTING {
            return Err(format!(
                "the expression is nested more than {MAX_NESTING} levels deep (the limit; parentheses, function calls, \
                 signs and powers each count): name the inner parts as [[definition]]s"
            ));
        }
        Ok(())
    }

    /// sum := product (('+' | '-') product)*
    fn sum(&mut self) -> Result<Node, String> {
        self.enter()?;
        let mut acc = self.product()?;
        while let Some(Tok::Op(op @ (b'+' | b'-'))) = self.peek() {
            self.pos += 1;
            let r = self.product()?;
            let v = acc.value.zip(r.value).map(|(a, b)| if op == b'+' { a + b } else { a - b });
            acc = self.node(acc.start, r.end, v)?;
            self.finite(acc)?;
        }
        self.depth -= 1;
        Ok(acc)
    }

    /// product := unary (('*' | '/' | juxtaposition) unary)*
    fn product(&mut self) -> Result<Node, String> {
        let mut acc = self.unary()?;
        loop {
            let op = match self.peek() {
                Some(Tok::Op(op @ (b'*' | b'/'))) => {
                    self.pos += 1;
                    op
                }
                Some(Tok::Num(..) | Tok::Name(..) | Tok::Open) => b'*',
                _ => break,
            };
            let r = self.unary()?;
            if op == b'/' {
                match (acc.value, r.value) {
                    (Some(a), Some(b)) if b == 0.0 && a == 0.0 => {
                        return Err(format!("`{}` is undefined (zero divided by zero)", &self.text[acc.start..r.end].trim()));
                    }
                    (_, Some(0.0)) => {
                        return Err(format!("division by zero in `{}`", &self.text[acc.start..r.end].trim()));
                    }
                    _ => {}
                }
            }
            let v = acc.value.zip(r.value).map(|(a, b)| if op == b'*' { a * b } else { a / b });
            acc = self.node(acc.start, r.end, v)?;
            self.finite(acc)?;
        }
        Ok(acc)
    }

    /// unary := ('-' | '+') unary | power
    fn unary(&mut self) -> Result<Node, String> {
        if let Some(Tok::Op(op @ (b'-' | b'+'))) = self.peek() {
            let start = self.at();
            self.pos += 1;
            self.enter()?;
            let r = self.unary()?;
            self.depth -= 1;
            return self.node(start, r.end, r.value.map(|v| if op == b'-' { -v } else { v }));
        }
        self.power()
    }

    /// power := primary ('^' unary)?   (right-associative)
    fn power(&mut self) -> Result<Node, String> {
        let base = self.primary()?;
        if let Some(Tok::Op(b'^')) = self.peek() {
            self.pos += 1;
            self.enter()?;
            let e = self.unary()?;
            self.depth -= 1;
            let whole = &self.text[base.start..e.end];
            if let Some(p) = e.value {
                if !(p.abs() <= MAX_EXPONENT as f64) {
                    return Err(format!(
                        "the exponent `{}` in `{}` is out of range: lagrangen accepts exponents p with |p| ≤ {MAX_EXPONENT}",
                        self.src(e),
                        whole.trim()
                    ));
                }
                if let Some(b) = base.value {
                    if b == 0.0 && p < 0.0 {
                        return Err(format!("division by zero in `{}` (zero to a negative power)", whole.trim()));
                    }
                    if b < 0.0 && p.fract() != 0.0 {
                        return Err(format!("`{}` is not a real number (a negative number to a fractional power)", whole.trim()));
                    }
                }
            }
            let v = base.value.zip(e.value).map(|(b, p)| b.powf(p));
            let n = self.node(base.start, e.end, v)?;
            self.finite(n)?;
            return Ok(n);
        }
        Ok(base)
    }

    /// primary := number | name | name '(' sum (',' sum)* ')' | '(' sum ')'
    fn primary(&mut self) -> Result<Node, String> {
        let start = self.at();
        match self.peek() {
            Some(Tok::Num(a, b)) => {
                self.pos += 1;
                let s = &self.text[a..b];
                let (v, nd, dd) = literal(s)?;
                if nd.max(dd) > MAX_LITERAL_DIGITS {
                    return Err(format!(
                        "the number `{s}` is out of range: exact numbers have at most {MAX_LITERAL_DIGITS} significant \
                         digits (64-bit rationals); make it a parameter in other units"
                    ));
                }
                self.node(a, b, Some(v))
            }
            Some(Tok::Name(a, b)) => {
                self.pos += 1;
                let name = &self.text[a..b];
                if self.peek() == Some(Tok::Open) {
                    self.pos += 1;
                    let arg = self.sum()?;
                    let mut args = 1;
                    while self.peek() == Some(Tok::Comma) {
                        self.pos += 1;
                        self.sum()?;
                        args += 1;
                    }
                    if self.peek() != Some(Tok::Close) {
                        return Err(format!("missing `)` after the argument of `{name}`"));
                    }
                    let end = self.at() + 1;
                    self.pos += 1;
                    let value = if args == 1 { arg.value.map(|x| self.call(name, x, start, end)).transpose()? } else { None };
                    return self.node(start, end, value.flatten());
                }
                self.node(a, b, (name == "pi").then_some(std::f64::consts::PI))
            }
            Some(Tok::Open) => {
                self.pos += 1;
                let inner = self.sum()?;
                if self.peek() != Some(Tok::Close) {
                    return Err("missing `)`".into());
                }
                let end = self.at() + 1;
                self.pos += 1;
                self.node(start, end, inner.value)
            }
            Some(Tok::Close) => Err("unexpected `)`".into()),
            Some(Tok::Comma) => Err("unexpected `,`".into()),
            Some(Tok::Op(op)) => Err(format!("unexpected `{}`", op as char)),
            None => Err("the expression ends too early".into()),
        }
    }

    /// The value of a one-argument function at a constant argument, or an
    /// error at a pole or outside the real domain. `None`: an unknown
    /// function (symbolica reports it).
    fn call(&self, name: &str, x: f64, start: usize, end: usize) -> Result<Option<f64>, String> {
        let s = self.text[start..end].trim();
        // cos of an odd multiple of π/2 is ~6e-17 in floating point: a pole
        // of tan and sec within rounding of the argument.
        let at_pole = |x: f64| x.cos().abs() <= 4.0 * f64::EPSILON * x.abs().max(1.0);
        let v = match name {
            "sin" => x.sin(),
            "cos" => x.cos(),
            "tan" | "sec" if at_pole(x) => return Err(format!("`{s}` is infinite (its argument is an odd multiple of pi/2)")),
            "tan" => x.tan(),
            "sec" => 1.0 / x.cos(),
            "asin" | "acos" if x.abs() > 1.0 => return Err(format!("`{s}` is not real: the argument of {name} must lie in [-1, 1]")),
            "asin" => x.asin(),
            "acos" => x.acos(),
            "atan" => x.atan(),
            "exp" => x.exp(),
            "log" if x == 0.0 => return Err(format!("`{s}` is -infinity (the logarithm of zero)")),
            "log" if x < 0.0 => return Err(format!("`{s}` is not real (the logarithm of a negative number)")),
            "log" => x.ln(),
            "sqrt" if x < 0.0 => return Err(format!("`{s}` is not real (the square root of a negative number)")),
            "sqrt" => x.sqrt(),
            _ => return Ok(None),
        };
        if !v.is_finite() {
            return Err(format!("`{s}` overflows: its value is beyond the range of floating-point numbers"));
        }
        Ok(Some(v))
    }

    fn finite(&self, n: Node) -> Result<(), String> {
        match n.value {
            Some(v) if !v.is_finite() => Err(format!("`{}` is not finite (its value overflows)", self.src(n))),
            _ => Ok(()),
        }
    }
}

/// Checks an expression's text against the bounds above and for constant
/// subexpressions that are not finite, before symbolica parses it. The
/// error says what is wrong and quotes the offending part.
pub fn check_text(text: &str) -> Result<(), String> {
    text_size(text).map(|_| ())
}

/// The size of an expression's text as (nodes, nesting depth), after the
/// checks of [`check_text`]: how close it comes to [`MAX_EXPR_NODES`] and
/// [`MAX_NESTING`].
pub fn text_size(text: &str) -> Result<(usize, usize), String> {
    if text.len() > MAX_EXPR_CHARS {
        return Err(format!(
            "the expression is {} characters long, more than the limit of {MAX_EXPR_CHARS}: split it into [[definition]]s",
            text.len()
        ));
    }
    let toks = tokenize(text)?;
    if toks.is_empty() {
        return Err("empty expression".into());
    }
    let mut p = Parser { text, toks, pos: 0, nodes: 0, depth: 0, max_depth: 0 };
    p.sum()?;
    match p.peek() {
        None => Ok((p.nodes, p.max_depth)),
        Some(Tok::Close) => Err("unexpected `)`".into()),
        Some(_) => Err(format!("unexpected text at `{}`", &text[p.at()..].chars().take(20).collect::<String>())),
    }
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
            let e = check_text(s).expect_err(s);
            assert!(e.contains(want), "{s}: got `{e}`, want `{want}`");
        }
    }

    #[test]
    fn nesting_and_size_are_bounded() {
        let deep = format!("{}theta{}", "sin(".repeat(300), ")".repeat(300));
        assert!(check_text(&deep).unwrap_err().contains("nested more than 32 levels"));
        let sums = format!("{}m4{}", "m4*(1/2 + ".repeat(200), ")".repeat(200));
        assert!(check_text(&sums).unwrap_err().contains("nested more than 32 levels"));
        let signs = format!("{}x", "-".repeat(100_000));
        assert!(check_text(&signs).unwrap_err().contains("characters long"));
        let signs = format!("{}x", "-".repeat(100));
        assert!(check_text(&signs).unwrap_err().contains("nested"));
        let powers = (0..100).map(|_| "x").collect::<Vec<_>>().join("^");
        assert!(check_text(&powers).unwrap_err().contains("nested"));
        let wide = (1..1000).map(|k| format!("cos({k}*theta)")).collect::<Vec<_>>().join("+");
        assert!(check_text(&wide).unwrap_err().contains("too large"));
        // Just inside the bounds.
        let ok = format!("{}theta{}", "sin(".repeat(15), ")".repeat(15));
        check_text(&ok).unwrap();
    }
}
