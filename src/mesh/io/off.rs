//! OFF (Object File Format, as CGAL and Geomview write it): an `OFF` line (or `COFF`,
//! `NOFF`, …; the counts may follow on the same line), `nv nf ne`, then `nv` vertex lines and
//! `nf` faces `n i1 … in` (trailing colour values on a line are ignored). `#` starts a
//! comment.

use super::text::{coord, count, TokenStream};
use super::{push_fan, reserve, MeshError};
use crate::mesh::Mesh;

pub(crate) fn read_off(bytes: &[u8]) -> Result<Mesh, MeshError> {
    // The format is a token stream; lines matter only for messages and to skip the extra
    // values (colours) at the end of a vertex or face line.
    let mut toks = TokenStream::new(bytes, Some(b'#'), 0);
    let (line, head) = next(&mut toks);
    let head = head.ok_or_else(|| MeshError::at_line("missing `OFF` header", line))?;
    if !head.ends_with(b"OFF") {
        return Err(MeshError::at_line(
            "the file does not start with `OFF`",
            line,
        ));
    }
    if head.contains(&b'4') || head.starts_with(b"n") {
        return Err(MeshError::at_line(
            "4D or n-dimensional OFF is not a triangle mesh format fglc reads",
            line,
        ));
    }
    let (l, t) = next(&mut toks);
    let nv = count(t, "vertex count", l)?;
    let (l, t) = next(&mut toks);
    let nf = count(t, "face count", l)?;
    let (l, t) = next(&mut toks);
    count(t, "edge count", l)?;
    // Counts come from the file: reserve no more than the bytes could hold (a vertex line
    // takes at least 6 bytes, a face line 8).
    let mut mesh = Mesh::new();
    reserve(&mut mesh, nv.min(bytes.len() / 6), nf.min(bytes.len() / 8))?;
    for v in 0..nv {
        let (vline, t) = next(&mut toks);
        let x = coord(t, &format!("x coordinate of vertex {v}"), vline)?;
        let (l, t) = next(&mut toks);
        let y = coord(t, &format!("y coordinate of vertex {v}"), l)?;
        let (l, t) = next(&mut toks);
        let z = coord(t, &format!("z coordinate of vertex {v}"), l)?;
        if l != vline {
            return Err(MeshError::at_line(
                format!("vertex {v} has fewer than 3 coordinates on its line"),
                vline,
            ));
        }
        toks.skip_rest_of(vline);
        mesh.positions.push([x, y, z]);
    }
    let mut face = Vec::new();
    for f in 0..nf {
        let (fline, t) = next(&mut toks);
        let n = count(t, &format!("vertex count of face {f}"), fline)?;
        if n < 3 {
            return Err(MeshError::at_line(
                format!("face {f} has {n} vertices; a face needs at least 3"),
                fline,
            ));
        }
        face.clear();
        for _ in 0..n {
            let (l, t) = next(&mut toks);
            let i = count(t, &format!("vertex index of face {f}"), l)?;
            if i >= nv {
                return Err(MeshError::at_line(
                    format!("face {f} uses vertex {i}, but the file has {nv} vertices"),
                    l,
                ));
            }
            face.push(i as u32);
        }
        toks.skip_rest_of(fline);
        push_fan(&mut mesh, &face)?;
    }
    Ok(mesh)
}

/// The next token with its line, or the last line and `None` at the end.
fn next<'a>(toks: &mut TokenStream<'a>) -> (usize, Option<&'a [u8]>) {
    match toks.next_token() {
        Some((l, t)) => (l, Some(t)),
        None => (toks.last_line(), None),
    }
}
