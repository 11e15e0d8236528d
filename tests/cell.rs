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

/// All the checks a closed cell must pass, by the project's verifier.
fn assert_valid_closed(mesh: &Mesh, what: &str) {
    let v = fglc::verify::verify(mesh, None);
    let r = &v.verify;
    assert!(
        r.passed
            && r.watertight
            && r.consistently_oriented
            && r.outward
            && r.self_intersections == 0
            && r.components == 1
            && r.degenerate_triangles == 0,
        "{what}: {r:?}"
    );
}

/// The same, by this file's independent checks.
fn assert_valid_closed_own(mesh: &Mesh, what: &str) {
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
    assert_valid_closed_own(&c.mesh, "P=8 D=0.2");
}

/// Cells exported by `fglc cell` in every format, read back and verified: the verifier and
/// this file's independent checks agree, and the printed crease matches the verifier's
/// once the designed cap rims are set aside.
#[test]
fn exported_cells_verify_after_reading_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (p, d) in [(8, 0.2), (6, 0.35), (4, 0.1)] {
        for ext in ["stl", "obj", "ply", "3mf"] {
            let out = dir.path().join(format!("c{p}.{ext}"));
            let o = fglc(&[
                "cell",
                "--diameter",
                &d.to_string(),
                "--sides",
                &p.to_string(),
                "-o",
                out.to_str().expect("utf8"),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let bytes = std::fs::read(&out).expect("written");
            let m = fglc::mesh::io::read_mesh(&bytes, out.to_str().expect("utf8")).expect("reads");
            let what = format!("P={p} D={d} .{ext}");
            assert_valid_closed(&m, &what);
            let welded = fglc::mesh::weld::weld(&m);
            assert_valid_closed_own(&welded, &what);
            let v = fglc::verify::verify(&m, None);
            let own = cell::standalone(1.0, d, p, 0.01).expect("builds");
            assert_eq!(v.mesh.triangles, own.mesh.triangles.len(), "{what}");
            // The verifier counts every edge, the cap rims (90° by design) included: it
            // finds the cell's own figure over all edges, and the smooth surface's figure
            // (rims left out) is far below the rims. The vertex placement moves a rim
            // vertex within its cap plane and the tube's next ring by its own offset, which
            // tilts the wall by a few hundredths of a degree: the rim stays 90° to 0.1°.
            // The smooth surface stays below 60° (a level-1 node of 4 sides, 52°, at the
            // extraordinary points).
            let vo = fglc::verify::verify(&own.mesh, None);
            let all = cell::max_crease_deg(&own.mesh, &[]);
            let mine = own.summary(1.0, d).max_crease_deg;
            assert!(
                (vo.verify.max_crease_deg - all).abs() < 1e-6,
                "{what}: {} vs {all}",
                vo.verify.max_crease_deg
            );
            assert!(
                (all - 90.0).abs() < 0.1 && mine < 60.0,
                "{what}: {all} {mine}"
            );
        }
        // fglc verify on the STL agrees.
        let stl = dir.path().join(format!("c{p}.stl"));
        let o = fglc(&["verify", stl.to_str().expect("utf8"), "--json"]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
}

/// The node is welded to the tubes by identity: no two vertices share a position, and the
/// rim points of the Doo–Sabin node agree with the tube's interface ring to rounding.
#[test]
fn node_and_tubes_share_the_interface() {
    for p in [3, 4, 6, 8] {
        let c = cell::standalone(1.0, 0.2, p, 0.01).expect("builds");
        let m = merged(&c.mesh);
        assert_eq!(
            m.positions.len(),
            c.mesh.positions.len(),
            "P={p}: no duplicate positions"
        );
        assert!(c.interface_gap_mm < 1e-13, "P={p}: {}", c.interface_gap_mm);
        // The axis vertices are on the axis (x = y = 0 to rounding).
        for a in c.apex {
            let q = c.mesh.positions[a as usize];
            assert!(q[0].abs() < 1e-12 && q[1].abs() < 1e-12, "P={p}: {q:?}");
        }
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
    for p in [3, 4, 6, 8] {
        for d in std::iter::once(0.005).chain(sweep_diameters(p, 6)) {
            let c = cell::standalone(1.0, d, p, 0.02).expect("builds");
            assert_valid_closed(&c.mesh, &format!("standalone P={p} D={d}"));
            let spec = cell::standalone_struts([0.0; 3], 0.25 * 3f64.sqrt(), d, p, 0.02);
            let c = cell::build(&spec).expect("builds");
            assert_valid_closed(&c.mesh, &format!("half-diagonal P={p} D={d}"));
        }
    }
}

/// The fine sweep: default tolerance, more diameters, P from 4 to 12.
#[cfg(feature = "heavy-tests")]
#[test]
fn sweep_fine() {
    for p in 3..=12 {
        for d in sweep_diameters(p, 16) {
            let c = cell::standalone(1.0, d, p, 0.01).expect("builds");
            assert_valid_closed(&c.mesh, &format!("standalone P={p} D={d}"));
            let spec = cell::standalone_struts([0.0; 3], 0.25 * 3f64.sqrt(), d, p, 0.005);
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
    let o = fglc(&["cell", "--diameter", "0.2", "-o", "x.step"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fgl::cell::unknown_format"));
    let o = fglc(&["cell", "--diameter", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    for bad in ["2", "0.6", "1e-300", "NaN"] {
        let o = fglc(&["cell", "--diameter", bad]);
        assert_eq!(o.status.code(), Some(2), "diameter {bad}");
    }
    let o = fglc(&["cell", "--diameter", "0.2", "--size", "1e300"]);
    assert_eq!(o.status.code(), Some(2), "absurd size");
    let o = fglc(&["cell", "--diameter", "0.2", "--tolerance", "1e-9"]);
    assert_eq!(o.status.code(), Some(2), "too many triangles");
    let o = fglc(&["cell", "--diameter", "0.2", "--sides", "3"]);
    assert_eq!(o.status.code(), Some(0), "P = 3 builds");
    let o = fglc(&["cell", "--diameter", "0.2", "--sides", "2"]);
    assert_eq!(o.status.code(), Some(2), "P = 2 refused");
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
        // P = 4 reaches only ≈ 0.58 (measured; see the cell module doc).
        let want = if p == 4 { 0.55 } else { 0.70 };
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
    let mut a = cell::standalone_struts([0.0; 3], tc, d1, 8, tol);
    a.struts[0] = joint;
    let mut b = cell::standalone_struts(corner, 0.35, d2, 8, tol);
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
    let mut a = cell::standalone_struts([0.0; 3], tc, 0.2, 5, 0.01);
    a.struts[0] = joint;
    let mut b = cell::standalone_struts([0.5; 3], 0.4, 0.2, 5, 0.01);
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

/// Largest parametric deviation |S(u, v) − L(u, v)| over sample points of every tube
/// triangle (centroid and edge midpoints), L the triangle's linear interpolant — an upper
/// bound on the distance from the surface to the mesh. Triangles of flat cap spans are
/// skipped (their parametrisation is curved inside the plane; the cap's vertices are
/// checked for planarity instead); node triangles have no parameters (NaN) and are
/// measured by `node_chord_error`.
fn chord_error(c: &cell::Cell) -> f64 {
    let stride = (c.net.sides + 1) as f64;
    let mut worst: f64 = 0.0;
    for (t, par) in c.tri_params.iter().enumerate() {
        if par[0][0].is_nan() {
            continue;
        }
        let umax = par.iter().map(|p| p[0]).fold(f64::MIN, f64::max);
        let s = ((par[0][1] / stride).floor() as usize).min(c.net.ends.len() - 1);
        if umax <= 1.0 && matches!(c.net.ends[s], fglc::cell::net::EndRows::Cap { .. }) {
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
            let sp = c.net.surf.eval(u, v).p;
            let mut d2 = 0.0;
            for k in 0..3 {
                let l = w[0] * pts[0][k] + w[1] * pts[1][k] + w[2] * pts[2][k];
                d2 += (sp[k] - l) * (sp[k] - l);
            }
            worst = worst.max(d2.sqrt());
        }
    }
    worst
}

/// Distance from point q to triangle abc (its closest point by `verify::distance`).
fn point_triangle_distance(q: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let e = sub(q, fglc::verify::distance::closest_on_triangle(q, [a, b, c]));
    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
}

/// The node's chord error: the largest distance from the limit points of a level `k + 2`
/// Doo–Sabin mesh (its face centroids, 16 per level-k face) to the cell's triangles. The
/// limit surface has no cheap exact evaluator; these points are exactly on it.
fn node_chord_error(c: &cell::Cell) -> f64 {
    use fglc::cell::{ds, tess};
    let fine = tess::node_at_level(&c.net.node_mesh, c.node_level + 2);
    let node_tris: Vec<usize> = (0..c.mesh.triangles.len())
        .filter(|&t| c.tri_params[t][0][0].is_nan())
        .collect();
    // Bucket the node triangles by a coarse grid of their bounding boxes.
    let boxes: Vec<[[f64; 3]; 2]> = node_tris
        .iter()
        .map(|&t| {
            let p = c.mesh.triangle_points(t);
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
    let mut worst: f64 = 0.0;
    for f in 0..fine.faces.len() {
        let q = ds::centroid(&fine, f);
        // Candidates: triangles whose box, grown by the current best, contains q.
        let mut best = f64::INFINITY;
        let mut r = c.net.diameter * 0.05;
        while best.is_infinite() {
            for (i, &t) in node_tris.iter().enumerate() {
                let b = &boxes[i];
                if (0..3).all(|k| q[k] >= b[0][k] - r && q[k] <= b[1][k] + r) {
                    let p = c.mesh.triangle_points(t);
                    best = best.min(point_triangle_distance(q, p[0], p[1], p[2]));
                }
            }
            r *= 2.0;
            if r > 10.0 * c.net.diameter {
                break;
            }
        }
        // Points of the fine mesh's rim strip lie on the tube side of the interface
        // (Doo–Sabin there IS the tube) and may be nearer the tube triangles; the node
        // triangles still bound them.
        worst = worst.max(best);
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
        let en = node_chord_error(&c);
        println!(
            "P={p} D={d} tol={tol}: worst chord error tubes {e:.6} ({:.3} tol), node {en:.6} ({:.3} tol, level {})",
            e / tol,
            en / tol,
            c.node_level
        );
        assert!(e <= tol, "P={p} D={d}: {e} > {tol}");
        assert!(en <= tol, "P={p} D={d}: node {en} > {tol}");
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

/// Largest crease among edges with both ends farther than `r` from every extraordinary
/// vertex of the node.
fn crease_away_from(c: &cell::Cell, r: f64) -> f64 {
    let a: Vec<[f64; 3]> = c
        .extraordinary
        .iter()
        .map(|&i| c.mesh.positions[i as usize])
        .collect();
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

/// The node's smoothness (printed with --nocapture): the largest crease over the whole cell,
/// at the extraordinary vertices and away from them, as the tolerance shrinks; and, at the
/// extraordinary points, the spread of the normals of the centroid mesh's triangles around
/// them as the Doo–Sabin level grows (G1: it shrinks toward 0; a cone point keeps it).
#[test]
fn node_crease_under_refinement() {
    use fglc::cell::ds;
    for (p, d) in [(8, 0.25), (4, 0.3), (6, 0.4)] {
        println!("P={p}, D={d}:");
        println!("  tol      level   tris   extraord.  max   away(0.03)  self-x");
        let mut last_ev = f64::INFINITY;
        for tol in [0.02, 0.01, 0.005, 0.0025] {
            let spec = cell::standalone_struts([0.0; 3], cell::corner_distance(1.0), d, p, tol);
            let c = cell::build(&spec).expect("builds");
            let ev = c
                .extraordinary
                .iter()
                .map(|&v| cell::crease_at_vertex(&c.mesh, v))
                .fold(0.0, f64::max);
            let all = cell::max_crease_deg(&c.mesh, &c.rim_edges);
            let away = crease_away_from(&c, 0.03);
            let sx = if tol >= 0.005 {
                self_intersections(&c.mesh)
            } else {
                0
            };
            println!(
                "  {tol:<7} {:>5} {:>7} {ev:8.1} {all:8.1} {away:8.1}  {sx}",
                c.node_level,
                c.mesh.triangles.len()
            );
            assert_eq!(sx, 0);
            assert!(
                ev <= last_ev + 1e-9,
                "crease at the extraordinary points grows"
            );
            last_ev = ev;
        }
        // Normal spread around each extraordinary point of the node mesh alone, by level.
        let c = cell::standalone(1.0, d, p, 0.01).expect("builds");
        let mut line = String::new();
        let mut spreads = Vec::new();
        for level in 1..=6 {
            let m = fglc::cell::tess::node_at_level(&c.net.node_mesh, level);
            let dual = ds::dual(&m);
            let mut tris = Vec::new();
            for poly in &dual.polys {
                ds::triangulate(&dual.pos, poly, &mut tris);
            }
            let mesh = Mesh {
                positions: dual.pos.clone(),
                triangles: tris,
            };
            // Spread: the largest angle between any two triangle normals around the vertex.
            let mut worst: f64 = 0.0;
            for f in (0..m.faces.len()).filter(|&f| m.faces[f].len() != 4) {
                let ns: Vec<[f64; 3]> = mesh
                    .triangles
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.contains(&(f as u32)))
                    .map(|(t, _)| {
                        let q = mesh.triangle_points(t);
                        let n = fglc_cross(sub(q[1], q[0]), sub(q[2], q[0]));
                        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                        [n[0] / l, n[1] / l, n[2] / l]
                    })
                    .collect();
                for a in &ns {
                    for b in &ns {
                        let cs = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
                        worst = worst.max(cs.acos().to_degrees());
                    }
                }
            }
            line += &format!(" level {level}: {worst:.2} deg;");
            spreads.push(worst);
        }
        println!("  normal spread around the extraordinary points:{line}");
        // G1: the spread shrinks level by level (roughly halving: the neighbourhood does).
        for w in spreads.windows(2).skip(1) {
            assert!(w[1] < w[0], "spread {spreads:?}");
        }
        assert!(spreads[5] < 0.25 * spreads[1], "spread {spreads:?}");
    }
}

/// Volume converges as the tolerance shrinks (printed with --nocapture; the differences to
/// the finest mesh shrink roughly in proportion to the tolerance).
#[test]
fn volume_converges_with_tolerance() {
    let tols = [0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125];
    let vols: Vec<(f64, f64, usize)> = tols
        .iter()
        .map(|&t| {
            let c = cell::standalone(1.0, 0.2, 8, t).expect("builds");
            (
                c.mesh.signed_volume(),
                c.mesh.area(),
                c.mesh.triangles.len(),
            )
        })
        .collect();
    let (vf, af, _) = *vols.last().expect("finest");
    println!("  tol       triangles  volume        |V - V_fine|   area");
    for (t, (v, a, n)) in tols.iter().zip(&vols) {
        println!(
            "  {t:<8}  {n:>9}  {v:.8}  {:.3e}     {a:.6}",
            (v - vf).abs()
        );
    }
    // With the vertex placement the mesh is not inscribed, so the error is not monotone
    // in the tolerance (it was, when every facet lay inside): it stays within the 0.5 %
    // LANGUAGE.md promises at every tolerance and must fall overall.
    let err: Vec<f64> = vols.iter().map(|v| (v.0 - vf).abs()).collect();
    for e in &err {
        assert!(*e <= 0.005 * vf, "volume within 0.5 %: {err:?}");
    }
    assert!(
        err[tols.len() - 2] < 0.05 * err[0],
        "volume converges: {err:?}"
    );
    let _ = af;
}

/// LANGUAGE.md `lattice.tolerance`: the mesh's volume stays within 0.5 % of the exact
/// surface's at any tolerance, for the default 8 sides over the map's diameters and
/// tolerances from 1 % to 20 % of the cell. The exact volume is the same cell's at a
/// tolerance 14 to 280 times finer (itself converged to well below 0.05 %,
/// `volume_converges_with_tolerance`).
#[test]
fn placed_volume_is_exact_over_diameters_and_tolerances() {
    for p in [8] {
        for d in [0.15, 0.25, 0.35, 0.45] {
            let exact = cell::standalone(1.0, d, p, 0.0007)
                .expect("fine")
                .mesh
                .signed_volume();
            for tol in [0.01, 0.02, 0.05, 0.1, 0.2] {
                let c = cell::standalone(1.0, d, p, tol).expect("builds");
                let err = c.mesh.signed_volume() / exact - 1.0;
                println!(
                    "P={p} D={d} tol={tol}: {} triangles, volume error {:+.3} %",
                    c.mesh.triangles.len(),
                    100.0 * err
                );
                assert!(err.abs() <= 0.005, "P={p} D={d} tol={tol}: {err:+.5}");
                assert_valid_closed(&c.mesh, &format!("P={p} D={d} tol={tol}"));
            }
        }
    }
}

fn round_sig(x: f64, sig: i32) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let e = x.abs().log10().floor() as i32;
    let f = 10f64.powi(sig - 1 - e);
    (x * f).round() / f
}

/// Golden statistics of a few cells (counts, volume, area, bounding box; floats rounded
/// to 9 significant digits).
#[test]
fn golden_cell_statistics() {
    let mut out = Vec::new();
    for (p, d) in [
        (3, 0.2),
        (4, 0.15),
        (6, 0.25),
        (8, 0.1),
        (8, 0.2),
        (8, 0.35),
    ] {
        let c = cell::standalone(1.0, d, p, 0.01).expect("builds");
        let bb = c.mesh.bbox().expect("bbox");
        let s = c.summary(1.0, d);
        out.push(serde_json::json!({
            "sides": p,
            "diameter": d,
            "vertices": c.mesh.positions.len(),
            "triangles": c.mesh.triangles.len(),
            "volume": round_sig(c.mesh.signed_volume(), 9),
            "area": round_sig(c.mesh.area(), 9),
            "bbox": bb.map(|q| q.map(|x| round_sig(x, 9))),
            "max_crease_deg": round_sig(s.max_crease_deg, 6),
        }));
    }
    insta::with_settings!({snapshot_path => "../golden/cell", prepend_module_to_snapshot => false}, {
        insta::assert_json_snapshot!("cell_statistics", out);
    });
}

/// Thin struts: the exact unit volume fraction approaches the first-order BCC formula
/// ρ ≈ √3·π·(D/L)² (8 struts of length √3/2·L, cross-section πD²/4), measured at a
/// tolerance proportional to D so that the chord loss is the same small fraction for each.
/// The formula counts the node region 8 times; the real node holds less, a deficit of order
/// D³ per node, so ρ/ρ₁ = 1 − k·D/L: the ratio must fall linearly and extrapolate to 1.
#[test]
fn thin_struts_match_first_order_bcc() {
    let ds = [0.03, 0.06, 0.1];
    let mut ratios = Vec::new();
    for d in ds {
        let vf = fglc::cell::map::unit_volume_fraction(1.0, d, 8, d / 100.0).expect("unit");
        let first = 3f64.sqrt() * std::f64::consts::PI * d * d;
        println!(
            "D/L = {d}: vf = {vf:.6}, sqrt3*pi*D^2 = {first:.6}, ratio {:.4}",
            vf / first
        );
        ratios.push(vf / first);
    }
    // Least-squares line ratio = a + b·D.
    let n = ds.len() as f64;
    let (sx, sy) = (ds.iter().sum::<f64>(), ratios.iter().sum::<f64>());
    let sxx: f64 = ds.iter().map(|x| x * x).sum();
    let sxy: f64 = ds.iter().zip(&ratios).map(|(x, y)| x * y).sum();
    let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    let a = (sy - b * sx) / n;
    println!(
        "ratio = {a:.4} + ({b:.3})·D/L: node deficit ≈ {:.2}·(D/L)³ per unit",
        -b * 3f64.sqrt() * std::f64::consts::PI
    );
    assert!((a - 1.0).abs() < 0.02, "intercept {a}");
    assert!(b < 0.0);
}

/// The partner of each strut at a joint points the opposite way, and the mid-half-diagonal
/// joint fits every diameter of the map's range on both sides.
#[test]
fn joint_partners_and_fit() {
    for i in 0..8 {
        let j = if i < 4 {
            (i + 2) % 4 + 4
        } else {
            (i - 4 + 2) % 4
        };
        let (a, b) = (cell::strut_direction(i), cell::strut_direction(j));
        for k in 0..3 {
            assert!((a[k] + b[k]).abs() < 1e-15, "strut {i} vs {j}");
        }
    }
    let half = 0.25 * 3f64.sqrt();
    for p in [4, 6, 8] {
        for d in sweep_diameters(p, 8) {
            let need = cell::min_joint_length(p, d, fglc::cell::map::default_joint_spacing(d));
            assert!(
                need <= half * (1.0 + 1e-9),
                "P={p} D={d}: needs {need} > {half}"
            );
        }
    }
}

/// The figures behind the cell module doc (printed with --nocapture): per P and D at the
/// default tolerance (L/100), the node's Doo–Sabin level, triangles (all / node), the
/// largest crease over the smooth surface (cap rims left out) and away from the
/// extraordinary points, and the uniform lattice's volume fraction.
#[test]
fn default_tolerance_table() {
    println!("  P  D/L     level  tris   node   crease  away(0.03)  unit vf");
    for p in [3, 4, 6, 8] {
        let (_, hi) = fglc::cell::map::diameter_range(1.0, p);
        for d in [0.05, 0.1, 0.2, 0.3, hi] {
            if d > hi {
                continue;
            }
            let c = cell::standalone(1.0, d, p, 0.01).expect("builds");
            let node = c.tri_params.iter().filter(|t| t[0][0].is_nan()).count();
            let vf = fglc::cell::map::unit_volume_fraction(1.0, d, p, 0.01).expect("unit");
            let crease = c.summary(1.0, d).max_crease_deg;
            println!(
                "  {p}  {d:.4}  {:>5} {:>6} {node:>6}  {crease:6.1}  {:8.1}  {vf:.4}",
                c.node_level,
                c.mesh.triangles.len(),
                crease_away_from(&c, 0.03),
            );
            // Where the tolerance is a fifth of the diameter the tubes themselves are
            // 8-sided prisms (45° creases). Since the node's level follows its measured
            // error, a node at tol = D/10 may be level 1 (52° to 63° at its extraordinary
            // points): hold the figure for tol ≤ D/20.
            if p >= 4 && d >= 0.2 {
                assert!(crease < 45.0, "P={p} D={d}: crease {crease}");
            }
        }
    }
}

// ---------------------------------------------------------------- cell types and nodes

use fglc::cell::{CellType, NodeSpec, NodeStrut};

/// A node at the origin with struts along `dirs`, each capped at `len` (or at a quarter of
/// its integer length when `len` is None: the repeating unit's half-struts at L = 1).
fn capped_node(dirs: &[[f64; 3]], d: f64, p: usize, tol: f64, len: Option<f64>) -> NodeSpec {
    NodeSpec {
        centre: [0.0; 3],
        diameter: d,
        sides: p,
        tolerance: tol,
        struts: dirs
            .iter()
            .map(|&dir| NodeStrut {
                dir,
                end: StrutEnd::Cap {
                    length: len.unwrap_or_else(|| {
                        0.25 * (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt()
                    }),
                    diameter: d,
                },
            })
            .collect(),
    }
}

fn bcc_dirs() -> Vec<[f64; 3]> {
    (0..8).map(fglc::cell::net::bcc_line).collect()
}

fn cubo_dirs() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for a in [1.0, -1.0] {
        for b in [1.0, -1.0] {
            v.push([a, b, 0.0]);
            v.push([a, 0.0, b]);
            v.push([0.0, a, b]);
        }
    }
    v
}

/// Positions of two meshes agree as sets to `eps` (brute force; small meshes).
fn same_point_sets(a: &Mesh, b: &Mesh, eps: f64) -> bool {
    let key = |p: &[f64; 3]| (p[0] / eps).round() as i64;
    let mut bs: Vec<(i64, [f64; 3])> = b.positions.iter().map(|p| (key(p), *p)).collect();
    bs.sort_by_key(|x| x.0);
    a.positions.iter().all(|p| {
        let k = key(p);
        let lo = bs.partition_point(|x| x.0 < k - 1);
        bs[lo..]
            .iter()
            .take_while(|x| x.0 <= k + 1)
            .any(|x| (0..3).all(|i| (x.1[i] - p[i]).abs() < eps))
    })
}

/// The general node on BCC's 8 directions is the paper cell's truncated-cube node: the
/// same triangles and, up to rounding, the same points and volume (its frames differ: the
/// general ones are never mirrored, so vertex order differs).
#[test]
fn general_node_reduces_to_the_bcc_node() {
    for p in [4, 6, 8] {
        for d in [0.1, 0.25] {
            let legacy = cell::standalone(1.0, d, p, 0.01).expect("legacy");
            let spec = capped_node(&bcc_dirs(), d, p, 0.01, Some(cell::corner_distance(1.0)));
            let general = cell::build_node(&spec).expect("general");
            assert!(
                general.net.struts.iter().all(|g| g.twist == 0.0),
                "P={p}: no turn"
            );
            assert_eq!(
                general.mesh.triangles.len(),
                legacy.mesh.triangles.len(),
                "P={p} D={d}"
            );
            let mut fa: Vec<usize> = general
                .net
                .connector_faces
                .iter()
                .map(|&f| general.net.node_mesh.faces[f].len())
                .collect();
            let mut fb: Vec<usize> = legacy
                .net
                .connector_faces
                .iter()
                .map(|&f| legacy.net.node_mesh.faces[f].len())
                .collect();
            fa.sort_unstable();
            fb.sort_unstable();
            assert_eq!(fa, fb, "P={p}: the 6 cube-face polygons");
            assert_eq!(fa.len(), 6);
            // The general node's placement also caps each offset at a share of the
            // vertex's shortest edge (`place::MAX_OFFSET_PER_SHORT_EDGE`), which the paper
            // node does not: the volumes agree to a small share, not to rounding.
            let (va, vb) = (general.mesh.signed_volume(), legacy.mesh.signed_volume());
            assert!((va - vb).abs() < 2e-3 * vb, "P={p} D={d}: {va} vs {vb}");
            // The surface points agree to rounding; the vertex placement then averages
            // over each vertex's triangles, and the never-mirrored general frames split a
            // tube quad along its other diagonal, so the placed vertices agree to a small
            // share of the tolerance (0.01 here), not to rounding.
            assert!(
                same_point_sets(&general.mesh, &legacy.mesh, 0.1 * 0.01),
                "P={p} D={d}"
            );
        }
    }
}

/// The nasty direction sets: valence 2 straight and bent, T-junctions and flat sets, sets
/// in one half-space (trimmed nodes), 60° octet angles, valence 14 and 26. Every node is a
/// closed, oriented, outward, self-intersection-free single surface.
#[test]
fn nodes_of_any_direction_set_are_valid() {
    let deg = |a: f64| [a.to_radians().cos(), a.to_radians().sin(), 0.0];
    let mut sets: Vec<(String, Vec<[f64; 3]>)> = Vec::new();
    for a in [60.0, 90.0, 120.0, 150.0, 180.0] {
        sets.push((format!("valence 2 at {a}°"), vec![deg(0.0), deg(a)]));
    }
    sets.push((
        "bccz corner pair".into(),
        vec![[-1.0, -1.0, -1.0], [0.0, 0.0, -2.0]],
    ));
    sets.push(("T".into(), vec![deg(0.0), deg(90.0), deg(180.0)]));
    sets.push((
        "flat square".into(),
        vec![
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
        ],
    ));
    sets.push((
        "flat hexagon".into(),
        (0..6).map(|k| deg(60.0 * k as f64)).collect(),
    ));
    sets.push((
        "fcc corner (3 at 60°)".into(),
        vec![[0.0, -1.0, -1.0], [-1.0, 0.0, -1.0], [-1.0, -1.0, 0.0]],
    ));
    sets.push((
        "fccz corner in a cell".into(),
        vec![
            [0.0, -1.0, -1.0],
            [-1.0, 0.0, -1.0],
            [-1.0, -1.0, 0.0],
            [0.0, 0.0, -2.0],
        ],
    ));
    sets.push((
        "octet face in a cell (closed half-space)".into(),
        cubo_dirs().into_iter().filter(|d| d[2] <= 0.0).collect(),
    ));
    sets.push((
        "bcc trimmed to 3".into(),
        bcc_dirs()
            .into_iter()
            .filter(|d| d[0] > 0.0 && (d[1] > 0.0 || d[2] > 0.0))
            .collect(),
    ));
    sets.push(("cuboctahedron".into(), cubo_dirs()));
    let mut fccz = cubo_dirs();
    fccz.extend([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0]]);
    sets.push(("fccz corner (14)".into(), fccz));
    let mut all26 = Vec::new();
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    all26.push([x as f64, y as f64, z as f64]);
                }
            }
        }
    }
    sets.push(("26 grid neighbours".into(), all26));
    for (name, dirs) in &sets {
        for p in [4, 6, 8] {
            let d = if dirs.len() > 14 { 0.05 } else { 0.12 };
            let spec = capped_node(dirs, d, p, 0.01, Some(0.8));
            let c = match cell::build_node(&spec) {
                Ok(c) => c,
                Err(cell::CellError::TooFewSides { .. }) if p == 4 && dirs.len() == 26 => continue,
                Err(e) => panic!("{name} P={p}: {e:?}"),
            };
            let what = format!("{name} P={p}");
            assert_valid_closed(&c.mesh, &what);
            assert_valid_closed_own(&c.mesh, &what);
            assert!(c.interface_gap_mm < 1e-12, "{what}: {}", c.interface_gap_mm);
        }
    }
}

/// Diameters over a cell type's range.
fn type_diameters(k: CellType, p: usize, n: usize) -> Vec<f64> {
    let (lo, hi) = fglc::cell::map::diameter_range_of(k, 1.0, p).expect("range");
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Every cell type × P ∈ {4, 6, 8} at both ends of its map's diameter range (coarse
/// tolerance): the standalone cell is one closed, oriented, outward surface without
/// self-intersections, by the verifier; the independent checks of this file on P = 8.
#[test]
fn cell_types_are_valid_over_their_range() {
    for k in CellType::ALL {
        for p in [4, 6, 8] {
            for d in type_diameters(k, p, 2) {
                let c = cell::standalone_of(k, 1.0, d, p, 0.02).expect("builds");
                let what = format!("{} P={p} D={d:.4}", k.name());
                assert_valid_closed(&c.mesh, &what);
                if p == 8 {
                    assert_valid_closed_own(&c.mesh, &what);
                }
            }
        }
    }
}

/// The heavy sweep: 6 diameters over each range at the default tolerance, both checkers.
#[cfg(feature = "heavy-tests")]
#[test]
fn cell_types_sweep_heavy() {
    for k in CellType::ALL {
        for p in [4, 6, 8] {
            for d in type_diameters(k, p, 6) {
                let c = cell::standalone_of(k, 1.0, d, p, 0.01).expect("builds");
                let what = format!("{} P={p} D={d:.4}", k.name());
                assert_valid_closed(&c.mesh, &what);
                assert_valid_closed_own(&c.mesh, &what);
            }
        }
    }
}

/// Largest crease of a cell, and at its extraordinary points, per tolerance.
fn crease_rows(k: CellType, p: usize, tols: &[f64]) -> Vec<serde_json::Value> {
    let (lo, hi) = fglc::cell::map::diameter_range_of(k, 1.0, p).expect("range");
    let d = round_sig(0.5 * (lo + hi), 3);
    let mut rows = Vec::new();
    let mut all = Vec::new();
    let mut at_x = Vec::new();
    for &tol in tols {
        let c = cell::standalone_of(k, 1.0, d, p, tol).expect("builds");
        all.push(round_sig(cell::max_crease_deg(&c.mesh, &c.rim_edges), 3));
        at_x.push(round_sig(
            c.extraordinary
                .iter()
                .map(|&v| cell::crease_at_vertex(&c.mesh, v))
                .fold(0.0, f64::max),
            3,
        ));
    }
    // G1: the crease falls as the tolerance shrinks (the node's level steps every 4×, so
    // neighbouring tolerances may tie); a cone point or a fold would keep it.
    let n = tols.len() - 1;
    assert!(all[n] < all[0], "{} P={p}: {all:?}", k.name());
    assert!(at_x[n] < at_x[0], "{} P={p}: {at_x:?}", k.name());
    for w in at_x.windows(2) {
        assert!(w[1] <= w[0] + 0.05, "{} P={p}: {at_x:?}", k.name());
    }
    rows.push(serde_json::json!({
        "cell": k.name(), "sides": p, "diameter": d, "tolerances": tols,
        "max_crease_deg": all, "at_extraordinary_deg": at_x,
    }));
    rows
}

/// The crease table (P = 8, L/50 … L/200), checked against golden/cell.
#[test]
fn cell_types_crease_under_refinement() {
    let mut out = Vec::new();
    for k in CellType::ALL {
        out.extend(crease_rows(k, 8, &[0.02, 0.01, 0.005]));
    }
    insta::with_settings!({snapshot_path => "../golden/cell", prepend_module_to_snapshot => false}, {
        insta::assert_json_snapshot!("cell_types_crease_p8", out);
    });
}

/// Closed quadratic B-spline of the regular P-gon of incircle d: its area (dense
/// shoelace), the tube's cross-section.
fn spline_polygon_area(p: usize, d: f64) -> f64 {
    let r = 0.5 * d / (std::f64::consts::PI / p as f64).cos();
    let v = |k: usize| {
        let b = fglc::cell::net::vertex_angle(p, k % p);
        [r * b.cos(), r * b.sin()]
    };
    let n = 2000;
    let mut pts = Vec::with_capacity(p * n);
    for k in 0..p {
        for i in 0..n {
            let w = fglc::cell::bspline::periodic_basis(i as f64 / n as f64)[0];
            let (a, b, c) = (v(k), v(k + 1), v(k + 2));
            pts.push([
                w[0] * a[0] + w[1] * b[0] + w[2] * c[0],
                w[0] * a[1] + w[1] * b[1] + w[2] * c[1],
            ]);
        }
    }
    let mut s = 0.0;
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        s += a[0] * b[1] - a[1] * b[0];
    }
    0.5 * s.abs()
}

/// Thin struts: the exact repeating-unit volume fraction is within 3 % of the thin-strut
/// estimate — total strut length × the tube's cross-section, less at each node of k
/// struts the k half-diameter stubs inside a ball of the diameter, plus that ball.
#[test]
fn thin_struts_match_the_estimate_per_type() {
    let ds: &[f64] = if cfg!(feature = "heavy-tests") {
        &[0.02, 0.03, 0.05]
    } else {
        &[0.03]
    };
    for k in CellType::ALL {
        for &d in ds {
            let vf = fglc::cell::map::unit_volume_of(k, 1.0, d, 8, d / 100.0).expect("unit");
            let a = spline_polygon_area(8, d);
            let ball = std::f64::consts::PI * d * d * d / 6.0;
            let nodes: f64 = k
                .unit_nodes()
                .iter()
                .map(|(_, dirs)| dirs.len() as f64 * a * 0.5 * d - ball)
                .sum();
            let est = k.strut_length_per_cell() * a - nodes;
            println!(
                "{} D={d}: vf {vf:.6}, estimate {est:.6}, ratio {:.4}",
                k.name(),
                vf / est
            );
            assert!(
                (vf / est - 1.0).abs() < 0.03,
                "{} D={d}: {vf} vs {est}",
                k.name()
            );
        }
    }
}

/// The maps of the cell types: strictly increasing (the constructor refuses otherwise),
/// a reachable range, and the inverse inverts the forward map. Default: every type at
/// P = 8; heavy: every type and P, with the ranges in a snapshot.
#[test]
fn cell_type_maps() {
    use fglc::cell::map::VolumeFractionMap;
    let heavy = cfg!(feature = "heavy-tests");
    let mut ranges = Vec::new();
    for k in CellType::ALL {
        for p in [4, 6, 8] {
            if !(heavy || p == 8) {
                continue;
            }
            let m = VolumeFractionMap::for_cell(k, 1.0, p, 0.01).expect("map");
            let (lo, hi) = m.vf_range();
            assert!(lo < 0.01 && hi > 0.2, "{} P={p}: [{lo}, {hi}]", k.name());
            for w in m.volume_fractions.windows(2) {
                assert!(w[1] > w[0]);
            }
            for vf in [0.02, 0.1, 0.2] {
                let d = m.diameter(vf).expect("inverse");
                let back = m.volume_fraction(d).expect("forward");
                assert!(
                    (back - vf).abs() < 1e-9,
                    "{} P={p}: {vf} -> {d} -> {back}",
                    k.name()
                );
            }
            ranges.push(serde_json::json!({
                "cell": k.name(), "sides": p,
                "diameter": [round_sig(m.diameters[0], 4), round_sig(*m.diameters.last().expect("samples"), 4)],
                "volume_fraction": [round_sig(lo, 4), round_sig(hi, 4)],
            }));
        }
    }
    if heavy {
        insta::with_settings!({snapshot_path => "../golden/cell", prepend_module_to_snapshot => false}, {
            insta::assert_json_snapshot!("cell_type_map_ranges", ranges);
        });
    }
}

#[test]
fn cli_cell_types() {
    for k in ["bccz", "fcc", "fccz", "octet"] {
        let o = fglc(&[
            "cell",
            "--cell",
            k,
            "--diameter",
            "0.1",
            "--tolerance",
            "0.02",
            "--json",
        ]);
        assert!(
            o.status.success(),
            "{k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        assert!(v["triangles"].as_u64().expect("triangles") > 1000);
    }
    let o = fglc(&["cell", "--cell", "kagome", "--diameter", "0.1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("fgl::cell::unknown_cell") && err.contains("octet"),
        "{err}"
    );
    // FCCZ's range ends below 0.3 L.
    let o = fglc(&["cell", "--cell", "fccz", "--diameter", "0.3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fgl::cell::out_of_range"));
}

/// The overhang rule of docs/cells.md, measured by the DFAM overhang check (build
/// direction +z) on each standalone cell: the fraction of its area that faces down more
/// steeply than the limit. A strut at elevation φ is flagged (its underside) under a limit
/// above φ: BCC's and BCCZ's diagonals (35.26°) pass 30° and fail 40°; FCC's
/// vertical-face diagonals (45°) pass 40° and fail 50°, its horizontal ones (0°) fail
/// every limit. Every node's lowest region faces straight down, so no cell is free of flags.
#[test]
fn overhang_rule_per_cell() {
    use fglc::verify::Overhang;
    let mut rows = Vec::new();
    for k in CellType::ALL {
        let c = cell::standalone_of(k, 1.0, 0.1, 8, 0.01).expect("builds");
        let area = c.mesh.area();
        let frac =
            |limit: f64| Overhang::check(&c.mesh, [0.0, 0.0, 1.0], limit.to_radians()).area / area;
        let (f30, f40, f50) = (frac(30.0), frac(40.0), frac(50.0));
        println!(
            "{:6} flagged area: 30° {:.3}, 40° {:.3}, 50° {:.3}",
            k.name(),
            f30,
            f40,
            f50
        );
        rows.push((k, f30, f40, f50));
    }
    let get = |k: CellType| *rows.iter().find(|r| r.0 == k).expect("row");
    let bcc30 = get(CellType::Bcc).1;
    for k in [CellType::Bcc, CellType::Bccz] {
        let (_, f30, f40, _) = get(k);
        // The diagonals' undersides join the flagged area between 30° and 40°.
        assert!(f40 > 5.0 * f30, "{}: {f30} {f40}", k.name());
    }
    for k in [CellType::Fcc, CellType::Fccz, CellType::Octet] {
        let (_, f30, f40, f50) = get(k);
        // Horizontal struts are flagged at any limit; the 45° ones join above 45°.
        assert!(
            f30 > 5.0 * bcc30 && f50 > 1.5 * f40,
            "{}: {f30} {f40} {f50}",
            k.name()
        );
    }
}

/// The Doo–Sabin level rule keeps general nodes within the tolerance too (measured against
/// the limit points of two levels deeper, as for BCC; printed with --nocapture). Default:
/// three nodes at P = 8; heavy: five nodes at P = 8 and P = 4.
#[test]
fn general_node_chord_error_meets_tolerance() {
    let mut fccz = cubo_dirs();
    fccz.extend([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0]]);
    let sets: Vec<(&str, Vec<[f64; 3]>)> = vec![
        ("bent pair", vec![[-1.0, -1.0, -1.0], [0.0, 0.0, -2.0]]),
        (
            "fcc corner",
            vec![[0.0, -1.0, -1.0], [-1.0, 0.0, -1.0], [-1.0, -1.0, 0.0]],
        ),
        (
            "flat square",
            vec![
                [1.0, 1.0, 0.0],
                [-1.0, 1.0, 0.0],
                [-1.0, -1.0, 0.0],
                [1.0, -1.0, 0.0],
            ],
        ),
        ("cuboctahedron", cubo_dirs()),
        ("fccz corner", fccz),
    ];
    let heavy = cfg!(feature = "heavy-tests");
    for (name, dirs) in sets {
        for (p, d, tol) in [(8, 0.15, 0.01), (4, 0.1, 0.005)] {
            if !heavy && (p == 4 || name == "fccz corner" || name == "flat square") {
                continue;
            }
            let c = cell::build_node(&capped_node(&dirs, d, p, tol, Some(0.8))).expect("node");
            let e = chord_error(&c);
            let en = node_chord_error(&c);
            println!(
                "{name} P={p} D={d} tol={tol}: tubes {:.3} tol, node {:.3} tol (level {})",
                e / tol,
                en / tol,
                c.node_level
            );
            assert!(e <= tol && en <= tol, "{name} P={p}: {e} {en} > {tol}");
        }
    }
}
