//! The largest crease angle.
//!
//! **Reports** the largest angle between the normals of two triangles that share an edge
//! (0° flat, 180° folded flat back onto itself), over all two-triangle edges, with the
//! edge where it occurs. A smooth (G1) lattice should show only the tessellation's small
//! angles; a large value points at a fold or a cone point. Where the two triangles traverse
//! the edge the same way (inconsistent orientation), one normal is flipped first so the
//! angle still measures the geometry. Degenerate triangles (no normal) are skipped.

use crate::mesh::{cross, dot, norm, sub, Mesh};
use crate::verify::topology::Topology;
use rayon::prelude::*;

pub struct Crease {
    pub max_deg: f64,
    /// The edge (vertex pair) of the largest angle.
    pub at: Option<[u32; 2]>,
}

fn normal(mesh: &Mesh, t: usize) -> [f64; 3] {
    let [a, b, c] = mesh.triangle_points(t);
    cross(sub(b, a), sub(c, a))
}

impl Crease {
    pub fn check(mesh: &Mesh, topo: &Topology) -> Self {
        // Fixed chunks of the half-edge table; an edge belongs to the chunk of its first
        // half-edge, so every edge is measured once whatever the split.
        const CHUNK: usize = 1 << 16;
        let n = topo.half_edge_count();
        let best = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .filter_map(|c| {
                let mut best: Option<(f64, usize, [u32; 2])> = None;
                for (i, e) in topo.edges_in(c * CHUNK..((c + 1) * CHUNK).min(n)) {
                    if e.len() != 2 {
                        continue;
                    }
                    let (h0, h1) = (e.get(0), e.get(1));
                    let n0 = normal(mesh, h0.tri());
                    let mut n1 = normal(mesh, h1.tri());
                    if h0.from(mesh) == h1.from(mesh) {
                        n1 = n1.map(|x| -x);
                    }
                    if norm(n0) == 0.0 || norm(n1) == 0.0 {
                        continue;
                    }
                    // atan2 of |n0 × n1| and n0 · n1 stays accurate near 0° and 180°.
                    let deg = norm(cross(n0, n1)).atan2(dot(n0, n1)).to_degrees();
                    // Ties go to the first edge (edges come in table order).
                    if best.is_none_or(|b| deg > b.0) {
                        best = Some((deg, i, h0.vertices()));
                    }
                }
                best
            })
            // Ties go to the first edge, so the answer does not depend on the split.
            .reduce_with(|a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            });
        match best {
            Some((deg, _, at)) => Crease {
                max_deg: deg,
                at: Some(at),
            },
            None => Crease {
                max_deg: 0.0,
                at: None,
            },
        }
    }
}
