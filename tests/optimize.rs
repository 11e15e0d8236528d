//! The SIMP optimizer: agreement with top3d (Liu & Tovar 2014), passive voxels, thin
//! domains, mechanisms, determinism, the `fglc optimize` command.

use crate::common::{fglc, report, root};
use crate::top3d::cantilever;
use fglc::ir::{Design, VoxelKind};
use fglc::optimize::{evaluate, optimize, Densities};

fn run_with(d: &Design, threads: usize) -> Densities {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| optimize(d, threads, &mut |_, _| {}).expect("optimizes"))
}

fn run(d: &Design) -> Densities {
    run_with(d, 2)
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        ((got - want) / want).abs() <= rel,
        "{what}: got {got}, top3d {want} (tolerance {rel})"
    );
}

fn load(spec: &str) -> Design {
    let path = root().join("specs").join(spec);
    let (design, _) = fglc::driver::spec::load_design(&path).expect("the spec loads");
    design
}

#[test]
fn the_top3d_specs_lower_to_the_hand_built_designs() {
    for (spec, n) in [
        ("top3d_30x10x2.fgl", [30, 10, 2]),
        ("top3d_60x20x4.fgl", [60, 20, 4]),
    ] {
        let from_spec = load(spec);
        let mut built = cantilever(n[0], n[1], n[2]);
        built.name = from_spec.name.clone();
        built.output = from_spec.output.clone();
        built.lattice = from_spec.lattice;
        assert_eq!(from_spec, built, "{spec}");
    }
}

/// top3d under Octave: c = 2786.88 after 71 iterations (change < 0.01).
#[test]
fn top3d_30x10x2_matches() {
    let r = run(&load("top3d_30x10x2.fgl"));
    assert_close(r.compliance, 2786.88, 0.005, "compliance");
    assert_eq!(r.iterations, 71);
    assert!(r.converged);
    assert!((r.volume_fraction - 0.3).abs() < 1e-3);
    // The history is top3d's printout: compliance per iteration, falling overall.
    assert_eq!(r.history.len(), 71);
    assert!(r.history[70].compliance < 0.5 * r.history[0].compliance);
}

/// top3d under Octave: c = 2416.66 after 200 iterations (not converged). Slow on a busy
/// machine (up to 200 solves of 19 k DOFs), so behind `heavy-tests`. The change in the
/// last iterations hovers at the 0.01 threshold, so the stopping iteration depends on
/// rounding (fglc has ended at 142, 144, 153, 158 and 200 with CG tolerances 1e-10…1e-6
/// and preconditioner variants, f64 and f32, always within 0.06 % of top3d's
/// compliance); the compliance is the contract.
#[cfg(feature = "heavy-tests")]
#[test]
fn top3d_60x20x4_matches() {
    let r = run(&load("top3d_60x20x4.fgl"));
    assert_close(r.compliance, 2416.66, 0.005, "compliance");
    assert!(r.iterations >= 140, "{} iterations", r.iterations);
    assert!((r.volume_fraction - 0.3).abs() < 1e-3);
}

/// Same spec, 1, 2 and 3 threads: bit-identical densities (every reduction has a fixed
/// order that does not depend on the thread count).
#[test]
fn densities_do_not_depend_on_the_thread_count() {
    let mut d = cantilever(16, 8, 4);
    d.optimize.as_mut().unwrap().max_iterations = 15;
    let a = run_with(&d, 1);
    let b = run_with(&d, 2);
    let c = run_with(&d, 3);
    assert!(a.rho == b.rho && b.rho == c.rho);
    assert_eq!(a.history, b.history);
    assert_eq!(a.compliance.to_bits(), c.compliance.to_bits());
}

/// `design` with only the loads of case `c`, as a one-case design of weight 1.
fn only_case(design: &Design, c: usize) -> Design {
    let mut d = design.clone();
    d.loads.retain(|l| l.case == c);
    for l in &mut d.loads {
        l.case = 0;
    }
    d.cases = vec![fglc::ir::Case {
        name: design.cases[c].name.clone(),
        weight: 1.0,
    }];
    d
}

/// The weighted compliance of `rho` over `design`'s cases.
fn weighted(design: &Design, rho: &[f64]) -> f64 {
    let c = evaluate(design, rho, 2).expect("evaluates");
    design.cases.iter().zip(&c).map(|(k, c)| k.weight * c).sum()
}

/// The shipped two-case bracket: its design differs from each case's own optimum, and
/// evaluated on both cases (weights 1 and 2) its weighted compliance is lower than that of
/// either single-case design. The evaluation agrees with the optimizer's own analysis.
#[test]
fn two_load_cases_beat_each_single_case_design() {
    let d = load("bracket_two_cases.fgl");
    assert_eq!(d.cases.len(), 2);
    let r = run(&d);
    assert!(r.converged);
    assert_eq!(r.case_compliances.len(), 2);
    let both = weighted(&d, &r.rho);
    // The reported figure is the last analysis (before the last small update).
    assert!(
        ((both - r.compliance) / r.compliance).abs() < 0.02,
        "{both} vs {}",
        r.compliance
    );
    for c in 0..2 {
        let single = run(&only_case(&d, c));
        let moved = r
            .rho
            .iter()
            .zip(&single.rho)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f64, f64::max);
        assert!(moved > 0.5, "case {c}: largest density difference {moved}");
        let theirs = weighted(&d, &single.rho);
        assert!(
            both < theirs,
            "two-case design {both} vs case `{}`'s design {theirs}",
            d.cases[c].name
        );
    }
}

/// A load case's compliance from `evaluate` is the optimizer's own figure for the design
/// it analysed: a one-iteration run analyses the initial uniform design.
#[test]
fn evaluate_matches_the_optimizers_analysis() {
    let mut d = cantilever(12, 6, 2);
    d.optimize.as_mut().unwrap().max_iterations = 1;
    let r = run(&d);
    let uniform: Vec<f64> = vec![0.3; d.grid.num_voxels()];
    let c = evaluate(&d, &uniform, 1).expect("evaluates");
    assert_eq!(c.len(), 1);
    assert!(
        ((c[0] - r.history[0].compliance) / c[0]).abs() < 1e-9,
        "{c:?} vs {:?}",
        r.history[0]
    );
    assert_eq!(r.case_compliances.len(), 1);
}

/// A summary of a density field for golden files: rounded figures, a histogram, the
/// connectivity of the solid part and a picture of the middle layer.
fn summary(d: &Design, r: &Densities) -> String {
    let g = d.grid;
    let mut s = String::new();
    s += &format!("grid {} x {} x {}\n", g.nx, g.ny, g.nz);
    s += &format!("iterations {} converged {}\n", r.iterations, r.converged);
    s += &format!("compliance {:.4e}\n", r.compliance);
    s += &format!("volume_fraction {:.4}\n", r.volume_fraction);
    let mut hist = [0usize; 10];
    for (rho, k) in r.rho.iter().zip(&d.voxels) {
        if *k == VoxelKind::Design {
            hist[((rho * 10.0) as usize).min(9)] += 1;
        }
    }
    s += &format!("histogram (design voxels, tenths) {hist:?}\n");
    let (count, faces, _) = solid_connectivity(d, &r.rho, true);
    let (_, touching, path) = solid_connectivity(d, &r.rho, false);
    s += &format!(
        "rho > 0.5: {count} voxels; components: {faces} face-connected, {touching} \
         face/edge/corner-connected; support-to-load path: {path}\n"
    );
    let k = g.nz / 2;
    for j in (0..g.ny).rev() {
        let row: String = (0..g.nx)
            .map(|i| {
                let v = g.voxel_index(i, j, k);
                match d.voxels[v] {
                    VoxelKind::Void => ' ',
                    _ if r.rho[v] > 0.75 => '#',
                    _ if r.rho[v] > 0.5 => '+',
                    _ if r.rho[v] > 0.25 => '-',
                    _ => '.',
                }
            })
            .collect();
        s += &format!("|{row}|\n");
    }
    s
}

/// Voxels with rho > 0.5: how many, how many components (face-connected, or connected
/// through faces, edges and corners: a one-voxel diagonal member is a staircase of
/// corner contacts), and whether one component touches both the supported face x = 0 and the loaded corner column
/// (x = nx − 1, y = 0).
fn solid_connectivity(d: &Design, rho: &[f64], face_only: bool) -> (usize, usize, bool) {
    let g = d.grid;
    let n = g.num_voxels();
    let solid: Vec<bool> = (0..n).map(|v| rho[v] > 0.5).collect();
    let mut comp = vec![usize::MAX; n];
    let mut count = 0;
    for start in 0..n {
        if !solid[start] || comp[start] != usize::MAX {
            continue;
        }
        let mut stack = vec![start];
        comp[start] = count;
        while let Some(v) = stack.pop() {
            let (i, j, k) = g.voxel_ijk(v);
            let mut nb = Vec::new();
            for dk in -1isize..=1 {
                for dj in -1isize..=1 {
                    for di in -1isize..=1 {
                        let (a, b, c) = (i as isize + di, j as isize + dj, k as isize + dk);
                        let steps = di.abs() + dj.abs() + dk.abs();
                        if steps == 0 || (face_only && steps > 1) {
                            continue;
                        }
                        if a < 0 || b < 0 || c < 0 {
                            continue;
                        }
                        let (a, b, c) = (a as usize, b as usize, c as usize);
                        if a < g.nx && b < g.ny && c < g.nz {
                            nb.push(g.voxel_index(a, b, c));
                        }
                    }
                }
            }
            for w in nb {
                if solid[w] && comp[w] == usize::MAX {
                    comp[w] = count;
                    stack.push(w);
                }
            }
        }
        count += 1;
    }
    let at_support: std::collections::BTreeSet<usize> = (0..n)
        .filter(|&v| solid[v] && g.voxel_ijk(v).0 == 0)
        .map(|v| comp[v])
        .collect();
    let path = (0..g.nz).any(|k| {
        let v = g.voxel_index(g.nx - 1, 0, k);
        solid[v] && at_support.contains(&comp[v])
    });
    (solid.iter().filter(|s| **s).count(), count, path)
}

/// The paper's thin cantilever (20×10×1) and the one with a void hole: sensible,
/// connected load paths, summarised in golden/optimize/.
#[test]
fn thin_and_holed_domains_give_connected_load_paths() {
    for spec in ["cantilever.fgl", "cantilever_hole.fgl", "top3d_30x10x2.fgl"] {
        let d = load(spec);
        let r = run(&d);
        let (_, components, path) = solid_connectivity(&d, &r.rho, false);
        assert!(path, "{spec}: no solid path from the support to the load");
        assert!(
            components <= 2,
            "{spec}: {components} solid pieces\n{}",
            summary(&d, &r)
        );
        // Void voxels stay empty; the volume target holds.
        for (rho, k) in r.rho.iter().zip(&d.voxels) {
            if *k == VoxelKind::Void {
                assert_eq!(*rho, 0.0);
            }
        }
        let target = d.optimize.unwrap().target_density;
        assert!((r.volume_fraction - target).abs() < 2e-3, "{spec}");
        insta::with_settings!({snapshot_path => "../golden/optimize", prepend_module_to_snapshot => false}, {
            insta::assert_snapshot!(format!("summary@{spec}"), summary(&d, &r));
        });
    }
}

#[test]
fn passive_solid_voxels_stay_solid_and_are_outside_the_volume() {
    let mut d = cantilever(12, 6, 2);
    // A solid pad under the load.
    for k in 0..2 {
        for j in 0..2 {
            for i in 10..12 {
                let v = d.grid.voxel_index(i, j, k);
                d.voxels[v] = VoxelKind::Solid;
            }
        }
    }
    d.optimize.as_mut().unwrap().max_iterations = 30;
    let r = run(&d);
    for (rho, k) in r.rho.iter().zip(&d.voxels) {
        if *k == VoxelKind::Solid {
            assert_eq!(*rho, 1.0);
        }
    }
    let design: Vec<f64> = r
        .rho
        .iter()
        .zip(&d.voxels)
        .filter(|(_, k)| **k == VoxelKind::Design)
        .map(|(r, _)| *r)
        .collect();
    let mean = design.iter().sum::<f64>() / design.len() as f64;
    assert!((mean - 0.3).abs() < 2e-3, "design-voxel mean {mean}");
    assert!((r.volume_fraction - mean).abs() < 1e-12);
}

fn codes(d: &Design) -> Vec<&'static str> {
    match optimize(d, 2, &mut |_, _| {}) {
        Ok(_) => vec![],
        Err(diags) => diags.iter().map(|d| d.code).collect(),
    }
}

#[test]
fn mechanisms_are_diagnosed_not_iterated() {
    // No support at all.
    let mut d = cantilever(8, 4, 2);
    d.supports.clear();
    assert_eq!(codes(&d), ["fgl::optimize::mechanism"]);
    // Supported on a single line of nodes: free to rotate about it.
    let mut d = cantilever(8, 4, 2);
    d.supports[0].nodes = (0..=2).map(|k| d.grid.node_index(0, 0, k)).collect();
    assert_eq!(codes(&d), ["fgl::optimize::mechanism"]);
    // The loaded end cut off from the supported one by a slab of void.
    let mut d = cantilever(8, 4, 2);
    for k in 0..2 {
        for j in 0..4 {
            let v = d.grid.voxel_index(4, j, k);
            d.voxels[v] = VoxelKind::Void;
        }
    }
    assert_eq!(codes(&d), ["fgl::optimize::mechanism"]);
    // Only an edge joins the two halves: a hinge.
    let mut d = cantilever(8, 4, 2);
    for k in 0..2 {
        for j in 0..4 {
            for i in 0..8 {
                let keep = (i < 4 && j < 2) || (i >= 4 && j >= 2);
                if !keep {
                    let v = d.grid.voxel_index(i, j, k);
                    d.voxels[v] = VoxelKind::Void;
                }
            }
        }
    }
    d.loads[0].nodes = (0..=2).map(|k| d.grid.node_index(8, 4, k)).collect();
    assert_eq!(codes(&d), ["fgl::optimize::mechanism"]);
    // Forces that cancel to nothing on free nodes.
    let mut d = cantilever(8, 4, 2);
    d.loads[0].force = [0.0; 3];
    assert_eq!(codes(&d), ["fgl::optimize::no_force"]);
}

#[test]
fn fglc_optimize_writes_the_report_and_the_density_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let spec = root().join("specs").join("top3d_30x10x2.fgl");
    let o = fglc(&[
        "optimize",
        spec.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--threads",
        "2",
        "--quiet",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.stdout.is_empty() && o.stderr.is_empty(),
        "--quiet prints nothing"
    );
    let r = report(&out, "top3d_30x10x2.report.json");
    assert_eq!(r["design"], "top3d_30x10x2");
    assert_eq!(r["optimizer"]["iterations"], 71);
    assert_eq!(r["optimizer"]["converged"], true);
    let c = r["optimizer"]["compliance"].as_f64().unwrap();
    assert_close(c, 2786.88, 0.005, "report compliance");
    assert!((r["optimizer"]["volume_fraction"].as_f64().unwrap() - 0.3).abs() < 1e-3);
    assert!(r["timings_s"]["optimize"].as_f64().unwrap() > 0.0);
    // The VTI: well-formed ImageData with one density per voxel.
    let vti = std::fs::read_to_string(out.join("top3d_30x10x2.vti")).unwrap();
    assert!(vti.contains(r#"WholeExtent="0 30 0 10 0 2""#));
    let start = vti.find(r#"Name="density""#).unwrap();
    let body = &vti[start..];
    let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
    let values: Vec<f64> = body
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(values.len(), 600);
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    // Again on one thread: the same densities, byte for byte.
    let out2 = dir.path().join("again");
    let o = fglc(&[
        "optimize",
        spec.to_str().unwrap(),
        "-o",
        out2.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let vti2 = std::fs::read_to_string(out2.join("top3d_30x10x2.vti")).unwrap();
    assert_eq!(vti, vti2);
}

#[test]
fn fglc_optimize_reports_a_mechanism_with_exit_2() {
    // A void slab cuts the beam in two: the supports hold the left part, but the loaded
    // right part floats. The front end cannot see that (its rigid-body check looks at the
    // supports alone); the optimizer's stability check must, before any solve.
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("loose.fgl");
    let text = std::fs::read_to_string(root().join("specs").join("top3d_30x10x2.fgl"))
        .unwrap()
        .replace(
            "voxel = 1 mm\n",
            "voxel = 1 mm\n    void cut { box = box([14 mm, 0 mm, 0 mm], [16 mm, 10 mm, 2 mm]) }\n",
        );
    std::fs::write(&spec, text).unwrap();
    let o = fglc(&["optimize", spec.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("fgl::optimize::mechanism"), "{err}");
    assert!(err.contains("load `tip` cannot be carried"), "{err}");
    assert!(!dir.path().join("top3d_30x10x2.report.json").exists());
}

#[test]
fn fglc_optimize_rejects_a_point_support_in_the_front_end() {
    // One fixed node leaves rotations free: the front end's rigid-body check says so.
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("loose.fgl");
    let text = std::fs::read_to_string(root().join("specs").join("top3d_30x10x2.fgl"))
        .unwrap()
        .replace("on  = face(x_min)", "on  = point([0 mm, 0 mm, 0 mm])");
    assert!(
        text.contains("point(["),
        "the spec's support line changed; update this test"
    );
    std::fs::write(&spec, text).unwrap();
    let o = fglc(&["optimize", spec.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("fgl::lower::underconstrained"), "{err}");
    assert!(!dir.path().join("top3d_30x10x2.report.json").exists());
}

/// top3d's filter weights at rmin = 1.5: the voxel itself 1.5, its 6 face neighbours 0.5,
/// its 12 edge neighbours 1.5 − √2, corners 0; row sums shrink at the boundary; a
/// constant field is reproduced exactly where every neighbour is a design voxel.
#[test]
fn density_filter_has_top3d_weights() {
    use fglc::optimize::filter::Filter;
    let n = [5, 5, 5];
    let f = Filter::new(n, 1.5, vec![true; 125]);
    let mut unit = vec![0.0; 125];
    unit[62] = 1.0; // the centre voxel (2, 2, 2)
    let h = f.apply_h(&unit);
    assert_eq!(h[62], 1.5);
    assert_eq!(h[61], 0.5);
    assert!((h[62 + 1 + 5] - (1.5 - 2f64.sqrt())).abs() < 1e-15);
    assert_eq!(h[62 + 1 + 5 + 25], 0.0);
    let rows = f.apply_h(&vec![1.0; 125]);
    assert!((rows[62] - (1.5 + 3.0 + 12.0 * (1.5 - 2f64.sqrt()))).abs() < 1e-12);
    assert!(rows[0] < rows[62]);
    let x = f.densities(&vec![0.3; 125]);
    assert!(x.iter().all(|v| (v - 0.3).abs() < 1e-15));
}
