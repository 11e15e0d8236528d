//! Band pieces cut by planes instead of the Booleans: where the cut space `C` near a piece
//! is the intersection of a few half-spaces — a body's flat face (on a grid plane, through
//! the nodes there), a convex edge or corner of a box, the facets of a convex round wall and
//! its rim — the piece is clipped by each of their planes in turn and each cut closed flat
//! by its planar region, a later plane clipping the earlier caps too. On an axis plane that
//! is the box trim's own operation (`lattice::trim::clip_and_cap`: snapping, one cut point
//! per edge, spade's CDT of the cross-section, inside by parity); on another plane the same
//! steps with the plane's offset (`Oblique`) and the CDT projected along its normal's
//! largest axis. The Booleans' cost is the size of what they are given; such a piece costs
//! them nothing and the clips little.
//!
//! When it applies (`planes_near`), for the piece's box `B` grown by the margin `m`:
//! - no solid surface meets `B` or lies within it, and no whole part of the cut surface
//!   lies within it;
//! - the cut-surface triangles that meet `B` (`T`, at least one) lie on at most
//!   `MOST_PLANES` planes and are locally convex: every vertex of every one of them is on or
//!   behind (against the outward normal) every one's plane, by exact `orient3d`; each plane
//!   is taken from one of its triangles (an axis plane when the triangle's three vertices
//!   share a coordinate, facing by exact `orient2d`);
//! - every ring of the piece is kept (inside every plane, each vertex beyond `m`) or dropped
//!   (beyond one plane, each vertex beyond `m`), at least one is kept, and the exact inside
//!   test agrees at a kept ring's vertex (inside `C`) and at a dropped one's (outside).
//!
//! Why that is the piece's part of `C`. Let `K` be the intersection of the planes'
//! half-spaces. The convexity test puts every triangle of `T` on `K`'s boundary, so the
//! surface within `B` (which is `T`'s part of it) lies on `∂K`; the inside of `K` within `B`
//! is convex, so connected, and holds no surface point, so it is wholly inside `C` or wholly
//! outside — inside, at the kept ring's vertex. A point of `B` in `C` but outside `K` would
//! join that vertex by a segment in `B` crossing `∂K` once and the surface an even number of
//! times, so at a point of a plane's face the surface does not cover; the surface being
//! closed, a face of `K` within `B` that holds a triangle of `T` is covered wherever it is
//! connected to it, which a face of a convex set within a box is. So `C ∩ B = K ∩ B`, and
//! clipping by the planes is `piece ∩ C` (up to the trim's snap, `SNAP_REL` of the grid; off
//! the axes, cut points are on the plane to the rounding of its offset, as the Booleans'
//! are). The inside tests at the rings check the sides the orientation gave.
//!
//! Why it joins the rest. A ring's fan cap lies in the ring's convex hull, inside `B`: a
//! kept ring's inside every half-space by more than `m`, a dropped one's beyond one plane by
//! more than `m`, so either is farther than `m` from `∂K`, hence from every surface. The
//! clip leaves a kept ring untouched (bit for bit) and removes a dropped one whole. Its
//! partner piece sees the same: a kept partner lies inside `C`, a dropped one outside, and a
//! partner in the Booleans gets the temporary cap on that ring, clear of every surface by
//! the margin, which the Booleans keep untouched inside `C` (then removed, its ring welded
//! back by exact position) or remove outside it — the rule for a kept piece beside the band
//! (`cut`'s module doc). A ring a surface comes near keeps its piece out of this path.
//!
//! A concave neighbourhood (a bore's wall, a pocket's inner edge), a solid nearby, or a
//! clip the trim refuses (loops that cross, an open cut, a point spade refuses; off the
//! axes also a piece triangle lying in the plane) leaves the piece to the Booleans.

use super::cut::Scene;
use super::piece::Piece;
use super::winding::Side;
use crate::geom::cap::{triangulate_region, unmatched_edges};
use crate::geom::split::{self, CutSurface, Placement, Splitter};
use crate::lattice::trim::{self, Plane, TrimStats};
use crate::mesh::{cross, dot, sub, Mesh};

/// The plane a piece is cut by: a grid-aligned one (the box trim's cut, exactly), or any
/// other, `n·x = d` with `n` the unit outward normal of the surface there (the cut space
/// is `n·x ≤ d`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cut {
    Axis(Plane),
    Oblique(Oblique),
}

/// The plane `n·x = d`, `n` a unit vector; "below" is `n·x < d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oblique {
    pub n: [f64; 3],
    pub d: f64,
}

impl CutSurface for Oblique {
    fn offset(&self, p: [f64; 3]) -> f64 {
        dot(self.n, p) - self.d
    }
    fn project(&self, p: &mut [f64; 3]) {
        let s = self.offset(*p);
        for k in 0..3 {
            p[k] -= s * self.n[k];
        }
    }
}

impl Cut {
    /// Signed offset of `p` (negative on the kept side), a distance.
    fn offset(&self, p: [f64; 3]) -> f64 {
        match self {
            Cut::Axis(pl) => {
                let s = p[pl.axis] - pl.value;
                if pl.keep_below {
                    s
                } else {
                    -s
                }
            }
            Cut::Oblique(o) => o.offset(p),
        }
    }
}

/// Planes of a locally convex neighbourhood beyond this many are left to the Booleans (a
/// box corner has three, a round pad's rim one and a few facets of its wall).
pub const MOST_PLANES: usize = 6;

/// The planes (each keeping `C`'s side) whose half-spaces meet in `C` within the piece's
/// grown box, if the piece qualifies (module doc); `m` is the classification margin, mm.
pub fn planes_near(scene: &Scene, piece: &Piece, m: f64) -> Option<Vec<Cut>> {
    let [lo, hi] = piece.mesh.bbox()?;
    if let Some(s) = &scene.solid {
        if s.touches(lo, hi, m) || s.part_within(lo, hi, m) {
            return None;
        }
    }
    let cut = &scene.cut;
    if cut.part_within(lo, hi, m) {
        return None;
    }
    let surface = cut.mesh();
    // The triangles that meet the grown box (the box of `[lo, hi, lo]` is `[lo, hi]`).
    let near: Vec<u32> = cut
        .near(lo, hi, m)
        .into_iter()
        .filter(|&t| cut.near_triangle(&[t], [lo, hi, lo], m))
        .collect();
    let planes: Vec<Cut> = convex_planes(surface, &near)?
        .into_iter()
        .map(|t| plane_of(surface.triangle_points(t as usize)))
        .collect::<Option<_>>()?;
    // Every ring kept (inside every plane beyond the margin) or dropped (beyond one plane
    // by more than the margin): either way its fan cap is clear of them all by the margin.
    let mut kept_probe = None;
    let mut dropped_probe = None;
    for r in &piece.rings {
        let pts: Vec<[f64; 3]> = r
            .iter()
            .map(|&i| piece.mesh.positions[i as usize])
            .collect();
        let all = |pl: &Cut, f: &dyn Fn(f64) -> bool| pts.iter().all(|&q| f(pl.offset(q)));
        let p = piece.mesh.positions[r[0] as usize];
        if planes.iter().all(|pl| all(pl, &|d| d < -m)) {
            kept_probe.get_or_insert(p);
        } else if planes.iter().any(|pl| all(pl, &|d| d > m)) {
            dropped_probe.get_or_insert(p);
        } else {
            return None;
        }
    }
    // A kept ring inside `C` (so the kept side is `C`'s there), a dropped one outside.
    let inside = |p: [f64; 3]| cut.inside.side(p) == Side::Inside;
    (inside(kept_probe?) && !dropped_probe.is_some_and(inside)).then_some(planes)
}

/// One triangle of each plane of `near` (in their order), if `near` is not empty, lies on
/// at most `MOST_PLANES` planes, and is locally convex: every vertex of every triangle on or
/// behind (against the outward normal) every triangle's plane, by exact `orient3d`. Two
/// triangles are on one plane when every vertex of the one is on the other's plane and they
/// face the same way.
fn convex_planes(surface: &Mesh, near: &[u32]) -> Option<Vec<u32>> {
    let coord = |p: [f64; 3]| robust::Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    let pts: Vec<[[f64; 3]; 3]> = near
        .iter()
        .map(|&t| surface.triangle_points(t as usize))
        .collect();
    let mut reps: Vec<usize> = Vec::new();
    for (i, t) in pts.iter().enumerate() {
        let [a, b, c] = t.map(coord);
        for q in pts.iter().flatten() {
            // Positive: behind the plane (a, b, c counter-clockwise seen from outside).
            let o = robust::orient3d(a, b, c, coord(*q));
            if o < 0.0 {
                return None;
            }
        }
        let normal = |p: &[[f64; 3]; 3]| cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let same = reps.iter().any(|&r| {
            let [ra, rb, rc] = pts[r].map(coord);
            t.iter()
                .all(|&q| robust::orient3d(ra, rb, rc, coord(q)) == 0.0)
                && dot(normal(t), normal(&pts[r])) > 0.0
        });
        if !same {
            reps.push(i);
            if reps.len() > MOST_PLANES {
                return None;
            }
        }
    }
    if reps.is_empty() {
        return None;
    }
    Some(reps.into_iter().map(|i| near[i]).collect())
}

/// The plane of triangle `p` keeping the side its normal points away from: an axis plane
/// when its three vertices share a coordinate (facing by exact `orient2d`), else `Oblique`.
fn plane_of(p: [[f64; 3]; 3]) -> Option<Cut> {
    let mut axes = (0..3).filter(|&a| p.iter().all(|q| q[a] == p[0][a]));
    match (axes.next(), axes.next()) {
        (Some(axis), None) => {
            let facing = orientation(p, axis);
            // Faces with normal +axis bound `C` from above: keep x[axis] ≤ value.
            (facing != 0.0).then_some(Cut::Axis(Plane {
                axis,
                value: p[0][axis],
                keep_below: facing > 0.0,
            }))
        }
        (None, _) => {
            let normal = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let len = dot(normal, normal).sqrt();
            if len == 0.0 || !len.is_finite() {
                return None;
            }
            let n = normal.map(|x| x / len);
            Some(Cut::Oblique(Oblique { n, d: dot(n, p[0]) }))
        }
        _ => None,
    }
}

/// The sign of the `axis` component of triangle `p`'s normal (it lies in a plane
/// `x[axis] = c`), exactly: robust orient2d on the other two coordinates, in cyclic order.
fn orientation(p: [[f64; 3]; 3], axis: usize) -> f64 {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let q = |i: usize| robust::Coord {
        x: p[i][u],
        y: p[i][v],
    };
    let o = robust::orient2d(q(0), q(1), q(2));
    if o > 0.0 {
        1.0
    } else if o < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `piece` clipped by each of `planes` in turn (its kept side), each cut closed flat (a
/// later plane clips the earlier caps too, as the box trim does at a box's edges and
/// corners), unused vertices dropped; `None` when a cut is refused (the piece then goes to
/// the Booleans). `snap`: the trim's snap distance.
pub fn clip(piece: &Piece, planes: &[Cut], snap: f64) -> Option<Mesh> {
    let mut mesh = piece.mesh.clone();
    for plane in planes {
        match plane {
            Cut::Axis(pl) => {
                let mut stats = TrimStats::default();
                trim::clip_and_cap(&mut mesh, pl, snap, &mut stats).ok()?;
            }
            Cut::Oblique(o) => clip_oblique(&mut mesh, *o, snap)?,
        }
    }
    Some(trim::compact(mesh))
}

/// The box trim's clip and cap (`lattice::trim`) for a plane off the axes: vertices within
/// `snap` moved onto it, one cut point per edge, the kept side `n·x ≤ d`, the opening closed
/// by spade's CDT of its loops projected along the normal's largest axis, facing `n`. A
/// triangle in the plane, a non-manifold or still-open cut, or spade refusing it: `None`.
fn clip_oblique(mesh: &mut Mesh, plane: Oblique, snap: f64) -> Option<()> {
    let tris = std::mem::take(&mut mesh.triangles);
    let mut sp = Splitter::new(plane, &mut mesh.positions, snap, None).ok()?;
    let mut out = Vec::with_capacity(tris.len());
    for t in tris {
        match sp.placement(t) {
            Placement::On(split::Side::Below) => out.push(t),
            Placement::On(split::Side::Above) => {}
            Placement::InSurface => return None,
            Placement::Straddles => sp.piece(t, split::Side::Below, &mut out).ok()?,
        }
    }
    let offsets = sp.into_offsets();
    let on = |v: u32| offsets[v as usize] == 0.0;
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for (a, b, net) in unmatched_edges(&out, on) {
        edges.push(match net {
            1 => [b, a],
            -1 => [a, b],
            _ => return None,
        });
    }
    if !edges.is_empty() {
        let mut ids: Vec<u32> = edges.iter().flatten().copied().collect();
        ids.sort_unstable();
        ids.dedup();
        let local = |v: u32| ids.partition_point(|&w| w < v);
        let local_edges = edges.iter().map(|e| [local(e[0]), local(e[1])]).collect();
        let axis = (0..3)
            .max_by(|&i, &j| plane.n[i].abs().total_cmp(&plane.n[j].abs()))
            .unwrap_or(0);
        let faces =
            triangulate_region(&mesh.positions, &ids, axis, local_edges, |_, _, c| c).ok()?;
        // spade's faces have normal +axis; the cap faces n.
        for [a, b, c] in faces {
            out.push(if plane.n[axis] > 0.0 {
                [a, b, c]
            } else {
                [a, c, b]
            });
        }
        if !unmatched_edges(&out, on).is_empty() {
            return None;
        }
    }
    mesh.triangles = out;
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::piece;
    use crate::body::shapes::{Fit, Shape};
    use crate::body::surface::Surface;
    use crate::cell::{self, CellSpec, StrutEnd};

    /// A BCC node at (0.5, 0.5, 0.5) with eight capped struts, split into its pieces.
    fn node_pieces() -> Vec<Piece> {
        let t = cell::corner_distance(1.0);
        let c = cell::build(&CellSpec {
            centre: [0.5; 3],
            diameter: 0.3,
            sides: 8,
            tolerance: 0.01,
            struts: [StrutEnd::Cap {
                length: t,
                diameter: 0.25,
            }; 8],
        })
        .expect("builds");
        piece::pieces(&c)
    }

    fn scene_of(m: &Mesh) -> Scene {
        Scene {
            cut: Surface::new(m),
            solid: None,
        }
    }

    /// The piece closed by a fan from each ring's centroid (rings the clip removed are not
    /// in the mesh any more and are skipped).
    fn closed(m: &Mesh, p: &Piece) -> Mesh {
        let mut out = m.clone();
        for r in &p.rings {
            let pts: Vec<[f64; 3]> = r.iter().map(|&i| p.mesh.positions[i as usize]).collect();
            let ids: Vec<u32> = pts
                .iter()
                .filter_map(|q| out.positions.iter().position(|x| x == q))
                .map(|i| i as u32)
                .collect();
            if ids.len() != r.len() {
                continue;
            }
            let c = piece::ring_centroid(&out, &ids);
            let forward = out
                .triangles
                .iter()
                .any(|t| (0..3).any(|k| t[k] == ids[0] && t[(k + 1) % 3] == ids[1]));
            let ci = out.positions.len() as u32;
            out.positions.push(c);
            for k in 0..ids.len() {
                let (a, b) = (ids[k], ids[(k + 1) % ids.len()]);
                out.triangles
                    .push(if forward { [ci, b, a] } else { [ci, a, b] });
            }
        }
        out
    }

    /// A box face through the node's centre: the node piece is cut by that plane (keeping
    /// the box's side); the clipped node closed on its kept rings is a closed outward solid
    /// of about half the node's volume (the node is symmetric about the plane). A box edge
    /// through the centre (two planes, convex) keeps about a quarter.
    #[test]
    fn a_face_or_a_convex_edge_through_the_node_cuts_it_closed() {
        let ps = node_pieces();
        let node = ps.last().expect("node piece");
        let m = 1e-4;
        let whole = closed(&node.mesh, node).signed_volume();
        for (hi, planes, share) in [([2.0, 2.0, 0.5], 1, 0.5), ([0.5, 2.0, 0.5], 2, 0.25)] {
            let scene = scene_of(&Mesh::cuboid([-1.0; 3], hi));
            let pl = planes_near(&scene, node, m).expect("planes near the node");
            assert_eq!(pl.len(), planes, "{pl:?}");
            assert!(pl.contains(&Cut::Axis(Plane {
                axis: 2,
                value: 0.5,
                keep_below: true
            })));
            let cut = clip(node, &pl, 1e-7).expect("clips");
            assert!(cut.positions.iter().all(|p| p[2] <= 0.5 && p[0] <= hi[0]));
            let part = closed(&cut, node);
            let v = crate::verify::verify(&part, None).verify;
            assert!(
                v.watertight && v.consistently_oriented && v.outward,
                "{v:?}"
            );
            assert_eq!(v.self_intersections, 0);
            let ratio = part.signed_volume() / whole;
            assert!((ratio - share).abs() < 1e-3, "{ratio}");
        }
        // The same face facing the other way keeps the other side.
        let above = scene_of(&Mesh::cuboid([-1.0, -1.0, 0.5], [2.0; 3]));
        let p = planes_near(&above, node, m).expect("one plane");
        assert!(matches!(
            p[..],
            [Cut::Axis(Plane {
                keep_below: false,
                ..
            })]
        ));
        // A convex cylinder wall through the node (its top line, between two facets): its
        // facets, off the axes.
        let wall = Shape::Cylinder {
            a: [-1.0, 0.5, -19.5],
            b: [2.0, 0.5, -19.5],
            r: 20.0,
        }
        .mesh(0.01, Fit::Inner);
        let pl = planes_near(&scene_of(&wall), node, m).expect("facets near the node");
        assert!(pl.iter().any(|c| matches!(c, Cut::Oblique(_))), "{pl:?}");
        let part = closed(&clip(node, &pl, 1e-7).expect("clips"), node);
        let v = crate::verify::verify(&part, None).verify;
        assert!(
            v.watertight && v.consistently_oriented && v.outward,
            "{v:?}"
        );
        assert_eq!(v.self_intersections, 0);
        let ratio = part.signed_volume() / whole;
        assert!(ratio > 0.4 && ratio < 0.6, "{ratio}");
    }

    /// Not the intersection of a few half-spaces near the piece: a concave edge through the
    /// node (an L-shaped body), a face through an interface ring (a ring within the margin),
    /// a solid nearby — the piece stays with the Booleans.
    #[test]
    fn a_concave_edge_a_ring_or_a_solid_near_keep_the_piece_in_the_booleans() {
        let ps = node_pieces();
        let node = ps.last().expect("node piece");
        let m = 1e-4;
        let l = crate::body::boolean::boolean(
            &Mesh::cuboid([-1.0; 3], [2.0, 2.0, 0.5]),
            &Mesh::cuboid([-1.0; 3], [0.5, 2.0, 2.0]),
            crate::body::boolean::Op::Union,
        )
        .expect("union");
        assert!(planes_near(&scene_of(&l), node, m).is_none());
        let z = node.mesh.positions[node.rings[0][0] as usize][2];
        let ring = scene_of(&Mesh::cuboid([-1.0; 3], [2.0, 2.0, z]));
        assert!(planes_near(&ring, node, m).is_none());
        let mut solid = scene_of(&Mesh::cuboid([-1.0; 3], [2.0, 2.0, 0.5]));
        solid.solid = Some(Surface::new(&Mesh::cuboid(
            [0.5, 0.5, -1.0],
            [0.6, 0.6, 2.0],
        )));
        assert!(planes_near(&solid, node, m).is_none());
    }
}
