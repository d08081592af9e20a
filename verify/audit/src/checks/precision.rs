//! Printed numbers against computed ones, at the precision of the print:
//! a number printed with k decimals stands for anything within half a unit
//! of its last decimal, an integer for itself (to 10⁻⁹, relative); and,
//! when it does not agree, what kind of misprint it is (truncated, a digit
//! dropped, one digit wrong).

/// Half a unit of the last printed decimal (the precision of a print).
pub(super) fn half_unit(dec: u32) -> String {
    if dec == 0 { "exact".into() } else { format!("{}", 0.5 * 10f64.powi(-(dec as i32))) }
}

/// `v` rounded to `dec` decimals.
pub(super) fn round_to(v: f64, dec: u32) -> f64 {
    let s = 10f64.powi(dec as i32);
    (v * s).round() / s
}

/// A printed number agrees with `want` at its printed precision (integers exactly).
pub(super) fn entry_matches(v: f64, dec: u32, want: f64) -> bool {
    if dec == 0 {
        return (v - want).abs() <= 1e-9 * want.abs().max(1.0);
    }
    (v - want).abs() <= 0.5 * 10f64.powi(-(dec as i32)) * (1.0 + 1e-9) + 1e-12
}

/// Every entry of a printed matrix agrees with `a` at its printed precision.
pub(super) fn matches_printed(p: &[Vec<f64>], dec: &[Vec<u32>], a: &[Vec<f64>]) -> bool {
    p.len() == a.len()
        && p.iter().zip(a).zip(dec).all(|((pr, ar), dr)| pr.len() == ar.len() && pr.iter().zip(ar).zip(dr).all(|((x, y), d)| entry_matches(*x, *d, *y)))
}

/// How a printed number differs from the correct one.
pub(super) fn digit_kind(printed: &str, dec: u32, want: f64) -> String {
    let p = printed.trim().replace(',', ".");
    let correct = format!("{:.*}", dec as usize, want);
    let trunc = {
        let s = 10f64.powi(dec as i32);
        format!("{:.*}", dec as usize, (want * s).trunc() / s)
    };
    if p == trunc && p != correct {
        return format!("truncated instead of rounded (the correct value to {dec} decimals is {correct})");
    }
    for (label, x) in [("rounded", &correct), ("truncated", &trunc)] {
        if p.len() + 1 == x.len() {
            for k in 0..x.len() {
                let mut y = x.clone();
                let removed = y.remove(k);
                if y == p && removed.is_ascii_digit() {
                    return format!("a digit dropped: '{removed}' (character {}) is missing from {x} (the correct value, {label} to {dec} decimals)", k + 1);
                }
            }
        }
    }
    if p.len() == correct.len() {
        let diffs: Vec<usize> = p.chars().zip(correct.chars()).enumerate().filter(|(_, (a, b))| a != b).map(|(i, _)| i).collect();
        if diffs.len() == 1 {
            let i = diffs[0];
            return format!("misprinted digit: character {} is '{}', should be '{}' ({correct})", i + 1, &p[i..i + 1], &correct[i..i + 1]);
        }
    }
    format!("wrong value (the correct value to {dec} decimals is {correct})")
}
