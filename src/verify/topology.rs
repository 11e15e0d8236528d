//! The edge table of a welded mesh: every half-edge (triangle corner to next corner),
//! ordered so that the half-edges of one undirected edge are adjacent, sorted by
//! `(edge key, id)`. Edge checks, components, crease angles and vertex fans all read it.
//!
//! Compact: the table holds only the half-edge ids (4 bytes each, 12 a triangle); keys are
//! recomputed from the mesh's triangles when read. It is built by a counting sort on the
//! smaller vertex (one pass to count, one to place) and a sort of each vertex's few
//! entries by (larger vertex, id) — the same order a global sort by `(key, id)` gives,
//! without storing the keys.
//!
//! Triangles with a repeated vertex index are left out: their "edges" include loops, and
//! they are reported as degenerate on their own.

use crate::mesh::Mesh;
use rayon::prelude::*;

/// One half-edge: the undirected edge key `(min << 32) | max` and its id `3 t + k`, the
/// edge from corner `k` to corner `k + 1` of triangle `t`. A value computed on reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct HalfEdge {
    pub key: u64,
    pub id: u32,
}

impl HalfEdge {
    pub fn of(mesh: &Mesh, id: u32) -> HalfEdge {
        let t = mesh.triangles[(id / 3) as usize];
        let k = (id % 3) as usize;
        let (a, b) = (t[k], t[(k + 1) % 3]);
        HalfEdge {
            key: (u64::from(a.min(b)) << 32) | u64::from(a.max(b)),
            id,
        }
    }
    pub fn tri(self) -> usize {
        (self.id / 3) as usize
    }
    pub fn slot(self) -> usize {
        (self.id % 3) as usize
    }
    pub fn from(self, mesh: &Mesh) -> u32 {
        mesh.triangles[self.tri()][self.slot()]
    }
    pub fn vertices(self) -> [u32; 2] {
        [(self.key >> 32) as u32, self.key as u32]
    }
}

/// One undirected edge: its half-edges, in id order.
#[derive(Clone, Copy)]
pub struct Edge<'a> {
    mesh: &'a Mesh,
    ids: &'a [u32],
}

impl<'a> Edge<'a> {
    pub fn len(&self) -> usize {
        self.ids.len()
    }
    pub fn get(&self, i: usize) -> HalfEdge {
        HalfEdge::of(self.mesh, self.ids[i])
    }
    pub fn iter(&self) -> impl Iterator<Item = HalfEdge> + 'a {
        let mesh = self.mesh;
        self.ids.iter().map(move |&id| HalfEdge::of(mesh, id))
    }
    /// The edge's vertices, smaller first.
    pub fn vertices(&self) -> [u32; 2] {
        self.get(0).vertices()
    }
}

pub struct Topology<'m> {
    mesh: &'m Mesh,
    /// Half-edge ids sorted by `(key, id)`.
    ids: Vec<u32>,
    /// Triangles that take part (no repeated index).
    pub regular: Vec<bool>,
    edge_count: usize,
}

impl<'m> Topology<'m> {
    pub fn new(mesh: &'m Mesh) -> Topology<'m> {
        let regular: Vec<bool> = mesh
            .triangles
            .iter()
            .map(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0])
            .collect();
        let nv = mesh.positions.len();
        // Counting sort by the smaller vertex: `end[v]` is first the count, then the end
        // of v's bucket; placing from the back leaves it at the bucket's start.
        let mut end = vec![0u32; nv + 1];
        let half = |t: usize, k: usize| {
            let tri = mesh.triangles[t];
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            (a.min(b), a.max(b))
        };
        for t in 0..mesh.triangles.len() {
            if regular[t] {
                for k in 0..3 {
                    end[half(t, k).0 as usize + 1] += 1;
                }
            }
        }
        for v in 0..nv {
            end[v + 1] += end[v];
        }
        let total = end[nv] as usize;
        let mut ids = vec![0u32; total];
        // end[v + 1] is now the end of v's bucket; fill from the back.
        for t in (0..mesh.triangles.len()).rev() {
            if regular[t] {
                for k in (0..3).rev() {
                    let v = half(t, k).0 as usize + 1;
                    end[v] -= 1;
                    ids[end[v] as usize] = (3 * t + k) as u32;
                }
            }
        }
        // end[v + 1] is the start of v's bucket now; end[0] = 0 is the start of vertex 0's.
        // Buckets are in vertex order and each is filled in id order; sort each by the
        // larger vertex (stable: ids stay ascending within an edge). Parallel over
        // contiguous groups of vertices.
        let starts: Vec<u32> = (0..=nv)
            .map(|v| if v < nv { end[v + 1] } else { total as u32 })
            .collect();
        drop(end);
        const GROUP: usize = 1 << 14;
        let mut rest: &mut [u32] = &mut ids;
        let mut pieces: Vec<(usize, &mut [u32])> = Vec::new();
        let mut v0 = 0usize;
        while v0 < nv {
            let v1 = (v0 + GROUP).min(nv);
            let len = (starts[v1] - starts[v0]) as usize;
            let (piece, tail) = rest.split_at_mut(len);
            pieces.push((v0, piece));
            rest = tail;
            v0 = v1;
        }
        pieces.into_par_iter().for_each(|(v0, piece)| {
            let base = starts[v0] as usize;
            let v1 = (v0 + GROUP).min(nv);
            for v in v0..v1 {
                let (a, b) = (starts[v] as usize - base, starts[v + 1] as usize - base);
                piece[a..b].sort_by_key(|&id| (half((id / 3) as usize, (id % 3) as usize).1, id));
            }
        });
        drop(starts);
        let mut topo = Topology {
            mesh,
            ids,
            regular,
            edge_count: 0,
        };
        topo.edge_count = topo.edges().count();
        topo
    }

    fn key(&self, i: usize) -> u64 {
        HalfEdge::of(self.mesh, self.ids[i]).key
    }

    /// Number of half-edges.
    pub fn half_edge_count(&self) -> usize {
        self.ids.len()
    }

    /// The undirected edges, in key order.
    pub fn edges(&self) -> impl Iterator<Item = Edge<'_>> + '_ {
        self.edges_in(0..self.ids.len()).map(|(_, e)| e)
    }

    /// The edges whose first half-edge lies at a position in `range`, with that position:
    /// disjoint ranges give disjoint edges, so callers can split the table between threads.
    pub fn edges_in(
        &self,
        range: std::ops::Range<usize>,
    ) -> impl Iterator<Item = (usize, Edge<'_>)> + '_ {
        let n = self.ids.len();
        let mut i = range.start.min(n);
        // Skip the tail of an edge that began before the range.
        while i > 0 && i < n && i < range.end && self.key(i) == self.key(i - 1) {
            i += 1;
        }
        let stop = range.end.min(n);
        std::iter::from_fn(move || {
            if i >= stop {
                return None;
            }
            let k = self.key(i);
            let mut j = i + 1;
            while j < n && self.key(j) == k {
                j += 1;
            }
            let e = (
                i,
                Edge {
                    mesh: self.mesh,
                    ids: &self.ids[i..j],
                },
            );
            i = j;
            Some(e)
        })
    }

    pub fn edge_count(&self) -> usize {
        self.edge_count
    }

    /// The triangles on the edge between vertices `e[0]` and `e[1]` (either order),
    /// ascending; found by binary search in the sorted table.
    pub fn edge_triangles(&self, e: [u32; 2]) -> Vec<u32> {
        let key = (u64::from(e[0].min(e[1])) << 32) | u64::from(e[0].max(e[1]));
        let first = self
            .ids
            .partition_point(|&id| HalfEdge::of(self.mesh, id).key < key);
        self.ids[first..]
            .iter()
            .map(|&id| HalfEdge::of(self.mesh, id))
            .take_while(|h| h.key == key)
            .map(|h| h.tri() as u32)
            .collect()
    }
}

pub use crate::union_find::UnionFind;
