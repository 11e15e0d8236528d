//! Ordered parallel reductions: every sum over a vector is cut into fixed-size chunks
//! (independent of the thread count and of scheduling), each chunk is summed sequentially,
//! and the chunk sums are added in chunk order. Results are therefore bit-identical for any
//! number of threads.

use rayon::prelude::*;

/// Chunk length of every reduction. Fixed (never derived from the thread count) so that
/// the summation order, and hence the rounding, never depends on the machine.
pub const CHUNK: usize = 4096;

/// Rows per parallel task for a loop whose rows cost about `work` multiply-adds each:
/// tasks of at least [`TASK_WORK`] (the coarse levels' rows are small, and a task per row
/// costs more in scheduling than it saves). Only how work is split, never the order of
/// any sum, depends on this.
pub fn rows_per_task(work: usize) -> usize {
    TASK_WORK.div_ceil(work.max(1))
}

/// Multiply-adds per parallel task, at least (≈ 20 µs).
pub const TASK_WORK: usize = 65536;

/// `a · b`.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.into_iter().sum()
}

/// Euclidean norm.
pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Sum of a vector.
pub fn sum(a: &[f64]) -> f64 {
    let parts: Vec<f64> = a.par_chunks(CHUNK).map(|x| x.iter().sum::<f64>()).collect();
    parts.into_iter().sum()
}

/// Largest value of a vector (`-inf` for an empty one). Exact, hence order-free.
pub fn max(a: &[f64]) -> f64 {
    a.par_chunks(CHUNK)
        .map(|x| x.iter().copied().fold(f64::NEG_INFINITY, f64::max))
        .reduce(|| f64::NEG_INFINITY, f64::max)
}

/// `y += alpha · x`.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(yc, xc)| {
            for (yi, xi) in yc.iter_mut().zip(xc) {
                *yi += alpha * xi;
            }
        });
}

/// `y = x + beta · y`.
pub fn xpby(x: &[f64], beta: f64, y: &mut [f64]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(yc, xc)| {
            for (yi, xi) in yc.iter_mut().zip(xc) {
                *yi = xi + beta * *yi;
            }
        });
}

/// Euclidean norm of an f32 vector, accumulated in f64 (same fixed chunking).
pub fn norm32(a: &[f32]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .map(|x| x.iter().map(|&v| v as f64 * v as f64).sum::<f64>())
        .collect();
    parts.into_iter().sum::<f64>().sqrt()
}

/// `y += alpha · x` in f32.
pub fn axpy32(alpha: f32, x: &[f32], y: &mut [f32]) {
    y.par_chunks_mut(CHUNK)
        .zip(x.par_chunks(CHUNK))
        .for_each(|(yc, xc)| {
            for (yi, xi) in yc.iter_mut().zip(xc) {
                *yi += alpha * xi;
            }
        });
}
