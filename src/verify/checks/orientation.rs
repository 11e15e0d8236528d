//! Consistent orientation.
//!
//! **Invariant:** the two triangles on every two-triangle edge traverse it in opposite
//! directions, so that their normals agree about which side is outside. (An edge with more
//! than two triangles has no consistent orientation; `consistently_oriented` also requires
//! that there is none.)

use crate::mesh::Mesh;
use crate::verify::topology::Topology;

pub struct Orientation {
    /// Two-triangle edges traversed the same way by both, as vertex pairs.
    pub inconsistent_edges: Vec<[u32; 2]>,
}

impl Orientation {
    pub fn check(mesh: &Mesh, topo: &Topology) -> Self {
        Orientation {
            inconsistent_edges: topo
                .edges()
                .filter(|e| e.len() == 2 && e.get(0).from(mesh) == e.get(1).from(mesh))
                .map(|e| e.vertices())
                .collect(),
        }
    }
}
