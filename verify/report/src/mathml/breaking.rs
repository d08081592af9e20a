//! Line breaking of long formulas: Chromium's MathML does not wrap, so a
//! sum wider than the page is broken before its binary `+`/`−` into the
//! rows of an aligned table, each row within a width budget (em).

use super::node::{Columns, Node};

/// Whether `n` opens a group (a binary operator cannot follow it).
fn opens(n: &Node) -> bool {
    match n {
        Node::Mo(s) => !matches!(s.as_str(), ")" | "]" | "}" | "|" | "\u{2032}"),
        Node::Fence(s) | Node::Big(s, _) => matches!(s.as_str(), "" | "(" | "[" | "{" | "\u{27e8}"),
        Node::Space(_) => true,
        _ => false,
    }
}

/// Splices groups that are wider than `budget` into their parent, so that
/// their sums can be broken too (the fences of `\left( … \right)` stay, and
/// stretch to the height of the line they end up on).
fn flatten(items: Vec<Node>, budget: f64) -> Vec<Node> {
    let mut out = Vec::new();
    for n in items {
        match n {
            Node::Row(inner) if Node::Row(inner.clone()).width() > budget => out.extend(flatten(inner, budget)),
            other => out.push(other),
        }
    }
    out
}

/// The items as lines of at most `budget` em (a single term wider than the
/// budget gets a line of its own).
pub fn lines(items: Vec<Node>, budget: f64) -> Vec<Vec<Node>> {
    let items = flatten(items, budget);
    // Terms: each starts at a binary + or − (or at the start).
    let mut terms: Vec<Vec<Node>> = vec![Vec::new()];
    for n in items {
        let binary = (n.is_mo("+") || n.is_mo("\u{2212}")) && terms.last().and_then(|t| t.last()).is_some_and(|p| !opens(p));
        if binary {
            terms.push(Vec::new());
        }
        if let Some(t) = terms.last_mut() {
            t.push(n);
        }
    }
    let mut out: Vec<Vec<Node>> = Vec::new();
    let mut width = f64::INFINITY;
    for t in terms {
        let w: f64 = t.iter().map(Node::width).sum();
        if width + w > budget || out.is_empty() {
            out.push(t);
            width = w;
        } else if let Some(line) = out.last_mut() {
            line.extend(t);
            width += w;
        }
    }
    out
}

fn items(n: Node) -> Vec<Node> {
    match n {
        Node::Row(v) => v,
        other => vec![other],
    }
}

/// The continuation of a broken line: indented under the right-hand side.
fn continued(mut line: Vec<Node>) -> Node {
    if let Some(first) = line.first_mut() {
        super::parse::infix(first);
    }
    let mut v = vec![Node::Space(1.0)];
    v.extend(line);
    Node::Row(v)
}

/// The formula with every line within `budget` em, where it can be broken.
pub fn fit(node: Node, budget: f64) -> Node {
    if node.width() <= budget {
        return node;
    }
    match node {
        Node::Table(rows, Columns::Aligned) => {
            let mut out = Vec::new();
            for mut r in rows {
                let total: f64 = r.iter().map(Node::width).sum();
                if total <= budget || r.is_empty() {
                    out.push(r);
                    continue;
                }
                let last = r.pop().unwrap_or(Node::Row(Vec::new()));
                let before: f64 = r.iter().map(Node::width).sum();
                let mut ls = lines(items(last), (budget - before).max(0.5 * budget)).into_iter();
                let lead = r.len();
                r.push(Node::Row(ls.next().unwrap_or_default()));
                out.push(r);
                for l in ls {
                    let mut row: Vec<Node> = (0..lead).map(|_| Node::Row(Vec::new())).collect();
                    row.push(continued(l));
                    out.push(row);
                }
            }
            Node::Table(out, Columns::Aligned)
        }
        Node::Table(..) => node,
        other => {
            let v = flatten(items(other), budget);
            match v.iter().position(|n| n.is_mo("=")) {
                Some(k) => {
                    let mut lhs = v;
                    let rhs = lhs.split_off(k);
                    fit(Node::Table(vec![vec![Node::Row(lhs), Node::Row(rhs)]], Columns::Aligned), budget)
                }
                None => {
                    let ls = lines(v, budget);
                    let rows = ls.into_iter().enumerate().map(|(i, l)| vec![if i == 0 { Node::Row(l) } else { continued(l) }]).collect();
                    Node::Table(rows, Columns::Left)
                }
            }
        }
    }
}
