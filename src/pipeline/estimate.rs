//! The size of a build before it is made: triangles, peak memory and file size, from the
//! grid, the grading and the tolerance, so that a build that cannot fit is refused with a
//! clear message instead of aborting in an allocation (and `fglc check` can say how big
//! the part will be).
//!
//! How: one cell of the lattice is about one node plus eight struts of half a
//! half-diagonal (a central cell's struts are three quarters of it, a connecting cell's a
//! quarter), which is the cell the volume-fraction map measures
//! (`cell::standalone_struts` at half the corner distance). Its triangle count is measured
//! at a few diameters and interpolated linearly in between. Below [`PROBE_REL`] of a voxel
//! the probe runs at that tolerance and is scaled by the ratio of tolerances (the
//! tessellation's samples along and around a strut each grow as 1/√tolerance), so the
//! estimate itself stays cheap however fine the spec asks.
//!
//! A connecting cell counts with the share of its octants the lattice keeps (with `trim =
//! boundary` the box trim and the void cut remove the octants toward voxels without a
//! cell), so a face node counts half.
//!
//! Invariant: the estimate never builds more than [`PROBES`] cells (beside the map it
//! reads diameters from).

use crate::cell::{self, map::VolumeFractionMap, CellError};
use crate::diag::Diagnostic;
use crate::ir::{Design, Grading, Grid, Lattice, MeshFormat, Trim, VoxelKind};
use crate::lattice::grade::{self, VoxelGrading};
use crate::lower::DesignSpans;

/// The coarsest probe tolerance, in voxels: the default `lattice.tolerance`, at which one
/// cell takes milliseconds.
pub const PROBE_REL: f64 = 0.01;

/// Cells measured per estimate (evenly over the graded diameter range).
pub const PROBES: usize = 3;

/// Peak memory per triangle of a build: the mesh (24 bytes: positions of about half a
/// vertex and three indices), the trim's second copy and the verifier's half-edge table,
/// union–find and per-slab intersection structures. Chosen a little above the peaks
/// measured on the shipped specs (bench/RESULTS.md), so the estimate errs on the safe side.
pub const PEAK_BYTES_PER_TRIANGLE: u64 = 56;

/// Memory a build holds whatever its size (the program, thread stacks, the map, the
/// optimizer's vectors for small grids), bytes.
pub const BASE_BYTES: u64 = 256 << 20;

/// The probe tolerance for a lattice tolerance `tol` at voxel `h`.
pub fn probe_tolerance(h: f64, tol: f64) -> f64 {
    tol.max(PROBE_REL * h)
}

/// How big a build will be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub central_cells: usize,
    pub connecting_cells: usize,
    /// Triangles of the whole lattice.
    pub triangles: u64,
    /// Peak memory of the build, bytes.
    pub peak_bytes: u64,
    /// Size of the mesh file in the spec's format, bytes.
    pub file_bytes: u64,
}

/// Triangles of one cell of diameter `d`, as a function interpolated from probes.
struct CellTriangles {
    diameters: Vec<f64>,
    triangles: Vec<f64>,
}

impl CellTriangles {
    fn measure(lat: &Lattice, h: f64, lo: f64, hi: f64) -> Result<Self, CellError> {
        let probe = probe_tolerance(h, lat.tolerance);
        let scale = probe / lat.tolerance;
        let half = 0.5 * cell::corner_distance(h);
        let n = if hi > lo { PROBES } else { 1 };
        let diameters: Vec<f64> = (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n.max(2) - 1) as f64)
            .collect();
        let mut triangles = Vec::with_capacity(n);
        for &d in &diameters {
            let c = cell::build(&cell::standalone_struts(
                [0.0; 3], half, d, lat.sides, probe,
            ))?;
            triangles.push(c.mesh.triangles.len() as f64 * scale);
        }
        Ok(CellTriangles {
            diameters,
            triangles,
        })
    }

    fn at(&self, d: f64) -> f64 {
        let (x, y) = (&self.diameters, &self.triangles);
        let k = x.partition_point(|&xi| xi < d).clamp(1, x.len().max(2) - 1);
        if x.len() == 1 {
            return y[0];
        }
        let t = ((d - x[k - 1]) / (x[k] - x[k - 1])).clamp(0.0, 1.0);
        y[k - 1] + t * (y[k] - y[k - 1])
    }
}

/// The size of a mesh file of `triangles` and `vertices` in `format`, bytes: exact for
/// STL, about for the others.
pub fn file_bytes(format: MeshFormat, triangles: u64, vertices: u64) -> u64 {
    let t = triangles;
    match format {
        MeshFormat::Stl => 84 + 50 * t,
        // Binary f64 vertices and u8-counted u32 faces.
        MeshFormat::Ply => 24 * vertices + 13 * t,
        // Text: about 40 bytes a vertex line and 25 a face line.
        MeshFormat::Obj => 40 * vertices + 25 * t,
        // Deflated XML: about a third of its text.
        MeshFormat::ThreeMf => (70 * vertices + 45 * t) / 3,
    }
}

impl Estimate {
    fn new(central: usize, connecting: usize, triangles: f64, format: MeshFormat) -> Self {
        let t = triangles.ceil().max(0.0) as u64;
        let file_bytes = file_bytes(format, t, t / 2);
        Estimate {
            central_cells: central,
            connecting_cells: connecting,
            triangles: t,
            peak_bytes: BASE_BYTES.saturating_add(t.saturating_mul(PEAK_BYTES_PER_TRIANGLE)),
            file_bytes,
        }
    }

    /// From the spec alone, before the optimizer: a density grading is taken at its
    /// expected mean fraction (`min + (max − min) · optimize.volume_fraction`), solid
    /// voxels at the maximum. `map` may be measured at the probe tolerance.
    pub fn of_design(design: &Design, map: &VolumeFractionMap) -> Result<Self, CellError> {
        let (lo, hi) = design.lattice.grading.cell_fraction_range();
        let typical = match design.lattice.grading {
            Grading::Uniform(f) => f,
            Grading::Density { min, max } => {
                min + (max - min) * design.optimize.map_or(1.0, |o| o.target_density)
            }
        };
        let (vlo, vhi) = super::reach(map);
        let d = |f: f64| map.diameter(f.clamp(vlo, vhi));
        let (d_typ, d_max) = (d(typical)?, d(hi.max(lo))?);
        let per = CellTriangles::measure(&design.lattice, design.grid.voxel, d_typ, d_max)?;
        let (design_cells, solid_cells) = design.voxels.iter().fold((0, 0), |(a, b), k| match k {
            VoxelKind::Design => (a + 1, b),
            VoxelKind::Solid => (a, b + 1),
            VoxelKind::Void => (a, b),
        });
        let (connecting, kept) =
            connecting_cells(&design.grid, &design.voxels, design.lattice.trim);
        let central = design_cells + solid_cells;
        let per_typ = per.at(d_typ);
        let triangles =
            design_cells as f64 * per_typ + solid_cells as f64 * per.at(d_max) + kept * per_typ;
        Ok(Estimate::new(
            central,
            connecting,
            triangles,
            design.output.mesh_format,
        ))
    }

    /// From the graded diameters, before any cell is built.
    pub fn of_grading(
        grid: &Grid,
        grading: &VoxelGrading,
        lat: &Lattice,
        format: MeshFormat,
    ) -> Result<Self, CellError> {
        let Some((lo, hi)) = grading.diameter_range() else {
            return Ok(Estimate::new(0, 0, 0.0, format));
        };
        let per = CellTriangles::measure(lat, grid.voxel, lo, hi)?;
        let central: f64 = grading.diameter.iter().flatten().map(|&d| per.at(d)).sum();
        let mut connecting = 0.0;
        for (n, d) in grading.node_diameter.iter().enumerate() {
            if let Some(d) = d {
                connecting +=
                    kept_share(grid, n, lat.trim, |v| grading.diameter[v].is_some()) * per.at(*d);
            }
        }
        Ok(Estimate::new(
            grading.central_cells(),
            grading.connecting_cells(),
            central + connecting,
            format,
        ))
    }

    /// `Ok(self)` when the peak fits in `limit` bytes (or there is no limit).
    pub fn fits(self, limit: Option<u64>) -> Result<Self, super::Error> {
        match limit {
            Some(limit) if self.peak_bytes > limit => Err(super::Error::TooLarge {
                estimate: self,
                limit,
            }),
            _ => Ok(self),
        }
    }

    /// The diagnostic of a build refused for its size.
    pub fn too_large(&self, limit: u64, spans: &DesignSpans) -> Diagnostic {
        Diagnostic::error(
            "fgl::lattice::too_large",
            format!(
                "this lattice would have about {} triangles ({} central + {} connecting cells) and need about {} of memory at its peak, more than the {} this run may use",
                count(self.triangles),
                self.central_cells,
                self.connecting_cells,
                bytes(self.peak_bytes),
                bytes(limit)
            ),
        )
        .with_label(spans.domain_size.unwrap_or(spans.design), "the cells of this domain")
        .with_help("raise `lattice.tolerance` (triangles fall about as 1/tolerance), use a larger `voxel`, or split the part into blocks; `fglc check` prints the estimate")
    }
}

/// The share of a connecting cell at node `n` that the lattice keeps: all of it with
/// `trim = none`; with `trim = boundary` the octants toward voxels with a cell (the box
/// trim and the void cut remove the others).
fn kept_share(grid: &Grid, n: usize, trim: Trim, has_cell: impl Fn(usize) -> bool) -> f64 {
    if trim == Trim::None {
        return 1.0;
    }
    let (i, j, k) = grid.node_ijk(n);
    let around = grade::voxels_around_node(grid, i, j, k);
    around.into_iter().filter(|&v| has_cell(v)).count() as f64 / 8.0
}

/// The connecting cells (grid nodes touched by a voxel with a cell) and the sum of their
/// kept shares.
fn connecting_cells(grid: &Grid, voxels: &[VoxelKind], trim: Trim) -> (usize, f64) {
    let has_cell = |v: usize| voxels[v] != VoxelKind::Void;
    let mut touched = vec![false; grid.num_nodes()];
    for v in (0..voxels.len()).filter(|&v| has_cell(v)) {
        let (i, j, k) = grid.voxel_ijk(v);
        for c in 0..8 {
            touched[grid.node_index(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))] = true;
        }
    }
    let mut count = 0;
    let mut kept = 0.0;
    for n in (0..touched.len()).filter(|&n| touched[n]) {
        count += 1;
        kept += kept_share(grid, n, trim, has_cell);
    }
    (count, kept)
}

/// `12.3 M`-style count.
pub fn count(n: u64) -> String {
    match n {
        n if n >= 1_000_000_000 => format!("{:.1} G", n as f64 / 1e9),
        n if n >= 1_000_000 => format!("{:.1} M", n as f64 / 1e6),
        n if n >= 10_000 => format!("{:.0} k", n as f64 / 1e3),
        n => n.to_string(),
    }
}

/// `1.2 GB`-style size (decimal units).
pub fn bytes(n: u64) -> String {
    match n {
        n if n >= 1_000_000_000 => format!("{:.1} GB", n as f64 / 1e9),
        n if n >= 1_000_000 => format!("{:.0} MB", n as f64 / 1e6),
        n if n >= 1_000 => format!("{:.0} kB", n as f64 / 1e3),
        n => format!("{n} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_between_probes_is_linear_and_clamped() {
        let c = CellTriangles {
            diameters: vec![0.1, 0.2, 0.3],
            triangles: vec![100.0, 200.0, 400.0],
        };
        assert_eq!(c.at(0.15), 150.0);
        assert_eq!(c.at(0.25), 300.0);
        assert_eq!(c.at(0.05), 100.0);
        assert_eq!(c.at(0.5), 400.0);
        let one = CellTriangles {
            diameters: vec![0.2],
            triangles: vec![7.0],
        };
        assert_eq!(one.at(0.9), 7.0);
    }

    #[test]
    fn counts_and_sizes_read_well() {
        assert_eq!(count(89_654_388), "89.7 M");
        assert_eq!(bytes(4_482_719_484), "4.5 GB");
        assert_eq!(bytes(512), "512 bytes");
    }
}
