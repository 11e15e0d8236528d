//! The f64 element-by-element stiffness product `y += Σ_e s_e K̂ u_e` over one z-slab of
//! voxels, on vectors in DOF order (the operator CG iterates with). The f32 products of
//! the preconditioner are in `kernel32`.
//!
//! Every multiply-add is a fused `mul_add` in a fixed order: lane `r` of the element
//! product accumulates `K̂[q][r]·u_q` in [`CHAINS_F64`] interleaved chains over
//! `q = 0, 1, …, 23`, added in a fixed order at the end, and each node receives
//! `s_e·(K̂ u_e)` from its voxels in voxel order. The AVX2+FMA build performs exactly these
//! operations four lanes at a time, and the portable build performs them one at a time,
//! so both give bit-identical results; which one runs depends only on the CPU, never on
//! the thread count.
//!
//! Layout: the eight nodes of a voxel are four pairs of x-neighbours, and a pair's six
//! DOFs are contiguous in the DOF vector, so the 24 gathered values are four contiguous
//! runs of six (and so are the 24 scattered ones).

use super::grid::Dims;
use super::hex8::DOFS;

/// The scalar types the kernels run in.
pub trait Scalar: Copy + Default + PartialEq + Send + Sync + 'static {
    const ZERO: Self;
    /// `self · a + b`, rounded once.
    fn fma(self, a: Self, b: Self) -> Self;
}

impl Scalar for f64 {
    const ZERO: f64 = 0.0;
    #[inline(always)]
    fn fma(self, a: f64, b: f64) -> f64 {
        self.mul_add(a, b)
    }
}

impl Scalar for f32 {
    const ZERO: f32 = 0.0;
    #[inline(always)]
    fn fma(self, a: f32, b: f32) -> f32 {
        self.mul_add(a, b)
    }
}

/// A 24×24 matrix in one of the kernel precisions, row-major and contiguous.
pub type Matrix<T> = [[T; DOFS]; DOFS];

/// Node offsets of the first node of each x-pair of a voxel's nodes: local nodes
/// (0, 1), (2, 3), (4, 5), (6, 7).
#[inline(always)]
fn pair_offsets(sx: usize, sy: usize) -> [usize; 4] {
    [0, sx, sx * sy, sx * sy + sx]
}

/// The shared slab loop: gather, `product`, scale and scatter. `ys` holds node planes
/// `ek` and `ek + 1`.
#[inline(always)]
fn slab_loop<T: Scalar>(
    dims: Dims,
    scale: &[T],
    ek: usize,
    x: &[T],
    ys: &mut [T],
    product: impl Fn(&[T; DOFS], &mut [T; DOFS]),
) {
    let [nx, ny, _] = dims.n;
    let [sx, sy, _] = dims.nodes();
    let pairs = pair_offsets(sx, sy);
    let first = ek * sx * sy;
    for ej in 0..ny {
        let srow = &scale[nx * (ej + ny * ek)..][..nx];
        for (ei, &s) in srow.iter().enumerate() {
            if s == T::ZERO {
                continue;
            }
            let base = ei + sx * (ej + sy * ek);
            let mut ue = [T::ZERO; DOFS];
            for m in 0..4 {
                let n = 3 * (base + pairs[m]);
                ue[6 * m..6 * m + 6].copy_from_slice(&x[n..n + 6]);
            }
            let mut acc = [T::ZERO; DOFS];
            product(&ue, &mut acc);
            for m in 0..4 {
                let n = 3 * (base + pairs[m] - first);
                let yv = &mut ys[n..n + 6];
                for t in 0..6 {
                    yv[t] = s.fma(acc[6 * m + t], yv[t]);
                }
            }
        }
    }
}

/// Independent accumulation chains of the element product: the 24 terms of each output
/// are summed in two interleaved chains (`q` even, `q` odd), combined as `p0 + p1`. One
/// chain is a sequence of dependent FMAs (4 cycles each). Measured (perf, 60×20×4) on the
/// former f32 version of this kernel: four chains cut its time by only ≈ 7 % — the
/// gather/scatter, not the FMA latency, is most of what remains, which is why the f32
/// products moved to the structure-of-arrays layout of `kernel32`.
pub const CHAINS_F64: usize = 2;

/// `acc = K̂ u` (K̂ symmetric: accumulate its rows scaled by `u_q`), one lane at a time, in
/// `C` chains (`C` = 2 or 4) combined as described at [`CHAINS_F64`].
#[inline(always)]
fn product_portable<T: Scalar + std::ops::Add<Output = T>, const C: usize>(
    ke: &Matrix<T>,
    ue: &[T; DOFS],
    acc: &mut [T; DOFS],
) {
    let mut part = [[T::ZERO; DOFS]; C];
    for q in 0..DOFS {
        let uq = ue[q];
        let row = &ke[q];
        let pc = &mut part[q % C];
        for r in 0..DOFS {
            pc[r] = row[r].fma(uq, pc[r]);
        }
    }
    for r in 0..DOFS {
        acc[r] = if C == 2 {
            part[0][r] + part[1][r]
        } else {
            (part[0][r] + part[1][r]) + (part[2][r] + part[3][r])
        };
    }
}

fn slab_portable<T: Scalar + std::ops::Add<Output = T>, const C: usize>(
    ke: &Matrix<T>,
    dims: Dims,
    scale: &[T],
    ek: usize,
    x: &[T],
    ys: &mut [T],
) {
    slab_loop(dims, scale, ek, x, ys, |ue, acc| {
        product_portable::<T, C>(ke, ue, acc)
    });
}

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// Add slab `ek`'s contributions (f64).
pub fn slab_f64(ke: &Matrix<f64>, dims: Dims, scale: &[f64], ek: usize, x: &[f64], ys: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA (checked on the line above), the only
        // requirement of these `#[target_feature]` functions.
        #[allow(unsafe_code)]
        unsafe {
            x86::slab_f64(ke, dims, scale, ek, x, ys)
        };
        return;
    }
    slab_portable::<f64, CHAINS_F64>(ke, dims, scale, ek, x, ys)
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod x86 {
    use super::{slab_loop, Dims, Matrix, CHAINS_F64, DOFS};
    use std::arch::x86_64::*;

    /// f64: six 4-lane accumulators per chain hold the 24 outputs; per `q`, one broadcast and
    /// six FMAs with the (L1-resident) row `q` of `K̂`.
    #[target_feature(enable = "avx2,fma")]
    pub fn slab_f64(
        ke: &Matrix<f64>,
        dims: Dims,
        scale: &[f64],
        ek: usize,
        x: &[f64],
        ys: &mut [f64],
    ) {
        let k = ke.as_ptr() as *const f64;
        slab_loop(dims, scale, ek, x, ys, |ue, acc| {
            // SAFETY: `k` points at 24·24 contiguous f64 (a `[[f64; 24]; 24]`), and every
            // load reads row `q < 24`, lanes `4i..4i+4 ≤ 24`; `acc` has 24 entries.
            unsafe {
                let mut a = [[_mm256_setzero_pd(); 6]; CHAINS_F64];
                for q in (0..DOFS).step_by(CHAINS_F64) {
                    for (c, ac) in a.iter_mut().enumerate() {
                        let b = _mm256_set1_pd(ue[q + c]);
                        let row = k.add(DOFS * (q + c));
                        for (i, ai) in ac.iter_mut().enumerate() {
                            *ai = _mm256_fmadd_pd(_mm256_loadu_pd(row.add(4 * i)), b, *ai);
                        }
                    }
                }
                for i in 0..6 {
                    let s = _mm256_add_pd(a[0][i], a[1][i]);
                    _mm256_storeu_pd(acc.as_mut_ptr().add(4 * i), s);
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2+FMA kernel and the portable one agree bit for bit (same chains, same
    /// combination order).
    #[test]
    fn simd_matches_portable() {
        let dims = Dims { n: [3, 2, 2] };
        let [sx, sy, sz] = dims.nodes();
        let n = 3 * sx * sy * sz;
        let ke = crate::fem::hex8::unit_stiffness(0.3);
        let x: Vec<f64> = (0..n)
            .map(|i| ((i * 7919) % 113) as f64 / 57.0 - 1.0)
            .collect();
        let scale: Vec<f64> = (0..dims.num_elements()).map(|e| 0.5 + e as f64).collect();
        let plane = 3 * sx * sy;
        let mut a = vec![0.0; 2 * plane];
        let mut b = vec![0.0; 2 * plane];
        slab_f64(&ke, dims, &scale, 1, &x, &mut a);
        slab_portable::<f64, CHAINS_F64>(&ke, dims, &scale, 1, &x, &mut b);
        assert_eq!(a, b);
        assert!(a.iter().any(|v| *v != 0.0));
    }
}
