//! The topology optimizer: SIMP compliance minimisation as in Liu & Tovar's top3d (2014),
//! on the solver of `crate::fem`.
//!
//! Per iteration, in top3d's order: moduli `E = Emin + ρ̃^p (E0 − Emin)` with
//! `Emin = 1e-9·E0` from the filtered densities `ρ̃`; one linear solve (warm-started from
//! the previous displacements); compliance `c = Σ E_e u_eᵀK̂_e u_e`; sensitivities
//! `dc = −p (E0 − Emin) ρ̃^(p−1) u_eᵀK̂_e u_e`, `dv = 1`, both chained through the density
//! filter; the optimality-criteria update with move limit and a bisection on the volume
//! Lagrange multiplier; `change = max |x_new − x|`. It stops when `change ≤ tolerance` or
//! after `max_iterations`. The compliance reported for an iteration is the one analysed in
//! it (before its update), exactly as top3d prints it.
//!
//! Load cases: the objective is the weighted sum `Σ w_c c_c` of the cases' compliances.
//! The stiffness matrix is the same for every case, so each iteration builds the
//! operator and its multigrid hierarchy once (`Solver::set_moduli`) and solves once per
//! case (each warm-started from that case's last displacements); the sensitivities are
//! those of the sum, from `Σ w_c u_c,eᵀK̂_e u_c,e`. One case of weight 1 is run exactly as
//! without cases (no sum is formed), so its densities are bit-identical.
//!
//! Void voxels are held at ρ = 0 (they keep the ersatz stiffness `Emin`, so the system
//! stays regular), solid voxels at ρ = 1; both are outside the filter and the volume
//! constraint, which is the mean density of the design voxels.
//!
//! Cost: one CG solve per iteration (see `crate::fem::solver`; tolerance
//! [`CG_TOLERANCE`]) dominates. The rest is linear in the voxels: the element energies,
//! three filter applications (the new densities and the two sensitivity chains) and the
//! OC bisection, which tests the volume as `x·dv` — the filter is symmetric, so the mean
//! filtered density is that dot product — instead of filtering every trial design as
//! top3d does (≈ 30 filter applications saved per iteration).
//!
//! Invariants: the densities and the history are bit-identical for any thread count
//! (the solver's team cuts its work the same way for every size, and every sum here is
//! over `fem::par`'s fixed chunks in chunk order); the thread count is the caller's,
//! passed to [`optimize`]. A spec whose loads no support holds is refused before any
//! solve (`fem::check_supported`), with one diagnostic per load.

pub mod filter;

use crate::diag::Diagnostic;
use crate::fem::{self, FemError, SolveOptions, Solver};
use crate::ir::{Design, Grid, Optimize, VoxelKind};
use filter::Filter;
use rayon::prelude::*;

/// The ersatz modulus of void, relative to the material's (modified SIMP).
pub const EMIN_RATIO: f64 = 1e-9;

/// CG stops at this relative residual. SIMP needs the compliance and its gradient to a few
/// digits: on top3d's cantilevers the run ends at top3d's iteration and compliance (30×10×2)
/// or within 0.06 % of its compliance (60×20×4) at 1e-6 and 1e-8 alike, and first moves
/// away at 1e-5 (the runs are in bench/RESULTS.md). 1e-6 keeps a decade of margin over
/// that and needs about a quarter fewer CG iterations than 1e-8.
pub const CG_TOLERANCE: f64 = 1e-6;

/// CG iteration limit per solve: a multigrid-preconditioned solve takes 5–60; hitting this
/// means the system is (numerically) singular and is reported, not retried.
pub const CG_MAX_ITERATIONS: usize = 500;

/// top3d's bisection bracket for the volume multiplier and its stopping rule
/// `(l2 − l1)/(l1 + l2) > 1e-3`. The upper end is widened when it does not bracket (large
/// forces or small moduli); the step cap ends the search if the volume cannot be reached
/// (e.g. `volume_fraction = 1`).
const OC_L2_START: f64 = 1e9;
const OC_BISECTION_TOLERANCE: f64 = 1e-3;
const OC_MAX_BISECTIONS: usize = 400;

/// Up to this many voxels the OC bisection's volume passes run on one thread.
const SEQUENTIAL_OC_LEN: usize = 1 << 16;

/// One design iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// Compliance of the design analysed in this iteration, N·mm (the weighted sum over
    /// the load cases).
    pub compliance: f64,
    /// Mean filtered density of the design voxels after the update.
    pub volume_fraction: f64,
    /// Largest change of a design variable in the update.
    pub change: f64,
    /// CG iterations of this iteration's solves (all load cases).
    pub cg_iterations: usize,
}

/// The optimizer's result: the filtered density per voxel (IR voxel order) and history.
#[derive(Clone, Debug, PartialEq)]
pub struct Densities {
    pub grid: Grid,
    pub rho: Vec<f64>,
    pub history: Vec<Iteration>,
    pub iterations: usize,
    /// Compliance of the last analysis: the weighted sum of the cases' compliances.
    pub compliance: f64,
    /// Each load case's compliance in the last analysis (unweighted; the order of
    /// `Design::cases`).
    pub case_compliances: Vec<f64>,
    /// Mean density of the design voxels of `rho`.
    pub volume_fraction: f64,
    /// Stopped on `tolerance` (not on `max_iterations`).
    pub converged: bool,
}

/// Run the optimizer on a design, its solver on a team of `threads` (the densities do
/// not depend on it). `progress` is called after every iteration with its number (from
/// 1) and record.
pub fn optimize(
    design: &Design,
    threads: usize,
    progress: &mut dyn FnMut(usize, &Iteration),
) -> Result<Densities, Vec<Diagnostic>> {
    let settings = design.optimize.ok_or_else(|| {
        vec![Diagnostic::error(
            "fgl::optimize::no_settings",
            "the design has no `optimize` block",
        )
        .with_help("add `optimize { volume_fraction = 30 % }` to the design")]
    })?;
    let nel = design.grid.num_voxels();
    if design.voxels.len() != nel {
        return Err(vec![internal(format!(
            "{} voxel kinds for {nel} voxels",
            design.voxels.len()
        ))]);
    }
    let (fixed, forces) = boundary_conditions(design)?;
    check_mechanisms(design, &fixed)?;
    let mut simp = Simp::new(design, settings, fixed, forces, threads)?;
    while !simp.finished
        && simp.change > settings.tolerance
        && simp.iteration < settings.max_iterations
    {
        let rec = simp.step()?;
        progress(simp.iteration, &rec);
    }
    Ok(simp.finish())
}

/// Each load case's compliance (N·mm, the order of `Design::cases`, unweighted) of a
/// given density field `rho` (one filtered density per voxel, IR order, as
/// [`Densities::rho`]) under the design's supports, material and SIMP penalty: the
/// analysis the optimizer makes of its own design, for any design — e.g. one optimized
/// for another case. The solver runs on `threads`.
pub fn evaluate(design: &Design, rho: &[f64], threads: usize) -> Result<Vec<f64>, Vec<Diagnostic>> {
    let grid = design.grid;
    if rho.len() != grid.num_voxels() || design.voxels.len() != grid.num_voxels() {
        return Err(vec![internal(format!(
            "{} densities and {} voxel kinds for {} voxels",
            rho.len(),
            design.voxels.len(),
            grid.num_voxels()
        ))]);
    }
    let (fixed, forces) = boundary_conditions(design)?;
    check_mechanisms(design, &fixed)?;
    let p = design.optimize.map_or(3.0, |o| o.penalty);
    let e0 = design.material.youngs_modulus;
    let emin = EMIN_RATIO * e0;
    let moduli: Vec<f64> = rho
        .par_iter()
        .map(|r| emin + r.powf(p) * (e0 - emin))
        .collect();
    let nu = design.material.poisson_ratio;
    let mut solver = Solver::new(grid.dims(), grid.voxel, nu, fixed, threads).map_err(fem_error)?;
    solver.set_moduli(&moduli).map_err(fem_error)?;
    let opts = SolveOptions {
        tolerance: CG_TOLERANCE,
        max_iterations: CG_MAX_ITERATIONS,
    };
    let mut out = Vec::with_capacity(forces.len());
    for force in &forces {
        let mut u = vec![0.0; force.len()];
        solver.solve(force, &mut u, opts).map_err(fem_error)?;
        let ce = solver.unit_element_energies(&u);
        let energy: Vec<f64> = moduli
            .par_iter()
            .zip(ce.par_iter())
            .map(|(e, c)| e * c)
            .collect();
        out.push(fem::par::sum(&energy));
    }
    Ok(out)
}

/// One vector per load case (its nodal forces, its displacements or its element energies).
type CaseVectors = Vec<Vec<f64>>;

/// The fixed DOFs and, per load case, the nodal forces (3 per node) of its loads; an
/// error when a case puts no force on a free node.
fn boundary_conditions(design: &Design) -> Result<(Vec<bool>, CaseVectors), Vec<Diagnostic>> {
    let nodes = design.grid.num_nodes();
    let mut fixed = vec![false; 3 * nodes];
    for s in &design.supports {
        for &node in s.nodes.iter().filter(|&&n| n < nodes) {
            for d in 0..3 {
                if s.fix[d] {
                    fixed[3 * node + d] = true;
                }
            }
        }
    }
    let cases = design.cases.len().max(1);
    let mut forces = vec![vec![0.0; 3 * nodes]; cases];
    for l in &design.loads {
        let force = &mut forces[l.case.min(cases - 1)];
        for (node, pn) in l.node_forces().filter(|&(n, _)| n < nodes) {
            for d in 0..3 {
                force[3 * node + d] += pn[d];
            }
        }
    }
    let mut problems = Vec::new();
    for (c, force) in forces.iter().enumerate() {
        if force.iter().zip(&fixed).all(|(f, fx)| *f == 0.0 || *fx) {
            let what = match design.cases.get(c) {
                Some(case) if design.cases.len() > 1 => format!("load case `{}`", case.name),
                _ => "no load".to_string(),
            };
            let msg = if design.cases.len() > 1 {
                format!("{what} puts no force on a free node: it has nothing to optimize for")
            } else {
                "no load puts a force on a free node: there is nothing to optimize for".into()
            };
            problems.push(
                Diagnostic::error("fgl::optimize::no_force", msg)
                    .with_help("give a `load` a non-zero `force` on nodes that no support fixes"),
            );
        }
    }
    if problems.is_empty() {
        Ok((fixed, forces))
    } else {
        Err(problems)
    }
}

/// Mechanisms: every loaded node must be held by rigidly supported material
/// (`fem::check_supported` on the non-void voxels), one diagnostic per load that is not.
fn check_mechanisms(design: &Design, fixed: &[bool]) -> Result<(), Vec<Diagnostic>> {
    let grid = design.grid;
    let material: Vec<bool> = design
        .voxels
        .iter()
        .map(|k| *k != VoxelKind::Void)
        .collect();
    let mut problems = Vec::new();
    for l in &design.loads {
        if l.force == [0.0; 3] {
            continue;
        }
        if let Err(u) = fem::check_supported(grid.dims(), &material, fixed, &l.nodes) {
            let what = if u.free_motions == 6 {
                "no support holds the material it acts on".to_string()
            } else {
                format!(
                    "the supports leave the material it acts on free to move as a rigid body \
                     ({} of 6 motions unrestrained)",
                    u.free_motions
                )
            };
            let (i, j, k) = grid.node_ijk(u.node);
            problems.push(
                Diagnostic::error(
                    "fgl::optimize::mechanism",
                    format!(
                        "load `{}` cannot be carried: {what} (node ({i}, {j}, {k}))",
                        l.name
                    ),
                )
                .with_help(
                    "the stiffness matrix would be singular; add a `support` on the part the \
                     load acts on (e.g. `on = face(x_min)`, `fix = all`), or connect that part \
                     to a supported one through non-void voxels sharing faces",
                ),
            );
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems)
    }
}

/// The state of one SIMP run between iterations.
struct Simp {
    settings: Optimize,
    grid: Grid,
    e0: f64,
    emin: f64,
    solver: Solver,
    /// Per load case: its nodal forces and its weight.
    forces: Vec<Vec<f64>>,
    weights: Vec<f64>,
    filter: Filter,
    /// Per voxel: a design voxel (not passive).
    design_mask: Vec<bool>,
    n_design: usize,
    /// The volume's sensitivity through the filter (the same every iteration).
    dv: Vec<f64>,
    /// The design variables and their filtered densities.
    x: Vec<f64>,
    x_phys: Vec<f64>,
    /// Per load case, the last displacements (its next solve's start).
    u: Vec<Vec<f64>>,
    history: Vec<Iteration>,
    compliance: f64,
    case_compliances: Vec<f64>,
    change: f64,
    iteration: usize,
    /// Nothing to update (no design voxel): the first analysis is the answer.
    finished: bool,
}

impl Simp {
    fn new(
        design: &Design,
        settings: Optimize,
        fixed: Vec<bool>,
        forces: Vec<Vec<f64>>,
        threads: usize,
    ) -> Result<Simp, Vec<Diagnostic>> {
        let grid = design.grid;
        let n = [grid.nx, grid.ny, grid.nz];
        let e0 = design.material.youngs_modulus;
        let nu = design.material.poisson_ratio;
        let solver = Solver::new(grid.dims(), grid.voxel, nu, fixed, threads).map_err(fem_error)?;
        let design_mask: Vec<bool> = design
            .voxels
            .iter()
            .map(|k| *k == VoxelKind::Design)
            .collect();
        let n_design = design_mask.iter().filter(|d| **d).count();
        let filter = Filter::new(n, settings.filter_radius / grid.voxel, design_mask.clone());
        let x: Vec<f64> = design
            .voxels
            .iter()
            .map(|&k| match k {
                VoxelKind::Design => settings.target_density,
                VoxelKind::Solid => 1.0,
                VoxelKind::Void => 0.0,
            })
            .collect();
        let ones: Vec<f64> = design_mask
            .iter()
            .map(|&d| if d { 1.0 } else { 0.0 })
            .collect();
        let dv = filter.sensitivities(&ones);
        Ok(Simp {
            settings,
            grid,
            e0,
            emin: EMIN_RATIO * e0,
            solver,
            u: forces.iter().map(|f| vec![0.0; f.len()]).collect(),
            weights: (0..forces.len())
                .map(|c| design.cases.get(c).map_or(1.0, |k| k.weight))
                .collect(),
            forces,
            filter,
            design_mask,
            n_design,
            dv,
            x_phys: x.clone(),
            x,
            history: Vec::new(),
            compliance: 0.0,
            case_compliances: Vec::new(),
            change: 1.0,
            iteration: 0,
            finished: false,
        })
    }

    /// One design iteration: analysis, sensitivities, OC update; returns its record.
    fn step(&mut self) -> Result<Iteration, Vec<Diagnostic>> {
        self.iteration += 1;
        let (moduli, ces, cg_iterations) = self.analyse()?;
        self.case_compliances = ces
            .iter()
            .map(|ce| {
                let energy: Vec<f64> = moduli
                    .par_iter()
                    .zip(ce.par_iter())
                    .map(|(e, c)| e * c)
                    .collect();
                fem::par::sum(&energy)
            })
            .collect();
        self.compliance = weighted_sum(&self.weights, &self.case_compliances);
        let ce = self.weighted_energies(ces);
        if self.n_design == 0 {
            // Nothing to update: the analysis of the passive layout is the answer.
            self.change = 0.0;
            self.finished = true;
            return Ok(self.record(Iteration {
                compliance: self.compliance,
                volume_fraction: 0.0,
                change: 0.0,
                cg_iterations,
            }));
        }
        let dc = self.sensitivities(&ce);
        let x_new = self.oc_update(&dc);
        self.x_phys = self.filter.densities(&x_new);
        let diffs: Vec<f64> = x_new
            .par_iter()
            .zip(self.x.par_iter())
            .map(|(a, b)| (a - b).abs())
            .collect();
        self.change = fem::par::max(&diffs).max(0.0);
        self.x = x_new;
        Ok(self.record(Iteration {
            compliance: self.compliance,
            volume_fraction: self.design_sum(&self.x_phys) / self.n_design as f64,
            change: self.change,
            cg_iterations,
        }))
    }

    fn record(&mut self, rec: Iteration) -> Iteration {
        self.history.push(rec);
        rec
    }

    /// The FE analysis of the current densities: the moduli, per load case the unit
    /// element energies `u_eᵀK̂_e u_e`, and the CG iterations of all solves. One operator
    /// and one multigrid hierarchy (`set_moduli`) serve every case: only the right-hand
    /// sides differ, and each case starts from its own last displacements.
    fn analyse(&mut self) -> Result<(Vec<f64>, CaseVectors, usize), Vec<Diagnostic>> {
        let (p, e0, emin) = (self.settings.penalty, self.e0, self.emin);
        let moduli: Vec<f64> = self
            .x_phys
            .par_iter()
            .map(|r| emin + r.powf(p) * (e0 - emin))
            .collect();
        self.solver.set_moduli(&moduli).map_err(fem_error)?;
        let opts = SolveOptions {
            tolerance: CG_TOLERANCE,
            max_iterations: CG_MAX_ITERATIONS,
        };
        let mut ces = Vec::with_capacity(self.forces.len());
        let mut iterations = 0;
        for (force, u) in self.forces.iter().zip(self.u.iter_mut()) {
            let stats = self.solver.solve(force, u, opts).map_err(fem_error)?;
            iterations += stats.iterations;
            ces.push(self.solver.unit_element_energies(u));
        }
        Ok((moduli, ces, iterations))
    }

    /// `Σ_c w_c ce_c` per voxel: the energies the sensitivities of the weighted compliance
    /// are made of. One case is passed through untouched (its weight is 1 unless a `case`
    /// block says otherwise), so a one-case design runs exactly as before cases existed.
    fn weighted_energies(&self, mut ces: Vec<Vec<f64>>) -> Vec<f64> {
        if ces.len() == 1 && self.weights[0] == 1.0 {
            return ces.pop().unwrap_or_default();
        }
        let n = ces.first().map_or(0, Vec::len);
        (0..n)
            .into_par_iter()
            .map(|e| {
                ces.iter()
                    .zip(&self.weights)
                    .map(|(ce, w)| w * ce[e])
                    .sum::<f64>()
            })
            .collect()
    }

    /// The compliance sensitivities chained through the filter.
    fn sensitivities(&self, ce: &[f64]) -> Vec<f64> {
        let (p, e0, emin) = (self.settings.penalty, self.e0, self.emin);
        let dc_raw: Vec<f64> = self
            .x_phys
            .par_iter()
            .zip(ce.par_iter())
            .zip(self.design_mask.par_iter())
            .map(|((r, c), d)| {
                if *d {
                    -p * (e0 - emin) * r.powf(p - 1.0) * c
                } else {
                    0.0
                }
            })
            .collect();
        self.filter.sensitivities(&dc_raw)
    }

    /// The optimality-criteria update with move limit and top3d's bisection on the volume
    /// multiplier; the new design variables.
    fn oc_update(&self, dc: &[f64]) -> Vec<f64> {
        let target = self.settings.target_density * self.n_design as f64;
        let mut l1 = 0.0f64;
        let mut l2 = OC_L2_START;
        let mut steps = 0;
        while steps < OC_MAX_BISECTIONS && self.volume_at(dc, l2) > target {
            l2 *= 10.0;
            steps += 1;
        }
        let mut last = None;
        steps = 0;
        while (l2 - l1) / (l1 + l2) > OC_BISECTION_TOLERANCE && steps < OC_MAX_BISECTIONS {
            steps += 1;
            let lmid = 0.5 * (l2 + l1);
            last = Some(lmid);
            if self.volume_at(dc, lmid) > target {
                l1 = lmid;
            } else {
                l2 = lmid;
            }
        }
        match last {
            Some(lmid) => (0..self.x.len())
                .into_par_iter()
                .map(|i| self.update_one(dc, i, lmid))
                .collect(),
            None => self.x.clone(),
        }
    }

    /// Voxel `i`'s updated variable for multiplier `lmid` (passive voxels unchanged).
    #[inline]
    fn update_one(&self, dc: &[f64], i: usize, lmid: f64) -> f64 {
        let xi = self.x[i];
        if !self.design_mask[i] {
            return xi;
        }
        let m = self.settings.move_limit;
        let be = ((-dc[i]).max(0.0) / self.dv[i] / lmid).sqrt();
        let cand = xi * be;
        (xi - m).max(cand.min(xi + m).min(1.0)).max(0.0)
    }

    /// The filtered volume of the update at `lmid`. The filter is linear and symmetric
    /// (`H_ij = H_ji` on design voxels), so the filtered volume is
    /// `Σ_i (Hx)_i/Hs_i = Σ_j x_j (H(1/Hs))_j = x·dv`: each bisection step costs one pass
    /// instead of a filter application (equal to the filtered sum up to rounding). The
    /// pass is fused with the update (no vector is built) and summed over the chunks of
    /// `fem::par::sum`, in its order; small grids run it on one thread (fifty short
    /// parallel passes cost more in wake-ups than they save).
    fn volume_at(&self, dc: &[f64], lmid: f64) -> f64 {
        let n = self.x.len();
        let chunk = |c: usize| -> f64 {
            let (lo, hi) = (c * fem::par::CHUNK, ((c + 1) * fem::par::CHUNK).min(n));
            (lo..hi)
                .map(|i| {
                    if self.design_mask[i] {
                        self.update_one(dc, i, lmid) * self.dv[i]
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
        };
        let count = n.div_ceil(fem::par::CHUNK);
        let parts: Vec<f64> = if n <= SEQUENTIAL_OC_LEN {
            (0..count).map(chunk).collect()
        } else {
            (0..count).into_par_iter().map(chunk).collect()
        };
        parts.into_iter().sum()
    }

    /// `Σ v` over the design voxels, in `fem::par::sum`'s order.
    fn design_sum(&self, v: &[f64]) -> f64 {
        let masked: Vec<f64> = v
            .par_iter()
            .zip(self.design_mask.par_iter())
            .map(|(a, d)| if *d { *a } else { 0.0 })
            .collect();
        fem::par::sum(&masked)
    }

    fn finish(self) -> Densities {
        let volume_fraction = if self.n_design == 0 {
            0.0
        } else {
            self.design_sum(&self.x_phys) / self.n_design as f64
        };
        Densities {
            grid: self.grid,
            converged: self.change <= self.settings.tolerance,
            rho: self.x_phys,
            history: self.history,
            iterations: self.iteration,
            compliance: self.compliance,
            case_compliances: self.case_compliances,
            volume_fraction,
        }
    }
}

/// `Σ w_c c_c` in case order; one case of weight 1 gives its compliance bit for bit.
fn weighted_sum(weights: &[f64], values: &[f64]) -> f64 {
    let mut terms = weights.iter().zip(values).map(|(w, c)| w * c);
    let first = terms.next().unwrap_or(0.0);
    terms.fold(first, |s, t| s + t)
}

fn internal(msg: String) -> Diagnostic {
    Diagnostic::error("fgl::optimize::internal", msg)
        .with_help("this is a bug in fglc; please report it with the spec")
}

fn fem_error(e: FemError) -> Vec<Diagnostic> {
    let d = match &e {
        FemError::Singular { .. } => Diagnostic::error("fgl::optimize::singular", e.to_string())
            .with_help(
                "the structure can move without deforming (a mechanism): check that the \
                 supports hold every part the loads act on",
            ),
        FemError::NotConverged { .. } => {
            Diagnostic::error("fgl::optimize::not_converged", e.to_string()).with_help(
                "the stiffness matrix is nearly singular; look for parts joined only by an edge \
             or a corner, or supports that barely hold the structure",
            )
        }
        FemError::LoadOnEmpty { .. } => {
            Diagnostic::error("fgl::optimize::load_on_void", e.to_string())
                .with_help("move the load onto nodes of non-void voxels")
        }
        FemError::BadInput { .. } => internal(e.to_string()),
    };
    vec![d]
}
