//! Line plots and heat maps as SVG and PNG, on [`plotters`].
//!
//! The module draws the figures of the reproduction: stacked (or gridded)
//! panels of time series, and a heat map with a colour bar for a parametric
//! sweep (for example link length `l2` × mass `m3` → steady-state error).
//!
//! * [`Figure`] holds [`Panel`]s, each holding [`Series`]; [`render_svg`] gives
//!   the SVG document as a string, [`render_png`] the PNG file's bytes and
//!   [`write_svg_and_png`] writes both files.
//! * [`Heatmap`] is a 2-D grid drawn as a colour map; [`render_heatmap_svg`],
//!   [`render_heatmap_png`] and [`write_heatmap_svg_and_png`] do the same for it.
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
//! text out; the PNG's glyphs are rasterised from it by this module's own
//! bitmap wrapper (plotters 0.3.7's glyph placement ignores side bearings and
//! spaces letters unevenly). The SVG carries `<text>` elements with
//! `font-family="sans-serif"`, which the viewer renders with its own font.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use png_backend::PngBackend;

/// The embedded font (DejaVu Sans 2.37, Bitstream Vera / Arev licence).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every text element asks for.
const FONT: &str = "sans-serif";

/// Font sizes in pixels (plotters' size, about 1.24 × the em size).
const FIGURE_TITLE_SIZE: f64 = 28.0;
const PANEL_TITLE_SIZE: f64 = 20.0;
const AXIS_DESC_SIZE: f64 = 17.0;
const TICK_LABEL_SIZE: f64 = 14.0;
const LEGEND_SIZE: f64 = 14.0;

/// Stroke width of data lines in pixels.
const LINE_WIDTH: u32 = 2;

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

/// What went wrong while making a plot.
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// The data cannot be plotted (NaN, mismatched lengths, empty, ...). The
    /// message names the figure part and index.
    InvalidData(String),
    /// The embedded font could not be registered with plotters.
    Font,
    /// plotters failed while drawing.
    Render(String),
    /// PNG encoding failed.
    Png(String),
    /// Writing an output file (or creating its folder) failed.
    Io {
        /// The file or folder that could not be written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::InvalidData(msg) => write!(f, "invalid plot data: {msg}"),
            PlotError::Font => write!(f, "the embedded font could not be registered"),
            PlotError::Render(msg) => write!(f, "drawing the plot failed: {msg}"),
            PlotError::Png(msg) => write!(f, "encoding the PNG failed: {msg}"),
            PlotError::Io { path, source } => {
                write!(f, "writing {} failed: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

fn render_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> PlotError {
    PlotError::Render(e.to_string())
}

fn invalid(msg: impl Into<String>) -> PlotError {
    PlotError::InvalidData(msg.into())
}

/// How a series' line is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineStyle {
    /// A continuous line.
    #[default]
    Solid,
    /// A dashed line (dashes of 8 px, gaps of 5 px), e.g. for references.
    Dashed,
}

/// One curve: `y[k]` against `x[k]`, joined by straight lines in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// Abscissae (need not be sorted; points are joined in the given order).
    pub x: Vec<f64>,
    /// Ordinates, as many as `x`.
    pub y: Vec<f64>,
    /// Solid or dashed.
    pub style: LineStyle,
}

impl Series {
    /// A solid series.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            style: LineStyle::Solid,
        }
    }

    /// The same series, dashed.
    pub fn dashed(mut self) -> Self {
        self.style = LineStyle::Dashed;
        self
    }
}

/// One set of axes with its curves.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Caption above the axes (may be empty).
    pub title: String,
    /// Horizontal axis label, with units, e.g. `"time t [s]"`.
    pub x_label: String,
    /// Vertical axis label, with units, e.g. `"crank speed ω [rad/s]"`.
    pub y_label: String,
    /// The curves, at least one.
    pub series: Vec<Series>,
}

impl Panel {
    /// A panel without series yet; add them with [`Panel::with`].
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
        }
    }

    /// The same panel with one more series.
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
}

/// A whole picture: a title over panels laid out in a grid, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title across the top (may be empty).
    pub title: String,
    /// The panels, filled into the grid row by row; at least one.
    pub panels: Vec<Panel>,
    /// Number of grid columns (1 stacks the panels vertically); at least 1.
    pub columns: usize,
    /// Size of the picture in pixels (SVG user units and PNG pixels).
    pub width: u32,
    /// See `width`.
    pub height: u32,
}

impl Figure {
    /// Panels stacked vertically, 1000 px wide and 300 px per panel plus 50 px
    /// for the title.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>) -> Self {
        let n = panels.len().max(1) as u32;
        Figure {
            title: title.into(),
            panels,
            columns: 1,
            width: 1000,
            height: 50 + 300 * n,
        }
    }

    /// The same figure with `columns` grid columns (size unchanged).
    pub fn with_columns(mut self, columns: usize) -> Self {
        self.columns = columns;
        self
    }

    /// The same figure with another size in pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }
}

/// A 2-D grid of values drawn as a colour map (viridis) with a colour bar.
///
/// `z[i][j]` is the value at `(x[i], y[j])`: one row of `z` per `x` value, each
/// as long as `y`. `x` and `y` must be strictly increasing, and may be
/// unevenly spaced: each cell reaches half-way to its neighbours.
#[derive(Clone, Debug, PartialEq)]
pub struct Heatmap {
    /// Title across the top (may be empty).
    pub title: String,
    /// Horizontal axis label with units, e.g. `"link length l2 [m]"`.
    pub x_label: String,
    /// Vertical axis label with units, e.g. `"slider mass m3 [kg]"`.
    pub y_label: String,
    /// Colour-bar label with units, e.g. `"steady error [rad]"`. With
    /// `log_z` it is shown as `log10(z_label)`.
    pub z_label: String,
    /// Grid abscissae, strictly increasing.
    pub x: Vec<f64>,
    /// Grid ordinates, strictly increasing.
    pub y: Vec<f64>,
    /// Values, `z[i][j]` at `(x[i], y[j])`; all finite.
    pub z: Vec<Vec<f64>>,
    /// Colour by `log10(z)` (all `z` must then be > 0), for values spanning
    /// decades.
    pub log_z: bool,
    /// Size of the picture in pixels.
    pub width: u32,
    /// See `width`.
    pub height: u32,
}

impl Heatmap {
    /// A linear-scale heat map of 900 × 700 px.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        z_label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        z: Vec<Vec<f64>>,
    ) -> Self {
        Heatmap {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            z_label: z_label.into(),
            x,
            y,
            z,
            log_z: false,
            width: 900,
            height: 700,
        }
    }
}

/// The figure as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String, PlotError> {
    svg_of(fig)
}

/// The figure as the bytes of a PNG file (8-bit RGB).
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    png_of(fig)
}

/// Writes the figure to `svg_path` (SVG) and `png_path` (PNG), creating
/// missing parent folders. Nothing is written if the data is invalid.
pub fn write_svg_and_png(fig: &Figure, svg_path: &Path, png_path: &Path) -> Result<(), PlotError> {
    write_both(fig, svg_path, png_path)
}

/// The heat map as an SVG document.
pub fn render_heatmap_svg(map: &Heatmap) -> Result<String, PlotError> {
    svg_of(map)
}

/// The heat map as the bytes of a PNG file (8-bit RGB).
pub fn render_heatmap_png(map: &Heatmap) -> Result<Vec<u8>, PlotError> {
    png_of(map)
}

/// Writes the heat map to `svg_path` (SVG) and `png_path` (PNG), creating
/// missing parent folders. Nothing is written if the data is invalid.
pub fn write_heatmap_svg_and_png(
    map: &Heatmap,
    svg_path: &Path,
    png_path: &Path,
) -> Result<(), PlotError> {
    write_both(map, svg_path, png_path)
}

// ---------------------------------------------------------------------------
// Shared machinery.

/// Registers the embedded font with plotters, once per process (thread-safe).
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        // Every generic family maps to the one font, so no text element can
        // end up without a font; bold/italic fall back to the normal face.
        ["sans-serif", "serif", "monospace"]
            .iter()
            .all(|family| register_font(family, FontStyle::Normal, FONT_BYTES).is_ok())
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// Something this module can draw on any plotters backend.
trait Drawable {
    fn size(&self) -> (u32, u32);
    /// Checks the data; called before any drawing or writing.
    fn validate(&self) -> Result<(), PlotError>;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

fn check_size((w, h): (u32, u32)) -> Result<(), PlotError> {
    if w < 100 || h < 100 {
        return Err(invalid(format!(
            "picture size {w}×{h} px is too small (at least 100×100)"
        )));
    }
    if u64::from(w) * u64::from(h) > 100_000_000 {
        return Err(invalid(format!("picture size {w}×{h} px is too large")));
    }
    Ok(())
}

fn svg_of<D: Drawable>(item: &D) -> Result<String, PlotError> {
    check_size(item.size())?;
    item.validate()?;
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, item.size()).into_drawing_area();
        item.draw(&root)?;
        root.present().map_err(render_err)?;
    }
    Ok(out)
}

fn png_of<D: Drawable>(item: &D) -> Result<Vec<u8>, PlotError> {
    check_size(item.size())?;
    item.validate()?;
    ensure_font()?;
    let (w, h) = item.size();
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let inner = BitMapBackend::with_buffer(&mut rgb, (w, h));
        let root = PngBackend { inner }.into_drawing_area();
        item.draw(&root)?;
        root.present().map_err(render_err)?;
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer.finish().map_err(|e| PlotError::Png(e.to_string()))?;
    }
    Ok(bytes)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, bytes).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn write_both<D: Drawable>(item: &D, svg_path: &Path, png_path: &Path) -> Result<(), PlotError> {
    // Render both first, so that bad data leaves no half-written output.
    let svg = svg_of(item)?;
    let png = png_of(item)?;
    write_file(svg_path, svg.as_bytes())?;
    write_file(png_path, &png)
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// `(lo, hi)` of finite values (the caller has checked they are finite).
fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// The axis range for data in `[lo, hi]`: padded by `pad` × span on each
/// side, or ±10 % (±1 at zero) around a constant value.
fn axis_range(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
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
fn tick_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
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

/// Where the legend of a panel covers the least data.
///
/// The panel's curves are traced onto a 100 × 100 occupancy grid of the plot
/// area; each candidate legend position is scored by the occupied cells under
/// a box of the legend's estimated size (`box_frac`, as fractions of the plot
/// area). Ties go to the earlier position in the list (upper right first).
fn legend_position(
    series: &[Series],
    x: (f64, f64),
    y: (f64, f64),
    box_frac: (f64, f64),
) -> SeriesLabelPosition {
    const G: usize = 100;
    let mut grid = vec![false; G * G];
    let cell = |f: f64| ((f * G as f64).floor().max(0.0) as usize).min(G - 1);
    let (wx, wy) = (x.1 - x.0, y.1 - y.0);
    for s in series {
        let norm: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .map(|(&px, &py)| ((px - x.0) / wx, (py - y.0) / wy))
                .collect();
        for seg in norm.windows(2) {
            let ((ax, ay), (bx, by)) = (seg[0], seg[1]);
            let steps = ((bx - ax).abs().max((by - ay).abs()) * G as f64).ceil() as usize + 1;
            for k in 0..=steps {
                let f = k as f64 / steps as f64;
                grid[cell(ay + f * (by - ay)) * G + cell(ax + f * (bx - ax))] = true;
            }
        }
    }
    let (bw, bh) = (box_frac.0.clamp(0.0, 1.0), box_frac.1.clamp(0.0, 1.0));
    // (position, x range, y range) of each candidate box, as fractions.
    let candidates = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - bw, 1.0),
            (1.0 - bh, 1.0),
        ),
        (SeriesLabelPosition::UpperLeft, (0.0, bw), (1.0 - bh, 1.0)),
        (SeriesLabelPosition::LowerRight, (1.0 - bw, 1.0), (0.0, bh)),
        (SeriesLabelPosition::LowerLeft, (0.0, bw), (0.0, bh)),
        (
            SeriesLabelPosition::UpperMiddle,
            (0.5 - bw / 2.0, 0.5 + bw / 2.0),
            (1.0 - bh, 1.0),
        ),
        (
            SeriesLabelPosition::LowerMiddle,
            (0.5 - bw / 2.0, 0.5 + bw / 2.0),
            (0.0, bh),
        ),
        (
            SeriesLabelPosition::MiddleRight,
            (1.0 - bw, 1.0),
            (0.5 - bh / 2.0, 0.5 + bh / 2.0),
        ),
        (
            SeriesLabelPosition::MiddleLeft,
            (0.0, bw),
            (0.5 - bh / 2.0, 0.5 + bh / 2.0),
        ),
    ];
    let score = |(x0, x1): (f64, f64), (y0, y1): (f64, f64)| {
        let (i0, i1, j0, j1) = (cell(x0), cell(x1), cell(y0), cell(y1));
        (j0..=j1)
            .map(|j| (i0..=i1).filter(|&i| grid[j * G + i]).count())
            .sum::<usize>()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, bx, by) in candidates {
        let s = score(bx, by);
        if s < best.0 {
            best = (s, pos);
        }
    }
    best.1
}

// ---------------------------------------------------------------------------
// Line figures.

impl Drawable for Figure {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn validate(&self) -> Result<(), PlotError> {
        if self.panels.is_empty() {
            return Err(invalid(format!("figure {:?} has no panels", self.title)));
        }
        if self.columns == 0 {
            return Err(invalid(format!(
                "figure {:?} has 0 columns (need at least 1)",
                self.title
            )));
        }
        for (p, panel) in self.panels.iter().enumerate() {
            let where_p = format!("panel {p} ({:?})", panel.title);
            if panel.series.is_empty() {
                return Err(invalid(format!("{where_p} has no series")));
            }
            for (s, series) in panel.series.iter().enumerate() {
                let where_s = format!("{where_p}, series {s} ({:?})", series.label);
                if series.x.len() != series.y.len() {
                    return Err(invalid(format!(
                        "{where_s} has {} x values but {} y values",
                        series.x.len(),
                        series.y.len()
                    )));
                }
                if series.x.len() < 2 {
                    return Err(invalid(format!(
                        "{where_s} has {} point(s); a line needs at least 2",
                        series.x.len()
                    )));
                }
                for (name, values) in [("x", &series.x), ("y", &series.y)] {
                    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                        return Err(invalid(format!(
                            "{where_s}: {name}[{k}] is {} (all values must be finite)",
                            values[k]
                        )));
                    }
                }
            }
            let (x, y) = panel_ranges(panel);
            if ![x.0, x.1, y.0, y.1].iter().all(|v| v.is_finite()) {
                return Err(invalid(format!(
                    "{where_p}: the data spans more than f64 can hold (x {x:?}, y {y:?})"
                )));
            }
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(render_err)?;
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, (FONT, FIGURE_TITLE_SIZE))
                .map_err(render_err)?
        };
        let columns = self.columns.min(self.panels.len());
        let rows = self.panels.len().div_ceil(columns);
        let cells = body.split_evenly((rows, columns));
        for (panel, cell) in self.panels.iter().zip(&cells) {
            draw_panel(panel, cell)?;
        }
        Ok(())
    }
}

/// The axis ranges of a panel: `x` tight, `y` padded by 5 %.
fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (x_lo, x_hi) = min_max(panel.series.iter().flat_map(|s| s.x.iter().copied()));
    let (y_lo, y_hi) = min_max(panel.series.iter().flat_map(|s| s.y.iter().copied()));
    (axis_range(x_lo, x_hi, 0.0), axis_range(y_lo, y_hi, 0.05))
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), PlotError> {
    let (x_range, y_range) = panel_ranges(panel);

    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(85);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, (FONT, PANEL_TITLE_SIZE));
    }
    let mut chart = builder
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(render_err)?;

    const X_TICKS: usize = 10;
    const Y_TICKS: usize = 6;
    let fx = tick_formatter(x_range.0, x_range.1, X_TICKS);
    let fy = tick_formatter(y_range.0, y_range.1, Y_TICKS);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style((FONT, TICK_LABEL_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .draw()
        .map_err(render_err)?;

    for (i, series) in panel.series.iter().enumerate() {
        let colour = rgb(series_colour(i));
        let stroke = colour.stroke_width(LINE_WIDTH);
        let points = series.x.iter().copied().zip(series.y.iter().copied());
        let anno = match series.style {
            LineStyle::Solid => chart
                .draw_series(LineSeries::new(points, stroke))
                .map_err(render_err)?,
            LineStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(points, 8, 5, stroke))
                .map_err(render_err)?,
        };
        if !series.label.is_empty() {
            // The legend sample: three segments, touching for a solid line
            // and with gaps for a dashed one.
            let segs: [(i32, i32); 3] = match series.style {
                LineStyle::Solid => [(0, 9), (9, 18), (18, 26)],
                LineStyle::Dashed => [(0, 7), (10, 17), (20, 26)],
            };
            anno.label(series.label.as_str()).legend(move |(x, y)| {
                let seg = |(a, b): (i32, i32)| PathElement::new(vec![(a, 0), (b, 0)], stroke);
                EmptyElement::at((x, y)) + seg(segs[0]) + seg(segs[1]) + seg(segs[2])
            });
        }
    }

    if panel.series.iter().any(|s| !s.label.is_empty()) {
        // The legend box's size as plotters lays it out (text, sample
        // area, inner margins), plus its offset from the frame.
        const LEGEND_MARGIN: u32 = 8;
        const LEGEND_SAMPLE: u32 = 34;
        let font = (FONT, LEGEND_SIZE).into_font();
        let plot = chart.plotting_area();
        let (mut text_w, mut text_h) = (0u32, 0u32);
        for s in panel.series.iter().filter(|s| !s.label.is_empty()) {
            let (w, h) = plot
                .estimate_text_size(&s.label, &font.clone().into())
                .map_err(render_err)?;
            text_w = text_w.max(w);
            text_h += h + h / 4;
        }
        let (pw, ph) = plot.dim_in_pixel();
        let box_w = f64::from(text_w + LEGEND_SAMPLE + 2 * LEGEND_MARGIN + 15);
        let box_h = f64::from(text_h + 2 * LEGEND_MARGIN + 15);
        let box_frac = (box_w / f64::from(pw.max(1)), box_h / f64::from(ph.max(1)));
        chart
            .configure_series_labels()
            .position(legend_position(&panel.series, x_range, y_range, box_frac))
            .margin(LEGEND_MARGIN)
            .legend_area_size(LEGEND_SAMPLE)
            .label_font((FONT, LEGEND_SIZE))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.35))
            .draw()
            .map_err(render_err)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Heat maps.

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

/// Cell edges for strictly increasing centres: half-way between neighbours,
/// and as far out again at the ends.
fn cell_edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        let half = if c[0] != 0.0 { 0.05 * c[0].abs() } else { 0.5 };
        return vec![c[0] - half, c[0] + half];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

impl Heatmap {
    /// The value that is coloured: `z` or `log10 z`.
    fn shown(&self, v: f64) -> f64 {
        if self.log_z { v.log10() } else { v }
    }

    /// The colour-bar range (of the shown values).
    fn z_range(&self) -> (f64, f64) {
        let (lo, hi) = min_max(self.z.iter().flatten().map(|&v| self.shown(v)));
        axis_range(lo, hi, 0.0)
    }
}

impl Drawable for Heatmap {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn validate(&self) -> Result<(), PlotError> {
        let name = &self.title;
        for (axis, c) in [("x", &self.x), ("y", &self.y)] {
            if c.is_empty() {
                return Err(invalid(format!("heat map {name:?}: no {axis} values")));
            }
            if let Some(k) = c.iter().position(|v| !v.is_finite()) {
                return Err(invalid(format!(
                    "heat map {name:?}: {axis}[{k}] is {} (all values must be finite)",
                    c[k]
                )));
            }
            if let Some(k) = c.windows(2).position(|w| w[1] <= w[0]) {
                return Err(invalid(format!(
                    "heat map {name:?}: {axis} must be strictly increasing, but {axis}[{}] = {} \
                     follows {axis}[{k}] = {}",
                    k + 1,
                    c[k + 1],
                    c[k]
                )));
            }
        }
        if self.z.len() != self.x.len() {
            return Err(invalid(format!(
                "heat map {name:?}: z has {} rows but x has {} values (z[i][j] is at (x[i], y[j]))",
                self.z.len(),
                self.x.len()
            )));
        }
        for (i, row) in self.z.iter().enumerate() {
            if row.len() != self.y.len() {
                return Err(invalid(format!(
                    "heat map {name:?}: z[{i}] has {} values but y has {}",
                    row.len(),
                    self.y.len()
                )));
            }
            for (j, &v) in row.iter().enumerate() {
                if !v.is_finite() {
                    return Err(invalid(format!(
                        "heat map {name:?}: z[{i}][{j}] is {v} (all values must be finite)"
                    )));
                }
                if self.log_z && v <= 0.0 {
                    return Err(invalid(format!(
                        "heat map {name:?}: z[{i}][{j}] = {v}, but log_z needs all z > 0"
                    )));
                }
            }
        }
        let (z_lo, z_hi) = self.z_range();
        let edges = [cell_edges(&self.x), cell_edges(&self.y)];
        let finite = z_lo.is_finite() && z_hi.is_finite();
        if !(finite && edges.iter().flatten().all(|e| e.is_finite())) {
            return Err(invalid(format!(
                "heat map {name:?}: the data spans more than f64 can hold"
            )));
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        root.fill(&WHITE).map_err(render_err)?;
        let body = if self.title.is_empty() {
            root.clone()
        } else {
            root.titled(&self.title, (FONT, FIGURE_TITLE_SIZE))
                .map_err(render_err)?
        };

        let z_range = self.z_range();
        let colour_of = |v: f64| {
            let t = (self.shown(v) - z_range.0) / (z_range.1 - z_range.0);
            rgb(viridis(t))
        };

        const MARGIN: u32 = 15;
        const X_AREA: u32 = 55;
        const BAR_WIDTH: u32 = 160;
        let (w, _) = body.dim_in_pixel();
        let (main, bar) = body.split_horizontally(w.saturating_sub(BAR_WIDTH) as i32);

        // The map itself.
        let xe = cell_edges(&self.x);
        let ye = cell_edges(&self.y);
        let mut chart = ChartBuilder::on(&main)
            .margin(MARGIN)
            .x_label_area_size(X_AREA)
            .y_label_area_size(85)
            .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
            .map_err(render_err)?;
        let fx = tick_formatter(xe[0], xe[xe.len() - 1], 8);
        let fy = tick_formatter(ye[0], ye[ye.len() - 1], 8);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style((FONT, TICK_LABEL_SIZE))
            .axis_desc_style((FONT, AXIS_DESC_SIZE))
            .draw()
            .map_err(render_err)?;
        let cells = self.z.iter().enumerate().flat_map(|(i, row)| {
            let (xe, ye) = (&xe, &ye);
            row.iter().enumerate().map(move |(j, &v)| {
                Rectangle::new(
                    [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                    colour_of(v).filled(),
                )
            })
        });
        chart.draw_series(cells).map_err(render_err)?;

        // The colour bar, its plotting area level with the map's.
        let z_desc = if self.log_z {
            format!("log10({})", self.z_label)
        } else {
            self.z_label.clone()
        };
        let mut cbar = ChartBuilder::on(&bar)
            .margin_top(MARGIN)
            .margin_bottom(MARGIN + X_AREA)
            .margin_left(10)
            .margin_right(MARGIN)
            .set_label_area_size(LabelAreaPosition::Right, 100)
            .build_cartesian_2d(0.0..1.0, z_range.0..z_range.1)
            .map_err(render_err)?;
        let fz = tick_formatter(z_range.0, z_range.1, 8);
        cbar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(z_desc)
            .y_labels(8)
            .y_label_formatter(&fz)
            .label_style((FONT, TICK_LABEL_SIZE))
            .axis_desc_style((FONT, AXIS_DESC_SIZE))
            .draw()
            .map_err(render_err)?;
        const STEPS: usize = 128;
        let dz = (z_range.1 - z_range.0) / STEPS as f64;
        cbar.draw_series((0..STEPS).map(|k| {
            let z0 = z_range.0 + dz * k as f64;
            let t = (k as f64 + 0.5) / STEPS as f64;
            Rectangle::new([(0.0, z0), (1.0, z0 + dz)], rgb(viridis(t)).filled())
        }))
        .map_err(render_err)?;
        cbar.draw_series(std::iter::once(Rectangle::new(
            [(0.0, z_range.0), (1.0, z_range.1)],
            BLACK.mix(0.6).stroke_width(1),
        )))
        .map_err(render_err)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// PNG text drawing (in its own module: plotters' `Color` and the backend's
// `BackendStyle` traits both have a `stroke_width` method).

mod png_backend {
    use std::sync::OnceLock;

    use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont};
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    use plotters_backend::text_anchor::{HPos, VPos};
    use plotters_backend::{
        BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
    };

    use super::FONT_BYTES;

    /// The embedded font parsed for [`PngBackend`]'s own glyph drawing.
    fn glyph_font() -> Option<&'static FontRef<'static>> {
        static FONT_REF: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
        FONT_REF
            .get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
            .as_ref()
    }

    /// plotters' bitmap backend with its own text drawing.
    ///
    /// plotters 0.3.7's `ab_glyph` text drawing places each glyph at the pen
    /// position without the glyph's left-side bearing, which makes the letter
    /// spacing uneven ("tim e"). This wrapper passes every drawing call through to
    /// [`BitMapBackend`] except text, which it rasterises with `ab_glyph` at the
    /// proper glyph positions (bearing and kerning), in the box plotters laid out,
    /// with the baseline where the SVG backend puts it (`dy = 0.76 em`).
    pub(super) struct PngBackend<'a> {
        pub(super) inner: BitMapBackend<'a>,
    }

    type BackendResult<T = ()> =
        Result<T, DrawingErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

    impl DrawingBackend for PngBackend<'_> {
        type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

        fn get_size(&self) -> (u32, u32) {
            self.inner.get_size()
        }
        fn ensure_prepared(&mut self) -> BackendResult {
            self.inner.ensure_prepared()
        }
        fn present(&mut self) -> BackendResult {
            self.inner.present()
        }
        fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> BackendResult {
            self.inner.draw_pixel(point, color)
        }
        fn draw_line<S: BackendStyle>(
            &mut self,
            from: BackendCoord,
            to: BackendCoord,
            style: &S,
        ) -> BackendResult {
            self.inner.draw_line(from, to, style)
        }
        fn draw_rect<S: BackendStyle>(
            &mut self,
            upper_left: BackendCoord,
            bottom_right: BackendCoord,
            style: &S,
            fill: bool,
        ) -> BackendResult {
            self.inner.draw_rect(upper_left, bottom_right, style, fill)
        }
        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            path: I,
            style: &S,
        ) -> BackendResult {
            self.inner.draw_path(path, style)
        }
        fn draw_circle<S: BackendStyle>(
            &mut self,
            center: BackendCoord,
            radius: u32,
            style: &S,
            fill: bool,
        ) -> BackendResult {
            self.inner.draw_circle(center, radius, style, fill)
        }
        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            vert: I,
            style: &S,
        ) -> BackendResult {
            self.inner.fill_polygon(vert, style)
        }
        fn blit_bitmap(
            &mut self,
            pos: BackendCoord,
            size: (u32, u32),
            src: &[u8],
        ) -> BackendResult {
            self.inner.blit_bitmap(pos, size, src)
        }
        fn estimate_text_size<TStyle: BackendTextStyle>(
            &self,
            text: &str,
            style: &TStyle,
        ) -> BackendResult<(u32, u32)> {
            self.inner.estimate_text_size(text, style)
        }

        fn draw_text<TStyle: BackendTextStyle>(
            &mut self,
            text: &str,
            style: &TStyle,
            pos: BackendCoord,
        ) -> BackendResult {
            let Some(font) = glyph_font() else {
                return self.inner.draw_text(text, style, pos);
            };
            let color = style.color();
            if color.alpha == 0.0 || text.is_empty() {
                return Ok(());
            }
            // The box plotters laid the text out in (it positions labels by it).
            let ((x0, y0), (x1, y1)) = style
                .layout_box(text)
                .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
            let (width, height) = (x1 - x0, y1 - y0);
            let dx = match style.anchor().h_pos {
                HPos::Left => 0,
                HPos::Right => -width,
                HPos::Center => -width / 2,
            };
            let dy = match style.anchor().v_pos {
                VPos::Top => 0,
                VPos::Center => -height / 2,
                VPos::Bottom => -height,
            };
            let size = style.size() as f32;
            let scaled = font.as_scaled(PxScale::from(size));
            let baseline = 0.76 * size / 1.24;
            let trans = style.transform();
            let (w, h) = self.get_size();

            let mut caret = 0.0f32;
            let mut prev: Option<GlyphId> = None;
            for ch in text.chars() {
                let id = scaled.glyph_id(ch);
                if let Some(p) = prev {
                    caret += scaled.kern(p, id);
                }
                prev = Some(id);
                let glyph = id.with_scale_and_position(size, ab_glyph::point(caret, baseline));
                caret += scaled.h_advance(id);
                let Some(outline) = font.outline_glyph(glyph) else {
                    continue; // a space
                };
                let bounds = outline.px_bounds();
                let mut pixels = Vec::new();
                outline.draw(|gx, gy, coverage| {
                    if coverage > 0.0 {
                        let x = bounds.min.x as i32 + gx as i32 + dx;
                        let y = bounds.min.y as i32 + gy as i32 + dy;
                        pixels.push((x, y, coverage));
                    }
                });
                for (x, y, coverage) in pixels {
                    let (x, y) = trans.transform(x, y);
                    let (x, y) = (pos.0 + x, pos.1 + y);
                    if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                        let c = BackendColor {
                            alpha: color.alpha * f64::from(coverage.min(1.0)),
                            rgb: color.rgb,
                        };
                        self.inner.draw_pixel((x, y), c)?;
                    }
                }
            }
            Ok(())
        }
    }
}
