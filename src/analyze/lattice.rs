//! The [`LatticeBuilder`] the pipeline uses: the design's BCC cells (sides, tolerance,
//! trim) through `crate::lattice`, for any per-voxel cell volume fractions — the uniform
//! and optimized-topology comparison lattices, and the FGL itself in the paper benchmark.
//!
//! Each build takes the joint offset δ from its own largest diameter (the lattice's volume
//! does not depend on δ beyond rounding, which `tests/lattice.rs` checks), so a comparison
//! lattice whose cells are fatter than the FGL's largest still fits.

use super::LatticeBuilder;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grid, Lattice};
use crate::lattice::assemble::{self, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::lattice::map::DiameterMap;
use crate::mesh::Mesh;

/// The design's cells, with the measured volume-fraction ↔ diameter map.
pub struct CellLattice {
    grid: Grid,
    lattice: Lattice,
    map: DiameterMap,
}

impl CellLattice {
    /// Measure the map for the design's voxel and cell settings.
    pub fn new(design: &Design) -> Result<CellLattice, Diagnostic> {
        let map = DiameterMap::measure(
            design.grid.voxel,
            design.lattice.sides,
            design.lattice.tolerance,
        )?;
        Ok(CellLattice::with_map(design, map))
    }
    /// Use an already measured map (the build driver has one).
    pub fn with_map(design: &Design, map: DiameterMap) -> CellLattice {
        CellLattice {
            grid: design.grid,
            lattice: design.lattice,
            map,
        }
    }
    pub fn map(&self) -> &DiameterMap {
        &self.map
    }
}

impl LatticeBuilder for CellLattice {
    fn build(&self, fractions: &[Option<f64>]) -> Result<Mesh, Vec<Diagnostic>> {
        let (lo, hi) = self.map.fraction_range();
        let mut diameter = Vec::with_capacity(fractions.len());
        for f in fractions {
            diameter.push(match f {
                None => None,
                Some(f) => Some(self.map.diameter(f.clamp(lo, hi)).ok_or_else(|| {
                    vec![Diagnostic::error(
                        "fgl::analyze::fraction_out_of_map",
                        format!("cell volume fraction {f} is outside the cell's map"),
                    )]
                })?),
            });
        }
        let d_max = diameter.iter().flatten().fold(0.0f64, |a, d| a.max(*d));
        let joint_offset = assemble::joint_offset(self.grid.voxel, self.lattice.sides, d_max)
            .map_err(|e| vec![e])?;
        let grading = VoxelGrading {
            volume_fraction: fractions.to_vec(),
            node_diameter: grade::node_diameters(&self.grid, &diameter),
            diameter,
        };
        let params = LatticeParams {
            sides: self.lattice.sides,
            tolerance: self.lattice.tolerance,
            trim: self.lattice.trim,
            joint_offset,
        };
        Ok(assemble::assemble(&self.grid, &grading, &params, &|_| {})?.mesh)
    }
    fn fraction_range(&self) -> (f64, f64) {
        self.map.fraction_range()
    }
}
