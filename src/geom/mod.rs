//! Exact-topology cutting of indexed triangle meshes: the one implementation of "split a
//! mesh where a surface crosses it, and close the opening" that the lattice's box trim
//! (`lattice::trim`) and void cut (`lattice::voidcut`) both use.
//!
//! Two layers, kept apart on purpose:
//! - [`split`] splits triangles along the zero set of a [`split::CutSurface`] (a signed
//!   offset per point and a way to put a point exactly on the surface). It is generic over
//!   the surface: an axis-aligned plane today ([`split::AxisPlane`]); other surfaces (body
//!   meshes, cylinders) plug in through the same trait.
//! - [`cap`] closes the opening a planar cut leaves: the unmatched edges lying in the
//!   plane, and a constrained Delaunay triangulation (spade) of the region they bound,
//!   inside decided by parity. Caps are planar by nature; a curved surface needs its own
//!   closing.
//!
//! Invariants every caller relies on:
//! - **Snapping before splitting.** A vertex within the snap distance of the surface, but
//!   not on it, is moved exactly onto it; a vertex already on it is not touched. So every
//!   cut point lies at least the snap distance from both ends of its edge: no slivers.
//! - **On is neither side.** A vertex on the surface has offset exactly 0 and belongs to
//!   both closed sides; a triangle is split only when it has vertices strictly on both
//!   sides, so a surface through a vertex or along a ring of vertices cuts along existing
//!   edges and creates nothing.
//! - **One cut point per edge.** The cut point of a mesh edge is made once, interpolated
//!   from the edge's lower vertex id, and shared by both triangles of the edge: the result
//!   stays indexed and welded, with no search by position.
//! - **Deterministic.** Output depends only on the input's order (no hash-map iteration
//!   reaches it; caps are listed in spade's face order over sorted vertex ids).

pub mod cap;
pub mod split;
