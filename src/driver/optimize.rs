//! `fglc optimize`: front end and the topology optimizer only. Writes the report (its
//! `design`, `optimizer` and `timings_s` parts) and `output.density` when the spec sets it.
//! [`run_stage`] and [`write_density`] are the optimizer stage for `fglc build` too.

use super::io::write_atomic;
use super::spec::load_design;
use crate::cli::RunOptions;
use crate::diag::{Diagnostic, Failure};
use crate::ir::Design;
use crate::optimize::Densities;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn optimize(spec: &Path, run: &RunOptions) -> Result<u8, Failure> {
    let (design, src) = load_design(spec)?;
    if design.optimize.is_none() {
        return Err(Failure::in_source(
            vec![Diagnostic::error(
                "fgl::optimize::no_settings",
                format!("design `{}` has no `optimize` block", design.name),
            )
            .with_help("add `optimize { volume_fraction = 30 % }` to run the optimizer")],
            src,
        ));
    }
    let (densities, seconds) =
        run_stage(&design, run).map_err(|d| Failure::in_source(d, src.clone()))?;
    let out_dir = output_dir(spec, run)?;
    let report_path = resolve(&out_dir, &design.output.report);
    let report = Report {
        design: &design.name,
        optimizer: OptimizerReport::of(&densities),
        timings_s: Timings { optimize: seconds },
    };
    write_atomic(&report_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &report).map_err(std::io::Error::other)?;
        writeln!(w)
    })?;
    if let Some(p) = &design.output.density {
        write_density(&resolve(&out_dir, p), &design, &densities)?;
    }
    if !run.quiet {
        let last_change = densities.history.last().map_or(0.0, |h| h.change);
        let settings = design.optimize.expect("checked above");
        println!(
            "{}: {} iterations, compliance {:.6}, volume fraction {:.4}, {} (last change {:.4}, \
             tolerance {}), {:.2} s",
            design.name,
            densities.iterations,
            densities.compliance,
            densities.volume_fraction,
            if densities.converged {
                "converged"
            } else {
                "stopped at max_iterations"
            },
            last_change,
            settings.tolerance,
            seconds
        );
    }
    Ok(0)
}

/// Run the optimizer on `run.threads` threads with a progress bar on stderr (none when
/// stderr is not a terminal or with `--quiet`). Returns the densities and the wall time.
pub fn run_stage(design: &Design, run: &RunOptions) -> Result<(Densities, f64), Vec<Diagnostic>> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = run.threads {
        builder = builder.num_threads(t as usize);
    }
    let pool = builder.build().map_err(|e| {
        vec![Diagnostic::error(
            "fgl::cli::threads",
            format!("cannot start the worker threads: {e}"),
        )
        .with_help("try a smaller `--threads`")]
    })?;
    let max = design.optimize.map_or(0, |o| o.max_iterations) as u64;
    let bar = if run.quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(max);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "optimize [{bar:30}] {pos}/{len} {msg} ({elapsed})",
        ) {
            b.set_style(style.progress_chars("=> "));
        }
        b
    };
    let t0 = Instant::now();
    let result = pool.install(|| {
        crate::optimize::optimize(design, pool.current_num_threads(), &mut |it, rec| {
            bar.set_position(it as u64);
            bar.set_message(format!(
                "c = {:.6e}  change = {:.4}",
                rec.compliance, rec.change
            ));
        })
    });
    let seconds = t0.elapsed().as_secs_f64();
    bar.finish_and_clear();
    result.map(|d| (d, seconds))
}

/// Write the density field as VTK ImageData.
pub fn write_density(path: &Path, design: &Design, densities: &Densities) -> Result<(), Failure> {
    write_atomic(path, |w| {
        crate::emit::vti::write_density(w, &design.grid, &densities.rho, &design.voxels)
    })
}

/// The folder outputs go to: `-o DIR` (created if missing) or the spec's folder.
pub fn output_dir(spec: &Path, run: &RunOptions) -> Result<PathBuf, Failure> {
    match &run.out_dir {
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
            Ok(d.clone())
        }
        None => Ok(match spec.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }),
    }
}

/// An output path from the spec, relative to `dir` unless absolute.
pub fn resolve(dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    }
}

#[derive(Serialize)]
struct Report<'a> {
    design: &'a str,
    optimizer: OptimizerReport,
    timings_s: Timings,
}

/// The report's `optimizer` object (LANGUAGE.md §3).
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
pub struct OptimizerReport {
    pub iterations: usize,
    pub compliance: f64,
    pub volume_fraction: f64,
    pub converged: bool,
}

impl OptimizerReport {
    pub fn of(d: &Densities) -> Self {
        OptimizerReport {
            iterations: d.iterations,
            compliance: d.compliance,
            volume_fraction: d.volume_fraction,
            converged: d.converged,
        }
    }
}

#[derive(Serialize)]
struct Timings {
    optimize: f64,
}
