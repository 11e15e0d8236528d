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

    /// `y_i = Σ_j H_ij v_j` over design voxels (0 on passive voxels). Rows of voxels in
    /// parallel; a voxel whose whole kernel lies inside the grid takes a path without
    /// bounds tests (precomputed linear offsets). Both paths sum in kernel order, so
    /// they agree bit for bit.
    pub fn apply_h(&self, v: &[f64]) -> Vec<f64> {
        let [nx, ny, nz] = self.n;
        let reach = self
            .kernel
            .iter()
            .map(|(o, _)| o[0].abs().max(o[1].abs()).max(o[2].abs()))
            .max()
            .unwrap_or(0);
        let lin: Vec<(isize, f64)> = self
            .kernel
            .iter()
            .map(|&([di, dj, dk], w)| (di + nx as isize * (dj + ny as isize * dk), w))
            .collect();
        let inside = |c: isize, n: usize| c >= reach && c + reach < n as isize;
        let mut out = vec![0.0; nx * ny * nz];
        out.par_chunks_mut(nx).enumerate().for_each(|(row, orow)| {
            let (j, k) = ((row % ny) as isize, (row / ny) as isize);
            let rows_inside = inside(j, ny) && inside(k, nz);
            for (i, o) in orow.iter_mut().enumerate() {
                let e = row * nx + i;
                if !self.design[e] {
                    continue;
                }
                let i = i as isize;
                let mut s = 0.0;
                if rows_inside && inside(i, nx) {
                    for &(off, w) in &lin {
                        let f = (e as isize + off) as usize;
                        if self.design[f] {
                            s += w * v[f];
                        }
                    }
                } else {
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
                }
                *o = s;
            }
        });
        out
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
