//! The text of generated doc comments: `#[doc]` attributes from text,
//! formulas as Markdown code spans, the order of the state and the inputs.

use lagrangen_derive::{Derivation, Expr};
use proc_macro2::TokenStream;
use quote::quote;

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
