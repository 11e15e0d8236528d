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
//! How, with a cost that depends on the mesh and the skeleton but not on the limit (the
//! limit is read only at the end, to say which struts' nearest gaps are below it):
//! 1. Each vertex belongs to the strut whose beam surface is nearest, if it lies within
//!    that beam's radius of the surface (farther: not a strut's surface — a solid, a
//!    skin); each triangle to its first vertex's strut (`surfaces`). Per strut, its
//!    triangles stand out of its beams' surfaces by at most `M` (measured here, not
//!    assumed), so two struts' surfaces are at least `axis distance − (r + M)₁ − (r + M)₂`
//!    apart; each strut's triangles sit under a tree of boxes.
//! 2. Per strut I, the struts that do not share a node with it are gathered from the
//!    beams' BVH within a search radius that doubles until nothing beyond it can be
//!    nearer than what was found; the nearest by the skeleton (axis distance less radii)
//!    is the estimate reported when nothing is below the limit.
//! 3. Branch and bound for I's nearest gap on the mesh: candidates in order of their lower
//!    bound, each measured once, until the next bound is past the smallest gap so far;
//!    a measurement walks both struts' trees nearest box pair first, pruning box and
//!    triangle pairs that cannot beat the smallest gap so far (triangle against triangle:
//!    exactly 0 where they meet, `exact::triangles_meet`; otherwise only closest points
//!    where each surface faces the other count, so a sheet of surface split between two
//!    labels is not a gap). The answer is the one measuring every pair would give.
//!
//! The gap is a floating-point measurement; it is reported to 4 decimals.

use crate::mesh::{norm, sub, Mesh};
use crate::verify::distance::segment_segment;
use crate::verify::struts::Struts;
use crate::verify::{limit_text, Place, PLACES};
use rayon::prelude::*;

mod surfaces;

use surfaces::Surfaces;
pub use surfaces::Work;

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
    /// What the search cost (the same for every limit; read by the tests).
    #[allow(dead_code)]
    pub work: Work,
}

/// Triangle centroid and the radius of the ball around it that holds the triangle.
fn ball(mesh: &Mesh, t: u32) -> ([f64; 3], f64) {
    let p = mesh.triangle_points(t as usize);
    let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
    let r = p.iter().map(|&q| norm(sub(q, c))).fold(0.0, f64::max);
    (c, r)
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

/// What one strut found: its nearest neighbour by the skeleton, its smallest gap on the
/// mesh (whatever the limit), and what measuring it cost.
struct Nearest {
    estimate: Option<Gap>,
    gap: Option<Gap>,
    work: Work,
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
        let surfaces = Surfaces::new(mesh, skip, st);
        let unlabelled_vertices = surfaces.unlabelled_vertices;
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
                let n = nearest(st, &surfaces, i, extent, far);
                measured(1);
                n
            })
            .collect();
        let work = per_strut.iter().fold(Work::default(), |w, n| w.add(n.work));

        let mut narrow: Vec<Gap> = per_strut
            .iter()
            .filter_map(|n| n.gap.filter(|g| g.width < limit))
            .collect();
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
            work,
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
/// on the mesh, found without the limit: the search radius `rho` doubles until nothing
/// beyond it can be nearer than what was found. `far` bounds the radius plus stand-out of
/// any strut.
fn nearest(st: &Struts, surfaces: &Surfaces, i: u32, extent: f64, far: f64) -> Nearest {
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
    let mut work = Work::default();
    // Struts measured on the mesh so far (ascending), and the best gap: least width, then
    // least lower bound, then strut number.
    let mut measured: Vec<u32> = Vec::new();
    let mut best: Option<(Gap, f64)> = None;
    let surface = surfaces.has_surface(i);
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
        // Gaps measured in order of their lower bound, each strut once.
        if surface {
            for (lb, j, _) in &cands {
                let cut = best.map_or(f64::INFINITY, |(g, _)| g.width);
                if *lb > cut {
                    break;
                }
                let k = match measured.binary_search(j) {
                    Ok(_) => continue,
                    Err(k) => k,
                };
                measured.insert(k, *j);
                if let Some(g) = surfaces.measure(i, *j, cut, &mut work) {
                    let wins = best.is_none_or(|(b, blb)| {
                        g.width < b.width || (g.width == b.width && (*lb, *j) < (blb, b.struts[1]))
                    });
                    if wins {
                        best = Some((g, *lb));
                    }
                }
            }
        }
        let cut = best.map_or(f64::INFINITY, |(g, _)| g.width);
        let gap_known = !surface || complete || beyond > cut;
        if (estimate_known && gap_known) || !rho.is_finite() {
            return Nearest {
                estimate,
                gap: best.map(|(g, _)| g),
                work,
            };
        }
        rho *= 2.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::SourceFile;
    use crate::lower::compile_with_spans;
    use crate::pipeline::{run, Config};

    /// A 3 x 3 x 2 mm BCC block, its mesh and skeleton.
    fn block() -> (Mesh, crate::mesh::skeleton::Skeleton) {
        let text = "design block {
  domain {
    size  = [3 mm, 3 mm, 2 mm]
    voxel = 1 mm
  }
  material {
    youngs_modulus = 2 GPa
    poisson_ratio  = 0.3
  }
  lattice {
    cell    = bcc
    grading = uniform(18 %)
  }
}
";
        let (design, spans) =
            compile_with_spans(&SourceFile::new("block.fgl", text)).expect("the spec compiles");
        let built = run(&design, &spans, &Config::quiet(2)).expect("builds");
        let skeleton = built.skeleton(&design);
        (built.assembly.mesh, skeleton)
    }

    /// Issue 13 item 10: the search for each strut's nearest gap does not read the limit,
    /// so its work (strut pairs, box pairs and triangle pairs measured) is the same for a
    /// limit below every gap, above every gap and the largest number; only the verdict
    /// differs, and the smallest gap is the same whenever one is below the limit.
    #[test]
    fn min_pore_work_does_not_depend_on_the_limit() {
        let (mesh, skeleton) = block();
        let st = Struts::new(&skeleton);
        let skip = vec![false; mesh.triangles.len()];
        let runs: Vec<MinPore> = [0.01, 0.3, 10.0, 1e300, f64::MAX]
            .iter()
            .map(|&l| MinPore::check(&mesh, &skip, &st, l, &|_| {}))
            .collect();
        let work = runs[0].work;
        assert!(work.triangle_pairs > 0 && work.box_pairs > 0, "{work:?}");
        for r in &runs {
            assert_eq!(r.work, work, "limit {}", r.limit);
        }
        assert!(runs[0].passed() && runs[0].narrow.is_empty());
        let gap = runs[2].smallest.expect("a gap");
        assert!(gap.triangles.is_some() && gap.width > 0.01 && gap.width < 10.0);
        for r in &runs[2..] {
            assert!(!r.passed(), "limit {}", r.limit);
            assert_eq!(r.smallest, Some(gap), "limit {}", r.limit);
            assert_eq!(r.narrow_struts, runs[2].narrow_struts);
            assert_eq!(r.narrow, runs[2].narrow);
        }
        // The narrow struts at a limit are those whose nearest gap is below it.
        let mid = MinPore::check(&mesh, &skip, &st, gap.width * 1.5, &|_| {});
        assert_eq!(mid.work, work);
        assert!(mid.narrow_struts > 0 && mid.narrow_struts <= runs[2].narrow_struts);
        assert_eq!(mid.smallest, Some(gap));
    }
}
