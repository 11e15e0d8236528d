//! Non-manifold edges.
//!
//! **Invariant:** no edge belongs to more than two triangles. Three or more triangles on
//! one edge (a fin, two bodies sharing an edge, a doubled face) leave no well-defined
//! inside next to that edge.

use crate::verify::topology::Topology;

pub struct NonmanifoldEdges {
    /// Vertex pairs and the number of triangles on each, in edge-key order.
    pub edges: Vec<([u32; 2], usize)>,
}

impl NonmanifoldEdges {
    pub fn check(topo: &Topology) -> Self {
        NonmanifoldEdges {
            edges: topo
                .edges()
                .filter(|e| e.len() > 2)
                .map(|e| (e.vertices(), e.len()))
                .collect(),
        }
    }
}
