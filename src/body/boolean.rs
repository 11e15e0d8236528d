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
use boolmesh::prelude::{compute_boolean, Manifold, OpType};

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
    let r = compute_boolean(&ma, &mb, op)?;
    Ok(to_mesh(&r))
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
