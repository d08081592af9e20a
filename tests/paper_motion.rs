//! The mechanism in motion in the paper job's report: the animations of
//! Fig. 4 and Fig. 6 that report.html inlines draw the crank pin and the
//! piston where the simulated θ(t) of the job's own CSV files puts them
//! (by the hand formulas of the slider-crank with Table 1's l2 = 0.04 m and
//! l3 = 0.2 m), and, rendered in headless Chromium paused at two playback
//! times, the crank is drawn in two different places. The report never
//! needs a script.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Table 1 of the paper.
const L2: f64 = 0.04;
const L3: f64 = 0.2;

fn job() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper-motion");
    let _ = std::fs::remove_dir_all(&dir);
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen")).arg("paper").arg("--out").arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir
}

/// The animation block `id` of report.html: from its `<div>` to the end of its `<svg>`.
fn block<'a>(html: &'a str, id: &str) -> &'a str {
    let start = html.find(&format!("<div class=\"animation\"><style>#{id}-pause")).unwrap_or_else(|| panic!("report.html has no animation {id}"));
    let end = start + html[start..].find("</svg></div>").unwrap() + "</svg></div>".len();
    &html[start..end]
}

/// θ at each time of a trajectory CSV (first column t, second θ).
fn thetas(path: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let mut c = l.split(',').map(|v| v.parse::<f64>().unwrap());
            (c.next().unwrap(), c.next().unwrap())
        })
        .collect()
}

fn numbers(s: &str) -> Vec<f64> {
    s.split([' ', ',']).filter(|w| !w.is_empty()).map(|w| w.parse().unwrap()).collect()
}

/// Every frame of the animation `id` against the CSV: its time label names
/// a sample, and its crank pin and piston are that sample's.
fn frames_follow_the_trajectory(svg: &str, id: &str, csv: &[(f64, f64)]) -> usize {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{id}: {e}"));
    let class = format!("{id}-f");
    let frames: Vec<_> = doc.descendants().filter(|n| n.attribute("class") == Some(class.as_str())).collect();
    assert!(frames.len() >= 100, "{id}: only {} frames", frames.len());
    for f in &frames {
        let label = f.descendants().find(|n| n.has_tag_name("text")).unwrap().text().unwrap();
        let t: f64 = label.trim_start_matches("t = ").trim_end_matches(" s").parse().unwrap();
        let &(_, th) = csv.iter().find(|(tc, _)| (tc - t).abs() < 5e-4).unwrap_or_else(|| panic!("{id}: no sample at {t} s"));
        let lines: Vec<Vec<f64>> = f.descendants().filter(|n| n.has_tag_name("polyline")).map(|n| numbers(n.attribute("points").unwrap())).collect();
        let dot: f64 = f.descendants().find(|n| n.has_tag_name("circle")).unwrap().attribute("cx").unwrap().parse().unwrap();
        let piston = L2 * th.cos() + (L3 * L3 - L2 * L2 * th.sin().powi(2)).sqrt();
        let near = |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 6e-8, "{id} at {t} s (θ = {th}): {what} drawn at {a}, by hand {b}");
        near(lines[1][2], L2 * th.cos(), "crank pin x");
        near(lines[1][3], L2 * th.sin(), "crank pin y");
        near(lines[2][2], piston, "rod at the piston");
        near(dot, piston, "piston");
    }
    frames.len()
}

fn decode_png(path: &Path) -> Vec<[u8; 3]> {
    let mut reader = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap())).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    buf[..info.buffer_size()].chunks(ch).map(|c| [c[0], c[1], c[2]]).collect()
}

/// The pixels of the crank's colour (the second stroke: orange) in a
/// screenshot of `block` paused at playback time `t`.
fn crank_pixels(chrome: &Path, dir: &Path, id: &str, block: &str, t: f64) -> Vec<usize> {
    let page = dir.join(format!("{id}-{t}.html"));
    std::fs::write(&page, format!("<!DOCTYPE html><html><head><style>body {{ margin: 0 }} .{id}-f {{ animation-play-state: paused !important; }} svg.{id} {{ --{id}-t: {t}s; }}</style></head><body>{block}</body></html>")).unwrap();
    let shot = dir.join(format!("{id}-{t}.png"));
    let o = Command::new(chrome)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars"])
        .arg(format!("--user-data-dir={}", dir.join(format!("profile-{id}-{t}")).display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=700,500")
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(shot.is_file(), "no screenshot: {}", String::from_utf8_lossy(&o.stderr));
    // The legend's orange mark is in every picture: it only adds to the
    // pixels that two pictures share, against the test.
    decode_png(&shot).iter().enumerate().filter(|(_, c)| **c == [0xff, 0x7f, 0x0e]).map(|(i, _)| i).collect()
}

#[test]
fn the_reports_animations_follow_the_simulation_and_move_in_chromium() {
    let dir = job();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(!html.contains("<script"), "report.html has a script");
    let (b4, b6) = (block(&html, "anim-fig4"), block(&html, "anim-fig6"));
    let svg = |b: &str| b[b.find("<svg").unwrap()..b.len() - "</div>".len()].to_string();
    let n4 = frames_follow_the_trajectory(&svg(b4), "anim-fig4", &thetas(&dir.join("fig4_piston_force.csv")));
    let n6 = frames_follow_the_trajectory(&svg(b6), "anim-fig6", &thetas(&dir.join("fig6_nonlinear.csv")));
    // The files beside the report: the same animation, and the strips for print.
    for (f, n) in [("anim_fig4.svg", n4), ("anim_fig6.svg", n6)] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert_eq!(text.matches("<g class=\"anim-fig").count(), n, "{f}");
    }
    for f in ["anim_fig4.png", "anim_fig6.png"] {
        assert!(decode_png(&dir.join(f)).len() > 100_000, "{f}");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("![Fig. 4: the uncontrolled engine](anim_fig4.svg)"), "report.md does not show the animation");
    let chrome = Path::new("/usr/bin/chromium");
    if !chrome.is_file() {
        assert!(std::env::var_os("CI").is_none(), "chromium is missing in CI");
        eprintln!("SKIPPED the Chromium part: chromium is not installed");
        return;
    }
    let shots = dir.join("shots");
    std::fs::create_dir_all(&shots).unwrap();
    // Fig. 6 from θ = 0: at 0.3 s the crank points near θ = 0, at 2.5 s well below the axis.
    let (a, b) = (crank_pixels(chrome, &shots, "anim-fig6", b6, 0.3), crank_pixels(chrome, &shots, "anim-fig6", b6, 2.5));
    assert!(a.len() > 30 && b.len() > 30, "the crank is not drawn: {} and {} pixels", a.len(), b.len());
    let same = a.iter().filter(|i| b.binary_search(i).is_ok()).count();
    assert!(same * 2 < a.len().min(b.len()), "the crank is drawn in the same place at 0.3 s and 2.5 s ({same} of {} pixels)", a.len());
}
