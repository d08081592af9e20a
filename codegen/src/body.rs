//! Function bodies: the arguments rebound to emitter names, the model's
//! names bound from them, then straight-line code; and the doc text helpers.
//!
//! A generated function takes `x`, `u`, `p` (or `q`, `p`) and first rebinds
//! them as `let (_x, _u, _p) = (x, u, p);`. Every later read goes through
//! the underscored names, which no model name can equal (model names match
//! `[a-z][a-z0-9_]*`), so a parameter or coordinate named `x`, `p` or `q`
//! binds like any other name and cannot cut a later read of the argument.

use lagrangen_derive::{Derivation, Expr};
use proc_macro2::TokenStream;
use quote::quote;

use crate::dag::{Dag, Emitted, Id, OpCount, emit, emit_inline, ident};

/// The arguments of a generated function.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Args {
    /// `q: &[f64; NQ]` (the coordinates only).
    pub q: bool,
    /// `x: &[f64; NX]`.
    pub x: bool,
    /// `u: &[f64; NU]`.
    pub u: bool,
    /// `p: &Params`.
    pub p: bool,
}

impl Args {
    /// `(x, u, p)`: the dynamics functions.
    pub const XU: Args = Args { q: false, x: true, u: true, p: true };
    /// `(x, p)`: energy and outputs.
    pub const X: Args = Args { q: false, x: true, u: false, p: true };
    /// `(q, p)`: the mass matrix and the definitions.
    pub const Q: Args = Args { q: true, x: false, u: false, p: true };
    /// `(p)`: linearizations, equilibria, requirements.
    pub const P: Args = Args { q: false, x: false, u: false, p: true };

    /// `let (_x, _u, _p) = (x, u, p);` for the arguments present.
    fn rebind(self) -> TokenStream {
        let names: Vec<&str> = [("q", self.q), ("x", self.x), ("u", self.u), ("p", self.p)]
            .iter()
            .filter(|(_, on)| *on)
            .map(|(n, _)| *n)
            .collect();
        let ours: Vec<proc_macro2::Ident> = names.iter().map(|n| ident(&format!("_{n}"))).collect();
        let theirs: Vec<proc_macro2::Ident> = names.iter().map(|n| ident(n)).collect();
        match names.len() {
            1 => {
                let (a, b) = (&ours[0], &theirs[0]);
                quote!(let #a = #b;)
            }
            _ => quote!(let (#(#ours),*) = (#(#theirs),*);),
        }
    }
}

/// Binds the model names that a function body uses: coordinates and
/// velocities from `_x` (or `_q`), inputs from `_u`, parameters from `_p`.
pub fn bindings(d: &Derivation, vars: &[String], args: Args) -> Vec<TokenStream> {
    let mut out = Vec::new();
    for v in vars {
        let name = ident(v);
        if let Some(i) = d.q.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            let src = if args.q { quote!(_q[#i]) } else { quote!(_x[#i]) };
            out.push(quote!(let #name = #src;));
        } else if let Some(i) = d.qd.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i + d.nq());
            out.push(quote!(let #name = _x[#i];));
        } else if let Some(i) = d.u.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            out.push(quote!(let #name = _u[#i];));
        } else {
            out.push(quote!(let #name = _p.#name;));
        }
    }
    out
}

/// A function body: the arguments rebound, `stmts` (split into blocks when
/// long, see [`crate::chunk`]), then `tail`.
pub fn body_block(args: Args, stmts: Vec<TokenStream>, tail: TokenStream) -> TokenStream {
    let stmts = crate::chunk::chunk_lets(stmts, &[&tail]);
    let rebind = args.rebind();
    quote!(#rebind #(#stmts)* #tail)
}

/// The bindings and straight-line code that evaluate `exprs`, the
/// expression of each, and the operation count.
pub struct Simple {
    pub stmts: Vec<TokenStream>,
    pub outputs: Vec<TokenStream>,
    pub ops: OpCount,
}

/// Straight-line code for scalar roots. With `inline`, a root used nowhere
/// else is returned as an expression rather than bound: only for a function
/// that returns one scalar (inside an array literal, a long expression
/// broken across lines reads like a missing comma).
pub fn simple_body(d: &Derivation, exprs: &[Expr], args: Args, inline: bool) -> Simple {
    let mut dag = Dag::of(d);
    let roots: Vec<Id> = exprs.iter().map(|e| dag.lower(e)).collect();
    let Emitted { stmts, outputs, ops, vars } = if inline { emit_inline(&dag, &roots) } else { emit(&dag, &roots) };
    let mut body = bindings(d, &vars, args);
    body.extend(stmts);
    Simple { stmts: body, outputs, ops }
}

/// `#[doc = …]` attributes, one per line of `text`.
pub fn doc_lines(text: &str) -> Vec<TokenStream> {
    text.lines()
        .map(|l| {
            let l = if l.is_empty() { String::new() } else { format!(" {l}") };
            let l = doc_literal(&l);
            quote!(#[doc = #l])
        })
        .collect()
}

/// The literal of a one-line doc string `s`: a raw string, `r"…"` with as
/// many `#` as it needs, so that the text is not escaped here and unescaped
/// again by the printer ([`crate::items`]); that was about a tenth of
/// emitting a small model. A text of several lines (or with a carriage
/// return, which a raw string cannot hold) is an ordinary string literal,
/// which the printer keeps as an attribute.
pub fn doc_literal(s: &str) -> proc_macro2::Literal {
    if s.contains(['\n', '\r']) {
        return proc_macro2::Literal::string(s);
    }
    let mut fence = String::new();
    while s.contains(&format!("\"{fence}")) {
        fence.push('#');
    }
    format!("r{fence}\"{s}\"{fence}").parse().unwrap_or_else(|_| proc_macro2::Literal::string(s))
}

/// The most characters of a formula shown in a doc comment.
const FORMULA_CHARS: usize = 600;

/// A readable formula for a doc comment, as a Markdown code span (so that
/// rustdoc shows `*` and `[i]` as written), cut after [`FORMULA_CHARS`]
/// characters with a note of its size.
pub fn formula(e: &Expr) -> String {
    // A long sum is printed only as far as the doc comment shows it (the
    // printed terms of the first k summands are a prefix of the whole):
    // large models have formulas of megabytes.
    let s = match e {
        Expr::Add(v) => {
            let (mut k, mut len) = (0, 0);
            while k < v.len() && len <= FORMULA_CHARS + 200 {
                len += v[k].to_string().len() + 3;
                k += 1;
            }
            let head = if k < v.len() { Expr::add(v[..k].to_vec()).to_string() } else { String::new() };
            if head.len() > FORMULA_CHARS { head } else { e.to_string() }
        }
        _ => e.to_string(),
    };
    if s.len() > FORMULA_CHARS {
        let cut = s.char_indices().take(FORMULA_CHARS).last().map(|(i, c)| i + c.len_utf8()).unwrap_or(0);
        format!("`{} …` (cut; {} nodes in all)", &s[..cut], e.size())
    } else {
        format!("`{s}`")
    }
}

/// `name = formula`, as a code span (cut like [`formula`]).
pub fn equation(name: &str, e: &Expr) -> String {
    let f = formula(e);
    format!("`{name} = {}", &f[1..])
}

/// The order of the state and the inputs, for every function's doc:
/// "x = [theta, theta_dot], u = [tau_u, f_g]".
pub fn state_order(d: &Derivation) -> String {
    let names: Vec<String> = d.q.iter().chain(&d.qd).cloned().collect();
    format!("`x = [{}]`, `u = [{}]`", names.join(", "), d.u.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value of a string literal, by syn (an independent parser).
    fn value(lit: &proc_macro2::Literal) -> String {
        syn::parse2::<syn::LitStr>(quote!(#lit)).expect("a string literal").value()
    }

    #[test]
    fn doc_literals_hold_their_text_verbatim() {
        for text in [" plain", " a \"quoted\" name", " \"# and \"## in a row", " θ̇ · ∂M/∂q, a back\\slash", ""] {
            let lit = doc_literal(text);
            assert!(lit.to_string().starts_with('r'), "{text}: {lit}");
            assert_eq!(value(&lit), text);
            // The printer writes it as a `///` line, unchanged.
            let lines = crate::items::file_lines(quote!(#[doc = #lit] const X: f64 = 1.0;), &[]);
            assert_eq!(lines[0], format!("///{text}").trim_end());
        }
        // Several lines, or a carriage return: an ordinary string.
        for text in ["two\nlines", "a\rb"] {
            let lit = doc_literal(text);
            assert!(lit.to_string().starts_with('"'), "{lit}");
            assert_eq!(value(&lit), text);
        }
    }
}
