//! Long straight-line functions, split into nested scopes.
//!
//! rustc gives every `let` a lexical scope nested in the previous one, and
//! LLVM walks that nesting recursively when it writes debug info: a debug
//! build of a function with about 3 000 `let`s in a row overflows rustc's
//! stack (rustc 1.95, measured). Large models produce tens of thousands.
//! So a long run of statements becomes blocks of at most [`LETS_PER_SCOPE`] `let`s,
//! each of which hands the values that later code needs to the enclosing
//! scope:
//!
//! ```text
//! let [t7, t9]: [f64; 2] = { let t5 = …; let t7 = …; let t9 = …; [t7, t9] };
//! ```
//!
//! The nesting depth is then at most the number of blocks plus [`LETS_PER_SCOPE`].
//! In release builds the arrays are scalarized away; the emitted values and
//! their order of evaluation are unchanged.

use rustc_hash::FxHashMap;
use proc_macro2::{Ident, TokenStream, TokenTree};
use quote::quote;

/// The most `let` statements in one block.
pub const LETS_PER_SCOPE: usize = 400;

/// Every identifier in `ts`, recursively.
fn idents(ts: &TokenStream, out: &mut Vec<Ident>) {
    for t in ts.clone() {
        match t {
            TokenTree::Ident(i) => out.push(i),
            TokenTree::Group(g) => idents(&g.stream(), out),
            _ => {}
        }
    }
}

/// The names a `let PATTERN = …;` statement binds, and the tokens after `=`.
fn split_let(stmt: &TokenStream) -> (Vec<Ident>, TokenStream) {
    let mut it = stmt.clone().into_iter().peekable();
    match it.peek() {
        Some(TokenTree::Ident(i)) if i == "let" => {}
        _ => return (vec![], stmt.clone()),
    }
    it.next();
    let mut pattern = TokenStream::new();
    for t in it.by_ref() {
        if let TokenTree::Punct(p) = &t
            && p.as_char() == '='
        {
            break;
        }
        pattern.extend([t]);
    }
    let mut defs = Vec::new();
    idents(&pattern, &mut defs);
    defs.retain(|i| i != "mut");
    (defs, it.collect())
}

/// Splits `stmts` (straight-line `let` statements binding `f64` values,
/// each name bound once) into blocks; `tails` is the code after them.
pub fn scoped_lets(stmts: Vec<TokenStream>, tails: &[&TokenStream]) -> Vec<TokenStream> {
    if stmts.len() <= LETS_PER_SCOPE {
        return stmts;
    }
    let parsed: Vec<(Vec<Ident>, TokenStream)> = stmts.iter().map(split_let).collect();
    // Index of the last statement that reads each name (usize::MAX: the tail).
    let mut last_use: FxHashMap<String, usize> = FxHashMap::default();
    for (i, (_, rhs)) in parsed.iter().enumerate() {
        let mut used = Vec::new();
        idents(rhs, &mut used);
        for u in used {
            last_use.insert(u.to_string(), i);
        }
    }
    for t in tails {
        let mut used = Vec::new();
        idents(t, &mut used);
        for u in used {
            last_use.insert(u.to_string(), usize::MAX);
        }
    }
    let mut out = Vec::new();
    let mut start = 0;
    for scope in stmts.chunks(LETS_PER_SCOPE) {
        let end = start + scope.len();
        let exports: Vec<&Ident> = parsed[start..end]
            .iter()
            .flat_map(|(defs, _)| defs)
            .filter(|d| last_use.get(&d.to_string()).is_some_and(|&u| u >= end))
            .collect();
        let k = proc_macro2::Literal::usize_unsuffixed(exports.len());
        out.push(quote!(let [#(#exports),*]: [f64; #k] = { #(#scope)* [#(#exports),*] };));
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::format_ident;

    #[test]
    fn short_runs_are_left_alone() {
        let s: Vec<TokenStream> = (0..3).map(|i| { let t = format_ident!("t{i}"); quote!(let #t = 1.0;) }).collect();
        assert_eq!(scoped_lets(s.clone(), &[]).len(), 3);
    }

    #[test]
    fn long_runs_export_only_what_later_code_reads() {
        // t0 = x; t_i = t_{i-1} + x; the tail reads the last one and t3.
        let n = 2 * LETS_PER_SCOPE + 5;
        let mut s = vec![quote!(let t0 = x;)];
        for i in 1..n {
            let (a, b) = (format_ident!("t{}", i - 1), format_ident!("t{i}"));
            s.push(quote!(let #b = #a + x;));
        }
        let last = format_ident!("t{}", n - 1);
        let tail = quote!(#last * t3);
        let out = scoped_lets(s, &[&tail]);
        assert_eq!(out.len(), 3);
        let text: Vec<String> = out.iter().map(|t| t.to_string()).collect();
        // Block 1 hands on t3 (read by the tail) and its last value (read by block 2).
        let first_export = text[0].split('=').next().unwrap().to_string();
        let prev = format!("t{}", LETS_PER_SCOPE - 1);
        assert!(first_export.contains("t3") && first_export.contains(&prev), "{first_export}");
        assert!(text[0].contains("[f64 ; 2]"), "{}", &text[0][..80]);
        assert!(text[2].starts_with(&format!("let [{last}] : [f64 ; 1]")), "{}", &text[2][..60]);
        // It is valid Rust.
        let body = quote!(fn f(x: f64) -> f64 { #(#out)* #tail });
        syn::parse2::<syn::File>(body).expect("parses");
    }
}
