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
use crate::mesh::Mesh;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;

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
    let k = plane.axis;
    let c = plane.value;
    let sg = plane.sign();

    // Signed distances, with snapping onto the plane.
    let mut s: Vec<f64> = Vec::with_capacity(mesh.positions.len());
    let mut any_not_inside = false;
    for p in mesh.positions.iter_mut() {
        let d = sg * (p[k] - c);
        if !d.is_finite() {
            return Err(TrimError::BadPoint {
                plane: *plane,
                why: format!("vertex ({}, {}, {}) is not finite", p[0], p[1], p[2]),
            });
        }
        if d.abs() <= snap {
            p[k] = c;
            s.push(0.0);
            any_not_inside = true;
        } else {
            any_not_inside |= d > 0.0;
            s.push(d);
        }
    }
    if !any_not_inside {
        return Ok(());
    }

    // Kept triangles are compacted in place (no second copy of a large mesh); the pieces
    // of split triangles, few, go to `out` and are appended at the end.
    let mut tris = std::mem::take(&mut mesh.triangles);
    let mut kept = 0usize;
    let mut out: Vec<[u32; 3]> = Vec::new();
    let mut cut_vertex: HashMap<(u32, u32), u32> = HashMap::new();
    for i in 0..tris.len() {
        let t = tris[i];
        let sv = [s[t[0] as usize], s[t[1] as usize], s[t[2] as usize]];
        let has_in = sv.iter().any(|&x| x < 0.0);
        let has_out = sv.iter().any(|&x| x > 0.0);
        match (has_in, has_out) {
            (true, false) => {
                tris[kept] = t;
                if let Some(o) = origin.as_deref_mut() {
                    o[kept] = o[i];
                }
                kept += 1;
            }
            (false, true) => {}
            (false, false) => {
                // In the plane: keep it when it faces out of the box.
                if coplanar_orientation(&mesh.positions, t, k) * sg > 0.0 {
                    tris[kept] = t;
                    if let Some(o) = origin.as_deref_mut() {
                        o[kept] = o[i];
                    }
                    kept += 1;
                }
            }
            (true, true) => {
                stats.split_triangles += 1;
                let mut poly = [0u32; 4];
                let mut m = 0;
                for i in 0..3 {
                    let (a, b) = (t[i], t[(i + 1) % 3]);
                    let (sa, sb) = (s[a as usize], s[b as usize]);
                    if sa <= 0.0 {
                        poly[m] = a;
                        m += 1;
                    }
                    if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
                        let key = (a.min(b), a.max(b));
                        let v = *cut_vertex.entry(key).or_insert_with(|| {
                            let (lo, hi) = (key.0 as usize, key.1 as usize);
                            // Always interpolate from the lower index so both triangles
                            // of the edge would compute the same point.
                            let (pl, ph) = (mesh.positions[lo], mesh.positions[hi]);
                            let f = s[lo] / (s[lo] - s[hi]);
                            let mut p = [
                                pl[0] + (ph[0] - pl[0]) * f,
                                pl[1] + (ph[1] - pl[1]) * f,
                                pl[2] + (ph[2] - pl[2]) * f,
                            ];
                            p[k] = c;
                            mesh.positions.push(p);
                            s.push(0.0);
                            (mesh.positions.len() - 1) as u32
                        });
                        poly[m] = v;
                        m += 1;
                    }
                }
                match m {
                    3 => out.push([poly[0], poly[1], poly[2]]),
                    4 => {
                        // Convex quad: split along the shorter diagonal.
                        let d02 = dist2(
                            mesh.positions[poly[0] as usize],
                            mesh.positions[poly[2] as usize],
                        );
                        let d13 = dist2(
                            mesh.positions[poly[1] as usize],
                            mesh.positions[poly[3] as usize],
                        );
                        if d02 <= d13 {
                            out.push([poly[0], poly[1], poly[2]]);
                            out.push([poly[0], poly[2], poly[3]]);
                        } else {
                            out.push([poly[0], poly[1], poly[3]]);
                            out.push([poly[1], poly[2], poly[3]]);
                        }
                    }
                    // A triangle with vertices strictly on both sides always leaves 3 or 4
                    // (one or two kept vertices plus one or two cut points); anything else
                    // would be caught below as an open cut rather than a panic.
                    _ => debug_assert!(false, "clipped triangle with {m} vertices"),
                }
            }
        }
    }
    tris.truncate(kept);
    tris.extend_from_slice(&out);
    mesh.triangles = tris;
    if let Some(o) = origin.as_deref_mut() {
        o.truncate(kept);
        o.resize(mesh.triangles.len(), u32::MAX);
    }

    // The open edges: on the plane, net use ≠ 0. Cap edges run against them.
    let open = open_edges_on_plane(&mesh.triangles, &s);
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
        return Ok(());
    }
    stats.cut_edges += cap_edges.len();

    // Local numbering of the cap's vertices (sorted ids: deterministic).
    let mut ids: Vec<u32> = cap_edges.iter().flatten().copied().collect();
    ids.sort_unstable();
    ids.dedup();
    let local = |v: u32| ids.binary_search(&v).expect("cap vertex is listed");
    let (u_axis, v_axis) = ((k + 1) % 3, (k + 2) % 3);
    let pts: Vec<Point2<f64>> = ids
        .iter()
        .map(|&v| {
            let p = mesh.positions[v as usize];
            Point2::new(p[u_axis], p[v_axis])
        })
        .collect();
    let edges: Vec<[usize; 2]> = cap_edges
        .iter()
        .map(|e| [local(e[0]), local(e[1])])
        .collect();
    let mut conflicts: Vec<[usize; 2]> = Vec::new();
    let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(pts, edges, |e| {
        conflicts.push(e)
    })
    .map_err(|e| TrimError::BadPoint {
        plane: *plane,
        why: format!("spade refused a cut point: {e:?}"),
    })?;
    if let Some(e) = conflicts.first() {
        return Err(TrimError::CrossingLoops {
            plane: *plane,
            at: mesh.positions[ids[e[0].min(ids.len() - 1)] as usize],
        });
    }
    if cdt.num_vertices() != ids.len() {
        // Two distinct vertices at one point of the plane: the input was not welded there.
        return Err(TrimError::OpenCut {
            plane: *plane,
            edges: cap_edges.len(),
            at: mesh.positions[ids[0] as usize],
        });
    }

    // Parity flood fill from the unbounded face.
    let nf = cdt.num_all_faces();
    let mut adj: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nf];
    for e in cdt.directed_edges() {
        let f = e.face().fix().index();
        let g = e.rev().face().fix().index();
        adj[f].push((g, e.as_undirected().is_constraint_edge()));
    }
    let mut parity: Vec<Option<bool>> = vec![None; nf];
    let outer = cdt.outer_face().fix().index();
    parity[outer] = Some(false);
    let mut queue = std::collections::VecDeque::from([outer]);
    while let Some(f) = queue.pop_front() {
        let pf = parity[f].expect("queued faces have a parity");
        for &(g, constraint) in &adj[f] {
            if parity[g].is_none() {
                parity[g] = Some(pf ^ constraint);
                queue.push_back(g);
            }
        }
    }
    let before = mesh.triangles.len();
    for face in cdt.inner_faces() {
        if parity[face.fix().index()] != Some(true) {
            continue;
        }
        let [a, b, cc] = face.vertices().map(|h| ids[h.fix().index()]);
        // spade's faces are counter-clockwise in (u, v) = (x[k+1], x[k+2]), i.e. their
        // normal is +axis; the cap must face out of the box.
        if sg > 0.0 {
            mesh.triangles.push([a, b, cc]);
        } else {
            mesh.triangles.push([a, cc, b]);
        }
    }
    stats.cap_triangles += mesh.triangles.len() - before;
    if let Some(o) = origin {
        o.resize(mesh.triangles.len(), u32::MAX);
    }

    // The cut must be closed now; anything else means crossing or touching loops that the
    // parity rule could not resolve.
    let still_open = open_edges_on_plane(&mesh.triangles, &s);
    if let Some(&(a, _, _)) = still_open.first() {
        return Err(TrimError::OpenCut {
            plane: *plane,
            edges: still_open.len(),
            at: mesh.positions[a as usize],
        });
    }
    Ok(())
}

/// Edges with both ends on the plane (`s == 0`) whose uses do not cancel: `(lo, hi, net)`
/// with `net` = (uses lo→hi) − (uses hi→lo), sorted by `(lo, hi)`.
fn open_edges_on_plane(triangles: &[[u32; 3]], s: &[f64]) -> Vec<(u32, u32, i32)> {
    let mut on: Vec<(u32, u32, i32)> = Vec::new();
    for t in triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if s[a as usize] == 0.0 && s[b as usize] == 0.0 {
                if a < b {
                    on.push((a, b, 1));
                } else {
                    on.push((b, a, -1));
                }
            }
        }
    }
    on.sort_unstable();
    let mut open = Vec::new();
    let mut i = 0;
    while i < on.len() {
        let (a, b, _) = on[i];
        let mut net = 0;
        while i < on.len() && on[i].0 == a && on[i].1 == b {
            net += on[i].2;
            i += 1;
        }
        if net != 0 {
            open.push((a, b, net));
        }
    }
    open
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

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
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
