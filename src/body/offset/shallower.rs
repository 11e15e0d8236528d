//! An offset moved up from a deeper one: given the mesh of the offset of `M` by a larger
//! |d| on the same side, each of its vertices is moved along its vertex normal towards `M`
//! until its distance is the middle of the new band. Where the deeper offset is flat (a
//! face of `M` moved) the moved triangle is the new offset's exactly; near creases the
//! moved mesh may leave the band or cross itself: triangles not proven in the band are
//! split as a contour's are (`refine`), the result decimated (`settle`) and kept only when
//! the verifier passes it. A coarse band (the cut surface inside a skin wall) is met this way at the
//! cost of a few queries per vertex instead of a contour.

use super::{band, Field, Vertex};
use crate::body::shapes::Fit;
use crate::mesh::{cross, norm, sub, Mesh};
use rayon::prelude::*;

/// The refinement may multiply the deeper offset's triangles by this (its creases are
/// sharpened by a few splits each), plus `MIN_CAP`.
const GROWTH: usize = 16;
const MIN_CAP: usize = 100_000;

/// The offset of `mesh` by `d` within `tol` on the `fit` side, moved up from `deeper` (the
/// offset of `mesh` by a distance of the same sign and larger size), or `None` when the
/// moved mesh is not proven in the band or does not verify.
pub fn shallower(mesh: &Mesh, deeper: &Mesh, d: f64, tol: f64, fit: Fit) -> Option<Mesh> {
    if !(d.is_finite() && d != 0.0 && tol.is_finite() && tol > 0.0)
        || deeper.triangles.is_empty()
        || mesh.triangles.is_empty()
    {
        return None;
    }
    let (lo, hi) = band(d, tol, fit);
    let target = 0.5 * (lo + hi);
    let field = Field::new(mesh);
    // Outward normals of `deeper`: towards `M` for an inward offset, away for an outward.
    let mut normals = vec![[0.0f64; 3]; deeper.positions.len()];
    for t in 0..deeper.triangles.len() {
        let [a, b, c] = deeper.triangle_points(t);
        let n = cross(sub(b, a), sub(c, a));
        for &v in &deeper.triangles[t] {
            let s = &mut normals[v as usize];
            for k in 0..3 {
                s[k] += n[k];
            }
        }
    }
    let towards = if d < 0.0 { 1.0 } else { -1.0 };
    let near_in = d > 0.0;
    let mut verts: Vec<Vertex> = deeper
        .positions
        .par_iter()
        .zip(&normals)
        .map(|(&x, &n)| {
            let l = norm(n);
            (l > 0.0)
                .then(|| n.map(|c| towards * c / l))
                .and_then(|dir| moved(&field, x, dir, target, near_in))
        })
        .collect::<Option<Vec<_>>>()?;
    let tris = super::refine::refine(
        &field,
        &mut verts,
        deeper.triangles.clone(),
        (lo, hi),
        (target, near_in),
        GROWTH * deeper.triangles.len() + MIN_CAP,
    )?;
    super::settle(&field, &verts, &tris, (lo, hi), false).map(|(m, _)| m)
}

/// `x` moved along the unit vector `dir` (towards the surface) to where the distance is
/// `target` (regula falsi), with its closest point and side; `None` when that is not
/// bracketed within twice the distance to go.
fn moved(field: &Field, x: [f64; 3], dir: [f64; 3], target: f64, near_in: bool) -> Option<Vertex> {
    let reach = 4.0 * (target + 1.0);
    let u = |s: f64| -> f64 {
        let p: [f64; 3] = std::array::from_fn(|k| x[k] + s * dir[k]);
        field.closest(p, reach).map_or(reach, |c| c.u) - target
    };
    let g0 = u(0.0);
    if g0 <= 0.0 {
        return None;
    }
    let s1 = 2.0 * g0;
    let f1 = u(s1);
    if f1 > 0.0 {
        return None;
    }
    let tol = 1e-9 * (1.0 + target);
    let s = super::illinois(&u, (0.0, g0), (s1, f1), (tol, tol), 60);
    let p: [f64; 3] = std::array::from_fn(|k| x[k] + s * dir[k]);
    Some(Vertex::at(field, p, near_in))
}
