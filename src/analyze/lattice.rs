//! The [`LatticeBuilder`] the pipeline uses: the design's BCC cells (sides, tolerance,
//! trim) through `crate::lattice`, for any per-voxel cell volume fractions — the uniform
//! and optimized-topology comparison lattices, and the FGL itself in the paper benchmark.
//!
//! Each build goes through `pipeline::lattice_of`, the lattice step of `fglc build`: the
//! joint offset δ comes from its own diameters, so a comparison lattice whose cells are
//! fatter than the FGL's largest still fits. Fractions outside the cell's reach are clamped
//! to it (`pipeline::reach`), as the build does; the comparison then reports that its
//! volume could not be matched.

use super::LatticeBuilder;
use crate::cell::map::VolumeFractionMap;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grid, Lattice};
use crate::lattice::assemble::{self, Assembly, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::lattice::skeleton::Skeleton;
use crate::lower::DesignSpans;
use crate::mesh::Mesh;
use crate::pipeline;

/// The design's cells, with the measured volume-fraction ↔ diameter map.
pub struct CellLattice {
    grid: Grid,
    lattice: Lattice,
    map: VolumeFractionMap,
}

impl CellLattice {
    /// Measure the map for the design's voxel and cell settings.
    pub fn new(design: &Design) -> Result<CellLattice, Diagnostic> {
        let map = VolumeFractionMap::for_cell(
            design.lattice.cell.into(),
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
    /// The reachable fractions, as the build keeps them.
    fn reach(&self) -> (f64, f64) {
        pipeline::reach(&self.map)
    }
}

impl CellLattice {
    /// The graded grid for `fractions`, clamped to the cell's reach as the build clamps.
    fn grading(&self, fractions: &[Option<f64>]) -> Result<VoxelGrading, Vec<Diagnostic>> {
        grade::grade_fractions(&self.grid, fractions, self.reach(), &|f| {
            self.map.diameter(f).ok()
        })
        .map_err(|e| vec![e])
    }

    /// The lattice for `fractions`, built as `fglc build` builds its own.
    fn assembly(
        &self,
        grading: &VoxelGrading,
    ) -> Result<(Assembly, LatticeParams), Vec<Diagnostic>> {
        pipeline::lattice_of(&self.grid, grading, &self.lattice)
            .map_err(|e| e.into_diagnostics(&DesignSpans::default()))
    }

    /// The lattice's mesh and skeleton (the frame model's input) for `fractions`.
    pub fn build_with_skeleton(
        &self,
        fractions: &[Option<f64>],
    ) -> Result<(Mesh, Skeleton), Vec<Diagnostic>> {
        let grading = self.grading(fractions)?;
        let (a, params) = self.assembly(&grading)?;
        let skeleton = assemble::skeleton_of(&self.grid, &grading, &params);
        Ok((a.mesh, skeleton))
    }
}

impl LatticeBuilder for CellLattice {
    fn build(&self, fractions: &[Option<f64>]) -> Result<Mesh, Vec<Diagnostic>> {
        Ok(self.assembly(&self.grading(fractions)?)?.0.mesh)
    }
    fn fraction_range(&self) -> (f64, f64) {
        self.reach()
    }
}
