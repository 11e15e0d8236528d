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

/// Most edge–row crossings a polygon region may need. A fill costs one step per crossing
/// plus one per voxel column; 200 million crossings is a few seconds, and only a polygon
/// of hundreds of vertices zig-zagging across a grid of millions of rows reaches it.
pub const MAX_FILL_CROSSINGS: u64 = 200_000_000;

/// Which voxel-centre columns of an `nx` × `ny` grid with voxel edge `h` (centres at
/// `((i + ½)·h, (j + ½)·h)`, index `i + nx·j`) lie inside the simple polygon `pts`.
///
/// A scanline fill, so the cost is crossings + columns rather than columns × vertices:
/// for each row, the x of every edge crossing (the half-open rule of [`contains`]),
/// sorted; a centre is inside when an odd number of crossings lies to its right. A centre
/// within rounding distance of a crossing is decided by the exact [`contains`], so the
/// answer is the same as testing every centre with it. `Err(estimate)` when the fill would
/// pass [`MAX_FILL_CROSSINGS`].
pub fn fill_columns(pts: &[[f64; 2]], nx: usize, ny: usize, h: f64) -> Result<Vec<bool>, u64> {
    let n = pts.len();
    let mut inside = vec![false; nx * ny];
    if ny == 0 || nx == 0 {
        return Ok(inside);
    }
    // Candidate rows of each edge, one row of margin each side against rounding; the
    // exact half-open test below decides.
    let row_of = |y: f64| (y / h - 0.5).floor();
    let mut edges: Vec<(usize, usize, usize)> = Vec::with_capacity(n);
    let mut estimate: u64 = 0;
    for e in 0..n {
        let (a, b) = (pts[e], pts[(e + 1) % n]);
        if a[1] == b[1] {
            continue; // A horizontal edge never crosses a row under the half-open rule.
        }
        let lo = row_of(a[1].min(b[1])) - 1.0;
        let hi = row_of(a[1].max(b[1])) + 1.0;
        if hi < 0.0 || lo > (ny - 1) as f64 {
            continue;
        }
        let j0 = lo.max(0.0) as usize;
        let j1 = (hi.min((ny - 1) as f64)) as usize;
        estimate += (j1 - j0 + 1) as u64;
        edges.push((j0, j1, e));
    }
    if estimate > MAX_FILL_CROSSINGS {
        return Err(estimate);
    }
    edges.sort_unstable();
    let mut next = 0;
    let mut active: Vec<(usize, usize)> = Vec::new(); // (last row, edge)
    let mut xs: Vec<f64> = Vec::new();
    for j in 0..ny {
        while next < edges.len() && edges[next].0 <= j {
            active.push((edges[next].1, edges[next].2));
            next += 1;
        }
        active.retain(|&(j1, _)| j1 >= j);
        let yc = (j as f64 + 0.5) * h;
        xs.clear();
        for &(_, e) in &active {
            let (a, b) = (pts[e], pts[(e + 1) % n]);
            if (a[1] > yc) != (b[1] > yc) {
                xs.push(a[0] + (yc - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
            }
        }
        if xs.is_empty() {
            continue;
        }
        xs.sort_by(f64::total_cmp);
        // `k` = number of crossings at or left of the centre, as i grows.
        let mut k = 0;
        for i in 0..nx {
            let xc = (i as f64 + 0.5) * h;
            while k < xs.len() && xs[k] <= xc {
                k += 1;
            }
            let tol = 1e-9 * xc.abs().max(h);
            let near = (k > 0 && xc - xs[k - 1] <= tol) || (k < xs.len() && xs[k] - xc <= tol);
            inside[i + nx * j] = if near {
                contains(pts, [xc, yc])
            } else {
                (xs.len() - k) % 2 == 1
            };
        }
    }
    Ok(inside)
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

    /// The scanline fill agrees with testing every centre, including centres that lie
    /// exactly on edges and vertices (coordinates on half-voxel positions).
    #[test]
    fn fill_matches_per_centre_test() {
        let polys: Vec<Vec<[f64; 2]>> = vec![
            vec![[0.5, 0.5], [7.5, 0.5], [7.5, 5.5], [0.5, 5.5]],
            vec![
                [9.0, 3.0],
                [16.0, 3.0],
                [18.0, 5.0],
                [16.0, 7.0],
                [9.0, 7.0],
                [7.0, 5.0],
            ],
            vec![[1.5, 1.5], [8.5, 2.5], [3.5, 9.5]],
            vec![
                [0.0, 0.0],
                [6.0, 0.0],
                [6.0, 1.0],
                [1.0, 1.0],
                [1.0, 6.0],
                [0.0, 6.0],
            ],
            vec![[-3.0, -2.0], [30.0, 4.5], [2.5, 14.0]],
            vec![
                [2.0, 1.0],
                [4.0, 8.5],
                [6.0, 1.0],
                [8.0, 8.5],
                [10.0, 1.0],
                [10.0, 9.5],
                [2.0, 9.5],
            ],
        ];
        let (nx, ny, h) = (20, 10, 1.0);
        for p in &polys {
            assert_eq!(check_simple(p), Ok(()), "{p:?}");
            let fill = fill_columns(p, nx, ny, h).expect("small");
            for j in 0..ny {
                for i in 0..nx {
                    let c = [(i as f64 + 0.5) * h, (j as f64 + 0.5) * h];
                    assert_eq!(fill[i + nx * j], contains(p, c), "{p:?} at {c:?}");
                }
            }
        }
        // Same with a voxel size that is not a power of two.
        let p = &polys[1];
        let fill = fill_columns(p, 70, 30, 0.3).expect("small");
        for j in 0..30 {
            for i in 0..70 {
                let c = [(i as f64 + 0.5) * 0.3, (j as f64 + 0.5) * 0.3];
                assert_eq!(fill[i + 70 * j], contains(p, c), "at {c:?}");
            }
        }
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

    proptest::proptest! {
        /// Star-shaped polygons (simple by construction, unless snapping to the half-voxel
        /// lattice — which puts centres on edges — breaks them; those are skipped).
        #[test]
        fn fill_matches_on_random_star_polygons(
            radii in proptest::collection::vec(0.5f64..9.0, 3..24),
            cx in 4.0f64..16.0,
            cy in 3.0f64..7.0,
            snap in proptest::bool::ANY,
        ) {
            let n = radii.len();
            let mut pts: Vec<[f64; 2]> = radii
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let t = std::f64::consts::TAU * k as f64 / n as f64;
                    [cx + r * t.cos(), cy + r * t.sin()]
                })
                .collect();
            if snap {
                for p in &mut pts {
                    p[0] = (p[0] * 2.0).round() / 2.0;
                    p[1] = (p[1] * 2.0).round() / 2.0;
                }
            }
            proptest::prop_assume!(check_simple(&pts).is_ok());
            let fill = fill_columns(&pts, 20, 10, 1.0).expect("small");
            for j in 0..10 {
                for i in 0..20 {
                    let c = [i as f64 + 0.5, j as f64 + 0.5];
                    proptest::prop_assert_eq!(fill[i + 20 * j], contains(&pts, c));
                }
            }
        }
    }
}
