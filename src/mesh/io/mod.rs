//! Mesh file formats as bytes: readers for STL (binary and ASCII), OBJ, PLY (ASCII, binary
//! little- and big-endian), OFF and 3MF (core mesh objects), writers for binary STL, OBJ,
//! binary PLY and 3MF. The driver does the file I/O; this module only turns bytes into a
//! `Mesh` and back.
//!
//! Readers trust nothing: every count is checked against the bytes that are really there,
//! every index against the vertex count, every coordinate for being finite. A problem is a
//! `MeshError` naming the byte offset or line where it was found, never a panic. Readers do
//! not weld: a binary STL comes back as a triangle soup (three fresh vertices per triangle)
//! and `mesh::weld` merges equal positions afterwards.

mod obj;
mod off;
mod ply;
mod stl;
mod text;
mod threemf;

pub(crate) use threemf::write_package as write_3mf_package;

pub use stl::write_stl_binary;

use super::Mesh;
use crate::ir::MeshFormat;
use std::fmt;

/// Where in the input a problem was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// Byte offset from the start of the file (binary formats).
    Byte(u64),
    /// 1-based line number (text formats).
    Line(usize),
}

/// A mesh file that cannot be read: what is wrong and where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshError {
    pub message: String,
    pub at: Option<Location>,
}

impl MeshError {
    pub fn new(message: impl Into<String>) -> Self {
        MeshError {
            message: message.into(),
            at: None,
        }
    }
    pub fn at_byte(message: impl Into<String>, byte: u64) -> Self {
        MeshError {
            message: message.into(),
            at: Some(Location::Byte(byte)),
        }
    }
    pub fn at_line(message: impl Into<String>, line: usize) -> Self {
        MeshError {
            message: message.into(),
            at: Some(Location::Line(line)),
        }
    }
}

impl fmt::Display for MeshError {
    /// The message with every control character escaped (a second line of defence: the
    /// readers already show input text through [`shown`]), so no byte of a hostile file
    /// reaches a terminal as a control sequence.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let message = escape_controls(&self.message);
        match self.at {
            Some(Location::Byte(b)) => write!(f, "at byte {b}: {message}"),
            Some(Location::Line(l)) => write!(f, "at line {l}: {message}"),
            None => f.write_str(&message),
        }
    }
}

/// Input text as it may appear in a message: decoded as UTF-8 (invalid bytes replaced),
/// every control character escaped (`\x1b`, `\u{9b}`), and cut after [`SHOWN_CHARS`]
/// characters with `…`.
pub(crate) fn shown(text: &[u8]) -> String {
    let s = String::from_utf8_lossy(text);
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i == SHOWN_CHARS {
            out.push('…');
            break;
        }
        push_escaped(&mut out, c);
    }
    out
}

/// Characters of input text a message shows before cutting it.
pub(crate) const SHOWN_CHARS: usize = 64;

/// `text` with every control character escaped: C0 and C1 controls, DEL, and the
/// bidirectional overrides and isolates (which reorder what a terminal shows).
pub fn escape_controls(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(needs_escape) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        push_escaped(&mut out, c);
    }
    std::borrow::Cow::Owned(out)
}

fn needs_escape(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

fn push_escaped(out: &mut String, c: char) {
    use std::fmt::Write as _;
    if !needs_escape(c) {
        out.push(c);
    } else if (c as u32) < 0x80 {
        let _ = write!(out, "\\x{:02x}", c as u32);
    } else {
        let _ = write!(out, "\\u{{{:x}}}", c as u32);
    }
}

/// The most triangles a reader makes (3MF components can repeat an object many times from
/// a few bytes; the other formats are bounded by the input size). About 15 GB to verify.
pub const MAX_TRIANGLES: usize = 100_000_000;

impl std::error::Error for MeshError {}

/// The input formats `read_mesh` knows, chosen from the file name's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputFormat {
    Stl,
    Obj,
    Ply,
    Off,
    ThreeMf,
}

impl InputFormat {
    /// The format for a file name, by its extension (case-insensitive).
    pub fn from_file_name(file_name: &str) -> Option<InputFormat> {
        let ext = file_name.rsplit_once('.')?.1;
        if ext.eq_ignore_ascii_case("off") {
            return Some(InputFormat::Off);
        }
        Some(match MeshFormat::from_extension(ext)? {
            MeshFormat::Stl => InputFormat::Stl,
            MeshFormat::Obj => InputFormat::Obj,
            MeshFormat::Ply => InputFormat::Ply,
            MeshFormat::ThreeMf => InputFormat::ThreeMf,
        })
    }
}

/// Read a mesh from the bytes of a file, the format chosen by `file_name`'s extension (STL
/// is further sniffed: binary when the size matches the header's triangle count, else
/// ASCII when it starts with `solid`). A file with no triangle is an error: there is
/// nothing to verify or print.
pub fn read_mesh(bytes: &[u8], file_name: &str) -> Result<Mesh, MeshError> {
    read_mesh_as(bytes, file_name, false).map(|(m, _)| m)
}

/// As [`read_mesh`], welded (`weld::weld`), with the file's vertex count: a binary STL is
/// welded while it is read (the unwelded mesh, 72 bytes a triangle of positions, is never
/// held); other formats are read, welded and the unwelded mesh dropped.
pub fn read_mesh_welded(bytes: &[u8], file_name: &str) -> Result<(Mesh, usize), MeshError> {
    read_mesh_as(bytes, file_name, true)
}

fn read_mesh_as(bytes: &[u8], file_name: &str, welded: bool) -> Result<(Mesh, usize), MeshError> {
    let format = InputFormat::from_file_name(file_name).ok_or_else(|| {
        MeshError::new(
            "unknown mesh format: the file name should end in .stl, .obj, .ply, .off or .3mf",
        )
    })?;
    if bytes.is_empty() {
        return Err(MeshError::new("the file is empty"));
    }
    let mesh = match format {
        InputFormat::Stl if welded => {
            let (m, n) = stl::read_stl_welded(bytes)?;
            return finish(m, n);
        }
        InputFormat::Stl => stl::read_stl(bytes)?,
        InputFormat::Obj => obj::read_obj(bytes)?,
        InputFormat::Ply => ply::read_ply(bytes)?,
        InputFormat::Off => off::read_off(bytes)?,
        InputFormat::ThreeMf => threemf::read_3mf(bytes)?,
    };
    let n = mesh.positions.len();
    // Checked as read (unused vertices too), then welded.
    let (mesh, n) = finish(mesh, n)?;
    if welded {
        if let std::borrow::Cow::Owned(w) = super::weld::weld_cow(&mesh) {
            return Ok((w, n));
        }
    }
    Ok((mesh, n))
}

/// The checks every mesh read passes: a triangle at least, coordinates the exact
/// predicates can decide.
fn finish(mesh: Mesh, input_vertices: usize) -> Result<(Mesh, usize), MeshError> {
    if mesh.triangles.is_empty() {
        return Err(MeshError::new("the file holds no triangle"));
    }
    if let Err((lo, hi)) = super::predicate_scale(&mesh.positions) {
        let (plo, phi) = super::PREDICATE_EXPONENTS;
        return Err(MeshError::new(format!(
            "the coordinates' magnitudes range from 2^{lo} to 2^{hi}: exact predicates decide meshes whose nonzero coordinates lie within a factor 2^{} (about 1e{}) of each other, after scaling by a power of two",
            phi - plo,
            ((phi - plo) as f64 * std::f64::consts::LOG10_2) as i32
        )));
    }
    debug_assert!(mesh
        .triangles
        .iter()
        .flatten()
        .all(|&i| (i as usize) < mesh.positions.len()));
    Ok((mesh, input_vertices))
}

/// Write a mesh in one of the output formats of LANGUAGE.md §1 (`output.mesh`).
pub fn write_mesh(
    mesh: &Mesh,
    format: MeshFormat,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    match format {
        MeshFormat::Stl => write_stl_binary(mesh, out),
        MeshFormat::Obj => obj::write_obj(mesh, out),
        MeshFormat::Ply => ply::write_ply_binary(mesh, out),
        MeshFormat::ThreeMf => threemf::write_3mf(mesh, out),
    }
}

/// Check a coordinate read from a file: NaN and infinities are refused where they are.
pub(crate) fn finite(x: f64, what: &str, at: Location) -> Result<f64, MeshError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(MeshError {
            message: format!("{what} is {x}, not a finite number"),
            at: Some(at),
        })
    }
}

/// Append the fan triangulation of a polygon face (convex faces are what the text formats
/// promise in practice; a non-convex polygon would need ear clipping, which no format here
/// requires). Indices are already checked. Refuses to pass [`MAX_TRIANGLES`], and grows
/// the list fallibly: running out of memory is an error, not an abort.
pub(crate) fn push_fan(mesh: &mut Mesh, face: &[u32]) -> Result<(), MeshError> {
    let add = face.len().saturating_sub(2);
    if mesh.triangles.len() + add > MAX_TRIANGLES {
        return Err(MeshError::new(format!(
            "the file holds more than {MAX_TRIANGLES} triangles, the most fglc reads"
        )));
    }
    if mesh.triangles.capacity() - mesh.triangles.len() < add {
        let want = add
            .max(mesh.triangles.len())
            .min(MAX_TRIANGLES - mesh.triangles.len());
        reserve(mesh, 0, want.max(add))?;
    }
    for k in 1..face.len().saturating_sub(1) {
        mesh.triangles.push([face[0], face[k], face[k + 1]]);
    }
    Ok(())
}

/// Append a vertex, growing the list fallibly and refusing more than `3 ·`
/// [`MAX_TRIANGLES`] (a triangle soup's count).
pub(crate) fn push_vertex(mesh: &mut Mesh, p: [f64; 3]) -> Result<(), MeshError> {
    let len = mesh.positions.len();
    if len == mesh.positions.capacity() {
        if len >= 3 * MAX_TRIANGLES {
            return Err(MeshError::new(format!(
                "the file holds more than {} vertices, the most fglc reads",
                3 * MAX_TRIANGLES
            )));
        }
        reserve(mesh, len.max(1024).min(3 * MAX_TRIANGLES - len), 0)?;
    }
    mesh.positions.push(p);
    Ok(())
}

/// Reserve room for `vertices` more positions and `triangles` more triangles without
/// aborting when memory is short: the sizes come from the input.
pub(crate) fn reserve(mesh: &mut Mesh, vertices: usize, triangles: usize) -> Result<(), MeshError> {
    let fail = |what: &str, n: usize| {
        MeshError::new(format!(
            "not enough memory to read {n} {what} (the sizes this file declares)"
        ))
    };
    mesh.positions
        .try_reserve(vertices)
        .map_err(|_| fail("vertices", vertices))?;
    mesh.triangles
        .try_reserve(triangles)
        .map_err(|_| fail("triangles", triangles))
}

#[cfg(test)]
mod tests;
