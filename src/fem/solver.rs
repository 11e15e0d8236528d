//! The linear solver: a matrix-free operator for `K(E)` on the voxel grid and a conjugate
//! gradient (f64) preconditioned by one geometric-multigrid V-cycle run in f32.
//!
//! * Fine level: never assembled. `K·x` is element by element (`kernel`): for a block of
//!   consecutive voxels along x (8 in f64 for CG, 16 in f32 for the V-cycle: one AVX-512
//!   register), the 24 inputs are 24 contiguous loads, multiplied by the unit stiffness
//!   `K̂`, scaled by each voxel's modulus and added to the nodes. Voxels go in z-slabs;
//!   all even slabs run in parallel, then all odd ones, so no two tasks write the same
//!   node and every node receives its contributions in the same order for any thread
//!   count.
//! * Layout: inside the solver every vector (CG's in f64, each level's in f32) is stored
//!   by node row with the x, y and z components of the row in separate runs, padded to
//!   whole blocks (`grid::Soa`); `solve` copies the force and the start vector in and the
//!   displacements back out in DOF order. The padding and inactive DOFs are kept exactly
//!   zero.
//! * Threads: the solver's steps run on a team of spinning threads (`team`), not rayon:
//!   one CG iteration at 60×20×4 is ~40 steps of 5–100 µs, and rayon's sleeping workers
//!   cost a wake-up per step. Work is always cut into the same chunks; the team only
//!   decides who computes which, so the results do not depend on the thread count.
//! * Fixed DOFs: the operator is `M K M` with `M` the projector on the free DOFs (zero
//!   rows and columns for fixed DOFs). Every vector the solver builds is kept zero on
//!   fixed DOFs. DOFs that no voxel with a non-zero modulus touches are treated the same
//!   way (they carry no stiffness), which lets the same code solve a voxel model with
//!   empty voxels (`analyze`).
//! * Mixed precision: the V-cycle (smoother, transfers, coarse stencils) runs in f32 on
//!   the residual scaled to unit norm — half the memory traffic and twice the SIMD lanes
//!   of f64 — while CG, its residual and the stopping test stay in f64, so the answer is
//!   as accurate as an all-f64 solve (the tests solve to 1e-12 against a dense Cholesky).
//!   f32 rounding makes the preconditioner linear only up to ~1e-7, so CG uses the
//!   flexible (Polak–Ribière) β, which tolerates that; the V-cycle is still a fixed,
//!   deterministic map. Measured on top3d's cantilevers the CG counts are the same as
//!   with the former all-f64 V-cycle (30.6 and 30.0 per solve at 60×20×4 and 48×24×24,
//!   20 SIMP iterations, tolerance 1e-8).
//! * Hierarchy: coarsening by 2 per axis (semi-coarsening: an axis of one element is kept),
//!   coarse nodes on the even fine nodes, trilinear prolongation `P`, restriction `Pᵀ`, and
//!   Galerkin coarse operators `Pᵀ A P` stored as 27-point block stencils (assembled in
//!   f64, stored in f32). Galerkin (rather than rediscretised averaged moduli) keeps the
//!   coarse levels faithful at the 1e9 stiffness contrast of SIMP and carries the boundary
//!   conditions down exactly. Odd and non-power-of-two grids work unchanged: the last
//!   coarse element may overhang the fine grid by one fine element, and overhanging
//!   children simply contribute nothing. The first coarse level is assembled straight
//!   from the voxels: the child-to-parent prolongation of a voxel depends only on its
//!   position in the parent, so `Pᵀ K_e P = E_e·G_c` with eight precomputed `G_c` (voxels
//!   touching fixed DOFs get their own masked `G`).
//! * Smoother: Chebyshev polynomial of degree 2 in `D⁻¹A` (Jacobi-preconditioned), the
//!   largest eigenvalue estimated by power iteration; the same polynomial before and after
//!   the coarse correction keeps the V-cycle symmetric. Each step is one product and one
//!   fused vector pass. Measured at 48×24×24 (20 SIMP iterations, CG 1e-8): degree 3 or 4
//!   cut the CG count by 16–33 % but cost more CPU (0.30 vs 0.28 s/iteration); a wider
//!   interval (ratio 15–30) cuts it by 4–5 %, within noise in time; degree 1 raises it
//!   from 30 to 44. A 3×3 node-block Jacobi in place of `D` cut CG counts by 6–10 % and
//!   CPU by 5 % at 48×24×24 but cost 6 % more CPU and 36 % more memory at 96×48×48 (its
//!   blocks add traffic once the vectors leave the cache), so it was not kept.
//! * Coarsest level: dense Cholesky (f64, dot products in eight fixed lanes); a pivot
//!   that vanishes relative to its diagonal means the system is singular (a mechanism),
//!   which is reported, not iterated on. At most 300 DOFs: coarsening 60×20×4 once more
//!   (to 90) raised CG from 32.8 to 36.8 per solve and cost more than it saved.
//! * Cost per CG iteration: one f64 product and four f32 products on the fine level, plus
//!   the coarse levels (≈ 1/8 of that each); every reduction is a fixed-chunk ordered sum,
//!   so results are bit-identical for any thread count.
//! * Where the time goes at 60×20×4 (perf, 1 thread, top3d's 200 iterations, 0.031 s per
//!   design iteration): the f32 element kernel 23 %, the f64 one 13 %, the coarse stencil
//!   products 11 %, transfers, vector passes, setup (Galerkin assembly, factorisation,
//!   eigenvalue estimates: ≈ 4 ms per design iteration on one thread, 3 on two) and the
//!   optimizer the rest. The former array-of-structures kernels (AVX2, gathering a voxel's
//!   nodes as four runs of six) took 35 % and 10 % of a 0.057 s iteration; the layout,
//!   AVX-512, the thread team and the coarsest-level and transfer changes together made a
//!   design iteration 2.0× faster on one thread and 2.3× on two over top3d's first 20
//!   iterations (0.0466 → 0.0230 s and 0.0414 → 0.0184 s; the bench runs in
//!   ARCHITECTURE.md). Tried and dropped earlier (AoS kernels, load 4–5):
//!   Chebyshev degree 3 (CG 23.9 → 20.9 per solve, ratio 15: 19.9, ratio 30: 19.6) and
//!   wider intervals at degree 2 (ratio 15: 23.2, 30: 23.4) — none cut the CG count by as
//!   much as it added per iteration.

use super::grid::{
    coarse_support, fine_to_coarse, for_each_coarse_corner, stencil_slot, Dims, Soa, STENCIL_LEN,
};
use super::hex8::{self, ElementMatrix, DOFS};
use super::kernel::{self, Haloed, Matrix, Scalar};
use super::par;
use super::team::{with_team, Team};
use rayon::prelude::*;

/// Coarsen until the coarsest level has at most this many DOFs; it is then factorised
/// densely (≈ n³/3 flops: 9 Mflop at 300 DOFs, negligible next to one fine V-cycle).
const COARSEST_MAX_DOFS: usize = 300;

/// Degree of the Chebyshev smoother (matrix products per smoothing step).
const CHEBYSHEV_DEGREE: usize = 2;

/// The smoother targets the upper part `[λmax/RATIO, λmax]` of the spectrum of `D⁻¹A`;
/// the coarse grid takes care of the rest.
const CHEBYSHEV_RATIO: f64 = 8.0;

/// Power iterations for the largest eigenvalue of `D⁻¹A`, and the safety factor on the
/// estimate (power iteration approaches λmax from below; a Chebyshev interval that misses
/// the top of the spectrum amplifies those modes instead of damping them).
const POWER_ITERATIONS: usize = 12;
/// Power iterations when the previous modulus field's eigenvector is the start (a design
/// changes little between calls, so a few steps re-converge it).
const POWER_ITERATIONS_WARM: usize = 4;
const LAMBDA_SAFETY: f32 = 1.1;

/// A Cholesky pivot below this fraction of its original diagonal means the matrix is
/// singular to working precision. Legitimate SIMP systems have stiffness contrasts of
/// 1e9 (Emin = 1e-9·E0), but a pivot is compared with its own diagonal, so that contrast
/// does not come near this bound; a rigid-body mode gives ~1e-16.
const SINGULAR_PIVOT: f64 = 1e-12;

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

/// One coarse level of the (f32) preconditioner: its grid, Galerkin stencil and smoother
/// data.
struct Coarse {
    lay: Soa,
    /// Scratch for the stencil product's zero-haloed input (kept between products so
    /// its halo is zeroed once).
    halo: std::sync::Mutex<Haloed>,
    /// The Galerkin stencil in f32, in `kernel`'s layout (by node row, slot, entry, node).
    stencil: Vec<f32>,
    inv_diag: Vec<f32>,
    lambda: f32,
}

/// Dense Cholesky factor of the coarsest level.
struct Direct {
    n: usize,
    /// Row-major lower triangle (full square storage for simplicity; n ≤ 1000).
    l: Vec<f64>,
}

/// Work vectors of one level (allocated once per solve).
struct Work {
    x: Vec<f32>,
    b: Vec<f32>,
    r: Vec<f32>,
    d: Vec<f32>,
    t: Vec<f32>,
}

impl Work {
    fn new(n: usize) -> Self {
        Work {
            x: vec![0.0; n],
            b: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            t: vec![0.0; n],
        }
    }
}

/// Linear elasticity on a voxel grid with cube voxels of edge `h`, one isotropic
/// material scaled per voxel, and fixed DOFs. Build once per structure with [`Solver::new`],
/// then [`Solver::set_moduli`] for each modulus field and [`Solver::solve`] per load.
pub struct Solver {
    dims: Dims,
    h: f64,
    nu: f64,
    /// Unit-cube stiffness at E = 1, and its f32 rounding for the preconditioner.
    ke: Box<ElementMatrix>,
    ke32: Box<Matrix<f32>>,
    /// Fixed DOFs given by the caller (3 per node).
    fixed: Vec<bool>,
    /// Per voxel: `E_e · h` (the factor in front of `ke`), and its f32 rounding in
    /// element rows of `lay.element_stride()` (zero-padded).
    scale: Vec<f64>,
    scale32: Vec<f32>,
    /// `scale` in the same padded element rows (the f64 product's moduli).
    scale64: Vec<f64>,
    /// Layout of the fine level's f32 vectors.
    lay: Soa,
    /// Per DOF: free and touched by a voxel with non-zero modulus.
    active: Vec<bool>,
    /// The inactive DOFs, ascending (the products zero these entries), and the same DOFs
    /// in the f32 layout.
    inactive: Vec<usize>,
    inactive32: Vec<usize>,
    /// Fine level of the preconditioner (f32 layout): inverse diagonal (0 on inactive DOFs
    /// and padding) and the Chebyshev bound.
    inv_diag: Vec<f32>,
    lambda: f32,
    /// `Pᵀ K̂ P` for the eight child positions of the first coarsening.
    child_g: Vec<ElementMatrix>,
    /// Per voxel: index into `masked_g`, or `u32::MAX`.
    masked_index: Vec<u32>,
    masked_g: Vec<ElementMatrix>,
    coarse: Vec<Coarse>,
    direct: Option<Direct>,
    /// Per smoothed level, the last power-iteration vector (warm start of the next one).
    eigvecs: Vec<Vec<f32>>,
}

impl Solver {
    /// A solver for a grid of `n = [nx, ny, nz]` voxels of edge `h`, Poisson ratio `nu`,
    /// and `fixed` DOFs (length `3 × nodes`, DOF `3·node + component`).
    pub fn new(n: [usize; 3], h: f64, nu: f64, fixed: Vec<bool>) -> Result<Solver, FemError> {
        let dims = Dims { n };
        if n.contains(&0) {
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
        let ke = Box::new(hex8::unit_stiffness(nu));
        let ke32 = Box::new(ke.map(|row| row.map(|v| v as f32)));
        let f = dims.factors();
        let child_g = (0..8)
            .map(|c| {
                let p = child_prolongation(c, f);
                triple_product(&p, &ke)
            })
            .collect::<Vec<_>>();
        // Voxels with a fixed DOF get their own masked Galerkin block.
        let [sx, sy, _] = dims.nodes();
        let mut masked_index = vec![u32::MAX; dims.num_elements()];
        let mut masked_g = Vec::new();
        for e in 0..dims.num_elements() {
            let (i, j, k) = (e % n[0], (e / n[0]) % n[1], e / (n[0] * n[1]));
            let base = i + sx * (j + sy * k);
            let offs = node_offsets(sx, sy);
            let mut mask = [1.0; DOFS];
            let mut any = false;
            for b in 0..8 {
                for d in 0..3 {
                    if fixed[3 * (base + offs[b]) + d] {
                        mask[3 * b + d] = 0.0;
                        any = true;
                    }
                }
            }
            if any {
                let mut km = *ke;
                for r in 0..DOFS {
                    for c in 0..DOFS {
                        km[r][c] *= mask[r] * mask[c];
                    }
                }
                let c = (i % f[0]) + 2 * (j % f[1]) + 4 * (k % f[2]);
                let p = child_prolongation(c, f);
                masked_index[e] = masked_g.len() as u32;
                masked_g.push(triple_product(&p, &km));
            }
        }
        Ok(Solver {
            dims,
            h,
            nu,
            ke,
            ke32,
            active: vec![false; fixed.len()],
            inactive: (0..fixed.len()).collect(),
            inactive32: Vec::new(),
            inv_diag: vec![0.0; Soa::new(dims).len()],
            fixed,
            scale: vec![0.0; dims.num_elements()],
            scale32: Vec::new(),
            scale64: Vec::new(),
            lay: Soa::new(dims),
            lambda: 1.0,
            child_g,
            masked_index,
            masked_g,
            coarse: Vec::new(),
            direct: None,
            eigvecs: Vec::new(),
        })
    }

    /// Number of DOFs (3 per grid node).
    pub fn num_dofs(&self) -> usize {
        self.fixed.len()
    }

    /// Voxels per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims.n
    }

    /// Number of multigrid levels (fine level included).
    pub fn num_levels(&self) -> usize {
        1 + self.coarse.len()
    }

    /// Set the Young's modulus of every voxel (≥ 0; 0 = empty) and rebuild the multigrid
    /// hierarchy for it.
    pub fn set_moduli(&mut self, moduli: &[f64]) -> Result<(), FemError> {
        let threads = super::team::team_size();
        with_team(threads, |team| self.set_moduli_on(team, moduli))
    }

    fn set_moduli_on(&mut self, team: &Team, moduli: &[f64]) -> Result<(), FemError> {
        if moduli.len() != self.dims.num_elements() {
            return Err(FemError::BadInput {
                detail: format!(
                    "{} moduli for {} voxels",
                    moduli.len(),
                    self.dims.num_elements()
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
        // A modulus too small for f32 still counts as material (it is in the f64
        // operator): keep it at f32's smallest normal rather than 0.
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
        // Fine diagonal and active DOFs.
        let diag = self.fine_diagonal(team);
        self.active = diag
            .iter()
            .zip(&self.fixed)
            .map(|(d, fx)| !fx && *d > 0.0)
            .collect();
        self.inactive = (0..self.active.len())
            .filter(|&i| !self.active[i])
            .collect();
        self.inactive32 = self.inactive.iter().map(|&i| lay.from_dof(i)).collect();
        self.inv_diag = vec![0.0; lay.len()];
        for (dof, (d, a)) in diag.iter().zip(&self.active).enumerate() {
            if *a {
                self.inv_diag[lay.from_dof(dof)] = (1.0 / d) as f32;
            }
        }
        self.lambda = LAMBDA_SAFETY * self.estimate_lambda(team, 0);
        // Coarse levels: assembled in f64 (each from the previous one's f64 stencil),
        // stored in f32.
        self.coarse.clear();
        self.direct = None;
        let mut dims = self.dims.coarsen();
        let mut stencil = self.assemble_first_coarse(team, dims);
        loop {
            let fd = dims;
            if 3 * fd.num_nodes() <= COARSEST_MAX_DOFS || fd.factors() == [1, 1, 1] {
                self.direct = Some(factorise(fd, &stencil)?);
                self.push_coarse(team, fd, &stencil);
                break;
            }
            dims = fd.coarsen();
            let next = galerkin(team, fd, &stencil, dims);
            self.push_coarse(team, fd, &stencil);
            stencil = next;
        }
        let last = self.coarse.len();
        for l in 1..last {
            self.coarse[l - 1].lambda = LAMBDA_SAFETY * self.estimate_lambda(team, l);
        }
        Ok(())
    }

    fn push_coarse(&mut self, team: &Team, dims: Dims, stencil: &[f64]) {
        let nn = dims.num_nodes();
        let lay = Soa::new(dims);
        let mut inv_diag = vec![0.0; lay.len()];
        for dof in 0..3 * nn {
            let (node, d) = (dof / 3, dof % 3);
            let v = stencil[node * STENCIL_LEN + stencil_slot(0, 0, 0) * 9 + 4 * d];
            if v > 0.0 {
                inv_diag[lay.from_dof(dof)] = (1.0 / v) as f32;
            }
        }
        // Node-major f64 blocks to the f32 layout `[row][slot][entry][node]`.
        let sx = dims.nodes()[0];
        let row_len = kernel::stencil_row_len(&lay);
        let mut st32 = vec![0.0f32; row_len * (nn / sx)];
        team.chunks([&mut st32[..]], row_len, |row, [out]| {
            for i in 0..sx {
                let src = &stencil[(row * sx + i) * STENCIL_LEN..][..STENCIL_LEN];
                for (e, v) in src.iter().enumerate() {
                    out[e * lay.p + i] = *v as f32;
                }
            }
        });
        self.coarse.push(Coarse {
            halo: std::sync::Mutex::new(Haloed::new(&lay)),
            lay,
            stencil: st32,
            inv_diag,
            lambda: 1.0,
        });
    }

    /// `y = A x` with `A = M K M` (see the module comment), on the solver's layout
    /// (`self.lay`). `x` must be zero on inactive DOFs and padding.
    fn apply64(&self, team: &Team, x: &[f64], y: &mut [f64]) {
        let (ke, lay, scale) = (&*self.ke, &self.lay, &self.scale64[..]);
        self.apply_fine(team, x, y, |ek, x, ys| {
            kernel::element_slab_f64(ke, lay, scale, ek, x, ys)
        });
    }

    /// The same product in f32 (the preconditioner's fine level).
    fn apply32(&self, team: &Team, x: &[f32], y: &mut [f32]) {
        let (ke, lay, scale) = (&*self.ke32, &self.lay, &self.scale32[..]);
        self.apply_fine(team, x, y, |ek, x, ys| {
            kernel::element_slab_f32(ke, lay, scale, ek, x, ys)
        });
    }

    /// `y = M K M x` on the fine level with `slab` the element kernel of one z-slab.
    fn apply_fine<T: Scalar>(
        &self,
        team: &Team,
        x: &[T],
        y: &mut [T],
        slab: impl Fn(usize, &[T], &mut [T]) + Sync,
    ) {
        let (nz, plane) = (self.dims.n[2], self.lay.plane());
        apply_ebe(team, nz, plane, &self.inactive32, x, y, slab);
    }

    fn fine_diagonal(&self, team: &Team) -> Vec<f64> {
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

    /// The first coarse level, assembled from the voxels: `Pᵀ (M K M) P`.
    fn assemble_first_coarse(&self, team: &Team, cd: Dims) -> Vec<f64> {
        let f = self.dims.factors();
        let fnel = self.dims.n;
        let cn = cd.n;
        let [csx, csy, _] = cd.nodes();
        let mut st = vec![0.0; cd.num_nodes() * STENCIL_LEN];
        team.chunks([&mut st[..]], STENCIL_LEN * csx, |row, [sr]| {
            let cj = row % csy;
            let ck = row / csy;
            for ci in 0..csx {
                let out = &mut sr[ci * STENCIL_LEN..(ci + 1) * STENCIL_LEN];
                for dk in 0..2 {
                    if ck < dk || ck - dk >= cn[2] {
                        continue;
                    }
                    for dj in 0..2 {
                        if cj < dj || cj - dj >= cn[1] {
                            continue;
                        }
                        for di in 0..2 {
                            if ci < di || ci - di >= cn[0] {
                                continue;
                            }
                            let a = di + 2 * dj + 4 * dk;
                            let ce = [ci - di, cj - dj, ck - dk];
                            for c in 0..8 {
                                let off = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
                                if (0..3).any(|ax| off[ax] >= f[ax]) {
                                    continue;
                                }
                                let fe = [0, 1, 2].map(|ax| ce[ax] * f[ax] + off[ax]);
                                if (0..3).any(|ax| fe[ax] >= fnel[ax]) {
                                    continue;
                                }
                                let e = fe[0] + fnel[0] * (fe[1] + fnel[1] * fe[2]);
                                let s = self.scale[e];
                                if s == 0.0 {
                                    continue;
                                }
                                let g = match self.masked_index[e] {
                                    u32::MAX => &self.child_g[c],
                                    m => &self.masked_g[m as usize],
                                };
                                for b in 0..8 {
                                    let slot = stencil_slot(
                                        (b & 1) as isize - di as isize,
                                        ((b >> 1) & 1) as isize - dj as isize,
                                        ((b >> 2) & 1) as isize - dk as isize,
                                    );
                                    for d in 0..3 {
                                        for d2 in 0..3 {
                                            out[slot * 9 + 3 * d + d2] +=
                                                s * g[3 * a + d][3 * b + d2];
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        });
        st
    }

    /// Entries of level `l`'s f32 vectors.
    fn level_len(&self, l: usize) -> usize {
        self.level_lay(l).len()
    }

    fn level_lay(&self, l: usize) -> Soa {
        if l == 0 {
            self.lay
        } else {
            self.coarse[l - 1].lay
        }
    }

    fn apply_level(&self, team: &Team, l: usize, x: &[f32], y: &mut [f32]) {
        if l == 0 {
            self.apply32(team, x, y)
        } else {
            let c = &self.coarse[l - 1];
            // A poisoned lock only means another product panicked mid-fill; the fill
            // below rewrites every interior entry, so the buffer is still usable.
            let mut halo = c.halo.lock().unwrap_or_else(|e| e.into_inner());
            apply_stencil(team, &c.lay, &c.stencil, &mut halo, x, y)
        }
    }

    fn level_inv_diag(&self, l: usize) -> &[f32] {
        if l == 0 {
            &self.inv_diag
        } else {
            &self.coarse[l - 1].inv_diag
        }
    }

    fn level_lambda(&self, l: usize) -> f32 {
        if l == 0 {
            self.lambda
        } else {
            self.coarse[l - 1].lambda
        }
    }

    /// Largest eigenvalue of `D⁻¹A` on level `l` by power iteration from a fixed start.
    fn estimate_lambda(&mut self, team: &Team, l: usize) -> f32 {
        let n = self.level_len(l);
        let warm = self
            .eigvecs
            .get_mut(l)
            .map(std::mem::take)
            .filter(|v| v.len() == n);
        let (lambda, v) = self.power_iteration(team, l, warm);
        if self.eigvecs.len() <= l {
            self.eigvecs.resize(l + 1, Vec::new());
        }
        self.eigvecs[l] = v;
        lambda
    }

    fn power_iteration(&self, team: &Team, l: usize, warm: Option<Vec<f32>>) -> (f32, Vec<f32>) {
        let n = self.level_len(l);
        let inv = self.level_inv_diag(l);
        let iterations = if warm.is_some() {
            POWER_ITERATIONS_WARM
        } else {
            POWER_ITERATIONS
        };
        // A deterministic, non-smooth start vector (so it has components along the top
        // of the spectrum), zero on inactive DOFs.
        let fresh = || -> Vec<f32> {
            (0..n)
                .map(|i| {
                    if inv[i] > 0.0 {
                        1.0 + ((i.wrapping_mul(2654435761) >> 7) % 1000) as f32 / 1000.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let mut v: Vec<f32> = match warm {
            // Inactive DOFs may differ between modulus fields: keep the vector clean.
            Some(mut w) => {
                w.iter_mut().zip(inv).for_each(|(a, i)| {
                    if *i == 0.0 {
                        *a = 0.0
                    }
                });
                w
            }
            None => fresh(),
        };
        let mut w = vec![0.0f32; n];
        let mut lambda = 1.0;
        let mut nv = team.norm32(&v);
        if !(nv > 0.0 && nv.is_finite()) {
            v = fresh();
            nv = team.norm32(&v);
        }
        if nv == 0.0 {
            return (1.0, v);
        }
        let inv_nv = (1.0 / nv) as f32;
        team.chunks([&mut v[..]], par::CHUNK, |_, [vc]| {
            vc.iter_mut().for_each(|x| *x *= inv_nv)
        });
        for _ in 0..iterations {
            self.apply_level(team, l, &v, &mut w);
            team.chunks([&mut w[..]], par::CHUNK, |c, [wc]| {
                let o = c * par::CHUNK;
                for (i, a) in wc.iter_mut().enumerate() {
                    *a *= inv[o + i];
                }
            });
            let nw = team.norm32(&w);
            if !(nw > 0.0 && nw.is_finite()) {
                return (1.0, fresh());
            }
            lambda = nw as f32;
            let inv_nw = (1.0 / nw) as f32;
            let wr = &w[..];
            team.chunks([&mut v[..]], par::CHUNK, |c, [vc]| {
                let o = c * par::CHUNK;
                for (i, a) in vc.iter_mut().enumerate() {
                    *a = wr[o + i] * inv_nw;
                }
            });
        }
        (lambda, v)
    }

    /// Chebyshev smoothing of `A x = b` on level `l`; `x` is updated in place
    /// (`x_zero`: `x` is known to be zero, which saves a product). Each step is one
    /// product and one fused pass over the vectors.
    #[allow(clippy::too_many_arguments)]
    fn smooth(
        &self,
        team: &Team,
        l: usize,
        b: &[f32],
        x: &mut [f32],
        x_zero: bool,
        r: &mut [f32],
        d: &mut [f32],
        t: &mut [f32],
    ) {
        let inv = self.level_inv_diag(l);
        let hi = self.level_lambda(l) as f64;
        let lo = hi / CHEBYSHEV_RATIO;
        let theta = 0.5 * (hi + lo);
        let delta = 0.5 * (hi - lo);
        let sigma = theta / delta;
        let mut rho = 1.0 / sigma;
        let c0 = (1.0 / theta) as f32;
        if x_zero {
            // r = b, d = D⁻¹r/θ, x = d.
            chunks4(team, x, d, r, b, |xc, dc, rc, bc, o| {
                for i in 0..xc.len() {
                    rc[i] = bc[i];
                    dc[i] = bc[i] * inv[o + i] * c0;
                    xc[i] = dc[i];
                }
            });
        } else {
            self.apply_level(team, l, x, t);
            // r = b − A x, d = D⁻¹r/θ, x += d.
            let t = &*t;
            chunks4(team, x, d, r, b, |xc, dc, rc, bc, o| {
                for i in 0..xc.len() {
                    rc[i] = bc[i] - t[o + i];
                    dc[i] = rc[i] * inv[o + i] * c0;
                    xc[i] += dc[i];
                }
            });
        }
        for _ in 1..CHEBYSHEV_DEGREE {
            self.apply_level(team, l, d, t);
            let rho_new = 1.0 / (2.0 * sigma - rho);
            let c1 = (rho_new * rho) as f32;
            let c2 = (2.0 * rho_new / delta) as f32;
            // r −= A d, d = c1 d + c2 D⁻¹r, x += d.
            let t = &*t;
            chunks4(team, x, d, r, b, |xc, dc, rc, _, o| {
                for i in 0..xc.len() {
                    rc[i] -= t[o + i];
                    dc[i] = c1 * dc[i] + c2 * rc[i] * inv[o + i];
                    xc[i] += dc[i];
                }
            });
            rho = rho_new;
        }
    }

    /// One V-cycle from level `l`: `x ≈ A_l⁻¹ b`. `work[m]` holds level `m`'s vectors.
    fn vcycle(&self, team: &Team, l: usize, b: &[f32], x: &mut [f32], work: &mut [Work]) {
        if l == self.coarse.len() {
            let direct = self.direct.as_ref().expect("factorised in set_moduli");
            direct_solve(direct, &self.level_lay(l), b, x);
            return;
        }
        let fd = self.level_lay(l);
        let cd = self.level_lay(l + 1);
        {
            let w = &mut work[l];
            self.smooth(team, l, b, x, true, &mut w.r, &mut w.d, &mut w.t);
            self.apply_level(team, l, x, &mut w.t);
            let t = &w.t[..];
            team.chunks([&mut w.r[..]], par::CHUNK, |c, [rc]| {
                let o = c * par::CHUNK;
                for (i, ri) in rc.iter_mut().enumerate() {
                    *ri = b[o + i] - t[o + i];
                }
            });
        }
        let mut bc = std::mem::take(&mut work[l + 1].b);
        let mut xc = std::mem::take(&mut work[l + 1].x);
        restrict(team, &fd, &cd, &work[l].r, &mut bc);
        self.vcycle(team, l + 1, &bc, &mut xc, work);
        prolong_add(team, &fd, &cd, &xc, x, self.level_inv_diag(l));
        work[l + 1].b = bc;
        work[l + 1].x = xc;
        let w = &mut work[l];
        self.smooth(team, l, b, x, false, &mut w.r, &mut w.d, &mut w.t);
    }

    /// Solve `K u = f` by multigrid-preconditioned CG, starting from `u` (warm start).
    /// Components of `f` on fixed DOFs are ignored (reactions); `u` is zero there.
    /// Vectors are in DOF order; CG itself runs on the solver's layout (`self.lay`), into
    /// which `f` and `u` are copied on entry and `u` is copied back on return.
    pub fn solve(
        &self,
        f: &[f64],
        u: &mut [f64],
        opts: SolveOptions,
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
        if self.direct.is_none() {
            return Err(FemError::BadInput {
                detail: "set_moduli was not called".into(),
            });
        }
        if let Some(dof) = (0..n).find(|&i| !self.active[i] && !self.fixed[i] && f[i] != 0.0) {
            return Err(FemError::LoadOnEmpty { node: dof / 3 });
        }
        if f.iter().any(|v| !v.is_finite()) {
            return Err(FemError::BadInput {
                detail: "a force is not finite".into(),
            });
        }
        let lay = self.lay;
        let [sx, _, _] = self.dims.nodes();
        let n32 = lay.len();
        // DOF order to the layout (node rows), keeping only active DOFs (and finite
        // starting values).
        let to_layout = |v: &[f64]| -> Vec<f64> {
            let mut out = vec![0.0; n32];
            out.par_chunks_mut(3 * lay.p)
                .zip(v.par_chunks(3 * sx).zip(self.active.par_chunks(3 * sx)))
                .for_each(|(o, (vr, ar))| {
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
        };
        let b = to_layout(f);
        let mut us = to_layout(u);
        let threads = super::team::team_size();
        let result = with_team(threads, |team| self.cg(team, &b, &mut us, opts));
        u.par_chunks_mut(3 * sx)
            .zip(us.par_chunks(3 * lay.p))
            .for_each(|(o, vr)| {
                for i in 0..sx {
                    for d in 0..3 {
                        o[3 * i + d] = vr[d * lay.p + i];
                    }
                }
            });
        result
    }

    /// CG on the layout `self.lay` (`b` and `u` zero on inactive DOFs and padding).
    fn cg(
        &self,
        team: &Team,
        b: &[f64],
        u: &mut [f64],
        opts: SolveOptions,
    ) -> Result<SolveStats, FemError> {
        let n32 = self.lay.len();
        let bnorm = team.dot(b, b).sqrt();
        if bnorm == 0.0 {
            u.fill(0.0);
            return Ok(SolveStats {
                iterations: 0,
                relative_residual: 0.0,
            });
        }
        let mut work: Vec<Work> = (0..self.num_levels())
            .map(|l| Work::new(if l == 0 { 0 } else { self.level_len(l) }))
            .collect();
        work[0].r = vec![0.0; n32];
        work[0].d = vec![0.0; n32];
        work[0].t = vec![0.0; n32];
        let mut r = vec![0.0; n32];
        self.apply64(team, u, &mut r);
        team.chunks([&mut r[..]], par::CHUNK, |c, [rc]| {
            let o = c * par::CHUNK;
            for (i, ri) in rc.iter_mut().enumerate() {
                *ri = b[o + i] - *ri;
            }
        });
        let mut rel = team.dot(&r, &r).sqrt() / bnorm;
        if rel <= opts.tolerance {
            return Ok(SolveStats {
                iterations: 0,
                relative_residual: rel,
            });
        }
        // The preconditioner runs in f32 on a scaled copy of the residual: scaling by
        // 1/‖r‖ keeps f32 far from under- and overflow whatever the units, and the linear
        // V-cycle's output is scaled back.
        let mut r32 = vec![0.0f32; n32];
        let mut z32 = vec![0.0f32; n32];
        let mut z = vec![0.0; n32];
        // Returns rᵀz.
        let precondition = |r: &[f64],
                            rn: f64,
                            r32: &mut [f32],
                            z32: &mut [f32],
                            z: &mut [f64],
                            work: &mut [Work]|
         -> f64 {
            let down = 1.0 / rn;
            team.chunks([r32], par::CHUNK, |c, [a]| {
                let o = c * par::CHUNK;
                for (i, x) in a.iter_mut().enumerate() {
                    *x = (r[o + i] * down) as f32;
                }
            });
            self.vcycle(team, 0, r32, z32, work);
            let z32 = &*z32;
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
        };
        let rn = rel * bnorm;
        let mut rz = precondition(&r, rn, &mut r32, &mut z32, &mut z, &mut work);
        let mut p = z.clone();
        let mut q = vec![0.0; n32];
        for it in 1..=opts.max_iterations {
            self.apply64(team, &p, &mut q);
            let pq = team.dot(&p, &q);
            if !(pq > 0.0 && pq.is_finite() && rz > 0.0) {
                return Err(FemError::Singular {
                    detail: format!(
                        "conjugate gradients broke down at iteration {it} (pᵀKp = {pq:.3e})"
                    ),
                });
            }
            let alpha = rz / pq;
            // u += αp, r −= αq, and the sums rᵀr and rᵀz_old, in one ordered pass.
            let (pr, qr, zr) = (&p[..], &q[..], &z[..]);
            let parts = team.chunks([&mut u[..], &mut r[..]], par::CHUNK, |c, [uc, rc]| {
                let o = c * par::CHUNK;
                let (mut rr, mut rzo) = (0.0, 0.0);
                for i in 0..uc.len() {
                    uc[i] += alpha * pr[o + i];
                    rc[i] -= alpha * qr[o + i];
                    rr += rc[i] * rc[i];
                    rzo += rc[i] * zr[o + i];
                }
                (rr, rzo)
            });
            let (rr, r_zold) = parts
                .iter()
                .fold((0.0, 0.0), |(a, b), (c, d)| (a + c, b + d));
            rel = rr.sqrt() / bnorm;
            if !rel.is_finite() {
                return Err(FemError::Singular {
                    detail: "the residual is not finite".into(),
                });
            }
            if rel <= opts.tolerance {
                return Ok(SolveStats {
                    iterations: it,
                    relative_residual: rel,
                });
            }
            // Flexible (Polak–Ribière) β: the f32 preconditioner is linear only up to
            // rounding, and this form keeps CG's convergence under such a perturbation.
            let rz_new = precondition(&r, rr.sqrt(), &mut r32, &mut z32, &mut z, &mut work);
            let beta = (rz_new - r_zold) / rz;
            rz = rz_new;
            let zr = &z[..];
            team.chunks([&mut p[..]], par::CHUNK, |c, [pc]| {
                let o = c * par::CHUNK;
                for (i, v) in pc.iter_mut().enumerate() {
                    *v = zr[o + i] + beta * *v;
                }
            });
        }
        Err(FemError::NotConverged {
            iterations: opts.max_iterations,
            relative_residual: rel,
        })
    }

    /// Per voxel, `u_eᵀ K̂_e u_e` at unit Young's modulus (`K̂_e = h·K̂`): the strain
    /// energy of the voxel is half of this times its modulus.
    pub fn unit_element_energies(&self, u: &[f64]) -> Vec<f64> {
        let [nx, ny, _] = self.dims.n;
        let [sx, sy, _] = self.dims.nodes();
        let offs = node_offsets(sx, sy);
        let ke = &*self.ke;
        let h = self.h;
        (0..self.dims.num_elements())
            .into_par_iter()
            .map(|e| {
                let (i, j, k) = (e % nx, (e / nx) % ny, e / (nx * ny));
                let ue = gather(u, i + sx * (j + sy * k), &offs);
                let mut s = 0.0;
                for r in 0..DOFS {
                    s += ue[r] * dot24(&ke[r], &ue);
                }
                h * s
            })
            .collect()
    }

    /// Per voxel, the von Mises stress at its centre for the given moduli.
    pub fn element_von_mises(&self, u: &[f64], moduli: &[f64]) -> Vec<f64> {
        let [nx, ny, _] = self.dims.n;
        let [sx, sy, _] = self.dims.nodes();
        let offs = node_offsets(sx, sy);
        (0..self.dims.num_elements())
            .into_par_iter()
            .map(|e| {
                let (i, j, k) = (e % nx, (e / nx) % ny, e / (nx * ny));
                let ue = gather(u, i + sx * (j + sy * k), &offs);
                let eps = hex8::centre_strain(&ue, self.h);
                hex8::von_mises(&hex8::stress(&eps, moduli[e], self.nu))
            })
            .collect()
    }
}

/// Node index offsets of the eight local nodes from the element's first node.
fn node_offsets(sx: usize, sy: usize) -> [usize; 8] {
    let p = sx * sy;
    [0, 1, sx, sx + 1, p, p + 1, p + sx, p + sx + 1]
}

#[inline(always)]
fn gather(x: &[f64], base: usize, offs: &[usize; 8]) -> [f64; DOFS] {
    let mut ue = [0.0; DOFS];
    for b in 0..8 {
        let n = 3 * (base + offs[b]);
        ue[3 * b..3 * b + 3].copy_from_slice(&x[n..n + 3]);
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

/// Prolongation from the eight coarse-element DOFs to the eight DOFs of the fine voxel at
/// child position `c` (bit pattern like a local node) for per-axis factors `f`.
fn child_prolongation(c: usize, f: [usize; 3]) -> ElementMatrix {
    let off = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
    let mut p = [[0.0; DOFS]; DOFS];
    for b in 0..8 {
        let bl = [b & 1, (b >> 1) & 1, (b >> 2) & 1];
        for cb in 0..8 {
            let cl = [cb & 1, (cb >> 1) & 1, (cb >> 2) & 1];
            let mut w = 1.0;
            for ax in 0..3 {
                w *= if f[ax] == 1 {
                    if bl[ax] == cl[ax] {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    // Fine coordinate within the parent, in fine voxels: 0, 1 or 2.
                    let t = (off[ax] + bl[ax]) as f64 / 2.0;
                    if cl[ax] == 0 {
                        1.0 - t
                    } else {
                        t
                    }
                };
            }
            for d in 0..3 {
                p[3 * b + d][3 * cb + d] = w;
            }
        }
    }
    p
}

/// `Pᵀ K P` for 24×24 matrices.
fn triple_product(p: &ElementMatrix, k: &ElementMatrix) -> ElementMatrix {
    let mut kp = [[0.0; DOFS]; DOFS];
    for i in 0..DOFS {
        for j in 0..DOFS {
            kp[i][j] = (0..DOFS).map(|m| k[i][m] * p[m][j]).sum();
        }
    }
    let mut g = [[0.0; DOFS]; DOFS];
    for i in 0..DOFS {
        for j in 0..DOFS {
            g[i][j] = (0..DOFS).map(|m| p[m][i] * kp[m][j]).sum();
        }
    }
    g
}

/// `y = S x` for a 27-point block stencil `S` (in `kernel`'s layout) on a coarse grid:
/// `x` is first copied into a grid padded by one zero node on every side, so every node
/// takes the same path without bounds tests. The stencil entries towards nodes outside
/// the grid are exactly zero (the Galerkin products never write them), so the padded
/// terms add exact zeros. Coarse grids are thin (a 60×20×4 grid's first coarse level has
/// three node planes in z), so a separate bounds-tested path for boundary nodes took most
/// of the coarse levels' time.
fn apply_stencil(team: &Team, lay: &Soa, st: &[f32], xh: &mut Haloed, x: &[f32], y: &mut [f32]) {
    xh.fill(lay, x);
    let xh = &*xh;
    team.chunks([y], 3 * lay.p, |row, [yr]| {
        kernel::stencil_row(lay, st, xh, row, yr)
    });
}

/// Galerkin product `Pᵀ S P` of a fine stencil on `fd`, giving the stencil on `cd`.
fn galerkin(team: &Team, fd: Dims, fst: &[f64], cd: Dims) -> Vec<f64> {
    let f = fd.factors();
    let [fsx, fsy, fsz] = fd.nodes();
    let [csx, csy, _] = cd.nodes();
    let mut out = vec![0.0; cd.num_nodes() * STENCIL_LEN];
    team.chunks([&mut out[..]], STENCIL_LEN * csx, |row, [orow]| {
        let cj = row % csy;
        let ck = row / csy;
        for ci in 0..csx {
            let o = &mut orow[ci * STENCIL_LEN..(ci + 1) * STENCIL_LEN];
            let (xs, lx) = coarse_support(ci, f[0], fsx);
            let (ys, ly) = coarse_support(cj, f[1], fsy);
            let (zs, lz) = coarse_support(ck, f[2], fsz);
            for &(fk, wk) in &zs[..lz] {
                for &(fj, wj) in &ys[..ly] {
                    for &(fi, wi) in &xs[..lx] {
                        let wf = wi * wj * wk;
                        let fnode = fi + fsx * (fj + fsy * fk);
                        let s = &fst[fnode * STENCIL_LEN..(fnode + 1) * STENCIL_LEN];
                        for dk in -1isize..=1 {
                            let nk = fk as isize + dk;
                            if nk < 0 || nk >= fsz as isize {
                                continue;
                            }
                            let zc = fine_to_coarse(nk as usize, f[2]);
                            for dj in -1isize..=1 {
                                let nj = fj as isize + dj;
                                if nj < 0 || nj >= fsy as isize {
                                    continue;
                                }
                                let yc = fine_to_coarse(nj as usize, f[1]);
                                for di in -1isize..=1 {
                                    let ni = fi as isize + di;
                                    if ni < 0 || ni >= fsx as isize {
                                        continue;
                                    }
                                    let xc = fine_to_coarse(ni as usize, f[0]);
                                    let blk = &s[stencil_slot(di, dj, dk) * 9..][..9];
                                    for_each_coarse_corner(
                                        &xc,
                                        &yc,
                                        &zc,
                                        |cx, cy, cz, wx, wy, wz| {
                                            let w = wf * wx * wy * wz;
                                            let slot = stencil_slot(
                                                cx as isize - ci as isize,
                                                cy as isize - cj as isize,
                                                cz as isize - ck as isize,
                                            );
                                            let ob = &mut o[slot * 9..slot * 9 + 9];
                                            for m in 0..9 {
                                                ob[m] += w * blk[m];
                                            }
                                        },
                                    );
                                }
                            }
                        }
                    }
                }
            }
        }
    });
    out
}

/// `bc = Pᵀ rf` (both in the f32 layout; `bc`'s padding is left as it is, zero), one
/// fine row at a time so the inner loop runs along x. The transfer weights are products
/// of 1, ½ and 0, exact in f32, so precomputing them changes no rounding.
fn restrict(team: &Team, fl: &Soa, cl: &Soa, rf: &[f32], bc: &mut [f32]) {
    let f = fl.dims.factors();
    let [fsx, fsy, fsz] = fl.dims.nodes();
    let [csx, csy, _] = cl.dims.nodes();
    let (pf, pc) = (fl.p, cl.p);
    // Per coarse node along x: its (up to) three fine nodes and weights; a missing one
    // is fine node 0 with weight 0 (adds an exact zero).
    let xs: Vec<[(usize, f32); 3]> = (0..csx)
        .map(|ci| {
            let (s, len) = coarse_support(ci, f[0], fsx);
            let mut t = [(0, 0.0f32); 3];
            for (k, &(fi, w)) in s[..len].iter().enumerate() {
                t[k] = (fi, w as f32);
            }
            t
        })
        .collect();
    team.chunks([bc], 3 * pc, |row, [br]| {
        let cj = row % csy;
        let ck = row / csy;
        let (ys, ly) = coarse_support(cj, f[1], fsy);
        let (zs, lz) = coarse_support(ck, f[2], fsz);
        br[..3 * pc].fill(0.0);
        for &(fk, wk) in &zs[..lz] {
            for &(fj, wj) in &ys[..ly] {
                let w = (wj * wk) as f32;
                let fr = fl.row(fj, fk);
                for d in 0..3 {
                    let src = &rf[fr + d * pf..][..pf];
                    let out = &mut br[d * pc..d * pc + csx];
                    for (o, t) in out.iter_mut().zip(&xs) {
                        let v = t[0].1 * src[t[0].0] + t[1].1 * src[t[1].0] + t[2].1 * src[t[2].0];
                        *o += w * v;
                    }
                }
            }
        }
    });
}

/// `xf += P xc` on the DOFs where `mask` (an inverse diagonal) is non-zero (f32 layout),
/// one coarse row at a time so the inner loop runs along x (weights exact, as in
/// `restrict`).
fn prolong_add(team: &Team, fl: &Soa, cl: &Soa, xc: &[f32], xf: &mut [f32], mask: &[f32]) {
    let f = fl.dims.factors();
    let [fsx, fsy, _] = fl.dims.nodes();
    let (pf, pc) = (fl.p, cl.p);
    // Per fine node along x: two coarse nodes and weights (the second weight 0 where
    // there is one).
    let xw: Vec<[(usize, f32); 2]> = (0..fsx)
        .map(|fi| fine_to_coarse(fi, f[0]).map(|(c, w)| (c, w as f32)))
        .collect();
    team.chunks([xf], 3 * pf, |row, [xr]| {
        let fj = row % fsy;
        let fk = row / fsy;
        let yc = fine_to_coarse(fj, f[1]);
        let zc = fine_to_coarse(fk, f[2]);
        let mr = &mask[row * 3 * pf..][..3 * pf];
        let mut acc = vec![0.0f32; 3 * fsx];
        for &(cz, wz) in zc.iter().filter(|p| p.1 != 0.0) {
            for &(cy, wy) in yc.iter().filter(|p| p.1 != 0.0) {
                let w = (wy * wz) as f32;
                let crow = cl.row(cy, cz);
                for d in 0..3 {
                    let src = &xc[crow + d * pc..][..pc];
                    let a = &mut acc[d * fsx..(d + 1) * fsx];
                    for (ai, &[(c0, w0), (c1, w1)]) in a.iter_mut().zip(&xw) {
                        *ai += w * (w0 * src[c0] + w1 * src[c1]);
                    }
                }
            }
        }
        for d in 0..3 {
            let (xd, md, ad) = (
                &mut xr[d * pf..d * pf + fsx],
                &mr[d * pf..d * pf + fsx],
                &acc[d * fsx..(d + 1) * fsx],
            );
            for ((x, m), a) in xd.iter_mut().zip(md).zip(ad) {
                if *m != 0.0 {
                    *x += a;
                }
            }
        }
    });
}

/// Dense Cholesky of the stencil operator on `d`. DOFs with a zero diagonal (no stiffness,
/// or constrained) become identity rows.
fn factorise(d: Dims, st: &[f64]) -> Result<Direct, FemError> {
    let [sx, sy, sz] = d.nodes();
    let n = 3 * d.num_nodes();
    let mut a = vec![0.0; n * n];
    for k in 0..sz {
        for j in 0..sy {
            for i in 0..sx {
                let node = i + sx * (j + sy * k);
                for dk in -1isize..=1 {
                    for dj in -1isize..=1 {
                        for di in -1isize..=1 {
                            let (ii, jj, kk) = (i as isize + di, j as isize + dj, k as isize + dk);
                            if ii < 0
                                || jj < 0
                                || kk < 0
                                || ii >= sx as isize
                                || jj >= sy as isize
                                || kk >= sz as isize
                            {
                                continue;
                            }
                            let nb = ii as usize + sx * (jj as usize + sy * kk as usize);
                            let blk = &st[node * STENCIL_LEN + stencil_slot(di, dj, dk) * 9..][..9];
                            for r in 0..3 {
                                for c in 0..3 {
                                    a[(3 * node + r) * n + 3 * nb + c] = blk[3 * r + c];
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    // Symmetrise (the Galerkin products are symmetric up to rounding).
    for r in 0..n {
        for c in 0..r {
            let m = 0.5 * (a[r * n + c] + a[c * n + r]);
            a[r * n + c] = m;
            a[c * n + r] = m;
        }
    }
    for r in 0..n {
        if a[r * n + r] <= 0.0 {
            for c in 0..n {
                a[r * n + c] = 0.0;
                a[c * n + r] = 0.0;
            }
            a[r * n + r] = 1.0;
        }
    }
    let diag: Vec<f64> = (0..n).map(|r| a[r * n + r]).collect();
    for j in 0..n {
        let rj = &a[j * n..j * n + j];
        let s = a[j * n + j] - dot8(rj, rj);
        // Also catches NaN: only a clearly positive pivot passes.
        if s.is_nan() || s <= SINGULAR_PIVOT * diag[j] {
            return Err(FemError::Singular {
                detail: format!(
                    "the coarsest multigrid level has a vanishing pivot at node {} \
                     (the structure can move as a mechanism)",
                    j / 3
                ),
            });
        }
        let ljj = s.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let s = a[i * n + j] - dot8(&a[i * n..i * n + j], &a[j * n..j * n + j]);
            a[i * n + j] = s / ljj;
        }
    }
    // Lᵀ in the upper triangle (no longer needed), so the back substitution reads rows.
    for i in 0..n {
        for m in i + 1..n {
            a[i * n + m] = a[m * n + i];
        }
    }
    Ok(Direct { n, l: a })
}

/// `Σ aᵢbᵢ` in eight interleaved partial sums (lane `i mod 8`), combined pairwise: a
/// fixed order the compiler can vectorise (the dense factorisation of the coarsest level
/// was one long chain of dependent multiply-adds: ≈ 2 ms of a 60×20×4 design iteration).
/// The same operations run in every build (Rust never contracts `x·y + z` into a fused
/// multiply-add), so the AVX-512 copy gives the same bits as the portable one.
fn dot8(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F (checked on the line above).
        #[allow(unsafe_code)]
        return unsafe { dot8_avx512(a, b) };
    }
    dot8_lanes(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn dot8_avx512(a: &[f64], b: &[f64]) -> f64 {
    dot8_lanes(a, b)
}

#[inline(always)]
fn dot8_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut l = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for m in 0..8 {
            l[m] += x[m] * y[m];
        }
    }
    for (m, (x, y)) in ra.iter().zip(rb).enumerate() {
        l[m] += x * y;
    }
    ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]))
}

/// Solve with the coarsest level's factor; `b` and `x32` in that level's f32 layout.
fn direct_solve(dc: &Direct, lay: &Soa, b: &[f32], x32: &mut [f32]) {
    let n = dc.n;
    let l = &dc.l;
    let mut x = vec![0.0f64; n];
    for i in 0..n {
        let s = b[lay.from_dof(i)] as f64 - dot8(&l[i * n..i * n + i], &x[..i]);
        x[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let s = x[i] - dot8(&l[i * n + i + 1..(i + 1) * n], &x[i + 1..]);
        x[i] = s / l[i * n + i];
    }
    for (i, v) in x.iter().enumerate() {
        x32[lay.from_dof(i)] = *v as f32;
    }
}

/// `y = A x` element by element, on the `nz` z-slabs of voxels via `slab(ek, x, ys)`
/// (which adds slab `ek`'s contributions to `ys`, node planes `ek` and `ek + 1` of
/// `plane` entries each), then zero on the inactive DOFs. All even slabs run in parallel,
/// then all odd ones: no races, and every node receives its contributions in the same
/// order for any thread count.
fn apply_ebe<T: Scalar>(
    team: &Team,
    nz: usize,
    plane: usize,
    inactive: &[usize],
    x: &[T],
    y: &mut [T],
    slab: impl Fn(usize, &[T], &mut [T]) + Sync,
) {
    // Even slabs (each first zeroes its two planes; together they cover `y`), then odd.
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
    for &i in inactive {
        y[i] = T::ZERO;
    }
}

/// Run `f(x, d, r, b, offset)` on matching fixed-size chunks of four vectors, spread over
/// the team.
fn chunks4<T: Scalar>(
    team: &Team,
    x: &mut [T],
    d: &mut [T],
    r: &mut [T],
    b: &[T],
    f: impl Fn(&mut [T], &mut [T], &mut [T], &[T], usize) + Sync,
) {
    team.chunks([x, d, r], par::CHUNK, |c, [xc, dc, rc]| {
        let o = c * par::CHUNK;
        f(xc, dc, rc, &b[o..o + xc.len()], o)
    });
}
