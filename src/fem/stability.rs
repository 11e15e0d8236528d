//! Kinematic stability before any solve: is every loaded node held against rigid-body
//! motion?
//!
//! The material is split into face-connected components of voxels (two voxels that share
//! only an edge or a corner form a hinge or a ball joint, i.e. a mechanism, so they do not
//! hold each other). A component is rigidly supported when its fixed DOFs block all six
//! rigid-body motions: the 6×6 Gram matrix of the rigid-body modes sampled at the fixed
//! DOFs has full rank. A load is carried when at least one component touching its node is
//! rigidly supported. This catches an unsupported spec, a support that only pins a line
//! (rotation about it stays free), and a load on a part that void cuts off from every
//! support — all of which make the stiffness matrix singular (or, with an ersatz modulus
//! for void, so ill-conditioned that the answer means nothing).

use nalgebra::{Matrix6, SymmetricEigen, Vector6};

/// Eigenvalues of the (normalised) Gram matrix below this fraction of the largest count as
/// zero. Positions are scaled to the unit box, so a genuine constraint contributes at
/// least ~(h / L)² ≈ 1e-6 for a 1000-voxel-long part, while rounding on an exactly
/// rank-deficient matrix is ~1e-16.
const RANK_TOLERANCE: f64 = 1e-12;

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

/// Check that every node in `loaded` is held. `n`: voxels per axis; `material`: per voxel,
/// does it carry stiffness; `fixed`: per DOF (3 per node).
pub fn check_supported(
    n: [usize; 3],
    material: &[bool],
    fixed: &[bool],
    loaded: &[usize],
) -> Result<(), Unsupported> {
    let [nx, ny, nz] = n;
    let (sx, sy) = (nx + 1, ny + 1);
    let nel = nx * ny * nz;
    // Union-find over face neighbours, deterministic (index order).
    let mut parent: Vec<usize> = (0..nel).collect();
    fn find(p: &mut [usize], mut a: usize) -> usize {
        while p[a] != a {
            p[a] = p[p[a]];
            a = p[a];
        }
        a
    }
    for e in 0..nel {
        if !material[e] {
            continue;
        }
        let (i, j, k) = (e % nx, (e / nx) % ny, e / (nx * ny));
        let mut nbrs = [usize::MAX; 3];
        if i + 1 < nx {
            nbrs[0] = e + 1;
        }
        if j + 1 < ny {
            nbrs[1] = e + nx;
        }
        if k + 1 < nz {
            nbrs[2] = e + nx * ny;
        }
        for f in nbrs {
            if f != usize::MAX && material[f] {
                let (ra, rb) = (find(&mut parent, e), find(&mut parent, f));
                if ra != rb {
                    parent[ra.max(rb)] = ra.min(rb);
                }
            }
        }
    }
    let root: Vec<usize> = (0..nel)
        .map(|e| {
            if material[e] {
                find(&mut parent, e)
            } else {
                usize::MAX
            }
        })
        .collect();
    // Gram matrices of rigid-body modes at fixed DOFs, per component root.
    let scale = 1.0 / (nx.max(ny).max(nz) as f64);
    let centre = [nx as f64 / 2.0, ny as f64 / 2.0, nz as f64 / 2.0];
    let mut gram: std::collections::BTreeMap<usize, (Matrix6<f64>, usize)> =
        std::collections::BTreeMap::new();
    for e in 0..nel {
        if root[e] == usize::MAX {
            continue;
        }
        let entry = gram.entry(root[e]).or_insert((Matrix6::zeros(), 0));
        entry.1 += 1;
        let (i, j, k) = (e % nx, (e / nx) % ny, e / (nx * ny));
        for b in 0..8 {
            let (ni, nj, nk) = (i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1));
            let node = ni + sx * (nj + sy * nk);
            let p = [
                (ni as f64 - centre[0]) * scale,
                (nj as f64 - centre[1]) * scale,
                (nk as f64 - centre[2]) * scale,
            ];
            for d in 0..3 {
                if !fixed[3 * node + d] {
                    continue;
                }
                // Mode values at this DOF: translations, then rotations ω × p.
                let mut r = Vector6::zeros();
                r[d] = 1.0;
                match d {
                    0 => {
                        r[4] = p[2];
                        r[5] = -p[1];
                    }
                    1 => {
                        r[3] = -p[2];
                        r[5] = p[0];
                    }
                    _ => {
                        r[3] = p[1];
                        r[4] = -p[0];
                    }
                }
                entry.0 += r * r.transpose();
            }
        }
    }
    let free: std::collections::BTreeMap<usize, usize> = gram
        .iter()
        .map(|(&c, (g, _))| {
            let ev = SymmetricEigen::new(*g).eigenvalues;
            let top = ev.iter().copied().fold(0.0f64, f64::max);
            let free = if top <= 0.0 {
                6
            } else {
                ev.iter().filter(|&&l| l <= RANK_TOLERANCE * top).count()
            };
            (c, free)
        })
        .collect();
    for &node in loaded {
        let (ni, nj, nk) = (node % sx, (node / sx) % sy, node / (sx * sy));
        let mut best: Option<(usize, usize)> = None;
        for b in 0..8 {
            let (di, dj, dk) = (b & 1, (b >> 1) & 1, (b >> 2) & 1);
            if ni < di || nj < dj || nk < dk {
                continue;
            }
            let (i, j, k) = (ni - di, nj - dj, nk - dk);
            if i >= nx || j >= ny || k >= nz {
                continue;
            }
            let c = root[i + nx * (j + ny * k)];
            if c == usize::MAX {
                continue;
            }
            let f = free[&c];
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
                    component_voxels: gram[&c].1,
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
