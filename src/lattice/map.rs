//! The volume-fraction ↔ diameter map of the lattice's repeating unit (paper §3.3), by
//! measurement: the paper fitted a quadratic to volumes from NX; we tessellate the unit and
//! take its exact volume (divergence theorem), over the whole diameter range the lattice
//! can hold, then invert the monotone table.
//!
//! The repeating unit of a uniform lattice is one central plus one connecting cell. With
//! every strut of both at the same diameter D, the two are the same cell up to a
//! translation whenever the joints sit halfway along the half-diagonal, so the unit is
//! twice one cell with 8 joint struts ending at `corner_distance / 2`, each open joint
//! ring closed by a flat fan in its joint plane (the two cells of a joint close the same
//! ring with opposite fans, so the fans cancel in the lattice and the sum is the unit's
//! true volume). The volume does not depend on where along the strut the joint sits (the
//! cell's strut between its node rows and its joint rows is an exact translational tube),
//! so the same table holds for the joint offset the lattice actually uses; a test checks
//! that.
//!
//! Tessellation makes the measured volume slightly smaller than the exact surface's
//! (chords inside a convex section), by a relative amount of the order of tolerance/D.
//! The map is measured at the spec's own tolerance, so that it maps to the volume the
//! emitted mesh will really have.

use super::assemble::{max_diameter, SPACING_REL};
use crate::cell::{self, CellSpec, StrutEnd};
use crate::diag::Diagnostic;
use crate::mesh::Mesh;

/// Samples of the table. The fraction grows like D², so linear interpolation between 33
/// samples is within ~1e-4 of the volume fraction (f″ΔD²/8) — two orders below the 1 %
/// the lattice promises.
pub const SAMPLES: usize = 33;
/// Smallest diameter of the table, relative to the voxel: a 3 % strut is far below any
/// printable lattice (volume fraction ≈ 0.5 %) and still tessellates at the default
/// tolerance.
pub const MIN_DIAMETER_REL: f64 = 0.03;

/// The measured map for one (voxel, sides, tolerance).
#[derive(Clone, Debug, PartialEq)]
pub struct DiameterMap {
    /// (diameter mm, volume fraction), increasing in both.
    pub table: Vec<(f64, f64)>,
}

/// Volume of a mesh whose open rings are closed by fans to the given centres.
pub fn volume_with_fans(mesh: &Mesh, rings: &[(Vec<u32>, [f64; 3])]) -> f64 {
    let mut closed = mesh.clone();
    // Directed edges of the mesh on the ring decide the fan's orientation.
    let mut directed: Vec<(u32, u32)> = Vec::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            directed.push((t[k], t[(k + 1) % 3]));
        }
    }
    directed.sort_unstable();
    for (ring, centre) in rings {
        let c = closed.positions.len() as u32;
        closed.positions.push(*centre);
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            if directed.binary_search(&(a, b)).is_ok() {
                closed.triangles.push([c, b, a]);
            } else {
                closed.triangles.push([c, a, b]);
            }
        }
    }
    closed.signed_volume()
}

/// Volume fraction of the uniform lattice's repeating unit at diameter `d`, with the
/// joints at `joint` from each node (`None`: halfway).
pub fn unit_volume_fraction(
    voxel: f64,
    sides: usize,
    tolerance: f64,
    d: f64,
    joint: Option<f64>,
) -> Result<f64, Diagnostic> {
    let half = cell::corner_distance(voxel);
    let delta = joint.unwrap_or(half / 2.0);
    let one = |centre: [f64; 3], t: f64| -> Result<f64, Diagnostic> {
        let struts: [StrutEnd; 8] = std::array::from_fn(|s| {
            let dir = cell::strut_direction(s);
            StrutEnd::Joint {
                at: [
                    centre[0] + t * dir[0],
                    centre[1] + t * dir[1],
                    centre[2] + t * dir[2],
                ],
                diameter: d,
                spacing: SPACING_REL * d,
            }
        });
        let spec = CellSpec {
            centre,
            diameter: d,
            sides,
            tolerance,
            struts,
        };
        let c = cell::build(&spec).map_err(|e| e.to_diagnostic())?;
        let rings: Vec<(Vec<u32>, [f64; 3])> = c
            .rings
            .iter()
            .enumerate()
            .filter_map(|(s, r)| match (r, spec.struts[s]) {
                (Some(r), StrutEnd::Joint { at, .. }) => Some((r.clone(), at)),
                _ => None,
            })
            .collect();
        Ok(volume_with_fans(&c.mesh, &rings))
    };
    // Central cell: struts of length half − δ; connecting cell: struts of length δ.
    let v = one([0.0; 3], half - delta)? + one([0.0; 3], delta)?;
    Ok(v / voxel.powi(3))
}

impl DiameterMap {
    /// Measure the table from `MIN_DIAMETER_REL·voxel` to the largest diameter whose two
    /// nodes fit on a half-diagonal.
    pub fn measure(voxel: f64, sides: usize, tolerance: f64) -> Result<DiameterMap, Diagnostic> {
        let d_hi = max_diameter(voxel, sides);
        let d_lo = MIN_DIAMETER_REL * voxel;
        if d_hi.partial_cmp(&d_lo) != Some(std::cmp::Ordering::Greater) {
            return Err(Diagnostic::error(
                "fgl::lattice::no_diameter_range",
                format!("no strut diameter fits a {voxel} mm voxel with {sides}-sided struts"),
            )
            .with_help("use fewer sides or larger voxels"));
        }
        let ds: Vec<f64> = (0..SAMPLES)
            .map(|i| d_lo + (d_hi - d_lo) * i as f64 / (SAMPLES - 1) as f64)
            .collect();
        use rayon::prelude::*;
        let fs: Vec<Result<f64, Diagnostic>> = ds
            .par_iter()
            .map(|&d| unit_volume_fraction(voxel, sides, tolerance, d, None))
            .collect();
        let mut table = Vec::with_capacity(SAMPLES);
        for (d, f) in ds.into_iter().zip(fs) {
            table.push((d, f?));
        }
        if table.windows(2).any(|w| w[1].1 <= w[0].1) {
            return Err(Diagnostic::error(
                "fgl::lattice::map_not_monotone",
                "the measured volume fraction does not grow with the strut diameter",
            )
            .with_help(
                "this is a bug in the cell; please report the voxel size, sides and tolerance",
            ));
        }
        Ok(DiameterMap { table })
    }

    /// (smallest, largest) volume fraction the map covers.
    pub fn fraction_range(&self) -> (f64, f64) {
        (
            self.table.first().map_or(0.0, |t| t.1),
            self.table.last().map_or(0.0, |t| t.1),
        )
    }

    /// The diameter whose unit has volume fraction `f` (linear between samples); `None`
    /// outside the table.
    pub fn diameter(&self, f: f64) -> Option<f64> {
        let (lo, hi) = self.fraction_range();
        if !(f >= lo && f <= hi) {
            return None;
        }
        let i = self
            .table
            .partition_point(|t| t.1 < f)
            .max(1)
            .min(self.table.len() - 1);
        let (d0, f0) = self.table[i - 1];
        let (d1, f1) = self.table[i];
        Some(d0 + (d1 - d0) * (f - f0) / (f1 - f0))
    }

    /// The volume fraction of diameter `d` (linear between samples); `None` outside.
    pub fn fraction(&self, d: f64) -> Option<f64> {
        let (first, last) = (self.table.first()?.0, self.table.last()?.0);
        if !(d >= first && d <= last) {
            return None;
        }
        let i = self
            .table
            .partition_point(|t| t.0 < d)
            .max(1)
            .min(self.table.len() - 1);
        let (d0, f0) = self.table[i - 1];
        let (d1, f1) = self.table[i];
        Some(f0 + (f1 - f0) * (d - d0) / (d1 - d0))
    }
}
