//! The coarsest multigrid level's direct solve: a dense Cholesky factor in f64 of the
//! level's stencil operator.
//!
//! Invariants: DOFs with no positive diagonal (no stiffness, or constrained) become
//! identity rows, so the factor exists exactly when the rest is positive definite; a
//! pivot that vanishes relative to its own diagonal means the system is singular (a
//! mechanism), which is reported, not iterated on. Every inner product is [`dot8`]: eight
//! fixed lanes, the same operations in every build.

use super::grid::{stencil_slot, Dims, Soa, STENCIL_LEN};
use super::FemError;

/// A Cholesky pivot below this fraction of its original diagonal means the matrix is
/// singular to working precision. Legitimate SIMP systems have stiffness contrasts of
/// 1e9 (Emin = 1e-9·E0), but a pivot is compared with its own diagonal, so that contrast
/// does not come near this bound; a rigid-body mode gives ~1e-16.
const SINGULAR_PIVOT: f64 = 1e-12;

/// Dense Cholesky factor of the coarsest level.
pub(crate) struct Cholesky {
    n: usize,
    /// `L` in the lower triangle and `Lᵀ` in the upper one (full square storage, row
    /// major), so both substitutions read rows.
    l: Vec<f64>,
}

impl Cholesky {
    /// Factorise the stencil operator `st` (f64 blocks, node-major) on `d`.
    pub fn new(d: Dims, st: &[f64]) -> Result<Cholesky, FemError> {
        let n = 3 * d.num_nodes();
        let mut a = assemble(d, st);
        let diag: Vec<f64> = (0..n).map(|r| a[r * n + r]).collect();
        for j in 0..n {
            let rj = &a[j * n..j * n + j];
            let s = a[j * n + j] - dot8(rj, rj);
            // Also catches NaN: only a clearly positive pivot passes.
            if s.is_nan() || s <= SINGULAR_PIVOT * diag[j] {
                return Err(FemError::Singular {
                    detail: format!(
                        "the coarsest multigrid level has a vanishing pivot at node {} \
                         (the structure can move as a mechanism)",
                        j / 3
                    ),
                });
            }
            let ljj = s.sqrt();
            a[j * n + j] = ljj;
            for i in j + 1..n {
                let s = a[i * n + j] - dot8(&a[i * n..i * n + j], &a[j * n..j * n + j]);
                a[i * n + j] = s / ljj;
            }
        }
        for i in 0..n {
            for m in i + 1..n {
                a[i * n + m] = a[m * n + i];
            }
        }
        Ok(Cholesky { n, l: a })
    }

    /// Solve with the factor: `b` and `x32` in the level's f32 layout `lay`, `x` scratch
    /// (resized here).
    pub fn solve(&self, lay: &Soa, b: &[f32], x32: &mut [f32], x: &mut Vec<f64>) {
        let n = self.n;
        let l = &self.l;
        x.clear();
        x.resize(n, 0.0);
        for i in 0..n {
            let s = b[lay.from_dof(i)] as f64 - dot8(&l[i * n..i * n + i], &x[..i]);
            x[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let s = x[i] - dot8(&l[i * n + i + 1..(i + 1) * n], &x[i + 1..]);
            x[i] = s / l[i * n + i];
        }
        for (i, v) in x.iter().enumerate() {
            x32[lay.from_dof(i)] = *v as f32;
        }
    }
}

/// The dense matrix of a stencil operator, symmetrised (the Galerkin products are
/// symmetric up to rounding), rows without a positive diagonal made identity rows.
fn assemble(d: Dims, st: &[f64]) -> Vec<f64> {
    let [sx, sy, sz] = d.nodes();
    let n = 3 * d.num_nodes();
    let mut a = vec![0.0; n * n];
    for k in 0..sz {
        for j in 0..sy {
            for i in 0..sx {
                let node = d.node(i, j, k);
                for dk in -1isize..=1 {
                    for dj in -1isize..=1 {
                        for di in -1isize..=1 {
                            let (ii, jj, kk) = (i as isize + di, j as isize + dj, k as isize + dk);
                            if ii < 0
                                || jj < 0
                                || kk < 0
                                || ii >= sx as isize
                                || jj >= sy as isize
                                || kk >= sz as isize
                            {
                                continue;
                            }
                            let nb = d.node(ii as usize, jj as usize, kk as usize);
                            let blk = &st[node * STENCIL_LEN + stencil_slot(di, dj, dk) * 9..][..9];
                            for r in 0..3 {
                                for c in 0..3 {
                                    a[(3 * node + r) * n + 3 * nb + c] = blk[3 * r + c];
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    for r in 0..n {
        for c in 0..r {
            let m = 0.5 * (a[r * n + c] + a[c * n + r]);
            a[r * n + c] = m;
            a[c * n + r] = m;
        }
    }
    for r in 0..n {
        if a[r * n + r] <= 0.0 {
            for c in 0..n {
                a[r * n + c] = 0.0;
                a[c * n + r] = 0.0;
            }
            a[r * n + r] = 1.0;
        }
    }
    a
}

/// `Σ aᵢbᵢ` in eight interleaved partial sums (lane `i mod 8`), combined pairwise: a
/// fixed order the compiler can vectorise (one chain of dependent multiply-adds would
/// make the factorisation latency-bound). The same operations run in every build (Rust
/// never contracts `x·y + z` into a fused multiply-add), so the AVX-512 copy gives the
/// same bits as the portable one, and so does the AVX2 copy.
pub(crate) fn dot8(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F (checked on the line above).
        #[allow(unsafe_code)]
        return unsafe { dot8_avx512(a, b) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked on the line above).
        #[allow(unsafe_code)]
        return unsafe { dot8_avx2(a, b) };
    }
    dot8_lanes(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dot8_avx2(a: &[f64], b: &[f64]) -> f64 {
    dot8_lanes(a, b)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn dot8_avx512(a: &[f64], b: &[f64]) -> f64 {
    dot8_lanes(a, b)
}

#[inline(always)]
fn dot8_lanes(a: &[f64], b: &[f64]) -> f64 {
    let mut l = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for m in 0..8 {
            l[m] += x[m] * y[m];
        }
    }
    for (m, (x, y)) in ra.iter().zip(rb).enumerate() {
        l[m] += x * y;
    }
    ((l[0] + l[1]) + (l[2] + l[3])) + ((l[4] + l[5]) + (l[6] + l[7]))
}
