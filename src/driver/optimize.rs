//! `fglc optimize`: the front end and the topology optimizer only (`pipeline::optimize`).
//! Writes the report (its `design`, `optimizer` and `timings_s` parts, the same schema as
//! a build's) and `output.density` when the spec sets it, together or not at all.

use super::output::{self, Outputs};
use super::progress::Bars;
use super::spec::load_design_with_spans;
use crate::cli::RunOptions;
use crate::diag::{Diagnostic, Failure};
use crate::emit::report::{OptimizerReport, Report, Timings};
use crate::pipeline::{self, Config};
use std::path::Path;

pub fn optimize(spec: &Path, run: &RunOptions) -> Result<u8, Failure> {
    let (design, spans, src) = load_design_with_spans(spec)?;
    let Some(settings) = design.optimize else {
        return Err(Failure::in_source(
            vec![Diagnostic::error(
                "fgl::optimize::no_settings",
                format!("design `{}` has no `optimize` block", design.name),
            )
            .with_help("add `optimize { volume_fraction = 30 % }` to run the optimizer")],
            src,
        ));
    };
    let dir = output::output_dir(spec, run.out_dir.as_deref())?;
    let report_path = output::resolve(&dir, &design.output.report, "report")?;
    let density_path = design
        .output
        .density
        .as_deref()
        .map(|p| output::resolve(&dir, p, "density"))
        .transpose()?;
    let mut all = vec![report_path.clone()];
    all.extend(density_path.iter().cloned());
    Outputs::check(&all)?;

    let bars = Bars::new(run.quiet);
    let config = Config {
        threads: super::threads(run),
        tolerance: None,
        memory_limit: None,
        observer: &bars,
    };
    let o = pipeline::optimize(&design, &config)
        .map_err(|e| Failure::in_source(e.into_diagnostics(&spans), src.clone()))?;
    let d = &o.densities;

    let mut report: Report = Report::new(design.name.clone());
    report.optimizer = Some(OptimizerReport::of(d, &design.cases));
    report.timings_s = Timings {
        optimize: Some(o.seconds),
        ..Timings::default()
    };
    let json = report.to_json();
    let mut out = Outputs::new();
    out.stage(&report_path, |w| w.write_all(json.as_bytes()))?;
    if let Some(p) = &density_path {
        out.stage(p, |w| {
            crate::emit::vti::write_density(w, &design.grid, &d.rho, &design.voxels)
        })?;
    }
    out.commit()?;
    if !run.quiet {
        let last_change = d.history.last().map_or(0.0, |h| h.change);
        println!(
            "{}: {} iterations, compliance {:.6}, volume fraction {:.4}, {} (last change {:.4}, \
             tolerance {}), {:.2} s",
            design.name,
            d.iterations,
            d.compliance,
            d.volume_fraction,
            if d.converged {
                "converged"
            } else {
                "stopped at max_iterations"
            },
            last_change,
            settings.tolerance,
            o.seconds
        );
    }
    Ok(0)
}
