//! Analysis: the finite-element check of a finished lattice (LANGUAGE.md `analyze`). The
//! mesh becomes a voxel model at `analyze.resolution` (`voxelize`), linear elasticity is
//! solved on it with the optimizer's solver (`model`, `crate::fem`), and — for
//! `compare = uniform` / `optimized_uniform` — the comparison lattices of the source
//! paper's Tables 2, 4 and 5 are built at the same mesh volume and analysed the same way.
//!
//! The voxel model ([`Model`], [`DEFAULT_MODEL`]): **partial volume** (ersatz material, as
//! in fictitious-domain and finite-cell methods): each element's Young's modulus is `E ×`
//! the fraction of it inside the mesh, from 16 exact lines per element
//! (`voxelize::inside_fractions`), elements below 1 % void (`model::MIN_FILL`). The
//! alternative kept beside it is the **thresholded** solid/void model (27 exact inside
//! samples per element, one count threshold for the whole model so that its volume is the
//! mesh's). Why partial volume: the lattice's struts are only 2.5–9 elements across at
//! voxel/10–/20, and a thresholded staircase changes its load path (which element faces
//! touch along a diagonal strut) from one grid to the next, so its displacement jumps up
//! and down with the resolution — measured on the shipped examples: the FGL / uniform
//! ratio 0.551, 0.647, 0.522 at voxel/10, 15, 20 (example 1), and on an inclined strut
//! (tests/analyze.rs) the compliance goes down then up. The partial-volume model is a
//! smooth function of the geometry: its stiffness changes continuously as the surface
//! moves through an element, the uniform lattice's displacement grows monotonically with
//! refinement, and on the strut and on a cantilever of non-grid depth its error has one
//! sign and shrinks about like h. Its bias is known and one-sided: smeared surface
//! material sits farther from a strut's axis than the real material, and trilinear
//! hexahedra lock in bending, so it is too stiff at coarse grids. The element is the
//! incompatible-modes hexahedron (`model::ANALYSIS_ELEMENT`), which removes the locking;
//! the geometric bias remains, and the voxel model at the default voxel/10 is still tens
//! of percent too stiff on a lattice. So every lattice is solved at `resolution` and at
//! half of it, and the reported displacement, compliance and struts' stress percentile
//! are extrapolated (`estimate`), with the spread of the extrapolation as the report's
//! `error_estimate`; bench/ccx checks both against converged CalculiX models.
//! `frame` (a beam model of the skeleton) is a further cross-check. With several load
//! cases each is analysed on its own (`analyze.cases`) and the worst is reported on top.
//!
//! This module does not build lattices itself: the caller hands in a [`LatticeBuilder`]
//! (the build driver wraps `crate::lattice`), so analysis depends only on the mesh and the
//! IR, and tests can use any closed mesh.

pub mod estimate;
pub mod frame;
pub mod lattice;
pub mod model;
pub mod steps;
pub mod voxelize;

use crate::diag::Diagnostic;
use crate::ir::{Compare, Design, VoxelKind};
use crate::mesh::Mesh;
pub use model::{CaseResults, FineGrid, Solution};
use serde::Serialize;
pub use steps::Steps;

/// Two volume fractions (mesh volume over the non-void voxels' volume) count as equal when
/// they differ by less than this, absolute: 0.01 %, a tenth of the last digit the paper
/// prints (32.61 % vs 32.51 %).
pub const VOLUME_MATCH_TOLERANCE: f64 = 1e-4;

/// Lattices built while matching a comparison lattice's volume (secant steps on the cell
/// volume fraction; the volume is smooth and monotone in it, so three or four suffice).
pub const MAX_MATCH_BUILDS: usize = 6;

/// Density above which a voxel belongs to the optimized topology (paper §4.2.2).
pub const TOPOLOGY_THRESHOLD: f64 = 0.5;

/// Builds a lattice mesh for given cell volume fractions (one per voxel, `None` = no
/// cell), with the design's cell settings (sides, tolerance, trim).
pub trait LatticeBuilder: Sync {
    fn build(&self, fractions: &[Option<f64>]) -> Result<Mesh, Vec<Diagnostic>>;
    /// The (smallest, largest) cell volume fraction the cell can reach.
    fn fraction_range(&self) -> (f64, f64);
}

/// A comparison lattice's results: its achieved volume fraction, its cell fraction and the
/// same numbers as the main case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Mesh volume over the volume of the non-void voxels (as `lattice.volume_fraction`).
    pub volume_fraction: f64,
    #[serde(flatten)]
    pub case: CaseResults,
    /// The uniform cell volume fraction that gave that volume.
    pub cell_volume_fraction: f64,
    /// Cells of the comparison lattice.
    pub cells: usize,
    /// Whether its volume matched the FGL's within `VOLUME_MATCH_TOLERANCE` (false when
    /// the cell's fraction range does not reach it).
    pub volume_matched: bool,
    /// This lattice's largest displacement over the FGL's.
    pub displacement_ratio: f64,
    /// Wall time including the lattice builds, s.
    pub total_s: f64,
}

/// The report's `analyze` object (LANGUAGE.md §3): the FGL's numbers at top level, and
/// one object per requested comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Results {
    /// The voxel model used (`"partial_volume"` or `"threshold"`).
    pub model: Model,
    /// The analysed lattice's mesh volume over the non-void voxels' volume.
    pub volume_fraction: f64,
    #[serde(flatten)]
    pub case: CaseResults,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uniform: Option<Comparison>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimized_uniform: Option<Comparison>,
    /// With several load cases: each case's analysis by name (LANGUAGE.md §3; the
    /// figures above are then the worst case's, the one with the largest
    /// `max_displacement_mm`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cases: Option<std::collections::BTreeMap<String, Results>>,
}

/// Volume of the non-void voxels, mm³.
fn reference_volume(design: &Design) -> (usize, f64) {
    let n = design
        .voxels
        .iter()
        .filter(|k| **k != VoxelKind::Void)
        .count();
    (n, n as f64 * design.grid.voxel.powi(3))
}

/// How the lattice geometry becomes an FE model (see the module doc for which one
/// `analyze` uses and why).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// Solid/void elements: 27 exact inside samples per element, one count threshold for
    /// the whole model so that its volume is the mesh's (`voxelize::voxelize_matched`).
    Threshold,
    /// Partial volume (ersatz material): each element's modulus is `E ·` its inside
    /// fraction (`voxelize::inside_fractions`, 16 exact lines per element).
    PartialVolume,
}

/// The model `analyze` uses.
pub const DEFAULT_MODEL: Model = Model::PartialVolume;

/// Voxelize `mesh` and solve it under the design's supports and loads at `resolution`,
/// with [`DEFAULT_MODEL`], on a solver team of `threads`.
pub fn analyze_mesh(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    threads: usize,
) -> Result<Solution, Diagnostic> {
    analyze_mesh_with(design, mesh, resolution, DEFAULT_MODEL, threads)
}

/// [`analyze_mesh`] with a chosen model.
pub fn analyze_mesh_with(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    model: Model,
    threads: usize,
) -> Result<Solution, Diagnostic> {
    analyze_mesh_element(
        design,
        mesh,
        resolution,
        model,
        model::ANALYSIS_ELEMENT,
        threads,
    )
}

/// [`analyze_mesh_with`] with a chosen element (the benchmark compares `hex8` with the
/// analysis element).
pub fn analyze_mesh_element(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    model: Model,
    element: crate::fem::Element,
    threads: usize,
) -> Result<Solution, Diagnostic> {
    let steps = Steps::silent();
    analyze_case(design, mesh, resolution, model, element, threads, &steps)
}

/// The analysis of one lattice as `analyze` reports it: the model at `resolution` and
/// the refined one at half of it, combined by `estimate` (the refined step is reported to
/// `steps` as case `refined`). The solution is the model's at `resolution`, with the
/// combined results. Without room for the refined model (`model::MAX_FINE_ELEMENTS`) the
/// model at `resolution` alone, without an estimate.
fn analyze_estimated(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    threads: usize,
    steps: &Steps,
    refined: &'static str,
) -> Result<Solution, Diagnostic> {
    let element = model::ANALYSIS_ELEMENT;
    let mut sol = analyze_case(
        design,
        mesh,
        resolution,
        DEFAULT_MODEL,
        element,
        threads,
        steps,
    )?;
    let sub = FineGrid::new(&design.grid, resolution)?.sub;
    let half = design.grid.voxel / (2 * sub) as f64;
    if FineGrid::new(&design.grid, half).is_err() {
        return Ok(sol);
    }
    steps.case(refined, false);
    let fine = analyze_case(design, mesh, half, DEFAULT_MODEL, element, threads, steps)?;
    sol.results = estimate::combine(&sol.results, &fine.results);
    Ok(sol)
}

/// The analysis of `mesh` as `analyze` reports it (two resolutions and the error
/// estimate, [`estimate`]), at `resolution`, on a solver team of `threads`.
pub fn analyze_mesh_estimated(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    threads: usize,
) -> Result<Solution, Diagnostic> {
    let steps = Steps::silent();
    analyze_estimated(design, mesh, resolution, threads, &steps, "refined")
}

/// [`analyze_mesh_element`], reporting its steps to `steps` (the current case's).
fn analyze_case(
    design: &Design,
    mesh: &Mesh,
    resolution: f64,
    model: Model,
    element: crate::fem::Element,
    threads: usize,
    steps: &Steps,
) -> Result<Solution, Diagnostic> {
    let fine = FineGrid::new(&design.grid, resolution)?;
    steps.voxels();
    let (nref, _) = reference_volume(design);
    let fill: Vec<f64> = match model {
        Model::Threshold => voxelize::voxelize_matched(
            mesh,
            fine.grid,
            voxelize::SAMPLES_PER_EDGE,
            mesh.signed_volume(),
        )
        .into_iter()
        .map(|s| if s { 1.0 } else { 0.0 })
        .collect(),
        Model::PartialVolume => {
            voxelize::inside_fractions(mesh, fine.grid, voxelize::FRACTION_LINES_PER_EDGE)
        }
    };
    let problem = model::Problem {
        grid: &design.grid,
        fine,
        material: design.material,
        supports: &design.supports,
        loads: &design.loads,
        reference_voxels: nref,
        threads,
        element,
    };
    model::solve_fill_reporting(&problem, &fill, steps)
}

/// Find the uniform cell fraction `f` on the voxels `cells` whose lattice has volume
/// `target` (mm³); returns the closest lattice built, its fraction and whether it matched.
pub fn match_volume(
    builder: &dyn LatticeBuilder,
    cells: &[bool],
    target: f64,
    reference: f64,
    reference_voxels: usize,
) -> Result<(Mesh, f64, bool), Vec<Diagnostic>> {
    let steps = Steps::silent();
    steps.case("uniform", true);
    match_volume_reporting(builder, cells, target, reference, reference_voxels, &steps)
}

/// [`match_volume`], reporting each build to `steps`.
fn match_volume_reporting(
    builder: &dyn LatticeBuilder,
    cells: &[bool],
    target: f64,
    reference: f64,
    reference_voxels: usize,
    steps: &Steps,
) -> Result<(Mesh, f64, bool), Vec<Diagnostic>> {
    let (lo, hi) = builder.fraction_range();
    let count = cells.iter().filter(|c| **c).count();
    if count == 0 {
        return Err(vec![Diagnostic::error(
            "fgl::analyze::no_cells",
            "the comparison lattice has no voxel to fill",
        )
        .with_help(
            "for `optimized_uniform`: no voxel has an optimizer density above 0.5 (a grey \
             design); drop `optimized_uniform` from `compare`",
        )]);
    }
    let fractions = |f: f64| -> Vec<Option<f64>> {
        cells
            .iter()
            .map(|&c| if c { Some(f) } else { None })
            .collect()
    };
    // First guess: the target volume spread evenly over the cells' voxels.
    let voxel_volume = reference / reference_voxels as f64;
    let mut f = (target / (count as f64 * voxel_volume)).clamp(lo, hi);
    let mut best: Option<(Mesh, f64, f64)> = None; // mesh, f, error
    let mut prev: Option<(f64, f64)> = None; // f, volume
    for k in 0..MAX_MATCH_BUILDS {
        steps.build(k);
        let mesh = builder.build(&fractions(f))?;
        let v = mesh.signed_volume();
        let err = (v - target) / reference;
        let better = best.as_ref().is_none_or(|b| err.abs() < b.2.abs());
        let next = match prev {
            Some((fp, vp)) if (v - vp).abs() > 0.0 => f + (target - v) * (f - fp) / (v - vp),
            // Slope guess: the volume grows about in proportion to the cell fraction.
            _ => f * target / v.max(f64::MIN_POSITIVE),
        };
        prev = Some((f, v));
        if better {
            best = Some((mesh, f, err));
        }
        if err.abs() <= VOLUME_MATCH_TOLERANCE {
            break;
        }
        let next = next.clamp(lo, hi);
        if next == f {
            break; // pinned at the end of the cell's range
        }
        f = next;
    }
    let (mesh, f, err) = best.expect("at least one build");
    Ok((mesh, f, err.abs() <= VOLUME_MATCH_TOLERANCE))
}

/// What every case of one `analyze` step shares.
struct Job<'j> {
    design: &'j Design,
    builder: &'j dyn LatticeBuilder,
    resolution: f64,
    threads: usize,
    steps: &'j Steps<'j>,
}

/// Build and analyse one comparison lattice.
fn comparison(
    job: &Job,
    refined: &'static str,
    cells: &[bool],
    target: f64,
    fgl_displacement: f64,
) -> Result<Comparison, Vec<Diagnostic>> {
    let t0 = std::time::Instant::now();
    let design = job.design;
    let (nref, reference) = reference_volume(design);
    let (mesh, f, matched) = match_volume_reporting(
        job.builder,
        cells,
        target,
        reference,
        nref.max(1),
        job.steps,
    )?;
    let sol = analyze_estimated(
        design,
        &mesh,
        job.resolution,
        job.threads,
        job.steps,
        refined,
    )
    .map_err(|d| vec![d])?;
    Ok(Comparison {
        volume_fraction: mesh.signed_volume() / reference,
        displacement_ratio: sol.results.max_displacement_mm / fgl_displacement,
        case: sol.results,
        cell_volume_fraction: f,
        cells: cells.iter().filter(|c| **c).count(),
        volume_matched: matched,
        total_s: t0.elapsed().as_secs_f64(),
    })
}

/// The whole `analyze` step: the FGL `mesh`, then each comparison the spec asks for.
/// `densities`: the optimizer's (filtered) densities per voxel, needed for
/// `optimized_uniform`. Returns `Ok(None)` when the spec has no `analyze` block. `threads`:
/// the solver's team size (results do not depend on it).
pub fn run(
    design: &Design,
    mesh: &Mesh,
    densities: Option<&[f64]>,
    builder: &dyn LatticeBuilder,
    threads: usize,
) -> Result<Option<Results>, Vec<Diagnostic>> {
    Ok(run_with_solution(design, mesh, densities, builder, threads)?.map(|(r, _)| r))
}

/// [`run`], also returning the FGL's own solution (its fields, for output files).
pub fn run_with_solution(
    design: &Design,
    mesh: &Mesh,
    densities: Option<&[f64]>,
    builder: &dyn LatticeBuilder,
    threads: usize,
) -> Result<Option<(Results, Solution)>, Vec<Diagnostic>> {
    run_reporting(design, mesh, densities, builder, threads, None)
}

/// [`run_with_solution`], telling `sink` how far it is: `(done, total, note)` in the
/// steps of [`steps`] (lattice builds, voxel models, solver setups, tenths of a decade of
/// each solve's residual). The results are the same with or without a sink.
pub fn run_reporting(
    design: &Design,
    mesh: &Mesh,
    densities: Option<&[f64]>,
    builder: &dyn LatticeBuilder,
    threads: usize,
    sink: Option<crate::progress::Sink>,
) -> Result<Option<(Results, Solution)>, Vec<Diagnostic>> {
    let Some(a) = &design.analyze else {
        return Ok(None);
    };
    let steps = Steps::new(&a.compare, design.cases.len(), sink);
    let job = Job {
        design,
        builder,
        resolution: a.resolution,
        threads,
        steps: &steps,
    };
    let results = if design.cases.len() > 1 {
        load_cases(&job, &a.compare, mesh, densities)
    } else {
        cases(&job, &a.compare, mesh, densities)
    };
    steps.finish();
    results.map(Some)
}

/// Several load cases: each analysed on its own (its loads only, every comparison), and
/// the worst one's figures and solution on top.
fn load_cases(
    job: &Job,
    compare: &[Compare],
    mesh: &Mesh,
    densities: Option<&[f64]>,
) -> Result<(Results, Solution), Vec<Diagnostic>> {
    let mut all = std::collections::BTreeMap::new();
    let mut worst: Option<(Results, Solution)> = None;
    for (c, case) in job.design.cases.iter().enumerate() {
        let mut design = job.design.clone();
        design.loads.retain(|l| l.case == c);
        let case_job = Job {
            design: &design,
            ..*job
        };
        let (r, sol) = cases(&case_job, compare, mesh, densities)?;
        let worse = worst
            .as_ref()
            .is_none_or(|(w, _)| r.case.max_displacement_mm > w.case.max_displacement_mm);
        all.insert(case.name.clone(), r.clone());
        if worse {
            worst = Some((r, sol));
        }
    }
    let (mut top, sol) = worst.expect("a design with loads has a case");
    top.cases = Some(all);
    Ok((top, sol))
}

/// The lattice's case, then each comparison in `compare`.
fn cases(
    job: &Job,
    compare: &[Compare],
    mesh: &Mesh,
    densities: Option<&[f64]>,
) -> Result<(Results, Solution), Vec<Diagnostic>> {
    let design = job.design;
    let (_, reference) = reference_volume(design);
    let volume = mesh.signed_volume();
    job.steps.case("lattice", false);
    let main = analyze_estimated(
        design,
        mesh,
        job.resolution,
        job.threads,
        job.steps,
        "lattice, refined",
    )
    .map_err(|d| vec![d])?;
    let fgl_u = main.results.max_displacement_mm;
    let mut results = Results {
        model: DEFAULT_MODEL,
        volume_fraction: volume / reference,
        case: main.results.clone(),
        uniform: None,
        optimized_uniform: None,
        cases: None,
    };
    for c in compare {
        match c {
            Compare::Uniform => {
                let cells: Vec<bool> = design
                    .voxels
                    .iter()
                    .map(|k| *k != VoxelKind::Void)
                    .collect();
                job.steps.case("uniform", true);
                results.uniform = Some(comparison(job, "uniform, refined", &cells, volume, fgl_u)?);
            }
            Compare::OptimizedUniform => {
                let Some(rho) = densities else {
                    return Err(vec![Diagnostic::error(
                        "fgl::analyze::no_densities",
                        "`compare = optimized_uniform` needs the optimizer's densities",
                    )
                    .with_help("add an `optimize` block to the spec")]);
                };
                let cells = optimized_topology(design, rho);
                job.steps.case("optimized_uniform", true);
                results.optimized_uniform = Some(comparison(
                    job,
                    "optimized_uniform, refined",
                    &cells,
                    volume,
                    fgl_u,
                )?);
            }
        }
    }
    Ok((results, main))
}

/// The optimized topology: non-void voxels that are solid or have density above
/// `TOPOLOGY_THRESHOLD`.
pub fn optimized_topology(design: &Design, rho: &[f64]) -> Vec<bool> {
    design
        .voxels
        .iter()
        .enumerate()
        .map(|(i, k)| match k {
            VoxelKind::Void => false,
            VoxelKind::Solid => true,
            VoxelKind::Design => rho.get(i).is_some_and(|r| *r > TOPOLOGY_THRESHOLD),
        })
        .collect()
}
