//! The 8-node trilinear hexahedron for a cube voxel: stiffness, strain and stress.
//!
//! Local numbering: local node `a = dx + 2·dy + 4·dz` sits at the voxel corner
//! `(dx, dy, dz) ∈ {0,1}³` (the same lexicographic order as the grid's node index), and its
//! displacement components are the local DOFs `3a, 3a+1, 3a+2`.
//!
//! The stiffness of a cube of edge `h` and modulus `E` is `E·h·K̂` with `K̂` the unit cube's
//! stiffness at `E = 1` (B scales with 1/h, the volume with h³). `K̂` is integrated with 2×2×2
//! Gauss points, which is exact: on an undistorted cube every entry of `Bᵀ D B` is a
//! polynomial of degree at most 2 in each coordinate.

/// Number of DOFs of one element.
pub const DOFS: usize = 24;

/// A 24×24 element matrix, row-major.
pub type ElementMatrix = [[f64; DOFS]; DOFS];

/// Isotropic elasticity matrix (Voigt order xx, yy, zz, yz, xz, xy; engineering shear
/// strains) for modulus `e` and Poisson ratio `nu`.
pub fn elasticity(e: f64, nu: f64) -> [[f64; 6]; 6] {
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    let mut d = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            d[i][j] = lambda;
        }
        d[i][i] = lambda + 2.0 * mu;
        d[i + 3][i + 3] = mu;
    }
    d
}

/// Strain-displacement matrix of the unit cube at local point `(x, y, z) ∈ [0,1]³`.
pub fn strain_displacement(p: [f64; 3]) -> [[f64; DOFS]; 6] {
    let mut b = [[0.0; DOFS]; 6];
    for a in 0..8 {
        let c = [(a & 1) as f64, ((a >> 1) & 1) as f64, ((a >> 2) & 1) as f64];
        // Shape function N_a = Π (c·t + (1−c)(1−t)); its derivative along one axis is ±1
        // times the product of the other two factors.
        let f = |t: f64, ci: f64| ci * t + (1.0 - ci) * (1.0 - t);
        let s = |ci: f64| 2.0 * ci - 1.0;
        let gx = s(c[0]) * f(p[1], c[1]) * f(p[2], c[2]);
        let gy = f(p[0], c[0]) * s(c[1]) * f(p[2], c[2]);
        let gz = f(p[0], c[0]) * f(p[1], c[1]) * s(c[2]);
        let (u, v, w) = (3 * a, 3 * a + 1, 3 * a + 2);
        b[0][u] = gx;
        b[1][v] = gy;
        b[2][w] = gz;
        b[3][v] = gz;
        b[3][w] = gy;
        b[4][u] = gz;
        b[4][w] = gx;
        b[5][u] = gy;
        b[5][v] = gx;
    }
    b
}

/// The unit cube's stiffness `K̂` at `E = 1` (exact, see the module comment).
pub fn unit_stiffness(nu: f64) -> ElementMatrix {
    let d = elasticity(1.0, nu);
    let g = 0.5 / 3f64.sqrt();
    let pts = [0.5 - g, 0.5 + g];
    let mut k = [[0.0; DOFS]; DOFS];
    for &x in &pts {
        for &y in &pts {
            for &z in &pts {
                let b = strain_displacement([x, y, z]);
                // DB (6×24), then Bᵀ(DB) with weight 1/8 (unit volume, 8 points).
                let mut db = [[0.0; DOFS]; 6];
                for i in 0..6 {
                    for j in 0..DOFS {
                        db[i][j] = (0..6).map(|l| d[i][l] * b[l][j]).sum();
                    }
                }
                for i in 0..DOFS {
                    for j in 0..DOFS {
                        let s: f64 = (0..6).map(|l| b[l][i] * db[l][j]).sum();
                        k[i][j] += 0.125 * s;
                    }
                }
            }
        }
    }
    // Symmetrise exactly so that every consumer sees a bit-symmetric matrix.
    for i in 0..DOFS {
        for j in 0..i {
            let m = 0.5 * (k[i][j] + k[j][i]);
            k[i][j] = m;
            k[j][i] = m;
        }
    }
    k
}

/// Strain (Voigt, engineering shear) at the centre of a cube of edge `h` from its 24 local
/// displacements.
pub fn centre_strain(ue: &[f64; DOFS], h: f64) -> [f64; 6] {
    let b = strain_displacement([0.5, 0.5, 0.5]);
    let mut eps = [0.0; 6];
    for i in 0..6 {
        eps[i] = (0..DOFS).map(|j| b[i][j] * ue[j]).sum::<f64>() / h;
    }
    eps
}

/// Stress (Voigt) from strain for an isotropic material.
pub fn stress(strain: &[f64; 6], e: f64, nu: f64) -> [f64; 6] {
    let d = elasticity(e, nu);
    let mut s = [0.0; 6];
    for i in 0..6 {
        s[i] = (0..6).map(|j| d[i][j] * strain[j]).sum();
    }
    s
}

/// Von Mises equivalent stress of a Voigt stress vector.
pub fn von_mises(s: &[f64; 6]) -> f64 {
    let [xx, yy, zz, yz, xz, xy] = *s;
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2))
        + 3.0 * (yz * yz + xz * xz + xy * xy))
        .max(0.0)
        .sqrt()
}
