//! The solver's products, on vectors in the structure-of-arrays layout [`Soa`]: the
//! element-by-element product `y += Σ_e s_e K̂ u_e` over one z-slab (f64 for CG, f32 for
//! the preconditioner's fine level), and a coarse level's 27-point block-stencil product
//! `y = S x` (f32). Most of the optimizer's time is spent here.
//!
//! Both work on blocks of consecutive elements (or nodes) along x — 16 lanes in f32
//! ([`LANES`]), 8 in f64 ([`LANES_F64`]), one block per AVX-512 register: lane `l` of a
//! block is element (node) `i0 + l`. Every lane performs the same fused multiply-adds in
//! the same order whatever the build, so the AVX-512 kernels, the AVX2+FMA ones and the
//! portable lane loops give bit-identical results; the block widths are fixed, not the
//! machine's. A block is two AVX2 registers, so the AVX2 kernels split the work to fit 16
//! registers without spilling: the element product's 24 outputs in groups (each group
//! re-reading the inputs, each output's chain unchanged, outputs stored in the same
//! order), the stencil product by half blocks.
//!
//! * Element product: per block, the 24 gathered inputs `u_q` (component `d` of local node
//!   `b`, `q = 3b + d`) are 24 contiguous loads, and output `r` accumulates `K̂[q][r]·u_q`
//!   over `q = 0, 1, …, 23` in one chain: 24 independent chains in flight, the `K̂` entry a
//!   broadcast memory operand. Each output is then added to its node as
//!   `y = s·acc + y` (fused), outputs in the order `r = 0, 1, …, 23` — so node `i` receives
//!   its element `i`'s contribution (local node with `di = 0`) before element `i − 1`'s.
//!   Lanes past the last element have `s = 0` and read padding (zero), adding exact zeros.
//!   This replaces the 24 scalar gathers, 96 row loads and 24 scalar scatters per element
//!   of a node-by-node (array-of-structures) product by 48 vector loads and stores per
//!   block.
//! * Stencil product: `x` is copied into a grid with a one-node zero halo (so every node
//!   takes the same path); output `r` of a block accumulates over the neighbours in three
//!   chains, one per `dk`, each over `(dj, di, c)` in that order, combined as
//!   `(a₀ + a₁) + a₂`. The stencil is stored by node row, neighbour slot, 3×3 entry, then
//!   node (`[row][slot][3r + c][i]`), so each coefficient vector is one contiguous load.

use super::grid::{Soa, LANES};
use super::hex8::DOFS;

/// Lanes of one f64 block (8 per AVX-512 register). Divides [`LANES`], so the layout's
/// padding (whole blocks of 16) covers whole blocks of 8 too.
pub const LANES_F64: usize = 8;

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

/// Local node `b` of a voxel as offsets `(di, dj, dk)`.
#[inline(always)]
fn corner(b: usize) -> (usize, usize, usize) {
    (b & 1, (b >> 1) & 1, (b >> 2) & 1)
}

/// Offsets (from the block's first node in the slab's first node plane) of the 24 inputs
/// of an element block at row `ej`: `q = 3b + d`.
#[inline(always)]
fn element_offsets(lay: &Soa, ej: usize, i0: usize) -> [usize; DOFS] {
    let mut o = [0; DOFS];
    for (q, oq) in o.iter_mut().enumerate() {
        let (di, dj, dk) = corner(q / 3);
        *oq = lay.at(i0 + di, ej + dj, dk, q % 3);
    }
    o
}

/// Per element row of slab `ek`: the padded moduli of its blocks.
#[inline(always)]
fn scale_row<'a, T>(lay: &Soa, scale: &'a [T], ej: usize, ek: usize) -> &'a [T] {
    let pe = lay.element_stride();
    let ny = lay.dims.n[1];
    &scale[pe * (ej + ny * ek)..][..pe]
}

fn check_slab<T>(lay: &Soa, scale: &[T], ek: usize, x: &[T], ys: &[T]) {
    let [_, ny, nz] = lay.dims.n;
    assert!(ek < nz, "slab {ek} of {nz}");
    assert!(x.len() >= lay.len(), "input vector shorter than the layout");
    assert!(
        ys.len() >= 2 * lay.plane(),
        "output planes shorter than two node planes"
    );
    assert!(
        scale.len() >= lay.element_stride() * ny * nz,
        "moduli shorter than the grid"
    );
}

/// The public element product of one precision: checks the lengths, then runs the
/// AVX-512 kernel, the AVX2+FMA build of the lane loops, or the portable lane loops,
/// whichever the CPU has (all give the same bits).
macro_rules! element_slab {
    ($(#[$doc:meta])* $name:ident, $t:ty, $w:expr, $avx512:ident, $avx2:ident) => {
        $(#[$doc])*
        pub fn $name(
            ke: &Matrix<$t>,
            lay: &Soa,
            scale: &[$t],
            ek: usize,
            x: &[$t],
            ys: &mut [$t],
        ) {
            check_slab(lay, scale, ek, x, ys);
            #[cfg(target_arch = "x86_64")]
            {
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU supports AVX-512F (checked on the line above), and
                    // `check_slab` checked the lengths every offset relies on.
                    #[allow(unsafe_code)]
                    unsafe {
                        x86::$avx512(ke, lay, scale, ek, x, ys)
                    };
                    return;
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: the CPU supports AVX2 and FMA (checked above).
                    #[allow(unsafe_code)]
                    unsafe {
                        x86::$avx2(ke, lay, scale, ek, x, ys)
                    };
                    return;
                }
            }
            element_slab_lanes::<$t, { $w }>(ke, lay, scale, ek, x, ys)
        }
    };
}

element_slab!(
    /// Add slab `ek`'s contributions `Σ_e s_e K̂ u_e` to `ys` (node planes `ek`, `ek + 1`),
    /// f32. `scale` holds one modulus per element in rows of [`Soa::element_stride`],
    /// zero-padded.
    element_slab_f32,
    f32,
    LANES,
    element_slab_f32,
    element_slab_f32_avx2
);

element_slab!(
    /// The same product in f64 (blocks of [`LANES_F64`]).
    element_slab_f64,
    f64,
    LANES_F64,
    element_slab_f64,
    element_slab_f64_avx2
);

/// The element product lane by lane in blocks of `W` (the reference every build matches).
#[inline(always)]
fn element_slab_lanes<T: Scalar, const W: usize>(
    ke: &Matrix<T>,
    lay: &Soa,
    scale: &[T],
    ek: usize,
    x: &[T],
    ys: &mut [T],
) {
    let ny = lay.dims.n[1];
    let first = lay.row(0, ek);
    for ej in 0..ny {
        let srow = scale_row(lay, scale, ej, ek);
        let row_offs = element_offsets(lay, ej, 0);
        for blk in 0..lay.element_stride() / W {
            let i0 = W * blk;
            let s: &[T; W] = srow[i0..i0 + W].try_into().expect("one block");
            if s.iter().all(|v| *v == T::ZERO) {
                continue;
            }
            let offs = row_offs.map(|o| o + i0);
            let mut acc = [[T::ZERO; W]; DOFS];
            for q in 0..DOFS {
                let u: &[T; W] = x[first + offs[q]..][..W].try_into().expect("block");
                for (r, ar) in acc.iter_mut().enumerate() {
                    let k = ke[q][r];
                    for l in 0..W {
                        ar[l] = k.fma(u[l], ar[l]);
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                let yv: &mut [T] = &mut ys[offs[r]..offs[r] + W];
                for l in 0..W {
                    yv[l] = s[l].fma(ar[l], yv[l]);
                }
            }
        }
    }
}

/// Entries of one node row of a stencil in this layout: 27 slots × 9 entries × `p`.
pub fn stencil_row_len(lay: &Soa) -> usize {
    27 * 9 * lay.p
}

/// A vector of `lay` copied into a grid with one zero node on every side (node `(i, j, k)`
/// at `(i + 1, j + 1, k + 1)`, rows of `p + 2`), the input of [`stencil_row`].
pub struct Haloed {
    pub data: Vec<f32>,
    pp: usize,
    py: usize,
}

impl Haloed {
    pub fn new(lay: &Soa) -> Haloed {
        let [_, sy, sz] = lay.dims.nodes();
        let pp = lay.p + 2;
        Haloed {
            data: vec![0.0; 3 * pp * (sy + 2) * (sz + 2)],
            pp,
            py: sy + 2,
        }
    }
    #[inline(always)]
    fn at(&self, i: usize, j: usize, k: usize, c: usize) -> usize {
        3 * self.pp * (j + self.py * k) + c * self.pp + i
    }
    /// Copy `x` in (the halo stays zero).
    pub fn fill(&mut self, lay: &Soa, x: &[f32]) {
        let [sx, sy, sz] = lay.dims.nodes();
        for k in 0..sz {
            for j in 0..sy {
                for c in 0..3 {
                    let src = lay.at(0, j, k, c);
                    let dst = self.at(1, j + 1, k + 1, c);
                    self.data[dst..dst + sx].copy_from_slice(&x[src..src + sx]);
                }
            }
        }
    }
}

/// `y = S x` on node row `(j, k)`: `st` is the stencil in the layout described in the
/// module comment, `xh` the haloed input, `yr` the row's `3p` outputs.
pub fn stencil_row(lay: &Soa, st: &[f32], xh: &Haloed, row: usize, yr: &mut [f32]) {
    assert!(
        st.len() >= (row + 1) * stencil_row_len(lay),
        "stencil shorter than its grid"
    );
    assert!(yr.len() >= 3 * lay.p, "output row shorter than the layout");
    let [_, sy, sz] = lay.dims.nodes();
    assert!(
        row < sy * sz && xh.data.len() >= xh.at(0, 0, sz + 2, 0),
        "halo shorter than its grid"
    );
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F is supported (checked above); the lengths every offset
            // relies on were checked at the top.
            #[allow(unsafe_code)]
            unsafe {
                x86::stencil_row(lay, st, xh, row, yr)
            };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: AVX2 and FMA are supported (checked above).
            #[allow(unsafe_code)]
            unsafe {
                x86::stencil_row_avx2(lay, st, xh, row, yr)
            };
            return;
        }
    }
    stencil_row_lanes(lay, st, xh, row, yr)
}

/// Offsets of a stencil row's coefficient vectors and of the haloed inputs: coefficient
/// `(slot, m)` of block `i0` at `st_base + (9·slot + m)·p + i0`, input `(di, dj, dk, c)` at
/// `xh.at(i0 + di, j + dj, k + dk, c)`.
#[inline(always)]
fn stencil_row_lanes(lay: &Soa, st: &[f32], xh: &Haloed, row: usize, yr: &mut [f32]) {
    let p = lay.p;
    let sy = lay.dims.nodes()[1];
    let (j, k) = (row % sy, row / sy);
    let base = row * stencil_row_len(lay);
    for blk in 0..lay.node_blocks() {
        let i0 = LANES * blk;
        let mut acc = [[[0.0f32; LANES]; 3]; 3];
        for dj in 0..3 {
            for di in 0..3 {
                for c in 0..3 {
                    for (dk, ak) in acc.iter_mut().enumerate() {
                        let slot = di + 3 * dj + 9 * dk;
                        let xo = xh.at(i0 + di, j + dj, k + dk, c);
                        let xv = &xh.data[xo..xo + LANES];
                        for (r, ar) in ak.iter_mut().enumerate() {
                            let so = base + (9 * slot + 3 * r + c) * p + i0;
                            let sv = &st[so..so + LANES];
                            for l in 0..LANES {
                                ar[l] = sv[l].mul_add(xv[l], ar[l]);
                            }
                        }
                    }
                }
            }
        }
        for r in 0..3 {
            let out = &mut yr[r * p + i0..r * p + i0 + LANES];
            for l in 0..LANES {
                out[l] = (acc[0][r][l] + acc[1][r][l]) + acc[2][r][l];
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod x86 {
    use super::*;
    use std::arch::x86_64::*;

    /// The AVX2+FMA element kernel for one precision: a block of `$w` lanes is two ymm
    /// registers (halves of `$v` lanes), so its 24 outputs run in groups of [`GROUP`]:
    /// `2·GROUP` accumulators, the two input halves and a broadcast fit in the 16
    /// registers, and each group re-reads the 24 inputs (from L1). Every output's chain
    /// over `q` is the lane loop's, and the groups store their outputs in the order
    /// `r = 0, 1, …, 23`, so each node receives its contributions in the same order.
    macro_rules! element_slab_avx2 {
        ($name:ident, $t:ty, $w:expr, $v:expr, $load:ident, $store:ident, $fmadd:ident,
         $set1:ident, $zero:ident) => {
            #[target_feature(enable = "avx2,fma")]
            pub fn $name(
                ke: &Matrix<$t>,
                lay: &Soa,
                scale: &[$t],
                ek: usize,
                x: &[$t],
                ys: &mut [$t],
            ) {
                let ny = lay.dims.n[1];
                let first = lay.row(0, ek);
                let k = ke.as_ptr() as *const $t;
                for ej in 0..ny {
                    let srow = scale_row(lay, scale, ej, ek);
                    let row_offs = element_offsets(lay, ej, 0);
                    for blk in 0..lay.element_stride() / $w {
                        let i0 = $w * blk;
                        let sb = &srow[i0..i0 + $w];
                        if sb.iter().all(|v| *v == 0.0) {
                            continue;
                        }
                        // SAFETY (all loads and stores below): as in the AVX-512 kernel,
                        // every offset is `lay.at(i, j, k, d)` with `i ≤ i0 + $w ≤ p`,
                        // `j ≤ ny`, `k ≤ ek + 1 ≤ nz`, inside `x` and, relative to plane
                        // `ek`, inside `ys`, as `check_slab` checked; `sb` has `$w` lanes;
                        // `k` is a 24×24 array.
                        unsafe {
                            let xp = x.as_ptr().add(first + i0);
                            let yp = ys.as_mut_ptr().add(i0);
                            for g in 0..DOFS / GROUP {
                                let mut acc = [[$zero(); 2]; GROUP];
                                for q in 0..DOFS {
                                    let up = xp.add(row_offs[q]);
                                    let u = [$load(up), $load(up.add($v))];
                                    let kq = k.add(DOFS * q + GROUP * g);
                                    for (r, ar) in acc.iter_mut().enumerate() {
                                        let kb = $set1(*kq.add(r));
                                        ar[0] = $fmadd(kb, u[0], ar[0]);
                                        ar[1] = $fmadd(kb, u[1], ar[1]);
                                    }
                                }
                                for (r, ar) in acc.iter().enumerate() {
                                    let py = yp.add(row_offs[GROUP * g + r]);
                                    for (h, ah) in ar.iter().enumerate() {
                                        let s = $load(sb.as_ptr().add(h * $v));
                                        let ph = py.add(h * $v);
                                        $store(ph, $fmadd(s, *ah, $load(ph)));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        };
    }

    /// Outputs per group of the AVX2 element kernel (divides 24).
    const GROUP: usize = 6;

    element_slab_avx2!(
        element_slab_f32_avx2,
        f32,
        LANES,
        8,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_fmadd_ps,
        _mm256_set1_ps,
        _mm256_setzero_ps
    );
    element_slab_avx2!(
        element_slab_f64_avx2,
        f64,
        LANES_F64,
        4,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_fmadd_pd,
        _mm256_set1_pd,
        _mm256_setzero_pd
    );

    /// The AVX2+FMA stencil product: each half (8 lanes) of a block on its own, nine
    /// accumulators (three outputs × three `dk` chains) and three inputs in registers,
    /// the coefficients memory operands. Per `(dj, di)` the three `dk` slots run one after
    /// the other, each output over `c`; every chain still visits `(dj, di, c)` in order.
    /// Every address is a base pointer plus `p` or `2p` (coefficients) or the halo row
    /// `pp` times `c`, so no offset table is spilled.
    #[target_feature(enable = "avx2,fma")]
    pub fn stencil_row_avx2(lay: &Soa, st: &[f32], xh: &Haloed, row: usize, yr: &mut [f32]) {
        let p = lay.p;
        let pp = xh.pp;
        let sy = lay.dims.nodes()[1];
        let (j, k) = (row % sy, row / sy);
        let base = row * stencil_row_len(lay);
        for half in 0..lay.node_blocks() * 2 {
            let i0 = 8 * half;
            // SAFETY: as in the AVX-512 kernel, with `i0 + 8 ≤ p` for every half.
            unsafe {
                let sp = st.as_ptr().add(base + i0);
                let xp = xh.data.as_ptr().add(i0);
                let mut acc = [[_mm256_setzero_ps(); 3]; 3];
                for dj in 0..3 {
                    for di in 0..3 {
                        for (dk, ak) in acc.iter_mut().enumerate() {
                            let slot = di + 3 * dj + 9 * dk;
                            let xb = xp.add(xh.at(di, j + dj, k + dk, 0));
                            let xv = [
                                _mm256_loadu_ps(xb),
                                _mm256_loadu_ps(xb.add(pp)),
                                _mm256_loadu_ps(xb.add(2 * pp)),
                            ];
                            for (r, ar) in ak.iter_mut().enumerate() {
                                let sb = sp.add((9 * slot + 3 * r) * p);
                                for (c, xc) in xv.iter().enumerate() {
                                    let sv = _mm256_loadu_ps(sb.add(c * p));
                                    *ar = _mm256_fmadd_ps(sv, *xc, *ar);
                                }
                            }
                        }
                    }
                }
                for r in 0..3 {
                    let s = _mm256_add_ps(_mm256_add_ps(acc[0][r], acc[1][r]), acc[2][r]);
                    _mm256_storeu_ps(yr.as_mut_ptr().add(r * p + i0), s);
                }
            }
        }
    }

    /// The AVX-512 element kernel for one precision: one block of `$w` lanes per
    /// register; 24 accumulators, the input vector and the scale fit in the 32 registers;
    /// `K̂[q][r]` is a broadcast memory operand.
    macro_rules! element_slab_avx512 {
        ($name:ident, $t:ty, $w:expr, $load:ident, $store:ident, $fmadd:ident, $set1:ident,
         $zero:ident, $cmpneq:ident) => {
            #[target_feature(enable = "avx512f")]
            pub fn $name(
                ke: &Matrix<$t>,
                lay: &Soa,
                scale: &[$t],
                ek: usize,
                x: &[$t],
                ys: &mut [$t],
            ) {
                let ny = lay.dims.n[1];
                let first = lay.row(0, ek);
                let k = ke.as_ptr() as *const $t;
                for ej in 0..ny {
                    let srow = scale_row(lay, scale, ej, ek);
                    let row_offs = element_offsets(lay, ej, 0);
                    for blk in 0..lay.element_stride() / $w {
                        let i0 = $w * blk;
                        // SAFETY (all loads and stores below): `srow` has whole blocks
                        // (`$w` divides 16); every offset is `lay.at(i, j, k, d)` with
                        // `i ≤ i0 + $w ≤ p`, `j ≤ ny`, `k ≤ ek + 1 ≤ nz`, inside `x`
                        // (length ≥ `lay.len()`) and, relative to plane `ek`, inside `ys`
                        // (two planes), as `check_slab` checked; `k` is a 24×24 array.
                        unsafe {
                            let s = $load(srow.as_ptr().add(i0));
                            if $cmpneq(s, $zero()) == 0 {
                                continue;
                            }
                            let xp = x.as_ptr().add(first + i0);
                            let mut acc = [$zero(); DOFS];
                            for q in 0..DOFS {
                                let u = $load(xp.add(row_offs[q]));
                                let kq = k.add(DOFS * q);
                                for (r, ar) in acc.iter_mut().enumerate() {
                                    *ar = $fmadd($set1(*kq.add(r)), u, *ar);
                                }
                            }
                            let yp = ys.as_mut_ptr().add(i0);
                            for (r, ar) in acc.iter().enumerate() {
                                let py = yp.add(row_offs[r]);
                                $store(py, $fmadd(s, *ar, $load(py)));
                            }
                        }
                    }
                }
            }
        };
    }

    element_slab_avx512!(
        element_slab_f32,
        f32,
        LANES,
        _mm512_loadu_ps,
        _mm512_storeu_ps,
        _mm512_fmadd_ps,
        _mm512_set1_ps,
        _mm512_setzero_ps,
        _mm512_cmpneq_ps_mask
    );
    element_slab_avx512!(
        element_slab_f64,
        f64,
        LANES_F64,
        _mm512_loadu_pd,
        _mm512_storeu_pd,
        _mm512_fmadd_pd,
        _mm512_set1_pd,
        _mm512_setzero_pd,
        _mm512_cmpneq_pd_mask
    );

    /// Nine accumulators (three outputs × three `dk` chains), interleaved.
    #[target_feature(enable = "avx512f")]
    pub fn stencil_row(lay: &Soa, st: &[f32], xh: &Haloed, row: usize, yr: &mut [f32]) {
        let p = lay.p;
        let sy = lay.dims.nodes()[1];
        let (j, k) = (row % sy, row / sy);
        let base = row * stencil_row_len(lay);
        for blk in 0..lay.node_blocks() {
            let i0 = LANES * blk;
            // SAFETY: every coefficient offset is below `(row + 1)·27·9·p` (i0 + 16 ≤ p),
            // every input offset inside the haloed grid (i0 + di + 16 ≤ p + 2,
            // j + dj ≤ sy + 1, k + dk ≤ sz + 1), every output below `3p`; all checked by
            // the caller's asserts.
            unsafe {
                let sp = st.as_ptr().add(base + i0);
                let xp = xh.data.as_ptr();
                let mut acc = [[_mm512_setzero_ps(); 3]; 3];
                for dj in 0..3 {
                    for di in 0..3 {
                        for c in 0..3 {
                            for (dk, ak) in acc.iter_mut().enumerate() {
                                let slot = di + 3 * dj + 9 * dk;
                                let xv = _mm512_loadu_ps(xp.add(xh.at(i0 + di, j + dj, k + dk, c)));
                                for (r, ar) in ak.iter_mut().enumerate() {
                                    let sv = _mm512_loadu_ps(sp.add((9 * slot + 3 * r + c) * p));
                                    *ar = _mm512_fmadd_ps(sv, xv, *ar);
                                }
                            }
                        }
                    }
                }
                for r in 0..3 {
                    let s = _mm512_add_ps(_mm512_add_ps(acc[0][r], acc[1][r]), acc[2][r]);
                    _mm512_storeu_ps(yr.as_mut_ptr().add(r * p + i0), s);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::grid::Dims;

    fn pseudo(i: usize) -> f32 {
        ((i * 7919) % 113) as f32 / 57.0 - 1.0
    }

    /// Whatever build runs, it matches the lane-by-lane reference bit for bit, and both
    /// agree with a plain element-by-element product to rounding.
    #[test]
    fn element_product_matches_reference() {
        for n in [[3, 2, 2], [17, 3, 2], [33, 1, 3]] {
            let dims = Dims { n };
            let lay = Soa::new(dims);
            let [sx, sy, _] = dims.nodes();
            let ke = crate::fem::hex8::unit_stiffness(0.3);
            let ke32 = ke.map(|r| r.map(|v| v as f32));
            let mut x = vec![0.0f32; lay.len()];
            for dof in 0..3 * dims.num_nodes() {
                x[lay.from_dof(dof)] = pseudo(dof);
            }
            let pe = lay.element_stride();
            let mut scale = vec![0.0f32; pe * n[1] * n[2]];
            for k in 0..n[2] {
                for j in 0..n[1] {
                    for i in 0..n[0] {
                        // Some empty elements, as in a voxel model with holes.
                        let e = dims.voxel(i, j, k);
                        scale[pe * (j + n[1] * k) + i] =
                            if e % 5 == 3 { 0.0 } else { 0.5 + e as f32 };
                    }
                }
            }
            let ek = n[2] - 1;
            let mut a = vec![0.0f32; 2 * lay.plane()];
            let mut b = a.clone();
            element_slab_f32(&ke32, &lay, &scale, ek, &x, &mut a);
            element_slab_lanes::<f32, LANES>(&ke32, &lay, &scale, ek, &x, &mut b);
            assert_eq!(a, b);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                let mut c = vec![0.0f32; 2 * lay.plane()];
                // SAFETY: AVX2 and FMA checked on the line above.
                #[allow(unsafe_code)]
                unsafe {
                    x86::element_slab_f32_avx2(&ke32, &lay, &scale, ek, &x, &mut c)
                };
                assert_eq!(a, c);
            }
            // f64: every build matches its lane reference, and the f32 result to rounding.
            let x64: Vec<f64> = x.iter().map(|v| *v as f64).collect();
            let s64: Vec<f64> = scale.iter().map(|v| *v as f64).collect();
            let mut a64 = vec![0.0f64; 2 * lay.plane()];
            let mut b64 = a64.clone();
            element_slab_f64(&ke, &lay, &s64, ek, &x64, &mut a64);
            element_slab_lanes::<f64, LANES_F64>(&ke, &lay, &s64, ek, &x64, &mut b64);
            assert_eq!(a64, b64);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                let mut c64 = vec![0.0f64; 2 * lay.plane()];
                // SAFETY: AVX2 and FMA checked on the line above.
                #[allow(unsafe_code)]
                unsafe {
                    x86::element_slab_f64_avx2(&ke, &lay, &s64, ek, &x64, &mut c64)
                };
                assert_eq!(a64, c64);
            }
            for (p, q) in a.iter().zip(&a64) {
                assert!((*p as f64 - q).abs() <= 1e-4 * (1.0 + q.abs()));
            }
            // Plain reference in f64.
            for (dof, _) in (0..3 * sx * sy * 2).enumerate() {
                let node = dof / 3 + sx * sy * ek;
                let (i, j, kk, d) = (node % sx, (node / sx) % sy, node / (sx * sy), dof % 3);
                let mut want = 0.0f64;
                for b in 0..8 {
                    let (di, dj, dk) = corner(b);
                    let (Some(ei), Some(ej)) = (i.checked_sub(di), j.checked_sub(dj)) else {
                        continue;
                    };
                    if kk < dk || kk - dk != ek || ei >= n[0] || ej >= n[1] {
                        continue;
                    }
                    let s = scale[pe * (ej + n[1] * ek) + ei] as f64;
                    for b2 in 0..8 {
                        let (ai, aj, ak) = corner(b2);
                        for d2 in 0..3 {
                            let u = x[lay.at(ei + ai, ej + aj, ek + ak, d2)] as f64;
                            want += s * ke32[3 * b2 + d2][3 * b + d] as f64 * u;
                        }
                    }
                }
                let got = a[lay.at(i, j, kk - ek, d)] as f64;
                assert!(
                    (got - want).abs() <= 1e-4 * (1.0 + want.abs()),
                    "{n:?} dof {dof}: {got} vs {want}"
                );
            }
            // Padding stays zero.
            for (idx, v) in a.iter().enumerate() {
                if idx % lay.p >= sx {
                    assert_eq!(*v, 0.0);
                }
            }
        }
    }

    #[test]
    fn stencil_product_matches_reference() {
        for n in [[3, 2, 2], [20, 3, 1]] {
            let dims = Dims { n };
            let lay = Soa::new(dims);
            let [sx, sy, sz] = dims.nodes();
            let rows = sy * sz;
            let mut st = vec![0.0f32; rows * stencil_row_len(&lay)];
            // Coefficients only towards nodes inside the grid (as the Galerkin products).
            for k in 0..sz {
                for j in 0..sy {
                    for i in 0..sx {
                        for slot in 0..27 {
                            let (di, dj, dk) = (slot % 3, (slot / 3) % 3, slot / 9);
                            let inside = (i + di >= 1 && i + di <= sx)
                                && (j + dj >= 1 && j + dj <= sy)
                                && (k + dk >= 1 && k + dk <= sz);
                            if !inside {
                                continue;
                            }
                            for m in 0..9 {
                                let row = j + sy * k;
                                st[row * stencil_row_len(&lay) + (9 * slot + m) * lay.p + i] =
                                    pseudo(i + 7 * j + 31 * k + 101 * slot + 997 * m);
                            }
                        }
                    }
                }
            }
            let mut x = vec![0.0f32; lay.len()];
            for dof in 0..3 * dims.num_nodes() {
                x[lay.from_dof(dof)] = pseudo(3 * dof + 1);
            }
            let mut xh = Haloed::new(&lay);
            xh.fill(&lay, &x);
            for row in 0..rows {
                let mut a = vec![0.0f32; 3 * lay.p];
                let mut b = a.clone();
                stencil_row(&lay, &st, &xh, row, &mut a);
                stencil_row_lanes(&lay, &st, &xh, row, &mut b);
                assert_eq!(a, b);
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    let mut c = vec![0.0f32; 3 * lay.p];
                    // SAFETY: AVX2 and FMA checked on the line above.
                    #[allow(unsafe_code)]
                    unsafe {
                        x86::stencil_row_avx2(&lay, &st, &xh, row, &mut c)
                    };
                    assert_eq!(a, c);
                }
                let (j, k) = (row % sy, row / sy);
                for i in 0..sx {
                    for r in 0..3 {
                        let mut want = 0.0f64;
                        for slot in 0..27 {
                            let (di, dj, dk) = (slot % 3, (slot / 3) % 3, slot / 9);
                            let (Some(ni), Some(nj), Some(nk)) = (
                                (i + di).checked_sub(1),
                                (j + dj).checked_sub(1),
                                (k + dk).checked_sub(1),
                            ) else {
                                continue;
                            };
                            if ni >= sx || nj >= sy || nk >= sz {
                                continue;
                            }
                            for c in 0..3 {
                                let s = st[row * stencil_row_len(&lay)
                                    + (9 * slot + 3 * r + c) * lay.p
                                    + i];
                                want += s as f64 * x[lay.at(ni, nj, nk, c)] as f64;
                            }
                        }
                        let got = a[r * lay.p + i] as f64;
                        assert!(
                            (got - want).abs() <= 1e-4 * (1.0 + want.abs()),
                            "{got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}
