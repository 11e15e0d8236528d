//! `cargo bench --bench cell`: cells per second and triangles per second — the standalone
//! B-spline BCC cell on 1 thread and on all cores (rayon) at two tolerances, then per cell
//! type (`fglc cell --cell NAME`) the standalone cell and the repeating unit's nodes (what
//! a lattice builds per cell), P = 8, tolerance L/100; last, per cell type the lattice
//! (`lattice::assemble`: nodes, welding and the box trim) of a uniform 15 % block, in
//! lattice cells (voxels) per second.
//!
//! `FGLC_BENCH_SMOKE=1` runs every row with a tenth of the cells (a check that the bench
//! works, not a measurement).

use fglc::cell::{self, CellType};
use rayon::prelude::*;
use std::time::Instant;

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Diameters that vary a little around `mid` so no two cells are the same work.
fn diameters(cells: usize, mid: f64) -> Vec<f64> {
    (0..cells)
        .map(|i| mid * (0.9 + 0.2 * (i % 5) as f64 / 4.0))
        .collect()
}

fn run(threads: usize, cells: usize, tol: f64) -> (f64, f64) {
    let ds = diameters(cells, 0.2);
    let t0 = Instant::now();
    let tris: usize = pool(threads).install(|| {
        ds.par_iter()
            .map(|&d| {
                cell::standalone(1.0, d, 8, tol)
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

/// One cell type: (standalone cells/s, triangles/s; repeating units/s, triangles/s).
fn run_type(kind: CellType, threads: usize, cells: usize) -> [f64; 4] {
    let (lo, hi) = cell::map::diameter_range_of(kind, 1.0, 8).expect("range");
    let ds = diameters(cells, 0.5 * (lo + hi));
    let p = pool(threads);
    let t0 = Instant::now();
    let tris: usize = p.install(|| {
        ds.par_iter()
            .map(|&d| {
                cell::standalone_of(kind, 1.0, d, 8, 0.01)
                    .expect("cell builds")
                    .mesh
                    .triangles
                    .len()
            })
            .sum()
    });
    let s1 = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let utris: usize = p.install(|| {
        ds.par_iter()
            .map(|&d| {
                cell::kinds::unit_node_specs(kind, 1.0, d, 8, 0.01)
                    .iter()
                    .map(|s| {
                        cell::build_node(s)
                            .expect("node builds")
                            .mesh
                            .triangles
                            .len()
                    })
                    .sum::<usize>()
            })
            .sum()
    });
    let s2 = t0.elapsed().as_secs_f64();
    [
        cells as f64 / s1,
        tris as f64 / s1,
        cells as f64 / s2,
        utris as f64 / s2,
    ]
}

/// One type's uniform 15 % lattice on an n × n × n grid of 1 mm voxels, P = 8, tolerance
/// 0.01 mm, trimmed: (cells/s, triangles/s), cells being voxels.
fn run_lattice(kind: CellType, threads: usize, n: usize) -> (f64, f64) {
    use fglc::ir::{Grid, Trim};
    use fglc::lattice::{assemble, grade};
    let g = Grid {
        nx: n,
        ny: n,
        nz: n,
        voxel: 1.0,
    };
    let m = cell::map::VolumeFractionMap::for_cell(kind, 1.0, 8, 0.01).expect("map");
    let f = vec![Some(0.15); g.num_voxels()];
    let gr = grade::grade_fractions(&g, &f, m.vf_range(), &|f| m.diameter(f).ok()).expect("grades");
    let mut p = assemble::LatticeParams {
        cell: kind,
        sides: 8,
        tolerance: 0.01,
        trim: Trim::Boundary,
        joint_offset: 0.0,
        trim_box: None,
    };
    p.joint_offset = assemble::joint_offset_of(&g, &gr, &p).expect("fits");
    let t0 = Instant::now();
    let a = pool(threads)
        .install(|| assemble::assemble(&g, &gr, &p, &|_| {}))
        .expect("lattice builds");
    let s = t0.elapsed().as_secs_f64();
    (g.num_voxels() as f64 / s, a.mesh.triangles.len() as f64 / s)
}

fn main() {
    let smoke = std::env::var_os("FGLC_BENCH_SMOKE").is_some();
    let scale = |n: usize| if smoke { (n / 10).max(2) } else { n };
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("B-spline BCC cell, P = 8, D = 0.18–0.22 L");
    println!(
        "{:>10} {:>8} {:>7} {:>12} {:>14} {:>14}",
        "tolerance", "threads", "cells", "cells/s", "triangles/s", "triangles/cell"
    );
    for (tol, cells) in [(0.01, 200), (0.0025, 40)] {
        let cells = scale(cells);
        for threads in [1, all] {
            // Warm-up, then the measured run.
            run(threads, (cells / 10).max(1), tol);
            let (c, t) = run(threads, cells, tol);
            println!(
                "{tol:>10} {threads:>8} {cells:>7} {c:>12.1} {t:>14.0} {:>14.0}",
                t / c
            );
        }
    }
    println!();
    println!("cell types, P = 8, tolerance L/100, D around the middle of each map's range");
    println!(
        "{:>6} {:>8} {:>6} {:>12} {:>14} {:>12} {:>14}",
        "cell", "threads", "cells", "standalone/s", "triangles/s", "units/s", "triangles/s"
    );
    for kind in CellType::ALL {
        let cells = scale(40);
        for threads in [1, all] {
            run_type(kind, threads, (cells / 10).max(1));
            let r = run_type(kind, threads, cells);
            println!(
                "{:>6} {threads:>8} {cells:>6} {:>12.1} {:>14.0} {:>12.1} {:>14.0}",
                kind.name(),
                r[0],
                r[1],
                r[2],
                r[3]
            );
        }
    }
    println!();
    println!("lattices, uniform 15 %, P = 8, tolerance 0.01 mm, 1 mm voxels, trim = boundary");
    println!(
        "{:>6} {:>8} {:>6} {:>12} {:>14}",
        "cell", "threads", "cells", "cells/s", "triangles/s"
    );
    let n = if smoke { 2 } else { 5 };
    for kind in CellType::ALL {
        for threads in [1, all] {
            let (c, t) = run_lattice(kind, threads, n);
            println!(
                "{:>6} {threads:>8} {:>6} {c:>12.1} {t:>14.0}",
                kind.name(),
                n * n * n
            );
        }
    }
}
