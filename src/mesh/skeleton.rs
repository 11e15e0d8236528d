//! The node-and-beam skeleton of a lattice as plain data: nodes (mm) and beams between
//! them, each a conical frustum with an end radius at each end. The lattice builds it
//! (`lattice::skeleton`), the 3MF Beam Lattice Extension writer and the FE beam model read
//! it, and the verifier's DFAM checks measure strut angles, diameters and pores on it. It
//! lives beside the mesh because, like the mesh, it is geometry that every later stage
//! may read without depending on how it was made.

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
    /// Every node moved by `by` (from the grid's frame to the spec's, as the mesh is).
    pub fn moved(mut self, by: [f64; 3]) -> Skeleton {
        for p in &mut self.nodes {
            for k in 0..3 {
                p[k] += by[k];
            }
        }
        self
    }
    /// Length of beam `i`, mm.
    pub fn beam_length(&self, i: usize) -> f64 {
        let (p, q) = (
            self.nodes[self.beams[i].a as usize],
            self.nodes[self.beams[i].b as usize],
        );
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    }
}
