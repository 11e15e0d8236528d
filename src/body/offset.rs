//! The offset of a closed, oriented, self-intersection-free triangle mesh by a signed
//! distance `d` (outward for d > 0), meshed within a tolerance on a chosen side of the
//! exact offset surface.
//!
//! Let `u` be the distance to the input surface `M`. The exact offset solid is the set of
//! points inside `M` at depth at least |d| (d < 0), or the solid of `M` with every point
//! within d of it (d > 0); its surface is the level `u = |d|` on the side of `M` that `d`
//! names. `Fit::Inner` asks for a mesh inside that solid, `Fit::Outer` for one containing
//! it, either within `tol`: every point of the output lies on the `d` side of `M` with `u`
//! in the *allowed band* — `[|d|, |d| + tol]` for an inward Inner offset (a skin built on
//! it is at least t and at most t + tol thick), `[|d| − tol, |d|]` inward Outer,
//! `[d − tol, d]` outward Inner, `[d, d + tol]` outward Outer.
//!
//! Method: the level `u = c` (c just above the band's low end, see below) is contoured by
//! marching tetrahedra on the Freudenthal (Kuhn) subdivision of a cubic grid of spacing
//! `h`. Each cube is split into six tetrahedra along its main diagonal, the same way in
//! every cube, so neighbouring pieces share their crossing points and the result is closed
//! and manifold by construction; pieces lie in disjoint tetrahedra, so it has no
//! self-intersections. Output vertices are placed on tetrahedron edges where `u = c`
//! (regula falsi on exact point–triangle distances). Only the band of the grid near the
//! level is evaluated: boxes of nodes are split recursively while the distance at their
//! centre, ± their half-diagonal, may reach `c` (`u` is 1-Lipschitz), so the work and the
//! triangle count grow with the offset's area over h².
//!
//! Guarantee, checked on every output triangle before it is returned (a failed check
//! refines the grid, up to a cell budget): with `x_k` the corners, `u_k` their exact
//! distances, `g_k` the vectors from their closest points and `L` the longest edge,
//! - `u² ≥ min u_k² − L²/3` on the triangle, because `u² − |p|²` is concave (a minimum of
//!   functions affine in `p`), so this side is second order in the triangle's size; `c` is
//!   chosen with `c² = lo² + h²` (triangles of a tetrahedron of spacing h have L ≤ h√3);
//! - `u² ≤ Σμ_k |p − q_k|² ≤ max u_k² + L²/3 + ½ Σ_{j<k} max(0, (x_j − x_k)·(g_k − g_j))`
//!   (μ the barycentric coordinates), and `u ≤ max_k dist(x_k, t)` for a corner's closest
//!   input triangle `t` (distance to a triangle is convex); the smaller bound is used. Only
//!   at creases of the offset surface (inward at convex edges of `M`, outward at concave
//!   ones) is this side first order in h, which is what makes the grid fine there;
//! - a positive lower bound means the triangle does not meet `M`, so it stays on the side
//!   of its corners, each tested exactly (`winding`).
//!
//! Decimation (`decimate`): the contour has triangles of the grid's size everywhere, most
//! of them on flat or gently curved parts where the band allows far larger ones. Half-edge
//! collapses merge vertices while every moved triangle stays proven in the band by the
//! same bounds, the surface stays a 2-manifold and no triangle turns over. Collapses do
//! not see two sheets of the surface meeting, so the decimated mesh is kept only when the
//! verifier passes it (else the contour is returned, which is correct by construction).
//!
//! Deterministic: every parallel step collects in a fixed order, candidates are reduced
//! by (distance, triangle number), and vertices are numbered by their sorted edge keys.

use super::shapes::Fit;
use super::winding::InsideTest;
use crate::mesh::{dot, norm, sub, Mesh};
use crate::verify::bvh::TriangleBvh;
use crate::verify::distance::{closest_between_triangles, closest_on_triangle};
use rayon::prelude::*;
use std::fmt;

mod decimate;
mod refine;
mod shallower;

pub use shallower::shallower;

/// Cubes per block side: a block's nodes are evaluated together.
const BLOCK: usize = 8;
/// The largest number of surface cells (estimated from the area) an offset may use.
pub const MAX_CELLS: f64 = 2e7;
/// How many times a failed check may refine the grid.
const ATTEMPTS: usize = 6;
/// Grid refinement per attempt.
const REFINE: f64 = 1.5;

/// Why an offset has no mesh.
#[derive(Clone, Debug, PartialEq)]
pub enum OffsetError {
    /// The offset solid is empty (an inward offset deeper than half the part).
    Empty,
    /// The grid the tolerance needs is too fine for the offset's size.
    TooFine { cells: f64 },
    /// The tolerance could not be met within the refinement budget.
    NotMet { worst: f64 },
    /// Bad arguments (non-finite, non-positive tolerance, empty mesh).
    Input(String),
}

impl fmt::Display for OffsetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OffsetError::Empty => write!(f, "the offset surface is empty"),
            OffsetError::TooFine { cells } => write!(
                f,
                "the offset needs about {cells:.2e} grid cells (limit {MAX_CELLS:.0e}): \
                 the distance is too large for the tolerance"
            ),
            OffsetError::NotMet { worst } => write!(
                f,
                "the offset could not be meshed within the tolerance (worst deviation \
                 {worst:.3e} mm past the band)"
            ),
            OffsetError::Input(s) => write!(f, "{s}"),
        }
    }
}

/// What an offset took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OffsetStats {
    /// The grid spacing used, mm.
    pub spacing: f64,
    /// Grids tried.
    pub attempts: usize,
    pub band_blocks: usize,
    /// Triangles of the contour, and of the result after decimation.
    pub contour_triangles: usize,
    pub triangles: usize,
    /// The band `[lo, hi]` of distances every output point is proven to lie in.
    pub proven: [f64; 2],
}

/// The mesh of the offset of `mesh` by `d`, within `tol` on the `fit` side.
pub fn offset(mesh: &Mesh, d: f64, tol: f64, fit: Fit) -> Result<Mesh, OffsetError> {
    offset_with_stats(mesh, d, tol, fit).map(|(m, _)| m)
}

/// [`offset`] with what it took.
pub fn offset_with_stats(
    mesh: &Mesh,
    d: f64,
    tol: f64,
    fit: Fit,
) -> Result<(Mesh, OffsetStats), OffsetError> {
    if !(d.is_finite() && tol.is_finite() && tol > 0.0) {
        return Err(OffsetError::Input(format!(
            "offset {d} mm within {tol} mm: the distance must be finite and the tolerance positive"
        )));
    }
    let Some(bbox) = mesh.bbox().filter(|_| !mesh.triangles.is_empty()) else {
        return Err(OffsetError::Input("offset of an empty mesh".into()));
    };
    if d == 0.0 {
        return Ok((mesh.clone(), OffsetStats::default()));
    }
    let (lo, hi) = band(d, tol, fit);
    let field = Field::new(mesh);
    let area = mesh.area();
    // The grid must be fine enough that an edge never spans both sides of M at the level
    // (h√3 < c) and that the smooth-region bounds fit in the band. Creases need h of about
    // the tolerance (an inward offset has them at every convex edge): first a grid fitted
    // to the smooth parts, refined locally where triangles are not proven (`refine`); if
    // that does not settle, uniform grids fine enough for the creases.
    let smooth = (0.5 * lo).min(0.6 * (hi * hi - lo * lo).sqrt());
    let crease = if d < 0.0 { 1.0 / REFINE } else { 1.0 };
    let mut h = smooth.min(crease * tol);
    let budget = |h: f64| -> Result<(), OffsetError> {
        let reach = (area.sqrt() + 4.0 * d.max(0.0)).powi(2);
        let cells = 3.0 * reach / (h * h);
        if cells > MAX_CELLS || !cells.is_finite() {
            return Err(OffsetError::TooFine { cells });
        }
        Ok(())
    };
    if smooth > h && budget(smooth).is_ok() {
        let grid = Grid::new(bbox, d, tol, smooth, (lo, hi));
        let cont = contour(&field, &grid);
        if cont.triangles.is_empty() {
            return Err(OffsetError::Empty);
        }
        let blocks = cont.blocks;
        let contour_triangles = cont.triangles.len();
        let mut verts = cont.verts;
        let grid_verts = verts.len();
        let refined = refine::refine(
            &field,
            &mut verts,
            cont.triangles,
            (lo, hi),
            (grid.c, grid.near_in),
            2 * contour_triangles,
        );
        if let Some(tris) = refined {
            let exact = verts.len() == grid_verts;
            if let Some((out, tris)) = settle(&field, &verts, &tris, (lo, hi), exact) {
                let stats = OffsetStats {
                    spacing: smooth,
                    attempts: 1,
                    band_blocks: blocks,
                    contour_triangles,
                    triangles: out.triangles.len(),
                    proven: proven(&field, &verts, &tris, (lo, hi)),
                };
                return Ok((out, stats));
            }
        }
    }
    let mut worst = f64::INFINITY;
    for attempt in 1..=ATTEMPTS {
        budget(h)?;
        let grid = Grid::new(bbox, d, tol, h, (lo, hi));
        let cont = contour(&field, &grid);
        if cont.triangles.is_empty() {
            return Err(OffsetError::Empty);
        }
        let proven_band = proven(&field, &cont.verts, &cont.triangles, (lo, hi));
        let excess = (lo - proven_band[0]).max(proven_band[1] - hi);
        if excess <= 0.0 {
            let contour_triangles = cont.triangles.len();
            let Some((out, tris)) = settle(&field, &cont.verts, &cont.triangles, (lo, hi), true)
            else {
                return Err(OffsetError::NotMet { worst: 0.0 });
            };
            let stats = OffsetStats {
                spacing: h,
                attempts: attempt,
                band_blocks: cont.blocks,
                contour_triangles,
                triangles: out.triangles.len(),
                proven: proven(&field, &cont.verts, &tris, (lo, hi)),
            };
            return Ok((out, stats));
        }
        worst = excess;
        h /= REFINE;
    }
    Err(OffsetError::NotMet { worst })
}

/// Times a decimation is redone with more vertices frozen before it is given up.
const FREEZE_TRIES: usize = 3;

/// The mesh of `tris` with fewer triangles where the band allows (`decimate`), kept only if
/// the verifier passes it: collapses keep every triangle in the band, but only the verifier
/// sees sheets that meet. Where it finds crossing triangles, the contour's vertices near
/// them are frozen and the decimation redone. Failing that, the undecimated mesh, which is
/// correct by construction when `exact` (a grid contour) and otherwise only if it verifies.
fn settle(
    field: &Field,
    verts: &[Vertex],
    tris: &[[u32; 3]],
    band: (f64, f64),
    exact: bool,
) -> Option<(Mesh, Vec<[u32; 3]>)> {
    let mut frozen = vec![false; verts.len()];
    for _ in 0..FREEZE_TRIES {
        let fewer = decimate::decimate(field, verts, tris, band, &frozen);
        let m = compact(verts, &fewer);
        let v = crate::verify::verify(&m, None);
        if v.verify.passed {
            return Some((m, fewer));
        }
        let boxes: Vec<[[f64; 3]; 2]> = v
            .self_intersection_sample
            .iter()
            .flat_map(|&(a, b)| [a, b])
            .filter_map(|t| fewer.get(t as usize))
            .map(|t| grown_box(t.map(|i| verts[i as usize].x)))
            .collect();
        let Some(all) = boxes.iter().copied().reduce(|a, b| {
            [
                std::array::from_fn(|k| a[0][k].min(b[0][k])),
                std::array::from_fn(|k| a[1][k].max(b[1][k])),
            ]
        }) else {
            break;
        };
        let within =
            |p: [f64; 3], b: &[[f64; 3]; 2]| (0..3).all(|k| b[0][k] <= p[k] && p[k] <= b[1][k]);
        for (f, v) in frozen.iter_mut().zip(verts) {
            if within(v.x, &all) && boxes.iter().any(|b| within(v.x, b)) {
                *f = true;
            }
        }
    }
    let m = compact(verts, tris);
    (exact || crate::verify::verify(&m, None).verify.passed).then(|| (m, tris.to_vec()))
}

/// The box of a triangle grown by its longest edge on every side.
fn grown_box(t: [[f64; 3]; 3]) -> [[f64; 3]; 2] {
    let l = (0..3)
        .map(|k| norm(sub(t[k], t[(k + 1) % 3])))
        .fold(0.0, f64::max);
    [
        std::array::from_fn(|k| t[0][k].min(t[1][k]).min(t[2][k]) - l),
        std::array::from_fn(|k| t[0][k].max(t[1][k]).max(t[2][k]) + l),
    ]
}

/// The allowed band of distances `[lo, hi]` (see the module doc), narrowed so that its low
/// end is at least half its high end (the grid then need not resolve the surface itself).
fn band(d: f64, tol: f64, fit: Fit) -> (f64, f64) {
    let a = d.abs();
    let (lo, hi) = match (d < 0.0, fit) {
        (true, Fit::Inner) | (false, Fit::Outer) => (a, a + tol),
        (true, Fit::Outer) | (false, Fit::Inner) => ((a - tol).max(0.0), a),
    };
    (lo.max(0.5 * hi), hi)
}

/// The level contoured in the band `[lo, hi]` on a grid of spacing h: above the sagitta
/// of the grid's triangles on the low side (`c² ≥ lo² + h²`), a little way into the band
/// so that larger triangles fit after decimation, most of the band left for creases.
fn level(lo: f64, hi: f64, h: f64) -> f64 {
    (lo * lo + 1.02 * h * h).sqrt().max(lo + 0.3 * (hi - lo))
}

/// The input surface prepared for distance and inside queries.
struct Field {
    tris: Vec<[[f64; 3]; 3]>,
    bvh: TriangleBvh,
    inside: InsideTest,
}

/// A closest point: distance, the point, the triangle.
#[derive(Clone, Copy, Debug)]
struct Closest {
    u: f64,
    q: [f64; 3],
    t: u32,
}

impl Field {
    fn new(mesh: &Mesh) -> Field {
        let n = mesh.triangles.len();
        Field {
            tris: (0..n).map(|t| mesh.triangle_points(t)).collect(),
            bvh: TriangleBvh::build(mesh, (0..n as u32).collect(), 0.0),
            inside: InsideTest::new(mesh),
        }
    }

    /// The closest point of the surface within `r` of `p`, if any (ties: lowest triangle).
    fn closest(&self, p: [f64; 3], r: f64) -> Option<Closest> {
        let query = [p.map(|x| x - r), p.map(|x| x + r)];
        let mut best: Option<Closest> = None;
        self.bvh.for_each_candidate(query, |t| {
            let q = closest_on_triangle(p, self.tris[t as usize]);
            let u = norm(sub(p, q));
            let better = match best {
                None => u <= r,
                Some(b) => u < b.u || (u == b.u && t < b.t),
            };
            if better {
                best = Some(Closest { u, q, t });
            }
            true
        });
        best
    }

    /// The least distance from the triangle `t` (which must not meet the surface) to the
    /// surface, or `r` if that is less.
    fn least_distance(&self, t: [[f64; 3]; 3], r: f64) -> f64 {
        let mut lo = t[0];
        let mut hi = t[0];
        for p in &t[1..] {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut best = r;
        self.bvh
            .for_each_candidate([lo.map(|x| x - r), hi.map(|x| x + r)], |i| {
                let (p, q) = closest_between_triangles(t, self.tris[i as usize]);
                best = best.min(norm(sub(p, q)));
                true
            });
        best
    }

    fn is_inside(&self, p: [f64; 3]) -> bool {
        self.inside.winding(p).is_some_and(|w| w != 0)
    }
}

/// The contouring grid: nodes `origin + h·(i, j, k)`, in blocks of `BLOCK` cubes.
struct Grid {
    origin: [f64; 3],
    h: f64,
    blocks: [usize; 3],
    /// Nodes per axis.
    nodes: [usize; 3],
    /// The level contoured.
    c: f64,
    /// Whether points nearer than `c` to the surface are in the solid (outward offsets).
    near_in: bool,
}

impl Grid {
    fn new(bbox: [[f64; 3]; 2], d: f64, tol: f64, h: f64, (lo, hi): (f64, f64)) -> Grid {
        let pad = d.max(0.0) + tol + 2.0 * h;
        let origin = bbox[0].map(|x| x - pad);
        let blocks: [usize; 3] = std::array::from_fn(|k| {
            let len = bbox[1][k] - bbox[0][k] + 2.0 * pad;
            ((len / h).ceil() as usize).div_ceil(BLOCK).max(1)
        });
        Grid {
            origin,
            h,
            blocks,
            nodes: blocks.map(|b| b * BLOCK + 1),
            c: level(lo, hi, h),
            near_in: d > 0.0,
        }
    }

    fn point(&self, n: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|k| self.origin[k] + self.h * n[k] as f64)
    }

    fn node_index(&self, n: [usize; 3]) -> u64 {
        n[0] as u64 + self.nodes[0] as u64 * (n[1] as u64 + self.nodes[1] as u64 * n[2] as u64)
    }

    fn node_of(&self, i: u64) -> [usize; 3] {
        let nx = self.nodes[0] as u64;
        let ny = self.nodes[1] as u64;
        [
            (i % nx) as usize,
            ((i / nx) % ny) as usize,
            (i / (nx * ny)) as usize,
        ]
    }

    /// Whether a point at distance `u` (with the inside test to ask) is in the solid.
    fn state(&self, u: f64, inside: impl FnOnce() -> bool) -> bool {
        if u < self.c {
            self.near_in
        } else {
            inside()
        }
    }

    /// The blocks whose nodes may be on both sides of the level, in index order: boxes of
    /// blocks are split while their centre's distance ± half-diagonal may reach `c`.
    fn band(&self, field: &Field) -> Vec<[usize; 3]> {
        let mut out = Vec::new();
        let mut stack = vec![([0usize; 3], self.blocks)];
        while let Some((a, b)) = stack.pop() {
            let lo = self.point(a.map(|x| x * BLOCK));
            let hi = self.point(b.map(|x| x * BLOCK));
            let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
            let half = 0.5 * norm(sub(hi, lo));
            let margin = 1e-9 * (1.0 + half + self.c);
            let reach = self.c + half + margin;
            let u = field.closest(centre, reach).map_or(f64::INFINITY, |c| c.u);
            if u > reach || u < self.c - half - margin {
                continue; // One state throughout: no surface here.
            }
            if (0..3).all(|k| b[k] - a[k] == 1) {
                out.push(a);
                continue;
            }
            // Split the longest side of the box (in blocks).
            let k = (0..3).max_by_key(|&k| (b[k] - a[k], 3 - k)).unwrap_or(0);
            let m = a[k] + (b[k] - a[k]) / 2;
            let (mut b1, mut a2) = (b, a);
            b1[k] = m;
            a2[k] = m;
            stack.push((a, b1));
            stack.push((a2, b));
        }
        out.sort_by_key(|b| (b[2], b[1], b[0]));
        out
    }
}

/// One block's node states, `(BLOCK + 1)³` in x-fastest order.
fn block_states(field: &Field, grid: &Grid, b: [usize; 3]) -> Vec<bool> {
    let base = b.map(|x| x * BLOCK);
    let n = BLOCK + 1;
    // When no node of the block is near the surface, one inside test serves them all.
    let lo = grid.point(base);
    let hi = grid.point(base.map(|x| x + BLOCK));
    let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let half = 0.5 * norm(sub(hi, lo));
    let clear = half * (1.0 + 1e-9) + 1e-12;
    let shared = field
        .closest(centre, clear)
        .is_none()
        .then(|| field.is_inside(centre));
    let cap = grid.c * (1.0 + 1e-9) + 1e-12;
    let mut out = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = grid.point([base[0] + i, base[1] + j, base[2] + k]);
                let u = field.closest(p, cap).map_or(f64::INFINITY, |c| c.u);
                out.push(grid.state(u, || shared.unwrap_or_else(|| field.is_inside(p))));
            }
        }
    }
    out
}

/// Edge key: the low node's index times 8 plus the direction bits (x 1, y 2, z 4).
type Key = u64;

/// The Freudenthal tetrahedra of a unit cube as corner offsets (bits x 1, y 2, z 4), each
/// positively oriented.
fn kuhn_tets() -> [[u8; 4]; 6] {
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    perms.map(|p| {
        let v1 = 1u8 << p[0];
        let v2 = v1 | (1u8 << p[1]);
        // The permutation's sign is the orientation of (0, v1, v2, 7).
        let even = matches!(p, [0, 1, 2] | [1, 2, 0] | [2, 0, 1]);
        if even {
            [0, v1, v2, 7]
        } else {
            [v1, 0, v2, 7]
        }
    })
}

/// Whether a permutation of 0..4 is even.
fn is_even(p: [usize; 4]) -> bool {
    let mut inv = 0;
    for i in 0..4 {
        for j in i + 1..4 {
            if p[i] > p[j] {
                inv += 1;
            }
        }
    }
    inv % 2 == 0
}

/// The surface pieces of one tetrahedron (corner node indices `v`, states `s`, positively
/// oriented): one triangle or one quad of edge keys, outward (from in to out).
fn tet_piece(v: [u64; 4], bits: [u8; 4], s: [bool; 4], out: &mut Vec<[Key; 4]>) {
    let ins: Vec<usize> = (0..4).filter(|&i| s[i]).collect();
    let key = |a: usize, b: usize| -> Key {
        let (a, b) = if bits[a] < bits[b] { (a, b) } else { (b, a) };
        v[a] * 8 + (bits[b] ^ bits[a]) as u64
    };
    // An even permutation putting the chosen corners first.
    let lead = |first: &[usize]| -> [usize; 4] {
        let mut p = [0usize; 4];
        let mut n = 0;
        for &f in first {
            p[n] = f;
            n += 1;
        }
        for i in 0..4 {
            if !first.contains(&i) {
                p[n] = i;
                n += 1;
            }
        }
        if !is_even(p) {
            p.swap(2, 3);
        }
        p
    };
    match ins.len() {
        1 => {
            let p = lead(&ins);
            out.push([key(p[0], p[1]), key(p[0], p[2]), key(p[0], p[3]), Key::MAX]);
        }
        3 => {
            let o: Vec<usize> = (0..4).filter(|&i| !s[i]).collect();
            let p = lead(&o);
            out.push([key(p[0], p[1]), key(p[0], p[3]), key(p[0], p[2]), Key::MAX]);
        }
        2 => {
            let p = lead(&ins);
            out.push([
                key(p[0], p[2]),
                key(p[0], p[3]),
                key(p[1], p[3]),
                key(p[1], p[2]),
            ]);
        }
        _ => {}
    }
}

/// The pieces of one band block.
fn block_pieces(grid: &Grid, b: [usize; 3], states: &[bool]) -> Vec<[Key; 4]> {
    let tets = kuhn_tets();
    let base = b.map(|x| x * BLOCK);
    let n = BLOCK + 1;
    let mut out = Vec::new();
    for k in 0..BLOCK {
        for j in 0..BLOCK {
            for i in 0..BLOCK {
                let corner = |bits: u8| {
                    let (di, dj, dk) = (
                        (bits & 1) as usize,
                        ((bits >> 1) & 1) as usize,
                        ((bits >> 2) & 1) as usize,
                    );
                    let local = (i + di) + n * ((j + dj) + n * (k + dk));
                    let global =
                        grid.node_index([base[0] + i + di, base[1] + j + dj, base[2] + k + dk]);
                    (states[local], global)
                };
                let c: [(bool, u64); 8] = std::array::from_fn(|bits| corner(bits as u8));
                if c.iter().all(|x| x.0 == c[0].0) {
                    continue;
                }
                for t in &tets {
                    let s = t.map(|bits| c[bits as usize].0);
                    let v = t.map(|bits| c[bits as usize].1);
                    tet_piece(v, *t, s, &mut out);
                }
            }
        }
    }
    out
}

/// An output vertex: position, its closest point, the distance, the closest triangle, and
/// whether it is on the offset's side of the surface.
#[derive(Clone, Copy, Debug)]
struct Vertex {
    x: [f64; 3],
    at: Closest,
    side_ok: bool,
}

/// The vertex on the edge `key`: where `u = c` by regula falsi (Illinois), kept off the
/// edge's ends.
fn edge_vertex(field: &Field, grid: &Grid, key: Key) -> Vertex {
    let a = grid.node_of(key / 8);
    let bits = (key % 8) as usize;
    let b = [
        a[0] + (bits & 1),
        a[1] + ((bits >> 1) & 1),
        a[2] + ((bits >> 2) & 1),
    ];
    let (pa, pb) = (grid.point(a), grid.point(b));
    let cap = grid.c + 2.0 * grid.h * 3f64.sqrt();
    let g = |t: f64| -> f64 {
        let p: [f64; 3] = std::array::from_fn(|k| pa[k] + t * (pb[k] - pa[k]));
        field.closest(p, cap).map_or(cap, |c| c.u) - grid.c
    };
    let (g0, g1) = (g(0.0), g(1.0));
    let t = if g0 * g1 < 0.0 {
        illinois(&g, (0.0, g0), (1.0, g1), (1e-6 * grid.h, -1.0), 30)
    } else {
        0.5
    };
    let t = t.clamp(1e-4, 1.0 - 1e-4);
    let x: [f64; 3] = std::array::from_fn(|k| pa[k] + t * (pb[k] - pa[k]));
    Vertex::at(field, x, grid.near_in)
}

impl Vertex {
    /// The vertex at `x`: its closest point, and whether it is on the offset's side
    /// (`near_in`: points near the surface are in the offset solid).
    fn at(field: &Field, x: [f64; 3], near_in: bool) -> Vertex {
        let at = field.closest(x, f64::INFINITY).unwrap_or(Closest {
            u: f64::INFINITY,
            q: x,
            t: 0,
        });
        Vertex {
            x,
            at,
            side_ok: field.is_inside(x) != near_in,
        }
    }
}

/// A root of `f` between `a` and `b` (each `(s, f(s))`, of opposite signs) by regula falsi
/// with the Illinois step: the last iterate once `|f| ≤ ftol`, the bracket is no wider
/// than `xtol` (checked before each update), or after `iters` steps.
fn illinois(
    f: &dyn Fn(f64) -> f64,
    (mut s0, mut g0): (f64, f64),
    (mut s1, mut g1): (f64, f64),
    (ftol, xtol): (f64, f64),
    iters: usize,
) -> f64 {
    let mut s = 0.5 * (s0 + s1);
    let mut side = 0;
    for _ in 0..iters {
        s = (s0 * g1 - s1 * g0) / (g1 - g0);
        if !s.is_finite() {
            s = 0.5 * (s0 + s1);
        }
        let gs = f(s);
        if gs.abs() <= ftol || (s1 - s0).abs() <= xtol {
            break;
        }
        if (gs < 0.0) == (g0 < 0.0) {
            s0 = s;
            g0 = gs;
            if side == -1 {
                g1 *= 0.5;
            }
            side = -1;
        } else {
            s1 = s;
            g1 = gs;
            if side == 1 {
                g0 *= 0.5;
            }
            side = 1;
        }
    }
    s
}

/// A proven band `[lo, hi]` of distances over a triangle (see the module doc); `lo` is −∞
/// when a corner is on the wrong side. The costlier bound of each side (exact least
/// distance; farthest corner from a corner's closest triangle) is computed only when the
/// cheap one does not already fit in `want`.
fn triangle_band(field: &Field, v: [&Vertex; 3], want: (f64, f64)) -> [f64; 2] {
    let mut l2 = 0.0f64;
    for i in 0..3 {
        let e = sub(v[i].x, v[(i + 1) % 3].x);
        l2 = l2.max(dot(e, e));
    }
    let spread = l2 / 3.0;
    let umin = v.iter().map(|w| w.at.u).fold(f64::INFINITY, f64::min);
    let umax = v.iter().map(|w| w.at.u).fold(0.0, f64::max);
    // Float error of the distances: a relative hair.
    let eps = 1e-12 * (1.0 + umax);
    // The concave bound proves the triangle misses the surface; then its distance to the
    // surface is the least distance to the input triangles near it.
    let concave = umin * umin - spread;
    let lo = if !(v.iter().all(|w| w.side_ok) && concave > 0.0) {
        f64::NEG_INFINITY
    } else if concave.sqrt() - eps >= want.0 {
        concave.sqrt()
    } else {
        field.least_distance(v.map(|w| w.x), umin)
    };
    let mut cross = 0.0;
    for j in 0..3 {
        for k in j + 1..3 {
            let gj = sub(v[j].x, v[j].at.q);
            let gk = sub(v[k].x, v[k].at.q);
            cross += dot(sub(v[j].x, v[k].x), sub(gk, gj)).max(0.0);
        }
    }
    let hi1 = (umax * umax + spread + 0.5 * cross).sqrt();
    let hi = if hi1 + eps <= want.1 {
        hi1
    } else {
        let hi2 = v
            .iter()
            .map(|w| {
                let t = field.tris[w.at.t as usize];
                v.iter()
                    .map(|y| norm(sub(y.x, closest_on_triangle(y.x, t))))
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        hi1.min(hi2)
    };
    [lo - eps, hi + eps]
}

/// A contour: its vertices, triangles, and how many band blocks it took.
struct Contour {
    verts: Vec<Vertex>,
    triangles: Vec<[u32; 3]>,
    blocks: usize,
}

/// The band `[lo, hi]` the triangles are proven in.
fn proven(field: &Field, verts: &[Vertex], triangles: &[[u32; 3]], want: (f64, f64)) -> [f64; 2] {
    triangles
        .par_iter()
        .map(|t| triangle_band(field, t.map(|i| &verts[i as usize]), want))
        .reduce(
            || [f64::INFINITY, f64::NEG_INFINITY],
            |a, b| [a[0].min(b[0]), a[1].max(b[1])],
        )
}

/// The mesh of some of the vertices (those the triangles use, in their order).
fn compact(verts: &[Vertex], triangles: &[[u32; 3]]) -> Mesh {
    let mut id = vec![u32::MAX; verts.len()];
    let mut m = Mesh::new();
    for t in triangles {
        let t = t.map(|i| {
            if id[i as usize] == u32::MAX {
                id[i as usize] = m.positions.len() as u32;
                m.positions.push(verts[i as usize].x);
            }
            id[i as usize]
        });
        m.triangles.push(t);
    }
    m
}

/// Contour the level `c` on `grid`.
fn contour(field: &Field, grid: &Grid) -> Contour {
    let blocks = grid.band(field);
    let pieces: Vec<Vec<[Key; 4]>> = blocks
        .par_iter()
        .map(|&b| block_pieces(grid, b, &block_states(field, grid, b)))
        .collect();
    let pieces: Vec<[Key; 4]> = pieces.into_iter().flatten().collect();
    let mut keys: Vec<Key> = pieces
        .iter()
        .flat_map(|p| p.iter().copied().filter(|&k| k != Key::MAX))
        .collect();
    keys.par_sort_unstable();
    keys.dedup();
    let verts: Vec<Vertex> = keys
        .par_iter()
        .map(|&k| edge_vertex(field, grid, k))
        .collect();
    let id = |k: Key| keys.binary_search(&k).map(|i| i as u32).unwrap_or(0);
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(pieces.len() * 2);
    for p in &pieces {
        let q = p.map(|k| if k == Key::MAX { u32::MAX } else { id(k) });
        if q[3] == u32::MAX {
            triangles.push([q[0], q[1], q[2]]);
        } else {
            // The shorter diagonal.
            let d02 = norm(sub(verts[q[0] as usize].x, verts[q[2] as usize].x));
            let d13 = norm(sub(verts[q[1] as usize].x, verts[q[3] as usize].x));
            if d02 <= d13 {
                triangles.push([q[0], q[1], q[2]]);
                triangles.push([q[0], q[2], q[3]]);
            } else {
                triangles.push([q[0], q[1], q[3]]);
                triangles.push([q[1], q[2], q[3]]);
            }
        }
    }
    Contour {
        verts,
        triangles,
        blocks: blocks.len(),
    }
}
