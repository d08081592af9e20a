//! [`PlotError`], the one error type of the crate, and the two shorthands the
//! drawing code uses to make one.

use std::fmt;
use std::path::PathBuf;

use plotters::prelude::DrawingAreaErrorKind;

/// What went wrong while making a plot.
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// The data cannot be plotted (NaN, mismatched lengths, empty, ...). The
    /// message names the figure part and index.
    InvalidData(String),
    /// The embedded font could not be registered with plotters.
    Font,
    /// plotters failed while drawing.
    Render(String),
    /// PNG encoding failed.
    Png(String),
    /// Writing an output file (or creating its folder) failed.
    Io {
        /// The file or folder that could not be written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::InvalidData(msg) => write!(f, "invalid plot data: {msg}"),
            PlotError::Font => write!(f, "the embedded font could not be registered"),
            PlotError::Render(msg) => write!(f, "drawing the plot failed: {msg}"),
            PlotError::Png(msg) => write!(f, "encoding the PNG failed: {msg}"),
            PlotError::Io { path, source } => {
                write!(f, "writing {} failed: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// A plotters drawing failure as a [`PlotError::Render`].
pub(crate) fn render_err<E: std::error::Error + Send + Sync>(
    e: DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::Render(e.to_string())
}

/// Data that cannot be plotted, as a [`PlotError::InvalidData`].
pub(crate) fn invalid(msg: impl Into<String>) -> PlotError {
    PlotError::InvalidData(msg.into())
}
