//! Tests of `lagrangen_plot`: the SVG is well-formed XML with the
//! texts and one line per series, the PNG decodes to the right size and is
//! not blank, and bad data is an error rather than a panic.

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

use lagrangen_plot::{
    Figure, Heatmap, LineStyle, Panel, PlotError, Series, render_heatmap_png, render_heatmap_svg,
    render_png, render_svg, series_colour, viridis, write_heatmap_svg_and_png, write_svg_and_png,
};

const N: usize = 5000;

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}

/// A figure like the paper's: two stacked panels, thousands of points, a
/// dashed reference and a constant line.
fn example_figure() -> Figure {
    let t = linspace(0.0, 10.0, N);
    let theta: Vec<f64> = t
        .iter()
        .map(|&t| 1.0 - (-0.6 * t).exp() * (3.0 * t).cos())
        .collect();
    let open_loop: Vec<f64> = t.iter().map(|&t| 1.0 - (-0.1 * t).exp()).collect();
    let omega: Vec<f64> = t
        .iter()
        .map(|&t| 20.0 + 4.0 * (2.0 * t).sin() / (1.0 + t))
        .collect();
    Figure::new(
        "Slider-crank under LQR control",
        vec![
            Panel::new("Crank angle", "time t [s]", "crank angle θ [rad]")
                .with(Series::new("LQR", t.clone(), theta))
                .with(Series::new("open loop", t.clone(), open_loop))
                .with(Series::new("reference", vec![0.0, 10.0], vec![1.0, 1.0]).dashed()),
            Panel::new("Crank speed", "time t [s]", "crank speed ω [rad/s]")
                .with(Series::new("ω (LQR)", t.clone(), omega))
                .with(Series::new("set-point", vec![0.0, 10.0], vec![20.0, 20.0]).dashed()),
        ],
    )
}

fn example_heatmap() -> Heatmap {
    let l2 = linspace(0.2, 0.6, 21);
    let m3 = linspace(0.5, 3.0, 26);
    let z = l2
        .iter()
        .map(|&l| m3.iter().map(|&m| 1e-3 * (1.0 + 4.0 * l * l * m)).collect())
        .collect();
    Heatmap::new(
        "Steady error over the (l2, m3) sweep",
        "link length l2 [m]",
        "slider mass m3 [kg]",
        "steady error [rad]",
        l2,
        m3,
        z,
    )
}

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plot-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Texts of all `<text>` elements, trimmed.
fn svg_texts(doc: &roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_owned())
        .collect()
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

/// `(points, stroke)` of every `<polyline>` element.
fn polylines(doc: &roxmltree::Document) -> Vec<(usize, String)> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path"))
        .map(|n| {
            let pts = n
                .attribute("points")
                .map(|p| p.split_whitespace().count())
                .unwrap_or(0);
            (pts, n.attribute("stroke").unwrap_or("").to_uppercase())
        })
        .collect()
}

/// Decodes a PNG: `(width, height, RGB(A) pixels as (r, g, b))`.
fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<(u8, u8, u8)>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let px = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| (c[0], c[1], c[2]))
        .collect();
    (info.width, info.height, px)
}

#[test]
fn svg_is_xml_with_texts_and_one_line_per_series() {
    let fig = example_figure();
    let svg = render_svg(&fig).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("SVG parses as XML");
    let root = doc.root_element();
    assert!(root.has_tag_name("svg"));
    assert_eq!(root.attribute("width"), Some("1000"));
    assert_eq!(
        root.attribute("height"),
        Some(fig.height.to_string().as_str())
    );

    let texts = svg_texts(&doc);
    for want in [
        "Slider-crank under LQR control",
        "Crank angle",
        "Crank speed",
        "time t [s]",
        "crank angle θ [rad]",
        "crank speed ω [rad/s]",
        "LQR",
        "open loop",
        "reference",
        "ω (LQR)",
        "set-point",
    ] {
        assert!(
            texts.iter().any(|t| t == want),
            "no <text> {want:?} in the SVG; texts: {texts:?}"
        );
    }
    // Tick labels are numbers, not run-away float round-off.
    assert!(texts.iter().any(|t| t == "0.5" || t == "0.50"), "{texts:?}");
    assert!(
        !texts
            .iter()
            .any(|t| t.len() > 12 && t.parse::<f64>().is_ok()),
        "{texts:?}"
    );

    // Each solid series is one polyline through all its points, in its
    // colour; count (colour, points) pairs over the whole figure. A dashed
    // series is many short dashes (plus its legend sample).
    let lines = polylines(&doc);
    let mut want: HashMap<(String, usize), usize> = HashMap::new();
    for panel in &fig.panels {
        for (i, s) in panel.series.iter().enumerate() {
            let stroke = hex(series_colour(i));
            match s.style {
                LineStyle::Solid => *want.entry((stroke, s.x.len())).or_default() += 1,
                LineStyle::Markers => unreachable!("no markers in this figure"),
                LineStyle::Dashed => {
                    let dashes = lines.iter().filter(|(_, c)| *c == stroke).count();
                    assert!(
                        dashes >= 5,
                        "series {:?}: {dashes} {stroke} polylines",
                        s.label
                    );
                }
            }
        }
    }
    assert_eq!(want.values().sum::<usize>(), 3, "{want:?}");
    for ((stroke, n), count) in &want {
        let got = lines.iter().filter(|(m, c)| c == stroke && m == n).count();
        assert_eq!(got, *count, "{stroke} polylines of {n} points");
    }
}

#[test]
fn png_decodes_with_right_size_and_is_not_blank() {
    let fig = example_figure().with_size(900, 700);
    let (w, h, px) = decode_png(&render_png(&fig).unwrap());
    assert_eq!((w, h), (900, 700));
    assert_eq!(px.len(), 900 * 700);
    let distinct: HashSet<_> = px.iter().copied().collect();
    assert!(
        distinct.len() > 20,
        "only {} distinct colours",
        distinct.len()
    );
    // Mostly white background, but plenty of ink.
    let white = px.iter().filter(|&&p| p == (255, 255, 255)).count();
    assert!(
        white > px.len() / 2 && white < px.len() * 99 / 100,
        "{white} white pixels"
    );
    // The first three series colours are drawn as such.
    for i in 0..3 {
        let c = series_colour(i);
        let n = px.iter().filter(|&&p| p == c).count();
        assert!(n > 200, "series colour {i} {c:?} on only {n} pixels");
    }
    // Dark anti-aliased text pixels are there (the title, labels, ticks).
    let dark = px
        .iter()
        .filter(|p| p.0 < 80 && p.1 < 80 && p.2 < 80)
        .count();
    assert!(dark > 2000, "only {dark} dark (text/axis) pixels");
}

#[test]
fn grid_layout_renders() {
    let fig = example_figure().with_columns(2).with_size(1400, 500);
    let svg = render_svg(&fig).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
    let (w, h, _) = decode_png(&render_png(&fig).unwrap());
    assert_eq!((w, h), (1400, 500));
}

#[test]
fn writes_files_and_example_for_inspection() {
    let dir = out_dir();
    let (svg, png) = (dir.join("example.svg"), dir.join("example.png"));
    let _ = std::fs::remove_file(&svg);
    let _ = std::fs::remove_file(&png);
    write_svg_and_png(&example_figure(), &svg, &png).unwrap();
    roxmltree::Document::parse(&std::fs::read_to_string(&svg).unwrap()).unwrap();
    let (w, h, _) = decode_png(&std::fs::read(&png).unwrap());
    assert_eq!((w, h), (1000, example_figure().height));

    let (hsvg, hpng) = (dir.join("heatmap.svg"), dir.join("heatmap.png"));
    write_heatmap_svg_and_png(&example_heatmap(), &hsvg, &hpng).unwrap();
    let mut log = example_heatmap();
    log.log_z = true;
    write_heatmap_svg_and_png(
        &log,
        &dir.join("heatmap-log.svg"),
        &dir.join("heatmap-log.png"),
    )
    .unwrap();
    eprintln!("example plots in {}", dir.display());
}

#[test]
fn nested_output_folders_are_created() {
    let dir = out_dir().join("nested").join("deeper");
    let _ = std::fs::remove_dir_all(out_dir().join("nested"));
    write_svg_and_png(&example_figure(), &dir.join("a.svg"), &dir.join("a.png")).unwrap();
    assert!(dir.join("a.svg").is_file() && dir.join("a.png").is_file());
}

fn assert_invalid(r: Result<impl std::fmt::Debug, PlotError>, needle: &str) {
    match r {
        Err(PlotError::InvalidData(msg)) => {
            assert!(msg.contains(needle), "message {msg:?} lacks {needle:?}")
        }
        other => panic!("wanted InvalidData containing {needle:?}, got {other:?}"),
    }
}

#[test]
fn nan_and_infinite_data_are_errors() {
    let mut fig = example_figure();
    fig.panels[1].series[0].y[17] = f64::NAN;
    assert_invalid(render_svg(&fig), "y[17] is NaN");
    assert_invalid(render_png(&fig), "y[17] is NaN");

    let mut fig = example_figure();
    fig.panels[0].series[1].x[3] = f64::INFINITY;
    assert_invalid(render_svg(&fig), "x[3] is inf");

    // Nothing is written for bad data.
    let dir = out_dir();
    let (svg, png) = (dir.join("never.svg"), dir.join("never.png"));
    let _ = std::fs::remove_file(&svg);
    let _ = std::fs::remove_file(&png);
    assert_invalid(write_svg_and_png(&fig, &svg, &png), "inf");
    assert!(!svg.exists() && !png.exists());

    let mut map = example_heatmap();
    map.z[2][5] = f64::NAN;
    assert_invalid(render_heatmap_svg(&map), "z[2][5] is NaN");
    assert_invalid(render_heatmap_png(&map), "z[2][5] is NaN");
}

#[test]
fn malformed_figures_are_errors() {
    let mut fig = example_figure();
    fig.panels[0].series[0].y.pop();
    assert_invalid(render_svg(&fig), "5000 x values but 4999 y values");

    let mut fig = example_figure();
    fig.panels[0].series[0] = Series::new("one", vec![1.0], vec![2.0]);
    assert_invalid(render_svg(&fig), "at least 2");

    let fig = Figure::new("empty", vec![]);
    assert_invalid(render_svg(&fig), "no panels");

    let fig = Figure::new("p", vec![Panel::new("bare", "x [m]", "y [m]")]);
    assert_invalid(render_svg(&fig), "no series");

    let fig = example_figure().with_columns(0);
    assert_invalid(render_svg(&fig), "0 columns");

    let fig = example_figure().with_size(0, 400);
    assert_invalid(render_png(&fig), "too small");

    let mut map = example_heatmap();
    map.z.pop();
    assert_invalid(render_heatmap_svg(&map), "rows");
    let mut map = example_heatmap();
    map.z[0].pop();
    assert_invalid(render_heatmap_svg(&map), "z[0] has");
    let mut map = example_heatmap();
    map.x.swap(0, 1);
    assert_invalid(render_heatmap_svg(&map), "strictly increasing");
    let mut map = example_heatmap();
    map.log_z = true;
    map.z[1][1] = 0.0;
    assert_invalid(render_heatmap_svg(&map), "z > 0");

    // Finite data whose range overflows f64.
    let mut fig = example_figure();
    fig.panels[0].series[0].y[0] = -1e308;
    fig.panels[0].series[0].y[1] = 1e308;
    assert_invalid(render_png(&fig), "more than f64");
    let mut map = example_heatmap();
    map.x = vec![-1e308, 1e308];
    map.z.truncate(2);
    assert_invalid(render_heatmap_svg(&map), "more than f64");
}

#[test]
fn constant_data_gets_a_range_not_an_error() {
    let t = linspace(0.0, 1.0, 50);
    for value in [0.0, 3.5, -2e-7] {
        let fig = Figure::new(
            "constant",
            vec![Panel::new("flat", "time t [s]", "y [m]").with(Series::new(
                "flat",
                t.clone(),
                vec![value; 50],
            ))],
        );
        let svg = render_svg(&fig).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
        render_png(&fig).unwrap();
    }
    // Constant x (a vertical line) too.
    let fig = Figure::new(
        "vertical",
        vec![Panel::new("v", "x [m]", "y [m]").with(Series::new(
            "v",
            vec![2.0; 3],
            vec![0.0, 1.0, 2.0],
        ))],
    );
    render_svg(&fig).unwrap();
    // And a constant heat map.
    let mut map = example_heatmap();
    for row in &mut map.z {
        row.fill(0.25);
    }
    render_heatmap_png(&map).unwrap();
}

#[test]
fn heatmap_svg_has_cells_colour_bar_and_labels() {
    let map = example_heatmap();
    let svg = render_heatmap_svg(&map).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("SVG parses as XML");
    let texts = svg_texts(&doc);
    for want in [
        "Steady error over the (l2, m3) sweep",
        "link length l2 [m]",
        "slider mass m3 [kg]",
        "steady error [rad]",
    ] {
        assert!(texts.iter().any(|t| t == want), "no {want:?} in {texts:?}");
    }
    let filled_rects = doc
        .descendants()
        .filter(|n| n.has_tag_name("rect") && n.attribute("fill").is_some_and(|f| f != "none"))
        .count();
    // 21 × 26 cells, 128 colour-bar steps, the background.
    assert!(filled_rects >= 21 * 26 + 128, "{filled_rects} filled rects");
    // The lowest and highest cells carry the ends of the colour map.
    let fills: HashSet<String> = doc
        .descendants()
        .filter_map(|n| n.attribute("fill"))
        .map(str::to_uppercase)
        .collect();
    assert!(fills.contains(&hex(viridis(0.0))) && fills.contains(&hex(viridis(1.0))));

    let (w, h, px) = decode_png(&render_heatmap_png(&map).unwrap());
    assert_eq!((w, h), (map.width, map.height));
    let distinct: HashSet<_> = px.iter().copied().collect();
    assert!(
        distinct.len() > 100,
        "only {} distinct colours",
        distinct.len()
    );
}

#[test]
fn rendering_from_many_threads_is_fine() {
    // The font is registered once, on first use, from whichever thread.
    let handles: Vec<_> = (0..4)
        .map(|_| std::thread::spawn(|| render_png(&example_figure()).map(|b| b.len())))
        .collect();
    for h in handles {
        assert!(h.join().unwrap().unwrap() > 1000);
    }
}

#[test]
fn viridis_ends_and_clamps() {
    assert_eq!(viridis(0.0), (0x44, 0x01, 0x54));
    assert_eq!(viridis(1.0), (0xFD, 0xE7, 0x25));
    assert_eq!(viridis(-3.0), viridis(0.0));
    assert_eq!(viridis(7.0), viridis(1.0));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
}
