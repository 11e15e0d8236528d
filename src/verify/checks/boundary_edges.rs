//! Boundary edges.
//!
//! **Invariant:** every edge of a closed surface belongs to at least two triangles. An
//! edge used by exactly one triangle is a boundary edge: the surface has a hole or crack
//! there.

use crate::verify::topology::Topology;

pub struct BoundaryEdges {
    /// Vertex pairs (smaller index first), in edge-key order.
    pub edges: Vec<[u32; 2]>,
}

impl BoundaryEdges {
    pub fn check(topo: &Topology) -> Self {
        BoundaryEdges {
            edges: topo
                .edges()
                .filter(|e| e.len() == 1)
                .map(|e| e.vertices())
                .collect(),
        }
    }
}
