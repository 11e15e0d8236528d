//! Solids and cavities (LANGUAGE.md §3 `solids`, `cavities`).
//!
//! **Reports** how the shells (edge-connected components) nest: a shell inside another
//! closed shell is a cavity (trapped powder or resin: a skin that closes a lattice in makes
//! one), a shell inside none is a solid. A built part passes with one solid; a cavity
//! fails it when `dfam.drainable = true`.
//!
//! "Inside" is decided exactly: a shell A is inside a closed shell B when a ray from a
//! vertex of A crosses B an odd number of times (`exact::ray_crosses_x`, with a symbolic
//! perturbation, so rays through edges and vertices count right). Shells that intersect
//! each other are reported by the self-intersection check; for them the vertex chosen
//! decides. Only closed shells (no boundary or non-manifold edge) can hold anything.
//!
//! One pass over the triangles serves every shell: each triangle is tested against the
//! start points whose (y, z) lies in its (y, z) box, found by binary search in the start
//! points sorted by y.

use crate::mesh::Mesh;
use crate::verify::exact::ray_crosses_x;
use crate::verify::topology::Topology;
use crate::verify::{Place, PLACES};
use rayon::prelude::*;

/// Triangles per parallel work item.
const BLOCK: usize = 1 << 14;

pub struct Shells {
    pub solids: usize,
    pub cavities: usize,
    /// Per shell (in order of first triangle): its first triangle, its start point and
    /// the number of closed shells it lies inside.
    pub shells: Vec<(u32, [f64; 3], usize)>,
}

impl Shells {
    /// `label[t]` is triangle t's component (its smallest triangle), `u32::MAX` for
    /// triangles that take no part.
    pub fn check(mesh: &Mesh, topo: &Topology, label: &[u32]) -> Self {
        let roots: Vec<u32> = (0..label.len() as u32)
            .filter(|&t| label[t as usize] == t)
            .collect();
        let start = |r: u32| mesh.positions[mesh.triangles[r as usize][0] as usize];
        if roots.len() <= 1 {
            return Shells {
                solids: roots.len(),
                cavities: 0,
                shells: roots.iter().map(|&r| (r, start(r), 0)).collect(),
            };
        }
        let shell_of = |t: usize| -> Option<usize> {
            let l = label[t];
            (l != u32::MAX).then(|| roots.partition_point(|&r| r < l))
        };
        let mut closed = vec![true; roots.len()];
        for e in topo.edges() {
            if e.len() != 2 {
                for h in e.iter() {
                    if let Some(s) = shell_of(h.tri()) {
                        closed[s] = false;
                    }
                }
            }
        }
        // Start points sorted by (y, then shell).
        let mut points: Vec<(f64, usize)> = roots
            .iter()
            .enumerate()
            .map(|(s, &r)| (start(r)[1], s))
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let crossings: Vec<Vec<(usize, usize)>> = (0..mesh.triangles.len())
            .into_par_iter()
            .step_by(BLOCK)
            .map(|t0| {
                let mut out = Vec::new();
                for t in t0..(t0 + BLOCK).min(mesh.triangles.len()) {
                    let Some(b) = shell_of(t).filter(|&b| closed[b]) else {
                        continue;
                    };
                    let p = mesh.triangle_points(t);
                    let (ylo, yhi) = (
                        p[0][1].min(p[1][1]).min(p[2][1]),
                        p[0][1].max(p[1][1]).max(p[2][1]),
                    );
                    let (zlo, zhi) = (
                        p[0][2].min(p[1][2]).min(p[2][2]),
                        p[0][2].max(p[1][2]).max(p[2][2]),
                    );
                    let xhi = p[0][0].max(p[1][0]).max(p[2][0]);
                    let first = points.partition_point(|q| q.0 < ylo);
                    for &(y, a) in &points[first..] {
                        if y > yhi {
                            break;
                        }
                        let q = start(roots[a]);
                        if a != b
                            && q[2] >= zlo
                            && q[2] <= zhi
                            && q[0] <= xhi
                            && ray_crosses_x(q, p)
                        {
                            out.push((a, b));
                        }
                    }
                }
                out
            })
            .collect();
        let mut all: Vec<(usize, usize)> = crossings.concat();
        all.sort_unstable();
        let mut depth = vec![0usize; roots.len()];
        let mut i = 0;
        while i < all.len() {
            let mut j = i + 1;
            while j < all.len() && all[j] == all[i] {
                j += 1;
            }
            if (j - i) % 2 == 1 {
                depth[all[i].0] += 1;
            }
            i = j;
        }
        let cavities = depth.iter().filter(|&&d| d > 0).count();
        Shells {
            solids: roots.len() - cavities,
            cavities,
            shells: roots
                .iter()
                .zip(&depth)
                .map(|(&r, &d)| (r, start(r), d))
                .collect(),
        }
    }

    /// The shells inside another (`inside = true`) or inside none, at most [`PLACES`]:
    /// a vertex of each and its first triangle.
    pub fn places(&self, inside: bool) -> Vec<Place> {
        self.shells
            .iter()
            .filter(|s| (s.2 > 0) == inside)
            .take(PLACES)
            .map(|&(t, p, _)| Place {
                what: "shell",
                at: p,
                points: Vec::new(),
                triangles: vec![t],
                value: None,
            })
            .collect()
    }
}
