//! The fine-level operator `A = M K(E) M`: the stiffness of the voxel grid for one
//! modulus per voxel, never assembled, with `M` the projector on the active DOFs.
//!
//! Invariants:
//! * `K·x` is element by element (`kernel`), one z-slab of voxels at a time: all even
//!   slabs in parallel, then all odd ones, so no two parts write the same node and every
//!   node receives its contributions in the same order for any team.
//! * A DOF is active when it is free and a voxel with a non-zero modulus touches it. The
//!   products zero the inactive DOFs, and every vector the solver builds is kept zero on
//!   them and on the layout's padding, so fixed DOFs (zero rows and columns) and DOFs of
//!   empty voxels (no stiffness, as in `analyze`'s models) drop out alike.
//! * The f64 product (CG's) and the f32 one (the preconditioner's fine level) use the
//!   same moduli: the f32 ones are the f64 ones rounded, a positive modulus too small for
//!   f32 kept at f32's smallest normal (it is material in the f64 operator).

use super::grid::{Dims, Soa};
use super::hex8::ElementMatrix;
use super::kernel::{self, Matrix, Scalar};
use super::team::Team;
use super::FemError;

/// The fine-level operator of one structure and modulus field.
pub(crate) struct FineOperator {
    pub dims: Dims,
    /// Voxel edge.
    pub h: f64,
    /// Unit-cube stiffness at E = 1, and its f32 rounding.
    pub ke: Box<ElementMatrix>,
    ke32: Box<Matrix<f32>>,
    /// Fixed DOFs given by the caller (3 per node, DOF order).
    pub fixed: Vec<bool>,
    /// Per voxel: `E_e · h` (the factor in front of `ke`).
    pub scale: Vec<f64>,
    /// `scale` in element rows of `lay.element_stride()` (zero-padded), in f64 and f32.
    scale64: Vec<f64>,
    scale32: Vec<f32>,
    /// The layout of every vector of this level (f64 and f32).
    pub lay: Soa,
    /// Per DOF (DOF order): active.
    pub active: Vec<bool>,
    /// The inactive DOFs in the layout, ascending.
    inactive: Vec<usize>,
}

impl FineOperator {
    /// The operator before any modulus is set (every DOF inactive), for the element whose
    /// unit-cube stiffness at E = 1 is `ke` (`hex8` or `hex8i`).
    pub fn new(dims: Dims, h: f64, ke: ElementMatrix, fixed: Vec<bool>) -> FineOperator {
        let ke = Box::new(ke);
        let ke32 = Box::new(ke.map(|row| row.map(|v| v as f32)));
        let lay = Soa::new(dims);
        FineOperator {
            dims,
            h,
            ke,
            ke32,
            active: vec![false; fixed.len()],
            inactive: Vec::new(),
            fixed,
            scale: vec![0.0; dims.num_voxels()],
            scale64: Vec::new(),
            scale32: Vec::new(),
            lay,
        }
    }

    /// Set the moduli (checked: one per voxel, finite, ≥ 0) and the active DOFs; returns
    /// the diagonal of `K` (DOF order).
    pub fn set_moduli(&mut self, team: &Team, moduli: &[f64]) -> Result<Vec<f64>, FemError> {
        if moduli.len() != self.dims.num_voxels() {
            return Err(FemError::BadInput {
                detail: format!(
                    "{} moduli for {} voxels",
                    moduli.len(),
                    self.dims.num_voxels()
                ),
            });
        }
        if let Some(bad) = moduli.iter().find(|e| !(e.is_finite() && **e >= 0.0)) {
            return Err(FemError::BadInput {
                detail: format!("Young's modulus {bad} is not a finite non-negative number"),
            });
        }
        let h = self.h;
        self.scale = moduli.iter().map(|e| e * h).collect();
        let lay = self.lay;
        let [nx, ny, nz] = self.dims.n;
        let pe = lay.element_stride();
        self.scale32 = vec![0.0; pe * ny * nz];
        self.scale64 = vec![0.0; pe * ny * nz];
        for (row, (s32, s64)) in self
            .scale32
            .chunks_mut(pe)
            .zip(self.scale64.chunks_mut(pe))
            .enumerate()
        {
            let src = &self.scale[nx * row..nx * (row + 1)];
            s64[..nx].copy_from_slice(src);
            for (o, &s) in s32.iter_mut().zip(src) {
                *o = if s > 0.0 {
                    (s as f32).max(f32::MIN_POSITIVE)
                } else {
                    0.0
                };
            }
        }
        let diag = self.diagonal(team);
        self.active = diag
            .iter()
            .zip(&self.fixed)
            .map(|(d, fx)| !fx && *d > 0.0)
            .collect();
        self.inactive = (0..self.active.len())
            .filter(|&i| !self.active[i])
            .map(|i| lay.from_dof(i))
            .collect();
        Ok(diag)
    }

    /// `y = A x` in f64 (`x` zero on inactive DOFs and padding).
    pub fn apply64(&self, team: &Team, x: &[f64], y: &mut [f64]) {
        let (ke, lay, scale) = (&*self.ke, &self.lay, &self.scale64[..]);
        self.apply(team, x, y, |ek, x, ys| {
            kernel::element_slab_f64(ke, lay, scale, ek, x, ys)
        });
    }

    /// The same product in f32.
    pub fn apply32(&self, team: &Team, x: &[f32], y: &mut [f32]) {
        let (ke, lay, scale) = (&*self.ke32, &self.lay, &self.scale32[..]);
        self.apply(team, x, y, |ek, x, ys| {
            kernel::element_slab_f32(ke, lay, scale, ek, x, ys)
        });
    }

    /// `y = A x` with `slab(ek, x, ys)` adding slab `ek`'s contributions to `ys` (its
    /// node planes `ek` and `ek + 1`): the even slabs (each first zeroing its two planes;
    /// together they cover `y`), then the odd ones, then zero on the inactive DOFs.
    fn apply<T: Scalar>(
        &self,
        team: &Team,
        x: &[T],
        y: &mut [T],
        slab: impl Fn(usize, &[T], &mut [T]) + Sync,
    ) {
        let (nz, plane) = (self.dims.n[2], self.lay.plane());
        team.chunks([&mut y[..]], 2 * plane, |m, [ys]| {
            ys.fill(T::ZERO);
            if 2 * m < nz {
                slab(2 * m, x, ys);
            }
        });
        if nz > 1 {
            let (_, rest) = y.split_at_mut(plane);
            team.chunks([rest], 2 * plane, |m, [ys]| {
                if 2 * m + 1 < nz {
                    slab(2 * m + 1, x, ys);
                }
            });
        }
        for &i in &self.inactive {
            y[i] = T::ZERO;
        }
    }

    /// The diagonal of `K` (DOF order), one node row per chunk.
    fn diagonal(&self, team: &Team) -> Vec<f64> {
        let [nx, ny, nz] = self.dims.n;
        let [sx, sy, _] = self.dims.nodes();
        let mut diag = vec![0.0; self.fixed.len()];
        team.chunks([&mut diag[..]], 3 * sx, |row, [dr]| {
            let j = row % sy;
            let k = row / sy;
            for i in 0..sx {
                for dk in 0..2 {
                    if k < dk || k - dk >= nz {
                        continue;
                    }
                    for dj in 0..2 {
                        if j < dj || j - dj >= ny {
                            continue;
                        }
                        for di in 0..2 {
                            if i < di || i - di >= nx {
                                continue;
                            }
                            let s = self.scale[(i - di) + nx * ((j - dj) + ny * (k - dk))];
                            let a = di + 2 * dj + 4 * dk;
                            for d in 0..3 {
                                dr[3 * i + d] += s * self.ke[3 * a + d][3 * a + d];
                            }
                        }
                    }
                }
            }
        });
        diag
    }
}
