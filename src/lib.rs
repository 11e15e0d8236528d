//! fglc: compiler and verifier for functionally graded lattice (FGL) parts.
//!
//! The pipeline and the module that owns each stage are described in ARCHITECTURE.md.
pub mod analyze;
pub mod body;
pub mod cell;
pub mod cli;
pub mod diag;
pub mod driver;
pub mod emit;
pub mod fem;
pub(crate) mod geom;
pub mod ir;
pub mod lattice;
pub mod lower;
pub mod mesh;
pub mod optimize;
pub mod pipeline;
pub mod progress;
pub mod rigid;
pub mod syntax;
pub mod union_find;
pub mod verify;
