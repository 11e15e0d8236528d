//! The part's own design space: bodies and region shapes as closed triangle meshes, the
//! exact inside test, the check that a mesh can be a body, and the lattice cut by the
//! body's surface and joined to its solid material.
//!
//! - `shapes`: exact shapes (box, cylinder, rounded block, mesh) and their meshes within a
//!   tolerance, on the chosen side of the exact surface; analytic offsets.
//! - `offset`: the offset of a closed mesh by a signed distance, meshed within a tolerance
//!   on a chosen side (a skin or a grown void on a mesh body or region).
//! - `winding`: exact winding-number inside test (voxel centres, region membership).
//! - `check`: a body's validity, decided by the verifier, as a diagnostic naming the file.
//! - `boolean`: mesh Booleans (boolmesh) with canonical output order.
//! - `cut`: the lattice of a body — cells classified against the surfaces, the boundary
//!   band cut and joined by Booleans, the rest untouched.
//! - `islands`: the cut's closed mesh cleaned of loose fragments, tiny sealed pockets and
//!   slivers pinned to the part at a vertex (shells by edge, groups by vertex).
//! - `piece`: a cell split into its tubes and its node, each closed by caps on its rings,
//!   so that only the pieces a surface meets go through the Booleans.
//! - `planar`: a band piece near which the cut space is the intersection of a few
//!   half-spaces (a flat face, a convex edge, a faceted convex wall), clipped by their planes
//!   and capped flat (on axis planes the box trim's operation) instead of the Booleans.
//! - `parts`: the shipped example parts (bracket, pad, skinned block), made by this code.
//! - `surface`: a closed surface with its proximity index (box and triangle queries, whole
//!   parts within a box) and its exact inside test.
//! - `skeleton`: the lattice's skeleton cut to the struts the part has.
//! - `scene`: a body with voids, solids and a skin → the cut space and the solid material.

pub mod boolean;
pub mod check;
pub mod cut;
pub mod islands;
pub mod nudge;
pub mod offset;
pub mod parts;
pub mod piece;
pub mod planar;
pub mod scene;
pub mod shapes;
pub mod skeleton;
pub mod surface;
pub mod winding;
