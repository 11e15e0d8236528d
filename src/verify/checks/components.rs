//! Connected components.
//!
//! **Reports** (not an invariant: a build plate may hold several bodies) the number of
//! groups of triangles connected through shared edges, and through shared vertices. The two
//! differ when bodies touch only at a vertex. Triangles with a repeated index take no part.

use crate::mesh::Mesh;
use crate::verify::topology::{Topology, UnionFind};

pub struct Components {
    pub by_edge: usize,
    pub by_vertex: usize,
    /// For each triangle, the smallest triangle index of its edge component (u32::MAX for
    /// triangles that take no part).
    pub label: Vec<u32>,
}

impl Components {
    pub fn check(mesh: &Mesh, topo: &Topology) -> Self {
        let n = mesh.triangles.len();
        let mut uf = UnionFind::new(n);
        for e in topo.edges() {
            let first = e.get(0).tri() as u32;
            for h in e.iter().skip(1) {
                uf.union(first, h.tri() as u32);
            }
        }
        let label: Vec<u32> = (0..n as u32)
            .map(|t| {
                if topo.regular[t as usize] {
                    uf.find(t)
                } else {
                    u32::MAX
                }
            })
            .collect();
        let by_edge = (0..n)
            .filter(|&t| topo.regular[t] && label[t] == t as u32)
            .count();
        let mut vf = UnionFind::new(mesh.positions.len());
        let mut used = vec![false; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if topo.regular[t] {
                vf.union(tri[0], tri[1]);
                vf.union(tri[1], tri[2]);
                for &v in tri {
                    used[v as usize] = true;
                }
            }
        }
        let by_vertex = (0..mesh.positions.len() as u32)
            .filter(|&v| used[v as usize] && vf.is_root(v))
            .count();
        Components {
            by_edge,
            by_vertex,
            label,
        }
    }
}
