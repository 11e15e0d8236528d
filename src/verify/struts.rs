//! The skeleton as the DFAM checks read it: struts, which struts share a node, and which
//! strut a point of the surface belongs to.
//!
//! A **strut** is a maximal chain of beams through nodes that have exactly two beams: the
//! lattice splits each physical strut at its joint (centre → joint → corner), and that
//! joint is a seam in the middle of one strut, not a node where struts meet. A strut's
//! **end nodes** are the nodes at the ends of its chain (a node with one beam, or three
//! and more). Two struts **share a node** when they are the same strut or have an end node
//! in common — the relation `min_pore` is defined on. Nothing here depends on the cell's
//! topology: any strut directions, any number of beams at a node.
//!
//! Each beam is read as the solid swept by a ball whose radius goes linearly from `r1` at
//! node `a` to `r2` at node `b` (a capsule for equal radii). The distance of a point from
//! a beam's surface is measured from the closest point of the beam's axis, minus the
//! radius there: exact for a capsule, within the taper's slope of exact for the frusta
//! the lattice builds (their radii differ by a few per cent). It is a measurement that
//! narrows where the mesh is looked at; decisions about the mesh are taken on the mesh.
//!
//! Invalid beams (an end out of range, both ends one node, non-finite coordinates or
//! radii, a negative radius) take no part; they are counted in [`Struts::invalid_beams`].

use crate::mesh::skeleton::Skeleton;
use crate::verify::bvh::TriangleBvh;
use crate::verify::distance::point_segment;
use crate::verify::topology::UnionFind;

/// "No node" or "no strut".
pub const NONE: u32 = u32::MAX;

pub struct Struts<'s> {
    pub skeleton: &'s Skeleton,
    /// The strut of each beam (`NONE` for an invalid beam).
    pub strut_of: Vec<u32>,
    /// Each strut's end nodes (`NONE` twice for a closed loop of two-beam nodes).
    pub ends: Vec<[u32; 2]>,
    /// Each strut's largest beam radius, mm.
    pub r_max: Vec<f64>,
    /// The largest radius of any valid beam, mm.
    pub radius_max: f64,
    /// Beams left out as invalid.
    pub invalid_beams: usize,
    strut_start: Vec<u32>,
    strut_beams: Vec<u32>,
    node_start: Vec<u32>,
    node_beams: Vec<u32>,
    /// Over the valid beams' boxes, each grown by the beam's larger radius.
    bvh: TriangleBvh,
}

fn finite(p: [f64; 3]) -> bool {
    p.iter().all(|x| x.is_finite())
}

/// The valid beams at each node, compressed rows (`node_start` has one entry more than
/// there are nodes; beams ascending).
fn beams_per_node(skeleton: &Skeleton, valid_ids: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let nn = skeleton.nodes.len();
    let mut node_start = vec![0u32; nn + 1];
    for &i in valid_ids {
        let b = skeleton.beams[i as usize];
        node_start[b.a as usize + 1] += 1;
        node_start[b.b as usize + 1] += 1;
    }
    for n in 0..nn {
        node_start[n + 1] += node_start[n];
    }
    let mut fill = node_start.clone();
    let mut node_beams = vec![0u32; node_start[nn] as usize];
    for &i in valid_ids {
        let b = skeleton.beams[i as usize];
        for n in [b.a, b.b] {
            node_beams[fill[n as usize] as usize] = i;
            fill[n as usize] += 1;
        }
    }
    (node_start, node_beams)
}

impl<'s> Struts<'s> {
    pub fn new(skeleton: &'s Skeleton) -> Struts<'s> {
        let nn = skeleton.nodes.len();
        let valid: Vec<bool> = skeleton
            .beams
            .iter()
            .map(|b| {
                (b.a as usize) < nn
                    && (b.b as usize) < nn
                    && b.a != b.b
                    && finite(skeleton.nodes[b.a as usize])
                    && finite(skeleton.nodes[b.b as usize])
                    && b.r1.is_finite()
                    && b.r2.is_finite()
                    && b.r1 >= 0.0
                    && b.r2 >= 0.0
            })
            .collect();
        let invalid_beams = valid.iter().filter(|&&v| !v).count();
        let valid_ids: Vec<u32> = (0..skeleton.beams.len() as u32)
            .filter(|&i| valid[i as usize])
            .collect();

        let (node_start, node_beams) = beams_per_node(skeleton, &valid_ids);
        let degree = |n: u32| node_start[n as usize + 1] - node_start[n as usize];

        // Chains through two-beam nodes.
        let mut uf = UnionFind::new(skeleton.beams.len());
        for n in 0..nn as u32 {
            if degree(n) == 2 {
                let s = node_start[n as usize] as usize;
                uf.union(node_beams[s], node_beams[s + 1]);
            }
        }
        let mut strut_of = vec![NONE; skeleton.beams.len()];
        let mut root_strut = vec![NONE; skeleton.beams.len()];
        let mut count = 0u32;
        for &i in &valid_ids {
            let r = uf.find(i) as usize;
            if root_strut[r] == NONE {
                root_strut[r] = count;
                count += 1;
            }
            strut_of[i as usize] = root_strut[r];
        }
        drop(root_strut);
        let ns = count as usize;
        let mut strut_start = vec![0u32; ns + 1];
        for &i in &valid_ids {
            strut_start[strut_of[i as usize] as usize + 1] += 1;
        }
        for s in 0..ns {
            strut_start[s + 1] += strut_start[s];
        }
        let mut fill = strut_start.clone();
        let mut strut_beams = vec![0u32; strut_start[ns] as usize];
        let mut ends = vec![[NONE; 2]; ns];
        let mut r_max = vec![0.0f64; ns];
        for &i in &valid_ids {
            let s = strut_of[i as usize] as usize;
            strut_beams[fill[s] as usize] = i;
            fill[s] += 1;
            let b = skeleton.beams[i as usize];
            r_max[s] = r_max[s].max(b.r1).max(b.r2);
            for n in [b.a, b.b] {
                if degree(n) != 2 {
                    let e = &mut ends[s];
                    if e[0] == NONE {
                        e[0] = n;
                    } else if e[1] == NONE {
                        e[1] = n;
                    }
                }
            }
        }
        let radius_max = r_max.iter().copied().fold(0.0, f64::max);

        let boxes: Vec<[[f64; 3]; 2]> = valid_ids
            .iter()
            .map(|&i| {
                let b = skeleton.beams[i as usize];
                let (p, q) = (skeleton.nodes[b.a as usize], skeleton.nodes[b.b as usize]);
                let r = b.r1.max(b.r2);
                [
                    [0, 1, 2].map(|k| p[k].min(q[k]) - r),
                    [0, 1, 2].map(|k| p[k].max(q[k]) + r),
                ]
            })
            .collect();
        let bvh = TriangleBvh::over_boxes(&boxes, valid_ids);
        Struts {
            skeleton,
            strut_of,
            ends,
            r_max,
            radius_max,
            invalid_beams,
            strut_start,
            strut_beams,
            node_start,
            node_beams,
            bvh,
        }
    }

    pub fn strut_count(&self) -> usize {
        self.ends.len()
    }

    /// The beams of strut `s`, ascending.
    pub fn beams_of(&self, s: u32) -> &[u32] {
        let s = s as usize;
        &self.strut_beams[self.strut_start[s] as usize..self.strut_start[s + 1] as usize]
    }

    /// The valid beams at node `n`, ascending.
    pub fn beams_at(&self, n: u32) -> &[u32] {
        let n = n as usize;
        &self.node_beams[self.node_start[n] as usize..self.node_start[n + 1] as usize]
    }

    /// Struts `a` and `b` are one strut or have an end node in common.
    pub fn share_a_node(&self, a: u32, b: u32) -> bool {
        if a == b {
            return true;
        }
        let (ea, eb) = (self.ends[a as usize], self.ends[b as usize]);
        ea.iter().any(|&n| n != NONE && eb.contains(&n))
    }

    /// Beam `i`'s axis end points and radii.
    pub fn beam(&self, i: u32) -> ([f64; 3], [f64; 3], f64, f64) {
        let b = self.skeleton.beams[i as usize];
        (
            self.skeleton.nodes[b.a as usize],
            self.skeleton.nodes[b.b as usize],
            b.r1,
            b.r2,
        )
    }

    /// Signed distance of `p` from beam `i`'s surface (negative inside) and the axis
    /// parameter of the closest point.
    pub fn beam_distance(&self, i: u32, p: [f64; 3]) -> (f64, f64) {
        let (a, b, r1, r2) = self.beam(i);
        let (s, d) = point_segment(p, a, b);
        (d - (r1 + s * (r2 - r1)), s)
    }

    /// Signed distance of `p` from strut `s`'s surface: the least over its beams.
    pub fn strut_distance(&self, s: u32, p: [f64; 3]) -> f64 {
        self.beams_of(s)
            .iter()
            .map(|&i| self.beam_distance(i, p).0)
            .fold(f64::INFINITY, f64::min)
    }

    /// Every valid beam whose box (grown by its radius) meets `query`; `f` returns false
    /// to stop.
    pub fn beams_near(&self, query: [[f64; 3]; 2], f: impl FnMut(u32) -> bool) {
        self.bvh.for_each_candidate(query, f);
    }

    /// The beam whose surface is nearest to `p`, if one is within `reach` of it (signed
    /// distance at most `reach`): `(beam, signed distance)`. Ties go to the lower beam.
    pub fn nearest_beam(&self, p: [f64; 3], reach: f64) -> Option<(u32, f64)> {
        let query = [p.map(|x| x - reach), p.map(|x| x + reach)];
        let mut best: Option<(u32, f64)> = None;
        self.beams_near(query, |i| {
            let d = self.beam_distance(i, p).0;
            if d <= reach && best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                best = Some((i, d));
            }
            true
        });
        best
    }
}
