//! Trimming a closed mesh to an axis-aligned box (`trim = boundary`, paper Fig. 8(e)).
//!
//! The input is a closed, consistently oriented, outward mesh (the assembled lattice). It is
//! clipped by the six planes of the domain box one after another; after each plane the
//! opening the cut leaves is closed by the planar region it bounds, triangulated by spade's
//! constrained Delaunay triangulation with the cut edges as constraints and "inside"
//! decided by parity (crossing a constraint flips inside/outside, starting from the
//! unbounded face). Each later plane clips the earlier caps too, so box edges and corners
//! need no special case.
//!
//! Robustness, in the order the cases arise:
//! - Vertices within [`SNAP_REL`]·(box size) of a plane are moved ONTO it. That rules out
//!   slivers: every cut point is then at least that far from both ends of its edge.
//! - Vertices exactly on a plane are neither in nor out; a triangle is split only when it
//!   has vertices strictly on both sides, so a plane through a node or through a ring of
//!   vertices cuts along existing edges and creates nothing new.
//! - A triangle lying in the plane is kept when its normal points out of the box (it is
//!   then part of the trimmed part's flat face) and dropped otherwise (the solid it bounds
//!   is outside). The sign is decided by an exact `orient2d`.
//! - A plane that grazes a strut (touches it along a line or at a point from inside) leaves
//!   no cut edge at all and the triangles stay as they are.
//! - Every cut point is created once per mesh edge (keyed by the edge's vertex pair) and
//!   shared by both triangles of that edge, so the result stays indexed and welded.
//! - After capping, the edges on the plane are checked to be closed again; cut loops that
//!   cross (only possible if the input self-intersects there) are reported, not patched.

use crate::diag::Diagnostic;
use crate::geom::cap::{triangulate_region, unmatched_edges, CapError};
use crate::geom::split::{AxisPlane, Placement, Side, SplitError, Splitter};
use crate::mesh::Mesh;

/// Vertices closer than this fraction of the box's largest edge to a cutting plane are
/// moved onto the plane. 1e-7 of a 20 mm part is 2 nm: five orders of magnitude below the
/// default chord tolerance (1 % of a voxel) and any printer's resolution, and nine above
/// the rounding of f64 coordinates, so no cut point lands a rounding error away from an
/// existing vertex (no sliver triangles).
pub const SNAP_REL: f64 = 1e-7;

/// An axis-aligned box `[min, max]`, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    pub fn largest_edge(&self) -> f64 {
        (0..3)
            .map(|k| self.max[k] - self.min[k])
            .fold(0.0, f64::max)
    }
}

/// One cutting plane: keep `x[axis] ≤ value` (`keep_below`) or `x[axis] ≥ value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub axis: usize,
    pub value: f64,
    pub keep_below: bool,
}

/// The six faces of `bbox` as cut planes, keeping the inside, in the order the trim cuts
/// them (x min, x max, y min, …).
pub fn box_planes(bbox: &Aabb) -> [Plane; 6] {
    std::array::from_fn(|i| {
        let (axis, keep_below) = (i / 2, i % 2 == 1);
        Plane {
            axis,
            value: if keep_below {
                bbox.max[axis]
            } else {
                bbox.min[axis]
            },
            keep_below,
        }
    })
}

impl Plane {
    /// +1 when the kept side is `x ≤ value` (the outward normal of the box face is +axis),
    /// −1 otherwise. Signed distances `sign·(x − value)` are ≤ 0 on the kept side.
    fn sign(&self) -> f64 {
        if self.keep_below {
            1.0
        } else {
            -1.0
        }
    }
    /// The side of the plane the clip keeps.
    fn kept_side(&self) -> Side {
        if self.keep_below {
            Side::Below
        } else {
            Side::Above
        }
    }
    fn surface(&self) -> AxisPlane {
        AxisPlane {
            axis: self.axis,
            value: self.value,
        }
    }
    fn describe(&self) -> String {
        format!("{} = {}", ["x", "y", "z"][self.axis], self.value)
    }
}

/// Why a trim failed. Both mean the input was not a clean closed surface near the plane.
#[derive(Clone, Debug, PartialEq)]
pub enum TrimError {
    /// Two cut loops cross on the plane (the input self-intersects there).
    CrossingLoops { plane: Plane, at: [f64; 3] },
    /// After capping, edges on the plane are still open or non-manifold.
    OpenCut {
        plane: Plane,
        edges: usize,
        at: [f64; 3],
    },
    /// spade refused a point (NaN or out of its range).
    BadPoint { plane: Plane, why: String },
}

impl TrimError {
    pub fn to_diagnostic(&self) -> Diagnostic {
        match self {
            TrimError::CrossingLoops { plane, at } => Diagnostic::error(
                "fgl::lattice::trim_crossing",
                format!(
                    "trimming at {}: cut loops cross near ({:.6}, {:.6}, {:.6})",
                    plane.describe(),
                    at[0],
                    at[1],
                    at[2]
                ),
            )
            .with_help("the lattice surface intersects itself at the box face; this is a bug, please report the spec"),
            TrimError::OpenCut { plane, edges, at } => Diagnostic::error(
                "fgl::lattice::trim_open",
                format!(
                    "trimming at {}: {edges} cut edges stay open, first near ({:.6}, {:.6}, {:.6})",
                    plane.describe(),
                    at[0],
                    at[1],
                    at[2]
                ),
            )
            .with_help("the surface being trimmed is not closed there; this is a bug, please report the spec"),
            TrimError::BadPoint { plane, why } => Diagnostic::error(
                "fgl::lattice::trim_point",
                format!("trimming at {}: {why}", plane.describe()),
            )
            .with_help("a coordinate is not finite; this is a bug, please report the spec"),
        }
    }
}

/// What one trim did, for statistics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TrimStats {
    /// Triangles split by a plane.
    pub split_triangles: usize,
    /// Cut edges closed by caps, summed over the planes.
    pub cut_edges: usize,
    /// Cap triangles added.
    pub cap_triangles: usize,
}

/// Trim a closed, outward mesh to `bbox`: keep the part inside, close every cut flat.
/// The result is closed and outward whenever the input is (and empty if nothing is inside).
///
/// Only the triangles near the box faces take part: a triangle whose three vertices lie
/// inside every plane by more than the snap distance is never split, dropped or snapped,
/// so it is set aside and put back at its place afterwards. The six planes then sweep the
/// band of boundary triangles only (on a 20³ block, most of the lattice is interior), and
/// the result is the same, triangle for triangle, as sweeping the whole mesh.
pub fn trim_to_box(mesh: Mesh, bbox: &Aabb) -> Result<(Mesh, TrimStats), TrimError> {
    let snap = SNAP_REL * bbox.largest_edge().max(f64::MIN_POSITIVE);
    let Mesh {
        positions,
        triangles: mut all,
    } = mesh;
    // Exactly the test `clip_and_cap` makes (d = sign·(x − c), inside when d < −snap).
    let interior =
        |p: [f64; 3]| (0..3).all(|k| -(p[k] - bbox.min[k]) < -snap && (p[k] - bbox.max[k]) < -snap);
    let inner_vertex: Vec<bool> = positions.iter().map(|&p| interior(p)).collect();
    let is_interior = |t: &[u32; 3]| t.iter().all(|&v| inner_vertex[v as usize]);
    let mut origin: Vec<u32> = Vec::new();
    let mut band: Vec<[u32; 3]> = Vec::new();
    for (i, t) in all.iter().enumerate() {
        if !is_interior(t) {
            origin.push(i as u32);
            band.push(*t);
        }
    }
    let mut work = Mesh {
        positions,
        triangles: band,
    };
    let mut stats = TrimStats::default();
    for plane in box_planes(bbox) {
        clip_and_cap_tracked(&mut work, &plane, snap, &mut stats, Some(&mut origin))?;
    }
    // The band's surviving original triangles form a prefix in their original order
    // (every sweep compacts in order and appends new pieces and caps after); merge them
    // back among the interior ones in place, then append the pieces and caps.
    let survivors = origin.iter().take_while(|&&o| o != u32::MAX).count();
    let mut w = 0usize;
    let mut j = 0usize;
    for i in 0..all.len() {
        let t = all[i];
        if is_interior(&t) {
            all[w] = t;
            w += 1;
        } else if j < survivors && origin[j] as usize == i {
            all[w] = work.triangles[j];
            w += 1;
            j += 1;
        }
    }
    drop(inner_vertex);
    all.truncate(w);
    all.extend_from_slice(&work.triangles[survivors..]);
    work.triangles = all;
    Ok((compact(work), stats))
}

/// Clip by one plane and cap the cut. Public so that tests and callers can cut by a single
/// plane (e.g. a half-space).
pub fn clip_and_cap(
    mesh: &mut Mesh,
    plane: &Plane,
    snap: f64,
    stats: &mut TrimStats,
) -> Result<(), TrimError> {
    clip_and_cap_tracked(mesh, plane, snap, stats, None)
}

/// `clip_and_cap`, keeping `origin` (one entry per triangle) in step: kept triangles keep
/// theirs, new pieces and caps get `u32::MAX`.
fn clip_and_cap_tracked(
    mesh: &mut Mesh,
    plane: &Plane,
    snap: f64,
    stats: &mut TrimStats,
    mut origin: Option<&mut Vec<u32>>,
) -> Result<(), TrimError> {
    let Some(offsets) = clip(mesh, plane, snap, stats, origin.as_deref_mut())? else {
        return Ok(());
    };
    let capped = cap(mesh, plane, &offsets, stats)?;
    if let Some(o) = origin {
        o.resize(mesh.triangles.len(), u32::MAX);
    }
    if !capped {
        return Ok(());
    }
    // The cut must be closed now; anything else means crossing or touching loops that the
    // parity rule could not resolve.
    let still_open = unmatched_edges(&mesh.triangles, |v| offsets[v as usize] == 0.0);
    if let Some(&(a, _, _)) = still_open.first() {
        return Err(TrimError::OpenCut {
            plane: *plane,
            edges: still_open.len(),
            at: mesh.positions[a as usize],
        });
    }
    Ok(())
}

/// Snap, then clip the triangles by `plane`: kept ones are compacted in place (no second
/// copy of a large mesh), the pieces of split ones (few) appended after them. Returns the
/// offsets (0 on the plane), or `None` when nothing reaches the plane or beyond it.
fn clip(
    mesh: &mut Mesh,
    plane: &Plane,
    snap: f64,
    stats: &mut TrimStats,
    mut origin: Option<&mut Vec<u32>>,
) -> Result<Option<Vec<f64>>, TrimError> {
    let keep = plane.kept_side();
    let bad = |mesh: &Mesh, e: SplitError| TrimError::BadPoint {
        plane: *plane,
        why: match e {
            SplitError::NotFinite { vertex } => {
                let p = mesh.positions[vertex];
                format!("vertex ({}, {}, {}) is not finite", p[0], p[1], p[2])
            }
            other => format!("the cut could not be made: {other:?}"),
        },
    };
    let mut tris = std::mem::take(&mut mesh.triangles);
    let mut sp = match Splitter::new(plane.surface(), &mut mesh.positions, snap, None) {
        Ok(sp) => sp,
        Err(e) => {
            mesh.triangles = tris;
            return Err(bad(mesh, e));
        }
    };
    if !sp.reaches(keep.opposite()) {
        mesh.triangles = tris;
        return Ok(None);
    }
    let mut kept = 0usize;
    let mut pieces: Vec<[u32; 3]> = Vec::new();
    let mut failed = None;
    for i in 0..tris.len() {
        let t = tris[i];
        let keep_it = match sp.placement(t) {
            Placement::On(side) => side == keep,
            // In the plane: keep it when it faces out of the box.
            Placement::InSurface => {
                coplanar_orientation(sp.positions(), t, plane.axis) * plane.sign() > 0.0
            }
            Placement::Straddles => {
                stats.split_triangles += 1;
                if let Err(e) = sp.piece(t, keep, &mut pieces) {
                    failed = Some(e);
                    break;
                }
                false
            }
        };
        if keep_it {
            tris[kept] = t;
            if let Some(o) = origin.as_deref_mut() {
                o[kept] = o[i];
            }
            kept += 1;
        }
    }
    let offsets = sp.into_offsets();
    tris.truncate(kept);
    tris.extend_from_slice(&pieces);
    mesh.triangles = tris;
    if let Some(e) = failed {
        return Err(bad(mesh, e));
    }
    if let Some(o) = origin {
        o.truncate(kept);
        o.resize(mesh.triangles.len(), u32::MAX);
    }
    Ok(Some(offsets))
}

/// Close the opening the clip left in `plane` with its planar region: cap edges run
/// against the open edges, and spade's triangulation of them, inside by parity across
/// every constraint, is appended facing out of the box. False when there was no opening.
fn cap(
    mesh: &mut Mesh,
    plane: &Plane,
    offsets: &[f64],
    stats: &mut TrimStats,
) -> Result<bool, TrimError> {
    let open = unmatched_edges(&mesh.triangles, |v| offsets[v as usize] == 0.0);
    let mut cap_edges: Vec<[u32; 2]> = Vec::with_capacity(open.len());
    for &(a, b, net) in &open {
        match net {
            1 => cap_edges.push([b, a]),
            -1 => cap_edges.push([a, b]),
            _ => {
                return Err(TrimError::OpenCut {
                    plane: *plane,
                    edges: open.len(),
                    at: mesh.positions[a as usize],
                })
            }
        }
    }
    if cap_edges.is_empty() {
        return Ok(false);
    }
    stats.cut_edges += cap_edges.len();

    // Local numbering of the cap's vertices (sorted ids: deterministic).
    let mut ids: Vec<u32> = cap_edges.iter().flatten().copied().collect();
    ids.sort_unstable();
    ids.dedup();
    let local = |v: u32| ids.partition_point(|&w| w < v);
    let edges: Vec<[usize; 2]> = cap_edges
        .iter()
        .map(|e| [local(e[0]), local(e[1])])
        .collect();
    let faces =
        triangulate_region(&mesh.positions, &ids, plane.axis, edges, |_, _, c| c).map_err(|e| {
            match e {
                CapError::Refused(why) => TrimError::BadPoint {
                    plane: *plane,
                    why: format!("spade refused a cut point: {why}"),
                },
                CapError::Crossing { edge } => TrimError::CrossingLoops {
                    plane: *plane,
                    at: mesh.positions[ids[edge[0].min(ids.len() - 1)] as usize],
                },
                // Two distinct vertices at one point of the plane: the input was not welded.
                CapError::CoincidentVertices => TrimError::OpenCut {
                    plane: *plane,
                    edges: cap_edges.len(),
                    at: mesh.positions[ids[0] as usize],
                },
            }
        })?;
    stats.cap_triangles += faces.len();
    // spade's faces are counter-clockwise in (x[k+1], x[k+2]), i.e. their normal is +axis;
    // the cap must face out of the box.
    for [a, b, c] in faces {
        mesh.triangles.push(if plane.keep_below {
            [a, b, c]
        } else {
            [a, c, b]
        });
    }
    Ok(true)
}

/// Sign of the normal's `axis` component of a triangle lying in a plane `x[axis] = c`,
/// exactly (robust orient2d on the other two coordinates, in cyclic order).
fn coplanar_orientation(pos: &[[f64; 3]], t: [u32; 3], axis: usize) -> f64 {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let q = |i: u32| {
        let p = pos[i as usize];
        robust::Coord { x: p[u], y: p[v] }
    };
    robust::orient2d(q(t[0]), q(t[1]), q(t[2]))
}

/// Drop vertices no triangle uses, keeping the order of the rest. In place: a trimmed
/// lattice is hundreds of millions of triangles, and a second copy would double the peak.
pub fn compact(mut mesh: Mesh) -> Mesh {
    let mut map = vec![u32::MAX; mesh.positions.len()];
    for t in &mesh.triangles {
        for &v in t {
            map[v as usize] = 0;
        }
    }
    let mut next = 0usize;
    for i in 0..mesh.positions.len() {
        if map[i] == 0 {
            map[i] = next as u32;
            mesh.positions[next] = mesh.positions[i];
            next += 1;
        }
    }
    mesh.positions.truncate(next);
    mesh.positions.shrink_to_fit();
    for t in mesh.triangles.iter_mut() {
        *t = t.map(|v| map[v as usize]);
    }
    // Grown by pushes, the triangle list can hold up to twice its length; the verifier
    // runs with this mesh alive, so give the slack back.
    mesh.triangles.shrink_to_fit();
    mesh
}
