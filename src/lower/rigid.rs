//! Do the supports hold the part? A linear-elastic solve (the optimizer's, `analyze`'s)
//! has a unique answer only if no rigid-body motion (three translations, three rotations)
//! leaves every fixed displacement component at zero. A spec that fixes only `y` on one
//! face, say, would make the solver fail later with a message about a singular system; here
//! it is a spec error that names the motion left free.

use crate::ir::{Grid, Support};
use crate::rigid::{Constraints, UnitFrame};

pub use crate::rigid::MOTIONS;

/// The result of the check.
#[derive(Clone, Debug, PartialEq)]
pub struct Freedom {
    /// How many independent rigid motions the supports leave free (0 = held).
    pub free: usize,
    /// Which of the six basis motions (translations, and rotations about the domain's
    /// centre) are free, as indices into [`MOTIONS`].
    pub basis_free: Vec<usize>,
}

/// Check how many rigid motions the supports leave free (the test of `crate::rigid`).
pub fn freedom(grid: &Grid, supports: &[Support]) -> Freedom {
    let frame = UnitFrame::of_box(grid.size());
    let mut c = Constraints::new();
    for s in supports {
        for &n in &s.nodes {
            let p = frame.map(grid.node_position(n));
            for a in 0..3 {
                if s.fix[a] {
                    c.fix(p, a);
                }
            }
        }
    }
    Freedom {
        free: c.free_motions(),
        basis_free: c.free_basis(),
    }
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
