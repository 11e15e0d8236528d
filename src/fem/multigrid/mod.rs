//! The preconditioner: one geometric-multigrid V-cycle in f32 on the residual scaled to
//! unit norm.
//!
//! * Hierarchy (`galerkin`, `level`): coarsening by 2 per axis (semi-coarsening: an axis
//!   of one element is kept), coarse nodes on the even fine nodes, trilinear
//!   prolongation `P` and restriction `Pᵀ` (`transfer`), Galerkin coarse operators
//!   `Pᵀ A P` as 27-point block stencils assembled in f64 and stored in f32. Galerkin,
//!   rather than rediscretised averaged moduli, keeps the coarse levels faithful at the
//!   1e9 stiffness contrast of SIMP and carries the boundary conditions down exactly.
//! * Smoother (`smoother`): Chebyshev of degree 2 in `D⁻¹A`, the same before and after
//!   the coarse correction.
//! * Coarsest level (`crate::fem::dense`): coarsening stops at [`COARSEST_MAX_DOFS`] (or
//!   when no axis can be halved), and that level is solved by a dense Cholesky factor.
//! * Mixed precision: f32 halves the memory traffic and doubles the SIMD lanes of f64;
//!   the residual is scaled by `1/‖r‖` first, which keeps f32 far from under- and
//!   overflow whatever the units, and the output is scaled back. The V-cycle is then
//!   linear only up to rounding (~1e-7), which is why CG uses the flexible β; it is still
//!   a fixed, deterministic map.
//!
//! Invariants: level 0 is the fine operator's (`FineOperator::apply32`); every level's
//! vectors are zero on DOFs without stiffness and on padding; the hierarchy is rebuilt
//! for each modulus field and depends only on it and the structure.

mod galerkin;
mod level;
mod smoother;
mod transfer;

use super::dense::Cholesky;
use super::grid::Soa;
use super::operator::FineOperator;
use super::par;
use super::team::Team;
use super::FemError;
use galerkin::{galerkin, FirstCoarse};
use level::Level;
use smoother::LAMBDA_SAFETY;

/// Coarsen until the coarsest level has at most this many DOFs; it is then factorised
/// densely (≈ n³/3 flops: 9 Mflop at 300 DOFs, small next to one fine V-cycle).
const COARSEST_MAX_DOFS: usize = 300;

/// The multigrid hierarchy of one modulus field.
pub(crate) struct Hierarchy {
    first: FirstCoarse,
    /// The fine level's smoother data (f32 layout of the fine operator): inverse
    /// diagonal (0 on inactive DOFs and padding) and the Chebyshev bound.
    inv_diag: Vec<f32>,
    lambda: f32,
    /// Levels 1, 2, …; the last is the coarsest.
    coarse: Vec<Level>,
    direct: Option<Cholesky>,
    /// Per smoothed level, the last power-iteration vector (warm start of the next one).
    eigvecs: Vec<Vec<f32>>,
}

/// Work vectors of one level (allocated once per solve).
pub(crate) struct Work {
    x: Vec<f32>,
    b: Vec<f32>,
    r: Vec<f32>,
    d: Vec<f32>,
    t: Vec<f32>,
    /// The dense solve's scratch (coarsest level).
    dense: Vec<f64>,
}

impl Work {
    fn new(n: usize) -> Self {
        Work {
            x: vec![0.0; n],
            b: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            t: vec![0.0; n],
            dense: Vec::new(),
        }
    }
}

impl Hierarchy {
    /// The hierarchy of the structure of `op`, before any modulus field.
    pub fn new(op: &FineOperator) -> Hierarchy {
        Hierarchy {
            first: FirstCoarse::new(op.dims, &op.ke, &op.fixed),
            inv_diag: vec![0.0; op.lay.len()],
            lambda: 1.0,
            coarse: Vec::new(),
            direct: None,
            eigvecs: Vec::new(),
        }
    }

    /// Levels, the fine one included.
    pub fn num_levels(&self) -> usize {
        1 + self.coarse.len()
    }

    /// Whether [`Hierarchy::rebuild`] has succeeded.
    pub fn is_built(&self) -> bool {
        self.direct.is_some()
    }

    /// Rebuild every level for the moduli now in `op`, whose stiffness diagonal (DOF
    /// order) is `diag`. A singular coarsest level is an error.
    pub fn rebuild(
        &mut self,
        team: &Team,
        op: &FineOperator,
        diag: &[f64],
    ) -> Result<(), FemError> {
        let lay = op.lay;
        self.inv_diag = vec![0.0; lay.len()];
        for (dof, (d, a)) in diag.iter().zip(&op.active).enumerate() {
            if *a {
                self.inv_diag[lay.from_dof(dof)] = (1.0 / d) as f32;
            }
        }
        self.lambda = LAMBDA_SAFETY * self.estimate_lambda(team, op, 0);
        // Coarse levels: assembled in f64 (each from the previous one's f64 stencil),
        // stored in f32.
        self.coarse.clear();
        self.direct = None;
        let mut dims = op.dims.coarsen();
        let mut stencil = self.first.assemble(team, op, dims);
        let mut finer = lay;
        loop {
            let fd = dims;
            if 3 * fd.num_nodes() <= COARSEST_MAX_DOFS || fd.factors() == [1, 1, 1] {
                self.direct = Some(Cholesky::new(fd, &stencil)?);
                self.coarse.push(Level::new(team, fd, &stencil, &finer));
                break;
            }
            dims = fd.coarsen();
            let next = galerkin(team, fd, &stencil, dims);
            let level = Level::new(team, fd, &stencil, &finer);
            finer = level.lay;
            self.coarse.push(level);
            stencil = next;
        }
        for l in 1..self.coarse.len() {
            self.coarse[l - 1].lambda = LAMBDA_SAFETY * self.estimate_lambda(team, op, l);
        }
        Ok(())
    }

    fn lay(&self, op: &FineOperator, l: usize) -> Soa {
        if l == 0 {
            op.lay
        } else {
            self.coarse[l - 1].lay
        }
    }

    fn inv_diag(&self, l: usize) -> &[f32] {
        if l == 0 {
            &self.inv_diag
        } else {
            &self.coarse[l - 1].inv_diag
        }
    }

    fn lambda(&self, l: usize) -> f32 {
        if l == 0 {
            self.lambda
        } else {
            self.coarse[l - 1].lambda
        }
    }

    /// `y = A_l x` on level `l`.
    fn apply(&self, team: &Team, op: &FineOperator, l: usize, x: &[f32], y: &mut [f32]) {
        if l == 0 {
            op.apply32(team, x, y)
        } else {
            self.coarse[l - 1].apply(team, x, y)
        }
    }

    /// Work vectors for a V-cycle (level 0's `x` and `b` are the caller's).
    pub fn work(&self, op: &FineOperator) -> Vec<Work> {
        let mut work: Vec<Work> = (0..self.num_levels())
            .map(|l| Work::new(if l == 0 { 0 } else { self.lay(op, l).len() }))
            .collect();
        let n = op.lay.len();
        work[0].r = vec![0.0; n];
        work[0].d = vec![0.0; n];
        work[0].t = vec![0.0; n];
        work
    }

    /// One V-cycle from level `l`: `x ≈ A_l⁻¹ b`. `work[m]` holds level `m`'s vectors.
    fn vcycle(
        &self,
        team: &Team,
        op: &FineOperator,
        l: usize,
        b: &[f32],
        x: &mut [f32],
        work: &mut [Work],
    ) {
        if l == self.coarse.len() {
            let direct = self.direct.as_ref().expect("built by rebuild");
            direct.solve(&self.lay(op, l), b, x, &mut work[l].dense);
            return;
        }
        {
            let w = &mut work[l];
            self.smooth(team, op, l, b, x, true, w);
            self.apply(team, op, l, x, &mut w.t);
            let t = &w.t[..];
            team.chunks([&mut w.r[..]], par::CHUNK, |c, [rc]| {
                let o = c * par::CHUNK;
                for (i, ri) in rc.iter_mut().enumerate() {
                    *ri = b[o + i] - t[o + i];
                }
            });
        }
        let transfer = &self.coarse[l].transfer;
        let mut bc = std::mem::take(&mut work[l + 1].b);
        let mut xc = std::mem::take(&mut work[l + 1].x);
        transfer.restrict(team, &work[l].r, &mut bc);
        self.vcycle(team, op, l + 1, &bc, &mut xc, work);
        transfer.prolong_add(team, &xc, x, self.inv_diag(l));
        work[l + 1].b = bc;
        work[l + 1].x = xc;
        self.smooth(team, op, l, b, x, false, &mut work[l]);
    }

    /// `z = M⁻¹ r` for CG (f64 vectors in the fine layout; `rn = ‖r‖`), through the
    /// f32 V-cycle on `r / rn`; returns `rᵀz`, summed over the fixed chunks.
    pub fn precondition(
        &self,
        team: &Team,
        op: &FineOperator,
        r: &[f64],
        rn: f64,
        z: &mut [f64],
        scratch: &mut Scratch,
    ) -> f64 {
        let Scratch { r32, z32, work } = scratch;
        let down = 1.0 / rn;
        team.chunks([&mut r32[..]], par::CHUNK, |c, [a]| {
            let o = c * par::CHUNK;
            for (i, x) in a.iter_mut().enumerate() {
                *x = (r[o + i] * down) as f32;
            }
        });
        self.vcycle(team, op, 0, r32, z32, work);
        let z32 = &z32[..];
        let parts = team.chunks([z], par::CHUNK, |c, [a]| {
            let o = c * par::CHUNK;
            let mut s = 0.0;
            for (i, x) in a.iter_mut().enumerate() {
                *x = z32[o + i] as f64 * rn;
                s += r[o + i] * *x;
            }
            s
        });
        parts.into_iter().sum()
    }
}

/// The preconditioner's vectors for one solve.
pub(crate) struct Scratch {
    r32: Vec<f32>,
    z32: Vec<f32>,
    work: Vec<Work>,
}

impl Scratch {
    pub fn new(h: &Hierarchy, op: &FineOperator) -> Scratch {
        let n = op.lay.len();
        Scratch {
            r32: vec![0.0; n],
            z32: vec![0.0; n],
            work: h.work(op),
        }
    }
}
