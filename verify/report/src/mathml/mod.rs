//! LaTeX → MathML for the reports, with no script and no network: Chromium
//! and Firefox typeset MathML natively. [`parse`] reads the LaTeX subset that
//! lagrangen prints into a [`Node`] tree, `breaking` breaks sums that are
//! wider than the page, and [`document`] splits a LaTeX document (derive's
//! `--format latex`) into paragraphs and displayed formulas.

mod breaking;
pub mod document;
mod node;
mod parse;

pub use document::{Block, blocks};
pub use node::{Columns, Node};
pub use parse::parse;

/// The widest line of a displayed formula, em of the math font: an A4 page
/// in portrait with 15 mm margins holds 180 mm ≈ 680 px, 42 em at 16 px; the
/// budget keeps a margin for the estimate ([`Node::width`]).
pub const LINE_BUDGET_EM: f64 = 36.0;

fn annotated(tree: &Node, latex: &str) -> String {
    let mut body = String::new();
    tree.mathml(&mut body);
    let tex = latex.trim().replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    format!("<semantics><mrow>{body}</mrow><annotation encoding=\"application/x-tex\">{tex}</annotation></semantics>")
}

/// A displayed formula: `<math display="block">`, its long sums broken into
/// lines of at most [`LINE_BUDGET_EM`], the LaTeX kept as an annotation.
pub fn display(latex: &str) -> String {
    let tree = breaking::fit(parse(latex), LINE_BUDGET_EM);
    format!("<math display=\"block\">{}</math>", annotated(&tree, latex))
}

/// A formula in running text: `<math>`.
pub fn inline(latex: &str) -> String {
    format!("<math>{}</math>", annotated(&parse(latex), latex))
}

/// A number as LaTeX with `digits` significant digits: plain between 10⁻³
/// and 10⁵, else `m \cdot 10^{e}`.
pub fn number(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return if v.is_nan() { "\\text{NaN}".into() } else if v > 0.0 { "\\infty".into() } else { "-\\infty".into() };
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if (1e-3..1e5).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        return if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    }
    let s = format!("{v:.p$e}", p = digits.saturating_sub(1));
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    format!("{m} \\cdot 10^{{{e}}}")
}

/// A matrix as LaTeX: `\begin{bmatrix} … \end{bmatrix}`, each entry with
/// `digits` significant digits.
pub fn matrix(rows: &[Vec<f64>], digits: usize) -> String {
    let body: Vec<String> = rows.iter().map(|r| r.iter().map(|v| number(*v, digits)).collect::<Vec<_>>().join(" & ")).collect();
    format!("\\begin{{bmatrix}} {} \\end{{bmatrix}}", body.join(" \\\\ "))
}

#[cfg(test)]
mod tests;
