//! The converter against MathML written by hand, and the line breaking.

use super::{Block, Node, blocks, display, parse};

fn ml(latex: &str) -> String {
    let mut s = String::new();
    parse(latex).mathml(&mut s);
    s
}

#[test]
fn fractions_roots_scripts_and_accents_by_hand() {
    assert_eq!(ml("\\frac{a}{2}"), "<mfrac><mi>a</mi><mn>2</mn></mfrac>");
    assert_eq!(ml("\\sqrt{\\beta}"), "<msqrt><mi>β</mi></msqrt>");
    assert_eq!(ml("l_{2}^{3}"), "<msubsup><mi>l</mi><mn>2</mn><mn>3</mn></msubsup>");
    assert_eq!(ml("\\beta^{3/2}"), "<msup><mi>β</mi><mrow><mn>3</mn><mo lspace=\"0\" rspace=\"0\">/</mo><mn>2</mn></mrow></msup>");
    assert_eq!(ml("\\dot{\\theta}"), "<mover accent=\"true\"><mi>θ</mi><mo>\u{02d9}</mo></mover>");
    assert_eq!(ml("\\ddot{x}"), "<mover accent=\"true\"><mi>x</mi><mo>\u{00a8}</mo></mover>");
    assert_eq!(ml("M_{11}"), "<msub><mi>M</mi><mn>11</mn></msub>");
    assert_eq!(ml("\\text{with } F_g"), "<mrow><mtext>with </mtext><msub><mi>F</mi><mi>g</mi></msub></mrow>");
}

#[test]
fn functions_fences_and_operators_by_hand() {
    // sin²θ: the square on the name, then the invisible function
    // application and a thin space; a thin space between factor and function.
    assert_eq!(ml("\\sin^{2} \\theta"), "<mrow><msup><mi>sin</mi><mn>2</mn></msup><mo>\u{2061}</mo><mspace width=\"0.1667em\"></mspace><mi>θ</mi></mrow>");
    assert_eq!(
        ml("a \\cos b"),
        "<mrow><mi>a</mi><mspace width=\"0.1667em\"></mspace><mi>cos</mi><mo>\u{2061}</mo><mspace width=\"0.1667em\"></mspace><mi>b</mi></mrow>"
    );
    // `&+ b` on a later row of an alignment continues the sum: a binary +.
    assert!(ml("\\begin{aligned} x &= a \\\\ &+ b \\end{aligned}").contains("<mo form=\"infix\">+</mo>"));
    assert_eq!(
        ml("m \\left(a - b\\right)"),
        "<mrow><mi>m</mi><mrow><mo fence=\"true\" stretchy=\"true\">(</mo><mi>a</mi><mo>\u{2212}</mo><mi>b</mi><mo fence=\"true\" stretchy=\"true\">)</mo></mrow></mrow>"
    );
    assert_eq!(ml("a \\cdot b"), "<mrow><mi>a</mi><mo>\u{22c5}</mo><mi>b</mi></mrow>");
    assert_eq!(ml("x \\quad y"), "<mrow><mi>x</mi><mspace width=\"1em\"></mspace><mi>y</mi></mrow>");
    assert_eq!(ml("0.028"), "<mn>0.028</mn>");
}

#[test]
fn aligned_and_matrices_become_tables() {
    let t = parse("\\begin{aligned} M_{11} &= a \\\\ &+ b \\end{aligned}");
    let Node::Table(rows, _) = &t else { panic!("{t:?}") };
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].len(), 2);
    // A trailing \\ adds no empty row.
    let Node::Table(rows, _) = parse("\\begin{aligned} a &= b \\\\ \\end{aligned}") else { panic!() };
    assert_eq!(rows.len(), 1);
    let m = ml("\\begin{bmatrix} 0 & 1 \\\\ 2 & 3 \\end{bmatrix}");
    assert_eq!(m.matches("<mtr>").count(), 2);
    assert_eq!(m.matches("<mtd>").count(), 4);
    // A negative entry on a later row of a matrix keeps its unary minus.
    assert!(ml("\\begin{bmatrix} 1 \\\\ -2 \\end{bmatrix}").contains("<mtd><mrow><mo>\u{2212}</mo><mn>2</mn></mrow></mtd>"));
    assert!(m.starts_with("<mrow><mo fence=\"true\" stretchy=\"true\">[</mo><mtable>"), "{m}");
}

#[test]
fn unknown_commands_are_shown_not_dropped() {
    assert_eq!(ml("\\foo x"), "<mrow><merror><mtext>\\foo</mtext></merror><mi>x</mi></mrow>");
}

/// A sum of 30 fractions is far wider than a page: it is broken before its
/// `+` into rows whose estimated width is within the budget, and no term is
/// lost.
#[test]
fn long_sums_are_broken_into_lines_within_the_budget() {
    let terms: Vec<String> = (1..=30).map(|k| format!("\\frac{{l_{{2}}^{{{k}}} \\sin \\theta}}{{{k} \\beta}}")).collect();
    let latex = format!("M_{{11}} = m_{{3}} \\left({}\\right)", terms.join(" + "));
    assert!(parse(&latex).width() > 3.0 * super::LINE_BUDGET_EM);
    let fitted = super::breaking::fit(parse(&latex), super::LINE_BUDGET_EM);
    let Node::Table(rows, _) = &fitted else { panic!("{fitted:?}") };
    assert!(rows.len() >= 4, "{} rows", rows.len());
    for r in rows {
        let w: f64 = r.iter().map(Node::width).sum();
        assert!(w <= super::LINE_BUDGET_EM, "a row of {w} em");
    }
    let html = display(&latex);
    assert_eq!(html.matches("<mfrac>").count(), 30);
    assert_eq!(html.matches("<mo>+</mo>").count() + html.matches("<mo form=\"infix\">+</mo>").count(), 29);
    // Every continued line starts with its binary +.
    assert_eq!(html.matches("<mo form=\"infix\">+</mo>").count(), rows.len() - 1);
}

#[test]
fn documents_split_into_text_and_formulas() {
    // (A comment line before \\begin{document} is the preamble's: not shown.)
    let doc = "% the file\n\\documentclass{article}\n\\usepackage{amsmath}\n\\begin{document}\n\\section*{Mass matrix}\nThe entries, with $\\beta$ defined below. % a comment\n\n\\begin{align*}\nM_{11} &= a \\\\\n  &+ b\n\\end{align*}\n\\[ x = 1 \\]\n\\end{document}\n";
    let b = blocks(doc);
    assert_eq!(
        b,
        vec![
            Block::Heading("Mass matrix".into()),
            Block::Text("The entries, with $\\beta$ defined below.".into()),
            Block::Math("\\begin{aligned}\nM_{11} &= a \\\\\n  &+ b\n\\end{aligned}".into()),
            Block::Math("x = 1".into()),
        ]
    );
    assert!(b[1].html().contains("<math><semantics><mrow><mi>β</mi></mrow>"), "{}", b[1].html());
    assert_eq!(b[3].markdown(), "```math\nx = 1\n```");
}

#[test]
fn numbers_and_matrices_as_latex() {
    assert_eq!(super::number(-1.5, 4), "-1.5");
    assert_eq!(super::number(1234.5678, 6), "1234.57");
    assert_eq!(super::number(2.5e-7, 3), "2.50 \\cdot 10^{-7}");
    assert_eq!(super::number(0.0, 3), "0");
    assert_eq!(super::matrix(&[vec![0.0, 1.0], vec![-2.0, 3.0]], 3), "\\begin{bmatrix} 0 & 1 \\\\ -2 & 3 \\end{bmatrix}");
}

#[test]
fn text_commands_reduce_to_their_text() {
    let b = blocks("\\begin{itemize}\n\\item \\emph{Damping} \\(b\\) in N\\,m\\,s -- see \\texttt{b}.\n\\end{itemize}\n");
    assert_eq!(b, vec![Block::Text("• Damping $b$ in N\u{2009}m\u{2009}s – see b.".into())]);
}

/// The LaTeX of `lagrangen derive`: `\Bigl(` on one row closed by `\Bigr)`
/// on the next, rows continued with `&\quad +`.
#[test]
fn fixed_size_delimiters_may_span_the_rows_of_an_alignment() {
    let m = ml("\\begin{aligned} M_{11} &= m_{3} \\Bigl(a + b \\\\ &\\qquad + c\\Bigr) \\\\ &\\quad + d \\end{aligned}");
    assert_eq!(m.matches("minsize=\"1.8em\" maxsize=\"1.8em\">(</mo>").count(), 1, "{m}");
    assert_eq!(m.matches("minsize=\"1.8em\" maxsize=\"1.8em\">)</mo>").count(), 1, "{m}");
    assert_eq!(m.matches("<mo form=\"infix\">+</mo>").count(), 2, "{m}");
    assert!(!m.contains("merror"), "{m}");
    let b = ml("\\bigl[\\dot{\\theta}^{2}\\bigr]_{1}");
    assert!(b.contains("<msub><mo fence=\"true\" stretchy=\"true\" symmetric=\"true\" minsize=\"1.2em\" maxsize=\"1.2em\">]</mo><mn>1</mn></msub>"), "{b}");
}

/// The start of `lagrangen derive --format latex`: a heading with text after
/// it on the same line, and the notation as a `tabular`.
#[test]
fn headings_with_text_and_tabulars() {
    let doc = "\\begin{document}\n\\paragraph{Linearization {up}} At $q^*$ = (0).\n\n\\begin{tabular}{llp{100mm}}\nsymbol & value & meaning \\\\ \\hline\n$m_{2}$ & 1 kg & crank mass \\\\\n$g$ & 9.8 m/s\\^{}2 & R \\& D \\\\\n\\end{tabular}\n\\end{document}";
    let b = blocks(doc);
    assert_eq!(
        b,
        vec![
            Block::Heading("Linearization up".into()),
            Block::Text("At $q^*$ = (0).".into()),
            Block::Table(vec![
                vec!["symbol".into(), "value".into(), "meaning".into()],
                vec!["$m_{2}$".into(), "1 kg".into(), "crank mass".into()],
                vec!["$g$".into(), "9.8 m/s^2".into(), "R & D".into()],
            ]),
        ]
    );
    let html = b[2].html();
    assert!(html.starts_with("<table><tr><th>symbol</th>") && html.contains("<td><math><semantics><mrow><msub><mi>m</mi><mn>2</mn></msub></mrow>"), "{html}");
    assert!(b[2].markdown().starts_with("| symbol | value | meaning |\n|---|---|---|\n| $m_{2}$ | 1 kg | crank mass |"), "{}", b[2].markdown());
}

/// `latex_body`: each formula after a comment line that names it.
#[test]
fn comment_lines_name_the_formula_after_them() {
    let b = blocks("% Mass matrix entry M11\n\\[\nM_{11} = 1\n\\]\n\n% Definition of beta\n\\[ \\beta = 2 \\]\n");
    assert_eq!(
        b,
        vec![
            Block::Heading("Mass matrix entry M11".into()),
            Block::Math("M_{11} = 1".into()),
            Block::Heading("Definition of beta".into()),
            Block::Math("\\beta = 2".into()),
        ]
    );
}

#[test]
fn sums_take_their_limits_under_and_over() {
    assert_eq!(ml("\\sum_{j}^{n} x"), "<mrow><munderover><mo>\u{2211}</mo><mi>j</mi><mi>n</mi></munderover><mi>x</mi></mrow>");
    assert_eq!(ml("\\sum_{j \\le k}"), "<munder><mo>\u{2211}</mo><mrow><mi>j</mi><mo>\u{2264}</mo><mi>k</mi></mrow></munder>");
}
