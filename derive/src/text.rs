//! Text from a model file that reaches a terminal, a report or generated
//! code: descriptions, units and requirement messages.
//!
//! Names are identifiers (`[a-z][a-z0-9_]*`, see [`crate::ident`]), so they
//! cannot carry control characters. Free text can: an ANSI escape sequence
//! in a message would recolour or rewrite the user's terminal, and a
//! Unicode bidirectional override (U+202E, the "Trojan Source" characters)
//! makes rustc refuse the generated code and can make text read differently
//! from what it is. lagrangen keeps such text visible but inert: line
//! breaks and tabs become spaces, and every other control character and
//! bidirectional formatting character is replaced by its escape `\u{…}`,
//! once, when the model is read.

/// True for the characters that [`escape`] replaces: the C0 and C1 control
/// characters (including ESC, CR and LF) and the bidirectional formatting
/// characters (U+061C, U+200E, U+200F, U+202A–U+202E, U+2066–U+2069).
pub fn is_unsafe(c: char) -> bool {
    c.is_control() || matches!(c, '\u{061C}' | '\u{200E}' | '\u{200F}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// `s` with line breaks and tabs as spaces and every other [`is_unsafe`]
/// character written as `\u{XXXX}`.
pub fn escape(s: &str) -> String {
    if !s.chars().any(is_unsafe) {
        return s.to_owned();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if matches!(c, '\n' | '\r' | '\t') {
            out.push(' ');
        } else if is_unsafe(c) {
            out.push_str(&format!("\\u{{{:04x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// A character for an error message: `` `x` ``, or its code point when it
/// is not printable.
pub fn quoted_char(c: char) -> String {
    if is_unsafe(c) || c.is_whitespace() {
        format!("U+{:04X}", c as u32)
    } else {
        format!("`{c}`")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_controls_and_bidi() {
        assert_eq!(escape("plain text, ünïcode"), "plain text, ünïcode");
        assert_eq!(escape("\u{1b}[31mred\u{1b}[0m"), "\\u{001b}[31mred\\u{001b}[0m");
        assert_eq!(escape("a\u{202e}b\u{2066}c"), "a\\u{202e}b\\u{2066}c");
        assert_eq!(escape("two\nlines\tand a tab"), "two lines and a tab");
        assert_eq!(quoted_char('\u{202e}'), "U+202E");
        assert_eq!(quoted_char('$'), "`$`");
    }
}
