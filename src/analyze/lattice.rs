//! The [`LatticeBuilder`] the pipeline uses: the design's BCC cells (sides, tolerance,
//! trim) through `crate::lattice`, for any per-voxel cell volume fractions — the uniform
//! and optimized-topology comparison lattices, and the FGL itself in the paper benchmark.
//!
//! Each build takes the joint offset δ from its own diameters (`assemble::joint_offset`,
//! as `fglc build` does), so a comparison lattice whose cells are fatter than the FGL's
//! largest still fits. Fractions outside the cell's reach are clamped to it, as the build
//! does; the comparison then reports that its volume could not be matched.

use super::LatticeBuilder;
use crate::cell::map::VolumeFractionMap;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grid, Lattice};
use crate::lattice::assemble::{self, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::lattice::skeleton::Skeleton;
use crate::mesh::Mesh;

/// The design's cells, with the measured volume-fraction ↔ diameter map.
pub struct CellLattice {
    grid: Grid,
    lattice: Lattice,
    map: VolumeFractionMap,
}

impl CellLattice {
    /// Measure the map for the design's voxel and cell settings.
    pub fn new(design: &Design) -> Result<CellLattice, Diagnostic> {
        let map = VolumeFractionMap::new(
            design.grid.voxel,
            design.lattice.sides,
            design.lattice.tolerance,
        )
        .map_err(|e| e.to_diagnostic())?;
        Ok(CellLattice::with_map(design, map))
    }
    /// Use an already measured map (the build driver has one).
    pub fn with_map(design: &Design, map: VolumeFractionMap) -> CellLattice {
        CellLattice {
            grid: design.grid,
            lattice: design.lattice,
            map,
        }
    }
    pub fn map(&self) -> &VolumeFractionMap {
        &self.map
    }
    /// The reachable fractions, a hair inside the top as the build keeps it (the top is
    /// the diameter whose node and joint exactly fill half a half-diagonal).
    fn reach(&self) -> (f64, f64) {
        let (lo, hi) = self.map.vf_range();
        (lo, lo.max(hi * (1.0 - 1e-6)))
    }
}

impl CellLattice {
    /// The lattice's mesh and skeleton (the frame model's input) for `fractions`.
    pub fn build_with_skeleton(
        &self,
        fractions: &[Option<f64>],
    ) -> Result<(Mesh, Skeleton), Vec<Diagnostic>> {
        let (lo, hi) = self.reach();
        let clamped: Vec<Option<f64>> = fractions
            .iter()
            .map(|f| f.map(|f| f.clamp(lo, hi)))
            .collect();
        let mut diameter = Vec::with_capacity(clamped.len());
        for f in &clamped {
            diameter.push(match f {
                None => None,
                Some(f) => Some(self.map.diameter(*f).map_err(|e| vec![e.to_diagnostic()])?),
            });
        }
        let n = clamped.iter().flatten().count().max(1);
        let grading = VoxelGrading {
            requested_volume_fraction: fractions.iter().flatten().sum::<f64>() / n as f64,
            clamped_voxels: fractions
                .iter()
                .flatten()
                .filter(|f| **f < lo || **f > hi)
                .count(),
            volume_fraction: clamped,
            node_diameter: grade::node_diameters(&self.grid, &diameter),
            diameter,
        };
        let joint_offset = assemble::joint_offset(&self.grid, &grading, self.lattice.sides)
            .map_err(|e| vec![e])?;
        let params = LatticeParams {
            sides: self.lattice.sides,
            tolerance: self.lattice.tolerance,
            trim: self.lattice.trim,
            joint_offset,
        };
        let a = assemble::assemble(&self.grid, &grading, &params, &|_| {})?;
        Ok((a.mesh, a.skeleton))
    }
}

impl LatticeBuilder for CellLattice {
    fn build(&self, fractions: &[Option<f64>]) -> Result<Mesh, Vec<Diagnostic>> {
        Ok(self.build_with_skeleton(fractions)?.0)
    }
    fn fraction_range(&self) -> (f64, f64) {
        self.reach()
    }
}
