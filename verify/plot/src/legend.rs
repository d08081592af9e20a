//! Where the legend of a line panel goes: the corner or edge middle where
//! its box covers the fewest curves.

use plotters::prelude::*;

use crate::figure::Series;

/// Where the legend of a panel covers the least data.
///
/// The panel's curves are traced onto a 100 × 100 occupancy grid of the plot
/// area; each candidate legend position is scored by the occupied cells under
/// a box of the legend's estimated size (`box_frac`, as fractions of the plot
/// area). Ties go to the earlier position in the list (upper right first).
pub(crate) fn legend_position(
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
