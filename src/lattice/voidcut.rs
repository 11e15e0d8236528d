//! Cutting connecting cells flush with the faces of void voxels (`trim = boundary`).
//!
//! Why. LANGUAGE.md says void regions are "removed from the design (no material, no
//! cells)", and `lattice.volume_fraction` divides the mesh volume by the volume of the
//! NON-void voxels only. A connecting cell at a node on the edge of a void still has its
//! node bulging into the void octants and capped stubs pointing into them (DESIGN.md: "ends
//! in a short capped stub, or is removed by trimming"); left whole they add material the
//! budget does not count, so the part comes out over its target. With `trim = boundary`
//! they are removed by trimming, the same way the box faces trim the lattice: flush with
//! the faces between void and non-void voxels, each cut closed by its planar region.
//! `trim = none` keeps whole nodes and stubs.
//!
//! Where material can enter a void voxel. A central cell lives in its own voxel (its
//! struts end at joints `J = n + δ·d` inside it); a connecting cell at node `n` spans the 8
//! octants around `n` (its struts run along the half-diagonals to the joints in the
//! neighbouring voxels). So the void material is the part of each connecting cell lying in
//! the octants of `n` whose voxel is void, and the cut of one cell only involves the three
//! planes through `n`: a LOCAL problem, solved on the cell's own mesh before it is welded
//! in. The joint rings (shared with central cells) are never touched: a cut that would move
//! a ring vertex or split a ring edge is not made (see "fallback").
//!
//! Algorithm, for the kept set K of octants (non-void voxels, and octants outside the grid,
//! which the box trim removes later):
//! 1. K is made manifold-safe: the union of the kept closed octants must meet the node in
//!    a disk, or cutting would leave two kept octants touching along a half-axis (two
//!    diagonal kept octants around it) or at the node alone — a non-manifold part. The
//!    smallest superset of K that is safe (fewest octants added back, then lowest mask) is
//!    used; the added void octants keep their stub (counted in `VoidCutStats`).
//! 2. The cell is split (not clipped: both sides are kept) by each plane through `n` that
//!    separates a kept octant from a void one. Vertices within the snap distance of a plane
//!    are moved onto it (no slivers, as in `trim`); cut points are shared per edge.
//!    Afterwards every triangle lies in one closed octant.
//! 3. Triangles in void octants are dropped.
//! 4. Each split plane is capped: its cross-section loops (the open edges on the plane of
//!    the triangles on one side) and the half-axes through `n` that lie in it (the lines
//!    where it meets the other split planes, cut into segments at the vertices on them and
//!    at `n`) are the constraints of one spade CDT. A face is inside the cross-section by
//!    parity across the LOOP edges only; it is part of the cap when the two octants on
//!    either side of its quadrant differ (one kept, one void), and faces the void. The
//!    half-axis segments are the same on the two planes that share the axis (same vertices,
//!    no Steiner points), so caps on different planes meet edge to edge at the concave and
//!    convex edges of the kept region.
//! 5. The cut cell is checked: every edge used once each way, except the joint rings'
//!    edges, used exactly as in the uncut cell.
//!
//! Fallback. A triangle lying in a split plane, a ring vertex within the snap distance of
//! one, a ring edge crossing one, spade refusing the loops, or a failed closure check: the
//! cell is kept whole (uncut, as with `trim = none`) and counted in `VoidCutStats::uncut`.
//! The build stays correct (the verifier checks the whole mesh); only that node's void
//! material remains, which the report's achieved volume fraction shows.

use crate::geom::cap::{triangulate_region, unmatched_edges};
use crate::geom::split::{AxisPlane, Placement, Side, Splitter};
use crate::mesh::Mesh;

/// Octant index of a sign pattern: bit `a` set when the octant lies on the + side of axis
/// `a` (through the node).
pub fn octant_of_signs(positive: [bool; 3]) -> usize {
    (positive[0] as usize) | (positive[1] as usize) << 1 | (positive[2] as usize) << 2
}

/// What the void cut did over a lattice, for the summary and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VoidCutStats {
    /// Connecting cells cut flush with void faces.
    pub cut_cells: usize,
    /// Connecting cells beside a void kept whole: the fallback (module doc), or a node
    /// where every void octant had to stay for the part to be manifold.
    pub uncut: usize,
    /// Void octants kept (with their stub) so that the cut part stays manifold.
    pub octants_kept_for_manifold: usize,
    /// Cap triangles added.
    pub cap_triangles: usize,
}

/// Is the union of the closed kept octants (bit `o` of `kept`) a manifold neighbourhood of
/// the node: no half-axis with exactly two diagonal kept octants around it, and the kept
/// and the void octants each connected across faces (so they meet the node's link sphere
/// in a disk and its complement)?
pub fn manifold_safe(kept: u8) -> bool {
    if kept == 0 || kept == 0xff {
        return true;
    }
    // Around each half-axis: the 4 octants with that axis' bit fixed, in cyclic order.
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for side in 0..2usize {
            let ring = [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(x, y): (usize, usize)| {
                let o = side << a | x << b | y << c;
                kept >> o & 1 == 1
            });
            if ring[0] == ring[2] && ring[1] == ring[3] && ring[0] != ring[1] {
                return false;
            }
        }
    }
    connected(kept) && connected(!kept)
}

/// Are the octants of `set` connected through shared faces (octants differing in one bit)?
fn connected(set: u8) -> bool {
    let Some(start) = (0..8).find(|&o| set >> o & 1 == 1) else {
        return true;
    };
    let mut seen = 1u8 << start;
    let mut stack = vec![start];
    while let Some(o) = stack.pop() {
        for a in 0..3 {
            let p = o ^ (1 << a);
            if set >> p & 1 == 1 && seen >> p & 1 == 0 {
                seen |= 1 << p;
                stack.push(p);
            }
        }
    }
    seen == set
}

/// The smallest manifold-safe superset of `kept` (fewest added octants, then lowest mask).
pub fn manifold_superset(kept: u8) -> u8 {
    let free = !kept;
    let mut best: Option<(u32, u8)> = None;
    // Enumerate subsets of the void octants.
    let mut sub = free;
    loop {
        let m = kept | sub;
        if manifold_safe(m) {
            let key = (sub.count_ones(), m);
            if best.is_none_or(|b| key < b) {
                best = Some(key);
            }
        }
        if sub == 0 {
            break;
        }
        sub = (sub - 1) & free;
    }
    best.map_or(0xff, |b| b.1)
}

/// The result of cutting one cell.
pub struct CutCell {
    pub mesh: Mesh,
    pub cap_triangles: usize,
}

/// Cut a connecting cell (centre `n`, local mesh `mesh` with open joint rings `rings`) so
/// that nothing lies in the octants missing from `kept` (a manifold-safe mask). Vertex ids
/// of the input are kept (new vertices are appended; dropped ones stay unused), so the
/// ring ids still index the same points. `None`: the cut was not made (fallback).
pub fn cut_cell(
    mesh: &Mesh,
    rings: &[Option<Vec<u32>>],
    n: [f64; 3],
    kept: u8,
    snap: f64,
) -> Option<CutCell> {
    if kept == 0xff {
        return None;
    }
    let mut protected = vec![false; mesh.positions.len()];
    for r in rings.iter().flatten() {
        for &v in r {
            *protected.get_mut(v as usize)? = true;
        }
    }
    // The planes that separate a kept octant from a void one.
    let split: Vec<usize> = (0..3)
        .filter(|&a| {
            (0..8).any(|o| o >> a & 1 == 0 && (kept >> o & 1) != (kept >> (o | 1 << a) & 1))
        })
        .collect();
    let mut pos = mesh.positions.clone();
    let mut tris = mesh.triangles.clone();
    for &a in &split {
        split_by_plane(&mut pos, &mut tris, &protected, a, n[a], snap)?;
    }
    let side = |p: [f64; 3], a: usize| p[a] - n[a];

    // Classify: the octant of every triangle (its vertices are all on one closed side of
    // each split plane; a triangle in a split plane is a fallback).
    let mut keep_tris: Vec<[u32; 3]> = Vec::with_capacity(tris.len());
    for t in &tris {
        let mut positive = [true; 3];
        for a in 0..3 {
            let s = t.map(|v| side(pos[v as usize], a));
            if split.contains(&a) {
                if s.iter().all(|&x| x == 0.0) {
                    return None;
                }
                positive[a] = s.iter().any(|&x| x > 0.0);
            } else {
                // Not split: the status does not depend on this sign.
                positive[a] = s[0] + s[1] + s[2] >= 0.0;
            }
        }
        if kept >> octant_of_signs(positive) & 1 == 1 {
            keep_tris.push(*t);
        }
    }

    // Caps.
    let mut cap_triangles = 0usize;
    for &k in &split {
        let before = keep_tris.len();
        cap_plane(&mut pos, &tris, &mut keep_tris, &split, k, n, kept)?;
        cap_triangles += keep_tris.len() - before;
    }

    let out = Mesh {
        positions: pos,
        triangles: keep_tris,
    };
    if !same_open_edges(mesh, &out) {
        return None;
    }
    Some(CutCell {
        mesh: out,
        cap_triangles,
    })
}

/// Split every triangle that has vertices strictly on both sides of `x[a] = c` into pieces
/// on either side (both kept, in place of the triangle). `None` when a protected vertex
/// would move or a protected edge would be split.
fn split_by_plane(
    pos: &mut Vec<[f64; 3]>,
    tris: &mut Vec<[u32; 3]>,
    protected: &[bool],
    a: usize,
    c: f64,
    snap: f64,
) -> Option<()> {
    let plane = AxisPlane { axis: a, value: c };
    let mut sp = Splitter::new(plane, pos, snap, Some(protected)).ok()?;
    let mut out: Vec<[u32; 3]> = Vec::with_capacity(tris.len() + tris.len() / 4);
    for &t in tris.iter() {
        if sp.placement(t) != Placement::Straddles {
            out.push(t);
            continue;
        }
        sp.piece(t, Side::Below, &mut out).ok()?;
        sp.piece(t, Side::Above, &mut out).ok()?;
    }
    *tris = out;
    Some(())
}

/// Cap split plane `k` (see the module doc, step 4). `all` is the split mesh before
/// dropping (its cross-section loops), `keep` receives the cap triangles.
fn cap_plane(
    pos: &mut Vec<[f64; 3]>,
    all: &[[u32; 3]],
    keep: &mut Vec<[u32; 3]>,
    split: &[usize],
    k: usize,
    n: [f64; 3],
    kept: u8,
) -> Option<()> {
    let on = |p: [f64; 3], a: usize| p[a] == n[a];
    // Cross-section loops: open edges on the plane of the triangles on its + side.
    let mut used = vec![false; pos.len()];
    for t in all {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let above = all
        .iter()
        .filter(|t| t.iter().any(|&v| pos[v as usize][k] > n[k]));
    let mut loops: Vec<(u32, u32)> = Vec::new();
    for (a, b, net) in unmatched_edges(above, |v| on(pos[v as usize], k)) {
        if net.abs() != 1 {
            return None;
        }
        loops.push((a, b));
    }
    if loops.is_empty() {
        return Some(());
    }
    let mut ids: Vec<u32> = loops.iter().flat_map(|&(a, b)| [a, b]).collect();
    // Half-axes in this plane: where it meets the other split planes.
    let mut axis_edges: Vec<(u32, u32)> = Vec::new();
    let others: Vec<usize> = split.iter().copied().filter(|&a| a != k).collect();
    if !others.is_empty() {
        // The node itself, as a vertex (appended once per cell: look for it first).
        let node = match (0..pos.len()).find(|&v| used[v] && pos[v] == n) {
            Some(v) => v as u32,
            None => match pos.iter().position(|&p| p == n) {
                Some(v) => v as u32,
                None => {
                    pos.push(n);
                    used.push(true);
                    (pos.len() - 1) as u32
                }
            },
        };
        for &j in &others {
            let l = 3 - k - j;
            let mut line: Vec<u32> = (0..pos.len() as u32)
                .filter(|&v| used[v as usize] && on(pos[v as usize], k) && on(pos[v as usize], j))
                .collect();
            if !line.contains(&node) {
                line.push(node);
            }
            line.sort_by(|&a, &b| {
                pos[a as usize][l]
                    .total_cmp(&pos[b as usize][l])
                    .then(a.cmp(&b))
            });
            for w in line.windows(2) {
                if pos[w[0] as usize] == pos[w[1] as usize] {
                    return None;
                }
                axis_edges.push((w[0].min(w[1]), w[0].max(w[1])));
            }
            ids.extend_from_slice(&line);
        }
    }
    ids.sort_unstable();
    ids.dedup();
    let local = |v: u32| ids.binary_search(&v).ok();
    let (u_axis, v_axis) = ((k + 1) % 3, (k + 2) % 3);
    let mut loop_set: Vec<(usize, usize)> = Vec::with_capacity(loops.len());
    for &(a, b) in &loops {
        let (a, b) = (local(a)?, local(b)?);
        loop_set.push((a.min(b), a.max(b)));
    }
    loop_set.sort_unstable();
    let mut edges: Vec<[usize; 2]> = loop_set.iter().map(|&(a, b)| [a, b]).collect();
    for &(a, b) in &axis_edges {
        let (a, b) = (local(a)?, local(b)?);
        if loop_set.binary_search(&(a.min(b), a.max(b))).is_err() {
            edges.push([a, b]);
        }
    }
    edges.sort_unstable();
    edges.dedup();
    // Parity across loop edges only: the half-axes divide the cross-section, not bound it.
    let is_loop = |a: usize, b: usize, _| loop_set.binary_search(&(a.min(b), a.max(b))).is_ok();
    let faces = triangulate_region(pos, &ids, k, edges, is_loop).ok()?;
    for [a, b, c] in faces {
        // The quadrant: signs of the centroid on the other two axes.
        let mut positive = [false; 3];
        for ax in [u_axis, v_axis] {
            let s: f64 = [a, b, c].iter().map(|&v| pos[v as usize][ax] - n[ax]).sum();
            positive[ax] = s >= 0.0;
        }
        positive[k] = false;
        let below = kept >> octant_of_signs(positive) & 1 == 1;
        positive[k] = true;
        let above = kept >> octant_of_signs(positive) & 1 == 1;
        if below == above {
            continue;
        }
        // spade's faces are counter-clockwise in (x[k+1], x[k+2]): normal +k. The cap
        // faces the void side.
        if below {
            keep.push([a, b, c]);
        } else {
            keep.push([a, c, b]);
        }
    }
    Some(())
}

/// Do `a` and `b` have the same open edges (net use per undirected edge), with every other
/// edge of `b` used exactly once each way?
fn same_open_edges(a: &Mesh, b: &Mesh) -> bool {
    fn open(m: &Mesh) -> Option<Vec<(u32, u32, i32)>> {
        let mut es: Vec<(u32, u32, i32)> = Vec::with_capacity(m.triangles.len() * 3);
        for t in &m.triangles {
            for i in 0..3 {
                let (x, y) = (t[i], t[(i + 1) % 3]);
                es.push(if x < y { (x, y, 1) } else { (y, x, -1) });
            }
        }
        es.sort_unstable();
        let mut out = Vec::new();
        let mut i = 0;
        while i < es.len() {
            let (x, y, _) = es[i];
            let (mut f, mut r) = (0, 0);
            while i < es.len() && es[i].0 == x && es[i].1 == y {
                if es[i].2 > 0 {
                    f += 1;
                } else {
                    r += 1;
                }
                i += 1;
            }
            if f > 1 || r > 1 {
                return None;
            }
            if f != r {
                out.push((x, y, f - r));
            }
        }
        Some(out)
    }
    match (open(a), open(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifold_rules() {
        assert!(manifold_safe(0xff));
        assert!(manifold_safe(0));
        // One octant, seven octants, a half (4 around an axis' + side), an L of three.
        assert!(manifold_safe(1));
        assert!(manifold_safe(!1));
        assert!(manifold_safe(0b1111_0000));
        assert!(manifold_safe(0b0000_1011));
        // Diagonal around the z half-axis (octants 0 and 3 on z−): not safe.
        assert!(!manifold_safe(0b0000_1001));
        // Opposite octants touching at the node only, and their complement.
        assert!(!manifold_safe(0b1000_0001));
        assert!(!manifold_safe(!0b1000_0001));
        // The smallest fix adds one octant to the diagonal pair, two to the opposite pair.
        let m = manifold_superset(0b0000_1001);
        assert_eq!((m & !0b0000_1001).count_ones(), 1);
        assert!(manifold_safe(m));
        let m = manifold_superset(0b1000_0001);
        assert_eq!((m & !0b1000_0001).count_ones(), 2);
        assert!(manifold_safe(m));
        for k in 0..=255u8 {
            let m = manifold_superset(k);
            assert_eq!(m & k, k);
            assert!(manifold_safe(m));
        }
    }
}
