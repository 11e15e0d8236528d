//! Analysis: the voxel FE model against closed forms (patch test, bar in tension, slender
//! cantilever vs Euler–Bernoulli), selection mapping onto the fine grid, voxelization of a
//! known mesh, the well-posedness rules (islands dropped, loads on nothing refused), and
//! the comparison lattices' volume matching with a stand-in lattice builder.

use fglc::analyze::model::{self, FineGrid};
use fglc::analyze::{self, voxelize, LatticeBuilder};
use fglc::diag::{Diagnostic, SourceFile};
use fglc::ir::{Design, Grid, Load, Material, Support};
use fglc::mesh::Mesh;

const E: f64 = 2.1e4;
const NU: f64 = 0.3;

fn material() -> Material {
    Material {
        youngs_modulus: E,
        poisson_ratio: NU,
    }
}

/// The FE problem of a model test, on a team of 2 (results do not depend on it).
fn problem<'a>(
    grid: &'a Grid,
    fine: &FineGrid,
    material: &Material,
    supports: &'a [Support],
    loads: &'a [Load],
    reference_voxels: usize,
) -> model::Problem<'a> {
    model::Problem {
        grid,
        fine: *fine,
        material: *material,
        supports,
        loads,
        reference_voxels,
        threads: 2,
        element: model::ANALYSIS_ELEMENT,
    }
}

/// Coarse nodes of `grid` for which `pick(i, j, k)` holds.
fn nodes(grid: &Grid, pick: impl Fn(usize, usize, usize) -> bool) -> Vec<usize> {
    let mut out = Vec::new();
    for k in 0..=grid.nz {
        for j in 0..=grid.ny {
            for i in 0..=grid.nx {
                if pick(i, j, k) {
                    out.push(grid.node_index(i, j, k));
                }
            }
        }
    }
    out
}

/// A grid of `nx × ny × nz` voxels of 1 mm.
fn unit_grid(nx: usize, ny: usize, nz: usize) -> Grid {
    Grid {
        nx,
        ny,
        nz,
        voxel: 1.0,
    }
}

/// The design of spec text `text` (named `name` in diagnostics).
fn compile(name: &str, text: &str) -> Design {
    fglc::lower::compile(&SourceFile::new(name, text)).expect("spec compiles")
}

fn support(name: &str, nodes: Vec<usize>, fix: [bool; 3]) -> Support {
    Support {
        name: name.into(),
        nodes,
        fix,
    }
}

fn load(name: &str, nodes: Vec<usize>, force: [f64; 3]) -> Load {
    Load::equal(name, nodes, force)
}

/// Supports that hold rigid motion but let a bar contract freely: x on the face x = 0,
/// y on its edge y = 0, z on its edge z = 0.
fn free_contraction_supports(g: &Grid) -> Vec<Support> {
    vec![
        support("x", nodes(g, |i, _, _| i == 0), [true, false, false]),
        support(
            "y",
            nodes(g, |i, j, _| i == 0 && j == 0),
            [false, true, false],
        ),
        support(
            "z",
            nodes(g, |i, _, k| i == 0 && k == 0),
            [false, false, true],
        ),
    ]
}

/// The all-solid fine grid under `loads`, held by `free_contraction_supports`.
fn solve_free_contraction(g: &Grid, fine: &FineGrid, loads: &[Load]) -> model::Solution {
    let solid = vec![true; fine.grid.num_voxels()];
    let supports = free_contraction_supports(g);
    model::solve(
        &problem(g, fine, &material(), &supports, loads, g.num_voxels()),
        &solid,
    )
    .unwrap()
}

/// Patch test: uniform traction σ on x = L applied as consistent nodal forces (area
/// shares: corner ¼, edge ½, interior 1 per unit face cell), free lateral contraction.
/// The trilinear hexahedron must reproduce the linear displacement field
/// u = (σx/E, −νσy/E, −νσz/E) and the stress σ in every element, to solver precision.
#[test]
fn patch_test_uniform_tension_is_exact() {
    let g = unit_grid(3, 2, 2);
    let fine = FineGrid::new(&g, 1.0).unwrap();
    assert_eq!(fine.sub, 1);
    let sigma = 7.0;
    let mut loads = Vec::new();
    for k in 0..=g.nz {
        for j in 0..=g.ny {
            let wy = if j == 0 || j == g.ny { 0.5 } else { 1.0 };
            let wz = if k == 0 || k == g.nz { 0.5 } else { 1.0 };
            loads.push(load(
                "patch",
                vec![g.node_index(g.nx, j, k)],
                [sigma * wy * wz, 0.0, 0.0],
            ));
        }
    }
    let sol = solve_free_contraction(&g, &fine, &loads);
    let eps = sigma / E;
    let mut worst = 0.0f64;
    for n in 0..fine.grid.num_nodes() {
        let [i, j, k] = fine.dims().node_ijk(n);
        let exact = [eps * i as f64, -NU * eps * j as f64, -NU * eps * k as f64];
        for d in 0..3 {
            worst = worst.max((sol.u[3 * n + d] - exact[d]).abs());
        }
    }
    assert!(worst < 1e-6 * eps * 3.0, "largest nodal error {worst:e}");
    for s in &sol.von_mises {
        assert!(
            (s - sigma).abs() < 1e-5 * sigma,
            "element stress {s} vs {sigma}"
        );
    }
    // Uniform stress: no singular zone, so all three stress summaries agree.
    let r = &sol.results;
    assert!((r.max_von_mises_mpa - sigma).abs() < 1e-5 * sigma);
    assert!((r.max_von_mises_all_mpa - sigma).abs() < 1e-5 * sigma);
    assert!((r.von_mises_p99_mpa - sigma).abs() < 1e-5 * sigma);
    // Compliance = F·δ with δ = σL/E.
    let f = sigma * (g.ny * g.nz) as f64;
    let c = f * eps * g.nx as f64;
    assert!(
        (r.compliance - c).abs() < 1e-6 * c,
        "{} vs {c}",
        r.compliance
    );
}

/// A solid bar in tension, F on the end face shared equally by its nodes (the spec's
/// rule), free lateral contraction: the mean end displacement (compliance / F) is FL/EA.
/// Equal shares are not the consistent load, so the end face warps a little (St-Venant);
/// its mean still matches to well under a percent for L = 10 a.
#[test]
fn bar_in_tension_matches_fl_over_ea() {
    let g = unit_grid(10, 1, 1);
    let fine = FineGrid::new(&g, 0.25).unwrap();
    assert_eq!((fine.sub, fine.dims().n), (4, [40, 4, 4]));
    let f = 100.0;
    let loads = vec![load("pull", nodes(&g, |i, _, _| i == g.nx), [f, 0.0, 0.0])];
    let sol = solve_free_contraction(&g, &fine, &loads);
    let delta = f * 10.0 / (E * 1.0);
    // Mid-length, far from both ends, the stress is uniform: u_x(L/2) = δ/2 on the axis.
    let mid = sol.u[3 * fine.grid.node_index(20, 2, 2)];
    assert!(
        (mid / (0.5 * delta) - 1.0).abs() < 1e-3,
        "u(L/2) = {mid:e} vs FL/2EA = {:e}",
        0.5 * delta
    );
    // The end: equal shares are not the consistent load (corners get too much), so the
    // face warps; the mean over its nodes (compliance / F) is within 1.5 %.
    let mean = sol.results.compliance / f;
    assert!(
        (mean / delta - 1.0).abs() < 1.5e-2,
        "mean end displacement {mean:e} vs FL/EA = {delta:e}"
    );
}

/// Slender cantilever (20 × 1 × 1 mm, clamped at x = 0, tip load on the lower free edge as
/// in the paper): tip deflection against Euler–Bernoulli PL³/3EI plus Timoshenko's shear
/// term. Trilinear hexahedra are too stiff in bending (parasitic shear); with 8 elements
/// through the depth the error is a few percent, and it shrinks with refinement.
#[test]
fn slender_cantilever_matches_euler_bernoulli() {
    let g = unit_grid(20, 1, 1);
    let p = 1.0;
    let i_area = 1.0 / 12.0;
    let g_mod = E / (2.0 * (1.0 + NU));
    let exact = p * 20f64.powi(3) / (3.0 * E * i_area) + p * 20.0 / (5.0 / 6.0 * g_mod);
    let mut errors = Vec::new();
    for res in [0.25, 0.125] {
        let fine = FineGrid::new(&g, res).unwrap();
        let supports = vec![support("root", nodes(&g, |i, _, _| i == 0), [true; 3])];
        let loads = vec![load(
            "tip",
            nodes(&g, |i, j, _| i == g.nx && j == 0),
            [0.0, -p, 0.0],
        )];
        let solid = vec![true; fine.grid.num_voxels()];
        let sol = model::solve(
            &problem(&g, &fine, &material(), &supports, &loads, 20),
            &solid,
        )
        .unwrap();
        // The tip itself carries the (line) load: the all-node maximum is the tip
        // deflection; a line load's log singularity is small at these grids.
        let tip = sol.results.max_displacement_all_mm;
        errors.push(tip / exact - 1.0);
    }
    eprintln!("cantilever relative errors at voxel/4, voxel/8: {errors:?}");
    assert!(errors[1].abs() < 0.03, "voxel/8: {errors:?}");
    assert!(
        errors[1].abs() < errors[0].abs(),
        "refinement must help: {errors:?}"
    );
}

/// Selections map onto the fine grid: a face stays the face (all its nodes on material), an
/// edge becomes only the edge's fine nodes that touch material, a point stays one node;
/// the total force is kept.
#[test]
fn selections_map_to_fine_nodes_on_material() {
    let g = unit_grid(4, 2, 1);
    let fine = FineGrid::new(&g, 0.25).unwrap();
    // Material: everything but the fine column at the far tip that holds the edge's
    // middle, so the edge (x = 4, y = 0) keeps only fine nodes z ∈ {0, 1} and {3, 4}.
    let mut solid = vec![true; fine.grid.num_voxels()];
    let [nx, ny, _] = fine.dims().n;
    for k in 1..3 {
        for j in 0..ny {
            solid[fine.grid.voxel_index(nx - 1, j, k)] = false;
        }
    }
    let supports = vec![support("root", nodes(&g, |i, _, _| i == 0), [true; 3])];
    let loads = vec![load(
        "tip",
        nodes(&g, |i, j, _| i == g.nx && j == 0),
        [0.0, -4.0, 0.0],
    )];
    let sol = model::solve(
        &problem(&g, &fine, &material(), &supports, &loads, 8),
        &solid,
    )
    .unwrap();
    // Four fine edge nodes touch material (z = 0, 1, 3, 4); each takes 1 N: fᵀu sums
    // their displacements.
    let edge: Vec<usize> = [0, 1, 3, 4]
        .map(|k| fine.grid.node_index(nx, 0, k))
        .to_vec();
    let c: f64 = edge.iter().map(|&n| -sol.u[3 * n + 1]).sum();
    assert!((sol.results.compliance - c).abs() < 1e-12 * c.abs());
    // The support face: every node of x = 0 is fixed (zero displacement).
    for k in 0..=fine.dims().n[2] {
        for j in 0..=ny {
            let n = fine.grid.node_index(0, j, k);
            assert_eq!(&sol.u[3 * n..3 * n + 3], &[0.0; 3]);
        }
    }
    // A point load lands on the one fine node of its coarse node.
    let point = vec![load("pt", vec![g.node_index(4, 2, 1)], [0.0, 0.0, 1.0])];
    let sol = model::solve(
        &problem(&g, &fine, &material(), &supports, &point, 8),
        &solid,
    )
    .unwrap();
    let n = fine.grid.node_index(nx, fine.dims().n[1], fine.dims().n[2]);
    assert!((sol.results.compliance - sol.u[3 * n + 2]).abs() < 1e-15);
}

/// A load on a region with no material is a clear error; so is a load on an island that
/// no support holds; islands without load are dropped and counted.
#[test]
fn islands_dropped_and_loads_on_nothing_refused() {
    let g = unit_grid(4, 1, 1);
    let fine = FineGrid::new(&g, 0.5).unwrap();
    // A bar over the first two voxels, and a free block at the far end.
    let mut solid = vec![false; fine.grid.num_voxels()];
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..4 {
                solid[fine.grid.voxel_index(i, j, k)] = true;
            }
            solid[fine.grid.voxel_index(7, j, k)] = true;
        }
    }
    let supports = vec![support("root", nodes(&g, |i, _, _| i == 0), [true; 3])];
    let on_bar = vec![load("mid", nodes(&g, |i, _, _| i == 2), [0.0, -1.0, 0.0])];
    let sol = model::solve(
        &problem(&g, &fine, &material(), &supports, &on_bar, 4),
        &solid,
    )
    .unwrap();
    assert_eq!(sol.results.elements, 16);
    assert_eq!(sol.results.disconnected_elements, 4);
    assert!(sol.results.max_displacement_mm > 0.0);
    let on_island = vec![load("tip", nodes(&g, |i, _, _| i == 4), [0.0, -1.0, 0.0])];
    let err = model::solve(
        &problem(&g, &fine, &material(), &supports, &on_island, 4),
        &solid,
    )
    .err()
    .expect("island load refused");
    assert_eq!(err.code, "fgl::analyze::load_not_supported");
    let on_void = vec![load("gap", nodes(&g, |i, _, _| i == 3), [0.0, -1.0, 0.0])];
    let err = model::solve(
        &problem(&g, &fine, &material(), &supports, &on_void, 4),
        &solid,
    )
    .err()
    .expect("void load refused");
    assert_eq!(err.code, "fgl::analyze::selection_without_material");
    // A part touching the support only along a line (one fine node row) is a hinge.
    let mut hinge = vec![false; fine.grid.num_voxels()];
    for i in 0..3 {
        hinge[fine.grid.voxel_index(i, 0, 0)] = true;
    }
    let pin = vec![support(
        "pin",
        nodes(&g, |i, j, _| i == 0 && j == 0),
        [true; 3],
    )];
    let on_hinge = vec![load("h", nodes(&g, |i, _, _| i == 1), [0.0, -1.0, 0.0])];
    let err = model::solve(&problem(&g, &fine, &material(), &pin, &on_hinge, 4), &hinge)
        .err()
        .expect("a part held along one line is a mechanism");
    assert_eq!(err.code, "fgl::analyze::load_not_supported");
}

/// Voxelizing a known mesh: a box not aligned with the grid gets exactly the element
/// centres inside it, and the chain mesh → voxels → solve equals the direct solve.
#[test]
fn voxelized_box_mesh_gives_the_same_model() {
    let design = compile(
        "bar.fgl",
        "design bar {
           domain { size = [10 mm, 2 mm, 1 mm]  voxel = 1 mm }
           material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }
           support root { on = face(x_min)  fix = all }
           load tip { on = edge(x_max, y_min)  force = [0 N, -1 N, 0 N] }
           lattice { cell = bcc  grading = uniform(30 %) }
           analyze { resolution = 0.25 mm }
         }",
    );
    // The beam's lower half, 10 × 1 × 1 mm, with faces between element centres.
    let mesh = Mesh::cuboid([0.0, 0.0, 0.0], [10.0, 1.06, 1.0]);
    let fine = FineGrid::new(&design.grid, 0.25).unwrap();
    let solid = voxelize::voxelize_matched(
        &mesh,
        fine.grid,
        voxelize::SAMPLES_PER_EDGE,
        mesh.signed_volume(),
    );
    let count = solid.iter().filter(|s| **s).count();
    assert_eq!(count, 40 * 4 * 4);
    for k in 0..fine.dims().n[2] {
        for j in 0..fine.dims().n[1] {
            for i in 0..fine.dims().n[0] {
                assert_eq!(solid[fine.grid.voxel_index(i, j, k)], j < 4);
            }
        }
    }
    let chain =
        analyze::analyze_mesh_with(&design, &mesh, 0.25, analyze::Model::Threshold, 2).unwrap();
    let direct = model::solve(
        &problem(
            &design.grid,
            &fine,
            &design.material,
            &design.supports,
            &design.loads,
            20,
        ),
        &solid,
    )
    .unwrap();
    assert_eq!(chain.u, direct.u);
    assert!((chain.results.voxel_volume_fraction - 0.5).abs() < 1e-12);
}

/// A stand-in lattice: every cell a slab across its voxel in x and z whose height is
/// `fraction · voxel`, standing on the voxel's floor. Rows of slabs form beams held by the
/// face x = 0, and the volume is exactly Σ fraction·voxel³, so matching has a known answer.
struct Slabs {
    grid: Grid,
}

impl LatticeBuilder for Slabs {
    fn build(&self, fractions: &[Option<f64>]) -> Result<Mesh, Vec<Diagnostic>> {
        let mut m = Mesh::new();
        let h = self.grid.voxel;
        for (v, f) in fractions.iter().enumerate() {
            if let Some(f) = f {
                let (i, j, k) = self.grid.voxel_ijk(v);
                let lo = [i as f64 * h, j as f64 * h, k as f64 * h];
                m.append(&Mesh::cuboid(lo, [lo[0] + h, lo[1] + f * h, lo[2] + h]));
            }
        }
        Ok(m)
    }
    fn fraction_range(&self) -> (f64, f64) {
        (0.05, 0.9)
    }
}

/// `compare = [uniform, optimized_uniform]` with the stand-in builder: both comparison
/// lattices reach the FGL's volume, the optimized topology holds only the dense voxels,
/// and the report object has the §3 keys.
#[test]
fn comparisons_match_the_volume() {
    let design = compile(
        "slab.fgl",
        "design slab {
           domain { size = [6 mm, 2 mm, 1 mm]  voxel = 1 mm }
           material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }
           support root { on = face(x_min)  fix = all }
           load tip { on = face(x_max)  force = [0 N, -1 N, 0 N] }
           optimize { volume_fraction = 50 % }
           lattice { cell = bcc  grading = density(min = 20 %, max = 62 %) }
           analyze { resolution = 0.25 mm  compare = [uniform, optimized_uniform] }
         }",
    );
    let g = design.grid;
    let rho: Vec<f64> = (0..g.num_voxels())
        .map(|v| if g.voxel_ijk(v).1 == 0 { 1.0 } else { 0.0 })
        .collect();
    let builder = Slabs { grid: g };
    let graded: Vec<Option<f64>> = rho.iter().map(|r| Some(0.2 + 0.42 * r)).collect();
    let fgl = builder.build(&graded).unwrap();
    let r = analyze::run(&design, &fgl, Some(&rho), &builder, 2)
        .unwrap()
        .expect("the spec asks for analysis");
    assert!((r.volume_fraction - 0.41).abs() < 1e-12);
    let u = r.uniform.as_ref().expect("uniform");
    assert!(u.volume_matched && (u.volume_fraction - 0.41).abs() <= 1e-4);
    assert!((u.cell_volume_fraction - 0.41).abs() < 1e-3);
    assert_eq!(u.cells, 12);
    let o = r.optimized_uniform.as_ref().expect("optimized_uniform");
    assert_eq!(o.cells, 6);
    assert!(o.volume_matched && (o.cell_volume_fraction - 0.82).abs() < 1e-3);
    assert!(
        (u.displacement_ratio - u.case.max_displacement_mm / r.case.max_displacement_mm).abs()
            < 1e-12
    );
    let json = serde_json::to_value(&r).unwrap();
    for key in [
        "max_displacement_mm",
        "max_von_mises_mpa",
        "compliance",
        "volume_fraction",
    ] {
        assert!(
            json.get(key).is_some_and(|v| v.is_number()),
            "{key} in {json}"
        );
        for c in ["uniform", "optimized_uniform"] {
            assert!(
                json[c].get(key).is_some_and(|v| v.is_number()),
                "{c}.{key} in {json}"
            );
        }
    }
    // The optimized topology needs densities.
    let err = analyze::run(&design, &fgl, None, &builder, 2).expect_err("no densities");
    assert_eq!(err[0].code, "fgl::analyze::no_densities");
}

/// An oblique prism: the regular `sides`-gon of radius `r` around `(y0, z0)` in the plane
/// x = 0, swept by `(len, dy, 0)` to the plane x = len (closed, outward).
fn oblique_strut(len: f64, y0: f64, z0: f64, dy: f64, r: f64, sides: usize) -> Mesh {
    let mut m = Mesh::new();
    for end in 0..2 {
        for s in 0..sides {
            let a = std::f64::consts::TAU * s as f64 / sides as f64;
            let x = end as f64 * len;
            m.positions
                .push([x, y0 + end as f64 * dy + r * a.cos(), z0 + r * a.sin()]);
        }
    }
    let n = sides as u32;
    for s in 0..n {
        let t = (s + 1) % n;
        // Side quad: the polygon runs counter-clockwise seen from +x, so (s, t, t+n, s+n)
        // faces outward.
        m.triangles.push([s, t, t + n]);
        m.triangles.push([s, t + n, s + n]);
    }
    for s in 1..n - 1 {
        m.triangles.push([0, s + 1, s]); // x = 0 cap, facing −x
        m.triangles.push([n, n + s, n + s + 1]); // x = len cap, facing +x
    }
    m
}

fn strut_design() -> Design {
    compile(
        "strut.fgl",
        "design strut {
           domain { size = [3 mm, 3 mm, 1 mm]  voxel = 1 mm }
           material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }
           support root { on = face(x_min)  fix = all }
           load tip { on = face(x_max)  force = [1 N, -1 N, 0 N] }
           lattice { cell = bcc  grading = uniform(30 %) }
           analyze { resolution = 0.25 mm }
         }",
    )
}

/// The partial-volume fractions of a box not aligned with the grid are its exact overlap
/// with each element (z exactly, x and y by 4 × 4 lines — exact here because the box's x
/// and y faces fall between lines of the same element).
#[test]
fn inside_fractions_of_a_box_are_exact() {
    let mesh = Mesh::cuboid([0.1, 0.0, 0.03], [0.9, 1.0, 0.37]);
    let g = Grid {
        nx: 4,
        ny: 2,
        nz: 4,
        voxel: 0.25,
    };
    let f = voxelize::inside_fractions(&mesh, g, 4);
    let overlap = |lo: f64, hi: f64, a: f64, b: f64| ((hi.min(b) - lo.max(a)).max(0.0)) / 0.25;
    for k in 0..4 {
        for j in 0..2 {
            for i in 0..4 {
                let (x0, y0, z0) = (i as f64 * 0.25, j as f64 * 0.25, k as f64 * 0.25);
                // x: lines at the centres of quarters of the element (x0 + 1/32 + m/16):
                // the box [0.1, 0.9] covers the lines it contains.
                let lines_x = (0..4)
                    .filter(|m| {
                        let x = x0 + (2 * m + 1) as f64 * 0.25 / 8.0;
                        x > 0.1 && x < 0.9
                    })
                    .count() as f64
                    / 4.0;
                let want =
                    lines_x * overlap(y0, y0 + 0.25, 0.0, 1.0) * overlap(z0, z0 + 0.25, 0.03, 0.37);
                let got = f[g.voxel_index(i, j, k)];
                assert!(
                    (got - want).abs() < 1e-12,
                    "element {i} {j} {k}: {got} vs {want}"
                );
            }
        }
    }
}

/// The partial-volume model on a solid cantilever whose depth is not a whole number of
/// elements (0.9 mm: 7.2 elements at h = 1/8, 14.4 at h = 1/16), against Euler–Bernoulli
/// plus Timoshenko shear for the 0.9 mm beam. The thresholded model sees 7 and 14 layers
/// (0.875 mm, ~8 % softer by d³) at both grids and does not improve; the partial-volume
/// model smears the top layer's material over the whole element, which moves it away from
/// the neutral axis (stiffer, error O(h/d)), so its error has one sign and shrinks about
/// in proportion to h.
#[test]
fn partial_volume_cantilever_converges_to_euler_bernoulli() {
    let design = compile(
        "beam.fgl",
        "design beam {
           domain { size = [20 mm, 1 mm, 1 mm]  voxel = 1 mm }
           material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }
           support root { on = face(x_min)  fix = all }
           load tip { on = face(x_max)  force = [0 N, -1 N, 0 N] }
           lattice { cell = bcc  grading = uniform(30 %) }
         }",
    );
    let d = 0.9;
    let mesh = Mesh::cuboid([0.0, 0.0, 0.0], [20.0, d, 1.0]);
    let i_area = d.powi(3) / 12.0;
    let g_mod = E / (2.0 * (1.0 + NU));
    let exact = 20f64.powi(3) / (3.0 * E * i_area) + 20.0 / (5.0 / 6.0 * g_mod * d);
    // The load is spread over the end face: compliance / F is its mean deflection.
    let err = |m: analyze::Model, res: f64| {
        let s = analyze::analyze_mesh_with(&design, &mesh, res, m, 2).unwrap();
        s.results.compliance / 1.0 / exact - 1.0
    };
    use analyze::Model::{PartialVolume as Pv, Threshold as Th};
    let (p8, p16) = (err(Pv, 0.125), err(Pv, 0.0625));
    let (t8, t16) = (err(Th, 0.125), err(Th, 0.0625));
    eprintln!(
        "depth 0.9 cantilever errors at h = 1/8, 1/16: partial volume {p8:+.4} {p16:+.4}, \
         threshold {t8:+.4} {t16:+.4}"
    );
    assert!(p8 < 0.0 && p16 < 0.0, "partial volume is stiff: {p8} {p16}");
    assert!(
        p16.abs() < 0.7 * p8.abs(),
        "error must shrink with h: {p8} → {p16}"
    );
    assert!(p16.abs() < 0.035, "h = 1/16: {p16}");
    assert!(
        p16.abs() < t16.abs(),
        "threshold {t16} vs partial volume {p16}"
    );
}

/// Convergence on one inclined strut (a 0.6 mm 16-gon prism at 31° across a 3 × 3 × 1 mm
/// box, clamped at x = 0, loaded on its end at x = 3), at h = 1/4, 1/8, 1/16 mm (2.4 to
/// 9.6 elements across, the lattice's range): the partial-volume compliance rises
/// monotonically (its smeared surface layer is too stiff, less so as h shrinks) with the
/// second change less than half the first, and its last change is smaller than the
/// thresholded model's, whose staircase makes the compliance jump up and down.
#[test]
fn partial_volume_converges_on_an_inclined_strut() {
    let design = strut_design();
    let mesh = oblique_strut(3.0, 0.6, 0.5, 1.8, 0.3, 16);
    assert!(mesh.signed_volume() > 0.0);
    let c = |m: analyze::Model, res: f64| {
        analyze::analyze_mesh_with(&design, &mesh, res, m, 2)
            .unwrap()
            .results
            .compliance
    };
    use analyze::Model::{PartialVolume as Pv, Threshold as Th};
    let (p4, p8, p16) = (c(Pv, 0.25), c(Pv, 0.125), c(Pv, 0.0625));
    let (t4, t8, t16) = (c(Th, 0.25), c(Th, 0.125), c(Th, 0.0625));
    eprintln!(
        "strut compliance at h = 1/4, 1/8, 1/16: partial volume {p4:.4e} {p8:.4e} {p16:.4e}; \
         threshold {t4:.4e} {t8:.4e} {t16:.4e}"
    );
    assert!(p4 < p8 && p8 < p16, "monotone: {p4} {p8} {p16}");
    assert!(
        p16 - p8 < 0.5 * (p8 - p4),
        "changes shrink: {p4} {p8} {p16}"
    );
    assert!(
        (p16 - p8).abs() < (t16 - t8).abs(),
        "last change: partial volume {}, threshold {}",
        p16 - p8,
        t16 - t8
    );
}

/// The frame model against closed forms: a straight beam of 10 Timoshenko elements along
/// the diagonal of the xy plane, clamped at the origin, end force along x (half axial,
/// half transverse to the beam): compliance = P²/2 · (L/EA + L³/3EI + L/κGA). Timoshenko
/// elements with the tip load are exact for this, so the match is to solver precision.
#[test]
fn frame_beam_matches_closed_form() {
    use fglc::lattice::skeleton::{Beam, Skeleton};
    let g = unit_grid(10, 10, 1);
    let r = 0.2;
    let mut sk = Skeleton::default();
    for k in 0..=10 {
        sk.nodes.push([k as f64, k as f64, 0.0]);
    }
    for k in 0..10 {
        sk.beams.push(Beam {
            a: k,
            b: k + 1,
            r1: r,
            r2: r,
        });
    }
    let supports = vec![support("root", vec![g.node_index(0, 0, 0)], [true; 3])];
    let loads = vec![load("tip", vec![g.node_index(10, 10, 0)], [1.0, 0.0, 0.0])];
    let res = analyze::frame::solve(&g, &sk, &material(), &supports, &loads).unwrap();
    let l = 10.0 * 2f64.sqrt();
    let a = std::f64::consts::PI * r * r;
    let i = std::f64::consts::PI * r.powi(4) / 4.0;
    let kappa = 6.0 * (1.0 + NU) / (7.0 + 6.0 * NU);
    let g_mod = E / (2.0 * (1.0 + NU));
    let exact = 0.5 * (l / (E * a) + l.powi(3) / (3.0 * E * i) + l / (kappa * g_mod * a));
    assert!(
        (res.compliance / exact - 1.0).abs() < 1e-8,
        "frame {} vs closed form {exact}",
        res.compliance
    );
    assert_eq!((res.nodes, res.beams, res.dofs), (11, 10, 60));
}

/// The report's figures against the converged CalculiX reference of bench/ccx (stored in
/// bench/ccx/results by bench/ccx/reference.py; no CalculiX needed here): for each
/// reference lattice (three face-loaded, one loaded on an edge as the paper examples are),
/// `fglc build` with the default analysis gives max displacement and compliance within
/// 3 % and the struts' 99th-percentile von Mises within 10 % of the finest C3D10 mesh, and
/// its own error estimate brackets the true error.
#[test]
fn default_analysis_matches_the_calculix_references_within_its_estimate() {
    let dir = tempfile::tempdir().expect("dir");
    let root = crate::common::root();
    for name in ["uniform30", "graded", "void", "graded_edge"] {
        let reference = root.join(format!("bench/ccx/results/{name}.json"));
        let reference: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&reference).expect("reference"))
                .expect("json");
        let finest = |key: &str| {
            reference["meshes"]
                .as_array()
                .unwrap()
                .iter()
                .rev()
                .find_map(|m| m.get(key).and_then(|v| v.as_f64()))
                .expect("a solved mesh")
        };
        let spec = root.join(format!("bench/ccx/specs/{name}.fgl"));
        let out = crate::common::fglc(&[
            "build",
            spec.to_str().unwrap(),
            "-o",
            dir.path().to_str().unwrap(),
            "--quiet",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(format!("{name}.report.json"))).unwrap(),
        )
        .unwrap();
        // The reference is for the STL it was made from: a lattice that has since changed
        // by more than 0.1 % in volume needs a new reference, not a looser bound.
        let (volume, reference_volume) = (
            report["mesh"]["volume_mm3"].as_f64().unwrap(),
            reference["mesh_volume_mm3"].as_f64().unwrap(),
        );
        assert!(
            (volume / reference_volume - 1.0).abs() < 1e-3,
            "{name}: mesh volume {volume} mm³, the reference's {reference_volume}: rerun \
             bench/ccx/reference.py bench/ccx/specs/{name}.fgl"
        );
        let a = &report["analyze"];
        for (key, est, bound) in [
            ("max_displacement_mm", "max_displacement", 0.03),
            ("compliance", "compliance", 0.03),
            ("von_mises_p99_struts_mpa", "von_mises_p99_struts", 0.10),
        ] {
            let (ours, truth) = (a[key].as_f64().unwrap(), finest(key));
            let error = ours / truth - 1.0;
            let e = &a["error_estimate"][est];
            let estimate = e["relative_error"].as_f64().unwrap();
            eprintln!(
                "{name} {key}: {ours:.5} vs {truth:.5}: {error:+.4}, estimate ±{estimate:.4}"
            );
            assert_eq!(e["monotone"], serde_json::Value::Bool(true), "{name} {key}");
            assert!(error.abs() <= bound, "{name} {key}: error {error:+.4}");
            assert!(
                (ours - truth).abs() <= estimate * ours,
                "{name} {key}: error {error:+.4} outside the estimate ±{estimate:.4}"
            );
        }
    }
}

/// `analyze` with two load cases (LANGUAGE.md §3): `analyze.cases` has each case's
/// figures, and the top level is the worst case's (the largest displacement).
#[test]
fn analyze_reports_each_load_case_and_the_worst_on_top() {
    let dir = tempfile::tempdir().expect("dir");
    let spec = dir.path().join("two.fgl");
    std::fs::write(
        &spec,
        "design two {
           domain { size = [4 mm, 2 mm, 1 mm]  voxel = 1 mm }
           material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }
           support root { on = face(x_min)  fix = all }
           load down { on = face(x_max)  force = [0 N, -1 N, 0 N]  case = bending }
           load pull { on = face(x_max)  force = [1 N, 0 N, 0 N]  case = tension }
           optimize { volume_fraction = 40 % }
           lattice { cell = bcc  grading = density(min = 20 %, max = 62 %) }
           analyze { compare = uniform }
         }",
    )
    .unwrap();
    let out = crate::common::fglc(&[
        "build",
        spec.to_str().unwrap(),
        "-o",
        dir.path().to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("two.report.json")).unwrap())
            .unwrap();
    let a = &report["analyze"];
    let cases = a["cases"].as_object().expect("analyze.cases");
    assert_eq!(cases.keys().collect::<Vec<_>>(), ["bending", "tension"]);
    let u = |v: &serde_json::Value| v["max_displacement_mm"].as_f64().unwrap();
    let (bend, pull) = (u(&cases["bending"]), u(&cases["tension"]));
    assert!(bend > 3.0 * pull, "bending {bend} vs tension {pull}");
    assert_eq!(u(a), bend, "the top level is the worst case's");
    assert_eq!(a["compliance"], cases["bending"]["compliance"]);
    for c in cases.values() {
        assert!(c["uniform"]["max_displacement_mm"].as_f64().unwrap() > 0.0);
        assert!(c["error_estimate"].is_object());
    }
    assert!(stdout.contains("case bending"), "{stdout}");
    assert!(stdout.contains("error estimate"), "{stdout}");
}
