//! The edge table of a welded mesh: every half-edge (triangle corner to next corner),
//! sorted so that the half-edges of one undirected edge are adjacent. Edge checks,
//! components, crease angles and vertex fans all read it; building it once keeps the
//! verifier at one sort of 3T entries (12 bytes each).
//!
//! Triangles with a repeated vertex index are left out: their "edges" include loops, and
//! they are reported as degenerate on their own.

use crate::mesh::Mesh;
use rayon::prelude::*;

/// One half-edge: the undirected edge key `(min << 32) | max` and its id `3 t + k`, the
/// edge from corner `k` to corner `k + 1` of triangle `t`. Packed to 12 bytes (from 16
/// with the u64's alignment): the table is the verifier's largest array, 3 per triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(C, packed(4))]
pub struct HalfEdge {
    pub key: u64,
    pub id: u32,
}

impl HalfEdge {
    pub fn tri(self) -> usize {
        (self.id / 3) as usize
    }
    pub fn slot(self) -> usize {
        (self.id % 3) as usize
    }
    pub fn from(self, mesh: &Mesh) -> u32 {
        mesh.triangles[self.tri()][self.slot()]
    }
    pub fn to(self, mesh: &Mesh) -> u32 {
        mesh.triangles[self.tri()][(self.slot() + 1) % 3]
    }
    pub fn vertices(self) -> [u32; 2] {
        [(self.key >> 32) as u32, self.key as u32]
    }
}

const _: () = assert!(std::mem::size_of::<HalfEdge>() == 12);

pub struct Topology {
    /// Sorted by `(key, id)`.
    pub half_edges: Vec<HalfEdge>,
    /// Start of each undirected edge's run in `half_edges`, then `half_edges.len()`.
    pub starts: Vec<u32>,
    /// Triangles that take part (no repeated index).
    pub regular: Vec<bool>,
}

impl Topology {
    pub fn new(mesh: &Mesh) -> Topology {
        let regular: Vec<bool> = mesh
            .triangles
            .iter()
            .map(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0])
            .collect();
        let mut half_edges: Vec<HalfEdge> = Vec::with_capacity(3 * mesh.triangles.len());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if !regular[t] {
                continue;
            }
            for k in 0..3 {
                let a = tri[k];
                let b = tri[(k + 1) % 3];
                half_edges.push(HalfEdge {
                    key: (u64::from(a.min(b)) << 32) | u64::from(a.max(b)),
                    id: (3 * t + k) as u32,
                });
            }
        }
        half_edges.par_sort_unstable();
        let mut starts = Vec::with_capacity(half_edges.len() / 2 + 1);
        for i in 0..half_edges.len() {
            if i == 0 || half_edges[i].key != half_edges[i - 1].key {
                starts.push(i as u32);
            }
        }
        starts.push(half_edges.len() as u32);
        Topology {
            half_edges,
            starts,
            regular,
        }
    }

    /// The undirected edges, each as the slice of its half-edges.
    pub fn edges(&self) -> impl Iterator<Item = &[HalfEdge]> + '_ {
        self.starts
            .windows(2)
            .map(|w| &self.half_edges[w[0] as usize..w[1] as usize])
    }

    pub fn edge_count(&self) -> usize {
        self.starts.len() - 1
    }
}

/// Union–find with path halving and union by index (the smaller root wins, so results do
/// not depend on the order of unions).
pub struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let g = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = g;
            x = g;
        }
        x
    }
    pub fn union(&mut self, a: u32, b: u32) {
        let ra = self.find(a);
        let rb = self.find(b);
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi as usize] = lo;
        }
    }
    pub fn is_root(&self, x: u32) -> bool {
        self.parent[x as usize] == x
    }
}
