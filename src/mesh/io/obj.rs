//! Wavefront OBJ: `v x y z` vertices and `f` faces (`i`, `i/t`, `i//n`, `i/t/n`; negative
//! indices count back from the last vertex read); a `\\` at the end of a line continues it
//! (on the last line of the file, it continues into nothing: the line is read as it is).
//! Polygons are fan-triangulated. Texture
//! coordinates, normals, groups, materials, lines and points are ignored.

use super::text::{as_str, coord, lines, tokens};
use super::{push_fan, push_vertex, shown, MeshError};
use crate::mesh::Mesh;
use std::io::Write;

pub(crate) fn read_obj(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let mut mesh = Mesh::new();
    let mut face: Vec<u32> = Vec::new();
    // A line ending in `\\` continues on the next one.
    let mut joined: Vec<u8> = Vec::new();
    let mut start = 0;
    for (line, text) in lines(bytes) {
        if joined.is_empty() {
            start = line;
        }
        if let Some(head) = text.strip_suffix(b"\\") {
            joined.extend_from_slice(head);
            joined.push(b' ');
            continue;
        }
        if joined.is_empty() {
            read_line(&mut mesh, &mut face, text, line)?;
        } else {
            joined.extend_from_slice(text);
            let owned = std::mem::take(&mut joined);
            read_line(&mut mesh, &mut face, &owned, start)?;
        }
    }
    // The last line ended in a continuation: read what it holds.
    if !joined.is_empty() {
        read_line(&mut mesh, &mut face, &joined, start)?;
    }
    Ok(mesh)
}

/// One logical line (continuations joined), numbered by its first physical line.
fn read_line(
    mesh: &mut Mesh,
    face: &mut Vec<u32>,
    text: &[u8],
    line: usize,
) -> Result<(), MeshError> {
    let mut tok = tokens(text);
    match tok.next() {
        Some(b"v") => {
            let p = [
                coord(tok.next(), "x coordinate", line)?,
                coord(tok.next(), "y coordinate", line)?,
                coord(tok.next(), "z coordinate", line)?,
            ];
            push_vertex(mesh, p)?;
        }
        Some(b"f") => {
            face.clear();
            for t in tok {
                let idx = t.split(|&b| b == b'/').next().unwrap_or(t);
                let i: i64 = as_str(idx).and_then(|s| s.parse().ok()).ok_or_else(|| {
                    MeshError::at_line(format!("face index `{}` is not an integer", shown(t)), line)
                })?;
                let n = mesh.positions.len() as i64;
                // OBJ indices are 1-based; negative ones are relative to the end.
                let abs = if i > 0 { i - 1 } else { n.saturating_add(i) };
                if i == 0 || abs < 0 || abs >= n {
                    return Err(MeshError::at_line(
                        format!(
                            "face index {i} is out of range: {n} vertices are defined before this line"
                        ),
                        line,
                    ));
                }
                face.push(abs as u32);
            }
            if face.len() < 3 {
                return Err(MeshError::at_line(
                    format!(
                        "a face needs at least 3 vertices, this one has {}",
                        face.len()
                    ),
                    line,
                ));
            }
            push_fan(mesh, face)?;
        }
        _ => {}
    }
    Ok(())
}

/// OBJ text; coordinates printed with Rust's shortest round-trip form, so reading the file
/// back gives bit-identical positions.
pub(crate) fn write_obj(mesh: &Mesh, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(out, "# fglc OBJ")?;
    for p in &mesh.positions {
        writeln!(out, "v {:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    Ok(())
}
