//! OFF (Object File Format, as CGAL and Geomview write it): an `OFF` line (or `COFF`,
//! `NOFF`, …; the counts may follow on the same line), `nv nf ne`, then `nv` vertex lines and
//! `nf` faces `n i1 … in` (trailing colour values on a line are ignored). `#` starts a
//! comment.

use super::text::{coord, count, lines, tokens};
use super::{push_fan, MeshError};
use crate::mesh::Mesh;

pub(crate) fn read_off(bytes: &[u8]) -> Result<Mesh, MeshError> {
    // The format is a token stream; lines matter only for messages and to skip the extra
    // values (colours) at the end of a vertex or face line.
    let toks: Vec<(usize, &[u8])> = lines(bytes)
        .flat_map(|(line, text)| {
            let text = match text.iter().position(|&b| b == b'#') {
                Some(c) => &text[..c],
                None => text,
            };
            tokens(text).map(move |t| (line, t))
        })
        .collect();
    let last_line = toks.last().map_or(1, |t| t.0);
    let mut pos = 0;
    let take = |pos: &mut usize| -> (usize, Option<&[u8]>) {
        let r = match toks.get(*pos) {
            Some(&(l, t)) => (l, Some(t)),
            None => (last_line, None),
        };
        *pos += 1;
        r
    };
    let (line, head) = take(&mut pos);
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
    let (l, t) = take(&mut pos);
    let nv = count(t, "vertex count", l)?;
    let (l, t) = take(&mut pos);
    let nf = count(t, "face count", l)?;
    let (l, t) = take(&mut pos);
    count(t, "edge count", l)?;
    // Counts come from the file: reserve no more than the tokens could hold.
    let mut mesh = Mesh {
        positions: Vec::with_capacity(nv.min(toks.len() / 3)),
        triangles: Vec::with_capacity(nf.min(toks.len() / 4)),
    };
    let skip_rest_of_line = |pos: &mut usize, line: usize| {
        while toks.get(*pos).is_some_and(|t| t.0 == line) {
            *pos += 1;
        }
    };
    for v in 0..nv {
        let (vline, t) = take(&mut pos);
        let x = coord(t, &format!("x coordinate of vertex {v}"), vline)?;
        let (l, t) = take(&mut pos);
        let y = coord(t, &format!("y coordinate of vertex {v}"), l)?;
        let (l, t) = take(&mut pos);
        let z = coord(t, &format!("z coordinate of vertex {v}"), l)?;
        if l != vline {
            return Err(MeshError::at_line(
                format!("vertex {v} has fewer than 3 coordinates on its line"),
                vline,
            ));
        }
        skip_rest_of_line(&mut pos, vline);
        mesh.positions.push([x, y, z]);
    }
    let mut face = Vec::new();
    for f in 0..nf {
        let (fline, t) = take(&mut pos);
        let n = count(t, &format!("vertex count of face {f}"), fline)?;
        if n < 3 {
            return Err(MeshError::at_line(
                format!("face {f} has {n} vertices; a face needs at least 3"),
                fline,
            ));
        }
        face.clear();
        for _ in 0..n {
            let (l, t) = take(&mut pos);
            let i = count(t, &format!("vertex index of face {f}"), l)?;
            if i >= nv {
                return Err(MeshError::at_line(
                    format!("face {f} uses vertex {i}, but the file has {nv} vertices"),
                    l,
                ));
            }
            face.push(i as u32);
        }
        skip_rest_of_line(&mut pos, fline);
        push_fan(&mut mesh, &face);
    }
    Ok(mesh)
}
