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
//! build cost more than the mesh itself). The mesh's extent
//! along its longest axis is cut into slabs of about [`slab_size`] triangles each (an
//! eighth of the mesh, within [64 Ki, 1 M])
//! (boundaries from a histogram of the triangles' box minima, so a dense region gets thin
//! slabs). A slab's set is every triangle whose f64 box meets the slab (a triangle across a
//! boundary is in both: the halo); one small BVH per slab gives its candidate pairs. A pair
//! can show up in several slabs, so it is OWNED by exactly one: the slab holding the
//! larger of the two boxes' minima along the axis — a point both boxes contain, so both
//! triangles are in the owner's set. Pairs whose exact boxes do not overlap are rejected
//! before ownership is asked (they cannot intersect). Each pair is therefore tested once,
//! and the answer does not depend on the slabs: tiling changes memory and time, never the
//! answer.
//!
//! Candidates come from a parallel self-join of each slab's BVH. Intersecting pairs are
//! counted, and only the lowest [`SAMPLE`] kept (n identical triangles intersect in n²/2
//! pairs): the count and the sample are the same for any thread count and any slabs.
//!
//! Two inputs that make box-overlap candidates quadratic get their own path, with the
//! same exact test and the same answer: duplicate triangles (tested once per group and
//! counted for every member, see `Copies`), and the pairs that meet only at a vertex of
//! high degree, the apex of a fan, whose boxes all overlap there (see `Hubs`).

use crate::mesh::Mesh;
use crate::progress::{Meter, Weighted};
use crate::verify::bvh::{boxes_overlap, padded, tri_box, PairSample, TriangleBvh};
use crate::verify::exact::{intersect_beyond_shared, shared, Shared};
use obvhs::aabb::Aabb;
use std::collections::BTreeMap;

/// Triangles per slab at most (the target; the histogram makes it approximate). 1 M
/// triangles keep a slab's BVH and its build near 0.25 GB, while the slabs stay thick
/// enough that the halo (triangles in two slabs) is a small fraction and each BVH keeps
/// both cores busy.
pub const SLAB_TRIANGLES: usize = 1_000_000;

/// A mesh is cut into at least this many slabs (when they hold [`SLAB_MIN`] or more
/// each): a slab's BVH and its build cost about 265 bytes a triangle of the slab, so one
/// slab over a mesh of 1 M triangles would cost more than everything else the verifier
/// holds; an eighth of it costs about 33 bytes a triangle of the mesh.
const SLABS_AT_LEAST: usize = 8;

/// Triangles per slab at least.
const SLAB_MIN: usize = 65_536;

/// The slab size `check` uses for `n` triangles.
pub fn slab_size(n: usize) -> usize {
    (n / SLABS_AT_LEAST).clamp(SLAB_MIN, SLAB_TRIANGLES)
}

/// Bins of the histogram that places slab boundaries.
const HISTOGRAM_BINS: usize = 1 << 16;

pub struct SelfIntersection {
    /// Intersecting pairs, counted (not stored: n identical triangles make n²/2).
    pub count: usize,
    /// The lowest [`SAMPLE`] intersecting pairs `(a, b)`, `a < b`, ascending.
    pub sample: Vec<(u32, u32)>,
}

/// Intersecting pairs kept with their triangle numbers (the lowest ones).
pub const SAMPLE: usize = 100;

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
    /// `skip[t]` marks triangles to leave out (degenerate ones); `copies` lists duplicate
    /// triangles as `(first, copy)` (`checks::duplicates`). Slabs of [`slab_size`];
    /// `meter` counts each triangle once, as its BVH leaf is done in the slab that holds
    /// it first (skipped ones at the start).
    pub fn check_metered(
        mesh: &Mesh,
        skip: &[bool],
        copies: &[(u32, u32)],
        meter: Weighted,
    ) -> Self {
        Self::run(mesh, skip, copies, slab_size(mesh.triangles.len()), meter)
    }

    /// With slabs of about `per_slab` triangles (tests use small slabs to show
    /// that the answer does not depend on them).
    pub fn check_tiled(mesh: &Mesh, skip: &[bool], copies: &[(u32, u32)], per_slab: usize) -> Self {
        Self::run(mesh, skip, copies, per_slab, Meter::silent().weighted(1))
    }

    fn run(
        mesh: &Mesh,
        skip: &[bool],
        copies: &[(u32, u32)],
        per_slab: usize,
        meter: Weighted,
    ) -> Self {
        let groups = Copies::new(copies, mesh.triangles.len());
        let skip: Vec<bool> = (0..mesh.triangles.len())
            .map(|t| skip[t] || groups.is_copy(t))
            .collect();
        let skip = &skip[..];
        let hubs = Hubs::new(mesh, skip);
        let mut sample = PairSample::new(SAMPLE);
        groups.within(skip, &mut sample);
        let ids: Vec<u32> = (0..mesh.triangles.len() as u32)
            .filter(|&t| !skip[t as usize])
            .collect();
        meter.add((mesh.triangles.len() - ids.len()) as u64);
        let slabs = Slabs::new(mesh, &ids, per_slab);
        let buckets = slabs.buckets(mesh, ids);
        for s in 0..slabs.count() {
            let (set, owned) = buckets.set(s);
            if set.len() < 2 {
                continue;
            }
            let bvh = TriangleBvh::build(mesh, set, 0.0);
            let axis = slabs.axis;
            let slab_pair = |a: u32, b: u32| {
                let (a, b) = (a as usize, b as usize);
                let (ta, tb) = (mesh.triangles[a], mesh.triangles[b]);
                let common = shared(ta, tb);
                // A pair meeting only at a hub is the hub's to test (see `Hubs`).
                if let Shared::Vertex { i, .. } = common {
                    if hubs.is_hub(ta[i]) {
                        return false;
                    }
                }
                let (ba, bb) = (tri_box(mesh, a), tri_box(mesh, b));
                // Triangles with nothing in common are first compared by their exact f64
                // boxes (the BVH's are f32, padded, and per leaf); neighbours always
                // overlap there.
                if common == Shared::Nothing && !boxes_overlap(&ba, &bb, 0.0) {
                    return false;
                }
                // Tested by the owner slab only.
                if slabs.of(ba[0][axis].max(bb[0][axis])) != s {
                    return false;
                }
                intersect_beyond_shared(ta, mesh.triangle_points(a), tb, mesh.triangle_points(b))
            };
            let visit = |a, b, out: &mut PairSample| {
                if slab_pair(a, b) {
                    groups.count(a, b, out);
                }
            };
            sample.merge(bvh.self_pairs_counted(SAMPLE, &visit, Some((meter, owned))));
        }
        sample.merge(hubs.pairs(mesh, &groups));
        SelfIntersection {
            count: sample.count as usize,
            sample: sample.sorted(),
        }
    }
}
/// Buckets of triangle ids per slab: by first slab (a stable counting sort, so ids stay
/// ascending in a bucket), and the halo — triangles reaching into later slabs, listed again
/// in each of those — in a second table of the same form.
struct Buckets {
    start: Vec<usize>,
    order: Vec<u32>,
    halo_start: Vec<usize>,
    halo: Vec<u32>,
}

impl Buckets {
    /// Slab `s`'s triangles: those it holds first, then its halo; and how many the first
    /// are.
    fn set(&self, s: usize) -> (Vec<u32>, usize) {
        let mut set: Vec<u32> = self.order[self.start[s]..self.start[s + 1]].to_vec();
        let owned = set.len();
        set.extend_from_slice(&self.halo[self.halo_start[s]..self.halo_start[s + 1]]);
        (set, owned)
    }
}

impl Slabs {
    fn buckets(&self, mesh: &Mesh, ids: Vec<u32>) -> Buckets {
        let axis = self.axis;
        let range = |t: u32| {
            let b = tri_box(mesh, t as usize);
            (self.of(b[0][axis]), self.of(b[1][axis]))
        };
        let n = self.count();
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
        Buckets {
            start,
            order,
            halo_start,
            halo,
        }
    }
}

/// Vertices with at least [`HUB_DEGREE`] triangles (the apex of a fan: a polygon's first
/// vertex, a cylinder cap's centre). Two triangles that meet only at a vertex v intersect
/// beyond v exactly when their corners at v overlap as cones (their intersection is
/// convex, so if it holds a point q ≠ v it holds the segment from v to q), that is, when
/// the arcs their corners span on the unit sphere around v meet. So the pairs meeting
/// only at a hub are found from the boxes of those arcs — which, unlike the triangles'
/// boxes (all holding v), overlap only for corners that point the same way — and each is
/// then decided by the same exact test. The slab join skips them.
struct Hubs {
    /// `hub[v]`: 1 when v is a hub.
    hub: Vec<u8>,
    /// The hubs' incident triangles: `(hub, triangle)`, sorted.
    corners: Vec<(u32, u32)>,
}

/// Triangles at a vertex from which its pairs are found by corner arcs (below, the slab
/// join's box test is cheap enough even though every pair's boxes overlap).
const HUB_DEGREE: u8 = 64;

impl Hubs {
    fn new(mesh: &Mesh, skip: &[bool]) -> Hubs {
        // One byte a vertex, saturating: only "at least HUB_DEGREE" matters.
        let mut hub = vec![0u8; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if !skip[t] {
                for &v in tri {
                    hub[v as usize] = hub[v as usize].saturating_add(1);
                }
            }
        }
        for d in &mut hub {
            *d = (*d >= HUB_DEGREE) as u8;
        }
        let mut corners: Vec<(u32, u32)> = Vec::new();
        if hub.contains(&1) {
            for (t, tri) in mesh.triangles.iter().enumerate() {
                if !skip[t] {
                    for &v in tri {
                        if hub[v as usize] == 1 {
                            corners.push((v, t as u32));
                        }
                    }
                }
            }
            corners.sort_unstable();
        }
        Hubs { hub, corners }
    }

    fn is_hub(&self, v: u32) -> bool {
        self.hub[v as usize] == 1
    }

    /// The intersecting pairs that meet only at a hub (copies counted through `groups`).
    fn pairs(&self, mesh: &Mesh, groups: &Copies) -> PairSample {
        let mut sample = PairSample::new(SAMPLE);
        for run in self.corners.chunk_by(|a, b| a.0 == b.0) {
            let v = run[0].0;
            let apex = mesh.positions[v as usize];
            let tris: Vec<u32> = run.iter().map(|c| c.1).collect();
            let boxes: Vec<Aabb> = tris
                .iter()
                .map(|&t| {
                    let tri = mesh.triangles[t as usize];
                    let k = tri.iter().position(|&w| w == v).unwrap_or(0);
                    let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    arc_box(apex, mesh.positions[a as usize], mesh.positions[b as usize])
                })
                .collect();
            let bvh = TriangleBvh::from_boxes(boxes, tris);
            sample.merge(bvh.self_pairs(SAMPLE, &|a, b, out: &mut PairSample| {
                let (ta, tb) = (mesh.triangles[a as usize], mesh.triangles[b as usize]);
                let hit = match shared(ta, tb) {
                    Shared::Vertex { i, .. } if ta[i] == v => intersect_beyond_shared(
                        ta,
                        mesh.triangle_points(a as usize),
                        tb,
                        mesh.triangle_points(b as usize),
                    ),
                    _ => false,
                };
                if hit {
                    groups.count(a, b, out);
                }
            }));
        }
        sample
    }
}

/// A box holding the arc of unit directions from `apex` toward the segment `a`–`b` (the
/// great-circle arc between the directions of `a` and `b`, less than half a circle for a
/// triangle that is not degenerate): the box of its chord, grown by how far the arc bulges
/// from the chord, `1 − cos(θ/2)`, and by a margin for the rounding of the directions.
fn arc_box(apex: [f64; 3], a: [f64; 3], b: [f64; 3]) -> Aabb {
    let unit = |p: [f64; 3]| {
        let d = [p[0] - apex[0], p[1] - apex[1], p[2] - apex[2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|x| x / l)
    };
    let (u, w) = (unit(a), unit(b));
    let half = [u[0] + w[0], u[1] + w[1], u[2] + w[2]];
    let cos_half = 0.5 * (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt();
    let bulge = (1.0 - cos_half).max(0.0) + ARC_MARGIN;
    let lo = [0, 1, 2].map(|k| u[k].min(w[k]));
    let hi = [0, 1, 2].map(|k| u[k].max(w[k]));
    if !(lo.iter().chain(&hi).all(|x| x.is_finite())) {
        // Cannot happen for coordinates in the predicates' range; be safe: everything.
        return padded([[-2.0; 3], [2.0; 3]], 0.0);
    }
    padded([lo, hi], bulge)
}

/// Rounding margin of a corner's arc box: unit vectors from f64 differences are within a
/// few units in the last place (1e-15) of the true direction.
const ARC_MARGIN: f64 = 1e-9;

/// Duplicate triangles (same three vertices) as groups: only the first of each group takes
/// part in the search, and each pair it is found in stands for every pair of the two
/// groups' members (they are the same triangles); the members of one group overlap each
/// other. So n identical triangles cost one test, not n²/2, and are still all counted.
struct Copies {
    /// Per triangle, whether it is a copy (empty when there is none).
    copy: Vec<bool>,
    /// Each group's members, ascending, by its first triangle.
    members: BTreeMap<u32, Vec<u32>>,
}

impl Copies {
    fn new(copies: &[(u32, u32)], triangles: usize) -> Copies {
        let mut members: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
        let mut copy = Vec::new();
        if !copies.is_empty() {
            copy = vec![false; triangles];
            for &(first, c) in copies {
                members.entry(first).or_insert_with(|| vec![first]).push(c);
                copy[c as usize] = true;
            }
            for m in members.values_mut() {
                m.sort_unstable();
            }
        }
        Copies { copy, members }
    }

    fn is_copy(&self, t: usize) -> bool {
        self.copy.get(t).copied().unwrap_or(false)
    }

    fn of(&self, t: u32) -> std::borrow::Cow<'_, [u32]> {
        match self.members.get(&t) {
            Some(m) => std::borrow::Cow::Borrowed(m),
            None => std::borrow::Cow::Owned(vec![t]),
        }
    }

    /// Count the pairs between the groups of representatives `a` and `b`. The lowest
    /// [`SAMPLE`] of them are among the pairs of the two groups' lowest [`SAMPLE`]
    /// members (a pair with a member beyond those is above at least `SAMPLE` others).
    fn count(&self, a: u32, b: u32, out: &mut PairSample) {
        if self.members.is_empty() {
            out.push((a, b));
            return;
        }
        let (ma, mb) = (self.of(a), self.of(b));
        let n = ma.len() as u64 * mb.len() as u64;
        let lowest = ma
            .iter()
            .take(SAMPLE)
            .flat_map(|&x| mb.iter().take(SAMPLE).map(move |&y| (x.min(y), x.max(y))));
        out.push_many(n, lowest);
    }

    /// Count the pairs within every group (identical triangles overlap), skipped ones aside.
    fn within(&self, skip: &[bool], out: &mut PairSample) {
        for (&first, m) in &self.members {
            if skip.get(first as usize).copied().unwrap_or(false) && !self.is_copy(first as usize) {
                // A degenerate group: left out like its first triangle.
                continue;
            }
            let k = m.len() as u64;
            let few = &m[..m.len().min(SAMPLE)];
            let lowest = few
                .iter()
                .enumerate()
                .flat_map(|(i, &x)| few[i + 1..].iter().map(move |&y| (x, y)));
            out.push_many(k * (k - 1) / 2, lowest);
        }
    }
}
