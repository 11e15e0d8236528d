//! The pipeline: the one sequence of stages from a lowered design to a verified lattice —
//! cell map → DFAM-against-map check → optimize → grade → lattice → verify → analyze —
//! as a library function ([`run`]) over plain data. `fglc build` (read → pipeline → emit →
//! write), `fglc optimize` ([`optimize`]), the analysis' comparison lattices
//! ([`lattice_of`]), the tests and the benchmarks all call it, so the order of the stages
//! and the glue between them (the cell's reach, the joint offset, the strut limits) exist
//! once.
//!
//! Invariants:
//! - No file access and no printing: progress goes to the caller's [`Observer`], results
//!   come back as [`Built`], and every failure is an [`Error`] whose diagnostics are made
//!   in one place ([`Error::into_diagnostics`]).
//! - Checks come before work: the DFAM limits that the cell map can decide run before the
//!   optimizer, and the mesh's triangles and memory are estimated ([`estimate`]) and
//!   refused against [`Config::memory_limit`] before the optimizer and again, from the
//!   graded diameters, before any cell is built.
//! - One thread pool, built here from [`Config::threads`]; every stage runs inside it, and
//!   no result depends on its size (each stage's own invariant).

pub mod estimate;

use crate::analyze;
use crate::cell::map::VolumeFractionMap;
use crate::cell::CellError;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grading, Grid, Lattice};
use crate::lattice::assemble::{self, Assembly, LatticeParams};
use crate::lattice::grade::{self, VoxelGrading};
use crate::lower::DesignSpans;
use crate::optimize::Densities;
use crate::verify::Verification;
pub use estimate::Estimate;
use std::time::Instant;

/// The stages an [`Observer`] hears about, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Optimize,
    Grade,
    Cells,
    Verify,
    Analyze,
}

impl Stage {
    /// The stage's name as progress displays show it.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Optimize => "optimize",
            Stage::Grade => "grade",
            Stage::Cells => "cells",
            Stage::Verify => "verify",
            Stage::Analyze => "analyze",
        }
    }
}

/// Progress of the pipeline, for a display. Calls may come from worker threads (cells
/// are built in parallel); an observer changes no result.
pub trait Observer: Sync {
    /// `stage` has done `done` of `total` units (optimizer iterations, cells, steps);
    /// `note` is a short status (the optimizer's compliance and change), or empty.
    fn progress(&self, stage: Stage, done: u64, total: u64, note: &str) {
        let _ = (stage, done, total, note);
    }
    /// `stage` has ended.
    fn finished(&self, stage: Stage) {
        let _ = stage;
    }
}

/// An observer that ignores everything.
pub struct Silent;

impl Observer for Silent {}

/// How to run the pipeline.
pub struct Config<'a> {
    /// Worker threads for every stage (at least 1). The pipeline builds the one pool
    /// from it; see [`threads_or_cores`] for the usual default.
    pub threads: usize,
    /// Replaces `lattice.tolerance` of the design (mm) when set (benchmarks and sweeps).
    pub tolerance: Option<f64>,
    /// Bytes the build may use at its peak; a build whose estimate exceeds it is refused
    /// before the work. `None`: no limit.
    pub memory_limit: Option<u64>,
    pub observer: &'a dyn Observer,
}

impl Config<'_> {
    /// `threads` workers, no limit, no observer.
    pub fn quiet(threads: usize) -> Config<'static> {
        Config {
            threads,
            tolerance: None,
            memory_limit: None,
            observer: &Silent,
        }
    }
}

/// The machine's cores, the thread count when none is asked for.
pub fn threads_or_cores(asked: Option<usize>) -> usize {
    asked
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// Why the pipeline stopped. Each kind keeps its stage's own data; diagnostics are made
/// from it by [`Error::into_diagnostics`] only.
#[derive(Debug)]
pub enum Error {
    /// The worker threads could not be started.
    Threads(String),
    /// The cell's volume-fraction map could not be measured for these cell settings.
    Map(CellError),
    /// The spec violates a DFAM limit that the cell map decides (labels into the spec).
    Dfam(Vec<Diagnostic>),
    /// The estimated build does not fit in the memory allowed.
    TooLarge { estimate: Estimate, limit: u64 },
    /// No joint offset keeps the fattest cells' nodes clear of their joints.
    JointOffset(Diagnostic),
    /// A stage refused its input (optimizer, grading, lattice, analysis).
    Stage {
        stage: Stage,
        diagnostics: Vec<Diagnostic>,
    },
}

impl Error {
    /// The one conversion of pipeline failures into user diagnostics. `spans` lets a
    /// diagnostic point at the spec value it is about.
    pub fn into_diagnostics(self, spans: &DesignSpans) -> Vec<Diagnostic> {
        match self {
            Error::Threads(e) => vec![Diagnostic::error(
                "fgl::cli::threads",
                format!("cannot start the worker threads: {e}"),
            )
            .with_help("try a smaller `--threads`")],
            Error::Map(e) => vec![e.to_diagnostic()],
            Error::Dfam(d) => d,
            Error::TooLarge { estimate, limit } => vec![estimate.too_large(limit, spans)],
            Error::JointOffset(e) => vec![match spans.grading_max {
                Some(s) => e.with_label(s, "maps to the largest strut"),
                None => e,
            }],
            Error::Stage { diagnostics, .. } => diagnostics,
        }
    }
}

fn stage_error(stage: Stage) -> impl Fn(Vec<Diagnostic>) -> Error {
    move |diagnostics| Error::Stage { stage, diagnostics }
}

/// Run `work` on a pool of `threads` workers: the one place the pipeline's pool is built.
pub fn in_pool<T: Send>(threads: usize, work: impl FnOnce() -> T + Send) -> Result<T, Error> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::Threads(e.to_string()))?;
    Ok(pool.install(work))
}

/// Wall time of each stage that ran, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    pub optimize: Option<f64>,
    /// The cell map, the checks against it, the grading and the joint offset.
    pub grade: f64,
    pub cells: f64,
    /// Welding, void cuts and trimming (the assembly less its cells).
    pub lattice: f64,
    pub verify: f64,
    pub analyze: Option<f64>,
}

/// The optimizer's run and its wall time.
pub struct Optimized {
    pub densities: Densities,
    pub seconds: f64,
}

/// Everything a build produced, as plain data.
pub struct Built {
    /// The optimizer's result (`None` without an `optimize` block).
    pub densities: Option<Densities>,
    /// The cell's measured volume-fraction ↔ diameter map.
    pub map: VolumeFractionMap,
    /// The (smallest, largest) cell volume fraction the lattice is built at.
    pub reach: (f64, f64),
    pub grading: VoxelGrading,
    /// δ, the distance from a connecting node to its joints, mm.
    pub joint_offset: f64,
    /// The lattice: its mesh and what the assembly counted.
    pub assembly: Assembly,
    /// The verifier's findings, its DFAM checks made on the lattice's skeleton.
    pub verification: Verification,
    /// The `analyze` block's results (`None` without one).
    pub analysis: Option<analyze::Results>,
    /// The estimate made from the graded diameters before the cells were built.
    pub estimate: Estimate,
    pub timings: Timings,
}

impl Built {
    /// Verified and every DFAM limit met.
    pub fn passed(&self) -> bool {
        self.verification.verify.passed
    }
    /// Some cells asked for a fraction outside the cell's reach and were clamped.
    pub fn clamped(&self) -> bool {
        self.grading.clamped_voxels > 0
    }
}

/// The design with `config`'s tolerance override applied.
fn effective_lattice(design: &Design, config: &Config) -> Lattice {
    Lattice {
        tolerance: config.tolerance.unwrap_or(design.lattice.tolerance),
        ..design.lattice
    }
}

/// The whole pipeline of `fglc build` on one design. `spans` label the spec values that
/// the map checks point at (`DesignSpans::default()` when there is no source).
pub fn run(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Built, Error> {
    in_pool(config.threads, || run_in_pool(design, spans, config))?
}

fn run_in_pool(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Built, Error> {
    let mut timings = Timings::default();
    let lat = effective_lattice(design, config);
    let overridden;
    let design = if lat == design.lattice {
        design
    } else {
        overridden = Design {
            lattice: lat,
            ..design.clone()
        };
        &overridden
    };

    // Before any work: what the spec alone says about the size of the mesh.
    let t = Instant::now();
    let (_, probe_map) = estimate_in_pool(design, config)?;
    let map = if probe_map.tolerance == lat.tolerance {
        probe_map
    } else {
        VolumeFractionMap::new(design.grid.voxel, lat.sides, lat.tolerance).map_err(Error::Map)?
    };
    let reach = reach(&map);
    check_dfam(design, spans, &map, reach)?;
    let mut grade_s = t.elapsed().as_secs_f64();

    let densities = match design.optimize {
        Some(_) => {
            let o = optimize_in_pool(design, config)?;
            timings.optimize = Some(o.seconds);
            Some(o.densities)
        }
        None => None,
    };

    let t = Instant::now();
    let grading = grade(design, densities.as_ref(), &map, reach)?;
    let estimate = Estimate::of_grading(&design.grid, &grading, &lat, design.output.mesh_format)
        .map_err(Error::Map)?
        .fits(config.memory_limit)?;
    let joint_offset =
        assemble::joint_offset(&design.grid, &grading, lat.sides).map_err(Error::JointOffset)?;
    grade_s += t.elapsed().as_secs_f64();
    timings.grade = grade_s;
    config.observer.finished(Stage::Grade);

    let t = Instant::now();
    let params = lattice_params(&lat, joint_offset);
    let assembly = assemble_lattice(&design.grid, &grading, &params, config.observer)?;
    let lattice_s = t.elapsed().as_secs_f64();
    timings.cells = assembly.cells_s;
    timings.lattice = (lattice_s - assembly.cells_s).max(0.0);

    let t = Instant::now();
    config.observer.progress(Stage::Verify, 0, 1, "");
    let verification = verify(design, &grading, &assembly, &params);
    config.observer.finished(Stage::Verify);
    timings.verify = t.elapsed().as_secs_f64();

    let analysis = match design.analyze {
        Some(_) => {
            let t = Instant::now();
            config.observer.progress(Stage::Analyze, 0, 1, "");
            let builder = analyze::lattice::CellLattice::with_map(design, map.clone());
            let rho = densities.as_ref().map(|d| d.rho.as_slice());
            let results = analyze::run(design, &assembly.mesh, rho, &builder, config.threads)
                .map_err(stage_error(Stage::Analyze))?;
            config.observer.finished(Stage::Analyze);
            timings.analyze = Some(t.elapsed().as_secs_f64());
            results
        }
        None => None,
    };

    Ok(Built {
        densities,
        map,
        reach,
        grading,
        joint_offset,
        assembly,
        verification,
        analysis,
        estimate,
        timings,
    })
}

/// The size of the build from the spec alone (before the optimizer: a density grading at
/// its expected mean), refused when it does not fit in `config.memory_limit`. `fglc check`
/// prints it; [`run`] makes the same check before any work.
pub fn estimate(design: &Design, config: &Config) -> Result<Estimate, Error> {
    let lat = effective_lattice(design, config);
    let design = Design {
        lattice: lat,
        ..design.clone()
    };
    in_pool(config.threads, || estimate_in_pool(&design, config))?.map(|(e, _)| e)
}

/// The estimate, and the map it used: measured at the probe tolerance, which is the
/// lattice's own unless that is finer (then it is measured again for the build).
fn estimate_in_pool(
    design: &Design,
    config: &Config,
) -> Result<(Estimate, VolumeFractionMap), Error> {
    let lat = &design.lattice;
    let probe = estimate::probe_tolerance(design.grid.voxel, lat.tolerance);
    let map = VolumeFractionMap::new(design.grid.voxel, lat.sides, probe).map_err(Error::Map)?;
    let e = Estimate::of_design(design, &map)
        .map_err(Error::Map)?
        .fits(config.memory_limit)?;
    Ok((e, map))
}

/// `fglc optimize`: the optimizer alone, on its own pool.
pub fn optimize(design: &Design, config: &Config) -> Result<Optimized, Error> {
    in_pool(config.threads, || optimize_in_pool(design, config))?
}

fn optimize_in_pool(design: &Design, config: &Config) -> Result<Optimized, Error> {
    let total = design.optimize.map_or(0, |o| o.max_iterations) as u64;
    let t = Instant::now();
    let densities = crate::optimize::optimize(design, config.threads, &mut |it, rec| {
        let note = format!(
            "compliance {:.4e}, change {:.4}",
            rec.compliance, rec.change
        );
        config
            .observer
            .progress(Stage::Optimize, it as u64, total, &note);
    })
    .map_err(stage_error(Stage::Optimize))?;
    config.observer.finished(Stage::Optimize);
    Ok(Optimized {
        densities,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The fractions the lattice builds at: the map's range, a hair inside its top (the top
/// is the diameter whose node and joint exactly fill half a half-diagonal, and the
/// lattice keeps its fit margin there).
pub fn reach(map: &VolumeFractionMap) -> (f64, f64) {
    let (lo, hi) = map.vf_range();
    (lo, lo.max(hi * (1.0 - 1e-6)))
}

/// The compile-time DFAM rule that needs the map, on the diameters actually built
/// (fractions beyond the reach are built at the nearest reachable one).
fn check_dfam(
    design: &Design,
    spans: &DesignSpans,
    map: &VolumeFractionMap,
    reach: (f64, f64),
) -> Result<(), Error> {
    let built_diameter = |f: f64| map.diameter(f.clamp(reach.0, reach.1)).unwrap_or(f64::NAN);
    let errors = crate::lower::check_dfam_against_map(design, spans, &built_diameter);
    if errors.is_empty() {
        Ok(())
    } else {
        Err(Error::Dfam(errors))
    }
}

/// Volume fraction and diameter per voxel from the spec's grading.
fn grade(
    design: &Design,
    densities: Option<&Densities>,
    map: &VolumeFractionMap,
    reach: (f64, f64),
) -> Result<VoxelGrading, Error> {
    let rho = match design.lattice.grading {
        Grading::Density { .. } => densities.map(|d| d.rho.as_slice()),
        Grading::Uniform(_) => None,
    };
    grade::grade(
        &design.grid,
        &design.voxels,
        &design.lattice.grading,
        rho,
        reach,
        &|f| map.diameter(f).ok(),
    )
    .map_err(|e| Error::Stage {
        stage: Stage::Grade,
        diagnostics: vec![e],
    })
}

fn lattice_params(lat: &Lattice, joint_offset: f64) -> LatticeParams {
    LatticeParams {
        sides: lat.sides,
        tolerance: lat.tolerance,
        trim: lat.trim,
        joint_offset,
    }
}

fn assemble_lattice(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    observer: &dyn Observer,
) -> Result<Assembly, Error> {
    let total = (grading.central_cells() + grading.connecting_cells()) as u64;
    let assembly = assemble::assemble(grid, grading, params, &|k| {
        observer.progress(Stage::Cells, k as u64, total, "")
    })
    .map_err(stage_error(Stage::Cells))?;
    observer.finished(Stage::Cells);
    Ok(assembly)
}

/// The lattice of a graded grid on the caller's pool: the joint offset from the grading's
/// own diameters, then the assembly; returns it with the settings it was built with. The
/// analysis' comparison lattices and the lattice tests build through this, as [`run`]
/// does.
pub fn lattice_of(
    grid: &Grid,
    grading: &VoxelGrading,
    lat: &Lattice,
) -> Result<(Assembly, LatticeParams), Error> {
    let joint_offset =
        assemble::joint_offset(grid, grading, lat.sides).map_err(Error::JointOffset)?;
    let params = lattice_params(lat, joint_offset);
    Ok((assemble_lattice(grid, grading, &params, &Silent)?, params))
}

/// Verify the lattice's mesh with the spec's DFAM limits, reading struts from the
/// lattice's skeleton (built here when a limit needs struts). A built part passes with
/// one solid (LANGUAGE.md §3).
fn verify(
    design: &Design,
    grading: &VoxelGrading,
    assembly: &Assembly,
    params: &LatticeParams,
) -> Verification {
    let d = &design.dfam;
    let needs_struts = d.self_supporting_angle.is_some()
        || d.min_pore.is_some()
        || d.min_strut_diameter.is_some()
        || d.max_strut_diameter.is_some();
    let skeleton = needs_struts.then(|| assemble::skeleton_of(&design.grid, grading, params));
    let mut v = crate::verify::verify_with(&assembly.mesh, Some(d), skeleton.as_ref());
    if v.verify.solids != 1 {
        v.verify.passed = false;
    }
    v
}
