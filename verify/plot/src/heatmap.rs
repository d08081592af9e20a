//! Heat maps: [`Heatmap`], the checks of its grid, its cells (each reaching
//! half-way to its neighbours) and its colour bar. Sizes are in pixels; `x`,
//! `y` and `z` are in the caller's units.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::{axis_range, min_max, tick_formatter};
use crate::error::{PlotError, invalid, render_err};
use crate::font::FONT;
use crate::render::{Drawable, titled_page};
use crate::style::{AXIS_DESC_SIZE, LEGEND_SIZE, TICK_LABEL_SIZE, rgb, viridis};

/// Margin around the map and the colour bar, in pixels.
const MARGIN: u32 = 15;
/// Height of the map's `x` label area (ticks and axis label), in pixels.
const X_AREA: u32 = 55;
/// Width of the colour bar with its labels, in pixels.
const BAR_WIDTH: u32 = 160;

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
    /// A point marked on the map (a ring and its label), e.g. the nominal
    /// design, in the axes' units.
    pub marker: Option<(f64, f64, String)>,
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
            marker: None,
        }
    }

    /// The same map with the point (`x`, `y`) marked and labelled.
    #[must_use]
    pub fn with_marker(mut self, x: f64, y: f64, label: impl Into<String>) -> Self {
        self.marker = Some((x, y, label.into()));
        self
    }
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

    /// The map itself on `area`: axes with tick and axis labels, and one
    /// cell per value, coloured by where its shown value lies in `z_range`.
    fn draw_map<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        z_range: (f64, f64),
    ) -> Result<(), PlotError> {
        let colour_of = |v: f64| {
            let t = (self.shown(v) - z_range.0) / (z_range.1 - z_range.0);
            rgb(viridis(t))
        };
        let xe = cell_edges(&self.x);
        let ye = cell_edges(&self.y);
        let mut chart = ChartBuilder::on(area)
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
        if let Some((x, y, label)) = &self.marker {
            // A white ring with a black edge shows on every viridis colour;
            // the label on a white patch beside it (pixel offsets).
            let w = 8 * label.chars().count() as i32 + 8;
            let mark = EmptyElement::at((*x, *y))
                + Circle::new((0, 0), 9, WHITE.stroke_width(4))
                + Circle::new((0, 0), 11, BLACK.stroke_width(1))
                + Rectangle::new([(14, -11), (14 + w, 11)], WHITE.mix(0.85).filled())
                + Text::new(label.clone(), (18, -8), (FONT, LEGEND_SIZE).into_font().color(&BLACK));
            chart.draw_series(std::iter::once(mark)).map_err(render_err)?;
        }
        Ok(())
    }

    /// The colour bar on `area` for shown values in `z_range`, its plotting
    /// area level with the map's: 128 bands of viridis in a thin frame, with
    /// tick labels and the `z` label.
    fn draw_colour_bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        z_range: (f64, f64),
    ) -> Result<(), PlotError> {
        let z_desc = if self.log_z {
            format!("log10({})", self.z_label)
        } else {
            self.z_label.clone()
        };
        let mut cbar = ChartBuilder::on(area)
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

impl Drawable for Heatmap {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn validate(&self) -> Result<(), PlotError> {
        let name = &self.title;
        if let Some((x, y, label)) = &self.marker
            && !(x.is_finite() && y.is_finite())
        {
            return Err(invalid(format!("heat map {name:?}: the marker {label:?} is at ({x}, {y}) (must be finite)")));
        }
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
        let body = titled_page(root, &self.title)?;
        let z_range = self.z_range();
        let (w, _) = body.dim_in_pixel();
        let (main, bar) = body.split_horizontally(w.saturating_sub(BAR_WIDTH) as i32);
        self.draw_map(&main, z_range)?;
        self.draw_colour_bar(&bar, z_range)
    }
}
