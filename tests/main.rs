//! The one integration-test binary. Each module tests one stage or command through the
//! public library API or the `fglc` binary.

mod analyze;
mod bodies;
mod bodies_planar;
mod cell;
mod cell_crease;
mod cli;
mod common;
mod fem;
mod frontend;
mod lattice;
mod lattice_cells;
mod offset;
mod optimize;
mod parts;
mod parts_cell_size;
mod parts_cells;
mod top3d;
mod verify;
mod written;
