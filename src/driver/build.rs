//! `fglc build SPEC [-o DIR] [--threads N] [--quiet]`: the whole pipeline — parse → check →
//! optimize → grade → cells → lattice → verify → emit — then a short summary. Exit status
//! per LANGUAGE.md §2: 0 built and verified; 1 built but verification or a DFAM limit
//! failed (the outputs are still written and the report says why); 2 spec error.
//!
//! This is the only place that sequences the stages and touches files; every stage it
//! calls is a function from plain data to plain data. All outputs go through
//! `io::write_atomic`. Progress bars (indicatif) draw on stderr only when it is a terminal
//! and `--quiet` is not given; the summary goes to stdout unless `--quiet`.

use super::io::write_atomic;
use crate::cell::map::VolumeFractionMap;
use crate::cli::RunOptions;
use crate::diag::{Diagnostic, Failure, SourceFile};
use crate::emit::report::{LatticeReport, MeshReport, OptimizerReport, Report};
use crate::ir::{Design, Grading, Trim};
use crate::lattice::assemble::{self, Assembly, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::verify::{DfamResult, Verification};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn build(spec: &Path, run: &RunOptions) -> Result<u8, Failure> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = run.threads {
        pool = pool.num_threads(n as usize);
    }
    let pool = pool.build().map_err(|e| {
        Failure::input(
            Diagnostic::error(
                "fgl::cli::threads",
                format!("cannot start the worker threads: {e}"),
            )
            .with_help("try a smaller `--threads`"),
        )
    })?;
    pool.install(|| run_build(spec, run))
}

/// A progress bar that exists only when someone can see it.
struct Progress {
    enabled: bool,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        Progress {
            enabled: !quiet && std::io::stderr().is_terminal(),
        }
    }
    fn bar(&self, len: u64, what: &str) -> ProgressBar {
        if !self.enabled {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{prefix:>10} [{bar:40}] {pos}/{len} {msg} ({elapsed})")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(what.to_string());
        bar
    }
}

/// Where an output goes: relative paths against `-o DIR` if given, else the spec's folder.
fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// DFAM strut-diameter limits checked on the lattice's diameters (a bare mesh cannot show
/// them): every strut of the lattice has a central cell's diameter or a node's, which is
/// a mean of central diameters, so the central range bounds them all.
fn strut_limits(design: &Design, grading: &VoxelGrading) -> Vec<DfamResult> {
    let mut out = Vec::new();
    let Some((lo, hi)) = grading.diameter_range() else {
        return out;
    };
    if let Some(min) = design.dfam.min_strut_diameter {
        out.push(DfamResult {
            limit: "min_strut_diameter".into(),
            passed: lo >= min,
            detail: format!("thinnest strut {lo:.4} mm, limit {min} mm"),
        });
    }
    if let Some(max) = design.dfam.max_strut_diameter {
        out.push(DfamResult {
            limit: "max_strut_diameter".into(),
            passed: hi <= max,
            detail: format!("thickest strut {hi:.4} mm, limit {max} mm"),
        });
    }
    out
}

fn in_source(diags: Vec<Diagnostic>, src: &SourceFile) -> Failure {
    Failure::in_source(diags, src.clone())
}

fn run_build(spec_path: &Path, run: &RunOptions) -> Result<u8, Failure> {
    let t_total = Instant::now();
    let progress = Progress::new(run.quiet);
    let mut timings = crate::emit::report::Timings::default();

    // parse → check
    let t = Instant::now();
    let (design, spans, src) = super::spec::load_design_with_spans(spec_path)?;
    timings.parse = Some(t.elapsed().as_secs_f64());
    let mut report: Report<crate::verify::Report> = Report::new(design.name.clone());

    // optimize
    let mut densities = None;
    if design.optimize.is_some() {
        let t = Instant::now();
        let max_it = design.optimize.map_or(0, |o| o.max_iterations) as u64;
        let bar = progress.bar(max_it, "optimize");
        let d = crate::optimize::optimize(&design, rayon::current_num_threads(), &mut |it, rec| {
            bar.set_position(it as u64);
            bar.set_message(format!(
                "compliance {:.4e}, change {:.4}",
                rec.compliance, rec.change
            ));
        })
        .map_err(|e| in_source(e, &src))?;
        bar.finish_and_clear();
        report.optimizer = Some(OptimizerReport {
            iterations: d.iterations,
            compliance: d.compliance,
            volume_fraction: d.volume_fraction,
            converged: d.converged,
        });
        timings.optimize = Some(t.elapsed().as_secs_f64());
        densities = Some(d);
    }

    // grade: the measured map, the pre-geometry DFAM checks, δ, diameters per voxel.
    let t = Instant::now();
    let lat = design.lattice;
    let h = design.grid.voxel;
    let map = VolumeFractionMap::new(h, lat.sides, lat.tolerance)
        .map_err(|e| in_source(vec![e.to_diagnostic()], &src))?;
    // Fractions beyond the cell's reach are built at the nearest reachable one (and the
    // run says so and exits 1); the DFAM strut limits are checked on what is built.
    // The top of the range is the diameter whose node and joint exactly fill half a
    // half-diagonal; stay a hair inside it so the lattice keeps its fit margin there.
    let reach = {
        let (lo, hi) = map.vf_range();
        (lo, lo.max(hi * (1.0 - 1e-6)))
    };
    let built_diameter = |f: f64| map.diameter(f.clamp(reach.0, reach.1)).unwrap_or(f64::NAN);
    let dfam_errors = crate::lower::check_dfam_against_map(&design, &spans, &built_diameter);
    if !dfam_errors.is_empty() {
        return Err(in_source(dfam_errors, &src));
    }
    let rho = densities.as_ref().map(|d| d.rho.as_slice());
    let grading = grade::grade(
        &design.grid,
        &design.voxels,
        &lat.grading,
        if matches!(lat.grading, Grading::Density { .. }) {
            rho
        } else {
            None
        },
        reach,
        &|f| map.diameter(f).ok(),
    )
    .map_err(|e| in_source(vec![e], &src))?;
    let joint_offset = assemble::joint_offset(&design.grid, &grading, lat.sides).map_err(|e| {
        let e = match spans.grading_max {
            Some(s) => e.with_label(s, "maps to the largest strut"),
            None => e,
        };
        in_source(vec![e], &src)
    })?;
    timings.grade = Some(t.elapsed().as_secs_f64());

    // cells → lattice
    let t = Instant::now();
    let ncells = grading.central_cells() + grading.connecting_cells();
    let bar = progress.bar(ncells as u64, "cells");
    let params = LatticeParams {
        sides: lat.sides,
        tolerance: lat.tolerance,
        trim: lat.trim,
        joint_offset,
    };
    let Assembly {
        mesh,
        skeleton: _,
        central_cells,
        connecting_cells,
        joints,
        stubs,
        cells_s,
        void_cut,
        ..
    } = assemble::assemble(&design.grid, &grading, &params, &|k| {
        bar.set_position(k as u64)
    })
    .map_err(|e| in_source(e, &src))?;
    bar.finish_and_clear();
    let lattice_s = t.elapsed().as_secs_f64();
    timings.cells = Some(cells_s);
    timings.lattice = Some((lattice_s - cells_s).max(0.0));
    let cell_voxels = grading.central_cells();
    let volume = mesh.signed_volume();
    let lattice_report = LatticeReport {
        central_cells,
        connecting_cells,
        volume_fraction: volume / (cell_voxels.max(1) as f64 * h * h * h),
        target_volume_fraction: grading.target_volume_fraction(),
        min_diameter_mm: grading.diameter_range().map_or(0.0, |r| r.0),
        max_diameter_mm: grading.diameter_range().map_or(0.0, |r| r.1),
        joint_offset_mm: Some(joint_offset),
        stubs: Some(stubs),
        joints: Some(joints),
        trimmed: Some(lat.trim == Trim::Boundary),
        requested_volume_fraction: Some(grading.requested_volume_fraction),
        clamped_voxels: Some(grading.clamped_voxels),
        reachable_volume_fraction: Some([reach.0, reach.1]),
    };
    let clamped = grading.clamped_voxels > 0;

    // verify (+ the strut limits the lattice knows)
    let t = Instant::now();
    let bar = progress.bar(1, "verify");
    let Verification { verify: mut vr, .. } = crate::verify::verify(&mesh, Some(&design.dfam));
    bar.finish_and_clear();
    let limits = strut_limits(&design, &grading);
    if limits.iter().any(|r| !r.passed) {
        vr.passed = false;
    }
    vr.dfam.extend(limits);
    timings.verify = Some(t.elapsed().as_secs_f64());

    // analyze (wired by the analysis helper, issue 7): the FE check of the finished lattice
    // and the comparison lattices the spec's `analyze` block asks for.
    if design.analyze.is_some() {
        let t = Instant::now();
        let bar = progress.bar(1, "analyze");
        let builder = crate::analyze::lattice::CellLattice::with_map(&design, map.clone());
        let rho = densities.as_ref().map(|d| d.rho.as_slice());
        let results =
            crate::analyze::run(&design, &mesh, rho, &builder, rayon::current_num_threads())
                .map_err(|e| in_source(e, &src))?;
        bar.finish_and_clear();
        report.analyze = results.and_then(|r| serde_json::to_value(r).ok());
        timings.analyze = Some(t.elapsed().as_secs_f64());
    }

    // emit
    let t = Instant::now();
    let base = match &run.out_dir {
        Some(d) => {
            std::fs::create_dir_all(d).map_err(|e| {
                Failure::input(
                    Diagnostic::error(
                        "fgl::io::unwritable",
                        format!("cannot create the output folder `{}`: {e}", d.display()),
                    )
                    .with_help("check the path and its permissions"),
                )
            })?;
            d.clone()
        }
        None => spec_path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    let out = &design.output;
    let mut written: Vec<PathBuf> = Vec::new();
    let mesh_path = resolve(&base, &out.mesh);
    write_atomic(&mesh_path, |w| {
        crate::mesh::io::write_mesh(&mesh, out.mesh_format, w)
    })?;
    written.push(mesh_path);
    if let Some(p) = &out.preview {
        let p = resolve(&base, p);
        write_atomic(&p, |w| crate::emit::preview::write_preview(&mesh, w))?;
        written.push(p);
    }
    if let (Some(p), Some(d)) = (&out.density, &densities) {
        let p = resolve(&base, p);
        write_atomic(&p, |w| {
            crate::emit::vti::write_density(w, &design.grid, &d.rho, &design.voxels)
        })?;
        written.push(p);
    }
    let passed = vr.passed;
    report.lattice = Some(lattice_report);
    report.mesh = Some(MeshReport::of(&mesh));
    report.verify = Some(vr);
    timings.emit = Some(t.elapsed().as_secs_f64());
    timings.total = Some(t_total.elapsed().as_secs_f64());
    report.timings_s = timings;
    let report_path = resolve(&base, &out.report);
    let json = report.to_json();
    write_atomic(&report_path, |w| w.write_all(json.as_bytes()))?;
    written.push(report_path);

    if !run.quiet {
        print!("{}", summary(&report, &void_cut, &written));
    }
    Ok(if passed && !clamped { 0 } else { 1 })
}

fn summary(
    r: &Report<crate::verify::Report>,
    void_cut: &crate::lattice::voidcut::VoidCutStats,
    written: &[PathBuf],
) -> String {
    let mut s = String::new();
    let v = r.verify.as_ref();
    let passed = v.is_some_and(|v| v.passed);
    let clamped = r
        .lattice
        .as_ref()
        .and_then(|l| l.clamped_voxels)
        .unwrap_or(0)
        > 0;
    let _ = writeln!(
        s,
        "fglc build {}: {}",
        r.design,
        match (passed, clamped) {
            (true, false) => "built and verified",
            (true, true) => "built and verified, but the grading was clamped (see WARNING)",
            (false, _) => "built, but verification FAILED",
        }
    );
    if let Some(l) = &r.lattice {
        let _ = writeln!(
            s,
            "  cells            {} central + {} connecting, {} joints, {} stubs, joint offset {:.4} mm",
            l.central_cells,
            l.connecting_cells,
            l.joints.unwrap_or(0),
            l.stubs.unwrap_or(0),
            l.joint_offset_mm.unwrap_or(0.0)
        );
        if void_cut.cut_cells + void_cut.uncut > 0 {
            let _ = writeln!(
                s,
                "  void faces       {} connecting cells cut flush ({} cap triangles), {} kept whole, {} void octants kept for a manifold part",
                void_cut.cut_cells,
                void_cut.cap_triangles,
                void_cut.uncut,
                void_cut.octants_kept_for_manifold
            );
        }
        let _ = writeln!(
            s,
            "  volume fraction  {:.2} % achieved, {:.2} % target (strut diameters {:.4}–{:.4} mm)",
            100.0 * l.volume_fraction,
            100.0 * l.target_volume_fraction,
            l.min_diameter_mm,
            l.max_diameter_mm
        );
        if let (Some(n), Some(req), Some(reach)) = (
            l.clamped_voxels,
            l.requested_volume_fraction,
            l.reachable_volume_fraction,
        ) {
            if n > 0 {
                let _ = writeln!(
                    s,
                    "  WARNING          {n} cells asked for a volume fraction outside {:.2}–{:.2} %, what a BCC cell of this voxel size reaches, and were built at the nearest; the spec asked for {:.2} % on average",
                    100.0 * reach[0],
                    100.0 * reach[1],
                    100.0 * req
                );
            }
        }
    }
    if let Some(o) = &r.optimizer {
        let _ = writeln!(
            s,
            "  optimizer        {} iterations, compliance {:.6e} N·mm, mean density {:.2} %{}",
            o.iterations,
            o.compliance,
            100.0 * o.volume_fraction,
            if o.converged { "" } else { " (not converged)" }
        );
    }
    if let Some(m) = &r.mesh {
        let _ = writeln!(
            s,
            "  mesh             {} triangles, {} vertices, volume {:.4} mm3, area {:.4} mm2",
            m.triangles, m.vertices, m.volume_mm3, m.area_mm2
        );
    }
    if let Some(v) = v {
        let _ = writeln!(
            s,
            "  verify           {}: watertight {}, oriented {}, outward {}, {} self-intersections, {} component(s), max crease {:.1}°",
            if v.passed { "passed" } else { "FAILED" },
            v.watertight,
            v.consistently_oriented,
            v.outward,
            v.self_intersections,
            v.components,
            v.max_crease_deg
        );
        for d in &v.dfam {
            let _ = writeln!(
                s,
                "    dfam {:<22} {} — {}",
                d.limit,
                if d.passed { "ok" } else { "FAILED" },
                d.detail
            );
        }
    }
    let t = &r.timings_s;
    let mut parts = Vec::new();
    for (name, v) in [
        ("parse", t.parse),
        ("optimize", t.optimize),
        ("grade", t.grade),
        ("cells", t.cells),
        ("lattice", t.lattice),
        ("verify", t.verify),
        ("emit", t.emit),
        ("total", t.total),
    ] {
        if let Some(v) = v {
            parts.push(format!("{name} {v:.2} s"));
        }
    }
    let _ = writeln!(s, "  time             {}", parts.join(", "));
    for p in written {
        let _ = writeln!(s, "  wrote            {}", p.display());
    }
    s
}
