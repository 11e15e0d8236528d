//! Non-manifold vertices.
//!
//! **Invariant:** the triangles around each vertex form one edge-connected fan: walking
//! from triangle to triangle across edges that end at the vertex reaches all of them. Two
//! cones meeting at a tip, or two bodies touching at a corner, break it.
//!
//! Computed with one union–find over triangle corners: the corners at vertex v of two
//! triangles on a common edge through v are joined; a vertex whose corners form more than
//! one set is non-manifold.

use crate::mesh::Mesh;
use crate::verify::topology::{Topology, UnionFind};

pub struct NonmanifoldVertices {
    /// Vertex indices, ascending, with their number of separate fans.
    pub vertices: Vec<(u32, usize)>,
}

impl NonmanifoldVertices {
    pub fn check(mesh: &Mesh, topo: &Topology) -> Self {
        let corner = |t: usize, v: u32| -> u32 {
            let tri = mesh.triangles[t];
            let k = (0..3).find(|&k| tri[k] == v).unwrap_or(0);
            (3 * t + k) as u32
        };
        let mut uf = UnionFind::new(3 * mesh.triangles.len());
        for e in topo.edges() {
            let h0 = e.get(0);
            for v in h0.vertices() {
                let first = corner(h0.tri(), v);
                for h in e.iter().skip(1) {
                    uf.union(first, corner(h.tri(), v));
                }
            }
        }
        let mut fans = vec![0u32; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if !topo.regular[t] {
                continue;
            }
            for k in 0..3 {
                if uf.is_root((3 * t + k) as u32) {
                    fans[tri[k] as usize] += 1;
                }
            }
        }
        NonmanifoldVertices {
            vertices: fans
                .iter()
                .enumerate()
                .filter(|(_, &n)| n > 1)
                .map(|(v, &n)| (v as u32, n as usize))
                .collect(),
        }
    }
}
