//! The tokens of the expression language, read one at a time.
//!
//! Numbers ([`crate::number`], in [`Notation::CODE`]), names
//! `[A-Za-z_][A-Za-z0-9_]*`, the operators `+ - * / ^`, parentheses and
//! commas; spaces and tabs between them. Any other character is a token of
//! its own, [`Token::Other`], for the reader to refuse where it stands.

use crate::number::{Literal, Malformed, Notation, scan};
use crate::span::Span;

/// One token.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Token {
    Number(Literal),
    Malformed(Malformed),
    Name,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    Open,
    Close,
    Comma,
    /// A character that begins no token.
    Other(char),
    /// The end of the text.
    End,
}

impl Token {
    /// The character a one-character token is written with.
    pub(crate) fn char(self) -> Option<char> {
        Some(match self {
            Token::Plus => '+',
            Token::Minus => '-',
            Token::Star => '*',
            Token::Slash => '/',
            Token::Caret => '^',
            Token::Open => '(',
            Token::Close => ')',
            Token::Comma => ',',
            Token::Other(c) => c,
            Token::Number(_) | Token::Malformed(_) | Token::Name | Token::End => return None,
        })
    }
}

fn is_space(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

/// The first character of `text` that no token of the language holds, with
/// its byte position: everything but spaces, tabs, ASCII letters and
/// digits, `_ . + - * / ^ ( ) ,`.
pub fn first_foreign_char(text: &str) -> Option<(usize, char)> {
    text.char_indices().find(|&(_, c)| !(c.is_ascii_alphanumeric() || "_.+-*/^(), \t".contains(c)))
}

/// The tokens of a text, with one token of lookahead.
pub(crate) struct Lexer<'t> {
    text: &'t str,
    /// Where the token after the peeked one begins (or the peeked one, when
    /// there is none).
    pos: usize,
    peeked: Option<(Token, Span)>,
}

impl<'t> Lexer<'t> {
    pub(crate) fn new(text: &'t str) -> Lexer<'t> {
        Lexer { text, pos: 0, peeked: None }
    }

    /// The next token and its span, not consumed.
    pub(crate) fn peek(&mut self) -> (Token, Span) {
        if let Some(t) = self.peeked {
            return t;
        }
        let t = self.lex();
        self.peeked = Some(t);
        t
    }

    /// Consumes the next token.
    pub(crate) fn bump(&mut self) {
        self.peek();
        self.peeked = None;
    }

    fn lex(&mut self) -> (Token, Span) {
        let b = self.text.as_bytes();
        while self.pos < b.len() && is_space(b[self.pos]) {
            self.pos += 1;
        }
        let start = self.pos;
        let Some(&c) = b.get(start) else {
            return (Token::End, Span::new(start, start));
        };
        let (token, end) = match c {
            b'0'..=b'9' | b'.' => match scan(self.text, start, Notation::CODE) {
                Some(Ok(lit)) => (Token::Number(lit), lit.span.end),
                Some(Err(m)) => (Token::Malformed(m), m.span.end),
                // Not taken: a digit or a point begins a number.
                None => (Token::Other(char::from(c)), start + 1),
            },
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let mut end = start + 1;
                while end < b.len() && (b[end].is_ascii_alphanumeric() || b[end] == b'_') {
                    end += 1;
                }
                (Token::Name, end)
            }
            b'+' => (Token::Plus, start + 1),
            b'-' => (Token::Minus, start + 1),
            b'*' => (Token::Star, start + 1),
            b'/' => (Token::Slash, start + 1),
            b'^' => (Token::Caret, start + 1),
            b'(' => (Token::Open, start + 1),
            b')' => (Token::Close, start + 1),
            b',' => (Token::Comma, start + 1),
            _ => {
                let ch = self.text[start..].chars().next().unwrap_or(char::REPLACEMENT_CHARACTER);
                (Token::Other(ch), start + ch.len_utf8())
            }
        };
        self.pos = end;
        (token, Span::new(start, end))
    }
}
