//! The LaTeX report of a derivation (`lagrangen derive --format latex`): a
//! complete document for pdflatex (A4 portrait, amsmath), with its
//! notation explained, 1-based indices, and every equation of the text
//! report: the assembled equation, M, the velocity terms, the potential,
//! damping and generalized forces, B, the outputs and the linearizations.
//!
//! Long sums are broken between terms (a mass group per line when the
//! whole does not fit) so that no line is wider than [`LINE_EM`] ems as
//! [`tex_width`] estimates it; that estimate over-counts Computer Modern's
//! glyphs, and [`LINE_EM`] is below the text width, so a line fits the
//! page (`tests/derive.rs` compiles the documents with pdflatex where it is
//! installed and fails on any overfull line).

use std::fmt::Write;

use super::lines::{fill, group, signed};
use crate::algebra::expr::{Expr, split_fraction};
use crate::derivation::Derivation;
use crate::readable::{Readable, group_by};

/// Text width of the document: A4 (210 mm) less two 20 mm margins is
/// 170 mm = 483.7 pt, 43.9 em of the 11 pt font.
pub const TEXT_EM: f64 = 43.9;

/// The widest line an equation may have by [`tex_width`]'s estimate, em:
/// 10 % below [`TEXT_EM`], for what the estimate does not see.
pub const LINE_EM: f64 = 39.5;

/// One displayed equation: what it is, and its body for an `aligned`
/// environment (lines separated by `\\`, aligned at `&`).
#[derive(Clone, Debug)]
pub struct Equation {
    /// What the equation is, in words.
    pub title: String,
    /// The `aligned` body.
    pub tex: String,
}

impl Equation {
    /// The equation as display math: `\[\begin{aligned}…\end{aligned}\]`.
    pub fn display(&self) -> String {
        format!("\\[\n\\begin{{aligned}}\n{}\n\\end{{aligned}}\n\\]", self.tex)
    }
}

/// A rough upper bound on the width of a line of LaTeX math in ems of its
/// font (Computer Modern): letters 0.6 em (`m` 0.88, `w` 0.72), digits 0.5,
/// binary operators and relations with their spacing 1.35, fractions the
/// wider of their parts, scripts 0.7 of their size, `\sin` 1.4 em.
pub fn tex_width(s: &str) -> f64 {
    let b = s.as_bytes();
    let mut i = 0;
    width_of(s, b, &mut i, false)
}

fn width_of(s: &str, b: &[u8], i: &mut usize, stop_at_brace: bool) -> f64 {
    let mut w = 0.0;
    while *i < b.len() {
        let c = b[*i] as char;
        match c {
            '}' if stop_at_brace => {
                *i += 1;
                return w;
            }
            '{' => {
                *i += 1;
                w += width_of(s, b, i, true);
            }
            '^' | '_' => {
                *i += 1;
                w += 0.7 * atom(s, b, i);
            }
            '\\' => w += command(s, b, i),
            _ => {
                *i += s[*i..].chars().next().map_or(1, char::len_utf8);
                w += glyph(c);
            }
        }
    }
    w
}

/// The width of the next atom: a `{group}`, a command or one character.
fn atom(s: &str, b: &[u8], i: &mut usize) -> f64 {
    match b.get(*i) {
        Some(b'{') => {
            *i += 1;
            width_of(s, b, i, true)
        }
        Some(b'\\') => command(s, b, i),
        Some(&c) => {
            *i += 1;
            glyph(c as char)
        }
        None => 0.0,
    }
}

fn glyph(c: char) -> f64 {
    match c {
        'm' | 'M' | 'W' => 0.88,
        'w' => 0.72,
        '0'..='9' => 0.5,
        '+' | '-' | '=' | '<' | '>' => 1.35,
        '(' | ')' | '[' | ']' => 0.39,
        ',' | ';' | '.' => 0.28,
        '/' => 0.5,
        ' ' | '&' => 0.0,
        _ => 0.6,
    }
}

/// The width of a command at `b[*i] == '\\'` and of its arguments.
fn command(s: &str, b: &[u8], i: &mut usize) -> f64 {
    let start = *i + 1;
    let mut j = start;
    while j < b.len() && b[j].is_ascii_alphabetic() {
        j += 1;
    }
    if j == start {
        // A one-character command: `\\`, `\,`, `\;`, `\_`, `\{`.
        *i = (start + 1).min(b.len());
        return match b.get(start) {
            Some(b',') => 0.17,
            Some(b';') => 0.28,
            Some(b'\\') => 0.0,
            _ => 0.6,
        };
    }
    let name = &s[start..j];
    *i = j;
    match name {
        "frac" => {
            let top = atom(s, b, i);
            let bottom = atom(s, b, i);
            top.max(bottom) + 0.2
        }
        "sqrt" => atom(s, b, i) + 0.9,
        "dot" | "ddot" | "mathrm" | "mathit" | "operatorname" => atom(s, b, i),
        "text" | "texttt" => {
            let inner = atom(s, b, i);
            inner * 0.85
        }
        "left" | "right" | "Bigl" | "Bigr" | "bigl" | "bigr" => {
            *i += s[*i..].chars().next().map_or(0, char::len_utf8);
            0.45
        }
        "sin" | "cos" | "tan" => 1.4,
        "arcsin" | "arccos" | "arctan" => 2.7,
        "ln" | "exp" => 1.2,
        "quad" => 1.0,
        "qquad" => 2.0,
        "cdot" => 0.8,
        "approx" | "leq" | "geq" => 1.35,
        "partial" => 0.57,
        "pi" | "alpha" | "beta" | "gamma" | "delta" | "epsilon" | "zeta" | "eta" | "theta" | "iota" | "kappa" | "lambda" | "mu" | "nu" | "xi" | "rho" | "sigma" | "tau" | "phi" | "chi" | "psi" | "omega" => 0.62,
        "begin" | "end" => {
            atom(s, b, i);
            0.0
        }
        _ => 0.9,
    }
}

/// The LaTeX pieces of a sum by mass groups (one list per group).
fn group_pieces(groups: &[(Expr, Expr)], names: &dyn Fn(&str) -> String) -> Vec<Vec<String>> {
    let mut out: Vec<Vec<String>> = Vec::new();
    for (k, c) in groups.iter().filter(|(_, c)| !c.is_zero()) {
        let terms: Vec<String> = c.terms().iter().map(|t| t.to_latex(names)).collect();
        let pieces = if matches!(k, Expr::Num(_)) {
            signed(&terms)
        } else if terms.len() > 1 {
            group(&format!("{} ", k.to_latex(names)), "\\Bigl(", "\\Bigr)", &terms)
        } else {
            let c = c.to_latex(names);
            vec![match c.strip_prefix('-') {
                Some("1") => format!("-{}", k.to_latex(names)),
                Some(rest) => format!("-{} {rest}", k.to_latex(names)),
                None if c == "1" => k.to_latex(names),
                None => format!("{} {c}", k.to_latex(names)),
            }]
        };
        out.push(pieces);
    }
    for p in out.iter_mut().skip(1) {
        if let Some(first) = p.first_mut() {
            *first = match first.strip_prefix('-') {
                Some(rest) => format!("- {}", rest.trim_start()),
                None if first.starts_with("+ ") || first.starts_with("- ") => first.clone(),
                None => format!("+ {first}"),
            };
        }
    }
    out
}

/// The aligned body of `lhs = Σ groups`: one line if it fits, else a
/// group per line, each broken between its terms; a single term too wide
/// for a line, a fraction of sums, is printed as `𝒩/𝒟` with 𝒩 and 𝒟 on
/// the lines below, broken between their terms.
fn aligned(lhs: &str, groups: &[(Expr, Expr)], names: &dyn Fn(&str) -> String) -> String {
    let pieces = group_pieces(groups, names);
    if pieces.is_empty() {
        return format!("{lhs} &= 0");
    }
    let one = format!("{lhs} &= {}", pieces.concat().join(" "));
    if tex_width(&one) <= LINE_EM {
        return one;
    }
    if let [(k, c)] = groups
        && matches!(k, Expr::Num(_))
        && let [t] = c.terms()
        && let Some(split) = wide_fraction(lhs, t, names)
    {
        return split;
    }
    let mut lines = vec![];
    for (g, p) in pieces.iter().enumerate() {
        let first = if g == 0 { format!("{lhs} &= ") } else { "&\\quad ".to_string() };
        lines.extend(fill(&first, "&\\qquad ", p, LINE_EM, &tex_width, &tex_cuts));
    }
    lines.join(" \\\\\n")
}

/// Where a line of LaTeX may be cut: at spaces outside braces and outside
/// `\left … \right` pairs.
fn tex_cuts(s: &str) -> Vec<usize> {
    let (mut depth, mut out) = (0i32, Vec::new());
    let b = s.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'{' => depth += 1,
            b'}' => depth -= 1,
            b'\\' if s[i..].starts_with("\\left") => depth += 1,
            b'\\' if s[i..].starts_with("\\right") => depth -= 1,
            b' ' if depth == 0 => out.push(i + 1),
            _ => {}
        }
    }
    out
}

/// `lhs = c·𝒩/𝒟` with the numerator 𝒩 and denominator 𝒟 (products of
/// sums) broken between their terms on the lines below; None if `t` has
/// no sum in its numerator or denominator.
fn wide_fraction(lhs: &str, t: &Expr, names: &dyn Fn(&str) -> String) -> Option<String> {
    let (c, num, den) = split_fraction(t);
    let is_sum = |f: &Expr| matches!(f, Expr::Add(_)) || matches!(f, Expr::Pow(b, _) if matches!(**b, Expr::Add(_)));
    if !num.iter().chain(&den).any(is_sum) {
        return None;
    }
    let sign = if c.num < 0 { "-" } else { "" };
    let top = if c.num.abs() == 1 { String::new() } else { format!("{} ", c.num.abs()) };
    let bottom = if c.den == 1 { String::new() } else { format!("{} ", c.den) };
    let mut lines = vec![format!("{lhs} &= {sign}\\frac{{{top}\\mathcal{{N}}}}{{{bottom}\\mathcal{{D}}}}, \\quad \\text{{where}}")];
    for (name, factors) in [("\\mathcal{N}", &num), ("\\mathcal{D}", &den)] {
        let mut pieces = Vec::new();
        let plain: Vec<Expr> = factors.iter().filter(|f| !is_sum(f)).cloned().collect();
        let mut key = if plain.is_empty() { String::new() } else { format!("{} ", Expr::mul(plain).to_latex(names)) };
        for f in factors.iter().filter(|f| is_sum(f)) {
            let (sum, power) = match f {
                Expr::Pow(b, p) => ((**b).clone(), format!("^{{{p}}}")),
                other => (other.clone(), String::new()),
            };
            let terms: Vec<String> = sum.terms().iter().map(|x| x.to_latex(names)).collect();
            pieces.extend(group(&std::mem::take(&mut key), "\\Bigl(", &format!("\\Bigr){power}"), &terms));
        }
        if pieces.is_empty() {
            pieces.push(if key.is_empty() { "1".into() } else { key });
        }
        lines.extend(fill(&format!("{name} &= "), "&\\qquad ", &pieces, LINE_EM, &tex_width, &tex_cuts));
    }
    Some(lines.join(" \\\\\n"))
}

/// The equations of the report, in order, with 1-based indices.
pub fn equations(d: &Derivation) -> Vec<Equation> {
    let r = Readable::new(d);
    let names = |x: &str| latex_symbol(x);
    let whole = |e: &Expr| vec![(Expr::num(1), r.minimal(e))];
    let mut out = Vec::new();
    let mut push = |title: String, tex: String| out.push(Equation { title, tex });
    for (n, e) in &d.definitions {
        push(format!("Definition of {n}"), aligned(&latex_symbol(n), &[(Expr::num(1), e.clone())], &names));
    }
    let n = d.nq();
    push(
        "The equations of motion".into(),
        "M(q)\\,\\ddot{q} + h(q, \\dot{q}) &= Q(q, u) = B(q)\\,u, \\\\\nh_i &= \\sum_{j \\le k} c_{ijk}\\,\\dot{q}_j \\dot{q}_k + \\frac{\\partial V}{\\partial q_i} + \\frac{\\partial D}{\\partial \\dot{q}_i}".into(),
    );
    for i in 0..n {
        for j in i..n {
            push(format!("Mass matrix entry M{}{}", i + 1, j + 1), aligned(&format!("M_{{{}{}}}", i + 1, j + 1), &r.groups(&d.mass_matrix[i][j]), &names));
        }
    }
    for i in 0..n {
        let q = latex_symbol(&d.q[i]);
        for (k, c) in group_by(&d.coriolis[i], &|s| d.qd.iter().any(|v| v == s)) {
            let title = if n == 1 { format!("Velocity terms of equation 1 (1/2 dM11/d{})", d.q[0]) } else { format!("Velocity terms of equation {}", i + 1) };
            push(title, aligned(&format!("\\bigl[{}\\bigr]_{{{}}}", k.to_latex(&names), i + 1), &r.groups(&c), &names));
        }
        push(format!("Potential force of equation {}", i + 1), aligned(&format!("\\frac{{\\partial V}}{{\\partial {q}}}"), &r.groups(&d.potential_forces[i]), &names));
        let qd = latex_symbol(&d.qd[i]);
        push(format!("Damping of equation {}", i + 1), aligned(&format!("\\frac{{\\partial D}}{{\\partial {qd}}}"), &r.groups(&d.dissipative_forces[i]), &names));
        push(format!("Generalized force of equation {}", i + 1), aligned(&format!("Q_{{{}}}", i + 1), &whole(&d.gen_forces[i]), &names));
        for (j, _) in d.u.iter().enumerate() {
            push(format!("Input matrix entry B{}{}", i + 1, j + 1), aligned(&format!("B_{{{}{}}}", i + 1, j + 1), &whole(&d.input_matrix[i][j]), &names));
        }
    }
    for o in &d.outputs {
        push(format!("Output {}", o.name), aligned(&latex_symbol(&o.name), &whole(&o.expr), &names));
    }
    for l in &d.linearizations {
        for (name, m) in [("A", &l.a), ("B", &l.b)] {
            let Some(m) = m else { continue };
            for (i, row) in m.iter().enumerate() {
                for (j, e) in row.iter().enumerate() {
                    if !e.is_zero() {
                        push(format!("Linearization {}: {name}{}{}", l.name, i + 1, j + 1), aligned(&format!("{name}_{{{}{}}}", i + 1, j + 1), &[(Expr::num(1), e.clone())], &names));
                    }
                }
            }
        }
    }
    out
}

/// LaTeX text: the specials escaped, characters outside ASCII as `?` (the
/// document is compiled by pdflatex without font packages).
pub fn escape_text(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\textbackslash{}"),
            '{' | '}' | '$' | '&' | '#' | '_' | '%' => {
                out.push('\\');
                out.push(c);
            }
            '^' => out.push_str("\\^{}"),
            '~' => out.push_str("\\~{}"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            _ => out.push('?'),
        }
    }
    out
}

/// The complete LaTeX document.
pub fn document(d: &Derivation) -> String {
    let m = &d.model;
    let mut s = String::new();
    let _ = writeln!(s, "% lagrangen derivation of `{}`; compile with pdflatex.", m.name.replace('\n', " "));
    s.push_str("\\documentclass[a4paper,11pt]{article}\n\\usepackage[margin=20mm]{geometry}\n\\usepackage{amsmath}\n\\setlength{\\parindent}{0pt}\n\\begin{document}\n\\sloppy\n");
    let _ = writeln!(s, "\\section*{{Equations of motion of \\texttt{{{}}}}}\n{}\n", escape_text(&m.name), escape_text(&m.description));
    s.push_str(&notation(d));
    let eqs = equations(d);
    for e in &eqs {
        let _ = writeln!(s, "\\paragraph{{{}}}\n{}\n", escape_text(&e.title), e.display());
    }
    for l in &d.linearizations {
        let q: Vec<String> = l.q.iter().map(|e| format!("${}$", e.to_latex(&|x: &str| latex_symbol(x)))).collect();
        let _ = writeln!(s, "\\paragraph{{Linearization {}}} At $q^*$ = ({}). Eigenvalues of $A$: {}; {}.\n", escape_text(&l.name), q.join(", "), l.eigenvalues.iter().map(|(r, i)| format!("${r:.6} {} {:.6}\\,i$", if *i < 0.0 { "-" } else { "+" }, i.abs())).collect::<Vec<_>>().join(", "), l.stability);
    }
    s.push_str("\\end{document}\n");
    s
}

/// LaTeX spelling of a symbol: Greek names become Greek letters, `_dot`
/// becomes an overdot, digits become subscripts (`m2` → `m_{2}`).
pub fn latex_symbol(s: &str) -> String {
    let greek = [
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
    ];
    if s == "pi" {
        return "\\pi".into();
    }
    let (base, accent) = if let Some(b) = s.strip_suffix("_ddot") {
        (b, Some("\\ddot"))
    } else if let Some(b) = s.strip_suffix("_dot") {
        (b, Some("\\dot"))
    } else {
        (s, None)
    };
    let (head, sub) = match base.split_once('_') {
        Some((h, t)) => (h.to_string(), Some(t.to_string())),
        None => {
            let split = base.find(|c: char| c.is_ascii_digit()).unwrap_or(base.len());
            let (h, t) = base.split_at(split);
            (h.to_string(), (!t.is_empty()).then(|| t.to_string()))
        }
    };
    let head = if greek.contains(&head.as_str()) { format!("\\{head}") } else if head.len() > 1 { format!("\\mathrm{{{head}}}") } else { head };
    let head = match accent {
        Some(a) => format!("{a}{{{head}}}"),
        None => head,
    };
    match sub {
        Some(t) => format!("{head}_{{{}}}", t.replace('_', "\\_")),
        None => head,
    }
}

/// The notation paragraph: symbols, units, index convention.
fn notation(d: &Derivation) -> String {
    let mut s = String::from("\\paragraph{Notation}\n");
    let q: Vec<String> = d.q.iter().map(|x| latex_symbol(x)).collect();
    let _ = writeln!(
        s,
        "Generalized coordinates $q = ({})$ ({}); a dot is the time derivative, $\\dot{{q}} = dq/dt$. Indices count from 1: $M_{{ij}}$ is the entry of the mass matrix in row $i$ and column $j$, $[\\dot{{q}}_j \\dot{{q}}_k]_i$ is the coefficient of the velocity product $\\dot{{q}}_j \\dot{{q}}_k$ in $h_i$, $B_{{ij}} = \\partial Q_i/\\partial u_j$. $V$ is the potential energy (gravity and springs), $D$ the Rayleigh dissipation function. Each coefficient is grouped by the bodies' masses and printed in its shortest form modulo $\\sin^2 + \\cos^2 = 1$, the angle-sum identities and the definitions.\n",
        q.join(", "),
        d.q.iter().map(|x| escape_text(x)).collect::<Vec<_>>().join(", ")
    );
    s.push_str("\\begin{tabular}{llp{100mm}}\nsymbol & value & meaning \\\\ \\hline\n");
    for p in &d.model.parameters {
        let _ = writeln!(s, "${}$ & {} {} & {} \\\\", latex_symbol(&p.name), p.value, escape_text(&p.unit), escape_text(&p.description));
    }
    for u in &d.u {
        let _ = writeln!(s, "${}$ & input & \\\\", latex_symbol(u));
    }
    s.push_str("\\end{tabular}\n\n");
    s
}
