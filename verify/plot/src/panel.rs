//! Drawing one panel of a line figure: its axis ranges, its axes (caption,
//! tick labels, axis labels, grid) and its curves, each with its legend
//! sample. Ranges are in the data's units; sizes in pixels.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::axis::{axis_range, min_max, tick_formatter};
use crate::error::{PlotError, render_err};
use crate::figure::{LineStyle, Panel, Series};
use crate::font::FONT;
use crate::legend::draw_legend;
use crate::style::{
    AXIS_DESC_SIZE, LINE_WIDTH, PANEL_TITLE_SIZE, TICK_LABEL_SIZE, rgb, series_colour,
};

/// A panel's chart: the plotting area with `x` and `y` in data units.
pub(crate) type PanelChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The axis ranges of a panel: `x` tight, `y` padded by 5 %.
pub(crate) fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (x_lo, x_hi) = min_max(panel.series.iter().flat_map(|s| s.x.iter().copied()));
    let (y_lo, y_hi) = min_max(panel.series.iter().flat_map(|s| s.y.iter().copied()));
    (axis_range(x_lo, x_hi, 0.0), axis_range(y_lo, y_hi, 0.05))
}

/// Draws `panel` into `area`: axes, curves, then the legend.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), PlotError> {
    let (x_range, y_range) = panel_ranges(panel);
    let mut chart = draw_axes(panel, area, x_range, y_range)?;
    draw_curves(&mut chart, &panel.series)?;
    draw_legend(&mut chart, &panel.series, x_range, y_range)
}

/// The chart of `panel` on `area` for the given ranges, with its caption,
/// tick labels, axis labels and grid drawn.
fn draw_axes<'a, DB: DrawingBackend>(
    panel: &Panel,
    area: &'a DrawingArea<DB, Shift>,
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Result<PanelChart<'a, DB>, PlotError> {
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
    Ok(chart)
}

/// Draws each series in its palette colour, solid or dashed (8 px dashes,
/// 5 px gaps), and gives every labelled one its legend entry.
fn draw_curves<'a, DB: DrawingBackend + 'a>(
    chart: &mut PanelChart<'a, DB>,
    series: &[Series],
) -> Result<(), PlotError> {
    for (i, series) in series.iter().enumerate() {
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
    Ok(())
}
