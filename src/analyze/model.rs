//! The voxel FE model of one structure: the fine grid nested in the design voxels, the
//! spec's supports and loads mapped onto it, the material that can carry load, one linear
//! solve with `crate::fem`, and the result numbers. Material is given per element as a
//! fill in [0, 1] ([`solve_fill`]: modulus `E · fill`, the partial-volume model) or as
//! solid/void flags ([`solve`]: the thresholded model, fill 0 or 1).
//!
//! Fine grid: element edge `h = voxel / s` with `s = round(voxel / resolution)` (at least
//! 1), so `s³` fine elements fill each design voxel exactly and every coarse grid node is a
//! fine grid node (`fine = s · coarse` per axis). Mapping a selection is then integer
//! arithmetic: the fine nodes inside the axis-aligned box of the selection's coarse nodes
//! that touch material. A face stays that face, an edge the fine nodes of that edge, a
//! point its one node.
//!
//! Well-posedness: a voxelized lattice has islands (bits of a trimmed stub that the
//! voxelization keeps, strut pieces that touch their neighbours only along an element
//! edge). Solid elements are split into face-connected components — an edge or corner
//! contact is a hinge in a hex8 model, not a joint — and only components whose fixed DOFs
//! block all six rigid-body motions are kept; the rest get modulus 0, so their nodes drop
//! out of the system (the solver treats DOFs without stiffness as absent). Their volume is
//! reported (`disconnected_elements`). A load whose fine nodes touch only such material is
//! an error, since no support carries it.

use crate::diag::Diagnostic;
use crate::fem::{self, Components, Element, SolveOptions, SolveStats, Solver};
use crate::ir::{Dims, Grid, Load, Material, Support};
use serde::Serialize;

/// Largest fine model accepted. At ~250 bytes per node of solver state (vectors of CG and
/// the multigrid levels) this is ~4 GB; a finer request is refused with a diagnostic
/// rather than exhausting memory.
pub const MAX_FINE_ELEMENTS: usize = 16_000_000;

/// Relative residual at which CG stops. Displacements are then accurate to about this
/// relative size times the condition-number growth the multigrid leaves (small), far
/// below the discretisation error the convergence study shows (percent level).
pub const SOLVE_TOLERANCE: f64 = 1e-7;

/// CG iteration limit. The multigrid-preconditioned CG takes tens to a few hundred
/// iterations on lattice models (measured, docs/paper-reproduction.md); the limit only
/// stops a solve that has broken down.
pub const MAX_CG_ITERATIONS: usize = 5000;

/// The load zone, in design voxels around each loaded fine node (a box, per axis), left
/// out of `max_displacement_mm` and `max_von_mises_mpa`. Why: the spec's force sits on
/// the few fine nodes of its selection that touch the lattice — on a trimmed lattice, a
/// handful of nodes at the cut struts — so it is a point load, whose exact displacement
/// (~F/(E r)) and stress (~F/r²) are infinite at the nodes. In the discrete model the
/// local indentation grows like 1/h as the grid is refined (measured: the peak doubles
/// from voxel/10 to voxel/20 on example 1) and swamps the structural answer. Outside one
/// voxel — the cell the force acts on — the near field has decayed to well below the
/// deflection (F/(E·voxel) ≈ 1e-4 mm for the paper's 10 N over 2.1e4 MPa) and the numbers
/// converge; the maxima over every node and element are reported beside them.
pub const LOAD_ZONE_VOXELS: usize = 1;

/// Elements of the partial-volume model filled less than this are void. Why: an element
/// that a surface only grazes holds a tiny sliver; its stiffness is then orders of
/// magnitude below its neighbours', which slows CG and adds nothing. 1 % of an element is
/// below the fraction's own resolution in x and y (one of the 16 sample lines is 6 %), so
/// dropping those elements changes the volume by less than the sampling does
/// (`voxel_volume_fraction` reports the volume kept).
pub const MIN_FILL: f64 = 0.01;

/// Elements filled less than this are left out of the stress summaries (max and
/// percentile) of the partial-volume model: their strain is that of a soft stand-in for a
/// sliver of material, which can be large where the sliver bridges a gap, and is not a
/// stress the material sees. For the thresholded model every element is full.
pub const STRESS_MIN_FILL: f64 = 0.5;

/// Percentile of element von Mises stresses reported as a singularity-free summary.
pub const STRESS_PERCENTILE: f64 = 0.99;

/// The element of the analysis model: the incompatible-modes hexahedron (`fem::hex8i`).
/// Why: a lattice strut is only 2–4 elements across at the default resolution, and the
/// trilinear hexahedron locks in bending there (far too stiff); the incompatible modes
/// bend exactly, at the same solver cost (the condensed element is one 24×24 matrix).
/// The optimizer keeps `hex8` (it matches top3d). Measured against CalculiX C3D10 in
/// bench/RESULTS.md (bench/ccx).
pub const ANALYSIS_ELEMENT: Element = Element::Hex8Incompatible;

/// The fine grid of the FE model: its own voxel grid (the elements) nested in the design
/// grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FineGrid {
    /// The elements: `sub` per design voxel edge, edge `voxel / sub` (mm), same origin.
    pub grid: Grid,
    /// Fine elements per design voxel edge.
    pub sub: usize,
}

impl FineGrid {
    /// The fine grid of `grid` at element size close to `resolution` (mm).
    pub fn new(grid: &Grid, resolution: f64) -> Result<FineGrid, Diagnostic> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Diagnostic::error(
                "fgl::analyze::resolution",
                format!("`analyze.resolution` is {resolution} mm; it must be a positive length"),
            ));
        }
        let s = (grid.voxel / resolution).round().max(1.0);
        let n = [grid.nx, grid.ny, grid.nz].map(|c| c as f64 * s);
        let elements = n[0] * n[1] * n[2];
        if !(s.is_finite() && elements <= MAX_FINE_ELEMENTS as f64) {
            return Err(Diagnostic::error(
                "fgl::analyze::too_fine",
                format!(
                    "`analyze.resolution = {resolution} mm` gives {elements:.3e} elements, \
                     above the limit of {MAX_FINE_ELEMENTS}"
                ),
            )
            .with_help(format!(
                "use a coarser resolution, e.g. {:.4} mm",
                grid.voxel
                    / ((MAX_FINE_ELEMENTS as f64 / grid.num_voxels() as f64)
                        .cbrt()
                        .floor()
                        .max(1.0))
            )));
        }
        let sub = s as usize;
        Ok(FineGrid {
            grid: Grid {
                nx: grid.nx * sub,
                ny: grid.ny * sub,
                nz: grid.nz * sub,
                voxel: grid.voxel / s,
            },
            sub,
        })
    }
    /// The elements' numbering.
    pub fn dims(&self) -> Dims {
        self.grid.dims()
    }
    /// Element edge, mm.
    pub fn h(&self) -> f64 {
        self.grid.voxel
    }
}

/// One structure's FE problem apart from its material: the design grid the spec's
/// selections are numbered on, the fine grid, material, supports, loads, the reference
/// volume and the solver's thread count.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a> {
    pub grid: &'a Grid,
    pub fine: FineGrid,
    pub material: Material,
    pub supports: &'a [Support],
    pub loads: &'a [Load],
    /// Design voxels that are not void: the reference volume of `voxel_volume_fraction`.
    pub reference_voxels: usize,
    /// Members of the solver's thread team (`fem::team`; the result does not depend on
    /// it).
    pub threads: usize,
    /// The element of every fine voxel ([`ANALYSIS_ELEMENT`] in `analyze`).
    pub element: Element,
}

/// What the solve of one structure gives. Field names follow LANGUAGE.md §3 `analyze`
/// where they exist there; the rest are additions for the engineer (documented in
/// docs/paper-reproduction.md).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseResults {
    /// Largest nodal displacement magnitude outside the load zone (`LOAD_ZONE_VOXELS`),
    /// mm.
    pub max_displacement_mm: f64,
    /// Largest element-centre von Mises stress outside the load zone, MPa.
    pub max_von_mises_mpa: f64,
    /// `fᵀu`, N·mm (twice the strain energy).
    pub compliance: f64,
    /// Largest nodal displacement magnitude over every node (includes the point-load
    /// indentation, which grows as the grid is refined), mm.
    pub max_displacement_all_mm: f64,
    /// Largest element-centre von Mises stress over every element, MPa.
    pub max_von_mises_all_mpa: f64,
    /// 99th percentile of the element von Mises stresses (equal-volume elements), MPa.
    pub von_mises_p99_mpa: f64,
    /// The stress figure compared with the converged reference: the 99th percentile of
    /// von Mises over the struts' material away from the load and the supports (elements
    /// outside both zones of `LOAD_ZONE_VOXELS`, weighted by their fill), MPa.
    pub von_mises_p99_struts_mpa: f64,
    /// Solid fine elements divided by the fine elements inside non-void design voxels: the
    /// volume fraction the FE model actually has (compare with the mesh's).
    pub voxel_volume_fraction: f64,
    /// Fine element edge, mm.
    pub element_size_mm: f64,
    /// Solid elements that carry load.
    pub elements: usize,
    /// Solid elements left out because their face-connected piece is not held by a
    /// support.
    pub disconnected_elements: usize,
    /// Free DOFs of the system solved.
    pub dofs: usize,
    pub cg_iterations: usize,
    pub relative_residual: f64,
    /// Wall time of the solver set-up and solve, s (of both models with an estimate).
    pub solve_s: f64,
    /// With the refined model: the extrapolation and its error estimate
    /// (`super::estimate`); the three figures it names above are then extrapolated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<super::estimate::Estimate>,
}

/// The full field of one solve, for tests and post-processing.
pub struct Solution {
    pub results: CaseResults,
    /// Displacements, 3 per fine node.
    pub u: Vec<f64>,
    /// Von Mises stress per fine element (0 for empty ones), MPa.
    pub von_mises: Vec<f64>,
    /// Per fine element: solid and connected to a support.
    pub kept: Vec<bool>,
}

/// Fine nodes of a coarse selection, in the selection's box, as `(lo, hi)` fine node
/// indices per axis (inclusive).
fn selection_box(grid: &Grid, fine: &FineGrid, nodes: &[usize]) -> Option<[[usize; 2]; 3]> {
    let mut b = [[usize::MAX, 0]; 3];
    for &n in nodes {
        let (i, j, k) = grid.node_ijk(n);
        for (a, c) in [i, j, k].into_iter().enumerate() {
            b[a][0] = b[a][0].min(c * fine.sub);
            b[a][1] = b[a][1].max(c * fine.sub);
        }
    }
    if nodes.is_empty() {
        None
    } else {
        Some(b)
    }
}

/// The fine nodes in `b` (x fastest, ascending index) with an element around them for
/// which `mask` holds.
fn nodes_in_box(dims: Dims, b: [[usize; 2]; 3], mask: impl Fn(usize) -> bool) -> Vec<usize> {
    let mut out = Vec::new();
    for k in b[2][0]..=b[2][1] {
        for j in b[1][0]..=b[1][1] {
            for i in b[0][0]..=b[0][1] {
                let around = dims.voxels_around(i, j, k);
                if around.into_iter().flatten().any(&mask) {
                    out.push(dims.node(i, j, k));
                }
            }
        }
    }
    out
}

fn no_material(kind: &str, name: &str, fine: &FineGrid) -> Diagnostic {
    Diagnostic::error(
        "fgl::analyze::selection_without_material",
        format!(
            "{kind} `{name}`: no node of the {:.4} mm analysis grid in its region touches the lattice",
            fine.h()
        ),
    )
    .with_help(
        "the lattice leaves that region empty at this resolution; move the selection onto \
         material (e.g. a face instead of an edge), or refine `analyze.resolution`",
    )
}

/// Solve the structure whose solid fine elements are `solid`: the thresholded model,
/// [`solve_fill`] with fill 1 on solid elements and 0 elsewhere.
pub fn solve(problem: &Problem, solid: &[bool]) -> Result<Solution, Diagnostic> {
    let fill: Vec<f64> = solid.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect();
    solve_fill(problem, &fill)
}

/// Solve the partial-volume (ersatz-material) model: element `e` has Young's modulus
/// `E · fill[e]` (its inside volume fraction, in [0, 1]); elements with
/// `fill < MIN_FILL` are void. The supports and loads (coarse node selections on
/// `problem.grid`) are mapped onto the fine nodes that touch material, only the
/// face-connected pieces a support holds are kept (module doc), and
/// `voxel_volume_fraction` is the model's material volume `Σ fill` over the reference.
/// Stresses are the material's, `E · ε` (not the element average `E·fill·ε`), and the
/// stress summaries leave out elements less than `STRESS_MIN_FILL` full, whose strain is
/// that of a soft stand-in, not of the material's surface.
pub fn solve_fill(problem: &Problem, fill: &[f64]) -> Result<Solution, Diagnostic> {
    solve_fill_reporting(problem, fill, &super::Steps::silent())
}

/// [`solve_fill`], reporting its setup and CG iterations to `steps`.
pub fn solve_fill_reporting(
    problem: &Problem,
    fill: &[f64],
    steps: &super::Steps,
) -> Result<Solution, Diagnostic> {
    let t0 = std::time::Instant::now();
    let fine = &problem.fine;
    let nel = fine.grid.num_voxels();
    if fill.len() != nel {
        return Err(Diagnostic::error(
            "fgl::analyze::internal",
            format!("{} element fills for {nel} elements", fill.len()),
        ));
    }
    let fill: Vec<f64> = fill
        .iter()
        .map(|&f| if f >= MIN_FILL { f.min(1.0) } else { 0.0 })
        .collect();
    let solid: Vec<bool> = fill.iter().map(|&f| f > 0.0).collect();
    let fixed = fixed_dofs(problem, &solid)?;
    let kept = held_material(fine.dims(), &solid, &fixed);
    let kept_count = kept.iter().filter(|s| **s).count();
    let (force, loaded) = nodal_forces(problem, &solid, &kept)?;
    if kept_count == 0 {
        return Err(Diagnostic::error(
            "fgl::analyze::nothing_supported",
            "no lattice material in the analysis model is held by the supports",
        ));
    }
    let moduli: Vec<f64> = kept
        .iter()
        .zip(&fill)
        .map(|(&k, &f)| {
            if k {
                problem.material.youngs_modulus * f
            } else {
                0.0
            }
        })
        .collect();
    let dofs = free_dofs(fine.dims(), &kept, &fixed);
    let held = held_nodes(&fixed);
    steps.setup();
    let (solver, u, stats) = linear_solve(problem, fixed, &moduli, &force, steps)?;
    // Forces sit only on free DOFs of kept material (the selection was mapped that way,
    // and a fixed DOF's force is a reaction the solver ignores), so fᵀu is the compliance.
    let compliance = fem::par::dot(&force, &u);
    // Material stress E·ε on every kept element (the solver scales by the modulus given).
    let full: Vec<f64> = kept
        .iter()
        .map(|&k| {
            if k {
                problem.material.youngs_modulus
            } else {
                0.0
            }
        })
        .collect();
    let von_mises = solver.element_von_mises(&u, &full);
    drop(full);
    let peaks = Peaks::of(fine, [&loaded, &held], &u, &von_mises, &kept, &fill);
    let solid_count = solid.iter().filter(|s| **s).count();
    let material_volume: f64 = fill.iter().sum();
    let reference = problem.reference_voxels * fine.sub.pow(3);
    Ok(Solution {
        results: CaseResults {
            max_displacement_mm: peaks.displacement,
            max_displacement_all_mm: peaks.displacement_all,
            max_von_mises_mpa: peaks.von_mises,
            compliance,
            max_von_mises_all_mpa: peaks.von_mises_all,
            von_mises_p99_mpa: peaks.von_mises_p99,
            von_mises_p99_struts_mpa: peaks.von_mises_p99_struts,
            voxel_volume_fraction: if reference > 0 {
                material_volume / reference as f64
            } else {
                0.0
            },
            element_size_mm: fine.h(),
            elements: kept_count,
            disconnected_elements: solid_count - kept_count,
            dofs,
            cg_iterations: stats.iterations,
            relative_residual: stats.relative_residual,
            solve_s: t0.elapsed().as_secs_f64(),
            error_estimate: None,
        },
        u,
        von_mises,
        kept,
    })
}

/// The fixed DOFs (3 per fine node): each support's fine nodes that touch `solid`.
fn fixed_dofs(problem: &Problem, solid: &[bool]) -> Result<Vec<bool>, Diagnostic> {
    let fine = &problem.fine;
    let mut fixed = vec![false; 3 * fine.grid.num_nodes()];
    for s in problem.supports {
        let Some(b) = selection_box(problem.grid, fine, &s.nodes) else {
            return Err(no_material("support", &s.name, fine));
        };
        let nodes = nodes_in_box(fine.dims(), b, |e| solid[e]);
        if nodes.is_empty() {
            return Err(no_material("support", &s.name, fine));
        }
        for n in nodes {
            for d in 0..3 {
                fixed[3 * n + d] |= s.fix[d];
            }
        }
    }
    Ok(fixed)
}

/// Per element: solid, and in a face-connected piece whose fixed DOFs hold all six rigid
/// motions (`fem::stability`).
fn held_material(dims: Dims, solid: &[bool], fixed: &[bool]) -> Vec<bool> {
    let comps = fem::face_components(dims, solid);
    let held: Vec<bool> = fem::stability::free_motions(dims, &comps, fixed)
        .into_iter()
        .map(|free| free == 0)
        .collect();
    comps
        .id
        .iter()
        .map(|&c| c != Components::NONE && held[c as usize])
        .collect()
}

/// The nodal forces (3 per fine node) and the loaded fine nodes (ascending): each load's
/// total force shared equally by its fine nodes that touch `kept` material. A load with
/// no such node is an error that says whether material is there at all.
fn nodal_forces(
    problem: &Problem,
    solid: &[bool],
    kept: &[bool],
) -> Result<(Vec<f64>, Vec<usize>), Diagnostic> {
    let fine = &problem.fine;
    let mut force = vec![0.0; 3 * fine.grid.num_nodes()];
    let mut loaded: Vec<usize> = Vec::new();
    for l in problem.loads {
        let Some(b) = selection_box(problem.grid, fine, &l.nodes) else {
            return Err(no_material("load", &l.name, fine));
        };
        let nodes = nodes_in_box(fine.dims(), b, |e| kept[e]);
        if nodes.is_empty() {
            if nodes_in_box(fine.dims(), b, |e| solid[e]).is_empty() {
                return Err(no_material("load", &l.name, fine));
            }
            return Err(Diagnostic::error(
                "fgl::analyze::load_not_supported",
                format!(
                    "load `{}`: the lattice material under it is not connected to any support \
                     in the {:.4} mm analysis model",
                    l.name,
                    fine.h()
                ),
            )
            .with_help(
                "the struts there are cut off (or joined only along an element edge) at \
                 this resolution; refine `analyze.resolution`",
            ));
        }
        let share = 1.0 / nodes.len() as f64;
        for &n in &nodes {
            for d in 0..3 {
                force[3 * n + d] += l.force[d] * share;
            }
        }
        loaded.extend(nodes);
    }
    loaded.sort_unstable();
    loaded.dedup();
    Ok((force, loaded))
}

/// The fine nodes with a fixed DOF, ascending.
fn held_nodes(fixed: &[bool]) -> Vec<usize> {
    (0..fixed.len() / 3)
        .filter(|&n| fixed[3 * n] || fixed[3 * n + 1] || fixed[3 * n + 2])
        .collect()
}

/// Free DOFs of the system: the DOFs of nodes of kept elements that no support fixes.
fn free_dofs(dims: Dims, kept: &[bool], fixed: &[bool]) -> usize {
    let mut touched = vec![false; dims.num_nodes()];
    for (e, &k) in kept.iter().enumerate() {
        if k {
            let [i, j, kk] = dims.voxel_ijk(e);
            for n in dims.voxel_nodes(i, j, kk) {
                touched[n] = true;
            }
        }
    }
    (0..dims.num_nodes())
        .filter(|&n| touched[n])
        .map(|n| (0..3).filter(|&d| !fixed[3 * n + d]).count())
        .sum()
}

/// One `fem` solve of the model: the solver (for the stresses), the displacements and
/// the CG statistics.
fn linear_solve(
    problem: &Problem,
    fixed: Vec<bool>,
    moduli: &[f64],
    force: &[f64],
    steps: &super::Steps,
) -> Result<(Solver, Vec<f64>, SolveStats), Diagnostic> {
    let fem_err = |e: fem::FemError| {
        Diagnostic::error("fgl::analyze::solver", format!("analysis failed: {e}")).with_help(
            "this should not happen for a supported, connected model; please report the spec",
        )
    };
    let fine = &problem.fine;
    let nu = problem.material.poisson_ratio;
    let mut solver = Solver::with_element(
        fine.dims(),
        fine.h(),
        nu,
        problem.element,
        fixed,
        problem.threads,
    )
    .map_err(fem_err)?;
    solver.set_moduli(moduli).map_err(fem_err)?;
    let mut u = vec![0.0; force.len()];
    let opts = SolveOptions {
        tolerance: SOLVE_TOLERANCE,
        max_iterations: MAX_CG_ITERATIONS,
    };
    let stats = solver
        .solve_reporting(force, &mut u, opts, &|it, rel| steps.iterated(it, rel))
        .map_err(fem_err)?;
    Ok((solver, u, stats))
}

/// The displacement and stress maxima of a solution, with and without the load zone, and
/// the stress percentile.
struct Peaks {
    displacement: f64,
    displacement_all: f64,
    von_mises: f64,
    von_mises_all: f64,
    von_mises_p99: f64,
    von_mises_p99_struts: f64,
}

impl Peaks {
    /// The load zone is the loaded nodes dilated by `LOAD_ZONE_VOXELS` design voxels per
    /// axis, as a node mask; an element is in it when all eight of its nodes are (the
    /// support zone likewise from the held nodes, for the struts' percentile). Stress
    /// summaries take kept elements at least `STRESS_MIN_FILL` full.
    fn of(
        fine: &FineGrid,
        [loaded, held]: [&[usize]; 2],
        u: &[f64],
        von_mises: &[f64],
        kept: &[bool],
        fill: &[f64],
    ) -> Peaks {
        let dims = fine.dims();
        let zone_nodes = dilate(dims, loaded, LOAD_ZONE_VOXELS * fine.sub);
        let support_nodes = dilate(dims, held, LOAD_ZONE_VOXELS * fine.sub);
        let mut displacement_all = 0.0f64;
        let mut displacement = 0.0f64;
        for n in 0..dims.num_nodes() {
            let m = (u[3 * n].powi(2) + u[3 * n + 1].powi(2) + u[3 * n + 2].powi(2)).sqrt();
            displacement_all = displacement_all.max(m);
            if !zone_nodes[n] {
                displacement = displacement.max(m);
            }
        }
        let mut von_mises_all = 0.0f64;
        let mut far = 0.0f64;
        let mut all: Vec<f64> = Vec::new();
        let mut struts: Vec<(f64, f64)> = Vec::new();
        for e in 0..dims.num_voxels() {
            if kept[e] && fill[e] >= STRESS_MIN_FILL {
                let s = von_mises[e];
                von_mises_all = von_mises_all.max(s);
                let [i, j, k] = dims.voxel_ijk(e);
                let nodes = dims.voxel_nodes(i, j, k);
                if !nodes.iter().all(|&n| zone_nodes[n]) {
                    far = far.max(s);
                    if !nodes.iter().all(|&n| support_nodes[n]) {
                        struts.push((s, fill[e]));
                    }
                }
                all.push(s);
            }
        }
        struts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = struts.iter().map(|p| p.1).sum();
        let mut acc = 0.0;
        let p99_struts = struts
            .iter()
            .find(|p| {
                acc += p.1;
                acc >= STRESS_PERCENTILE * total
            })
            .or(struts.last())
            .map_or(0.0, |p| p.0);
        all.sort_by(f64::total_cmp);
        let p99 = all
            .get(((all.len().saturating_sub(1)) as f64 * STRESS_PERCENTILE).round() as usize)
            .copied()
            .unwrap_or(0.0);
        Peaks {
            displacement,
            displacement_all,
            von_mises: far,
            von_mises_all,
            von_mises_p99: p99,
            von_mises_p99_struts: p99_struts,
        }
    }
}

/// Mask of the nodes within `r` nodes (per axis, a box) of any node in `seeds`: three
/// separable 1D dilations, each by a running count along one axis.
fn dilate(dims: Dims, seeds: &[usize], r: usize) -> Vec<bool> {
    let nodes = dims.nodes();
    let mut mask = vec![false; dims.num_nodes()];
    for &n in seeds {
        mask[n] = true;
    }
    let strides = [1, nodes[0], nodes[0] * nodes[1]];
    for axis in 0..3 {
        let len = nodes[axis];
        let stride = strides[axis];
        let mut out = vec![false; mask.len()];
        let mut line = vec![0usize; len + 1];
        for start in 0..mask.len() {
            // Visit each line once, from its first node.
            if !(start / stride).is_multiple_of(len) {
                continue;
            }
            line[0] = 0;
            for t in 0..len {
                line[t + 1] = line[t] + usize::from(mask[start + t * stride]);
            }
            for t in 0..len {
                let lo = t.saturating_sub(r);
                let hi = (t + r + 1).min(len);
                out[start + t * stride] = line[hi] > line[lo];
            }
        }
        mask = out;
    }
    mask
}
