//! Line and token scanning shared by the text formats (ASCII STL, OBJ, OFF, ASCII PLY):
//! 1-based line numbers for messages, tolerant of `\r\n` line ends. Tokens are streamed,
//! never collected: a reader holds the mesh it builds and nothing proportional to the text.

use super::{finite, shown, Location, MeshError};

/// The lines of a text file with their 1-based numbers; a trailing `\r` is dropped.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(i, l)| {
        let l = l.strip_suffix(b"\r").unwrap_or(l);
        (i + 1, l)
    })
}

/// The white-space separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// A token as UTF-8 text for number parsing (`None` when it is not UTF-8).
pub(crate) fn as_str(token: &[u8]) -> Option<&str> {
    std::str::from_utf8(token).ok()
}

/// The tokens of a text as a stream with their line numbers, optionally cutting each line
/// at a comment character.
pub(crate) struct TokenStream<'a> {
    /// The text after the current line (`None` once the last line is taken).
    text: Option<&'a [u8]>,
    /// What is left of the current line.
    rest: &'a [u8],
    line: usize,
    /// Line of the last token returned (1 before any).
    last_token_line: usize,
    comment: Option<u8>,
    /// Added to every line number (a body that starts after a header).
    offset: usize,
}

impl<'a> TokenStream<'a> {
    pub(crate) fn new(text: &'a [u8], comment: Option<u8>, offset: usize) -> Self {
        TokenStream {
            text: Some(text),
            rest: &[],
            line: 0,
            last_token_line: 1 + offset,
            comment,
            offset,
        }
    }

    /// The next token and its line, or `None` at the end of the text.
    pub(crate) fn next_token(&mut self) -> Option<(usize, &'a [u8])> {
        loop {
            let start = self.rest.iter().position(|b| !b.is_ascii_whitespace());
            if let Some(s) = start {
                let t = &self.rest[s..];
                let end = t
                    .iter()
                    .position(|b| b.is_ascii_whitespace())
                    .unwrap_or(t.len());
                self.rest = &t[end..];
                self.last_token_line = self.line + self.offset;
                return Some((self.line + self.offset, &t[..end]));
            }
            let all = self.text?;
            let (text, after) = match all.iter().position(|&b| b == b'\n') {
                Some(i) => (&all[..i], Some(&all[i + 1..])),
                None => (all, None),
            };
            self.text = after;
            self.line += 1;
            let text = text.strip_suffix(b"\r").unwrap_or(text);
            self.rest = match self.comment.and_then(|c| text.iter().position(|&b| b == c)) {
                Some(c) => &text[..c],
                None => text,
            };
        }
    }

    /// Drop what is left of `line` (extra values, such as colours, after the ones read),
    /// when the stream is still on it.
    pub(crate) fn skip_rest_of(&mut self, line: usize) {
        if self.line + self.offset == line {
            self.rest = &[];
        }
    }

    /// The line of the last token returned: where "the file ends early" is reported.
    pub(crate) fn last_line(&self) -> usize {
        self.last_token_line
    }
}

/// Parse a finite coordinate.
pub(crate) fn coord(token: Option<&[u8]>, what: &str, line: usize) -> Result<f64, MeshError> {
    let t = token.ok_or_else(|| MeshError::at_line(format!("missing {what}"), line))?;
    let x: f64 = as_str(t).and_then(|s| s.parse().ok()).ok_or_else(|| {
        MeshError::at_line(format!("{what} `{}` is not a number", shown(t)), line)
    })?;
    finite(x, what, Location::Line(line))
}

/// Parse a non-negative integer (a count or an index).
pub(crate) fn count(token: Option<&[u8]>, what: &str, line: usize) -> Result<usize, MeshError> {
    let t = token.ok_or_else(|| MeshError::at_line(format!("missing {what}"), line))?;
    as_str(t).and_then(|s| s.parse().ok()).ok_or_else(|| {
        MeshError::at_line(
            format!("{what} `{}` is not a non-negative integer", shown(t)),
            line,
        )
    })
}
