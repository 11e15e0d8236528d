//! The BVH over a mesh's triangles (obvhs, PLOC build): candidate pairs for the
//! self-intersection test and neighbourhoods for proximity queries.
//!
//! obvhs stores f32 boxes, while positions are f64. Every box is rounded outward (its
//! minimum down, its maximum up, to the neighbouring f32 when the cast rounded the wrong
//! way), so a box always contains its f64 triangle and an f32 overlap test never misses a
//! pair that the exact f64 test would accept. The BVH only narrows candidates; every
//! decision is made on the f64 coordinates.

use crate::mesh::Mesh;
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::ploc::{PlocBuilder, PlocSearchDistance, SortPrecision};

/// Leaves hold up to this many triangles: fewer nodes (memory) at a small traversal cost.
const MAX_PRIMS_PER_LEAF: u32 = 4;

/// The largest f32 not above `x`.
pub fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x {
        next_toward_neg_inf(f)
    } else {
        f
    }
}

/// The smallest f32 not below `x`.
pub fn f32_up(x: f64) -> f32 {
    -f32_down(-x)
}

fn next_toward_neg_inf(f: f32) -> f32 {
    if f.is_nan() || f == f32::NEG_INFINITY {
        f
    } else if f == 0.0 {
        -f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}

/// The f64 box `[min, max]` of triangle `t`.
pub fn tri_box(mesh: &Mesh, t: usize) -> [[f64; 3]; 2] {
    let [a, b, c] = mesh.triangle_points(t);
    let mut lo = a;
    let mut hi = a;
    for p in [b, c] {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [lo, hi]
}

/// A box grown by `margin` on every side, rounded outward to f32.
pub fn padded(b: [[f64; 3]; 2], margin: f64) -> Aabb {
    Aabb::new(
        Vec3A::new(
            f32_down(b[0][0] - margin),
            f32_down(b[0][1] - margin),
            f32_down(b[0][2] - margin),
        ),
        Vec3A::new(
            f32_up(b[1][0] + margin),
            f32_up(b[1][1] + margin),
            f32_up(b[1][2] + margin),
        ),
    )
}

/// Closed f64 box overlap (touching boxes overlap).
pub fn boxes_overlap(a: &[[f64; 3]; 2], b: &[[f64; 3]; 2], margin: f64) -> bool {
    (0..3).all(|k| a[0][k] - margin <= b[1][k] && b[0][k] - margin <= a[1][k])
}

/// A BVH over some of a mesh's triangles.
pub struct TriangleBvh {
    bvh: Bvh2,
    /// Leaves refer to positions in this list (obvhs' leaf collapse expects primitive
    /// indices `0..n`); it maps them back to triangle numbers.
    ids: Vec<u32>,
}

impl TriangleBvh {
    /// Build over the triangles `ids` (each box grown by `margin`, which proximity queries
    /// use; self-intersection uses 0).
    pub fn build(mesh: &Mesh, ids: Vec<u32>, margin: f64) -> TriangleBvh {
        if ids.is_empty() {
            return TriangleBvh {
                bvh: Bvh2::default(),
                ids,
            };
        }
        // PLOC pairs `aabbs[i]` with index `i`.
        let aabbs: Vec<Aabb> = ids
            .iter()
            .map(|&t| padded(tri_box(mesh, t as usize), margin))
            .collect();
        let mut bvh = PlocBuilder::with_capacity(ids.len()).build(
            PlocSearchDistance::Minimum,
            &aabbs,
            (0..ids.len() as u32).collect(),
            SortPrecision::U64,
            0,
        );
        drop(aabbs);
        obvhs::bvh2::leaf_collapser::collapse(&mut bvh, MAX_PRIMS_PER_LEAF, 1.0);
        TriangleBvh { bvh, ids }
    }

    /// Call `f(t)` for every triangle whose (padded) box meets `query`; `f` returns false
    /// to stop. Order is the BVH's traversal order: callers sort what they keep.
    pub fn for_each_candidate(&self, query: Aabb, mut f: impl FnMut(u32) -> bool) {
        self.bvh.aabb_traverse(query, |bvh, node| {
            let n = &bvh.nodes[node as usize];
            for k in n.first_index..n.first_index + n.prim_count {
                if !f(self.ids[bvh.primitive_indices[k as usize] as usize]) {
                    return false;
                }
            }
            true
        });
    }
}
