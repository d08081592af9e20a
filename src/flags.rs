//! Values given on the command line: `NAME=VALUE` pairs, constant numbers,
//! and `--set` applied through the model's `Parameters`. Every error names
//! the flag and the value.

/// `NAME=VALUE` of a flag, split; the error names the flag and the value.
pub fn name_value<'a>(flag: &str, s: &'a str) -> Result<(&'a str, &'a str), crate::Error> {
    match s.split_once('=') {
        Some((n, v)) if !n.trim().is_empty() && !v.trim().is_empty() => Ok((n.trim(), v.trim())),
        _ => Err(format!("{flag} {s}: expected NAME=VALUE").into()),
    }
}

/// A number given on the command line: a constant expression (`-pi/2`,
/// `0.05`, `1e-3`); the error names the flag.
pub fn number(flag: &str, s: &str, text: &str) -> Result<f64, crate::Error> {
    let f = lagrangen_numerics::timefn::TimeFn::parse(text).map_err(|e| format!("{flag} {s}: {e}"))?;
    let v = f.at(0.0);
    if f.at(1.0) != v || !v.is_finite() {
        return Err(format!("{flag} {s}: `{text}` is not a finite constant").into());
    }
    Ok(v)
}

/// Applies `--set NAME=VALUE` through `Params::set`, then `validate`.
/// When the values together are refused, the error names the `--set`
/// values that are to blame: each one that, applied alone to the model
/// file's values (which pass), is refused too — so that a zero mass that
/// makes the mass matrix singular is blamed on that mass, not on the
/// geometry.
pub fn apply_sets<P: lagrangen_runtime::Parameters>(p: &mut P, sets: &[String]) -> Result<(), crate::Error> {
    let file_values = p.clone();
    let mut parsed = Vec::new();
    for s in sets {
        let (name, value) = name_value("--set", s)?;
        let v = number("--set", s, value)?;
        p.set(name, v).map_err(|e| format!("--set {s}: {e}"))?;
        parsed.push((s, name, v));
    }
    let Err(e) = p.validate() else { return Ok(()) };
    if sets.is_empty() {
        return Err(e.to_string().into());
    }
    let alone_refused = |name: &str, v: f64| {
        let mut q = file_values.clone();
        q.set(name, v).is_ok() && q.validate().is_err()
    };
    let blamed: Vec<&(&String, &str, f64)> = if file_values.validate().is_ok() { parsed.iter().filter(|(_, name, v)| alone_refused(name, *v)).collect() } else { Vec::new() };
    Err(match blamed.as_slice() {
        [(s, name, v)] if sets.len() == 1 => format!("--set {s}: {e} (`{name}` = {v} makes it so: the model file's values pass)"),
        [(s, name, v)] => format!("--set {s}: {e} (`{name}` = {v} alone makes it so: the model file's values pass; all given: --set {})", sets.join(" --set ")),
        _ => format!("--set {}: {e}", sets.join(" --set ")),
    }
    .into())
}
