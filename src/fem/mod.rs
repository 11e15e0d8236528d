//! Linear elasticity on a voxel grid: moduli per voxel, fixed DOFs and nodal forces in,
//! displacements out (and the per-voxel energies and stresses computed from them).
//!
//! What is where:
//! * `hex8` — the 8-node hexahedron of a cube voxel: exact unit stiffness, centre strain,
//!   stress, von Mises.
//! * `hex8i` — the incompatible-modes hexahedron (Wilson–Taylor, C3D8I) condensed to the
//!   same 24×24 form: the analysis element (bends without locking).
//! * `grid` — the numbering of a level (`crate::ir::Dims`) and its coarsening, the 1D
//!   trilinear transfer weights, and `Soa`, the solver's vector layout (by node row, x/y/z
//!   components in separate runs, padded to whole blocks of lanes).
//! * `kernel` — the products on that layout: the element-by-element product over one
//!   z-slab (f64 and f32) and the coarse levels' 27-point stencil product (f32), in
//!   AVX-512, AVX2+FMA and portable builds of the same lane loops.
//! * `operator` — the fine-level operator `M K(E) M` (never assembled).
//! * `multigrid` — the preconditioner: one f32 V-cycle over Galerkin coarse levels
//!   (`galerkin`, `level`, `transfer`, `smoother`), the coarsest solved by `dense`.
//! * `cg` — preconditioned conjugate gradients in f64; knows nothing of grids.
//! * `solver` — [`Solver`], the API that ties them together.
//! * `team` — the threads every solver step runs on; `par` — ordered reductions for
//!   callers outside the solver.
//! * `stability` — face-connected components and whether supports hold them (with
//!   `crate::rigid`), so mechanisms are errors before any solve.
//!
//! Why this design: the optimizer solves one system per design iteration on grids of
//! 10⁴–10⁶ voxels with a stiffness contrast of 1e9, so the solve must be matrix-free
//! (memory), multigrid-preconditioned (iterations independent of the grid size) and
//! Galerkin on the coarse levels (faithful at that contrast); mixed precision (an f32
//! V-cycle inside f64 CG) halves the traffic of the part that dominates the time without
//! costing accuracy.
//!
//! Invariants:
//! * This module knows nothing of topology optimisation: no densities, no SIMP, no voxel
//!   kinds — the optimizer and `analyze` both use it. Numbering follows the IR: node
//!   `(i, j, k)` is `i + (nx+1)(j + (ny+1)k)` and its DOFs are `3·node + {0, 1, 2}`.
//! * Results are bit-identical for any thread count: every reduction is over fixed
//!   chunks in a fixed order (`par`, `team`), and work is cut the same way whatever the
//!   team. Which kernel build runs depends only on the CPU, and all perform the same
//!   fused multiply-adds in the same order, so they agree bit for bit too.
//! * The thread count is always the caller's, passed down explicitly; nothing here reads
//!   the ambient thread pool's size or the environment.

mod cg;
mod dense;
pub mod grid;
pub mod hex8;
pub mod hex8i;
pub mod kernel;
mod multigrid;
mod operator;
pub mod par;
pub mod solver;
pub mod stability;
pub mod team;

pub use solver::{Element, FemError, SolveOptions, SolveStats, Solver};
pub use stability::{check_supported, face_components, Components, Unsupported};
