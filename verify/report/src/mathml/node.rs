//! The tree of a typeset formula, its MathML and an estimate of its width
//! (in em of the math font) that the line breaking uses.

use std::fmt::Write as _;

/// How the columns of a table align.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Columns {
    /// `aligned`, `align*`: right, left, right, left, …
    Aligned,
    /// Matrices and `cases`: every column centred.
    Centered,
    /// `cases`: every column left.
    Left,
}

/// A node of a formula.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// An identifier; `normal` for upright (multi-letter names, `\mathrm`).
    Mi(String, bool),
    /// A number.
    Mn(String),
    /// An operator, a fence or a separator.
    Mo(String),
    /// A binary operator where its position alone would make it a prefix
    /// (the `+` that starts a continued line).
    BinOp(String),
    /// A stretchy fence of `\left`/`\right` (empty for `\left.`).
    Fence(String),
    /// A delimiter of a fixed size, em (`\bigl(` 1.2, `\Bigl(` 1.8, `\biggl(`
    /// 2.4, `\Biggl(` 3): it may open on one line of an alignment and close
    /// on another.
    Big(String, f64),
    /// Text (`\text{…}`).
    Text(String),
    /// Horizontal space, em.
    Space(f64),
    /// A group.
    Row(Vec<Node>),
    /// numerator, denominator.
    Frac(Box<Node>, Box<Node>),
    /// √ of the node.
    Sqrt(Box<Node>),
    /// radicand, index.
    Root(Box<Node>, Box<Node>),
    /// base, subscript, superscript (either may be absent).
    Script(Box<Node>, Option<Box<Node>>, Option<Box<Node>>),
    /// A large operator (∑, ∏) with limits below and above: under it in
    /// displayed formulas, beside it in running text (MathML's movable limits).
    Limits(Box<Node>, Option<Box<Node>>, Option<Box<Node>>),
    /// base and the accent above it (`˙`, `¨`, `^`, …).
    Accent(Box<Node>, String),
    /// rows of cells.
    Table(Vec<Vec<Node>>, Columns),
    /// A command this converter does not know (shown, never dropped).
    Unknown(String),
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

impl Node {
    /// Whether this is the operator `s`.
    pub fn is_mo(&self, s: &str) -> bool {
        matches!(self, Node::Mo(o) | Node::BinOp(o) if o == s)
    }

    /// An estimate of the rendered width, em of the math font: letters ½ em,
    /// binary operators with their spaces 1.3 em, fractions the wider of
    /// their parts, scripts at 0.7. It errs towards too wide, so that the
    /// breaking keeps lines inside the page.
    pub fn width(&self) -> f64 {
        match self {
            Node::Mi(s, normal) => s.chars().count() as f64 * if *normal { 0.55 } else { 0.6 },
            Node::Mn(s) => s.chars().count() as f64 * 0.55,
            Node::Mo(s) => match s.as_str() {
                "+" | "\u{2212}" | "=" | "\u{22c5}" | "\u{00d7}" | "\u{2248}" | "<" | ">" | "\u{2264}" | "\u{2265}" | "\u{2192}" => 1.35,
                "\u{2061}" | "\u{2062}" => 0.0,
                _ => 0.45 * s.chars().count() as f64,
            },
            Node::BinOp(_) => 1.35,
            Node::Big(_, size) => 0.3 + 0.15 * size,
            Node::Fence(s) => {
                if s.is_empty() {
                    0.0
                } else {
                    0.5
                }
            }
            Node::Text(s) => s.chars().count() as f64 * 0.5,
            Node::Space(w) => *w,
            Node::Row(v) => v.iter().map(Node::width).sum(),
            Node::Frac(a, b) => a.width().max(b.width()) + 0.3,
            Node::Sqrt(a) => a.width() + 1.0,
            Node::Root(a, b) => a.width() + 1.0 + 0.5 * b.width(),
            Node::Script(b, sub, sup) => {
                b.width() + 0.72 * sub.as_ref().map_or(0.0, |s| s.width()).max(sup.as_ref().map_or(0.0, |s| s.width())) + 0.1
            }
            Node::Accent(b, _) => b.width(),
            Node::Limits(b, sub, sup) => b.width().max(0.72 * sub.as_ref().map_or(0.0, |s| s.width()).max(sup.as_ref().map_or(0.0, |s| s.width()))),
            Node::Table(rows, _) => {
                let ncols = rows.iter().map(Vec::len).max().unwrap_or(0);
                (0..ncols).map(|j| rows.iter().filter_map(|r| r.get(j)).map(Node::width).fold(0.0, f64::max) + 0.8).sum()
            }
            Node::Unknown(s) => s.chars().count() as f64 * 0.6,
        }
    }

    /// The MathML of this node (without the `<math>` element).
    pub fn mathml(&self, out: &mut String) {
        match self {
            Node::Mi(s, normal) => {
                let v = if *normal && s.chars().count() == 1 { " mathvariant=\"normal\"" } else { "" };
                let _ = write!(out, "<mi{v}>{}</mi>", esc(s));
            }
            Node::Mn(s) => {
                let _ = write!(out, "<mn>{}</mn>", esc(s));
            }
            Node::Mo(s) => {
                // Parentheses and brackets in a row do not stretch unless they are fences.
                let attr = match s.as_str() {
                    "(" | ")" | "[" | "]" | "{" | "}" | "|" => " stretchy=\"false\"",
                    // An ordinary symbol in TeX: no space around it (3/2).
                    "/" => " lspace=\"0\" rspace=\"0\"",
                    _ => "",
                };
                let _ = write!(out, "<mo{attr}>{}</mo>", esc(s));
            }
            Node::BinOp(s) => {
                let _ = write!(out, "<mo form=\"infix\">{}</mo>", esc(s));
            }
            Node::Big(s, size) => {
                let _ = write!(out, "<mo fence=\"true\" stretchy=\"true\" symmetric=\"true\" minsize=\"{size}em\" maxsize=\"{size}em\">{}</mo>", esc(s));
            }
            Node::Fence(s) => {
                let _ = write!(out, "<mo fence=\"true\" stretchy=\"true\">{}</mo>", esc(s));
            }
            Node::Text(s) => {
                let _ = write!(out, "<mtext>{}</mtext>", esc(s));
            }
            Node::Space(w) => {
                let _ = write!(out, "<mspace width=\"{w}em\"></mspace>");
            }
            Node::Row(v) => {
                out.push_str("<mrow>");
                for n in v {
                    n.mathml(out);
                }
                out.push_str("</mrow>");
            }
            Node::Frac(a, b) => {
                out.push_str("<mfrac>");
                a.mathml(out);
                b.mathml(out);
                out.push_str("</mfrac>");
            }
            Node::Sqrt(a) => {
                out.push_str("<msqrt>");
                a.mathml(out);
                out.push_str("</msqrt>");
            }
            Node::Root(a, b) => {
                out.push_str("<mroot>");
                a.mathml(out);
                b.mathml(out);
                out.push_str("</mroot>");
            }
            Node::Script(b, sub, sup) => {
                let tag = match (sub, sup) {
                    (Some(_), Some(_)) => "msubsup",
                    (Some(_), None) => "msub",
                    (None, Some(_)) => "msup",
                    (None, None) => "mrow",
                };
                let _ = write!(out, "<{tag}>");
                b.mathml(out);
                for s in [sub, sup].into_iter().flatten() {
                    s.mathml(out);
                }
                let _ = write!(out, "</{tag}>");
            }
            Node::Limits(b, sub, sup) => {
                let tag = match (sub, sup) {
                    (Some(_), Some(_)) => "munderover",
                    (Some(_), None) => "munder",
                    (None, Some(_)) => "mover",
                    (None, None) => "mrow",
                };
                let _ = write!(out, "<{tag}>");
                b.mathml(out);
                for s in [sub, sup].into_iter().flatten() {
                    s.mathml(out);
                }
                let _ = write!(out, "</{tag}>");
            }
            Node::Accent(b, a) => {
                out.push_str("<mover accent=\"true\">");
                b.mathml(out);
                let _ = write!(out, "<mo>{}</mo></mover>", esc(a));
            }
            Node::Table(rows, cols) => {
                // MathML Core renders mtd as a table cell: CSS aligns it.
                // Aligned equations keep display style (full-size fractions),
                // as LaTeX's `aligned` does; matrices are in text style.
                out.push_str(if *cols == Columns::Aligned { "<mtable displaystyle=\"true\">" } else { "<mtable>" });
                for r in rows {
                    out.push_str("<mtr>");
                    for (j, c) in r.iter().enumerate() {
                        let style = match (cols, j % 2) {
                            (Columns::Aligned, 0) => " style=\"text-align:right;padding-right:0\"",
                            (Columns::Aligned, _) => " style=\"text-align:left;padding-left:0\"",
                            (Columns::Left, _) => " style=\"text-align:left\"",
                            (Columns::Centered, _) => "",
                        };
                        let _ = write!(out, "<mtd{style}>");
                        c.mathml(out);
                        out.push_str("</mtd>");
                    }
                    out.push_str("</mtr>");
                }
                out.push_str("</mtable>");
            }
            Node::Unknown(s) => {
                let _ = write!(out, "<merror><mtext>{}</mtext></merror>", esc(s));
            }
        }
    }
}
