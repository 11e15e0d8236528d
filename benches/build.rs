//! `cargo bench --bench build`: the whole pipeline of `fglc build` (`fglc::pipeline::run`,
//! then the STL written to a sink as the driver streams it), stage by stage, on example 1
//! of the paper (specs/cantilever.fgl) and on a uniform block of N×N×N voxels (N = 20 by
//! default: 8 000 central + 9 261 connecting cells).
//!
//! Environment: `FGLC_BENCH_BLOCK=N` sets the block size; `FGLC_BENCH_CASES=block` or
//! `=cantilever` runs one case (peak memory is per process, so run one case per process
//! to attribute it); `FGLC_BENCH_THREADS=N` sets the pipeline's threads (default: all
//! cores). The pipeline's observer records the process's CPU time and peak memory
//! (VmHWM from /proc) as each stage ends, so a stage's own peak shows as the step from
//! the row before.

mod common;

use common::{cpu_seconds, vm_hwm_kb};
use fglc::diag::SourceFile;
use fglc::pipeline::{self, Built, Config, Observer, Stage};
use std::sync::Mutex;
use std::time::Instant;

/// The process's CPU time and peak memory when a stage ended.
#[derive(Clone, Copy)]
struct Mark {
    stage: Stage,
    cpu: f64,
    peak: u64,
}

#[derive(Default)]
struct Marks(Mutex<Vec<Mark>>);

impl Observer for Marks {
    fn finished(&self, stage: Stage) {
        let mark = Mark {
            stage,
            cpu: cpu_seconds(),
            peak: vm_hwm_kb().map_or(0, |kb| kb * 1024),
        };
        self.0.lock().unwrap_or_else(|e| e.into_inner()).push(mark);
    }
}

fn print(case: &str, built: &Built, marks: &[Mark], parse_s: f64, emit_s: f64) {
    let t = &built.timings;
    let triangles = built.assembly.mesh.triangles.len();
    println!("\n{case}");
    let wall = |s: Stage| match s {
        Stage::Optimize => t.optimize.unwrap_or(0.0),
        Stage::Grade => t.grade,
        Stage::Cells => t.cells,
        Stage::Lattice => t.lattice,
        Stage::Verify => t.verify,
        Stage::Analyze => t.analyze.unwrap_or(0.0),
        Stage::Emit => 0.0,
    };
    println!("  {:<10} {parse_s:>9.3} s wall", "parse");
    let mut cpu_before = 0.0;
    for m in marks {
        println!(
            "  {:<10} {:>9.3} s wall {:>9.3} s CPU   peak so far {:>8.1} MB, {:>6.1} B/triangle",
            m.stage.name(),
            wall(m.stage),
            m.cpu - std::mem::replace(&mut cpu_before, m.cpu),
            m.peak as f64 / 1e6,
            m.peak as f64 / triangles.max(1) as f64
        );
    }
    println!(
        "  (cells {:.3} s, lattice {:.3} s: trim {:.3} s, joint-crease measure {:.3} s, welding and the rest)",
        t.cells, t.lattice, built.assembly.trim_s, built.assembly.crease_s
    );
    println!("  {:<10} {emit_s:>9.3} s wall", "emit");
    println!(
        "  triangles  {triangles} (estimated {})",
        built.estimate.triangles
    );
    if t.cells + t.lattice > 0.0 {
        println!(
            "  triangles/s (cells + lattice) {:.0}",
            triangles as f64 / (t.cells + t.lattice)
        );
    }
    if let Some(kb) = vm_hwm_kb() {
        let p = kb * 1024;
        println!(
            "  peak memory {:.1} MB, {:.1} bytes per triangle",
            p as f64 / 1e6,
            p as f64 / triangles.max(1) as f64
        );
    }
}

/// Run the pipeline on a spec's text and print its stages.
fn run(case: &str, name: &str, text: String, threads: usize) {
    let t = Instant::now();
    let src = SourceFile::new(name, text);
    let (design, spans) = fglc::lower::compile_with_spans(&src).expect("the spec compiles");
    let parse_s = t.elapsed().as_secs_f64();
    let marks = Marks::default();
    let config = Config {
        observer: &marks,
        ..Config::quiet(threads)
    };
    let built = pipeline::run(&design, &spans, &config).expect("the pipeline runs");
    let t = Instant::now();
    // Streamed, as the driver writes it (through a buffer to the file), not held.
    let mut stl = std::io::BufWriter::new(std::io::sink());
    fglc::mesh::io::write_stl_binary(&built.assembly.mesh, &mut stl).expect("writes");
    let emit_s = t.elapsed().as_secs_f64();
    let g = &built.grading;
    let vf = built.assembly.mesh.signed_volume()
        / (g.central_cells() as f64 * design.grid.voxel.powi(3));
    let marks = marks.0.into_inner().unwrap_or_else(|e| e.into_inner());
    print(
        &format!(
            "{case}: {} central + {} connecting cells, vf {vf:.4} (target {:.4}), verify {}",
            g.central_cells(),
            g.connecting_cells(),
            g.target_volume_fraction(),
            if built.passed() { "passed" } else { "FAILED" }
        ),
        &built,
        &marks,
        parse_s,
        emit_s,
    );
}

/// A uniform block of n×n×n 1 mm voxels at 30 %, P = 8, the default tolerance.
fn block_spec(n: usize) -> String {
    format!(
        "design block {{\n  domain {{\n    size = [{n} mm, {n} mm, {n} mm]\n    voxel = 1 mm\n  }}\n  \
         material {{\n    youngs_modulus = 1 GPa\n    poisson_ratio = 0.3\n  }}\n  \
         lattice {{\n    cell = bcc\n    grading = uniform(30 %)\n  }}\n}}\n"
    )
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is taken from the command line.
    let cases = std::env::var("FGLC_BENCH_CASES").unwrap_or_else(|_| "cantilever,block".into());
    let n: usize = std::env::var("FGLC_BENCH_BLOCK")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let threads = pipeline::threads_or_cores(
        std::env::var("FGLC_BENCH_THREADS")
            .ok()
            .and_then(|s| s.parse().ok()),
    );
    println!("fglc build benchmark, {threads} threads");
    for c in cases.split(',') {
        match c.trim() {
            "cantilever" => {
                let path =
                    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/cantilever.fgl");
                let text = std::fs::read_to_string(&path).expect("the spec reads");
                run(
                    "example 1 (cantilever 20x10x1)",
                    "cantilever.fgl",
                    text,
                    threads,
                );
            }
            "block" => run(
                &format!("uniform block {n}x{n}x{n} at 30 %"),
                "block.fgl",
                block_spec(n),
                threads,
            ),
            other => eprintln!("unknown case `{other}` (cantilever, block)"),
        }
    }
}
