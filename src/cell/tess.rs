//! Tessellation of one cell into an indexed, watertight triangle mesh: the tensor-product
//! tubes by tolerance-driven sampling, the Doo–Sabin node by its centroid mesh, welded
//! along the interface rings by identity of vertices.
//!
//! Tubes. Sampling is driven by the chord tolerance `tol`, from bounds on the second
//! derivatives that hold on each span of a degree-2 net: with `h_u`, `h_v` the parameter
//! steps of a grid cell, linear interpolation over its two triangles is within
//! `(M_uu h_u² + 2 M_uv h_u h_v + M_vv h_v²) / 8` of the surface (Filip, Magedson & Markot
//! 1986), where `M_uu`, `M_uv`, `M_vv` bound the second partials on the span. For degree 2
//! these bounds are exact maxima over the span's control net. A third of the budget goes to
//! each term. Every ring (a u = const sample line) carries its own number of samples per
//! v-span; neighbouring rings are joined by a "zipper" that walks both in parameter order.
//! That lets a joint ring's sample count depend on nothing but (P, tolerance, end
//! diameter), as the lattice needs, and the interface ring carry the node's 2^k.
//!
//! Node. `k` Doo–Sabin steps (`node_level`, from the node mesh's second differences and the
//! tolerance, then stepped down by the measured error, `measured_node_level`), then the
//! centroid mesh (`ds::dual`): its vertices lie exactly on the limit
//! surface, and its rim — the centroids of the faces along each strut's row 3 — samples the
//! interface knot line at the same 2^k points per span as the tube's last ring. Each rim
//! centroid is matched to the tube's ring vertex at the same point (they agree to
//! rounding; the distance is reported) and replaced by it: one vertex, never two
//! evaluations that happen to round equal.

use super::bspline::{clamped_basis, periodic_basis, SpanBasis};
use super::ds::{self, PolyMesh};
use super::net::{add, scale, TUBE_NET_ROWS, U_INTERFACE};
use super::net::{line_frame, vertex_angle, EndRows, Net};
use super::CellError;
use crate::mesh::{dot, norm, sub, Mesh};
use std::f64::consts::{PI, TAU};

/// Upper limit on the triangles of one cell. A tolerance so small that a cell would exceed
/// it is refused before any memory is allocated (50 M triangles ≈ 2.4 GB as STL).
pub const MAX_CELL_TRIANGLES: u64 = 50_000_000;

/// The centroid mesh at level k is within about `DS_ERROR_FACTOR · M₁ / 4^(k−1)` of the
/// limit surface, M₁ the largest second difference after one step (the regular-grid bound
/// (M_uu + 2 M_uv + M_vv)/8 with every term ≤ M: M/2). Checked against deeper levels in
/// tests/cell.rs (`node_chord_error_meets_tolerance`).
pub const DS_ERROR_FACTOR: f64 = 0.5;

/// Deepest node level: 4^8 × the node mesh's faces is far beyond `MAX_CELL_TRIANGLES`.
pub const MAX_NODE_LEVEL: u32 = 8;

/// A u = const line of samples over the whole period of v.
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
    /// The centroid-mesh vertices of `Net::apex_faces` (BCC: the ±z cube faces, on the
    /// cell's axis).
    pub apex: Vec<u32>,
    /// Every extraordinary vertex of the node (valence ≠ 6 in the triangle mesh is not
    /// the test; these are the centroids of the level-k descendants of non-quad faces and
    /// of the V-faces of non-4-valent control vertices).
    pub extraordinary: Vec<u32>,
    /// Per triangle, the (u, v) parameters of its three corners in `Tubes`' shared domain
    /// (tube triangles), or NaN (node triangles: Doo–Sabin has no parametrisation).
    pub tri_params: Vec<[[f64; 2]; 3]>,
    /// Doo–Sabin level of the node.
    pub node_level: u32,
    /// Largest distance between a node rim centroid and the tube ring vertex that replaced
    /// it (rounding-sized).
    pub interface_gap_mm: f64,
    /// The exact limit normal (`place::limit_normal`) of every node vertex that is not a
    /// tube vertex, for the vertex placement.
    pub node_normals: Vec<(u32, [f64; 3])>,
    /// Per strut, its tube (see `super::Tube`): the tubes' triangles come first, in strut
    /// order, then the node's.
    pub tubes: Vec<super::Tube>,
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
    let line = dir.map(|x| if x < 0.0 { -1.0 } else { 1.0 });
    line_ring_point(at, line, diameter, sides, n, m)
}

/// `canonical_ring_point` for a strut on the line of the exact vector `line`
/// (`net::line_frame`): what both nodes of a joint of any cell type evaluate.
pub fn line_ring_point(
    at: [f64; 3],
    line: [f64; 3],
    diameter: f64,
    sides: usize,
    n: usize,
    m: usize,
) -> [f64; 3] {
    let (_, fa, ft) = line_frame(line);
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

/// The Doo–Sabin level of a node mesh at tolerance `tol`: the fewest steps k ≥ 1 whose
/// centroid mesh is within `tol` by the bound of `DS_ERROR_FACTOR`.
pub fn node_level(m1_second_difference: f64, tol: f64) -> u32 {
    let mut k = 1;
    let mut e = DS_ERROR_FACTOR * m1_second_difference;
    while e > tol && k < MAX_NODE_LEVEL {
        e /= 4.0;
        k += 1;
    }
    k
}

struct Builder<'a> {
    surf: &'a super::bspline::Surface,
    tol: f64,
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    tri_params: Vec<[[f64; 2]; 3]>,
    /// Offset of this tube in the shared v domain, and whether to flip its triangles.
    v_off: f64,
    flip: bool,
    /// req_v[i][k]: samples needed on v-span k for u-span i.
    req_v: Vec<Vec<usize>>,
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

/// Second-difference bound in v on u-span i, v-span k of a tube.
fn mvv(s: &super::bspline::Surface, i: usize, k: usize) -> f64 {
    (i..i + 3)
        .map(|r| {
            let d2 = add(sub(s.at(r, k), scale(s.at(r, k + 1), 2.0)), s.at(r, k + 2));
            norm(d2)
        })
        .fold(0.0, f64::max)
}

/// The tube's u-spans (0, 1, 2: from the strut end to the interface).
const TUBE_SPANS: usize = U_INTERFACE as usize;

impl Builder<'_> {
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        self.pos.push(p);
        (self.pos.len() - 1) as u32
    }

    /// (M_uu, M_uv) bounds on u-span i.
    fn muu_muv(&self, i: usize) -> (f64, f64) {
        let s = self.surf;
        let mid = span_basis_at(TUBE_NET_ROWS, i, i as f64 + 0.5);
        let ends = [
            span_basis_at(TUBE_NET_ROWS, i, i as f64),
            span_basis_at(TUBE_NET_ROWS, i, i as f64 + 1.0),
        ];
        let mut muu: f64 = 0.0;
        let mut muv: f64 = 0.0;
        for c in 0..s.cols {
            let mut q = [0.0; 3];
            for r in 0..3 {
                q = add(q, scale(s.at(i + r, c), mid.n[2][r]));
            }
            muu = muu.max(norm(q));
            for b in &ends {
                let mut q = [0.0; 3];
                for r in 0..3 {
                    let d = sub(s.at(i + r, c + 1), s.at(i + r, c));
                    q = add(q, scale(d, b.n[1][r]));
                }
                muv = muv.max(norm(q));
            }
        }
        (muu, muv)
    }

    /// Samples along u on span i.
    fn n_u(&self, i: usize) -> usize {
        let (muu, muv) = self.muu_muv(i);
        let hv = self.req_v[i]
            .iter()
            .map(|&n| 1.0 / n as f64)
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
        let i = (u.floor() as usize).min(TUBE_SPANS - 1);
        let mut n = self.req_v[i][k];
        if u == u.floor() && i >= 1 && (u as usize) == i {
            n = n.max(self.req_v[i - 1][k]);
        }
        n
    }

    /// A ring at `u` with `count(k)` samples on v-span k, or every sample the vertex
    /// `collapse`.
    fn ring(
        &mut self,
        u: f64,
        count: &dyn Fn(&Self, usize) -> usize,
        collapse: Option<u32>,
    ) -> Ring {
        let bu = if u >= U_INTERFACE {
            span_basis_at(TUBE_NET_ROWS, TUBE_SPANS - 1, u)
        } else {
            clamped_basis(TUBE_NET_ROWS, u)
        };
        let mut ring = Ring::default();
        for k in 0..self.surf.cols {
            let n = count(self, k);
            for i in 0..n {
                let v = k as f64 + i as f64 / n as f64;
                let id = match collapse {
                    Some(id) => id,
                    None => {
                        let p = self.surf.eval_with(&bu, v).p;
                        self.vertex(p)
                    }
                };
                ring.v.push(v);
                ring.id.push(id);
            }
        }
        ring.v_end = self.surf.cols as f64;
        ring
    }

    /// Join two rings (`lo` at the smaller u).
    fn zip(&mut self, lo: &Ring, hi: &Ring, u_lo: f64, u_hi: f64) {
        let na = lo.v.len();
        let nb = hi.v.len();
        let av = |i: usize| if i < na { lo.v[i] } else { lo.v_end };
        let bv = |j: usize| if j < nb { hi.v[j] } else { hi.v_end };
        let aid = |i: usize| lo.id[i % na];
        let bid = |j: usize| hi.id[j % nb];
        let o = self.v_off;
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
                let p = [[u_lo, o + av(i)], [u_lo, o + av(i + 1)], [u_hi, o + bv(j)]];
                i += 1;
                (t, p)
            } else {
                let t = [aid(i), bid(j + 1), bid(j)];
                let p = [[u_lo, o + av(i)], [u_hi, o + bv(j + 1)], [u_hi, o + bv(j)]];
                j += 1;
                (t, p)
            };
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            if self.flip {
                self.tris.push([t[0], t[2], t[1]]);
                self.tri_params.push([p[0], p[2], p[1]]);
            } else {
                self.tris.push(t);
                self.tri_params.push(p);
            }
        }
    }
}

/// A level is accepted when its centroid mesh's measured error is at most this share of
/// the tolerance: the measurement samples each facet at its edge midpoints and centre
/// (`ds::measured_dual_error`), and the rest of the tolerance covers a maximum between the
/// samples (tests/cell.rs checks 16 limit points per face, `chord_error_meets_tolerance`).
pub const NODE_MEASURED_SHARE: f64 = 0.5;

/// The node's level and its mesh (`m1` is level 1): from the bound's level `k_bound` down,
/// while the next coarser centroid mesh, measured against the limit points of the level
/// above it, is within `NODE_MEASURED_SHARE` of the tolerance. The bound is the
/// regular-grid one and far from tight where the node is gently curved; the measurement
/// spends the node's triangles where its curvature needs them.
fn measured_node_level(m1: PolyMesh, k_bound: u32, tol: f64) -> (u32, PolyMesh) {
    let mut levels = vec![m1];
    while levels.len() < k_bound as usize {
        let next = ds::subdivide(&levels[levels.len() - 1]);
        levels.push(next);
    }
    let mut k = levels.len();
    while k > 1
        && ds::measured_dual_error(&levels[k - 2], &levels[k - 1]) <= NODE_MEASURED_SHARE * tol
    {
        k -= 1;
    }
    levels.truncate(k);
    let mk = levels.swap_remove(k - 1);
    (k as u32, mk)
}

/// Most levels the crease rule (`crease_node_level`) adds to the chord rule's.
pub const NODE_CREASE_EXTRA_LEVELS: u32 = 2;

/// The largest turn (degrees) between neighbouring facets of a circle of radius `r`
/// sampled to chord tolerance `tol`: 2·acos(1 − tol/r); 180° when the tolerance reaches
/// the radius. A strut of diameter D sampled to `tol` shows at most this crease around
/// its section, and a node is held to the same.
pub fn node_crease_limit_deg(tol: f64, r: f64) -> f64 {
    if tol >= r {
        180.0
    } else {
        2.0 * (1.0 - tol / r).acos().to_degrees()
    }
}

/// Largest crease (degrees) of a node's centroid mesh at level k (`mk`): the dual
/// polygons triangulated as the tessellation does, every edge with two triangles.
pub fn node_mesh_crease_deg(mk: &PolyMesh) -> f64 {
    let dual = ds::dual(mk);
    let mut tris = Vec::new();
    for poly in &dual.polys {
        ds::triangulate(&dual.pos, poly, &mut tris);
    }
    super::max_crease_deg(
        &Mesh {
            positions: dual.pos,
            triangles: tris,
        },
        &[],
    )
}

/// The crease rule of a general node (not the paper's BCC node, `Net::paper_node`): from
/// the chord rule's level, one more Doo–Sabin step while the centroid mesh's largest
/// crease exceeds `node_crease_limit_deg(tol, D/2)`, at most `NODE_CREASE_EXTRA_LEVELS`
/// more, never past `MAX_NODE_LEVEL` or `MAX_CELL_TRIANGLES`. The chord rule alone picks
/// a level per factor of about 4 in tolerance, so where a node turns sharply (one-sided
/// corners, struts 60° apart) its crease would stay put while the tolerance halves; held
/// to the strut's facet turn, which falls with √tol, the node refines with its struts.
fn crease_node_level(net: &Net, mut k: u32, mut mk: PolyMesh, tol: f64) -> (u32, PolyMesh) {
    let limit = node_crease_limit_deg(tol, 0.5 * net.diameter);
    let k_max = (k + NODE_CREASE_EXTRA_LEVELS).min(MAX_NODE_LEVEL);
    while k < k_max && node_mesh_crease_deg(&mk) > limit {
        // Each step makes about 4× the faces; stop before the cell could exceed the cap.
        let (_, tubes) = tube_plans(net, tol, 1usize << (k + 1));
        let node = 2 * 4 * mk.faces.len() as u64;
        if tubes.saturating_add(node) > MAX_CELL_TRIANGLES {
            break;
        }
        mk = ds::subdivide(&mk);
        k += 1;
    }
    (k, mk)
}

/// Subdivide the node mesh to level `k`.
pub fn node_at_level(m0: &PolyMesh, k: u32) -> PolyMesh {
    let mut m = m0.clone();
    for _ in 0..k {
        m = ds::subdivide(&m);
    }
    m
}

pub fn tessellate(net: &Net, tol: f64) -> Result<Tessellation, CellError> {
    let ns = net.struts.len();
    // Node level from the second differences after one step: an upper bound.
    let m1 = ds::subdivide(&net.node_mesh);
    let k_bound = node_level(ds::max_second_difference(&m1), tol);

    // Sample counts first, to refuse absurd sizes before allocating.
    let (_, mut est) = tube_plans(net, tol, 1usize << k_bound);
    let node_faces: u64 = m1.faces.len() as u64;
    est = est.saturating_add(2 * node_faces.saturating_mul(1u64 << (2 * (k_bound - 1))));
    if est > MAX_CELL_TRIANGLES {
        return Err(CellError::TooManyTriangles { estimate: est });
    }
    let (mut k, mut mk) = measured_node_level(m1, k_bound, tol);
    if !net.paper_node {
        (k, mk) = crease_node_level(net, k, mk, tol);
    }
    let n_iface = 1usize << k;
    let (plans, _) = tube_plans(net, tol, n_iface);

    let mut parts = Parts {
        pos: Vec::new(),
        tris: Vec::new(),
        tri_params: Vec::new(),
        rings: vec![None; ns],
        rim_edges: Vec::new(),
        iface: Vec::with_capacity(ns),
    };
    let mut tube_triangles = Vec::with_capacity(ns);
    for (s, (req_v, n_u)) in plans.into_iter().enumerate() {
        let first = parts.tris.len();
        tube(net, s, tol, req_v, &n_u, n_iface, &mut parts);
        tube_triangles.push(first..parts.tris.len());
    }
    let Parts {
        mut pos,
        mut tris,
        mut tri_params,
        rings,
        rim_edges,
        iface,
    } = parts;

    // Node: level k, centroid mesh, rim matched onto the interface rings.
    let dual = ds::dual(&mk);
    let n_tube = pos.len() as u32;
    let (map, gap) = stitch_node(&mk, &dual, &iface, &mut pos)?;
    let tubes = tube_triangles
        .into_iter()
        .zip(&iface)
        .map(|(triangles, interface)| super::Tube {
            triangles,
            interface: interface.clone(),
        })
        .collect();
    let node_normals = (0..dual.pos.len())
        .filter(|&f| map[f] >= n_tube)
        .map(|f| (map[f], super::place::limit_normal(&mk, f)))
        .collect();
    let nan = [[f64::NAN; 2]; 3];
    let mut node_tris = Vec::new();
    for poly in &dual.polys {
        let ids: Vec<u32> = poly.iter().map(|&f| map[f as usize]).collect();
        ds::triangulate(&pos, &ids, &mut node_tris);
    }
    tri_params.extend(std::iter::repeat_n(nan, node_tris.len()));
    tris.extend(node_tris);

    // Extraordinary vertices: the level-k faces that are not quads (F-descendants of the
    // cube-face polygons and of the V-faces of 3- or 5-valent control vertices).
    let extraordinary: Vec<u32> = (0..mk.faces.len())
        .filter(|&f| mk.faces[f].len() != 4)
        .map(|f| map[f])
        .collect();
    // F-faces keep their index through subdivision: face i of level 0 is face i at every
    // level, so the apex faces' centroids are the dual vertices of the same indices.
    let apex = net.apex_faces.iter().map(|&f| map[f]).collect();

    Ok(Tessellation {
        mesh: Mesh {
            positions: pos,
            triangles: tris,
        },
        rings,
        rim_edges,
        apex,
        extraordinary,
        tri_params,
        node_level: k,
        interface_gap_mm: gap,
        node_normals,
        tubes,
    })
}

/// Per tube, the v samples each (u span, v span) needs and the u steps of each span; and
/// the estimated triangle count of all tubes.
type TubePlan = (Vec<Vec<usize>>, Vec<usize>);

fn tube_plans(net: &Net, tol: f64, n_iface: usize) -> (Vec<TubePlan>, u64) {
    let p = net.sides;
    let ns = net.struts.len();
    let mut plans = Vec::with_capacity(ns);
    let mut est: u64 = 0;
    for s in 0..ns {
        let surf = &net.surf.tubes[s];
        let mut req_v = Vec::with_capacity(TUBE_SPANS);
        for i in 0..TUBE_SPANS {
            let mut row = Vec::with_capacity(p);
            for kk in 0..p {
                row.push(samples_for(mvv(surf, i, kk), tol / 3.0));
            }
            req_v.push(row);
        }
        let bld = Builder {
            surf,
            tol,
            pos: Vec::new(),
            tris: Vec::new(),
            tri_params: Vec::new(),
            v_off: net.surf.v_offset(s),
            flip: net.struts[s].mirrored,
            req_v,
        };
        let mut n_u: Vec<usize> = (0..TUBE_SPANS).map(|i| bld.n_u(i)).collect();
        if matches!(net.ends[s], EndRows::Cap { .. }) {
            // The flat cap span (sandwich point + two coincident polygons) needs one step.
            n_u[0] = 1;
        }
        for i in 0..TUBE_SPANS {
            let nv: u64 =
                bld.req_v[i].iter().map(|&n| n as u64).sum::<u64>() + (p * n_iface) as u64;
            est = est.saturating_add(2 * nv * n_u[i] as u64);
        }
        plans.push((bld.req_v, n_u));
    }
    (plans, est)
}

/// The mesh under construction: vertices, triangles with their (u, v) parameters, each
/// joint's ring in canonical order, the cap rims' edges and each tube's interface ring.
struct Parts {
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    tri_params: Vec<[[f64; 2]; 3]>,
    rings: Vec<Option<Vec<u32>>>,
    rim_edges: Vec<[u32; 2]>,
    iface: Vec<Vec<u32>>,
}

/// Tube `s` from its end to the interface ring, appended to `parts`.
fn tube(
    net: &Net,
    s: usize,
    tol: f64,
    req_v: Vec<Vec<usize>>,
    n_u: &[usize],
    n_iface: usize,
    parts: &mut Parts,
) {
    let p = net.sides;
    let surf = &net.surf.tubes[s];
    let mut bld = Builder {
        surf,
        tol,
        pos: std::mem::take(&mut parts.pos),
        tris: std::mem::take(&mut parts.tris),
        tri_params: std::mem::take(&mut parts.tri_params),
        v_off: net.surf.v_offset(s),
        flip: net.struts[s].mirrored,
        req_v,
    };
    let mut us_list = Vec::new();
    for (i, &n) in n_u.iter().enumerate() {
        for q in 0..n {
            us_list.push(i as f64 + q as f64 / n as f64);
        }
    }
    us_list.push(U_INTERFACE);
    let cap_id = match &net.ends[s] {
        EndRows::Cap { centre } => Some(bld.vertex(*centre)),
        EndRows::Joint { .. } => None,
    };
    let mut prev: Option<(Ring, f64)> = None;
    for &u in &us_list {
        let ring = if u == 0.0 {
            match &net.ends[s] {
                EndRows::Cap { .. } => bld.ring(u, &|_, _| 1, cap_id),
                EndRows::Joint { at, diameter, .. } => {
                    let n = ring_samples_per_span(p, tol, *diameter);
                    let r = bld.ring(u, &move |_, _| n, None);
                    let line = net.struts[s].line;
                    parts.rings[s] = Some(canonical_order(&bld.pos, &r, *at, line, p, n));
                    r
                }
            }
        } else if u == U_INTERFACE {
            let r = bld.ring(u, &|_, _| n_iface, None);
            parts.iface.push(r.id.clone());
            r
        } else {
            bld.ring(u, &|b, kk| b.count_at(u, kk), None)
        };
        // Cap rims: the ring one knot in from a capped end.
        if u == 1.0 && cap_id.is_some() {
            let n = ring.id.len();
            for t in 0..n {
                parts.rim_edges.push([ring.id[t], ring.id[(t + 1) % n]]);
            }
        }
        if let Some((pr, pu)) = &prev {
            bld.zip(pr, &ring, *pu, u);
        }
        prev = Some((ring, u));
    }
    parts.pos = bld.pos;
    parts.tris = bld.tris;
    parts.tri_params = bld.tri_params;
}

/// The node's centroid mesh onto the tubes: each rim vertex of strut s becomes the
/// nearest vertex of its interface ring (one to one), every other dual vertex a new
/// vertex in `pos`. Returns the dual-vertex → mesh-vertex map and the largest rim gap.
fn stitch_node(
    mk: &PolyMesh,
    dual: &ds::Dual,
    iface: &[Vec<u32>],
    pos: &mut Vec<[f64; 3]>,
) -> Result<(Vec<u32>, f64), CellError> {
    let mut map = vec![u32::MAX; dual.pos.len()];
    let mut gap: f64 = 0.0;
    for (s, ring) in iface.iter().enumerate() {
        let rim: Vec<usize> = (0..dual.pos.len())
            .filter(|&f| dual.on_boundary[f] && mk.tags[f] == s as u32)
            .collect();
        if rim.len() != ring.len() {
            return Err(CellError::Internal {
                what: "node rim and interface ring differ in length",
            });
        }
        let mut used = vec![false; ring.len()];
        for &f in &rim {
            let c = dual.pos[f];
            let (mut best, mut bi) = (f64::INFINITY, 0);
            for (i, &id) in ring.iter().enumerate() {
                let d = norm(sub(c, pos[id as usize]));
                if d < best {
                    best = d;
                    bi = i;
                }
            }
            if used[bi] {
                return Err(CellError::Internal {
                    what: "two node rim points match one interface vertex",
                });
            }
            used[bi] = true;
            map[f] = ring[bi];
            gap = gap.max(best);
        }
    }
    for (f, m) in map.iter_mut().enumerate() {
        if *m == u32::MAX {
            pos.push(dual.pos[f]);
            *m = (pos.len() - 1) as u32;
        }
    }
    Ok((map, gap))
}

/// Order a joint ring canonically (see `canonical_ring_point`).
fn canonical_order(
    pos: &[[f64; 3]],
    ring: &Ring,
    at: [f64; 3],
    line: [f64; 3],
    p: usize,
    n: usize,
) -> Vec<u32> {
    let (_, fa, ft) = line_frame(line);
    let start = TAU / p as f64;
    // Half the smallest angular spacing between samples is far more than rounding.
    let shift = 0.25 * TAU / (p * n) as f64;
    let mut keyed: Vec<(f64, u32)> = ring
        .id
        .iter()
        .map(|&id| {
            let d = sub(pos[id as usize], at);
            let ang = dot(d, ft).atan2(dot(d, fa));
            ((ang - start + shift).rem_euclid(TAU), id)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, id)| id).collect()
}

/// Move a joint ring's vertices onto the canonical positions (done after ordering), each
/// offset along its in-plane normal by `place::ring_offset`.
pub(crate) fn snap_ring(
    mesh: &mut Mesh,
    ring: &[u32],
    at: [f64; 3],
    line: [f64; 3],
    diameter: f64,
    sides: usize,
    tol: f64,
) -> f64 {
    let n = ring_samples_per_span(sides, tol, diameter);
    let mut worst: f64 = 0.0;
    for (m, &id) in ring.iter().enumerate() {
        let c = line_ring_point(at, line, diameter, sides, n, m);
        worst = worst.max(norm(sub(c, mesh.positions[id as usize])));
        mesh.positions[id as usize] = placed_ring_point(at, line, diameter, sides, n, m, tol);
    }
    worst
}

/// `line_ring_point` moved off the surface by `place::ring_offset` along the ring's
/// in-plane normal: where the welded ring of a joint is, in both cells.
pub fn placed_ring_point(
    at: [f64; 3],
    line: [f64; 3],
    diameter: f64,
    sides: usize,
    n: usize,
    m: usize,
    tol: f64,
) -> [f64; 3] {
    let c = line_ring_point(at, line, diameter, sides, n, m);
    let (delta, nn) = super::place::ring_offset(diameter, sides, n, m, tol);
    let (_, fa, ft) = line_frame(line);
    add(c, add(scale(fa, delta * nn[0]), scale(ft, delta * nn[1])))
}
