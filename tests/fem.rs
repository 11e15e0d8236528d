//! The FE solver: element stiffness, matrix-free operator, multigrid CG against a dense
//! direct solve, odd and thin grids, singular systems, thread-count independence.

use fglc::fem::{self, hex8, FemError, SolveOptions, Solver};
use fglc::ir::Dims;
use nalgebra::{DMatrix, DVector};

fn fixed_face_x0(n: [usize; 3]) -> Vec<bool> {
    let (sx, sy, sz) = (n[0] + 1, n[1] + 1, n[2] + 1);
    let mut fixed = vec![false; 3 * sx * sy * sz];
    for k in 0..sz {
        for j in 0..sy {
            let node = sx * (j + sy * k);
            for d in 0..3 {
                fixed[3 * node + d] = true;
            }
        }
    }
    fixed
}

/// Downward unit force on every node of the edge x = nx, y = 0.
fn tip_load(n: [usize; 3]) -> Vec<f64> {
    let (sx, sy, sz) = (n[0] + 1, n[1] + 1, n[2] + 1);
    let mut f = vec![0.0; 3 * sx * sy * sz];
    for k in 0..sz {
        let node = n[0] + sx * sy * k;
        f[3 * node + 1] = -1.0;
    }
    f
}

/// Deterministic pseudo-random moduli in [lo, 1].
fn moduli(count: usize, lo: f64, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..count)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let t = (s >> 11) as f64 / (1u64 << 53) as f64;
            lo + (1.0 - lo) * t
        })
        .collect()
}

#[test]
fn unit_stiffness_is_exact_and_has_six_rigid_modes() {
    let nu = 0.3;
    let k = hex8::unit_stiffness(nu);
    let lambda = nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = 1.0 / (2.0 * (1.0 + nu));
    // Closed form of a diagonal entry: ∫ (λ+2μ)N,x² + μ(N,y² + N,z²) = (λ + 4μ)/9.
    assert!((k[0][0] - (lambda + 4.0 * mu) / 9.0).abs() < 1e-14);
    let m = DMatrix::from_fn(24, 24, |i, j| k[i][j]);
    assert_eq!(m, m.transpose());
    let ev = m.symmetric_eigenvalues();
    let zeros = ev.iter().filter(|l| l.abs() < 1e-12).count();
    assert_eq!(zeros, 6, "eigenvalues {ev}");
    assert!(ev.iter().all(|&l| l > -1e-12));
}

/// Assemble the global matrix densely and solve on the free DOFs.
fn dense_solution(n: [usize; 3], e: &[f64], fixed: &[bool], f: &[f64]) -> Vec<f64> {
    let ke = hex8::unit_stiffness(0.3);
    let (sx, sy) = (n[0] + 1, n[1] + 1);
    let ndof = fixed.len();
    let mut k = DMatrix::zeros(ndof, ndof);
    for ek in 0..n[2] {
        for ej in 0..n[1] {
            for ei in 0..n[0] {
                let el = ei + n[0] * (ej + n[1] * ek);
                let nodes: Vec<usize> = (0..8)
                    .map(|b| {
                        (ei + (b & 1)) + sx * ((ej + ((b >> 1) & 1)) + sy * (ek + ((b >> 2) & 1)))
                    })
                    .collect();
                for a in 0..24 {
                    for b in 0..24 {
                        k[(3 * nodes[a / 3] + a % 3, 3 * nodes[b / 3] + b % 3)] += e[el] * ke[a][b];
                    }
                }
            }
        }
    }
    let free: Vec<usize> = (0..ndof).filter(|&i| !fixed[i]).collect();
    let kf = DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
    let ff = DVector::from_fn(free.len(), |i, _| f[free[i]]);
    let uf = kf.cholesky().expect("SPD").solve(&ff);
    let mut u = vec![0.0; ndof];
    for (i, &d) in free.iter().enumerate() {
        u[d] = uf[i];
    }
    u
}

#[test]
fn multigrid_cg_matches_a_dense_solve() {
    for n in [[3, 2, 2], [5, 3, 2], [4, 4, 1], [7, 3, 3]] {
        let e = moduli(n[0] * n[1] * n[2], 1e-3, 7);
        let fixed = fixed_face_x0(n);
        let f = tip_load(n);
        let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed.clone(), 2).unwrap();
        s.set_moduli(&e).unwrap();
        let mut u = vec![0.0; f.len()];
        let opts = SolveOptions {
            tolerance: 1e-12,
            max_iterations: 200,
        };
        let st = s.solve(&f, &mut u, opts).unwrap();
        let reference = dense_solution(n, &e, &fixed, &f);
        let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = u
            .iter()
            .zip(&reference)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            err <= 1e-9 * scale,
            "{n:?}: error {err} of {scale} after {st:?}"
        );
    }
}

fn iterations(n: [usize; 3], e: &[f64]) -> usize {
    let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed_face_x0(n), 2).unwrap();
    s.set_moduli(e).unwrap();
    let f = tip_load(n);
    let mut u = vec![0.0; f.len()];
    s.solve(
        &f,
        &mut u,
        SolveOptions {
            tolerance: 1e-8,
            max_iterations: 300,
        },
    )
    .unwrap()
    .iterations
}

#[test]
fn odd_thin_and_high_contrast_grids_converge_quickly() {
    // Uniform material: textbook multigrid territory.
    for n in [[17, 9, 5], [20, 10, 1], [31, 7, 3], [60, 20, 4]] {
        let it = iterations(n, &vec![1.0; n[0] * n[1] * n[2]]);
        assert!(it <= 15, "{n:?}: {it} CG iterations");
    }
    // SIMP-like contrast: half the voxels at 1e-9.
    let n = [24, 12, 6];
    let e: Vec<f64> = moduli(n[0] * n[1] * n[2], 0.0, 3)
        .into_iter()
        .map(|t| if t < 0.5 { 1e-9 } else { 1.0 })
        .collect();
    // Keep a solid path: the row y = 0 stays stiff.
    let mut e = e;
    for k in 0..n[2] {
        for i in 0..n[0] {
            e[i + n[0] * n[1] * k] = 1.0;
        }
    }
    let it = iterations(n, &e);
    assert!(it <= 80, "high contrast: {it} CG iterations");
}

#[test]
fn warm_start_from_the_solution_needs_no_iteration() {
    let n = [8, 4, 2];
    let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed_face_x0(n), 2).unwrap();
    s.set_moduli(&vec![1.0; 64]).unwrap();
    let f = tip_load(n);
    let mut u = vec![0.0; f.len()];
    let opts = SolveOptions {
        tolerance: 1e-8,
        max_iterations: 100,
    };
    s.solve(&f, &mut u, opts).unwrap();
    let again = s.solve(&f, &mut u, opts).unwrap();
    assert_eq!(again.iterations, 0);
}

#[test]
fn an_unsupported_structure_is_singular_not_a_hang() {
    let n = [6, 3, 2];
    let mut s = Solver::new(Dims::new(n), 1.0, 0.3, vec![false; 3 * 7 * 4 * 3], 2).unwrap();
    let err = s.set_moduli(&vec![1.0; 36]).unwrap_err();
    assert!(matches!(err, FemError::Singular { .. }), "{err:?}");
    // The kinematic check says the same before any matrix exists.
    let loaded = [6];
    let u =
        fem::check_supported(Dims::new(n), &[true; 36], &vec![false; 3 * 84], &loaded).unwrap_err();
    assert_eq!(u.free_motions, 6);
}

#[test]
fn a_pinned_line_leaves_one_rotation_free() {
    let n = [4, 2, 2];
    let (sx, sy, sz) = (5, 3, 3);
    let mut fixed = vec![false; 3 * sx * sy * sz];
    // All components fixed on the nodes of the edge x = 0, y = 0 (a hinge along z).
    for k in 0..sz {
        for d in 0..3 {
            fixed[3 * (sx * sy * k) + d] = true;
        }
    }
    let loaded = [4 + sx * 2];
    let u = fem::check_supported(Dims::new(n), &[true; 16], &fixed, &loaded).unwrap_err();
    assert_eq!(u.free_motions, 1);
    // A whole face holds it.
    assert!(fem::check_supported(Dims::new(n), &[true; 16], &fixed_face_x0(n), &loaded).is_ok());
}

#[test]
fn a_load_cut_off_by_empty_voxels_is_detected() {
    // Two blocks along x separated by an empty slab: the loaded one has no support.
    let n = [5, 2, 2];
    let material: Vec<bool> = (0..20).map(|e| e % 5 != 2).collect();
    let loaded = [5]; // node (5, 0, 0)
    let u = fem::check_supported(Dims::new(n), &material, &fixed_face_x0(n), &loaded).unwrap_err();
    assert_eq!(u.free_motions, 6);
    // With moduli 0 in the slab, the solver agrees: its coarsest level is singular or
    // CG breaks down, either way an error.
    let e: Vec<f64> = material
        .iter()
        .map(|&m| if m { 1.0 } else { 0.0 })
        .collect();
    let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed_face_x0(n), 2).unwrap();
    let res = s.set_moduli(&e).and_then(|_| {
        let f = tip_load(n);
        let mut u = vec![0.0; f.len()];
        s.solve(&f, &mut u, SolveOptions::default())
    });
    assert!(matches!(res, Err(FemError::Singular { .. })), "{res:?}");
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let n = [30, 14, 9];
    let e = moduli(n[0] * n[1] * n[2], 1e-6, 11);
    let run = |threads: usize| {
        let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed_face_x0(n), threads).unwrap();
        s.set_moduli(&e).unwrap();
        let f = tip_load(n);
        let mut u = vec![0.0; f.len()];
        s.solve(&f, &mut u, SolveOptions::default()).unwrap();
        u
    };
    let a = run(1);
    let b = run(2);
    let c = run(3);
    assert!(a == b && b == c, "solutions differ between thread counts");
}

#[test]
fn von_mises_of_uniaxial_tension() {
    // A bar pulled along x: σxx = E·ε, von Mises = |σxx| in the middle voxel.
    let n = [4, 1, 1];
    let (sx, sy, sz) = (5, 2, 2);
    let mut fixed = vec![false; 3 * sx * sy * sz];
    // x fixed on x = 0; y and z fixed at one node each so only rigid modes are removed
    // without restraining lateral contraction.
    for k in 0..sz {
        for j in 0..sy {
            fixed[3 * (sx * (j + sy * k))] = true;
        }
    }
    fixed[1] = true;
    fixed[2] = true;
    fixed[3 * (sx * sy) + 1] = true; // node (0,0,1): y
    fixed[3 * sx + 2] = true; // node (0,1,0): z
    let mut f = vec![0.0; fixed.len()];
    for k in 0..sz {
        for j in 0..sy {
            f[3 * (4 + sx * (j + sy * k))] = 0.25;
        }
    }
    let mut s = Solver::new(Dims::new(n), 1.0, 0.3, fixed, 2).unwrap();
    s.set_moduli(&[2.0; 4]).unwrap();
    let mut u = vec![0.0; f.len()];
    s.solve(
        &f,
        &mut u,
        SolveOptions {
            tolerance: 1e-12,
            max_iterations: 100,
        },
    )
    .unwrap();
    let vm = s.element_von_mises(&u, &[2.0; 4]);
    for v in vm {
        assert!((v - 1.0).abs() < 1e-8, "von Mises {v}");
    }
}
