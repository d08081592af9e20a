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
//! The parse is a small recursive-descent parser, bounded in depth and
//! size like the mechanism file's (64 levels, 4 096 nodes); evaluation is a
//! walk of the tree, with no symbolica. Where the argument of `square` or
//! `step` is affine in t, [`TimeFn::breakpoints`] gives the switching
//! times, so that the integrators step exactly onto them.

use std::f64::consts::PI;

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

const MAX_DEPTH: usize = 64;
const MAX_NODES: usize = 4096;

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    depth: usize,
    nodes: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    fn node(&mut self, n: Node) -> Result<Node, String> {
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return Err(format!("the expression is too large (more than {MAX_NODES} operations)"));
        }
        Ok(n)
    }
    fn enter(&mut self) -> Result<(), String> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(format!("the expression is nested more than {MAX_DEPTH} levels deep"));
        }
        Ok(())
    }
    fn sum(&mut self) -> Result<Node, String> {
        self.enter()?;
        let mut a = self.product()?;
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            let b = self.product()?;
            a = self.node(Node::Bin(op, Box::new(a), Box::new(b)))?;
        }
        self.depth -= 1;
        Ok(a)
    }
    fn product(&mut self) -> Result<Node, String> {
        let mut a = self.unary()?;
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            let b = self.unary()?;
            a = self.node(Node::Bin(op, Box::new(a), Box::new(b)))?;
        }
        Ok(a)
    }
    fn unary(&mut self) -> Result<Node, String> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                self.enter()?;
                let a = self.unary()?;
                self.depth -= 1;
                self.node(Node::Neg(Box::new(a)))
            }
            Some(b'+') => {
                self.i += 1;
                self.enter()?;
                let a = self.unary();
                self.depth -= 1;
                a
            }
            _ => self.power(),
        }
    }
    fn power(&mut self) -> Result<Node, String> {
        let base = self.primary()?;
        if self.peek() == Some(b'^') {
            self.i += 1;
            self.enter()?;
            let e = self.unary()?;
            self.depth -= 1;
            return self.node(Node::Bin(b'^', Box::new(base), Box::new(e)));
        }
        Ok(base)
    }
    fn primary(&mut self) -> Result<Node, String> {
        match self.peek() {
            Some(b'(') => {
                self.i += 1;
                let a = self.sum()?;
                if self.peek() != Some(b')') {
                    return Err("missing `)`".into());
                }
                self.i += 1;
                Ok(a)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => {
                let start = self.i;
                while self.i < self.s.len() && (self.s[self.i].is_ascii_digit() || self.s[self.i] == b'.') {
                    self.i += 1;
                }
                if self.i < self.s.len() && (self.s[self.i] == b'e' || self.s[self.i] == b'E') {
                    let mut j = self.i + 1;
                    if j < self.s.len() && (self.s[j] == b'+' || self.s[j] == b'-') {
                        j += 1;
                    }
                    if j < self.s.len() && self.s[j].is_ascii_digit() {
                        while j < self.s.len() && self.s[j].is_ascii_digit() {
                            j += 1;
                        }
                        self.i = j;
                    }
                }
                let text = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                let v: f64 = text.parse().map_err(|_| format!("malformed number `{text}`"))?;
                if !v.is_finite() {
                    return Err(format!("the number `{text}` is out of range"));
                }
                self.node(Node::Num(v))
            }
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let start = self.i;
                while self.i < self.s.len() && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_') {
                    self.i += 1;
                }
                let name = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                if self.peek() == Some(b'(') {
                    let f = match name {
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
                        _ => return Err(format!("unknown function `{name}` (supported: sin cos tan asin acos atan exp log sqrt abs square step)")),
                    };
                    self.i += 1;
                    let a = self.sum()?;
                    if self.peek() != Some(b')') {
                        return Err(format!("missing `)` after the argument of `{name}`"));
                    }
                    self.i += 1;
                    return self.node(Node::Call(f, Box::new(a)));
                }
                match name {
                    "t" => self.node(Node::T),
                    "pi" => self.node(Node::Num(PI)),
                    _ => Err(format!("unknown name `{name}`: an input signal is a function of `t` (time, s) only")),
                }
            }
            Some(c) => Err(format!("unexpected `{}`", c as char)),
            None => Err("the expression ends too early".into()),
        }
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
    pub fn parse(text: &str) -> Result<TimeFn, String> {
        if text.len() > 16_384 {
            return Err("the expression is longer than 16 384 characters".into());
        }
        if let Some(c) = text.chars().find(|c| !c.is_ascii() || c.is_ascii_control()) {
            return Err(format!("unexpected character U+{:04X}", c as u32));
        }
        if text.contains("**") {
            return Err("use `^` for powers, not `**`".into());
        }
        let mut p = Parser { s: text.as_bytes(), i: 0, depth: 0, nodes: 0 };
        let root = p.sum()?;
        if p.peek().is_some() {
            return Err(format!("unexpected text at `{}`", &text[p.i..]));
        }
        Ok(TimeFn { text: text.to_string(), root })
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
            let e = TimeFn::parse(text).unwrap_err();
            assert!(e.contains(want), "{text}: {e}");
        }
        let deep = format!("{}t{}", "sin(".repeat(100), ")".repeat(100));
        assert!(TimeFn::parse(&deep).unwrap_err().contains("nested"));
    }
}
