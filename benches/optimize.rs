//! Optimizer benchmark (harness = false): time per SIMP design iteration on top3d's
//! cantilever at several grid sizes, with 1 and 2 threads: wall and CPU time, CG
//! iterations per solve (mean, max), peak memory (VmHWM) and the load average when the
//! run started (the machine may be shared; CPU time is the robust figure).
//!
//! `cargo bench --bench optimize` runs 60×20×4, 48×24×24 and 96×48×48 for
//! `FGLC_BENCH_ITERS` design iterations (default 20), with 1 and 2 threads; about a minute
//! on an idle 2-core machine. `FGLC_BENCH_SIZES=60x20x4,48x24x24` picks sizes,
//! `FGLC_BENCH_THREADS=1,2` thread counts. Each run is a fresh child process so that VmHWM
//! is that run's own peak.
//!
//! A design iteration's cost grows as the design sharpens (CG iterations per solve rise),
//! so 60×20×4 is also run as top3d's whole 200-iteration run (`FGLC_BENCH_FULL=0` skips
//! it), the fair figure against top3d, whose direct solve costs the same every iteration.
//!
//! Peer: with `FGLC_TOP3D_M=/path/to/top3d_timed.m` (Liu & Tovar's published top3d with
//! a per-iteration timer; not shipped with fglc) and Octave installed, the bench also runs
//! top3d at 60×20×4 for `FGLC_TOP3D_ITERS` iterations (default 20) in the same run, prints
//! its wall and CPU time per iteration beside fglc's, and the ratio to each fglc
//! 60×20×4 row.

mod common;
#[path = "../tests/top3d.rs"]
mod top3d;

use common::{children_cpu_seconds, cpu_seconds, load_average, vm_hwm_mb};
use fglc::ir::Design;
use std::time::Instant;

/// top3d's cantilever (tests/top3d.rs) run for exactly `iterations` design iterations:
/// tolerance 0, so every run does the same work whatever the change.
fn cantilever(nx: usize, ny: usize, nz: usize, iterations: usize) -> Design {
    let mut d = top3d::cantilever(nx, ny, nz);
    let o = d.optimize.as_mut().expect("top3d's cantilever optimizes");
    o.max_iterations = iterations;
    o.tolerance = 0.0;
    d
}

/// One measured run (in this process): prints one table row.
fn child(n: [usize; 3], threads: usize, iterations: usize) {
    let d = cantilever(n[0], n[1], n[2], iterations);
    let load = load_average();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut stamps = Vec::new();
    let c0 = cpu_seconds();
    let t0 = Instant::now();
    let r = pool
        .install(|| {
            fglc::optimize::optimize(&d, threads, &mut |_, _| {
                stamps.push(t0.elapsed().as_secs_f64())
            })
        })
        .expect("optimizes");
    let total = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - c0;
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
        "| {}×{}×{} | {dofs} | {threads} | {its} | {:.4} | {:.4} | {:.4} | {:.1} | {cg_max} | {:.0} | {:.2} | {load} |",
        n[0],
        n[1],
        n[2],
        total / its as f64,
        late,
        cpu / its as f64,
        cg_mean,
        vm_hwm_mb(),
        r.compliance
    );
}

/// top3d under Octave at 60×20×4 for `its` iterations: (wall s/iteration from its own
/// timer, CPU s/iteration of the whole Octave process including setup, load average).
fn top3d_peer(script: &str, its: usize) -> Option<(f64, f64, String)> {
    let path = std::path::Path::new(script);
    let dir = path.parent()?.to_str()?.to_string();
    let name = path.file_stem()?.to_str()?.to_string();
    let load = load_average();
    let c0 = children_cpu_seconds();
    let out = std::process::Command::new("octave")
        .args(["--no-gui", "--no-window-system", "-q", "--eval"])
        .arg(format!("addpath('{dir}'); {name}(60,20,4,0.3,3,1.5,{its})"))
        .output()
        .ok()?;
    let cpu = (children_cpu_seconds() - c0) / its as f64;
    let text = String::from_utf8_lossy(&out.stdout);
    let per = text
        .lines()
        .find(|l| l.starts_with("TOTAL"))?
        .split('=')
        .nth(1)?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some((per, cpu, load))
}

fn parse_list<T: std::str::FromStr>(var: &str, sep: char) -> Option<Vec<T>> {
    std::env::var(var)
        .ok()
        .map(|v| v.split(sep).filter_map(|x| x.trim().parse().ok()).collect())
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
    let sizes: Vec<[usize; 3]> = std::env::var("FGLC_BENCH_SIZES")
        .ok()
        .map(|v| {
            v.split(',')
                .filter_map(|s| {
                    let d: Vec<usize> = s.split('x').filter_map(|x| x.parse().ok()).collect();
                    (d.len() == 3).then(|| [d[0], d[1], d[2]])
                })
                .collect()
        })
        .unwrap_or_else(|| vec![[60, 20, 4], [48, 24, 24], [96, 48, 48]]);
    let threads: Vec<usize> = parse_list("FGLC_BENCH_THREADS", ',').unwrap_or_else(|| vec![1, 2]);
    println!("SIMP on top3d's cantilever, {iterations} iterations per run (tolerance 0)");
    println!("| grid | DOFs | threads | iterations | wall s/iteration (mean) | wall s/iteration (2nd half) | CPU s/iteration | CG its/solve (mean) | CG max | peak RSS MB | compliance | load avg |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let exe = std::env::current_exe().expect("own path");
    let mut runs: Vec<([usize; 3], usize, usize)> = Vec::new();
    for n in &sizes {
        for &t in &threads {
            runs.push((*n, t, iterations));
        }
    }
    if std::env::var("FGLC_BENCH_FULL").map_or(true, |v| v != "0") {
        for &t in &threads {
            runs.push(([60, 20, 4], t, 200));
        }
    }
    // (threads, iterations, wall s/iteration) of every 60×20×4 row, for the ratio.
    let mut small = Vec::new();
    for (n, t, its) in runs {
        let out = std::process::Command::new(&exe)
            .arg(format!("child={},{},{},{t},{its}", n[0], n[1], n[2]))
            .env("FGLC_BENCH_ITERS", its.to_string())
            .output()
            .expect("child runs");
        let row = String::from_utf8_lossy(&out.stdout);
        print!("{row}");
        if !out.status.success() {
            eprintln!("run {n:?} with {t} threads failed: {}", out.status);
        } else if n == [60, 20, 4] {
            if let Some(wall) = row
                .split('|')
                .nth(5)
                .and_then(|w| w.trim().parse::<f64>().ok())
            {
                small.push((t, its, wall));
            }
        }
    }
    if let Ok(script) = std::env::var("FGLC_TOP3D_M") {
        let its: usize = std::env::var("FGLC_TOP3D_ITERS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(20);
        match top3d_peer(&script, its) {
            Some((wall, cpu, load)) => {
                println!(
                    "\ntop3d (Octave) 60×20×4, {its} iterations: {wall:.4} s/iteration wall \
                     (its timer), {cpu:.4} CPU s/iteration (whole process incl. setup), load \
                     avg {load}"
                );
                for (t, n, w) in small {
                    println!(
                        "fglc 60×20×4, {t} thread(s), {n}-iteration run: {:.1}× faster per \
                         iteration than top3d",
                        wall / w
                    );
                }
            }
            None => eprintln!("top3d peer at {script} did not run (is octave installed?)"),
        }
    }
}
