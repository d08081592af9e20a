//! Mechanism files: the TOML format, its validation, and the validated
//! [`Model`].
//!
//! The format is documented for users in README.md ("Mechanism files"); this
//! module is its reference implementation. Loading goes: TOML → raw serde
//! structs → names checked → expressions parsed (symbolica's parser) →
//! symbols resolved → units checked → requirements checked.

use std::path::Path;

use crate::error::{ErrorKind, ModelError, Result};

mod build;
pub mod closure;
pub mod dims;
pub mod pendulum;
mod raw;
mod types;

pub use raw::*;
pub use types::*;

/// Reads a mechanism file as text. A file that is not UTF-8 is refused
/// with the line, the column (in characters) and the byte offset of its
/// first invalid byte, and the byte itself.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path)
        .map_err(|e| ModelError::new(ErrorKind::Io, path, "", None, format!("cannot read the file: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let before = std::str::from_utf8(&bytes[..good]).unwrap_or_default();
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap_or_default().chars().count() + 1;
        ModelError::new(
            ErrorKind::Io,
            path,
            "",
            None,
            format!(
                "the file is not UTF-8 text: byte 0x{:02x} at line {line}, column {column} (byte offset {good}) does not start a valid UTF-8 character; save the file as UTF-8",
                bytes[good]
            ),
        )
    })
}

impl Model {
    /// Reads and validates a mechanism file.
    pub fn load(path: impl AsRef<Path>) -> Result<Model> {
        let path = path.as_ref();
        Model::from_str(&read_text(path)?, path)
    }

    /// The model's name as the file declares it (`name = "…"`, else the
    /// file stem), read without validating the file or starting the
    /// symbolica; `None` when the text is not TOML or the name is not
    /// a valid model name (then [`Model::from_str`] gives the error).
    /// Code generation uses it to name output files before deriving.
    pub fn declared_name(text: &str, path: &Path) -> Option<String> {
        let table: toml::Table = text.parse().ok()?;
        let name = match table.get("name") {
            Some(v) => v.as_str()?.to_string(),
            None => path.file_stem()?.to_str()?.to_string(),
        };
        crate::ident::check_identifier(&name).is_none().then_some(name)
    }

    /// Parses and validates a mechanism given as text; `path` names it in errors.
    ///
    /// Runs on the symbolica thread as one job, so that its many
    /// expression parses do not each cross threads.
    pub fn from_str(text: &str, path: &Path) -> Result<Model> {
        let (text, path) = (text.to_string(), path.to_path_buf());
        let file = path.clone();
        crate::algebra::sym::run(move || Model::from_str_on_symbolica_thread(&text, &path))
            .map_err(|e| ModelError::new(ErrorKind::Symbolica, &file, "", None, e.0))?
    }

    fn from_str_on_symbolica_thread(text: &str, path: &Path) -> Result<Model> {
        let raw: raw::RawModel = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            ModelError::new(
                ErrorKind::Toml,
                path,
                "",
                None,
                format!("invalid TOML{at}: {}", e.message()),
            )
        })?;
        let model = build::Builder::new(path, text).build(raw::sanitized(raw))?;
        dims::check_model(&model)?;
        closure::check_marking(&model)?;
        Ok(model)
    }
}
