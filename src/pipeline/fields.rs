//! The analysis' fields brought to the design grid, for the density VTI: the fine FE
//! model (`analyze.resolution`, a whole number `sub` of elements per voxel edge) is
//! reduced right after the solve, so that the build does not hold the fine vectors until
//! the outputs are written.
//!
//! Invariants: the fine grid's nodes `(sub·i, sub·j, sub·k)` are the design grid's nodes
//! `(i, j, k)`, so the displacement at a design node is the fine solution there, not an
//! average; a voxel's stresses are over the fine elements inside it that carry load
//! (solid and connected to a support), 0 where none does.

use crate::analyze::{FineGrid, Solution};
use crate::ir::Grid;

/// The fields of one analysis on the design grid.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisFields {
    /// Displacement per design-grid node (node index order), mm.
    pub displacement: Vec<[f64; 3]>,
    /// Mean von Mises stress over the voxel's load-carrying fine elements, MPa.
    pub von_mises_mean: Vec<f64>,
    /// Largest von Mises stress of those elements, MPa.
    pub von_mises_max: Vec<f64>,
}

impl AnalysisFields {
    /// Reduce `solution` (on `fine`, a refinement of `grid`) to the design grid.
    pub fn of(grid: &Grid, fine: &FineGrid, solution: &Solution) -> AnalysisFields {
        let s = fine.sub;
        let mut displacement = vec![[0.0; 3]; grid.num_nodes()];
        for k in 0..=grid.nz {
            for j in 0..=grid.ny {
                for i in 0..=grid.nx {
                    let f = fine.grid.node_index(i * s, j * s, k * s);
                    if let Some(u) = solution.u.get(3 * f..3 * f + 3) {
                        displacement[grid.node_index(i, j, k)] = [u[0], u[1], u[2]];
                    }
                }
            }
        }
        let n = grid.num_voxels();
        let (mut mean, mut max) = (vec![0.0; n], vec![0.0; n]);
        for v in 0..n {
            let (i, j, k) = grid.voxel_ijk(v);
            let (mut sum, mut count, mut top) = (0.0, 0usize, 0.0f64);
            for fk in k * s..(k + 1) * s {
                for fj in j * s..(j + 1) * s {
                    for fi in i * s..(i + 1) * s {
                        let e = fine.grid.voxel_index(fi, fj, fk);
                        if solution.kept.get(e).copied().unwrap_or(false) {
                            let vm = solution.von_mises.get(e).copied().unwrap_or(0.0);
                            sum += vm;
                            count += 1;
                            top = top.max(vm);
                        }
                    }
                }
            }
            if count > 0 {
                mean[v] = sum / count as f64;
                max[v] = top;
            }
        }
        AnalysisFields {
            displacement,
            von_mises_mean: mean,
            von_mises_max: max,
        }
    }
}
