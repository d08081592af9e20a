//! Output of the paper job: CSV files (a header naming each column and its
//! unit), SVG and PNG figures, `results.json`, `report.md` and a
//! self-contained `report.html` (SVGs inline, math as MathML, no scripts, no
//! network), both rendered with askama from `verify/paper/templates/`, which
//! extend lagrangen-report's base template and style sheet (`askama.toml`).

use lagrangen_report::Table;
use std::path::{Path, PathBuf};
use std::time::Instant;

use askama::Template;
use lagrangen_runtime::{Mechanism, Parameters};
use lagrangen_plot::{Figure, Heatmap};

use crate::Results;
use crate::sim::GasMode;

mod figures;
mod json;
pub mod motion;
mod stdout;
mod view;

pub use stdout::summary;
pub use view::View;

/// Why an output file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The output folder could not be created.
    #[error("{}: cannot create the output folder: {source}", path.display())]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// A file could not be written, or read back.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// A figure could not be drawn (its data are invalid) or written.
    #[error("figure {key}: {source}")]
    Figure {
        /// The figure's file key.
        key: String,
        /// What the plotting library said.
        source: lagrangen_plot::PlotError,
    },
    /// A report template failed to render (a bug of lagrangen).
    #[error("{file}: {message}")]
    Template {
        /// `report.md` or `report.html`.
        file: &'static str,
        /// What askama said.
        message: String,
    },
    /// results.json could not be serialized (a bug of lagrangen).
    #[error("results.json: {0}")]
    Json(#[from] serde_json::Error),
}

impl From<ReportError> for String {
    fn from(e: ReportError) -> String {
        e.to_string()
    }
}

/// The output folder and the files written into it.
#[derive(Debug)]
pub struct Out {
    /// The folder.
    pub dir: PathBuf,
    /// Every file written so far.
    pub files: Vec<PathBuf>,
}

impl Out {
    /// Creates the folder.
    ///
    /// # Errors
    /// When it cannot be created.
    pub fn new(dir: &Path) -> Result<Out, ReportError> {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::CreateFolder { path: dir.to_path_buf(), source })?;
        Ok(Out { dir: dir.to_path_buf(), files: Vec::new() })
    }

    pub(crate) fn record(&mut self, p: PathBuf) {
        if !self.files.contains(&p) {
            self.files.push(p);
        }
    }

    /// Writes a text file.
    ///
    /// # Errors
    /// When it cannot be written.
    pub fn text(&mut self, name: &str, text: &str) -> Result<(), ReportError> {
        let p = self.dir.join(name);
        std::fs::write(&p, text).map_err(|source| ReportError::Write { path: p.clone(), source })?;
        self.record(p);
        Ok(())
    }

    /// Writes a table as a CSV file (lagrangen-report: full precision, a
    /// unit for every column).
    ///
    /// # Errors
    /// When it cannot be written.
    pub fn csv(&mut self, name: &str, table: &Table) -> Result<(), ReportError> {
        self.text(name, &table.to_csv())
    }

    /// Writes a figure as `<key>.svg` and `<key>.png`; returns the SVG text.
    ///
    /// # Errors
    /// When the data are invalid or a file cannot be written.
    pub fn figure(&mut self, key: &str, fig: &Figure) -> Result<String, ReportError> {
        let (svg, png) = (self.dir.join(format!("{key}.svg")), self.dir.join(format!("{key}.png")));
        lagrangen_plot::write_svg_and_png(fig, &svg, &png).map_err(|source| ReportError::Figure { key: key.to_string(), source })?;
        self.record(svg.clone());
        self.record(png);
        std::fs::read_to_string(&svg).map_err(|source| ReportError::Write { path: svg, source })
    }

    /// Writes a heat map as `<key>.svg` and `<key>.png`; returns the SVG text.
    ///
    /// # Errors
    /// When the data are invalid or a file cannot be written.
    pub fn heatmap(&mut self, key: &str, map: &Heatmap) -> Result<String, ReportError> {
        let (svg, png) = (self.dir.join(format!("{key}.svg")), self.dir.join(format!("{key}.png")));
        lagrangen_plot::write_heatmap_svg_and_png(map, &svg, &png).map_err(|source| ReportError::Figure { key: key.to_string(), source })?;
        self.record(svg.clone());
        self.record(png);
        std::fs::read_to_string(&svg).map_err(|source| ReportError::Write { path: svg, source })
    }
}

/// A file-name key from a run name: lower case, `_` for anything else.
pub fn file_key(name: &str) -> String {
    let mut s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '_' }).collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    s.trim_matches('_').to_string()
}

#[derive(Template)]
#[template(path = "report.html")]
struct HtmlReport<'a> {
    v: &'a View,
    motion: &'a [motion::MotionView],
}

#[derive(Template)]
#[template(path = "report.md", escape = "none")]
struct MdReport<'a> {
    v: &'a View,
    motion: &'a [motion::MotionView],
}

fn f(v: f64, p: usize) -> String {
    format!("{v:.p$}")
}

fn e(v: f64) -> String {
    format!("{v:.3e}")
}

fn row(cells: Vec<String>) -> view::RowView {
    view::RowView { cells }
}

fn gas_label(g: GasMode) -> &'static str {
    match g {
        GasMode::Off => "no air force",
        GasMode::PistonForce => "F_g on the piston (virtual work)",
        GasMode::Torque => "F_g as a raw crank torque",
    }
}

/// Writes every output file and the two reports: the trajectories, the
/// figures with their data files, the mechanism in motion (the drawing of
/// `m`, [`motion`]), `results.json`, `report.md` and `report.html`.
///
/// # Errors
/// The first file that cannot be written or figure that cannot be drawn.
pub fn write_all<M: Mechanism<Params: Parameters>>(m: &M, out: &mut Out, r: &mut Results<M::Params>, t_start: Instant) -> Result<(), ReportError> {
    figures::trajectories(out, r)?;
    let mut figs = vec![figures::fig4(out, r)?];
    figs.extend(figures::closed_loops(out, r)?);
    figs.extend(figures::sweep(out, r)?);
    figs.push(figures::controllers(out, r)?);
    figures::stiffness_csv(out, r)?;
    let motion = motion::animations(m, out, r)?;
    r.timings.push(("figures and CSV files".into(), t_start.elapsed()));
    out.text("results.json", &(serde_json::to_string_pretty(&json::results_json(r))? + "\n"))?;
    // The reports list themselves among the files.
    let mut files: Vec<String> = out.files.iter().filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
    for n in ["results.json", "report.md", "report.html"] {
        if !files.iter().any(|f| f == n) {
            files.push(n.to_string());
        }
    }
    let view = view::build(r, figs, files);
    let md = MdReport { v: &view, motion: &motion }.render().map_err(|e| ReportError::Template { file: "report.md", message: e.to_string() })?;
    out.text("report.md", &md)?;
    let html = HtmlReport { v: &view, motion: &motion }.render().map_err(|e| ReportError::Template { file: "report.html", message: e.to_string() })?;
    out.text("report.html", &html)
}

#[cfg(test)]
mod tests {
    #[test]
    fn file_keys() {
        assert_eq!(super::file_key("fig4 piston force"), "fig4_piston_force");
        assert_eq!(super::file_key("sweep l2 +10.0% m3 -5%"), "sweep_l2_10_0_m3_5");
    }
}
