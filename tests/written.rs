//! A build reports on the mesh it writes: the STL stores f32 vertices, so the pipeline
//! rounds the mesh to f32 before verifying it (`Mesh::round_to_f32`). The written file,
//! verified by `fglc verify` (fglc's own reader, welding as it reads), must give the
//! build's verdict and the same counts, on a shipped spec and on a part whose f64 mesh once
//! passed while its f32 file self-intersected (a BCCZ plate in cells of two voxels whose
//! 2.2 mm bore grazes a vertical strut, `parts_cell_size`). The same spec gives the same
//! bytes at one and at two threads.

use crate::common::{fglc, root};
use crate::parts_cell_size::plate_spec_with;
use serde_json::Value;
use std::path::Path;

/// The verify keys that count or flag something (every key but `passed` and `dfam`,
/// which a build decides with the spec's limits and its one-solid rule).
const COUNTS: [&str; 12] = [
    "watertight",
    "consistently_oriented",
    "outward",
    "self_intersections",
    "components",
    "boundary_edges",
    "nonmanifold_edges",
    "nonmanifold_vertices",
    "degenerate_triangles",
    "max_crease_deg",
    "solids",
    "cavities",
];

/// Build `spec_path` into `out` at `threads`: the exit status, the report and the STL.
fn build(spec_path: &Path, out: &Path, threads: &str) -> (i32, Value, Vec<u8>) {
    let o = fglc(&[
        "build",
        spec_path.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--threads",
        threads,
        "--quiet",
    ]);
    let code = o.status.code().expect("exit status");
    assert!(
        code == 0 || code == 1,
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let file = |ext: &str| {
        let mut found = std::fs::read_dir(out)
            .expect("out dir")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.to_string_lossy().ends_with(ext));
        let p = found.next().expect("the output");
        std::fs::read(p).expect("reads")
    };
    let report = serde_json::from_slice(&file(".report.json")).expect("json");
    (code, report, file(".stl"))
}

/// `fglc verify --json` on the written STL agrees with the build's report: the same
/// counts and flags, the same mesh (vertices, triangles, box exactly; volume and area to
/// rounding, the two sum them differently), and the build's verdict (a build passes when
/// the file does, it is one solid and every DFAM limit holds). The exit statuses agree.
fn assert_report_is_the_file(what: &str, code: i32, report: &Value, stl: &[u8]) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("written.stl");
    std::fs::write(&path, stl).expect("writes");
    let o = fglc(&["verify", path.to_str().expect("utf-8"), "--json"]);
    let file: Value = serde_json::from_slice(&o.stdout).expect("verify json");
    let (b, f) = (&report["verify"], &file["verify"]);
    for k in COUNTS {
        assert_eq!(
            b[k], f[k],
            "{what}: verify.{k}: build {} vs file {}",
            b[k], f[k]
        );
    }
    let (bm, fm) = (&report["mesh"], &file["mesh"]);
    for k in ["vertices", "triangles", "bbox_mm"] {
        assert_eq!(bm[k], fm[k], "{what}: mesh.{k}");
    }
    for k in ["volume_mm3", "area_mm2"] {
        let (x, y) = (bm[k].as_f64().expect("num"), fm[k].as_f64().expect("num"));
        assert!(
            (x - y).abs() <= 1e-9 * x.abs(),
            "{what}: mesh.{k} {x} vs {y}"
        );
    }
    let dfam_ok = b["dfam"]
        .as_array()
        .expect("dfam")
        .iter()
        .all(|d| d["passed"] == true);
    let file_passed = f["passed"] == true;
    assert_eq!(
        b["passed"] == true,
        file_passed && f["solids"] == 1 && dfam_ok,
        "{what}: build {b} vs file {f}"
    );
    assert_eq!(
        o.status.code(),
        Some(if file_passed { 0 } else { 1 }),
        "{what}"
    );
    let clamped = report["lattice"]["clamped_voxels"].as_u64().unwrap_or(0) > 0;
    let want = if b["passed"] == true && !clamped {
        0
    } else {
        1
    };
    assert_eq!(code, want, "{what}: build exit status");
}

/// Build `spec` (a file in a temp folder, with `files` from specs/ beside it) at one and
/// two threads: the same bytes, and the report is the file's.
fn check(what: &str, spec: &str, files: &[&str]) -> Value {
    let dir = tempfile::tempdir().expect("temp dir");
    for f in files {
        std::fs::copy(root().join("specs").join(f), dir.path().join(f)).expect("copies");
    }
    let path = dir.path().join("part.fgl");
    std::fs::write(&path, spec).expect("writes");
    let (one, two) = (dir.path().join("t1"), dir.path().join("t2"));
    let (code, report, stl) = build(&path, &one, "1");
    let (code2, report2, stl2) = build(&path, &two, "2");
    assert!(stl == stl2, "{what}: the STL differs at 1 and 2 threads");
    assert_eq!(code, code2, "{what}");
    assert_eq!(report["verify"], report2["verify"], "{what}");
    assert_eq!(report["mesh"], report2["mesh"], "{what}");
    assert_report_is_the_file(what, code, &report, &stl);
    report
}

#[test]
fn a_shipped_spec_reports_on_the_file_it_writes() {
    let spec = std::fs::read_to_string(root().join("specs/uniform_block.fgl")).expect("spec");
    let r = check("uniform_block", &spec, &[]);
    assert_eq!(r["verify"]["passed"], true);
}

/// A BCCZ strut grazes this plate's bore (its axis 0.036 mm outside it). At 87cc95e the
/// build reported "passed" while the f32 file it wrote had 3 crossing pairs; since then the
/// build verifies the f32 vertices it writes, and the band's Booleans, whose f32 result is
/// checked and cut again when flawed (`body::nudge`), leave a file that verifies. Either
/// way the report is the file's (`check`); here both pass.
#[test]
fn a_grazing_part_reports_on_the_file_it_writes() {
    let r = check("bccz 2.2 mm bore", &plate_spec_with("bccz", 2.2, ""), &[]);
    let v = &r["verify"];
    eprintln!("bccz 2.2 mm bore: {v}");
    assert_eq!(v["passed"], true, "{v}");
    assert_eq!(v["self_intersections"], 0, "{v}");
}
