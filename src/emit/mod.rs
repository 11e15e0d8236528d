//! Emitters: turn finished results into the bytes of output files (report JSON, preview
//! PNG, 3MF beam-lattice skeleton, density VTI). Mesh formats live in `mesh::io`. Nothing
//! here touches the file system; the driver writes what these produce.

pub mod beam3mf;
pub mod preview;
pub mod report;
pub mod vti;
