//! Linear elasticity on a voxel grid: the 8-node hexahedron for a cube voxel (`hex8`),
//! a matrix-free operator for the stiffness `K(E)` with one modulus per voxel and a
//! multigrid-preconditioned conjugate-gradient solver (`solver`), a kinematic stability
//! check that turns mechanisms into errors before any solve (`stability`), and strain /
//! von Mises utilities for post-processing.
//!
//! This module knows nothing of topology optimisation: it takes moduli per voxel, fixed
//! DOFs and nodal forces, and returns displacements. The optimizer and `analyze` both use
//! it. Numbering follows the IR (`crate::ir`): node `(i, j, k)` is `i + (nx+1)(j + (ny+1)k)`
//! and its DOFs are `3·node + {0, 1, 2}` for x, y, z.
//!
//! Every reduction is ordered (`par`), so results are bit-identical for any thread count.

pub mod grid;
pub mod hex8;
pub mod kernel;
pub mod par;
pub mod solver;
pub mod stability;

pub use solver::{FemError, SolveOptions, SolveStats, Solver};
pub use stability::{check_supported, Unsupported};
