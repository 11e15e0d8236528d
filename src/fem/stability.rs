//! Kinematic stability before any solve: is every loaded node held against rigid-body
//! motion?
//!
//! The material is split into face-connected components of voxels ([`face_components`];
//! two voxels that share only an edge or a corner form a hinge or a ball joint, i.e. a
//! mechanism, so they do not hold each other). A component is rigidly supported when its
//! fixed DOFs block all six rigid-body motions (the rank test of `crate::rigid`, on the
//! fixed nodes that touch it). A load is carried when at least one component touching
//! its node is rigidly supported. This catches an unsupported spec, a support that only
//! pins a line (rotation about it stays free), and a load on a part that void cuts off
//! from every support — all of which make the stiffness matrix singular (or, with an
//! ersatz modulus for void, so ill-conditioned that the answer means nothing).
//! `analyze::model` uses the same two functions to keep only the material a support
//! holds.

use super::grid::Dims;
use crate::rigid::{Constraints, UnitFrame};
use crate::union_find::UnionFind;

/// A loaded node that no rigidly supported material holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Unsupported {
    /// The loaded node.
    pub node: usize,
    /// Rigid-body motions still free for the best-supported component touching it (1–6;
    /// 6 means no support touches that material at all).
    pub free_motions: usize,
    /// Voxels in that component.
    pub component_voxels: usize,
}

/// The face-connected components of the material voxels of a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Components {
    /// Per voxel, its component (numbered in the order of their first voxel), or
    /// [`Components::NONE`] for a voxel without material.
    pub id: Vec<u32>,
    /// Voxels per component.
    pub voxels: Vec<usize>,
}

impl Components {
    /// The id of a voxel without material.
    pub const NONE: u32 = u32::MAX;

    pub fn count(&self) -> usize {
        self.voxels.len()
    }
}

/// Split the voxels with `material` into face-connected components (union–find over the
/// +x, +y and +z neighbours in index order, the smaller index as root: deterministic).
/// Grids have fewer than `u32::MAX` voxels (the front end's limit is far below).
pub fn face_components(dims: Dims, material: &[bool]) -> Components {
    let [nx, ny, nz] = dims.n;
    let nel = dims.num_voxels();
    assert_eq!(material.len(), nel, "one material flag per voxel");
    let mut uf = UnionFind::new(nel);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let e = dims.voxel(i, j, k);
                if !material[e] {
                    continue;
                }
                let up = [
                    (i + 1 < nx).then_some(e + 1),
                    (j + 1 < ny).then_some(e + nx),
                    (k + 1 < nz).then_some(e + nx * ny),
                ];
                for f in up.into_iter().flatten() {
                    if material[f] {
                        uf.union(e as u32, f as u32);
                    }
                }
            }
        }
    }
    let mut id = vec![Components::NONE; nel];
    let mut voxels = Vec::new();
    for e in 0..nel {
        if material[e] {
            let r = uf.find(e as u32) as usize;
            if id[r] == Components::NONE {
                id[r] = voxels.len() as u32;
                voxels.push(0);
            }
            id[e] = id[r];
            voxels[id[e] as usize] += 1;
        }
    }
    Components { id, voxels }
}

/// Per component, how many rigid motions its fixed DOFs leave free (0: rigidly
/// supported). A fixed node counts for every component with a voxel around it, once each;
/// positions in the unit frame of the grid's box (`crate::rigid`).
pub fn free_motions(dims: Dims, comps: &Components, fixed: &[bool]) -> Vec<usize> {
    let mut constraints = vec![Constraints::new(); comps.count()];
    let frame = UnitFrame::of_box(dims.n.map(|c| c as f64));
    let mut seen: Vec<u32> = Vec::with_capacity(8);
    for node in 0..dims.num_nodes() {
        let f = [0, 1, 2].map(|d| fixed[3 * node + d]);
        if !f.contains(&true) {
            continue;
        }
        let [i, j, k] = dims.node_ijk(node);
        seen.clear();
        for v in dims.voxels_around(i, j, k).into_iter().flatten() {
            let c = comps.id[v];
            if c != Components::NONE && !seen.contains(&c) {
                seen.push(c);
            }
        }
        let p = frame.map([i as f64, j as f64, k as f64]);
        for &c in &seen {
            for d in (0..3).filter(|&d| f[d]) {
                constraints[c as usize].fix(p, d);
            }
        }
    }
    constraints.iter().map(Constraints::free_motions).collect()
}

/// Check that every node in `loaded` is held. `dims`: the voxel grid; `material`: per
/// voxel, does it carry stiffness; `fixed`: per DOF (3 per node).
pub fn check_supported(
    dims: Dims,
    material: &[bool],
    fixed: &[bool],
    loaded: &[usize],
) -> Result<(), Unsupported> {
    let comps = face_components(dims, material);
    let free = free_motions(dims, &comps, fixed);
    for &node in loaded {
        let [ni, nj, nk] = dims.node_ijk(node);
        // The best-supported component around the node (fewest free motions, then the
        // first in local-node order).
        let mut best: Option<(usize, u32)> = None;
        for v in dims.voxels_around(ni, nj, nk).into_iter().flatten() {
            let c = comps.id[v];
            if c == Components::NONE {
                continue;
            }
            let f = free[c as usize];
            if best.is_none_or(|(bf, _)| f < bf) {
                best = Some((f, c));
            }
        }
        match best {
            Some((0, _)) => {}
            Some((f, c)) => {
                return Err(Unsupported {
                    node,
                    free_motions: f,
                    component_voxels: comps.voxels[c as usize],
                })
            }
            None => {
                return Err(Unsupported {
                    node,
                    free_motions: 6,
                    component_voxels: 0,
                })
            }
        }
    }
    Ok(())
}
