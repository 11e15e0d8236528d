//! Ordered parallel reductions: every sum over a vector is cut into fixed-size chunks
//! (independent of the thread count and of scheduling), each chunk is summed sequentially,
//! and the chunk sums are added in chunk order. Results are therefore bit-identical for any
//! number of threads.

use rayon::prelude::*;

/// Chunk length of every reduction. Fixed (never derived from the thread count) so that
/// the summation order, and hence the rounding, never depends on the machine.
pub const CHUNK: usize = 4096;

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
