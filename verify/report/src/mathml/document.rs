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
    /// A `tabular`: rows of cells (text with `$…$`), the first row the header.
    Table(Vec<Vec<String>>),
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
    const TABULAR: (&str, &str) = ("\\begin{tabular}", "\\end{tabular}");
    loop {
        let next = DISPLAYS.iter().chain([&TABULAR]).filter_map(|(b, e)| rest.find(b).map(|k| (k, *b, *e))).min_by_key(|x| x.0);
        let Some((k, open, close)) = next else {
            text_blocks(rest, &mut out);
            return out;
        };
        text_blocks(&rest[..k], &mut out);
        let inner_start = k + open.len();
        let inner_end = rest[inner_start..].find(close).map_or(rest.len(), |e| inner_start + e);
        let inner = rest[inner_start..inner_end].trim();
        out.push(if open == TABULAR.0 {
            tabular(inner)
        } else if open.starts_with("\\begin{align") {
            Block::Math(format!("\\begin{{aligned}}\n{inner}\n\\end{{aligned}}"))
        } else {
            Block::Math(inner.to_string())
        });
        rest = &rest[(inner_end + close.len()).min(rest.len())..];
    }
}

/// The body of a `tabular` (after `\begin{tabular}`): its column spec
/// skipped, rows at `\\`, cells at `&` (outside `$…$`), `\hline` dropped.
fn tabular(body: &str) -> Block {
    let body = body.trim_start();
    let body = if body.starts_with('{') { &body[group_end(body)..] } else { body };
    let rows = body
        .split("\\\\")
        .map(|r| r.replace("\\hline", ""))
        .filter(|r| !r.trim().is_empty())
        .map(|r| {
            let mut cells = vec![String::new()];
            let mut in_math = false;
            let mut prev = ' ';
            for c in r.chars() {
                match c {
                    '$' => in_math = !in_math,
                    '&' if !in_math && prev != '\\' => {
                        cells.push(String::new());
                        prev = c;
                        continue;
                    }
                    _ => {}
                }
                if let Some(cell) = cells.last_mut() {
                    cell.push(c);
                }
                prev = c;
            }
            cells.iter().map(|c| plain(c.trim()).trim().to_string()).collect()
        })
        .collect();
    Block::Table(rows)
}

/// The length of the balanced `{…}` group that `s` starts with (all of `s`
/// if it does not close).
fn group_end(s: &str) -> usize {
    let mut depth = 0;
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            _ => {}
        }
    }
    s.len()
}

/// Paragraphs (split at blank lines) and headings of a stretch of text;
/// comments dropped, simple commands (`\emph{x}`) reduced to their text. A
/// line that is a comment only names the formula after it (as
/// `lagrangen_derive::report::latex_body` writes them): a heading.
fn text_blocks(text: &str, out: &mut Vec<Block>) {
    let lines: Vec<String> = text
        .lines()
        .map(|l| match l.trim_start().strip_prefix('%') {
            Some(title) if !title.trim().is_empty() => format!("\\paragraph{{{}}}", title.trim()),
            _ => strip_comment(l).to_string(),
        })
        .collect();
    for para in lines.join("\n").split("\n\n") {
        let mut buf = String::new();
        for line in para.lines() {
            let t = line.trim();
            let heading = ["\\section*{", "\\section{", "\\subsection*{", "\\subsection{", "\\paragraph{", "\\title{"].iter().find(|h| t.starts_with(**h));
            if let Some(h) = heading {
                flush(&mut buf, out);
                // The title is the balanced group; text after it starts a paragraph.
                let start = h.len() - 1;
                let end = start + group_end(&t[start..]);
                out.push(Block::Heading(plain(&t[start + 1..end - 1]).trim().to_string()));
                buf.push_str(t[end..].trim());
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
                "begin" | "end" if it.peek() == Some(&'{') => {
                    for d in it.by_ref() {
                        if d == '}' {
                            break;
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
            Block::Text(t) => format!("<p>{}</p>", with_math(t)),
            Block::Table(rows) => {
                let mut out = String::from("<table>");
                for (i, r) in rows.iter().enumerate() {
                    let tag = if i == 0 { "th" } else { "td" };
                    out.push_str("<tr>");
                    for c in r {
                        out.push_str(&format!("<{tag}>{}</{tag}>", with_math(c)));
                    }
                    out.push_str("</tr>");
                }
                out.push_str("</table>");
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
            Block::Table(rows) => {
                let line = |r: &Vec<String>| format!("| {} |", r.iter().map(|c| c.replace('|', "\\|")).collect::<Vec<_>>().join(" | "));
                let mut out: Vec<String> = rows.iter().take(1).map(line).collect();
                out.push(format!("|{}", "---|".repeat(rows.first().map_or(1, Vec::len))));
                out.extend(rows.iter().skip(1).map(line));
                out.join("\n")
            }
        }
    }
}

/// Text with its `$…$` as inline MathML, the rest escaped.
fn with_math(t: &str) -> String {
    let mut out = String::new();
    for (i, part) in t.split('$').enumerate() {
        if i % 2 == 1 { out.push_str(&super::inline(part)) } else { out.push_str(&escape(part)) }
    }
    out
}

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
