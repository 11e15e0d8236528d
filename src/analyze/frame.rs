//! A beam (frame) model of the lattice skeleton (`lattice::skeleton`): an independent
//! cross-check of the voxel models in the convergence study, not part of the report.
//!
//! Every skeleton beam is a 3D Timoshenko beam with rigid joints at the skeleton nodes
//! (6 DOFs per node), circular section. A beam whose radius goes from `r1` to `r2` (a cone)
//! gets the section of radius `√(r1 r2)`: its axial flexibility `∫dx/A` is then exact
//! (`L / (π r1 r2)`), and the bending one close (the geometric mean of the end values).
//! Shear factor of a circle `κ = 6(1+ν)/(7+6ν)`.
//!
//! Why it is only a cross-check: BCC struts are stubby (length / diameter ≈ 1–3 between a
//! cell centre and its joint), and a beam model neither stiffens the overlap of the struts
//! at a node nor has the node's extra material — it is biased soft where the voxel
//! models, whose trilinear hexahedra lock in bending with few elements across a strut, are
//! biased stiff. The two bracket the lattice; their FGL / uniform ratios say how far the
//! comparison depends on the model.
//!
//! Supports and loads: a skeleton node belongs to a selection when it lies in the
//! axis-aligned box of the selection's coarse nodes (within `SNAP`); a support that fixes
//! all three translations clamps the node's rotations too (the struts end flat on a
//! clamped face), and a load is shared equally by its nodes. Nodes not connected through
//! beams to a support are dropped. The largest displacement leaves out the nodes within
//! one design voxel of a loaded node, as the voxel models do (`model::LOAD_ZONE_VOXELS`).
//! Solver: CG with Jacobi preconditioning on the assembled sparse matrix (a few thousand
//! DOFs per example; the rotational and translational scales differ, which the diagonal
//! scaling absorbs).

use crate::diag::Diagnostic;
use crate::ir::{Grid, Load, Material, Support};
use crate::lattice::skeleton::Skeleton;

/// A node is on a selection's box when within this distance of it, mm (skeleton nodes on
/// box faces are computed as grid positions, so this only absorbs rounding).
pub const SNAP: f64 = 1e-9;

/// CG stops at this relative residual.
pub const TOLERANCE: f64 = 1e-10;

/// CG iteration limit (Jacobi-preconditioned frames need O(√κ) iterations: hundreds to a
/// few thousand here).
pub const MAX_ITERATIONS: usize = 200_000;

/// What the frame model gives.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameResults {
    /// Largest node translation outside the load zone, mm.
    pub max_displacement_mm: f64,
    /// `fᵀu`, N·mm.
    pub compliance: f64,
    pub nodes: usize,
    pub beams: usize,
    pub dofs: usize,
    pub cg_iterations: usize,
    pub relative_residual: f64,
}

/// The 12 × 12 local stiffness of a Timoshenko beam of length `l`, radius `r`, along x.
fn local_stiffness(e: f64, nu: f64, l: f64, r: f64) -> [[f64; 12]; 12] {
    let g = e / (2.0 * (1.0 + nu));
    let a = std::f64::consts::PI * r * r;
    let i = std::f64::consts::PI * r.powi(4) / 4.0;
    let j = 2.0 * i;
    let kappa = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
    let phi = 12.0 * e * i / (kappa * g * a * l * l);
    let mut k = [[0.0; 12]; 12];
    let mut set = |p: usize, q: usize, v: f64| {
        k[p][q] += v;
        if p != q {
            k[q][p] += v;
        }
    };
    let ax = e * a / l;
    set(0, 0, ax);
    set(6, 6, ax);
    set(0, 6, -ax);
    let t = g * j / l;
    set(3, 3, t);
    set(9, 9, t);
    set(3, 9, -t);
    let d = 1.0 + phi;
    let k11 = 12.0 * e * i / (d * l.powi(3));
    let k12 = 6.0 * e * i / (d * l * l);
    let k22 = (4.0 + phi) * e * i / (d * l);
    let k24 = (2.0 - phi) * e * i / (d * l);
    // Bending in the local xy plane: v (1, 7), θz (5, 11).
    set(1, 1, k11);
    set(7, 7, k11);
    set(1, 7, -k11);
    set(1, 5, k12);
    set(1, 11, k12);
    set(5, 7, -k12);
    set(7, 11, -k12);
    set(5, 5, k22);
    set(11, 11, k22);
    set(5, 11, k24);
    // Bending in the local xz plane: w (2, 8), θy (4, 10); the coupling changes sign.
    set(2, 2, k11);
    set(8, 8, k11);
    set(2, 8, -k11);
    set(2, 4, -k12);
    set(2, 10, -k12);
    set(4, 8, k12);
    set(8, 10, k12);
    set(4, 4, k22);
    set(10, 10, k22);
    set(4, 10, k24);
    k
}

/// Rows: the beam's local axes (x along the beam) in global coordinates.
fn local_axes(d: [f64; 3]) -> [[f64; 3]; 3] {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let e1 = [d[0] / n, d[1] / n, d[2] / n];
    // Any axis not along the beam; the section is round, so which one does not matter.
    let refv = if e1[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let c = crate::mesh::cross(refv, e1);
    let cn = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let e2 = [c[0] / cn, c[1] / cn, c[2] / cn];
    let e3 = crate::mesh::cross(e1, e2);
    [e1, e2, e3]
}

/// Nodes of `sk` in the box of the coarse selection `nodes`.
fn select(grid: &Grid, sk: &Skeleton, nodes: &[usize]) -> Vec<usize> {
    if nodes.is_empty() {
        return Vec::new();
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &n in nodes {
        let p = grid.node_position(n);
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (0..sk.nodes.len())
        .filter(|&i| {
            (0..3).all(|a| sk.nodes[i][a] >= lo[a] - SNAP && sk.nodes[i][a] <= hi[a] + SNAP)
        })
        .collect()
}

/// Solve the frame model of `sk` under the spec's supports and loads.
pub fn solve(
    grid: &Grid,
    sk: &Skeleton,
    material: &Material,
    supports: &[Support],
    loads: &[Load],
) -> Result<FrameResults, Diagnostic> {
    let nn = sk.nodes.len();
    let fixed = fixed_dofs(grid, sk, supports)?;
    let reach = reachable(sk, &fixed);
    let (mut force, loaded) = load_vector(grid, sk, loads, &reach)?;
    let (k, used) = assemble(sk, material, &fixed, &reach);
    for i in 0..6 * nn {
        if !k.active[i] {
            force[i] = 0.0;
        }
    }
    let (u, iterations, rel) = pcg(&k, &force)?;
    let zone = grid.voxel * crate::analyze::model::LOAD_ZONE_VOXELS as f64 + SNAP;
    let mut max_u = 0.0f64;
    for n in 0..nn {
        if !reach[n] {
            continue;
        }
        let near = loaded
            .iter()
            .any(|&m| (0..3).all(|a| (sk.nodes[n][a] - sk.nodes[m][a]).abs() <= zone));
        if !near {
            let m = (u[6 * n].powi(2) + u[6 * n + 1].powi(2) + u[6 * n + 2].powi(2)).sqrt();
            max_u = max_u.max(m);
        }
    }
    Ok(FrameResults {
        max_displacement_mm: max_u,
        compliance: dot(&force, &u),
        nodes: reach.iter().filter(|x| **x).count(),
        beams: used,
        dofs: k.active.iter().filter(|x| **x).count(),
        cg_iterations: iterations,
        relative_residual: rel,
    })
}

fn err(m: String) -> Diagnostic {
    Diagnostic::error("fgl::analyze::frame", m)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>()
}

/// Per DOF (6 per node: translations, rotations) whether a support fixes it; a node whose
/// three translations are fixed is clamped (its rotations fixed too).
fn fixed_dofs(grid: &Grid, sk: &Skeleton, supports: &[Support]) -> Result<Vec<bool>, Diagnostic> {
    let mut fixed = vec![false; 6 * sk.nodes.len()];
    for s in supports {
        let sel = select(grid, sk, &s.nodes);
        if sel.is_empty() {
            return Err(err(format!("support `{}`: no skeleton node on it", s.name)));
        }
        for n in sel {
            for d in 0..3 {
                fixed[6 * n + d] |= s.fix[d];
            }
            if s.fix == [true; 3] {
                for d in 3..6 {
                    fixed[6 * n + d] = true;
                }
            }
        }
    }
    Ok(fixed)
}

/// Per node whether it is connected through beams to a node with a fixed translation.
fn reachable(sk: &Skeleton, fixed: &[bool]) -> Vec<bool> {
    let nn = sk.nodes.len();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for b in &sk.beams {
        adj[b.a as usize].push(b.b as usize);
        adj[b.b as usize].push(b.a as usize);
    }
    let mut reach = vec![false; nn];
    let mut stack: Vec<usize> = (0..nn)
        .filter(|&n| (0..3).any(|d| fixed[6 * n + d]))
        .collect();
    for &n in &stack {
        reach[n] = true;
    }
    while let Some(n) = stack.pop() {
        for &m in &adj[n] {
            if !reach[m] {
                reach[m] = true;
                stack.push(m);
            }
        }
    }
    reach
}

/// The force vector (each load shared equally by its supported nodes) and the loaded
/// nodes.
fn load_vector(
    grid: &Grid,
    sk: &Skeleton,
    loads: &[Load],
    reach: &[bool],
) -> Result<(Vec<f64>, Vec<usize>), Diagnostic> {
    let mut force = vec![0.0; 6 * sk.nodes.len()];
    let mut loaded = Vec::new();
    for l in loads {
        let sel: Vec<usize> = select(grid, sk, &l.nodes)
            .into_iter()
            .filter(|&n| reach[n])
            .collect();
        if sel.is_empty() {
            return Err(err(format!(
                "load `{}`: no supported skeleton node on it",
                l.name
            )));
        }
        let share = 1.0 / sel.len() as f64;
        for &n in &sel {
            for d in 0..3 {
                force[6 * n + d] += l.force[d] * share;
            }
        }
        loaded.extend(sel);
    }
    Ok((force, loaded))
}

/// The assembled stiffness on the free DOFs, compressed rows; `active`: free with a
/// positive diagonal (the others are held at zero).
struct Csr {
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    diag: Vec<f64>,
    active: Vec<bool>,
}

impl Csr {
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        for i in 0..y.len() {
            y[i] = if self.active[i] {
                (self.ptr[i]..self.ptr[i + 1])
                    .map(|k| self.val[k] * x[self.col[k]])
                    .sum()
            } else {
                0.0
            };
        }
    }
}

/// The global stiffness of the beams with a reached end, and how many beams went in.
fn assemble(sk: &Skeleton, material: &Material, fixed: &[bool], reach: &[bool]) -> (Csr, usize) {
    let ndof = fixed.len();
    // Assemble as per-row sorted (column, value) lists.
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ndof];
    let mut used = 0usize;
    for b in &sk.beams {
        let (a, c) = (b.a as usize, b.b as usize);
        if !reach[a] || a == c {
            continue;
        }
        let (p, q) = (sk.nodes[a], sk.nodes[c]);
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let r = (b.r1 * b.r2).sqrt();
        if l <= 0.0 || r <= 0.0 {
            continue;
        }
        used += 1;
        let kl = local_stiffness(material.youngs_modulus, material.poisson_ratio, l, r);
        let rot = local_axes(d);
        // T: 12 × 12 block diagonal of rot; K = Tᵀ kl T.
        let t = |i: usize, j: usize| -> f64 {
            if i / 3 == j / 3 {
                rot[i % 3][j % 3]
            } else {
                0.0
            }
        };
        let mut kt = [[0.0; 12]; 12]; // kl · T
        for i in 0..12 {
            for j in 0..12 {
                let blk = j / 3;
                kt[i][j] = (0..3).map(|m| kl[i][3 * blk + m] * t(3 * blk + m, j)).sum();
            }
        }
        let dofs: Vec<usize> = (0..12)
            .map(|i| if i < 6 { 6 * a + i } else { 6 * c + i - 6 })
            .collect();
        for i in 0..12 {
            let bi = i / 3;
            for j in 0..12 {
                let v: f64 = (0..3).map(|m| t(3 * bi + m, i) * kt[3 * bi + m][j]).sum();
                rows[dofs[i]].push((dofs[j], v));
            }
        }
    }
    let mut k = Csr {
        ptr: vec![0usize; ndof + 1],
        col: Vec::new(),
        val: Vec::new(),
        diag: vec![0.0; ndof],
        active: vec![false; ndof],
    };
    for (i, row) in rows.iter_mut().enumerate() {
        row.sort_by_key(|x| x.0);
        let free_i = !fixed[i];
        let mut last = usize::MAX;
        for &(j, v) in row.iter() {
            if !free_i || fixed[j] {
                continue;
            }
            if j == last {
                *k.val.last_mut().expect("pushed") += v;
            } else {
                k.col.push(j);
                k.val.push(v);
                last = j;
            }
        }
        k.ptr[i + 1] = k.col.len();
        for m in k.ptr[i]..k.ptr[i + 1] {
            if k.col[m] == i {
                k.diag[i] = k.val[m];
            }
        }
        k.active[i] = free_i && k.diag[i] > 0.0;
    }
    (k, used)
}

/// Jacobi-preconditioned CG on `k u = force`: the solution, iterations, relative residual.
fn pcg(k: &Csr, force: &[f64]) -> Result<(Vec<f64>, usize, f64), Diagnostic> {
    let ndof = force.len();
    let mut u = vec![0.0; ndof];
    let mut r = force.to_vec();
    let fnorm = dot(force, force).sqrt();
    if fnorm == 0.0 {
        return Err(err("no force on the frame".into()));
    }
    let precond = |r: &[f64]| -> Vec<f64> {
        (0..ndof)
            .map(|i| if k.active[i] { r[i] / k.diag[i] } else { 0.0 })
            .collect()
    };
    let mut z = precond(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; ndof];
    let mut iterations = 0;
    let mut rel = 1.0;
    while iterations < MAX_ITERATIONS {
        k.apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap <= 0.0 {
            return Err(err("the frame is singular (a mechanism)".into()));
        }
        let alpha = rz / pap;
        for i in 0..ndof {
            u[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        iterations += 1;
        rel = dot(&r, &r).sqrt() / fnorm;
        if rel <= TOLERANCE {
            break;
        }
        z = precond(&r);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for i in 0..ndof {
            p[i] = z[i] + beta * p[i];
        }
    }
    if rel > TOLERANCE {
        return Err(err(format!(
            "the frame solve did not converge in {iterations} iterations ({rel:.2e})"
        )));
    }
    Ok((u, iterations, rel))
}
