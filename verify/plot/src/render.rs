//! From a figure or heat map to its outputs: the SVG document, the PNG
//! file's bytes, and both written to files. Every input is checked before
//! anything is drawn or written.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{PlotError, invalid, render_err};
use crate::figure::Figure;
use crate::font::{FONT, ensure_font};
use crate::heatmap::Heatmap;
use crate::png_backend::PngBackend;
use crate::style::FIGURE_TITLE_SIZE;

/// The figure as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String, PlotError> {
    svg_of(fig)
}

/// The figure as the bytes of a PNG file (8-bit RGB).
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    png_of(fig)
}

/// Writes the figure to `svg_path` (SVG) and `png_path` (PNG), creating
/// missing parent folders. Nothing is written if the data is invalid.
pub fn write_svg_and_png(fig: &Figure, svg_path: &Path, png_path: &Path) -> Result<(), PlotError> {
    write_both(fig, svg_path, png_path)
}

/// The heat map as an SVG document.
pub fn render_heatmap_svg(map: &Heatmap) -> Result<String, PlotError> {
    svg_of(map)
}

/// The heat map as the bytes of a PNG file (8-bit RGB).
pub fn render_heatmap_png(map: &Heatmap) -> Result<Vec<u8>, PlotError> {
    png_of(map)
}

/// Writes the heat map to `svg_path` (SVG) and `png_path` (PNG), creating
/// missing parent folders. Nothing is written if the data is invalid.
pub fn write_heatmap_svg_and_png(
    map: &Heatmap,
    svg_path: &Path,
    png_path: &Path,
) -> Result<(), PlotError> {
    write_both(map, svg_path, png_path)
}

/// Something this crate can draw on any plotters backend.
pub(crate) trait Drawable {
    /// Picture size `(width, height)` in pixels.
    fn size(&self) -> (u32, u32);
    /// Checks the data; called before any drawing or writing.
    fn validate(&self) -> Result<(), PlotError>;
    /// Draws the picture onto `root`, which is [`Drawable::size`] large.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// Fills `root` white and writes `title` across its top (nothing for an
/// empty title); the area below the title.
pub(crate) fn titled_page<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    root.fill(&WHITE).map_err(render_err)?;
    if title.is_empty() {
        Ok(root.clone())
    } else {
        root.titled(title, (FONT, FIGURE_TITLE_SIZE))
            .map_err(render_err)
    }
}

/// Accepts picture sizes of at least 100 × 100 px and at most 10⁸ px.
fn check_size((w, h): (u32, u32)) -> Result<(), PlotError> {
    if w < 100 || h < 100 {
        return Err(invalid(format!(
            "picture size {w}×{h} px is too small (at least 100×100)"
        )));
    }
    if u64::from(w) * u64::from(h) > 100_000_000 {
        return Err(invalid(format!("picture size {w}×{h} px is too large")));
    }
    Ok(())
}

/// The checked item drawn as an SVG document.
fn svg_of<D: Drawable>(item: &D) -> Result<String, PlotError> {
    check_size(item.size())?;
    item.validate()?;
    ensure_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, item.size()).into_drawing_area();
        item.draw(&root)?;
        root.present().map_err(render_err)?;
    }
    Ok(out)
}

/// The checked item drawn on a white RGB bitmap, as the bytes of a PNG file.
pub(crate) fn png_of<D: Drawable>(item: &D) -> Result<Vec<u8>, PlotError> {
    check_size(item.size())?;
    item.validate()?;
    ensure_font()?;
    let (w, h) = item.size();
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let inner = BitMapBackend::with_buffer(&mut rgb, (w, h));
        let root = PngBackend { inner }.into_drawing_area();
        item.draw(&root)?;
        root.present().map_err(render_err)?;
    }
    encode_png(&rgb, w, h)
}

/// The PNG file of a `w` × `h` px picture given as 8-bit RGB rows, top to bottom.
fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer.finish().map_err(|e| PlotError::Png(e.to_string()))?;
    }
    Ok(bytes)
}

/// Writes `bytes` to `path`, creating missing parent folders.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, bytes).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Renders `item` as SVG and PNG, then writes the two files.
fn write_both<D: Drawable>(item: &D, svg_path: &Path, png_path: &Path) -> Result<(), PlotError> {
    // Render both first, so that bad data leaves no half-written output.
    let svg = svg_of(item)?;
    let png = png_of(item)?;
    write_file(svg_path, svg.as_bytes())?;
    write_file(png_path, &png)
}
