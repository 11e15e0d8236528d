//! Parts in cells of several voxels (`lattice.cell_size = 2 voxel`, LANGUAGE.md): a cell
//! the body's or a void's surface crosses is built whole and cut exactly by that surface,
//! as a cell of one voxel is, and its volume fraction follows from the mean density of its
//! design voxels. Measured on the shipped bracket (BCC, graded by the optimizer, 1 mm
//! voxels in cells of 2) and on a plate with a round bore, a box pocket off the cell grid
//! and a solid pad, in a domain that is not a whole number of cells (every type): each
//! built through `fglc build`, verified by the build and again by `fglc verify` on the
//! written file, one component, no sampled output point outside the body, in the bore or
//! in the pocket, the pad material, and the volume fraction within 1 % of its target.
//! Refused only where it is undefined: `trim = none` (cells are built whole).

use crate::common::{assert_inside_body, build_part, fglc, rho, root, samples, SLACK};
use fglc::body::winding::{InsideTest, Side};
use fglc::mesh::Mesh;
use std::path::Path;

/// The plate: size (not whole cells of 2 mm on any axis), bore axis and radius, pocket and
/// pad boxes.
const SIZE: [f64; 3] = [15.0, 11.0, 3.0];
const BORE: (f64, f64) = (5.0, 6.0);
const POCKET: ([f64; 3], [f64; 3]) = ([9.5, 6.3, 1.3], [13.2, 9.7, 4.0]);
const PAD: ([f64; 3], [f64; 3]) = ([10.7, 1.7, 0.0], [14.7, 5.7, 3.0]);

/// The bore's radius for `cell`: 2.2 mm, but 2 mm for BCCZ, whose vertical strut at
/// (4, 8) the 2.2 mm bore grazes (its axis 0.036 mm outside the bore). That graze once left
/// slivers that rounding to f32 folded into 3 crossing pairs; it now verifies and is
/// `written::a_grazing_part_reports_on_the_file_it_writes`, so this test keeps its bore
/// off the strut.
fn bore_radius(cell: &str) -> f64 {
    if cell == "bccz" {
        2.0
    } else {
        2.2
    }
}

fn plate_spec(cell: &str, trim: &str) -> String {
    plate_spec_with(cell, bore_radius(cell), trim)
}

/// The plate of [`plate_spec`] with a bore of radius `rb` mm.
pub fn plate_spec_with(cell: &str, rb: f64, trim: &str) -> String {
    format!(
        r#"design plate_{cell} {{
  domain {{
    size  = [15 mm, 11 mm, 3 mm]
    voxel = 1 mm
    void bore {{
      cylinder = cylinder([5 mm, 6 mm, -1 mm], [5 mm, 6 mm, 4 mm], {rb} mm)
    }}
    void pocket {{
      box = box([9.5 mm, 6.3 mm, 1.3 mm], [13.2 mm, 9.7 mm, 4 mm])
    }}
    solid pad {{
      box = box([10.7 mm, 1.7 mm, 0 mm], [14.7 mm, 5.7 mm, 3 mm])
    }}
  }}
  material {{
    youngs_modulus = 2.5 GPa
    poisson_ratio  = 0.35
  }}
  support wall {{
    on  = face(x_min)
    fix = all
  }}
  load tip {{
    on    = face(x_max)
    force = [0 N, 0 N, -10 N]
  }}
  optimize {{
    volume_fraction = 40 %
    max_iterations  = 10
  }}
  lattice {{
    cell      = {cell}
    grading   = density(min = 15 %, max = 34 %)
    cell_size = 2 voxel{trim}
  }}
  output {{
    mesh   = "part.stl"
    report = "part.report.json"
  }}
}}
"#
    )
}

/// `fglc verify` on the file as written (f32 coordinates) passes.
fn assert_written_file_verifies(stl: &Path) {
    let out = fglc(&["verify", stl.to_str().expect("utf-8")]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "fglc verify on the written part: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

/// Verified as one solid of one component, with cut cells; the volume fraction within 1 %
/// (absolute, issue 14's bound) of its target.
fn assert_verified(what: &str, r: &serde_json::Value) {
    let v = &r["verify"];
    assert_eq!(v["passed"], true, "{what}: {v}");
    assert_eq!(v["self_intersections"], 0, "{what}");
    assert_eq!(v["solids"], 1, "{what}");
    assert_eq!(v["components"], 1, "{what}");
    assert!(
        r["lattice"]["cut_cells"].as_u64().expect("count") > 0,
        "{what}"
    );
    let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
    let target = r["lattice"]["target_volume_fraction"]
        .as_f64()
        .expect("number");
    eprintln!("{what}: volume fraction {achieved:.4} vs target {target:.4}");
    assert!(
        (achieved - target).abs() < 0.01,
        "{what}: volume fraction {achieved} vs target {target}"
    );
}

/// Nothing outside the plate (whose last cells reach past it), in the bore or in the
/// pocket; points inside the pad are material.
fn assert_plate(cell: &str, m: &Mesh) {
    let ((cx, cy), rb) = (BORE, bore_radius(cell));
    let (lo, hi) = POCKET;
    for p in samples(m) {
        assert!(
            rho(p, cx, cy) >= rb - SLACK,
            "{cell}: material in the bore at {p:?}"
        );
        let depth = (0..3)
            .map(|k| (p[k] - lo[k]).min(hi[k] - p[k]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            depth < SLACK,
            "{cell}: material {depth} mm deep in the pocket"
        );
        for k in 0..3 {
            assert!(
                p[k] >= -SLACK && p[k] <= SIZE[k] + SLACK,
                "{cell}: material outside the plate at {p:?}"
            );
        }
    }
    let out = InsideTest::new(m);
    let (lo, hi) = PAD;
    for p in crate::common::box_points(lo, hi) {
        assert_eq!(
            out.side(p),
            Side::Inside,
            "{cell}: pad point {p:?} is not material"
        );
    }
}

#[test]
fn plate_in_cells_of_two_voxels_is_cut_by_its_bore_and_pocket() {
    for cell in ["bcc", "bccz", "fcc", "fccz", "octet"] {
        let (r, m) = build_part(&plate_spec(cell, ""), &[]);
        assert_verified(cell, &r);
        assert_plate(cell, &m);
    }
}

/// The shipped bracket (its body mesh, a round bore, a solid boss, graded by the
/// optimizer) on 1 mm voxels in cells of 2: nothing outside the body or in the bore, the
/// boss material.
#[test]
fn bracket_in_cells_of_two_voxels_is_cut_by_its_body_and_bore() {
    let spec = std::fs::read_to_string(root().join("specs/bracket_bore.fgl"))
        .expect("bracket spec")
        .replace("voxel = 2 mm", "voxel = 1 mm")
        .replace(
            "grading = density(min = 20 %, max = 50 %)",
            "grading = density(min = 20 %, max = 50 %)\n    cell_size = 2 voxel",
        )
        .replace("\"bracket_bore.stl\"", "\"part.stl\"")
        .replace("\"bracket_bore.report.json\"", "\"part.report.json\"");
    assert!(spec.contains("cell_size = 2 voxel") && spec.contains("voxel = 1 mm"));
    let (r, m) = build_part(&spec, &["bracket_body.stl"]);
    assert_verified("bracket", &r);
    let bytes = std::fs::read(root().join("specs/bracket_body.stl")).expect("body");
    let body = fglc::mesh::weld::weld(&fglc::mesh::io::read_mesh(&bytes, "b.stl").expect("mesh"));
    let pts = samples(&m);
    assert_inside_body("bracket", &body, &pts);
    let (cx, cy, rb) = (20.0, 8.0, 3.3);
    for &p in &pts {
        assert!(
            rho(p, cx, cy) >= rb - SLACK,
            "material in the bore at {p:?}"
        );
    }
    crate::common::assert_boss_is_material(&m, (cx, cy), 200);
}

/// A BCC block with only a `box` void off the cell grid: with cells of one voxel the void
/// cut makes it flush; in cells of two the void cuts through cells, so the part's exact
/// cut builds it (it was refused, `fgl::lower::cell_partly_void`), nothing in the pocket.
#[test]
fn bcc_box_void_through_cells_is_cut_flush() {
    let spec = r#"design pocket {
  domain {
    size  = [10 mm, 8 mm, 4 mm]
    voxel = 1 mm
    void pocket {
      box = box([3 mm, 2.5 mm, 1 mm], [7 mm, 5.5 mm, 5 mm])
    }
  }
  material {
    youngs_modulus = 2.5 GPa
    poisson_ratio  = 0.35
  }
  lattice {
    cell      = bcc
    grading   = uniform(25 %)
    cell_size = 2 voxel
  }
  output {
    mesh   = "part.stl"
    report = "part.report.json"
  }
}
"#;
    let (r, m) = build_part(spec, &[]);
    assert_verified("bcc pocket", &r);
    let (lo, hi) = ([3.0, 2.5, 1.0], [7.0, 5.5, 5.0]);
    for p in samples(&m) {
        let depth = (0..3)
            .map(|k| (p[k] - lo[k]).min(hi[k] - p[k]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            depth < SLACK,
            "material {depth} mm deep in the pocket at {p:?}"
        );
    }
}

/// With `trim = none` a cell is built whole, so one partly in a void is refused (exit 2,
/// `fgl::lower::cell_partly_void`, pointing to `trim = boundary`); a cell of one voxel
/// is not.
#[test]
fn trim_none_refuses_a_partly_void_cell() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("part.fgl");
    std::fs::write(&path, plate_spec("octet", "\n    trim      = none")).expect("writes");
    let out = fglc(&["check", path.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("fgl::lower::cell_partly_void"), "{err}");
    assert!(err.contains("trim = boundary"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let one = plate_spec("octet", "\n    trim      = none").replace("cell_size = 2 voxel", "");
    std::fs::write(&path, one).expect("writes");
    let out = fglc(&["check", path.to_str().expect("utf-8")]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// With uniform grading a part in cells of two 1 mm voxels is the part in 2 mm voxels,
/// byte for byte: the cells are the same, cut the same way by the same surfaces.
#[test]
fn cells_of_two_voxels_cut_as_cells_of_one() {
    let spec = |voxel: &str, cells: &str| {
        format!(
            r#"design same {{
  domain {{
    size  = [10 mm, 8 mm, 4 mm]
    voxel = {voxel}
    void bore {{
      cylinder = cylinder([5 mm, 4 mm, -1 mm], [5 mm, 4 mm, 5 mm], 2.2 mm)
    }}
  }}
  material {{
    youngs_modulus = 2.5 GPa
    poisson_ratio  = 0.35
  }}
  lattice {{
    cell    = octet
    grading = uniform(25 %){cells}
  }}
  output {{
    mesh   = "part.stl"
    report = "part.report.json"
  }}
}}
"#
        )
    };
    let stl = |text: String| {
        let dir = crate::common::build_in_temp(&text, &[]);
        std::fs::read(dir.path().join("part.stl")).expect("written")
    };
    let two = stl(spec("1 mm", "\n    cell_size = 2 voxel"));
    let one = stl(spec("2 mm", ""));
    assert!(two.len() > 84 && two == one, "the two parts differ");
}

/// A skin, an origin and every other output in cells of two voxels: the octet plate with a
/// 0.4 mm skin (thinner than the 2 mm cell), moved to `origin`, builds to one solid with
/// its sealed lattice as a cavity, writes its preview, skeleton and density field, and
/// has no material outside the plate or in the bore (the mesh in the spec's frame).
#[test]
fn skinned_plate_in_cells_of_two_voxels_with_an_origin() {
    let o = [10.0, -5.0, 2.0];
    let spec = plate_spec("octet", "\n    skin      = 0.4 mm")
        .replace(
            "    voxel = 1 mm\n",
            "    voxel = 1 mm\n    origin = [10 mm, -5 mm, 2 mm]\n",
        )
        .replace(
            "cylinder([5 mm, 6 mm, -1 mm], [5 mm, 6 mm, 4 mm], 2.2 mm)",
            "cylinder([15 mm, 1 mm, 1 mm], [15 mm, 1 mm, 6 mm], 2.2 mm)",
        )
        .replace(
            "      box = box([9.5 mm, 6.3 mm, 1.3 mm], [13.2 mm, 9.7 mm, 4 mm])",
            "      box = box([19.5 mm, 1.3 mm, 3.3 mm], [23.2 mm, 4.7 mm, 6 mm])",
        )
        .replace(
            "box([10.7 mm, 1.7 mm, 0 mm], [14.7 mm, 5.7 mm, 3 mm])",
            "box([20.7 mm, -3.3 mm, 2 mm], [24.7 mm, 0.7 mm, 5 mm])",
        )
        .replace(
            "    report = \"part.report.json\"",
            "    report = \"part.report.json\"\n    preview = \"part.png\"\n    skeleton = \"beams.3mf\"\n    density = \"part.vti\"",
        );
    assert!(spec.contains("origin") && spec.contains("skeleton") && spec.contains("19.5 mm"));
    let dir = crate::common::build_in_temp(&spec, &[]);
    for f in ["part.png", "beams.3mf", "part.vti"] {
        assert!(dir.path().join(f).is_file(), "{f} written");
    }
    let stl = dir.path().join("part.stl");
    assert_written_file_verifies(&stl);
    let r = crate::common::report(dir.path(), "part.report.json");
    assert_eq!(r["verify"]["passed"], true, "{}", r["verify"]);
    assert_eq!(r["verify"]["solids"], 1);
    assert!(r["verify"]["cavities"].as_u64().expect("count") >= 1);
    crate::common::assert_fraction_on_target(&r, "skinned plate in 2-voxel cells");
    let bytes = std::fs::read(&stl).expect("written");
    let mut m = fglc::mesh::weld::weld(&fglc::mesh::io::read_mesh(&bytes, "p.stl").expect("mesh"));
    for p in &mut m.positions {
        for k in 0..3 {
            p[k] -= o[k];
        }
    }
    assert_plate("skinned octet", &m);
}
