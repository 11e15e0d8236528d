//! One coarse level of the preconditioner: its layout, its Galerkin stencil rounded to
//! f32 in the stencil kernel's layout, the inverse diagonal of the smoother, and the
//! transfer tables to the next finer level.

use super::transfer::Transfer;
use crate::fem::grid::{stencil_slot, Dims, Soa, STENCIL_LEN};
use crate::fem::kernel::{self, Haloed};
use crate::fem::team::Team;
use std::sync::Mutex;

pub(crate) struct Level {
    pub lay: Soa,
    /// Scratch for the stencil product's zero-haloed input (kept between products so its
    /// halo is zeroed once).
    halo: Mutex<Haloed>,
    /// The stencil in f32, by node row, slot, entry, node (`kernel`'s layout).
    stencil: Vec<f32>,
    /// Inverse diagonal (0 on DOFs without stiffness and on padding).
    pub inv_diag: Vec<f32>,
    /// The Chebyshev bound (largest eigenvalue estimate of `D⁻¹A`, with its safety
    /// factor).
    pub lambda: f32,
    /// Restriction to this level and prolongation from it (to and from the next finer).
    pub transfer: Transfer,
}

impl Level {
    /// The level on `dims` for the f64 stencil `stencil` (node-major blocks), below the
    /// level laid out as `finer`.
    pub fn new(team: &Team, dims: Dims, stencil: &[f64], finer: &Soa) -> Level {
        let nn = dims.num_nodes();
        let lay = Soa::new(dims);
        let mut inv_diag = vec![0.0; lay.len()];
        for dof in 0..3 * nn {
            let (node, d) = (dof / 3, dof % 3);
            let v = stencil[node * STENCIL_LEN + stencil_slot(0, 0, 0) * 9 + 4 * d];
            if v > 0.0 {
                inv_diag[lay.from_dof(dof)] = (1.0 / v) as f32;
            }
        }
        // Node-major f64 blocks to the f32 layout `[row][slot][entry][node]`.
        let sx = dims.nodes()[0];
        let row_len = kernel::stencil_row_len(&lay);
        let mut st32 = vec![0.0f32; row_len * (nn / sx)];
        team.chunks([&mut st32[..]], row_len, |row, [out]| {
            for i in 0..sx {
                let src = &stencil[(row * sx + i) * STENCIL_LEN..][..STENCIL_LEN];
                for (e, v) in src.iter().enumerate() {
                    out[e * lay.p + i] = *v as f32;
                }
            }
        });
        Level {
            halo: Mutex::new(Haloed::new(&lay)),
            transfer: Transfer::new(finer, &lay),
            lay,
            stencil: st32,
            inv_diag,
            lambda: 1.0,
        }
    }

    /// `y = S x` for this level's stencil `S`: `x` is first copied into a grid padded by
    /// one zero node on every side, so every node takes the same path without bounds
    /// tests. The stencil entries towards nodes outside the grid are exactly zero, so the
    /// padded terms add exact zeros. (Coarse grids are thin — a 60×20×4 grid's first
    /// coarse level has three node planes in z — so a bounds-tested path for boundary
    /// nodes would take most of the coarse levels' time.)
    pub fn apply(&self, team: &Team, x: &[f32], y: &mut [f32]) {
        // A poisoned lock only means another product panicked mid-fill; the fill below
        // rewrites every interior entry, so the buffer is still usable.
        let mut xh = self.halo.lock().unwrap_or_else(|e| e.into_inner());
        let lay = &self.lay;
        xh.fill(lay, x);
        let (xh, st) = (&*xh, &self.stencil[..]);
        team.chunks([y], 3 * lay.p, |row, [yr]| {
            kernel::stencil_row(lay, st, xh, row, yr)
        });
    }
}
