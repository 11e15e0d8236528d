//! Mesh Booleans through `boolmesh` (a pure-Rust port of Manifold's algorithm: symbolic
//! perturbation makes every intersection decision consistent, so the result of two
//! closed manifolds is a closed manifold), wrapped for `Mesh`.
//!
//! Two things are added here. (1) Canonical order: boolmesh keeps some intermediate
//! results in a hash map with a per-process random seed, so the order of its output
//! triangles (not the geometry) can differ between runs; `canonical` renumbers vertices
//! by position and sorts triangles, so the same inputs give the same bytes. (2) Errors
//! are strings naming the operand, never panics.
//!
//! Input positions are carried through bit for bit: a vertex no cut touches comes out with
//! the bits it went in with (the cut module relies on this to weld the band back).

use crate::mesh::Mesh;
use boolmesh::prelude::{compute_boolean_triangles, Manifold, OpType};

/// A Boolean operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Union,
    Difference,
    Intersection,
}

/// `mesh` as a boolmesh manifold (`what` names it in the error).
pub fn manifold(mesh: &Mesh, what: &str) -> Result<Manifold, String> {
    let pos: Vec<f64> = mesh.positions.iter().flatten().copied().collect();
    let idx: Vec<usize> = mesh
        .triangles
        .iter()
        .flatten()
        .map(|&i| i as usize)
        .collect();
    Manifold::new(&pos, &idx).map_err(|e| format!("{what}: {e}"))
}

/// The mesh of a manifold, in canonical order.
pub fn to_mesh(m: &Manifold) -> Mesh {
    let positions = m.ps.iter().map(|p| [p.x, p.y, p.z]).collect();
    let triangles =
        m.hs.chunks(3)
            .filter(|t| t.len() == 3 && t.iter().all(|h| h.tail < m.ps.len()))
            .map(|t| [t[0].tail as u32, t[1].tail as u32, t[2].tail as u32])
            .collect();
    canonical(&Mesh {
        positions,
        triangles,
    })
}

/// `a op b` at boolmesh's own precision (1e-12 of the operands' size).
pub fn boolean(a: &Mesh, b: &Mesh, op: Op) -> Result<Mesh, String> {
    boolean_eps(a, b, op, None)
}

/// `a op b`; with `eps`, new edges shorter than it are collapsed and triangles flatter than
/// it swapped away (Manifold's tolerance): a result whose coordinates are then rounded to a
/// grid finer than `eps` (f32) keeps no sliver that the rounding could fold.
pub fn boolean_eps(a: &Mesh, b: &Mesh, op: Op, eps: Option<f64>) -> Result<Mesh, String> {
    let mut ma = manifold(a, "first operand")?;
    let mut mb = manifold(b, "second operand")?;
    if let Some(e) = eps {
        for m in [&mut ma, &mut mb] {
            m.eps = m.eps.max(e);
            m.tol = m.tol.max(e);
        }
    }
    let op = match op {
        Op::Union => OpType::Add,
        Op::Difference => OpType::Subtract,
        Op::Intersection => OpType::Intersect,
    };
    let (ps, tris) = compute_boolean_triangles(&ma, &mb, op)?;
    let mesh = Mesh {
        positions: ps.iter().map(|p| [p.x, p.y, p.z]).collect(),
        triangles: tris
            .iter()
            .filter(|t| t.iter().all(|&v| v < ps.len()))
            .map(|t| t.map(|v| v as u32))
            .collect(),
    };
    if !closed_manifold(&mesh) {
        return Err("the result is not a closed manifold".into());
    }
    Ok(canonical(&mesh))
}

/// Whether every directed edge of `m` is used once and its reverse once (what boolmesh
/// checks of a manifold it builds; the result is taken as triangles without building one).
fn closed_manifold(m: &Mesh) -> bool {
    let mut e: Vec<u64> = m
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k] as u64) << 32 | t[(k + 1) % 3] as u64))
        .collect();
    e.sort_unstable();
    let unique = e.windows(2).all(|w| w[0] != w[1]);
    let paired = e
        .iter()
        .all(|&d| d >> 32 != d & 0xffff_ffff && e.binary_search(&d.rotate_right(32)).is_ok());
    unique && paired
}

fn key(p: &[f64; 3]) -> [u64; 3] {
    // Order by value (total order on the bits of non-negative-normalised floats).
    p.map(|x| {
        let x = if x == 0.0 { 0.0 } else { x };
        let b = x.to_bits();
        if b >> 63 == 1 {
            !b
        } else {
            b | 1 << 63
        }
    })
}

/// Unused vertices dropped, vertices merged by exact position and numbered in position
/// order, each triangle rotated to start at its smallest vertex, triangles sorted.
pub fn canonical(m: &Mesh) -> Mesh {
    let mut used: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    let mut order = used.clone();
    order.sort_by(|&a, &b| {
        key(&m.positions[a as usize])
            .cmp(&key(&m.positions[b as usize]))
            .then(a.cmp(&b))
    });
    let mut map = vec![u32::MAX; m.positions.len()];
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(order.len());
    let mut last: Option<[u64; 3]> = None;
    for &v in &order {
        let k = key(&m.positions[v as usize]);
        if last != Some(k) {
            positions.push(m.positions[v as usize]);
            last = Some(k);
        }
        map[v as usize] = positions.len() as u32 - 1;
    }
    let mut triangles: Vec<[u32; 3]> = m
        .triangles
        .iter()
        .map(|t| {
            let t = t.map(|i| map[i as usize]);
            let r = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
            [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
        })
        .collect();
    triangles.sort_unstable();
    Mesh {
        positions,
        triangles,
    }
}

/// Needles flipped away: a triangle whose apex lies within `eps` of its longest edge (and
/// projects inside it) is a sliver the Booleans' own swap left behind — it can be folded
/// over its neighbour (a 180° crease), and rounding to f32 can flip it. The longest edge
/// is flipped with the triangle across it, so the two become the two halves of that
/// neighbour split at the apex: the same surface to within `eps`, no vertex moved.
/// A flip is made only where the edge has exactly two triangles, the new edge is not in
/// the mesh already, no vertex is `frozen`, and both new triangles are thicker than `eps`.
/// Triangles are visited in index order, so the result depends on the input alone.
/// Returns the number of flips.
pub fn swap_needles(m: &mut Mesh, eps: f64, frozen: &dyn Fn(u32) -> bool) -> usize {
    flip_needles(m, &|h, _| h < eps, &|h, _| h > eps, frozen)
}

/// Degenerate fans flipped away: where the Booleans triangulate a face whose boundary has
/// collinear vertices (a skin's edge subdivided finely), one edge can span several of them,
/// stitched by a fan of triangles of zero area, which the verifier counts as degenerate and
/// as crossing their neighbours. Such a triangle (zero area once rounded to f32, apex
/// inside its longest edge) is flipped as `swap_needles` flips a needle, but the new
/// triangles need only be thicker than `floor` (a few f32 units of the largest coordinate)
/// and not degenerate once rounded: the triangle across a fan's first needle is often a
/// sliver itself. Each flip hands the next needle of the fan a thick neighbour, so passes
/// are repeated (at most `PASSES`) until one flips nothing. Returns the number of flips.
pub fn swap_degenerate(m: &mut Mesh, floor: f64, frozen: &dyn Fn(u32) -> bool) -> usize {
    const PASSES: usize = 16;
    let flat = |t: [[f64; 3]; 3]| {
        let [a, b, c] = t.map(|p| p.map(|x| x as f32 as f64));
        crate::verify::exact::is_collinear(a, b, c)
    };
    let mut flips = 0;
    for _ in 0..PASSES {
        let n = flip_needles(m, &|_, t| flat(t), &|h, t| h > floor && !flat(t), frozen);
        flips += n;
        if n == 0 {
            break;
        }
    }
    flips
}

/// One pass of flips (see `swap_needles`): a triangle is a needle when its apex projects
/// inside its longest edge and `needle(height, points)` holds; the flip is made when both
/// new triangles pass `thick(smallest height, points)`.
fn flip_needles(
    m: &mut Mesh,
    needle_if: &dyn Fn(f64, [[f64; 3]; 3]) -> bool,
    thick_if: &dyn Fn(f64, [[f64; 3]; 3]) -> bool,
    frozen: &dyn Fn(u32) -> bool,
) -> usize {
    use crate::mesh::{cross, dot, sub};
    use std::collections::HashMap;
    let norm = |a: [f64; 3]| dot(a, a).sqrt();
    // Distance of `r` from the line p–q, and where it projects on it (0 at p, 1 at q).
    let height = |p: [f64; 3], q: [f64; 3], r: [f64; 3]| {
        let e = sub(q, p);
        let l2 = dot(e, e);
        if l2 == 0.0 {
            return (0.0, -1.0);
        }
        (
            norm(cross(e, sub(r, p))) / l2.sqrt(),
            dot(sub(r, p), e) / l2,
        )
    };
    // The longest edge p→q (in t's order) and the apex r of triangle t, and whether t is a
    // needle: r projecting inside p–q, `needle_if` true.
    let needle = |m: &Mesh, t: usize| -> Option<(u32, u32, u32)> {
        let tri = m.triangles[t];
        let pos = |v: u32| m.positions[v as usize];
        let len = |i: usize| norm(sub(pos(tri[(i + 1) % 3]), pos(tri[i])));
        let k = (0..3)
            .max_by(|&i, &j| len(i).total_cmp(&len(j)))
            .unwrap_or(0);
        let (p, q, r) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
        let (h, along) = height(pos(p), pos(q), pos(r));
        (along > 0.0 && along < 1.0 && needle_if(h, [pos(p), pos(q), pos(r)])).then_some((p, q, r))
    };
    // The edge map is built only once a needle is found.
    let Some(first) = (0..m.triangles.len()).find(|&t| needle(m, t).is_some()) else {
        return 0;
    };
    let mut edges: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut flips = 0;
    for t in first..m.triangles.len() {
        let Some((p, q, r)) = needle(m, t) else {
            continue;
        };
        let pos = |v: u32| m.positions[v as usize];
        let key = (p.min(q), p.max(q));
        let Some(pair) = edges.get(&key).filter(|v| v.len() == 2) else {
            continue;
        };
        let u = if pair[0] == t { pair[1] } else { pair[0] };
        let ut = m.triangles[u];
        // u holds q→p; s is its third vertex.
        let Some(j) = (0..3).find(|&j| ut[j] == q && ut[(j + 1) % 3] == p) else {
            continue;
        };
        let s = ut[(j + 2) % 3];
        if s == r || [p, q, r, s].iter().any(|&v| frozen(v)) {
            continue;
        }
        let new_key = (r.min(s), r.max(s));
        if edges.contains_key(&new_key) {
            continue;
        }
        let (a, b) = ([r, p, s], [r, s, q]);
        let thick = |t: [u32; 3]| {
            let h = (0..3)
                .map(|i| height(pos(t[i]), pos(t[(i + 1) % 3]), pos(t[(i + 2) % 3])).0)
                .fold(f64::INFINITY, f64::min);
            thick_if(h, t.map(pos))
        };
        if !thick(a) || !thick(b) {
            continue;
        }
        // Edges: p–q goes and r–s comes; t keeps r–p and takes p–s from u, u keeps s–q
        // and takes q–r from t.
        edges.remove(&key);
        edges.insert(new_key, vec![t, u]);
        for (e, from, to) in [((p, s), u, t), ((q, r), t, u)] {
            if let Some(v) = edges.get_mut(&(e.0.min(e.1), e.0.max(e.1))) {
                for x in v.iter_mut().filter(|x| **x == from) {
                    *x = to;
                }
            }
        }
        m.triangles[t] = a;
        m.triangles[u] = b;
        flips += 1;
    }
    flips
}

#[cfg(test)]
mod needle_tests {
    use super::*;
    use crate::mesh::{cross, dot, sub};

    /// A unit square A B C D whose diagonal A–C carries a needle (A, C, m) with m within
    /// 1e-9 of it, on the folded side: the flip turns the needle and (A, B, C) into the two
    /// halves of that triangle at m; the signed area (the surface) is the same, and every
    /// triangle is now thicker than the tolerance. A frozen vertex blocks the flip.
    #[test]
    fn a_folded_needle_is_flipped_into_its_neighbour() {
        let square = |fold: f64| Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.5 + fold, 0.5 - fold, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 4], [4, 2, 3], [0, 4, 3]],
        };
        let area = |m: &Mesh| -> f64 {
            (0..m.triangles.len())
                .map(|t| {
                    let [a, b, c] = m.triangle_points(t);
                    cross(sub(b, a), sub(c, a))[2] / 2.0
                })
                .sum()
        };
        let mut m = square(1e-9);
        let before = area(&m);
        assert_eq!(swap_needles(&mut m, 1e-6, &|_| false), 1);
        assert!((area(&m) - before).abs() < 1e-15);
        for t in 0..m.triangles.len() {
            let [a, b, c] = m.triangle_points(t);
            let twice = cross(sub(b, a), sub(c, a));
            assert!(
                twice[2] > 0.0,
                "triangle {t} {:?} is folded",
                m.triangles[t]
            );
            assert!(dot(twice, twice).sqrt() > 1e-6);
        }
        let mut frozen = square(1e-9);
        assert_eq!(swap_needles(&mut frozen, 1e-6, &|v| v == 4), 0);
        // A triangle thicker than the tolerance is left alone.
        let mut thick = square(1e-3);
        assert_eq!(swap_needles(&mut thick, 1e-6, &|_| false), 0);
    }

    /// A face whose edge a0–Q is spanned by one triangle above it (apex s, a sliver of
    /// 2e-3) and stitched below to the collinear a1, a2, a3 by a fan of three zero-area
    /// triangles: `swap_needles` at a tolerance the flips' new triangles do not clear
    /// leaves it; `swap_degenerate` flips the whole fan away (one flip hands the next
    /// needle a thick neighbour), every triangle is then counter-clockwise with non-zero
    /// area, and the area is the same.
    #[test]
    fn a_degenerate_fan_is_flipped_away() {
        let fan = || Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],    // a0
                [0.01, 0.0, 0.0],   // a1
                [0.02, 0.0, 0.0],   // a2
                [0.03, 0.0, 0.0],   // a3
                [0.04, 0.0, 0.0],   // Q
                [0.02, 0.002, 0.0], // s
                [0.02, -1.0, 0.0],  // b
            ],
            triangles: vec![
                [0, 4, 5],
                [0, 1, 4],
                [1, 2, 4],
                [2, 3, 4],
                [0, 6, 1],
                [1, 6, 2],
                [2, 6, 3],
                [3, 6, 4],
            ],
        };
        let z_area = |m: &Mesh, t: usize| {
            let [a, b, c] = m.triangle_points(t);
            cross(sub(b, a), sub(c, a))[2] / 2.0
        };
        let total = |m: &Mesh| (0..m.triangles.len()).map(|t| z_area(m, t)).sum::<f64>();
        let mut m = fan();
        assert_eq!(swap_needles(&mut m, 1.5e-3, &|_| false), 0);
        let before = total(&m);
        assert_eq!(swap_degenerate(&mut m, 1e-6, &|_| false), 3);
        assert!((total(&m) - before).abs() < 1e-15);
        for t in 0..m.triangles.len() {
            assert!(z_area(&m, t) > 1e-9, "triangle {t} {:?}", m.triangles[t]);
        }
        // Nothing left to flip; a frozen apex blocks every flip.
        assert_eq!(swap_degenerate(&mut m, 1e-6, &|_| false), 0);
        let mut frozen = fan();
        assert_eq!(swap_degenerate(&mut frozen, 1e-6, &|v| v == 4), 0);
    }
}
