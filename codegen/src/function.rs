//! The blocks of generated functions: the arguments rebound to emitter
//! names, the model's names bound from them, then straight-line code.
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
    /// `qdd: &[f64; NQ]` (accelerations, for the inverse dynamics).
    pub qdd: bool,
    /// `p: &Params`.
    pub p: bool,
}

impl Args {
    /// `(x, u, p)`: the dynamics functions.
    pub const XU: Args = Args { q: false, x: true, u: true, qdd: false, p: true };
    /// `(x, p)`: energy and outputs.
    pub const X: Args = Args { q: false, x: true, u: false, qdd: false, p: true };
    /// `(x, qdd, p)`: the inverse dynamics.
    pub const XQDD: Args = Args { q: false, x: true, u: false, qdd: true, p: true };
    /// `(q, p)`: the mass matrix and the definitions.
    pub const Q: Args = Args { q: true, x: false, u: false, qdd: false, p: true };
    /// `(p)`: linearizations, equilibria, requirements.
    pub const P: Args = Args { q: false, x: false, u: false, qdd: false, p: true };

    /// `let (_x, _u, _p) = (x, u, p);` for the arguments present.
    fn rebind(self) -> TokenStream {
        let names: Vec<&str> = [("q", self.q), ("x", self.x), ("u", self.u), ("qdd", self.qdd), ("p", self.p)]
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
/// velocities from `_x` (or `_q`), inputs from `_u`, accelerations from
/// `_qdd`, parameters from `_p`.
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
        } else if let Some(i) = d.qdd.iter().position(|s| s == v).filter(|_| args.qdd) {
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            out.push(quote!(let #name = _qdd[#i];));
        } else {
            out.push(quote!(let #name = _p.#name;));
        }
    }
    out
}

/// A function body: the arguments rebound, `stmts` (split into blocks when
/// long, see [`crate::chunk`]), then `tail`.
pub fn fn_block(args: Args, stmts: Vec<TokenStream>, tail: TokenStream) -> TokenStream {
    let stmts = crate::scopes::scoped_lets(stmts, &[&tail]);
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
pub fn simple_fn(d: &Derivation, exprs: &[Expr], args: Args, inline: bool) -> Simple {
    let mut dag = Dag::of(d);
    let roots: Vec<Id> = exprs.iter().map(|e| dag.lower(e)).collect();
    let Emitted { stmts, outputs, ops, vars } = if inline { emit_inline(&dag, &roots) } else { emit(&dag, &roots) };
    let mut body = bindings(d, &vars, args);
    body.extend(stmts);
    Simple { stmts: body, outputs, ops }
}
