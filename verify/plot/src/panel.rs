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
use crate::legend::{draw_legend, y_range_with_room};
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
    // The plotting area: the panel less the margins (12 px), the tick and
    // axis label areas (85 px left, 50 px below) and the caption.
    let (w, h) = area.dim_in_pixel();
    let caption = if panel.title.is_empty() { 0.0 } else { 1.6 * PANEL_TITLE_SIZE };
    let plot_px = (f64::from(w) - 85.0 - 24.0, f64::from(h) - 50.0 - 24.0 - caption);
    let y_range = y_range_with_room(area, &panel.series, x_range, y_range, plot_px)?;
    let mut chart = draw_axes(panel, area, x_range, y_range)?;
    draw_curves(&mut chart, &panel.series, y_range)?;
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

/// Whether `b` is drawn on top of `a`: the same abscissae and ordinates
/// within `tol` everywhere (data units).
fn coincides(a: &Series, b: &Series, tol: f64) -> bool {
    a.x.len() == b.x.len() && a.x == b.x && a.y.iter().zip(&b.y).all(|(p, q)| (p - q).abs() <= tol)
}

/// The style each series is drawn in: its own, except that a solid series
/// that coincides with an earlier one (within 0.5 % of the panel's y range)
/// is dashed, so that both show, the dashed one over the solid one.
pub(crate) fn drawn_styles(series: &[Series], y: (f64, f64)) -> Vec<LineStyle> {
    let tol = 0.005 * (y.1 - y.0).abs();
    (0..series.len())
        .map(|j| {
            let s = &series[j];
            if s.style == LineStyle::Solid && series[..j].iter().any(|a| coincides(a, s, tol)) { LineStyle::Dashed } else { s.style }
        })
        .collect()
}

/// Draws each series in its palette colour, solid, dashed (8 px dashes,
/// 5 px gaps; see [`drawn_styles`]) or as crosses, and gives every
/// labelled one its legend entry.
fn draw_curves<'a, DB: DrawingBackend + 'a>(
    chart: &mut PanelChart<'a, DB>,
    series: &[Series],
    y: (f64, f64),
) -> Result<(), PlotError> {
    let styles = drawn_styles(series, y);
    for (i, series) in series.iter().enumerate() {
        let colour = rgb(series_colour(i));
        let stroke = colour.stroke_width(LINE_WIDTH);
        let points = series.x.iter().copied().zip(series.y.iter().copied());
        let style = styles[i];
        let anno = match style {
            LineStyle::Solid => chart
                .draw_series(LineSeries::new(points, stroke))
                .map_err(render_err)?,
            LineStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(points, 8, 5, stroke))
                .map_err(render_err)?,
            LineStyle::Markers => chart
                .draw_series(points.map(|p| Cross::new(p, 4, stroke)))
                .map_err(render_err)?,
        };
        if !series.label.is_empty() && series.style == LineStyle::Markers {
            anno.label(series.label.as_str()).legend(move |(x, y)| Cross::new((x + 13, y), 4, stroke));
        } else if !series.label.is_empty() {
            // The legend sample: three segments, touching for a solid line
            // and with gaps for a dashed one.
            let segs: [(i32, i32); 3] = match style {
                LineStyle::Solid => [(0, 9), (9, 18), (18, 26)],
                LineStyle::Dashed | LineStyle::Markers => [(0, 7), (10, 17), (20, 26)],
            };
            anno.label(series.label.as_str()).legend(move |(x, y)| {
                let seg = |(a, b): (i32, i32)| PathElement::new(vec![(a, 0), (b, 0)], stroke);
                EmptyElement::at((x, y)) + seg(segs[0]) + seg(segs[1]) + seg(segs[2])
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_curve_on_top_of_another_is_dashed_and_a_distinct_one_is_not() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let a = Series::new("a", x.clone(), x.iter().map(|v| v.sin()).collect());
        let same = Series::new("b", x.clone(), x.iter().map(|v| v.sin() + 1e-4).collect());
        let apart = Series::new("c", x.clone(), x.iter().map(|v| v.sin() + 0.5).collect());
        let styles = drawn_styles(&[a, same, apart], (-1.0, 1.5));
        assert_eq!(styles, [LineStyle::Solid, LineStyle::Dashed, LineStyle::Solid]);
    }
}
