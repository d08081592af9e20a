//! The plain-text report of a derivation (`lagrangen derive`): every line
//! at most [`WIDTH`] columns, each coefficient grouped by mass in its
//! minimal form ([`crate::readable`]).

use std::fmt::Write;

use super::lines::{columns, fill, group, signed, text_cuts};
use crate::algebra::expr::Expr;
use crate::derivation::Derivation;
use crate::readable::Readable;

/// The widest line of the text report, in columns.
pub const WIDTH: usize = 100;

/// The pieces of `e` printed by mass group (one piece list per group).
fn group_pieces(groups: &[(Expr, Expr)]) -> Vec<Vec<String>> {
    let mut out: Vec<Vec<String>> = Vec::new();
    for (k, c) in groups.iter().filter(|(_, c)| !c.is_zero()) {
        let terms: Vec<String> = c.terms().iter().map(|t| t.to_string()).collect();
        let pieces = if matches!(k, Expr::Num(_)) {
            signed(&terms)
        } else if terms.len() > 1 {
            group(&format!("{k}*"), "(", ")", &terms)
        } else {
            vec![key_times(&k.to_string(), "*", &c.to_string())]
        };
        out.push(pieces);
    }
    // Every group after the first continues the sum.
    for p in out.iter_mut().skip(1) {
        if let Some(first) = p.first_mut() {
            *first = match first.strip_prefix("- ").or_else(|| first.strip_prefix('-')) {
                Some(rest) => format!("- {rest}"),
                None if first.starts_with("+ ") => first.clone(),
                None => format!("+ {first}"),
            };
        }
    }
    out
}

/// `key·coefficient` with the key first (`m2*l1*l2*cos(theta1 - theta2)/2`,
/// `-m2*l1/2`), for a one-term coefficient.
pub fn key_times(key: &str, times: &str, coef: &str) -> String {
    match coef.strip_prefix('-') {
        Some(rest) => format!("-{}", key_times(key, times, rest)),
        None if coef == "1" => key.to_string(),
        None => match coef.strip_prefix("1/") {
            Some(den) => format!("{key}/{den}"),
            None => format!("{key}{times}{coef}"),
        },
    }
}

/// `lhs = e`, laid out: on one line if it fits, else a mass group per line
/// (indented by `indent` + 4), each wrapped.
pub fn equation(lhs: &str, groups: &[(Expr, Expr)], indent: &str) -> Vec<String> {
    let pieces = group_pieces(groups);
    if pieces.is_empty() {
        return vec![format!("{indent}{lhs} = 0")];
    }
    let one = format!("{indent}{lhs} = {}", pieces.concat().join(" "));
    if one.chars().count() <= WIDTH {
        return vec![one];
    }
    let cont = format!("{indent}    ");
    let inner = format!("{indent}        ");
    let mut lines = vec![format!("{indent}{lhs} =")];
    for p in &pieces {
        let mut l = fill(&cont, &inner, p, WIDTH as f64, &columns, &text_cuts);
        lines.append(&mut l);
    }
    lines
}

/// The plain-text report.
pub fn text(d: &Derivation) -> String {
    let r = Readable::new(d);
    let mut s = String::new();
    let m = &d.model;
    let mut put = |lines: Vec<String>| {
        for l in lines {
            let _ = writeln!(s, "{l}");
        }
    };
    put(vec![format!("Model `{}`: {}", m.name, m.description)]);
    put(vec![format!("Coordinates: {}", d.q.join(", "))]);
    put(vec![format!("Inputs: {}", if d.u.is_empty() { "(none)".into() } else { d.u.join(", ") })]);
    if !d.definitions.is_empty() {
        put(vec![String::new(), "Definitions:".into()]);
        for (n, e) in &d.definitions {
            put(equation(n, &[(Expr::num(1), e.clone())], "  "));
        }
    }
    put(vec![
        String::new(),
        "Equations of motion: M(q)*q'' + h(q, q') = Q(q, u), h = velocity terms + dV/dq + dD/dq'".into(),
        "(each coefficient grouped by mass, in its shortest form modulo sin^2 + cos^2 = 1, the angle".into(),
        "sums and the definitions above)".into(),
    ]);
    let n = d.nq();
    for i in 0..n {
        for j in i..n {
            put(vec![String::new()]);
            put(equation(&format!("M[{i}][{j}]"), &r.groups(&d.mass_matrix[i][j]), ""));
        }
    }
    for i in 0..n {
        put(vec![String::new(), format!("Equation of `{}`:", d.q[i])]);
        for (k, c) in crate::readable::group_by(&d.coriolis[i], &|s| d.qd.iter().any(|v| v == s)) {
            let note = if n == 1 { format!(" (= 1/2*dM[0][0]/d{})", d.q[0]) } else { String::new() };
            put(vec![format!("  coefficient of {k} in h{note}:")]);
            put(equation("c", &r.groups(&c), "    "));
        }
        put(equation(&format!("potential force dV/d{}", d.q[i]), &r.groups(&d.potential_forces[i]), "  "));
        put(equation(&format!("dissipation dD/d{}", d.qd[i]), &r.groups(&d.dissipative_forces[i]), "  "));
        put(equation(&format!("generalized force Q[{i}]"), &[(Expr::num(1), r.minimal(&d.gen_forces[i]))], "  "));
        for (j, u) in d.u.iter().enumerate() {
            put(equation(&format!("B[{i}][{j}] = dQ[{i}]/d{u}"), &[(Expr::num(1), r.minimal(&d.input_matrix[i][j]))], "  "));
        }
    }
    for o in &d.outputs {
        put(vec![String::new()]);
        put(equation(&format!("Output {} [{}]", o.name, o.unit.as_deref().unwrap_or("-")), &[(Expr::num(1), r.minimal(&o.expr))], ""));
    }
    for l in &d.linearizations {
        let q: Vec<String> = l.q.iter().map(|e| e.to_string()).collect();
        put(vec![String::new(), format!("Linearization at `{}` (q* = [{}]), x' = A*x + B*u (entries not listed are 0):", l.name, q.join(", "))]);
        for (name, m) in [("A", &l.a), ("B", &l.b)] {
            if let Some(m) = m {
                for (i, row) in m.iter().enumerate() {
                    for (j, e) in row.iter().enumerate().filter(|(_, e)| !e.is_zero()) {
                        put(equation(&format!("{name}[{i}][{j}]"), &[(Expr::num(1), e.clone())], "  "));
                    }
                }
            }
        }
        for (name, m) in [("A", &l.a_values), ("B", &l.b_values)] {
            for (i, row) in m.iter().enumerate() {
                let v: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
                put(fill(&format!("  {name}[{i}] ≈ ["), "      ", &v.iter().enumerate().map(|(k, x)| if k + 1 < v.len() { format!("{x},") } else { format!("{x}]") }).collect::<Vec<_>>(), WIDTH as f64, &columns, &text_cuts));
            }
        }
        let ev: Vec<String> = l.eigenvalues.iter().map(|(r, i)| format!("{r:.6}{i:+.6}i")).collect();
        put(fill("  eigenvalues: ", "    ", &ev.iter().enumerate().map(|(k, x)| if k + 1 < ev.len() { format!("{x},") } else { x.clone() }).collect::<Vec<_>>(), WIDTH as f64, &columns, &text_cuts));
        put(vec![format!("  stability: {}", l.stability)]);
    }
    s
}
