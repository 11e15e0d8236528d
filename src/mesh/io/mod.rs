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
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.at {
            Some(Location::Byte(b)) => write!(f, "at byte {b}: {}", self.message),
            Some(Location::Line(l)) => write!(f, "at line {l}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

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
    let format = InputFormat::from_file_name(file_name).ok_or_else(|| {
        MeshError::new(
            "unknown mesh format: the file name should end in .stl, .obj, .ply, .off or .3mf",
        )
    })?;
    if bytes.is_empty() {
        return Err(MeshError::new("the file is empty"));
    }
    let mesh = match format {
        InputFormat::Stl => stl::read_stl(bytes)?,
        InputFormat::Obj => obj::read_obj(bytes)?,
        InputFormat::Ply => ply::read_ply(bytes)?,
        InputFormat::Off => off::read_off(bytes)?,
        InputFormat::ThreeMf => threemf::read_3mf(bytes)?,
    };
    if mesh.triangles.is_empty() {
        return Err(MeshError::new("the file holds no triangle"));
    }
    debug_assert!(mesh
        .triangles
        .iter()
        .flatten()
        .all(|&i| (i as usize) < mesh.positions.len()));
    Ok(mesh)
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
/// requires). Indices are already checked.
pub(crate) fn push_fan(mesh: &mut Mesh, face: &[u32]) {
    for k in 1..face.len().saturating_sub(1) {
        mesh.triangles.push([face[0], face[k], face[k + 1]]);
    }
}

#[cfg(test)]
mod tests;
