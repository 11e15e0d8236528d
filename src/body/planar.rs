//! Band pieces cut by a plane instead of the Booleans: where the cut space's surface near a
//! piece is one axis-aligned plane (a body's flat face on a grid plane, through the nodes
//! there), the piece is clipped by that plane and the cut closed flat by its planar region
//! — the box trim's own operation (`lattice::trim::clip_and_cap`: snapping, one cut point
//! per edge, spade's CDT of the cross-section, inside by parity).
//!
//! When it applies (`plane_near`), for the piece's box `B` grown by the margin `m`:
//! - no solid surface meets `B` or lies within it, and no whole part of the cut surface
//!   lies within it;
//! - every cut-surface triangle whose box meets `B` (a superset of those meeting `B`) lies
//!   in one plane `x[a] = c` (its three vertices' `a` coordinates are `c` exactly) and faces
//!   the same way along `a` (exact `orient2d`);
//! - every ring of the piece lies on one side of the plane, each vertex farther than `m`
//!   from it, and the exact inside test at a ring vertex agrees with the side the faces'
//!   orientation keeps.
//!
//! Why that is the piece's part of `C`. The surface is closed, so an edge of a coplanar
//! triangle inside `B` is shared with a triangle that also meets `B`, hence coplanar: the
//! surface within `B` is all of the plane within `B` (or none of it), and `C ∩ B` is the
//! half-space the faces' normal points away from, within `B`. Clipping by that half-space
//! is then `piece ∩ C` exactly (up to the trim's snap, `SNAP_REL` of the grid).
//!
//! Why it joins the rest. A ring of the piece is more than `m` from the plane, the only
//! surface in `B`, and so is its fan cap (within the ring's convex hull, inside `B`): the
//! ring is untouched by the clip (bit for bit) when it is on the kept side and removed
//! whole on the other. Its partner piece sees the same: a kept partner lies inside `C`, a
//! dropped one outside, and a partner in the Booleans gets the temporary cap on that ring,
//! clear of every surface by the margin, which the Booleans keep untouched inside `C` (then
//! removed, its ring welded back by exact position) or remove outside it — the same rule as
//! for a kept piece beside the band (`cut`'s module doc). A ring a surface comes near keeps
//! both of its pieces out of this path.
//!
//! A clip the trim refuses (loops that cross, an open cut, a point spade refuses) leaves the
//! piece to the Booleans.

use super::cut::Scene;
use super::piece::Piece;
use super::winding::Side;
use crate::lattice::trim::{self, Plane, TrimStats};
use crate::mesh::Mesh;

/// The plane (keeping `C`'s side) that is all of the scene's surfaces near `piece`, if the
/// piece qualifies (module doc); `m` is the classification margin, mm.
pub fn plane_near(scene: &Scene, piece: &Piece, m: f64) -> Option<Plane> {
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
    let near = cut.near(lo, hi, m);
    let surface = cut.mesh();
    let first = surface.triangle_points(*near.first()? as usize);
    let mut axes = (0..3).filter(|&a| first.iter().all(|p| p[a] == first[0][a]));
    let (axis, None) = (axes.next()?, axes.next()) else {
        return None;
    };
    let value = first[0][axis];
    let facing = orientation(first, axis);
    if facing == 0.0 {
        return None;
    }
    for &t in &near[1..] {
        let p = surface.triangle_points(t as usize);
        if p.iter().any(|q| q[axis] != value) || orientation(p, axis) * facing <= 0.0 {
            return None;
        }
    }
    // Faces with normal +axis bound `C` from above: keep x[axis] ≤ value.
    let plane = Plane {
        axis,
        value,
        keep_below: facing > 0.0,
    };
    let mut probe = None;
    for r in &piece.rings {
        let sides: Vec<f64> = r
            .iter()
            .map(|&i| piece.mesh.positions[i as usize][axis] - value)
            .collect();
        let above = sides.iter().all(|&d| d > m);
        if !above && !sides.iter().all(|&d| d < -m) {
            return None;
        }
        probe.get_or_insert((piece.mesh.positions[r[0] as usize], above));
    }
    let (p, above) = probe?;
    let kept = above != plane.keep_below;
    (kept == (cut.inside.side(p) == Side::Inside)).then_some(plane)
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

/// `piece` clipped by `plane` (its kept side), the cut closed flat, unused vertices
/// dropped; `None` when the trim refuses the cut (the piece then goes to the Booleans).
/// `snap`: the trim's snap distance.
pub fn clip(piece: &Piece, plane: &Plane, snap: f64) -> Option<Mesh> {
    let mut mesh = piece.mesh.clone();
    let mut stats = TrimStats::default();
    trim::clip_and_cap(&mut mesh, plane, snap, &mut stats).ok()?;
    Some(trim::compact(mesh))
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
    /// the box's side), the tubes are not band pieces of it (its rings are far from the
    /// plane); the clipped node closed on its kept rings is a closed outward solid of about
    /// half the node's volume (the node is symmetric about the plane), with every kept ring
    /// vertex's bits unchanged.
    #[test]
    fn a_face_through_the_node_is_its_plane_and_the_clip_is_closed() {
        let ps = node_pieces();
        let node = ps.last().expect("node piece");
        let m = 1e-4;
        let scene = scene_of(&Mesh::cuboid([-1.0; 3], [2.0, 2.0, 0.5]));
        let plane = plane_near(&scene, node, m).expect("one plane near the node");
        assert_eq!((plane.axis, plane.value, plane.keep_below), (2, 0.5, true));
        let cut = clip(node, &plane, 1e-7).expect("clips");
        assert!(cut.positions.iter().all(|p| p[2] <= 0.5));
        let whole = closed(&node.mesh, node);
        let half = closed(&cut, node);
        let v = crate::verify::verify(&half, None).verify;
        assert!(
            v.watertight && v.consistently_oriented && v.outward,
            "{v:?}"
        );
        assert_eq!(v.self_intersections, 0);
        let ratio = half.signed_volume() / whole.signed_volume();
        assert!((ratio - 0.5).abs() < 1e-3, "{ratio}");
        // The same face facing the other way keeps the other side.
        let above = scene_of(&Mesh::cuboid([-1.0, -1.0, 0.5], [2.0; 3]));
        let p = plane_near(&above, node, m).expect("one plane");
        assert_eq!((p.axis, p.value, p.keep_below), (2, 0.5, false));
    }

    /// Not one plane near the piece: a box edge through the node (two planes), a cylinder
    /// wall through it (curved), a face through an interface ring (a ring within the
    /// margin), a solid nearby — the piece stays with the Booleans.
    #[test]
    fn two_planes_a_curve_a_ring_or_a_solid_near_keep_the_piece_in_the_booleans() {
        let ps = node_pieces();
        let node = ps.last().expect("node piece");
        let m = 1e-4;
        let edge = scene_of(&Mesh::cuboid([-1.0; 3], [0.5, 2.0, 0.5]));
        assert!(plane_near(&edge, node, m).is_none());
        let wall = Shape::Cylinder {
            a: [-1.0, 0.5, -0.5],
            b: [2.0, 0.5, -0.5],
            r: 1.0,
        }
        .mesh(0.01, Fit::Inner);
        assert!(plane_near(&scene_of(&wall), node, m).is_none());
        let z = node.mesh.positions[node.rings[0][0] as usize][2];
        let ring = scene_of(&Mesh::cuboid([-1.0; 3], [2.0, 2.0, z]));
        assert!(plane_near(&ring, node, m).is_none());
        let mut solid = scene_of(&Mesh::cuboid([-1.0; 3], [2.0, 2.0, 0.5]));
        solid.solid = Some(Surface::new(&Mesh::cuboid(
            [0.5, 0.5, -1.0],
            [0.6, 0.6, 2.0],
        )));
        assert!(plane_near(&solid, node, m).is_none());
    }
}
