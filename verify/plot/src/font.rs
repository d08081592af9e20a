//! The embedded font (DejaVu Sans): registered with plotters for the text
//! layout of both outputs, and parsed with `ab_glyph` for the PNG's own glyph
//! drawing ([`crate::png_backend`]).

use std::sync::OnceLock;

use ab_glyph::FontRef;
use plotters::style::{FontStyle, register_font};

use crate::error::PlotError;

/// The embedded font (DejaVu Sans 2.37, Bitstream Vera / Arev licence).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every text element asks for.
pub(crate) const FONT: &str = "sans-serif";

/// Registers the embedded font with plotters, once per process (thread-safe).
pub(crate) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        // Every generic family maps to the one font, so no text element can
        // end up without a font; bold/italic fall back to the normal face.
        ["sans-serif", "serif", "monospace"]
            .iter()
            .all(|family| register_font(family, FontStyle::Normal, FONT_BYTES).is_ok())
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// The embedded font parsed for the PNG backend's own glyph drawing
/// ([`PngBackend`](crate::png_backend::PngBackend)); `None` if it does not parse.
pub(crate) fn glyph_font() -> Option<&'static FontRef<'static>> {
    static FONT_REF: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT_REF
        .get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
        .as_ref()
}
