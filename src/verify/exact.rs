//! Exact geometric predicates for the verifier: orientation signs from `robust` (Shewchuk's
//! adaptive-precision orient2d/orient3d: the sign is exact for any finite f64 input whose
//! products neither overflow nor underflow), and on them the closed segment–triangle and
//! triangle–triangle intersection tests that self-intersection depends on.
//!
//! Every test here treats triangles as closed sets (boundary included): touching counts as
//! meeting. Triangles are assumed non-degenerate (not collinear); the verifier reports
//! degenerate triangles on their own and keeps them out of these tests.

use robust::{Coord, Coord3D};
use std::cmp::Ordering;

pub type P3 = [f64; 3];

/// Sign of the orientation of `d` against the plane through `a, b, c`.
pub fn orient3d(a: P3, b: P3, c: P3, d: P3) -> Ordering {
    let c3 = |p: P3| Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    robust::orient3d(c3(a), c3(b), c3(c), c3(d))
        .partial_cmp(&0.0)
        .unwrap_or(Ordering::Equal)
}

/// A projection of 3D points onto a coordinate plane: the two axes kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Projection(usize, usize);

impl Projection {
    fn p(self, q: P3) -> Coord<f64> {
        Coord {
            x: q[self.0],
            y: q[self.1],
        }
    }
    /// Sign of orient2d of the projected points.
    pub fn orient(self, a: P3, b: P3, c: P3) -> Ordering {
        robust::orient2d(self.p(a), self.p(b), self.p(c))
            .partial_cmp(&0.0)
            .unwrap_or(Ordering::Equal)
    }
}

const PROJECTIONS: [Projection; 3] = [Projection(0, 1), Projection(1, 2), Projection(2, 0)];

/// A coordinate plane on which the triangle projects to a non-degenerate triangle, or
/// `None` when the triangle is degenerate (its points are collinear: all three projections
/// are collinear exactly when the 3D points are). Coplanar points keep their incidences
/// under this projection, an affine bijection of the triangle's plane onto the coordinate
/// plane.
pub fn projection(a: P3, b: P3, c: P3) -> Option<Projection> {
    PROJECTIONS
        .into_iter()
        .find(|pr| pr.orient(a, b, c) != Ordering::Equal)
}

/// Whether the triangle's three points are collinear (zero area, decided exactly).
pub fn is_collinear(a: P3, b: P3, c: P3) -> bool {
    projection(a, b, c).is_none()
}

fn mixed(s: [Ordering; 3]) -> bool {
    s.contains(&Ordering::Less) && s.contains(&Ordering::Greater)
}

/// Closed point-in-triangle test in a projection (the triangle non-degenerate there).
fn point_in_tri_2d(pr: Projection, p: P3, t: [P3; 3]) -> bool {
    !mixed([
        pr.orient(t[0], t[1], p),
        pr.orient(t[1], t[2], p),
        pr.orient(t[2], t[0], p),
    ])
}

/// Lexicographic order of projected points: along a line, the order of its points.
fn lex(pr: Projection, a: P3, b: P3) -> Ordering {
    a[pr.0]
        .total_cmp(&b[pr.0])
        .then(a[pr.1].total_cmp(&b[pr.1]))
}

/// Closed segment–segment intersection in a projection.
fn seg_seg_2d(pr: Projection, p: P3, q: P3, r: P3, s: P3) -> bool {
    let o1 = pr.orient(p, q, r);
    let o2 = pr.orient(p, q, s);
    let o3 = pr.orient(r, s, p);
    let o4 = pr.orient(r, s, q);
    if o1 == Ordering::Equal && o2 == Ordering::Equal {
        // Collinear: the segments meet when their intervals along the line overlap.
        let (p, q) = if lex(pr, p, q) == Ordering::Greater {
            (q, p)
        } else {
            (p, q)
        };
        let (r, s) = if lex(pr, r, s) == Ordering::Greater {
            (s, r)
        } else {
            (r, s)
        };
        return lex(pr, p, s) != Ordering::Greater && lex(pr, r, q) != Ordering::Greater;
    }
    // Not collinear, so o3 = o4 = 0 is impossible: the segments meet when the ends of
    // each are not strictly on one side of the other's line (a zero counts as touching).
    o1 != o2 && o3 != o4
}

/// Closed segment–triangle intersection in a projection (all points coplanar).
fn seg_tri_2d(pr: Projection, p: P3, q: P3, t: [P3; 3]) -> bool {
    point_in_tri_2d(pr, p, t)
        || point_in_tri_2d(pr, q, t)
        || (0..3).any(|k| seg_seg_2d(pr, p, q, t[k], t[(k + 1) % 3]))
}

/// Whether the closed segment `pq` meets the closed, non-degenerate triangle `t`.
/// A degenerate segment (p = q) is a point test.
pub fn segment_meets_triangle(p: P3, q: P3, t: [P3; 3]) -> bool {
    let sp = orient3d(t[0], t[1], t[2], p);
    let sq = orient3d(t[0], t[1], t[2], q);
    if sp == sq && sp != Ordering::Equal {
        return false;
    }
    if sp == Ordering::Equal && sq == Ordering::Equal {
        let Some(pr) = projection(t[0], t[1], t[2]) else {
            return false;
        };
        return seg_tri_2d(pr, p, q, t);
    }
    // The segment crosses (or touches) the plane at exactly one point; it lies in the
    // closed triangle when the line pq passes on no strictly different sides of the three
    // edges (Pluecker-style signs of the tetrahedra pq-edge).
    !mixed([
        orient3d(p, q, t[0], t[1]),
        orient3d(p, q, t[1], t[2]),
        orient3d(p, q, t[2], t[0]),
    ])
}

/// What two triangles of one mesh have in common, by vertex index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shared {
    /// No vertex in common.
    Nothing,
    /// One vertex: `a[i] == b[j]`.
    Vertex { i: usize, j: usize },
    /// One edge: `a[i0] == b[j0]`, `a[i1] == b[j1]`.
    Edge { i: [usize; 2], j: [usize; 2] },
    /// The same three vertices.
    All,
}

pub fn shared(a: [u32; 3], b: [u32; 3]) -> Shared {
    let mut pairs = [(0, 0); 3];
    let mut n = 0;
    for i in 0..3 {
        for j in 0..3 {
            if a[i] == b[j] {
                pairs[n] = (i, j);
                n += 1;
            }
        }
    }
    match n {
        0 => Shared::Nothing,
        1 => Shared::Vertex {
            i: pairs[0].0,
            j: pairs[0].1,
        },
        2 => Shared::Edge {
            i: [pairs[0].0, pairs[1].0],
            j: [pairs[0].1, pairs[1].1],
        },
        _ => Shared::All,
    }
}

/// Whether two closed, non-degenerate triangles meet anywhere.
pub fn triangles_meet(a: [P3; 3], b: [P3; 3]) -> bool {
    let sb = [0, 1, 2].map(|k| orient3d(a[0], a[1], a[2], b[k]));
    if !sb.contains(&Ordering::Equal) && !mixed(sb) {
        return false;
    }
    let sa = [0, 1, 2].map(|k| orient3d(b[0], b[1], b[2], a[k]));
    if !sa.contains(&Ordering::Equal) && !mixed(sa) {
        return false;
    }
    // Two triangles meet exactly when an edge of one meets the other: for non-coplanar
    // ones the ends of their common interval on the planes' line lie on edges; coplanar
    // ones also meet when one holds the other, which the edge-in-triangle test sees.
    (0..3).any(|k| segment_meets_triangle(a[k], a[(k + 1) % 3], b))
        || (0..3).any(|k| segment_meets_triangle(b[k], b[(k + 1) % 3], a))
}

/// CGAL's `does_self_intersect` notion for two triangles of one mesh: triangles that share
/// a vertex or an edge intersect only if they meet beyond what they share.
///
/// - Shared edge: they meet beyond it only when coplanar with the third vertices on the
///   same side (otherwise their intersection lies on the planes' common line, which each
///   triangle meets only in the shared edge).
/// - Shared vertex v: their (convex) intersection is more than {v} exactly when the edge
///   opposite v in one meets the other triangle.
/// - Same three vertices: they coincide, so they overlap.
pub fn intersect_beyond_shared(ia: [u32; 3], a: [P3; 3], ib: [u32; 3], b: [P3; 3]) -> bool {
    match shared(ia, ib) {
        Shared::Nothing => triangles_meet(a, b),
        Shared::All => true,
        Shared::Vertex { i, j } => {
            let (a1, a2) = (a[(i + 1) % 3], a[(i + 2) % 3]);
            let (b1, b2) = (b[(j + 1) % 3], b[(j + 2) % 3]);
            // If the far edge of one lies strictly on one side of the other's plane, that
            // triangle meets the plane only in v: nothing beyond v. This settles most
            // neighbour pairs with two signs.
            let strictly_one_side = |p: P3, q: P3, t: [P3; 3]| {
                let sp = orient3d(t[0], t[1], t[2], p);
                sp != Ordering::Equal && sp == orient3d(t[0], t[1], t[2], q)
            };
            if strictly_one_side(a1, a2, b) || strictly_one_side(b1, b2, a) {
                return false;
            }
            segment_meets_triangle(a1, a2, b) || segment_meets_triangle(b1, b2, a)
        }
        Shared::Edge { i, j: _ } => {
            let u = a[i[0]];
            let w = a[i[1]];
            let oa = a[3 - i[0] - i[1]];
            let ob = b[(0..3)
                .find(|&k| ib[k] != ia[i[0]] && ib[k] != ia[i[1]])
                .unwrap_or(0)];
            if orient3d(u, w, oa, ob) != Ordering::Equal {
                return false;
            }
            match projection(u, w, oa) {
                Some(pr) => pr.orient(u, w, oa) == pr.orient(u, w, ob),
                None => false,
            }
        }
    }
}

/// Whether the ray from `p` in the +x direction crosses the closed triangle `t`, decided
/// exactly with a symbolic perturbation so that every ray crosses a closed surface an odd
/// number of times exactly when it starts inside: the start point is moved by (ε, ε²)
/// in (y, z) (so the ray passes through no edge or vertex of any triangle, and crosses
/// triangles seen edge-on never), and by −ε³ in x (a start point on the triangle counts
/// as behind it). Simulation of simplicity (Edelsbrunner & Mücke).
pub fn ray_crosses_x(p: P3, t: [P3; 3]) -> bool {
    const YZ: Projection = Projection(1, 2);
    // The side of edge a→b that the perturbed start point lies on, in the (y, z) plane.
    let side = |a: P3, b: P3| -> Ordering {
        match YZ.orient(a, b, p) {
            Ordering::Equal => {
                // orient2d(a, b, p + (ε, ε²)) = orient2d(a, b, p) − (b_z − a_z) ε + (b_y − a_y) ε².
                let dz = b[2] - a[2];
                if dz != 0.0 {
                    0.0.partial_cmp(&dz).unwrap_or(Ordering::Equal)
                } else {
                    (b[1] - a[1]).partial_cmp(&0.0).unwrap_or(Ordering::Equal)
                }
            }
            o => o,
        }
    };
    let s = [side(t[0], t[1]), side(t[1], t[2]), side(t[2], t[0])];
    if s[0] == Ordering::Equal || s[0] != s[1] || s[1] != s[2] {
        return false;
    }
    // Inside the projection: the plane is crossed at x > p_x exactly when orient3d and
    // the projected orientation (the sign of the normal's x) agree, or p is on the plane.
    let nx = YZ.orient(t[0], t[1], t[2]);
    match orient3d(t[0], t[1], t[2], p) {
        Ordering::Equal => true,
        o => o == nx,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: [P3; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn segment_through_and_beside() {
        assert!(segment_meets_triangle([0.2, 0.2, -1.0], [0.2, 0.2, 1.0], T));
        assert!(!segment_meets_triangle(
            [0.6, 0.6, -1.0],
            [0.6, 0.6, 1.0],
            T
        ));
        // Through the hypotenuse exactly.
        assert!(segment_meets_triangle([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], T));
        // Ending on the plane inside, and stopping short of it.
        assert!(segment_meets_triangle([0.2, 0.2, 0.0], [0.2, 0.2, 1.0], T));
        assert!(!segment_meets_triangle(
            [0.2, 0.2, 1e-300],
            [0.2, 0.2, 1.0],
            T
        ));
        // Coplanar: crossing an edge, inside, outside.
        assert!(segment_meets_triangle([-1.0, 0.5, 0.0], [0.5, 0.1, 0.0], T));
        assert!(segment_meets_triangle([0.1, 0.1, 0.0], [0.2, 0.1, 0.0], T));
        assert!(!segment_meets_triangle([0.6, 0.6, 0.0], [2.0, 2.0, 0.0], T));
        // Coplanar, collinear with an edge and overlapping it.
        assert!(segment_meets_triangle([-1.0, 0.0, 0.0], [0.5, 0.0, 0.0], T));
        assert!(!segment_meets_triangle(
            [-1.0, 0.0, 0.0],
            [-0.5, 0.0, 0.0],
            T
        ));
    }

    /// A ray from inside a cube crosses its surface once, from outside twice or never,
    /// also when it runs exactly through the cube's edges and corners.
    #[test]
    fn ray_parity_through_edges_and_corners() {
        let cube = crate::mesh::Mesh::cuboid([0.0; 3], [1.0; 3]);
        let crossings = |p: P3| {
            (0..cube.triangles.len())
                .filter(|&t| ray_crosses_x(p, cube.triangle_points(t)))
                .count()
        };
        for p in [
            [0.5, 0.5, 0.5],
            [0.5, 0.0, 0.0],
            [0.5, 0.5, 0.0],
            [1.0, 0.5, 0.5],
        ] {
            assert_eq!(crossings(p) % 2, 1, "{p:?}");
        }
        for p in [
            [-1.0, 0.5, 0.5],
            [-1.0, 0.0, 0.0],
            [-1.0, 1.0, 1.0],
            [2.0, 0.5, 0.5],
            [0.25, 1.0, 0.5],
            [0.0, 0.0, 0.0],
        ] {
            assert_eq!(crossings(p) % 2, 0, "{p:?}");
        }
    }

    #[test]
    fn shared_edge_cases() {
        let ia = [0, 1, 2];
        // Folded over the edge 0-1, coplanar, same side: overlap.
        let ib = [1, 0, 3];
        let b = [T[1], T[0], [0.5, 0.25, 0.0]];
        assert!(intersect_beyond_shared(ia, T, ib, b));
        // Coplanar, other side: a flat neighbour.
        let b = [T[1], T[0], [0.5, -0.25, 0.0]];
        assert!(!intersect_beyond_shared(ia, T, ib, b));
        // Not coplanar: a crease.
        let b = [T[1], T[0], [0.5, 0.25, 1e-30]];
        assert!(!intersect_beyond_shared(ia, T, ib, b));
    }

    #[test]
    fn shared_vertex_cases() {
        let ia = [0, 1, 2];
        let ib = [0, 3, 4];
        // Touching at the vertex only, in another plane.
        let b = [T[0], [-1.0, 0.0, 1.0], [0.0, -1.0, 1.0]];
        assert!(!intersect_beyond_shared(ia, T, ib, b));
        // Coplanar wedges overlapping near the shared vertex, no edge crossing far edges.
        let b = [T[0], [0.1, 0.05, 0.0], [0.05, 0.1, 0.0]];
        assert!(intersect_beyond_shared(ia, T, ib, b));
        // Piercing.
        let b = [T[0], [0.3, 0.3, 1.0], [0.3, 0.3, -1.0]];
        assert!(intersect_beyond_shared(ia, T, ib, b));
    }
}
