//! `cargo bench --bench cell`: cells per second and triangles per second for the standalone
//! B-spline BCC cell, on 1 thread and on all cores (rayon), at two tolerances.

use rayon::prelude::*;
use std::time::Instant;

fn run(threads: usize, cells: usize, tol: f64) -> (f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    // Diameters vary a little so no two cells are the same work.
    let ds: Vec<f64> = (0..cells)
        .map(|i| 0.18 + 0.04 * (i % 5) as f64 / 4.0)
        .collect();
    let t0 = Instant::now();
    let tris: usize = pool.install(|| {
        ds.par_iter()
            .map(|&d| {
                fglc::cell::standalone(1.0, d, 8, tol)
                    .expect("cell builds")
                    .mesh
                    .triangles
                    .len()
            })
            .sum()
    });
    let s = t0.elapsed().as_secs_f64();
    (cells as f64 / s, tris as f64 / s)
}

fn main() {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("B-spline BCC cell, P = 8, D = 0.18–0.22 L");
    println!(
        "{:>10} {:>8} {:>7} {:>12} {:>14} {:>14}",
        "tolerance", "threads", "cells", "cells/s", "triangles/s", "triangles/cell"
    );
    for (tol, cells) in [(0.01, 200), (0.0025, 40)] {
        for threads in [1, all] {
            // Warm-up, then the measured run.
            run(threads, cells / 10, tol);
            let (c, t) = run(threads, cells, tol);
            println!(
                "{tol:>10} {threads:>8} {cells:>7} {c:>12.1} {t:>14.0} {:>14.0}",
                t / c
            );
        }
    }
}
