//! The graded lattice (paper §3.2–3.4): the grading map from optimizer densities to a
//! volume fraction and strut diameter per voxel, the central and connecting cells placed
//! on the voxel grid, G1 joints shared by vertex identity, stubs, and trimming at the
//! domain box — everything between the optimizer's densities and the one mesh the
//! verifier checks. With cells of several voxels (`cells`) these stages run on the cell
//! grid.

pub mod assemble;
pub mod cells;
pub mod cellset;
pub mod grade;
pub mod sites;
pub mod skeleton;
pub mod trim;
pub mod voidcut;
