//! Analysis: the finite-element check of a finished lattice. The mesh is voxelized at
//! `analyze.resolution` (`voxelize`), and linear elasticity is solved on that voxel model
//! with the optimizer's solver (`crate::fem`).

pub mod voxelize;
