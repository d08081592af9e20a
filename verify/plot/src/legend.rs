//! The legend of a line panel: the size of its box in pixels, where it goes
//! (the corner or edge middle where it covers the fewest curves), and its
//! drawing.

use plotters::prelude::*;

use crate::error::{PlotError, render_err};
use crate::figure::Series;
use crate::font::FONT;
use crate::panel::PanelChart;
use crate::style::LEGEND_SIZE;

/// Inner margin of the legend box (around the samples and labels), in pixels.
const LEGEND_MARGIN: u32 = 8;
/// Width of the line sample in front of each label, in pixels.
const LEGEND_SAMPLE: u32 = 34;

/// Draws the legend of the labelled `series` (none if no series has a
/// label) where it covers the least of the curves; `x` and `y` are the
/// chart's ranges in data units.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut PanelChart<'a, DB>,
    series: &[Series],
    x: (f64, f64),
    y: (f64, f64),
) -> Result<(), PlotError> {
    if series.iter().all(|s| s.label.is_empty()) {
        return Ok(());
    }
    let box_frac = legend_box_fraction(chart.plotting_area(), series)?;
    chart
        .configure_series_labels()
        .position(legend_position(series, x, y, box_frac))
        .margin(LEGEND_MARGIN)
        .legend_area_size(LEGEND_SAMPLE)
        .label_font((FONT, LEGEND_SIZE))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.35))
        .draw()
        .map_err(render_err)
}

/// The legend box's width and height as fractions of the plotting area
/// `plot`: its size as plotters lays it out (label text, sample area,
/// inner margins), plus its offset from the frame.
fn legend_box_fraction<DB: DrawingBackend, CT: CoordTranslate>(
    plot: &DrawingArea<DB, CT>,
    series: &[Series],
) -> Result<(f64, f64), PlotError> {
    let (w, h) = legend_box_px(plot, series)?;
    let (pw, ph) = plot.dim_in_pixel();
    Ok((w / f64::from(pw.max(1)), h / f64::from(ph.max(1))))
}

/// The legend box's width and height in pixels (text measured on `area`).
fn legend_box_px<DB: DrawingBackend, CT: CoordTranslate>(area: &DrawingArea<DB, CT>, series: &[Series]) -> Result<(f64, f64), PlotError> {
    let font = (FONT, LEGEND_SIZE).into_font();
    let (mut text_w, mut text_h) = (0u32, 0u32);
    for s in series.iter().filter(|s| !s.label.is_empty()) {
        let (w, h) = area.estimate_text_size(&s.label, &font.clone().into()).map_err(render_err)?;
        text_w = text_w.max(w);
        text_h += h + h / 4;
    }
    Ok((f64::from(text_w + LEGEND_SAMPLE + 2 * LEGEND_MARGIN + 15), f64::from(text_h + 2 * LEGEND_MARGIN + 15)))
}

/// The y range of a panel, raised at the top when the legend would cover
/// data wherever it goes: then the data keep to the lower part of the
/// plot and the legend gets the band above them. `plot_px` is the plotting
/// area's size in pixels (estimated before the axes are drawn).
pub(crate) fn y_range_with_room<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    series: &[Series],
    x: (f64, f64),
    y: (f64, f64),
    plot_px: (f64, f64),
) -> Result<(f64, f64), PlotError> {
    if series.iter().all(|s| s.label.is_empty()) {
        return Ok(y);
    }
    let (w, h) = legend_box_px(area, series)?;
    let frac = ((w / plot_px.0.max(1.0)).min(1.0), (h / plot_px.1.max(1.0)).min(0.6));
    let (_, covered) = legend_place(series, x, y, frac);
    if covered == 0 {
        return Ok(y);
    }
    // The data in the lower 1 − h of the plot, with a small gap.
    Ok((y.0, y.0 + (y.1 - y.0) / (1.0 - frac.1 - 0.02)))
}

/// Where the legend of a panel covers the least data.
///
/// The panel's curves are traced onto a 100 × 100 occupancy grid of the plot
/// area; each candidate legend position is scored by the occupied cells under
/// a box of the legend's estimated size (`box_frac`, as fractions of the plot
/// area). Ties go to the earlier position in the list (upper right first).
fn legend_position(series: &[Series], x: (f64, f64), y: (f64, f64), box_frac: (f64, f64)) -> SeriesLabelPosition {
    legend_place(series, x, y, box_frac).0
}

/// The best place of the legend and the number of occupied grid cells it
/// covers there.
fn legend_place(
    series: &[Series],
    x: (f64, f64),
    y: (f64, f64),
    box_frac: (f64, f64),
) -> (SeriesLabelPosition, usize) {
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
    (best.1, best.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curve that crosses every candidate place gets room above it; one
    /// that leaves the upper right empty does not.
    #[test]
    fn the_legend_gets_room_only_when_every_place_covers_data() {
        crate::font::ensure_font().unwrap();
        let mut svg = String::new();
        let area = SVGBackend::with_string(&mut svg, (800, 400)).into_drawing_area();
        let x: Vec<f64> = (0..=400).map(|k| f64::from(k) / 400.0).collect();
        // A fast oscillation over the full height covers every place.
        let busy = Series::new("a long legend label", x.clone(), x.iter().map(|t| (200.0 * t).sin()).collect());
        let y = (-1.0, 1.0);
        let raised = y_range_with_room(&area, &[busy], (0.0, 1.0), y, (700.0, 300.0)).unwrap();
        assert!(raised.1 > 1.2 && raised.0 == -1.0, "{raised:?}");
        // A line along the bottom leaves the upper corners free.
        let low = Series::new("a long legend label", x.clone(), x.iter().map(|_| -0.95).collect());
        assert_eq!(y_range_with_room(&area, &[low], (0.0, 1.0), y, (700.0, 300.0)).unwrap(), y);
    }
}
