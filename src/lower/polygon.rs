//! Planar polygons of `void`/`solid` regions: the simplicity check (exact, with
//! `robust::orient2d`, since "do these edges cross?" decides whether the spec is valid) and
//! the point-in-polygon test that decides which voxel centres a region holds.

use robust::{orient2d, Coord};

/// Most vertices a region polygon may have. The simplicity check compares every pair of
/// edges (quadratic); 1000 vertices is 500 000 pairs, well under a millisecond, and far
/// more than a hand-written hole needs.
pub const MAX_POLYGON_VERTICES: usize = 1000;

/// Why a polygon is not simple.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Defect {
    /// Vertex `i` equals vertex `i + 1` (cyclically).
    RepeatedVertex(usize),
    /// Edges starting at vertices `i` and `j` (edge `i` runs from vertex `i` to `i + 1`)
    /// cross, touch or overlap.
    EdgesMeet(usize, usize),
    /// All vertices lie on one line.
    ZeroArea,
}

fn c(p: [f64; 2]) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

fn orient(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    orient2d(c(a), c(b), c(p))
}

/// Is `p` (known to be collinear with `a`–`b`) within the segment's bounding box?
fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Do the closed segments `p1–p2` and `q1–q2` share any point? Exact.
fn segments_meet(p1: [f64; 2], p2: [f64; 2], q1: [f64; 2], q2: [f64; 2]) -> bool {
    let d1 = orient(q1, q2, p1);
    let d2 = orient(q1, q2, p2);
    let d3 = orient(p1, p2, q1);
    let d4 = orient(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(q1, q2, p1))
        || (d2 == 0.0 && on_segment(q1, q2, p2))
        || (d3 == 0.0 && on_segment(p1, p2, q1))
        || (d4 == 0.0 && on_segment(p1, p2, q2))
}

/// Check that the closed polygon through `pts` (no repeated closing vertex) is simple:
/// no repeated neighbours, no two non-adjacent edges meeting, adjacent edges meeting only
/// at their shared vertex, and a non-zero area. Returns the first defect found, scanning
/// edge pairs in a fixed order.
pub fn check_simple(pts: &[[f64; 2]]) -> Result<(), Defect> {
    let n = pts.len();
    for i in 0..n {
        if pts[i] == pts[(i + 1) % n] {
            return Err(Defect::RepeatedVertex(i));
        }
    }
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        for j in i + 1..n {
            let (p, q) = (pts[j], pts[(j + 1) % n]);
            let adjacent_after = j == i + 1;
            let adjacent_before = (j + 1) % n == i;
            if adjacent_after || adjacent_before {
                // Adjacent edges share one vertex; they are fine unless they fold back
                // over each other (collinear and pointing the same way from the shared
                // vertex). A triangle's edges are all pairwise adjacent.
                let (shared, u, w) = if adjacent_after { (b, a, q) } else { (a, b, p) };
                if orient(u, shared, w) == 0.0 {
                    let d = (u[0] - shared[0]) * (w[0] - shared[0])
                        + (u[1] - shared[1]) * (w[1] - shared[1]);
                    if d > 0.0 {
                        return Err(Defect::EdgesMeet(i, j));
                    }
                }
                continue;
            }
            if segments_meet(a, b, p, q) {
                return Err(Defect::EdgesMeet(i, j));
            }
        }
    }
    if signed_area(pts) == 0.0 {
        return Err(Defect::ZeroArea);
    }
    Ok(())
}

/// Twice the signed area (shoelace), for the zero-area test.
pub fn signed_area(pts: &[[f64; 2]]) -> f64 {
    let n = pts.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        s += a[0] * b[1] - a[1] * b[0];
    }
    s
}

/// Is `p` inside the simple polygon? Crossing-number test with the half-open rule (an
/// edge counts when one end is strictly above `p` and the other at or below), so a point
/// exactly on the polygon's boundary gets one deterministic answer.
pub fn contains(pts: &[[f64; 2]], p: [f64; 2]) -> bool {
    let n = pts.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            // Which side of the edge is p on? Exact, and oriented so that an upward edge
            // with p to its left is a crossing to the right of p.
            let o = orient(a, b, p);
            let upward = b[1] > a[1];
            if (upward && o > 0.0) || (!upward && o < 0.0) {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_is_simple_and_contains_its_centre() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(check_simple(&sq), Ok(()));
        assert!(contains(&sq, [1.0, 1.0]));
        assert!(!contains(&sq, [3.0, 1.0]));
        assert!(!contains(&sq, [1.0, -0.5]));
        // Orientation does not matter.
        let rev: Vec<_> = sq.iter().rev().copied().collect();
        assert!(contains(&rev, [1.0, 1.0]));
        assert!(!contains(&rev, [-1.0, 1.0]));
    }

    #[test]
    fn bow_tie_is_not_simple() {
        let bow = [[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]];
        assert_eq!(check_simple(&bow), Err(Defect::EdgesMeet(0, 2)));
    }

    #[test]
    fn degenerate_polygons() {
        assert_eq!(
            check_simple(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
            Err(Defect::EdgesMeet(0, 2))
        );
        assert_eq!(
            check_simple(&[[0.0, 0.0], [0.0, 0.0], [2.0, 1.0]]),
            Err(Defect::RepeatedVertex(0))
        );
        // A vertex touching a non-adjacent edge.
        let touch = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 0.0], [0.0, 4.0]];
        assert!(check_simple(&touch).is_err());
    }

    #[test]
    fn concave_polygon_membership() {
        // An L shape.
        let l = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ];
        assert_eq!(check_simple(&l), Ok(()));
        assert!(contains(&l, [0.5, 2.5]));
        assert!(contains(&l, [2.5, 0.5]));
        assert!(!contains(&l, [2.0, 2.0]));
    }
}
