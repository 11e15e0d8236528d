//! Optimizer benchmark (harness = false): time per SIMP design iteration on top3d's
//! cantilever at several grid sizes, with 1 and 2 threads, CG iterations per solve, and
//! peak memory (VmHWM).
//!
//! `cargo bench --bench optimize` runs the default set (60×20×4 and 48×24×24 for
//! `FGLC_BENCH_ITERS` iterations, default 20); `cargo bench --bench optimize -- big` adds
//! 96×48×48; `-- only=NXxNYxNZ` runs one size. Each size runs in a fresh child process so
//! that VmHWM is that run's own peak.

use fglc::ir::{
    CellKind, Design, Dfam, Grading, Grid, Lattice, Load, Material, MeshFormat, Optimize, Output,
    Support, Trim, VoxelKind,
};
use std::path::PathBuf;
use std::time::Instant;

fn cantilever(nx: usize, ny: usize, nz: usize, iterations: usize) -> Design {
    let grid = Grid {
        nx,
        ny,
        nz,
        voxel: 1.0,
    };
    let mut root = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            root.push(grid.node_index(0, j, k));
        }
    }
    root.sort();
    let tip: Vec<usize> = (0..=nz).map(|k| grid.node_index(nx, 0, k)).collect();
    Design {
        name: "bench".into(),
        grid,
        voxels: vec![VoxelKind::Design; grid.num_voxels()],
        material: Material {
            youngs_modulus: 1.0,
            poisson_ratio: 0.3,
        },
        supports: vec![Support {
            name: "root".into(),
            nodes: root,
            fix: [true; 3],
        }],
        loads: vec![Load {
            name: "tip".into(),
            nodes: tip,
            force: [0.0, -((nz + 1) as f64), 0.0],
        }],
        optimize: Some(Optimize {
            volume_fraction: 0.3,
            penalty: 3.0,
            filter_radius: 1.5,
            max_iterations: iterations,
            tolerance: 0.0,
            move_limit: 0.2,
        }),
        lattice: Lattice {
            cell: CellKind::Bcc,
            grading: Grading::Density {
                min: 0.2,
                max: 0.62,
            },
            sides: 8,
            tolerance: 0.01,
            trim: Trim::Boundary,
        },
        dfam: Dfam::default(),
        analyze: None,
        output: Output {
            mesh: PathBuf::from("bench.stl"),
            mesh_format: MeshFormat::Stl,
            report: PathBuf::from("bench.json"),
            preview: None,
            density: None,
        },
    }
}

fn vm_hwm_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// One measured run (in this process): prints one table row.
fn child(n: [usize; 3], threads: usize, iterations: usize) {
    let d = cantilever(n[0], n[1], n[2], iterations);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut stamps = Vec::new();
    let t0 = Instant::now();
    let r = pool
        .install(|| {
            fglc::optimize::optimize(&d, &mut |_, _| stamps.push(t0.elapsed().as_secs_f64()))
        })
        .expect("optimizes");
    let total = t0.elapsed().as_secs_f64();
    let its = r.iterations.max(1);
    let cg: Vec<usize> = r.history.iter().map(|h| h.cg_iterations).collect();
    let cg_mean = cg.iter().sum::<usize>() as f64 / cg.len().max(1) as f64;
    let cg_max = cg.iter().copied().max().unwrap_or(0);
    // Steady state: the mean over the second half of the run (later iterations have the
    // high density contrast that makes the solves hardest).
    let half = stamps.len() / 2;
    let late = if stamps.len() >= 2 {
        (stamps[stamps.len() - 1] - stamps[half - 1]) / (stamps.len() - half) as f64
    } else {
        total
    };
    let dofs = 3 * (n[0] + 1) * (n[1] + 1) * (n[2] + 1);
    println!(
        "| {}×{}×{} | {dofs} | {threads} | {its} | {:.4} | {:.4} | {:.1} | {cg_max} | {:.0} | {:.2} |",
        n[0],
        n[1],
        n[2],
        total / its as f64,
        late,
        cg_mean,
        vm_hwm_mb(),
        r.compliance
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let iterations: usize = std::env::var("FGLC_BENCH_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    if let Some(spec) = args.iter().find_map(|a| a.strip_prefix("child=")) {
        let v: Vec<usize> = spec.split(',').filter_map(|x| x.parse().ok()).collect();
        child([v[0], v[1], v[2]], v[3], v[4]);
        return;
    }
    let mut sizes = vec![[60, 20, 4], [48, 24, 24]];
    if args.iter().any(|a| a == "big") {
        sizes.push([96, 48, 48]);
    }
    if let Some(only) = args.iter().find_map(|a| a.strip_prefix("only=")) {
        let v: Vec<usize> = only.split('x').filter_map(|x| x.parse().ok()).collect();
        if v.len() == 3 {
            sizes = vec![[v[0], v[1], v[2]]];
        }
    }
    let threads: Vec<usize> = if args.iter().any(|a| a == "2only") {
        vec![2]
    } else {
        vec![1, 2]
    };
    println!("SIMP on top3d's cantilever, {iterations} iterations per run (tolerance 0)");
    println!("| grid | DOFs | threads | iterations | s/iteration (mean) | s/iteration (2nd half) | CG its/solve (mean) | CG max | peak RSS MB | compliance |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let exe = std::env::current_exe().expect("own path");
    for n in &sizes {
        for &t in &threads {
            let status = std::process::Command::new(&exe)
                .arg(format!("child={},{},{},{t},{iterations}", n[0], n[1], n[2]))
                .env("FGLC_BENCH_ITERS", iterations.to_string())
                .status()
                .expect("child runs");
            if !status.success() {
                eprintln!("run {n:?} with {t} threads failed: {status}");
            }
        }
    }
}
