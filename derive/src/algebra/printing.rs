//! Expressions as text: the readable infix form of `Display` (parseable by
//! the model-file expression reader) and LaTeX for reports.

use std::fmt;
use std::ops::Neg;

use super::expr::{Expr, Func, Rational, split_fraction};

impl Expr {
    /// LaTeX form; `names` maps a symbol to its LaTeX spelling.
    pub fn to_latex(&self, names: &dyn Fn(&str) -> String) -> String {
        latex(self, names, 0)
    }
}

/// Precedence: 0 sum, 1 product, 2 power/atom.
fn prec(e: &Expr) -> u8 {
    match e {
        Expr::Add(_) => 0,
        Expr::Mul(_) => 1,
        Expr::Num(r) if r.num < 0 || r.den != 1 => 1,
        _ => 2,
    }
}

impl fmt::Display for Expr {
    /// A readable infix form with `^`, `/` and function calls, parseable by
    /// the model-file expression parser.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", text(self))
    }
}

fn paren_if(s: String, cond: bool) -> String {
    if cond { format!("({s})") } else { s }
}

/// Joins printed terms with ` + `, or ` - ` for a term printed with a
/// leading minus sign.
fn join_signed(terms: impl Iterator<Item = String>) -> String {
    let mut out = String::new();
    for (i, s) in terms.enumerate() {
        if i == 0 {
            out.push_str(&s);
        } else if let Some(rest) = s.strip_prefix('-') {
            out.push_str(" - ");
            out.push_str(rest);
        } else {
            out.push_str(" + ");
            out.push_str(&s);
        }
    }
    out
}

fn text(e: &Expr) -> String {
    match e {
        Expr::Num(r) => r.to_string(),
        Expr::Sym(s) => s.to_string(),
        Expr::Add(v) => join_signed(v.iter().map(text)),
        Expr::Mul(_) => {
            let (c, num, den) = split_fraction(e);
            let sign = if c.num < 0 { "-" } else { "" };
            let c = if c.num < 0 { c.neg() } else { c };
            let mut parts: Vec<String> = Vec::new();
            if c.num != 1 || num.is_empty() {
                parts.push(c.num.to_string());
            }
            for f in &num {
                parts.push(paren_if(text(f), prec(f) < 2));
            }
            let mut s = format!("{sign}{}", parts.join("*"));
            let mut dens: Vec<String> =
                den.iter().map(|f| paren_if(text(f), prec(f) < 2)).collect();
            if c.den != 1 {
                dens.insert(0, c.den.to_string());
            }
            if !dens.is_empty() {
                let d = dens.join("*");
                s = format!("{s}/{}", paren_if(d, dens.len() > 1));
            }
            s
        }
        Expr::Pow(b, p) => {
            if p.num < 0 {
                let inner = Expr::pow((**b).clone(), p.neg());
                return format!("1/{}", paren_if(text(&inner), prec(&inner) < 2));
            }
            if *p == Rational::HALF {
                return format!("sqrt({})", text(b));
            }
            let bs = paren_if(text(b), prec(b) < 2 || matches!(**b, Expr::Pow(..)));
            if p.is_integer() { format!("{bs}^{}", p.num) } else { format!("{bs}^({p})") }
        }
        Expr::Fun(func, a) => format!("{}({})", func.name(), text(a)),
    }
}

fn latex(e: &Expr, names: &dyn Fn(&str) -> String, _depth: usize) -> String {
    let l = |x: &Expr| latex(x, names, 0);
    let lp = |x: &Expr| paren_if_latex(l(x), prec(x) < 2);
    match e {
        Expr::Num(r) => {
            if r.den == 1 {
                r.num.to_string()
            } else {
                let s = if r.num < 0 { "-" } else { "" };
                format!("{s}\\frac{{{}}}{{{}}}", r.num.abs(), r.den)
            }
        }
        Expr::Sym(s) => names(s),
        Expr::Add(v) => join_signed(v.iter().map(l)),
        Expr::Mul(_) => {
            let (c, num, den) = split_fraction(e);
            let sign = if c.num < 0 { "-" } else { "" };
            let c = if c.num < 0 { c.neg() } else { c };
            let mut top: Vec<String> = Vec::new();
            if c.num != 1 || num.is_empty() {
                top.push(c.num.to_string());
            }
            top.extend(num.iter().map(lp));
            let top = top.join(" ");
            let mut bottom: Vec<String> = Vec::new();
            if c.den != 1 {
                bottom.push(c.den.to_string());
            }
            bottom.extend(den.iter().map(lp));
            if bottom.is_empty() {
                format!("{sign}{top}")
            } else {
                format!("{sign}\\frac{{{top}}}{{{}}}", bottom.join(" "))
            }
        }
        Expr::Pow(b, p) => {
            if p.num < 0 {
                let inner = Expr::pow((**b).clone(), p.neg());
                return format!("\\frac{{1}}{{{}}}", l(&inner));
            }
            if *p == Rational::HALF {
                return format!("\\sqrt{{{}}}", l(b));
            }
            let base = match &**b {
                Expr::Fun(f, a) if matches!(f, Func::Sin | Func::Cos | Func::Tan) => {
                    return format!("\\{}^{{{}}} {}", f.name(), p, arg_latex(a, names));
                }
                other => paren_if_latex(l(other), prec(other) < 2 || matches!(other, Expr::Pow(..))),
            };
            format!("{base}^{{{p}}}")
        }
        Expr::Fun(f, a) => {
            let name = match f {
                Func::Asin => "\\arcsin".to_string(),
                Func::Acos => "\\arccos".to_string(),
                Func::Atan => "\\arctan".to_string(),
                Func::Log => "\\ln".to_string(),
                other => format!("\\{}", other.name()),
            };
            format!("{name}{}", arg_latex(a, names))
        }
    }
}

fn arg_latex(a: &Expr, names: &dyn Fn(&str) -> String) -> String {
    let s = latex(a, names, 0);
    if matches!(a, Expr::Sym(_)) { format!(" {s}") } else { format!("\\left({s}\\right)") }
}

fn paren_if_latex(s: String, cond: bool) -> String {
    if cond { format!("\\left({s}\\right)") } else { s }
}
