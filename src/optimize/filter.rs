//! The density filter of top3d (Liu & Tovar 2014): `x̃ = H x / Hs` with
//! `H_ij = max(0, r − dist(i, j))` over voxels whose offsets are at most `ceil(r) − 1` per
//! axis, `Hs = H·1`. The weights depend only on the offset, so the filter keeps one kernel
//! (offset, weight) list and the row sums `Hs`, and applies `H` as a gather — no sparse
//! matrix. Passive (void and solid) voxels are outside the filter: they neither receive
//! nor lend density, so a design voxel next to a hole can still reach ρ = 1 (top3d would
//! only overwrite the passive voxels after filtering; with no passive voxels the two are
//! identical).

use rayon::prelude::*;

pub struct Filter {
    n: [usize; 3],
    /// Offsets `(di, dj, dk)` with positive weight.
    kernel: Vec<([isize; 3], f64)>,
    /// Per voxel: is it a design voxel.
    design: Vec<bool>,
    /// Per voxel: `Σ_j H_ij` (0 for passive voxels).
    hs: Vec<f64>,
}

impl Filter {
    /// A filter of radius `r` voxels over the design voxels of an `n` grid.
    pub fn new(n: [usize; 3], r: f64, design: Vec<bool>) -> Filter {
        let reach = (r.ceil() as isize - 1).max(0);
        let mut kernel = Vec::new();
        for dk in -reach..=reach {
            for dj in -reach..=reach {
                for di in -reach..=reach {
                    let dist = ((di * di + dj * dj + dk * dk) as f64).sqrt();
                    let w = (r - dist).max(0.0);
                    if w > 0.0 {
                        kernel.push(([di, dj, dk], w));
                    }
                }
            }
        }
        let mut f = Filter {
            n,
            kernel,
            design,
            hs: Vec::new(),
        };
        let ones: Vec<f64> = f
            .design
            .iter()
            .map(|&d| if d { 1.0 } else { 0.0 })
            .collect();
        f.hs = f.apply_h(&ones);
        f
    }

    /// `y_i = Σ_j H_ij v_j` over design voxels (0 on passive voxels).
    pub fn apply_h(&self, v: &[f64]) -> Vec<f64> {
        let [nx, ny, nz] = self.n;
        (0..nx * ny * nz)
            .into_par_iter()
            .map(|e| {
                if !self.design[e] {
                    return 0.0;
                }
                let (i, j, k) = (
                    (e % nx) as isize,
                    ((e / nx) % ny) as isize,
                    (e / (nx * ny)) as isize,
                );
                let mut s = 0.0;
                for &([di, dj, dk], w) in &self.kernel {
                    let (a, b, c) = (i + di, j + dj, k + dk);
                    if a < 0
                        || b < 0
                        || c < 0
                        || a >= nx as isize
                        || b >= ny as isize
                        || c >= nz as isize
                    {
                        continue;
                    }
                    let f = a as usize + nx * (b as usize + ny * c as usize);
                    if self.design[f] {
                        s += w * v[f];
                    }
                }
                s
            })
            .collect()
    }

    /// Filtered densities `H x / Hs` on design voxels; passive voxels keep `x`.
    pub fn densities(&self, x: &[f64]) -> Vec<f64> {
        let hx = self.apply_h(x);
        hx.par_iter()
            .zip(self.hs.par_iter())
            .zip(x.par_iter().zip(self.design.par_iter()))
            .map(|((h, s), (xi, d))| if *d { h / s } else { *xi })
            .collect()
    }

    /// Chain rule through the filter: `H (g / Hs)` on design voxels, 0 elsewhere.
    pub fn sensitivities(&self, g: &[f64]) -> Vec<f64> {
        let scaled: Vec<f64> = g
            .par_iter()
            .zip(self.hs.par_iter())
            .map(|(gi, s)| if *s > 0.0 { gi / s } else { 0.0 })
            .collect();
        self.apply_h(&scaled)
    }
}
