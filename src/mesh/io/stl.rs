//! STL, binary and ASCII. Both are triangle soups: each facet brings three fresh vertices;
//! the stored facet normal is ignored (the verifier trusts only the vertex order).

use super::text::{coord, lines, tokens};
use super::{finite, push_fan, push_vertex, reserve, shown, Location, MeshError};
use crate::mesh::Mesh;
use std::io::Write;

const HEADER: usize = 80;
const FACET: usize = 50;
/// Bytes sniffed to tell ASCII from binary STL.
const TEXT_SAMPLE: usize = 1024;
/// Control bytes (not white space) in the sample that still count as text: a binary STL
/// has dozens there (two zero attribute bytes per facet alone give 36).
const MAX_STRAY_CONTROL: usize = 2;

/// Read STL, binary or ASCII. Binary wins when the size is exactly what the header's
/// triangle count needs (many binary files start their header with `solid` too); otherwise a
/// file that starts with `solid` is ASCII, and anything else is a binary file whose size
/// does not match its count — reported as such.
pub(crate) fn read_stl(bytes: &[u8]) -> Result<Mesh, MeshError> {
    if let Some(n) = binary_count(bytes) {
        if HEADER + 4 + FACET * n as usize == bytes.len() {
            return read_binary(bytes, n);
        }
    }
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    // A binary file whose header happens to start with `solid` has many NUL or other
    // control bytes soon after (its triangle count, the attribute words, mantissa bytes);
    // text has none, or a stray one the ASCII reader then points at.
    let control = bytes[..bytes.len().min(TEXT_SAMPLE)]
        .iter()
        .filter(|&&b| b < 0x20 && !b.is_ascii_whitespace())
        .count();
    let looks_text = control <= MAX_STRAY_CONTROL;
    if bytes[start..].starts_with(b"solid") && looks_text {
        return read_ascii(bytes);
    }
    match binary_count(bytes) {
        None => Err(MeshError::at_byte(
            format!(
                "truncated binary STL: {} bytes, but the header and triangle count alone take {}",
                bytes.len(),
                HEADER + 4
            ),
            bytes.len() as u64,
        )),
        Some(n) => {
            let need = HEADER as u64 + 4 + FACET as u64 * u64::from(n);
            let (why, at) = if (bytes.len() as u64) < need {
                ("the file is truncated", bytes.len() as u64)
            } else {
                ("the file has bytes after the last triangle", need)
            };
            Err(MeshError::at_byte(
                format!(
                    "binary STL header says {n} triangles ({need} bytes) but the file has {} bytes: {why}",
                    bytes.len()
                ),
                at,
            ))
        }
    }
}

fn binary_count(bytes: &[u8]) -> Option<u32> {
    let c = bytes.get(HEADER..HEADER + 4)?;
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// As [`read_stl`], welded (as `weld::weld` would weld it) while it is read when the file
/// is binary: the unwelded mesh (three vertices a triangle) is never held. With the file's
/// vertex count (three a triangle).
pub(crate) fn read_stl_welded(bytes: &[u8]) -> Result<(Mesh, usize), MeshError> {
    if let Some(n) = binary_count(bytes) {
        if HEADER + 4 + FACET * n as usize == bytes.len() {
            return Ok((read_binary_welded(bytes, n)?, 3 * n as usize));
        }
    }
    let mesh = read_stl(bytes)?;
    let n = mesh.positions.len();
    Ok((crate::mesh::weld::weld(&mesh), n))
}

/// A binary STL's corner `v` of triangle `t`, or the error for its first non-finite
/// coordinate.
fn corner(bytes: &[u8], t: usize, v: usize) -> Result<[f64; 3], MeshError> {
    let base = HEADER + 4 + FACET * t;
    let mut p = [0.0; 3];
    for (k, x) in p.iter_mut().enumerate() {
        let at = base + 12 + 12 * v + 4 * k;
        let b = &bytes[at..at + 4];
        *x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64;
        if !x.is_finite() {
            // Formatted only on the error path: this runs 9 times a triangle.
            finite(
                *x,
                &format!("coordinate of vertex {} of triangle {t}", v + 1),
                Location::Byte(at as u64),
            )?;
        }
    }
    Ok(p)
}

fn read_binary_welded(bytes: &[u8], n: u32) -> Result<Mesh, MeshError> {
    let n = n as usize;
    let mut mesh = Mesh::new();
    reserve(&mut mesh, 0, n)?;
    let fail = |_| {
        MeshError::new(format!(
            "not enough memory to read the vertices of {n} triangles (the size this file declares)"
        ))
    };
    let mut welder = crate::mesh::weld::Welder::new(n / 2 + 8).map_err(fail)?;
    for t in 0..n {
        let mut tri = [0u32; 3];
        for (v, id) in tri.iter_mut().enumerate() {
            *id = welder.vertex(corner(bytes, t, v)?).map_err(fail)?;
        }
        mesh.triangles.push(tri);
    }
    mesh.positions = welder.positions;
    Ok(mesh)
}

fn read_binary(bytes: &[u8], n: u32) -> Result<Mesh, MeshError> {
    let n = n as usize;
    let mut mesh = Mesh::new();
    reserve(&mut mesh, 3 * n, n)?;
    for t in 0..n {
        let base = HEADER + 4 + FACET * t;
        for v in 0..3 {
            let mut p = [0.0; 3];
            for k in 0..3 {
                let at = base + 12 + 12 * v + 4 * k;
                let b = &bytes[at..at + 4];
                let x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64;
                if !x.is_finite() {
                    // Formatted only on the error path: this loop runs 9 times a triangle.
                    finite(
                        x,
                        &format!("coordinate of vertex {} of triangle {t}", v + 1),
                        Location::Byte(at as u64),
                    )?;
                }
                p[k] = x;
            }
            mesh.positions.push(p);
        }
        let i = (3 * t) as u32;
        mesh.triangles.push([i, i + 1, i + 2]);
    }
    Ok(mesh)
}

/// ASCII STL: `solid … facet normal … outer loop vertex x y z ×3 endloop endfacet … endsolid`.
/// Several `solid` blocks in one file are accepted (some exporters write one per body).
/// Loops with other than three vertices are an error.
fn read_ascii(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let mut mesh = Mesh::new();
    let mut in_loop: Option<(usize, usize)> = None; // (line of `outer loop`, vertices so far)
    let mut last_line = 0;
    for (line, text) in lines(bytes) {
        last_line = line;
        let mut tok = tokens(text);
        let Some(first) = tok.next() else { continue };
        match first {
            b"vertex" => {
                let Some((_, seen)) = in_loop.as_mut() else {
                    return Err(MeshError::at_line("`vertex` outside `outer loop`", line));
                };
                let p = [
                    coord(tok.next(), "x coordinate", line)?,
                    coord(tok.next(), "y coordinate", line)?,
                    coord(tok.next(), "z coordinate", line)?,
                ];
                *seen += 1;
                if *seen > 3 {
                    return Err(MeshError::at_line(
                        "a facet loop has more than three vertices",
                        line,
                    ));
                }
                push_vertex(&mut mesh, p)?;
            }
            b"outer" => {
                if in_loop.is_some() {
                    return Err(MeshError::at_line("`outer loop` inside another loop", line));
                }
                in_loop = Some((line, 0));
            }
            b"endloop" => match in_loop.take() {
                Some((_, 3)) => {
                    let i = mesh.positions.len() as u32 - 3;
                    push_fan(&mut mesh, &[i, i + 1, i + 2])?;
                }
                Some((start, seen)) => {
                    return Err(MeshError::at_line(
                        format!("the facet loop opened at line {start} has {seen} vertices, not 3"),
                        line,
                    ))
                }
                None => return Err(MeshError::at_line("`endloop` without `outer loop`", line)),
            },
            b"solid" | b"facet" | b"endfacet" | b"endsolid" => {}
            other => {
                return Err(MeshError::at_line(
                    format!("unexpected `{}` in an ASCII STL", shown(other)),
                    line,
                ))
            }
        }
    }
    if let Some((start, _)) = in_loop {
        return Err(MeshError::at_line(
            format!("the file ends inside the facet loop opened at line {start}"),
            last_line,
        ));
    }
    Ok(mesh)
}

/// Binary STL: 80-byte header, triangle count, then per triangle a normal, three vertices
/// (f32, rounded to nearest: `Mesh::round_to_f32`'s values) and a zero attribute word.
/// Normals are computed from the (f64) vertices — a build's mesh is rounded already, so
/// its normals are those of the triangles as stored.
pub fn write_stl_binary(mesh: &Mesh, out: &mut dyn Write) -> std::io::Result<()> {
    let mut header = [0u8; 80];
    let tag = b"fglc binary STL";
    header[..tag.len()].copy_from_slice(tag);
    out.write_all(&header)?;
    out.write_all(&(mesh.triangles.len() as u32).to_le_bytes())?;
    let mut facet = [0u8; FACET];
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle_points(t);
        let n = crate::mesh::cross(crate::mesh::sub(b, a), crate::mesh::sub(c, a));
        let len = crate::mesh::norm(n);
        let n = if len > 0.0 {
            [n[0] / len, n[1] / len, n[2] / len]
        } else {
            [0.0; 3]
        };
        for (v, p) in [n, a, b, c].into_iter().enumerate() {
            for k in 0..3 {
                let at = 12 * v + 4 * k;
                facet[at..at + 4].copy_from_slice(&(p[k] as f32).to_le_bytes());
            }
        }
        out.write_all(&facet)?;
    }
    Ok(())
}
