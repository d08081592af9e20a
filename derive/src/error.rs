//! Errors for bad model input and failed derivations.
//!
//! Every error names the file, the TOML key (a dotted path such as
//! `body[1].position[0]`) and, where there is one, the expression, so that a
//! user can find the offending line without reading code.

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong, in categories a test or a caller can match on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read.
    Io,
    /// The file is not valid TOML, or a key has the wrong type.
    Toml,
    /// An expression could not be parsed.
    Parse,
    /// An expression uses a symbol that is not declared.
    UnknownSymbol,
    /// Two declarations share one name.
    DuplicateName,
    /// A name is not a plain identifier, or is reserved.
    InvalidIdentifier,
    /// A unit string could not be parsed, or units disagree.
    Dimension,
    /// The model lacks something essential (coordinates, bodies, ...).
    Structure,
    /// A declared equilibrium is not one.
    NotAnEquilibrium,
    /// The mass matrix is singular or not positive definite.
    MassMatrix,
    /// The geometry is impossible at the parameter values
    /// (square root of a negative, division by zero, ...).
    Domain,
    /// A declared requirement on the parameters does not hold.
    Requirement,
    /// The symbolica produced something this tool cannot handle.
    Unsupported,
    /// A bound of [`crate::limits`] was reached.
    Limit,
    /// The symbolica could not run: the per-user queue gave up
    /// waiting, or symbolica failed ([`crate::algebra::sym::Unavailable`]).
    Symbolica,
}

/// An error in a model file or in its derivation.
#[derive(Debug, Clone)]
pub struct ModelError {
    pub kind: ErrorKind,
    /// The model file.
    pub file: PathBuf,
    /// The TOML key, as a dotted path (`parameter[2].name`).
    pub key: String,
    /// The offending expression or value, if any.
    pub expr: Option<String>,
    /// What is wrong, in plain words.
    pub message: String,
}

impl ModelError {
    pub fn new(
        kind: ErrorKind,
        file: &Path,
        key: impl Into<String>,
        expr: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        ModelError {
            kind,
            file: file.to_path_buf(),
            key: key.into(),
            expr: expr.map(str::to_owned),
            message: message.into(),
        }
    }
}

/// The longest expression quoted in full in an error; longer ones are cut
/// in the middle.
const MAX_QUOTED: usize = 240;

/// `s` for a terminal: escaped ([`crate::text::escape`]) and, when long,
/// cut to its first and last characters with the length in between.
fn quoted(s: &str) -> String {
    let s = crate::text::escape(s);
    let n = s.chars().count();
    if n <= MAX_QUOTED {
        return s;
    }
    let head: String = s.chars().take(MAX_QUOTED * 2 / 3).collect();
    let tail: String = s.chars().skip(n - MAX_QUOTED / 3).collect();
    format!("{head} … ({n} characters in all) … {tail}")
}

impl fmt::Display for ModelError {
    /// Everything that came from the file is escaped, so that control
    /// characters and bidirectional overrides never reach the terminal raw.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", crate::text::escape(&self.file.display().to_string()))?;
        if !self.key.is_empty() {
            write!(f, ": key `{}`", crate::text::escape(&self.key))?;
        }
        write!(f, ": {}", crate::text::escape(&self.message))?;
        if let Some(e) = &self.expr {
            write!(f, "\n  expression: {}", quoted(e))?;
        }
        Ok(())
    }
}

impl std::error::Error for ModelError {}

pub type Result<T, E = ModelError> = std::result::Result<T, E>;
