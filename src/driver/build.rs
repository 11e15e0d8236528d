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
use super::progress::{Bars, Counting};
use crate::cli::RunOptions;
use crate::diag::Failure;
use crate::emit::preview;
use crate::emit::report::{LatticeReport, MeshReport, OptimizerReport, Report, Timings};
use crate::ir::{Design, Trim};
use crate::lattice::voidcut::VoidCutStats;
use crate::pipeline::{self, estimate, Built, Config, Observer, Stage};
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
    let targets = Targets::of(spec, run.out_dir.as_deref(), &design)?;
    let bars = Bars::new(run.quiet);
    let config = Config {
        threads: super::threads(run),
        tolerance: None,
        memory_limit: super::io::memory_available(),
        observer: &bars,
    };
    let built = pipeline::run(&design, &spans, &config)
        .map_err(|e| Failure::in_source(e.into_diagnostics(&spans), src.clone()))?;
    let (report, written) = emit(&design, &built, &targets, &bars, parse_s, t_total)?;
    if run.quiet {
        // No summary, but a failure still says why, one line per failed check.
        for line in failure_lines(&report) {
            eprintln!("fglc build {}: {line}", report.design);
        }
    } else {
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
pub struct Targets {
    mesh: PathBuf,
    preview: Option<PathBuf>,
    /// The optimizer's density as a picture, beside the preview (`<preview>.density.png`)
    /// when both the preview and the density field are asked for.
    density_preview: Option<PathBuf>,
    density: Option<PathBuf>,
    skeleton: Option<PathBuf>,
    report: PathBuf,
}

impl Targets {
    /// Resolve and check every output of `design` for a spec at `spec` (outputs in
    /// `out_dir`, else the spec's folder): `fglc check` and `fglc build` both refuse a
    /// path that cannot be written before any work.
    pub fn of(spec: &Path, out_dir: Option<&Path>, design: &Design) -> Result<Targets, Failure> {
        let dir = output::output_dir(spec, out_dir)?;
        let out = &design.output;
        let at = |p: &Path, key: &str| output::resolve(&dir, p, key);
        let opt = |p: &Option<PathBuf>, key: &str| p.as_deref().map(|p| at(p, key)).transpose();
        let preview = opt(&out.preview, "preview")?;
        // The density field exists only when the optimizer runs.
        let density = match design.optimize {
            Some(_) => opt(&out.density, "density")?,
            None => None,
        };
        let density_preview = match (&preview, &density) {
            (Some(p), Some(_)) => Some(density_preview_path(p)),
            _ => None,
        };
        let targets = Targets {
            mesh: at(&out.mesh, "mesh")?,
            preview,
            density_preview,
            density,
            skeleton: opt(&out.skeleton, "skeleton")?,
            report: at(&out.report, "report")?,
        };
        Outputs::check(&targets.all())?;
        Ok(targets)
    }

    fn all(&self) -> Vec<PathBuf> {
        let mut all = vec![self.mesh.clone()];
        for p in [
            &self.preview,
            &self.density_preview,
            &self.density,
            &self.skeleton,
        ]
        .into_iter()
        .flatten()
        {
            all.push(p.clone());
        }
        all.push(self.report.clone());
        all
    }
}

/// `part.png` → `part.density.png`, in the same folder.
fn density_preview_path(preview: &Path) -> PathBuf {
    let stem = preview
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    preview.with_file_name(format!("{stem}.density.png"))
}

/// Stage every output, then land them together. Returns the report and the files in the
/// order written. Each file's bytes are counted into the `emit` progress bar.
fn emit(
    design: &Design,
    built: &Built,
    targets: &Targets,
    observer: &dyn Observer,
    parse_s: f64,
    t_total: Instant,
) -> Result<(BuildReport, Vec<PathBuf>), Failure> {
    let t = Instant::now();
    let mesh = &built.assembly.mesh;
    let name = |p: &Path| {
        p.file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut out = Outputs::new();
    let format = design.output.mesh_format;
    let mesh_bytes = estimate::file_bytes(
        format,
        mesh.triangles.len() as u64,
        mesh.positions.len() as u64,
    );
    let note = name(&targets.mesh);
    out.stage(&targets.mesh, |w| {
        let mut w = Counting::new(w, observer, mesh_bytes, &note);
        crate::mesh::io::write_mesh(mesh, format, &mut w)
    })?;
    if let Some(p) = &targets.preview {
        let note = name(p);
        observer.progress(Stage::Emit, 0, 0, &format!("rendering {note}"));
        let scene =
            preview::Scene::of_build(design, built.lattice_design(design), &built.grading, mesh);
        out.stage(p, |w| preview::write_preview(&scene, w))?;
    }
    if let (Some(p), Some(d)) = (&targets.density_preview, &built.densities) {
        out.stage(p, |w| {
            preview::write_density_preview(&design.grid, &d.rho, &design.voxels, w)
        })?;
    }
    if let (Some(p), Some(d)) = (&targets.density, &built.densities) {
        let note = name(p);
        out.stage(p, |w| {
            // About 18 bytes a number, six numbers a voxel (more with `analyze`).
            let guess = 18 * 6 * design.grid.num_voxels() as u64;
            let mut w = Counting::new(w, observer, guess, &note);
            write_vti(&mut w, design, built, &d.rho)
        })?;
    }
    if let Some(p) = &targets.skeleton {
        let note = name(p);
        observer.progress(Stage::Emit, 0, 0, &format!("skeleton {note}"));
        let skeleton = built.skeleton(design);
        out.stage(p, |w| {
            crate::emit::beam3mf::write_beam_3mf(&skeleton, &design.name, w)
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
    observer.finished(Stage::Emit);
    Ok((report, written))
}

/// The build's VTI: the optimizer's density and the voxel kinds (the bytes `fglc
/// optimize` writes), then the lattice's cell volume fraction and strut diameter per
/// voxel (0 where a voxel has no cell), then, with `analyze`, the displacement per node
/// and the von Mises stress per voxel.
fn write_vti(
    w: &mut dyn std::io::Write,
    design: &Design,
    built: &Built,
    rho: &[f64],
) -> std::io::Result<()> {
    use crate::emit::vti::{kind_field, write_fields, Field, Values};
    let g = &built.grading;
    // Per voxel: its cell's value (a cell of several voxels gives each of them its own).
    let flat = |v: &[Option<f64>]| -> Vec<f64> {
        match &built.cells {
            Some(c) => crate::lattice::cells::on_voxels(design, c, v)
                .into_iter()
                .map(|x| x.flatten().unwrap_or(0.0))
                .collect(),
            None => v.iter().map(|x| x.unwrap_or(0.0)).collect(),
        }
    };
    let (fraction, diameter) = (flat(&g.volume_fraction), flat(&g.diameter));
    let mut cells = vec![
        Field::scalar("density", rho),
        kind_field(&design.voxels),
        Field::scalar("cell_volume_fraction", &fraction),
        Field::scalar("strut_diameter_mm", &diameter),
    ];
    let mut points = Vec::new();
    let displacement: Vec<f64>;
    if let Some(f) = &built.fields {
        displacement = f.displacement.iter().flatten().copied().collect();
        points.push(Field {
            name: "displacement_mm",
            components: 3,
            values: Values::Float64(&displacement),
        });
        cells.push(Field::scalar("von_mises_mean_mpa", &f.von_mises_mean));
        cells.push(Field::scalar("von_mises_max_mpa", &f.von_mises_max));
    }
    write_fields(w, &design.grid, &points, &cells)
}

/// The build report (LANGUAGE.md §3) of a pipeline result, timings left empty.
fn report(design: &Design, built: &Built) -> BuildReport {
    let mut r = Report::new(design.name.clone());
    r.optimizer = built
        .densities
        .as_ref()
        .map(|d| OptimizerReport::of(d, &design.cases));
    r.body = design.part.as_ref().and_then(|p| p.body.as_ref()).map(|b| {
        let mut m = b.mesh.clone();
        crate::pipeline::body::moved(&mut m, design.origin);
        crate::emit::report::BodyReport {
            file: b.file.clone(),
            mesh: MeshReport::of(&m),
            verify: crate::verify::verify(&m, None).verify,
        }
    });
    r.lattice = Some(lattice_report(design, built));
    r.mesh = Some(MeshReport::of(&built.assembly.mesh));
    r.verify = Some(built.verification.verify.clone());
    r.analyze = built
        .analysis
        .as_ref()
        .and_then(|a| serde_json::to_value(a).ok());
    r
}

/// The report's `lattice`. Both fractions are over the design space's voxels (LANGUAGE.md
/// §3): with cells of several voxels, each voxel counts at its cell's fraction.
fn lattice_report(design: &Design, built: &Built) -> LatticeReport {
    let (a, grading) = (&built.assembly, &built.grading);
    let h = design.grid.voxel;
    let range = grading.diameter_range();
    let (cell_voxels, target) = match &built.cells {
        Some(c) => {
            let per_voxel = crate::lattice::cells::on_voxels(design, c, &grading.volume_fraction);
            let kept: Vec<f64> = per_voxel
                .iter()
                .zip(&design.voxels)
                .filter(|(_, k)| **k != crate::ir::VoxelKind::Void)
                .filter_map(|(f, _)| f.flatten())
                .collect();
            let mean = kept.iter().sum::<f64>() / kept.len().max(1) as f64;
            (kept.len(), mean)
        }
        None => (grading.central_cells(), grading.target_volume_fraction()),
    };
    let body = built.body.as_ref();
    let (volume_fraction, target) = match body {
        Some(b) => (
            a.mesh.signed_volume() / b.design_volume.max(f64::MIN_POSITIVE),
            b.target_volume_fraction(),
        ),
        None => (
            a.mesh.signed_volume() / (cell_voxels.max(1) as f64 * h * h * h),
            target,
        ),
    };
    LatticeReport {
        central_cells: a.central_cells,
        connecting_cells: a.connecting_cells,
        volume_fraction,
        target_volume_fraction: target,
        min_diameter_mm: range.map_or(0.0, |r| r.0),
        max_diameter_mm: range.map_or(0.0, |r| r.1),
        joint_offset_mm: Some(built.joint_offset),
        stubs: body.is_none().then_some(a.stubs),
        joints: body.is_none().then_some(a.joints),
        trimmed: Some(design.lattice.trim == Trim::Boundary),
        requested_volume_fraction: Some(grading.requested_volume_fraction),
        clamped_voxels: Some(grading.clamped_voxels),
        reachable_volume_fraction: Some([built.reach.0, built.reach.1]),
        design_space_mm3: body.map(|b| b.design_volume),
        solid_mm3: body.map(|b| b.solid_volume),
        cut_cells: body.map(|b| b.cut_cells),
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
    if let Some(a) = &r.analyze {
        analyze_lines(&mut s, a, r.lattice.as_ref().map(|l| l.volume_fraction));
    }
    time_line(&mut s, &r.timings_s);
    for p in written {
        let _ = writeln!(s, "  wrote            {}", p.display());
    }
    s
}

fn lattice_lines(s: &mut String, l: &LatticeReport, void_cut: &VoidCutStats) {
    match (l.cut_cells, l.design_space_mm3) {
        (Some(cut), Some(v)) => {
            let _ = writeln!(
                s,
                "  cells            {} central + {} connecting, {cut} cut by the part's surfaces, joint offset {:.4} mm",
                l.central_cells,
                l.connecting_cells,
                l.joint_offset_mm.unwrap_or(0.0)
            );
            let _ = writeln!(
                s,
                "  design space     {v:.3} mm3, of which {:.3} mm3 solid (solid regions and skin)",
                l.solid_mm3.unwrap_or(0.0)
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "  cells            {} central + {} connecting, {} joints, {} stubs, joint offset {:.4} mm",
                l.central_cells,
                l.connecting_cells,
                l.joints.unwrap_or(0),
                l.stubs.unwrap_or(0),
                l.joint_offset_mm.unwrap_or(0.0)
            );
        }
    }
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
                "  WARNING          {n} cells asked for a volume fraction outside {:.2}–{:.2} %, what the lattice's cell type reaches at this voxel size, and were built at the nearest; the spec asked for {:.2} % on average",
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
        let _ = writeln!(s, "    {}", d.line());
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
        ("analyze", t.analyze),
        ("emit", t.emit),
        ("total", t.total),
    ] {
        if let Some(v) = v {
            parts.push(format!("{name} {v:.2} s"));
        }
    }
    let _ = writeln!(s, "  time             {}", parts.join(", "));
}

/// A number of the analysis' JSON object, by key.
fn num(v: &serde_json::Value, key: &str) -> Option<f64> {
    v.get(key).and_then(serde_json::Value::as_f64)
}

/// The analysis' key figures: the lattice's, then each comparison's, and a WARNING for a
/// comparison that could not be built at the lattice's volume. Read from the report's
/// `analyze` object by key, so the summary follows what the analysis reports.
fn analyze_lines(s: &mut String, a: &serde_json::Value, fgl_fraction: Option<f64>) {
    let figures = |v: &serde_json::Value| {
        let mut parts = Vec::new();
        if let Some(u) = num(v, "max_displacement_mm") {
            parts.push(format!("max displacement {u:.5} mm"));
        }
        if let Some(m) = num(v, "max_von_mises_mpa") {
            parts.push(format!("max von Mises {m:.2} MPa"));
        }
        if let Some(c) = num(v, "compliance") {
            parts.push(format!("compliance {c:.5} N·mm"));
        }
        parts.join(", ")
    };
    let mut head = figures(a);
    if let (Some(h), Some(n)) = (
        num(a, "element_size_mm"),
        a.get("elements").and_then(serde_json::Value::as_u64),
    ) {
        head.push_str(&format!(" ({n} elements of {h} mm)"));
    }
    let _ = writeln!(s, "  analyze          {head}");
    if let Some(line) = estimate_line(a) {
        let _ = writeln!(s, "    error estimate   {line}");
    }
    if let Some(cases) = a.get("cases").and_then(serde_json::Value::as_object) {
        for (name, c) in cases {
            let _ = writeln!(s, "    case {name:<13} {}", figures(c));
        }
    }
    for key in ["uniform", "optimized_uniform"] {
        let Some(c) = a.get(key) else { continue };
        let mut line = figures(c);
        if let Some(f) = num(c, "volume_fraction") {
            line = format!("volume fraction {:.2} %, {line}", 100.0 * f);
        }
        if let Some(r) = num(c, "displacement_ratio") {
            line.push_str(&format!("; displacement {r:.3}× the graded lattice's"));
        }
        let _ = writeln!(s, "    {key:<18} {line}");
        if c.get("volume_matched") == Some(&serde_json::Value::Bool(false)) {
            let _ = writeln!(s, "  WARNING          {}", unmatched(key, c, fgl_fraction));
        }
    }
}

/// The analysis' own error estimate (`analyze::estimate`), in one line; `None` without
/// one.
fn estimate_line(a: &serde_json::Value) -> Option<String> {
    let e = a.get("error_estimate")?;
    let pct = |key: &str| {
        let x = e.get(key)?;
        let r = num(x, "relative_error")?;
        let trusted = x.get("monotone") == Some(&serde_json::Value::Bool(true));
        Some(format!(
            "±{:.1} %{}",
            100.0 * r,
            if trusted { "" } else { " (not converging)" }
        ))
    };
    Some(format!(
        "max displacement {}, compliance {}, p99 von Mises of the struts {:.2} MPa {} \
         (extrapolated from {} and {} mm elements)",
        pct("max_displacement")?,
        pct("compliance")?,
        num(a, "von_mises_p99_struts_mpa")?,
        pct("von_mises_p99_struts")?,
        num(a, "element_size_mm")?,
        num(e, "refined_element_size_mm")?
    ))
}

/// Why a comparison is not at equal volume, in one sentence.
fn unmatched(key: &str, c: &serde_json::Value, fgl_fraction: Option<f64>) -> String {
    let pct = |f: Option<f64>| f.map_or("?".to_string(), |f| format!("{:.2} %", 100.0 * f));
    format!(
        "`{key}` could not reach the graded lattice's volume: {} against {} (its cells at \
         {}, as far as the cell reaches); it is not an equal-volume comparison",
        pct(num(c, "volume_fraction")),
        pct(fgl_fraction),
        pct(num(c, "cell_volume_fraction"))
    )
}

/// One line per reason the build exits 1 (failed checks, a clamped grading), for stderr
/// under `--quiet`; empty when the build passed.
fn failure_lines(r: &BuildReport) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(v) = &r.verify {
        if !v.watertight {
            out.push(format!(
                "verify FAILED: not watertight ({} boundary edges, {} non-manifold edges, {} non-manifold vertices)",
                v.boundary_edges, v.nonmanifold_edges, v.nonmanifold_vertices
            ));
        }
        if v.watertight && !v.consistently_oriented {
            out.push("verify FAILED: not consistently oriented".to_string());
        }
        if v.watertight && v.consistently_oriented && !v.outward {
            out.push("verify FAILED: oriented inward (negative volume)".to_string());
        }
        if v.self_intersections > 0 {
            out.push(format!(
                "verify FAILED: {} self-intersecting triangle pairs",
                v.self_intersections
            ));
        }
        if v.degenerate_triangles > 0 {
            out.push(format!(
                "verify FAILED: {} degenerate triangles",
                v.degenerate_triangles
            ));
        }
        if v.watertight && v.solids != 1 {
            out.push(format!(
                "verify FAILED: {} solids, not one (shells not inside another)",
                v.solids
            ));
        }
        for d in v.dfam.iter().filter(|d| !d.passed) {
            out.push(format!("dfam {} FAILED: {}", d.limit, d.detail));
        }
        if !v.passed && out.is_empty() {
            out.push("verify FAILED (the report's `verify` object says which check)".to_string());
        }
    }
    if let Some(l) = &r.lattice {
        if let (Some(n), Some(reach)) = (l.clamped_voxels, l.reachable_volume_fraction) {
            if n > 0 {
                out.push(format!(
                    "WARNING: {n} cells asked for a volume fraction outside {:.2}–{:.2} % and were built at the nearest",
                    100.0 * reach[0],
                    100.0 * reach[1]
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verify_report(passed: bool) -> crate::verify::Report {
        crate::verify::Report {
            passed,
            watertight: true,
            consistently_oriented: true,
            outward: true,
            self_intersections: 0,
            components: 1,
            boundary_edges: 0,
            nonmanifold_edges: 0,
            nonmanifold_vertices: 0,
            degenerate_triangles: 0,
            max_crease_deg: 10.0,
            solids: 1,
            cavities: 0,
            dfam: Vec::new(),
        }
    }

    #[test]
    fn every_failed_check_is_one_line() {
        let mut r: BuildReport = Report::new("part");
        r.verify = Some(verify_report(true));
        assert!(failure_lines(&r).is_empty());
        let mut v = verify_report(false);
        v.watertight = false;
        v.boundary_edges = 3;
        v.self_intersections = 2;
        v.dfam.push(crate::verify::DfamResult {
            limit: "min_pore".into(),
            passed: false,
            detail: "gap 0.1 mm".into(),
            places: Vec::new(),
        });
        r.verify = Some(v);
        let lines = failure_lines(&r);
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(lines[0].contains("3 boundary edges"));
        assert!(lines[1].contains("2 self-intersecting"));
        assert_eq!(lines[2], "dfam min_pore FAILED: gap 0.1 mm");
    }

    #[test]
    fn an_unmatched_comparison_is_a_warning() {
        let a = serde_json::json!({
            "max_displacement_mm": 0.1, "max_von_mises_mpa": 50.0, "compliance": 1.0,
            "optimized_uniform": { "volume_fraction": 0.25, "max_displacement_mm": 0.09,
                "compliance": 0.9, "cell_volume_fraction": 0.756, "volume_matched": false,
                "displacement_ratio": 0.9 },
            "uniform": { "volume_fraction": 0.3258, "volume_matched": true }
        });
        let mut s = String::new();
        analyze_lines(&mut s, &a, Some(0.3258));
        let warnings: Vec<&str> = s.lines().filter(|l| l.contains("WARNING")).collect();
        assert_eq!(warnings.len(), 1, "{s}");
        assert!(
            warnings[0].contains("`optimized_uniform` could not reach"),
            "{s}"
        );
        assert!(warnings[0].contains("25.00 % against 32.58 %"), "{s}");
    }
}
