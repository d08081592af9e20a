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
pub fn apply_sets<P: lagrangen_runtime::Parameters>(p: &mut P, sets: &[String]) -> Result<(), crate::Error> {
    for s in sets {
        let (name, value) = name_value("--set", s)?;
        let v = number("--set", s, value)?;
        p.set(name, v).map_err(|e| format!("--set {s}: {e}"))?;
    }
    p.validate().map_err(|e| crate::Error::from(if sets.is_empty() { e.to_string() } else { format!("--set {}: {e}", sets.join(" --set ")) }))
}

