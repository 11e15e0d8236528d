//! Closing a planar cut: find the opening, triangulate the region it bounds.
//!
//! After a mesh is cut by a plane `x[axis] = c`, the opening is the set of edges lying in
//! the plane whose uses do not cancel ([`unmatched_edges`]). [`triangulate_region`] makes
//! one constrained Delaunay triangulation (spade) of their end points, projected onto the
//! plane's other two axes, with the given edges as constraints, and returns the faces
//! inside by parity: starting outside (the unbounded face), crossing an edge that "flips"
//! toggles inside. No vertex is added (no Steiner points), so a cap shares its boundary
//! edges exactly with the cut it closes, and two caps that share constraint edges (on two
//! planes meeting along a line) share those edges too.

use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Edges whose two ends satisfy `on` (lie in the plane), over `triangles`, whose uses do
/// not cancel: `(lo, hi, net)` with `net` = (uses lo→hi) − (uses hi→lo) ≠ 0, sorted by
/// `(lo, hi)`. A closed cut leaves none; an open one leaves its loops with net ±1; more
/// than one unmatched use is a non-manifold edge the caller refuses.
pub fn unmatched_edges<'t>(
    triangles: impl IntoIterator<Item = &'t [u32; 3]>,
    on: impl Fn(u32) -> bool,
) -> Vec<(u32, u32, i32)> {
    let mut uses: Vec<(u32, u32, i32)> = Vec::new();
    for t in triangles {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if on(a) && on(b) {
                uses.push(if a < b { (a, b, 1) } else { (b, a, -1) });
            }
        }
    }
    uses.sort_unstable();
    let mut open = Vec::new();
    let mut i = 0;
    while i < uses.len() {
        let (a, b, _) = uses[i];
        let mut net = 0;
        while i < uses.len() && uses[i].0 == a && uses[i].1 == b {
            net += uses[i].2;
            i += 1;
        }
        if net != 0 {
            open.push((a, b, net));
        }
    }
    open
}

/// Why a region could not be triangulated.
#[derive(Clone, Debug, PartialEq)]
pub enum CapError {
    /// spade refused the points (not finite, or outside the range it represents).
    Refused(String),
    /// Two constraint edges cross (or overlap): the first such edge, as local indices.
    Crossing { edge: [usize; 2] },
    /// Two of the listed vertices project to the same point of the plane.
    CoincidentVertices,
}

/// Triangulate the planar region bounded by `edges` (pairs of indices into `ids`, the
/// region's vertices: sorted global ids, so the result is deterministic), projected onto
/// the axes after `axis` (`x[axis+1]`, `x[axis+2]`). `flips(from, to, is_constraint)`
/// says whether crossing the triangulation edge between local vertices `from` and `to`
/// toggles inside; a face is returned when it is reached inside. Faces come as global
/// ids, counter-clockwise in that projection (normal +axis), in spade's face order.
pub fn triangulate_region(
    positions: &[[f64; 3]],
    ids: &[u32],
    axis: usize,
    edges: Vec<[usize; 2]>,
    flips: impl Fn(usize, usize, bool) -> bool,
) -> Result<Vec<[u32; 3]>, CapError> {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let pts: Vec<Point2<f64>> = ids
        .iter()
        .map(|&i| {
            let p = positions[i as usize];
            Point2::new(p[u], p[v])
        })
        .collect();
    let mut crossing: Option<[usize; 2]> = None;
    let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(pts, edges, |e| {
        crossing.get_or_insert(e);
    })
    .map_err(|e| CapError::Refused(format!("{e:?}")))?;
    if let Some(edge) = crossing {
        return Err(CapError::Crossing { edge });
    }
    if cdt.num_vertices() != ids.len() {
        return Err(CapError::CoincidentVertices);
    }
    // Parity flood fill from the unbounded face.
    let nf = cdt.num_all_faces();
    let mut adj: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nf];
    for e in cdt.directed_edges() {
        let f = e.face().fix().index();
        let g = e.rev().face().fix().index();
        let (a, b) = (e.from().fix().index(), e.to().fix().index());
        adj[f].push((g, flips(a, b, e.as_undirected().is_constraint_edge())));
    }
    let mut parity: Vec<Option<bool>> = vec![None; nf];
    let outer = cdt.outer_face().fix().index();
    parity[outer] = Some(false);
    let mut queue = std::collections::VecDeque::from([outer]);
    while let Some(f) = queue.pop_front() {
        let Some(pf) = parity[f] else { continue };
        for &(g, flip) in &adj[f] {
            if parity[g].is_none() {
                parity[g] = Some(pf ^ flip);
                queue.push_back(g);
            }
        }
    }
    Ok(cdt
        .inner_faces()
        .filter(|face| parity[face.fix().index()] == Some(true))
        .map(|face| face.vertices().map(|h| ids[h.fix().index()]))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_with_a_square_hole_is_capped_by_parity() {
        // Outer square 0..4 and inner 1..3 in z = 0, as constraint loops.
        let positions: Vec<[f64; 3]> = [
            [0., 0.],
            [4., 0.],
            [4., 4.],
            [0., 4.],
            [1., 1.],
            [3., 1.],
            [3., 3.],
            [1., 3.],
        ]
        .iter()
        .map(|p| [p[0], p[1], 0.0])
        .collect();
        let ids: Vec<u32> = (0..8).collect();
        let edges = vec![
            [0, 1],
            [1, 2],
            [2, 3],
            [3, 0],
            [4, 5],
            [5, 6],
            [6, 7],
            [7, 4],
        ];
        let faces =
            triangulate_region(&positions, &ids, 2, edges, |_, _, c| c).expect("triangulates");
        let area: f64 = faces
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
            })
            .sum();
        assert_eq!(area, 12.0);
        // Crossing constraints are reported, not triangulated.
        let e = triangulate_region(&positions, &ids, 2, vec![[0, 2], [1, 3]], |_, _, c| c);
        assert!(matches!(e, Err(CapError::Crossing { .. })), "{e:?}");
    }

    #[test]
    fn unmatched_edges_cancel_opposite_uses() {
        let tris = [[0, 1, 2], [1, 0, 3]];
        let open = unmatched_edges(&tris, |v| v < 3);
        assert_eq!(open, vec![(0, 2, -1), (1, 2, 1)]);
    }
}
