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
//!
//! With cells of several voxels the lattice grid is the cell design's (`lattice::cells`):
//! a cell the surfaces cross is built whole and cut as a cell of one voxel is, its density
//! the mean over its design voxels (`cells::part_cell_densities`), and a cell without
//! design voxels that the cut space reaches takes its neighbour cells' mean.

use super::{Error, Stage};
use crate::body::cut::{self, BodyLattice, Scene};
use crate::body::scene::{self, Part};
use crate::body::shapes::Shape;
use crate::cell::map::VolumeFractionMap;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grading, RegionShape, VoxelKind};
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

/// Whether `design`'s lattice is the part's exact cut (`body::build`) rather than the
/// box-domain assembly.
pub(super) fn is_part_cut(design: &Design) -> bool {
    design.part.is_some() && design.lattice.trim == crate::ir::Trim::Boundary
}

/// The optimizer's densities on the lattice's grid: per voxel, or per cell of the cell
/// design (the mean over its design voxels for a part's cut, over its non-void voxels
/// otherwise: `lattice::cells`); `None` without an optimizer.
pub(super) fn lattice_rho(
    design: &Design,
    cells: Option<&Design>,
    densities: Option<&crate::optimize::Densities>,
) -> Option<Vec<f64>> {
    let d = densities?;
    Some(match cells {
        Some(c) if is_part_cut(design) => {
            crate::lattice::cells::part_cell_densities(design, c, &d.rho)
        }
        Some(c) => crate::lattice::cells::cell_densities(design, c, &d.rho),
        None => d.rho.clone(),
    })
}

/// The exact part in the grid's frame. Without a body the design space is the domain box
/// (the voxel grid's, which a cell grid may reach past).
pub fn part_of(design: &Design) -> Option<Part> {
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
                hi: design.grid.size(),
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
    let Some(part) = part_of(design) else {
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
    let stats = stats_of(design, lattice, &grading, &geometry, &bl);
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

/// The body route's measures. The lattice fraction is the mean, over the optimizer's
/// design voxels, of the fraction of the cell each lies in (with cells of one voxel, its
/// own): a cell counts by the design voxels it holds, so a cell mostly outside the body
/// counts little.
fn stats_of(
    design: &Design,
    lattice: &Design,
    grading: &VoxelGrading,
    geometry: &scene::PartGeometry,
    bl: &BodyLattice,
) -> BodyStats {
    let per_voxel: Vec<Option<f64>> = if design.lattice.cell_size > 1 {
        crate::lattice::cells::on_voxels(design, lattice, &grading.volume_fraction)
            .into_iter()
            .map(Option::flatten)
            .collect()
    } else {
        grading.volume_fraction.clone()
    };
    let fractions: Vec<f64> = design
        .voxels
        .iter()
        .zip(&per_voxel)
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
