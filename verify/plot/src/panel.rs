//! Drawing one panel of a line figure: its axis ranges, its axes (caption,
//! tick labels, axis labels, grid), its curves with their legend samples, and
//! its legend. Ranges are in the data's units; sizes in pixels.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::axis::{axis_range, min_max, tick_formatter};
use crate::error::{PlotError, render_err};
use crate::figure::{LineStyle, Panel};
use crate::font::FONT;
use crate::legend::legend_position;
use crate::style::{
    AXIS_DESC_SIZE, LEGEND_SIZE, LINE_WIDTH, PANEL_TITLE_SIZE, TICK_LABEL_SIZE, rgb, series_colour,
};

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
