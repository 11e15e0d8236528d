//! Self-intersection.
//!
//! **Invariant:** no two triangles meet except in what they share: triangles with no common
//! vertex do not touch at all, triangles with a common vertex meet only there, triangles
//! with a common edge only along it (CGAL's `does_self_intersect` definition). Decided
//! exactly (`exact::intersect_beyond_shared`, on `robust` orientation signs) for the
//! candidate pairs whose boxes overlap in the BVH. Degenerate triangles are left out: they
//! are reported by their own check.
//!
//! Candidates come from a parallel self-join of the BVH; the intersecting pairs are sorted,
//! so the list is the same for any thread count.

use crate::mesh::Mesh;
use crate::verify::bvh::{boxes_overlap, tri_box, TriangleBvh};
use crate::verify::exact::intersect_beyond_shared;

pub struct SelfIntersection {
    /// Intersecting pairs `(a, b)`, `a < b`, sorted.
    pub pairs: Vec<(u32, u32)>,
}

impl SelfIntersection {
    /// `skip[t]` marks triangles to leave out (degenerate ones).
    pub fn check(mesh: &Mesh, skip: &[bool]) -> Self {
        let ids: Vec<u32> = (0..mesh.triangles.len() as u32)
            .filter(|&t| !skip[t as usize])
            .collect();
        let bvh = TriangleBvh::build(mesh, ids.clone(), 0.0);
        drop(ids);
        let pairs = bvh.self_pairs(&|a, b| {
            let (a, b) = (a as usize, b as usize);
            boxes_overlap(&tri_box(mesh, a), &tri_box(mesh, b), 0.0)
                && intersect_beyond_shared(
                    mesh.triangles[a],
                    mesh.triangle_points(a),
                    mesh.triangles[b],
                    mesh.triangle_points(b),
                )
        });
        SelfIntersection { pairs }
    }
}
