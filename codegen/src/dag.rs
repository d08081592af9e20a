//! The lowered DAG printed as Rust tokens.
//!
//! The derivation's expressions are lowered into lagrangen-ir's hash-consed
//! DAG of machine operations (`lagrangen_derive::lower`), so a
//! sub-expression that occurs in several outputs of one function is
//! computed once; here its nodes become `let` statements and expressions,
//! with `sin`/`cos` of the same argument from one `sin_cos` call.
//!
//! Hygiene: every name the emitter introduces starts with an underscore
//! (`_t3`, `_s1`/`_c1`, and in the module emitter `_m0_0`, `_l0_0`, `_z0_0`,
//! the arguments rebound as `_x`, `_u`, `_p`, `_q`, the math shim `_m`),
//! and model names match `[a-z][a-z0-9_]*`, so no model name can shadow
//! one of ours or be shadowed by it: by construction, not by a list of
//! reserved words.

use lagrangen_ir::dag::for_children;
use lagrangen_ir::Func;
use proc_macro2::{Delimiter, Group, Ident, Span, TokenStream, TokenTree};
use quote::quote;

pub use lagrangen_ir::{Id, Node, reachable};

/// The DAG under construction: lagrangen-ir's DAG with the lowering of the
/// derivation's expressions into it (`lower`), and its methods.
pub use lagrangen_derive::lower::Lowering as Dag;

/// Operation counts of a function, for its doc comment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    pub adds: usize,
    pub muls: usize,
    pub divs: usize,
    pub sqrts: usize,
    pub trig: usize,
}

impl OpCount {
    pub fn doc(&self) -> String {
        format!(
            "Operation count: {} adds/subs, {} muls, {} divs, {} sqrts, {} trig/transcendental calls.",
            self.adds, self.muls, self.divs, self.sqrts, self.trig
        )
    }
}

pub fn ident(s: &str) -> Ident {
    Ident::new(s, Span::call_site())
}

/// The constants of `core::f64::consts` that a folded literal may equal
/// (π and its simple multiples come from `pi` in model files): emitted by
/// name, which is exact and what clippy's `approx_constant` asks for.
const NAMED_CONSTANTS: &[(f64, &str)] = &[
    (std::f64::consts::PI, "PI"),
    (std::f64::consts::TAU, "TAU"),
    (std::f64::consts::FRAC_PI_2, "FRAC_PI_2"),
    (std::f64::consts::FRAC_PI_3, "FRAC_PI_3"),
    (std::f64::consts::FRAC_PI_4, "FRAC_PI_4"),
    (std::f64::consts::FRAC_PI_6, "FRAC_PI_6"),
    (std::f64::consts::FRAC_PI_8, "FRAC_PI_8"),
    (std::f64::consts::FRAC_1_PI, "FRAC_1_PI"),
    (std::f64::consts::FRAC_2_PI, "FRAC_2_PI"),
];

/// An `f64` literal: the shortest decimal that round-trips (`2.0`, not
/// `2f64`), or a named constant of `core::f64::consts` when `v` is one
/// exactly (`::core` is the extern crate, which no model name can shadow).
pub fn lit(v: f64) -> TokenStream {
    if let Some((_, name)) = NAMED_CONSTANTS.iter().find(|(c, _)| *c == v.abs()) {
        let name = ident(name);
        return if v < 0.0 { quote!(-::core::f64::consts::#name) } else { quote!(::core::f64::consts::#name) };
    }
    let l = proc_macro2::Literal::f64_suffixed(v);
    let s = l.to_string();
    // Prefer `2.0` over `2f64`.
    let s = s.trim_end_matches("f64");
    let s = if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s.to_string()
    } else {
        format!("{s}.0")
    };
    s.parse().expect("float literal")
}

/// Straight-line code for a set of outputs.
pub struct Emitted {
    /// `let` statements, in dependency order.
    pub stmts: Vec<TokenStream>,
    /// One expression per output root.
    pub outputs: Vec<TokenStream>,
    pub ops: OpCount,
    /// The names of the `Var` inputs used.
    pub vars: Vec<String>,
}

/// Emits the nodes reachable from `roots`: a node used more than once gets a
/// `let`, and so does every root (its output is then one identifier);
/// single-use nodes are inlined into their user.
pub fn emit(dag: &lagrangen_ir::Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, true)
}

/// Like [`emit`], but a root that nothing else uses is returned as an
/// expression instead of being bound (for a function that returns it
/// directly: no `let x = …; x`).
pub fn emit_inline(dag: &lagrangen_ir::Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, false)
}

fn emit_with(dag: &lagrangen_ir::Dag, roots: &[Id], bind_roots: bool) -> Emitted {
    let n = dag.nodes.len();
    let mut uses = vec![0usize; n];
    let mut live = vec![false; n];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        uses[id] += 1;
        if live[id] {
            continue;
        }
        live[id] = true;
        for_children(&dag.nodes[id], |c| stack.push(c));
    }
    if bind_roots {
        for &r in roots {
            uses[r] += 1;
        }
    }
    // sin/cos pairs on the same argument, by argument.
    let mut trig_pairs: Vec<(Option<Id>, Option<Id>)> = vec![(None, None); n];
    for (id, _) in live.iter().enumerate().filter(|(_, l)| **l) {
        match dag.nodes[id] {
            Node::Fun(Func::Sin, a) => trig_pairs[a].0 = Some(id),
            Node::Fun(Func::Cos, a) => trig_pairs[a].1 = Some(id),
            _ => {}
        }
    }
    let mut ops = OpCount::default();
    // The tokens of each emitted node. A node used once is moved into its
    // user; a node used more than once is bound to a `let` (or is a leaf),
    // so its tokens are one identifier or literal and cheap to clone.
    // Expressions are concatenated by moving streams, never by
    // interpolating them into `quote!` (which copies every token of the
    // interpolated stream, quadratic in the nesting depth).
    let mut bound: Vec<Option<TokenStream>> = vec![None; n];
    let mut stmts = Vec::new();
    let mut vars = Vec::new();
    let mut counter = 0usize;
    let mut done_pairs = vec![false; n];
    let (plus, minus, times, over) = (quote!(+), quote!(-), quote!(*), quote!(/));
    for id in 0..n {
        if !live[id] {
            continue;
        }
        let node = &dag.nodes[id];
        match node {
            Node::Var(s) => {
                vars.push(s.clone());
                let i = ident(s);
                bound[id] = Some(quote!(#i));
                continue;
            }
            Node::Const(b) => {
                bound[id] = Some(lit(f64::from_bits(*b)));
                continue;
            }
            Node::Fun(Func::Sin | Func::Cos, a) => {
                if let (Some(s), Some(c)) = trig_pairs[*a] {
                    if !done_pairs[*a] {
                        done_pairs[*a] = true;
                        let arg = take(&mut bound, &uses, *a);
                        let (si, ci) = (ident(&format!("_s{counter}")), ident(&format!("_c{counter}")));
                        counter += 1;
                        stmts.push(quote!(let (#si, #ci) = _m::sin_cos(#arg);));
                        ops.trig += 1;
                        bound[s] = Some(quote!(#si));
                        bound[c] = Some(quote!(#ci));
                    }
                    continue;
                }
            }
            _ => {}
        }
        let mut b = |c: &Id| take(&mut bound, &uses, *c);
        let paren = |c: &Id, t: TokenStream| -> TokenStream {
            match dag.nodes[*c] {
                Node::Add(_) | Node::Sub(..) | Node::Neg(_) if uses[*c] <= 1 => parenthesized(t),
                Node::Mul(_) | Node::Div(..) if uses[*c] <= 1 => parenthesized(t),
                Node::Const(bits) if f64::from_bits(bits) < 0.0 => parenthesized(t),
                _ => t,
            }
        };
        let expr = match node {
            Node::Add(v) => {
                ops.adds += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(&mut b).collect();
                joined(parts, &plus)
            }
            Node::Sub(a, c) => {
                ops.adds += 1;
                let x = b(a);
                let y = paren(c, b(c));
                joined([x, y], &minus)
            }
            Node::Mul(v) => {
                ops.muls += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(|c| paren(c, b(c))).collect();
                joined(parts, &times)
            }
            Node::Div(a, c) => {
                ops.divs += 1;
                let x = paren(a, b(a));
                let y = paren(c, b(c));
                joined([x, y], &over)
            }
            Node::Neg(a) => {
                let mut t = minus.clone();
                t.extend(paren(a, b(a)));
                t
            }
            Node::Sqrt(a) => {
                ops.sqrts += 1;
                let x = b(a);
                call(quote!(_m::sqrt), x)
            }
            Node::Fun(f, a) => {
                ops.trig += 1;
                let x = b(a);
                let name = ident(f.name());
                call(quote!(_m::#name), x)
            }
            Node::Var(_) | Node::Const(_) => unreachable!(),
        };
        if uses[id] > 1 {
            let t = ident(&format!("_t{counter}"));
            counter += 1;
            let mut stmt = quote!(let #t =);
            stmt.extend([expr, quote!(;)]);
            stmts.push(stmt);
            bound[id] = Some(quote!(#t));
        } else {
            bound[id] = Some(expr);
        }
    }
    vars.sort();
    vars.dedup();
    let outputs = roots.iter().map(|r| bound[*r].clone().expect("every root is emitted")).collect();
    Emitted { stmts, outputs, ops, vars }
}

/// The tokens of an emitted child: moved out when the child is used once,
/// cloned (one identifier or literal) when it is bound or a leaf.
fn take(bound: &mut [Option<TokenStream>], uses: &[usize], c: Id) -> TokenStream {
    let t = if uses[c] > 1 { bound[c].clone() } else { bound[c].take() };
    t.expect("a child is emitted before its user, and a single-use child once")
}

/// `parts` separated by `sep`, by moving the streams.
fn joined(parts: impl IntoIterator<Item = TokenStream>, sep: &TokenStream) -> TokenStream {
    let mut out = TokenStream::new();
    for (i, p) in parts.into_iter().enumerate() {
        if i > 0 {
            out.extend(sep.clone());
        }
        out.extend(p);
    }
    out
}

/// `( t )`.
fn parenthesized(t: TokenStream) -> TokenStream {
    TokenStream::from(TokenTree::Group(Group::new(Delimiter::Parenthesis, t)))
}

/// `path ( arg )`.
fn call(mut path: TokenStream, arg: TokenStream) -> TokenStream {
    path.extend(parenthesized(arg));
    path
}
