//! Doo–Sabin subdivision of a polygon mesh and the tessellation of its limit surface.
//!
//! Doo–Sabin (1978) is the order-3 generalisation of the uniform biquadratic B-spline: on a
//! regular quad grid one step is the tensor product of Chaikin's corner cutting (new points
//! 9/16, 3/16, 3/16, 1/16 of a face's corners), so the limit is the biquadratic B-spline of
//! the grid; at an n-gon face or a vertex of valence n ≠ 4 it makes one extraordinary point,
//! where the limit is C1 (G1). One step: every face f of n corners gets a new corner point
//! `Σ_j α_ij v_j` per corner i, `α_ii = (n+5)/(4n)`, `α_ij = (3 + 2 cos(2π(i−j)/n))/(4n)`;
//! the new faces are one F-face per old face (its new corner points), one quad E-face per
//! interior edge, one V-face per interior vertex (the new points of its faces around it).
//! Boundary edges and vertices make no E- or V-face: along a boundary strip of quads that is
//! exactly Chaikin for an open polygon across the strip, so the limit there is still the
//! B-spline and it starts at the centroids of the boundary faces.
//!
//! Tessellation: the weights keep every F-face's centroid equal to its parent's (the α_ij of
//! a column sum to 1/n), so every face centroid at every level is a point of the limit
//! surface. After `k` steps the mesh of centroids — one vertex per face, one quad per
//! interior vertex (all valence 4 after one step) — has its vertices exactly on the limit,
//! samples a regular region at 2^k points per span (knot lines included), and an n-gon
//! face gives one vertex of valence n at the extraordinary point. There is no cheap exact
//! evaluator of the limit between those points; chord errors are measured against the
//! centroids of deeper levels (tests/cell.rs).

use crate::mesh::{norm, sub};
use std::f64::consts::TAU;

/// A polygon mesh with outward counter-clockwise faces, and a tag per face (the strut a
/// tube face belongs to, or `NO_TAG`) that subdivision hands down to F-faces and to E- and
/// V-faces whose parents all share it.
#[derive(Clone, Debug, Default)]
pub struct PolyMesh {
    pub pos: Vec<[f64; 3]>,
    pub faces: Vec<Vec<u32>>,
    pub tags: Vec<u32>,
}

/// Tag of a face that belongs to no single strut.
pub const NO_TAG: u32 = u32::MAX;

/// Sorted half-edges `(from, to, face, corner)`.
fn half_edges(m: &PolyMesh) -> Vec<(u32, u32, u32, u32)> {
    let mut he = Vec::with_capacity(m.faces.iter().map(|f| f.len()).sum());
    for (fi, f) in m.faces.iter().enumerate() {
        let n = f.len();
        for i in 0..n {
            he.push((f[i], f[(i + 1) % n], fi as u32, i as u32));
        }
    }
    he.sort_unstable();
    he
}

fn twin(he: &[(u32, u32, u32, u32)], a: u32, b: u32) -> Option<(u32, u32)> {
    let k = he.partition_point(|x| (x.0, x.1) < (b, a));
    match he.get(k) {
        Some(x) if x.0 == b && x.1 == a => Some((x.2, x.3)),
        _ => None,
    }
}

/// Around every vertex, its faces with the vertex's corner index in each, in
/// counter-clockwise order seen from outside; `None` for a boundary vertex (or an unused
/// one).
pub fn vertex_cycles(m: &PolyMesh) -> Vec<Option<Vec<(u32, u32)>>> {
    let he = half_edges(m);
    let mut first: Vec<Option<(u32, u32)>> = vec![None; m.pos.len()];
    for (fi, f) in m.faces.iter().enumerate() {
        for (i, &v) in f.iter().enumerate() {
            if first[v as usize].is_none() {
                first[v as usize] = Some((fi as u32, i as u32));
            }
        }
    }
    let mut out = Vec::with_capacity(m.pos.len());
    for start in first {
        let Some(start) = start else {
            out.push(None);
            continue;
        };
        // From face f where v is corner i (edge v → b), the twin b → v lies in face g with
        // v at the corner after b: that step turns clockwise, so the cycle is reversed.
        let mut cyc = vec![start];
        let mut cur = start;
        let mut closed = false;
        for _ in 0..m.faces.len() + 1 {
            let f = &m.faces[cur.0 as usize];
            let n = f.len() as u32;
            let (v, b) = (f[cur.1 as usize], f[((cur.1 + 1) % n) as usize]);
            match twin(&he, v, b) {
                Some((g, j)) => {
                    let ng = m.faces[g as usize].len() as u32;
                    let next = (g, (j + 1) % ng);
                    if next == start {
                        closed = true;
                        break;
                    }
                    cyc.push(next);
                    cur = next;
                }
                None => break,
            }
        }
        if closed {
            cyc.reverse();
            out.push(Some(cyc));
        } else {
            out.push(None);
        }
    }
    out
}

/// The Doo–Sabin weight of corner j in the new point of corner i of an n-gon.
pub fn weight(n: usize, i: usize, j: usize) -> f64 {
    let nf = n as f64;
    if i == j {
        (nf + 5.0) / (4.0 * nf)
    } else {
        let d = (i as f64 - j as f64) * TAU / nf;
        (3.0 + 2.0 * d.cos()) / (4.0 * nf)
    }
}

/// One Doo–Sabin step.
pub fn subdivide(m: &PolyMesh) -> PolyMesh {
    let mut base = Vec::with_capacity(m.faces.len());
    let mut pos = Vec::new();
    for f in &m.faces {
        base.push(pos.len() as u32);
        let n = f.len();
        // Weights depend only on n and i − j; build the row once per corner.
        for i in 0..n {
            let mut p = [0.0; 3];
            for (j, &v) in f.iter().enumerate() {
                let w = weight(n, i, j);
                let q = m.pos[v as usize];
                for d in 0..3 {
                    p[d] += w * q[d];
                }
            }
            pos.push(p);
        }
    }
    let w = |f: u32, i: u32| base[f as usize] + i;
    let mut faces = Vec::new();
    let mut tags = Vec::new();
    for (fi, f) in m.faces.iter().enumerate() {
        faces.push((0..f.len() as u32).map(|i| w(fi as u32, i)).collect());
        tags.push(m.tags[fi]);
    }
    let he = half_edges(m);
    for &(a, b, f, i) in &he {
        if a > b {
            continue;
        }
        if let Some((g, j)) = twin(&he, a, b) {
            let nf = m.faces[f as usize].len() as u32;
            let ng = m.faces[g as usize].len() as u32;
            faces.push(vec![
                w(f, (i + 1) % nf),
                w(f, i),
                w(g, (j + 1) % ng),
                w(g, j),
            ]);
            let (tf, tg) = (m.tags[f as usize], m.tags[g as usize]);
            tags.push(if tf == tg { tf } else { NO_TAG });
        }
    }
    for cyc in vertex_cycles(m).into_iter().flatten() {
        faces.push(cyc.iter().map(|&(f, i)| w(f, i)).collect());
        let t0 = m.tags[cyc[0].0 as usize];
        let same = cyc.iter().all(|&(f, _)| m.tags[f as usize] == t0);
        tags.push(if same { t0 } else { NO_TAG });
    }
    PolyMesh { pos, faces, tags }
}

pub fn centroid(m: &PolyMesh, f: usize) -> [f64; 3] {
    let face = &m.faces[f];
    let mut c = [0.0; 3];
    for &v in face {
        let q = m.pos[v as usize];
        for d in 0..3 {
            c[d] += q[d];
        }
    }
    let s = 1.0 / face.len() as f64;
    [c[0] * s, c[1] * s, c[2] * s]
}

/// The centroid mesh of `m`: vertex `f` is the centroid of face `f`, one polygon per
/// interior vertex (its faces counter-clockwise), and per face whether it touches the
/// boundary (those centroids are the open rim of the centroid mesh).
pub struct Dual {
    pub pos: Vec<[f64; 3]>,
    pub polys: Vec<Vec<u32>>,
    pub on_boundary: Vec<bool>,
}

pub fn dual(m: &PolyMesh) -> Dual {
    let pos = (0..m.faces.len()).map(|f| centroid(m, f)).collect();
    let polys: Vec<Vec<u32>> = vertex_cycles(m)
        .into_iter()
        .flatten()
        .map(|c| c.iter().map(|&(f, _)| f).collect())
        .collect();
    let he = half_edges(m);
    let mut on_boundary = vec![false; m.faces.len()];
    for &(a, b, f, _) in &he {
        if twin(&he, a, b).is_none() {
            on_boundary[f as usize] = true;
        }
    }
    Dual {
        pos,
        polys,
        on_boundary,
    }
}

/// Split a polygon of `pos` into triangles: a quad along its shorter diagonal (the one
/// closer to the surface for a convex patch), anything else as a fan from its first corner.
pub fn triangulate(pos: &[[f64; 3]], poly: &[u32], out: &mut Vec<[u32; 3]>) {
    if poly.len() == 4 {
        let d02 = norm(sub(pos[poly[0] as usize], pos[poly[2] as usize]));
        let d13 = norm(sub(pos[poly[1] as usize], pos[poly[3] as usize]));
        if d02 <= d13 {
            out.push([poly[0], poly[1], poly[2]]);
            out.push([poly[0], poly[2], poly[3]]);
        } else {
            out.push([poly[1], poly[2], poly[3]]);
            out.push([poly[1], poly[3], poly[0]]);
        }
    } else {
        for i in 1..poly.len() - 1 {
            out.push([poly[0], poly[i], poly[i + 1]]);
        }
    }
}

/// Largest second difference of the mesh: within every face (consecutive corners) and
/// across every valence-4 vertex (opposite neighbours). On a regular grid these are the
/// control net's second differences in u, v and the mixed direction, which bound the
/// second derivatives of the limit; each step divides them by 4.
pub fn max_second_difference(m: &PolyMesh) -> f64 {
    let mut worst: f64 = 0.0;
    let d2 = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        norm([
            a[0] - 2.0 * b[0] + c[0],
            a[1] - 2.0 * b[1] + c[1],
            a[2] - 2.0 * b[2] + c[2],
        ])
    };
    for f in &m.faces {
        let n = f.len();
        for i in 0..n {
            let p = |k: usize| m.pos[f[k % n] as usize];
            worst = worst.max(d2(p(i), p(i + 1), p(i + 2)));
        }
    }
    for (v, cyc) in vertex_cycles(m).into_iter().enumerate() {
        let Some(cyc) = cyc else { continue };
        if cyc.len() != 4 {
            continue;
        }
        let nb: Vec<[f64; 3]> = cyc
            .iter()
            .map(|&(f, i)| {
                let face = &m.faces[f as usize];
                m.pos[face[(i as usize + 1) % face.len()] as usize]
            })
            .collect();
        let c = m.pos[v];
        worst = worst.max(d2(nb[0], c, nb[2])).max(d2(nb[1], c, nb[3]));
    }
    worst
}

/// The measured chord error of the centroid mesh of `coarse` (triangulated as
/// `triangulate` does), at the limit points `fine = subdivide(coarse)` gives for free: the
/// centroid of the E-face of a coarse edge is the limit point at the middle of the centroid
/// mesh's edge between the edge's two faces, the centroid of the V-face of a coarse vertex
/// the limit point inside that vertex's polygon. Returns the largest distance from those
/// points to the centroid mesh's edge midpoints and polygons: the error where a facet is
/// farthest from its corners (its corners are exact limit points).
pub fn measured_dual_error(coarse: &PolyMesh, fine: &PolyMesh) -> f64 {
    // Which coarse face every fine point comes from (the points are per face, in order).
    let mut parent = Vec::with_capacity(fine.pos.len());
    for (f, face) in coarse.faces.iter().enumerate() {
        parent.extend(std::iter::repeat_n(f as u32, face.len()));
    }
    let cen: Vec<[f64; 3]> = (0..coarse.faces.len())
        .map(|f| centroid(coarse, f))
        .collect();
    let mut worst: f64 = 0.0;
    let mut tris = Vec::new();
    for (g, face) in fine.faces.iter().enumerate() {
        let ps: Vec<u32> = face.iter().map(|&v| parent[v as usize]).collect();
        if ps.iter().all(|&p| p == ps[0]) {
            continue; // an F-face: its centroid is the coarse face's, a mesh vertex
        }
        let q = centroid(fine, g);
        if face.len() == 4 && ps[0] == ps[1] && ps[2] == ps[3] {
            // An E-face: the midpoint of the dual edge between its two faces.
            let (a, b) = (cen[ps[0] as usize], cen[ps[2] as usize]);
            let mid = [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ];
            worst = worst.max(norm(sub(q, mid)));
        } else {
            // A V-face: its corners' faces are the vertex's dual polygon, in order.
            tris.clear();
            triangulate(&cen, &ps, &mut tris);
            let d = tris
                .iter()
                .map(|t| point_triangle_distance(q, t.map(|v| cen[v as usize])))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    worst
}

/// Distance from `q` to the triangle `t` (its closest point by `verify::distance`).
pub fn point_triangle_distance(q: [f64; 3], t: [[f64; 3]; 3]) -> f64 {
    norm(sub(q, crate::verify::distance::closest_on_triangle(q, t)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::bspline::periodic_basis;

    /// A regular grid, open in u (rows), periodic in v (columns): a wavy tube.
    fn tube(rows: usize, cols: usize) -> PolyMesh {
        let mut pos = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let a = c as f64 * TAU / cols as f64;
                let rad = 1.0 + 0.3 * (r as f64 * 1.3).sin() + 0.1 * (3.0 * a).cos();
                pos.push([
                    rad * a.cos(),
                    rad * a.sin(),
                    r as f64 + 0.2 * (2.0 * a).sin(),
                ]);
            }
        }
        let mut faces = Vec::new();
        for r in 0..rows - 1 {
            for c in 0..cols {
                let c1 = (c + 1) % cols;
                let id = |r: usize, c: usize| (r * cols + c) as u32;
                faces.push(vec![id(r, c), id(r, c1), id(r + 1, c1), id(r + 1, c)]);
            }
        }
        let tags = vec![0; faces.len()];
        PolyMesh { pos, faces, tags }
    }

    /// The uniform biquadratic B-spline of the grid at knot-unit parameters (u from the
    /// midpoint of rows 0 and 1, v from the midpoint of columns 0 and 1).
    fn bspline(m: &PolyMesh, rows: usize, cols: usize, u: f64, v: f64) -> [f64; 3] {
        let (iu, iv) = (u.floor() as usize, v.floor() as usize);
        let (iu, tu) = if iu >= rows - 2 {
            (rows - 3, 1.0)
        } else {
            (iu, u - iu as f64)
        };
        let bu = periodic_basis(tu)[0];
        let bv = periodic_basis(v - iv as f64)[0];
        let mut p = [0.0; 3];
        for a in 0..3 {
            for b in 0..3 {
                let q = m.pos[(iu + a) * cols + (iv + b) % cols];
                for d in 0..3 {
                    p[d] += bu[a] * bv[b] * q[d];
                }
            }
        }
        p
    }

    #[test]
    fn weights_sum_to_one_and_match_chaikin_on_quads() {
        for n in 3..10 {
            for i in 0..n {
                let s: f64 = (0..n).map(|j| weight(n, i, j)).sum();
                assert!((s - 1.0).abs() < 1e-15);
                // Column sums 1/n: the new face keeps the old centroid.
                let c: f64 = (0..n).map(|j| weight(n, j, i)).sum();
                assert!((c - 1.0).abs() < 1e-15);
            }
        }
        let w: Vec<f64> = (0..4).map(|j| weight(4, 0, j)).collect();
        let want = [9.0 / 16.0, 3.0 / 16.0, 1.0 / 16.0, 3.0 / 16.0];
        for j in 0..4 {
            assert!((w[j] - want[j]).abs() < 1e-15, "{w:?}");
        }
    }

    #[test]
    fn regular_grid_is_the_biquadratic_bspline() {
        let (rows, cols) = (5, 7);
        let m0 = tube(rows, cols);
        let mut m = m0.clone();
        for k in 1..=3 {
            m = subdivide(&m);
            let d = dual(&m);
            let s = (1usize << k) as f64;
            // Every centroid is on the B-spline; find its parameter by brute force over the
            // level-k sample lattice (u from the rim knot, 2^k per span).
            let nu = (rows - 2) * (1 << k);
            let nv = cols * (1 << k);
            let mut hit = vec![false; (nu + 1) * nv];
            for p in &d.pos {
                let mut best = (f64::INFINITY, 0);
                for a in 0..=nu {
                    for b in 0..nv {
                        let q = bspline(&m0, rows, cols, a as f64 / s, b as f64 / s);
                        let e = norm(sub(*p, q));
                        if e < best.0 {
                            best = (e, a * nv + b);
                        }
                    }
                }
                assert!(
                    best.0 < 1e-13,
                    "level {k}: centroid {best:?} off the spline"
                );
                hit[best.1] = true;
            }
            assert!(
                hit.iter().all(|&h| h),
                "level {k}: every sample is a centroid"
            );
            assert_eq!(d.pos.len(), (nu + 1) * nv);
            // Boundary centroids lie on the two rim knot lines.
            assert_eq!(d.on_boundary.iter().filter(|&&b| b).count(), 2 * nv);
        }
    }

    #[test]
    fn centroids_are_kept_and_euler_holds() {
        // A cube: 6 quads, every vertex of valence 3 (extraordinary).
        let pos = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ];
        let faces = vec![
            vec![0, 3, 2, 1],
            vec![4, 5, 6, 7],
            vec![0, 1, 5, 4],
            vec![1, 2, 6, 5],
            vec![2, 3, 7, 6],
            vec![3, 0, 4, 7],
        ];
        let m0 = PolyMesh {
            pos,
            faces,
            tags: vec![NO_TAG; 6],
        };
        let m1 = subdivide(&m0);
        // F + E + V = 6 + 12 + 8 faces; 24 vertices, 48 edges: χ = 2.
        assert_eq!(m1.faces.len(), 26);
        assert_eq!(m1.pos.len(), 24);
        let edges: usize = m1.faces.iter().map(|f| f.len()).sum::<usize>() / 2;
        assert_eq!(m1.pos.len() + m1.faces.len() - edges, 2);
        for f in 0..6 {
            let (a, b) = (centroid(&m0, f), centroid(&m1, f));
            assert!(norm(sub(a, b)) < 1e-15);
        }
        // Closed and consistently oriented: every half-edge has its twin.
        let he = half_edges(&m1);
        assert!(he.iter().all(|&(a, b, _, _)| twin(&he, a, b).is_some()));
        assert!(vertex_cycles(&m1)
            .iter()
            .all(|c| c.as_ref().map(|c| c.len()) == Some(4)));
    }
}
