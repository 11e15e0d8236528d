//! Self-intersection.
//!
//! **Invariant:** no two triangles meet except in what they share: triangles with no common
//! vertex do not touch at all, triangles with a common vertex meet only there, triangles
//! with a common edge only along it (CGAL's `does_self_intersect` definition). Decided
//! exactly (`exact::intersect_beyond_shared`, on `robust` orientation signs) for the
//! candidate pairs whose boxes overlap in the BVH. Degenerate triangles are left out: they
//! are reported by their own check.
//!
//! Parallel over triangles in fixed blocks; each block's pairs are sorted, and blocks are
//! concatenated in order, so the list is sorted and the same for any thread count.

use crate::mesh::Mesh;
use crate::verify::bvh::{boxes_overlap, padded, tri_box, TriangleBvh};
use crate::verify::exact::intersect_beyond_shared;
use rayon::prelude::*;

/// Triangles per parallel work item.
const BLOCK: usize = 2048;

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
        let pairs = ids
            .par_chunks(BLOCK)
            .map(|block| {
                let mut found = Vec::new();
                let mut cand = Vec::new();
                for &a in block {
                    let ba = tri_box(mesh, a as usize);
                    cand.clear();
                    bvh.for_each_candidate(padded(ba, 0.0), |b| {
                        if b > a {
                            cand.push(b);
                        }
                        true
                    });
                    cand.sort_unstable();
                    let ta = mesh.triangles[a as usize];
                    let pa = mesh.triangle_points(a as usize);
                    for &b in &cand {
                        if !boxes_overlap(&ba, &tri_box(mesh, b as usize), 0.0) {
                            continue;
                        }
                        let tb = mesh.triangles[b as usize];
                        if intersect_beyond_shared(ta, pa, tb, mesh.triangle_points(b as usize)) {
                            found.push((a, b));
                        }
                    }
                }
                found
            })
            .collect::<Vec<_>>()
            .concat();
        SelfIntersection { pairs }
    }
}
