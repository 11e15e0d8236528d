//! The lattice's skeleton: nodes (voxel centres and corners) and beams with an end radius
//! at each end — the node-and-beam picture of the same part that the 3MF Beam Lattice
//! Extension carries (`emit::beam3mf`), and what FE beam models and slicers with native
//! lattice support consume.

/// One beam: a conical frustum from node `a` (radius `r1`) to node `b` (radius `r2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    pub a: u32,
    pub b: u32,
    pub r1: f64,
    pub r2: f64,
}

/// Nodes (mm) and beams between them. Node indices are dense and every beam's ends are
/// distinct nodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    pub nodes: Vec<[f64; 3]>,
    pub beams: Vec<Beam>,
}

impl Skeleton {
    /// Length of beam `i`, mm.
    pub fn beam_length(&self, i: usize) -> f64 {
        let (p, q) = (
            self.nodes[self.beams[i].a as usize],
            self.nodes[self.beams[i].b as usize],
        );
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    }
}
