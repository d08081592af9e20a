//! Axis ranges and tick labels: the data range of an axis, its padding, and
//! the number format of its tick labels. Values are in the data's own units.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::Ranged;

/// `(lo, hi)` of finite values (the caller has checked they are finite).
pub(crate) fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// The axis range for data in `[lo, hi]`: padded by `pad` × span on each
/// side, or ±10 % (±1 at zero) around a constant value.
pub(crate) fn axis_range(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    let scale = lo.abs().max(hi.abs());
    let span = hi - lo;
    if span <= scale * 1e-12 || span == 0.0 {
        let mid = 0.5 * (lo + hi);
        let half = if mid.abs() > f64::MIN_POSITIVE * 1e10 {
            0.1 * mid.abs()
        } else {
            1.0
        };
        (mid - half, mid + half)
    } else {
        (lo - pad * span, hi + pad * span)
    }
}

/// A tick-label formatter for an axis spanning `lo..hi` with at most `n`
/// labels: it takes the tick values plotters will label and uses the fewest
/// decimals that show each of them exactly (so `0.25, 0.50` but `19, 20`),
/// in scientific notation for magnitudes of 10⁵ and above or below 10⁻³.
pub(crate) fn tick_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let ticks = RangedCoordf64::from(lo..hi).key_points(n);
    let step = ticks
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        (hi - lo).abs().max(f64::MIN_POSITIVE)
    };
    let mag = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scientific = mag >= 1e5 || (mag > 0.0 && mag < 1e-3);
    let tol = step * 1e-6;
    let show = move |v: f64, d: usize| {
        // Ticks at zero come out as tiny round-off values: show them as 0.
        if v.abs() <= tol {
            if scientific {
                "0".to_owned()
            } else {
                format!("{:.d$}", 0.0)
            }
        } else if scientific {
            format!("{v:.d$e}")
        } else {
            format!("{v:.d$}")
        }
    };
    let decimals = (0..=9)
        .find(|&d| {
            ticks.iter().all(|&t| {
                show(t, d)
                    .parse::<f64>()
                    .is_ok_and(|back| (back - t).abs() <= tol || t.abs() <= tol)
            })
        })
        .unwrap_or(9);
    move |v: &f64| show(*v, decimals)
}
