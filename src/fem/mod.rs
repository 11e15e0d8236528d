//! Linear elasticity on a voxel grid: the 8-node hexahedron for a cube voxel (`hex8`),
//! a matrix-free operator for the stiffness `K(E)` with one modulus per voxel (`kernel`:
//! the element-by-element product in f64 and f32 and the coarse stencil product, on a
//! structure-of-arrays layout, AVX-512 with bit-identical AVX2 and portable builds), a
//! conjugate-gradient solver preconditioned by an f32 geometric-multigrid V-cycle
//! (`solver`) whose steps run on a team of spinning threads (`team`), a kinematic
//! stability check that turns mechanisms into errors before any solve (`stability`), and
//! strain / von Mises utilities for post-processing.
//!
//! This module knows nothing of topology optimisation: it takes moduli per voxel, fixed
//! DOFs and nodal forces, and returns displacements. The optimizer and `analyze` both use
//! it. Numbering follows the IR (`crate::ir`): node `(i, j, k)` is `i + (nx+1)(j + (ny+1)k)`
//! and its DOFs are `3·node + {0, 1, 2}` for x, y, z.
//!
//! Every reduction is over fixed chunks in a fixed order (`par`, `team`), so results are
//! bit-identical for any thread count. Which kernel build runs (AVX-512, AVX2+FMA or
//! portable) depends only on the CPU, and all perform the same fused multiply-adds in the
//! same order, so they agree bit for bit too.
//!
//! Measured figures: ARCHITECTURE.md (`src/fem/` paragraph) and `benches/optimize.rs`.

mod cg;
mod dense;
pub mod grid;
pub mod hex8;
pub mod kernel;
mod multigrid;
mod operator;
pub mod par;
pub mod solver;
pub mod stability;
pub mod team;

pub use solver::{FemError, SolveOptions, SolveStats, Solver};
pub use stability::{check_supported, face_components, Components, Unsupported};
