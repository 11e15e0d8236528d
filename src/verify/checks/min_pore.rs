//! DFAM: the smallest pore, the gap between two struts that do not share a node
//! (LANGUAGE.md `dfam.min_pore`).
//!
//! **Invariant:** for every two struts of the skeleton that do not share a node
//! (`struts`: one strut is a chain of beams through two-beam nodes), the mesh surfaces
//! that belong to them are at least `min_pore` apart. Struts that share a node meet there
//! — the crotch between them is one piece of surface, not a pore — so they are never
//! compared. Needs the lattice's skeleton: a bare mesh does not say which surfaces belong
//! to which strut, and the check is then not made (`details.dfam_not_checked`).
//!
//! How, with a cost that depends on the mesh and the skeleton but not on the limit:
//! 1. Each vertex belongs to the strut whose beam surface is nearest, if it lies within
//!    that beam's radius of the surface (farther: not a strut's surface — a solid, a
//!    skin); each triangle to its first vertex's strut. Per strut, its triangles stand
//!    out of its beams' surfaces by at most `M` (measured here, not assumed), so two
//!    struts' surfaces are at least `axis distance − (r + M)₁ − (r + M)₂` apart.
//! 2. Per strut I, the struts that do not share a node with it are gathered from the
//!    beams' BVH within a search radius that doubles until nothing beyond it can be
//!    nearer than what was found; the nearest by the skeleton (axis distance less radii)
//!    is the estimate reported when nothing is below the limit.
//! 3. A pair whose lower bound is below the limit (and below I's smallest gap so far) is
//!    measured on the mesh: I's and J's triangles that can be that close, nearest first,
//!    triangle against triangle (exactly 0 where they meet, `exact::triangles_meet`),
//!    counting only closest points where each surface faces the other (so a sheet of
//!    surface split between two labels is not a gap). Pairs are taken in order of their
//!    lower bound and stop at the first bound past the smallest gap: however large the
//!    limit, only each strut's nearest neighbours are measured.
//!
//! The gap is a floating-point measurement; it is reported to 4 decimals.

use crate::mesh::{cross, dot, norm, sub, Mesh};
use crate::verify::distance::{closest_between_triangles, segment_segment};
use crate::verify::exact::{shared, triangles_meet, Shared};
use crate::verify::struts::{Struts, NONE};
use crate::verify::{limit_text, Place, PLACES};
use rayon::prelude::*;

/// Vertices labelled per parallel work item (consecutive vertices are near each other in
/// a lattice's mesh, so one BVH query serves a block).
const VERTEX_BLOCK: usize = 256;

/// A gap between two struts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// mm.
    pub width: f64,
    /// The closest points, on strut `struts[0]` and on `struts[1]`.
    pub points: [[f64; 3]; 2],
    pub struts: [u32; 2],
    /// The two triangles, when measured on the mesh.
    pub triangles: Option<[u32; 2]>,
}

pub struct MinPore {
    pub limit: f64,
    /// Struts with a strut that shares no node with them closer than the limit.
    pub narrow_struts: usize,
    /// Their nearest gaps (each pair once), narrowest first, at most [`PLACES`].
    pub narrow: Vec<Gap>,
    /// The smallest gap on the mesh when one is below the limit, otherwise the skeleton's
    /// estimate of the smallest (`triangles` is `None` then).
    pub smallest: Option<Gap>,
    /// Vertices that belong to no strut (farther than a radius from every beam).
    pub unlabelled_vertices: usize,
    /// Struts of the skeleton.
    pub struts: usize,
}

/// Triangle centroid and the radius of the ball around it that holds the triangle.
fn ball(mesh: &Mesh, t: u32) -> ([f64; 3], f64) {
    let p = mesh.triangle_points(t as usize);
    let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
    let r = p.iter().map(|&q| norm(sub(q, c))).fold(0.0, f64::max);
    (c, r)
}

fn unit_normal(mesh: &Mesh, t: u32) -> [f64; 3] {
    let [a, b, c] = mesh.triangle_points(t as usize);
    let n = cross(sub(b, a), sub(c, a));
    let l = norm(n);
    if l > 0.0 {
        n.map(|x| x / l)
    } else {
        [0.0; 3]
    }
}

/// Which strut each vertex belongs to (`NONE`: none within a radius of its surface).
fn label_vertices(mesh: &Mesh, st: &Struts) -> Vec<u32> {
    let reach = st.radius_max;
    let blocks: Vec<Vec<u32>> = mesh
        .positions
        .par_chunks(VERTEX_BLOCK)
        .map(|block| {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in block {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let mut near = Vec::new();
            st.beams_near([lo.map(|x| x - reach), hi.map(|x| x + reach)], |b| {
                near.push(b);
                true
            });
            near.sort_unstable();
            block
                .iter()
                .map(|&p| {
                    let mut best: Option<(f64, u32)> = None;
                    for &b in &near {
                        let (d, _) = st.beam_distance(b, p);
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, b));
                        }
                    }
                    match best {
                        Some((d, b)) => {
                            let beam = st.skeleton.beams[b as usize];
                            if d <= beam.r1.max(beam.r2) {
                                st.strut_of[b as usize]
                            } else {
                                NONE
                            }
                        }
                        None => NONE,
                    }
                })
                .collect()
        })
        .collect();
    blocks.concat()
}

/// The mesh's triangles grouped by strut, and how far each strut's triangles stand out of
/// its beams' surfaces.
struct Surfaces<'a> {
    mesh: &'a Mesh,
    st: &'a Struts<'a>,
    start: Vec<usize>,
    order: Vec<u32>,
    /// Per strut: the largest distance of a vertex of its triangles outside its surface
    /// (0 when none is outside), mm.
    stand_out: Vec<f64>,
    stand_out_max: f64,
}

impl<'a> Surfaces<'a> {
    fn new(mesh: &'a Mesh, skip: &[bool], st: &'a Struts<'a>, labels: &[u32]) -> Self {
        let ns = st.strut_count();
        let label_of = |t: usize| {
            mesh.triangles[t]
                .iter()
                .map(|&v| labels[v as usize])
                .find(|&l| l != NONE)
                .unwrap_or(NONE)
        };
        let mut start = vec![0usize; ns + 1];
        for t in 0..mesh.triangles.len() {
            let l = label_of(t);
            if !skip[t] && l != NONE {
                start[l as usize + 1] += 1;
            }
        }
        for s in 0..ns {
            start[s + 1] += start[s];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; start[ns]];
        for t in 0..mesh.triangles.len() {
            let l = label_of(t);
            if !skip[t] && l != NONE {
                order[fill[l as usize]] = t as u32;
                fill[l as usize] += 1;
            }
        }
        drop(fill);
        let stand_out: Vec<f64> = (0..ns as u32)
            .into_par_iter()
            .map(|s| {
                let mut m = 0.0f64;
                for &t in &order[start[s as usize]..start[s as usize + 1]] {
                    for &v in &mesh.triangles[t as usize] {
                        m = m.max(st.strut_distance(s, mesh.positions[v as usize]));
                    }
                }
                m
            })
            .collect();
        let stand_out_max = stand_out.iter().copied().fold(0.0, f64::max);
        Surfaces {
            mesh,
            st,
            start,
            order,
            stand_out,
            stand_out_max,
        }
    }

    fn of(&self, s: u32) -> &[u32] {
        &self.order[self.start[s as usize]..self.start[s as usize + 1]]
    }

    /// Strut `s`'s triangles that may lie closer than `cut` to strut `other`'s surface,
    /// with that lower bound, nearest first.
    fn facing(&self, s: u32, other: u32, cut: f64) -> Vec<(f64, u32, [f64; 3], f64)> {
        let m = self.stand_out[other as usize];
        let mut v: Vec<(f64, u32, [f64; 3], f64)> = self
            .of(s)
            .iter()
            .filter_map(|&t| {
                let (c, r) = ball(self.mesh, t);
                let lb = self.st.strut_distance(other, c) - r - m;
                (lb < cut).then_some((lb, t, c, r))
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v
    }

    /// The gap between struts `i` and `j` on the mesh, if it is below `cut`.
    fn measure(&self, i: u32, j: u32, cut: f64) -> Option<Gap> {
        let a = self.facing(i, j, cut);
        if a.is_empty() {
            return None;
        }
        let b = self.facing(j, i, cut);
        let mut best = cut;
        let mut found = None;
        for &(lb_t, t, ct, rt) in &a {
            if lb_t >= best {
                break;
            }
            let (tt, pt) = (
                self.mesh.triangles[t as usize],
                self.mesh.triangle_points(t as usize),
            );
            let nt = unit_normal(self.mesh, t);
            for &(lb_u, u, cu, ru) in &b {
                if lb_u >= best {
                    break;
                }
                if norm(sub(ct, cu)) - rt - ru >= best {
                    continue;
                }
                let tu = self.mesh.triangles[u as usize];
                if shared(tt, tu) != Shared::Nothing {
                    continue;
                }
                let pu = self.mesh.triangle_points(u as usize);
                let (p, q, d) = if triangles_meet(pt, pu) {
                    (ct, ct, 0.0)
                } else {
                    let (p, q) = closest_between_triangles(pt, pu);
                    let w = sub(q, p);
                    let nu = unit_normal(self.mesh, u);
                    if dot(nt, w) <= 0.0 || dot(nu, w) >= 0.0 {
                        continue;
                    }
                    (p, q, norm(w))
                };
                if d < best {
                    best = d;
                    found = Some(Gap {
                        width: d,
                        points: [p, q],
                        struts: [i, j],
                        triangles: Some([t, u]),
                    });
                }
            }
        }
        found
    }
}

/// Skeleton distances of two struts: the least axis distance, and the estimate of the
/// gap (axis distance less the radii at the closest points) with its two points.
fn skeleton_gap(st: &Struts, i: u32, j: u32) -> (f64, f64, [[f64; 3]; 2]) {
    let mut axis = f64::INFINITY;
    let mut est = (f64::INFINITY, [[0.0; 3]; 2]);
    for &bi in st.beams_of(i) {
        let (p1, q1, r1a, r1b) = st.beam(bi);
        for &bj in st.beams_of(j) {
            let (p2, q2, r2a, r2b) = st.beam(bj);
            let (s, t, d) = segment_segment(p1, q1, p2, q2);
            axis = axis.min(d);
            let (ri, rj) = (r1a + s * (r1b - r1a), r2a + t * (r2b - r2a));
            let e = d - ri - rj;
            if e < est.0 {
                let c1 = crate::verify::distance::lerp(p1, q1, s);
                let c2 = crate::verify::distance::lerp(p2, q2, t);
                // The surface points on the line between the axis points.
                let dir = if d > 0.0 {
                    sub(c2, c1).map(|x| x / d)
                } else {
                    [0.0; 3]
                };
                est = (
                    e,
                    [
                        [0, 1, 2].map(|k| c1[k] + ri * dir[k]),
                        [0, 1, 2].map(|k| c2[k] - rj * dir[k]),
                    ],
                );
            }
        }
    }
    (axis, est.0, est.1)
}

/// What one strut found: its nearest neighbour by the skeleton, and its smallest gap on
/// the mesh below the limit.
struct Nearest {
    estimate: Option<Gap>,
    gap: Option<Gap>,
}

impl MinPore {
    /// `skip[t]` marks triangles to leave out (degenerate ones); `measured(n)` is told of
    /// each strut done (progress only).
    pub fn check(
        mesh: &Mesh,
        skip: &[bool],
        st: &Struts,
        limit: f64,
        measured: &(dyn Fn(u64) + Sync),
    ) -> Self {
        let skeleton = st.skeleton;
        let labels = label_vertices(mesh, st);
        let unlabelled_vertices = labels.iter().filter(|&&l| l == NONE).count();
        let surfaces = Surfaces::new(mesh, skip, st, &labels);
        drop(labels);
        let extent = {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in &skeleton.nodes {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            norm(sub(hi, lo))
        };
        let far = st.radius_max + surfaces.stand_out_max;
        let per_strut: Vec<Nearest> = (0..st.strut_count() as u32)
            .into_par_iter()
            .map(|i| {
                let n = nearest(st, &surfaces, i, limit, extent, far);
                measured(1);
                n
            })
            .collect();

        let mut narrow: Vec<Gap> = per_strut.iter().filter_map(|n| n.gap).collect();
        let narrow_struts = narrow.len();
        for g in &mut narrow {
            if g.struts[0] > g.struts[1] {
                g.struts.swap(0, 1);
                g.points.swap(0, 1);
                if let Some(t) = &mut g.triangles {
                    t.swap(0, 1);
                }
            }
        }
        narrow.sort_by(|a, b| {
            a.width
                .total_cmp(&b.width)
                .then(a.struts.cmp(&b.struts))
                .then(a.triangles.cmp(&b.triangles))
        });
        narrow.dedup_by(|a, b| a.struts == b.struts);
        let smallest = narrow.first().copied().or_else(|| {
            per_strut
                .iter()
                .filter_map(|n| n.estimate)
                .min_by(|a, b| a.width.total_cmp(&b.width).then(a.struts.cmp(&b.struts)))
        });
        narrow.truncate(PLACES);
        MinPore {
            limit,
            narrow_struts,
            narrow,
            smallest,
            unlabelled_vertices,
            struts: st.strut_count(),
        }
    }

    pub fn passed(&self) -> bool {
        self.narrow_struts == 0
    }

    pub fn detail(&self) -> String {
        let at = |g: &Gap| {
            let m = [0, 1, 2].map(|k| 0.5 * (g.points[0][k] + g.points[1][k]));
            format!("({:.3}, {:.3}, {:.3})", m[0], m[1], m[2])
        };
        let mut s = match (&self.smallest, self.passed()) {
            (None, _) => format!(
                "no two of the {} struts are without a shared node; nothing to measure",
                self.struts
            ),
            (Some(g), true) => format!(
                "no two struts that share no node are closer than {} mm; the nearest are {:.4} mm apart at {} (from the skeleton)",
                limit_text(self.limit),
                g.width,
                at(g)
            ),
            (Some(g), false) => format!(
                "{} struts come closer than {} mm to a strut they share no node with; smallest gap {:.4} mm at {}",
                self.narrow_struts,
                limit_text(self.limit),
                g.width,
                at(g)
            ),
        };
        if self.unlabelled_vertices > 0 {
            s.push_str(&format!(
                "; {} vertices lie on no strut (solid or skin) and were not compared",
                self.unlabelled_vertices
            ));
        }
        s
    }

    /// The narrow gaps, narrowest first: the midpoint, the two closest points, the two
    /// triangles and the width.
    pub fn places(&self) -> Vec<Place> {
        self.narrow
            .iter()
            .map(|g| Place {
                what: "gap",
                at: [0, 1, 2].map(|k| 0.5 * (g.points[0][k] + g.points[1][k])),
                points: g.points.to_vec(),
                triangles: g.triangles.map(|t| t.to_vec()).unwrap_or_default(),
                value: Some(g.width),
            })
            .collect()
    }
}

/// Strut `i`'s nearest strut without a shared node by the skeleton, and its smallest gap
/// on the mesh below `limit`. `far` bounds the radius plus stand-out of any strut.
fn nearest(st: &Struts, surfaces: &Surfaces, i: u32, limit: f64, extent: f64, far: f64) -> Nearest {
    let own = st.r_max[i as usize] + surfaces.stand_out[i as usize];
    let mut rho = st
        .beams_of(i)
        .iter()
        .map(|&b| st.skeleton.beam_length(b as usize))
        .fold(0.0, f64::max)
        + 2.0 * far;
    if !rho.is_finite() || rho <= 0.0 {
        rho = 2.0 * far;
    }
    loop {
        // Every strut that shares no node with `i` and has a beam within `rho` of one of
        // its beams' axes (beyond `rho`, none is nearer than `rho − own − far`).
        let mut near: Vec<u32> = Vec::new();
        for &b in st.beams_of(i) {
            let (p, q, _, _) = st.beam(b);
            let query = [
                [0, 1, 2].map(|k| p[k].min(q[k]) - rho),
                [0, 1, 2].map(|k| p[k].max(q[k]) + rho),
            ];
            st.beams_near(query, |c| {
                let j = st.strut_of[c as usize];
                if !st.share_a_node(i, j) {
                    near.push(j);
                }
                true
            });
        }
        near.sort_unstable();
        near.dedup();
        let beyond = rho - own - far;
        let mut cands: Vec<(f64, u32, Gap)> = near
            .iter()
            .map(|&j| {
                let (axis, est, pts) = skeleton_gap(st, i, j);
                let lb = axis - own - st.r_max[j as usize] - surfaces.stand_out[j as usize];
                (
                    lb,
                    j,
                    Gap {
                        width: est,
                        points: pts,
                        struts: [i, j],
                        triangles: None,
                    },
                )
            })
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let estimate = cands
            .iter()
            .map(|c| c.2)
            .min_by(|a, b| a.width.total_cmp(&b.width).then(a.struts.cmp(&b.struts)));
        let complete = rho >= extent + 2.0 * far;
        // The estimate is the nearest only if nothing beyond `rho` could be nearer.
        let estimate_known = complete || estimate.is_some_and(|e| e.width <= beyond);
        // Gaps below the limit: measured in order of their lower bound.
        let mut best: Option<Gap> = None;
        for (lb, j, _) in &cands {
            let cut = best.map_or(limit, |g| g.width.min(limit));
            if *lb >= cut {
                break;
            }
            if let Some(g) = surfaces.measure(i, *j, cut) {
                best = Some(g);
            }
        }
        let cut = best.map_or(limit, |g| g.width.min(limit));
        let gap_known = complete || beyond >= cut;
        if (estimate_known && gap_known) || !rho.is_finite() {
            return Nearest {
                estimate,
                gap: best,
            };
        }
        rho *= 2.0;
    }
}
