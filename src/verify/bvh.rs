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
use rayon::prelude::*;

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

/// Below this depth of the self-join, work is split between threads with `rayon::join`;
/// deeper, it runs sequentially (tasks small enough that splitting costs more than it
/// gains).
const PARALLEL_DEPTH: usize = 12;

/// A BVH over some of a mesh's triangles.
pub struct TriangleBvh {
    bvh: Bvh2,
    /// Each primitive's own padded box, by position in `ids` (leaves hold several).
    boxes: Vec<Aabb>,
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
                boxes: Vec::new(),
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
        obvhs::bvh2::leaf_collapser::collapse(&mut bvh, MAX_PRIMS_PER_LEAF, 1.0);
        TriangleBvh {
            bvh,
            boxes: aabbs,
            ids,
        }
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

impl TriangleBvh {
    /// Every unordered pair of distinct primitives whose padded boxes overlap, passed to
    /// `test(a, b)` (triangle numbers, `a < b`); the pairs for which it returns true come
    /// back sorted. A simultaneous descent of the tree against itself (each overlapping
    /// node pair visited once) rather than one query per triangle; the top levels run in
    /// parallel. The sort makes the result independent of the schedule.
    pub fn self_pairs(&self, test: &(impl Fn(u32, u32) -> bool + Sync)) -> Vec<(u32, u32)> {
        if self.bvh.nodes.is_empty() {
            return Vec::new();
        }
        let mut out = self.self_join(0, 0, test);
        out.par_sort_unstable();
        out
    }

    fn leaf_prims(&self, node: usize) -> std::ops::Range<usize> {
        let n = &self.bvh.nodes[node];
        n.first_index as usize..(n.first_index + n.prim_count) as usize
    }

    fn emit(
        &self,
        pa: usize,
        pb: usize,
        test: &impl Fn(u32, u32) -> bool,
        out: &mut Vec<(u32, u32)>,
    ) {
        let ia = self.bvh.primitive_indices[pa] as usize;
        let ib = self.bvh.primitive_indices[pb] as usize;
        if !self.boxes[ia].intersect_aabb(&self.boxes[ib]) {
            return;
        }
        let (a, b) = (self.ids[ia], self.ids[ib]);
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        if test(a, b) {
            out.push((a, b));
        }
    }

    fn self_join(
        &self,
        node: usize,
        depth: usize,
        test: &(impl Fn(u32, u32) -> bool + Sync),
    ) -> Vec<(u32, u32)> {
        let n = &self.bvh.nodes[node];
        if n.is_leaf() {
            let mut out = Vec::new();
            let r = self.leaf_prims(node);
            for pa in r.clone() {
                for pb in pa + 1..r.end {
                    self.emit(pa, pb, test, &mut out);
                }
            }
            return out;
        }
        let (l, r) = (n.first_index as usize, n.first_index as usize + 1);
        if depth < PARALLEL_DEPTH {
            let ((mut a, b), c) = rayon::join(
                || {
                    rayon::join(
                        || self.self_join(l, depth + 1, test),
                        || self.self_join(r, depth + 1, test),
                    )
                },
                || self.cross_join_par(l, r, depth + 1, test),
            );
            a.extend(b);
            a.extend(c);
            a
        } else {
            let mut out = self.self_join(l, depth + 1, test);
            out.extend(self.self_join(r, depth + 1, test));
            self.cross_join(l, r, test, &mut out);
            out
        }
    }

    fn cross_join_par(
        &self,
        a: usize,
        b: usize,
        depth: usize,
        test: &(impl Fn(u32, u32) -> bool + Sync),
    ) -> Vec<(u32, u32)> {
        let (na, nb) = (&self.bvh.nodes[a], &self.bvh.nodes[b]);
        if depth >= PARALLEL_DEPTH || na.is_leaf() || nb.is_leaf() {
            let mut out = Vec::new();
            self.cross_join(a, b, test, &mut out);
            return out;
        }
        if !na.aabb().intersect_aabb(nb.aabb()) {
            return Vec::new();
        }
        let (a0, a1) = (na.first_index as usize, na.first_index as usize + 1);
        let (b0, b1) = (nb.first_index as usize, nb.first_index as usize + 1);
        let ((mut x, y), (z, w)) = rayon::join(
            || {
                rayon::join(
                    || self.cross_join_par(a0, b0, depth + 1, test),
                    || self.cross_join_par(a0, b1, depth + 1, test),
                )
            },
            || {
                rayon::join(
                    || self.cross_join_par(a1, b0, depth + 1, test),
                    || self.cross_join_par(a1, b1, depth + 1, test),
                )
            },
        );
        x.extend(y);
        x.extend(z);
        x.extend(w);
        x
    }

    fn cross_join(
        &self,
        a: usize,
        b: usize,
        test: &impl Fn(u32, u32) -> bool,
        out: &mut Vec<(u32, u32)>,
    ) {
        let (na, nb) = (&self.bvh.nodes[a], &self.bvh.nodes[b]);
        if !na.aabb().intersect_aabb(nb.aabb()) {
            return;
        }
        match (na.is_leaf(), nb.is_leaf()) {
            (true, true) => {
                for pa in self.leaf_prims(a) {
                    for pb in self.leaf_prims(b) {
                        self.emit(pa, pb, test, out);
                    }
                }
            }
            (true, false) => {
                let c = nb.first_index as usize;
                self.cross_join(a, c, test, out);
                self.cross_join(a, c + 1, test, out);
            }
            (false, true) => {
                let c = na.first_index as usize;
                self.cross_join(c, b, test, out);
                self.cross_join(c + 1, b, test, out);
            }
            (false, false) => {
                // Descend the bigger box first: fewer, tighter pairs.
                if na.aabb().half_area() >= nb.aabb().half_area() {
                    let c = na.first_index as usize;
                    self.cross_join(c, b, test, out);
                    self.cross_join(c + 1, b, test, out);
                } else {
                    let c = nb.first_index as usize;
                    self.cross_join(a, c, test, out);
                    self.cross_join(a, c + 1, test, out);
                }
            }
        }
    }
}
