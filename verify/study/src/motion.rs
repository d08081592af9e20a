//! The mechanism in motion along a simulated trajectory: `animation.svg`
//! (CSS-animated, no script), `animation.png` (a strip of frames for print)
//! and the HTML block that a report inlines, from the model's drawing
//! ([`lagrangen_runtime::Mechanism::drawing`]) through lagrangen-plot.

use std::path::{Path, PathBuf};

use lagrangen_plot::{DEFAULT_FRAMES, animation_html, mechanism_animation, write_animation};
use lagrangen_runtime::Mechanism;

use crate::error::StudyError;
use crate::simulate::Trajectory;

/// The frames of the printed strip.
pub const STRIP_FRAMES: usize = 6;

/// What [`write()`] wrote: the files, and the report's block of HTML (a
/// pause checkbox and the inline SVG).
pub struct Motion {
    pub files: Vec<PathBuf>,
    pub html: String,
}

/// Writes `animation.svg` and `animation.png` of `model` (parameters `p`)
/// along `traj` into `out`; `None` for a model without a drawing.
pub fn write<M: Mechanism>(model: &M, p: &M::Params, traj: &Trajectory, out: &Path) -> Result<Option<Motion>, StudyError> {
    if model.shape_count() == 0 {
        return Ok(None);
    }
    let title = format!("{} in motion", model.name());
    let a = mechanism_animation(model, p, &traj.t, &traj.x, &title, DEFAULT_FRAMES)?;
    let (svg, png) = (out.join("animation.svg"), out.join("animation.png"));
    write_animation(&a, "anim", &svg, &png, STRIP_FRAMES)?;
    Ok(Some(Motion { files: vec![svg, png], html: animation_html(&a, "anim")? }))
}
