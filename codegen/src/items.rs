//! Printing of a module's items: the skeleton around the function blocks.
//!
//! The skeleton (constants, `Params` and its impls, function signatures,
//! the `outputs` and `definitions` modules, `Model` and its `Mechanism`
//! impl) is printed here straight from its tokens, with the function blocks
//! (marker identifiers `__lagrangen_block_<k>`) printed by
//! [`crate::print::block_lines`]. No syntax tree is built: parsing the
//! skeleton with syn and printing it with prettyplease was most of the time
//! of emitting a small model.
//!
//! The layout follows rustfmt's in the cases the generator produces:
//! - one item, statement, field or match arm per line; `{ … }` blocks at
//!   statement level on their own lines, indented four spaces;
//! - `#[doc = "…"]` as `///` lines (`//!` for inner ones), other attributes
//!   on their own line;
//! - a `( … )`, `[ … ]` or inline `{ … }` with two or more elements that
//!   does not fit in [`WIDTH`] is broken, one element per line with a
//!   trailing comma, outermost first;
//! - spaces around binary operators, none inside generic arguments
//!   (`Result<(), E>`), after prefix operators or before `?`.
//!
//! `tests/` checks that the printed text parses to the same syntax tree as
//! the tokens, for every model file in `models/`.

use proc_macro2::{Delimiter, Spacing, TokenStream, TokenTree};

use crate::print::{Prev, WIDTH, block_lines};

/// The prefix of a body marker identifier.
const BLOCK_MARKER: &str = "__lagrangen_block_";

/// The marker identifier that stands for the body with index `k`.
pub fn block_marker(k: usize) -> proc_macro2::Ident {
    proc_macro2::Ident::new(&format!("{BLOCK_MARKER}{k}"), proc_macro2::Span::call_site())
}

/// The index of the body that `t` stands for, if it is a marker.
pub fn block_index(t: &TokenTree) -> Option<usize> {
    match t {
        TokenTree::Ident(id) => id.to_string().strip_prefix(BLOCK_MARKER)?.parse().ok(),
        _ => None,
    }
}

/// The items of a module and the blocks of its functions.
///
/// Function blocks are not in the tokens: each body is a marker identifier
/// `__lagrangen_block_<k>` and the k-th entry of `blocks`, which
/// [`crate::print`] prints directly.
pub struct Items {
    pub items: Vec<TokenStream>,
    pub blocks: Vec<TokenStream>,
}

impl Items {
    pub fn new() -> Items {
        Items { items: Vec::new(), blocks: Vec::new() }
    }

    /// A marker for `body`, to stand where the function's block goes.
    pub fn hole(&mut self, body: TokenStream) -> TokenStream {
        let m = block_marker(self.blocks.len());
        self.blocks.push(body);
        quote::quote!(#m)
    }
}

/// Lines of the items in `ts`, with the blocks of the markers in `blocks`.
pub fn file_lines(ts: TokenStream, blocks: &[TokenStream]) -> Vec<String> {
    let mut toks: Vec<TokenTree> = ts.into_iter().collect();
    let mut out = Vec::new();
    render_entries(&entries(&mut toks), 0, blocks, &mut out);
    out
}

/// A piece of one line's layout.
enum Doc {
    Text(String),
    /// A delimited group of comma-separated elements: flat if it fits,
    /// else one element per line.
    Group { open: &'static str, close: &'static str, elems: Vec<Vec<Doc>>, breakable: bool, trailing: bool },
    /// A `{ … }` block at statement level: its entries on their own lines.
    Block(Vec<Entry>),
}

/// One line-level unit of a block.
enum Entry {
    /// A statement, item, field or match arm.
    Line(Vec<Doc>),
    /// A doc comment line, already formatted (`/// …`).
    Comment(String),
    /// The body with this index.
    Body(usize),
}

const KEYWORDS: &[&str] = &[
    "let", "mut", "in", "for", "if", "else", "while", "return", "match", "as", "impl", "dyn", "move", "ref", "where",
];

/// Splits the tokens of a block into its entries.
fn entries(toks: &mut [TokenTree]) -> Vec<Entry> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < toks.len() {
        // Attributes.
        if let TokenTree::Punct(p) = &toks[i]
            && p.as_char() == '#'
        {
            let inner = matches!(toks.get(i + 1), Some(TokenTree::Punct(b)) if b.as_char() == '!');
            let at = if inner { i + 2 } else { i + 1 };
            if let Some(TokenTree::Group(g)) = toks.get(at)
                && g.delimiter() == Delimiter::Bracket
            {
                match doc_text(g.stream()) {
                    Some(text) => out.push(Entry::Comment(format!("{}{text}", if inner { "//!" } else { "///" }))),
                    None => out.push(Entry::Line(line(&mut toks[i..=at]))),
                }
                i = at + 1;
                continue;
            }
        }
        if let Some(k) = block_index(&toks[i]) {
            out.push(Entry::Body(k));
            i += 1;
            continue;
        }
        // A statement: up to a top-level `;` or `,` (not one between generic
        // angle brackets), or a block that ends it.
        let start = i;
        let mut angles = 0usize;
        while let Some(t) = toks.get(i) {
            i += 1;
            match t {
                TokenTree::Punct(p) if p.as_char() == '<' && opens_generic(&toks[start..i - 1]) => angles += 1,
                TokenTree::Punct(p) if p.as_char() == '>' && angles > 0 && !joint_arrow(&toks[start..i - 1]) => angles -= 1,
                TokenTree::Punct(p) if matches!(p.as_char(), ';' | ',') && p.spacing() == Spacing::Alone && angles == 0 => break,
                TokenTree::Group(g) if is_block(g.delimiter(), &toks[start..i - 1]) => {
                    let goes_on = match toks.get(i) {
                        Some(TokenTree::Ident(n)) => n == "else",
                        Some(TokenTree::Punct(p)) => matches!(p.as_char(), '.' | '?' | ';' | ','),
                        _ => false,
                    };
                    if !goes_on {
                        break;
                    }
                }
                _ => {}
            }
        }
        out.push(Entry::Line(line(&mut toks[start..i])));
    }
    out
}

/// Whether a `<` opens generic arguments rather than compares: after `::`
/// (`after_path_sep`), or after the word `impl` or a type name (an
/// identifier that starts with an upper-case letter). The generator writes
/// no turbofish-free generic call on a lower-case name, and no comparison
/// right after a type name.
fn generic_opener(after_path_sep: bool, word: Option<&str>) -> bool {
    after_path_sep || word.is_some_and(|w| w == "impl" || w.starts_with(|c: char| c.is_ascii_uppercase()))
}

/// [`generic_opener`] for a `<` after the tokens `before`.
fn opens_generic(before: &[TokenTree]) -> bool {
    match before {
        [.., TokenTree::Punct(a), TokenTree::Punct(b)] if a.as_char() == ':' && b.as_char() == ':' => true,
        [.., TokenTree::Ident(w)] => generic_opener(false, Some(&w.to_string())),
        _ => false,
    }
}

/// Whether the `>` after `before` is the end of `->` or `=>`.
fn joint_arrow(before: &[TokenTree]) -> bool {
    matches!(before.last(), Some(TokenTree::Punct(p)) if matches!(p.as_char(), '-' | '=') && p.spacing() == Spacing::Joint)
}

/// Whether a brace group after `before` (in the same statement) is a block
/// printed on its own lines; `use a::{b, c}` is not.
fn is_block(d: Delimiter, before: &[TokenTree]) -> bool {
    d == Delimiter::Brace && !matches!(before.last(), Some(TokenTree::Punct(p)) if p.as_char() == ':')
}

/// The text of `doc = "…"`, when it is one line.
fn doc_text(ts: TokenStream) -> Option<String> {
    let t: Vec<TokenTree> = ts.into_iter().collect();
    match t.as_slice() {
        [TokenTree::Ident(d), TokenTree::Punct(eq), TokenTree::Literal(l)] if d == "doc" && eq.as_char() == '=' => {
            let s = unescape(&l.to_string())?;
            (!s.contains(['\n', '\r'])).then_some(s)
        }
        _ => None,
    }
}

/// The value of a string literal as proc-macro2 prints it, or None for
/// another literal or an escape it does not produce.
fn unescape(lit: &str) -> Option<String> {
    // A raw string (`///` comments become `#[doc = r" …"]`): verbatim.
    if let Some(raw) = lit.strip_prefix('r') {
        let hashes = raw.len() - raw.trim_start_matches('#').len();
        let fence = "#".repeat(hashes);
        return Some(raw.strip_prefix(&format!("{fence}\""))?.strip_suffix(&format!("\"{fence}"))?.to_string());
    }
    let body = lit.strip_prefix('"')?.strip_suffix('"')?;
    let mut out = String::with_capacity(body.len());
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next()? {
            'n' => out.push('\n'),
            'r' => out.push('\r'),
            't' => out.push('\t'),
            '0' => out.push('\0'),
            '\\' => out.push('\\'),
            '"' => out.push('"'),
            '\'' => out.push('\''),
            'u' => {
                let rest: String = chars.by_ref().take_while(|&c| c != '}').collect();
                let hex = rest.strip_prefix('{')?;
                out.push(char::from_u32(u32::from_str_radix(hex, 16).ok()?)?);
            }
            _ => return None,
        }
    }
    Some(out)
}

/// The layout of one statement's tokens.
fn line(toks: &mut [TokenTree]) -> Vec<Doc> {
    let mut c = Conv::new();
    let mut i = 0;
    while i < toks.len() {
        i += c.token(&mut toks[i..], true);
    }
    c.docs
}

/// The tokens of the group `t` (the caller has read its delimiter), which
/// is left an empty group of that delimiter: the group gone, its stream is
/// not shared, and proc-macro2 hands its tokens over without copying them.
/// Anything but a group has no tokens to give.
fn take_group(t: &mut TokenTree) -> Vec<TokenTree> {
    let TokenTree::Group(g) = t else { return Vec::new() };
    let empty = proc_macro2::Group::new(g.delimiter(), TokenStream::new());
    let TokenTree::Group(g) = std::mem::replace(t, TokenTree::Group(empty)) else { unreachable!("a group was replaced") };
    let stream = g.stream();
    drop(g);
    stream.into_iter().collect()
}

/// The capacity a run of text starts with, bytes.
const TEXT_CAPACITY: usize = 48;

/// Tokens to docs, with the spacing between them.
struct Conv {
    docs: Vec<Doc>,
    prev: Prev,
    /// Depth of generic angle brackets.
    generic: usize,
    /// Inside the parameter list of a closure.
    closure: bool,
    /// The last identifier, to tell generics (`Vec<`) from comparisons.
    last_word: String,
}

impl Conv {
    fn new() -> Conv {
        Conv { docs: Vec::new(), prev: Prev::Open, generic: 0, closure: false, last_word: String::new() }
    }

    fn text(&mut self, s: &str) {
        if let Some(Doc::Text(t)) = self.docs.last_mut() {
            t.push_str(s);
        } else {
            // Room for a few tokens more: a run of text grows token by token.
            let mut t = String::with_capacity(s.len().max(TEXT_CAPACITY));
            t.push_str(s);
            self.docs.push(Doc::Text(t));
        }
    }

    fn ends_with_space(&self) -> bool {
        match self.docs.last() {
            Some(Doc::Text(t)) => t.is_empty() || t.ends_with(' '),
            Some(_) => false,
            None => true,
        }
    }

    fn space_if(&mut self, cond: bool) {
        if cond && !self.ends_with_space() {
            self.text(" ");
        }
    }

    /// Converts the token at `toks[0]` (an operator may take several joint
    /// punctuation tokens); returns the number of tokens used. Brace groups
    /// are blocks when `top` (at statement level).
    fn token(&mut self, toks: &mut [TokenTree], top: bool) -> usize {
        match &toks[0] {
            TokenTree::Ident(id) => {
                self.word(id.to_string());
                1
            }
            TokenTree::Literal(l) => {
                self.literal(&l.to_string());
                1
            }
            TokenTree::Group(_) => {
                self.group(&mut toks[0], top);
                1
            }
            TokenTree::Punct(_) => self.punct(toks),
        }
    }

    /// An identifier or keyword `w`, a space before it after an operand or
    /// keyword.
    fn word(&mut self, w: String) {
        self.space_if(matches!(self.prev, Prev::Operand | Prev::Keyword));
        self.text(&w);
        self.prev = if KEYWORDS.contains(&w.as_str()) { Prev::Keyword } else { Prev::Operand };
        self.last_word = w;
    }

    /// A literal, or a lifetime (`'static`): an operand, spaced as a word.
    fn literal(&mut self, text: &str) {
        self.space_if(matches!(self.prev, Prev::Operand | Prev::Keyword));
        self.text(text);
        self.prev = Prev::Operand;
        self.last_word.clear();
    }

    /// The group `t`, whose tokens it takes ([`take_group`]): a brace group
    /// at statement level (`top`) is a block of entries, unless it follows
    /// tight punctuation (the `::` of a use tree, a macro's `!`); any other
    /// group is a [`Doc::Group`] of its comma-separated elements
    /// ([`Conv::delimited`]).
    fn group(&mut self, t: &mut TokenTree, top: bool) {
        let TokenTree::Group(g) = &*t else { unreachable!("group is called for a group") };
        let delimiter = g.delimiter();
        let before = self.prev;
        let word = std::mem::take(&mut self.last_word);
        let mut inner = take_group(t);
        if delimiter == Delimiter::Brace && top && !(before == Prev::Tight && word.is_empty()) {
            self.space_if(true);
            self.docs.push(Doc::Block(entries(&mut inner)));
        } else {
            self.delimited(delimiter, before, &mut inner);
        }
        self.prev = Prev::Operand;
    }

    /// A group with `delimiter` and tokens `inner`, laid out inline, after
    /// a token of kind `before`: spaced after a keyword (and a brace group
    /// after an operand), `{ … }` with inner spaces except in a use tree,
    /// and breakable when it has elements to break ([`Doc::Group`]).
    fn delimited(&mut self, delimiter: Delimiter, before: Prev, inner: &mut [TokenTree]) {
        let use_tree = before == Prev::Tight && self.docs_end_with("::");
        let (open, close) = match delimiter {
            Delimiter::Parenthesis => ("(", ")"),
            Delimiter::Bracket => ("[", "]"),
            Delimiter::Brace if use_tree => ("{", "}"),
            Delimiter::Brace => ("{ ", " }"),
            Delimiter::None => ("", ""),
        };
        let brace = delimiter == Delimiter::Brace;
        self.space_if(before == Prev::Keyword || (brace && before == Prev::Operand));
        let elems = elements(inner);
        let trailing = matches!(inner.last(), Some(TokenTree::Punct(p)) if p.as_char() == ',');
        // Broken, every element gets a comma: not for a block of
        // statements or `[x; n]`, and one parenthesized element
        // only if it is a one-tuple already.
        let breakable = !has_semicolon(inner)
            && match elems.len() {
                0 => false,
                1 => delimiter != Delimiter::Parenthesis || trailing,
                _ => true,
            };
        if brace && inner.is_empty() {
            self.text("{}");
        } else {
            self.docs.push(Doc::Group { open, close, elems, breakable, trailing });
        }
    }

    /// The punctuation at `toks[0]`: a lifetime (two tokens), a generic
    /// angle bracket, or an operator of one or more joint characters
    /// ([`Conv::joint_operator`], [`Conv::operator`]); returns the number of
    /// tokens used.
    fn punct(&mut self, toks: &[TokenTree]) -> usize {
        let TokenTree::Punct(p) = &toks[0] else { unreachable!("punct is called for punctuation") };
        let c = p.as_char();
        // A lifetime: `'static`.
        if c == '\''
            && let Some(TokenTree::Ident(id)) = toks.get(1)
        {
            self.literal(&format!("'{id}"));
            return 2;
        }
        // Generic angle brackets.
        if c == '<' && self.opens_generic() {
            self.generic += 1;
            self.text("<");
            self.prev = Prev::Tight;
            self.last_word.clear();
            return 1;
        }
        if c == '>' && self.generic > 0 {
            self.generic -= 1;
            if self.ends_with_space() {
                self.trim_space();
            }
            self.text(">");
            self.prev = Prev::Operand;
            self.last_word.clear();
            return 1;
        }
        let (op, used) = self.joint_operator(toks);
        self.operator(&op);
        used
    }

    /// The operator that starts at `toks[0]`: joint punctuation up to the
    /// first that stands alone, except that inside generics a `>` closes
    /// one level at a time (`>>` is two). Returns it and the number of
    /// tokens it takes.
    fn joint_operator(&self, toks: &[TokenTree]) -> (String, usize) {
        let mut op = String::new();
        let mut used = 0;
        for t in toks {
            let TokenTree::Punct(p) = t else { break };
            // `>` inside generics closes one level at a time.
            if used > 0 && self.generic > 0 && p.as_char() == '>' && !matches!(op.as_str(), "-" | "=") {
                break;
            }
            op.push(p.as_char());
            used += 1;
            if p.spacing() == Spacing::Alone {
                break;
            }
        }
        (op, used)
    }

    /// The operator `op`, spaced by what it is: `,` and `;`, `::`, `.` and
    /// the ranges, `?`, a macro's `!`, the `:` before a type or value, a
    /// closure's bars ([`Conv::closure_bar`]), a prefix operator, an
    /// attribute's `#`, or else a binary operator with a space either side.
    fn operator(&mut self, op: &str) {
        let operand_before = self.prev == Prev::Operand;
        let word = std::mem::take(&mut self.last_word);
        let after_word = !word.is_empty();
        match op {
            "," | ";" => {
                self.text(op);
                self.text(" ");
                self.prev = Prev::Open;
            }
            "::" => {
                // A path that starts with `::` after a keyword
                // (`use ::lagrangen_runtime`) keeps its space.
                self.space_if(self.prev == Prev::Keyword || word == "use");
                self.text(op);
                self.prev = Prev::Tight;
            }
            "." | ".." | "..=" => {
                self.text(op);
                self.prev = Prev::Tight;
            }
            "?" => {
                self.text("?");
                self.prev = Prev::Operand;
            }
            "!" if operand_before && after_word => {
                // A macro call.
                self.text("!");
                self.prev = Prev::Tight;
            }
            ":" => {
                self.text(": ");
                self.prev = Prev::Spaced;
            }
            "|" | "||" if self.closure || !operand_before => self.closure_bar(op),
            "-" | "&" | "!" | "*" | "&&" if !operand_before => {
                self.space_if(self.prev == Prev::Keyword);
                self.text(op);
                self.prev = Prev::Tight;
            }
            "#" => {
                self.text("#");
                self.prev = Prev::Tight;
            }
            _ => {
                self.space_if(true);
                self.text(op);
                self.text(" ");
                self.prev = Prev::Spaced;
            }
        }
    }

    /// A `|` or `||` of a closure (not after an operand, or inside a
    /// closure's parameters): the end of the parameters, a closure without
    /// parameters (`|| `), or the start of the parameters.
    fn closure_bar(&mut self, op: &str) {
        if self.closure {
            // The end of a closure's parameters.
            self.trim_space();
            self.closure = false;
            self.text("| ");
            self.prev = Prev::Spaced;
        } else if op == "||" {
            self.space_if(self.prev == Prev::Keyword);
            self.text("|| ");
            self.prev = Prev::Spaced;
        } else {
            self.space_if(self.prev == Prev::Keyword);
            self.text("|");
            self.closure = true;
            self.prev = Prev::Tight;
        }
    }

    /// [`generic_opener`] for a `<` at this point of the printed text.
    fn opens_generic(&self) -> bool {
        let w = self.last_word.as_str();
        let word = (self.prev == Prev::Operand || w == "impl").then_some(w);
        generic_opener(self.prev == Prev::Tight && self.docs_end_with("::"), word)
    }

    fn docs_end_with(&self, s: &str) -> bool {
        matches!(self.docs.last(), Some(Doc::Text(t)) if t.ends_with(s))
    }

    fn trim_space(&mut self) {
        if let Some(Doc::Text(t)) = self.docs.last_mut() {
            while t.ends_with(' ') {
                t.pop();
            }
        }
    }
}

/// Whether a top-level `;` separates statements in `toks`.
fn has_semicolon(toks: &[TokenTree]) -> bool {
    toks.iter().any(|t| matches!(t, TokenTree::Punct(p) if p.as_char() == ';'))
}

/// The comma-separated elements of a group's tokens, each laid out; a
/// trailing comma gives no empty element.
fn elements(toks: &mut [TokenTree]) -> Vec<Vec<Doc>> {
    let mut out = Vec::new();
    let mut c = Conv::new();
    let mut i = 0;
    while i < toks.len() {
        if let TokenTree::Punct(p) = &toks[i]
            && p.as_char() == ','
            && c.generic == 0
            && !c.closure
        {
            out.push(std::mem::take(&mut c.docs));
            c = Conv::new();
            i += 1;
            continue;
        }
        i += c.token(&mut toks[i..], false);
    }
    if !c.docs.is_empty() {
        out.push(c.docs);
    }
    out
}

/// The flat width of `docs`; with `to_break`, only up to the first place
/// where the line can break: a breakable group (its opening delimiter
/// counts) or a block.
fn flat_width(docs: &[Doc], to_break: bool) -> usize {
    let mut w = 0;
    for d in docs {
        match d {
            Doc::Text(t) => w += t.len(),
            Doc::Group { open, close, elems, trailing, breakable } => {
                if to_break && *breakable {
                    return w + open.len();
                }
                w += open.len() + close.len() + elems.iter().map(|e| flat_width(e, false)).sum::<usize>() + 2 * elems.len().saturating_sub(1);
                if elems.len() == 1 && *trailing {
                    w += 1;
                }
            }
            Doc::Block(_) => return w + 2,
        }
    }
    w
}

fn flat(docs: &[Doc], out: &mut String) {
    for d in docs {
        match d {
            Doc::Text(t) => out.push_str(t),
            Doc::Group { open, close, elems, trailing, .. } => {
                out.push_str(open);
                for (k, e) in elems.iter().enumerate() {
                    if k > 0 {
                        out.push_str(", ");
                    }
                    flat(e, out);
                }
                // A one-element tuple keeps its comma.
                if elems.len() == 1 && *trailing {
                    out.push(',');
                }
                out.push_str(close);
            }
            Doc::Block(_) => unreachable!("blocks are only at statement level"),
        }
    }
}

fn render_entries(entries: &[Entry], indent: usize, blocks: &[TokenStream], out: &mut Vec<String>) {
    for e in entries {
        match e {
            Entry::Comment(c) => {
                let mut line = indented(indent, c.len());
                line.push_str(c);
                line.truncate(line.trim_end().len());
                out.push(line);
            }
            Entry::Body(k) => out.extend(block_lines(&blocks[*k], indent)),
            Entry::Line(docs) => {
                let mut cur = indented(indent, WIDTH);
                render(docs, indent, 0, &mut cur, blocks, out);
                push_line(out, cur);
            }
        }
    }
}

/// A new line of `indent` spaces, with room for `more` bytes after them.
fn indented(indent: usize, more: usize) -> String {
    let mut s = String::with_capacity(indent + more);
    s.extend(std::iter::repeat_n(' ', indent));
    s
}

fn push_line(out: &mut Vec<String>, mut line: String) {
    line.truncate(line.trim_end().len());
    if !line.trim_start().is_empty() {
        out.push(line);
    }
}

/// Lays `docs` out from the current line `cur` (indented by `indent`),
/// breaking groups that do not fit.
/// `extra` columns after the docs are taken (the comma after an element).
fn render(docs: &[Doc], indent: usize, extra: usize, cur: &mut String, blocks: &[TokenStream], out: &mut Vec<String>) {
    for (k, d) in docs.iter().enumerate() {
        match d {
            Doc::Text(t) => cur.push_str(t),
            Doc::Group { open, close, elems, breakable, .. } => {
                let own = flat_width(std::slice::from_ref(d), false);
                let tail = flat_width(&docs[k + 1..], true) + extra;
                if !breakable || cur.len() + own + tail <= WIDTH {
                    flat(std::slice::from_ref(d), cur);
                    continue;
                }
                cur.push_str(open.trim_end());
                push_line(out, std::mem::take(cur));
                let inner = indent + 4;
                for e in elems {
                    let mut line = indented(inner, WIDTH);
                    render(e, inner, 1, &mut line, blocks, out);
                    line.push(',');
                    push_line(out, line);
                }
                *cur = indented(indent, WIDTH);
                cur.push_str(close.trim_start());
            }
            Doc::Block(entries) => {
                if !cur.trim().is_empty() && !cur.ends_with(' ') {
                    cur.push(' ');
                }
                cur.push('{');
                push_line(out, std::mem::take(cur));
                render_entries(entries, indent + 4, blocks, out);
                *cur = indented(indent, WIDTH);
                cur.push('}');
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quote::quote;

    fn printed(ts: TokenStream) -> String {
        file_lines(ts, &[]).join("\n")
    }

    #[test]
    fn items_statements_and_generics() {
        let ts = quote! {
            /// The parameters.
            #[derive(Clone, Copy)]
            pub struct Params {
                /// Mass, in `kg`.
                pub m: f64,
                pub l: f64,
            }
            impl Params {
                pub fn set(&mut self, name: &str, value: f64) -> Result<(), _rt::ParamError<NQ>> {
                    let slot = match name {
                        "m" => &mut self.m,
                        _ => {
                            return Err(_rt::ParamError::Unknown { valid: &_NAMES });
                        }
                    };
                    if !value.is_finite() || value > 0.0 {
                        return Err(_rt::ParamError::NotFinite { name, value });
                    }
                    *slot = value;
                    Ok(())
                }
            }
            pub const VARS: [_rt::Variable<'static>; 1] = [_rt::Variable { name: "theta", unit: "rad", description: "angle of the crank from the horizontal axis" }];
            use super::{_m, Params};
            use ::lagrangen_runtime as _rt;
            fn f(&self) -> Option<Vec<Vec<f64>>> {
                check(|q| mass_matrix(q, self), |x| rhs(x)).map(|v| v.copied())?
            }
        };
        let want = r#"/// The parameters.
#[derive(Clone, Copy)]
pub struct Params {
    /// Mass, in `kg`.
    pub m: f64,
    pub l: f64,
}
impl Params {
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), _rt::ParamError<NQ>> {
        let slot = match name {
            "m" => &mut self.m,
            _ => {
                return Err(_rt::ParamError::Unknown { valid: &_NAMES });
            }
        };
        if !value.is_finite() || value > 0.0 {
            return Err(_rt::ParamError::NotFinite { name, value });
        }
        *slot = value;
        Ok(())
    }
}
pub const VARS: [_rt::Variable<'static>; 1] = [
    _rt::Variable {
        name: "theta",
        unit: "rad",
        description: "angle of the crank from the horizontal axis",
    },
];
use super::{_m, Params};
use ::lagrangen_runtime as _rt;
fn f(&self) -> Option<Vec<Vec<f64>>> {
    check(|q| mass_matrix(q, self), |x| rhs(x)).map(|v| v.copied())?
}"#;
        assert_eq!(printed(ts), want);
    }

    #[test]
    fn long_signatures_break_their_parameters() {
        let ts = quote! {
            pub fn rhs_and_jacobians_of_a_long_name(x: &[f64; NX], u: &[f64; NU], p: &Params, more: f64) -> ([f64; NX], [[f64; NX]; NX]) {
                __lagrangen_block_0
            }
        };
        let lines = file_lines(ts, &[quote!(let a = 1.0; (a, b))]);
        assert_eq!(
            lines,
            [
                "pub fn rhs_and_jacobians_of_a_long_name(",
                "    x: &[f64; NX],",
                "    u: &[f64; NU],",
                "    p: &Params,",
                "    more: f64,",
                ") -> ([f64; NX], [[f64; NX]; NX]) {",
                "    let a = 1.0;",
                "    (a, b)",
                "}",
            ]
        );
    }

    #[test]
    fn doc_strings_are_unescaped_and_one_tuples_keep_their_comma() {
        let doc = " a \"quoted\" name, θ̇ and a back\\slash";
        let ts = quote!(#[doc = #doc] const T: (f64,) = (1.0,););
        assert_eq!(printed(ts), "/// a \"quoted\" name, θ̇ and a back\\slash\nconst T: (f64,) = (1.0,);");
        let multi = "two\nlines";
        let ts = quote!(#[doc = #multi] const X: f64 = 1.0;);
        assert_eq!(printed(ts), "#[doc = \"two\\nlines\"]\nconst X: f64 = 1.0;");
    }
}
