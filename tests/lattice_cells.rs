//! The lattices of BCCZ, FCC, FCCZ and octet (`lattice::sites`): closed, verified and at
//! their volume-fraction targets on small graded grids, boundary and void cases, and the
//! paper's example 1 domain graded for every type.

use crate::lattice::check_closed;
use fglc::cell::map::VolumeFractionMap;
use fglc::cell::CellType;
use fglc::ir::{Grid, Trim};
use fglc::lattice::assemble::{self, Assembly, LatticeParams};
use fglc::lattice::grade::{self, VoxelGrading};
use std::collections::BTreeMap;
use std::sync::{Mutex, OnceLock};

const OTHERS: [CellType; 4] = [
    CellType::Bccz,
    CellType::Fcc,
    CellType::Fccz,
    CellType::Octet,
];

/// The map of `kind` at L = 1 mm, P = 8, tolerance 1 % of the voxel, measured once.
fn map(kind: CellType) -> VolumeFractionMap {
    static MAPS: OnceLock<Mutex<BTreeMap<CellType, VolumeFractionMap>>> = OnceLock::new();
    let maps = MAPS.get_or_init(Default::default);
    if let Some(m) = maps.lock().expect("lock").get(&kind) {
        return m.clone();
    }
    let m = VolumeFractionMap::for_cell(kind, 1.0, 8, 0.01).expect("map");
    maps.lock().expect("lock").insert(kind, m.clone());
    m
}

fn grid(nx: usize, ny: usize, nz: usize) -> Grid {
    crate::common::unit_grid(nx, ny, nz)
}

/// Grade `fractions` (`None`: void) with `kind`'s map.
fn graded(kind: CellType, g: &Grid, fractions: &[Option<f64>]) -> VoxelGrading {
    let m = map(kind);
    grade::grade_fractions(g, fractions, m.vf_range(), &|f| m.diameter(f).ok()).expect("grades")
}

fn params(kind: CellType, trim: Trim) -> LatticeParams {
    LatticeParams {
        cell: kind,
        sides: 8,
        tolerance: 0.01,
        trim,
        joint_offset: 0.0,
        trim_box: None,
    }
}

fn build(kind: CellType, g: &Grid, gr: &VoxelGrading, trim: Trim) -> Assembly {
    let p = params(kind, trim);
    assert_eq!(assemble::joint_offset_of(g, gr, &p).expect("fits"), 0.0);
    assemble::assemble(g, gr, &p, &|_| {}).unwrap_or_else(|e| panic!("{kind:?}: {e:?}"))
}

/// The verifier's full check: watertight, oriented, outward, no self-intersection, one
/// component.
fn assert_valid(kind: CellType, a: &Assembly) {
    check_closed(&a.mesh).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
    let v = fglc::verify::verify(&a.mesh, None);
    let r = &v.verify;
    assert!(
        r.watertight && r.consistently_oriented && r.outward,
        "{kind:?}: {r:?}"
    );
    assert_eq!(r.self_intersections, 0, "{kind:?}");
    assert_eq!(r.components, 1, "{kind:?}");
    assert_eq!(r.nonmanifold_vertices, 0, "{kind:?}");
    eprintln!(
        "{kind:?}: max crease {:.2}° at {:?}",
        r.max_crease_deg, v.details.max_crease_edge
    );
}

/// Fractions 8 %–26 % spread over a grid in voxel order (a graded field).
fn ramp(n: usize) -> Vec<Option<f64>> {
    (0..n)
        .map(|i| Some(0.08 + 0.18 * i as f64 / (n.max(2) - 1) as f64))
        .collect()
}

#[test]
fn graded_lattices_are_closed_verified_and_hit_their_targets() {
    let g = grid(3, 2, 2);
    for kind in OTHERS {
        let gr = graded(kind, &g, &ramp(12));
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        let vf = a.mesh.signed_volume() / 12.0;
        let target = gr.target_volume_fraction();
        eprintln!(
            "{kind:?} 3x2x2 graded: vf {vf:.5} target {target:.5}, joint crease {:.3}°",
            a.max_joint_crease_deg
        );
        assert!(
            (vf - target).abs() < 0.01 * target,
            "{kind:?}: vf {vf} vs target {target}"
        );
        assert_eq!(
            a.mesh.bbox().expect("triangles"),
            [[0.0; 3], [3.0, 2.0, 2.0]]
        );
        // G1 joints: the two sides' rows mirror each other; only the facets' chord
        // angle remains across a ring.
        assert!(
            a.max_joint_crease_deg < 10.0,
            "{kind:?}: {}",
            a.max_joint_crease_deg
        );
    }
}

/// Issue 18 follow-up: where cells clamped at the map's largest diameter meet a thinner
/// one, a corner node (mean of its cells) is fatter than a bond it shares with the thin
/// cell and needs nearly all of its half strut; the taper from the node's rows to the
/// joint's rows was squeezed into the clearance and the print tolerance's coarse rings
/// folded it (172° on this grid, the sliver of FCC's example 1). The joint now leaves the
/// node room for a gentle taper: the largest crease off the box planes is the uniform
/// lattice's at this tolerance (the node's coarse facets), and the mesh verifies.
#[test]
fn clamped_cells_beside_thin_ones_have_no_folded_taper() {
    let g = grid(2, 2, 1);
    let tol = 0.05;
    let kind = CellType::Fcc;
    let m = VolumeFractionMap::for_cell(kind, 1.0, 8, tol).expect("map");
    let grade_at = |f: &[Option<f64>]| {
        grade::grade_fractions(&g, f, m.vf_range(), &|x| m.diameter(x).ok()).expect("grades")
    };
    let p = LatticeParams {
        tolerance: tol,
        ..params(kind, Trim::Boundary)
    };
    let off_box_crease = |a: &Assembly| {
        let size = g.size();
        let on_box = |v: u32| {
            let q = a.mesh.positions[v as usize];
            (0..3).any(|k| q[k].abs() < 1e-9 || (q[k] - size[k]).abs() < 1e-9)
        };
        let mut cut = Vec::new();
        for t in &a.mesh.triangles {
            for k in 0..3 {
                let e = [t[k], t[(k + 1) % 3]];
                if on_box(e[0]) || on_box(e[1]) {
                    cut.push(e);
                }
            }
        }
        fglc::cell::max_crease_deg(&a.mesh, &cut)
    };
    let build_at = |f: &[Option<f64>]| {
        assemble::assemble(&g, &grade_at(f), &p, &|_| {}).unwrap_or_else(|e| panic!("{e:?}"))
    };
    let uniform = off_box_crease(&build_at(&[Some(0.448); 4]));
    // Three cells clamped at the largest diameter, one just under it (example 1's corner
    // at (11, 9, 1)).
    let a = build_at(&[Some(0.9), Some(0.9), Some(0.9), Some(0.448)]);
    assert_valid(kind, &a);
    let graded = off_box_crease(&a);
    let all = fglc::verify::verify(&a.mesh, None).verify.max_crease_deg;
    eprintln!("fcc 2x2x1 clamped: off-box crease {graded:.2}° (uniform {uniform:.2}°), verifier {all:.2}°");
    // The clamped nodes are larger than the uniform ones, so the crease rule
    // (`tess::crease_node_level`) holds them to another limit: within a few degrees of the
    // uniform lattice's, far from a fold.
    assert!(graded <= uniform + 10.0, "{graded} vs uniform {uniform}");
    assert!(graded < 70.0, "{graded}");
    // The verifier's figure is the box cut's edge now, not a fold.
    assert!(all < 120.0, "{all}");
}

#[test]
fn uniform_lattices_hit_the_map() {
    let g = grid(2, 2, 2);
    for kind in OTHERS {
        let gr = graded(kind, &g, &[Some(0.2); 8]);
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        let vf = a.mesh.signed_volume() / 8.0;
        eprintln!("{kind:?} 2x2x2 uniform 20 %: vf {vf:.5}");
        assert!((vf - 0.2).abs() < 0.002, "{kind:?}: uniform vf {vf}");
    }
}

#[test]
fn untrimmed_lattices_are_closed_with_their_stubs() {
    let g = grid(2, 1, 1);
    for kind in OTHERS {
        let gr = graded(kind, &g, &[Some(0.1), Some(0.25)]);
        let a = build(kind, &g, &gr, Trim::None);
        assert_valid(kind, &a);
        assert!(a.stubs > 0 && a.joints > 0, "{kind:?}");
        assert_eq!(a.joint_rings.len(), a.joints);
        // Without the trim the stubs reach outside the box.
        let b = a.mesh.bbox().expect("triangles");
        assert!(b[0][0] < 0.0 && b[1][0] > 2.0, "{kind:?}: {b:?}");
    }
}

#[test]
fn void_voxels_get_no_material_and_the_part_stays_valid() {
    // A 3×3×1 plate with the middle voxel void.
    let g = grid(3, 3, 1);
    let mut f = vec![Some(0.2); 9];
    f[4] = None;
    for kind in OTHERS {
        let gr = graded(kind, &g, &f);
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        // No strut crosses the void: nothing deep inside it (its nodes' bulges and the
        // struts on its faces reach in by less than a strut radius).
        let d = gr.diameter_range().expect("cells").1;
        let deep = a
            .mesh
            .positions
            .iter()
            .any(|p| (p[0] - 1.5).abs() < 0.5 - d && (p[1] - 1.5).abs() < 0.5 - d);
        assert!(!deep, "{kind:?}: material deep in the void");
    }
}

#[test]
fn lattices_are_the_same_bytes_on_any_thread_count() {
    let g = grid(2, 2, 1);
    for kind in [CellType::Fcc, CellType::Octet] {
        let gr = graded(kind, &g, &ramp(4));
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| build(kind, &g, &gr, Trim::Boundary).mesh)
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.positions, b.positions, "{kind:?}");
        assert_eq!(a.triangles, b.triangles, "{kind:?}");
    }
}

/// `fglc build` of `text` in a temporary folder: exit code and report.
fn build_spec(text: &str, name: &str) -> (Option<i32>, serde_json::Value, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = dir.path().join(format!("{name}.fgl"));
    std::fs::write(&spec, text).expect("write spec");
    let out = crate::common::fglc(&["build", spec.to_str().expect("utf-8"), "--quiet"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let code = out.status.code();
    assert!(matches!(code, Some(0) | Some(1)), "{name}: {stderr}");
    (
        code,
        crate::common::report(dir.path(), &format!("{name}.report.json")),
        stderr,
    )
}

/// The source paper's example 1 (specs/cantilever.fgl: 20 × 10 × 1 voxels, optimized,
/// graded 20–62 %) with `cell = NAME` for every non-BCC type (the thinnest-strut limit
/// lowered to 0.1 mm: octet's 20 % struts are 0.134 mm): it builds, verifies as one
/// solid, stays in the domain box, and its volume fraction is within 1 % of its target
/// (the grading's fractions clamped to what the type reaches, as the report says).
#[test]
fn example_one_builds_graded_for_every_cell_type() {
    let text =
        std::fs::read_to_string(crate::common::root().join("specs/cantilever.fgl")).expect("spec");
    for kind in OTHERS {
        let t = text
            .replace("cell    = bcc", &format!("cell    = {}", kind.name()))
            .replace(
                "min_strut_diameter = 0.15 mm",
                "min_strut_diameter = 0.1 mm",
            );
        assert!(t.contains(&format!("cell    = {}", kind.name())));
        let (_, r, stderr) = build_spec(&t, "cantilever");
        let what = format!("{kind:?}: {stderr}");
        let (achieved, target) = crate::common::assert_example_one_report(&r, 200, &what);
        eprintln!(
            "example 1, {}: vf {achieved:.5} target {target:.5}",
            kind.name()
        );
    }
}

/// docs/cells.md's overhang rule, checked by the DFAM check on a built 2 × 2 × 2 lattice
/// with `self_supporting_angle = 45 deg` (build direction +z): BCC's and BCCZ's diagonals
/// (35.26°) are flagged, BCCZ's verticals are not; FCC's and FCCZ's horizontal-face
/// diagonals (0°) are flagged, their vertical-face diagonals (exactly 45°) and verticals
/// are not; octet's flat struts (horizontal-face diagonals and equatorial octahedron
/// edges) are flagged, its 45° ones are not. The flagged count is the number of skeleton
/// beams of the flagged kinds, classified by their exact elevation.
#[test]
fn overhang_rule_per_cell_type_is_what_the_dfam_check_flags() {
    let g = grid(2, 2, 2);
    for kind in CellType::ALL {
        let text = format!(
            "design u {{
  domain {{ size = [2 mm, 2 mm, 2 mm] voxel = 1 mm }}
  material {{ youngs_modulus = 21 GPa poisson_ratio = 0.3 }}
  support root {{ on = face(x_min) fix = all }}
  load tip {{ on = edge(x_max, y_min) force = [0 N, -10 N, 0 N] }}
  lattice {{ cell = {} grading = uniform(20 %) }}
  dfam {{ self_supporting_angle = 45 deg }}
  output {{ mesh = \"u.stl\" report = \"u.report.json\" }}
}}
",
            kind.name()
        );
        let (code, r, _) = build_spec(&text, "u");
        assert_eq!(code, Some(1), "{kind:?}: the overhang check fails the part");
        let d = r["verify"]["dfam"]
            .as_array()
            .expect("dfam")
            .iter()
            .find(|d| d["limit"] == "self_supporting_angle")
            .expect("overhang entry")
            .clone();
        let detail = d["detail"].as_str().expect("detail");
        let flagged: usize = detail
            .split(" struts rise less than")
            .next()
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{kind:?}: {detail}"));
        // The same lattice's skeleton, beams classified by elevation.
        let m = map(kind);
        let f = vec![Some(0.2); 8];
        let gr =
            grade::grade_fractions(&g, &f, m.vf_range(), &|f| m.diameter(f).ok()).expect("grades");
        let mut p = params(kind, Trim::Boundary);
        if kind == CellType::Bcc {
            p.joint_offset = assemble::joint_offset(&g, &gr, 8).expect("fits");
        }
        let sk = assemble::skeleton_of(&g, &gr, &p);
        let mut by_angle: BTreeMap<i64, usize> = BTreeMap::new();
        for b in &sk.beams {
            let (a, c) = (sk.nodes[b.a as usize], sk.nodes[b.b as usize]);
            let u = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let l = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let deg = (u[2].abs() / l).asin().to_degrees();
            *by_angle.entry((deg * 100.0).round() as i64).or_default() += 1;
        }
        let flat_kinds: &[i64] = match kind {
            CellType::Bcc | CellType::Bccz => &[3526],
            CellType::Fcc | CellType::Fccz | CellType::Octet => &[0],
        };
        for a in by_angle.keys() {
            assert!(
                [0, 3526, 4500, 9000].contains(a),
                "{kind:?}: a beam at {a} hundredths of a degree"
            );
        }
        let expect: usize = flat_kinds.iter().filter_map(|a| by_angle.get(a)).sum();
        eprintln!("{kind:?}: beams by elevation {by_angle:?}, flagged {flagged}");
        assert!(expect > 0, "{kind:?}");
        assert_eq!(flagged, expect, "{kind:?}: {detail}");
    }
}
