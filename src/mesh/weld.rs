//! Exact-position vertex merging. Two vertices are the same vertex when their coordinates
//! are equal as numbers (bit-identical, except that −0.0 and +0.0 — the same point — are
//! merged too). No tolerance: a checker that snaps near points together would hide the
//! very cracks it is meant to find.

use super::Mesh;
use rayon::prelude::*;
use std::borrow::Cow;

/// The key of a position: its coordinates' bits, with −0.0 mapped to +0.0.
fn key(p: &[f64; 3]) -> [u64; 3] {
    p.map(|x| if x == 0.0 { 0 } else { x.to_bits() })
}

/// Merge vertices with equal positions and drop vertices no triangle uses. New vertex
/// numbers follow the order of each position's first use in the input's vertex list, so
/// the result does not depend on the thread count and an already-welded mesh comes back
/// unchanged (apart from unused vertices). Triangles keep their order and winding; a
/// triangle whose corners merge keeps its repeated index (the verifier reports it as
/// degenerate).
pub fn weld(mesh: &Mesh) -> Mesh {
    weld_cow(mesh).into_owned()
}

/// As `weld`, but an input that welding would not change (every vertex used, no two equal
/// positions, no −0.0) comes back borrowed: the verifier of a 200 M-triangle lattice,
/// which is welded by construction, then holds one copy of it instead of two.
pub fn weld_cow(mesh: &Mesh) -> Cow<'_, Mesh> {
    let n = mesh.positions.len();
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let mut order: Vec<u32> = (0..n as u32).filter(|&i| used[i as usize]).collect();
    // Ties broken by index: the first of each run is the smallest original index.
    order.par_sort_unstable_by(|&a, &b| {
        key(&mesh.positions[a as usize])
            .cmp(&key(&mesh.positions[b as usize]))
            .then(a.cmp(&b))
    });
    let all_used = order.len() == n;
    let distinct = order
        .windows(2)
        .all(|w| key(&mesh.positions[w[0] as usize]) != key(&mesh.positions[w[1] as usize]));
    let no_negative_zero = mesh
        .positions
        .iter()
        .all(|p| p.iter().all(|x| *x != 0.0 || x.is_sign_positive()));
    if all_used && distinct && no_negative_zero {
        return Cow::Borrowed(mesh);
    }
    // `rep[i]` = the smallest original index with i's position.
    let mut rep = vec![u32::MAX; n];
    let mut run = 0;
    while run < order.len() {
        let first = order[run];
        let k = key(&mesh.positions[first as usize]);
        let mut end = run;
        while end < order.len() && key(&mesh.positions[order[end] as usize]) == k {
            rep[order[end] as usize] = first;
            end += 1;
        }
        run = end;
    }
    drop(order);
    // Number the representatives in input order.
    let mut new_id = vec![u32::MAX; n];
    let mut positions = Vec::new();
    for i in 0..n {
        if used[i] && rep[i] == i as u32 {
            new_id[i] = positions.len() as u32;
            let p = mesh.positions[i];
            positions.push(p.map(|x| if x == 0.0 { 0.0 } else { x }));
        }
    }
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| new_id[rep[i as usize] as usize]))
        .collect();
    Cow::Owned(Mesh {
        positions,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_equal_positions_and_keeps_near_ones() {
        let m = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [-0.0, 0.0, 0.0],
                [1.0, 1e-300, 0.0],
                [5.0, 5.0, 5.0],
            ],
            triangles: vec![[0, 1, 2], [3, 2, 4]],
        };
        let w = weld(&m);
        assert_eq!(w.positions.len(), 4, "{w:?}");
        assert_eq!(w.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(weld(&w), w);
    }
}
