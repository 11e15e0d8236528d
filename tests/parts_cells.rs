//! Parts with their own geometry for every cell type but BCC (issue 18 item 2: trimming,
//! voids, solids and skins as for BCC): a plate with a round bore (a `cylinder` void), a
//! solid pad (a `box` solid region) and a skin, and a body mesh (the puck) with octet
//! cells, each built through `fglc build` to a verified part, measured as `parts.rs`
//! measures the shipped BCC parts: no sampled output point in the bore or outside the
//! plate, points inside the pad and inside the skin wall are material, and the volume
//! fraction over the design space near its target.

use crate::common::{assert_inside_body, build_part, rho, root, samples, SLACK};
use fglc::body::winding::{InsideTest, Side};
use fglc::mesh::Mesh;

/// The plate: size, bore axis and radius, pad box, skin, the spec's chord tolerance.
const SIZE: [f64; 3] = [16.0, 12.0, 4.0];
const BORE: (f64, f64, f64) = (5.0, 6.0, 2.2);
const PAD: ([f64; 3], [f64; 3]) = ([10.7, 1.7, 0.0], [14.7, 5.7, 4.0]);
const SKIN: f64 = 0.4;
const TOL: f64 = 0.05;

fn plate_spec(cell: &str, skin: f64) -> String {
    format!(
        r#"design plate_{cell} {{
  domain {{
    size  = [16 mm, 12 mm, 4 mm]
    voxel = 2 mm
    void bore {{
      cylinder = cylinder([5 mm, 6 mm, -1 mm], [5 mm, 6 mm, 5 mm], 2.2 mm)
    }}
    solid pad {{
      box = box([10.7 mm, 1.7 mm, 0 mm], [14.7 mm, 5.7 mm, 4 mm])
    }}
  }}
  material {{
    youngs_modulus = 2.5 GPa
    poisson_ratio  = 0.35
  }}
  lattice {{
    cell    = {cell}
    grading = uniform(20 %)
    skin    = {skin} mm
  }}
  output {{
    mesh   = "part.stl"
    report = "part.report.json"
  }}
}}
"#
    )
}

/// Verified as one solid; the volume fraction within `below` under and 1 % over target.
fn assert_verified(what: &str, r: &serde_json::Value, below: f64) {
    let v = &r["verify"];
    assert_eq!(v["passed"], true, "{what}: {v}");
    assert_eq!(v["self_intersections"], 0, "{what}");
    assert_eq!(v["solids"], 1, "{what}");
    let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
    let target = r["lattice"]["target_volume_fraction"]
        .as_f64()
        .expect("number");
    eprintln!("{what}: volume fraction {achieved:.4} vs target {target:.4}");
    assert!(
        achieved - target < 0.01 && target - achieved < below,
        "{what}: volume fraction {achieved} vs target {target}"
    );
}

/// Nothing in the bore or outside the plate; the pad and the skin wall are material.
fn assert_plate(cell: &str, t: f64, m: &Mesh) {
    let (cx, cy, rb) = BORE;
    for p in samples(m) {
        assert!(
            rho(p, cx, cy) >= rb - SLACK,
            "{cell}: material in the bore at {p:?}"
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
    // The skin: points between each face and t − tol inside it, on the box faces (away
    // from the bore and the pad) and around the bore (meshed up to the tolerance outside
    // its exact circle, so sampled from there).
    for (p, d) in crate::common::skin_points(SIZE, (cx, cy, rb), t, TOL) {
        assert_eq!(
            out.side(p),
            Side::Inside,
            "{cell}: skin point {p:?} (depth {d}) is not material"
        );
    }
}

/// The plate of `cell`, verified and measured. `below`: how far under its target the
/// volume fraction may be.
fn plate(cell: &str, below: f64) {
    plate_with_skin(cell, SKIN, below);
}

fn plate_with_skin(cell: &str, skin: f64, below: f64) {
    let (r, m) = build_part(&plate_spec(cell, skin), &[]);
    assert_verified(cell, &r, below);
    assert!(r["lattice"]["cut_cells"].as_u64().expect("count") > 0);
    assert_plate(cell, skin, &m);
}

#[test]
fn bccz_plate_with_bore_pad_and_skin() {
    plate("bccz", 0.01);
}

#[test]
fn octet_plate_with_bore_pad_and_skin() {
    plate("octet", 0.01);
}

/// FCC and FCCZ put half of every face diagonal of a boundary face inside the plate, all
/// of it within the strut radius of the face: the skin absorbs it, and the cells meeting
/// the skin are built thicker to make up for it (`pipeline::absorbed`), so the volume
/// fraction is within 1 % of target as for the other types.
#[test]
fn fcc_plate_with_bore_pad_and_skin() {
    plate("fcc", 0.01);
}

#[test]
fn fccz_plate_with_bore_pad_and_skin() {
    plate("fccz", 0.01);
}

/// Issue 14's surface through a joint ring: with a 0.5 mm skin on 2 mm voxels, the skin's
/// inner wall z = 0.5 holds vertices of the rings the vertical struts' joints have there,
/// exactly; the union with the wall must still be a verified part.
#[test]
fn fccz_plate_whose_skin_wall_passes_through_joint_rings() {
    plate_with_skin("fccz", 0.5, 0.01);
}

/// The puck's curved body cut with octet cells: verified, nothing outside the body, the
/// cut reaching the round surface all around.
#[test]
fn octet_puck_is_cut_by_its_curved_surface() {
    let spec = std::fs::read_to_string(root().join("specs/puck.fgl"))
        .expect("puck spec")
        .replace("cell    = bcc", "cell    = octet")
        .replace("voxel = 2 mm", "voxel = 4 mm")
        .replace("\"puck.stl\"", "\"part.stl\"")
        .replace("\"puck.report.json\"", "\"part.report.json\"");
    assert!(spec.contains("octet") && spec.contains("4 mm"));
    let (r, m) = build_part(&spec, &["puck_body.stl"]);
    assert_verified("octet puck", &r, 0.01);
    let bytes = std::fs::read(root().join("specs/puck_body.stl")).expect("body");
    let body = fglc::mesh::weld::weld(&fglc::mesh::io::read_mesh(&bytes, "b.stl").expect("mesh"));
    let pts = samples(&m);
    assert_inside_body("octet puck", &body, &pts);
    crate::common::assert_reaches_the_puck_rim(&pts);
}

/// What `tests/ui` refused before the cut built every type (`fgl::lower::cell_with_part`,
/// there at 1 mm voxels): an octet plate with a round bore builds, verified, nothing in
/// the bore.
#[test]
fn octet_bore_builds_and_the_bore_is_empty() {
    let spec = r#"design octet_bore {
  domain {
    size  = [10 mm, 10 mm, 4 mm]
    voxel = 2 mm
    void bore {
      cylinder = cylinder([5 mm, 5 mm, 0 mm], [5 mm, 5 mm, 4 mm], 2 mm)
    }
  }
  material {
    youngs_modulus = 21 GPa
    poisson_ratio  = 0.3
  }
  lattice {
    cell    = octet
    grading = uniform(30 %)
  }
  output {
    mesh   = "part.stl"
    report = "part.report.json"
  }
}
"#;
    let (r, m) = build_part(spec, &[]);
    assert_verified("octet bore", &r, 0.01);
    for p in samples(&m) {
        assert!(
            rho(p, 5.0, 5.0) >= 2.0 - SLACK,
            "material in the bore at {p:?}"
        );
    }
}

/// A `box` void with a type other than BCC is cut exactly (LANGUAGE.md: `trim = boundary`
/// cuts flush with the void's surfaces): no sampled point lies in the pocket deeper than
/// rounding, and the volume fraction is within 1 % of target. The pocket's faces are off
/// the voxel grid, and its floor inside the plate.
#[test]
fn box_voids_of_every_type_are_cut_flush() {
    let (lo, hi) = ([4.5, 3.7, 1.3], [7.5, 8.3, 5.0]);
    for cell in ["bccz", "fcc", "fccz", "octet"] {
        let spec = format!(
            r#"design pocket_{cell} {{
  domain {{
    size  = [12 mm, 12 mm, 4 mm]
    voxel = 2 mm
    void pocket {{
      box = box([4.5 mm, 3.7 mm, 1.3 mm], [7.5 mm, 8.3 mm, 5 mm])
    }}
  }}
  material {{
    youngs_modulus = 2.5 GPa
    poisson_ratio  = 0.35
  }}
  lattice {{
    cell    = {cell}
    grading = uniform(20 %)
  }}
  output {{
    mesh   = "part.stl"
    report = "part.report.json"
  }}
}}
"#
        );
        let (r, m) = build_part(&spec, &[]);
        assert_verified(cell, &r, 0.01);
        assert!(r["lattice"]["cut_cells"].as_u64().expect("count") > 0);
        let mut deepest = 0.0f64;
        for p in samples(&m) {
            let depth = (0..3)
                .map(|k| (p[k] - lo[k]).min(hi[k] - p[k]))
                .fold(f64::INFINITY, f64::min);
            deepest = deepest.max(depth);
        }
        eprintln!("{cell}: deepest point in the pocket {deepest:.2e} mm");
        assert!(
            deepest < SLACK,
            "{cell}: material {deepest} mm deep in the pocket"
        );
    }
}

/// Issue 14's surface through a joint ring, at the cut itself: the fccz plate with a
/// 0.5 mm skin built through `body::cut` on the grading as it is (every cell at 20 %, no
/// make-up for the skin, so the diameters are those the defect showed on), whose first
/// attempt at the band's Booleans leaves triangles across the wall's holes: the cut redoes
/// it on the band moved off the surfaces (`body::nudge`), and the part as written (f32)
/// verifies.
#[test]
fn a_band_through_joint_rings_is_cut_again_off_the_surfaces() {
    use fglc::body::{cut, scene, shapes::Shape};
    use fglc::cell::{map::VolumeFractionMap, CellType};
    use fglc::ir::{Grading, Grid, Trim};
    use fglc::lattice::{assemble, assemble::LatticeParams, grade};
    let (lo, hi) = PAD;
    let (cx, cy, rb) = BORE;
    let part = scene::Part {
        body: Shape::Box {
            lo: [0.0; 3],
            hi: SIZE,
        },
        voids: vec![Shape::Cylinder {
            a: [cx, cy, -1.0],
            b: [cx, cy, 5.0],
            r: rb,
        }],
        solids: vec![Shape::Box { lo, hi }],
        skin: Some(0.5),
    };
    let grid = Grid {
        nx: 8,
        ny: 6,
        nz: 2,
        voxel: 2.0,
    };
    let map = VolumeFractionMap::for_cell(CellType::Fccz, 2.0, 8, TOL).expect("map");
    let geometry = scene::geometry(&part, TOL).expect("scene");
    let kinds = cut::lattice_voxels(&grid, &geometry.scene);
    let gr = grade::grade(
        &grid,
        &kinds,
        &Grading::Uniform(0.2),
        None,
        (0.0, 1.0),
        &|f| map.diameter(f).ok(),
    )
    .expect("grades");
    let mut params = LatticeParams {
        cell: CellType::Fccz,
        sides: 8,
        tolerance: TOL,
        trim: Trim::None,
        trim_box: None,
        joint_offset: 0.0,
    };
    params.joint_offset = assemble::joint_offset_of(&grid, &gr, &params).expect("fits");
    let bl = cut::body_lattice(&grid, &gr, &params, &geometry.scene).expect("cuts");
    let written = cut::round_f32(&bl.mesh);
    let v = fglc::verify::verify(&written, None).verify;
    eprintln!(
        "band attempt {}, flaws {}; verify {v:?}",
        bl.band_attempt, bl.band_flaws
    );
    // The first attempt failed on 8473086 (812 self-intersecting pairs); since the band's
    // Booleans see only the pieces a surface meets (`body::piece`) it may cut cleanly at
    // once. Whichever attempt wins, what is written verifies (the retry itself is
    // `body::nudge`'s unit test `a_flawed_result_is_redone_on_the_shifted_band`).
    assert_eq!(bl.band_flaws, 0);
    assert!(v.passed, "{v:?}");
    assert_eq!(v.self_intersections, 0);
    assert_eq!(v.degenerate_triangles, 0);
}
