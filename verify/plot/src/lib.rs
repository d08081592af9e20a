//! Line plots and heat maps as SVG and PNG, on [`plotters`].
//!
//! The crate draws the figures of the reproduction: stacked (or gridded)
//! panels of time series, and a heat map with a colour bar for a parametric
//! sweep (for example link length `l2` × mass `m3` → steady-state error).
//!
//! * [`Figure`] holds [`Panel`]s, each holding [`Series`]; [`render_svg`] gives
//!   the SVG document as a string, [`render_png`] the PNG file's bytes and
//!   [`write_svg_and_png`] writes both files.
//! * [`Heatmap`] is a 2-D grid drawn as a colour map; [`render_heatmap_svg`],
//!   [`render_heatmap_png`] and [`write_heatmap_svg_and_png`] do the same for it.
//! * [`Animation`] is a mechanism's drawing at a sequence of times:
//!   [`animation_svg`] (CSS-animated SVG, no script), [`animation_html`] (the
//!   same with a pause checkbox, to inline into a report) and
//!   [`animation_strip_png`] (frames side by side, for print).
//!
//! # Data checks
//! Every input is checked before anything is drawn or written, and bad input is
//! a [`PlotError::InvalidData`] naming the panel, series and index, never a
//! panic: NaN or infinite values, `x` and `y` of different lengths, a series
//! with fewer than two points, a panel without series, a figure without panels,
//! a size under 100 × 100 px, data too wide for `f64` ranges, and for heat maps
//! grids that are ragged or not strictly increasing. Constant data is not an error: a constant `y` (a set-point, a
//! zero line) gets a range of ±10 % around the value (±1 around zero).
//!
//! # Ranges and style
//! The `x` range is the data's own (tight); the `y` range is padded by 5 % of
//! the span on each side. Series colours come from [`PALETTE`] in order
//! (Tableau 10), so series `i` of every panel has the same colour. Legends are
//! drawn for every series with a non-empty label, at the corner (or edge
//! middle) of the panel where the box covers the least of the curves. Tick
//! labels use the fewest decimals that show the tick values exactly, and
//! scientific notation below 10⁻³ or from 10⁵ up. Put units into the axis
//! labels, e.g. `"crank angle θ [rad]"`. Thousands of points per series are
//! fine (each solid series is one SVG `<polyline>`).
//!
//! # Text
//! Text is rendered with the DejaVu Sans font embedded from
//! `verify/assets/DejaVuSans.ttf` (licence in `verify/assets/LICENSE-DejaVu.txt`)
//! through plotters' `ab_glyph` feature (registered once, thread-safely, on
//! first use), so no system font or fontconfig is needed; plotters' default
//! `ttf` feature is deliberately not enabled. plotters uses the font to lay
//! text out; the PNG's glyphs are rasterised from it by this crate's own
//! bitmap wrapper (plotters 0.3.7's glyph placement ignores side bearings and
//! spaces letters unevenly). The SVG carries `<text>` elements with
//! `font-family="sans-serif"`, which the viewer renders with its own font.

mod animation;
mod axis;
mod error;
mod figure;
mod font;
mod heatmap;
mod legend;
mod motion;
mod panel;
mod png_backend;
mod render;
mod style;

pub use animation::{Animation, MAX_FRAMES, Stroke, animation_html, animation_strip_png, animation_svg, write_animation};
pub use motion::{DEFAULT_FRAMES, mechanism_animation};
pub use error::PlotError;
pub use figure::{Figure, LineStyle, Panel, Series};
pub use heatmap::Heatmap;
pub use render::{
    render_heatmap_png, render_heatmap_svg, render_png, render_svg, write_heatmap_svg_and_png,
    write_svg_and_png,
};
pub use style::{PALETTE, series_colour, viridis};
