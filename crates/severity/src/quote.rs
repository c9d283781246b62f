//! Input quoted in error messages, bounded.
//!
//! A message that quotes what it refuses (a CSV cell, a header name, a TOML
//! value) must stay readable when that input is a 50 MB cell or a line
//! without an end: [`quote`] shows at most [`QUOTE_MAX_CHARS`] characters of
//! it and then how long it was, `"abc…"…(52428800 bytes)`; [`clip`] does the
//! same for a message from elsewhere (a parser's) that may quote input
//! itself, keeping its start and end. Every crate of the workspace quotes
//! input through these two.

use std::fmt;

/// The most characters of input an error message quotes.
pub const QUOTE_MAX_CHARS: usize = 80;

/// A foreign message up to this many characters is kept whole by [`clip`].
const CLIP_MAX_CHARS: usize = 160;

/// The characters of a foreign message [`clip`] keeps from its start and
/// its end.
const CLIP_HEAD_CHARS: usize = 100;
const CLIP_TAIL_CHARS: usize = 50;

/// `text` quoted (escaped as Rust's `{:?}`), at most [`QUOTE_MAX_CHARS`]
/// characters of it, then `…(N bytes)` with the whole length.
pub fn quote(text: &str) -> Quoted<'_> {
    Quoted(text)
}

/// See [`quote`].
#[derive(Debug, Clone, Copy)]
pub struct Quoted<'a>(&'a str);

impl fmt::Display for Quoted<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match head(self.0, QUOTE_MAX_CHARS) {
            None => write!(f, "{:?}", self.0),
            Some(h) => write!(f, "{h:?}…({} bytes)", self.0.len()),
        }
    }
}

/// `message` unchanged if it has at most 160 characters; else its first
/// 100 characters, `…(N bytes)…` and its last 50 (a parser's message
/// quoting a huge value keeps what it expected, which comes last). For a
/// name or a message from elsewhere; input quoted by this workspace's own
/// messages goes through [`quote`].
pub fn clip(message: &str) -> String {
    let n = message.chars().count();
    if n <= CLIP_MAX_CHARS {
        return message.to_string();
    }
    let start: String = message.chars().take(CLIP_HEAD_CHARS).collect();
    let end: String = message.chars().skip(n - CLIP_TAIL_CHARS).collect();
    format!("{start}…({} bytes)…{end}", message.len())
}

/// Line and column (both from 1, the column in characters) of byte
/// `offset` in `text`: where a parser's error is, without quoting the
/// line (which may be megabytes long).
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let at = offset.min(text.len());
    let at = (0..=at)
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0);
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The most items [`list`] names.
pub const LIST_MAX_ITEMS: usize = 20;

/// Names for a message (`columns: t, a_x, a_y`): each [`clip`]ped, at most
/// [`LIST_MAX_ITEMS`] of them, then `… (N in all)`.
pub fn list<'a>(items: impl IntoIterator<Item = &'a str>) -> String {
    let mut out = Vec::new();
    let mut n = 0usize;
    for item in items {
        if n < LIST_MAX_ITEMS {
            out.push(clip(item));
        }
        n += 1;
    }
    let mut text = out.join(", ");
    if n > LIST_MAX_ITEMS {
        text += &format!(", … ({n} in all)");
    }
    text
}

/// The first `max` characters of `text`, if it has more.
fn head(text: &str, max: usize) -> Option<&str> {
    text.char_indices().nth(max).map(|(i, _)| &text[..i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_input_is_quoted_whole() {
        assert_eq!(quote("x_m").to_string(), "\"x_m\"");
        assert_eq!(quote("a\"b").to_string(), "\"a\\\"b\"");
        assert_eq!(clip("short message"), "short message");
    }

    #[test]
    fn lists_are_cut_after_twenty() {
        assert_eq!(list(["t", "a_x"]), "t, a_x");
        let names: Vec<String> = (0..1000).map(|i| format!("c{i}")).collect();
        let l = list(names.iter().map(String::as_str));
        assert!(
            l.starts_with("c0, c1, ") && l.ends_with("c19, … (1000 in all)"),
            "{l}"
        );
    }

    #[test]
    fn long_input_is_cut_with_its_length() {
        let cell = "9".repeat(50 << 20);
        let q = quote(&cell).to_string();
        assert_eq!(q, format!("\"{}\"…(52428800 bytes)", "9".repeat(80)));
        // Characters, not bytes: a multi-byte cell is never cut inside one.
        let wide = "µ".repeat(100);
        let q = quote(&wide).to_string();
        assert!(q.starts_with(&format!("\"{}\"…", "µ".repeat(80))), "{q}");
        assert!(q.ends_with("(200 bytes)"), "{q}");
        let message = format!("invalid type: string \"{cell}\", expected f64");
        let m = clip(&message);
        assert!(m.len() < 250, "{}", m.len());
        assert!(m.starts_with("invalid type: string \"999"), "{m}");
        assert!(m.ends_with("\", expected f64"), "{m}");
        assert!(m.contains(&format!("…({} bytes)…", message.len())), "{m}");
    }
}
