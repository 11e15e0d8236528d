//! The volume-fraction ↔ diameter map (paper §3.3), measured exactly instead of fitted.
//!
//! The repeating unit of a uniform lattice is one central cell whose struts stop δ before
//! the corners plus one connecting cell whose struts are δ long. Because the strut rows
//! between a cell's end rows and its node rows are translates of one polygon (see `net`),
//! each cell's volume is affine in its strut length with the same slope, so the unit's
//! volume does not depend on δ; we take δ = half the diagonal and measure
//! `V_unit(D) = 2 · V(cell with 8 capped struts of length √3/4·L)` — the two caps of each
//! joint coincide and cancel — by the divergence theorem on the tessellated mesh. The map
//! samples D evenly over the range in which two nodes and a joint fit on one half-diagonal,
//! checks it is strictly increasing, and interpolates both ways with monotone cubic Hermite
//! (Fritsch–Carlson) interpolation, which cannot overshoot between samples.

use super::{corner_distance, kinds, net::NodeGeom, standalone_struts, CellError, CellType};
use rayon::prelude::*;

/// Samples of the map over its diameter range.
pub const MAP_SAMPLES: usize = 24;
/// Smallest diameter the map covers, in cell sizes (volume fraction ≈ 0.002).
pub const MIN_DIAMETER_REL: f64 = 0.02;
/// Relative margin below the exact largest diameter of a cell type's range, so that a
/// diameter at the end of the range fits after rounding.
pub const RANGE_MARGIN: f64 = 1e-9;
/// Spacing of the last two rows at a joint, in joint diameters (the lattice's default).
pub const JOINT_SPACING_REL: f64 = 0.03;

/// The joint row spacing the lattice uses for a joint of diameter `d`.
pub fn default_joint_spacing(d: f64) -> f64 {
    JOINT_SPACING_REL * d
}

/// The diameter range `[min, max]` of a uniform lattice of cell size `size`: the largest D
/// leaves room on a half-diagonal for a node, its rows and a joint with its spacing.
pub fn diameter_range(size: f64, sides: usize) -> (f64, f64) {
    // Every length in a node is proportional to D, so the node-plus-joint length per unit
    // diameter is a constant of P.
    let g = NodeGeom::new(sides, 1.0);
    let per_d = g.min_cap_length() + JOINT_SPACING_REL;
    (MIN_DIAMETER_REL * size, 0.5 * corner_distance(size) / per_d)
}

/// The diameter range of any cell type (BCC: `diameter_range`): the largest D leaves room
/// on every half-strut of the repeating unit for its node, rows and a joint.
pub fn diameter_range_of(kind: CellType, size: f64, sides: usize) -> Result<(f64, f64), CellError> {
    if kind == CellType::Bcc {
        return Ok(diameter_range(size, sides));
    }
    Ok((
        MIN_DIAMETER_REL * size,
        (1.0 - RANGE_MARGIN) * size / kinds::unit_fit(kind, sides)?,
    ))
}

/// Volume of the repeating unit of a uniform lattice of any cell type: the sum of its
/// node classes' volumes, each node's struts capped at half their length (`kinds`).
pub fn unit_volume_of(
    kind: CellType,
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<f64, CellError> {
    if kind == CellType::Bcc {
        return unit_volume(size, diameter, sides, tolerance);
    }
    let mut v = 0.0;
    for spec in kinds::unit_node_specs(kind, size, diameter, sides, tolerance) {
        v += super::build_node(&spec)?.mesh.signed_volume();
    }
    Ok(v)
}

/// Volume of the repeating unit of a uniform lattice (one central + one connecting cell).
pub fn unit_volume(
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<f64, CellError> {
    let half = 0.5 * corner_distance(size);
    let c = super::build(&standalone_struts(
        [0.0; 3], half, diameter, sides, tolerance,
    ))?;
    Ok(2.0 * c.mesh.signed_volume())
}

/// Volume fraction of the uniform lattice's repeating unit.
pub fn unit_volume_fraction(
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<f64, CellError> {
    Ok(unit_volume(size, diameter, sides, tolerance)? / (size * size * size))
}

/// The sampled monotone map for one (cell type, size, sides, tolerance).
#[derive(Clone, Debug)]
pub struct VolumeFractionMap {
    pub cell: CellType,
    pub size: f64,
    pub sides: usize,
    pub tolerance: f64,
    pub diameters: Vec<f64>,
    pub volume_fractions: Vec<f64>,
}

impl VolumeFractionMap {
    /// The BCC map.
    pub fn new(size: f64, sides: usize, tolerance: f64) -> Result<Self, CellError> {
        Self::for_cell(CellType::Bcc, size, sides, tolerance)
    }

    /// The map of any cell type.
    pub fn for_cell(
        cell: CellType,
        size: f64,
        sides: usize,
        tolerance: f64,
    ) -> Result<Self, CellError> {
        let (lo, hi) = diameter_range_of(cell, size, sides)?;
        let diameters: Vec<f64> = (0..MAP_SAMPLES)
            .map(|i| lo + (hi - lo) * i as f64 / (MAP_SAMPLES - 1) as f64)
            .collect();
        // Each sample is independent; collect keeps the order, so the result does not
        // depend on the thread count.
        let volume_fractions: Vec<f64> = diameters
            .par_iter()
            .map(|&d| Ok(unit_volume_of(cell, size, d, sides, tolerance)? / size.powi(3)))
            .collect::<Result<_, _>>()?;
        for w in volume_fractions.windows(2) {
            if w[1] <= w[0] {
                return Err(CellError::NotMonotone);
            }
        }
        Ok(VolumeFractionMap {
            cell,
            size,
            sides,
            tolerance,
            diameters,
            volume_fractions,
        })
    }

    /// Volume-fraction range the map covers.
    pub fn vf_range(&self) -> (f64, f64) {
        (
            self.volume_fractions[0],
            *self.volume_fractions.last().expect("samples"),
        )
    }

    /// Forward map: unit-cell volume fraction of diameter `d`.
    pub fn volume_fraction(&self, d: f64) -> Result<f64, CellError> {
        let (lo, hi) = (self.diameters[0], *self.diameters.last().expect("samples"));
        if !(d >= lo && d <= hi) {
            return Err(CellError::OutOfRange {
                what: "diameter",
                value: d,
                min: lo,
                max: hi,
            });
        }
        Ok(pchip(&self.diameters, &self.volume_fractions, d))
    }

    /// Inverse map: the diameter whose uniform lattice has volume fraction `vf`.
    pub fn diameter(&self, vf: f64) -> Result<f64, CellError> {
        let (lo, hi) = self.vf_range();
        if !(vf >= lo && vf <= hi) {
            return Err(CellError::OutOfRange {
                what: "volume fraction",
                value: vf,
                min: lo,
                max: hi,
            });
        }
        // Invert the forward interpolant itself (bisection on a strictly increasing
        // function), so that forward(inverse(vf)) = vf to rounding; a second interpolant
        // through the swapped samples would not be its inverse.
        let (mut a, mut b) = (self.diameters[0], *self.diameters.last().expect("samples"));
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if pchip(&self.diameters, &self.volume_fractions, m) < vf {
                a = m;
            } else {
                b = m;
            }
        }
        Ok(0.5 * (a + b))
    }
}

/// Convenience: build the map and invert it once (the lattice should keep a map instead).
pub fn diameter_for_volume_fraction(
    vf: f64,
    size: f64,
    sides: usize,
    tolerance: f64,
) -> Result<f64, CellError> {
    VolumeFractionMap::new(size, sides, tolerance)?.diameter(vf)
}

/// Convenience: the forward map at one diameter, measured directly.
pub fn volume_fraction_for_diameter(
    d: f64,
    size: f64,
    sides: usize,
    tolerance: f64,
) -> Result<f64, CellError> {
    let (lo, hi) = diameter_range(size, sides);
    if !(d >= lo && d <= hi) {
        return Err(CellError::OutOfRange {
            what: "diameter",
            value: d,
            min: lo,
            max: hi,
        });
    }
    unit_volume_fraction(size, d, sides, tolerance)
}

/// Monotone piecewise-cubic Hermite interpolation (Fritsch–Carlson) of increasing data.
pub fn pchip(x: &[f64], y: &[f64], q: f64) -> f64 {
    let n = x.len();
    let k = match x.iter().position(|&xi| xi > q) {
        Some(0) => 0,
        Some(i) => i - 1,
        None => n - 2,
    };
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    let slope = |i: usize| -> f64 {
        if i == 0 {
            return delta[0];
        }
        if i == n - 1 {
            return delta[n - 2];
        }
        let (a, b) = (delta[i - 1], delta[i]);
        if a * b <= 0.0 {
            0.0
        } else {
            // Weighted harmonic mean (Fritsch–Butland), monotone-preserving.
            let w1 = 2.0 * h[i] + h[i - 1];
            let w2 = h[i] + 2.0 * h[i - 1];
            (w1 + w2) / (w1 / a + w2 / b)
        }
    };
    let t = (q - x[k]) / h[k];
    let (m0, m1) = (slope(k) * h[k], slope(k + 1) * h[k]);
    let t2 = t * t;
    let t3 = t2 * t;
    (2.0 * t3 - 3.0 * t2 + 1.0) * y[k]
        + (t3 - 2.0 * t2 + t) * m0
        + (-2.0 * t3 + 3.0 * t2) * y[k + 1]
        + (t3 - t2) * m1
}

/// Least-squares quadratic `D ≈ c0 + c1·vf + c2·vf²` through the samples (the paper's fit).
pub fn quadratic_fit(vf: &[f64], d: &[f64]) -> [f64; 3] {
    // Normal equations, 3×3, solved with nalgebra.
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (&x, &y) in vf.iter().zip(d) {
        let phi = [1.0, x, x * x];
        for i in 0..3 {
            for j in 0..3 {
                a[(i, j)] += phi[i] * phi[j];
            }
            b[i] += phi[i] * y;
        }
    }
    let c = a.lu().solve(&b).unwrap_or_else(nalgebra::Vector3::zeros);
    [c[0], c[1], c[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pchip_interpolates_and_stays_monotone() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 0.1, 2.0, 2.1];
        for i in 0..4 {
            assert!((pchip(&x, &y, x[i]) - y[i]).abs() < 1e-14);
        }
        let mut last = -1.0;
        for i in 0..=300 {
            let v = pchip(&x, &y, 3.0 * i as f64 / 300.0);
            assert!(v >= last - 1e-15);
            last = v;
        }
    }

    #[test]
    fn quadratic_fit_recovers_a_quadratic() {
        let vf: Vec<f64> = (0..10).map(|i| i as f64 / 10.0).collect();
        let d: Vec<f64> = vf.iter().map(|x| 0.1 + 0.5 * x - 0.2 * x * x).collect();
        let c = quadratic_fit(&vf, &d);
        assert!(
            (c[0] - 0.1).abs() < 1e-9 && (c[1] - 0.5).abs() < 1e-9 && (c[2] + 0.2).abs() < 1e-9
        );
    }
}
