//! Identifier rules for model names.
//!
//! Names of coordinates, parameters, definitions, bodies, inputs, outputs and
//! equilibria become Rust identifiers in generated code, so they must be plain
//! identifiers `[a-z][a-z0-9_]*` and not Rust keywords. Names of the built-in
//! functions and constants of the expression language are reserved too.

/// Rust keywords (strict, reserved and weak ones that can not be raw-free
/// identifiers in any position we use).
const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum",
    "extern", "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod",
    "move", "mut", "pub", "ref", "return", "self", "static", "struct", "super", "trait", "true",
    "type", "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final",
    "macro", "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "union",
];

/// Names with a meaning in the expression language: its functions and
/// constants (`i` and `e` are symbolica's imaginary unit and Euler's number).
const RESERVED: &[&str] = &[
    "sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "ln", "sqrt", "abs", "pi", "e",
    "i", "sec", "der",
];

/// Symbols with a meaning of their own: `t` is time (the variable of input
/// signals).
///
/// Nothing is reserved for generated code: every name the code generator
/// introduces starts with an underscore and model names cannot, so any
/// plain identifier (`x`, `p`, `t0`, `c1`, `f64`, `core`, …) is safe there
/// by construction.
const RESERVED_SYMBOLS: &[&str] = &["t"];

/// Like [`check_identifier`], for names that become variables in
/// expressions (coordinates, parameters, definitions, inputs).
pub fn check_symbol(name: &str) -> Option<String> {
    if RESERVED_SYMBOLS.contains(&name) {
        return Some(format!("`{name}` is reserved for time; choose another name"));
    }
    check_identifier(name)
}

/// Why a name is not acceptable, or `None` when it is.
pub fn check_identifier(name: &str) -> Option<String> {
    let mut chars = name.chars();
    match chars.next() {
        None => return Some("a name must not be empty".into()),
        Some(c) if !c.is_ascii_lowercase() => {
            return Some(format!(
                "`{name}` is not a plain identifier: names must match [a-z][a-z0-9_]*"
            ));
        }
        _ => {}
    }
    if !chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') {
        return Some(format!(
            "`{name}` is not a plain identifier: names must match [a-z][a-z0-9_]*"
        ));
    }
    if RUST_KEYWORDS.contains(&name) {
        return Some(format!("`{name}` is a Rust keyword and cannot be used as a name"));
    }
    if RESERVED.contains(&name) {
        return Some(format!(
            "`{name}` is reserved (a built-in function, constant or generated-code name)"
        ));
    }
    if name.ends_with("_dot") || name.ends_with("_ddot") {
        return Some(format!(
            "`{name}` ends in `_dot`/`_ddot`, which is reserved for coordinate velocities and accelerations"
        ));
    }
    if name.len() > 64 {
        return Some(format!("`{name}` is longer than 64 characters"));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::{check_identifier, check_symbol};

    #[test]
    fn accepts_plain_and_rejects_injection() {
        assert!(check_identifier("m2").is_none());
        assert!(check_identifier("theta_k").is_none());
        assert!(check_identifier("fn").is_some());
        assert!(check_identifier("m2; std::process::exit(1)").is_some());
        assert!(check_identifier("Theta").is_some());
        assert!(check_identifier("2m").is_some());
        assert!(check_identifier("sin").is_some());
        assert!(check_identifier("theta_dot").is_some());
        assert!(check_identifier("").is_some());
        assert!(check_identifier("p").is_none());
        assert!(check_symbol("p").is_none());
        assert!(check_symbol("t").is_some());
    }
}
