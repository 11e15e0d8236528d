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
            "cavities",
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
            "solids",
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
    assert_eq!(one.verify.self_intersections, 338);
    assert_eq!(
        one.self_intersection_sample.len(),
        fglc::verify::SELF_INTERSECTION_SAMPLE
    );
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

/// Fuzzing of every reader (proptest): arbitrary bytes, and mutations (byte changes,
/// truncation, splices of a token, repeated slices) of seed files that include the
/// hostile reproducers of `mod hostile`. Whatever reads must be a well-formed mesh the
/// verifier accepts without panicking. `FGLC_FUZZ_CASES` sets the cases per target (200
/// by default; the long runs are in bench/RESULTS.md).
mod readers_never_panic {
    use super::*;
    use proptest::prelude::*;

    fn cases() -> u32 {
        std::env::var("FGLC_FUZZ_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(200)
    }

    const TET_3MF: &str = r#"<?xml version="1.0"?><model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><!-- c --><resources><object id="1"><mesh><vertices><vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/><vertex x="0" y="0" z="&#49;"/></vertices><triangles><triangle v1="0" v2="2" v3="1"/><triangle v1="0" v2="1" v3="3"/><triangle v1="0" v2="3" v3="2"/><triangle v1="1" v2="2" v3="3"/></triangles></mesh></object><object id="2"><components><component objectid="1" transform="1 0 0 0 1 0 0 0 1 2 0 0"/><component objectid="1"/></components></object></resources><build><item objectid="2" transform="2 0 0 0 2 0 0 0 2 0 0 0"/></build></model>"#;

    /// Seed files per format: (file name, bytes).
    fn seeds(format: usize) -> Vec<Vec<u8>> {
        let cube = Mesh::cuboid([0.; 3], [1.; 3]);
        match format {
            0 => vec![
                encoded(&cube, MeshFormat::Stl),
                b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n".to_vec(),
            ],
            1 => vec![
                encoded(&cube, MeshFormat::Obj),
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \x1b]0;x\x07\nf -1 -2 -3\nf 1/1 2//3 3/4/5 \\\n".to_vec(),
            ],
            2 => vec![
                encoded(&cube, MeshFormat::Ply),
                b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement nothing 18446744073709551615\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec(),
            ],
            3 => vec![b"OFF\n# c\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0 9 9\n3 0 1 2\n4 0 2 3 1 255 0 0\n".to_vec()],
            _ => vec![TET_3MF.as_bytes().to_vec()],
        }
    }

    fn package(model: &[u8]) -> Vec<u8> {
        use std::io::Write;
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("3D/3dmodel.model", opts).unwrap();
        zip.write_all(model).unwrap();
        zip.finish().unwrap().into_inner()
    }

    /// One mutation of `b`: (kind, position, length, byte), positions as fractions.
    fn mutate(b: &mut Vec<u8>, (kind, at, len, byte): (u8, f64, usize, u8)) {
        if b.is_empty() {
            b.push(byte);
            return;
        }
        let i = ((b.len() as f64) * at) as usize % b.len();
        const TOKENS: [&[u8]; 10] = [
            b" -1 ",
            b"4294967295",
            b"nan",
            b"1e308",
            b"\n",
            b"<",
            b"&#0;",
            b"/>",
            b"\\",
            b"\0",
        ];
        match kind % 5 {
            0 => b[i] = byte,
            1 => b.truncate(i),
            2 => {
                let t = TOKENS[byte as usize % TOKENS.len()];
                b.splice(i..i, t.iter().copied());
            }
            3 => {
                // Repeat a slice (duplicated elements, lines, facets).
                let end = (i + len % 256).min(b.len());
                let s: Vec<u8> = b[i..end].to_vec();
                b.splice(i..i, s);
            }
            _ => {
                let end = (i + len % 64).min(b.len());
                b.drain(i..end);
            }
        }
    }

    fn check(bytes: &[u8], name: &str) -> Result<(), TestCaseError> {
        if let Ok(m) = read_mesh(bytes, name) {
            // Whatever was read is a well-formed mesh the verifier accepts.
            prop_assert!(m
                .triangles
                .iter()
                .flatten()
                .all(|&i| (i as usize) < m.positions.len()));
            prop_assert!(m.positions.iter().flatten().all(|x| x.is_finite()));
            if m.triangles.len() <= 20_000 {
                let _ = verify(&m, None);
            }
        }
        Ok(())
    }

    const NAMES: [&str; 5] = ["a.stl", "a.obj", "a.ply", "a.off", "a.3mf"];

    fn mutations() -> impl Strategy<Value = Vec<(u8, f64, usize, u8)>> {
        proptest::collection::vec(
            (any::<u8>(), 0.0f64..1.0, any::<usize>(), any::<u8>()),
            0..8,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(cases()))]
        #[test]
        fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400), ext in 0usize..5) {
            let _ = read_mesh(&bytes, NAMES[ext]);
        }

        #[test]
        fn stl(seed in 0usize..2, m in mutations()) {
            let mut b = seeds(0)[seed].clone();
            for x in m { mutate(&mut b, x); }
            check(&b, NAMES[0])?;
        }

        #[test]
        fn obj(seed in 0usize..2, m in mutations()) {
            let mut b = seeds(1)[seed].clone();
            for x in m { mutate(&mut b, x); }
            check(&b, NAMES[1])?;
        }

        #[test]
        fn ply(seed in 0usize..2, m in mutations()) {
            let mut b = seeds(2)[seed].clone();
            for x in m { mutate(&mut b, x); }
            check(&b, NAMES[2])?;
        }

        #[test]
        fn off(m in mutations()) {
            let mut b = seeds(3)[0].clone();
            for x in m { mutate(&mut b, x); }
            check(&b, NAMES[3])?;
        }

        /// The XML is mutated, then packaged (mutating the zip bytes mostly stops at its CRC).
        #[test]
        fn three_mf(m in mutations(), raw in any::<bool>()) {
            let mut b = seeds(4)[0].clone();
            for x in m { mutate(&mut b, x); }
            let pkg = if raw { b.clone() } else { package(&b) };
            check(&pkg, NAMES[4])?;
        }
    }
}

mod dfam {
    use super::*;
    use fglc::ir::{Axis, Dfam, Direction};
    use fglc::mesh::skeleton::{Beam, Skeleton};
    use fglc::verify::{verify_with, DfamResult};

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

    fn beam(a: u32, b: u32, r: f64) -> Beam {
        Beam { a, b, r1: r, r2: r }
    }

    /// Two square bars along x, 0.2 mm thick, `gap` apart in y, each with its beam along
    /// its axis; with `joined`, both bars' beams run on to one node beyond their ends
    /// (so the two struts share that node).
    fn two_bars(gap: f64, joined: bool) -> (Mesh, Skeleton) {
        let mut m = Mesh::cuboid([0.; 3], [1., 0.2, 0.2]);
        m.append(&Mesh::cuboid([0., 0.2 + gap, 0.], [1., 0.4 + gap, 0.2]));
        let y2 = 0.3 + gap;
        let mut sk = Skeleton {
            nodes: vec![[0., 0.1, 0.1], [1., 0.1, 0.1], [0., y2, 0.1], [1., y2, 0.1]],
            beams: vec![beam(0, 1, 0.1), beam(2, 3, 0.1)],
        };
        if joined {
            sk.nodes.push([1.5, 0.5 * (0.1 + y2), 0.1]);
            sk.nodes.push([2.5, 0.5 * (0.1 + y2), 0.1]);
            sk.beams
                .extend([beam(1, 4, 0.1), beam(3, 4, 0.1), beam(4, 5, 0.1)]);
        }
        (m, sk)
    }

    fn with_skeleton(m: &Mesh, sk: &Skeleton, d: &Dfam) -> Vec<DfamResult> {
        verify_with(m, Some(d), Some(sk)).verify.dfam
    }

    /// `min_pore` is measured between struts that share no node, on the mesh, with the
    /// place of the smallest gap; struts that share a node are never compared; a bare
    /// mesh (no skeleton) lists it as not checked.
    #[test]
    fn min_pore_between_struts_without_a_shared_node() {
        let strict = Dfam {
            min_pore: Some(0.2),
            ..Dfam::default()
        };
        let (m, sk) = two_bars(0.1, false);
        let r = &with_skeleton(&m, &sk, &strict)[0];
        assert_eq!((r.limit.as_str(), r.passed), ("min_pore", false), "{r:?}");
        assert!(r.detail.contains("smallest gap 0.1000 mm"), "{r:?}");
        let p = &r.places[0];
        assert_eq!(p.what, "gap");
        assert!((p.value.unwrap() - 0.1).abs() < 1e-9, "{p:?}");
        assert!((p.at[1] - 0.25).abs() < 1e-9, "{p:?}");
        assert!((0.0..=1.0).contains(&p.at[0]) && (0.0..=0.2).contains(&p.at[2]));
        assert_eq!(p.triangles.len(), 2);
        // A looser limit passes, and says how near the nearest struts are.
        let loose = Dfam {
            min_pore: Some(0.05),
            ..Dfam::default()
        };
        let r = &with_skeleton(&m, &sk, &loose)[0];
        assert!(r.passed && r.places.is_empty(), "{r:?}");
        // The same bars as two struts of one node: not a pore, however large the limit.
        let (m, sk) = two_bars(0.1, true);
        let big = Dfam {
            min_pore: Some(10.0),
            ..Dfam::default()
        };
        let r = &with_skeleton(&m, &sk, &big)[0];
        assert!(r.passed, "{r:?}");
        // A bare mesh does not say which surface belongs to which strut.
        let v = verify(&m, Some(&strict));
        assert!(v.verify.dfam.is_empty());
        assert!(v.details.dfam_not_checked[0].starts_with("min_pore"));
    }

    /// A huge `min_pore` costs what a small one does: only each strut's nearest
    /// neighbours are measured (the hostile-input bound).
    #[test]
    fn min_pore_cost_does_not_grow_with_the_limit() {
        let (m, sk) = two_bars(0.1, false);
        for limit in [0.2, 1e3, 1e300, f64::MAX] {
            let d = Dfam {
                min_pore: Some(limit),
                ..Dfam::default()
            };
            let t = std::time::Instant::now();
            let r = &with_skeleton(&m, &sk, &d)[0];
            assert!(
                !r.passed && r.detail.contains("0.1000 mm"),
                "{limit}: {r:?}"
            );
            assert!(r.detail.len() < 200, "{r:?}");
            assert!(t.elapsed().as_secs_f64() < 5.0, "{limit}");
        }
    }

    /// Struts flatter than `self_supporting_angle` fail with the flattest strut's place
    /// and angle; steeper ones pass.
    #[test]
    fn strut_angles_from_the_skeleton() {
        let d = Dfam {
            self_supporting_angle: Some(45f64.to_radians()),
            ..Dfam::default()
        };
        // A horizontal bar lying on the plate: its underside rests on the plate, but the
        // strut itself is flat.
        let m = Mesh::cuboid([0.; 3], [1., 0.2, 0.2]);
        let sk = Skeleton {
            nodes: vec![[0., 0.1, 0.1], [1., 0.1, 0.1]],
            beams: vec![beam(0, 1, 0.1)],
        };
        let r = &with_skeleton(&m, &sk, &d)[0];
        assert_eq!(
            (r.limit.as_str(), r.passed),
            ("self_supporting_angle", false)
        );
        assert!(r.detail.contains("flattest 0.00 deg"), "{r:?}");
        let p = &r.places[0];
        assert_eq!(p.what, "strut");
        assert_eq!(p.points, vec![[0., 0.1, 0.1], [1., 0.1, 0.1]]);
        assert_eq!(p.at, [0.5, 0.1, 0.1]);
        assert_eq!(p.value, Some(0.0));
        // A standing bar: strut at 90 deg, underside on the plate.
        let m = Mesh::cuboid([0.; 3], [0.2, 0.2, 1.]);
        let sk = Skeleton {
            nodes: vec![[0.1, 0.1, 0.], [0.1, 0.1, 1.]],
            beams: vec![beam(0, 1, 0.1)],
        };
        let r = &with_skeleton(&m, &sk, &d)[0];
        assert!(r.passed && r.places.is_empty(), "{r:?}");
        // A block floating beside the bar has an underside that nothing carries.
        let mut m = Mesh::cuboid([0.; 3], [0.2, 0.2, 1.]);
        m.append(&Mesh::cuboid([1., 0., 0.5], [1.5, 0.5, 0.7]));
        let r = &with_skeleton(&m, &sk, &d)[0];
        assert!(!r.passed, "{r:?}");
        let p = r
            .places
            .iter()
            .find(|p| p.what == "surface")
            .expect("a surface place");
        assert!(
            (p.at[2] - 0.5).abs() < 1e-9 && (p.value.unwrap() - 0.25).abs() < 1e-9,
            "{p:?}"
        );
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
        let mesh = read_mesh(&bytes, file).expect("reads");
        let one = fglc::verify::self_intersections_tiled(&mesh, usize::MAX);
        assert!(one.0 > 0, "{file}");
        for per_slab in [3, 17, 200] {
            let tiled = fglc::verify::self_intersections_tiled(&mesh, per_slab);
            assert_eq!(tiled, one, "{file} with slabs of {per_slab}");
        }
    }
}

/// Hostile inputs (issue "hostile input cannot crash, hang or exhaust memory"): each
/// reproducer is built here, run through `fglc verify` with a time bound and, where memory
/// is the point, under `ulimit -v`; each expects its exit status and message.
mod hostile {
    use super::{encoded, MeshFormat};
    use fglc::mesh::Mesh;
    use std::time::{Duration, Instant};

    /// `fglc verify --json FILE` on `bytes` saved as `name`, under `ulimit -v kb` when
    /// given. Returns (exit status, stdout, stderr, wall time).
    fn run(
        name: &str,
        bytes: &[u8],
        mem_kb: Option<u64>,
    ) -> (Option<i32>, String, String, Duration) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        run_path(&path, mem_kb)
    }

    fn run_path(
        path: &std::path::Path,
        mem_kb: Option<u64>,
    ) -> (Option<i32>, String, String, Duration) {
        let limit = mem_kb.map_or("unlimited".to_string(), |k| k.to_string());
        let t = Instant::now();
        let out = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v {limit} && exec \"$0\" verify --json \"$1\""
            ))
            .arg(crate::common::fglc_bin())
            .arg(path)
            .stdin(std::process::Stdio::null())
            .output()
            .expect("sh runs");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
            t.elapsed(),
        )
    }

    /// A rendered diagnostic as one line: miette's box drawing and line wrapping removed.
    fn flat(err: &str) -> String {
        err.split_whitespace()
            .filter(|w| !w.chars().all(|c| "│╭╰─×".contains(c)))
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn json(stdout: &str) -> serde_json::Value {
        serde_json::from_str(stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"))
    }

    fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for p in t {
                for x in p {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
        b
    }

    fn tetra_obj(scale: f64) -> Vec<u8> {
        let mut s = String::new();
        for p in [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]] {
            s += &format!(
                "v {:?} {:?} {:?}\n",
                p[0] * scale,
                p[1] * scale,
                p[2] * scale
            );
        }
        s += "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
        s.into_bytes()
    }

    const TET: &str = r#"<mesh><vertices><vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/><vertex x="0" y="0" z="1"/></vertices><triangles><triangle v1="0" v2="2" v3="1"/><triangle v1="0" v2="1" v3="3"/><triangle v1="0" v2="3" v3="2"/><triangle v1="1" v2="2" v3="3"/></triangles></mesh>"#;

    fn package(model: &str) -> Vec<u8> {
        use std::io::Write;
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        zip.start_file("3D/3dmodel.model", opts).unwrap();
        zip.write_all(model.as_bytes()).unwrap();
        zip.finish().unwrap().into_inner()
    }

    /// Objects 1..=levels, each two components of the one below; object 0 a tetrahedron.
    fn nested(levels: usize) -> Vec<u8> {
        let mut objs = format!(r#"<object id="0">{TET}</object>"#);
        for l in 1..=levels {
            objs += &format!(
                r#"<object id="{l}"><components><component objectid="{0}"/><component objectid="{0}"/></components></object>"#,
                l - 1
            );
        }
        package(&format!(
            r#"<model><resources>{objs}</resources><build><item objectid="{levels}"/></build></model>"#
        ))
    }

    /// Control characters from the file reach the terminal escaped (issue item 3).
    #[test]
    fn reader_errors_escape_control_characters() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \x1b]0;pwned\x07\x1b[2J\n";
        let (code, _, err, t) = run("esc.obj", obj, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(!err.bytes().any(|b| b == 0x1b || b == 0x07), "{err:?}");
        assert!(err.contains(r"\x1b]0;pwned\x07\x1b[2J"), "{err}");
        assert!(t < Duration::from_secs(10));
    }

    /// 10,000 identical triangles: no stack overflow, every pair counted, 1 GB is plenty
    /// (items 5 and 7).
    #[test]
    fn identical_triangles_are_counted_not_stored() {
        let stl = binary_stl(&vec![[[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]; 10_000]);
        let (code, out, err, t) = run("ident.stl", &stl, Some(1 << 20));
        assert_eq!(code, Some(1), "{err}");
        let j = json(&out);
        assert_eq!(j["verify"]["self_intersections"], 49_995_000);
        assert_eq!(j["details"]["duplicate_triangles"], 9_999);
        assert_eq!(
            j["details"]["self_intersection_examples"][0]["triangles"],
            serde_json::json!([0, 1])
        );
        assert!(t < Duration::from_secs(20), "{t:?}");
    }

    /// A 3MF instantiating a tetrahedron 2^16 times through 16 nested levels of two
    /// components reads and verifies (no recursion, copies counted); 32 levels (2^32
    /// instances) are refused before anything is allocated (items 5 and 6).
    #[test]
    fn nested_3mf_components_are_counted_before_they_are_made() {
        let (code, out, err, t) = run("nest16.3mf", &nested(16), Some(1 << 20));
        assert_eq!(code, Some(1), "{err}");
        let j = json(&out);
        assert_eq!(j["mesh"]["triangles"], 4 << 16);
        // Every pair of coincident copies of a face overlaps: 4 · C(2^16, 2).
        assert_eq!(
            j["verify"]["self_intersections"],
            4u64 * 65_536 * 65_535 / 2
        );
        assert!(t < Duration::from_secs(30), "{t:?}");
        let (code, _, err, t) = run("bomb32.3mf", &nested(32), Some(512 << 10));
        assert_eq!(code, Some(2), "{err}");
        assert!(
            flat(&err).contains("instantiates 17179869184 triangles"),
            "{err}"
        );
        assert!(t < Duration::from_secs(10), "{t:?}");
    }

    /// A part scaled by 1e25 (surface areas past f32's range inside the BVH build): no
    /// stack overflow, no degenerate tree, the same answer as at scale 1 (item 5).
    #[test]
    fn huge_coordinates_build_a_sound_bvh() {
        let mut m = Mesh::new();
        for i in 0..16 {
            for j in 0..16 {
                for k in 0..16 {
                    let lo = [i as f64 * 2.0, j as f64 * 2.0, k as f64 * 2.0];
                    m.append(&Mesh::cuboid(lo, lo.map(|x| x + 1.0)));
                }
            }
        }
        let mut big = m.clone();
        for p in &mut big.positions {
            *p = p.map(|x| x * 1e25);
        }
        let (code, out, err, t) = run("big.stl", &encoded(&big, MeshFormat::Stl), Some(2 << 20));
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(json(&out)["verify"]["components"], 4096);
        assert!(t < Duration::from_secs(30), "{t:?}");
    }

    /// A sparse 1 GB binary STL (20 M triangles) under a 1.2 GB cap (the file's bytes and
    /// its 240 MB of triangles do not fit; the reader welds as it reads, so the unwelded
    /// vertices are never needed): the reader's allocations are fallible, so it is an
    /// error, not an abort (item 6).
    #[test]
    fn sparse_stl_beyond_memory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sparse.stl");
        let n: u32 = 20_000_000;
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(84 + 50 * u64::from(n)).unwrap();
        {
            use std::io::{Seek, SeekFrom, Write};
            let mut f = f;
            f.seek(SeekFrom::Start(80)).unwrap();
            f.write_all(&n.to_le_bytes()).unwrap();
        }
        let (code, _, err, t) = run_path(&path, Some(1_200_000));
        assert_eq!(code, Some(2), "{err}");
        assert!(flat(&err).contains("not enough memory"), "{err}");
        assert!(!flat(&err).contains("memory allocation of"), "{err}");
        assert!(t < Duration::from_secs(60), "{t:?}");
    }

    /// Fans: an 8,000-vertex polygon and a closed 4,000-segment cylinder (two cap fans of
    /// 4,000 triangles) are not quadratic (item 7).
    #[test]
    fn fans_are_not_quadratic() {
        let k = 8000;
        let mut obj = String::new();
        for i in 0..k {
            let a = std::f64::consts::TAU * i as f64 / k as f64;
            obj += &format!("v {:?} {:?} 0\n", a.cos(), a.sin());
        }
        obj += "f";
        for i in 1..=k {
            obj += &format!(" {i}");
        }
        obj += "\n";
        let (code, out, err, t) = run("polygon.obj", obj.as_bytes(), None);
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(json(&out)["verify"]["self_intersections"], 0);
        assert!(t < Duration::from_secs(20), "{t:?}");
        let k = 4000;
        let mut obj = String::new();
        for z in [0, 1] {
            for i in 0..k {
                let a = std::f64::consts::TAU * i as f64 / k as f64;
                obj += &format!("v {:?} {:?} {z}\n", a.cos(), a.sin());
            }
        }
        obj += "v 0 0 0\nv 0 0 1\n";
        let (c0, c1) = (2 * k + 1, 2 * k + 2);
        for i in 0..k {
            let j = (i + 1) % k;
            let (a, b, c, d) = (i + 1, j + 1, k + j + 1, k + i + 1);
            obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\nf {c0} {b} {a}\nf {c1} {d} {c}\n");
        }
        let (code, out, err, t) = run("cylinder.obj", obj.as_bytes(), None);
        assert_eq!(code, Some(0), "{err}{out}");
        assert!(t < Duration::from_secs(20), "{t:?}");
    }

    /// A PLY element with no properties and count 2^64 − 1 reads nothing, at once (item 8).
    #[test]
    fn ply_element_without_properties_is_skipped() {
        let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement nothing 18446744073709551615\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
        let (code, out, err, t) = run("noprops.ply", ply, None);
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(json(&out)["mesh"]["triangles"], 1);
        assert!(t < Duration::from_secs(10), "{t:?}");
    }

    /// Text formats hold the mesh, not a token list: 40 MB of short tokens (`1 2 3`,
    /// `3 0 1 2`), 24 bytes each as a list, read under a 450 MB cap that the token list
    /// alone overflows (item 14). Every vertex welds to one, so verifying is cheap.
    #[test]
    fn ascii_formats_do_not_hold_their_tokens() {
        let (nv, nf) = (3_000_000usize, 2_750_000usize);
        let body = format!("{}{}", "1 2 3\n".repeat(nv), "3 0 1 2\n".repeat(nf));
        let off = format!("OFF\n{nv} {nf} 0\n{body}");
        let ply = format!("ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n{body}");
        drop(body);
        for (name, text) in [("short.off", off), ("short.ply", ply)] {
            let (code, out, err, t) = run(name, text.as_bytes(), Some(450 << 10));
            assert_eq!(code, Some(1), "{name}: {err}");
            assert_eq!(json(&out)["mesh"]["triangles"], nf, "{name}");
            assert!(t < Duration::from_secs(300), "{name}: {t:?}");
        }
    }

    /// A 3MF part is refused past the limit by the size its entry declares (and, below,
    /// by the bytes it inflates to): no silent cut (item 13). The real limit is 4 GiB;
    /// `mesh::io`'s unit tests run the same code with a small one.
    #[test]
    fn three_mf_part_declaring_too_much_is_refused() {
        // A zip64 entry of 5 GB of spaces would take minutes to write; the declared size
        // is what this checks, so write a small zip64 entry and raise the size it declares.
        use std::io::Write;
        let model = format!(
            r#"<model><resources><object id="1">{TET}</object></resources><build><item objectid="1"/></build></model>"#
        );
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(true);
        zip.start_file("3D/3dmodel.model", opts).unwrap();
        zip.write_all(model.as_bytes()).unwrap();
        let mut bytes = zip.finish().unwrap().into_inner();
        let declared = model.len() as u64;
        let mut patched = 0;
        for i in 0..bytes.len().saturating_sub(8) {
            if bytes[i..i + 8] == declared.to_le_bytes() {
                bytes[i..i + 8].copy_from_slice(&5_000_000_000u64.to_le_bytes());
                patched += 1;
            }
        }
        assert!(patched >= 1, "no zip64 size field found");
        let (code, _, err, t) = run("declares.3mf", &bytes, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(!flat(&err).contains("holds no triangle"), "{err}");
        assert!(t < Duration::from_secs(10), "{t:?}");
    }

    /// 3MF coordinates that become infinite after the unit is applied are an error (15).
    #[test]
    fn three_mf_coordinates_must_stay_finite_after_units() {
        let model = format!(
            r#"<model unit="meter"><resources><object id="1">{}</object></resources><build><item objectid="1"/></build></model>"#,
            TET.replace(r#"x="1""#, r#"x="1e306""#)
        );
        let (code, _, err, _) = run("inf.3mf", &package(&model), None);
        assert_eq!(code, Some(2), "{err}");
        assert!(flat(&err).contains("not a finite point"), "{err}");
    }

    /// The exact predicates never over- or underflow: a unit tetrahedron scaled by 1e103,
    /// 1e-120 or 1e-200 passes like the unit one; coordinates spanning more than the
    /// predicates' range are refused with the range stated (item 16).
    #[test]
    fn exact_predicates_stay_in_their_range() {
        for s in [1.0, 1e103, 1e-120, 1e-200, 1e300, 1e-300] {
            let (code, out, err, _) = run("tetra.obj", &tetra_obj(s), None);
            assert_eq!(code, Some(0), "×{s}: {err}{out}");
            let j = json(&out);
            assert_eq!(j["verify"]["self_intersections"], 0, "×{s}");
            assert_eq!(j["verify"]["degenerate_triangles"], 0, "×{s}");
        }
        let mut wide = tetra_obj(1e150);
        wide.extend_from_slice(b"v 1e-150 0 0\nv 0 1e-150 0\nv 0 0 1e-150\nf 5 6 7\n");
        let (code, _, err, _) = run("wide.obj", &wide, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(flat(&err).contains("range from 2^-499 to 2^498"), "{err}");
    }

    /// Smaller reader mistakes (item 18): a NUL in an ASCII STL is an ASCII error at its
    /// line, not a binary header; an OBJ ending in a continuation keeps its last face; an
    /// unclosed XML comment is refused, `&#49;` understood, a duplicate object id refused.
    #[test]
    fn reader_details() {
        let stl = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        let (code, _, err, _) = run("nul.stl", stl, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            flat(&err).contains("at line 5") && !flat(&err).contains("header says"),
            "{err}"
        );
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 \\\n4 \\";
        let (code, out, err, _) = run("cont.obj", obj, None);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(json(&out)["mesh"]["triangles"], 4);
        let tet = |extra: &str, item: &str| {
            package(&format!(
                r#"<model><resources><object id="1">{}</object>{extra}</resources><build><item objectid="{item}"/></build></model>"#,
                TET.replace(r#"x="1""#, r#"x="&#49;""#)
            ))
        };
        let (code, out, err, _) = run("charref.3mf", &tet("", "&#49;"), None);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(json(&out)["mesh"]["bbox_mm"][1][0], 1.0);
        let open = package(&format!(
            r#"<model><resources><object id="1">{TET}</object></resources><build><item objectid="1"/></build></model><!-- open"#
        ));
        let (code, _, err, _) = run("comment.3mf", &open, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(flat(&err).contains("not well-formed"), "{err}");
        let dup = tet(&format!(r#"<object id="1">{TET}</object>"#), "1");
        let (code, _, err, _) = run("dup.3mf", &dup, None);
        assert_eq!(code, Some(2), "{err}");
        assert!(flat(&err).contains("defined twice"), "{err}");
    }
}

/// `fglc build` judges the DFAM limits on the lattice's skeleton, both ways: BCC struts
/// (35.26 deg) fail a 40 deg limit and pass a 30 deg one; a `min_pore` wider than the
/// lattice's pores fails, with the gap's place and width, and a narrow one passes.
mod build_dfam {
    use crate::common::fglc;

    fn build(dfam: &str) -> (Option<i32>, serde_json::Value) {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = dir.path().join("block.fgl");
        std::fs::write(
            &spec,
            format!(
                r#"design block {{
  domain {{
    size  = [2 mm, 2 mm, 1 mm]
    voxel = 1 mm
  }}
  material {{
    youngs_modulus = 2 GPa
    poisson_ratio  = 0.3
  }}
  lattice {{
    cell    = bcc
    grading = uniform(18 %)
  }}
  dfam {{
{dfam}
  }}
  output {{
    mesh   = "block.stl"
    report = "block.json"
  }}
}}
"#
            ),
        )
        .expect("spec written");
        let out = fglc(&["build", spec.to_str().expect("utf-8"), "--quiet"]);
        let text = std::fs::read_to_string(dir.path().join("block.json"))
            .unwrap_or_else(|_| panic!("no report: {}", String::from_utf8_lossy(&out.stderr)));
        (
            out.status.code(),
            serde_json::from_str(&text).expect("JSON"),
        )
    }

    fn result<'a>(r: &'a serde_json::Value, limit: &str) -> &'a serde_json::Value {
        r["verify"]["dfam"]
            .as_array()
            .expect("dfam list")
            .iter()
            .find(|x| x["limit"] == limit)
            .expect("the limit's entry")
    }

    #[test]
    fn strut_angle_both_ways() {
        let (code, r) = build("    self_supporting_angle = 40 deg");
        assert_eq!(code, Some(1));
        let e = result(&r, "self_supporting_angle");
        assert_eq!(e["passed"], false, "{e}");
        let p = &e["places"][0];
        assert_eq!(p["what"], "strut", "{e}");
        let angle = p["value"].as_f64().expect("angle");
        assert!((angle - 35.26).abs() < 0.01, "{e}");
        // The place is the strut's midpoint, inside the part.
        let at: Vec<f64> = p["at"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            at.iter()
                .zip([2.0, 2.0, 1.0])
                .all(|(&x, hi)| (0.0..=hi).contains(&x)),
            "{e}"
        );
        let (code, r) = build("    self_supporting_angle = 30 deg");
        let e = result(&r, "self_supporting_angle");
        assert_eq!(
            (code, &e["passed"]),
            (Some(0), &serde_json::json!(true)),
            "{e}"
        );
    }

    #[test]
    fn min_pore_both_ways() {
        let (code, r) = build("    min_pore = 2 mm");
        assert_eq!(code, Some(1));
        let e = result(&r, "min_pore");
        assert_eq!(e["passed"], false, "{e}");
        let p = &e["places"][0];
        assert_eq!(p["what"], "gap", "{e}");
        let w = p["value"].as_f64().expect("width");
        assert!(w > 0.0 && w < 2.0, "{e}");
        assert!(
            e["detail"]
                .as_str()
                .unwrap()
                .contains(&format!("smallest gap {w:.4} mm")),
            "{e}"
        );
        // The place is the midpoint of the two closest points, one on each strut.
        let pts: Vec<Vec<f64>> = p["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| {
                q.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect();
        let d = (0..3)
            .map(|k| (pts[0][k] - pts[1][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((d - w).abs() < 1e-6, "{e}");
        assert_eq!(p["triangles"].as_array().unwrap().len(), 2, "{e}");
        let (code, r) = build("    min_pore = 0.01 mm");
        let e = result(&r, "min_pore");
        assert_eq!(
            (code, &e["passed"]),
            (Some(0), &serde_json::json!(true)),
            "{e}"
        );
    }
}

/// Every failed check lists its first places, capped at `PLACES`, with coordinates and
/// triangle numbers; `fglc verify --json` prints them under `details.places`.
#[test]
fn failed_checks_list_their_places() {
    // A cube with one triangle removed: three boundary edges, each on one triangle.
    let mut open = Mesh::cuboid([0.; 3], [1.; 3]);
    open.triangles.pop();
    let v = verify(&open, None);
    let p = &v.details.places["boundary_edges"];
    assert_eq!(p.len(), 3);
    for e in p {
        assert_eq!(
            (e.what, e.points.len(), e.triangles.len()),
            ("edge", 2, 1),
            "{e:?}"
        );
        let mid = [0, 1, 2].map(|k| 0.5 * (e.points[0][k] + e.points[1][k]));
        assert_eq!(e.at, mid);
    }
    assert!(!v.details.places.contains_key("self_intersections"));
    // Forty separate triangles: 120 boundary edges, ten listed.
    let mut soup = Mesh::default();
    for i in 0..40 {
        let x = 2.0 * i as f64;
        soup.append(&mesh(
            &[[x, 0., 0.], [x + 1., 0., 0.], [x, 1., 0.]],
            &[[0, 1, 2]],
        ));
    }
    let v = verify(&soup, None);
    assert_eq!(v.verify.boundary_edges, 120);
    assert_eq!(
        v.details.places["boundary_edges"].len(),
        fglc::verify::PLACES
    );
    // Through the command line.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("open.stl");
    std::fs::write(&path, encoded(&open, MeshFormat::Stl)).unwrap();
    let out = fglc(&["verify", "--json", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let list = j["details"]["places"]["boundary_edges"]
        .as_array()
        .expect("places");
    assert_eq!(list.len(), 3, "{j}");
    assert_eq!(list[0]["what"], "edge");
}

/// Issue 19 item 1: progress reporting changes no answer. A mesh of two shifted copies of
/// a corpus part, unwelded (STL), so the welding pass sorts in buckets: `verify` and
/// `verify_reporting` with a sink agree under 1 and 3 threads; the reports never go down,
/// count triangles × the passes' weights, and end at that total.
#[test]
fn progress_reports_change_no_answer() {
    let path = corpus().join("thingi10k/908460.stl");
    let bytes = std::fs::read(&path).expect("corpus file");
    let part = read_mesh(&bytes, "908460.stl").expect("reads");
    let mut m = part.clone();
    let n = part.positions.len() as u32;
    m.positions
        .extend(part.positions.iter().map(|p| [p[0] + 1000.0, p[1], p[2]]));
    m.triangles
        .extend(part.triangles.iter().map(|t| t.map(|i| i + n)));
    assert!(m.positions.len() > 2 * 65536, "enough vertices for buckets");
    let plain = verify(&m, None);
    let passes = fglc::verify::passes::Passes::of(&m, None, None);
    for threads in [1, 3] {
        let seen = std::sync::Mutex::new(Vec::new());
        let sink = |d: u64, t: u64, pass: &str| {
            seen.lock().unwrap().push((d, t, pass.to_string()));
        };
        let reported = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fglc::verify::verify_reporting(&m, None, None, Some(&sink)));
        assert_eq!(reported, plain, "{threads} threads");
        let seen = seen.into_inner().unwrap();
        let weights: u64 = passes.list.iter().map(|p| p.weight()).sum();
        let total = m.triangles.len() as u64 * weights;
        assert_eq!(total, passes.total());
        assert!(seen.iter().all(|s| s.1 == total));
        assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0), "monotone");
        assert_eq!(seen.last().map(|s| s.0), Some(total));
        // Inside the welding and self-intersection passes too, not only between passes.
        for pass in ["welding", "self-intersection"] {
            let inside: std::collections::BTreeSet<u64> =
                seen.iter().filter(|s| s.2 == pass).map(|s| s.0).collect();
            assert!(inside.len() > 3, "{pass}: {inside:?}");
        }
        assert!(seen.len() <= fglc::progress::STEPS as usize + 2 * passes.list.len());
    }
}
