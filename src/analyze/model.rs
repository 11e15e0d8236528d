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
use crate::fem::{self, SolveOptions, Solver};
use crate::ir::{Grid, Load, Material, Support};
use nalgebra::{Matrix6, SymmetricEigen, Vector6};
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

/// A component is rigidly supported when the smallest eigenvalue of its normalised
/// rigid-body Gram matrix is above this fraction of the largest (as in
/// `fem::stability`: a real constraint gives ≳ (h/L)², rounding ~1e-16).
const RANK_TOLERANCE: f64 = 1e-12;

/// The fine grid of the FE model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FineGrid {
    /// Elements per axis.
    pub n: [usize; 3],
    /// Element edge, mm.
    pub h: f64,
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
            n: [grid.nx * sub, grid.ny * sub, grid.nz * sub],
            h: grid.voxel / s,
            sub,
        })
    }
    pub fn num_elements(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    pub fn num_nodes(&self) -> usize {
        (self.n[0] + 1) * (self.n[1] + 1) * (self.n[2] + 1)
    }
    pub fn node(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)
    }
    pub fn node_ijk(&self, n: usize) -> [usize; 3] {
        let (sx, sy) = (self.n[0] + 1, self.n[1] + 1);
        [n % sx, (n / sx) % sy, n / (sx * sy)]
    }
    pub fn element(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// The (up to 8) elements around node `(i, j, k)`.
    fn elements_around(&self, [i, j, k]: [usize; 3], out: &mut Vec<usize>) {
        out.clear();
        for ek in k.saturating_sub(1)..=k.min(self.n[2] - 1) {
            for ej in j.saturating_sub(1)..=j.min(self.n[1] - 1) {
                for ei in i.saturating_sub(1)..=i.min(self.n[0] - 1) {
                    out.push(self.element(ei, ej, ek));
                }
            }
        }
    }
    /// The voxel grid for `voxelize` (same elements, same order).
    pub fn voxel_grid(&self) -> super::voxelize::VoxelGrid {
        super::voxelize::VoxelGrid {
            nx: self.n[0],
            ny: self.n[1],
            nz: self.n[2],
            h: self.h,
        }
    }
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
    /// Wall time of the solver set-up and solve, s.
    pub solve_s: f64,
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

/// The fine nodes in `b` (x fastest, ascending index) for which `touch` holds.
fn nodes_in_box(
    fine: &FineGrid,
    b: [[usize; 2]; 3],
    mut touch: impl FnMut([usize; 3]) -> bool,
) -> Vec<usize> {
    let mut out = Vec::new();
    for k in b[2][0]..=b[2][1] {
        for j in b[1][0]..=b[1][1] {
            for i in b[0][0]..=b[0][1] {
                if touch([i, j, k]) {
                    out.push(fine.node(i, j, k));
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
            fine.h
        ),
    )
    .with_help(
        "the lattice leaves that region empty at this resolution; move the selection onto \
         material (e.g. a face instead of an edge), or refine `analyze.resolution`",
    )
}

/// Union-find root with path halving.
fn find(p: &mut [u32], mut a: usize) -> usize {
    while p[a] as usize != a {
        p[a] = p[p[a] as usize];
        a = p[a] as usize;
    }
    a
}

/// Per solid element, its face-connected component id (ids in order of first element),
/// `u32::MAX` for empty elements; and the number of components.
fn components(fine: &FineGrid, solid: &[bool]) -> (Vec<u32>, usize) {
    let [nx, ny, nz] = fine.n;
    let nel = fine.num_elements();
    let mut parent: Vec<u32> = (0..nel as u32).collect();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let e = fine.element(i, j, k);
                if !solid[e] {
                    continue;
                }
                let link = |f: usize, parent: &mut Vec<u32>| {
                    if solid[f] {
                        let (ra, rb) = (find(parent, e), find(parent, f));
                        if ra != rb {
                            parent[ra.max(rb)] = ra.min(rb) as u32;
                        }
                    }
                };
                if i + 1 < nx {
                    link(e + 1, &mut parent);
                }
                if j + 1 < ny {
                    link(e + nx, &mut parent);
                }
                if k + 1 < nz {
                    link(e + nx * ny, &mut parent);
                }
            }
        }
    }
    let mut id = vec![u32::MAX; nel];
    let mut count = 0usize;
    for e in 0..nel {
        if solid[e] {
            let r = find(&mut parent, e);
            if id[r] == u32::MAX {
                id[r] = count as u32;
                count += 1;
            }
            id[e] = id[r];
        }
    }
    (id, count)
}

/// Solve the structure whose solid fine elements are `solid` under the spec's supports and
/// loads (coarse node selections on `grid`). `reference_voxels`: number of design voxels
/// that are not void (the reference volume of `voxel_volume_fraction`). The thresholded
/// model: [`solve_fill`] with fill 1 on solid elements and 0 elsewhere.
pub fn solve(
    grid: &Grid,
    fine: &FineGrid,
    solid: &[bool],
    material: &Material,
    supports: &[Support],
    loads: &[Load],
    reference_voxels: usize,
) -> Result<Solution, Diagnostic> {
    let fill: Vec<f64> = solid.iter().map(|&s| if s { 1.0 } else { 0.0 }).collect();
    solve_fill(
        grid,
        fine,
        &fill,
        material,
        supports,
        loads,
        reference_voxels,
    )
}

/// Solve the partial-volume (ersatz-material) model: element `e` has Young's modulus
/// `E · fill[e]` (its inside volume fraction, in [0, 1]); elements with
/// `fill < MIN_FILL` are void. Supports, loads, well-posedness and results as in
/// [`solve`]; `voxel_volume_fraction` is the model's material volume `Σ fill` over the
/// reference. Stresses are the material's, `E · ε` (not the element average `E·fill·ε`),
/// and the stress summaries leave out elements less than `STRESS_MIN_FILL` full, whose
/// strain is that of a soft stand-in, not of the material's surface.
pub fn solve_fill(
    grid: &Grid,
    fine: &FineGrid,
    fill: &[f64],
    material: &Material,
    supports: &[Support],
    loads: &[Load],
    reference_voxels: usize,
) -> Result<Solution, Diagnostic> {
    let t0 = std::time::Instant::now();
    let nel = fine.num_elements();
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
    let solid = &solid[..];
    let nnodes = fine.num_nodes();
    let mut around = Vec::with_capacity(8);
    let touches = |ijk: [usize; 3], mask: &dyn Fn(usize) -> bool, around: &mut Vec<usize>| {
        fine.elements_around(ijk, around);
        around.iter().any(|&e| mask(e))
    };

    // Supports.
    let mut fixed = vec![false; 3 * nnodes];
    for s in supports {
        let Some(b) = selection_box(grid, fine, &s.nodes) else {
            return Err(no_material("support", &s.name, fine));
        };
        let nodes = nodes_in_box(fine, b, |ijk| touches(ijk, &|e| solid[e], &mut around));
        if nodes.is_empty() {
            return Err(no_material("support", &s.name, fine));
        }
        for n in nodes {
            for d in 0..3 {
                fixed[3 * n + d] |= s.fix[d];
            }
        }
    }

    // Components held against all rigid motions.
    let (comp, ncomp) = components(fine, solid);
    let mut gram = vec![Matrix6::<f64>::zeros(); ncomp];
    let ext = [0, 1, 2].map(|a| fine.n[a] as f64 * fine.h);
    let scale = ext[0].max(ext[1]).max(ext[2]);
    let mut seen: Vec<u32> = Vec::with_capacity(8);
    for n in 0..nnodes {
        let f = [fixed[3 * n], fixed[3 * n + 1], fixed[3 * n + 2]];
        if !(f[0] || f[1] || f[2]) {
            continue;
        }
        let ijk = fine.node_ijk(n);
        let q = [0, 1, 2].map(|a| (ijk[a] as f64 * fine.h - 0.5 * ext[a]) / scale);
        fine.elements_around(ijk, &mut around);
        seen.clear();
        for &e in &around {
            if comp[e] != u32::MAX && !seen.contains(&comp[e]) {
                seen.push(comp[e]);
            }
        }
        for d in 0..3 {
            if !f[d] {
                continue;
            }
            // Component d of the six rigid modes at q: translations, then ω × q.
            let rot = match d {
                0 => [0.0, q[2], -q[1]],
                1 => [-q[2], 0.0, q[0]],
                _ => [q[1], -q[0], 0.0],
            };
            let mut r = Vector6::zeros();
            r[d] = 1.0;
            r[3] = rot[0];
            r[4] = rot[1];
            r[5] = rot[2];
            let rr = r * r.transpose();
            for &c in &seen {
                gram[c as usize] += rr;
            }
        }
    }
    let held: Vec<bool> = gram
        .into_iter()
        .map(|g| {
            let ev = SymmetricEigen::new(g).eigenvalues;
            let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
            hi > 0.0 && lo > RANK_TOLERANCE * hi
        })
        .collect();
    let kept: Vec<bool> = comp
        .iter()
        .map(|&c| c != u32::MAX && held[c as usize])
        .collect();
    let solid_count = solid.iter().filter(|s| **s).count();
    let material_volume: f64 = fill.iter().sum();
    let kept_count = kept.iter().filter(|s| **s).count();

    // Loads.
    let mut force = vec![0.0; 3 * nnodes];
    let mut loaded: Vec<usize> = Vec::new();
    for l in loads {
        let Some(b) = selection_box(grid, fine, &l.nodes) else {
            return Err(no_material("load", &l.name, fine));
        };
        let nodes = nodes_in_box(fine, b, |ijk| touches(ijk, &|e| kept[e], &mut around));
        if nodes.is_empty() {
            let any = nodes_in_box(fine, b, |ijk| touches(ijk, &|e| solid[e], &mut around));
            if any.is_empty() {
                return Err(no_material("load", &l.name, fine));
            }
            return Err(Diagnostic::error(
                "fgl::analyze::load_not_supported",
                format!(
                    "load `{}`: the lattice material under it is not connected to any support \
                     in the {:.4} mm analysis model",
                    l.name, fine.h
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
    if kept_count == 0 {
        return Err(Diagnostic::error(
            "fgl::analyze::nothing_supported",
            "no lattice material in the analysis model is held by the supports",
        ));
    }

    // Solve.
    let moduli: Vec<f64> = kept
        .iter()
        .zip(&fill)
        .map(|(&k, &f)| if k { material.youngs_modulus * f } else { 0.0 })
        .collect();
    let fem_err = |e: fem::FemError| {
        Diagnostic::error("fgl::analyze::solver", format!("analysis failed: {e}")).with_help(
            "this should not happen for a supported, connected model; please report the spec",
        )
    };
    let fixed_copy = fixed.clone();
    let mut solver = Solver::new(fine.n, fine.h, material.poisson_ratio, fixed).map_err(fem_err)?;
    solver.set_moduli(&moduli).map_err(fem_err)?;
    let mut u = vec![0.0; 3 * nnodes];
    let stats = solver
        .solve(
            &force,
            &mut u,
            SolveOptions {
                tolerance: SOLVE_TOLERANCE,
                max_iterations: MAX_CG_ITERATIONS,
            },
        )
        .map_err(fem_err)?;
    let mut dofs = 0usize;
    let mut touched = vec![false; nnodes];
    for (e, &k) in kept.iter().enumerate() {
        if k {
            let (i, j, kk) = (
                e % fine.n[0],
                (e / fine.n[0]) % fine.n[1],
                e / (fine.n[0] * fine.n[1]),
            );
            for c in 0..8 {
                touched[fine.node(i + (c & 1), j + ((c >> 1) & 1), kk + (c >> 2))] = true;
            }
        }
    }
    for n in 0..nnodes {
        if touched[n] {
            dofs += (0..3).filter(|&d| !fixed_copy[3 * n + d]).count();
        }
    }
    // Forces sit only on free DOFs of kept material (the selection was mapped that way,
    // and a fixed DOF's force is a reaction the solver ignores), so fᵀu is the compliance.
    let compliance = fem::par::dot(&force, &u);
    // Material stress E·ε on every kept element (the solver scales by the modulus given).
    let full: Vec<f64> = kept
        .iter()
        .map(|&k| if k { material.youngs_modulus } else { 0.0 })
        .collect();
    let von_mises = solver.element_von_mises(&u, &full);
    drop(full);

    // The load zone: loaded nodes dilated by `LOAD_ZONE_VOXELS` voxels per axis, as a
    // node mask; an element is in it when all eight of its nodes are.
    let zone_nodes = dilate(fine, &loaded, LOAD_ZONE_VOXELS * fine.sub);
    let mut max_displacement_all = 0.0f64;
    let mut max_displacement = 0.0f64;
    for n in 0..nnodes {
        let m = (u[3 * n].powi(2) + u[3 * n + 1].powi(2) + u[3 * n + 2].powi(2)).sqrt();
        max_displacement_all = max_displacement_all.max(m);
        if !zone_nodes[n] {
            max_displacement = max_displacement.max(m);
        }
    }
    let [nx, ny, _] = fine.n;
    let excluded: Vec<bool> = (0..nel)
        .map(|e| {
            let (i, j, k) = (e % nx, (e / nx) % ny, e / (nx * ny));
            (0..8).all(|c| zone_nodes[fine.node(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))])
        })
        .collect();
    let mut max_all = 0.0f64;
    let mut max_far = 0.0f64;
    let mut all: Vec<f64> = Vec::with_capacity(kept_count);
    for e in 0..nel {
        if kept[e] && fill[e] >= STRESS_MIN_FILL {
            let s = von_mises[e];
            max_all = max_all.max(s);
            if !excluded[e] {
                max_far = max_far.max(s);
            }
            all.push(s);
        }
    }
    all.sort_by(f64::total_cmp);
    let p99 = all
        .get(((all.len().saturating_sub(1)) as f64 * STRESS_PERCENTILE).round() as usize)
        .copied()
        .unwrap_or(0.0);
    let reference = reference_voxels * fine.sub.pow(3);
    Ok(Solution {
        results: CaseResults {
            max_displacement_mm: max_displacement,
            max_displacement_all_mm: max_displacement_all,
            max_von_mises_mpa: max_far,
            compliance,
            max_von_mises_all_mpa: max_all,
            von_mises_p99_mpa: p99,
            voxel_volume_fraction: if reference > 0 {
                material_volume / reference as f64
            } else {
                0.0
            },
            element_size_mm: fine.h,
            elements: kept_count,
            disconnected_elements: solid_count - kept_count,
            dofs,
            cg_iterations: stats.iterations,
            relative_residual: stats.relative_residual,
            solve_s: t0.elapsed().as_secs_f64(),
        },
        u,
        von_mises,
        kept,
    })
}

/// Mask of the fine nodes within `r` nodes (per axis, a box) of any node in `seeds`:
/// three separable 1D dilations, each by a running count along one axis.
fn dilate(fine: &FineGrid, seeds: &[usize], r: usize) -> Vec<bool> {
    let dims = [fine.n[0] + 1, fine.n[1] + 1, fine.n[2] + 1];
    let mut mask = vec![false; fine.num_nodes()];
    for &n in seeds {
        mask[n] = true;
    }
    let strides = [1, dims[0], dims[0] * dims[1]];
    for axis in 0..3 {
        let len = dims[axis];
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
