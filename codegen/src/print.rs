//! Printing of generated function blocks.
//!
//! The module's items are printed by [`crate::items`]; their blocks, which
//! are almost all of the code (straight-line `let`s), are printed here
//! directly from their tokens: parsing tens of thousands of statements
//! back into a syntax tree only to print them was most of the cost of
//! emitting a large model. The layout follows prettyplease and rustfmt:
//! one statement per line, four-space indentation, spaces around binary
//! operators, and lines longer than [`WIDTH`] broken before the outermost
//! `+` or `-` (then the next level in), continued four spaces deeper.

use proc_macro2::{Delimiter, Spacing, TokenStream, TokenTree};

/// Preferred maximum line width.
pub const WIDTH: usize = 96;

/// Lines of `body` (statements and a tail expression, as in a block),
/// each indented by `indent` spaces.
pub fn block_lines(body: &TokenStream, indent: usize) -> Vec<String> {
    let mut p = Printer { lines: Vec::new(), line: String::new(), base: indent, depth: 0, marks: Vec::new() };
    p.stmts(body.clone());
    p.flush();
    p.lines
}

struct Printer {
    lines: Vec<String>,
    line: String,
    /// Indentation of the enclosing block.
    base: usize,
    /// Parenthesis / bracket depth within the current statement.
    depth: usize,
    /// Where the current line may break: before a `+` or `-` (byte offset
    /// of the space before it) at a depth.
    marks: Vec<(usize, usize)>,
}

/// What the last printed token was, which decides the space before the
/// next one (shared with [`crate::items`]).
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Prev {
    /// Start of a statement or after an opening delimiter or a comma.
    Open,
    /// After an operand: an identifier, a literal or a closing delimiter.
    Operand,
    /// After a keyword such as `let`, `mut`, `in`.
    Keyword,
    /// After a prefix operator (`-x`, `&x`, `!x`) or `.`, `..`, `::`.
    Tight,
    /// After a spaced operator (`=`, `+`, `:`), which printed its space.
    Spaced,
}

const KEYWORDS: &[&str] = &["let", "mut", "in", "for", "if", "else", "while", "return", "match", "as"];

impl Printer {
    fn flush(&mut self) {
        let marks = std::mem::take(&mut self.marks);
        if !self.line.trim().is_empty() {
            let l = std::mem::take(&mut self.line);
            let l = l.trim_end();
            if l.len() <= WIDTH || marks.is_empty() {
                self.lines.push(l.to_string());
            } else {
                let first = " ".repeat(l.len() - l.trim_start().len());
                let cont = format!("{first}    ");
                self.lines.extend(layout(l, 0, l.len(), &marks, &first, &cont));
            }
        }
        self.line.clear();
    }

    fn start_line(&mut self, indent: usize) {
        self.flush();
        self.line = " ".repeat(indent);
    }

    /// Statements separated at top-level `;`, and `{ … }` blocks (for
    /// loops, block expressions) with their contents indented.
    fn stmts(&mut self, ts: TokenStream) {
        self.start_line(self.base);
        let toks: Vec<TokenTree> = ts.into_iter().collect();
        let mut prev = Prev::Open;
        let mut i = 0;
        while i < toks.len() {
            match &toks[i] {
                TokenTree::Punct(p) if p.as_char() == ';' => {
                    self.line.push(';');
                    self.start_line(self.base);
                    prev = Prev::Open;
                    i += 1;
                }
                TokenTree::Group(g) if g.delimiter() == Delimiter::Brace => {
                    if !self.line.trim().is_empty() && !self.line.ends_with(' ') {
                        self.line.push(' ');
                    }
                    self.line.push('{');
                    let saved = self.base;
                    self.base = saved + 4;
                    self.stmts(g.stream());
                    self.base = saved;
                    self.start_line(self.base);
                    self.line.push('}');
                    // `let … = { … };` goes on with its `;`; a loop body ends the statement.
                    if matches!(toks.get(i + 1), Some(TokenTree::Punct(p)) if p.as_char() == ';') {
                        prev = Prev::Operand;
                    } else {
                        self.start_line(self.base);
                        prev = Prev::Open;
                    }
                    i += 1;
                }
                _ => {
                    let (p, used) = self.token(&toks[i..], prev);
                    prev = p;
                    i += used;
                }
            }
        }
    }

    /// Prints the token at `toks[0]` (an operator may take several joint
    /// punctuation tokens); returns the new state and the tokens used.
    fn token(&mut self, toks: &[TokenTree], prev: Prev) -> (Prev, usize) {
        match &toks[0] {
            TokenTree::Ident(i) => {
                let w = i.to_string();
                if matches!(prev, Prev::Operand | Prev::Keyword) {
                    self.line.push(' ');
                }
                self.line.push_str(&w);
                (if KEYWORDS.contains(&w.as_str()) { Prev::Keyword } else { Prev::Operand }, 1)
            }
            TokenTree::Literal(l) => {
                if matches!(prev, Prev::Operand | Prev::Keyword) {
                    self.line.push(' ');
                }
                self.line.push_str(&l.to_string());
                (Prev::Operand, 1)
            }
            TokenTree::Punct(_) => {
                let mut op = String::new();
                let mut used = 0;
                for t in toks {
                    let TokenTree::Punct(p) = t else { break };
                    op.push(p.as_char());
                    used += 1;
                    if p.spacing() == Spacing::Alone {
                        break;
                    }
                }
                let operand_before = prev == Prev::Operand;
                match op.as_str() {
                    "," | ";" => {
                        self.line.push_str(&op);
                        self.line.push(' ');
                        (Prev::Open, used)
                    }
                    "." | ".." | "::" => {
                        self.line.push_str(&op);
                        (Prev::Tight, used)
                    }
                    ":" => {
                        self.line.push_str(": ");
                        (Prev::Spaced, used)
                    }
                    "-" | "&" | "!" | "*" if !operand_before => {
                        if prev == Prev::Keyword {
                            self.line.push(' ');
                        }
                        self.line.push_str(&op);
                        (Prev::Tight, used)
                    }
                    _ => {
                        // A binary operator; a long line breaks before arithmetic.
                        if !self.line.ends_with(' ') {
                            self.line.push(' ');
                        }
                        if matches!(op.as_str(), "+" | "-") {
                            self.marks.push((self.line.len() - 1, self.depth));
                        }
                        self.line.push_str(&op);
                        self.line.push(' ');
                        (Prev::Spaced, used)
                    }
                }
            }
            TokenTree::Group(g) => {
                let (open, close) = match g.delimiter() {
                    Delimiter::Parenthesis => ("(", ")"),
                    Delimiter::Bracket => ("[", "]"),
                    Delimiter::Brace => ("{ ", " }"),
                    Delimiter::None => ("", ""),
                };
                if prev == Prev::Keyword {
                    self.line.push(' ');
                }
                self.line.push_str(open);
                let inner: Vec<TokenTree> = g.stream().into_iter().collect();
                let mut state = Prev::Open;
                let mut k = 0;
                self.depth += 1;
                while k < inner.len() {
                    let (s2, used) = self.token(&inner[k..], state);
                    state = s2;
                    k += used;
                }
                self.depth -= 1;
                if self.line.ends_with(", ") {
                    self.line.truncate(self.line.len() - 2);
                }
                self.line.push_str(close);
                (Prev::Operand, 1)
            }
        }
    }
}

/// Lays `text[start..end]` out in lines of at most [`WIDTH`] where it can:
/// terms are packed greedily, breaking before the `+`/`-` operators of the
/// least depth in the range; a term still too long is broken the same way
/// one level deeper, indented further. The first line starts with `first`,
/// the others with `cont`.
fn layout(text: &str, start: usize, end: usize, marks: &[(usize, usize)], first: &str, cont: &str) -> Vec<String> {
    let whole = text[start..end].trim_start();
    let inside: Vec<(usize, usize)> = marks.iter().copied().filter(|&(p, _)| p > start && p < end).collect();
    let level = match inside.iter().map(|m| m.1).min() {
        Some(l) if first.len() + whole.len() > WIDTH => l,
        _ => return vec![format!("{first}{whole}")],
    };
    let mut cuts: Vec<usize> = vec![start];
    cuts.extend(inside.iter().filter(|m| m.1 == level).map(|m| m.0));
    cuts.push(end);
    let deeper = format!("{cont}    ");
    let mut lines: Vec<String> = Vec::new();
    let mut cur: Option<String> = None;
    for w in cuts.windows(2) {
        let seg = &text[w[0]..w[1]];
        if let Some(c) = cur.as_mut() {
            if c.len() + seg.len() <= WIDTH {
                c.push_str(seg);
                continue;
            }
            lines.push(cur.take().expect("a line"));
        }
        let prefix = if lines.is_empty() { first } else { cont };
        if prefix.len() + seg.trim_start().len() > WIDTH && inside.iter().any(|&(p, _)| p > w[0] && p < w[1]) {
            lines.extend(layout(text, w[0], w[1], marks, prefix, &deeper));
        } else {
            cur = Some(format!("{prefix}{}", seg.trim_start()));
        }
    }
    lines.extend(cur);
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::quote;

    #[test]
    fn statements_and_operators() {
        let body = quote! {
            let t0 = l1 * l1;
            let (s1, c1) = m::sin_cos(theta1);
            let t2 = -(a - b) * c / (d + -e);
            let z = p.l1 + x[3];
            let [a, b]: [f64; 2] = { let q = 1.0; [q, q] };
            let mut jx = [[0.0f64; NX]; NX];
            for i in 0..NQ {
                jx[i][NQ + i] = 1.0;
            }
            m::cholesky_solve_rows(&chol_l, &mut rows);
            [t0, z]
        };
        let lines = block_lines(&body, 4);
        let want = [
            "    let t0 = l1 * l1;",
            "    let (s1, c1) = m::sin_cos(theta1);",
            "    let t2 = -(a - b) * c / (d + -e);",
            "    let z = p.l1 + x[3];",
            "    let [a, b]: [f64; 2] = {",
            "        let q = 1.0;",
            "        [q, q]",
            "    };",
            "    let mut jx = [[0.0f64; NX]; NX];",
            "    for i in 0..NQ {",
            "        jx[i][NQ + i] = 1.0;",
            "    }",
            "    m::cholesky_solve_rows(&chol_l, &mut rows);",
            "    [t0, z]",
        ];
        assert_eq!(lines, want);
    }

    #[test]
    fn long_lines_break_before_operators() {
        let terms: Vec<proc_macro2::Ident> = (0..40).map(|i| quote::format_ident!("term{i}")).collect();
        let body = quote!(let s = #(#terms)+*;);
        let lines = block_lines(&body, 4);
        assert!(lines.len() > 2, "{lines:?}");
        assert!(lines.iter().all(|l| l.len() <= WIDTH + 12), "{lines:?}");
        assert!(lines[1].starts_with("        + term"), "{lines:?}");
        // It is still the same code.
        let joined = lines.join("\n");
        let reparsed: syn::Stmt = syn::parse_str(&joined).unwrap();
        let original: syn::Stmt = syn::parse2(body).unwrap();
        assert_eq!(quote!(#reparsed).to_string(), quote!(#original).to_string());
    }
}
