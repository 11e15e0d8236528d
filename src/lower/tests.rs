//! Unit tests of lowering through small inline specs: defaults, conversions, regions,
//! selections, and the DFAM hook with a closed-form cell map.

use super::*;
use std::path::PathBuf;

/// The cantilever of LANGUAGE.md §1 with `extra` spliced into the design block.
fn spec(domain_extra: &str, extra: &str) -> String {
    format!(
        "design t {{
  domain {{ size = [20 mm, 10 mm, 1 mm]  voxel = 1 mm {domain_extra} }}
  material {{ youngs_modulus = 21 GPa  poisson_ratio = 0.3 }}
  support root {{ on = face(x_min)  fix = all }}
  load tip {{ on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }}
  optimize {{ volume_fraction = 30 % }}
  lattice {{ cell = bcc  grading = density(min = 20 %, max = 62 %) }}
  {extra}
}}"
    )
}

fn ok(text: &str) -> (Design, DesignSpans) {
    match compile_with_spans(&SourceFile::new("t.fgl", text)) {
        Ok(x) => x,
        Err(d) => panic!(
            "expected success:\n{}",
            crate::diag::render(&d, Some(&SourceFile::new("t.fgl", text)), false)
        ),
    }
}

fn codes(text: &str) -> Vec<&'static str> {
    match compile(&SourceFile::new("t.fgl", text)) {
        Ok(_) => Vec::new(),
        Err(d) => d.iter().map(|d| d.code).collect(),
    }
}

#[test]
fn defaults_are_filled_in() {
    let (d, _) = ok(&spec("", ""));
    let o = d.optimize.expect("optimize");
    assert_eq!(o.penalty, 3.0);
    assert_eq!(o.filter_radius, 1.5);
    assert_eq!(o.max_iterations, 200);
    assert_eq!(o.tolerance, 0.01);
    assert_eq!(o.move_limit, 0.2);
    assert_eq!(d.lattice.sides, 8);
    // The printing default: min(0.05 mm, 5 % of the 1 mm voxel).
    assert_eq!(d.lattice.tolerance, 0.05);
    assert_eq!(d.lattice.trim, Trim::Boundary);
    assert_eq!(d.dfam, Dfam::default());
    assert_eq!(d.analyze, None);
    assert_eq!(d.output.mesh, PathBuf::from("t.stl"));
    assert_eq!(d.output.report, PathBuf::from("t.report.json"));
}

#[test]
fn units_convert_to_internal_units() {
    let text = spec(
        "",
        "dfam { min_strut_diameter = 150 um  max_strut_diameter = 0.05 cm  self_supporting_angle = 45 deg  build_volume = [0.2 m, 20 cm, 200 mm] }
         analyze { resolution = 0.25 voxel  compare = [uniform, optimized_uniform] }",
    )
    .replace("21 GPa", "21000000000 Pa")
    .replace("-10 N", "-0.01 kN");
    let (d, spans) = ok(&text);
    assert_eq!(d.material.youngs_modulus, 21000.0);
    assert_eq!(d.loads[0].force, [0.0, -10.0, 0.0]);
    assert_eq!(d.dfam.min_strut_diameter, Some(0.15));
    assert_eq!(d.dfam.max_strut_diameter, Some(0.5));
    assert_eq!(
        d.dfam.self_supporting_angle,
        Some(std::f64::consts::FRAC_PI_4)
    );
    assert_eq!(d.dfam.build_volume, Some([200.0, 200.0, 200.0]));
    let a = d.analyze.expect("analyze");
    assert_eq!(a.resolution, 0.25);
    assert_eq!(a.compare, vec![Compare::Uniform, Compare::OptimizedUniform]);
    assert!(spans.dfam.contains_key("min_strut_diameter"));
}

#[test]
fn whole_voxels_tolerates_binary_rounding() {
    // 0.3 / 0.1 is 2.9999999999999996 in binary; the relative tolerance accepts it.
    let text = spec("", "").replace(
        "size = [20 mm, 10 mm, 1 mm]  voxel = 1 mm",
        "size = [2 mm, 1 mm, 0.3 mm]  voxel = 0.1 mm",
    );
    let (d, _) = ok(&text);
    assert_eq!((d.grid.nx, d.grid.ny, d.grid.nz), (20, 10, 3));
}

#[test]
fn polygon_hole_and_solid_regions() {
    let (d, _) = ok(&spec(
        "solid rim { box = box([4 mm, 0 mm, 0 mm], [12 mm, 10 mm, 1 mm]) }
         void hole { polygon = [[5 mm, 3 mm], [11 mm, 3 mm], [11 mm, 7 mm], [5 mm, 7 mm], [5 mm, 3 mm]] }",
        "",
    ));
    let count = |k| d.voxels.iter().filter(|v| **v == k).count();
    // The hole holds the voxel centres x in {5.5 .. 10.5}, y in {3.5 .. 6.5}: 6 × 4.
    assert_eq!(count(VoxelKind::Void), 24);
    // The rim: x in {4.5 .. 11.5} (8 columns) × 10 rows, minus the hole.
    assert_eq!(count(VoxelKind::Solid), 80 - 24);
    assert_eq!(count(VoxelKind::Design), 200 - 80);
    let g = d.grid;
    assert_eq!(d.voxels[g.voxel_index(5, 3, 0)], VoxelKind::Void);
    assert_eq!(d.voxels[g.voxel_index(4, 3, 0)], VoxelKind::Solid);
}

#[test]
fn polygon_z_range_limits_the_extrusion() {
    let text = spec(
        "void slot { polygon = [[2 mm, 2 mm], [6 mm, 2 mm], [6 mm, 6 mm]]  z = [0 mm, 1 mm] }",
        "",
    )
    .replace("size = [20 mm, 10 mm, 1 mm]", "size = [20 mm, 10 mm, 4 mm]");
    let (d, _) = ok(&text);
    let g = d.grid;
    let void: Vec<usize> = (0..g.num_voxels())
        .filter(|&v| d.voxels[v] == VoxelKind::Void)
        .collect();
    assert!(!void.is_empty());
    assert!(void.iter().all(|&v| g.voxel_ijk(v).2 == 0));
}

#[test]
fn selections_resolve_to_nodes() {
    let text = spec("", "").replace(
        "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }",
        "load a { on = point([20 mm, 0 mm, 0.4 mm])  force = [1 N, 0 N, 0 N] }
         load b { on = box([10 mm, 0 mm, 0 mm], [11 mm, 10 mm, 1 mm])  force = [0 N, 0 N, 4 N] }
         load c { on = face(z_max)  force = [0 N, 0 N, -1 N] }",
    );
    let (d, _) = ok(&text);
    let g = d.grid;
    assert_eq!(d.loads[0].nodes, vec![g.node_index(20, 0, 0)]);
    // Two node columns (x = 10, 11) × 11 rows × 2 layers.
    assert_eq!(d.loads[1].nodes.len(), 2 * 11 * 2);
    assert!(d.loads[1].equal_shares(), "a box shares equally");
    assert!(d.loads[1]
        .node_forces()
        .all(|(_, f)| f == [0.0, 0.0, 4.0 / 44.0]));
    assert_eq!(d.loads[2].nodes.len(), 21 * 11);
    for l in &d.loads {
        assert!(l.nodes.windows(2).all(|w| w[0] < w[1]), "ascending, unique");
    }
}

/// The force on each node of load `l`, by node `(i, j, k)`.
fn shares(d: &Design, l: usize) -> BTreeMap<(usize, usize, usize), [f64; 3]> {
    d.loads[l]
        .node_forces()
        .map(|(n, f)| (d.grid.node_ijk(n), f))
        .collect()
}

/// A uniform traction on a 2 × 2 voxel face: the 9 nodes get their tributary areas, a
/// quarter voxel face per voxel around them — corners 1/16 of the total, rim midpoints
/// 2/16, the centre 4/16.
#[test]
fn face_loads_share_by_tributary_area() {
    let text = spec("", "")
        .replace("size = [20 mm, 10 mm, 1 mm]", "size = [2 mm, 2 mm, 1 mm]")
        .replace(
            "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }",
            "load top { on = face(z_max)  force = [0 N, 3.2 N, -16 N] }",
        );
    let (d, _) = ok(&text);
    let got = shares(&d, 0);
    assert_eq!(got.len(), 9);
    for ((i, j, k), f) in got {
        assert_eq!(k, 1);
        let rim = |c: usize| c == 1;
        let share = match (rim(i), rim(j)) {
            (false, false) => 1.0 / 16.0,
            (true, true) => 4.0 / 16.0,
            _ => 2.0 / 16.0,
        };
        assert_eq!(f, [0.0, 3.2 * share, -16.0 * share], "node ({i}, {j}, {k})");
    }
    let sum: f64 = d.loads[0].node_forces().map(|(_, f)| f[2]).sum();
    assert_eq!(sum, -16.0);
}

/// A line load on an edge of 5 segments: the ends get half a segment (1/10 of the total),
/// the 4 inner nodes a whole one (1/5).
#[test]
fn edge_loads_share_by_tributary_length() {
    let text = spec("", "").replace("size = [20 mm, 10 mm, 1 mm]", "size = [4 mm, 2 mm, 5 mm]");
    let (d, _) = ok(&text);
    let got = shares(&d, 0);
    let want: BTreeMap<_, _> = (0..=5)
        .map(|k| {
            let y = if k == 0 || k == 5 { -1.0 } else { -2.0 };
            ((4, 0, k), [0.0, y, 0.0])
        })
        .collect();
    assert_eq!(got, want);
}

/// Beside a void only the faces of material voxels carry traction: face x_max of the
/// cantilever with voxels (19, 5..10) void keeps 5 voxel faces; the node at j = 5 is a
/// corner of the loaded patch (1/20), the ones below it inner rim nodes (2/20).
#[test]
fn face_load_shares_skip_void_voxel_faces() {
    let text = spec(
        "void corner { box = box([19 mm, 5 mm, 0 mm], [20 mm, 10 mm, 1 mm]) }",
        "",
    )
    .replace(
        "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }",
        "load side { on = face(x_max)  force = [20 N, 0 N, 0 N] }",
    );
    let (d, _) = ok(&text);
    let got = shares(&d, 0);
    assert_eq!(got.len(), 12);
    for ((i, j, k), f) in got {
        let want = if j == 0 || j == 5 { 1.0 } else { 2.0 };
        assert_eq!(f, [want, 0.0, 0.0], "node ({i}, {j}, {k})");
    }
}

/// Cases sorted by name; a named case without a block has weight 1; loads without `case`
/// are in `default`; each load points at its case.
#[test]
fn load_cases_resolve() {
    let text = spec("", "case cornering { weight = 2.5 }").replace(
        "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }",
        "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }
         load side { on = face(x_max)  force = [0 N, 0 N, 1 N]  case = cornering }
         load brake { on = face(x_max)  force = [1 N, 0 N, 0 N]  case = braking }
         load bump { on = face(y_max)  force = [0 N, 1 N, 0 N]  case = braking }",
    );
    let (d, _) = ok(&text);
    let cases: Vec<(&str, f64)> = d
        .cases
        .iter()
        .map(|c| (c.name.as_str(), c.weight))
        .collect();
    assert_eq!(
        cases,
        [("braking", 1.0), ("cornering", 2.5), ("default", 1.0)]
    );
    let of: Vec<usize> = d.loads.iter().map(|l| l.case).collect();
    assert_eq!(of, [2, 1, 0, 0]);
    let (one, _) = ok(&spec("", ""));
    assert!(Case::only_the_default(&one.cases));
    assert_eq!(
        codes(&spec("", "case spare { }")),
        ["fgl::lower::unused_case"]
    );
}

#[test]
fn nodes_touching_only_void_are_dropped() {
    // Void the top-right corner voxels; the face x_max keeps the nodes that still touch
    // material.
    let (d, _) = ok(&spec(
        "void corner { box = box([19 mm, 5 mm, 0 mm], [20 mm, 10 mm, 1 mm]) }",
        "",
    )
    .replace(
        "support root { on = face(x_min)",
        "support root { on = face(x_max)",
    ));
    let g = d.grid;
    // Face x_max has 11 × 2 nodes; voxels (19, 5..10) are void, so nodes with j = 6..=10
    // touch only void voxels: 5 × 2 dropped.
    assert_eq!(d.supports[0].nodes.len(), 22 - 10);
    assert!(d.supports[0].nodes.contains(&g.node_index(20, 5, 0)));
    assert!(!d.supports[0].nodes.contains(&g.node_index(20, 6, 0)));
}

#[test]
fn uniform_grading_needs_no_optimizer() {
    let text = "design u {
  domain { size = [4 mm, 4 mm, 4 mm], voxel = 1 mm, }
  material { youngs_modulus = 2.1e4 MPa, poisson_ratio = 0.3 }
  lattice { cell = bcc, grading = uniform(0.3), }
}";
    let (d, _) = ok(text);
    assert_eq!(d.lattice.grading, Grading::Uniform(0.3));
    assert!(d.supports.is_empty() && d.optimize.is_none());
}

#[test]
fn cross_key_rules() {
    let no_opt = spec("", "").replace("optimize { volume_fraction = 30 % }", "");
    assert_eq!(codes(&no_opt), vec!["fgl::lower::grading_needs_optimize"]);
    let no_support = spec("", "").replace("support root { on = face(x_min)  fix = all }", "");
    assert_eq!(codes(&no_support), vec!["fgl::lower::missing_support"]);
    let analyze_no_load = spec("", "analyze { }").replace(
        "load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }",
        "",
    );
    assert_eq!(
        codes(&analyze_no_load),
        vec!["fgl::lower::missing_load", "fgl::lower::missing_load"]
    );
}

#[test]
fn build_volume_allows_rotation_about_the_build_direction() {
    // 20 × 10 × 1 fits a 12 × 25 × 2 printer when turned by 90° about z.
    let (d, _) = ok(&spec("", "dfam { build_volume = [12 mm, 25 mm, 2 mm] }"));
    assert!(d.dfam.build_volume.is_some());
    // Built along +x, the part is 20 mm tall.
    assert_eq!(
        codes(&spec(
            "",
            "dfam { build_volume = [12 mm, 25 mm, 2 mm]  build_direction = +x }"
        )),
        vec!["fgl::dfam::build_volume"]
    );
}

/// BCC closed form used only to exercise the hook: eight struts of length √3/2·L each
/// (centre to corner), so ρ ≈ 8 · π/4 · D² · (√3/2 · L) / L³ = √3·π·(D/L)², and
/// D = L · √(ρ / (√3 π)).
fn bcc_diameter(l: f64) -> impl Fn(f64) -> f64 {
    move |rho: f64| l * (rho / (3f64.sqrt() * std::f64::consts::PI)).sqrt()
}

#[test]
fn dfam_hook_flags_a_grading_below_the_thinnest_strut() {
    // ρ = 0.2 at L = 1 mm → D ≈ 0.192 mm; with a 0.25 mm minimum the grading's min fails.
    let text = spec(
        "",
        "dfam { min_strut_diameter = 0.25 mm  max_strut_diameter = 1 mm }",
    );
    let (d, spans) = ok(&text);
    let map = bcc_diameter(d.grid.voxel);
    let diags = check_dfam_against_map(&d, &spans, &map);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(diags[0].code, "fgl::dfam::min_strut");
    // Labels on both places: the grading's min value and the dfam limit.
    let src = &text;
    let labelled: Vec<&str> = diags[0]
        .labels
        .iter()
        .map(|l| &src[l.span.start..l.span.end])
        .collect();
    assert_eq!(labelled, vec!["20 %", "0.25 mm"]);
    // ρ = 0.62 → D ≈ 0.338 mm < 1 mm: the maximum passes.
    let fine = spec("", "dfam { min_strut_diameter = 0.15 mm }");
    let (d, spans) = ok(&fine);
    assert!(check_dfam_against_map(&d, &spans, &map).is_empty());
}

#[test]
fn dfam_hook_flags_a_grading_above_the_thickest_strut() {
    let text = spec("", "dfam { max_strut_diameter = 0.3 mm }");
    let (d, spans) = ok(&text);
    let diags = check_dfam_against_map(&d, &spans, &bcc_diameter(1.0));
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0].code, "fgl::dfam::max_strut");
    let labelled: Vec<&str> = diags[0]
        .labels
        .iter()
        .map(|l| &text[l.span.start..l.span.end])
        .collect();
    assert_eq!(labelled, vec!["62 %", "0.3 mm"]);
    // A map that returns NaN (a broken map) is reported, not silently passed.
    let nan = |_: f64| f64::NAN;
    assert_eq!(check_dfam_against_map(&d, &spans, &nan).len(), 1);
}

#[test]
fn all_errors_of_a_file_in_one_run() {
    let text = spec("", "")
        .replace("youngs_modulus = 21 GPa", "youngs_modulus = 21")
        .replace("poisson_ratio = 0.3", "poisson_ratio = 0.7")
        .replace("face(x_min)", "face(x_mid)")
        .replace("cell = bcc", "cell = kelvin");
    assert_eq!(
        codes(&text),
        vec![
            "fgl::lower::missing_unit",
            "fgl::lower::out_of_range",
            "fgl::lower::unknown_value",
            "fgl::lower::unknown_cell"
        ]
    );
}

/// Cells of two voxels that a `box` void cuts through: a part (the exact cut builds them)
/// under `trim = boundary`, even with BCC, whose flush void cut works on whole cells; with
/// `trim = none` refused, and a `polygon` void (no exact surface) refused either way.
#[test]
fn partly_void_cells_need_the_parts_cut() {
    let with = |region: &str, lattice: &str| {
        spec(region, "")
            .replace(
                "grading = density(min = 20 %, max = 62 %)",
                &format!(
                    "grading = density(min = 20 %, max = 62 %)  cell_size = 2 voxel {lattice}"
                ),
            )
            .replace("size = [20 mm, 10 mm, 1 mm]", "size = [20 mm, 10 mm, 4 mm]")
    };
    let boxed = "void v { box = box([5 mm, 3 mm, 0 mm], [9 mm, 7 mm, 4 mm]) }";
    let (d, _) = ok(&with(boxed, ""));
    assert!(d.part.is_some(), "a box void through cells makes a part");
    let whole = "void v { box = box([4 mm, 2 mm, 0 mm], [8 mm, 6 mm, 4 mm]) }";
    let (d, _) = ok(&with(whole, ""));
    assert!(
        d.part.is_none(),
        "a box void on whole cells keeps the flush void cut"
    );
    assert_eq!(
        codes(&with(boxed, "trim = none")),
        ["fgl::lower::cell_partly_void"]
    );
    let polygon = "void v { polygon = [[5 mm, 3 mm], [9 mm, 3 mm], [9 mm, 7 mm]] }";
    assert_eq!(codes(&with(polygon, "")), ["fgl::lower::cell_partly_void"]);
}
