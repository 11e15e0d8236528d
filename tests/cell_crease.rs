//! Where the largest crease of each cell type sits, per P and refinement level: the
//! standalone cell's interior edges split by place — edges touching an extraordinary
//! point of the node, the rest of the node, the interface where the node meets the tubes
//! (one node and one tube triangle), and the tubes — with each place's largest dihedral
//! angle. The table is a snapshot (golden/cell/cell_types_crease_by_place.snap); a G1
//! surface's creases shrink under refinement wherever they sit, so a place whose crease
//! stays put is where the defect is.

use fglc::cell::{self, CellType};
use std::collections::{BTreeMap, BTreeSet};

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn round1(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

/// Largest dihedral angle (degrees) per place: [extraordinary, node, interface, tube].
fn crease_by_place(c: &cell::Cell) -> [f64; 4] {
    let m = &c.mesh;
    let extraordinary: BTreeSet<u32> = c.extraordinary.iter().copied().collect();
    let rims: BTreeSet<(u32, u32)> = c
        .rim_edges
        .iter()
        .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
        .collect();
    let is_node = |t: usize| c.tri_params.get(t).is_none_or(|p| p[0][0].is_nan());
    let mut edges: BTreeMap<(u32, u32), Vec<usize>> = BTreeMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut worst = [0.0f64; 4];
    for (e, ts) in &edges {
        if ts.len() != 2 || rims.contains(e) {
            continue;
        }
        let ang = dot(m.unit_normal(ts[0]), m.unit_normal(ts[1]))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        let (n0, n1) = (is_node(ts[0]), is_node(ts[1]));
        let place = if extraordinary.contains(&e.0) || extraordinary.contains(&e.1) {
            0
        } else if n0 && n1 {
            1
        } else if n0 != n1 {
            2
        } else {
            3
        };
        worst[place] = worst[place].max(ang);
    }
    worst
}

/// Refinement steps of the crease table: the tolerance falls by 4 per step, one
/// Doo–Sabin level and half the facet size (chord error ∝ h²); a factor 2 is half a level,
/// which a dyadic node cannot take, so its level (and crease) may stay put across it.
const REFINEMENT: [f64; 3] = [4.0, 16.0, 64.0];

/// Every type × P × {smallest, mid-range, largest} diameter of the map, at tolerances
/// D/4, D/16, D/64: the largest crease per place, and the cell's largest crease falls at
/// every step (a G1 surface's creases shrink under refinement; a place whose crease
/// stays put is where a defect is).
#[test]
fn cell_types_crease_by_place_under_refinement() {
    let mut out = Vec::new();
    let mut stuck = Vec::new();
    for k in CellType::ALL {
        for p in [4, 6, 8] {
            let (lo, hi) = cell::map::diameter_range_of(k, 1.0, p).expect("range");
            let mid = ((0.5 * (lo + hi)) * 1000.0).round() / 1000.0;
            for d in [lo, mid, hi] {
                let tols: Vec<f64> = REFINEMENT.iter().map(|r| d / r).collect();
                let mut by: [Vec<f64>; 4] = Default::default();
                let mut largest = Vec::new();
                for &tol in &tols {
                    let c = cell::standalone_of(k, 1.0, d, p, tol).expect("builds");
                    let w = crease_by_place(&c);
                    // The places cover every interior edge: their largest is the cell's.
                    let all = cell::max_crease_deg(&c.mesh, &c.rim_edges);
                    assert!((w.iter().fold(0.0f64, |a, &b| a.max(b)) - all).abs() < 1e-9);
                    largest.push(all);
                    for (i, x) in w.iter().enumerate() {
                        by[i].push(round1(*x));
                    }
                }
                eprintln!("{} P={p} D={d}: {by:?}", k.name());
                if largest.windows(2).any(|w| w[1] >= w[0]) {
                    stuck.push(format!("{} P={p} D={d}: {largest:?}", k.name()));
                }
                out.push(serde_json::json!({
                    "cell": k.name(), "sides": p, "diameter": d,
                    "tolerance_per_diameter": REFINEMENT.map(|r| 1.0 / r),
                    "extraordinary_deg": by[0], "node_deg": by[1],
                    "interface_deg": by[2], "tube_deg": by[3],
                }));
            }
        }
    }
    insta::with_settings!({snapshot_path => "../golden/cell", prepend_module_to_snapshot => false}, {
        insta::assert_json_snapshot!("cell_types_crease_by_place", out);
    });
    assert!(stuck.is_empty(), "largest crease not shrinking: {stuck:#?}");
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = dot(a, b) / (norm(a) * norm(b));
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// The seam crease of the one-sided nodes is not a tangent mismatch: the node's exact
/// Doo–Sabin limit normal at every rim centroid equals the tube's exact normal at u = 3
/// (G1 by construction, `net` module doc). What the triangles see is the limit turning
/// within the centroid mesh's first row (the node strip is `NODE_ROW_STEP`·D wide, the
/// connector beyond it much wider and at a large angle): the exact normals across that
/// row turn by about the crease measured at the interface, at every level the tolerance
/// picks (printed; docs/tessellation.md, "Known gap").
#[test]
fn seam_is_exactly_g1_and_its_crease_is_the_first_rows_turn() {
    use fglc::cell::{ds, place, tess, NodeSpec, NodeStrut, StrutEnd};
    let nodes: [(&str, Vec<[f64; 3]>, f64); 3] = [
        (
            "fcc corner",
            vec![[1., 1., 0.], [1., 0., 1.], [0., 1., 1.]],
            0.17,
        ),
        ("bccz corner", vec![[1., 1., 1.], [0., 0., 2.]], 0.196),
        ("straight pair", vec![[1., 1., 1.], [-1., -1., -1.]], 0.196),
    ];
    for (name, dirs, d) in &nodes {
        for p in [4, 8] {
            for tol in [0.02, 0.005] {
                let struts = dirs
                    .iter()
                    .map(|&dir| {
                        let l = norm(dir);
                        let at = dir.map(|x| 0.7 * x / l);
                        let end = StrutEnd::Joint {
                            at,
                            diameter: *d,
                            spacing: cell::map::default_joint_spacing(*d),
                        };
                        NodeStrut { dir, end }
                    })
                    .collect();
                let spec = NodeSpec {
                    centre: [0.0; 3],
                    diameter: *d,
                    sides: p,
                    tolerance: tol,
                    struts,
                };
                let c = cell::build_node(&spec).expect("builds");
                let mk = tess::node_at_level(&c.net.node_mesh, c.node_level);
                let dual = ds::dual(&mk);
                let mut mismatch: f64 = 0.0;
                for f in (0..dual.pos.len()).filter(|&f| dual.on_boundary[f]) {
                    let tube = &c.net.surf.tubes[mk.tags[f] as usize];
                    let steps = 2048 * p;
                    let v = (0..steps)
                        .map(|q| q as f64 * p as f64 / steps as f64)
                        .min_by(|&a, &b| {
                            let e = |v: f64| norm(sub(tube.eval(3.0, v).p, dual.pos[f]));
                            e(a).total_cmp(&e(b))
                        })
                        .expect("samples");
                    let sp = tube.eval(3.0, v);
                    let tn = cross(sp.su, sp.sv);
                    let nn = place::limit_normal(&mk, f);
                    mismatch = mismatch.max(angle_deg(nn, tn).min(180.0 - angle_deg(nn, tn)));
                }
                // The exact turn across the first row: along each dual edge from a rim
                // centroid into the node (consecutive corners of a dual polygon).
                let mut turn: f64 = 0.0;
                let rim = |f: u32| dual.on_boundary[f as usize];
                for poly in &dual.polys {
                    for q in 0..poly.len() {
                        let (a, b) = (poly[q], poly[(q + 1) % poly.len()]);
                        if rim(a) != rim(b) {
                            let na = place::limit_normal(&mk, a as usize);
                            let nb = place::limit_normal(&mk, b as usize);
                            let t = angle_deg(na, nb);
                            turn = turn.max(t.min(180.0 - t));
                        }
                    }
                }
                let w = crease_by_place(&c);
                eprintln!(
                    "{name} P={p} tol={tol}: level {}, seam normal mismatch {mismatch:.2e}°, exact turn across the first row {turn:.1}°, interface crease {:.1}°",
                    c.node_level, w[2]
                );
                assert!(mismatch < 1e-3, "{name} P={p} tol={tol}: {mismatch}°");
            }
        }
    }
}
