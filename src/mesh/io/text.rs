//! Line and token scanning shared by the text formats (ASCII STL, OBJ, OFF, ASCII PLY):
//! 1-based line numbers for messages, tolerant of `\r\n` line ends.

use super::{finite, Location, MeshError};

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

/// A token as UTF-8 text, for messages and number parsing.
pub(crate) fn as_str(token: &[u8]) -> &str {
    std::str::from_utf8(token).unwrap_or("<not UTF-8>")
}

/// Parse a finite coordinate.
pub(crate) fn coord(token: Option<&[u8]>, what: &str, line: usize) -> Result<f64, MeshError> {
    let t = token.ok_or_else(|| MeshError::at_line(format!("missing {what}"), line))?;
    let x: f64 = as_str(t)
        .parse()
        .map_err(|_| MeshError::at_line(format!("{what} `{}` is not a number", as_str(t)), line))?;
    finite(x, what, Location::Line(line))
}

/// Parse a non-negative integer (a count or an index).
pub(crate) fn count(token: Option<&[u8]>, what: &str, line: usize) -> Result<usize, MeshError> {
    let t = token.ok_or_else(|| MeshError::at_line(format!("missing {what}"), line))?;
    as_str(t).parse().map_err(|_| {
        MeshError::at_line(
            format!("{what} `{}` is not a non-negative integer", as_str(t)),
            line,
        )
    })
}
