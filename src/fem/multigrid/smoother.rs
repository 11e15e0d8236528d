//! The smoother: a Chebyshev polynomial of degree [`CHEBYSHEV_DEGREE`] in `D⁻¹A` (Jacobi
//! preconditioned) on the interval `[λ/CHEBYSHEV_RATIO, λ]`, with `λ` the largest
//! eigenvalue of `D⁻¹A` estimated by power iteration (warm-started from the previous
//! modulus field's eigenvector) and raised by [`LAMBDA_SAFETY`].
//!
//! Invariants: the same polynomial runs before and after the coarse correction, so the
//! V-cycle is symmetric; each step is one product and one fused pass over the vectors in
//! fixed chunks; every vector stays zero where the inverse diagonal is (inactive DOFs,
//! padding).

use super::{Hierarchy, Work};
use crate::fem::operator::FineOperator;
use crate::fem::par;
use crate::fem::team::Team;

/// Degree of the Chebyshev smoother (matrix products per smoothing step).
const CHEBYSHEV_DEGREE: usize = 2;

/// The smoother targets the upper part `[λmax/RATIO, λmax]` of the spectrum of `D⁻¹A`;
/// the coarse grid takes care of the rest.
const CHEBYSHEV_RATIO: f64 = 8.0;

/// Power iterations for the largest eigenvalue of `D⁻¹A`, and the safety factor on the
/// estimate (power iteration approaches λmax from below; a Chebyshev interval that misses
/// the top of the spectrum amplifies those modes instead of damping them).
const POWER_ITERATIONS: usize = 12;
/// Power iterations when the previous modulus field's eigenvector is the start (a design
/// changes little between calls, so a few steps re-converge it).
const POWER_ITERATIONS_WARM: usize = 4;
pub(super) const LAMBDA_SAFETY: f32 = 1.1;

/// Run `f(x, d, r, b, offset)` on matching fixed-size chunks of four vectors, spread over
/// the team.
fn chunks4(
    team: &Team,
    x: &mut [f32],
    d: &mut [f32],
    r: &mut [f32],
    b: &[f32],
    f: impl Fn(&mut [f32], &mut [f32], &mut [f32], &[f32], usize) + Sync,
) {
    team.chunks([x, d, r], par::CHUNK, |c, [xc, dc, rc]| {
        let o = c * par::CHUNK;
        f(xc, dc, rc, &b[o..o + xc.len()], o)
    });
}

impl Hierarchy {
    /// The largest eigenvalue of `D⁻¹A` on level `l`, by power iteration; keeps the
    /// eigenvector for the next estimate.
    pub(super) fn estimate_lambda(&mut self, team: &Team, op: &FineOperator, l: usize) -> f32 {
        let n = self.lay(op, l).len();
        let warm = self
            .eigvecs
            .get_mut(l)
            .map(std::mem::take)
            .filter(|v| v.len() == n);
        let (lambda, v) = self.power_iteration(team, op, l, warm);
        if self.eigvecs.len() <= l {
            self.eigvecs.resize(l + 1, Vec::new());
        }
        self.eigvecs[l] = v;
        lambda
    }

    fn power_iteration(
        &self,
        team: &Team,
        op: &FineOperator,
        l: usize,
        warm: Option<Vec<f32>>,
    ) -> (f32, Vec<f32>) {
        let n = self.lay(op, l).len();
        let inv = self.inv_diag(l);
        let iterations = if warm.is_some() {
            POWER_ITERATIONS_WARM
        } else {
            POWER_ITERATIONS
        };
        // A deterministic, non-smooth start vector (so it has components along the top
        // of the spectrum), zero on inactive DOFs.
        let fresh = || -> Vec<f32> {
            (0..n)
                .map(|i| {
                    if inv[i] > 0.0 {
                        1.0 + ((i.wrapping_mul(2654435761) >> 7) % 1000) as f32 / 1000.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let mut v: Vec<f32> = match warm {
            // Inactive DOFs may differ between modulus fields: keep the vector clean.
            Some(mut w) => {
                w.iter_mut().zip(inv).for_each(|(a, i)| {
                    if *i == 0.0 {
                        *a = 0.0
                    }
                });
                w
            }
            None => fresh(),
        };
        let mut w = vec![0.0f32; n];
        let mut lambda = 1.0;
        let mut nv = team.norm32(&v);
        if !(nv > 0.0 && nv.is_finite()) {
            v = fresh();
            nv = team.norm32(&v);
        }
        if nv == 0.0 {
            return (1.0, v);
        }
        let inv_nv = (1.0 / nv) as f32;
        team.chunks([&mut v[..]], par::CHUNK, |_, [vc]| {
            vc.iter_mut().for_each(|x| *x *= inv_nv)
        });
        for _ in 0..iterations {
            self.apply(team, op, l, &v, &mut w);
            team.chunks([&mut w[..]], par::CHUNK, |c, [wc]| {
                let o = c * par::CHUNK;
                for (i, a) in wc.iter_mut().enumerate() {
                    *a *= inv[o + i];
                }
            });
            let nw = team.norm32(&w);
            if !(nw > 0.0 && nw.is_finite()) {
                return (1.0, fresh());
            }
            lambda = nw as f32;
            let inv_nw = (1.0 / nw) as f32;
            let wr = &w[..];
            team.chunks([&mut v[..]], par::CHUNK, |c, [vc]| {
                let o = c * par::CHUNK;
                for (i, a) in vc.iter_mut().enumerate() {
                    *a = wr[o + i] * inv_nw;
                }
            });
        }
        (lambda, v)
    }

    /// Chebyshev smoothing of `A x = b` on level `l`, `x` updated in place (`x_zero`: `x`
    /// is known to be zero, which saves a product); `w` holds the level's scratch vectors.
    pub(super) fn smooth(
        &self,
        team: &Team,
        op: &FineOperator,
        l: usize,
        b: &[f32],
        x: &mut [f32],
        x_zero: bool,
        w: &mut Work,
    ) {
        let Work { r, d, t, .. } = w;
        let inv = self.inv_diag(l);
        let hi = self.lambda(l) as f64;
        let lo = hi / CHEBYSHEV_RATIO;
        let theta = 0.5 * (hi + lo);
        let delta = 0.5 * (hi - lo);
        let sigma = theta / delta;
        let mut rho = 1.0 / sigma;
        let c0 = (1.0 / theta) as f32;
        if x_zero {
            // r = b, d = D⁻¹r/θ, x = d.
            chunks4(team, x, d, r, b, |xc, dc, rc, bc, o| {
                for i in 0..xc.len() {
                    rc[i] = bc[i];
                    dc[i] = bc[i] * inv[o + i] * c0;
                    xc[i] = dc[i];
                }
            });
        } else {
            self.apply(team, op, l, x, t);
            // r = b − A x, d = D⁻¹r/θ, x += d.
            let t = &*t;
            chunks4(team, x, d, r, b, |xc, dc, rc, bc, o| {
                for i in 0..xc.len() {
                    rc[i] = bc[i] - t[o + i];
                    dc[i] = rc[i] * inv[o + i] * c0;
                    xc[i] += dc[i];
                }
            });
        }
        for _ in 1..CHEBYSHEV_DEGREE {
            self.apply(team, op, l, d, t);
            let rho_new = 1.0 / (2.0 * sigma - rho);
            let c1 = (rho_new * rho) as f32;
            let c2 = (2.0 * rho_new / delta) as f32;
            // r −= A d, d = c1 d + c2 D⁻¹r, x += d.
            let t = &*t;
            chunks4(team, x, d, r, b, |xc, dc, rc, _, o| {
                for i in 0..xc.len() {
                    rc[i] -= t[o + i];
                    dc[i] = c1 * dc[i] + c2 * rc[i] * inv[o + i];
                    xc[i] += dc[i];
                }
            });
            rho = rho_new;
        }
    }
}
