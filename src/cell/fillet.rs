//! Graded rows of the node's centroid mesh where the limit surface turns within one row.
//!
//! The node strip (rows 3 and 4) is `NODE_ROW_STEP`·D wide, the connector beyond it about
//! ten times more, at a large angle to the strip at the one-sided nodes (FCC's corner, whose
//! back faces away from all three struts; BCCZ's bent pair). The limit surface is G1 with
//! the tube along the interface (its tangent plane there is the strip's), but it turns from
//! the strip's direction to the connector's within a few strip widths: a fillet whose radius
//! is a small share of D. Its chord error is tiny, so the tolerance never asks for the level
//! that resolves it, and the centroid mesh's first rows straddle it: the measured crease at
//! the interface stayed near the fillet's whole turn under refinement.
//!
//! So the rows next to the rim are graded. In a regular region of the level-k mesh (quads,
//! 4-valent vertices) the limit is the biquadratic B-spline of its vertices, and along the
//! knot line from the centroid of face F to that of its neighbour G across edge e it is
//! the quadratic Bézier (centroid F, midpoint of e, centroid G) — exact limit points, with
//! exact normals from the same patch. A dual edge of a strip quad (two corners one row
//! nearer the rim than the other two) whose curve turns by more than `max_turn` gets the
//! interior points that cut its turn into equal angles; both quads that share it zip their
//! two sides' points, so the mesh stays watertight. Everything else is triangulated as
//! before (`ds::triangulate`), so a node without such a fillet is tessellated unchanged.

use super::ds::{self, Dual, PolyMesh};
use crate::mesh::{cross, dot, norm, sub};
use std::collections::BTreeMap;

/// Most interior points one dual edge gets.
pub const MAX_SPLITS: usize = 16;

/// The dual rows graded, counted from the rim: the fillet sits in the first.
pub const GRADED_LAYERS: u32 = 1;

/// Largest turn (radians) of one graded row, whatever the tolerance.
pub const MAX_ROW_TURN: f64 = 0.35;

/// The largest turn of a graded row at tolerance `tol` and node diameter `d`: √(tol / D)
/// radians (the turn of one chord of a circle of diameter D sampled at a quarter of `tol`
/// per chord, about), at most `MAX_ROW_TURN`; it halves when the tolerance quarters, as the
/// rest of the mesh's creases do.
pub fn max_row_turn(tol: f64, d: f64) -> f64 {
    (tol / d).sqrt().min(MAX_ROW_TURN)
}

fn lerp3(w: [f64; 3], p: [[f64; 3]; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| w[0] * p[0][k] + w[1] * p[1][k] + w[2] * p[2][k])
}

fn mid(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]))
}

fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (la, lb) = (norm(a), norm(b));
    if la == 0.0 || lb == 0.0 {
        return 0.0;
    }
    (dot(a, b) / (la * lb)).clamp(-1.0, 1.0).acos()
}

/// The biquadratic patch along the knot line from face F to face G across their edge
/// (a, b): rows r0 (F's far side), r1 (the edge), r2 (G's far side), each as (a-side,
/// b-side) vertices.
struct KnotLine {
    rows: [[[f64; 3]; 2]; 3],
}

impl KnotLine {
    fn centre(&self, r: usize) -> [f64; 3] {
        mid(self.rows[r][0], self.rows[r][1])
    }
    /// Point and unnormalised normal at t ∈ [0, 1] (t = 0 at F's centroid).
    fn eval(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let w = [0.5 * (1.0 - t) * (1.0 - t), 0.5 + t - t * t, 0.5 * t * t];
        let dw = [t - 1.0, 1.0 - 2.0 * t, t];
        let c = [self.centre(0), self.centre(1), self.centre(2)];
        let d = [0, 1, 2].map(|r| sub(self.rows[r][1], self.rows[r][0]));
        (lerp3(w, c), cross(lerp3(dw, c), lerp3(w, d)))
    }
    /// The u-tangent at t (the Bézier's derivative direction).
    fn tangent(&self, t: f64) -> [f64; 3] {
        let c = [self.centre(0), self.centre(1), self.centre(2)];
        lerp3([t - 1.0, 1.0 - 2.0 * t, t], c)
    }
    /// Parameters in (0, 1) that cut the tangent's turn into equal angles of at most
    /// `max_turn` (none when the whole turn is within it).
    fn splits(&self, max_turn: f64) -> Vec<f64> {
        let (ta, tb) = (self.tangent(0.0), self.tangent(1.0));
        let total = angle(ta, tb);
        if !(total > max_turn) || total >= std::f64::consts::PI - 1e-6 {
            return Vec::new();
        }
        let n = ((total / max_turn).ceil() as usize).min(MAX_SPLITS + 1);
        (1..n)
            .map(|i| {
                // The tangent (1 − t)A + tB turns monotonically from A to B.
                let want = total * i as f64 / n as f64;
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                for _ in 0..60 {
                    let m = 0.5 * (lo + hi);
                    if angle(ta, self.tangent(m)) < want {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                0.5 * (lo + hi)
            })
            .collect()
    }
}

/// The knot line from face `f` to face `g` of `m`, if they share an edge whose two ends
/// are regular (4-valent, all their faces quads) and both faces are quads.
fn knot_line(m: &PolyMesh, regular: &[bool], f: usize, g: usize) -> Option<KnotLine> {
    let (ff, gg) = (&m.faces[f], &m.faces[g]);
    if ff.len() != 4 || gg.len() != 4 {
        return None;
    }
    for i in 0..4 {
        let (a, b) = (ff[i], ff[(i + 1) % 4]);
        let Some(j) = (0..4).find(|&j| gg[j] == b && gg[(j + 1) % 4] == a) else {
            continue;
        };
        if !(regular[a as usize] && regular[b as usize]) {
            return None;
        }
        let p = |v: u32| m.pos[v as usize];
        // F = [a, b, b', a'], G = [b, a, a'', b''].
        return Some(KnotLine {
            rows: [
                [p(ff[(i + 3) % 4]), p(ff[(i + 2) % 4])],
                [p(a), p(b)],
                [p(gg[(j + 2) % 4]), p(gg[(j + 3) % 4])],
            ],
        });
    }
    None
}

/// A graded vertex: it moves by the placement's moves of its chain's two ends mixed by
/// `weight` (toward `ends[1]`). A row a tiny share of its neighbours' size cannot take its
/// own area-weighted offset along its own normal: across a fillet tighter than the offset
/// the normals fan out, and the offsets of its two sides would tilt or fold it (`place`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Graded {
    pub vertex: u32,
    pub ends: [u32; 2],
    pub weight: f64,
}

/// Appends the node's triangles (mesh vertex ids through `map`) to `tris`, grading strip
/// quads near the rim; new vertices go to `pos`, their exact normals to `normals`. Returns
/// the graded vertices.
pub fn triangulate_node(
    mk: &PolyMesh,
    dual: &Dual,
    map: &[u32],
    max_turn: f64,
    pos: &mut Vec<[f64; 3]>,
    normals: &mut Vec<(u32, [f64; 3])>,
    tris: &mut Vec<[u32; 3]>,
) -> Vec<Graded> {
    let mut graded = Vec::new();
    let layer = layers(dual);
    // Strip quads, rotated so corners 0, 1 are one layer nearer the rim than 2, 3.
    let strip: Vec<Option<[u32; 4]>> = dual.polys.iter().map(|p| strip_quad(p, &layer)).collect();
    let mut cross_uses: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for q in strip.iter().flatten() {
        for (a, b) in [(q[0], q[3]), (q[1], q[2])] {
            *cross_uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let regular: Vec<bool> = ds::vertex_cycles(mk)
        .iter()
        .map(|c| {
            c.as_ref().is_some_and(|c| {
                c.len() == 4 && c.iter().all(|&(f, _)| mk.faces[f as usize].len() == 4)
            })
        })
        .collect();
    // Per refined dual edge (lower, higher face): its interior vertices from lower to higher.
    let mut points: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for (&(a, b), &uses) in &cross_uses {
        if uses != 2 {
            continue;
        }
        let Some(k) = knot_line(mk, &regular, a as usize, b as usize) else {
            continue;
        };
        let ts = k.splits(max_turn);
        if ts.is_empty() {
            continue;
        }
        let ids: Vec<u32> = ts
            .iter()
            .map(|&t| {
                let (p, n) = k.eval(t);
                pos.push(p);
                let id = (pos.len() - 1) as u32;
                let l = norm(n);
                normals.push((id, if l > 0.0 { n.map(|x| x / l) } else { n }));
                id
            })
            .collect();
        // The placement's weight: the square of each point's share of the chain's length
        // from a (the rim side). The fillet's rows are thinnest at the rim, where the
        // normals turn fastest: the mix must stay near the rim's move there, or the
        // ends' different moves tilt those rows (a linear share kept ~20° at L/200).
        let ends = [map[a as usize], map[b as usize]];
        let mut run = vec![0.0];
        let mut prev = ends[0];
        for &v in ids.iter().chain(std::iter::once(&ends[1])) {
            let l = norm(sub(pos[v as usize], pos[prev as usize]));
            run.push(run[run.len() - 1] + l);
            prev = v;
        }
        let total = run[run.len() - 1];
        for (q, &v) in ids.iter().enumerate() {
            let s = if total > 0.0 { run[q + 1] / total } else { 0.5 };
            let weight = s * s;
            graded.push(Graded {
                vertex: v,
                ends,
                weight,
            });
        }
        points.insert((a, b), ids);
    }
    // The chain of mesh ids from dual vertex a to b (ends included).
    let chain = |a: u32, b: u32| -> Vec<u32> {
        let mut c = vec![map[a as usize]];
        if let Some(ids) = points.get(&(a.min(b), a.max(b))) {
            if a < b {
                c.extend(ids.iter().copied());
            } else {
                c.extend(ids.iter().rev().copied());
            }
        }
        c.push(map[b as usize]);
        c
    };
    for (poly, q) in dual.polys.iter().zip(&strip) {
        match q {
            Some(q) if has_points(&points, q) => {
                zip(pos, &chain(q[0], q[3]), &chain(q[1], q[2]), tris)
            }
            _ => {
                let ids: Vec<u32> = poly.iter().map(|&f| map[f as usize]).collect();
                ds::triangulate(pos, &ids, tris);
            }
        }
    }
    graded
}

fn has_points(points: &BTreeMap<(u32, u32), Vec<u32>>, q: &[u32; 4]) -> bool {
    [(q[0], q[3]), (q[1], q[2])]
        .iter()
        .any(|&(a, b)| points.contains_key(&(a.min(b), a.max(b))))
}

/// Ccw quad strip between chains `l` (from corner 0 to 3) and `r` (from corner 1 to 2):
/// advance the side whose new diagonal is shorter.
fn zip(pos: &[[f64; 3]], l: &[u32], r: &[u32], tris: &mut Vec<[u32; 3]>) {
    let d = |a: u32, b: u32| norm(sub(pos[a as usize], pos[b as usize]));
    let (mut i, mut j) = (0, 0);
    while i + 1 < l.len() || j + 1 < r.len() {
        let adv_r = if i + 1 == l.len() {
            true
        } else if j + 1 == r.len() {
            false
        } else {
            d(l[i], r[j + 1]) <= d(r[j], l[i + 1])
        };
        if adv_r {
            tris.push([l[i], r[j], r[j + 1]]);
            j += 1;
        } else {
            tris.push([l[i], r[j], l[i + 1]]);
            i += 1;
        }
    }
}

/// Dual vertices by edge distance from the rim (rim: 0; unreached: `u32::MAX`).
fn layers(dual: &Dual) -> Vec<u32> {
    let n = dual.pos.len();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for p in &dual.polys {
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
    }
    let mut layer = vec![u32::MAX; n];
    let mut queue: std::collections::VecDeque<u32> = (0..n as u32)
        .filter(|&f| dual.on_boundary[f as usize])
        .collect();
    for &f in &queue {
        layer[f as usize] = 0;
    }
    while let Some(f) = queue.pop_front() {
        for &g in &adj[f as usize] {
            if layer[g as usize] == u32::MAX {
                layer[g as usize] = layer[f as usize] + 1;
                queue.push_back(g);
            }
        }
    }
    layer
}

/// A quad with two consecutive corners in layer l and the other two in l + 1, rotated to
/// start at the first of the nearer pair.
fn strip_quad(p: &[u32], layer: &[u32]) -> Option<[u32; 4]> {
    if p.len() != 4 {
        return None;
    }
    let l = |k: usize| layer[p[k % 4] as usize];
    (0..4).find_map(|s| {
        let near = l(s);
        (near < GRADED_LAYERS && l(s + 1) == near && l(s + 2) == near + 1 && l(s + 3) == near + 1)
            .then(|| [p[s], p[(s + 1) % 4], p[(s + 2) % 4], p[(s + 3) % 4]])
    })
}
