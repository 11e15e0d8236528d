//! Vertex placement: move the tessellation's vertices off the exact surface, along its
//! normal, so that the mesh encloses the exact surface's volume (docs/tessellation.md).
//!
//! A tessellation whose vertices lie on a convex surface is inscribed: every flat triangle
//! lies inside, and the mesh is thinner than the part by the mean chord deviation times the
//! area — at a coarse tolerance several per cent of a strut's volume. Placement offsets
//! each vertex by δ along its exact unit normal n so that the volume the offset adds equals
//! the volume between the flat triangles and the surface:
//!
//! - Per triangle, the mean deviation of the surface from its plane is half the sum of the
//!   mean deviations of its three edges' curves (exact for a quadratic surface, where the
//!   mean over a triangle is the sum of the edge-midpoint deviations / 3 and a curve's mean
//!   is 2/3 of its midpoint deviation). An edge's curve is the one with the end slopes its
//!   end normals give, m = −(n·ê)/√(1 − (n·ê)²); its mean deviation over the chord c is
//!   c (m_a − m_b) / 12, exact for every cubic graph over the chord (`chord_mean_deviation`).
//! - Per vertex, d is the area-weighted mean of its triangles' deviations, c the mean cosine
//!   between n and the triangles' normals, H and K the mean and Gaussian curvature of the
//!   triangles' shape operators (the map from edge vectors to normal differences). Offsetting
//!   a surface by δ adds δ + Hδ² + Kδ³/3 of volume per unit area, so δ solves
//!   c (δ + Hδ² + Kδ³/3) = d — given a circle's chord deviation, this is the n-gon's
//!   area-preserving radius r·sqrt(2π / (n sin(2π/n))) exactly.
//! - |δ| never exceeds the tolerance. On a convex span δ is about 2/3 of the chord's sagitta
//!   s, so the mesh deviates by at most max(δ, s − δ) < s from the surface: placement keeps
//!   the tessellation within the tolerance it was sampled for.
//!
//! What does not move: a flat cap's centre (its triangles are flat, deviation 0, and are left
//! out of every average); a cap rim vertex moves within its cap plane (the normal's component
//! along the strut is removed); a joint ring vertex moves by `ring_offset`, the same function
//! of (diameter, P, samples, index) that both cells of a joint evaluate, so their rings stay
//! bit-identical.

use super::ds::PolyMesh;
use super::net::{add, scale, vertex_angle, EndRows, Net};
use crate::mesh::{cross, dot, norm, sub, Mesh};
use std::f64::consts::{PI, TAU};

/// A vertex whose exact normal is this far from its triangles' (mean cosine below it) is
/// where the mesh does not resolve the surface (a tight crotch at a coarse tolerance): it
/// stays on the surface rather than move along a direction the mesh does not follow.
pub const MIN_NORMAL_COSINE: f64 = 0.5;

/// Largest |sine| of a normal's tilt toward its chord taken as it is (a steeper tilt is
/// where the chord does not follow the surface; its slope is capped at about 3).
pub const MAX_TILT_SINE: f64 = 0.95;

/// No vertex moves farther than this share of the mean length of its edges, so an offset
/// cannot fold a triangle over its neighbour.
pub const MAX_OFFSET_PER_EDGE: f64 = 0.25;

/// No vertex of a general node moves farther than this share of its shortest edge. Where
/// the centroid mesh has thin rows (the node rows' strip, the narrow bridges between
/// neighbouring rings) the mean-edge cap still lets neighbouring rows move by a good part
/// of the row width, which tilts the thin triangles: their crease then grew with every
/// Doo–Sabin level instead of shrinking. At this share a tilt stays below about 11°
/// (2·0.1 rad) however thin the row; on well-shaped triangles the area-preserving offset,
/// about 2/3 of the sagitta, is far below it.
pub const MAX_OFFSET_PER_SHORT_EDGE: f64 = 0.1;

/// How a vertex may move.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    /// Along its exact normal.
    Free,
    /// Not at all (a cap centre: its triangles are flat).
    CapCentre,
    /// By `ring_offset` (a joint ring, placed when the ring is snapped).
    Ring,
}

/// The exact outward unit normal of the Doo–Sabin limit at the centroid of face `f`: the
/// limit tangents there are the face's first Fourier modes Σ cos(2πi/n) pᵢ, Σ sin(2πi/n) pᵢ
/// (the subdominant eigenvectors of the circulant local subdivision matrix). The sign
/// follows the face's own orientation; `place` orients every normal by the mesh.
pub fn limit_normal(m: &PolyMesh, f: usize) -> [f64; 3] {
    let face = &m.faces[f];
    let n = face.len();
    let (mut t1, mut t2) = ([0.0; 3], [0.0; 3]);
    for (i, &v) in face.iter().enumerate() {
        let a = TAU * i as f64 / n as f64;
        t1 = add(t1, scale(m.pos[v as usize], a.cos()));
        t2 = add(t2, scale(m.pos[v as usize], a.sin()));
    }
    unit(cross(t1, t2))
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = norm(a);
    if l > 0.0 && l.is_finite() {
        scale(a, 1.0 / l)
    } else {
        [0.0; 3]
    }
}

/// Mean deviation, along the normals, of the surface curve over the chord `e` = b − a
/// whose ends have unit normals `na`, `nb`: the curve over the chord with the end slopes
/// m = −(n·ê)/√(1 − (n·ê)²) the normals give, c·(m_a − m_b)/12 — exact for every cubic
/// graph over the chord, so for every quadratic B-spline piece (positive: the curve bulges
/// toward the normals).
pub fn chord_mean_deviation(e: [f64; 3], na: [f64; 3], nb: [f64; 3]) -> f64 {
    let c = norm(e);
    if c == 0.0 || !c.is_finite() {
        return 0.0;
    }
    let u = scale(e, 1.0 / c);
    let slope = |n: [f64; 3]| {
        let s = (-dot(n, u)).clamp(-MAX_TILT_SINE, MAX_TILT_SINE);
        s / (1.0 - s * s).sqrt()
    };
    c * (slope(na) - slope(nb)) / 12.0
}

/// The offset δ with c (δ + Hδ² + Kδ³/3) = d, |δ| ≤ `limit` (Newton from d / c).
fn solve_offset(d: f64, c: f64, h: f64, k: f64, limit: f64) -> f64 {
    if c <= 0.0 || !d.is_finite() {
        return 0.0;
    }
    let first = d / c;
    let mut x = first;
    for _ in 0..8 {
        let f = x + h * x * x + k * x * x * x / 3.0 - first;
        let df = 1.0 + 2.0 * h * x + k * x * x;
        if df <= 0.1 {
            x = first;
            break;
        }
        x -= f / df;
    }
    if !x.is_finite() || x.signum() != first.signum() && first != 0.0 {
        x = first;
    }
    x.clamp(-limit, limit)
}

/// Per vertex of the cell's mesh: its exact normal (any sign, unit or zero) and role. Tube
/// vertices from the B-spline partials at the parameters of a triangle that uses them,
/// node vertices from `node_normals` (mesh vertex, limit normal).
fn normals_and_roles(
    net: &Net,
    mesh: &Mesh,
    tri_params: &[[[f64; 2]; 3]],
    node_normals: &[(u32, [f64; 3])],
) -> (Vec<[f64; 3]>, Vec<Role>) {
    let nv = mesh.positions.len();
    let mut nrm = vec![[0.0; 3]; nv];
    let mut role = vec![Role::Free; nv];
    let mut done = vec![false; nv];
    for &(v, n) in node_normals {
        nrm[v as usize] = n;
        done[v as usize] = true;
    }
    let stride = (net.sides + 1) as f64;
    for (t, par) in tri_params.iter().enumerate() {
        if par[0][0].is_nan() {
            continue;
        }
        for (c, &[u, v]) in par.iter().enumerate() {
            let id = mesh.triangles[t][c] as usize;
            if done[id] {
                continue;
            }
            done[id] = true;
            let s = ((v / stride).floor().max(0.0) as usize).min(net.ends.len() - 1);
            let cap = matches!(net.ends[s], EndRows::Cap { .. });
            if u == 0.0 {
                role[id] = if cap { Role::CapCentre } else { Role::Ring };
                continue;
            }
            let sp = net.surf.eval(u, v);
            nrm[id] = if cap && u == 1.0 {
                // The rim, where the cap's coincident rows make s_u vanish: the normal in
                // the cap plane, across the rim's tangent, so the vertex stays in it.
                let a = net.struts[s].frame.s;
                let n = unit(cross(sp.sv, a));
                unit(sub(n, scale(a, dot(n, a))))
            } else {
                unit(cross(sp.su, sp.sv))
            };
        }
    }
    (nrm, role)
}

/// Per-triangle geometry for the placement sums.
struct TriTerms {
    area: f64,
    unit_normal: [f64; 3],
    deviation: f64,
    mean_curvature: f64,
    gauss_curvature: f64,
}

fn tri_terms(p: [[f64; 3]; 3], n: [[f64; 3]; 3]) -> TriTerms {
    let e1 = sub(p[1], p[0]);
    let e2 = sub(p[2], p[0]);
    let cr = cross(e1, e2);
    let area = 0.5 * norm(cr);
    let mut deviation = 0.0;
    for i in 0..3 {
        let (a, b) = (i, (i + 1) % 3);
        deviation += 0.5 * chord_mean_deviation(sub(p[b], p[a]), n[a], n[b]);
    }
    // Shape operator in the basis (e1, e2): W = G⁻¹ M, G = EᵀE, M = EᵀN.
    let (d1, d2) = (sub(n[1], n[0]), sub(n[2], n[0]));
    let g = [[dot(e1, e1), dot(e1, e2)], [dot(e2, e1), dot(e2, e2)]];
    let m = [[dot(e1, d1), dot(e1, d2)], [dot(e2, d1), dot(e2, d2)]];
    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    let (mut h, mut k) = (0.0, 0.0);
    if det > 0.0 {
        let gi = [
            [g[1][1] / det, -g[0][1] / det],
            [-g[1][0] / det, g[0][0] / det],
        ];
        let w = |r: usize, c: usize| gi[r][0] * m[0][c] + gi[r][1] * m[1][c];
        h = 0.5 * (w(0, 0) + w(1, 1));
        k = w(0, 0) * w(1, 1) - w(0, 1) * w(1, 0);
    }
    TriTerms {
        area,
        unit_normal: unit(cr),
        deviation,
        mean_curvature: h,
        gauss_curvature: k,
    }
}

/// Place the vertices of a tessellated cell (module doc). Joint ring vertices are left for
/// `ring_offset`; returns the largest offset applied.
pub fn place(
    net: &Net,
    mesh: &mut Mesh,
    tri_params: &[[[f64; 2]; 3]],
    node_normals: &[(u32, [f64; 3])],
    tol: f64,
) -> f64 {
    let (mut nrm, role) = normals_and_roles(net, mesh, tri_params, node_normals);
    let nv = mesh.positions.len();
    // Orient every normal by the mesh (outward, CCW triangles).
    let mut mesh_n = vec![[0.0; 3]; nv];
    for t in &mesh.triangles {
        let p = t.map(|v| mesh.positions[v as usize]);
        let cr = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        for &v in t {
            mesh_n[v as usize] = add(mesh_n[v as usize], cr);
        }
    }
    for v in 0..nv {
        if dot(nrm[v], mesh_n[v]) < 0.0 {
            nrm[v] = scale(nrm[v], -1.0);
        }
    }
    // Area-weighted sums per vertex: deviation, cosine, H, K.
    let mut acc = vec![[0.0f64; 5]; nv];
    for t in &mesh.triangles {
        if t.iter().any(|&v| role[v as usize] == Role::CapCentre) {
            continue;
        }
        let p = t.map(|v| mesh.positions[v as usize]);
        let n = t.map(|v| nrm[v as usize]);
        let tt = tri_terms(p, n);
        for (c, &v) in t.iter().enumerate() {
            let a = &mut acc[v as usize];
            a[0] += tt.area;
            a[1] += tt.area * tt.deviation;
            a[2] += tt.area * dot(n[c], tt.unit_normal);
            a[3] += tt.area * tt.mean_curvature;
            a[4] += tt.area * tt.gauss_curvature;
        }
    }
    // The mean edge at each vertex bounds its offset (`MAX_OFFSET_PER_EDGE`); every edge
    // is counted once from each of its two triangles.
    let mut edges = vec![(0.0f64, 0u32); nv];
    let mut shortest = vec![f64::INFINITY; nv];
    for t in &mesh.triangles {
        for i in 0..3 {
            let (a, b) = (t[i] as usize, t[(i + 1) % 3] as usize);
            let l = norm(sub(mesh.positions[a], mesh.positions[b]));
            for v in [a, b] {
                edges[v].0 += l;
                edges[v].1 += 1;
                shortest[v] = shortest[v].min(l);
            }
        }
    }
    // The general node's cap by the shortest edge (`MAX_OFFSET_PER_SHORT_EDGE`); the
    // paper's BCC node keeps the mean-edge cap alone (`Net::paper_node`).
    let short_share = if net.paper_node {
        f64::INFINITY
    } else {
        MAX_OFFSET_PER_SHORT_EDGE
    };
    let mut worst: f64 = 0.0;
    let mut moved = Vec::with_capacity(nv);
    for v in 0..nv {
        let a = acc[v];
        let cos = if a[0] > 0.0 { a[2] / a[0] } else { 0.0 };
        if role[v] != Role::Free || cos < MIN_NORMAL_COSINE || norm(nrm[v]) == 0.0 {
            moved.push(mesh.positions[v]);
            continue;
        }
        let mean_edge = edges[v].0 / f64::from(edges[v].1.max(1));
        let limit = tol
            .min(MAX_OFFSET_PER_EDGE * mean_edge)
            .min(short_share * shortest[v]);
        let delta = solve_offset(a[1] / a[0], cos, a[3] / a[0], a[4] / a[0], limit);
        worst = worst.max(delta.abs());
        moved.push(add(mesh.positions[v], scale(nrm[v], delta)));
    }
    mesh.positions = moved;
    worst
}

/// The offset of sample `m` of a joint ring (`tess::line_ring_point`) and its direction in
/// the ring's frame (`net::line_frame`'s second and third axes): the area-preserving
/// placement of the ring polygon in its plane — the module's rule in two dimensions, from
/// the ring's own samples only, so both cells of a joint compute the same value.
pub fn ring_offset(diameter: f64, sides: usize, n: usize, m: usize, tol: f64) -> (f64, [f64; 2]) {
    let total = sides * n;
    let r = 0.5 * diameter / (PI / sides as f64).cos();
    let vtx = |k: usize| {
        let b = vertex_angle(sides, k % sides);
        [r * b.cos(), r * b.sin()]
    };
    // Point and outward normal of sample j (the closed quadratic spline of the P-gon).
    let sample = |j: usize| {
        let j = j % total;
        let k = j / n;
        let t = (j % n) as f64 / n as f64;
        let w = super::bspline::periodic_basis(t);
        let (a, b, c) = (vtx(k), vtx(k + 1), vtx(k + 2));
        let p = [
            w[0][0] * a[0] + w[0][1] * b[0] + w[0][2] * c[0],
            w[0][0] * a[1] + w[0][1] * b[1] + w[0][2] * c[1],
        ];
        let d = [
            w[1][0] * a[0] + w[1][1] * b[0] + w[1][2] * c[0],
            w[1][0] * a[1] + w[1][1] * b[1] + w[1][2] * c[1],
        ];
        let mut nn = [d[1], -d[0]];
        if nn[0] * p[0] + nn[1] * p[1] < 0.0 {
            nn = [-nn[0], -nn[1]];
        }
        let l = (nn[0] * nn[0] + nn[1] * nn[1]).sqrt();
        (p, [nn[0] / l, nn[1] / l])
    };
    let (p, nm) = sample(m);
    let (mut len, mut dev, mut cos, mut curv) = (0.0, 0.0, 0.0, 0.0);
    for q in [sample(m + total - 1), sample(m + 1)] {
        let e = [q.0[0] - p[0], q.0[1] - p[1]];
        let c2 = e[0] * e[0] + e[1] * e[1];
        let c = c2.sqrt();
        let kappa = ((q.1[0] - nm[0]) * e[0] + (q.1[1] - nm[1]) * e[1]) / c2;
        let n3 = |n: [f64; 2]| [n[0], n[1], 0.0];
        // The chord's outward normal.
        let mut cn = [e[1] / c, -e[0] / c];
        if cn[0] * nm[0] + cn[1] * nm[1] < 0.0 {
            cn = [-cn[0], -cn[1]];
        }
        len += c;
        dev += c * chord_mean_deviation([e[0], e[1], 0.0], n3(nm), n3(q.1));
        cos += c * (cn[0] * nm[0] + cn[1] * nm[1]);
        curv += c * kappa;
    }
    let delta = solve_offset(dev / len, cos / len, 0.5 * curv / len, 0.0, tol);
    (delta, nm)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Given the exact mean deviation of a circle's chords, the offset is the
    /// area-preserving radius of the n-gon exactly.
    #[test]
    fn circle_offset_is_area_preserving() {
        for n in [3usize, 4, 8, 32] {
            let r = 1.0;
            let th = TAU / n as f64;
            let c = 2.0 * r * (0.5 * th).sin();
            let segment = 0.5 * r * r * (th - th.sin());
            let delta = solve_offset(segment / c, (0.5 * th).cos(), 0.5 / r, 0.0, 10.0);
            let exact = r * (TAU / (n as f64 * th.sin())).sqrt() - r;
            assert!(
                (delta - exact).abs() < 1e-12 * r,
                "n={n}: {delta} vs {exact}"
            );
        }
    }

    /// Exact for a parabola over its chord, A·x·(c − x): mean A·c²/6, at any tilt.
    #[test]
    fn chord_deviation_is_exact_for_a_parabola() {
        for (a, c) in [(0.3, 1.0), (-2.0, 0.1), (1e-6, 1e-3)] {
            let rot = 0.7f64;
            let (u, w) = ([rot.cos(), rot.sin(), 0.0], [-rot.sin(), rot.cos(), 0.0]);
            // Normals at the ends: (−y', 1) normalised, y'(0) = A c, y'(c) = −A c.
            let nrm = |slope: f64| {
                let l = (1.0 + slope * slope).sqrt();
                add(scale(u, -slope / l), scale(w, 1.0 / l))
            };
            let d = chord_mean_deviation(scale(u, c), nrm(a * c), nrm(-a * c));
            let exact = a * c * c / 6.0;
            assert!((d - exact).abs() < 1e-6 * exact.abs(), "{d} vs {exact}");
        }
    }
}
