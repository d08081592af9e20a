//! The mechanism in motion in the paper's report: the engine's drawing
//! (crank, rod and piston, [`lagrangen_runtime::Mechanism::drawing`]) along
//! the trajectory of Fig. 4 and the first seconds of Fig. 6, as animated
//! SVG (`anim_fig4.svg`, `anim_fig6.svg`) and strips of frames for print
//! (`anim_fig4.png`, `anim_fig6.png`), through lagrangen-plot.

use lagrangen_plot::{DEFAULT_FRAMES, animation_html, mechanism_animation, write_animation};
use lagrangen_runtime::Mechanism;

use crate::Results;
use crate::report::{Out, ReportError};
use crate::sim::Run;

/// The window of Fig. 6 that is animated, s: the transient, before the
/// error settles below a hundredth of a radian and the picture stands still.
pub const FIG6_WINDOW_S: f64 = 5.0;
/// Frames in each printed strip.
const STRIP_FRAMES: usize = 6;

/// One animation of the report.
pub struct MotionView {
    pub title: String,
    pub caption: String,
    /// The HTML block: a pause checkbox and the inline SVG.
    pub html: String,
    pub svg_file: String,
    pub png_file: String,
}

/// Writes the animation of `run` over [0, `until`] s as `<key>.svg` and `<key>.png`.
fn animate<M: Mechanism>(m: &M, out: &mut Out, key: &str, run: &Run<M::Params>, until: f64, title: &str, caption: String) -> Result<MotionView, ReportError> {
    let n = run.t.iter().take_while(|&&t| t <= until + 1e-12).count().max(1);
    let fail = |source| ReportError::Figure { key: key.to_string(), source };
    let a = mechanism_animation(m, &run.spec.lp.nominal, &run.t[..n], &run.x[..n], title, DEFAULT_FRAMES).map_err(fail)?;
    let (svg, png) = (format!("{key}.svg"), format!("{key}.png"));
    let id = key.replace('_', "-");
    write_animation(&a, &id, &out.dir.join(&svg), &out.dir.join(&png), STRIP_FRAMES).map_err(fail)?;
    out.record(out.dir.join(&svg));
    out.record(out.dir.join(&png));
    Ok(MotionView { title: title.to_string(), caption, html: animation_html(&a, &id).map_err(fail)?, svg_file: svg, png_file: png })
}

/// The animations of Fig. 4 (its selected variant) and of Fig. 6 (the
/// nonlinear closed loop); none for an engine without a drawing.
pub fn animations<M: Mechanism>(m: &M, out: &mut Out, r: &Results<M::Params>) -> Result<Vec<MotionView>, ReportError> {
    if m.shape_count() == 0 {
        return Ok(Vec::new());
    }
    let mut views = Vec::new();
    if let Some(f4) = r.fig4.first() {
        let end = f4.run.t.last().copied().unwrap_or(0.0);
        let caption = format!(
            "The uncontrolled engine of Fig. 4 ({}), 0 to {end} s in real time: the crank, the connecting rod and the piston on the cylinder axis, drawn from the model file's [[drawing]] along the simulated θ(t).",
            super::gas_label(f4.gas)
        );
        views.push(animate(m, out, "anim_fig4", &f4.run, end, "Fig. 4: the uncontrolled engine", caption)?);
    }
    if let Some(v) = r.variants.iter().find(|v| v.key == "fig6_nonlinear") {
        let [th0, om0] = v.run.spec.x0;
        let caption = format!(
            "The nonlinear closed loop of Fig. 6 ({}), its first {FIG6_WINDOW_S} s in real time: from θ(0) = {th0} rad, θ̇(0) = {om0} rad/s the LQR brings the crank onto its reference swinging about P = (−π/2, 0).",
            v.label
        );
        views.push(animate(m, out, "anim_fig6", &v.run, FIG6_WINDOW_S, "Fig. 6: the nonlinear closed loop", caption)?);
    }
    Ok(views)
}
