//! DFAM: smallest pore (gap between surface parts).
//!
//! **Invariant:** in front of every triangle, along its outward normal, there is at least
//! `min_pore` of empty space before another part of the surface that faces back. The ray
//! from each triangle's centroid along its normal is tested against the BVH's candidates
//! within `min_pore`; hits on triangles that share a vertex with the source (its own sheet
//! of surface) or that face the same way (n_hit · n < 0 is required) are not gaps. This
//! is the gap a powder or resin must drain through, and it is what separates two struts
//! that nearly touch. Needs an outward-oriented mesh. The ray hit itself is a floating
//! point measurement (a distance, not a topological decision).

use crate::mesh::{cross, dot, norm, sub, Mesh};
use crate::verify::bvh::TriangleBvh;
use rayon::prelude::*;

/// Triangles per parallel work item.
const BLOCK: usize = 2048;

/// A gap: its width (mm) and the two triangles.
type Gap = (f64, u32, u32);

pub struct MinPore {
    /// The smallest gap found (below `limit`), mm, with its triangle pair.
    pub smallest: Option<Gap>,
    /// Triangles with a gap below the limit.
    pub narrow: usize,
    pub limit: f64,
}

/// Ray parameter of the hit of `o + s·d` (s in [0, max]) with triangle abc, if any
/// (Möller–Trumbore).
fn ray_hit(o: [f64; 3], d: [f64; 3], max: f64, [a, b, c]: [[f64; 3]; 3]) -> Option<f64> {
    let e1 = sub(b, a);
    let e2 = sub(c, a);
    let p = cross(d, e2);
    let det = dot(e1, p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = sub(o, a);
    let u = dot(s, p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = dot(e2, q) * inv;
    (t >= 0.0 && t <= max).then_some(t)
}

impl MinPore {
    /// `skip[t]` marks triangles to leave out (degenerate ones).
    pub fn check(mesh: &Mesh, skip: &[bool], limit: f64) -> Self {
        let ids: Vec<u32> = (0..mesh.triangles.len() as u32)
            .filter(|&t| !skip[t as usize])
            .collect();
        let bvh = TriangleBvh::build(mesh, ids.clone(), 0.0);
        let unit_normal = |t: usize| {
            let [a, b, c] = mesh.triangle_points(t);
            let n = cross(sub(b, a), sub(c, a));
            let l = norm(n);
            n.map(|x| x / l)
        };
        let per_block: Vec<(Option<Gap>, usize)> = ids
            .par_chunks(BLOCK)
            .map(|block| {
                let mut best: Option<Gap> = None;
                let mut narrow = 0;
                for &t in block {
                    let [a, b, c] = mesh.triangle_points(t as usize);
                    let o = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
                    let n = unit_normal(t as usize);
                    let e = [0, 1, 2].map(|k| o[k] + limit * n[k]);
                    let seg = [
                        [0, 1, 2].map(|k| o[k].min(e[k])),
                        [0, 1, 2].map(|k| o[k].max(e[k])),
                    ];
                    let tri = mesh.triangles[t as usize];
                    let mut hit: Option<(f64, u32)> = None;
                    bvh.for_each_candidate(seg, |h| {
                        let th = mesh.triangles[h as usize];
                        if h == t || th.iter().any(|v| tri.contains(v)) {
                            return true;
                        }
                        if dot(unit_normal(h as usize), n) >= 0.0 {
                            return true;
                        }
                        if let Some(s) = ray_hit(o, n, limit, mesh.triangle_points(h as usize)) {
                            if hit.is_none_or(|(bs, bh)| s < bs || (s == bs && h < bh)) {
                                hit = Some((s, h));
                            }
                        }
                        true
                    });
                    if let Some((s, h)) = hit {
                        narrow += 1;
                        if best.is_none_or(|(bs, _, _)| s < bs) {
                            best = Some((s, t, h));
                        }
                    }
                }
                (best, narrow)
            })
            .collect();
        let mut smallest: Option<Gap> = None;
        let mut narrow = 0;
        for (b, n) in per_block {
            narrow += n;
            if let Some(b) = b {
                if smallest.is_none_or(|s| b.0 < s.0) {
                    smallest = Some(b);
                }
            }
        }
        MinPore {
            smallest,
            narrow,
            limit,
        }
    }
    pub fn passed(&self) -> bool {
        self.narrow == 0
    }
    pub fn detail(&self) -> String {
        match self.smallest {
            None => format!("no gap narrower than {} mm in front of any face", self.limit),
            Some((g, a, b)) => format!(
                "{} triangles face another surface part closer than {} mm; smallest gap {:.4} mm (triangles {a} and {b})",
                self.narrow, self.limit, g
            ),
        }
    }
}
