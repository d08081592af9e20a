//! The look of every plot: font sizes and line width in pixels, the series
//! palette (Tableau 10) and the viridis colour map of heat maps. Colours are
//! `(red, green, blue)` bytes.

use plotters::prelude::RGBColor;

/// Font sizes in pixels (plotters' size, about 1.24 × the em size).
pub(crate) const FIGURE_TITLE_SIZE: f64 = 28.0;
pub(crate) const PANEL_TITLE_SIZE: f64 = 20.0;
pub(crate) const AXIS_DESC_SIZE: f64 = 17.0;
pub(crate) const TICK_LABEL_SIZE: f64 = 14.0;
pub(crate) const LEGEND_SIZE: f64 = 14.0;

/// Stroke width of data lines in pixels.
pub(crate) const LINE_WIDTH: u32 = 2;

/// Series colours, in order (Tableau 10). Series `i` of a panel is drawn in
/// `PALETTE[i % PALETTE.len()]`, as `(red, green, blue)`.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (0x1F, 0x77, 0xB4), // blue
    (0xFF, 0x7F, 0x0E), // orange
    (0x2C, 0xA0, 0x2C), // green
    (0xD6, 0x27, 0x28), // red
    (0x94, 0x67, 0xBD), // purple
    (0x8C, 0x56, 0x4B), // brown
    (0xE3, 0x77, 0xC2), // pink
    (0x7F, 0x7F, 0x7F), // grey
    (0xBC, 0xBD, 0x22), // olive
    (0x17, 0xBE, 0xCF), // cyan
];

/// The colour of series number `index` in a panel (see [`PALETTE`]).
pub fn series_colour(index: usize) -> (u8, u8, u8) {
    PALETTE[index % PALETTE.len()]
}

/// Viridis colour map sampled at 0, 0.1, ..., 1 (from matplotlib, CC0).
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5F, 0x8D),
    (0x2A, 0x78, 0x8E),
    (0x21, 0x91, 0x8C),
    (0x22, 0xA8, 0x84),
    (0x44, 0xBF, 0x70),
    (0x7A, 0xD1, 0x51),
    (0xBD, 0xDF, 0x26),
    (0xFD, 0xE7, 0x25),
];

/// The viridis colour of `t` in `[0, 1]` (clamped), as `(red, green, blue)`.
pub fn viridis(t: f64) -> (u8, u8, u8) {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = t * (VIRIDIS.len() - 1) as f64;
    let k = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// plotters' colour of `(red, green, blue)` bytes.
pub(crate) fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}
