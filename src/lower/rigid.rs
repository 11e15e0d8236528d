//! Do the supports hold the part? A linear-elastic solve (the optimizer's, `analyze`'s)
//! has a unique answer only if no rigid-body motion (three translations, three rotations)
//! leaves every fixed displacement component at zero. A spec that fixes only `y` on one
//! face, say, would make the solver fail later with a message about a singular system; here
//! it is a spec error that names the motion left free.

use crate::ir::{Grid, Support};
use nalgebra::{Matrix6, SymmetricEigen, Vector6};

/// A rigid motion is free when its share of the constraint matrix is below this fraction
/// of the matrix's largest eigenvalue. Positions are scaled to the unit box, so a
/// constrained motion with the least leverage (two fixed nodes one voxel apart in a
/// domain of a few hundred voxels) scores about 1e-6; a free one scores round-off, 1e-15.
pub const RIGID_REL_TOL: f64 = 1e-9;

/// The six basis motions, with the words messages use for them.
pub const MOTIONS: [&str; 6] = [
    "move along x",
    "move along y",
    "move along z",
    "rotate about x",
    "rotate about y",
    "rotate about z",
];

/// The result of the check.
#[derive(Clone, Debug, PartialEq)]
pub struct Freedom {
    /// How many independent rigid motions the supports leave free (0 = held).
    pub free: usize,
    /// Which of the six basis motions (translations, and rotations about the domain's
    /// centre) are free, as indices into [`MOTIONS`].
    pub basis_free: Vec<usize>,
}

/// Check how many rigid motions the supports leave free.
pub fn freedom(grid: &Grid, supports: &[Support]) -> Freedom {
    let size = grid.size();
    let scale = size[0].max(size[1]).max(size[2]);
    let centre = [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0];
    // M = Σ r rᵀ over fixed components; r maps a motion (t, ω) to the displacement
    // component u_a(p) = t_a + (ω × p)_a = t_a + (p × e_a) · ω.
    let mut m = Matrix6::<f64>::zeros();
    for s in supports {
        for &n in &s.nodes {
            let q = grid.node_position(n);
            let p = [
                (q[0] - centre[0]) / scale,
                (q[1] - centre[1]) / scale,
                (q[2] - centre[2]) / scale,
            ];
            for a in 0..3 {
                if !s.fix[a] {
                    continue;
                }
                let mut e = [0.0; 3];
                e[a] = 1.0;
                let pxe = [
                    p[1] * e[2] - p[2] * e[1],
                    p[2] * e[0] - p[0] * e[2],
                    p[0] * e[1] - p[1] * e[0],
                ];
                let r = Vector6::new(e[0], e[1], e[2], pxe[0], pxe[1], pxe[2]);
                m += r * r.transpose();
            }
        }
    }
    let eig = SymmetricEigen::new(m);
    let largest = eig.eigenvalues.iter().cloned().fold(0.0f64, f64::max);
    if largest <= 0.0 {
        return Freedom {
            free: 6,
            basis_free: (0..6).collect(),
        };
    }
    let tol = RIGID_REL_TOL * largest;
    let free = eig.eigenvalues.iter().filter(|&&l| l <= tol).count();
    let basis_free = (0..6).filter(|&i| m[(i, i)] <= tol).collect();
    Freedom { free, basis_free }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            nx: 20,
            ny: 10,
            nz: 1,
            voxel: 1.0,
        }
    }

    fn face_x_min(g: &Grid) -> Vec<usize> {
        let mut v = Vec::new();
        for k in 0..=g.nz {
            for j in 0..=g.ny {
                v.push(g.node_index(0, j, k));
            }
        }
        v
    }

    #[test]
    fn clamped_face_holds_the_part() {
        let g = grid();
        let s = Support {
            name: "root".into(),
            nodes: face_x_min(&g),
            fix: [true; 3],
        };
        assert_eq!(freedom(&g, &[s]).free, 0);
    }

    #[test]
    fn roller_face_leaves_motions_free() {
        let g = grid();
        let s = Support {
            name: "root".into(),
            nodes: face_x_min(&g),
            fix: [true, false, false],
        };
        // Fixing x on the face x = 0 holds x-translation and rotations about y and z;
        // y- and z-translation and rotation about x stay free.
        let f = freedom(&g, &[s]);
        assert_eq!(f.free, 3);
        assert_eq!(f.basis_free, vec![1, 2, 3]);
    }

    #[test]
    fn one_fixed_node_can_still_rotate() {
        let g = grid();
        let s = Support {
            name: "pin".into(),
            nodes: vec![g.node_index(0, 0, 0)],
            fix: [true; 3],
        };
        let f = freedom(&g, &[s]);
        assert_eq!(f.free, 3);
        // About the domain centre no rotation is free, but rotations about the pinned
        // node are: the basis test finds none of them, the count finds all three.
        assert!(f.basis_free.is_empty());
    }
}
