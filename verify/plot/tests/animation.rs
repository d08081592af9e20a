//! The mechanism in motion: the animated SVG of the generated slider-crank
//! along a hand-made trajectory (one crank turn in 2 s), checked
//! - in its numbers: every frame's crank pin is at l2·(cos θ, sin θ) and its
//!   piston at l2·cos θ + √(l3² − l2²·sin² θ), θ of the frame's time,
//!   written here by hand;
//! - in headless Chromium: paused at two playback times it shows two
//!   different pictures, and at each exactly the frame of that time (the
//!   same pixels as an SVG holding only that frame, shown statically);
//! - the PNG strip decodes, with the frames' colours in it;
//! - bad input is an error, not a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

use lagrangen_plot::{Animation, Stroke, animation_html, animation_strip_png, animation_svg, mechanism_animation};
use lagrangen_runtime::{Mechanism, ShapeKind};

const TURN_S: f64 = 2.0;
const FRAMES: usize = 40;

fn theta(t: f64) -> f64 {
    2.0 * std::f64::consts::PI * t / TURN_S
}

/// The slider-crank animated over one turn, 41 samples, 40 frames.
fn crank_animation() -> Animation {
    let m = lagrangen_generated::slider_crank::Model;
    let p = m.default_params();
    let t: Vec<f64> = (0..=FRAMES).map(|k| TURN_S * k as f64 / FRAMES as f64).collect();
    let x: Vec<Vec<f64>> = t.iter().map(|&t| vec![theta(t), 0.0]).collect();
    // One frame fewer than samples: the picks are spread, first and last kept.
    let mut a = mechanism_animation(&m, &p, &t[..FRAMES], &x[..FRAMES], "slider_crank", FRAMES).unwrap();
    a.seconds = TURN_S;
    a
}

fn numbers(s: &str) -> Vec<f64> {
    s.split([' ', ',']).filter(|w| !w.is_empty()).map(|w| w.parse().unwrap()).collect()
}

#[test]
fn every_frame_draws_the_crank_pin_and_the_piston_where_the_kinematics_put_them() {
    let a = crank_animation();
    let svg = animation_svg(&a, "anim").unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("the SVG parses");
    let frames: Vec<_> = doc.descendants().filter(|n| n.attribute("class") == Some("anim-f")).collect();
    assert_eq!(frames.len(), FRAMES);
    let (l2, l3) = (0.04, 0.2); // Table 1 of the paper
    for (k, f) in frames.iter().enumerate() {
        let t = TURN_S * k as f64 / FRAMES as f64;
        let th = theta(t);
        let lines: Vec<Vec<f64>> = f.descendants().filter(|n| n.has_tag_name("polyline")).map(|n| numbers(n.attribute("points").unwrap())).collect();
        let dots: Vec<[f64; 2]> = f
            .descendants()
            .filter(|n| n.has_tag_name("circle"))
            .map(|n| [n.attribute("cx").unwrap().parse().unwrap(), n.attribute("cy").unwrap().parse().unwrap()])
            .collect();
        assert_eq!((lines.len(), dots.len()), (3, 1), "frame {k}: axis, crank and rod, and the piston");
        let piston = l2 * th.cos() + (l3 * l3 - l2 * l2 * th.sin().powi(2)).sqrt();
        let near = |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 6e-8, "frame {k} (θ = {th}): {what} drawn at {a}, by hand {b}");
        // The crank: pivot, then the pin.
        near(lines[1][0], 0.0, "crank pivot x");
        near(lines[1][2], l2 * th.cos(), "crank pin x");
        near(lines[1][3], l2 * th.sin(), "crank pin y");
        // The rod: from the pin to the piston pin, on the axis.
        near(lines[2][2], piston, "rod end x");
        near(lines[2][3], 0.0, "rod end y");
        near(dots[0][0], piston, "piston x");
        // The time on the frame.
        let label = f.descendants().find(|n| n.has_tag_name("text")).unwrap().text().unwrap();
        assert_eq!(label, format!("t = {t:.3} s"));
    }
    // The same numbers in the HTML block, with its pause checkbox.
    let html = animation_html(&a, "anim").unwrap();
    assert!(html.contains(r#"<input type="checkbox" id="anim-pause"/>"#) && html.contains("animation-play-state: paused"));
    roxmltree::Document::parse(&html).expect("the block is well-formed XML, for polyglot XHTML reports");
    assert!(html.contains(&svg[svg.find("<svg").unwrap()..svg.len() - 1]), "the block inlines the same SVG");
    assert!(!svg.contains("<script"), "no script");
}

fn chromium() -> Option<PathBuf> {
    let fixed = Path::new("/usr/bin/chromium");
    fixed.is_file().then(|| fixed.to_path_buf())
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<[u8; 3]>) {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()].chunks(ch).map(|c| if ch >= 3 { [c[0], c[1], c[2]] } else { [c[0]; 3] }).collect();
    (info.width, info.height, px)
}

/// A screenshot of `html` (a page of its own), 700 × 400 px.
fn shot(chrome: &Path, dir: &Path, name: &str, html: &str) -> Vec<[u8; 3]> {
    let page = dir.join(format!("{name}.html"));
    std::fs::write(&page, html).unwrap();
    let png = dir.join(format!("{name}.png"));
    let profile = dir.join(format!("profile-{name}"));
    let o = Command::new(chrome)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg("--window-size=700,400")
        .arg("--virtual-time-budget=500")
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(png.is_file(), "no screenshot of {name}: {}", String::from_utf8_lossy(&o.stderr));
    let (w, h, px) = decode_png(&std::fs::read(&png).unwrap());
    assert_eq!((w, h), (700, 400));
    px
}

/// The page of the HTML block, paused at playback time `t` (s).
fn paused_at(block: &str, t: f64) -> String {
    format!("<!DOCTYPE html><html><head><style>body {{ margin: 0 }} .anim-f {{ animation-play-state: paused !important; }} svg.anim {{ --anim-t: {t}s; }}</style></head><body>{block}</body></html>")
}

/// The page of the HTML block with every frame but `k` taken out and `k`
/// shown without animation.
fn only_frame(block: &str, k: usize) -> String {
    let mut parts = block.split(r#"<g class="anim-f""#);
    let mut out = parts.next().unwrap().to_string();
    for (i, part) in parts.enumerate() {
        let end = part.find("</text></g>").unwrap() + "</text></g>".len();
        if i == k {
            out.push_str(r#"<g class="anim-f""#);
            out.push_str(&part[..end]);
        }
        out.push_str(&part[end..]);
    }
    format!("<!DOCTYPE html><html><head><style>body {{ margin: 0 }} .anim-f {{ animation: none !important; visibility: visible !important; }}</style></head><body>{out}</body></html>")
}

#[test]
fn paused_at_two_times_chromium_shows_two_frames_each_the_frame_of_its_time() {
    let Some(chrome) = chromium() else {
        assert!(std::env::var_os("CI").is_none(), "chromium is missing in CI");
        eprintln!("SKIPPED: chromium is not installed");
        return;
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("animation-chromium");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let block = animation_html(&crank_animation(), "anim").unwrap();
    // Frame k plays from k·Δt to (k + 1)·Δt, Δt = 2 s / 40 = 0.05 s: 0.27 s
    // is inside frame 5, 1.13 s inside frame 22.
    let (a, b) = (shot(&chrome, &dir, "at-0.27", &paused_at(&block, 0.27)), shot(&chrome, &dir, "at-1.13", &paused_at(&block, 1.13)));
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(differ > 300, "the pictures at 0.27 s and 1.13 s differ in only {differ} pixels");
    for (px, k, t) in [(&a, 5, 0.27), (&b, 22, 1.13)] {
        let want = shot(&chrome, &dir, &format!("frame-{k}"), &only_frame(&block, k));
        let off = px.iter().zip(&want).filter(|(x, y)| x != y).count();
        assert!(off == 0, "at {t} s the picture is not frame {k}: {off} pixels differ");
        // And it is not blank: the crank's orange is on it.
        assert!(px.iter().filter(|c| **c == [0xff, 0x7f, 0x0e]).count() > 20, "no crank at {t} s");
    }
}

#[test]
fn the_strip_for_print_decodes_with_every_stroke_in_it() {
    let a = crank_animation();
    let (w, h, px) = decode_png(&animation_strip_png(&a, 6).unwrap());
    assert_eq!(w, 960, "three frames of 320 px to a row");
    assert!(h > 100);
    for c in [[0x1f, 0x77, 0xb4], [0xff, 0x7f, 0x0e], [0x2c, 0xa0, 0x2c], [0xd6, 0x27, 0x28]] {
        assert!(px.iter().filter(|p| **p == c).count() > 30, "colour {c:?} is missing from the strip");
    }
}

#[test]
fn bad_animations_are_errors() {
    let good = crank_animation();
    let mut a = good.clone();
    a.frames[3][2] = [f64::NAN, 0.0];
    assert!(animation_svg(&a, "anim").unwrap_err().to_string().contains("frame 3, point 2 is not finite"));
    let mut a = good.clone();
    a.frames[1].pop();
    assert!(animation_svg(&a, "anim").unwrap_err().to_string().contains("frame 1 has 6 points"));
    let mut a = good.clone();
    a.strokes[3] = Stroke { kind: ShapeKind::Point, label: "x".into(), points: 2 };
    assert!(animation_svg(&a, "anim").is_err());
    assert!(animation_svg(&good, "1bad").unwrap_err().to_string().contains("not an animation id"));
    assert!(animation_svg(&good, "a\"><script>").is_err());
    let mut a = good.clone();
    a.strokes[0].label = "<b>&".into();
    assert!(animation_svg(&a, "anim").unwrap().contains("&lt;b&gt;&amp;"), "labels are escaped");
    let m = lagrangen_generated::slider_crank::Model;
    assert!(mechanism_animation(&m, &m.default_params(), &[0.0], &Vec::<Vec<f64>>::new(), "", 10).is_err());
}
