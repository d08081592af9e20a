//! From a mechanism and a trajectory to an [`Animation`]: the drawing that
//! the model declares ([`Mechanism::drawing`]) at evenly spaced samples of
//! the trajectory.

use lagrangen_runtime::Mechanism;

use crate::animation::{Animation, Stroke};
use crate::error::{PlotError, invalid};

/// The frames an animation of a trajectory gets by default: about 25 per
/// second of a 10 s simulation, a few hundred kB of SVG.
pub const DEFAULT_FRAMES: usize = 250;

/// The animation of `model` with parameters `p` along the samples `t` (s)
/// and states `x` (each at least `nq()` long, q first): at most `frames`
/// samples, evenly spaced over the trajectory (the first and the last
/// included), playing in real time but for at least 2 s and at most 60 s
/// per pass.
///
/// # Errors
/// A model without a drawing, or `t` and `x` of different lengths or empty.
pub fn mechanism_animation<M: Mechanism, X: AsRef<[f64]>>(model: &M, p: &M::Params, t: &[f64], x: &[X], title: &str, frames: usize) -> Result<Animation, PlotError> {
    let strokes: Vec<Stroke> = (0..model.shape_count())
        .filter_map(|i| model.shape(i))
        .map(|s| Stroke { kind: s.kind, label: s.label.to_string(), points: s.points })
        .collect();
    if strokes.is_empty() {
        return Err(invalid(format!("the model `{}` has no drawing", model.name())));
    }
    if t.is_empty() || t.len() != x.len() {
        return Err(invalid(format!("{} times for {} states", t.len(), x.len())));
    }
    let n = model.nq();
    if let Some(k) = x.iter().position(|r| r.as_ref().len() < n) {
        return Err(invalid(format!("state {k} has {} entries, the model has {n} coordinates", x[k].as_ref().len())));
    }
    let frames = frames.clamp(1, t.len());
    let picks: Vec<usize> = (0..frames).map(|i| if frames == 1 { 0 } else { i * (t.len() - 1) / (frames - 1) }).collect();
    let mut out = vec![0.0; 2 * model.drawing_len()];
    let frames: Vec<Vec<[f64; 2]>> = picks
        .iter()
        .map(|&k| {
            model.drawing(&x[k].as_ref()[..n], p, &mut out);
            out.chunks(2).map(|c| [c[0], c[1]]).collect()
        })
        .collect();
    let span = t[t.len() - 1] - t[0];
    Ok(Animation {
        title: title.to_string(),
        strokes,
        times: picks.iter().map(|&k| t[k]).collect(),
        frames,
        seconds: if span.is_finite() { span.clamp(2.0, 60.0) } else { 2.0 },
    })
}
