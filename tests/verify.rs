//! `fglc verify` and the verifier library: the shared corpus against its ground truth
//! (../shared/meshes/truth.csv, computed with CGAL, trimesh and Manifold), adversarial
//! cases with known answers, malformed inputs, and a no-panic property test of the readers.

use crate::common::{fglc, shared};
use fglc::mesh::io::read_mesh;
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
        let checks: [(&str, String, String); 12] = [
            (
                "closed",
                b("closed").to_string(),
                v.verify.watertight.to_string(),
            ),
            (
                "oriented",
                b("oriented").to_string(),
                v.verify.consistently_oriented.to_string(),
            ),
            (
                "solid",
                b("solid").to_string(),
                v.verify.outward.to_string(),
            ),
            (
                "components",
                u("components").to_string(),
                v.verify.components.to_string(),
            ),
            (
                "self_intersecting",
                b("self_intersecting").to_string(),
                (v.verify.self_intersections > 0).to_string(),
            ),
            (
                "si_pairs",
                u("si_pairs").to_string(),
                v.verify.self_intersections.to_string(),
            ),
            (
                "vertices",
                u("vertices").to_string(),
                v.mesh.vertices.to_string(),
            ),
            (
                "triangles",
                u("triangles").to_string(),
                v.mesh.triangles.to_string(),
            ),
            (
                "boundary_edges",
                u("boundary_edges").to_string(),
                v.verify.boundary_edges.to_string(),
            ),
            (
                "nonmanifold_edges",
                u("nonmanifold_edges").to_string(),
                v.verify.nonmanifold_edges.to_string(),
            ),
            (
                "nonmanifold_vertices",
                u("nonmanifold_vertices").to_string(),
                v.verify.nonmanifold_vertices.to_string(),
            ),
            (
                "volume",
                f[col("volume")].to_string(),
                if f[col("volume")].is_empty() {
                    String::new()
                } else {
                    let t: f64 = f[col("volume")].parse().expect("a volume");
                    // truth.csv keeps 10 significant digits.
                    if (t - v.mesh.volume_mm3).abs() <= 1e-8 * t.abs().max(1.0) {
                        f[col("volume")].to_string()
                    } else {
                        v.mesh.volume_mm3.to_string()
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
