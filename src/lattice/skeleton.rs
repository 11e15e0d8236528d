//! The lattice's skeleton: nodes (voxel centres and corners) and beams with an end radius
//! at each end — the node-and-beam picture of the same part that the 3MF Beam Lattice
//! Extension carries (`emit::beam3mf`), what FE beam models and slicers with native
//! lattice support consume, and what the verifier's DFAM checks measure struts on. The
//! data types are `mesh::skeleton`'s (plain geometry that `verify` may read without
//! depending on the lattice); this module builds them from a layout.

use super::assemble::{stub_length, Layout};
use crate::ir::Trim;

pub use crate::mesh::skeleton::{Beam, Skeleton};

/// The node-and-beam skeleton of a lattice layout: connecting nodes (node order), then per
/// central cell (voxel order) its centre and its 8 joint points; a beam from each centre to
/// each of its joints (the central strut, radius `D_v/2`), from each joint to its corner
/// (the connecting strut, `D_v/2` → `D_n/2`), and a stub beam for each capped strut that
/// stays inside the part.
pub(crate) fn of_layout(layout: &Layout, centrals: &[usize], nodes: &[usize]) -> Skeleton {
    let (grid, grading) = (layout.grid(), layout.grading());
    let mut sk = Skeleton::default();
    let mut node_id = vec![u32::MAX; grid.num_nodes()];
    for &n in nodes {
        node_id[n] = sk.nodes.len() as u32;
        sk.nodes.push(grid.node_position(n));
    }
    for &v in centrals {
        let dv = grading.diameter[v].unwrap_or(0.0);
        let c = sk.nodes.len() as u32;
        sk.nodes.push(grid.voxel_centre(v));
        for s in 0..8 {
            let n = layout.corner_of(v, s);
            let jid = sk.nodes.len() as u32;
            sk.nodes.push(layout.joint_point(v, s));
            let dn = grading.node_diameter[n].unwrap_or(dv);
            sk.beams.push(Beam {
                a: c,
                b: jid,
                r1: dv / 2.0,
                r2: dv / 2.0,
            });
            sk.beams.push(Beam {
                a: jid,
                b: node_id[n],
                r1: dv / 2.0,
                r2: dn / 2.0,
            });
        }
    }
    // Stubs: connecting struts toward a voxel without a cell.
    let size = grid.size();
    let inside = |p: [f64; 3]| (0..3).all(|k| p[k] >= 0.0 && p[k] <= size[k]);
    let trimmed = layout.params().trim == Trim::Boundary;
    for &n in nodes {
        let dn = grading.node_diameter[n].unwrap_or(0.0);
        let stub = stub_length(layout.params().sides, dn);
        for s in 0..8 {
            let beyond = layout.voxel_beyond(n, s);
            if beyond.is_some_and(|w| grading.diameter[w].is_some()) {
                continue;
            }
            let p = grid.node_position(n);
            let d = layout.strut_direction(s);
            let e = [p[0] + stub * d[0], p[1] + stub * d[1], p[2] + stub * d[2]];
            // With `trim = boundary` stubs outside the box and into void voxels are cut.
            if trimmed && (!inside(e) || beyond.is_some()) {
                continue;
            }
            let id = sk.nodes.len() as u32;
            sk.nodes.push(e);
            sk.beams.push(Beam {
                a: node_id[n],
                b: id,
                r1: dn / 2.0,
                r2: dn / 2.0,
            });
        }
    }
    sk
}
