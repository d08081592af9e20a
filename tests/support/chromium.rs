//! A report.html laid out by headless Chromium and measured: a copy of the
//! page with a script that records, after layout, the boxes (CSS px) of its
//! formulas, their fractions and superscripts, its tables and figures; read
//! back through `--dump-dom`. The report itself has no script; only the
//! measured copy (in the test's temporary folder) does.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Chromium, where it is installed.
pub fn find() -> Option<PathBuf> {
    let fixed = Path::new("/usr/bin/chromium");
    if fixed.is_file() {
        return Some(fixed.to_path_buf());
    }
    std::env::var_os("PATH").and_then(|p| std::env::split_paths(&p).map(|d| d.join("chromium")).find(|c| c.is_file()))
}

/// Chromium, or `None` (with a note) outside CI when it is not installed.
pub fn require(test: &str) -> Option<PathBuf> {
    let c = find();
    if c.is_none() {
        assert!(std::env::var_os("CI").is_none(), "chromium is missing in CI (.ci/run installs Debian's chromium package)");
        eprintln!("SKIPPED {test}: chromium is not installed (apt-get install chromium); this test runs in CI");
    }
    c
}

/// The flags of every run: no network, no GPU, a fresh profile.
pub fn command(chrome: &Path, profile: &Path) -> Command {
    let mut c = Command::new(chrome);
    c.args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic", "--no-first-run", "--disable-component-update", "--disable-sync"]);
    c.arg(format!("--user-data-dir={}", profile.display()));
    c
}

const SCRIPT: &str = r#"<script>
(function () {
  const r = e => e.getBoundingClientRect();
  const body = document.body, b = r(body), cs = getComputedStyle(body);
  const left = b.left + parseFloat(cs.paddingLeft), right = b.right - parseFloat(cs.paddingRight);
  const all = [...document.querySelectorAll('math')];
  const block = all.filter(m => m.getAttribute('display') === 'block');
  const two = (sel, f) => [...document.querySelectorAll(sel)].filter(e => e.children.length >= 2).map(e => f(r(e.children[0]), r(e.children[1])));
  const out = {
    viewport: document.documentElement.clientWidth,
    scroll_width: document.documentElement.scrollWidth,
    content: [left, right],
    math: all.length,
    block: block.map(m => { const x = r(m); return [x.left, x.right, x.height, m.scrollWidth, m.clientWidth]; }),
    fracs: two('mfrac', (n, d) => [n.bottom, d.top]),
    sups: two('msup', (base, sup) => [base.bottom, sup.bottom]),
    tables: [...document.querySelectorAll('table')].map(t => { const x = r(t); return [x.left, x.right]; }),
    figures: [...document.querySelectorAll('figure svg')].map(t => { const x = r(t); return [x.left, x.right]; }),
  };
  const pre = document.createElement('pre');
  pre.id = 'lagrangen-measure';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>"#;

/// What Chromium laid out (CSS px; boxes as [left, right, …]).
#[derive(Debug)]
pub struct Layout {
    /// The viewport's width.
    pub viewport: f64,
    /// The page's scroll width (> viewport: something sticks out).
    pub scroll_width: f64,
    /// The body's content box, [left, right].
    pub content: [f64; 2],
    /// Number of `math` elements.
    pub math: usize,
    /// Displayed formulas: [left, right, height, scrollWidth, clientWidth].
    pub block: Vec<Vec<f64>>,
    /// Fractions: [numerator's bottom, denominator's top].
    pub fracs: Vec<[f64; 2]>,
    /// Superscripts: [base's bottom, superscript's bottom].
    pub sups: Vec<[f64; 2]>,
    /// Tables: [left, right].
    pub tables: Vec<[f64; 2]>,
    /// Inline SVG figures: [left, right].
    pub figures: Vec<[f64; 2]>,
}

impl Layout {
    /// Fractions whose numerator is laid out above the denominator.
    pub fn stacked_fracs(&self) -> usize {
        self.fracs.iter().filter(|f| f[0] <= f[1] + 0.5).count()
    }

    /// Superscripts raised above their base's baseline (the bottom of the
    /// superscript above the base's bottom; the same in running text).
    pub fn raised_sups(&self) -> usize {
        self.sups.iter().filter(|s| s[1] < s[0] - 0.5).count()
    }

    /// Everything that sticks out of the body's content box (1 px slack).
    pub fn overflows(&self) -> Vec<String> {
        let [l, r] = self.content;
        let mut out = Vec::new();
        if self.scroll_width > self.viewport + 0.5 {
            out.push(format!("the page scrolls sideways: {} px > {} px", self.scroll_width, self.viewport));
        }
        for (i, m) in self.block.iter().enumerate() {
            if m[0] < l - 1.0 || m[1] > r + 1.0 || m[3] > m[4] + 1.0 {
                out.push(format!("formula {i}: [{}, {}] px (scroll {} of {}) outside [{l}, {r}]", m[0], m[1], m[3], m[4]));
            }
        }
        for (what, boxes) in [("table", &self.tables), ("figure", &self.figures)] {
            for (i, t) in boxes.iter().enumerate() {
                if t[0] < l - 1.0 || t[1] > r + 1.0 {
                    out.push(format!("{what} {i}: [{}, {}] px outside [{l}, {r}]", t[0], t[1]));
                }
            }
        }
        out
    }
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()).unwrap_or_default()
}

fn pairs(v: &serde_json::Value) -> Vec<[f64; 2]> {
    v.as_array().map(|a| a.iter().map(|p| { let n = numbers(p); [n[0], n[1]] }).collect()).unwrap_or_default()
}

/// Lays `html` out at `width` CSS px and measures it; `work` is a fresh
/// folder for the copy and the profile.
pub fn measure(chrome: &Path, html: &str, width: u32, work: &Path) -> Layout {
    let _ = std::fs::remove_dir_all(work);
    std::fs::create_dir_all(work.join("profile")).unwrap();
    let page = work.join("measured.html");
    let k = html.rfind("</body>").expect("the page has a body");
    std::fs::write(&page, format!("{}{SCRIPT}{}", &html[..k], &html[k..])).unwrap();
    let o = command(chrome, &work.join("profile"))
        .arg(format!("--window-size={width},1200"))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    let start = dom.find("<pre id=\"lagrangen-measure\">").unwrap_or_else(|| panic!("no measurement; chromium exit {:?}\n{}", o.status.code(), String::from_utf8_lossy(&o.stderr)));
    let rest = &dom[start + "<pre id=\"lagrangen-measure\">".len()..];
    let json = rest[..rest.find("</pre>").unwrap()].replace("&quot;", "\"").replace("&amp;", "&");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}"));
    let n = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    let content = numbers(&v["content"]);
    Layout {
        viewport: n("viewport"),
        scroll_width: n("scroll_width"),
        content: [content[0], content[1]],
        math: v["math"].as_u64().unwrap_or(0) as usize,
        block: v["block"].as_array().unwrap().iter().map(numbers).collect(),
        fracs: pairs(&v["fracs"]),
        sups: pairs(&v["sups"]),
        tables: pairs(&v["tables"]),
        figures: pairs(&v["figures"]),
    }
}

/// The same page with MathML taken away (`<math>` renamed, so that Chromium
/// lays its contents out as unknown inline elements): the control that shows
/// a measurement of typeset math can fail.
pub fn without_mathml(html: &str) -> String {
    html.replace("<math", "<xmath").replace("</math>", "</xmath>")
}

/// The page as printed: its `@media print` rules applied on screen (measured
/// at the width of an A4 page less the 15 mm margins of its `@page`, 180 mm
/// = 680 px).
pub fn as_printed(html: &str) -> String {
    html.replace("@media print {", "@media all {")
}

/// Checks that `html` shows typeset math at 1280 px, at 680 px and as
/// printed, that nothing sticks out of the page, and that the control
/// without MathML fails the check.
/// `min_fracs`, `min_sups`: how many fractions and superscripts the page has
/// at least (known from its content).
pub fn assert_typeset(chrome: &Path, html: &str, work: &Path, min_fracs: usize, min_sups: usize) {
    for (width, page, how) in [(1280, html.to_string(), "screen"), (680, html.to_string(), "screen"), (680, as_printed(html), "print")] {
        let l = measure(chrome, &page, width, &work.join(format!("{how}{width}")));
        assert!(l.fracs.len() >= min_fracs && l.sups.len() >= min_sups, "{how} at {width} px: {} fractions, {} superscripts", l.fracs.len(), l.sups.len());
        assert_eq!(l.stacked_fracs(), l.fracs.len(), "{how} at {width} px: fractions not typeset (numerator not above the denominator): {:?}", l.fracs);
        assert_eq!(l.raised_sups(), l.sups.len(), "{how} at {width} px: superscripts not raised: {:?}", l.sups);
        let over = l.overflows();
        assert!(over.is_empty(), "{how} at {width} px (A4 portrait holds about 680 px): {over:#?}");
    }
    let c = measure(chrome, &without_mathml(html), 1280, &work.join("control"));
    let fails = (!c.fracs.is_empty() && 2 * c.stacked_fracs() < c.fracs.len()) || (!c.sups.is_empty() && 2 * c.raised_sups() < c.sups.len());
    assert!(fails, "the control without MathML still looks typeset ({} of {} fractions stacked, {} of {} superscripts raised): the measurement cannot tell", c.stacked_fracs(), c.fracs.len(), c.raised_sups(), c.sups.len());
}
