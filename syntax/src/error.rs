//! Why a text is not an expression, or is one beyond the reader's bounds.

use std::fmt;

use crate::number::Problem;
use crate::span::Span;

/// The error of [`crate::read`]: what is wrong, and where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    /// What is wrong.
    pub kind: ErrorKind,
    /// Where: see each [`ErrorKind`].
    pub span: Span,
}

/// What is wrong with a text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The text holds nothing but spaces (span: the whole text).
    Empty,
    /// The text ends where an operand should begin (span: its end).
    EndsEarly,
    /// A character that cannot begin an operand, such as a stray operator
    /// (span: the character).
    Unexpected(char),
    /// Digits and separators that are not a number (span: the number).
    MalformedNumber { number: String, problem: Problem },
    /// A `(` without its `)` (span: the `(`).
    MissingClose,
    /// A call without its `)` (span: the function's name).
    MissingCallClose { function: String },
    /// A `)` without its `(`, after a whole expression (span: the `)`).
    UnmatchedClose,
    /// More text after a whole expression (span: from there to the end;
    /// `quoted`: its first 20 characters).
    Trailing { quoted: String },
    /// Nested deeper than the bound (span: the token where it was exceeded).
    TooDeep { limit: usize },
    /// More nodes than the bound (span: the node that exceeded it).
    TooLarge { limit: usize },
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ErrorKind::Empty => write!(f, "empty expression"),
            ErrorKind::EndsEarly => write!(f, "the expression ends too early"),
            ErrorKind::Unexpected(c) if c.is_control() || c.is_whitespace() => write!(f, "unexpected character U+{:04X}", *c as u32),
            ErrorKind::Unexpected(c) => write!(f, "unexpected `{c}`"),
            ErrorKind::MalformedNumber { number, .. } => write!(f, "malformed number `{number}`"),
            ErrorKind::MissingClose => write!(f, "missing `)`"),
            ErrorKind::MissingCallClose { function } => write!(f, "missing `)` after the argument of `{function}`"),
            ErrorKind::UnmatchedClose => write!(f, "unexpected `)`"),
            ErrorKind::Trailing { quoted } => write!(f, "unexpected text at `{quoted}`"),
            ErrorKind::TooDeep { limit } => write!(f, "the expression is nested more than {limit} levels deep"),
            ErrorKind::TooLarge { limit } => write!(f, "the expression is too large: more than {limit} nodes"),
        }
    }
}

impl std::error::Error for ReadError {}

/// The error of [`crate::read_checked`]: the text is not an expression
/// within the bounds, or the caller's [`crate::Check`] refused a part of it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Rejected<E> {
    /// Not an expression, or beyond the bounds.
    Syntax(ReadError),
    /// Refused by the check.
    Check(E),
}

impl<E: fmt::Display> fmt::Display for Rejected<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejected::Syntax(e) => e.fmt(f),
            Rejected::Check(e) => e.fmt(f),
        }
    }
}

/// Transparent: it prints as, and has the source of, the error it holds.
impl<E: std::error::Error> std::error::Error for Rejected<E> {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Rejected::Syntax(e) => e.source(),
            Rejected::Check(e) => e.source(),
        }
    }
}
