//! Printed sums laid out in lines of a bounded width: the terms of a sum
//! as signed pieces, mass groups as `m3*(…)`, and a greedy fill that breaks
//! between pieces (and inside a piece longer than a line, between its
//! factors).

/// The pieces of a sum whose terms print as `terms`: the first as it is,
/// the others as `+ t` or `- t` (a term printed with a leading minus sign).
pub fn signed(terms: &[String]) -> Vec<String> {
    terms
        .iter()
        .enumerate()
        .map(|(i, t)| match (i, t.strip_prefix('-')) {
            (0, _) => t.clone(),
            (_, Some(rest)) => format!("- {}", rest.trim_start()),
            (_, None) => format!("+ {t}"),
        })
        .collect()
}

/// The pieces of `key·(inner terms)`: `open` and `close` around the
/// terms, the key and `open` glued to the first one (`m3*(` … `)`).
pub fn group(key: &str, open: &str, close: &str, inner: &[String]) -> Vec<String> {
    let mut p = signed(inner);
    if let Some(first) = p.first_mut() {
        *first = format!("{key}{open}{first}");
    }
    if let Some(last) = p.last_mut() {
        last.push_str(close);
    }
    p
}

/// `pieces` after `first` on the first line and after `cont` on the next
/// ones, each line at most `width` wide as `measure` counts it where a
/// break allows; a piece wider than a line is cut at the points `cuts`
/// gives (byte offsets where a new line may start).
pub fn fill(first: &str, cont: &str, pieces: &[String], width: f64, measure: &dyn Fn(&str) -> f64, cuts: &dyn Fn(&str) -> Vec<usize>) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = first.to_string();
    let mut fresh = true;
    for piece in pieces {
        let sep = if fresh { "" } else { " " };
        if !fresh && measure(&format!("{line}{sep}{piece}")) > width {
            lines.push(std::mem::replace(&mut line, cont.to_string()));
            fresh = true;
        }
        let sep = if fresh { "" } else { " " };
        let candidate = format!("{line}{sep}{piece}");
        if measure(&candidate) <= width {
            line = candidate;
        } else {
            // Too wide on a line of its own: cut it between factors.
            let mut rest = piece.as_str();
            let mut prefix = format!("{line}{sep}");
            loop {
                let fit = cuts(rest).into_iter().filter(|&c| c > 0 && measure(&format!("{prefix}{}", &rest[..c])) <= width).max();
                match fit {
                    Some(c) if c < rest.len() => {
                        lines.push(format!("{prefix}{}", &rest[..c]));
                        rest = &rest[c..];
                        prefix = format!("{cont}  ");
                    }
                    _ => break,
                }
            }
            line = format!("{prefix}{rest}");
        }
        fresh = false;
    }
    lines.push(line);
    lines
}

/// Characters of plain text (what a terminal column holds).
pub fn columns(s: &str) -> f64 {
    s.chars().count() as f64
}

/// Where plain-text terms may be cut: after each `*`, `/` and space, at
/// any depth of parentheses.
pub fn text_cuts(s: &str) -> Vec<usize> {
    let mut depth = 0i32;
    let mut top = Vec::new();
    let mut any = Vec::new();
    for (i, c) in s.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            '*' | '/' => {
                any.push(i + 1);
                if depth == 0 {
                    top.push(i + 1);
                }
            }
            ' ' => any.push(i + 1),
            _ => {}
        }
    }
    let _ = top;
    any
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signs_and_groups() {
        let t = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(signed(&t(&["a", "-b", "c"])), t(&["a", "- b", "+ c"]));
        assert_eq!(group("m3*", "(", ")", &t(&["a", "-b"])), t(&["m3*(a", "- b)"]));
    }

    #[test]
    fn fill_breaks_between_pieces_and_inside_long_ones() {
        let pieces: Vec<String> = ["aaaa", "+ bbbb", "+ cccc"].iter().map(|s| s.to_string()).collect();
        let l = fill("x = ", "    ", &pieces, 14.0, &columns, &text_cuts);
        assert_eq!(l, vec!["x = aaaa", "    + bbbb", "    + cccc"]);
        let long = vec!["p*q*r*s*t*u*v*w".to_string()];
        let l = fill("y = ", "  ", &long, 10.0, &columns, &text_cuts);
        assert!(l.iter().all(|x| x.chars().count() <= 10), "{l:?}");
        assert_eq!(l.concat().replace(' ', "").replace("y=", ""), "p*q*r*s*t*u*v*w");
    }
}
