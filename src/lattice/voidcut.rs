//! Cutting connecting cells flush with the faces of void voxels (`trim = boundary`).
//!
//! Why. LANGUAGE.md says void regions are "removed from the design (no material, no
//! cells)", and `lattice.volume_fraction` divides the mesh volume by the volume of the
//! NON-void voxels only. A connecting cell at a node on the edge of a void still has its
//! node bulging into the void octants and capped stubs pointing into them (DESIGN.md: "ends
//! in a short capped stub, or is removed by trimming"); left whole they add material the
//! budget does not count (example 2 came out 1.2 % over its target). With `trim = boundary`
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

use crate::mesh::Mesh;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;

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
/// on either side (both kept). `None` when a protected vertex would move or a protected
/// edge would be split.
fn split_by_plane(
    pos: &mut Vec<[f64; 3]>,
    tris: &mut Vec<[u32; 3]>,
    protected: &[bool],
    a: usize,
    c: f64,
    snap: f64,
) -> Option<()> {
    let mut s: Vec<f64> = Vec::with_capacity(pos.len());
    for (i, p) in pos.iter_mut().enumerate() {
        let d = p[a] - c;
        if !d.is_finite() {
            return None;
        }
        if d.abs() <= snap && d != 0.0 {
            if protected.get(i).copied().unwrap_or(false) {
                return None;
            }
            p[a] = c;
            s.push(0.0);
        } else {
            s.push(d);
        }
    }
    let is_protected = |v: u32| protected.get(v as usize).copied().unwrap_or(false);
    let mut cut: HashMap<(u32, u32), u32> = HashMap::new();
    let mut out: Vec<[u32; 3]> = Vec::with_capacity(tris.len() + tris.len() / 4);
    for &t in tris.iter() {
        let sv = t.map(|v| s[v as usize]);
        if !(sv.iter().any(|&x| x < 0.0) && sv.iter().any(|&x| x > 0.0)) {
            out.push(t);
            continue;
        }
        // Cut points of the crossing edges.
        let mut cp = [u32::MAX; 3];
        for i in 0..3 {
            let (u, w) = (t[i], t[(i + 1) % 3]);
            let (su, sw) = (s[u as usize], s[w as usize]);
            if (su < 0.0 && sw > 0.0) || (su > 0.0 && sw < 0.0) {
                if is_protected(u) && is_protected(w) {
                    return None;
                }
                let key = (u.min(w), u.max(w));
                cp[i] = *cut.entry(key).or_insert_with(|| {
                    let (lo, hi) = (key.0 as usize, key.1 as usize);
                    let (pl, ph) = (pos[lo], pos[hi]);
                    let f = s[lo] / (s[lo] - s[hi]);
                    let mut p = [
                        pl[0] + (ph[0] - pl[0]) * f,
                        pl[1] + (ph[1] - pl[1]) * f,
                        pl[2] + (ph[2] - pl[2]) * f,
                    ];
                    p[a] = c;
                    pos.push(p);
                    s.push(0.0);
                    (pos.len() - 1) as u32
                });
            }
        }
        for below in [true, false] {
            let mut poly = [0u32; 4];
            let mut m = 0;
            for i in 0..3 {
                let v = t[i];
                let sv = s[v as usize];
                if (below && sv <= 0.0) || (!below && sv >= 0.0) {
                    poly[m] = v;
                    m += 1;
                }
                if cp[i] != u32::MAX {
                    poly[m] = cp[i];
                    m += 1;
                }
            }
            match m {
                3 => out.push([poly[0], poly[1], poly[2]]),
                4 => {
                    let d02 = dist2(pos[poly[0] as usize], pos[poly[2] as usize]);
                    let d13 = dist2(pos[poly[1] as usize], pos[poly[3] as usize]);
                    if d02 <= d13 {
                        out.push([poly[0], poly[1], poly[2]]);
                        out.push([poly[0], poly[2], poly[3]]);
                    } else {
                        out.push([poly[0], poly[1], poly[3]]);
                        out.push([poly[1], poly[2], poly[3]]);
                    }
                }
                _ => return None,
            }
        }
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
    let mut es: Vec<(u32, u32, i32)> = Vec::new();
    let mut used = vec![false; pos.len()];
    for t in all {
        for &v in t {
            used[v as usize] = true;
        }
        if !t.iter().any(|&v| pos[v as usize][k] > n[k]) {
            continue;
        }
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if on(pos[a as usize], k) && on(pos[b as usize], k) {
                es.push(if a < b { (a, b, 1) } else { (b, a, -1) });
            }
        }
    }
    es.sort_unstable();
    let mut loops: Vec<(u32, u32)> = Vec::new();
    let mut i = 0;
    while i < es.len() {
        let (a, b, _) = es[i];
        let mut net = 0;
        while i < es.len() && es[i].0 == a && es[i].1 == b {
            net += es[i].2;
            i += 1;
        }
        match net {
            0 => {}
            1 | -1 => loops.push((a, b)),
            _ => return None,
        }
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
    let pts: Vec<Point2<f64>> = ids
        .iter()
        .map(|&v| {
            let p = pos[v as usize];
            Point2::new(p[u_axis], p[v_axis])
        })
        .collect();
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
    let mut conflict = false;
    let cdt =
        ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(pts, edges, |_| {
            conflict = true
        })
        .ok()?;
    if conflict || cdt.num_vertices() != ids.len() {
        return None;
    }
    // Parity across loop edges only.
    let nf = cdt.num_all_faces();
    let mut adj: Vec<Vec<(usize, bool)>> = vec![Vec::new(); nf];
    for e in cdt.directed_edges() {
        let f = e.face().fix().index();
        let g = e.rev().face().fix().index();
        let [a, b] = [e.from().fix().index(), e.to().fix().index()];
        let flips = loop_set.binary_search(&(a.min(b), a.max(b))).is_ok();
        adj[f].push((g, flips));
    }
    let mut parity: Vec<Option<bool>> = vec![None; nf];
    let outer = cdt.outer_face().fix().index();
    parity[outer] = Some(false);
    let mut queue = std::collections::VecDeque::from([outer]);
    while let Some(f) = queue.pop_front() {
        let pf = parity[f]?;
        for &(g, flip) in &adj[f] {
            if parity[g].is_none() {
                parity[g] = Some(pf ^ flip);
                queue.push_back(g);
            }
        }
    }
    for face in cdt.inner_faces() {
        if parity[face.fix().index()] != Some(true) {
            continue;
        }
        let [a, b, c] = face.vertices().map(|h| ids[h.fix().index()]);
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

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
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
