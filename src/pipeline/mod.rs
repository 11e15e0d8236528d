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

pub mod absorbed;
pub mod body;
pub mod estimate;
pub mod fields;

use crate::analyze;
use crate::cell::map::VolumeFractionMap;
use crate::cell::CellError;
use crate::diag::Diagnostic;
use crate::ir::{Design, Grading, Grid, Lattice};
use crate::lattice::assemble::{self, Assembly, LatticeParams};
use crate::lattice::cells;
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
    /// Welding, void cuts and trimming, after the last cell.
    Lattice,
    Verify,
    Analyze,
    /// Writing the outputs (the driver reports it: bytes written of the file's size).
    Emit,
}

impl Stage {
    /// The stage's name as progress displays show it.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Optimize => "optimize",
            Stage::Grade => "grade",
            Stage::Cells => "cells",
            Stage::Lattice => "lattice",
            Stage::Verify => "verify",
            Stage::Analyze => "analyze",
            Stage::Emit => "emit",
        }
    }
}

/// Progress of the pipeline, for a display. Calls may come from worker threads (cells
/// are built in parallel); an observer changes no result.
pub trait Observer: Sync {
    /// `stage` has done `done` of `total` units (optimizer iterations, cells, triangles
    /// through the verifier's passes — `verify::passes` —, the analysis' steps —
    /// `analyze::steps` —, bytes written); `total = 0` says the stage runs without a
    /// known amount of work (a display shows that it is alive and for how long). `note`
    /// is a short status (the optimizer's compliance and change, the verifier's pass, the
    /// analysis' case and step, the file being written), or empty.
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
    /// The spec breaks a rule that only a check after lowering decides: a DFAM limit
    /// against the cell map, a load on fixed nodes (labels into the spec).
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
    /// Per cell of the lattice's grid (see `cells`).
    pub grading: VoxelGrading,
    /// δ, the distance from a connecting node to its joints, mm.
    pub joint_offset: f64,
    /// The settings the lattice was built with (`joint_offset` among them).
    pub params: LatticeParams,
    /// The lattice: its mesh and what the assembly counted.
    pub assembly: Assembly,
    /// The verifier's findings, its DFAM checks made on the lattice's skeleton.
    pub verification: Verification,
    /// The `analyze` block's results (`None` without one).
    pub analysis: Option<analyze::Results>,
    /// The analysis' fields on the design grid (`None` without `analyze`).
    pub fields: Option<fields::AnalysisFields>,
    /// The design on the cell grid the lattice was built on, when a cell is more than one
    /// voxel (`lattice::cells`); the grading, the assembly and the skeleton are on its
    /// grid. `None`: they are on the design's own.
    pub cells: Option<Design>,
    /// The estimate made from the graded diameters before the cells were built.
    pub estimate: Estimate,
    pub timings: Timings,
    /// What the part's exact cut did (`None`: a box-domain build).
    pub body: Option<body::BodyStats>,
    /// The surfaces a part's lattice was cut by (`None`: a box-domain build); its skeleton
    /// is cut by them too (`body::skeleton`).
    pub scene: Option<crate::body::cut::Scene>,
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
    /// The node-and-beam skeleton of the lattice built from `design` (made on request), on
    /// [`Built::lattice_design`]'s grid, cut to the part's struts when it is a part, in the
    /// spec's frame (moved by `origin`, as the mesh is).
    pub fn skeleton(&self, design: &Design) -> crate::lattice::skeleton::Skeleton {
        part_skeleton(
            &self.lattice_design(design).grid,
            &self.grading,
            &self.params,
            self.scene.as_ref(),
        )
        .moved(design.origin)
    }
    /// The design whose grid the lattice was built on: the cell design, or `design`.
    pub fn lattice_design<'a>(&'a self, design: &'a Design) -> &'a Design {
        self.cells.as_ref().unwrap_or(design)
    }
}

/// The design graded, before any cell is built: what [`run`] has when the lattice starts.
pub struct Graded {
    pub densities: Option<Densities>,
    /// As [`Built::cells`].
    pub cells: Option<Design>,
    pub map: VolumeFractionMap,
    pub reach: (f64, f64),
    pub grading: VoxelGrading,
    pub params: LatticeParams,
    /// From the graded diameters.
    pub estimate: Estimate,
    pub timings: Timings,
}

impl Graded {
    /// The skeleton of the lattice that [`run`] would build from this grading of `design`,
    /// in the spec's frame (as [`Built::skeleton`]); a part's is not cut to its struts
    /// (the part's surfaces are made by [`run`]).
    pub fn skeleton(&self, design: &Design) -> crate::lattice::skeleton::Skeleton {
        let grid = &self.cells.as_ref().unwrap_or(design).grid;
        assemble::skeleton_of(grid, &self.grading, &self.params).moved(design.origin)
    }
}

/// The design with `config`'s tolerance override applied.
fn effective_lattice(design: &Design, config: &Config) -> Lattice {
    Lattice {
        tolerance: config.tolerance.unwrap_or(design.lattice.tolerance),
        ..design.lattice
    }
}

/// `design` with the override, borrowed when there is none.
fn effective_design<'d>(design: &'d Design, config: &Config) -> std::borrow::Cow<'d, Design> {
    let lat = effective_lattice(design, config);
    if lat == design.lattice {
        std::borrow::Cow::Borrowed(design)
    } else {
        std::borrow::Cow::Owned(Design {
            lattice: lat,
            ..design.clone()
        })
    }
}

/// The whole pipeline of `fglc build` on one design. `spans` label the spec values that
/// the map checks point at (`DesignSpans::default()` when there is no source).
pub fn run(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Built, Error> {
    in_pool(config.threads, || run_in_pool(design, spans, config))?
}

/// Everything up to the lattice: the checks before work, the optimizer, the grading, the
/// joint offset and the estimate from the graded diameters (refused when it does not
/// fit). `fglc build`'s first half; the skeleton alone needs no more.
pub fn graded(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Graded, Error> {
    in_pool(config.threads, || {
        graded_in_pool(&effective_design(design, config), spans, config)
    })?
}

fn graded_in_pool(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Graded, Error> {
    let mut timings = Timings::default();
    // Before any work: what the spec alone says.
    let t = Instant::now();
    let (_, map) = check_in_pool(design, spans, config)?;
    let cells = cells::cell_design(design);
    let lattice_design = cells.as_ref().unwrap_or(design);
    let lat = lattice_design.lattice;
    let reach = reach(&map);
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
    let rho = body::lattice_rho(design, cells.as_ref(), densities.as_ref());
    let grading = grade(lattice_design, rho.as_deref(), &map, reach)?;
    let grid = &lattice_design.grid;
    let estimate = Estimate::of_grading(grid, &grading, &lat, design.output.mesh_format)
        .map_err(Error::Map)?
        .fits(config.memory_limit)?;
    let mut params = lattice_params(&lat, 0.0);
    params.joint_offset =
        assemble::joint_offset_of(grid, &grading, &params).map_err(Error::JointOffset)?;
    if cells.is_some() {
        params.trim_box = Some(cells::trim_box(design));
    }
    grade_s += t.elapsed().as_secs_f64();
    timings.grade = grade_s;
    config.observer.finished(Stage::Grade);
    Ok(Graded {
        densities,
        cells,
        map,
        reach,
        grading,
        params,
        estimate,
        timings,
    })
}

fn run_in_pool(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Built, Error> {
    let design = &*effective_design(design, config);
    let Graded {
        densities,
        cells,
        map,
        reach,
        grading,
        params,
        estimate,
        mut timings,
    } = graded_in_pool(design, spans, config)?;

    let lattice_design = cells.as_ref().unwrap_or(design);
    let t = Instant::now();
    let (grading, params, mut assembly, body, scene) = if body::is_part_cut(design) {
        config
            .observer
            .progress(Stage::Cells, 0, 0, "cells, cut by the part's surfaces");
        let rho = body::lattice_rho(design, cells.as_ref(), densities.as_ref());
        let b = body::build(design, lattice_design, rho.as_deref(), &map, reach, &params)?;
        config.observer.finished(Stage::Cells);
        config.observer.finished(Stage::Lattice);
        (
            b.grading,
            b.params,
            b.assembly,
            Some(b.stats),
            Some(b.scene),
        )
    } else {
        let a = assemble_lattice(&lattice_design.grid, &grading, &params, config.observer)?;
        (grading, params, a, None, None)
    };
    let lattice_s = t.elapsed().as_secs_f64();
    timings.cells = assembly.cells_s;
    timings.lattice = (lattice_s - assembly.cells_s).max(0.0);
    // The part in the spec's frame; the analysis works in the grid's.
    let grid_mesh =
        (design.origin != [0.0; 3] && design.analyze.is_some()).then(|| assembly.mesh.clone());
    body::moved(&mut assembly.mesh, design.origin);
    // The vertices as the mesh file stores them (STL: f32), so that the mesh verified and
    // reported is the one written, bit for bit.
    assembly.mesh.round_to_f32();

    let t = Instant::now();
    let verification = verify(
        lattice_design,
        design.origin,
        scene.as_ref(),
        &grading,
        &assembly,
        &params,
        config.observer,
    );
    config.observer.finished(Stage::Verify);
    timings.verify = t.elapsed().as_secs_f64();

    let (analysis, fields) = match design.analyze {
        Some(_) => {
            let t = Instant::now();
            let builder = analyze::lattice::CellLattice::with_map(design, map.clone());
            let rho = densities.as_ref().map(|d| d.rho.as_slice());
            let sink = |done: u64, total: u64, step: &str| {
                config.observer.progress(Stage::Analyze, done, total, step);
            };
            let results = analyze::run_reporting(
                design,
                grid_mesh.as_ref().unwrap_or(&assembly.mesh),
                rho,
                &builder,
                config.threads,
                Some(&sink),
            )
            .map_err(stage_error(Stage::Analyze))?;
            config.observer.finished(Stage::Analyze);
            timings.analyze = Some(t.elapsed().as_secs_f64());
            match results {
                Some((r, solution)) => {
                    let f = design
                        .analyze
                        .as_ref()
                        .and_then(|a| analyze::FineGrid::new(&design.grid, a.resolution).ok())
                        .map(|fine| fields::AnalysisFields::of(&design.grid, &fine, &solution));
                    (Some(r), f)
                }
                None => (None, None),
            }
        }
        None => (None, None),
    };

    Ok(Built {
        densities,
        map,
        reach,
        grading,
        joint_offset: params.joint_offset,
        params,
        assembly,
        verification,
        analysis,
        fields,
        cells,
        estimate,
        timings,
        body,
        scene,
    })
}

/// Everything that can be known before the optimizer runs, as `fglc check` and the start
/// of [`run`] decide it: the strut limits against the cell's map, loads that act only on
/// fixed nodes, and the size of the build from the spec alone (refused when it does not
/// fit in `config.memory_limit`). Returns that estimate.
pub fn check(design: &Design, spans: &DesignSpans, config: &Config) -> Result<Estimate, Error> {
    in_pool(config.threads, || {
        check_in_pool(&effective_design(design, config), spans, config)
    })?
    .map(|(e, _)| e)
}

/// [`check`] on the caller's pool; also returns the map the build uses (measured again
/// when the estimate's probe tolerance is not the lattice's).
fn check_in_pool(
    design: &Design,
    spans: &DesignSpans,
    config: &Config,
) -> Result<(Estimate, VolumeFractionMap), Error> {
    let mut errors = loads_on_fixed_nodes(design, spans);
    // The lattice's own checks on the grid it is built on: the cells'.
    let cells = cells::cell_design(design);
    let design = cells.as_ref().unwrap_or(design);
    let lat = &design.lattice;
    let (estimate, probe_map) = estimate_in_pool(design, config)?;
    let map = if probe_map.tolerance == lat.tolerance {
        probe_map
    } else {
        VolumeFractionMap::for_cell(lat.cell.into(), design.grid.voxel, lat.sides, lat.tolerance)
            .map_err(Error::Map)?
    };
    errors.extend(dfam_against_map(design, spans, &map, reach(&map)));
    if errors.is_empty() {
        Ok((estimate, map))
    } else {
        Err(Error::Dfam(errors))
    }
}

/// Every load must move something: a load whose every node is fixed, in every component
/// its force has, only loads the supports.
fn loads_on_fixed_nodes(design: &Design, spans: &DesignSpans) -> Vec<Diagnostic> {
    let mut fixed = vec![[false; 3]; design.grid.num_nodes()];
    for s in &design.supports {
        for &n in &s.nodes {
            if let Some(f) = fixed.get_mut(n) {
                for c in 0..3 {
                    f[c] |= s.fix[c];
                }
            }
        }
    }
    let all_fixed = |l: &crate::ir::Load| {
        l.nodes.iter().all(|&n| {
            fixed
                .get(n)
                .is_some_and(|f| (0..3).all(|c| l.force[c] == 0.0 || f[c]))
        })
    };
    design
        .loads
        .iter()
        .filter(|l| all_fixed(l))
        .map(|l| {
            let d = Diagnostic::error(
                "fgl::load::on_fixed_nodes",
                format!(
                    "load `{}` acts only on nodes that the supports hold fixed in the force's \
                     direction: the force goes straight into the supports and loads nothing",
                    l.name
                ),
            )
            .with_help(
                "select nodes away from the supports for the load's `on`, or fix fewer \
                 components there (e.g. `fix = [x, z]`)",
            );
            match spans.loads.get(&l.name) {
                Some(&s) => d.with_label(s, "every node of this selection is fixed"),
                None => d.with_label(spans.design, "in this design"),
            }
        })
        .collect()
}

/// The size of the build from the spec alone (before the optimizer: a density grading at
/// its expected mean), refused when it does not fit in `config.memory_limit`. [`check`]
/// makes this and the other checks before work.
pub fn estimate(design: &Design, config: &Config) -> Result<Estimate, Error> {
    let design = effective_design(design, config);
    let cells = cells::cell_design(&design);
    let design = cells.as_ref().unwrap_or(&design);
    in_pool(config.threads, || estimate_in_pool(design, config))?.map(|(e, _)| e)
}

/// The estimate, and the map it used: measured at the probe tolerance, which is the
/// lattice's own unless that is finer (then it is measured again for the build).
fn estimate_in_pool(
    design: &Design,
    config: &Config,
) -> Result<(Estimate, VolumeFractionMap), Error> {
    let lat = &design.lattice;
    let probe = estimate::probe_tolerance(design.grid.voxel, lat.tolerance);
    let map = VolumeFractionMap::for_cell(lat.cell.into(), design.grid.voxel, lat.sides, probe)
        .map_err(Error::Map)?;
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

/// The words of one strut-diameter limit's help: a minimum is met by thicker struts (a
/// higher grading minimum, a larger voxel), a maximum by thinner ones.
struct StrutSide {
    is_min: bool,
    key: &'static str,
    extreme: &'static str,
    grading: &'static str,
    beyond: &'static str,
    meets: &'static str,
    voxel_fix: &'static str,
    limit_fix: &'static str,
}

const MIN_STRUT: StrutSide = StrutSide {
    is_min: true,
    key: "min_strut_diameter",
    extreme: "thickest",
    grading: "minimum",
    beyond: "or more",
    meets: "at least",
    voxel_fix: "larger",
    limit_fix: "lower",
};

const MAX_STRUT: StrutSide = StrutSide {
    is_min: false,
    key: "max_strut_diameter",
    extreme: "thinnest",
    grading: "maximum",
    beyond: "or less",
    meets: "at most",
    voxel_fix: "smaller",
    limit_fix: "raise",
};

/// The compile-time DFAM rule that needs the map, on the diameters actually built
/// (fractions beyond the reach are built at the nearest reachable one). Each failure's
/// help names the grading bounds that would meet the limit with this cell and voxel.
fn dfam_against_map(
    design: &Design,
    spans: &DesignSpans,
    map: &VolumeFractionMap,
    reach: (f64, f64),
) -> Vec<Diagnostic> {
    let built_diameter = |f: f64| map.diameter(f.clamp(reach.0, reach.1)).unwrap_or(f64::NAN);
    let mut errors = crate::lower::check_dfam_against_map(design, spans, &built_diameter);
    let (thinnest, thickest) = (built_diameter(reach.0), built_diameter(reach.1));
    let pct = |f: f64| format!("{:.1} %", 100.0 * f);
    // Bounds printed to 0.1 %, rounded toward the side that meets the limit.
    let up = |f: f64| format!("{:.1} %", (1000.0 * f).ceil() / 10.0);
    let down = |f: f64| format!("{:.1} %", (1000.0 * f).floor() / 10.0);
    for e in &mut errors {
        let (side, limit) = match e.code {
            "fgl::dfam::min_strut" => (&MIN_STRUT, design.dfam.min_strut_diameter),
            "fgl::dfam::max_strut" => (&MAX_STRUT, design.dfam.max_strut_diameter),
            _ => continue,
        };
        let Some(limit) = limit else { continue };
        let (extreme, at) = if side.is_min {
            (thickest, reach.1)
        } else {
            (thinnest, reach.0)
        };
        let unreachable = if side.is_min {
            limit > thickest
        } else {
            limit < thinnest
        };
        e.help = Some(if unreachable {
            format!(
                "no grading meets it with this voxel: the {} strut a cell of {} mm reaches is \
                 {extreme:.4} mm (at {}); use a {} voxel or {} `{}`",
                side.extreme,
                design.grid.voxel,
                pct(at),
                side.voxel_fix,
                side.limit_fix,
                side.key
            )
        } else {
            let bound = if side.is_min {
                up(map.volume_fraction(limit.max(thinnest)).unwrap_or(reach.0))
            } else {
                down(map.volume_fraction(limit.min(thickest)).unwrap_or(reach.1))
            };
            format!(
                "a grading {} of {bound} {} gives struts of {} {limit} mm with this voxel (the \
                 cell reaches {}–{}); or {} `{}`, or use a {} voxel",
                side.grading,
                side.beyond,
                side.meets,
                pct(reach.0),
                pct(reach.1),
                side.limit_fix,
                side.key,
                side.voxel_fix
            )
        });
    }
    errors
}

/// Volume fraction and diameter per voxel from the spec's grading.
fn grade(
    design: &Design,
    densities: Option<&[f64]>,
    map: &VolumeFractionMap,
    reach: (f64, f64),
) -> Result<VoxelGrading, Error> {
    let rho = match design.lattice.grading {
        Grading::Density { .. } => densities,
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
        cell: lat.cell.into(),
        sides: lat.sides,
        tolerance: lat.tolerance,
        trim: lat.trim,
        joint_offset,
        trim_box: None,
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
        observer.progress(Stage::Cells, k as u64, total, "");
        if k as u64 == total {
            // The last cell: welding, cuts and the trim follow, of no known length.
            observer.progress(Stage::Lattice, 0, 0, "welding and trimming");
        }
    })
    .map_err(stage_error(Stage::Cells))?;
    observer.finished(Stage::Cells);
    observer.finished(Stage::Lattice);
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
    let mut params = lattice_params(lat, 0.0);
    params.joint_offset =
        assemble::joint_offset_of(grid, grading, &params).map_err(Error::JointOffset)?;
    Ok((assemble_lattice(grid, grading, &params, &Silent)?, params))
}

/// The skeleton of the lattice on `grid`, cut to the struts of the part when the lattice
/// was cut by a part's `scene` (`body::skeleton::clip`), in the grid's frame.
fn part_skeleton(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    scene: Option<&crate::body::cut::Scene>,
) -> crate::lattice::skeleton::Skeleton {
    let sk = assemble::skeleton_of(grid, grading, params);
    match scene {
        Some(s) => crate::body::skeleton::clip(&sk, s),
        None => sk,
    }
}

/// Verify the lattice's mesh with the spec's DFAM limits, reading struts from the
/// lattice's skeleton (built here when a limit needs struts). A built part passes with
/// one solid (LANGUAGE.md §3). The mesh is in the spec's frame, so the skeleton (built on
/// `design`'s grid) is moved by `origin` too.
fn verify(
    design: &Design,
    origin: [f64; 3],
    scene: Option<&crate::body::cut::Scene>,
    grading: &VoxelGrading,
    assembly: &Assembly,
    params: &LatticeParams,
    observer: &dyn Observer,
) -> Verification {
    let d = &design.dfam;
    let needs_struts = d.self_supporting_angle.is_some()
        || d.min_pore.is_some()
        || d.min_strut_diameter.is_some()
        || d.max_strut_diameter.is_some();
    let skeleton = needs_struts.then(|| {
        // Before the verifier's passes: a spinner (its work is not counted).
        observer.progress(Stage::Verify, 0, 0, "skeleton");
        part_skeleton(&design.grid, grading, params, scene).moved(origin)
    });
    let sink = |done: u64, total: u64, pass: &str| {
        observer.progress(Stage::Verify, done, total, pass);
    };
    let mut v =
        crate::verify::verify_reporting(&assembly.mesh, Some(d), skeleton.as_ref(), Some(&sink));
    if v.verify.solids != 1 {
        v.verify.passed = false;
    }
    v
}
