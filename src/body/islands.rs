//! The body cut's closed mesh cleaned of what a part must not have: loose fragments and
//! tiny sealed pockets.
//!
//! A *shell* is an edge-connected set of triangles (two triangles that share an edge are in
//! one shell). Every shell of a closed mesh is closed on its own, so it has a volume: a
//! solid's outer shell a positive one, a cavity's (an inner shell, facing inward) a
//! negative one. Shells that share vertices only (never an edge) form one *group*, the
//! vertex-connected set; a group of several shells pins them together at non-manifold
//! vertices, which the verifier rejects.
//!
//! - The group of largest volume is the part; every other group of positive volume is a
//!   loose fragment (a strut piece a curved cut separates) and is dropped.
//! - A group of negative volume above `−fill_below` is filled (removed): a pocket a skin
//!   seals between itself and a node's crotch just beneath it.
//! - In every group kept, a cavity shell of less than `fill_below` is filled, and a solid
//!   shell besides the group's largest of less than `fill_below` is dropped: the slivers
//!   the Booleans leave between nearly coplanar faces of the cut space and of the solid
//!   material (a strut cut on a bore's wall inside a solid boss), pinned to the part at a
//!   vertex. The shells left are each closed, so removing a shell never opens another.
//!
//! A mesh with no non-manifold vertex has one shell per group, and then only the first two
//! rules apply. Determinism: roots are the smallest index (`UnionFind`), volumes are summed
//! in triangle order, ties go to the smaller root.

use crate::mesh::weld::weld;
use crate::mesh::{cross, dot, Mesh};
use crate::union_find::UnionFind;
use std::collections::{BTreeMap, HashSet};

/// Cavities smaller than this fraction of a voxel's volume are filled: the pockets a skin
/// seals between itself and a node's crotch just beneath it (about 5e-5 of a voxel at
/// 1 mm), powder or resin too little to drain and not worth a report line each.
pub const FILL_REL: f64 = 1e-3;

/// Shells dropped or filled by `drop_islands`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Islands {
    /// Solid groups besides the largest (strut fragments a curved cut separates), and
    /// solid slivers pinned to a kept group.
    pub islands: usize,
    pub island_volume: f64,
    /// Cavities below `fill_below` (removed: their volume becomes solid).
    pub filled: usize,
    pub filled_volume: f64,
}

/// Per triangle, the root of its shell: triangles sharing an edge joined. Edges are
/// bucketed by their smaller vertex (a counting sort), each bucket searched for equal
/// larger vertices.
fn edge_shells(m: &Mesh) -> Vec<u32> {
    let n = m.positions.len();
    let edge = |t: &[u32; 3], k: usize| {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        (a.min(b), a.max(b))
    };
    let mut start = vec![0u32; n + 1];
    for t in &m.triangles {
        for k in 0..3 {
            start[edge(t, k).0 as usize + 1] += 1;
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut bucket = vec![(0u32, 0u32); 3 * m.triangles.len()];
    for (i, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = edge(t, k);
            bucket[fill[a as usize] as usize] = (b, i as u32);
            fill[a as usize] += 1;
        }
    }
    let mut uf = UnionFind::new(m.triangles.len());
    for v in 0..n {
        let es = &mut bucket[start[v] as usize..start[v + 1] as usize];
        es.sort_unstable();
        for w in es.windows(2) {
            if w[0].0 == w[1].0 {
                uf.union(w[0].1, w[1].1);
            }
        }
    }
    (0..m.triangles.len() as u32).map(|t| uf.find(t)).collect()
}

/// Per triangle, the root of its group (vertex-connected set), a vertex index.
fn vertex_groups(m: &Mesh) -> Vec<u32> {
    let mut uf = UnionFind::new(m.positions.len());
    for t in &m.triangles {
        uf.union(t[0], t[1]);
        uf.union(t[0], t[2]);
    }
    m.triangles.iter().map(|t| uf.find(t[0])).collect()
}

/// Drop and fill shells of a welded closed mesh as the module doc says (`fill_below`:
/// mm³).
pub fn drop_islands(m: &Mesh, fill_below: f64) -> (Mesh, Islands) {
    let shell = edge_shells(m);
    let group = vertex_groups(m);
    let mut shell_volume: BTreeMap<u32, f64> = BTreeMap::new();
    let mut group_volume: BTreeMap<u32, f64> = BTreeMap::new();
    let mut group_of: BTreeMap<u32, u32> = BTreeMap::new();
    for (i, t) in m.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        let v = dot(a, cross(b, c)) / 6.0;
        *shell_volume.entry(shell[i]).or_default() += v;
        *group_volume.entry(group[i]).or_default() += v;
        group_of.entry(shell[i]).or_insert(group[i]);
    }
    let largest = |vols: &mut dyn Iterator<Item = (u32, f64)>| {
        vols.filter(|&(_, v)| v > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
            .map(|(r, _)| r)
    };
    let Some(main) = largest(&mut group_volume.iter().map(|(&r, &v)| (r, v))) else {
        return (m.clone(), Islands::default());
    };
    let mut st = Islands::default();
    let mut gone: HashSet<u32> = HashSet::new();
    let mut kept: HashSet<u32> = HashSet::new();
    for (&g, &v) in &group_volume {
        if g != main && v > 0.0 {
            st.islands += 1;
            st.island_volume += v;
            gone.insert(g);
        } else if v <= 0.0 && -v < fill_below {
            st.filled += 1;
            st.filled_volume -= v;
            gone.insert(g);
        } else {
            kept.insert(g);
        }
    }
    // The shells of the kept groups of several: small cavities filled, small solids
    // besides each group's largest dropped.
    let mut members: BTreeMap<u32, Vec<(u32, f64)>> = BTreeMap::new();
    for (&s, &v) in &shell_volume {
        if kept.contains(&group_of[&s]) {
            members.entry(group_of[&s]).or_default().push((s, v));
        }
    }
    let mut gone_shells: HashSet<u32> = HashSet::new();
    for shells in members.values().filter(|m| m.len() > 1) {
        let big = largest(&mut shells.iter().copied());
        for &(s, v) in shells {
            if v <= 0.0 && -v < fill_below {
                st.filled += 1;
                st.filled_volume -= v;
                gone_shells.insert(s);
            } else if v > 0.0 && v < fill_below && Some(s) != big {
                st.islands += 1;
                st.island_volume += v;
                gone_shells.insert(s);
            }
        }
    }
    if gone.is_empty() && gone_shells.is_empty() {
        return (m.clone(), st);
    }
    let triangles = m
        .triangles
        .iter()
        .enumerate()
        .filter(|&(i, _)| !gone.contains(&group[i]) && !gone_shells.contains(&shell[i]))
        .map(|(_, t)| *t)
        .collect();
    let out = weld(&Mesh {
        positions: m.positions.clone(),
        triangles,
    });
    (out, st)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m` with `other` appended, its vertices equal to `m`'s welded into them.
    fn joined(m: &Mesh, other: &Mesh) -> Mesh {
        let mut j = m.clone();
        j.append(other);
        weld(&j)
    }

    /// The four faces of the tetrahedron `p`, oriented outward (`inward`: flipped).
    fn tetra(p: [[f64; 3]; 4], inward: bool) -> Mesh {
        let mut m = Mesh {
            positions: p.to_vec(),
            triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        };
        if m.signed_volume() < 0.0 {
            m.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        if inward {
            m.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        m
    }

    /// A flat pocket inside a cube, touching the cube's corner vertex only (one group of
    /// two shells, a non-manifold vertex), is filled; so is the same pocket sealed apart.
    /// A large one is kept.
    #[test]
    fn a_small_pocket_pinned_at_a_vertex_is_filled() {
        let cube = Mesh::cuboid([0.0; 3], [1.0; 3]);
        let pinned = tetra(
            [
                [0.0; 3],
                [0.1, 0.0, 0.05],
                [0.0, 0.1, 0.05],
                [0.05, 0.05, 0.1],
            ],
            true,
        );
        let m = joined(&cube, &pinned);
        assert_eq!(m.positions.len(), 11, "the pocket shares the corner");
        let (out, st) = drop_islands(&m, 1e-3);
        assert_eq!((st.filled, st.islands), (1, 0));
        assert!((st.filled_volume - (-pinned.signed_volume())).abs() < 1e-15);
        assert_eq!(out.triangles.len(), cube.triangles.len());
        assert_eq!(out.positions.len(), cube.positions.len());
        let sealed = tetra(
            [
                [0.5, 0.5, 0.5],
                [0.6, 0.5, 0.55],
                [0.5, 0.6, 0.55],
                [0.55, 0.55, 0.6],
            ],
            true,
        );
        let (_, st) = drop_islands(&joined(&cube, &sealed), 1e-3);
        assert_eq!((st.filled, st.islands), (1, 0));
        let (out, st) = drop_islands(&m, 1e-6);
        assert_eq!(st, Islands::default());
        assert_eq!(out.triangles.len(), m.triangles.len());
    }

    /// A tiny solid sliver pinned to a cube's corner from outside is dropped; a loose
    /// fragment is dropped whatever its size; the cube is kept.
    #[test]
    fn slivers_and_fragments_are_dropped() {
        let cube = Mesh::cuboid([0.0; 3], [1.0; 3]);
        let sliver = tetra(
            [
                [1.0; 3],
                [1.1, 1.0, 1.05],
                [1.0, 1.1, 1.05],
                [1.05, 1.05, 1.1],
            ],
            false,
        );
        let loose = Mesh::cuboid([3.0; 3], [3.5; 3]);
        let m = joined(&joined(&cube, &sliver), &loose);
        let (out, st) = drop_islands(&m, 1e-3);
        assert_eq!((st.islands, st.filled), (2, 0));
        assert!((st.island_volume - sliver.signed_volume() - 0.125).abs() < 1e-12);
        assert_eq!(out.triangles.len(), cube.triangles.len());
        assert!((out.signed_volume() - 1.0).abs() < 1e-12);
    }
}
