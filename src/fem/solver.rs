//! The solver's public face: linear elasticity on a voxel grid, `K(E) u = f`, by CG
//! (`cg`) on the matrix-free fine operator (`operator`) preconditioned by one f32
//! geometric-multigrid V-cycle (`multigrid`), every step on a thread team (`team`).
//!
//! Invariants:
//! * Vectors cross this API in DOF order (`3·node + component`, nodes numbered as in
//!   `crate::ir`); inside, every vector is in the structure-of-arrays layout `grid::Soa`
//!   (by node row, x/y/z components in separate runs, padded to whole blocks), into which
//!   `solve` copies the force and the start vector and from which it copies the
//!   displacements back. Padding and inactive DOFs are kept exactly zero.
//! * Fixed DOFs: the operator is `M K M` with `M` the projector on the free DOFs; DOFs that
//!   no voxel with a non-zero modulus touches are treated the same way (they carry no
//!   stiffness), so the same code solves a voxel model with empty voxels (`analyze`).
//!   Forces on fixed DOFs are reactions and are ignored; a force on a DOF without
//!   stiffness is an error.
//! * Singular systems (mechanisms) and non-convergence are errors with the residual, never
//!   a hang or a garbage answer.
//! * The thread count is the caller's ([`Solver::new`]); the answer does not depend on
//!   it, nor on the CPU's vector extensions (`kernel`).

use super::cg::pcg;
use super::grid::Dims;
use super::hex8::{self, DOFS};
use super::multigrid::{Hierarchy, Scratch};
use super::operator::FineOperator;
use super::team::{with_team, Pace, Team};
use rayon::prelude::*;

/// CG settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Stop when `‖f − K u‖ ≤ tolerance · ‖f‖`.
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tolerance: 1e-8,
            max_iterations: 1000,
        }
    }
}

/// What one solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    pub iterations: usize,
    pub relative_residual: f64,
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum FemError {
    /// The stiffness matrix is singular (the structure can move without deforming).
    Singular { detail: String },
    /// CG stopped at its iteration limit.
    NotConverged {
        iterations: usize,
        relative_residual: f64,
    },
    /// A force acts on a DOF that no stiff element touches.
    LoadOnEmpty { node: usize },
    /// Input vectors of the wrong length or non-finite values (a caller bug or a
    /// numerically broken input).
    BadInput { detail: String },
}

impl std::fmt::Display for FemError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FemError::Singular { detail } => {
                write!(f, "the stiffness matrix is singular: {detail}")
            }
            FemError::NotConverged {
                iterations,
                relative_residual,
            } => write!(
                f,
                "the linear solver did not converge in {iterations} iterations \
                 (relative residual {relative_residual:.3e})"
            ),
            FemError::LoadOnEmpty { node } => {
                write!(f, "a force acts on node {node}, which no material touches")
            }
            FemError::BadInput { detail } => write!(f, "invalid solver input: {detail}"),
        }
    }
}

/// The element every voxel of a [`Solver`] is: both are exact 24×24 matrices on the
/// voxel's corners, scaled by `E·h` per voxel, so the solver treats them alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Element {
    /// The trilinear hexahedron (`hex8`; the optimizer's, as in top3d).
    Hex8,
    /// The incompatible-modes hexahedron, condensed (`hex8i`; the analysis element).
    Hex8Incompatible,
}

impl Element {
    /// The element's unit-cube stiffness at E = 1.
    pub fn unit_stiffness(self, nu: f64) -> hex8::ElementMatrix {
        match self {
            Element::Hex8 => hex8::unit_stiffness(nu),
            Element::Hex8Incompatible => super::hex8i::unit_stiffness(nu),
        }
    }
}

/// Linear elasticity on a voxel grid with cube voxels of edge `h`, one isotropic
/// material scaled per voxel, and fixed DOFs. Build once per structure with [`Solver::new`],
/// then [`Solver::set_moduli`] for each modulus field and [`Solver::solve`] per load.
pub struct Solver {
    op: FineOperator,
    mg: Hierarchy,
    nu: f64,
    threads: usize,
    /// Whether the team's helpers paid in earlier calls (`team::Pace`).
    pace: Pace,
}

impl Solver {
    /// A solver for a grid of `dims` voxels of edge `h`, Poisson ratio `nu`, and `fixed`
    /// DOFs (length `3 × nodes`, DOF `3·node + component`), whose steps run on a team of
    /// `threads` (at most the machine's cores; `team::team_size`).
    pub fn new(
        dims: Dims,
        h: f64,
        nu: f64,
        fixed: Vec<bool>,
        threads: usize,
    ) -> Result<Solver, FemError> {
        Solver::with_element(dims, h, nu, Element::Hex8, fixed, threads)
    }

    /// [`Solver::new`] with every voxel the given `element`.
    pub fn with_element(
        dims: Dims,
        h: f64,
        nu: f64,
        element: Element,
        fixed: Vec<bool>,
        threads: usize,
    ) -> Result<Solver, FemError> {
        if dims.n.contains(&0) {
            return Err(FemError::BadInput {
                detail: "the grid has no voxels".into(),
            });
        }
        if fixed.len() != 3 * dims.num_nodes() {
            return Err(FemError::BadInput {
                detail: format!(
                    "{} fixed flags for {} DOFs",
                    fixed.len(),
                    3 * dims.num_nodes()
                ),
            });
        }
        if !(h > 0.0 && h.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(FemError::BadInput {
                detail: format!("voxel edge {h} or Poisson ratio {nu} out of range"),
            });
        }
        let op = FineOperator::new(dims, h, element.unit_stiffness(nu), fixed);
        let mg = Hierarchy::new(&op);
        Ok(Solver {
            op,
            mg,
            nu,
            threads,
            pace: Pace::default(),
        })
    }

    /// Number of DOFs (3 per grid node).
    pub fn num_dofs(&self) -> usize {
        self.op.fixed.len()
    }

    /// Voxels per axis.
    pub fn dims(&self) -> Dims {
        self.op.dims
    }

    /// Number of multigrid levels (fine level included).
    pub fn num_levels(&self) -> usize {
        self.mg.num_levels()
    }

    /// Set the Young's modulus of every voxel (≥ 0; 0 = empty) and rebuild the multigrid
    /// hierarchy for it.
    pub fn set_moduli(&mut self, moduli: &[f64]) -> Result<(), FemError> {
        let Solver {
            op,
            mg,
            threads,
            pace,
            ..
        } = self;
        with_team(*threads, pace, |team| {
            let diag = op.set_moduli(team, moduli)?;
            mg.rebuild(team, op, &diag)
        })
    }

    /// Solve `K u = f` by multigrid-preconditioned CG, starting from `u` (warm start).
    /// Components of `f` on fixed DOFs are ignored (reactions); `u` is zero there.
    pub fn solve(
        &self,
        f: &[f64],
        u: &mut [f64],
        opts: SolveOptions,
    ) -> Result<SolveStats, FemError> {
        self.solve_reporting(f, u, opts, &|_, _| {})
    }

    /// [`Solver::solve`], telling `iterated(it, relative residual)` after each CG
    /// iteration (for a progress display; the answer is the same).
    pub fn solve_reporting(
        &self,
        f: &[f64],
        u: &mut [f64],
        opts: SolveOptions,
        iterated: &dyn Fn(usize, f64),
    ) -> Result<SolveStats, FemError> {
        let n = self.num_dofs();
        if f.len() != n || u.len() != n {
            return Err(FemError::BadInput {
                detail: format!(
                    "vectors of {} and {} entries for {n} DOFs",
                    f.len(),
                    u.len()
                ),
            });
        }
        if !self.mg.is_built() {
            return Err(FemError::BadInput {
                detail: "set_moduli was not called".into(),
            });
        }
        let active = &self.op.active;
        if let Some(dof) = (0..n).find(|&i| !active[i] && !self.op.fixed[i] && f[i] != 0.0) {
            return Err(FemError::LoadOnEmpty { node: dof / 3 });
        }
        if f.iter().any(|v| !v.is_finite()) {
            return Err(FemError::BadInput {
                detail: "a force is not finite".into(),
            });
        }
        with_team(self.threads, &self.pace, |team| {
            let b = self.to_layout(team, f);
            let mut us = self.to_layout(team, u);
            let (op, mg) = (&self.op, &self.mg);
            let mut scratch = Scratch::new(mg, op);
            let result = pcg(
                team,
                &b,
                &mut us,
                opts,
                |x, y| op.apply64(team, x, y),
                |r, rn, z| mg.precondition(team, op, r, rn, z, &mut scratch),
                iterated,
            );
            self.to_dof_order(team, &us, u);
            result
        })
    }

    /// A DOF-order vector in the solver's layout, keeping only active DOFs (and finite
    /// values).
    fn to_layout(&self, team: &Team, v: &[f64]) -> Vec<f64> {
        let lay = self.op.lay;
        let sx = self.op.dims.nodes()[0];
        let mut out = vec![0.0; lay.len()];
        team.chunks([&mut out[..]], 3 * lay.p, |row, [o]| {
            let (vr, ar) = (
                &v[3 * sx * row..][..3 * sx],
                &self.op.active[3 * sx * row..],
            );
            for i in 0..sx {
                for d in 0..3 {
                    let x = vr[3 * i + d];
                    if ar[3 * i + d] && x.is_finite() {
                        o[d * lay.p + i] = x;
                    }
                }
            }
        });
        out
    }

    /// The layout back to DOF order.
    fn to_dof_order(&self, team: &Team, us: &[f64], u: &mut [f64]) {
        let lay = self.op.lay;
        let sx = self.op.dims.nodes()[0];
        team.chunks([u], 3 * sx, |row, [o]| {
            let vr = &us[3 * lay.p * row..][..3 * lay.p];
            for i in 0..sx {
                for d in 0..3 {
                    o[3 * i + d] = vr[d * lay.p + i];
                }
            }
        });
    }

    /// Per voxel, `u_eᵀ K̂_e u_e` at unit Young's modulus (`K̂_e = h·K̂`): the strain
    /// energy of the voxel is half of this times its modulus.
    pub fn unit_element_energies(&self, u: &[f64]) -> Vec<f64> {
        let dims = self.op.dims;
        let ke = &*self.op.ke;
        let h = self.op.h;
        (0..dims.num_voxels())
            .into_par_iter()
            .map(|e| {
                let ue = gather(dims, u, e);
                let mut s = 0.0;
                for r in 0..DOFS {
                    s += ue[r] * dot24(&ke[r], &ue);
                }
                h * s
            })
            .collect()
    }

    /// Per voxel, the von Mises stress at its centre for the given moduli (the centre
    /// strain of both elements is `hex8::centre_strain`: the incompatible modes add none
    /// there).
    pub fn element_von_mises(&self, u: &[f64], moduli: &[f64]) -> Vec<f64> {
        let dims = self.op.dims;
        (0..dims.num_voxels())
            .into_par_iter()
            .map(|e| {
                let ue = gather(dims, u, e);
                let eps = hex8::centre_strain(&ue, self.op.h);
                hex8::von_mises(&hex8::stress(&eps, moduli[e], self.nu))
            })
            .collect()
    }
}

/// The 24 displacements of voxel `e` (DOF order, local node order).
#[inline(always)]
fn gather(dims: Dims, x: &[f64], e: usize) -> [f64; DOFS] {
    let [i, j, k] = dims.voxel_ijk(e);
    let mut ue = [0.0; DOFS];
    for (b, n) in dims.voxel_nodes(i, j, k).into_iter().enumerate() {
        ue[3 * b..3 * b + 3].copy_from_slice(&x[3 * n..3 * n + 3]);
    }
    ue
}

/// A 24-term dot product in four fixed lanes (vectorisable, and still a fixed summation
/// order).
#[inline(always)]
fn dot24(a: &[f64; DOFS], b: &[f64; DOFS]) -> f64 {
    let mut l = [0.0f64; 4];
    for q in (0..DOFS).step_by(4) {
        for m in 0..4 {
            l[m] += a[q + m] * b[q + m];
        }
    }
    (l[0] + l[1]) + (l[2] + l[3])
}
