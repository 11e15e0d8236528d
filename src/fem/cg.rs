//! Preconditioned conjugate gradients in f64, with the flexible (Polak–Ribière) β.
//!
//! The preconditioner (`multigrid`) runs in f32 and is linear only up to rounding; the
//! flexible β `(r_newᵀz_new − r_newᵀz_old) / r_oldᵀz_old` keeps CG's convergence under
//! such a perturbation, while the residual, the iterates and the stopping test stay in
//! f64, so the answer is as accurate as an all-f64 solve. Every sum is over the fixed
//! chunks of `par::CHUNK` combined in chunk order (the team's reductions), so the
//! iterates do not depend on the team. CG knows nothing of grids: it sees the operator
//! and the preconditioner as functions on vectors.

use super::par;
use super::solver::{FemError, SolveOptions, SolveStats};
use super::team::Team;

/// Solve `A u = b` from the start `u` (both in the caller's layout, of equal length):
/// `apply(x, y)` sets `y = A x`; `precondition(r, ‖r‖, z)` sets `z ≈ A⁻¹ r` and returns
/// `rᵀz`. Stops when `‖b − A u‖ ≤ tolerance·‖b‖`; a non-positive curvature `pᵀAp` or a
/// non-finite residual means `A` is singular (or not positive definite) and is an error.
/// `iterated(it, ‖r‖/‖b‖)` is told of each iteration done (a progress display).
pub(crate) fn pcg(
    team: &Team,
    b: &[f64],
    u: &mut [f64],
    opts: SolveOptions,
    apply: impl Fn(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&[f64], f64, &mut [f64]) -> f64,
    iterated: &dyn Fn(usize, f64),
) -> Result<SolveStats, FemError> {
    let n = b.len();
    let bnorm = team.dot(b, b).sqrt();
    if bnorm == 0.0 {
        u.fill(0.0);
        return Ok(SolveStats {
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let mut r = vec![0.0; n];
    apply(u, &mut r);
    team.chunks([&mut r[..]], par::CHUNK, |c, [rc]| {
        let o = c * par::CHUNK;
        for (i, ri) in rc.iter_mut().enumerate() {
            *ri = b[o + i] - *ri;
        }
    });
    let mut rel = team.dot(&r, &r).sqrt() / bnorm;
    if rel <= opts.tolerance {
        return Ok(SolveStats {
            iterations: 0,
            relative_residual: rel,
        });
    }
    let mut z = vec![0.0; n];
    let mut rz = precondition(&r, rel * bnorm, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    for it in 1..=opts.max_iterations {
        apply(&p, &mut q);
        let pq = team.dot(&p, &q);
        if !(pq > 0.0 && pq.is_finite() && rz > 0.0) {
            return Err(FemError::Singular {
                detail: format!(
                    "conjugate gradients broke down at iteration {it} (pᵀKp = {pq:.3e})"
                ),
            });
        }
        let alpha = rz / pq;
        // u += αp, r −= αq, and the sums rᵀr and rᵀz_old, in one ordered pass.
        let (pr, qr, zr) = (&p[..], &q[..], &z[..]);
        let parts = team.chunks([&mut u[..], &mut r[..]], par::CHUNK, |c, [uc, rc]| {
            let o = c * par::CHUNK;
            let (mut rr, mut rzo) = (0.0, 0.0);
            for i in 0..uc.len() {
                uc[i] += alpha * pr[o + i];
                rc[i] -= alpha * qr[o + i];
                rr += rc[i] * rc[i];
                rzo += rc[i] * zr[o + i];
            }
            (rr, rzo)
        });
        let (rr, r_zold) = parts
            .iter()
            .fold((0.0, 0.0), |(a, b), (c, d)| (a + c, b + d));
        rel = rr.sqrt() / bnorm;
        iterated(it, rel);
        if !rel.is_finite() {
            return Err(FemError::Singular {
                detail: "the residual is not finite".into(),
            });
        }
        if rel <= opts.tolerance {
            return Ok(SolveStats {
                iterations: it,
                relative_residual: rel,
            });
        }
        let rz_new = precondition(&r, rr.sqrt(), &mut z);
        let beta = (rz_new - r_zold) / rz;
        rz = rz_new;
        let zr = &z[..];
        team.chunks([&mut p[..]], par::CHUNK, |c, [pc]| {
            let o = c * par::CHUNK;
            for (i, v) in pc.iter_mut().enumerate() {
                *v = zr[o + i] + beta * *v;
            }
        });
    }
    Err(FemError::NotConverged {
        iterations: opts.max_iterations,
        relative_residual: rel,
    })
}
