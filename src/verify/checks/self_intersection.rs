//! Self-intersection.
//!
//! **Invariant:** no two triangles meet except in what they share: triangles with no common
//! vertex do not touch at all, triangles with a common vertex meet only there, triangles
//! with a common edge only along it (CGAL's `does_self_intersect` definition). Decided
//! exactly (`exact::intersect_beyond_shared`, on `robust` orientation signs) for the
//! candidate pairs whose boxes overlap in the BVH. Degenerate triangles are left out: they
//! are reported by their own check.
//!
//! Tiled, so that memory does not grow with one BVH over the whole mesh (a BVH and its
//! build cost about 250 bytes a triangle, more than the mesh itself). The mesh's extent
//! along its longest axis is cut into slabs of about [`SLAB_TRIANGLES`] triangles each
//! (boundaries from a histogram of the triangles' box minima, so a dense region gets thin
//! slabs). A slab's set is every triangle whose f64 box meets the slab (a triangle across a
//! boundary is in both: the halo); one small BVH per slab gives its candidate pairs. A pair
//! can show up in several slabs, so it is OWNED by exactly one: the slab holding the
//! larger of the two boxes' minima along the axis — a point both boxes contain, so both
//! triangles are in the owner's set. Pairs whose exact boxes do not overlap are rejected
//! before ownership is asked (they cannot intersect). Each pair is therefore tested once,
//! and the answer does not depend on the slabs: tiling changes memory and time, never the
//! list.
//!
//! Candidates come from a parallel self-join of each slab's BVH; the intersecting pairs are
//! sorted, so the list is the same for any thread count.

use crate::mesh::Mesh;
use crate::verify::bvh::{boxes_overlap, tri_box, TriangleBvh};
use crate::verify::exact::{intersect_beyond_shared, shared, Shared};
use rayon::prelude::*;

/// Triangles per slab (the target; the histogram makes it approximate). 1 M triangles keep
/// a slab's BVH and its build near 0.25 GB, while the slabs stay thick enough that the halo
/// (triangles in two slabs) is a small fraction and each BVH keeps both cores busy.
pub const SLAB_TRIANGLES: usize = 1_000_000;

/// Bins of the histogram that places slab boundaries.
const HISTOGRAM_BINS: usize = 1 << 16;

pub struct SelfIntersection {
    /// Intersecting pairs `(a, b)`, `a < b`, sorted.
    pub pairs: Vec<(u32, u32)>,
}

/// The slab partition along one axis: slab `s` holds `[bounds[s-1], bounds[s])`, the first
/// and last open-ended.
struct Slabs {
    axis: usize,
    bounds: Vec<f64>,
}

impl Slabs {
    fn of(&self, x: f64) -> usize {
        self.bounds.partition_point(|&b| b <= x)
    }
    fn count(&self) -> usize {
        self.bounds.len() + 1
    }

    /// Boundaries so that each slab holds about `per_slab` of the `ids` by box minimum.
    fn new(mesh: &Mesh, ids: &[u32], per_slab: usize) -> Slabs {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &t in ids {
            let b = tri_box(mesh, t as usize);
            for k in 0..3 {
                lo[k] = lo[k].min(b[0][k]);
                hi[k] = hi[k].max(b[1][k]);
            }
        }
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
            .unwrap_or(0);
        let n_slabs = ids.len().div_ceil(per_slab.max(1));
        let span = hi[axis] - lo[axis];
        if n_slabs <= 1 || span <= 0.0 || !span.is_finite() {
            return Slabs {
                axis,
                bounds: Vec::new(),
            };
        }
        let bin_of = |x: f64| {
            (((x - lo[axis]) / span * HISTOGRAM_BINS as f64) as usize).min(HISTOGRAM_BINS - 1)
        };
        let mut hist = vec![0usize; HISTOGRAM_BINS];
        for &t in ids {
            hist[bin_of(tri_box(mesh, t as usize)[0][axis])] += 1;
        }
        let target = ids.len().div_ceil(n_slabs);
        let mut bounds = Vec::with_capacity(n_slabs);
        let mut acc = 0usize;
        for (i, &c) in hist.iter().enumerate() {
            acc += c;
            if acc >= target * (bounds.len() + 1)
                && bounds.len() + 1 < n_slabs
                && i + 1 < HISTOGRAM_BINS
            {
                bounds.push(lo[axis] + span * (i + 1) as f64 / HISTOGRAM_BINS as f64);
            }
        }
        bounds.dedup();
        Slabs { axis, bounds }
    }
}

impl SelfIntersection {
    /// `skip[t]` marks triangles to leave out (degenerate ones).
    pub fn check(mesh: &Mesh, skip: &[bool]) -> Self {
        Self::check_tiled(mesh, skip, SLAB_TRIANGLES)
    }

    /// As `check`, with slabs of about `per_slab` triangles (tests use small slabs to show
    /// that the list does not depend on them).
    pub fn check_tiled(mesh: &Mesh, skip: &[bool], per_slab: usize) -> Self {
        let ids: Vec<u32> = (0..mesh.triangles.len() as u32)
            .filter(|&t| !skip[t as usize])
            .collect();
        let slabs = Slabs::new(mesh, &ids, per_slab);
        let axis = slabs.axis;
        let range = |t: u32| {
            let b = tri_box(mesh, t as usize);
            (slabs.of(b[0][axis]), slabs.of(b[1][axis]))
        };
        // Bucket by first slab (a stable counting sort: ids stay ascending in a bucket);
        // triangles reaching into later slabs are listed again in each of those (the
        // halo), in a second table of the same form.
        let n = slabs.count();
        let mut start = vec![0usize; n + 1];
        let mut halo_start = vec![0usize; n + 1];
        for &t in &ids {
            let (a, b) = range(t);
            start[a + 1] += 1;
            for s in a + 1..=b {
                halo_start[s + 1] += 1;
            }
        }
        for s in 0..n {
            start[s + 1] += start[s];
            halo_start[s + 1] += halo_start[s];
        }
        let mut order = vec![0u32; ids.len()];
        let mut halo = vec![0u32; halo_start[n]];
        let (mut fill, mut halo_fill) = (start.clone(), halo_start.clone());
        for &t in &ids {
            let (a, b) = range(t);
            order[fill[a]] = t;
            fill[a] += 1;
            for s in a + 1..=b {
                halo[halo_fill[s]] = t;
                halo_fill[s] += 1;
            }
        }
        drop((fill, halo_fill));
        drop(ids);

        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for s in 0..n {
            let mut set: Vec<u32> = order[start[s]..start[s + 1]].to_vec();
            set.extend_from_slice(&halo[halo_start[s]..halo_start[s + 1]]);
            if set.len() < 2 {
                continue;
            }
            let bvh = TriangleBvh::build(mesh, set, 0.0);
            let found = bvh.self_pairs(&|a, b| {
                let (a, b) = (a as usize, b as usize);
                let (ta, tb) = (mesh.triangles[a], mesh.triangles[b]);
                let (ba, bb) = (tri_box(mesh, a), tri_box(mesh, b));
                // Triangles with nothing in common are first compared by their exact f64
                // boxes (the BVH's are f32, padded, and per leaf); neighbours always
                // overlap there.
                if shared(ta, tb) == Shared::Nothing && !boxes_overlap(&ba, &bb, 0.0) {
                    return false;
                }
                // Tested by the owner slab only.
                if slabs.of(ba[0][axis].max(bb[0][axis])) != s {
                    return false;
                }
                intersect_beyond_shared(ta, mesh.triangle_points(a), tb, mesh.triangle_points(b))
            });
            pairs.extend(found);
        }
        pairs.par_sort_unstable();
        SelfIntersection { pairs }
    }
}
