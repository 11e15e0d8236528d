//! Analysis benchmark and paper reproduction (harness = false). Every number in
//! docs/paper-reproduction.md comes from one of these commands:
//!
//! - `cargo bench --bench analyze` — example 1 (specs/cantilever.fgl): time (wall and
//!   CPU), peak memory (VmHWM), DOFs and CG iterations of the FGL's analysis with the
//!   partial-volume and the thresholded model at voxel/10 and voxel/20, each in a fresh child process so VmHWM is
//!   that run's own peak.
//! - `cargo bench --bench analyze -- paper [DIV]` — examples 1 and 2: optimize, build the
//!   FGL, analyse it with `compare = [uniform, optimized_uniform]` at voxel/DIV (default 10);
//!   prints each case's numbers and the `analyze` report object as JSON.
//! - `cargo bench --bench analyze -- convergence [specs A,B] [threshold DIV...] [pv DIV...]`
//!   — the convergence study as markdown tables (bench/convergence.sh): for each spec
//!   (default both examples) the FGL and the uniform lattice of the same mesh volume,
//!   analysed with each model at each voxel/DIV (default 10 15 20), one child process per
//!   solve (`case`), with DOFs, CG iterations, wall and CPU time, peak memory, and a
//!   Richardson estimate of the ratio.
//! - `cargo bench --bench analyze -- frame [A,B]` — only the frame model of the FGL's and
//!   the uniform lattice's skeletons (`analyze::frame`), the cross-check printed above each
//!   convergence table.
//! - `cargo bench --bench analyze -- one SPEC DIV [threshold|pv]` — the child run of the
//!   default mode (default model: `analyze::DEFAULT_MODEL`).
//! - `cargo bench --bench analyze -- dump SPEC FILE.stl` — write the FGL mesh.
//! - `cargo bench --bench analyze -- ccx SPEC DIV...` — hex8 against the analysis element
//!   at each voxel/DIV, errors against the CalculiX reference of bench/ccx (its finest
//!   mesh in bench/ccx/results/<design>.json).
//!
//! The shipped specs have no `analyze` block; these runs add
//! `analyze { resolution = voxel/DIV  compare = [uniform, optimized_uniform] }`.

mod common;

use common::{cpu_seconds, load_average_line, vm_hwm_mb};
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

struct Fgl {
    design: Design,
    fractions: Vec<Option<f64>>,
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
        fglc::optimize::optimize(&design, rayon::current_num_threads(), &mut |_, _| {})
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
        fractions,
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
        let r = analyze::run(
            &f.design,
            &f.mesh,
            f.rho.as_deref(),
            &f.builder,
            rayon::current_num_threads(),
        )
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

/// Raw little-endian dump of a mesh (counts, then f64 positions and u32 triangles): the
/// child runs of the convergence study read the exact parent mesh back.
fn write_mesh(mesh: &Mesh, path: &Path) {
    let mut b = Vec::with_capacity(16 + 24 * mesh.positions.len() + 12 * mesh.triangles.len());
    b.extend((mesh.positions.len() as u64).to_le_bytes());
    b.extend((mesh.triangles.len() as u64).to_le_bytes());
    for p in &mesh.positions {
        for c in p {
            b.extend(c.to_le_bytes());
        }
    }
    for t in &mesh.triangles {
        for v in t {
            b.extend(v.to_le_bytes());
        }
    }
    std::fs::write(path, b).expect("write mesh");
}

fn read_mesh(path: &Path) -> Mesh {
    let b = std::fs::read(path).expect("read mesh");
    let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap()) as usize;
    let (np, nt) = (u64_at(0), u64_at(8));
    let mut m = Mesh::new();
    let mut o = 16;
    for _ in 0..np {
        let mut p = [0.0; 3];
        for c in &mut p {
            *c = f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
            o += 8;
        }
        m.positions.push(p);
    }
    for _ in 0..nt {
        let mut t = [0u32; 3];
        for v in &mut t {
            *v = u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
            o += 4;
        }
        m.triangles.push(t);
    }
    m
}

fn model_of(name: &str) -> analyze::Model {
    match name {
        "threshold" => analyze::Model::Threshold,
        "pv" | "partial_volume" => analyze::Model::PartialVolume,
        _ => panic!("model {name}: threshold or pv"),
    }
}

/// Child of the convergence study: analyse one mesh with one model at voxel/DIV and print
/// one tab-separated line: max disp, compliance, voxel vf, dofs, cg, wall s, cpu s, VmHWM MB.
fn case(spec: &str, mesh: &Path, model: &str, div: f64) {
    let (design, _) = fglc::driver::spec::load_design(&spec_path(spec))
        .unwrap_or_else(|f| panic!("{spec}: {:?}", f.diagnostics));
    let mesh = read_mesh(mesh);
    let (t, c0) = (Instant::now(), cpu_seconds());
    let a = analyze::analyze_mesh_with(
        &design,
        &mesh,
        design.grid.voxel / div,
        model_of(model),
        rayon::current_num_threads(),
    )
    .unwrap_or_else(|d| panic!("analyze: {d:?}"));
    let r = &a.results;
    println!(
        "CASE\t{:.6e}\t{:.6e}\t{:.6}\t{}\t{}\t{:.2}\t{:.2}\t{:.0}\t{:.6e}\t{:.6e}",
        r.max_displacement_mm,
        r.compliance,
        r.voxel_volume_fraction,
        r.dofs,
        r.cg_iterations,
        t.elapsed().as_secs_f64(),
        cpu_seconds() - c0,
        vm_hwm_mb(),
        r.max_von_mises_mpa,
        r.von_mises_p99_mpa,
    );
}

struct Row {
    u: f64,
    c: f64,
    vvf: f64,
    dofs: usize,
    cg: usize,
    wall: f64,
    cpu: f64,
    mb: f64,
}

fn run_case(spec: &str, mesh: &Path, model: &str, div: f64) -> Row {
    let exe = std::env::current_exe().expect("exe");
    let out = std::process::Command::new(&exe)
        .args([
            "case",
            spec,
            mesh.to_str().expect("utf-8 path"),
            model,
            &div.to_string(),
        ])
        .output()
        .expect("child runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let Some(line) = text.lines().find(|l| l.starts_with("CASE\t")) else {
        panic!(
            "child {spec} {model} voxel/{div} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let f: Vec<&str> = line.split('\t').collect();
    let num = |i: usize| f[i].parse::<f64>().expect("number");
    Row {
        u: num(1),
        c: num(2),
        vvf: num(3),
        dofs: num(4) as usize,
        cg: num(5) as usize,
        wall: num(6),
        cpu: num(7),
        mb: num(8),
    }
}

/// Richardson extrapolation of the last three values of a sequence at element sizes `h`
/// (any refinement ratios): fit `q(h) = q0 + C hᵖ`, solve for p by bisection on the
/// ratio of differences. `None` when the last three are not monotone (no asymptotic
/// range) or the order leaves (0.3, 4).
fn richardson(h: &[f64], q: &[f64]) -> Option<(f64, f64)> {
    let n = q.len();
    if n < 3 {
        return None;
    }
    let (h1, h2, h3) = (h[n - 3], h[n - 2], h[n - 1]);
    let (q1, q2, q3) = (q[n - 3], q[n - 2], q[n - 1]);
    let (d12, d23) = (q1 - q2, q2 - q3);
    if d12 * d23 <= 0.0 {
        return None;
    }
    let target = d12 / d23;
    let g = |p: f64| (h1.powf(p) - h2.powf(p)) / (h2.powf(p) - h3.powf(p)) - target;
    let (mut lo, mut hi) = (0.3, 4.0);
    if g(lo) * g(hi) > 0.0 {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(lo) * g(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let p = 0.5 * (lo + hi);
    let c = d23 / (h2.powf(p) - h3.powf(p));
    Some((q3 - c * h3.powf(p), p))
}

/// The convergence study as markdown: per spec, the FGL and the uniform lattice of the same
/// mesh volume, each model, each voxel/DIV, one child process per solve (so VmHWM is that
/// solve's own peak). Arguments: `specs A,B`, then `MODEL DIV...` groups (`threshold 10 15
/// 20 pv 10 15 20 25 30`); divisors without a model apply to both models.
fn convergence(args: &[String]) {
    let mut specs = vec!["cantilever".to_string(), "cantilever_hole".to_string()];
    // (model, divisors) in the order given; a bare divisor list applies to both models.
    let mut plan: Vec<(String, Vec<f64>)> = Vec::new();
    let mut implicit = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "specs" => {
                specs = it
                    .next()
                    .expect("specs list")
                    .split(',')
                    .map(String::from)
                    .collect()
            }
            "threshold" | "pv" => {
                implicit = false;
                plan.push((a.clone(), Vec::new()))
            }
            // The frame model only (no voxel solves).
            "none" => plan.push(("none".into(), Vec::new())),
            d => {
                let d = d
                    .parse::<f64>()
                    .expect("a divisor, `threshold`, `pv` or `specs`");
                if plan.is_empty() {
                    implicit = true;
                    plan.push(("threshold".into(), Vec::new()));
                    plan.push(("pv".into(), Vec::new()));
                }
                let n = plan.len();
                if implicit {
                    plan[n - 2].1.push(d);
                }
                plan[n - 1].1.push(d);
            }
        }
    }
    let frame_only = plan.iter().any(|p| p.0 == "none");
    if !frame_only && (plan.is_empty() || plan.iter().all(|p| p.1.is_empty())) {
        plan = vec![
            ("threshold".into(), vec![10.0, 15.0, 20.0]),
            ("pv".into(), vec![10.0, 15.0, 20.0]),
        ];
    }
    let first_div = plan
        .iter()
        .find_map(|p| p.1.first().copied())
        .unwrap_or(10.0);
    let dir = std::env::temp_dir().join(format!("fglc-convergence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .is_some_and(|o| !o.stdout.is_empty());
    println!(
        "Convergence study, commit {commit}{}; load average at start {}.\n",
        if dirty {
            " (with uncommitted changes)"
        } else {
            ""
        },
        load_average_line()
    );
    for spec in &specs {
        let f = fgl(spec, first_div, vec![Compare::Uniform]);
        let cells: Vec<bool> = f
            .design
            .voxels
            .iter()
            .map(|k| *k != fglc::ir::VoxelKind::Void)
            .collect();
        let nref = cells.iter().filter(|c| **c).count();
        let reference = nref as f64 * f.design.grid.voxel.powi(3);
        let (umesh, ucell, matched) =
            analyze::match_volume(&f.builder, &cells, f.mesh.signed_volume(), reference, nref)
                .unwrap_or_else(|e| panic!("uniform: {e:?}"));
        let fpath = dir.join(format!("{spec}-fgl.mesh"));
        let upath = dir.join(format!("{spec}-uniform.mesh"));
        write_mesh(&f.mesh, &fpath);
        write_mesh(&umesh, &upath);
        println!(
            "### {spec}: FGL mesh volume {:.4} mm³ ({:.3} %), uniform {:.4} mm³ ({:.3} %, cell fraction {:.4}, matched {matched})\n",
            f.mesh.signed_volume(),
            100.0 * f.mesh.signed_volume() / reference,
            umesh.signed_volume(),
            100.0 * umesh.signed_volume() / reference,
            ucell
        );
        // The frame model of both skeletons (cheap: solved here, not in a child).
        let uniform_fractions: Vec<Option<f64>> =
            cells.iter().map(|&c| c.then_some(ucell)).collect();
        let frame = |fr: &[Option<f64>]| {
            let (_, sk) = f
                .builder
                .build_with_skeleton(fr)
                .unwrap_or_else(|e| panic!("skeleton: {e:?}"));
            let t = Instant::now();
            let r = analyze::frame::solve(
                &f.design.grid,
                &sk,
                &f.design.material,
                &f.design.supports,
                &f.design.loads,
            )
            .unwrap_or_else(|d| panic!("frame: {d:?}"));
            (r, t.elapsed().as_secs_f64())
        };
        let (fa, ta) = frame(&f.fractions);
        let (fb, tb) = frame(&uniform_fractions);
        println!(
            "Frame model of the skeletons (`analyze::frame`, Timoshenko beams, rigid joints): \
             FGL {:.4} mm, uniform {:.4} mm, FGL / uniform **{:.3}**; compliance {:.3} / {:.3} N·mm; \
             {} / {} beams, {} / {} DOFs, {} / {} CG iterations, {:.1} + {:.1} s.\n",
            fa.max_displacement_mm,
            fb.max_displacement_mm,
            fa.max_displacement_mm / fb.max_displacement_mm,
            fa.compliance,
            fb.compliance,
            fa.beams,
            fb.beams,
            fa.dofs,
            fb.dofs,
            fa.cg_iterations,
            fb.cg_iterations,
            ta,
            tb
        );
        if !frame_only {
            println!("| model | resolution | h, mm | FGL max disp., mm | uniform max disp., mm | FGL / uniform | FGL compliance | uniform compliance | FGL / uniform voxel vf | FGL free DOFs / CG | uniform free DOFs / CG | wall s (FGL + uniform) | CPU s | peak RSS MB |");
            println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        }
        let mut summary = Vec::new();
        for (model, divs) in &plan {
            if divs.is_empty() {
                continue;
            }
            let mut hs = Vec::new();
            let mut ratios = Vec::new();
            let mut fu = Vec::new();
            let mut uu = Vec::new();
            for &div in divs {
                let a = run_case(spec, &fpath, model, div);
                let b = run_case(spec, &upath, model, div);
                let h = f.design.grid.voxel / div;
                let ratio = a.u / b.u;
                println!(
                    "| {model} | voxel/{div} | {h:.4} | {:.4} | {:.4} | **{ratio:.3}** | {:.3} | {:.3} | {:.2} % / {:.2} % | {} / {} | {} / {} | {:.0} + {:.0} | {:.0} + {:.0} | {:.0} / {:.0} |",
                    a.u, b.u, a.c, b.c, 100.0 * a.vvf, 100.0 * b.vvf,
                    a.dofs, a.cg, b.dofs, b.cg, a.wall, b.wall, a.cpu, b.cpu, a.mb, b.mb
                );
                hs.push(h);
                ratios.push(ratio);
                fu.push(a.u);
                uu.push(b.u);
            }
            let n = ratios.len();
            let spread = if n >= 2 {
                (ratios[n - 1] - ratios[n - 2]).abs()
            } else {
                f64::NAN
            };
            // Richardson on the grids whose subdivision per voxel has the finest one's
            // parity: an even subdivision puts the cell centres on element corners, an
            // odd one inside elements, and the two families sit on different curves.
            let parity = |d: f64| (d.round() as i64) % 2;
            let last = parity(divs[n - 1]);
            let same: Vec<usize> = (0..n).filter(|&i| parity(divs[i]) == last).collect();
            let pick = |q: &[f64]| -> (Vec<f64>, Vec<f64>) {
                (
                    same.iter().map(|&i| hs[i]).collect(),
                    same.iter().map(|&i| q[i]).collect(),
                )
            };
            let rich = |q: &[f64]| {
                let (h, v) = pick(q);
                match richardson(&h, &v) {
                    Some((q0, p)) => format!("{q0:.4} (order {p:.2})"),
                    None => "– (fewer than three or not monotone)".to_string(),
                }
            };
            let used: Vec<String> = same.iter().map(|&i| format!("/{}", divs[i])).collect();
            summary.push(format!(
                "- {model}: FGL / uniform at the finest grid {:.3}, change over the last refinement {spread:.3}; \
                 Richardson on {}: ratio {}, FGL {}, uniform {}",
                ratios[n - 1],
                used.join(", "),
                rich(&ratios),
                rich(&fu),
                rich(&uu)
            ));
        }
        println!();
        for s in summary {
            println!("{s}");
        }
        println!();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn one(spec: &str, div: f64, model: analyze::Model) {
    let f = fgl(spec, div, vec![]);
    let res = f.design.grid.voxel / div;
    let fine = analyze::FineGrid::new(&f.design.grid, res).expect("grid");
    let (t, c0) = (Instant::now(), cpu_seconds());
    let material = match model {
        analyze::Model::Threshold => analyze::voxelize::voxelize_matched(
            &f.mesh,
            fine.grid,
            analyze::voxelize::SAMPLES_PER_EDGE,
            f.mesh.signed_volume(),
        )
        .iter()
        .filter(|s| **s)
        .count() as f64,
        analyze::Model::PartialVolume => analyze::voxelize::inside_fractions(
            &f.mesh,
            fine.grid,
            analyze::voxelize::FRACTION_LINES_PER_EDGE,
        )
        .iter()
        .filter(|x| **x >= analyze::model::MIN_FILL)
        .count() as f64,
    };
    let vox_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let a =
        analyze::analyze_mesh_with(&f.design, &f.mesh, res, model, rayon::current_num_threads())
            .expect("FGL");
    let total = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - c0;
    let c = &a.results;
    println!(
        "| {spec} | {model:?} | voxel/{div} | {:.4} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} | {:.4e} |",
        fine.h(),
        fine.grid.num_voxels(),
        material,
        c.dofs,
        c.cg_iterations,
        vox_s,
        c.solve_s,
        total,
        cpu,
        vm_hwm_mb(),
        c.max_displacement_mm
    );
}

/// `ccx SPEC DIV...`: the FGL of SPEC analysed with hex8 and with the analysis element at
/// each voxel/DIV, against the CalculiX reference in bench/ccx/results/<design>.json
/// (its finest mesh; bench/ccx/reference.py). One markdown row per run.
fn ccx(spec: &str, divs: &[f64]) {
    let f = fgl(spec, 10.0, vec![]);
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bench/ccx/results")
        .join(format!("{}.json", f.design.name));
    let reference: Option<serde_json::Value> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let finest = |key: &str| -> Option<f64> {
        let meshes = reference.as_ref()?.get("meshes")?.as_array()?;
        meshes.iter().rev().find_map(|m| m.get(key)?.as_f64())
    };
    let err = |v: f64, key: &str| {
        finest(key).map_or("–".to_string(), |r| {
            format!("{:+.2} %", 100.0 * (v / r - 1.0))
        })
    };
    println!("load average at start {}", load_average_line());
    println!(
        "reference (finest C3D10 mesh): max disp {:?} mm, compliance {:?} N·mm, p99 struts {:?} MPa",
        finest("max_displacement_mm"),
        finest("compliance"),
        finest("von_mises_p99_struts_mpa")
    );
    println!("| element | resolution | free DOFs | CG | max disp mm | err | compliance | err | p99 struts MPa | err | wall s | CPU s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for element in [
        fglc::fem::Element::Hex8,
        fglc::fem::Element::Hex8Incompatible,
    ] {
        for &div in divs {
            let (t, c0) = (Instant::now(), cpu_seconds());
            let res = f.design.grid.voxel / div;
            let a = analyze::analyze_mesh_element(
                &f.design,
                &f.mesh,
                res,
                analyze::DEFAULT_MODEL,
                element,
                rayon::current_num_threads(),
            )
            .expect("FGL");
            let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c0);
            let c = &a.results;
            println!(
                "| {element:?} | voxel/{div} | {} | {} | {:.5} | {} | {:.5} | {} | {:.2} | {} | {wall:.2} | {cpu:.2} |",
                c.dofs,
                c.cg_iterations,
                c.max_displacement_mm,
                err(c.max_displacement_mm, "max_displacement_mm"),
                c.compliance,
                err(c.compliance, "compliance"),
                c.von_mises_p99_struts_mpa,
                err(c.von_mises_p99_struts_mpa, "von_mises_p99_struts_mpa"),
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let num = |s: &String| s.parse::<f64>().expect("a number");
    match args.first().map(String::as_str) {
        Some("paper") => paper(args.get(1).map_or(10.0, num)),
        Some("convergence") => convergence(&args[1..]),
        Some("ccx") => ccx(&args[1], &args[2..].iter().map(num).collect::<Vec<_>>()),
        Some("frame") => convergence(&[
            "specs".to_string(),
            args.get(1)
                .cloned()
                .unwrap_or("cantilever,cantilever_hole".into()),
            "none".to_string(),
        ]),
        Some("case") => case(&args[1], Path::new(&args[2]), &args[3], num(&args[4])),
        Some("one") => one(
            &args[1],
            num(&args[2]),
            args.get(3).map_or(analyze::DEFAULT_MODEL, |m| model_of(m)),
        ),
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
            println!("load average at start {}\n", load_average_line());
            println!(
                "| spec | model | resolution | h mm | fine elements | material elements | free DOFs | CG its | voxelize s | solver set-up + solve s | analyze_mesh s | CPU s (voxelize + analyze_mesh) | VmHWM MB | max disp mm |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");

            let exe = std::env::current_exe().expect("exe");
            for (div, model) in [
                ("10", "pv"),
                ("20", "pv"),
                ("10", "threshold"),
                ("20", "threshold"),
            ] {
                let out = std::process::Command::new(&exe)
                    .args(["one", "cantilever", div, model])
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
