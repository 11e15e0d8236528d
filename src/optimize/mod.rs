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

pub mod filter;

use crate::diag::Diagnostic;
use crate::fem::{self, FemError, SolveOptions, Solver};
use crate::ir::{Design, Grid, VoxelKind};
use filter::Filter;
use rayon::prelude::*;

/// The ersatz modulus of void, relative to the material's (modified SIMP).
pub const EMIN_RATIO: f64 = 1e-9;

/// CG stops at this relative residual. SIMP needs the compliance and its gradient to a few
/// digits. Measured on top3d's cantilevers (f32 V-cycle preconditioner): 30×10×2 ends at
/// iteration 71 with c = 2786.876 (top3d: 71, 2786.88) at 1e-5, 1e-6 and 1e-8 alike;
/// 60×20×4 ended at iteration 144 with c = 2417.14 (+0.02 % from top3d's 2416.66) at 1e-6
/// and at 142 with 2418.03 (+0.06 %) at 1e-8, but at 1e-5 it no longer met its stop and
/// ended after 200 iterations at 2406.24 (−0.43 %). 1e-6 saves a quarter of the CG
/// iterations of 1e-8 with two decades of margin over the tolerance where answers move.
/// (With the structure-of-arrays solver, whose sums round differently, 60×20×4 at 1e-6
/// runs all 200 iterations as top3d does and ends at c = 2416.39, −0.011 %: whether the
/// change drops below 0.01 near iteration 140 is that sensitive to rounding.)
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
    /// Compliance of the design analysed in this iteration, N·mm.
    pub compliance: f64,
    /// Mean filtered density of the design voxels after the update.
    pub volume_fraction: f64,
    /// Largest change of a design variable in the update.
    pub change: f64,
    /// CG iterations of this iteration's solve.
    pub cg_iterations: usize,
}

/// The optimizer's result: the filtered density per voxel (IR voxel order) and history.
#[derive(Clone, Debug, PartialEq)]
pub struct Densities {
    pub grid: Grid,
    pub rho: Vec<f64>,
    pub history: Vec<Iteration>,
    pub iterations: usize,
    /// Compliance of the last analysis.
    pub compliance: f64,
    /// Mean density of the design voxels of `rho`.
    pub volume_fraction: f64,
    /// Stopped on `tolerance` (not on `max_iterations`).
    pub converged: bool,
}

/// Run the optimizer on a design. `progress` is called after every iteration with its
/// number (from 1) and record.
pub fn optimize(
    design: &Design,
    progress: &mut dyn FnMut(usize, &Iteration),
) -> Result<Densities, Vec<Diagnostic>> {
    let settings = design.optimize.ok_or_else(|| {
        vec![Diagnostic::error(
            "fgl::optimize::no_settings",
            "the design has no `optimize` block",
        )
        .with_help("add `optimize { volume_fraction = 30 % }` to the design")]
    })?;
    let grid = design.grid;
    let n = [grid.nx, grid.ny, grid.nz];
    let nel = grid.num_voxels();
    if design.voxels.len() != nel {
        return Err(vec![internal(format!(
            "{} voxel kinds for {nel} voxels",
            design.voxels.len()
        ))]);
    }
    let e0 = design.material.youngs_modulus;
    let emin = EMIN_RATIO * e0;
    let p = settings.penalty;

    // Boundary conditions.
    let ndof = 3 * grid.num_nodes();
    let mut fixed = vec![false; ndof];
    for s in &design.supports {
        for &node in &s.nodes {
            for d in 0..3 {
                if s.fix[d] && node < grid.num_nodes() {
                    fixed[3 * node + d] = true;
                }
            }
        }
    }
    let mut force = vec![0.0; ndof];
    for l in &design.loads {
        let pn = l.force_per_node();
        for &node in &l.nodes {
            if node < grid.num_nodes() {
                for d in 0..3 {
                    force[3 * node + d] += pn[d];
                }
            }
        }
    }
    if force.iter().zip(&fixed).all(|(f, fx)| *f == 0.0 || *fx) {
        return Err(vec![Diagnostic::error(
            "fgl::optimize::no_force",
            "no load puts a force on a free node: there is nothing to optimize for",
        )
        .with_help(
            "give a `load` a non-zero `force` on nodes that no support fixes",
        )]);
    }
    // Mechanisms: every loaded node must be held by rigidly supported material.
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
        if let Err(u) = fem::check_supported(n, &material, &fixed, &l.nodes) {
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
    if !problems.is_empty() {
        return Err(problems);
    }

    let mut solver =
        Solver::new(n, grid.voxel, design.material.poisson_ratio, fixed).map_err(fem_error)?;
    let design_mask: Vec<bool> = design
        .voxels
        .iter()
        .map(|k| *k == VoxelKind::Design)
        .collect();
    let n_design = design_mask.iter().filter(|d| **d).count();
    let filter = Filter::new(n, settings.filter_radius / grid.voxel, design_mask.clone());
    let passive = |k: VoxelKind| if k == VoxelKind::Solid { 1.0 } else { 0.0 };
    let mut x: Vec<f64> = design
        .voxels
        .iter()
        .map(|&k| {
            if k == VoxelKind::Design {
                settings.target_density
            } else {
                passive(k)
            }
        })
        .collect();
    let mut x_phys = x.clone();
    let mut u = vec![0.0; ndof];
    let opts = SolveOptions {
        tolerance: CG_TOLERANCE,
        max_iterations: CG_MAX_ITERATIONS,
    };
    let mut history = Vec::new();
    let mut compliance = 0.0;
    let mut change = 1.0f64;
    let mut iteration = 0;
    let target = settings.target_density * n_design as f64;
    let design_sum = |v: &[f64]| -> f64 {
        let masked: Vec<f64> = v
            .par_iter()
            .zip(design_mask.par_iter())
            .map(|(a, d)| if *d { *a } else { 0.0 })
            .collect();
        fem::par::sum(&masked)
    };

    // The volume's sensitivity through the filter: the same every iteration.
    let ones: Vec<f64> = design_mask
        .iter()
        .map(|&d| if d { 1.0 } else { 0.0 })
        .collect();
    let dv = filter.sensitivities(&ones);
    while change > settings.tolerance && iteration < settings.max_iterations {
        iteration += 1;
        // FE analysis.
        let moduli: Vec<f64> = x_phys
            .par_iter()
            .map(|r| emin + r.powf(p) * (e0 - emin))
            .collect();
        solver.set_moduli(&moduli).map_err(fem_error)?;
        let stats = solver.solve(&force, &mut u, opts).map_err(fem_error)?;
        let ce = solver.unit_element_energies(&u);
        let energy: Vec<f64> = moduli
            .par_iter()
            .zip(ce.par_iter())
            .map(|(e, c)| e * c)
            .collect();
        compliance = fem::par::sum(&energy);
        if n_design == 0 {
            // Nothing to update: the analysis of the passive layout is the answer.
            history.push(Iteration {
                compliance,
                volume_fraction: 0.0,
                change: 0.0,
                cg_iterations: stats.iterations,
            });
            progress(iteration, history.last().expect("pushed"));
            change = 0.0;
            break;
        }
        // Sensitivities, filtered.
        let dc_raw: Vec<f64> = x_phys
            .par_iter()
            .zip(ce.par_iter())
            .zip(design_mask.par_iter())
            .map(|((r, c), d)| {
                if *d {
                    -p * (e0 - emin) * r.powf(p - 1.0) * c
                } else {
                    0.0
                }
            })
            .collect();
        let dc = filter.sensitivities(&dc_raw);
        // Optimality criteria with bisection on the volume multiplier.
        let update_one = |i: usize, lmid: f64| -> f64 {
            let xi = x[i];
            if !design_mask[i] {
                return xi;
            }
            let be = ((-dc[i]).max(0.0) / dv[i] / lmid).sqrt();
            let cand = xi * be;
            (xi - settings.move_limit)
                .max(cand.min(xi + settings.move_limit).min(1.0))
                .max(0.0)
        };
        let update = |lmid: f64| -> Vec<f64> {
            (0..x.len())
                .into_par_iter()
                .map(|i| update_one(i, lmid))
                .collect()
        };
        // The filter is linear and symmetric (`H_ij = H_ji` on design voxels), so the
        // filtered volume is `Σ_i (Hx)_i/Hs_i = Σ_j x_j (H(1/Hs))_j = x·dv`: each
        // bisection step costs one pass instead of a filter application. (Equal to the
        // filtered sum up to rounding.) The pass is fused with the update (no vector is
        // built) and summed over the chunks of `fem::par::sum`, in its order; small grids
        // run it on one thread (fifty short parallel passes cost more in wake-ups than
        // they save).
        let volume_at = |lmid: f64| -> f64 {
            let n = x.len();
            let chunk = |c: usize| -> f64 {
                let (lo, hi) = (c * fem::par::CHUNK, ((c + 1) * fem::par::CHUNK).min(n));
                (lo..hi)
                    .map(|i| {
                        if design_mask[i] {
                            update_one(i, lmid) * dv[i]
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
        };
        let mut l1 = 0.0f64;
        let mut l2 = OC_L2_START;
        let mut steps = 0;
        while steps < OC_MAX_BISECTIONS && volume_at(l2) > target {
            l2 *= 10.0;
            steps += 1;
        }
        let mut last = None;
        steps = 0;
        while (l2 - l1) / (l1 + l2) > OC_BISECTION_TOLERANCE && steps < OC_MAX_BISECTIONS {
            steps += 1;
            let lmid = 0.5 * (l2 + l1);
            last = Some(lmid);
            if volume_at(lmid) > target {
                l1 = lmid;
            } else {
                l2 = lmid;
            }
        }
        let x_new = match last {
            Some(lmid) => update(lmid),
            None => x.clone(),
        };
        x_phys = filter.densities(&x_new);
        let diffs: Vec<f64> = x_new
            .par_iter()
            .zip(x.par_iter())
            .map(|(a, b)| (a - b).abs())
            .collect();
        change = fem::par::max(&diffs).max(0.0);
        x = x_new;
        let rec = Iteration {
            compliance,
            volume_fraction: design_sum(&x_phys) / n_design as f64,
            change,
            cg_iterations: stats.iterations,
        };
        history.push(rec);
        progress(iteration, &rec);
    }
    let volume_fraction = if n_design == 0 {
        0.0
    } else {
        design_sum(&x_phys) / n_design as f64
    };
    Ok(Densities {
        grid,
        rho: x_phys,
        history,
        iterations: iteration,
        compliance,
        volume_fraction,
        converged: change <= settings.tolerance,
    })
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
