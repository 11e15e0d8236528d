//! The BVH over a mesh's triangles (obvhs, PLOC build): candidate pairs for the
//! self-intersection test and neighbourhoods for proximity queries.
//!
//! obvhs stores f32 boxes, while positions are f64. Every box is rounded outward (its
//! minimum down, its maximum up, to the neighbouring f32 when the cast rounded the wrong
//! way), so a box always contains its f64 triangle and an f32 overlap test never misses a
//! pair that the exact f64 test would accept. The BVH only narrows candidates; every
//! decision is made on the f64 coordinates.

use crate::mesh::Mesh;
use crate::progress::Weighted;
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

/// The power of two that brings `largest` (a coordinate magnitude) near 2^10.
fn bvh_scale(largest: f64) -> f64 {
    if !(largest.is_finite() && largest > 0.0) {
        return 1.0;
    }
    let e = ((largest.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    // In two factors so that each is a normal f64 (|10 − e| can pass 1023).
    let s = (10 - e).clamp(-2000, 2000);
    2f64.powi(s / 2) * 2f64.powi(s - s / 2)
}

/// A box times a power of two (exact unless it under- or overflows f64).
fn scaled(b: [[f64; 3]; 2], s: f64) -> [[f64; 3]; 2] {
    if s == 1.0 {
        return b;
    }
    b.map(|p| p.map(|x| x * s))
}

/// Closed f64 box overlap (touching boxes overlap).
pub fn boxes_overlap(a: &[[f64; 3]; 2], b: &[[f64; 3]; 2], margin: f64) -> bool {
    (0..3).all(|k| a[0][k] - margin <= b[1][k] && b[0][k] - margin <= a[1][k])
}

/// A BVH over some of a mesh's triangles.
///
/// Its f32 boxes are those of the triangles scaled by a power of two (`scale`, exact in
/// f64) that puts the largest coordinate near 2^10: obvhs' build computes surface areas
/// and Morton codes in f32, which overflow for coordinates past about 1e19 (degenerating
/// the tree) and lose every distinction for coordinates below about 1e-38. Queries are
/// scaled the same way.
pub struct TriangleBvh {
    bvh: Bvh2,
    scale: f64,
    /// Leaves refer to positions in this list (obvhs' leaf collapse expects primitive
    /// indices `0..n`); it maps them back to triangle numbers.
    ids: Vec<u32>,
}

impl TriangleBvh {
    /// Build over the triangles `ids` (each box grown by `margin`, which proximity queries
    /// use; self-intersection uses 0).
    pub fn build(mesh: &Mesh, ids: Vec<u32>, margin: f64) -> TriangleBvh {
        let mut largest = 0.0f64;
        for &t in &ids {
            let b = tri_box(mesh, t as usize);
            for x in b.iter().flatten() {
                largest = largest.max(x.abs());
            }
        }
        let scale = bvh_scale(largest + margin);
        let aabbs: Vec<Aabb> = ids
            .iter()
            .map(|&t| padded(scaled(tri_box(mesh, t as usize), scale), margin * scale))
            .collect();
        let mut bvh = Self::from_boxes(aabbs, ids);
        bvh.scale = scale;
        bvh
    }

    /// Build over f64 boxes, `boxes[i]` standing for primitive `ids[i]` (the skeleton's
    /// beams), scaled by a power of two as `build` does.
    pub fn over_boxes(boxes: &[[[f64; 3]; 2]], ids: Vec<u32>) -> TriangleBvh {
        let largest = boxes
            .iter()
            .flatten()
            .flatten()
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = bvh_scale(largest);
        let aabbs = boxes
            .iter()
            .map(|&b| padded(scaled(b, scale), 0.0))
            .collect();
        let mut bvh = Self::from_boxes(aabbs, ids);
        bvh.scale = scale;
        bvh
    }

    /// Build over arbitrary boxes, `aabbs[i]` standing for primitive `ids[i]` (the
    /// self-intersection test's corner arcs at a hub vertex).
    pub fn from_boxes(aabbs: Vec<Aabb>, ids: Vec<u32>) -> TriangleBvh {
        if ids.is_empty() {
            return TriangleBvh {
                bvh: Bvh2::default(),
                scale: 1.0,
                ids,
            };
        }
        // PLOC pairs `aabbs[i]` with index `i`.
        let mut bvh = PlocBuilder::with_capacity(ids.len()).build(
            PlocSearchDistance::Minimum,
            &aabbs,
            (0..ids.len() as u32).collect(),
            SortPrecision::U64,
            0,
        );
        obvhs::bvh2::leaf_collapser::collapse(&mut bvh, MAX_PRIMS_PER_LEAF, 1.0);
        drop(aabbs);
        TriangleBvh {
            bvh,
            scale: 1.0,
            ids,
        }
    }

    /// Call `f(t)` for every triangle whose (padded) box meets the f64 box `query`; `f`
    /// returns false to stop. Order is the BVH's traversal order: callers sort what they
    /// keep.
    pub fn for_each_candidate(&self, query: [[f64; 3]; 2], mut f: impl FnMut(u32) -> bool) {
        let query = padded(scaled(query, self.scale), 0.0);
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

/// Below this many tasks the top of the self-join is split further before the tasks run in
/// parallel (each task then walks its part of the tree with an explicit stack).
const PARALLEL_TASKS: usize = 256;

/// One unit of the self-join: all pairs within a subtree, or across two subtrees.
#[derive(Clone, Copy)]
enum Join {
    Within(u32),
    Across(u32, u32),
}

/// The lowest `cap` pairs seen, and how many were seen: what the self-join keeps instead of
/// every pair (a mesh of n identical triangles has n²/2 of them).
#[derive(Clone, Debug, Default)]
pub struct PairSample {
    /// Pairs counted.
    pub count: u64,
    /// The lowest pairs, at most `cap`, in no particular order until `sorted`.
    lowest: std::collections::BinaryHeap<(u32, u32)>,
    cap: usize,
}

impl PairSample {
    pub fn new(cap: usize) -> Self {
        PairSample {
            count: 0,
            lowest: std::collections::BinaryHeap::new(),
            cap,
        }
    }

    /// Count `p` and keep it if it is among the lowest `cap`.
    pub fn push(&mut self, p: (u32, u32)) {
        self.count += 1;
        self.keep(p);
    }

    /// Count `n` pairs of which `lowest` (ascending or not) are the candidates to keep.
    pub fn push_many(&mut self, n: u64, lowest: impl IntoIterator<Item = (u32, u32)>) {
        self.count += n;
        for p in lowest {
            self.keep(p);
        }
    }

    fn keep(&mut self, p: (u32, u32)) {
        if self.lowest.len() < self.cap {
            self.lowest.push(p);
        } else if self.lowest.peek().is_some_and(|&top| p < top) {
            self.lowest.pop();
            self.lowest.push(p);
        }
    }

    pub fn merge(&mut self, other: PairSample) {
        self.count += other.count;
        for p in other.lowest {
            self.keep(p);
        }
    }

    /// The kept pairs, ascending.
    pub fn sorted(&self) -> Vec<(u32, u32)> {
        let mut v: Vec<(u32, u32)> = self.lowest.iter().copied().collect();
        v.sort_unstable();
        v
    }
}

impl TriangleBvh {
    /// Every unordered pair of distinct primitives whose padded boxes overlap, passed to
    /// `visit(a, b, sample)` (triangle numbers, `a < b`), which counts in `sample` what it
    /// finds (the lowest `cap` pairs are kept). A simultaneous descent of the tree against
    /// itself (each overlapping node pair visited once), split into tasks at the top that
    /// run in parallel; each task walks with an explicit stack, so the depth of the tree
    /// (which the input controls: identical boxes make a deep one) never reaches the call
    /// stack. The count and the kept pairs do not depend on the schedule.
    pub fn self_pairs(
        &self,
        cap: usize,
        visit: &(impl Fn(u32, u32, &mut PairSample) + Sync),
    ) -> PairSample {
        self.self_pairs_counted(cap, visit, None)
    }

    /// [`Self::self_pairs`], adding to `counted.0` the primitives below position
    /// `counted.1` of the build's list as their leaf is joined with itself (every leaf is,
    /// exactly once, during the walk, so the count ends at that number). It changes
    /// nothing else.
    pub fn self_pairs_counted(
        &self,
        cap: usize,
        visit: &(impl Fn(u32, u32, &mut PairSample) + Sync),
        counted: Option<(Weighted, usize)>,
    ) -> PairSample {
        if self.bvh.nodes.is_empty() {
            return PairSample::new(cap);
        }
        // Split the top of the join breadth-first into enough tasks for every core.
        let mut tasks: Vec<Join> = vec![Join::Within(0)];
        let mut settled: Vec<Join> = Vec::new();
        while !tasks.is_empty() && tasks.len() + settled.len() < PARALLEL_TASKS {
            let mut next = Vec::with_capacity(tasks.len() * 3);
            for t in tasks {
                if !self.expand(t, &mut next) {
                    settled.push(t);
                }
            }
            tasks = next;
        }
        settled.extend(tasks);
        settled
            .par_iter()
            .map(|&t| {
                let mut sample = PairSample::new(cap);
                let mut stack = vec![t];
                let mut tally = counted.map(|(m, below)| (m.tally(), below));
                while let Some(j) = stack.pop() {
                    if !self.expand(j, &mut stack) {
                        self.leaf_pairs(j, visit, &mut sample);
                        if let (Join::Within(n), Some((tally, below))) = (j, tally.as_mut()) {
                            let prims = &self.bvh.primitive_indices[self.leaf_prims(n as usize)];
                            let owned = prims.iter().filter(|&&i| (i as usize) < *below).count();
                            tally.add(owned as u64);
                        }
                    }
                }
                sample
            })
            .reduce(
                || PairSample::new(cap),
                |mut a, b| {
                    a.merge(b);
                    a
                },
            )
    }

    /// Replace `j` by the smaller joins it consists of (pushed onto `out`); false when `j`
    /// is between leaves (or a leaf with itself) and must be tested pair by pair. Joins of
    /// disjoint boxes vanish.
    fn expand(&self, j: Join, out: &mut Vec<Join>) -> bool {
        let nodes = &self.bvh.nodes;
        match j {
            Join::Within(n) => {
                let node = &nodes[n as usize];
                if node.is_leaf() {
                    return false;
                }
                let (l, r) = (node.first_index, node.first_index + 1);
                out.push(Join::Within(l));
                out.push(Join::Within(r));
                out.push(Join::Across(l, r));
                true
            }
            Join::Across(a, b) => {
                let (na, nb) = (&nodes[a as usize], &nodes[b as usize]);
                if !na.aabb().intersect_aabb(nb.aabb()) {
                    return true;
                }
                // Descend the bigger box (or the one that is not a leaf): fewer, tighter
                // pairs.
                let split_a = match (na.is_leaf(), nb.is_leaf()) {
                    (true, true) => return false,
                    (true, false) => false,
                    (false, true) => true,
                    (false, false) => na.aabb().half_area() >= nb.aabb().half_area(),
                };
                if split_a {
                    out.push(Join::Across(na.first_index, b));
                    out.push(Join::Across(na.first_index + 1, b));
                } else {
                    out.push(Join::Across(a, nb.first_index));
                    out.push(Join::Across(a, nb.first_index + 1));
                }
                true
            }
        }
    }

    /// Test the primitive pairs of a join between leaves.
    fn leaf_pairs(
        &self,
        j: Join,
        visit: &impl Fn(u32, u32, &mut PairSample),
        out: &mut PairSample,
    ) {
        let mut emit = |pa: usize, pb: usize| {
            // Leaves hold several triangles: the caller's test starts with their own boxes
            // (the f64 ones, exact), so no per-primitive f32 boxes are kept.
            let ia = self.bvh.primitive_indices[pa] as usize;
            let ib = self.bvh.primitive_indices[pb] as usize;
            let (a, b) = (self.ids[ia], self.ids[ib]);
            let (a, b) = if a < b { (a, b) } else { (b, a) };
            visit(a, b, out);
        };
        match j {
            Join::Within(n) => {
                let r = self.leaf_prims(n as usize);
                for pa in r.clone() {
                    for pb in pa + 1..r.end {
                        emit(pa, pb);
                    }
                }
            }
            Join::Across(a, b) => {
                for pa in self.leaf_prims(a as usize) {
                    for pb in self.leaf_prims(b as usize) {
                        emit(pa, pb);
                    }
                }
            }
        }
    }

    fn leaf_prims(&self, node: usize) -> std::ops::Range<usize> {
        let n = &self.bvh.nodes[node];
        n.first_index as usize..(n.first_index + n.prim_count) as usize
    }
}
