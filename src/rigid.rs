//! Rigid-body motions and whether fixed displacement components hold them: the one rank
//! test behind the front end's support check (`lower::rigid`), the solver's stability
//! check (`fem::stability`) and the analysis model's choice of the material that carries
//! load (`analyze::model`).
//!
//! A linear-elastic solve has a unique answer only if no rigid motion — three
//! translations `t` and three rotations `ω` about the box centre — leaves every fixed
//! component at zero. Component `a` at position `p` sees motion `(t, ω)` as
//! `t_a + (ω × p)_a = r · (t, ω)` with `r = (e_a, p × e_a)`; the motions that all fixed
//! components see as zero are the null space of the Gram matrix `G = Σ r rᵀ` (6 × 6).
//! Positions are given in the box's unit frame ([`UnitFrame`]: centred, scaled by the
//! longest side), so every entry of `r` is at most 1 and `G`'s eigenvalues compare across
//! parts of any size and unit.

use nalgebra::{Matrix6, SymmetricEigen, Vector6};

/// A motion is free when its eigenvalue of `G` is at most this fraction of the largest.
/// Why 1e-9: the largest eigenvalue is at least a third of the number `m` of fixed
/// components (a translation sees each with weight 1), and a free motion's eigenvalue is
/// rounding in the sums, ≲ `m·ε` relative (2e-10 for a million components, typically
/// orders below); a held motion with little leverage — a rotation held by a support one
/// voxel wide at the corner of a box a thousand voxels long — scores 1.1e-7 (both tested
/// below). 1e-9 leaves more than a decade to each side.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// The six basis motions, in the order of `r`'s entries, with the words messages use.
pub const MOTIONS: [&str; 6] = [
    "move along x",
    "move along y",
    "move along z",
    "rotate about x",
    "rotate about y",
    "rotate about z",
];

/// The frame the test works in: positions centred on a box and divided by its longest
/// side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitFrame {
    centre: [f64; 3],
    scale: f64,
}

impl UnitFrame {
    /// The frame of the box `[0, size[0]] × [0, size[1]] × [0, size[2]]`.
    pub fn of_box(size: [f64; 3]) -> UnitFrame {
        UnitFrame {
            centre: size.map(|s| s / 2.0),
            scale: size[0].max(size[1]).max(size[2]),
        }
    }
    /// `q` in this frame.
    #[inline]
    pub fn map(&self, q: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| (q[a] - self.centre[a]) / self.scale)
    }
}

/// The Gram matrix of the rigid motions at a set of fixed components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraints {
    gram: Matrix6<f64>,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints::new()
    }
}

impl Constraints {
    /// No fixed component: all six motions free.
    pub fn new() -> Constraints {
        Constraints {
            gram: Matrix6::zeros(),
        }
    }

    /// The six motions' values at component `a` (0, 1, 2 for x, y, z) of a point at `p`
    /// (unit frame): `(e_a, p × e_a)`.
    #[inline]
    pub fn modes(p: [f64; 3], a: usize) -> Vector6<f64> {
        let mut e = [0.0; 3];
        e[a] = 1.0;
        let pxe = [
            p[1] * e[2] - p[2] * e[1],
            p[2] * e[0] - p[0] * e[2],
            p[0] * e[1] - p[1] * e[0],
        ];
        Vector6::new(e[0], e[1], e[2], pxe[0], pxe[1], pxe[2])
    }

    /// Fix component `a` of the point at `p` (unit frame).
    #[inline]
    pub fn fix(&mut self, p: [f64; 3], a: usize) {
        let r = Self::modes(p, a);
        self.gram += r * r.transpose();
    }

    /// How many independent rigid motions stay free (0: held).
    pub fn free_motions(&self) -> usize {
        let ev = SymmetricEigen::new(self.gram).eigenvalues;
        match threshold(ev.as_slice()) {
            None => 6,
            Some(tol) => ev.iter().filter(|&&l| l <= tol).count(),
        }
    }

    /// Which of the six basis motions ([`MOTIONS`]) are free by themselves (a diagonal
    /// entry of `G` below the threshold). A free combination (a rotation about a pinned
    /// point that is not the centre, say) need not show here: [`Self::free_motions`]
    /// counts those.
    pub fn free_basis(&self) -> Vec<usize> {
        let ev = SymmetricEigen::new(self.gram).eigenvalues;
        match threshold(ev.as_slice()) {
            None => (0..6).collect(),
            Some(tol) => (0..6).filter(|&i| self.gram[(i, i)] <= tol).collect(),
        }
    }
}

/// `RANK_TOLERANCE` times the largest of `eigenvalues`, or `None` when none is positive
/// (nothing is fixed).
fn threshold(eigenvalues: &[f64]) -> Option<f64> {
    let largest = eigenvalues.iter().copied().fold(0.0f64, f64::max);
    (largest > 0.0).then_some(RANK_TOLERANCE * largest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes of an `n × n` face of a unit-spaced grid at x = 0, in the frame of a box of
    /// side `len`.
    fn face(n: usize, len: f64) -> impl Iterator<Item = [f64; 3]> {
        let frame = UnitFrame::of_box([len; 3]);
        (0..n * n).map(move |q| frame.map([0.0, (q % n) as f64, (q / n) as f64]))
    }

    #[test]
    fn nothing_fixed_leaves_everything_free() {
        let c = Constraints::new();
        assert_eq!(c.free_motions(), 6);
        assert_eq!(c.free_basis(), vec![0, 1, 2, 3, 4, 5]);
    }

    /// A million fixed x components on a 1001 × 1001 face: the rounding of the sums stays
    /// below the tolerance, so exactly the three motions x does not see are free.
    #[test]
    fn rounding_of_a_large_support_is_not_a_constraint() {
        let mut c = Constraints::new();
        for p in face(1001, 1000.0) {
            c.fix(p, 0);
        }
        assert_eq!(c.free_motions(), 3);
        assert_eq!(c.free_basis(), vec![1, 2, 3]);
    }

    /// A support one voxel wide (2 × 2 nodes, z fixed) at the corner of a box 1000 voxels
    /// long still holds the two rotations it has leverage on.
    #[test]
    fn a_small_support_in_a_long_box_holds_with_little_leverage() {
        let frame = UnitFrame::of_box([1000.0; 3]);
        let mut c = Constraints::new();
        for q in 0..4 {
            c.fix(frame.map([(q % 2) as f64, (q / 2) as f64, 0.0]), 2);
        }
        // z, rotation about x and about y held; x, y and rotation about z free.
        assert_eq!(c.free_motions(), 3);
    }
}
