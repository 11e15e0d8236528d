//! The f32 transfers between a level and the next coarser one: restriction `bc = Pᵀ rf`
//! and prolongation `xf += P xc`, trilinear (1D weights `grid::fine_to_coarse` and
//! `grid::coarse_support`), one node row at a time so the inner loops run along x.
//!
//! Invariants: the weights are products of 1, ½ and 0, exact in f32, so the tables built
//! once per level change no rounding; every output entry accumulates its terms in the
//! order z, then y, then x of the contributing nodes, whatever the blocking, so the
//! results are the same bits as a straight loop; no allocation per call.

use crate::fem::grid::{coarse_support, fine_to_coarse, Soa};
use crate::fem::team::Team;

/// Fine nodes along x accumulated at once by the prolongation (a stack buffer).
const BLOCK: usize = 64;

/// Fine nodes along x of one vector chunk of the AVX2 prolongation.
const WIDTH: usize = 8;

/// One chunk of [`WIDTH`] fine nodes along x whose coarse nodes all lie in
/// `base..base + WIDTH`: lane `l`'s two coarse nodes are `base + i0[l]`, `base + i1[l]`
/// (lanes past the row: node `base`, weights 0).
#[derive(Clone, Copy)]
struct Chunk {
    base: usize,
    i0: [i32; WIDTH],
    i1: [i32; WIDTH],
    w0: [f32; WIDTH],
    w1: [f32; WIDTH],
}

/// The x tables of one pair of levels.
pub(crate) struct Transfer {
    fine: Soa,
    coarse: Soa,
    /// Per coarse node along x: its (up to) three fine nodes and weights; a missing one is
    /// fine node 0 with weight 0 (adds an exact zero).
    restrict_x: Vec<[(usize, f32); 3]>,
    /// Per fine node along x: its two coarse nodes and weights (the second weight 0 where
    /// there is one).
    prolong_x: Vec<[(usize, f32); 2]>,
    /// `prolong_x` in chunks of [`WIDTH`] fine nodes, when every chunk's coarse nodes fit
    /// in one vector of the coarse row (always for factors 1 and 2).
    prolong_chunks: Option<Vec<Chunk>>,
}

impl Transfer {
    pub fn new(fine: &Soa, coarse: &Soa) -> Transfer {
        let f = fine.dims.factors();
        let fsx = fine.dims.nodes()[0];
        let csx = coarse.dims.nodes()[0];
        let restrict_x = (0..csx)
            .map(|ci| {
                let (s, len) = coarse_support(ci, f[0], fsx);
                let mut t = [(0, 0.0f32); 3];
                for (k, &(fi, w)) in s[..len].iter().enumerate() {
                    t[k] = (fi, w as f32);
                }
                t
            })
            .collect();
        let prolong_x: Vec<_> = (0..fsx)
            .map(|fi| fine_to_coarse(fi, f[0]).map(|(c, w)| (c, w as f32)))
            .collect();
        Transfer {
            fine: *fine,
            coarse: *coarse,
            restrict_x,
            prolong_chunks: chunks(&prolong_x, coarse.p),
            prolong_x,
        }
    }

    /// `bc = Pᵀ rf` (`bc`'s padding is left as it is, zero).
    pub fn restrict(&self, team: &Team, rf: &[f32], bc: &mut [f32]) {
        let (fl, cl) = (&self.fine, &self.coarse);
        let f = fl.dims.factors();
        let [_, fsy, fsz] = fl.dims.nodes();
        let [csx, csy, _] = cl.dims.nodes();
        let (pf, pc) = (fl.p, cl.p);
        let xs = &self.restrict_x[..];
        team.chunks([bc], 3 * pc, |row, [br]| {
            let cj = row % csy;
            let ck = row / csy;
            let (ys, ly) = coarse_support(cj, f[1], fsy);
            let (zs, lz) = coarse_support(ck, f[2], fsz);
            br[..3 * pc].fill(0.0);
            for &(fk, wk) in &zs[..lz] {
                for &(fj, wj) in &ys[..ly] {
                    let w = (wj * wk) as f32;
                    let fr = fl.row(fj, fk);
                    for d in 0..3 {
                        let src = &rf[fr + d * pf..][..pf];
                        let out = &mut br[d * pc..d * pc + csx];
                        for (o, t) in out.iter_mut().zip(xs) {
                            let v =
                                t[0].1 * src[t[0].0] + t[1].1 * src[t[1].0] + t[2].1 * src[t[2].0];
                            *o += w * v;
                        }
                    }
                }
            }
        });
    }

    /// `xf += P xc` on the DOFs where `mask` (the fine level's inverse diagonal) is
    /// non-zero. Each fine entry's sum over its coarse rows is formed first (in a stack
    /// block of [`BLOCK`] nodes) and then added.
    pub fn prolong_add(&self, team: &Team, xc: &[f32], xf: &mut [f32], mask: &[f32]) {
        let (fl, cl) = (&self.fine, &self.coarse);
        let f = fl.dims.factors();
        let [fsx, fsy, _] = fl.dims.nodes();
        let (pf, pc) = (fl.p, cl.p);
        let xw = &self.prolong_x[..];
        team.chunks([xf], 3 * pf, |row, [xr]| {
            let fj = row % fsy;
            let fk = row / fsy;
            let yc = fine_to_coarse(fj, f[1]);
            let zc = fine_to_coarse(fk, f[2]);
            // The (up to four) coarse rows and their weights, z outer, y inner.
            let mut rows = [(0usize, 0.0f32); 4];
            let mut nrows = 0;
            for &(cz, wz) in zc.iter().filter(|p| p.1 != 0.0) {
                for &(cy, wy) in yc.iter().filter(|p| p.1 != 0.0) {
                    rows[nrows] = (cl.row(cy, cz), (wy * wz) as f32);
                    nrows += 1;
                }
            }
            let mr = &mask[row * 3 * pf..][..3 * pf];
            #[cfg(target_arch = "x86_64")]
            if let Some(ch) = &self.prolong_chunks {
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked on the line above).
                    #[allow(unsafe_code)]
                    unsafe {
                        prolong_row_avx2(ch, &rows[..nrows], xc, pc, pf, xr, mr)
                    };
                    return;
                }
            }
            for d in 0..3 {
                for lo in (0..fsx).step_by(BLOCK) {
                    let hi = (lo + BLOCK).min(fsx);
                    let mut acc = [0.0f32; BLOCK];
                    let acc = &mut acc[..hi - lo];
                    for &(crow, w) in &rows[..nrows] {
                        let src = &xc[crow + d * pc..][..pc];
                        for (ai, &[(c0, w0), (c1, w1)]) in acc.iter_mut().zip(&xw[lo..hi]) {
                            *ai += w * (w0 * src[c0] + w1 * src[c1]);
                        }
                    }
                    let xd = &mut xr[d * pf + lo..d * pf + hi];
                    for ((x, m), a) in xd.iter_mut().zip(&mr[d * pf + lo..]).zip(acc.iter()) {
                        if *m != 0.0 {
                            *x += a;
                        }
                    }
                }
            }
        });
    }
}

/// `prolong_x` in chunks of [`WIDTH`] fine nodes, or `None` if some chunk's coarse nodes
/// do not fit in one vector inside a coarse row of `pc` entries.
fn chunks(px: &[[(usize, f32); 2]], pc: usize) -> Option<Vec<Chunk>> {
    if pc < WIDTH {
        return None;
    }
    px.chunks(WIDTH)
        .map(|c| {
            let lo = c.iter().map(|t| t[0].0.min(t[1].0)).min()?;
            let hi = c.iter().map(|t| t[0].0.max(t[1].0)).max()?;
            let base = lo.min(pc - WIDTH);
            if hi >= base + WIDTH {
                return None;
            }
            let mut ch = Chunk {
                base,
                i0: [0; WIDTH],
                i1: [0; WIDTH],
                w0: [0.0; WIDTH],
                w1: [0.0; WIDTH],
            };
            for (l, &[(c0, w0), (c1, w1)]) in c.iter().enumerate() {
                ch.i0[l] = (c0 - base) as i32;
                ch.i1[l] = (c1 - base) as i32;
                ch.w0[l] = w0;
                ch.w1[l] = w1;
            }
            Some(ch)
        })
        .collect()
}

/// One fine row of `prolong_add` in vectors of [`WIDTH`] fine nodes: each lane's two
/// coarse values come from one load of the coarse row and a permutation (the same values
/// the scalar loop reads), then the scalar loop's operations in its order — `w0·s0 +
/// w1·s1`, times the row weight, summed over `rows` in order, added where the mask is
/// non-zero — unfused, so the bits are the scalar loop's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn prolong_row_avx2(
    chunks: &[Chunk],
    rows: &[(usize, f32)],
    xc: &[f32],
    pc: usize,
    pf: usize,
    xr: &mut [f32],
    mr: &[f32],
) {
    use std::arch::x86_64::*;
    for d in 0..3 {
        for (n, ch) in chunks.iter().enumerate() {
            let lo = d * pf + WIDTH * n;
            let xo = &mut xr[lo..lo + WIDTH];
            let mo = &mr[lo..lo + WIDTH];
            // SAFETY: every load and store is of `WIDTH` entries from a slice of exactly
            // that length (bounds checked by the slicing).
            #[allow(unsafe_code)]
            unsafe {
                let i0 = _mm256_loadu_si256(ch.i0.as_ptr().cast());
                let i1 = _mm256_loadu_si256(ch.i1.as_ptr().cast());
                let w0 = _mm256_loadu_ps(ch.w0.as_ptr());
                let w1 = _mm256_loadu_ps(ch.w1.as_ptr());
                let mut acc = _mm256_setzero_ps();
                for &(crow, w) in rows {
                    let o = crow + d * pc + ch.base;
                    let v = _mm256_loadu_ps(xc[o..o + WIDTH].as_ptr());
                    let s0 = _mm256_permutevar8x32_ps(v, i0);
                    let s1 = _mm256_permutevar8x32_ps(v, i1);
                    let t = _mm256_add_ps(_mm256_mul_ps(w0, s0), _mm256_mul_ps(w1, s1));
                    acc = _mm256_add_ps(acc, _mm256_mul_ps(_mm256_set1_ps(w), t));
                }
                let x = _mm256_loadu_ps(xo.as_ptr());
                let keep = _mm256_cmp_ps(
                    _mm256_loadu_ps(mo.as_ptr()),
                    _mm256_setzero_ps(),
                    _CMP_NEQ_UQ,
                );
                let sum = _mm256_blendv_ps(x, _mm256_add_ps(x, acc), keep);
                _mm256_storeu_ps(xo.as_mut_ptr(), sum);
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

    /// The vector prolongation (where the CPU runs it) gives the scalar loop's bits, on
    /// even and odd grids, a factor-1 axis, and a mask with holes; padding is untouched.
    #[test]
    fn prolongation_chunks_match_the_scalar_loop() {
        for n in [[4, 2, 2], [7, 3, 1], [33, 5, 3], [1, 4, 2]] {
            let fd = Dims { n };
            let (fine, coarse) = (Soa::new(fd), Soa::new(fd.coarsen()));
            let vector = Transfer::new(&fine, &coarse);
            if n[0] >= 2 {
                assert!(
                    vector.prolong_chunks.is_some(),
                    "{n:?}: factor-2 chunks fit"
                );
            }
            let scalar = Transfer {
                prolong_chunks: None,
                ..Transfer::new(&fine, &coarse)
            };
            let xc: Vec<f32> = (0..coarse.len()).map(|i| pseudo(3 * i + 1)).collect();
            let mut mask = vec![0.0f32; fine.len()];
            for dof in 0..3 * fd.num_nodes() {
                if dof % 7 != 2 {
                    mask[fine.from_dof(dof)] = 1.0;
                }
            }
            let start: Vec<f32> = (0..fine.len()).map(|i| pseudo(i) * 0.5).collect();
            let (mut a, mut b) = (start.clone(), start.clone());
            let team = Team::solo();
            vector.prolong_add(&team, &xc, &mut a, &mask);
            scalar.prolong_add(&team, &xc, &mut b, &mask);
            assert_eq!(
                a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{n:?}"
            );
            for (i, (v, s)) in a.iter().zip(&start).enumerate() {
                if mask[i] == 0.0 {
                    assert_eq!(v.to_bits(), s.to_bits(), "{n:?}: masked entry {i} changed");
                }
            }
            assert_ne!(a, start, "{n:?}: the prolongation added something");
        }
    }
}
