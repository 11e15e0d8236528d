//! The lattice of a part with its own geometry (`ir::Part`: a body, `cylinder`/`mesh`
//! regions, a skin) under `trim = boundary`: the part `(L ∩ C) ∪ S` through `body::cut`,
//! for every cell type (`lattice::cellset`).
//!
//! The optimizer ran on the voxels whose centres are design space (`ir::Design::voxels`);
//! the lattice needs a cell wherever the cut space reaches (`cut::lattice_voxels`: every
//! voxel whose box is not wholly outside it), so that a cell the surface crosses is cut,
//! not missing. Those cells are graded like the others; a lattice voxel the optimizer did
//! not have takes the mean density of its non-void neighbours (26-neighbourhood), 0 when
//! it has none. Solid regions are not graded: they are the solid material `S`.

use super::{Error, Stage};
use crate::body::cut::{self, BodyLattice, Scene};
use crate::body::scene::{self, Part};
use crate::body::shapes::Shape;
use crate::cell::map::VolumeFractionMap;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grading, Grid, RegionShape, VoxelKind};
use crate::lattice::assemble::{self, Assembly, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::mesh::Mesh;

/// What the body route measured, for the report and the summary.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyStats {
    /// Volume of the design space `D` (body less voids, as meshed), mm³.
    pub design_volume: f64,
    /// Volume of the solid material `S` (solid regions in `D`, and the skin), mm³.
    pub solid_volume: f64,
    /// Cells appended untouched, cut (the band), and dropped.
    pub kept_cells: usize,
    pub cut_cells: usize,
    pub dropped_cells: usize,
    /// Mean cell volume fraction over the optimizer's design voxels (centre in `D`, not in
    /// a solid region).
    pub lattice_fraction: f64,
}

impl BodyStats {
    /// LANGUAGE.md §3's target over the design space: solids and the skin at fraction 1,
    /// the rest of `D` at the lattice's mean cell fraction.
    pub fn target_volume_fraction(&self) -> f64 {
        if self.design_volume <= 0.0 {
            return 0.0;
        }
        let s = self.solid_volume.min(self.design_volume);
        (s + self.lattice_fraction * (self.design_volume - s)) / self.design_volume
    }
}

/// The exact part in the grid's frame.
pub fn part_of(design: &Design, grid: &Grid) -> Option<Part> {
    let p = design.part.as_ref()?;
    let shape = |r: &RegionShape| match r {
        RegionShape::Box { lo, hi } => Shape::Box { lo: *lo, hi: *hi },
        RegionShape::Cylinder { a, b, r } => Shape::Cylinder {
            a: *a,
            b: *b,
            r: *r,
        },
        RegionShape::Mesh(f) => Shape::Mesh(f.mesh.clone()),
    };
    Some(Part {
        body: match &p.body {
            Some(b) => Shape::Mesh(b.mesh.clone()),
            None => Shape::Box {
                lo: [0.0; 3],
                hi: grid.size(),
            },
        },
        voids: p.voids.iter().map(shape).collect(),
        solids: p.solids.iter().map(shape).collect(),
        skin: design.lattice.skin,
    })
}

fn failed(code: &'static str, what: &str, e: String) -> Error {
    Error::Stage {
        stage: Stage::Lattice,
        diagnostics: vec![Diagnostic::error(code, format!("{what}: {e}")).with_help(
            "the body and the regions must be valid solids that meet in a well-defined way; `fglc verify` on the body shows its state",
        )],
    }
}

/// Per lattice voxel, the optimizer's density, or for a voxel it did not have the mean of
/// its non-void neighbours'.
fn lattice_densities(lattice: &Design, kinds: &[VoxelKind], rho: &[f64]) -> Vec<f64> {
    let g = lattice.grid;
    let d = g.dims();
    (0..g.num_voxels())
        .map(|v| {
            if lattice.voxels[v] != VoxelKind::Void || kinds[v] == VoxelKind::Void {
                return rho[v];
            }
            let [i, j, k] = d.voxel_ijk(v).map(|x| x as i64);
            let inside = |a: i64, n: usize| (0..n as i64).contains(&a).then_some(a as usize);
            // The 27 neighbours (itself included) in dk, dj, di order.
            let neighbours = (-1..=1i64).flat_map(move |dk| {
                (-1..=1i64).flat_map(move |dj| {
                    (-1..=1i64).filter_map(move |di| {
                        Some(d.voxel(
                            inside(i + di, g.nx)?,
                            inside(j + dj, g.ny)?,
                            inside(k + dk, g.nz)?,
                        ))
                    })
                })
            });
            crate::lattice::cells::mean_over_non_void(lattice, rho, neighbours)
        })
        .collect()
}

/// The graded lattice of the part, cut by and joined to its exact geometry.
pub struct BodyBuilt {
    pub grading: VoxelGrading,
    pub params: LatticeParams,
    pub assembly: Assembly,
    pub stats: BodyStats,
    /// The surfaces the lattice was cut by and joined to (the skeleton is cut by them too).
    pub scene: Scene,
}

/// Build the part of `design` on the lattice grid of `lattice` (the design itself, or its
/// cell design), with `rho` the optimizer's density per lattice voxel (`None`: uniform).
pub fn build(
    design: &Design,
    lattice: &Design,
    rho: Option<&[f64]>,
    map: &VolumeFractionMap,
    reach: (f64, f64),
    params: &LatticeParams,
) -> Result<BodyBuilt, Error> {
    let grid = lattice.grid;
    let Some(part) = part_of(design, &grid) else {
        return Err(failed(
            "fgl::body::internal",
            "the body route needs a part",
            "none in the design".into(),
        ));
    };
    let geometry = scene::geometry(&part, params.tolerance)
        .map_err(|e| failed("fgl::body::scene", "making the part's surfaces failed", e))?;
    let kinds = cut::lattice_voxels(&grid, &geometry.scene);
    let rho = rho.map(|r| lattice_densities(lattice, &kinds, r));
    let rho = match lattice.lattice.grading {
        Grading::Density { .. } => rho.as_deref(),
        Grading::Uniform(_) => None,
    };
    let mut grading = grade::grade(&grid, &kinds, &lattice.lattice.grading, rho, reach, &|f| {
        map.diameter(f).ok()
    })
    .map_err(|e| Error::Stage {
        stage: Stage::Grade,
        diagnostics: vec![e],
    })?;
    // The cells the solid material swallows beyond its share are made up for.
    let untrimmed = LatticeParams {
        trim: crate::ir::Trim::None,
        trim_box: None,
        ..*params
    };
    super::absorbed::compensate(
        &grid,
        &mut grading,
        &untrimmed,
        map,
        reach,
        (&geometry.design, &geometry.scene),
    );
    let joint_offset =
        assemble::joint_offset_of(&grid, &grading, params).map_err(Error::JointOffset)?;
    let params = LatticeParams {
        joint_offset,
        trim: crate::ir::Trim::None,
        trim_box: None,
        ..*params
    };
    let bl =
        cut::body_lattice(&grid, &grading, &params, &geometry.scene).map_err(|d| Error::Stage {
            stage: Stage::Lattice,
            diagnostics: d,
        })?;
    let stats = stats_of(lattice, &grading, &geometry, &bl);
    // BCC's connecting cells are the grid nodes; the other types' cells are their nodes,
    // every one of the cell set (`lattice::cellset`).
    let connecting_cells = match params.cell {
        crate::cell::CellType::Bcc => grading.connecting_cells(),
        _ => bl.kept_cells + bl.band_cells + bl.dropped_cells,
    };
    let assembly = Assembly {
        central_cells: grading.central_cells(),
        connecting_cells,
        joints: 0,
        stubs: 0,
        max_joint_crease_deg: 0.0,
        joint_rings: Vec::new(),
        trim: None,
        void_cut: Default::default(),
        cells_s: bl.cells_s,
        trim_s: bl.boolean_s,
        crease_s: 0.0,
        mesh: bl.mesh,
    };
    Ok(BodyBuilt {
        grading,
        params,
        assembly,
        stats,
        scene: geometry.scene,
    })
}

fn stats_of(
    lattice: &Design,
    grading: &VoxelGrading,
    geometry: &scene::PartGeometry,
    bl: &BodyLattice,
) -> BodyStats {
    let fractions: Vec<f64> = lattice
        .voxels
        .iter()
        .zip(&grading.volume_fraction)
        .filter(|(k, _)| **k == VoxelKind::Design)
        .filter_map(|(_, f)| *f)
        .collect();
    let lattice_fraction = fractions.iter().sum::<f64>() / fractions.len().max(1) as f64;
    BodyStats {
        design_volume: geometry.design.signed_volume(),
        solid_volume: geometry
            .scene
            .solid
            .as_ref()
            .map_or(0.0, |s| s.mesh().signed_volume()),
        kept_cells: bl.kept_cells,
        cut_cells: bl.band_cells,
        dropped_cells: bl.dropped_cells,
        lattice_fraction,
    }
}

/// `m` moved by `origin` (from the grid's frame to the spec's).
pub fn moved(m: &mut Mesh, origin: [f64; 3]) {
    if origin == [0.0; 3] {
        return;
    }
    for p in &mut m.positions {
        for k in 0..3 {
            p[k] += origin[k];
        }
    }
}
