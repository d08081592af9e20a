//! Step-size rules the adaptive methods share: the snap distance to a
//! segment end and the end time of a step, the step-size-too-small test,
//! Hairer's initial step size (HINIT) and the scaled RMS norm of error
//! estimates. Times and step sizes are in the caller's time unit.

use super::*;

/// Distance below which a step end counts as having reached a segment end.
pub(super) fn snap_distance(a: f64, b: f64) -> f64 {
    64.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0)
}

/// End time of a step of size `h` from `t`: `t + h`, or exactly the segment
/// end `t_end` when it lies within the snap distance of it.
pub(super) fn step_end(t: f64, h: f64, t_end: f64) -> f64 {
    if (t + h - t_end).abs() <= snap_distance(t, t_end) {
        t_end
    } else {
        t + h
    }
}

/// Fails with [`OdeErrorKind::StepSizeTooSmall`] for a step size `h` at `t`
/// that is NaN, not positive, or below 10 ulps of `t` without reaching the
/// segment end `t_end`.
pub(super) fn check_step_size(t: f64, h: f64, t_end: f64) -> Result<(), OdeErrorKind> {
    if h.is_nan() || h <= 0.0 || (h < 10.0 * f64::EPSILON * t.abs().max(1.0) && t + h < t_end) {
        return Err(OdeErrorKind::StepSizeTooSmall { t });
    }
    Ok(())
}

/// RMS norm of `v_i / s_i`.
pub(super) fn rms_scaled(v: &[f64], s: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    (v.iter().zip(s).map(|(a, b)| (a / b).powi(2)).sum::<f64>() / n).sqrt()
}

/// Initial step size after Hairer's HINIT (`order` = order of the method).
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step<F, J>(
    sys: &System<F, J>,
    t: f64,
    y: &[f64],
    f0: &[f64],
    order: f64,
    rtol: f64,
    atol: f64,
    h_max: f64,
) -> f64
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    let n = y.len();
    let sk: Vec<f64> = y.iter().map(|v| atol + rtol * v.abs()).collect();
    let dnf: f64 = f0.iter().zip(&sk).map(|(f, s)| (f / s).powi(2)).sum();
    let dny: f64 = y.iter().zip(&sk).map(|(v, s)| (v / s).powi(2)).sum();
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(h_max);
    let y1: Vec<f64> = (0..n).map(|i| y[i] + h * f0[i]).collect();
    let mut f1 = vec![0.0; n];
    sys.rhs(t + h, &y1, &mut f1);
    let der2 = (0..n)
        .map(|i| ((f1[i] - f0[i]) / sk[i]).powi(2))
        .sum::<f64>()
        .sqrt()
        / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / order)
    };
    (100.0 * h).min(h1).min(h_max)
}
