//! Tessellation of one cell's B-spline surface into an indexed, watertight triangle mesh.
//!
//! Sampling is driven by the chord tolerance `tol`, from bounds on the second derivatives
//! that hold on each span of a degree-2 net: with `h_u`, `h_v` the parameter steps of a
//! grid cell, linear interpolation over its two triangles is within
//! `(M_uu h_u² + 2 M_uv h_u h_v + M_vv h_v²) / 8` of the surface (Filip, Magedson & Markot
//! 1986), where `M_uu`, `M_uv`, `M_vv` bound the second partials on the span. For degree 2
//! these bounds are exact maxima over the span's control net (the second derivative is a
//! convex combination of second differences), so no sampling of the surface is needed to
//! choose the counts. A third of the budget goes to each term.
//!
//! Every ring (a u = const sample line) carries its own number of samples per v-span, so
//! neighbouring rings may differ: they are joined by a "zipper" that walks both rings in
//! parameter order. That is what lets a joint ring's sample count depend on nothing but
//! (P, tolerance, end diameter), as the lattice needs, and what lets the u* ring collapse
//! its bridge spans to the single pinch vertex.
//!
//! Topology: on the strut side of each pinch only each block's own P spans are tessellated
//! (four tubes); between the pinches the whole ring (the stem). At each pinch the ring is
//! built once — the four tube rings are slices of it — and every sample on a block boundary
//! or in a bridge span IS the pinch vertex (one index, set from the exact point, never four
//! evaluations that happen to round equal). Cap centres are collapsed the same way.

use super::bspline::{clamped_basis, periodic_basis, SpanBasis};
use super::net::{add, scale};
use super::net::{canonical_frame, vertex_angle, EndRows, Net, ROW_S1_TOP, ROW_S2_BOT};
use super::CellError;
use crate::mesh::{dot, norm, sub, Mesh};
use std::f64::consts::{PI, TAU};

/// Upper limit on the triangles of one cell. A tolerance so small that a cell would exceed
/// it is refused before any memory is allocated (50 M triangles ≈ 2.4 GB as STL).
pub const MAX_CELL_TRIANGLES: u64 = 50_000_000;

/// Triangle winding: the zipper emits (lower-u ring, i), (lower, i+1), (upper, j), whose
/// normal is S_v × S_u. With the blocks ordered clockwise seen from +z, u running from the
/// top strut ends down and v by increasing polygon angle β, S_v × S_u points out of the
/// solid, so no flip is needed. (Checked by the signed-volume tests.)
const FLIP: bool = false;

/// A u = const line of samples over an interval of v.
#[derive(Clone, Debug, Default)]
struct Ring {
    v: Vec<f64>,
    id: Vec<u32>,
    /// v at the closing end (the closing vertex is `id[0]`).
    v_end: f64,
}

/// The tessellated cell before the driver or the lattice sees it.
#[derive(Clone, Debug)]
pub struct Tessellation {
    pub mesh: Mesh,
    /// Per strut: the open end ring (Joint ends), in canonical order.
    pub rings: Vec<Option<Vec<u32>>>,
    /// Per strut: the cap rim edges (Cap ends), sharp by design.
    pub rim_edges: Vec<[u32; 2]>,
    /// The two pinch vertices (top, bottom).
    pub apex: [u32; 2],
    /// Per triangle, the (u, v) parameters of its three corners (for chord-error checks).
    pub tri_params: Vec<[[f64; 2]; 3]>,
}

/// Samples per polygon span of the end ring of a strut of diameter `d` with P sides at
/// tolerance `tol`: the function both cells of a joint evaluate, so their rings agree. The
/// end curve is the closed quadratic spline of a regular P-gon of circumradius R, whose
/// second differences are 2R(1 − cos 2π/P).
pub fn ring_samples_per_span(sides: usize, tol: f64, d: f64) -> usize {
    let r = 0.5 * d / (PI / sides as f64).cos();
    let mvv = 2.0 * r * (1.0 - (TAU / sides as f64).cos());
    samples_for(mvv, tol / 3.0)
}

/// Fewest samples n with M h²/8 ≤ budget for h = 1/n.
fn samples_for(m: f64, budget: f64) -> usize {
    let n = (m / (8.0 * budget)).sqrt().ceil();
    if n.is_finite() {
        (n as usize).max(1)
    } else {
        1
    }
}

/// The canonical position of sample `m` of a joint ring: the closed quadratic spline of the
/// regular P-gon centred at `at`, perpendicular to `dir`, vertices at β_k from the
/// canonical frame, sampled `n` times per span; sample 0 is the midpoint of V_0 and V_1.
pub fn canonical_ring_point(
    at: [f64; 3],
    dir: [f64; 3],
    diameter: f64,
    sides: usize,
    n: usize,
    m: usize,
) -> [f64; 3] {
    let (_, fa, ft) = canonical_frame(dir);
    let r = 0.5 * diameter / (PI / sides as f64).cos();
    let vtx = |k: usize| {
        let b = vertex_angle(sides, k % sides);
        add(at, add(scale(fa, r * b.cos()), scale(ft, r * b.sin())))
    };
    let k = m / n;
    let t = (m % n) as f64 / n as f64;
    let w = periodic_basis(t)[0];
    let (a, b, c) = (vtx(k), vtx(k + 1), vtx(k + 2));
    let mut p = [0.0; 3];
    for d in 0..3 {
        p[d] = w[0] * a[d] + w[1] * b[d] + w[2] * c[d];
    }
    p
}

struct Builder<'a> {
    net: &'a Net,
    tol: f64,
    pos: Vec<[f64; 3]>,
    /// Parameter of each vertex (the first sample that created it).
    par: Vec<[f64; 2]>,
    tris: Vec<[u32; 3]>,
    tri_params: Vec<[[f64; 2]; 3]>,
    /// req_v[i][k]: samples needed on v-span k for u-span i.
    req_v: Vec<Vec<usize>>,
}

impl Builder<'_> {
    fn u_spans(&self) -> usize {
        self.net.surf.u_spans()
    }

    fn vertex(&mut self, p: [f64; 3], uv: [f64; 2]) -> u32 {
        self.pos.push(p);
        self.par.push(uv);
        (self.pos.len() - 1) as u32
    }

    /// u-basis on span `i` at `u` (also at the span's right end).
    fn basis(&self, i: usize, u: f64) -> SpanBasis {
        let b = clamped_basis(self.net.surf.rows, u);
        if b.first == i {
            return b;
        }
        // At the right end of span i the clamped lookup picks span i+1; evaluate span i's
        // polynomials there by stepping a hair inside and extrapolating linearly is not
        // exact, so recompute on span i explicitly.
        span_basis_at(self.net.surf.rows, i, u)
    }

    /// Second-difference bound in v on u-span i, v-span k.
    fn mvv(&self, i: usize, k: usize) -> f64 {
        let s = &self.net.surf;
        (i..i + 3)
            .map(|r| {
                let d2 = add(sub(s.at(r, k), scale(s.at(r, k + 1), 2.0)), s.at(r, k + 2));
                norm(d2)
            })
            .fold(0.0, f64::max)
    }

    /// (M_uu, M_uv) bounds on u-span i over the given v-spans.
    fn muu_muv(&self, i: usize, spans: &[usize]) -> (f64, f64) {
        let s = &self.net.surf;
        let mid = self.basis(i, i as f64 + 0.5);
        let ends = [self.basis(i, i as f64), self.basis(i, i as f64 + 1.0)];
        let mut muu: f64 = 0.0;
        let mut muv: f64 = 0.0;
        for &k in spans {
            for c in k..k + 3 {
                let mut q = [0.0; 3];
                for r in 0..3 {
                    q = add(q, scale(s.at(i + r, c), mid.n[2][r]));
                }
                muu = muu.max(norm(q));
            }
            for b in &ends {
                for c in k..k + 2 {
                    let mut q = [0.0; 3];
                    for r in 0..3 {
                        let d = sub(s.at(i + r, c + 1), s.at(i + r, c));
                        q = add(q, scale(d, b.n[1][r]));
                    }
                    muv = muv.max(norm(q));
                }
            }
        }
        (muu, muv)
    }

    /// Samples along u on span i for the given v-spans.
    fn n_u(&self, i: usize, spans: &[usize]) -> usize {
        let (muu, muv) = self.muu_muv(i, spans);
        let hv = spans
            .iter()
            .map(|&k| 1.0 / self.req_v[i][k] as f64)
            .fold(0.0, f64::max);
        // M_uu h² + 2 M_uv h_v h = 8 · (2/3) tol.
        let c = 8.0 * 2.0 / 3.0 * self.tol;
        let b = 2.0 * muv * hv;
        let h = if muu > 0.0 {
            (-b + (b * b + 4.0 * muu * c).sqrt()) / (2.0 * muu)
        } else if b > 0.0 {
            c / b
        } else {
            1.0
        };
        let n = (1.0 / h).ceil();
        if n.is_finite() {
            (n as usize).max(1)
        } else {
            1
        }
    }

    /// Samples on v-span k for a ring at u (a knot takes the max of both sides).
    fn count_at(&self, u: f64, k: usize) -> usize {
        let ns = self.u_spans();
        let i = (u.floor() as usize).min(ns - 1);
        let mut n = self.req_v[i][k];
        if u == u.floor() && i >= 1 && (u as usize) == i {
            n = n.max(self.req_v[i - 1][k]);
        }
        n
    }

    /// Build a ring at `u` over `spans`; `collapse(k, i)` says sample i of span k is a
    /// collapsed vertex.
    fn ring(
        &mut self,
        u: f64,
        spans: &[usize],
        count: &dyn Fn(&Self, usize) -> usize,
        collapse: &dyn Fn(usize, usize) -> Option<u32>,
    ) -> Ring {
        let bu = clamped_basis(self.net.surf.rows, u);
        let mut ring = Ring::default();
        for &k in spans {
            let n = count(self, k);
            for i in 0..n {
                let v = k as f64 + i as f64 / n as f64;
                let id = match collapse(k, i) {
                    Some(id) => id,
                    None => {
                        let p = self.net.surf.eval_with(&bu, v).p;
                        self.vertex(p, [u, v])
                    }
                };
                ring.v.push(v);
                ring.id.push(id);
            }
        }
        ring.v_end = *spans.last().expect("a ring has spans") as f64 + 1.0;
        ring
    }

    /// Join two rings over the same v-interval (`lo` at the smaller u).
    fn zip(&mut self, lo: &Ring, hi: &Ring, u_lo: f64, u_hi: f64) {
        let na = lo.v.len();
        let nb = hi.v.len();
        let av = |i: usize| if i < na { lo.v[i] } else { lo.v_end };
        let bv = |j: usize| if j < nb { hi.v[j] } else { hi.v_end };
        let aid = |i: usize| lo.id[i % na];
        let bid = |j: usize| hi.id[j % nb];
        let (mut i, mut j) = (0usize, 0usize);
        while i < na || j < nb {
            let adv_a = if i == na {
                false
            } else if j == nb {
                true
            } else {
                av(i) + av(i + 1) <= bv(j) + bv(j + 1)
            };
            let (t, p) = if adv_a {
                let t = [aid(i), aid(i + 1), bid(j)];
                let p = [[u_lo, av(i)], [u_lo, av(i + 1)], [u_hi, bv(j)]];
                i += 1;
                (t, p)
            } else {
                let t = [aid(i), bid(j + 1), bid(j)];
                let p = [[u_lo, av(i)], [u_hi, bv(j + 1)], [u_hi, bv(j)]];
                j += 1;
                (t, p)
            };
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            if FLIP {
                self.tris.push([t[0], t[2], t[1]]);
                self.tri_params.push([p[0], p[2], p[1]]);
            } else {
                self.tris.push(t);
                self.tri_params.push(p);
            }
        }
    }
}

/// Basis functions of span `i` evaluated at `u` (which may be the span's right end).
fn span_basis_at(rows: usize, i: usize, u: f64) -> SpanBasis {
    // The degree-2 polynomials of one span are determined by their values and derivatives
    // anywhere inside: evaluate at the midpoint and Taylor-expand (exact for quadratics).
    let m = clamped_basis(rows, i as f64 + 0.5);
    let du = u - (i as f64 + 0.5);
    let mut n = [[0.0; 3]; 3];
    for r in 0..3 {
        n[0][r] = m.n[0][r] + m.n[1][r] * du + 0.5 * m.n[2][r] * du * du;
        n[1][r] = m.n[1][r] + m.n[2][r] * du;
        n[2][r] = m.n[2][r];
    }
    SpanBasis { first: i, n }
}

pub fn tessellate(net: &Net, tol: f64) -> Result<Tessellation, CellError> {
    let p = net.sides;
    let blk = p + 2;
    let cols = net.surf.cols;
    let us = net.surf.u_spans();
    let mut bld = Builder {
        net,
        tol,
        pos: Vec::new(),
        par: Vec::new(),
        tris: Vec::new(),
        tri_params: Vec::new(),
        req_v: Vec::new(),
    };
    for i in 0..us {
        let row: Vec<usize> = (0..cols)
            .map(|k| samples_for(bld.mvv(i, k), tol / 3.0))
            .collect();
        bld.req_v.push(row);
    }
    let u_top = ROW_S1_TOP as f64;
    let u_bot = ROW_S2_BOT as f64;
    let loop_spans = |b: usize| -> Vec<usize> { (b * blk..b * blk + p).collect() };
    let all_spans: Vec<usize> = (0..cols).collect();
    let is_bridge = |k: usize| k % blk >= p;

    // u-sample counts: per block on the strut sides, shared in the stem.
    let mut n_u_block = vec![vec![0usize; us]; 4];
    for b in 0..4 {
        let ls = loop_spans(b);
        for i in 0..us {
            n_u_block[b][i] = bld.n_u(i, &ls);
        }
    }
    let mut n_u_stem = vec![0usize; us];
    for i in ROW_S1_TOP..ROW_S2_BOT {
        n_u_stem[i] = bld.n_u(i, &all_spans);
    }
    // Flat cap spans (sandwich point + two coincident polygons) need one step.
    for (s, e) in net.ends.iter().enumerate() {
        if matches!(e, EndRows::Cap { .. }) {
            let b = s % 4;
            let i = if s < 4 { 0 } else { us - 1 };
            n_u_block[b][i] = 1;
        }
    }

    // Refuse absurd sizes before allocating.
    let mut est: u64 = 0;
    for b in 0..4 {
        for i in (0..ROW_S1_TOP).chain(ROW_S2_BOT..us) {
            let nv: u64 = loop_spans(b).iter().map(|&k| bld.req_v[i][k] as u64).sum();
            est = est.saturating_add(2 * nv * n_u_block[b][i] as u64);
        }
    }
    for i in ROW_S1_TOP..ROW_S2_BOT {
        let nv: u64 = bld.req_v[i].iter().map(|&n| n as u64).sum();
        est = est.saturating_add(2 * nv * n_u_stem[i] as u64);
    }
    if est > MAX_CELL_TRIANGLES {
        return Err(CellError::TooManyTriangles { estimate: est });
    }

    // Special vertices.
    let apex_top = bld.vertex(net.apex[0], [u_top, 0.0]);
    let apex_bot = bld.vertex(net.apex[1], [u_bot, 0.0]);
    let mut cap_ids = [None; 8];
    for (s, e) in net.ends.iter().enumerate() {
        if let EndRows::Cap { centre } = e {
            let u = if s < 4 { 0.0 } else { us as f64 };
            let b = s % 4;
            cap_ids[s] = Some(bld.vertex(*centre, [u, (b * blk) as f64]));
        }
    }

    // Pinch rings, built once each over the whole period.
    let pinch_ring = |bld: &mut Builder, u: f64, apex: u32| -> Ring {
        let count = |bl: &Builder, k: usize| if is_bridge(k) { 1 } else { bl.count_at(u, k) };
        let collapse = |k: usize, i: usize| {
            if is_bridge(k) || (k % blk == 0 && i == 0) {
                Some(apex)
            } else {
                None
            }
        };
        bld.ring(u, &all_spans, &count, &collapse)
    };
    let ring_top = pinch_ring(&mut bld, u_top, apex_top);
    let ring_bot = pinch_ring(&mut bld, u_bot, apex_bot);
    // The slice of a pinch ring that belongs to block b (its loop spans).
    let slice = |r: &Ring, b: usize| -> Ring {
        let lo = (b * blk) as f64;
        let hi = lo + p as f64;
        let mut out = Ring {
            v_end: hi,
            ..Ring::default()
        };
        for (v, id) in r.v.iter().zip(&r.id) {
            if *v >= lo && *v < hi {
                out.v.push(*v);
                out.id.push(*id);
            }
        }
        out
    };

    let mut rings_out: Vec<Option<Vec<u32>>> = vec![None; 8];
    let mut rim_edges = Vec::new();
    // Tubes.
    for half in 0..2 {
        for b in 0..4 {
            let s = b + 4 * half;
            let ls = loop_spans(b);
            let spans: Vec<usize> = if half == 0 {
                (0..ROW_S1_TOP).collect()
            } else {
                (ROW_S2_BOT..us).collect()
            };
            // The u values of this tube's rings, in increasing u.
            let mut us_list = Vec::new();
            for &i in &spans {
                let n = n_u_block[b][i];
                for q in 0..n {
                    us_list.push(i as f64 + q as f64 / n as f64);
                }
            }
            us_list.push(*spans.last().expect("spans") as f64 + 1.0);
            let end_u = if half == 0 { 0.0 } else { us as f64 };
            let mut prev: Option<(Ring, f64)> = None;
            for (q, &u) in us_list.iter().enumerate() {
                let ring = if half == 0 && q == us_list.len() - 1 {
                    slice(&ring_top, b)
                } else if half == 1 && q == 0 {
                    slice(&ring_bot, b)
                } else if u == end_u {
                    match &net.ends[s] {
                        EndRows::Cap { .. } => {
                            let c = cap_ids[s].expect("cap vertex");
                            let count = |_: &Builder, _: usize| 1;
                            bld.ring(u, &ls, &count, &|_, _| Some(c))
                        }
                        EndRows::Joint { at, diameter, .. } => {
                            let n = ring_samples_per_span(p, tol, *diameter);
                            let count = move |_: &Builder, _: usize| n;
                            let r = bld.ring(u, &ls, &count, &|_, _| None);
                            let order = canonical_order(&bld, &r, *at, s, n);
                            rings_out[s] = Some(order);
                            r
                        }
                    }
                } else {
                    let count = |bl: &Builder, k: usize| bl.count_at(u, k);
                    bld.ring(u, &ls, &count, &|_, _| None)
                };
                // Cap rims: the ring one knot in from a capped end.
                let rim_u = if half == 0 { 1.0 } else { us as f64 - 1.0 };
                if u == rim_u && matches!(net.ends[s], EndRows::Cap { .. }) {
                    let n = ring.id.len();
                    for t in 0..n {
                        rim_edges.push([ring.id[t], ring.id[(t + 1) % n]]);
                    }
                }
                if let Some((pr, pu)) = &prev {
                    bld.zip(pr, &ring, *pu, u);
                }
                prev = Some((ring, u));
            }
        }
    }
    // Stem.
    let mut prev = (ring_top.clone(), u_top);
    for i in ROW_S1_TOP..ROW_S2_BOT {
        let n = n_u_stem[i];
        for q in 1..=n {
            let u = i as f64 + q as f64 / n as f64;
            let ring = if i == ROW_S2_BOT - 1 && q == n {
                ring_bot.clone()
            } else {
                let count = |bl: &Builder, k: usize| bl.count_at(u, k);
                bld.ring(u, &all_spans, &count, &|_, _| None)
            };
            bld.zip(&prev.0, &ring, prev.1, u);
            prev = (ring, u);
        }
    }

    Ok(Tessellation {
        mesh: Mesh {
            positions: bld.pos,
            triangles: bld.tris,
        },
        rings: rings_out,
        rim_edges,
        apex: [apex_top, apex_bot],
        tri_params: bld.tri_params,
    })
}

/// Order a joint ring canonically (see `canonical_ring_point`) and move its vertices onto
/// the canonical positions, so the two cells of a joint hold bit-identical rings.
fn canonical_order(bld: &Builder, ring: &Ring, at: [f64; 3], strut: usize, n: usize) -> Vec<u32> {
    let dir = super::net::strut_direction(strut);
    let (_, fa, ft) = canonical_frame(dir);
    let p = bld.net.sides;
    let start = TAU / p as f64;
    // Half the smallest angular spacing between samples is far more than rounding.
    let shift = 0.25 * TAU / (p * n) as f64;
    let mut keyed: Vec<(f64, u32)> = ring
        .id
        .iter()
        .map(|&id| {
            let d = sub(bld.pos[id as usize], at);
            let ang = dot(d, ft).atan2(dot(d, fa));
            ((ang - start + shift).rem_euclid(TAU), id)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, id)| id).collect()
}

/// Move a joint ring's vertices onto the canonical positions (done after ordering).
pub(crate) fn snap_ring(
    mesh: &mut Mesh,
    ring: &[u32],
    at: [f64; 3],
    strut: usize,
    diameter: f64,
    sides: usize,
    tol: f64,
) -> f64 {
    let n = ring_samples_per_span(sides, tol, diameter);
    let dir = super::net::strut_direction(strut);
    let mut worst: f64 = 0.0;
    for (m, &id) in ring.iter().enumerate() {
        let c = canonical_ring_point(at, dir, diameter, sides, n, m);
        worst = worst.max(norm(sub(c, mesh.positions[id as usize])));
        mesh.positions[id as usize] = c;
    }
    worst
}
