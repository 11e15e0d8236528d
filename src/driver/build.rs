//! `fglc build SPEC [-o DIR] [--threads N] [--quiet]`: read → pipeline → emit → write, then a
//! short summary. Exit status per LANGUAGE.md §2: 0 built and verified; 1 built but
//! verification or a DFAM limit failed, or the grading was clamped (the outputs are still
//! written and the report says why); 2 spec error.
//!
//! The stages themselves are `pipeline::run`; this file only reads the spec, checks every
//! output path before any work (`output::resolve`, `Outputs::check`), turns the pipeline's
//! result into the report and the files, and lands them together (`output::Outputs`). A
//! spec error, a refused path or an estimate that does not fit writes nothing.

use super::output::{self, Outputs};
use super::progress::Bars;
use crate::cli::RunOptions;
use crate::diag::Failure;
use crate::emit::report::{LatticeReport, MeshReport, OptimizerReport, Report, Timings};
use crate::ir::{Design, Trim};
use crate::lattice::voidcut::VoidCutStats;
use crate::pipeline::{self, Built, Config};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The report type of a build: the verifier's own report, the analysis as JSON.
type BuildReport = Report<crate::verify::Report>;

pub fn build(spec: &Path, run: &RunOptions) -> Result<u8, Failure> {
    let t_total = Instant::now();
    let t = Instant::now();
    let (design, spans, src) = super::spec::load_design_with_spans(spec)?;
    let parse_s = t.elapsed().as_secs_f64();
    let targets = Targets::of(spec, run, &design)?;
    let bars = Bars::new(run.quiet);
    let config = Config {
        threads: super::threads(run),
        tolerance: None,
        memory_limit: super::io::memory_available(),
        observer: &bars,
    };
    let built = pipeline::run(&design, &spans, &config)
        .map_err(|e| Failure::in_source(e.into_diagnostics(&spans), src.clone()))?;
    let (report, written) = emit(&design, &built, &targets, parse_s, t_total)?;
    if !run.quiet {
        print!("{}", summary(&report, &built.assembly.void_cut, &written));
    }
    Ok(if built.passed() && !built.clamped() {
        0
    } else {
        1
    })
}

/// Every file a build writes, resolved inside the output folder and checked before any
/// work.
struct Targets {
    mesh: PathBuf,
    preview: Option<PathBuf>,
    density: Option<PathBuf>,
    report: PathBuf,
}

impl Targets {
    fn of(spec: &Path, run: &RunOptions, design: &Design) -> Result<Targets, Failure> {
        let dir = output::output_dir(spec, run.out_dir.as_deref())?;
        let out = &design.output;
        let at = |p: &Path, key: &str| output::resolve(&dir, p, key);
        let targets = Targets {
            mesh: at(&out.mesh, "mesh")?,
            preview: out
                .preview
                .as_deref()
                .map(|p| at(p, "preview"))
                .transpose()?,
            // The density field exists only when the optimizer runs.
            density: match design.optimize {
                Some(_) => out
                    .density
                    .as_deref()
                    .map(|p| at(p, "density"))
                    .transpose()?,
                None => None,
            },
            report: at(&out.report, "report")?,
        };
        let mut all = vec![targets.mesh.clone()];
        all.extend(targets.preview.iter().cloned());
        all.extend(targets.density.iter().cloned());
        all.push(targets.report.clone());
        Outputs::check(&all)?;
        Ok(targets)
    }
}

/// Stage every output, then land them together. Returns the report and the files in the
/// order written.
fn emit(
    design: &Design,
    built: &Built,
    targets: &Targets,
    parse_s: f64,
    t_total: Instant,
) -> Result<(BuildReport, Vec<PathBuf>), Failure> {
    let t = Instant::now();
    let mesh = &built.assembly.mesh;
    let mut out = Outputs::new();
    out.stage(&targets.mesh, |w| {
        crate::mesh::io::write_mesh(mesh, design.output.mesh_format, w)
    })?;
    if let Some(p) = &targets.preview {
        out.stage(p, |w| crate::emit::preview::write_preview(mesh, w))?;
    }
    if let (Some(p), Some(d)) = (&targets.density, &built.densities) {
        out.stage(p, |w| {
            crate::emit::vti::write_density(w, &design.grid, &d.rho, &design.voxels)
        })?;
    }
    let mut report = report(design, built);
    let stages = &built.timings;
    report.timings_s = Timings {
        parse: Some(parse_s),
        optimize: stages.optimize,
        grade: Some(stages.grade),
        cells: Some(stages.cells),
        lattice: Some(stages.lattice),
        verify: Some(stages.verify),
        analyze: stages.analyze,
        emit: Some(t.elapsed().as_secs_f64()),
        total: Some(t_total.elapsed().as_secs_f64()),
    };
    let json = report.to_json();
    out.stage(&targets.report, |w| w.write_all(json.as_bytes()))?;
    let written = out.commit()?;
    Ok((report, written))
}

/// The build report (LANGUAGE.md §3) of a pipeline result, timings left empty.
fn report(design: &Design, built: &Built) -> BuildReport {
    let mut r = Report::new(design.name.clone());
    r.optimizer = built.densities.as_ref().map(OptimizerReport::of);
    r.lattice = Some(lattice_report(design, built));
    r.mesh = Some(MeshReport::of(&built.assembly.mesh));
    r.verify = Some(built.verification.verify.clone());
    r.analyze = built
        .analysis
        .as_ref()
        .and_then(|a| serde_json::to_value(a).ok());
    r
}

fn lattice_report(design: &Design, built: &Built) -> LatticeReport {
    let (a, grading) = (&built.assembly, &built.grading);
    let h = design.grid.voxel;
    let cell_voxels = grading.central_cells();
    let range = grading.diameter_range();
    LatticeReport {
        central_cells: a.central_cells,
        connecting_cells: a.connecting_cells,
        volume_fraction: a.mesh.signed_volume() / (cell_voxels.max(1) as f64 * h * h * h),
        target_volume_fraction: grading.target_volume_fraction(),
        min_diameter_mm: range.map_or(0.0, |r| r.0),
        max_diameter_mm: range.map_or(0.0, |r| r.1),
        joint_offset_mm: Some(built.joint_offset),
        stubs: Some(a.stubs),
        joints: Some(a.joints),
        trimmed: Some(design.lattice.trim == Trim::Boundary),
        requested_volume_fraction: Some(grading.requested_volume_fraction),
        clamped_voxels: Some(grading.clamped_voxels),
        reachable_volume_fraction: Some([built.reach.0, built.reach.1]),
    }
}

/// The summary printed on stdout (without `--quiet`).
fn summary(r: &BuildReport, void_cut: &VoidCutStats, written: &[PathBuf]) -> String {
    let mut s = String::new();
    let passed = r.verify.as_ref().is_some_and(|v| v.passed);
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
        lattice_lines(&mut s, l, void_cut);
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
    if let Some(v) = &r.verify {
        verify_lines(&mut s, v);
    }
    time_line(&mut s, &r.timings_s);
    for p in written {
        let _ = writeln!(s, "  wrote            {}", p.display());
    }
    s
}

fn lattice_lines(s: &mut String, l: &LatticeReport, void_cut: &VoidCutStats) {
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

fn verify_lines(s: &mut String, v: &crate::verify::Report) {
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

fn time_line(s: &mut String, t: &Timings) {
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
}
