//! A LaTeX document (or a bare list of math environments, as
//! `lagrangen derive --format latex` writes) as blocks a report shows:
//! headings, paragraphs and displayed formulas.

/// A block of a LaTeX document.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Block {
    /// `\section{…}` and the like: the title's text.
    Heading(String),
    /// A paragraph of text; `$…$` stays in it as inline math.
    Text(String),
    /// A displayed formula, as LaTeX math (an `align*` body is wrapped in
    /// `aligned`, so that it stands alone in a Markdown ```` ```math ```` block).
    Math(String),
}

/// Where a displayed formula starts, and the text that ends it.
const DISPLAYS: &[(&str, &str)] = &[
    ("\\begin{equation*}", "\\end{equation*}"),
    ("\\begin{equation}", "\\end{equation}"),
    ("\\begin{align*}", "\\end{align*}"),
    ("\\begin{align}", "\\end{align}"),
    ("\\begin{gather*}", "\\end{gather*}"),
    ("\\begin{multline*}", "\\end{multline*}"),
    ("\\[", "\\]"),
    ("$$", "$$"),
];

fn body(doc: &str) -> &str {
    let start = doc.find("\\begin{document}").map_or(0, |k| k + "\\begin{document}".len());
    let end = doc.find("\\end{document}").unwrap_or(doc.len());
    if start <= end { &doc[start..end] } else { &doc[start..] }
}

/// The blocks of `doc`: the body of `\begin{document}` if it has one (the
/// preamble is not shown), else all of it.
pub fn blocks(doc: &str) -> Vec<Block> {
    let mut rest = body(doc);
    let mut out = Vec::new();
    loop {
        let next = DISPLAYS.iter().filter_map(|(b, e)| rest.find(b).map(|k| (k, *b, *e))).min_by_key(|x| x.0);
        let Some((k, open, close)) = next else {
            text_blocks(rest, &mut out);
            return out;
        };
        text_blocks(&rest[..k], &mut out);
        let inner_start = k + open.len();
        let inner_end = rest[inner_start..].find(close).map_or(rest.len(), |e| inner_start + e);
        let inner = rest[inner_start..inner_end].trim();
        let math = if open.starts_with("\\begin{align") { format!("\\begin{{aligned}}\n{inner}\n\\end{{aligned}}") } else { inner.to_string() };
        out.push(Block::Math(math));
        rest = &rest[(inner_end + close.len()).min(rest.len())..];
    }
}

/// Paragraphs (split at blank lines) and headings of a stretch of text;
/// comments dropped, simple commands (`\emph{x}`) reduced to their text.
fn text_blocks(text: &str, out: &mut Vec<Block>) {
    let lines: Vec<&str> = text.lines().map(strip_comment).collect();
    for para in lines.join("\n").split("\n\n") {
        let mut buf = String::new();
        for line in para.lines() {
            let t = line.trim();
            let heading = ["\\section*{", "\\section{", "\\subsection*{", "\\subsection{", "\\paragraph{", "\\title{"].iter().find(|h| t.starts_with(**h));
            if let Some(h) = heading {
                flush(&mut buf, out);
                let title = t[h.len()..].trim_end().trim_end_matches('}');
                out.push(Block::Heading(plain(title)));
            } else if !t.is_empty() {
                if !buf.is_empty() {
                    buf.push(' ');
                }
                buf.push_str(t);
            }
        }
        flush(&mut buf, out);
    }
}

fn flush(buf: &mut String, out: &mut Vec<Block>) {
    let t = plain(buf);
    if !t.trim().is_empty() {
        out.push(Block::Text(t.trim().to_string()));
    }
    buf.clear();
}

fn strip_comment(l: &str) -> &str {
    let b = l.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        if c == b'%' && (i == 0 || b[i - 1] != b'\\') {
            return &l[..i];
        }
    }
    l
}

/// Text with the commands outside `$…$` reduced: `\emph{x}` → `x`,
/// `\noindent` and `\begin{itemize}` dropped, `\item` a bullet, `\(…\)` as
/// `$…$`, `~` a space, `--` an en dash, `\\` a space.
fn plain(s: &str) -> String {
    let mut out = String::new();
    let mut in_math = false;
    let mut it = s.chars().peekable();
    while let Some(c) = it.next() {
        if c == '$' {
            in_math = !in_math;
            out.push(c);
        } else if in_math && c == '\\' && it.peek() == Some(&')') {
            it.next();
            in_math = false;
            out.push('$');
        } else if in_math {
            out.push(c);
        } else if c == '\\' {
            let mut name = String::new();
            while let Some(&d) = it.peek() {
                if d.is_ascii_alphabetic() {
                    name.push(d);
                    it.next();
                } else {
                    break;
                }
            }
            match name.as_str() {
                // `\%`, `\&`, `\\`; `\(` … `\)` is inline math.
                "" => match it.next() {
                    Some('\\') | None => out.push(' '),
                    Some('(' | ')') => {
                        in_math = !in_math;
                        out.push('$');
                    }
                    Some(',') => out.push('\u{2009}'),
                    Some(d) => out.push(d),
                },
                // An environment's name is not text.
                "begin" | "end" => {
                    if it.peek() == Some(&'{') {
                        for d in it.by_ref() {
                            if d == '}' {
                                break;
                            }
                        }
                    }
                }
                "item" => out.push('•'),
                // Other commands: the name is dropped, the braces below.
                _ => {}
            }
        } else if c == '{' || c == '}' {
        } else if c == '~' {
            out.push('\u{a0}');
        } else if c == '-' && it.peek() == Some(&'-') {
            it.next();
            out.push('–');
        } else {
            out.push(c);
        }
    }
    out
}

impl Block {
    /// The block as HTML: headings `<h3>`, paragraphs `<p>` with inline
    /// MathML, formulas `<math display="block">`.
    pub fn html(&self) -> String {
        match self {
            Block::Heading(t) => format!("<h3>{}</h3>", escape(t)),
            Block::Math(m) => super::display(m),
            Block::Text(t) => {
                let mut out = String::from("<p>");
                for (i, part) in t.split('$').enumerate() {
                    if i % 2 == 1 { out.push_str(&super::inline(part)) } else { out.push_str(&escape(part)) }
                }
                out.push_str("</p>");
                out
            }
        }
    }

    /// The block as Markdown: formulas in ```` ```math ```` blocks.
    pub fn markdown(&self) -> String {
        match self {
            Block::Heading(t) => format!("**{t}**"),
            Block::Text(t) => t.clone(),
            Block::Math(m) => format!("```math\n{}\n```", m.trim()),
        }
    }
}

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
