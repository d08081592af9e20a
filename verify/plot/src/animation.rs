//! A mechanism in motion: its drawing (points, segments and polylines, in m
//! in the model's plane) at a sequence of times, as an animated SVG and as
//! a PNG strip of frames for print.
//!
//! The SVG is a flip-book: one `<g>` per frame, all hidden but the one whose
//! time slot it is, switched by one CSS `@keyframes` rule (`visibility`,
//! `step-end`) with a delay per frame. No script, no network: it plays in
//! any browser, standalone or inlined into HTML. It pauses while the
//! pointer is over it; [`animation_html`] adds a pause checkbox (`:checked`
//! sets `animation-play-state: paused`). Every frame's delay is
//! `k·Δt − var(--<id>-t, 0s)`, so a stylesheet that sets `--<id>-t: 2s` and
//! pauses the animation shows the frame of playback time 2 s (the tests
//! render two times this way in headless Chromium).
//!
//! The view keeps the aspect ratio (1 m across is 1 m up) and holds every
//! frame: the bounding box of all points, with a margin. The SVG's points
//! are in m, under a transform to pixels (strokes keep their pixel width).

use std::fmt::Write as _;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{PlotError, invalid, render_err};
use crate::font::FONT;
use crate::render::{Drawable, titled_page};
use crate::style::{PALETTE, series_colour};
use lagrangen_runtime::ShapeKind;

/// One primitive of the drawing: its kind, label, and how many consecutive
/// points of each frame it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Stroke {
    /// A dot, a segment or a polyline.
    pub kind: ShapeKind,
    /// Shown in the legend (a stroke without a label has no entry).
    pub label: String,
    pub points: usize,
}

/// A drawing at a sequence of times.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// The title above the drawing (may be empty).
    pub title: String,
    pub strokes: Vec<Stroke>,
    /// The simulated time of each frame, s (shown on the frame).
    pub times: Vec<f64>,
    /// Each frame's points, `[x, y]` in m: the strokes' points in turn.
    pub frames: Vec<Vec<[f64; 2]>>,
    /// How long one pass through the frames plays, s.
    pub seconds: f64,
}

/// The most frames an animation may have (each is an SVG group).
pub const MAX_FRAMES: usize = 2_000;
/// The SVG's width, px.
const WIDTH: f64 = 640.0;
/// Pixels around the drawing, and the heights of the title and legend rows.
const MARGIN: f64 = 16.0;
const TITLE_H: f64 = 26.0;
const LEGEND_H: f64 = 24.0;
/// Line width and dot radius, px.
const STROKE_PX: f64 = 3.0;
const DOT_PX: f64 = 5.0;

impl Animation {
    /// Checks the data: at least one frame and one stroke, matching
    /// lengths, kinds with their number of points, finite values.
    pub fn validate(&self) -> Result<(), PlotError> {
        let n: usize = self.strokes.iter().map(|s| s.points).sum();
        if self.strokes.is_empty() || n == 0 {
            return Err(invalid("the animation has nothing to draw (no strokes)"));
        }
        for (i, s) in self.strokes.iter().enumerate() {
            if !s.kind.takes(s.points) {
                return Err(invalid(format!("stroke {i} (a {}) has {} points", s.kind.name(), s.points)));
            }
        }
        if self.frames.is_empty() || self.frames.len() > MAX_FRAMES {
            return Err(invalid(format!("the animation has {} frames (1 to {MAX_FRAMES})", self.frames.len())));
        }
        if self.times.len() != self.frames.len() {
            return Err(invalid(format!("{} times for {} frames", self.times.len(), self.frames.len())));
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0) {
            return Err(invalid(format!("the playing time {} s is not positive", self.seconds)));
        }
        for (k, f) in self.frames.iter().enumerate() {
            if f.len() != n {
                return Err(invalid(format!("frame {k} has {} points, the strokes take {n}", f.len())));
            }
            if let Some(j) = f.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
                return Err(invalid(format!("frame {k}, point {j} is not finite: {:?}", f[j])));
            }
            if !self.times[k].is_finite() {
                return Err(invalid(format!("the time of frame {k} is not finite")));
            }
        }
        Ok(())
    }
}

/// World (m) to pixels: equal scales, y up.
#[derive(Clone, Copy)]
struct View {
    x0: f64,
    y1: f64,
    scale: f64,
    /// Pixel offsets of the drawing area.
    left: f64,
    top: f64,
    /// The drawing area's size, px.
    w: f64,
    h: f64,
}

impl View {
    /// The view of every frame of `a` in a drawing `width` px wide, at most
    /// `max_h` px high.
    fn of(a: &Animation, width: f64, max_h: f64, left: f64, top: f64) -> View {
        let pts = a.frames.iter().flatten();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in pts {
            (x0, x1, y0, y1) = (x0.min(p[0]), x1.max(p[0]), y0.min(p[1]), y1.max(p[1]));
        }
        // A margin of 5 % of the larger span (a drawing of one still point: 0.5 m).
        let span = (x1 - x0).max(y1 - y0);
        let pad = if span > 0.0 { 0.05 * span } else { 0.5 };
        let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
        let scale = (width / (x1 - x0)).min(max_h / (y1 - y0));
        let (w, h) = ((x1 - x0) * scale, (y1 - y0) * scale);
        View { x0, y1, scale, left: left + (width - w) / 2.0, top, w, h }
    }
    fn px(&self, p: [f64; 2]) -> (f64, f64) {
        (self.left + (p[0] - self.x0) * self.scale, self.top + (self.y1 - p[1]) * self.scale)
    }
}

/// `s` with `& < > " '` escaped for XML text and attributes.
fn xml(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// `id` if it is a CSS identifier of `[a-z0-9-]`, starting with a letter.
fn check_id(id: &str) -> Result<(), PlotError> {
    let ok = id.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && id.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if ok { Ok(()) } else { Err(invalid(format!("`{id}` is not an animation id ([a-z][a-z0-9-]*)"))) }
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The time of a frame as shown on it.
fn time_label(t: f64) -> String {
    format!("t = {t:.3} s")
}

/// The SVG elements of one frame's strokes, in a group whose transform
/// maps metres to pixels: the points are written in m (7 decimals), as
/// the model's drawing gives them, so that the file can be checked
/// against the kinematics.
fn frame_elements(a: &Animation, v: &View, pts: &[[f64; 2]], out: &mut String) {
    let (tx, ty) = v.px([0.0, 0.0]);
    let _ = write!(out, r#"<g transform="matrix({s:.6},0,0,{n:.6},{tx:.3},{ty:.3})">"#, s = v.scale, n = -v.scale);
    let mut at = 0;
    for (i, s) in a.strokes.iter().enumerate() {
        let colour = hex(series_colour(i));
        let p = &pts[at..at + s.points];
        at += s.points;
        match s.kind {
            ShapeKind::Point => {
                let _ = write!(out, r#"<circle cx="{:.7}" cy="{:.7}" r="{:.7}" fill="{colour}"/>"#, p[0][0], p[0][1], DOT_PX / v.scale);
            }
            ShapeKind::Segment | ShapeKind::Polyline => {
                let list: Vec<String> = p.iter().map(|q| format!("{:.7},{:.7}", q[0], q[1])).collect();
                let _ = write!(
                    out,
                    r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="{STROKE_PX}" vector-effect="non-scaling-stroke" stroke-linecap="round" stroke-linejoin="round"/>"#,
                    list.join(" ")
                );
            }
        }
    }
    out.push_str("</g>");
}

/// The `<svg>` element of the animation (no XML declaration), with its
/// CSS under the prefix `id`.
fn svg_element(a: &Animation, id: &str) -> Result<String, PlotError> {
    a.validate()?;
    check_id(id)?;
    let top = if a.title.is_empty() { MARGIN } else { MARGIN + TITLE_H };
    let v = View::of(a, WIDTH - 2.0 * MARGIN, 480.0, MARGIN, top);
    let height = (top + v.h + LEGEND_H + MARGIN).ceil();
    let n = a.frames.len();
    let dt = a.seconds / n as f64;
    let slot = 100.0 / n as f64;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" class="{id}" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" role="img" aria-label="{}">"#,
        xml(if a.title.is_empty() { "mechanism animation" } else { &a.title })
    );
    let _ = write!(
        s,
        "<style>@keyframes {id}-show {{ 0% {{ visibility: visible; }} {slot:.6}% {{ visibility: hidden; }} 100% {{ visibility: hidden; }} }} \
         .{id}-f {{ visibility: hidden; animation: {id}-show {:.6}s step-end infinite; }} \
         svg.{id}:hover .{id}-f {{ animation-play-state: paused; }}</style>",
        a.seconds
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    if !a.title.is_empty() {
        let _ = write!(s, r#"<text x="{}" y="{}" font-family="{FONT}" font-size="17" text-anchor="middle">{}</text>"#, WIDTH / 2.0, MARGIN + 17.0, xml(&a.title));
    }
    let _ = write!(s, r##"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="none" stroke="#dddddd"/>"##, v.left, v.top, v.w, v.h);
    for (k, (pts, t)) in a.frames.iter().zip(&a.times).enumerate() {
        let _ = write!(s, r#"<g class="{id}-f" style="animation-delay: calc({:.6}s - var(--{id}-t, 0s))">"#, k as f64 * dt);
        frame_elements(a, &v, pts, &mut s);
        let _ = write!(s, r#"<text x="{:.2}" y="{:.2}" font-family="{FONT}" font-size="13">{}</text></g>"#, v.left + 4.0, v.top + 15.0, time_label(*t));
    }
    legend(a, v.top + v.h + 17.0, &mut s);
    s.push_str("</svg>");
    Ok(s)
}

/// The legend row: each labelled stroke's mark and label, in its colour.
fn legend(a: &Animation, y: f64, s: &mut String) {
    let mut x = MARGIN;
    for (i, st) in a.strokes.iter().enumerate().filter(|(_, st)| !st.label.is_empty()) {
        let colour = hex(PALETTE[i % PALETTE.len()]);
        match st.kind {
            ShapeKind::Point => {
                let _ = write!(s, r#"<circle cx="{:.1}" cy="{:.1}" r="{DOT_PX}" fill="{colour}"/>"#, x + 9.0, y - 4.0);
            }
            _ => {
                let _ = write!(s, r#"<line x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{STROKE_PX}"/>"#, y - 4.0, x + 18.0, y - 4.0);
            }
        }
        let _ = write!(s, r#"<text x="{:.1}" y="{y:.1}" font-family="{FONT}" font-size="13">{}</text>"#, x + 24.0, xml(&st.label));
        x += 24.0 + 7.5 * st.label.chars().count() as f64 + 18.0;
    }
}

/// The animation as a standalone SVG document; it pauses while the
/// pointer is over it. `id` (`[a-z][a-z0-9-]*`) prefixes its CSS names.
pub fn animation_svg(a: &Animation, id: &str) -> Result<String, PlotError> {
    Ok(format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}\n", svg_element(a, id)?))
}

/// The animation as a block of HTML: a pause checkbox and the inline SVG,
/// self-contained (its CSS is prefixed by `id`, unique in the page).
pub fn animation_html(a: &Animation, id: &str) -> Result<String, PlotError> {
    let svg = svg_element(a, id)?;
    Ok(format!(
        "<div class=\"animation\"><style>#{id}-pause:checked ~ svg .{id}-f {{ animation-play-state: paused; }}</style>\
         <input type=\"checkbox\" id=\"{id}-pause\"/><label for=\"{id}-pause\"> pause</label><br/>{svg}</div>"
    ))
}

/// `count` frames of the animation, evenly spread from the first to the
/// last, side by side (three to a row), each with its time: for print.
struct Strip<'a> {
    a: &'a Animation,
    picks: Vec<usize>,
    cell: (u32, u32),
    cols: usize,
}

impl<'a> Strip<'a> {
    fn new(a: &'a Animation, count: usize) -> Strip<'a> {
        let n = a.frames.len();
        let count = count.clamp(1, n.max(1));
        let picks = (0..count).map(|i| if count == 1 { 0 } else { i * (n - 1) / (count - 1) }).collect();
        let cols = count.min(3);
        // The cell's height from the drawing's aspect ratio.
        let v = View::of(a, 300.0, 300.0, 0.0, 0.0);
        let cell = (320, (v.h + 50.0).ceil() as u32);
        Strip { a, picks, cell, cols }
    }
}

/// The height of the strip's legend row, px.
const STRIP_LEGEND_H: u32 = 30;

impl Drawable for Strip<'_> {
    fn size(&self) -> (u32, u32) {
        let rows = self.picks.len().div_ceil(self.cols);
        let title = if self.a.title.is_empty() { 0 } else { 40 };
        (self.cell.0 * self.cols as u32, self.cell.1 * rows as u32 + title + STRIP_LEGEND_H)
    }
    fn validate(&self) -> Result<(), PlotError> {
        self.a.validate()
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let page = titled_page(root, &self.a.title)?;
        let (_, h) = page.dim_in_pixel();
        let (frames, legend) = page.split_vertically(h.saturating_sub(STRIP_LEGEND_H));
        let rows = self.picks.len().div_ceil(self.cols);
        let cells = frames.split_evenly((rows, self.cols));
        let v = View::of(self.a, 300.0, f64::from(self.cell.1) - 50.0, 10.0, 28.0);
        let corner = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
        for (cell, &k) in cells.iter().zip(&self.picks) {
            cell.draw(&Text::new(time_label(self.a.times[k]), (12, 6), (FONT, 15))).map_err(render_err)?;
            let frame_box = [corner(v.left, v.top), corner(v.left + v.w, v.top + v.h)];
            cell.draw(&Rectangle::new(frame_box, RGBColor(0xdd, 0xdd, 0xdd).stroke_width(1))).map_err(render_err)?;
            let pts = &self.a.frames[k];
            let mut at = 0;
            for (i, s) in self.a.strokes.iter().enumerate() {
                let (r, g, b) = series_colour(i);
                let c = RGBColor(r, g, b);
                let p: Vec<(i32, i32)> = pts[at..at + s.points].iter().map(|&q| v.px(q)).map(|(x, y)| corner(x, y)).collect();
                at += s.points;
                match s.kind {
                    ShapeKind::Point => cell.draw(&Circle::new(p[0], DOT_PX as i32, c.filled())).map_err(render_err)?,
                    _ => cell.draw(&PathElement::new(p, c.stroke_width(STROKE_PX as u32))).map_err(render_err)?,
                }
            }
        }
        // The legend: each labelled stroke's mark and label.
        let mut x = 12i32;
        for (i, st) in self.a.strokes.iter().enumerate().filter(|(_, st)| !st.label.is_empty()) {
            let (r, g, b) = series_colour(i);
            let c = RGBColor(r, g, b);
            match st.kind {
                ShapeKind::Point => legend.draw(&Circle::new((x + 9, 12), DOT_PX as i32, c.filled())).map_err(render_err)?,
                _ => legend.draw(&PathElement::new(vec![(x, 12), (x + 18, 12)], c.stroke_width(STROKE_PX as u32))).map_err(render_err)?,
            }
            legend.draw(&Text::new(st.label.clone(), (x + 24, 4), (FONT, 14))).map_err(render_err)?;
            x += 24 + 8 * st.label.chars().count() as i32 + 18;
        }
        Ok(())
    }
}

/// `count` frames, evenly spread over the animation, as the bytes of a PNG
/// file (three frames to a row).
pub fn animation_strip_png(a: &Animation, count: usize) -> Result<Vec<u8>, PlotError> {
    crate::render::png_of(&Strip::new(a, count))
}

/// Writes the animated SVG to `svg_path` and a strip of `count` frames to
/// `png_path`; nothing is written if the data is invalid.
pub fn write_animation(a: &Animation, id: &str, svg_path: &Path, png_path: &Path, count: usize) -> Result<(), PlotError> {
    let svg = animation_svg(a, id)?;
    let png = animation_strip_png(a, count)?;
    crate::render::write_file(svg_path, svg.as_bytes())?;
    crate::render::write_file(png_path, &png)
}
