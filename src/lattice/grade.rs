//! Grading (paper §3.2–3.3): the cell volume fraction of every voxel, from the optimizer's
//! filtered densities (`density(min, max)`) or uniform (`uniform(f)`); the strut diameter
//! of every central cell through the cell's exact volume-fraction map; and the node
//! diameter of every connecting cell, the mean of its existing neighbours' diameters.
//!
//! Rules, each an answer to "what does the AM engineer expect":
//! - a design voxel gets `min + (max − min)·ρ` with ρ clamped to [0, 1] (the filter keeps
//!   ρ in range; clamping only guards the last rounding), or the uniform fraction;
//! - a solid voxel gets the grading's largest fraction (`max`, or the uniform one);
//! - a void voxel gets no cell (`None`) and does not count in any mean;
//! - a grid node touched by at least one cell gets a connecting cell whose diameter is the
//!   mean over the 1–8 voxels around it that have a cell, summed in voxel order.
//!
//! The diameter map is passed in as a function so that this module does not depend on how
//! the cell computes it (the cell stage owns the exact map).

use crate::diag::Diagnostic;
use crate::ir::{Grading, Grid, VoxelKind};

/// Per-voxel grading result. Entries are in voxel index order; `None` means no cell.
#[derive(Clone, Debug, PartialEq)]
pub struct VoxelGrading {
    /// The fraction each cell is built for (the grading's, clamped to what the cell
    /// reaches).
    pub volume_fraction: Vec<Option<f64>>,
    /// Voxels whose grading fraction lay outside the cell's reach and were clamped to it.
    pub clamped_voxels: usize,
    /// Mean of the grading's fractions before clamping (= the target when nothing was
    /// clamped).
    pub requested_volume_fraction: f64,
    pub diameter: Vec<Option<f64>>,
    /// Per grid node (node index order): the connecting cell's node diameter.
    pub node_diameter: Vec<Option<f64>>,
}

impl VoxelGrading {
    /// Mean cell volume fraction over the voxels with a cell (LANGUAGE.md §3
    /// `target_volume_fraction`), summed in voxel order; 0 when there is no cell.
    pub fn target_volume_fraction(&self) -> f64 {
        mean(self.volume_fraction.iter().flatten().copied())
    }
    pub fn central_cells(&self) -> usize {
        self.diameter.iter().flatten().count()
    }
    pub fn connecting_cells(&self) -> usize {
        self.node_diameter.iter().flatten().count()
    }
    /// (smallest, largest) central-cell diameter, mm; `None` without cells.
    pub fn diameter_range(&self) -> Option<(f64, f64)> {
        let mut it = self.diameter.iter().flatten().copied();
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), d| (lo.min(d), hi.max(d))))
    }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The volume fraction of each voxel's cell.
pub fn volume_fractions(
    voxels: &[VoxelKind],
    grading: &Grading,
    densities: Option<&[f64]>,
) -> Result<Vec<Option<f64>>, Diagnostic> {
    let (lo, hi) = grading.cell_fraction_range();
    let rho = match (grading, densities) {
        (Grading::Density { .. }, None) => {
            return Err(Diagnostic::error(
                "fgl::lattice::no_densities",
                "`grading = density(...)` needs the optimizer's densities, and none were given",
            )
            .with_help("add an `optimize` block, or use `grading = uniform(f)`"))
        }
        (Grading::Density { .. }, Some(d)) => {
            if d.len() != voxels.len() {
                return Err(Diagnostic::error(
                    "fgl::lattice::densities_size",
                    format!(
                        "{} densities for {} voxels",
                        d.len(),
                        voxels.len()
                    ),
                )
                .with_help("this is a bug between the optimizer and the lattice stage; please report the spec"));
            }
            if let Some(i) = d.iter().position(|x| !x.is_finite()) {
                return Err(Diagnostic::error(
                    "fgl::lattice::density_not_finite",
                    format!("the optimizer's density of voxel {i} is {}", d[i]),
                )
                .with_help("this is a bug in the optimizer; please report the spec"));
            }
            Some(d)
        }
        (Grading::Uniform(_), _) => None,
    };
    Ok(voxels
        .iter()
        .enumerate()
        .map(|(i, kind)| match kind {
            VoxelKind::Void => None,
            VoxelKind::Solid => Some(hi),
            VoxelKind::Design => Some(match rho {
                Some(d) => lo + (hi - lo) * d[i].clamp(0.0, 1.0),
                None => lo,
            }),
        })
        .collect())
}

/// Grade a grid: volume fractions, central diameters through `diameter_of` (volume
/// fraction → diameter, mm; `None` when the fraction is outside the map), node diameters.
/// Fractions outside `reach` (the smallest and largest the cell can be built at) are
/// clamped into it and counted, so that the caller can say so; pass `(0, 1)` to clamp
/// nothing.
pub fn grade(
    grid: &Grid,
    voxels: &[VoxelKind],
    grading: &Grading,
    densities: Option<&[f64]>,
    reach: (f64, f64),
    diameter_of: &dyn Fn(f64) -> Option<f64>,
) -> Result<VoxelGrading, Diagnostic> {
    let requested = volume_fractions(voxels, grading, densities)?;
    grade_fractions(grid, &requested, reach, diameter_of)
}

/// [`grade`] from the fraction each voxel asks for (`None`: no cell), as the analysis'
/// comparison lattices give them.
pub fn grade_fractions(
    grid: &Grid,
    requested: &[Option<f64>],
    reach: (f64, f64),
    diameter_of: &dyn Fn(f64) -> Option<f64>,
) -> Result<VoxelGrading, Diagnostic> {
    if requested.len() != grid.num_voxels() {
        return Err(Diagnostic::error(
            "fgl::lattice::voxels_size",
            format!(
                "{} voxel fractions for a {}×{}×{} grid",
                requested.len(),
                grid.nx,
                grid.ny,
                grid.nz
            ),
        )
        .with_help("this is a bug in lowering; please report the spec"));
    }
    let requested_volume_fraction = mean(requested.iter().flatten().copied());
    let mut clamped_voxels = 0;
    let volume_fraction: Vec<Option<f64>> = requested
        .iter()
        .map(|f| {
            f.map(|f| {
                let c = f.clamp(reach.0, reach.1);
                if c != f {
                    clamped_voxels += 1;
                }
                c
            })
        })
        .collect();
    // The map is monotone, so the distinct fractions are few only for uniform grading;
    // evaluate it per voxel anyway (it is cheap) and report the first failure.
    let mut diameter = Vec::with_capacity(volume_fraction.len());
    for (i, f) in volume_fraction.iter().enumerate() {
        match f {
            None => diameter.push(None),
            Some(f) => match diameter_of(*f) {
                Some(d) if d.is_finite() && d > 0.0 => diameter.push(Some(d)),
                _ => {
                    let (x, y, z) = grid.voxel_ijk(i);
                    return Err(Diagnostic::error(
                        "fgl::lattice::fraction_out_of_map",
                        format!(
                            "voxel ({x}, {y}, {z}) asks for a cell volume fraction of {:.2} %, outside what the lattice's cell type can reach",
                            100.0 * f
                        ),
                    )
                    .with_help("keep the grading's fractions inside the range `fglc cell` reports for this cell"));
                }
            },
        }
    }
    let node_diameter = node_diameters(grid, &diameter);
    Ok(VoxelGrading {
        volume_fraction,
        clamped_voxels,
        requested_volume_fraction,
        diameter,
        node_diameter,
    })
}

/// The voxels around grid node `(i, j, k)` (up to 8), in voxel index order.
pub fn voxels_around_node(grid: &Grid, i: usize, j: usize, k: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(8);
    for dz in [1usize, 0] {
        for dy in [1usize, 0] {
            for dx in [1usize, 0] {
                // Voxel (i − dx, j − dy, k − dz) touches the node when it exists.
                if i >= dx && j >= dy && k >= dz {
                    let (x, y, z) = (i - dx, j - dy, k - dz);
                    if x < grid.nx && y < grid.ny && z < grid.nz {
                        out.push(grid.voxel_index(x, y, z));
                    }
                }
            }
        }
    }
    out.sort_unstable();
    out
}

/// Node diameter of every grid node: the mean of the existing neighbouring cells'
/// diameters, `None` where no neighbour has a cell.
pub fn node_diameters(grid: &Grid, diameter: &[Option<f64>]) -> Vec<Option<f64>> {
    let mut out = Vec::with_capacity(grid.num_nodes());
    for n in 0..grid.num_nodes() {
        let (i, j, k) = grid.node_ijk(n);
        let around = voxels_around_node(grid, i, j, k);
        let ds: Vec<f64> = around.iter().filter_map(|&v| diameter[v]).collect();
        out.push(if ds.is_empty() {
            None
        } else {
            Some(mean(ds.into_iter()))
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize, nz: usize) -> Grid {
        Grid {
            nx,
            ny,
            nz,
            voxel: 1.0,
        }
    }

    #[test]
    fn density_grading_maps_rho_linearly_solid_at_max_void_empty() {
        let kinds = [
            VoxelKind::Design,
            VoxelKind::Design,
            VoxelKind::Solid,
            VoxelKind::Void,
        ];
        let g = Grading::Density { min: 0.2, max: 0.6 };
        let vf = volume_fractions(&kinds, &g, Some(&[0.0, 0.5, 0.1, 0.9])).expect("ok");
        assert_eq!(vf, vec![Some(0.2), Some(0.4), Some(0.6), None]);
        // Out-of-range densities are clamped, non-finite ones refused.
        let vf = volume_fractions(&kinds[..1], &g, Some(&[1.0 + 1e-12])).expect("ok");
        assert_eq!(vf, vec![Some(0.6)]);
        let e = volume_fractions(&kinds[..1], &g, Some(&[f64::NAN])).expect_err("NaN");
        assert_eq!(e.code, "fgl::lattice::density_not_finite");
        let e = volume_fractions(&kinds, &g, None).expect_err("needs densities");
        assert_eq!(e.code, "fgl::lattice::no_densities");
    }

    #[test]
    fn uniform_grading_ignores_densities() {
        let kinds = [VoxelKind::Design, VoxelKind::Solid, VoxelKind::Void];
        let vf = volume_fractions(&kinds, &Grading::Uniform(0.3), None).expect("ok");
        assert_eq!(vf, vec![Some(0.3), Some(0.3), None]);
    }

    #[test]
    fn node_diameter_is_the_mean_of_existing_neighbours() {
        // 2×1×1: voxel 0 with D = 0.2, voxel 1 with D = 0.4.
        let g = grid(2, 1, 1);
        let nd = node_diameters(&g, &[Some(0.2), Some(0.4)]);
        assert_eq!(nd.len(), 12);
        // Nodes on x = 0 see voxel 0 only, x = 2 voxel 1 only, x = 1 both.
        for n in 0..12 {
            let (i, _, _) = g.node_ijk(n);
            let d = nd[n].expect("every node touches a cell");
            let expect = [0.2, 0.3, 0.4][i];
            assert!((d - expect).abs() < 1e-15, "node {n}: {d}");
        }
        // A void voxel does not count; a node with only void around has no cell.
        let nd = node_diameters(&g, &[Some(0.2), None]);
        assert_eq!(nd[g.node_index(1, 0, 0)], Some(0.2));
        assert_eq!(nd[g.node_index(2, 0, 0)], None);
    }

    #[test]
    fn interior_node_has_eight_neighbours_in_voxel_order() {
        let g = grid(3, 3, 3);
        let around = voxels_around_node(&g, 1, 1, 1);
        assert_eq!(around, vec![0, 1, 3, 4, 9, 10, 12, 13]);
        assert_eq!(voxels_around_node(&g, 0, 0, 0), vec![0]);
        assert_eq!(voxels_around_node(&g, 3, 3, 3), vec![26]);
    }

    #[test]
    fn grade_counts_cells_and_reports_map_failures() {
        let g = grid(2, 2, 1);
        let kinds = [
            VoxelKind::Design,
            VoxelKind::Void,
            VoxelKind::Design,
            VoxelKind::Solid,
        ];
        let map = |f: f64| Some(f); // identity: diameter = fraction
        let r = grade(
            &g,
            &kinds,
            &Grading::Density { min: 0.1, max: 0.5 },
            Some(&[0.5, 0.0, 1.0, 0.0]),
            (0.0, 1.0),
            &map,
        )
        .expect("grades");
        assert_eq!(r.central_cells(), 3);
        // Of the 3×3×2 nodes, only the void voxel's outer corners (2, 0, 0) and (2, 0, 1)
        // touch no cell.
        assert_eq!(r.connecting_cells(), 18 - 2);
        assert!((r.target_volume_fraction() - (0.3 + 0.5 + 0.5) / 3.0).abs() < 1e-15);
        let (lo, hi) = r.diameter_range().expect("cells");
        assert!((lo - 0.3).abs() < 1e-15 && hi == 0.5);
        let bad = |f: f64| if f > 0.4 { None } else { Some(f) };
        let e = grade(&g, &kinds, &Grading::Uniform(0.45), None, (0.0, 1.0), &bad)
            .expect_err("out of map");
        assert_eq!(e.code, "fgl::lattice::fraction_out_of_map");
        // Clamped into reach instead: built at 0.4, counted, the request remembered.
        let r =
            grade(&g, &kinds, &Grading::Uniform(0.45), None, (0.0, 0.4), &bad).expect("clamped");
        assert_eq!(r.clamped_voxels, 3);
        assert!((r.target_volume_fraction() - 0.4).abs() < 1e-15);
        assert!((r.requested_volume_fraction - 0.45).abs() < 1e-15);
    }
}
