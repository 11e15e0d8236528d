//! The verifier's checks, one per file. Each is a struct holding the offending data it
//! found, computed from the welded mesh (and the shared edge table); its doc comment states
//! the invariant it checks.

pub mod boundary_edges;
pub mod build_volume;
pub mod components;
pub mod crease;
pub mod degenerate;
pub mod duplicates;
pub mod min_pore;
pub mod nonmanifold_edges;
pub mod nonmanifold_vertices;
pub mod orientation;
pub mod outward;
pub mod overhang;
pub mod self_intersection;
pub mod shells;
pub mod strut_diameter;
