//! Analysis benchmark and paper reproduction (harness = false). Every number in
//! docs/paper-reproduction.md comes from one of these commands:
//!
//! - `cargo bench --bench analyze` — example 1 (specs/cantilever.fgl): time, peak memory
//!   (VmHWM), DOFs and CG iterations of the FGL's analysis at voxel/10 and voxel/20, each in
//!   a fresh child process so VmHWM is that run's own peak.
//! - `cargo bench --bench analyze -- paper [DIV]` — examples 1 and 2: optimize, build the
//!   FGL, analyse it with `compare = [uniform, optimized_uniform]` at voxel/DIV (default 10);
//!   prints each case's numbers and the `analyze` report object as JSON.
//! - `cargo bench --bench analyze -- convergence SPEC DIV...` — the FGL and the uniform
//!   lattice (matched once) analysed at each voxel/DIV.
//! - `cargo bench --bench analyze -- one SPEC DIV` — the child run of the default mode.
//! - `cargo bench --bench analyze -- dump SPEC FILE.stl` — write the FGL mesh.
//!
//! The shipped specs have no `analyze` block; these runs add
//! `analyze { resolution = voxel/DIV  compare = [uniform, optimized_uniform] }`.

use fglc::analyze::{self, lattice::CellLattice, LatticeBuilder};
use fglc::ir::{Analyze, Compare, Design};
use fglc::lattice::grade;
use fglc::mesh::Mesh;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn spec_path(name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.exists() {
        return p.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(format!("{name}.fgl"))
}

fn vm_hwm_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

struct Fgl {
    design: Design,
    rho: Option<Vec<f64>>,
    builder: CellLattice,
    mesh: Mesh,
    optimize_s: f64,
    lattice_s: f64,
}

/// Load a spec, run the optimizer, build its FGL with the design's grading.
fn fgl(spec: &str, div: f64, compare: Vec<Compare>) -> Fgl {
    let (mut design, _) = fglc::driver::spec::load_design(&spec_path(spec)).unwrap_or_else(|f| {
        panic!("{spec}: {:?}", f.diagnostics);
    });
    design.analyze = Some(Analyze {
        compare,
        resolution: design.grid.voxel / div,
    });
    let t = Instant::now();
    let rho = design.optimize.map(|_| {
        fglc::optimize::optimize(&design, &mut |_, _| {})
            .unwrap_or_else(|e| panic!("optimize: {e:?}"))
            .rho
    });
    let optimize_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let builder = CellLattice::new(&design).unwrap_or_else(|e| panic!("map: {e:?}"));
    let fractions =
        grade::volume_fractions(&design.voxels, &design.lattice.grading, rho.as_deref())
            .unwrap_or_else(|e| panic!("grade: {e:?}"));
    let mesh = builder
        .build(&fractions)
        .unwrap_or_else(|e| panic!("lattice: {e:?}"));
    let lattice_s = t.elapsed().as_secs_f64();
    Fgl {
        design,
        rho,
        builder,
        mesh,
        optimize_s,
        lattice_s,
    }
}

fn print_case(label: &str, vf: f64, c: &analyze::CaseResults) {
    println!(
        "{label:<22} vf {:>7.3} %  umax {:.4e} mm  vm {:>8.1} (all {:>8.1}, p99 {:>7.1}) MPa  C {:.4e}  \
         voxel-vf {:>6.3} %  elems {:>8}  islands {:>6}  dofs {:>8}  cg {:>4}  {:.2} s",
        100.0 * vf,
        c.max_displacement_mm,
        c.max_von_mises_mpa,
        c.max_von_mises_all_mpa,
        c.von_mises_p99_mpa,
        c.compliance,
        100.0 * c.voxel_volume_fraction,
        c.elements,
        c.disconnected_elements,
        c.dofs,
        c.cg_iterations,
        c.solve_s
    );
}

fn paper(div: f64) {
    for spec in ["cantilever", "cantilever_hole"] {
        let f = fgl(spec, div, vec![Compare::Uniform, Compare::OptimizedUniform]);
        println!(
            "\n== {spec} at voxel/{div}: optimize {:.2} s, FGL lattice {:.2} s, {} triangles",
            f.optimize_s,
            f.lattice_s,
            f.mesh.triangles.len()
        );
        let t = Instant::now();
        let r = analyze::run(&f.design, &f.mesh, f.rho.as_deref(), &f.builder)
            .unwrap_or_else(|e| panic!("analyze: {e:?}"))
            .expect("analyze block");
        print_case("FGL", r.volume_fraction, &r.case);
        for (name, c) in [
            ("uniform", &r.uniform),
            ("optimized_uniform", &r.optimized_uniform),
        ] {
            if let Some(c) = c {
                print_case(name, c.volume_fraction, &c.case);
                println!(
                    "{:<22} cell vf {:.4}, {} cells, matched {}, ratio to FGL {:.3}",
                    "", c.cell_volume_fraction, c.cells, c.volume_matched, c.displacement_ratio
                );
            }
        }
        println!("analyze total {:.1} s", t.elapsed().as_secs_f64());
        println!("{}", serde_json::to_string_pretty(&r).expect("json"));
    }
}

fn convergence(spec: &str, divs: &[f64]) {
    let f = fgl(spec, divs[0], vec![Compare::Uniform]);
    // Match the uniform lattice once, at the first resolution.
    let r = analyze::run(&f.design, &f.mesh, f.rho.as_deref(), &f.builder)
        .unwrap_or_else(|e| panic!("analyze: {e:?}"))
        .expect("analyze block");
    let u = r.uniform.expect("uniform");
    let cells: Vec<Option<f64>> = f
        .design
        .voxels
        .iter()
        .map(|k| (*k != fglc::ir::VoxelKind::Void).then_some(u.cell_volume_fraction))
        .collect();
    let umesh = f.builder.build(&cells).expect("uniform lattice");
    println!(
        "\n== convergence {spec}: FGL vf {:.4}, uniform vf {:.4} (cell {:.4})",
        r.volume_fraction, u.volume_fraction, u.cell_volume_fraction
    );
    for &div in divs {
        let res = f.design.grid.voxel / div;
        let a = analyze::analyze_mesh(&f.design, &f.mesh, res).expect("FGL");
        let b = analyze::analyze_mesh(&f.design, &umesh, res).expect("uniform");
        print_case(&format!("FGL voxel/{div}"), r.volume_fraction, &a.results);
        print_case(
            &format!("uniform voxel/{div}"),
            u.volume_fraction,
            &b.results,
        );
        println!(
            "{:<22} ratio {:.3}",
            "",
            b.results.max_displacement_mm / a.results.max_displacement_mm
        );
    }
}

fn one(spec: &str, div: f64) {
    let f = fgl(spec, div, vec![]);
    let t = Instant::now();
    let res = f.design.grid.voxel / div;
    let fine = analyze::FineGrid::new(&f.design.grid, res).expect("grid");
    let solid = analyze::voxelize::voxelize_matched(
        &f.mesh,
        fine.voxel_grid(),
        analyze::voxelize::SAMPLES_PER_EDGE,
        f.mesh.signed_volume(),
    );
    let vox_s = t.elapsed().as_secs_f64();
    let a = analyze::analyze_mesh(&f.design, &f.mesh, res).expect("FGL");
    let total = t.elapsed().as_secs_f64();
    let c = &a.results;
    println!(
        "| {spec} | voxel/{div} | {:.4} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.0} | {:.4e} |",
        fine.h,
        fine.num_elements(),
        solid.iter().filter(|s| **s).count(),
        c.dofs,
        c.cg_iterations,
        vox_s,
        c.solve_s,
        total - vox_s,
        vm_hwm_mb(),
        c.max_displacement_mm
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let num = |s: &String| s.parse::<f64>().expect("a number");
    match args.first().map(String::as_str) {
        Some("paper") => paper(args.get(1).map_or(10.0, num)),
        Some("convergence") => {
            let divs: Vec<f64> = args[2..].iter().map(num).collect();
            convergence(&args[1], &divs);
        }
        Some("one") => one(&args[1], num(&args[2])),
        Some("dump") => {
            // The FGL mesh as binary STL, for `fglc verify`.
            let f = fgl(&args[1], 10.0, vec![]);
            let mut out = Vec::new();
            fglc::mesh::io::write_stl_binary(&f.mesh, &mut out).expect("stl");
            std::fs::write(&args[2], out).expect("write");
            println!(
                "{} triangles, signed volume {:.4} mm³",
                f.mesh.triangles.len(),
                f.mesh.signed_volume()
            );
        }
        _ => {
            println!(
                "| spec | resolution | h mm | fine elements | solid | free DOFs | CG its | voxelize s | solver set-up + solve s | analyze_mesh s | VmHWM MB | max disp mm |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
            let exe = std::env::current_exe().expect("exe");
            for div in ["10", "20"] {
                let out = std::process::Command::new(&exe)
                    .args(["one", "cantilever", div])
                    .output()
                    .expect("child runs");
                print!("{}", String::from_utf8_lossy(&out.stdout));
                if !out.status.success() {
                    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
                }
            }
        }
    }
}
