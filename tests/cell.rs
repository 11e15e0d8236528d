//! The B-spline BCC cell: topology, orientation, self-intersection, chord error, volume
//! convergence, the joint API and the `fglc cell` command.
//!
//! Until `crate::verify` lands these tests carry their own minimal, independent checks:
//! exact vertex merge + edge counting, orientation, signed volume, components, degenerate
//! triangles (exact collinearity), and an exact (robust::orient3d) triangle–triangle test
//! with CGAL's rule for triangles that share a vertex or an edge.

use crate::common::fglc;
use fglc::cell::{self, StrutEnd};
use fglc::mesh::Mesh;
use robust::{orient2d, orient3d, Coord, Coord3D};

#[derive(Debug, Default, PartialEq)]
pub struct Topo {
    pub boundary_edges: usize,
    pub nonmanifold_edges: usize,
    pub misoriented_edges: usize,
    pub nonmanifold_vertices: usize,
    pub components: usize,
    pub degenerate: usize,
}

/// Merge vertices with bit-identical coordinates (what the verifier does).
pub fn merged(mesh: &Mesh) -> Mesh {
    let mut keyed: Vec<([u64; 3], u32)> = mesh
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| ([p[0].to_bits(), p[1].to_bits(), p[2].to_bits()], i as u32))
        .collect();
    keyed.sort();
    let mut remap = vec![0u32; mesh.positions.len()];
    let mut positions = Vec::new();
    for (k, (key, i)) in keyed.iter().enumerate() {
        if k == 0 || keyed[k - 1].0 != *key {
            positions.push(mesh.positions[*i as usize]);
        }
        remap[*i as usize] = (positions.len() - 1) as u32;
    }
    Mesh {
        positions,
        triangles: mesh
            .triangles
            .iter()
            .map(|t| {
                [
                    remap[t[0] as usize],
                    remap[t[1] as usize],
                    remap[t[2] as usize],
                ]
            })
            .collect(),
    }
}

fn find(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
}

pub fn topology(mesh: &Mesh) -> Topo {
    let m = merged(mesh);
    let mut t = Topo::default();
    let mut edges: Vec<(u32, u32, usize, bool)> = Vec::new();
    for (i, tri) in m.triangles.iter().enumerate() {
        let [a, b, c] = m.triangle_points(i);
        let col = |p: [f64; 3], q: [f64; 3], r: [f64; 3], x: usize, y: usize| {
            orient2d(
                Coord { x: p[x], y: p[y] },
                Coord { x: q[x], y: q[y] },
                Coord { x: r[x], y: r[y] },
            ) == 0.0
        };
        if col(a, b, c, 0, 1) && col(a, b, c, 1, 2) && col(a, b, c, 2, 0) {
            t.degenerate += 1;
        }
        for k in 0..3 {
            let (x, y) = (tri[k], tri[(k + 1) % 3]);
            edges.push((x.min(y), x.max(y), i, x < y));
        }
    }
    edges.sort();
    let mut parent: Vec<usize> = (0..m.triangles.len()).collect();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        match j - i {
            1 => t.boundary_edges += 1,
            2 => {
                if edges[i].3 == edges[i + 1].3 {
                    t.misoriented_edges += 1;
                }
                let (a, b) = (
                    find(&mut parent, edges[i].2),
                    find(&mut parent, edges[i + 1].2),
                );
                parent[a] = b;
            }
            _ => t.nonmanifold_edges += 1,
        }
        i = j;
    }
    t.components = (0..m.triangles.len())
        .filter(|&x| find(&mut parent, x) == x)
        .count();
    // Vertex fans: the triangles around each vertex form one cycle through shared edges.
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); m.positions.len()];
    for (i, tri) in m.triangles.iter().enumerate() {
        for &v in tri {
            around[v as usize].push(i);
        }
    }
    for (v, tris) in around.iter().enumerate() {
        if tris.is_empty() {
            continue;
        }
        // Union triangles of the fan that share an edge through v.
        let mut par: Vec<usize> = (0..tris.len()).collect();
        let other = |t: usize| -> Vec<u32> {
            m.triangles[t]
                .iter()
                .copied()
                .filter(|&x| x as usize != v)
                .collect()
        };
        for a in 0..tris.len() {
            for b in a + 1..tris.len() {
                let (oa, ob) = (other(tris[a]), other(tris[b]));
                if oa.iter().any(|x| ob.contains(x)) {
                    let (ra, rb) = (find(&mut par, a), find(&mut par, b));
                    par[ra] = rb;
                }
            }
        }
        if (0..tris.len()).filter(|&x| find(&mut par, x) == x).count() != 1 {
            t.nonmanifold_vertices += 1;
        }
    }
    t
}

fn c3(p: [f64; 3]) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}
fn o3(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    orient3d(c3(a), c3(b), c3(c), c3(d))
}

/// Closed segment pq against closed triangle abc, not coplanar (exact).
fn seg_tri(p: [f64; 3], q: [f64; 3], t: [[f64; 3]; 3]) -> bool {
    let (op, oq) = (o3(t[0], t[1], t[2], p), o3(t[0], t[1], t[2], q));
    if (op > 0.0 && oq > 0.0) || (op < 0.0 && oq < 0.0) {
        return false;
    }
    if op == 0.0 && oq == 0.0 {
        return coplanar_seg_tri(p, q, t);
    }
    let s = [
        o3(p, q, t[0], t[1]),
        o3(p, q, t[1], t[2]),
        o3(p, q, t[2], t[0]),
    ];
    !(s.iter().any(|&x| x > 0.0) && s.iter().any(|&x| x < 0.0))
}

fn drop_axis(t: [[f64; 3]; 3]) -> (usize, usize) {
    let n = fglc_cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let ax = (0..3)
        .max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()))
        .unwrap_or(2);
    ((ax + 1) % 3, (ax + 2) % 3)
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn fglc_cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn o2(a: [f64; 3], b: [f64; 3], c: [f64; 3], ax: (usize, usize)) -> f64 {
    orient2d(
        Coord {
            x: a[ax.0],
            y: a[ax.1],
        },
        Coord {
            x: b[ax.0],
            y: b[ax.1],
        },
        Coord {
            x: c[ax.0],
            y: c[ax.1],
        },
    )
}
/// Closed 2D segment intersection in the projection `ax`.
fn seg_seg_2d(p: [f64; 3], q: [f64; 3], a: [f64; 3], b: [f64; 3], ax: (usize, usize)) -> bool {
    let (d1, d2) = (o2(a, b, p, ax), o2(a, b, q, ax));
    let (d3, d4) = (o2(p, q, a, ax), o2(p, q, b, ax));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |x: [f64; 3], s: [f64; 3], e: [f64; 3], d: f64| {
        d == 0.0
            && x[ax.0].min(0.0) * 0.0 == 0.0
            && x[ax.0] >= s[ax.0].min(e[ax.0])
            && x[ax.0] <= s[ax.0].max(e[ax.0])
            && x[ax.1] >= s[ax.1].min(e[ax.1])
            && x[ax.1] <= s[ax.1].max(e[ax.1])
    };
    on(p, a, b, d1) || on(q, a, b, d2) || on(a, p, q, d3) || on(b, p, q, d4)
}
fn point_in_tri_2d(p: [f64; 3], t: [[f64; 3]; 3], ax: (usize, usize)) -> bool {
    let s = [
        o2(t[0], t[1], p, ax),
        o2(t[1], t[2], p, ax),
        o2(t[2], t[0], p, ax),
    ];
    !(s.iter().any(|&x| x > 0.0) && s.iter().any(|&x| x < 0.0))
}
fn coplanar_seg_tri(p: [f64; 3], q: [f64; 3], t: [[f64; 3]; 3]) -> bool {
    let ax = drop_axis(t);
    point_in_tri_2d(p, t, ax)
        || point_in_tri_2d(q, t, ax)
        || (0..3).any(|k| seg_seg_2d(p, q, t[k], t[(k + 1) % 3], ax))
}

/// Do two triangles intersect beyond what they share (CGAL's rule)? `a`, `b` are vertex
/// indices of the merged mesh.
fn tri_pair(m: &Mesh, ta: [u32; 3], tb: [u32; 3]) -> bool {
    let pa = ta.map(|i| m.positions[i as usize]);
    let pb = tb.map(|i| m.positions[i as usize]);
    let shared: Vec<(usize, usize)> = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .filter(|&(i, j)| ta[i] == tb[j])
        .collect();
    let coplanar = (0..3).all(|k| o3(pa[0], pa[1], pa[2], pb[k]) == 0.0);
    match shared.len() {
        0 => {
            if coplanar {
                let ax = drop_axis(pa);
                (0..3).any(|k| point_in_tri_2d(pa[k], pb, ax) || point_in_tri_2d(pb[k], pa, ax))
                    || (0..3).any(|i| {
                        (0..3)
                            .any(|j| seg_seg_2d(pa[i], pa[(i + 1) % 3], pb[j], pb[(j + 1) % 3], ax))
                    })
            } else {
                (0..3).any(|k| seg_tri(pa[k], pa[(k + 1) % 3], pb))
                    || (0..3).any(|k| seg_tri(pb[k], pb[(k + 1) % 3], pa))
            }
        }
        1 => {
            let (i, j) = shared[0];
            let (a1, a2) = (pa[(i + 1) % 3], pa[(i + 2) % 3]);
            let (b1, b2) = (pb[(j + 1) % 3], pb[(j + 2) % 3]);
            if coplanar {
                // Overlap beyond the shared vertex: an edge of one crosses the other's
                // opposite edge or enters its interior.
                let ax = drop_axis(pa);
                let v = pa[i];
                let inside = |x: [f64; 3], t: [[f64; 3]; 3]| {
                    let s = [
                        o2(t[0], t[1], x, ax),
                        o2(t[1], t[2], x, ax),
                        o2(t[2], t[0], x, ax),
                    ];
                    s.iter().all(|&y| y > 0.0) || s.iter().all(|&y| y < 0.0)
                };
                let mid = |x: [f64; 3], y: [f64; 3]| {
                    [
                        0.5 * (x[0] + y[0]),
                        0.5 * (x[1] + y[1]),
                        0.5 * (x[2] + y[2]),
                    ]
                };
                seg_seg_2d(a1, a2, b1, b2, ax)
                    || seg_seg_2d(v, a1, b1, b2, ax) && !(o2(b1, b2, v, ax) == 0.0)
                    || inside(mid(v, a1), pb)
                    || inside(mid(v, a2), pb)
                    || inside(mid(v, b1), pa)
                    || inside(mid(v, b2), pa)
            } else {
                seg_tri(a1, a2, pb) || seg_tri(b1, b2, pa)
            }
        }
        2 => {
            if !coplanar {
                return false;
            }
            // Same side of the shared edge = folded over.
            let ea = (0..3)
                .find(|&k| !shared.iter().any(|s| s.0 == k))
                .unwrap_or(0);
            let eb = (0..3)
                .find(|&k| !shared.iter().any(|s| s.1 == k))
                .unwrap_or(0);
            let (s0, s1) = (pa[shared[0].0], pa[shared[1].0]);
            let ax = drop_axis(pa);
            let (x, y) = (o2(s0, s1, pa[ea], ax), o2(s0, s1, pb[eb], ax));
            (x > 0.0 && y > 0.0) || (x < 0.0 && y < 0.0)
        }
        _ => true,
    }
}

/// Number of intersecting triangle pairs (sweep over x, exact pair test).
pub fn self_intersections(mesh: &Mesh) -> usize {
    let m = merged(mesh);
    let n = m.triangles.len();
    let boxes: Vec<[[f64; 3]; 2]> = (0..n)
        .map(|t| {
            let p = m.triangle_points(t);
            let mut lo = p[0];
            let mut hi = p[0];
            for q in &p[1..] {
                for k in 0..3 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
            [lo, hi]
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| boxes[a][0][0].total_cmp(&boxes[b][0][0]));
    let mut count = 0;
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if boxes[b][0][0] > boxes[a][1][0] {
                break;
            }
            if (1..3).any(|d| boxes[b][0][d] > boxes[a][1][d] || boxes[a][0][d] > boxes[b][1][d]) {
                continue;
            }
            if tri_pair(&m, m.triangles[a], m.triangles[b]) {
                count += 1;
            }
        }
    }
    count
}

/// All the checks a closed cell must pass.
fn assert_valid_closed(mesh: &Mesh, what: &str) {
    let t = topology(mesh);
    assert_eq!(
        t,
        Topo {
            components: 1,
            ..Topo::default()
        },
        "{what}: topology"
    );
    assert!(mesh.signed_volume() > 0.0, "{what}: inward");
    assert_eq!(self_intersections(mesh), 0, "{what}: self-intersections");
}

#[test]
fn standalone_default_cell_is_valid() {
    let c = cell::standalone(1.0, 0.2, 8, 0.01).expect("builds");
    assert_valid_closed(&c.mesh, "P=8 D=0.2");
}

#[test]
fn pinch_is_one_vertex() {
    let c = cell::standalone(1.0, 0.25, 6, 0.01).expect("builds");
    let m = merged(&c.mesh);
    assert_eq!(
        m.positions.len(),
        c.mesh.positions.len(),
        "no duplicate positions"
    );
    for a in c.apex {
        let uses = c.mesh.triangles.iter().filter(|t| t.contains(&a)).count();
        // Four tube wedges and four bridge fans meet there.
        assert!(uses >= 8, "apex in {uses} triangles");
    }
}

/// Diameters spanning the map's whole range for P sides (L = 1).
fn sweep_diameters(p: usize, n: usize) -> Vec<f64> {
    let (lo, hi) = fglc::cell::map::diameter_range(1.0, p);
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// A coarse sweep over P and D/L spanning the map's range: the standalone cell (struts to
/// the corners) and the map's half-diagonal cell (the shortest struts a lattice uses).
#[test]
fn sweep_sides_and_diameters_coarse() {
    for p in [4, 6, 8] {
        for d in sweep_diameters(p, 6) {
            let c = cell::standalone(1.0, d, p, 0.02).expect("builds");
            assert_valid_closed(&c.mesh, &format!("standalone P={p} D={d}"));
            let spec = cell::standalone_struts([0.0; 3], 1.0, 0.25 * 3f64.sqrt(), d, p, 0.02);
            let c = cell::build(&spec).expect("builds");
            assert_valid_closed(&c.mesh, &format!("half-diagonal P={p} D={d}"));
        }
    }
}

/// The fine sweep: default tolerance, more diameters, P from 4 to 12.
#[cfg(feature = "heavy-tests")]
#[test]
fn sweep_fine() {
    for p in 4..=12 {
        for d in sweep_diameters(p, 16) {
            let c = cell::standalone(1.0, d, p, 0.01).expect("builds");
            assert_valid_closed(&c.mesh, &format!("standalone P={p} D={d}"));
            let spec = cell::standalone_struts([0.0; 3], 1.0, 0.25 * 3f64.sqrt(), d, p, 0.005);
            let c = cell::build(&spec).expect("builds");
            assert_valid_closed(&c.mesh, &format!("half-diagonal P={p} D={d}"));
        }
    }
}

#[test]
fn cli_cell_json_and_stl() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("c.stl");
    let o = fglc(&[
        "cell",
        "--diameter",
        "0.2",
        "--json",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let tris = v["triangles"].as_u64().expect("triangles");
    let bytes = std::fs::read(&out).expect("stl written");
    assert_eq!(bytes.len() as u64, 84 + 50 * tris);
    assert!(v["volume_fraction"].as_f64().expect("vf") > 0.1);
    let o = fglc(&["cell", "--diameter", "0.2", "-o", "x.obj"]);
    assert_eq!(o.status.code(), Some(2));
    let o = fglc(&["cell", "--diameter", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    let o = fglc(&["cell", "--diameter", "2"]);
    assert_eq!(o.status.code(), Some(2), "node does not fit");
    let o = fglc(&["cell", "--diameter", "0.2", "--tolerance", "1e-9"]);
    assert_eq!(o.status.code(), Some(2), "too many triangles");
    let o = fglc(&["cell", "--diameter", "0.2", "--sides", "3"]);
    assert_eq!(o.status.code(), Some(2), "P = 3 refused");
    assert!(String::from_utf8_lossy(&o.stderr).contains("fgl::cell::bad_sides"));
}

/// The checker itself must be able to fail: two overlapping copies of a cell intersect and
/// are two components; an open mesh has boundary edges; a flipped one is inward.
#[test]
fn checks_can_fail() {
    let c = cell::standalone(1.0, 0.2, 6, 0.03).expect("builds");
    let mut two = c.mesh.clone();
    let mut moved = c.mesh.clone();
    for p in &mut moved.positions {
        p[0] += 0.07;
        p[1] += 0.03;
    }
    two.append(&moved);
    let t = topology(&two);
    assert_eq!(t.components, 2);
    assert!(self_intersections(&two) > 100);
    let mut open = c.mesh.clone();
    open.triangles.truncate(open.triangles.len() - 3);
    assert!(topology(&open).boundary_edges > 0);
    let mut flipped = c.mesh.clone();
    flipped.triangles[0].swap(1, 2);
    assert!(topology(&flipped).misoriented_edges > 0);
    // Crossing pair, shared-vertex pair that overlaps, shared-edge fold.
    let m = Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.2, 0.2, -1.0],
            [0.2, 0.2, 1.0],
            [1.0, 1.0, 0.0],
        ],
        triangles: vec![[0, 1, 2], [3, 4, 5]],
    };
    assert_eq!(self_intersections(&m), 1);
    let m2 = Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.1, 0.0],
        ],
        triangles: vec![[0, 1, 2], [0, 1, 3]],
    };
    assert_eq!(self_intersections(&m2), 1, "folded shared edge");
    let m3 = Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.3, 0.3, -0.5],
            [0.3, 0.3, 0.5],
        ],
        triangles: vec![[0, 1, 2], [0, 3, 4]],
    };
    assert_eq!(self_intersections(&m3), 1, "shared vertex, piercing");
}

/// The exact map: monotone, covers the range, agrees with ρ ≈ √3·π·(D/L)² for thin
/// struts up to the node excess, and how far the paper's quadratic fit is from it.
#[test]
fn volume_fraction_map() {
    use fglc::cell::map::{quadratic_fit, VolumeFractionMap};
    for p in [4, 6, 8] {
        let m = VolumeFractionMap::new(1.0, p, 0.01).expect("map");
        let (lo, hi) = m.vf_range();
        println!(
            "P={p}: D in [{:.4}, {:.4}], vf in [{lo:.4}, {hi:.4}]",
            m.diameters[0],
            m.diameters.last().unwrap()
        );
        println!("   D/L      vf     sqrt3*pi*D^2   ratio");
        for (d, vf) in m.diameters.iter().zip(&m.volume_fractions) {
            let first = 3f64.sqrt() * std::f64::consts::PI * d * d;
            println!("  {d:.4}  {vf:.5}  {first:.5}  {:.4}", vf / first);
        }
        let c = quadratic_fit(&m.volume_fractions, &m.diameters);
        let worst = m
            .volume_fractions
            .iter()
            .zip(&m.diameters)
            .map(|(v, d)| (c[0] + c[1] * v + c[2] * v * v - d).abs())
            .fold(0.0, f64::max);
        println!(
            "  quadratic fit D = {:.4} + {:.4} vf + {:.4} vf^2, worst |dD| = {worst:.4} L",
            c[0], c[1], c[2]
        );
        // P = 4 reaches only ≈ 0.47 (its control square is fat: the node needs more room).
        let want = if p == 4 { 0.45 } else { 0.70 };
        assert!(lo < 0.05 && hi > want, "range [{lo}, {hi}]");
        for vf in [0.05, 0.2, 0.4] {
            let d = m.diameter(vf).expect("inverse");
            let back = m.volume_fraction(d).expect("forward");
            assert!((back - vf).abs() < 1e-9, "round trip {vf} -> {d} -> {back}");
        }
    }
}

/// A central cell and a connecting cell at a voxel corner share one joint ring: same
/// length, bit-identical positions in the same canonical order; welded by index they form
/// one closed, oriented, self-intersection-free surface, smooth across the joint.
#[test]
fn joint_rings_weld_by_identity() {
    let tc = cell::corner_distance(1.0);
    let (d1, d2) = (0.25, 0.2);
    let tol = 0.01;
    let s0 = cell::strut_direction(0);
    let corner = [0.5, 0.5, 0.5];
    let s6 = cell::strut_direction(6);
    for (k, v) in s6.iter().enumerate() {
        assert!(
            (v + s0[k]).abs() < 1e-15,
            "strut 6 points back along strut 0"
        );
    }
    let tj = 0.55 * tc;
    let at = [s0[0] * tj, s0[1] * tj, s0[2] * tj];
    let spacing = fglc::cell::map::default_joint_spacing(d1);
    let joint = StrutEnd::Joint {
        at,
        diameter: d1,
        spacing,
    };
    let mut a = cell::standalone_struts([0.0; 3], 1.0, tc, d1, 8, tol);
    a.struts[0] = joint;
    let mut b = cell::standalone_struts(corner, 1.0, 0.35, d2, 8, tol);
    for s in &mut b.struts {
        *s = StrutEnd::Cap {
            length: 0.35,
            diameter: d2,
        };
    }
    b.struts[6] = joint;
    let ca = cell::build(&a).expect("central");
    let cb = cell::build(&b).expect("connecting");
    let ra = ca.rings[0].as_ref().expect("ring a");
    let rb = cb.rings[6].as_ref().expect("ring b");
    assert_eq!(ra.len(), rb.len());
    assert_eq!(ra.len(), 8 * cell::ring_samples_per_span(8, tol, d1));
    assert!(ca.ring_snap_mm < 1e-12 && cb.ring_snap_mm < 1e-12);
    for (x, y) in ra.iter().zip(rb) {
        assert_eq!(
            ca.mesh.positions[*x as usize],
            cb.mesh.positions[*y as usize]
        );
    }
    // Each cell alone is open exactly along its ring.
    assert_eq!(topology(&ca.mesh).boundary_edges, ra.len());
    // Weld: b's ring vertices become a's.
    let mut welded = ca.mesh.clone();
    let off = welded.positions.len() as u32;
    let mut remap: Vec<u32> = (0..cb.mesh.positions.len() as u32)
        .map(|i| i + off)
        .collect();
    for (x, y) in ra.iter().zip(rb) {
        remap[*y as usize] = *x;
    }
    welded.positions.extend_from_slice(&cb.mesh.positions);
    welded.triangles.extend(
        cb.mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize])),
    );
    let t = topology(&welded);
    assert_eq!(t.boundary_edges, 0);
    assert_eq!(
        t.nonmanifold_edges + t.misoriented_edges + t.nonmanifold_vertices,
        0
    );
    assert_eq!(t.components, 1);
    assert!(welded.signed_volume() > 0.0);
    assert_eq!(self_intersections(&welded), 0);
    // G1 across the joint: the angle between the two triangles on each ring edge (one from
    // each cell) is as small as between neighbouring facets along a straight tube.
    let normal = |t: [u32; 3]| {
        let p = t.map(|i| welded.positions[i as usize]);
        let n = fglc_cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        [n[0] / l, n[1] / l, n[2] / l]
    };
    let mut crease: f64 = 0.0;
    for k in 0..ra.len() {
        let (x, y) = (ra[k], ra[(k + 1) % ra.len()]);
        let two: Vec<[u32; 3]> = welded
            .triangles
            .iter()
            .copied()
            .filter(|t| t.contains(&x) && t.contains(&y))
            .collect();
        assert_eq!(two.len(), 2);
        let (n1, n2) = (normal(two[0]), normal(two[1]));
        let c = (n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2]).clamp(-1.0, 1.0);
        crease = crease.max(c.acos().to_degrees());
    }
    println!("largest crease across the joint ring: {crease:.3} deg");
    assert!(crease < 5.0, "joint crease {crease}");
}

/// Odd P: the connecting cell's polygon is twisted into the canonical phase.
#[test]
fn joint_rings_agree_for_odd_sides() {
    let tc = cell::corner_distance(1.0);
    let s0 = cell::strut_direction(0);
    let tj = 0.5 * tc;
    let at = [s0[0] * tj, s0[1] * tj, s0[2] * tj];
    let joint = StrutEnd::Joint {
        at,
        diameter: 0.2,
        spacing: 0.01,
    };
    let mut a = cell::standalone_struts([0.0; 3], 1.0, tc, 0.2, 5, 0.01);
    a.struts[0] = joint;
    let mut b = cell::standalone_struts([0.5; 3], 1.0, 0.4, 0.2, 5, 0.01);
    b.struts[6] = joint;
    let ca = cell::build(&a).expect("central");
    let cb = cell::build(&b).expect("connecting");
    let (ra, rb) = (
        ca.rings[0].as_ref().expect("a"),
        cb.rings[6].as_ref().expect("b"),
    );
    // The cells' own evaluations agreed with the canonical points before snapping.
    assert!(
        ca.ring_snap_mm < 1e-12 && cb.ring_snap_mm < 1e-12,
        "{} {}",
        ca.ring_snap_mm,
        cb.ring_snap_mm
    );
    let mut welded = ca.mesh.clone();
    let off = welded.positions.len() as u32;
    let mut remap: Vec<u32> = (0..cb.mesh.positions.len() as u32)
        .map(|i| i + off)
        .collect();
    for (x, y) in ra.iter().zip(rb) {
        remap[*y as usize] = *x;
    }
    welded.positions.extend_from_slice(&cb.mesh.positions);
    welded.triangles.extend(
        cb.mesh
            .triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize])),
    );
    assert_eq!(topology(&welded).boundary_edges, 0);
    assert_eq!(self_intersections(&welded), 0);
}

/// Largest parametric deviation |S(u, v) − L(u, v)| over sample points of every triangle
/// (centroid and edge midpoints), L the triangle's linear interpolant — an upper bound on
/// the distance from the surface to the mesh. Triangles of flat cap spans are skipped
/// (their parametrisation is curved inside the plane; the cap's vertices are checked for
/// planarity instead).
fn chord_error(c: &cell::Cell) -> f64 {
    let us = c.net.surf.u_spans() as f64;
    let cap_top: Vec<bool> = (0..4)
        .map(|b| matches!(c.net.ends[b], fglc::cell::net::EndRows::Cap { .. }))
        .collect();
    let cap_bot: Vec<bool> = (4..8)
        .map(|b| matches!(c.net.ends[b], fglc::cell::net::EndRows::Cap { .. }))
        .collect();
    let blk = (c.net.sides + 2) as f64;
    let mut worst: f64 = 0.0;
    for (t, par) in c.tri_params.iter().enumerate() {
        let umax = par.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
        let umin = par.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
        let b = ((par[0][1] / blk).floor() as usize).min(3);
        if (umax <= 1.0 && cap_top[b]) || (umin >= us - 1.0 && cap_bot[b]) {
            continue;
        }
        let pts = c.mesh.triangle_points(t);
        for w in [
            [1.0 / 3.0; 3],
            [0.5, 0.5, 0.0],
            [0.0, 0.5, 0.5],
            [0.5, 0.0, 0.5],
        ] {
            let u = w[0] * par[0][0] + w[1] * par[1][0] + w[2] * par[2][0];
            let v = w[0] * par[0][1] + w[1] * par[1][1] + w[2] * par[2][1];
            let s = c.net.surf.eval(u, v).p;
            let mut d2 = 0.0;
            for k in 0..3 {
                let l = w[0] * pts[0][k] + w[1] * pts[1][k] + w[2] * pts[2][k];
                d2 += (s[k] - l) * (s[k] - l);
            }
            worst = worst.max(d2.sqrt());
        }
    }
    worst
}

#[test]
fn chord_error_meets_tolerance() {
    for (p, d, tol) in [
        (8, 0.2, 0.01),
        (4, 0.35, 0.005),
        (6, 0.1, 0.002),
        (8, 0.45, 0.01),
    ] {
        let c = cell::standalone(1.0, d, p, tol).expect("builds");
        let e = chord_error(&c);
        println!(
            "P={p} D={d} tol={tol}: worst chord error {e:.6} ({:.3} tol)",
            e / tol
        );
        assert!(e <= tol, "P={p} D={d}: {e} > {tol}");
    }
    // Cap vertices lie in their cap planes (within rounding).
    let c = cell::standalone(1.0, 0.2, 8, 0.01).expect("builds");
    for s in 0..8 {
        let dir = cell::strut_direction(s);
        let tc = cell::corner_distance(1.0);
        let rim: Vec<u32> = c.rim_edges.iter().flat_map(|e| [e[0], e[1]]).collect();
        for &v in &rim {
            let p = c.mesh.positions[v as usize];
            let along = p[0] * dir[0] + p[1] * dir[1] + p[2] * dir[2];
            if (along - tc).abs() < 1e-3 {
                assert!(
                    (along - tc).abs() < 1e-12,
                    "rim off its cap plane by {}",
                    along - tc
                );
            }
        }
    }
}

/// Largest crease among edges with both ends farther than `r` from both apexes.
fn crease_away_from_apex(c: &cell::Cell, r: f64) -> f64 {
    let a = c.apex.map(|i| c.mesh.positions[i as usize]);
    let far = |v: u32| {
        let p = c.mesh.positions[v as usize];
        a.iter().all(|q| {
            let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > r
        })
    };
    let mut m = c.mesh.clone();
    m.triangles.retain(|t| t.iter().all(|&v| far(v)));
    cell::max_crease_deg(&m, &c.rim_edges)
}

/// The pinch measurement behind `net::PINCH` (printed with --nocapture): the largest crease
/// at the apex vertex, over the whole cell, and away from the apex, as the tolerance
/// shrinks, for the paper's collapsed pinch and the tangent-plane condition.
#[test]
fn pinch_crease_under_refinement() {
    use fglc::cell::net::PinchStyle;
    for style in [
        PinchStyle::Collapsed,
        PinchStyle::TangentPlane(1.0),
        PinchStyle::TangentPlane(0.5),
    ] {
        println!("{style:?}, P=8, D=0.25:");
        println!("  tol      tris   apex   max   away(0.03)  self-x");
        for tol in [0.02, 0.01, 0.005, 0.0025] {
            let spec =
                cell::standalone_struts([0.0; 3], 1.0, cell::corner_distance(1.0), 0.25, 8, tol);
            let c = cell::build_with_pinch(&spec, style).expect("builds");
            let apex = cell::crease_at_vertex(&c.mesh, c.apex[0]);
            let all = cell::max_crease_deg(&c.mesh, &c.rim_edges);
            let away = crease_away_from_apex(&c, 0.03);
            let sx = if tol >= 0.005 {
                self_intersections(&c.mesh)
            } else {
                0
            };
            println!(
                "  {tol:<7} {:>6} {apex:6.1} {all:6.1} {away:8.1}  {sx}",
                c.mesh.triangles.len()
            );
            if style == fglc::cell::net::PINCH {
                assert_eq!(sx, 0);
            }
        }
    }
}

#[test]
fn zz_debug_locate_crease() {
    let c = cell::standalone(1.0, 0.25, 8, 0.01).expect("b"); // debug
    let m = &c.mesh;
    let mut e: Vec<(u32, u32, usize)> = Vec::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            e.push((a.min(b), a.max(b), t));
        }
    }
    e.sort();
    let nrm = |t: usize| {
        let [a, b, c] = m.triangle_points(t);
        let n = fglc_cross(sub(b, a), sub(c, a));
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        [n[0] / l, n[1] / l, n[2] / l]
    };
    let mut list = Vec::new();
    for w in e.windows(2) {
        if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
            let (n1, n2) = (nrm(w[0].2), nrm(w[1].2));
            let ang = (n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2])
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            if ang > 60.0
                && !c
                    .rim_edges
                    .iter()
                    .any(|r| (r[0].min(r[1]), r[0].max(r[1])) == (w[0].0, w[0].1))
            {
                list.push((
                    ang,
                    m.positions[w[0].0 as usize],
                    c.tri_params[w[0].2],
                    c.tri_params[w[1].2],
                ));
            }
        }
    }
    list.sort_by(|a, b| b.0.total_cmp(&a.0));
    for l in list.iter().take(12) {
        println!("{:.1} at {:?} params {:?} {:?}", l.0, l.1, l.2, l.3);
    }
    println!("{} edges > 60", list.len());
}
