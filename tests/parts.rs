//! The shipped parts with their own geometry (issue 14's Done-when, measured on the
//! shipped builds): their body files are what `body::parts` makes, byte for byte; each
//! spec builds through `fglc build` to a verified part; no material lies outside the body
//! or inside a void (sampled output points, exact inside test); the bore is round to the
//! tolerance all around; points inside the solid boss, and inside the skin, are inside the
//! output; bad bodies are refused with exit status 2.

use crate::common::{assert_inside_body, fglc, rho, root, samples, SLACK};
use fglc::body::parts;
use fglc::body::winding::{InsideTest, Side};
use fglc::mesh::Mesh;

/// The chord tolerance the shipped body files are meshed at, mm.
const BODY_TOL: f64 = 0.01;

#[test]
fn shipped_body_files_are_generated_by_the_project() {
    for (file, part) in [
        ("specs/bracket_body.stl", parts::bracket().expect("bracket")),
        ("specs/puck_body.stl", parts::pad()),
        ("specs/skinned_plate_body.stl", parts::skinned_plate()),
    ] {
        let bytes = parts::body_stl(&part, BODY_TOL);
        let path = root().join(file);
        if std::env::var_os("FGLC_WRITE_BODIES").is_some() {
            std::fs::write(&path, &bytes).expect("writes");
        }
        let shipped = std::fs::read(&path).expect("shipped body file");
        assert!(
            shipped == bytes,
            "{file} is not what body::parts makes; regenerate with FGLC_WRITE_BODIES=1"
        );
    }
}

/// Build a shipped spec into a temporary folder: its report and its mesh as written.
fn build(spec: &str) -> (serde_json::Value, Mesh) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = root().join("specs").join(format!("{spec}.fgl"));
    let out = fglc(&[
        "build",
        path.to_str().expect("utf-8"),
        "-o",
        dir.path().to_str().expect("utf-8"),
        "--quiet",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{spec}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read = |name: &str| std::fs::read(dir.path().join(name)).expect("output");
    let report: serde_json::Value =
        serde_json::from_slice(&read(&format!("{spec}.report.json"))).expect("json");
    let mesh = fglc::mesh::io::read_mesh(&read(&format!("{spec}.stl")), "out.stl").expect("mesh");
    (report, fglc::mesh::weld::weld(&mesh))
}

fn assert_verified(spec: &str, r: &serde_json::Value) {
    let v = &r["verify"];
    assert_eq!(v["passed"], true, "{spec}: {v}");
    assert_eq!(v["solids"], 1, "{spec}");
    let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
    let target = r["lattice"]["target_volume_fraction"]
        .as_f64()
        .expect("number");
    eprintln!(
        "{spec}: volume fraction {achieved:.4} vs target {target:.4}, cut cells {}",
        r["lattice"]["cut_cells"]
    );
    assert!(
        (achieved - target).abs() < 0.01,
        "{spec}: {achieved} vs {target}"
    );
}

fn read_body(file: &str) -> Mesh {
    let bytes = std::fs::read(root().join("specs").join(file)).expect("body");
    fglc::mesh::weld::weld(&fglc::mesh::io::read_mesh(&bytes, file).expect("mesh"))
}

#[test]
fn bracket_bore_is_round_the_boss_solid_and_nothing_outside() {
    let (r, m) = build("bracket_bore");
    assert_verified("bracket_bore", &r);
    assert_eq!(r["body"]["verify"]["passed"], true);
    let pts = samples(&m);
    assert_inside_body("bracket_bore", &read_body("bracket_body.stl"), &pts);
    // No material in the bore (r = 3.3 at (20, 8)), and the bore wall within the
    // tolerance of it all around: in each of 36 sectors, some vertex lies within the
    // tolerance of the exact circle.
    let (cx, cy, rb) = (20.0, 8.0, 3.3);
    let tol = 0.05;
    let mut closest = [f64::INFINITY; 36];
    for &p in &pts {
        let d = rho(p, cx, cy);
        assert!(
            d >= rb - SLACK,
            "material inside the bore at {p:?} (radius {d})"
        );
        let sector = (((p[1] - cy).atan2(p[0] - cx) + std::f64::consts::PI)
            / (2.0 * std::f64::consts::PI)
            * 36.0) as usize;
        closest[sector.min(35)] = closest[sector.min(35)].min(d);
    }
    for (s, d) in closest.iter().enumerate() {
        assert!(
            *d <= rb + tol,
            "sector {s}: the bore wall is {d} from the axis, not {rb}"
        );
    }
    // Points inside the solid boss (outside the bore) are inside the part.
    crate::common::assert_boss_is_material(&m, (cx, cy), 400);
}

/// A part's skeleton (`output.skeleton`, and the struts the DFAM checks read) has only the
/// struts the part has: every beam node of the bracket's beam-lattice file lies in the
/// body, outside the bore, and not inside the solid boss (a cut end may lie on its
/// surface); the overhang check's strut places are inside the body too.
#[test]
fn bracket_skeleton_has_only_the_parts_struts() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(
        root().join("specs/bracket_body.stl"),
        dir.path().join("bracket_body.stl"),
    )
    .expect("body copied");
    let text = std::fs::read_to_string(root().join("specs/bracket_bore.fgl"))
        .expect("spec")
        .replace(
            "    report = \"bracket_bore.report.json\"",
            "    report = \"bracket_bore.report.json\"\n    skeleton = \"beams.3mf\"",
        )
        .replace(
            "  output {",
            "  dfam {\n    self_supporting_angle = 45 deg\n  }\n  output {",
        );
    assert!(text.contains("beams.3mf") && text.contains("self_supporting_angle"));
    let spec = dir.path().join("bracket_bore.fgl");
    std::fs::write(&spec, text).expect("spec written");
    let out = fglc(&["build", spec.to_str().expect("utf-8"), "--quiet"]);
    assert!(
        matches!(out.status.code(), Some(0) | Some(1)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let body = read_body("bracket_body.stl");
    let nodes = crate::common::model_vertices(&dir.path().join("beams.3mf"));
    assert!(nodes.len() > 100, "{} beam nodes", nodes.len());
    assert_inside_body("bracket skeleton", &body, &nodes);
    let (cx, cy) = (20.0, 8.0);
    let eps = 1e-3;
    for &p in &nodes {
        let d = rho(p, cx, cy);
        assert!(d >= 3.3 - eps, "beam node {p:?} in the bore");
        let in_boss = d < 6.0 - eps && p[2] > eps && p[2] < 4.0 - eps;
        assert!(!in_boss, "beam node {p:?} inside the solid boss");
    }
    let r: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.path().join("bracket_bore.report.json")).expect("report"),
    )
    .expect("json");
    let overhang = r["verify"]["dfam"]
        .as_array()
        .expect("dfam")
        .iter()
        .find(|d| d["limit"] == "self_supporting_angle")
        .expect("the overhang check ran");
    let struts: Vec<[f64; 3]> = overhang["places"]
        .as_array()
        .expect("places")
        .iter()
        .filter(|p| p["what"] == "strut")
        .map(|p| std::array::from_fn(|k| p["at"][k].as_f64().expect("at")))
        .collect();
    assert!(!struts.is_empty(), "{overhang}");
    assert_inside_body("bracket overhang places", &body, &struts);
}

#[test]
fn puck_is_cut_by_its_curved_surface() {
    let (r, m) = build("puck");
    assert_verified("puck", &r);
    let pts = samples(&m);
    assert_inside_body("puck", &read_body("puck_body.stl"), &pts);
    // The cut follows the round surface: material reaches within a cell of it all around.
    crate::common::assert_reaches_the_puck_rim(&pts);
}

#[test]
fn skinned_plate_has_a_wall_at_least_the_skin_thick() {
    // The body is a mesh: the skin's inner surface is `body::offset`'s, not an analytic one.
    let (r, m) = build("skinned_plate");
    assert_verified("skinned_plate", &r);
    assert_eq!(r["body"]["verify"]["passed"], true);
    let (size, t, tol) = ([20.0, 12.0, 6.0], 0.5, 0.05);
    let (cx, cy, rb) = (10.0, 6.0, 2.5);
    let pts = samples(&m);
    assert_inside_body("skinned_plate", &read_body("skinned_plate_body.stl"), &pts);
    for &p in &pts {
        assert!(
            rho(p, cx, cy) >= rb - SLACK,
            "material in the hole at {p:?}"
        );
        for k in 0..3 {
            assert!(
                p[k] >= -SLACK && p[k] <= size[k] + SLACK,
                "material outside at {p:?}"
            );
        }
    }
    // Points between the surface and t − tol inside it are material: on the box faces and
    // around the bore.
    let out = InsideTest::new(&m);
    for (p, d) in crate::common::skin_points(size, (cx, cy, rb), t, tol) {
        assert_eq!(
            out.side(p),
            Side::Inside,
            "skin point {p:?} (depth {d}) is not material"
        );
    }
    assert!(r["verify"]["cavities"].as_u64().expect("count") >= 1);
}

#[test]
fn bad_bodies_exit_2_naming_the_file() {
    for (spec, file) in [
        ("body_open", "body_open.stl"),
        ("body_inverted", "body_inverted.stl"),
        ("body_self_intersecting", "body_self_intersecting.stl"),
        ("body_empty", "body_empty.stl"),
        ("body_not_a_mesh", "body_not_a_mesh.stl"),
        ("body_missing", "body_missing.stl"),
    ] {
        let path = root().join("tests/ui").join(format!("{spec}.fgl"));
        let out = fglc(&["check", path.to_str().expect("utf-8")]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{spec}: {err}");
        assert!(
            err.contains(file),
            "{spec}: the error does not name {file}: {err}"
        );
        assert!(!err.contains("panicked"), "{spec}: {err}");
    }
}

/// The bracket on 4 mm voxels: the Booleans left a flat tetrahedral pocket (about 3e-14
/// mm³) on the bore's wall inside the boss, pinned to the part at the bore's corner vertex
/// on the plate's top face (two components, a non-manifold vertex). `body::islands` fills
/// it: the part verifies as one solid of one component, the written file too.
#[test]
fn bracket_on_four_mm_voxels_is_one_verified_solid() {
    let spec = std::fs::read_to_string(root().join("specs/bracket_bore.fgl"))
        .expect("bracket spec")
        .replace("voxel = 2 mm", "voxel = 4 mm")
        .replace("\"bracket_bore.stl\"", "\"part.stl\"")
        .replace("\"bracket_bore.report.json\"", "\"part.report.json\"");
    assert!(spec.contains("voxel = 4 mm") && spec.contains("\"part.stl\""));
    let (r, m) = crate::common::build_part(&spec, &["bracket_body.stl"]);
    let v = &r["verify"];
    assert_eq!(v["passed"], true, "{v}");
    assert_eq!(v["components"], 1, "{v}");
    assert_eq!(v["solids"], 1, "{v}");
    assert_eq!(v["cavities"], 0, "{v}");
    assert_eq!(v["nonmanifold_vertices"], 0, "{v}");
    let pts = samples(&m);
    assert_inside_body("bracket at 4 mm", &read_body("bracket_body.stl"), &pts);
    for &p in &pts {
        assert!(
            rho(p, 20.0, 8.0) >= 3.3 - SLACK,
            "material in the bore at {p:?}"
        );
    }
}
