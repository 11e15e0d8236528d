//! Galerkin coarse operators `Pᵀ A P` as 27-point block stencils, in f64.
//!
//! Invariants: the first coarse level is assembled straight from the voxels — the
//! child-to-parent prolongation of a voxel depends only on its position in the parent, so
//! `Pᵀ K_e P = E_e·G_c` with eight precomputed `G_c`, and voxels touching fixed DOFs get
//! their own `G` from the masked `M K_e M` (so the boundary conditions are carried down
//! exactly); every later level is the Galerkin product of the previous stencil. Stencil
//! entries towards nodes outside a grid are never written, so they stay exactly zero.
//! Odd and non-power-of-two grids work unchanged: the last coarse element may overhang
//! the fine grid by one fine element, and overhanging children contribute nothing.

use crate::fem::grid::{
    coarse_support, fine_to_coarse, for_each_coarse_corner, stencil_slot, Dims, STENCIL_LEN,
};
use crate::fem::hex8::{ElementMatrix, DOFS};
use crate::fem::operator::FineOperator;
use crate::fem::team::Team;

/// `Pᵀ K̂ P` per child position of the first coarsening, and the masked blocks of the
/// voxels that touch fixed DOFs (they depend on the structure only, not the moduli).
pub(crate) struct FirstCoarse {
    child_g: Vec<ElementMatrix>,
    /// Per voxel: index into `masked_g`, or `u32::MAX`.
    masked_index: Vec<u32>,
    masked_g: Vec<ElementMatrix>,
}

impl FirstCoarse {
    pub fn new(dims: Dims, ke: &ElementMatrix, fixed: &[bool]) -> FirstCoarse {
        let f = dims.factors();
        let child_g = (0..8)
            .map(|c| triple_product(&child_prolongation(c, f), ke))
            .collect();
        let mut masked_index = vec![u32::MAX; dims.num_voxels()];
        let mut masked_g = Vec::new();
        for (e, slot) in masked_index.iter_mut().enumerate() {
            let [i, j, k] = dims.voxel_ijk(e);
            let nodes = dims.voxel_nodes(i, j, k);
            let mut mask = [1.0; DOFS];
            let mut any = false;
            for b in 0..8 {
                for d in 0..3 {
                    if fixed[3 * nodes[b] + d] {
                        mask[3 * b + d] = 0.0;
                        any = true;
                    }
                }
            }
            if any {
                let mut km = *ke;
                for r in 0..DOFS {
                    for c in 0..DOFS {
                        km[r][c] *= mask[r] * mask[c];
                    }
                }
                let c = (i % f[0]) + 2 * (j % f[1]) + 4 * (k % f[2]);
                *slot = masked_g.len() as u32;
                masked_g.push(triple_product(&child_prolongation(c, f), &km));
            }
        }
        FirstCoarse {
            child_g,
            masked_index,
            masked_g,
        }
    }

    /// The first coarse level's stencil (on `cd`), `Pᵀ (M K M) P`, from the operator's
    /// moduli.
    pub fn assemble(&self, team: &Team, op: &FineOperator, cd: Dims) -> Vec<f64> {
        let f = op.dims.factors();
        let fnel = op.dims.n;
        let cn = cd.n;
        let [csx, csy, _] = cd.nodes();
        let mut st = vec![0.0; cd.num_nodes() * STENCIL_LEN];
        team.chunks([&mut st[..]], STENCIL_LEN * csx, |row, [sr]| {
            let cj = row % csy;
            let ck = row / csy;
            for ci in 0..csx {
                let out = &mut sr[ci * STENCIL_LEN..(ci + 1) * STENCIL_LEN];
                for dk in 0..2 {
                    if ck < dk || ck - dk >= cn[2] {
                        continue;
                    }
                    for dj in 0..2 {
                        if cj < dj || cj - dj >= cn[1] {
                            continue;
                        }
                        for di in 0..2 {
                            if ci < di || ci - di >= cn[0] {
                                continue;
                            }
                            let ce = [ci - di, cj - dj, ck - dk];
                            self.add_coarse_element(op, f, fnel, ce, [di, dj, dk], out);
                        }
                    }
                }
            }
        });
        st
    }

    /// Add coarse element `ce`'s contributions to the stencil row `out` of its local node
    /// `(di, dj, dk)`: `s_e · G` of each of its (up to eight) child voxels.
    #[inline]
    fn add_coarse_element(
        &self,
        op: &FineOperator,
        f: [usize; 3],
        fnel: [usize; 3],
        ce: [usize; 3],
        [di, dj, dk]: [usize; 3],
        out: &mut [f64],
    ) {
        let a = di + 2 * dj + 4 * dk;
        for c in 0..8 {
            let off = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            if (0..3).any(|ax| off[ax] >= f[ax]) {
                continue;
            }
            let fe = [0, 1, 2].map(|ax| ce[ax] * f[ax] + off[ax]);
            if (0..3).any(|ax| fe[ax] >= fnel[ax]) {
                continue;
            }
            let e = fe[0] + fnel[0] * (fe[1] + fnel[1] * fe[2]);
            let s = op.scale[e];
            if s == 0.0 {
                continue;
            }
            let g = match self.masked_index[e] {
                u32::MAX => &self.child_g[c],
                m => &self.masked_g[m as usize],
            };
            for b in 0..8 {
                let slot = stencil_slot(
                    (b & 1) as isize - di as isize,
                    ((b >> 1) & 1) as isize - dj as isize,
                    ((b >> 2) & 1) as isize - dk as isize,
                );
                for d in 0..3 {
                    for d2 in 0..3 {
                        out[slot * 9 + 3 * d + d2] += s * g[3 * a + d][3 * b + d2];
                    }
                }
            }
        }
    }
}

/// Galerkin product `Pᵀ S P` of a fine stencil on `fd`, giving the stencil on `cd`.
pub(crate) fn galerkin(team: &Team, fd: Dims, fst: &[f64], cd: Dims) -> Vec<f64> {
    let f = fd.factors();
    let [fsx, fsy, _] = fd.nodes();
    let [csx, csy, _] = cd.nodes();
    let mut out = vec![0.0; cd.num_nodes() * STENCIL_LEN];
    team.chunks([&mut out[..]], STENCIL_LEN * csx, |row, [orow]| {
        let cj = row % csy;
        let ck = row / csy;
        for ci in 0..csx {
            let o = &mut orow[ci * STENCIL_LEN..(ci + 1) * STENCIL_LEN];
            let (xs, lx) = coarse_support(ci, f[0], fsx);
            let (ys, ly) = coarse_support(cj, f[1], fsy);
            let (zs, lz) = coarse_support(ck, f[2], fd.nodes()[2]);
            for &(fk, wk) in &zs[..lz] {
                for &(fj, wj) in &ys[..ly] {
                    for &(fi, wi) in &xs[..lx] {
                        let wf = wi * wj * wk;
                        let fnode = fd.node(fi, fj, fk);
                        let s = &fst[fnode * STENCIL_LEN..(fnode + 1) * STENCIL_LEN];
                        add_fine_node(fd, [fi, fj, fk], [ci, cj, ck], wf, s, o);
                    }
                }
            }
        }
    });
    out
}

/// Add fine node `fi`'s stencil row `s`, weighted by `wf` (its weight in coarse node
/// `ci`'s prolongation), to coarse row `o`: each neighbour block spread onto the coarse
/// nodes that interpolate the neighbour.
#[inline]
fn add_fine_node(
    fd: Dims,
    [fi, fj, fk]: [usize; 3],
    [ci, cj, ck]: [usize; 3],
    wf: f64,
    s: &[f64],
    o: &mut [f64],
) {
    let f = fd.factors();
    let [fsx, fsy, fsz] = fd.nodes();
    for dk in -1isize..=1 {
        let nk = fk as isize + dk;
        if nk < 0 || nk >= fsz as isize {
            continue;
        }
        let zc = fine_to_coarse(nk as usize, f[2]);
        for dj in -1isize..=1 {
            let nj = fj as isize + dj;
            if nj < 0 || nj >= fsy as isize {
                continue;
            }
            let yc = fine_to_coarse(nj as usize, f[1]);
            for di in -1isize..=1 {
                let ni = fi as isize + di;
                if ni < 0 || ni >= fsx as isize {
                    continue;
                }
                let xc = fine_to_coarse(ni as usize, f[0]);
                let blk = &s[stencil_slot(di, dj, dk) * 9..][..9];
                for_each_coarse_corner(&xc, &yc, &zc, |cx, cy, cz, wx, wy, wz| {
                    let w = wf * wx * wy * wz;
                    let slot = stencil_slot(
                        cx as isize - ci as isize,
                        cy as isize - cj as isize,
                        cz as isize - ck as isize,
                    );
                    let ob = &mut o[slot * 9..slot * 9 + 9];
                    for m in 0..9 {
                        ob[m] += w * blk[m];
                    }
                });
            }
        }
    }
}

/// Prolongation from the eight coarse-element DOFs to the eight DOFs of the fine voxel at
/// child position `c` (bit pattern like a local node) for per-axis factors `f`.
fn child_prolongation(c: usize, f: [usize; 3]) -> ElementMatrix {
    let off = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
    let mut p = [[0.0; DOFS]; DOFS];
    for b in 0..8 {
        let bl = [b & 1, (b >> 1) & 1, (b >> 2) & 1];
        for cb in 0..8 {
            let cl = [cb & 1, (cb >> 1) & 1, (cb >> 2) & 1];
            let mut w = 1.0;
            for ax in 0..3 {
                w *= if f[ax] == 1 {
                    if bl[ax] == cl[ax] {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    // Fine coordinate within the parent, in fine voxels: 0, 1 or 2.
                    let t = (off[ax] + bl[ax]) as f64 / 2.0;
                    if cl[ax] == 0 {
                        1.0 - t
                    } else {
                        t
                    }
                };
            }
            for d in 0..3 {
                p[3 * b + d][3 * cb + d] = w;
            }
        }
    }
    p
}

/// `Pᵀ K P` for 24×24 matrices.
fn triple_product(p: &ElementMatrix, k: &ElementMatrix) -> ElementMatrix {
    let mut kp = [[0.0; DOFS]; DOFS];
    for i in 0..DOFS {
        for j in 0..DOFS {
            kp[i][j] = (0..DOFS).map(|m| k[i][m] * p[m][j]).sum();
        }
    }
    let mut g = [[0.0; DOFS]; DOFS];
    for i in 0..DOFS {
        for j in 0..DOFS {
            g[i][j] = (0..DOFS).map(|m| p[m][i] * kp[m][j]).sum();
        }
    }
    g
}
