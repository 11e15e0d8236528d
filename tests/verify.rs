//! `fglc verify` and the verifier library: the shared corpus against its ground truth
//! (../shared/meshes/truth.csv, computed with CGAL, trimesh and Manifold), adversarial
//! cases with known answers, malformed inputs, and a no-panic property test of the readers.

use crate::common::{fglc, shared};
use fglc::ir::MeshFormat;
use fglc::mesh::io::{read_mesh, write_mesh};
use fglc::mesh::Mesh;
use fglc::verify::{verify, Verification};
use std::path::PathBuf;

fn corpus() -> PathBuf {
    let dir = shared().join("meshes");
    assert!(
        dir.join("truth.csv").is_file(),
        "the verifier corpus is missing: expected {} (shared/ beside the checkout, or set FGLC_SHARED)",
        dir.join("truth.csv").display()
    );
    dir
}

fn verify_file(path: &std::path::Path) -> Verification {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mesh = read_mesh(&bytes, &path.display().to_string())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    verify(&mesh, None)
}

/// Every mesh in the corpus: closed / oriented / solid / components / self-intersecting as
/// in truth.csv, and the counts, pair numbers and volumes too.
#[test]
fn corpus_matches_truth() {
    let dir = corpus();
    let csv = std::fs::read_to_string(dir.join("truth.csv")).expect("truth.csv is readable");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("truth.csv has no `{name}` column"))
    };
    let mut failures = Vec::new();
    let mut n = 0;
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let file = f[col("file")];
        let v = verify_file(&dir.join(file));
        n += 1;
        let b = |name: &str| f[col(name)] == "True";
        let u = |name: &str| f[col(name)].parse::<usize>().expect("a count");
        // (column, truth.csv's value, ours).
        let flag = |name: &'static str, ours: bool| (name, b(name).to_string(), ours.to_string());
        let count = |name: &'static str, ours: usize| (name, u(name).to_string(), ours.to_string());
        let (vv, vm) = (&v.verify, &v.mesh);
        let checks = [
            flag("closed", vv.watertight),
            flag("oriented", vv.consistently_oriented),
            flag("solid", vv.outward),
            count("components", vv.components),
            flag("self_intersecting", vv.self_intersections > 0),
            count("si_pairs", vv.self_intersections),
            count("vertices", vm.vertices),
            count("triangles", vm.triangles),
            count("boundary_edges", vv.boundary_edges),
            count("nonmanifold_edges", vv.nonmanifold_edges),
            count("nonmanifold_vertices", vv.nonmanifold_vertices),
            (
                "volume",
                f[col("volume")].to_string(),
                if f[col("volume")].is_empty() {
                    String::new()
                } else {
                    let t: f64 = f[col("volume")].parse().expect("a volume");
                    // truth.csv keeps 10 significant digits.
                    if (t - vm.volume_mm3).abs() <= 1e-8 * t.abs().max(1.0) {
                        f[col("volume")].to_string()
                    } else {
                        vm.volume_mm3.to_string()
                    }
                },
            ),
        ];
        for (what, truth, ours) in checks {
            if truth != ours {
                failures.push(format!("{file}: {what} is {ours}, truth says {truth}"));
            }
        }
    }
    assert!(n >= 40, "only {n} meshes in truth.csv");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The CLI on corpus files: exit 0 for a sound part, 1 for a broken one, and the JSON
/// has exactly the contract's keys.
#[test]
fn cli_exit_status_and_json_keys() {
    let dir = corpus();
    let good = dir.join("trimesh/unit_cube.STL");
    let out = fglc(&["verify", good.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("PASSED"));
    let bad = dir.join("trimesh/soup.stl");
    let out = fglc(&["verify", "--json", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let mut keys: Vec<&str> = j["verify"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        [
            "boundary_edges",
            "components",
            "consistently_oriented",
            "degenerate_triangles",
            "dfam",
            "max_crease_deg",
            "nonmanifold_edges",
            "nonmanifold_vertices",
            "outward",
            "passed",
            "self_intersections",
            "watertight"
        ]
    );
    let mut keys: Vec<&str> = j["mesh"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        ["area_mm2", "bbox_mm", "triangles", "vertices", "volume_mm3"]
    );
    assert_eq!(j["verify"]["self_intersections"], 1248);
    assert_eq!(j["verify"]["components"], 100);
}

/// `m` written in `format`, as the bytes of a file.
fn encoded(m: &Mesh, format: MeshFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    write_mesh(m, format, &mut bytes).expect("writes");
    bytes
}

fn mesh(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Mesh {
    Mesh {
        positions: positions.to_vec(),
        triangles: triangles.to_vec(),
    }
}

/// A ring of quads around the z axis with a square cross-section: `corners` directions
/// around the axis, the profile (radius, z) as a closed loop. Quads are split in two.
fn ring(corners: &[[f64; 2]], profile: &[[f64; 2]]) -> Mesh {
    let (n, m) = (corners.len(), profile.len());
    let mut out = Mesh::new();
    for c in corners {
        for p in profile {
            out.positions.push([c[0] * p[0], c[1] * p[0], p[1]]);
        }
    }
    let id = |i: usize, j: usize| ((i % n) * m + (j % m)) as u32;
    for i in 0..n {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            out.triangles.push([a, b, c]);
            out.triangles.push([a, c, d]);
        }
    }
    if out.signed_volume() < 0.0 {
        for t in &mut out.triangles {
            t.swap(1, 2);
        }
    }
    out
}

#[test]
fn coplanar_overlapping_triangles_intersect() {
    // No shared vertex: two overlapping triangles in z = 0.
    let m = mesh(
        &[
            [0., 0., 0.],
            [2., 0., 0.],
            [0., 2., 0.],
            [0.5, 0.5, 0.],
            [3., 0.5, 0.],
            [0.5, 3., 0.],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 1);
    // One shared vertex, coplanar wedges overlapping.
    let m = mesh(
        &[
            [0., 0., 0.],
            [2., 0., 0.],
            [0., 2., 0.],
            [2., 1., 0.],
            [1., 2., 0.],
        ],
        &[[0, 1, 2], [0, 3, 4]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 1);
    // One shared edge, folded flat onto the same side.
    let m = mesh(
        &[[0., 0., 0.], [2., 0., 0.], [0., 2., 0.], [1., 0.5, 0.]],
        &[[0, 1, 2], [1, 0, 3]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 1);
    // The same edge with the second triangle on the other side: a flat strip, no overlap.
    let m = mesh(
        &[[0., 0., 0.], [2., 0., 0.], [0., 2., 0.], [1., -0.5, 0.]],
        &[[0, 1, 2], [1, 0, 3]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 0);
}

#[test]
fn touching_at_one_vertex() {
    // Sharing the vertex (same index after welding): not an intersection.
    let m = mesh(
        &[
            [0., 0., 0.],
            [1., 0., 0.],
            [0., 1., 0.],
            [0., 0., 0.],
            [-1., 0., 1.],
            [0., -1., 1.],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    let v = verify(&m, None);
    assert_eq!(v.verify.self_intersections, 0);
    assert_eq!(v.verify.components, 2);
    assert_eq!(v.details.components_by_vertex, 1);
    assert_eq!(v.verify.nonmanifold_vertices, 1);
    // A vertex of one touching the inside of the other (not shared): an intersection.
    let m = mesh(
        &[
            [0., 0., 0.],
            [1., 0., 0.],
            [0., 1., 0.],
            [0.25, 0.25, 0.],
            [1., 1., 1.],
            [0., 1., 1.],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 1);
}

#[test]
fn edge_lying_in_another_triangle() {
    // Triangle b stands on triangle a: its bottom edge lies inside a, in a's plane.
    let m = mesh(
        &[
            [0., 0., 0.],
            [4., 0., 0.],
            [0., 4., 0.],
            [1., 1., 0.],
            [2., 1., 0.],
            [1.5, 1., 3.],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 1);
    // Lifted by the smallest amount: no contact.
    let e = 1e-300;
    let m = mesh(
        &[
            [0., 0., 0.],
            [4., 0., 0.],
            [0., 4., 0.],
            [1., 1., e],
            [2., 1., e],
            [1.5, 1., 3.],
        ],
        &[[0, 1, 2], [3, 4, 5]],
    );
    assert_eq!(verify(&m, None).verify.self_intersections, 0);
}

#[test]
fn sliver_of_area_1e_20_is_not_degenerate() {
    // A closed tetrahedron of height 2e-20: its faces are slivers of area ~1e-20 but not
    // degenerate, it encloses positive volume, and no face crosses another.
    let m = mesh(
        &[[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0.3, 0.3, 2e-20]],
        &[[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
    );
    let v = verify(&m, None);
    assert_eq!(v.verify.degenerate_triangles, 0);
    assert_eq!(v.verify.self_intersections, 0);
    assert!(v.verify.watertight && v.verify.consistently_oriented && v.verify.outward);
    assert!(v.verify.passed);
    // A triangle whose third vertex is exactly on the line of the other two is degenerate.
    let m = mesh(&[[0., 0., 0.], [1., 0., 0.], [0.5, 0., 0.]], &[[0, 1, 2]]);
    assert_eq!(verify(&m, None).details.zero_area_triangles, 1);
    let m = mesh(
        &[[0., 0., 0.], [1., 0., 0.], [0.5, 1e-20, 0.]],
        &[[0, 1, 2]],
    );
    assert_eq!(verify(&m, None).verify.degenerate_triangles, 0);
}

#[test]
fn closed_mesh_with_one_flipped_triangle() {
    let good = Mesh::cuboid([0.; 3], [1.; 3]);
    let v = verify(&good, None);
    assert!(v.verify.passed, "{:?}", v.verify);
    assert_eq!(v.details.condition, fglc::verify::ShellCondition::Closed);
    assert_eq!(v.details.euler_characteristic, 2);
    let mut bad = good;
    bad.triangles[5].swap(0, 1);
    let v = verify(&bad, None);
    assert!(v.verify.watertight);
    assert!(!v.verify.consistently_oriented);
    assert!(!v.verify.outward);
    assert!(!v.verify.passed);
    assert_eq!(v.details.inconsistent_edges, 3);
    assert_eq!(v.details.condition, fglc::verify::ShellCondition::Manifold);
}

#[test]
fn two_closed_bodies_touching_at_an_edge() {
    // Two cubes sharing the edge x = 1, y = 1 (separate vertex lists, welded by position).
    let mut m = Mesh::cuboid([0.; 3], [1.; 3]);
    m.append(&Mesh::cuboid([1., 1., 0.], [2., 2., 1.]));
    let v = verify(&m, None);
    assert_eq!(v.verify.nonmanifold_edges, 1);
    assert_eq!(v.verify.boundary_edges, 0);
    assert!(!v.verify.watertight && !v.verify.consistently_oriented);
    assert_eq!(v.verify.self_intersections, 0);
    assert_eq!(v.verify.components, 1);
    assert_eq!(v.mesh.vertices, 14);
    assert!(!v.verify.passed);
    // Apart, they are two sound bodies.
    let mut m = Mesh::cuboid([0.; 3], [1.; 3]);
    m.append(&Mesh::cuboid([1.5, 1.5, 0.], [2., 2., 1.]));
    let v = verify(&m, None);
    assert!(v.verify.passed);
    assert_eq!(v.verify.components, 2);
}

#[test]
fn cube_with_a_tunnel_is_genus_one() {
    // A square frame: outer half-width 2, inner 1, height 1 — a cube with a square tunnel.
    let corners = [[1., 1.], [-1., 1.], [-1., -1.], [1., -1.]];
    let profile = [[2., 0.], [2., 1.], [1., 1.], [1., 0.]];
    let m = ring(&corners, &profile);
    let v = verify(&m, None);
    assert!(v.verify.passed, "{:?}", v.verify);
    assert_eq!(v.verify.components, 1);
    assert_eq!(v.details.euler_characteristic, 0);
    assert!((v.mesh.volume_mm3 - 12.0).abs() < 1e-12);
    // Pinching the tunnel shut (inner walls through the axis) makes it self-intersect.
    let profile = [[2., 0.], [2., 1.], [-0.5, 1.], [-0.5, 0.]];
    assert!(
        verify(&ring(&corners, &profile), None)
            .verify
            .self_intersections
            > 0
    );
}

#[test]
fn answers_do_not_depend_on_thread_count() {
    let dir = corpus();
    let path = dir.join("manifold/self_intersectA.obj");
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| verify_file(&path))
    };
    let one = run(1);
    let two = run(3);
    assert_eq!(one, two);
    assert_eq!(one.self_intersecting_pairs.len(), 338);
}

/// Writes `bytes` to a temporary file called `name` and runs `fglc verify` on it.
fn verify_bytes(name: &str, bytes: &[u8]) -> (Option<i32>, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let out = fglc(&["verify", path.to_str().unwrap()]);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn malformed_inputs_exit_2_with_a_clear_message() {
    let stl = encoded(&Mesh::cuboid([0.; 3], [1.; 3]), MeshFormat::Stl);
    let mut lying = stl.clone();
    lying[80] = 13;
    let mut nan = stl.clone();
    nan[84 + 20..84 + 24].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut zero = vec![b' '; 84];
    zero[80..84].copy_from_slice(&0u32.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.stl", stl[..stl.len() - 20].to_vec(), "truncated"),
        ("lying.stl", lying, "says 13 triangles"),
        ("nan.stl", nan, "at byte 104"),
        (
            "range.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n".to_vec(),
            "at line 5",
        ),
        (
            "nan.obj",
            b"v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            "at line 2",
        ),
        ("empty.stl", Vec::new(), "empty"),
        ("zero.stl", zero, "no triangle"),
        (
            "zero.off",
            b"OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n".to_vec(),
            "no triangle",
        ),
    ];
    for (name, bytes, expect) in cases {
        let (code, err) = verify_bytes(name, &bytes);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: message does not name the file: {err}"
        );
        assert!(
            err.contains(expect),
            "{name}: expected `{expect}` in: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

/// `--spec`: the spec's DFAM limits are applied; a broken spec is exit 2.
#[test]
fn verify_with_spec_applies_its_dfam_limits() {
    let dir = tempfile::tempdir().unwrap();
    let spec_text = |dfam: &str| {
        let base = std::fs::read_to_string(crate::common::root().join("specs/cantilever.fgl"))
            .expect("specs/cantilever.fgl");
        let start = base.find("  dfam {").expect("a dfam block");
        let end = start + base[start..].find("}\n").expect("its end") + 2;
        format!(
            "{}  dfam {{\n{dfam}\n  }}\n{}",
            &base[..start],
            &base[end..]
        )
    };
    let cube = dir.path().join("cube.stl");
    let stl = encoded(&Mesh::cuboid([0.; 3], [10.; 3]), MeshFormat::Stl);
    std::fs::write(&cube, stl).unwrap();
    let run = |name: &str, dfam: &str| {
        let spec = dir.path().join(name);
        std::fs::write(&spec, spec_text(dfam)).unwrap();
        fglc(&[
            "verify",
            cube.to_str().unwrap(),
            "--json",
            "--spec",
            spec.to_str().unwrap(),
        ])
    };
    let out = run("fits.fgl", "    build_volume = [30 mm, 30 mm, 30 mm]");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["verify"]["dfam"][0]["limit"], "build_volume");
    assert_eq!(j["verify"]["dfam"][0]["passed"], true);
    let out = run("small.fgl", "    build_volume = [25 mm, 12 mm, 5 mm]");
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run("broken.fgl", "    build_volume = 5 mm");
    assert_eq!(out.status.code(), Some(2));
}

mod readers_never_panic {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400), ext in 0usize..5) {
            let name = ["a.stl", "a.obj", "a.ply", "a.off", "a.3mf"][ext];
            let _ = read_mesh(&bytes, name);
        }

        #[test]
        fn corrupted_valid_files(fmt in 0usize..4, cut in 0.0f64..1.0, flips in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..6)) {
            let (format, name) = [
                (MeshFormat::Stl, "a.stl"),
                (MeshFormat::Obj, "a.obj"),
                (MeshFormat::Ply, "a.ply"),
                (MeshFormat::ThreeMf, "a.3mf"),
            ][fmt];
            let mut b = encoded(&Mesh::cuboid([0.; 3], [1.; 3]), format);
            for (at, byte) in flips {
                let i = ((b.len() as f64) * at) as usize % b.len();
                b[i] = byte;
            }
            b.truncate(((b.len() as f64) * cut) as usize);
            if let Ok(m) = read_mesh(&b, name) {
                // Whatever was read is a well-formed mesh the verifier accepts.
                prop_assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < m.positions.len()));
                let _ = verify(&m, None);
            }
        }
    }
}

mod dfam {
    use super::*;
    use fglc::ir::{Axis, Dfam, Direction};

    fn results(m: &Mesh, d: &Dfam) -> Vec<(String, bool, String)> {
        verify(m, Some(d))
            .verify
            .dfam
            .into_iter()
            .map(|r| (r.limit, r.passed, r.detail))
            .collect()
    }

    /// A square pyramid standing on its apex at the origin, base of half-width `w` at z = 1.
    fn inverted_pyramid(w: f64) -> Mesh {
        let m = mesh(
            &[
                [0., 0., 0.],
                [-w, -w, 1.],
                [w, -w, 1.],
                [w, w, 1.],
                [-w, w, 1.],
            ],
            &[
                [0, 2, 1],
                [0, 3, 2],
                [0, 4, 3],
                [0, 1, 4],
                [1, 2, 3],
                [1, 3, 4],
            ],
        );
        assert!(m.signed_volume() > 0.0);
        m
    }

    #[test]
    fn build_volume() {
        let cube = Mesh::cuboid([0.; 3], [1., 2., 3.]);
        let fits = Dfam {
            build_volume: Some([1., 2., 3.]),
            ..Dfam::default()
        };
        assert!(results(&cube, &fits)[0].1);
        let small = Dfam {
            build_volume: Some([3., 2., 2.9]),
            ..Dfam::default()
        };
        let r = results(&cube, &small);
        assert_eq!((r[0].0.as_str(), r[0].1), ("build_volume", false));
        assert!(!verify(&cube, Some(&small)).verify.passed);
    }

    #[test]
    fn overhang_against_self_supporting_angle() {
        let d = Dfam {
            self_supporting_angle: Some(45f64.to_radians()),
            ..Dfam::default()
        };
        // A cube on the plate: its bottom rests on the plate, its walls are vertical.
        assert!(results(&Mesh::cuboid([0.; 3], [1.; 3]), &d)[0].1);
        // Flat-sloped underside (26.6 deg to the plate) needs support; steep (63.4) does not.
        let r = results(&inverted_pyramid(2.0), &d);
        assert!(!r[0].1, "{r:?}");
        assert!(r[0].2.contains("4 triangles"), "{r:?}");
        assert!(results(&inverted_pyramid(0.5), &d)[0].1);
        // Built along -z the wide pyramid stands on its base: nothing overhangs.
        let down = Dfam {
            build_direction: Direction {
                axis: Axis::Z,
                positive: false,
            },
            ..d
        };
        assert!(results(&inverted_pyramid(2.0), &down)[0].1);
        // A mesh whose normals cannot be trusted is not judged on overhangs.
        let mut flipped = Mesh::cuboid([0.; 3], [1.; 3]);
        flipped.triangles[0].swap(1, 2);
        let r = results(&flipped, &d);
        assert!(!r[0].1 && r[0].2.contains("cannot be checked"), "{r:?}");
    }

    #[test]
    fn min_pore_between_facing_surfaces() {
        // Two cubes 0.1 mm apart.
        let mut m = Mesh::cuboid([0.; 3], [1.; 3]);
        m.append(&Mesh::cuboid([1.1, 0., 0.], [2.1, 1., 1.]));
        let strict = Dfam {
            min_pore: Some(0.2),
            ..Dfam::default()
        };
        let r = results(&m, &strict);
        assert!(!r[0].1, "{r:?}");
        assert!(r[0].2.contains("smallest gap 0.1000 mm"), "{r:?}");
        let loose = Dfam {
            min_pore: Some(0.05),
            ..Dfam::default()
        };
        assert!(results(&m, &loose)[0].1);
        // One cube: its own faces are never a pore, however large the limit.
        let big = Dfam {
            min_pore: Some(10.0),
            ..Dfam::default()
        };
        assert!(results(&Mesh::cuboid([0.; 3], [1.; 3]), &big)[0].1);
    }

    #[test]
    fn strut_diameters_are_not_claimed() {
        let d = Dfam {
            min_strut_diameter: Some(0.2),
            max_strut_diameter: Some(1.0),
            ..Dfam::default()
        };
        let v = verify(&Mesh::cuboid([0.; 3], [1.; 3]), Some(&d));
        assert!(v.verify.dfam.is_empty());
        assert_eq!(v.details.dfam_not_checked.len(), 2);
        assert!(v.verify.passed);
    }
}

/// Tiling the self-intersection test (slabs with a halo, each pair tested by its owner
/// slab only) changes memory, never the answer: on every self-intersecting corpus mesh the
/// pair list with slabs of a few triangles equals the one with a single slab.
#[test]
fn tiled_self_intersection_matches_one_slab() {
    use fglc::verify::checks::self_intersection::SelfIntersection;
    let dir = corpus();
    for file in [
        "manifold/openscad-nonmanifold-crash.obj",
        "manifold/self_intersectA.obj",
        "trimesh/box.STL",
        "trimesh/featuretype.STL",
        "trimesh/idler_riser.STL",
        "trimesh/rabbit.obj",
        "trimesh/soup.stl",
    ] {
        let path = dir.join(file);
        let bytes = std::fs::read(&path).expect("corpus file");
        let mesh = fglc::mesh::weld::weld(&read_mesh(&bytes, file).expect("reads"));
        let skip = vec![false; mesh.triangles.len()];
        let one = SelfIntersection::check_tiled(&mesh, &skip, usize::MAX);
        assert!(!one.pairs.is_empty(), "{file}");
        for per_slab in [3, 17, 200] {
            let tiled = SelfIntersection::check_tiled(&mesh, &skip, per_slab);
            assert_eq!(tiled.pairs, one.pairs, "{file} with slabs of {per_slab}");
        }
    }
}
