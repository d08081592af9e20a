//! LaTeX math → [`Node`]: the subset that lagrangen's reports print
//! (fractions, roots, scripts, accents, `\left…\right`, functions, Greek
//! letters, spaces, `\text`, the `aligned`/`align*`/matrix environments).
//! An unknown command becomes [`Node::Unknown`], shown in red by the browser,
//! never silently dropped.

use super::node::{Columns, Node};

/// What ended a list of nodes.
#[derive(Debug, Clone, PartialEq, Eq)]
enum End {
    Eof,
    Brace,
    Right,
    Env(String),
    Amp,
    Newline,
}

struct Parser<'a> {
    s: &'a [char],
    i: usize,
}

/// A thin space (TeX's `\,`), em.
const THIN: f64 = 0.1667;

const FUNCTIONS: &[&str] = &[
    "sin", "cos", "tan", "cot", "sec", "csc", "arcsin", "arccos", "arctan", "sinh", "cosh", "tanh", "ln", "log", "exp", "det", "max", "min", "sgn", "lim",
];

fn greek(name: &str) -> Option<char> {
    const LOWER: &[(&str, char)] = &[
        ("alpha", 'α'), ("beta", 'β'), ("gamma", 'γ'), ("delta", 'δ'), ("epsilon", 'ϵ'), ("varepsilon", 'ε'), ("zeta", 'ζ'), ("eta", 'η'),
        ("theta", 'θ'), ("vartheta", 'ϑ'), ("iota", 'ι'), ("kappa", 'κ'), ("lambda", 'λ'), ("mu", 'μ'), ("nu", 'ν'), ("xi", 'ξ'), ("pi", 'π'),
        ("rho", 'ρ'), ("sigma", 'σ'), ("tau", 'τ'), ("upsilon", 'υ'), ("phi", 'ϕ'), ("varphi", 'φ'), ("chi", 'χ'), ("psi", 'ψ'), ("omega", 'ω'),
        ("Gamma", 'Γ'), ("Delta", 'Δ'), ("Theta", 'Θ'), ("Lambda", 'Λ'), ("Xi", 'Ξ'), ("Pi", 'Π'), ("Sigma", 'Σ'), ("Phi", 'Φ'), ("Psi", 'Ψ'),
        ("Omega", 'Ω'), ("ell", 'ℓ'),
    ];
    LOWER.iter().find(|(n, _)| *n == name).map(|(_, c)| *c)
}

fn symbol(name: &str) -> Option<Node> {
    let mo = |s: &str| Some(Node::Mo(s.to_string()));
    match name {
        "cdot" => mo("\u{22c5}"),
        "times" => mo("\u{00d7}"),
        "pm" => mo("\u{00b1}"),
        "mp" => mo("\u{2213}"),
        "le" | "leq" => mo("\u{2264}"),
        "ge" | "geq" => mo("\u{2265}"),
        "ne" | "neq" => mo("\u{2260}"),
        "approx" => mo("\u{2248}"),
        "equiv" => mo("\u{2261}"),
        "sim" => mo("\u{223c}"),
        "to" | "rightarrow" => mo("\u{2192}"),
        "leftarrow" => mo("\u{2190}"),
        "Rightarrow" | "implies" => mo("\u{21d2}"),
        "in" => mo("\u{2208}"),
        "circ" => mo("\u{2218}"),
        "ldots" | "dots" => mo("\u{2026}"),
        "cdots" => mo("\u{22ef}"),
        "sum" => mo("\u{2211}"),
        "prod" => mo("\u{220f}"),
        "int" => mo("\u{222b}"),
        "langle" => mo("\u{27e8}"),
        "rangle" => mo("\u{27e9}"),
        "mid" | "vert" | "lvert" | "rvert" | "|" => mo("|"),
        "prime" => mo("\u{2032}"),
        "{" | "lbrace" => mo("{"),
        "}" | "rbrace" => mo("}"),
        "%" | "#" | "&" | "$" | "_" => mo(name),
        "infty" => Some(Node::Mi("\u{221e}".into(), true)),
        "partial" => Some(Node::Mi("\u{2202}".into(), true)),
        "nabla" => Some(Node::Mi("\u{2207}".into(), true)),
        "top" | "intercal" => Some(Node::Mi("T".into(), true)),
        "quad" => Some(Node::Space(1.0)),
        "qquad" => Some(Node::Space(2.0)),
        "," | "thinspace" => Some(Node::Space(THIN)),
        ":" | ">" | "medspace" => Some(Node::Space(0.2222)),
        ";" | "thickspace" => Some(Node::Space(0.2778)),
        "!" => Some(Node::Space(-0.1667)),
        " " => Some(Node::Space(0.25)),
        _ => None,
    }
}

fn accent(name: &str) -> Option<&'static str> {
    Some(match name {
        "dot" => "\u{02d9}",
        "ddot" => "\u{00a8}",
        "hat" | "widehat" => "^",
        "bar" | "overline" => "\u{00af}",
        "tilde" | "widetilde" => "~",
        "vec" => "\u{2192}",
        _ => return None,
    })
}

fn delimiter(name: &str) -> Option<&'static str> {
    Some(match name {
        "(" => "(",
        ")" => ")",
        "[" => "[",
        "]" => "]",
        "|" | "vert" | "lvert" | "rvert" => "|",
        "{" | "lbrace" => "{",
        "}" | "rbrace" => "}",
        "langle" => "\u{27e8}",
        "rangle" => "\u{27e9}",
        "." => "",
        _ => return None,
    })
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.s.get(self.i).copied()
    }

    fn skip_space(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_whitespace() {
                self.i += 1;
            } else if c == '%' {
                while self.peek().is_some_and(|c| c != '\n') {
                    self.i += 1;
                }
            } else {
                break;
            }
        }
    }

    /// The name after a backslash: letters, or one other character.
    fn command_name(&mut self) -> String {
        let start = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_alphabetic()) {
            self.i += 1;
        }
        if self.i == start && self.peek().is_some() {
            self.i += 1;
        }
        self.s[start..self.i].iter().collect()
    }

    /// The raw text of a `{…}` group (for `\text`, environment names).
    fn raw_group(&mut self) -> String {
        self.skip_space();
        if self.peek() != Some('{') {
            return String::new();
        }
        self.i += 1;
        let (start, mut depth) = (self.i, 1);
        while let Some(c) = self.peek() {
            self.i += 1;
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        return self.s[start..self.i - 1].iter().collect();
                    }
                }
                '\\' => self.i += 1,
                _ => {}
            }
        }
        self.s[start..].iter().collect()
    }

    /// Skips an optional `[…]` argument (the length after `\\`).
    fn optional(&mut self) {
        if self.peek() == Some('[') {
            while self.peek().is_some_and(|c| c != ']') {
                self.i += 1;
            }
            self.i += 1;
        }
    }

    /// One argument: a group or a single atom.
    fn arg(&mut self) -> Node {
        self.skip_space();
        if self.peek() == Some('{') {
            self.i += 1;
            let (v, _) = self.list();
            return row(v);
        }
        let mut v = Vec::new();
        self.atom(&mut v);
        row(v)
    }

    fn delimiter(&mut self) -> String {
        self.skip_space();
        match self.peek() {
            Some('\\') => {
                self.i += 1;
                let n = self.command_name();
                delimiter(&n).unwrap_or("").to_string()
            }
            Some(c) => {
                self.i += 1;
                delimiter(&c.to_string()).unwrap_or("").to_string()
            }
            None => String::new(),
        }
    }

    /// Nodes up to the end of the group, environment, cell or input.
    fn list(&mut self) -> (Vec<Node>, End) {
        let mut v: Vec<Node> = Vec::new();
        loop {
            self.skip_space();
            let Some(c) = self.peek() else { return (v, End::Eof) };
            match c {
                '}' => {
                    self.i += 1;
                    return (v, End::Brace);
                }
                '&' => {
                    self.i += 1;
                    return (v, End::Amp);
                }
                '^' | '_' => {
                    self.i += 1;
                    let s = self.arg();
                    let base = v.pop().unwrap_or(Node::Row(Vec::new()));
                    v.push(script(base, c, s));
                }
                '\\' => {
                    let save = self.i;
                    self.i += 1;
                    let name = self.command_name();
                    match name.as_str() {
                        "\\" | "cr" => {
                            self.optional();
                            return (v, End::Newline);
                        }
                        "right" => {
                            let d = self.delimiter();
                            v.push(Node::Fence(d));
                            return (v, End::Right);
                        }
                        "end" => {
                            let env = self.raw_group();
                            return (v, End::Env(env));
                        }
                        _ => {
                            self.i = save;
                            self.atom(&mut v);
                        }
                    }
                }
                _ => self.atom(&mut v),
            }
        }
    }

    /// One atom, pushed onto `v` (with its scripts, when they follow).
    fn atom(&mut self, v: &mut Vec<Node>) {
        let Some(c) = self.peek() else { return };
        self.i += 1;
        match c {
            '{' => {
                let (inner, _) = self.list();
                v.push(row(inner));
            }
            '\\' => self.command(v),
            '0'..='9' | '.' => {
                let start = self.i - 1;
                while self.peek().is_some_and(|c| c.is_ascii_digit() || c == '.') {
                    self.i += 1;
                }
                v.push(Node::Mn(self.s[start..self.i].iter().collect()));
            }
            '-' => v.push(Node::Mo("\u{2212}".into())),
            '\'' => v.push(Node::Mo("\u{2032}".into())),
            '~' => v.push(Node::Space(0.333)),
            '*' => v.push(Node::Mo("\u{2217}".into())),
            c if c.is_alphabetic() => v.push(Node::Mi(c.to_string(), false)),
            c => v.push(Node::Mo(c.to_string())),
        }
    }

    fn command(&mut self, v: &mut Vec<Node>) {
        let name = self.command_name();
        let n = name.as_str();
        if let Some(g) = greek(n) {
            v.push(Node::Mi(g.to_string(), g.is_uppercase()));
        } else if FUNCTIONS.contains(&n) {
            // A thin space between a factor and the function, as TeX's \mathop.
            if v.last().is_some_and(|p| !matches!(p, Node::Mo(_) | Node::Space(_) | Node::Fence(_))) {
                v.push(Node::Space(THIN));
            }
            v.push(Node::Mi(name.clone(), true));
            // Scripts on the name (sin²θ), then the function application
            // and a thin space before the argument.
            self.scripts(v);
            v.push(Node::Mo("\u{2061}".into()));
            v.push(Node::Space(THIN));
        } else if let Some(s) = symbol(n) {
            v.push(s);
        } else if let Some(a) = accent(n) {
            let b = self.arg();
            v.push(Node::Accent(Box::new(b), a.to_string()));
        } else {
            match n {
                "frac" | "dfrac" | "tfrac" => {
                    let (a, b) = (self.arg(), self.arg());
                    v.push(Node::Frac(Box::new(a), Box::new(b)));
                }
                "sqrt" => {
                    let index = self.optional_index();
                    let a = self.arg();
                    v.push(match index {
                        Some(i) => Node::Root(Box::new(a), Box::new(i)),
                        None => Node::Sqrt(Box::new(a)),
                    });
                }
                "bigl" | "bigr" | "big" | "Bigl" | "Bigr" | "Big" | "biggl" | "biggr" | "bigg" | "Biggl" | "Biggr" | "Bigg" => {
                    let size = match n.trim_end_matches(['l', 'r']) {
                        "big" => 1.2,
                        "Big" => 1.8,
                        "bigg" => 2.4,
                        _ => 3.0,
                    };
                    let d = self.delimiter();
                    v.push(Node::Big(d, size));
                }
                "left" => {
                    let open = self.delimiter();
                    let (mut inner, _) = self.list();
                    inner.insert(0, Node::Fence(open));
                    v.push(Node::Row(inner));
                }
                "text" | "textrm" | "mbox" | "textit" | "textbf" => v.push(Node::Text(self.raw_group())),
                "mathrm" | "operatorname" | "mathsf" | "mathbf" | "boldsymbol" | "mathit" => {
                    let raw = self.raw_group();
                    if raw.chars().all(|c| c.is_alphanumeric()) && !raw.is_empty() {
                        v.push(Node::Mi(raw, n != "mathit"));
                    } else {
                        let mut p = Parser { s: &raw.chars().collect::<Vec<_>>(), i: 0 };
                        let (inner, _) = p.list();
                        v.push(row(inner));
                    }
                }
                "begin" => v.push(self.environment()),
                "label" | "tag" => {
                    self.raw_group();
                }
                "nonumber" | "notag" | "displaystyle" | "textstyle" | "limits" | "nolimits" | "relax" => {}
                _ => v.push(Node::Unknown(format!("\\{name}"))),
            }
        }
    }

    fn optional_index(&mut self) -> Option<Node> {
        self.skip_space();
        if self.peek() != Some('[') {
            return None;
        }
        self.i += 1;
        let start = self.i;
        while self.peek().is_some_and(|c| c != ']') {
            self.i += 1;
        }
        let raw: String = self.s[start..self.i].iter().collect();
        self.i += 1;
        let mut p = Parser { s: &raw.chars().collect::<Vec<_>>(), i: 0 };
        Some(row(p.list().0))
    }

    /// Scripts right after a node already pushed.
    fn scripts(&mut self, v: &mut Vec<Node>) {
        loop {
            self.skip_space();
            match self.peek() {
                Some(c @ ('^' | '_')) => {
                    self.i += 1;
                    let s = self.arg();
                    let base = v.pop().unwrap_or(Node::Row(Vec::new()));
                    v.push(script(base, c, s));
                }
                _ => return,
            }
        }
    }

    /// `\begin{env} … \end{env}` (the `\begin` already read).
    fn environment(&mut self) -> Node {
        let env = self.raw_group();
        let base = env.trim_end_matches('*');
        if base == "array" {
            self.raw_group();
        }
        let (rows, _) = self.table();
        let cols = match base {
            "aligned" | "align" | "split" | "alignat" | "eqnarray" => Columns::Aligned,
            "cases" => Columns::Left,
            _ => Columns::Centered,
        };
        let t = table(if cols == Columns::Aligned { continued(rows) } else { rows }, cols);
        let fenced = |o: &str, c: &str, t: Node| Node::Row(vec![Node::Fence(o.into()), t, Node::Fence(c.into())]);
        match base {
            "bmatrix" => fenced("[", "]", t),
            "pmatrix" => fenced("(", ")", t),
            "vmatrix" => fenced("|", "|", t),
            "Bmatrix" => fenced("{", "}", t),
            "cases" => fenced("{", "", t),
            _ => t,
        }
    }

    /// Rows of cells up to `\end` or the end of the input.
    fn table(&mut self) -> (Vec<Vec<Node>>, End) {
        let mut rows: Vec<Vec<Node>> = Vec::new();
        let mut cells: Vec<Node> = Vec::new();
        loop {
            let (v, end) = self.list();
            cells.push(row(v));
            match end {
                End::Amp => {}
                End::Newline => rows.push(std::mem::take(&mut cells)),
                other => {
                    // A trailing `\\` leaves an empty last row: drop it.
                    if !(cells.len() == 1 && cells[0] == Node::Row(Vec::new()) && !rows.is_empty()) {
                        rows.push(cells);
                    }
                    return (rows, other);
                }
            }
        }
    }
}

/// Marks a leading `+` or `−` as a binary operator.
pub(super) fn infix(n: &mut Node) {
    if let Node::Mo(s) = n
        && (s == "+" || s == "\u{2212}")
    {
        *n = Node::BinOp(std::mem::take(s));
    }
}

/// Marks the first `+` or `−` of a row, after its leading spaces (`&\quad +`),
/// as a binary operator.
fn infix_after_spaces(v: &mut [Node]) {
    if let Some(first) = v.iter_mut().find(|n| !matches!(n, Node::Space(_))) {
        infix(first);
    }
}

fn row(mut v: Vec<Node>) -> Node {
    if v.len() == 1 { v.pop().unwrap_or(Node::Row(Vec::new())) } else { Node::Row(v) }
}

fn script(base: Node, c: char, s: Node) -> Node {
    let large = |b: &Node| matches!(b, Node::Mo(o) if o == "\u{2211}" || o == "\u{220f}");
    match (base, c) {
        (Node::Limits(b, sub, None), '^') => Node::Limits(b, sub, Some(Box::new(s))),
        (Node::Limits(b, None, sup), '_') => Node::Limits(b, Some(Box::new(s)), sup),
        (b, '^') if large(&b) => Node::Limits(Box::new(b), None, Some(Box::new(s))),
        (b, _) if large(&b) => Node::Limits(Box::new(b), Some(Box::new(s)), None),
        (Node::Script(b, sub, None), '^') => Node::Script(b, sub, Some(Box::new(s))),
        (Node::Script(b, None, sup), '_') => Node::Script(b, Some(Box::new(s)), sup),
        (b, '^') => Node::Script(Box::new(b), None, Some(Box::new(s))),
        (b, _) => Node::Script(Box::new(b), Some(Box::new(s)), None),
    }
}

/// In an alignment, `&+ m_4` on a later row continues the sum of the row
/// above: a sign that starts a right-hand cell there is binary.
fn continued(mut rows: Vec<Vec<Node>>) -> Vec<Vec<Node>> {
    for r in rows.iter_mut().skip(1) {
        for c in r.iter_mut().skip(1) {
            match c {
                Node::Row(v) => infix_after_spaces(v),
                other => infix(other),
            }
        }
    }
    rows
}

fn table(rows: Vec<Vec<Node>>, cols: Columns) -> Node {
    Node::Table(rows, cols)
}

/// The formula of a LaTeX math string (display content: `&` and `\\` at
/// the top make a table of aligned columns, as in `align*`).
pub fn parse(latex: &str) -> Node {
    let chars: Vec<char> = latex.chars().collect();
    let mut p = Parser { s: &chars, i: 0 };
    let (mut rows, _) = p.table();
    if rows.len() == 1 && rows[0].len() == 1 {
        rows[0].pop().unwrap_or(Node::Row(Vec::new()))
    } else {
        Node::Table(continued(rows), Columns::Aligned)
    }
}
