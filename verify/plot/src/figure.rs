//! Line figures: [`Figure`], [`Panel`] and [`Series`] with their builders,
//! the checks of their data, and the layout of the panels in a grid. Sizes
//! are in pixels; data values are in the caller's units.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{PlotError, invalid};
use crate::panel::{draw_panel, panel_ranges};
use crate::render::{Drawable, titled_page};

/// How a series' line is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineStyle {
    /// A continuous line.
    #[default]
    Solid,
    /// A dashed line (dashes of 8 px, gaps of 5 px), e.g. for references.
    Dashed,
    /// No line: a cross (×, 4 px arms) at each point, e.g. poles in the
    /// complex plane.
    Markers,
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

    /// The same series, as a cross at each point and no line.
    pub fn markers(mut self) -> Self {
        self.style = LineStyle::Markers;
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
        let body = titled_page(root, &self.title)?;
        let columns = self.columns.min(self.panels.len());
        let rows = self.panels.len().div_ceil(columns);
        let cells = body.split_evenly((rows, columns));
        for (panel, cell) in self.panels.iter().zip(&cells) {
            draw_panel(panel, cell)?;
        }
        Ok(())
    }
}
