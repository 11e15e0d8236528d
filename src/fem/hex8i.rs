//! The incompatible-modes hexahedron (Wilson–Taylor; CalculiX's C3D8I) for a cube voxel,
//! condensed to its 8 corner nodes: the analysis element of `crate::analyze`.
//!
//! The trilinear hexahedron (`hex8`) cannot bend: under a moment its sides stay straight,
//! so pure bending carries spurious shear strain and a strut only 2–3 elements across is
//! far too stiff (shear locking). The incompatible modes add, per displacement component
//! `d` and axis `a`, the bubble `φ(t_a) = 4 t_a (1 − t_a)` (zero at the element's corners,
//! local coordinates `t ∈ [0, 1]³`): 9 internal amplitudes `α` that let each side curve.
//! They are internal to the element (not shared with neighbours) and are condensed out
//! statically, `K = K_uu − K_uα K_αα⁻¹ K_αu`, so the element is still a 24×24 matrix on
//! the corner DOFs. On a grid of identical cubes that matrix is one constant `K̂`, scaled
//! by `E·h` per element exactly as `hex8`'s, so the solver, its kernels and its Galerkin
//! multigrid take it unchanged.
//!
//! Invariants:
//! * Patch test: `∫ ∂φ/∂t dt = 0` over the element, so a constant strain field excites no
//!   internal mode and is reproduced exactly (the modes are "incompatible" across faces,
//!   but their mean strain is zero). Rigid motions are in the null space of `K̂`.
//! * Exact integration: every entry of `Bᵀ D B` with the bubble derivatives (linear in
//!   one coordinate) is a polynomial of degree ≤ 2 per coordinate, so 2×2×2 Gauss points
//!   integrate it exactly (as for `hex8`).
//! * Strain at the element centre equals `hex8::centre_strain` of the corner displacements:
//!   `φ'(1/2) = 0`, so the internal modes add no strain there and the stress recovery of
//!   `Solver::element_von_mises` stays valid for this element.
//! * `K̂` is symmetric bit for bit and positive semi-definite with exactly the six rigid
//!   motions as its null space (the condensation removes energy, never adds modes: the
//!   internal block `K_αα` is positive definite).

use super::hex8::{elasticity, strain_displacement, ElementMatrix, DOFS};

/// Internal (incompatible) modes: 3 components × 3 axes.
const MODES: usize = 9;

/// Strain of the 9 internal modes at local point `p`, per unit amplitude (6 × 9; mode
/// `m = 3d + a` moves component `d` by `φ(t_a)`).
fn mode_strain(p: [f64; 3]) -> [[f64; MODES]; 6] {
    // Voigt rows: xx, yy, zz, yz, xz, xy. ∂u_d/∂x_a for mode (d, a) is φ'(t_a).
    let shear_row = |d: usize, a: usize| match (d.min(a), d.max(a)) {
        (1, 2) => 3,
        (0, 2) => 4,
        (0, 1) => 5,
        _ => unreachable!("normal components are handled separately"),
    };
    let mut b = [[0.0; MODES]; 6];
    for d in 0..3 {
        for a in 0..3 {
            let g = 4.0 * (1.0 - 2.0 * p[a]);
            let row = if d == a { d } else { shear_row(d, a) };
            b[row][3 * d + a] = g;
        }
    }
    b
}

/// `Σ_gauss w · Xᵀ D Y` over the unit cube for strain matrices `x` (6 × R) and `y`
/// (6 × C) given per Gauss point.
fn integrate<const R: usize, const C: usize>(
    d: &[[f64; 6]; 6],
    x: impl Fn([f64; 3]) -> [[f64; R]; 6],
    y: impl Fn([f64; 3]) -> [[f64; C]; 6],
) -> Vec<[f64; C]> {
    let g = 0.5 / 3f64.sqrt();
    let pts = [0.5 - g, 0.5 + g];
    let mut k = vec![[0.0; C]; R];
    for &px in &pts {
        for &py in &pts {
            for &pz in &pts {
                let p = [px, py, pz];
                let (bx, by) = (x(p), y(p));
                let mut dy = [[0.0; C]; 6];
                for i in 0..6 {
                    for j in 0..C {
                        dy[i][j] = (0..6).map(|l| d[i][l] * by[l][j]).sum();
                    }
                }
                for (i, row) in k.iter_mut().enumerate() {
                    for (j, kij) in row.iter_mut().enumerate() {
                        let s: f64 = (0..6).map(|l| bx[l][i] * dy[l][j]).sum();
                        *kij += 0.125 * s;
                    }
                }
            }
        }
    }
    k
}

/// Solve the symmetric positive definite `a x = b` for the columns of `b` (Cholesky).
fn spd_solve<const C: usize>(a: &[[f64; MODES]], b: &[[f64; C]]) -> Vec<[f64; C]> {
    let n = MODES;
    let mut l = [[0.0; MODES]; MODES];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = a[i][j] - (0..j).map(|m| l[i][m] * l[j][m]).sum::<f64>();
            l[i][j] = if i == j { s.sqrt() } else { s / l[j][j] };
        }
    }
    let mut x = b.to_vec();
    for c in 0..C {
        for i in 0..n {
            let s: f64 = x[i][c] - (0..i).map(|m| l[i][m] * x[m][c]).sum::<f64>();
            x[i][c] = s / l[i][i];
        }
        for i in (0..n).rev() {
            let s: f64 = x[i][c] - (i + 1..n).map(|m| l[m][i] * x[m][c]).sum::<f64>();
            x[i][c] = s / l[i][i];
        }
    }
    x
}

/// The condensed unit-cube stiffness `K̂` at `E = 1` (module doc).
pub fn unit_stiffness(nu: f64) -> ElementMatrix {
    let d = elasticity(1.0, nu);
    let kuu = integrate::<DOFS, DOFS>(&d, strain_displacement, strain_displacement);
    let kau = integrate::<MODES, DOFS>(&d, mode_strain, strain_displacement);
    let kaa = integrate::<MODES, MODES>(&d, mode_strain, mode_strain);
    // K_αα⁻¹ K_αu, then K = K_uu − K_uα (K_αα⁻¹ K_αu).
    let x = spd_solve(&kaa, &kau);
    let mut k = [[0.0; DOFS]; DOFS];
    for i in 0..DOFS {
        for j in 0..DOFS {
            let s: f64 = (0..MODES).map(|m| kau[m][i] * x[m][j]).sum();
            k[i][j] = kuu[i][j] - s;
        }
    }
    for i in 0..DOFS {
        for j in 0..i {
            let m = 0.5 * (k[i][j] + k[j][i]);
            k[i][j] = m;
            k[j][i] = m;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::hex8;

    fn apply(k: &ElementMatrix, u: &[f64; DOFS]) -> [f64; DOFS] {
        let mut y = [0.0; DOFS];
        for i in 0..DOFS {
            y[i] = (0..DOFS).map(|j| k[i][j] * u[j]).sum();
        }
        y
    }

    fn nodal(f: impl Fn([f64; 3]) -> [f64; 3]) -> [f64; DOFS] {
        let mut u = [0.0; DOFS];
        for a in 0..8 {
            let c = [(a & 1) as f64, ((a >> 1) & 1) as f64, ((a >> 2) & 1) as f64];
            u[3 * a..3 * a + 3].copy_from_slice(&f(c));
        }
        u
    }

    #[test]
    fn rigid_motions_are_free_and_constant_strain_matches_hex8() {
        let k = unit_stiffness(0.3);
        let k8 = hex8::unit_stiffness(0.3);
        // Translations and the three rotations (linearised) give zero force.
        let rigid: [fn([f64; 3]) -> [f64; 3]; 6] = [
            |_| [1.0, 0.0, 0.0],
            |_| [0.0, 1.0, 0.0],
            |_| [0.0, 0.0, 1.0],
            |p| [-p[1], p[0], 0.0],
            |p| [0.0, -p[2], p[1]],
            |p| [p[2], 0.0, -p[0]],
        ];
        for r in rigid {
            let f = apply(&k, &nodal(r));
            assert!(f.iter().all(|v| v.abs() < 1e-12), "{f:?}");
        }
        // A linear field (constant strain) excites no internal mode: same forces as hex8.
        let lin = nodal(|p| {
            [
                0.3 * p[0] + 0.1 * p[1],
                -0.2 * p[2],
                0.05 * p[0] + 0.4 * p[2],
            ]
        });
        let (f, f8) = (apply(&k, &lin), apply(&k8, &lin));
        for (a, b) in f.iter().zip(&f8) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn bending_is_softer_than_hex8_and_symmetric() {
        let k = unit_stiffness(0.3);
        let k8 = hex8::unit_stiffness(0.3);
        for i in 0..DOFS {
            for j in 0..DOFS {
                assert_eq!(k[i][j].to_bits(), k[j][i].to_bits());
            }
        }
        // Pure bending about z (curvature 1, E = 1): the exact field σ_xx = y', all other
        // stresses zero (y' = y − 1/2, z' = z − 1/2), is bilinear plus quadratic terms that
        // the internal modes span, so the condensed element stores exactly its energy
        // ∫ y'² dV = 1/12; hex8 also stores spurious shear energy.
        let nu = 0.3;
        let bend = nodal(|p| {
            let (x, y, z) = (p[0], p[1] - 0.5, p[2] - 0.5);
            [x * y, -0.5 * (x * x + nu * (y * y - z * z)), -nu * y * z]
        });
        let e = |k: &ElementMatrix| -> f64 {
            let f = apply(k, &bend);
            f.iter().zip(&bend).map(|(a, b)| a * b).sum()
        };
        let (ei, e8) = (e(&k), e(&k8));
        assert!(ei < e8, "incompatible {ei} must be below hex8 {e8}");
        assert!((ei - 1.0 / 12.0).abs() < 1e-12, "bending energy {ei}");
    }
}
