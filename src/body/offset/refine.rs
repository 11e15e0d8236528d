//! Local refinement of a contour where its triangles are not proven in the band: at the
//! creases of the offset surface (inward at convex edges of the input, outward at concave
//! ones) a grid coarse enough for the smooth parts cuts the corner by about its spacing.
//! Each such triangle has its longest edge split at a new vertex on the level (the edge's
//! midpoint moved along the distance gradient to `u = c`), its neighbours across split
//! edges split with it by the red–green patterns (one, two or three split edges), so the
//! mesh stays closed, manifold and consistently oriented; rounds repeat until every
//! triangle is proven in the band or the round budget is spent.
//!
//! Moving vertices off the grid's edges gives up the contour's proof of being free of
//! self-intersections, so a refined mesh is kept only when the verifier passes it (the
//! caller falls back to a uniform grid fine enough for the creases).
//!
//! Deterministic: split edges are sorted, their vertices computed in parallel and collected
//! in that order, triangles rebuilt in their order.

use super::{triangle_band, Field, Vertex};
use crate::mesh::{norm, sub};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// Rounds of splitting before the refinement gives up (each halves a bad triangle's area).
pub const ROUNDS: usize = 14;

/// Refine `tris` over `verts` (new vertices appended) until every triangle is proven in
/// `want`; `c` is the contoured level and `near_in` whether points nearer than `c` are in
/// the offset solid. `None` when the rounds run out first, or when the triangles would
/// exceed `cap` (a grid too coarse for the surface rather than creases to sharpen: the
/// caller's finer grid is then cheaper; the cap also bounds the memory).
pub fn refine(
    field: &Field,
    verts: &mut Vec<Vertex>,
    tris: Vec<[u32; 3]>,
    want: (f64, f64),
    (c, near_in): (f64, bool),
    cap: usize,
) -> Option<Vec<[u32; 3]>> {
    let fits = |b: [f64; 2]| b[0] >= want.0 && b[1] <= want.1;
    let mut tris = tris;
    let mut ok: Vec<bool> = tris
        .par_iter()
        .map(|t| fits(triangle_band(field, t.map(|i| &verts[i as usize]), want)))
        .collect();
    let mut seen: HashSet<[u64; 3]> = verts.iter().map(|v| v.x.map(f64::to_bits)).collect();
    for _ in 0..ROUNDS {
        let mut split: Vec<(u32, u32)> = tris
            .iter()
            .zip(&ok)
            .filter(|(_, &ok)| !ok)
            .map(|(t, _)| longest_edge(verts, *t))
            .collect();
        if split.is_empty() {
            return Some(without_needles(verts, tris));
        }
        split.sort_unstable();
        split.dedup();
        if tris.len() + 3 * split.len() > cap {
            return None;
        }
        let mids: Vec<Option<Vertex>> = split
            .par_iter()
            .map(|&(a, b)| on_level(field, &verts[a as usize], &verts[b as usize], c, near_in))
            .collect();
        // A new vertex must not land on another (two midpoints moved along the same normal
        // onto one point of a crease): then the edge's plain midpoint, or no split.
        let mut kept = Vec::with_capacity(split.len());
        let mut mids_kept = Vec::with_capacity(split.len());
        for (&(a, b), v) in split.iter().zip(mids) {
            let mid = || {
                let x = std::array::from_fn(|k| {
                    0.5 * (verts[a as usize].x[k] + verts[b as usize].x[k])
                });
                Vertex::at(field, x, near_in)
            };
            let v = v
                .filter(|v| !seen.contains(&v.x.map(f64::to_bits)))
                .unwrap_or_else(mid);
            if seen.insert(v.x.map(f64::to_bits)) {
                kept.push((a, b));
                mids_kept.push(v);
            }
        }
        if kept.is_empty() {
            return None;
        }
        let split = kept;
        let mids = mids_kept;
        let base = verts.len() as u32;
        let id: HashMap<(u32, u32), u32> = split
            .iter()
            .enumerate()
            .map(|(k, &e)| (e, base + k as u32))
            .collect();
        verts.extend(mids);
        let mut next = Vec::with_capacity(tris.len() + 3 * split.len());
        let mut next_ok = Vec::with_capacity(next.capacity());
        let mut fresh = Vec::new();
        for (t, &was) in tris.iter().zip(&ok) {
            let before = next.len();
            split_triangle(verts, *t, &id, &mut next);
            if next.len() == before + 1 {
                next_ok.push(was);
            } else {
                fresh.extend(before..next.len());
                next_ok.extend(std::iter::repeat_n(false, next.len() - before));
            }
        }
        let bands: Vec<bool> = fresh
            .par_iter()
            .map(|&i| {
                fits(triangle_band(
                    field,
                    next[i].map(|v| &verts[v as usize]),
                    want,
                ))
            })
            .collect();
        for (&i, b) in fresh.iter().zip(bands) {
            next_ok[i] = b;
        }
        tris = next;
        ok = next_ok;
    }
    ok.iter().all(|&b| b).then(|| without_needles(verts, tris))
}

/// Splits put new vertices on the level; along a straight crease three of them can be
/// collinear and make a triangle of no area. Such needles are flipped into their
/// neighbours (`boolean::swap_needles`): the two triangles become the halves of the
/// neighbour split at the needle's apex, the same points, so still proven in the band.
fn without_needles(verts: &[Vertex], tris: Vec<[u32; 3]>) -> Vec<[u32; 3]> {
    let extent = verts
        .iter()
        .flat_map(|v| v.x)
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let mut m = crate::mesh::Mesh::new();
    m.positions = verts.iter().map(|v| v.x).collect();
    m.triangles = tris;
    crate::body::boolean::swap_needles(&mut m, NEEDLE_REL * (1.0 + extent), &|_| false);
    m.triangles
}

/// A triangle whose apex is nearer its longest edge than this share of the coordinates'
/// extent is a needle: far below any tolerance, far above the rounding of the positions.
const NEEDLE_REL: f64 = 1e-9;

fn edge_key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The longest edge of `t` (ties: the lower key), as a sorted pair.
fn longest_edge(verts: &[Vertex], t: [u32; 3]) -> (u32, u32) {
    (0..3)
        .map(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let l = norm(sub(verts[a as usize].x, verts[b as usize].x));
            (l, edge_key(a, b))
        })
        .max_by(|x, y| x.0.total_cmp(&y.0).then(y.1.cmp(&x.1)))
        .map_or((t[0], t[1]), |(_, e)| e)
}

/// The triangles `t` becomes with the split edges of `id`, in its orientation.
fn split_triangle(
    verts: &[Vertex],
    t: [u32; 3],
    id: &HashMap<(u32, u32), u32>,
    out: &mut Vec<[u32; 3]>,
) {
    let m: [Option<u32>; 3] =
        std::array::from_fn(|k| id.get(&edge_key(t[k], t[(k + 1) % 3])).copied());
    match m.iter().filter(|x| x.is_some()).count() {
        0 => out.push(t),
        1 => {
            // Rotate so that the split edge is (t0, t1).
            let k = (0..3).find(|&k| m[k].is_some()).unwrap_or(0);
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let x = m[k].unwrap_or(a);
            out.push([a, x, c]);
            out.push([x, b, c]);
        }
        2 => {
            // Rotate so that the unsplit edge is (t2, t0): splits on (t0, t1) and (t1, t2).
            let k = (0..3).find(|&k| m[(k + 2) % 3].is_none()).unwrap_or(0);
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let (x, y) = (m[k].unwrap_or(a), m[(k + 1) % 3].unwrap_or(b));
            out.push([x, b, y]);
            // The quad (a, x, y, c) on its shorter diagonal.
            let d = |p: u32, q: u32| norm(sub(verts[p as usize].x, verts[q as usize].x));
            if d(a, y) <= d(x, c) {
                out.push([a, x, y]);
                out.push([a, y, c]);
            } else {
                out.push([a, x, c]);
                out.push([x, y, c]);
            }
        }
        _ => {
            let (a, b, c) = (t[0], t[1], t[2]);
            let [x, y, z] = m.map(|v| v.unwrap_or(a));
            out.push([a, x, z]);
            out.push([x, b, y]);
            out.push([z, y, c]);
            out.push([x, y, z]);
        }
    }
}

/// The point where `u = c` on the ray from the closest point of the midpoint of `a`–`b`
/// through it (regula falsi, Illinois), or `None` when the ray does not bracket the level.
fn on_level(field: &Field, a: &Vertex, b: &Vertex, c: f64, near_in: bool) -> Option<Vertex> {
    let m: [f64; 3] = std::array::from_fn(|k| 0.5 * (a.x[k] + b.x[k]));
    let reach = 4.0 * (c + norm(sub(a.x, b.x)));
    let at = field.closest(m, reach)?;
    let g = sub(m, at.q);
    let lg = norm(g);
    if lg <= 0.0 {
        return None;
    }
    let dir = g.map(|x| x / lg);
    // s is the distance from the closest point along the ray; u(s) − c changes sign
    // between s = c (u ≤ c there) and s = u_m when u_m > c, or beyond u_m when u_m < c.
    let u_at = |s: f64| -> f64 {
        let p: [f64; 3] = std::array::from_fn(|k| at.q[k] + s * dir[k]);
        field.closest(p, reach).map_or(reach, |x| x.u) - c
    };
    let (s0, s1) = if at.u >= c {
        (c, at.u)
    } else {
        (at.u, c + 2.0 * (c - at.u))
    };
    let (g0, g1) = (u_at(s0), u_at(s1));
    let tol = 1e-9 * (1.0 + c);
    let s = if g0.abs() <= tol {
        s0
    } else if g1.abs() <= tol {
        s1
    } else if g0 * g1 > 0.0 {
        return None;
    } else {
        super::illinois(&u_at, (s0, g0), (s1, g1), (tol, tol), 40)
    };
    let x: [f64; 3] = std::array::from_fn(|k| at.q[k] + s * dir[k]);
    if norm(sub(x, m)) > norm(sub(a.x, b.x)) {
        return None;
    }
    Some(Vertex::at(field, x, near_in))
}
