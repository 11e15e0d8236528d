//! `cargo bench --bench build`: the whole pipeline of `fglc build`, stage by stage, on
//! example 1 of the paper (specs/cantilever.fgl) and on a uniform block of N×N×N voxels
//! (N = 20 by default: 8 000 central + 9 261 connecting cells).
//!
//! Environment: `FGLC_BENCH_BLOCK=N` sets the block size; `FGLC_BENCH_VERIFY=0` skips the
//! verifier on the block (it dominates the time at that size); `FGLC_BENCH_CASES=block`
//! or `=cantilever` runs one case (peak memory is per process, so run one case per
//! process to attribute it). Peak memory is the process's VmHWM from /proc, printed after
//! every stage (so a stage's own peak shows as the step from the row before).

mod common;

use common::{cpu_seconds, vm_hwm_kb};
use fglc::cell::map::VolumeFractionMap;
use fglc::ir::{Grading, Grid, Trim, VoxelKind};
use fglc::lattice::assemble::{self, LatticeParams};
use fglc::lattice::grade;
use std::time::Instant;

/// The process's peak memory (VmHWM) so far, bytes.
fn peak_rss_bytes() -> Option<u64> {
    vm_hwm_kb().map(|kb| kb * 1024)
}

struct Row {
    stage: &'static str,
    seconds: f64,
    /// CPU time of the process when the stage ended, s.
    cpu: f64,
    /// The process's peak memory (VmHWM) when the stage ended, bytes.
    peak: u64,
}

impl Row {
    /// The row of a stage that just ended after `seconds`: the process's CPU time and peak
    /// memory now.
    fn now(stage: &'static str, seconds: f64) -> Row {
        Row {
            stage,
            seconds,
            peak: peak_rss_bytes().unwrap_or(0),
            cpu: cpu_seconds(),
        }
    }
}

fn print(case: &str, rows: &[Row], triangles: usize) {
    println!("\n{case}");
    let total: f64 = rows.iter().map(|r| r.seconds).sum();
    let mut cpu_before = 0.0;
    for r in rows {
        println!(
            "  {:<10} {:>9.3} s wall {:>9.3} s CPU   peak so far {:>8.1} MB, {:>6.1} B/triangle",
            r.stage,
            r.seconds,
            r.cpu - std::mem::replace(&mut cpu_before, r.cpu),
            r.peak as f64 / 1e6,
            r.peak as f64 / triangles.max(1) as f64
        );
    }
    println!("  {:<10} {:>9.3} s", "total", total);
    let lattice: f64 = rows
        .iter()
        .filter(|r| r.stage == "cells" || r.stage == "lattice")
        .map(|r| r.seconds)
        .sum();
    println!("  triangles  {triangles}");
    if lattice > 0.0 {
        println!(
            "  triangles/s (cells + lattice) {:.0}",
            triangles as f64 / lattice
        );
    }
    if let Some(p) = peak_rss_bytes() {
        println!(
            "  peak memory {:.1} MB, {:.1} bytes per triangle",
            p as f64 / 1e6,
            p as f64 / triangles.max(1) as f64
        );
    }
}

fn cantilever() {
    let mut rows = Vec::new();
    let spec = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/cantilever.fgl");
    let t = Instant::now();
    let (design, spans, _src) =
        fglc::driver::spec::load_design_with_spans(&spec).expect("the spec loads");
    rows.push(Row::now("parse", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let d = fglc::optimize::optimize(&design, rayon::current_num_threads(), &mut |_, _| {})
        .expect("optimizes");
    rows.push(Row::now("optimize", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let lat = design.lattice;
    let map = VolumeFractionMap::new(design.grid.voxel, lat.sides, lat.tolerance).expect("map");
    let errs = fglc::lower::check_dfam_against_map(&design, &spans, &|f| {
        map.diameter(f).unwrap_or(f64::NAN)
    });
    assert!(errs.is_empty());
    let gr = grade::grade(
        &design.grid,
        &design.voxels,
        &lat.grading,
        Some(&d.rho),
        map.vf_range(),
        &|f| map.diameter(f).ok(),
    )
    .expect("grades");
    let delta = assemble::joint_offset(&design.grid, &gr, lat.sides).expect("fits");
    rows.push(Row::now("grade", t.elapsed().as_secs_f64()));
    let (mesh, cells_s, lattice_s) =
        lattice(&design.grid, &gr, lat.sides, lat.tolerance, lat.trim, delta);
    rows.push(Row::now("cells", cells_s));
    rows.push(Row::now("lattice", lattice_s));
    let t = Instant::now();
    let v = fglc::verify::verify(&mesh, Some(&design.dfam));
    rows.push(Row::now("verify", t.elapsed().as_secs_f64()));
    let t = Instant::now();
    // Streamed, as the driver writes it (through a buffer to the file), not held.
    let mut stl = std::io::BufWriter::new(std::io::sink());
    fglc::mesh::io::write_stl_binary(&mesh, &mut stl).expect("writes");
    rows.push(Row::now("emit", t.elapsed().as_secs_f64()));
    let vf = mesh.signed_volume() / (gr.central_cells() as f64 * design.grid.voxel.powi(3));
    print(
        &format!(
            "example 1 (cantilever 20x10x1): {} central + {} connecting cells, vf {:.4} (target {:.4}), verify {}",
            gr.central_cells(),
            gr.connecting_cells(),
            vf,
            gr.target_volume_fraction(),
            if v.verify.passed { "passed" } else { "FAILED" }
        ),
        &rows,
        mesh.triangles.len(),
    );
}

fn lattice(
    grid: &Grid,
    gr: &grade::VoxelGrading,
    sides: usize,
    tolerance: f64,
    trim: Trim,
    delta: f64,
) -> (fglc::mesh::Mesh, f64, f64) {
    let t = Instant::now();
    let a = assemble::assemble(
        grid,
        gr,
        &LatticeParams {
            sides,
            tolerance,
            trim,
            joint_offset: delta,
        },
        &|_| {},
    )
    .expect("assembles");
    let total = t.elapsed().as_secs_f64();
    println!(
        "  (lattice stage: trim {:.3} s, joint-crease measure {:.3} s, welding and the rest {:.3} s, wall)",
        a.trim_s,
        a.crease_s,
        total - a.cells_s - a.trim_s - a.crease_s
    );
    (a.mesh, a.cells_s, total - a.cells_s)
}

fn block(n: usize, verify: bool) {
    let mut rows = Vec::new();
    let grid = Grid {
        nx: n,
        ny: n,
        nz: n,
        voxel: 1.0,
    };
    let t = Instant::now();
    let map = VolumeFractionMap::new(1.0, 8, 0.01).expect("map");
    let kinds = vec![VoxelKind::Design; grid.num_voxels()];
    let gr = grade::grade(
        &grid,
        &kinds,
        &Grading::Uniform(0.3),
        None,
        map.vf_range(),
        &|f| map.diameter(f).ok(),
    )
    .expect("grades");
    let delta = assemble::joint_offset(&grid, &gr, 8).expect("fits");
    rows.push(Row::now("grade", t.elapsed().as_secs_f64()));
    let (mesh, cells_s, lattice_s) = lattice(&grid, &gr, 8, 0.01, Trim::Boundary, delta);
    rows.push(Row::now("cells", cells_s));
    rows.push(Row::now("lattice", lattice_s));
    let mut passed = "not run";
    if verify {
        let t = Instant::now();
        let v = fglc::verify::verify(&mesh, None);
        rows.push(Row::now("verify", t.elapsed().as_secs_f64()));
        passed = if v.verify.passed { "passed" } else { "FAILED" };
    }
    let t = Instant::now();
    // Streamed, as the driver writes it (through a buffer to the file), not held.
    let mut stl = std::io::BufWriter::new(std::io::sink());
    fglc::mesh::io::write_stl_binary(&mesh, &mut stl).expect("writes");
    rows.push(Row::now("emit", t.elapsed().as_secs_f64()));
    let vf = mesh.signed_volume() / grid.num_voxels() as f64;
    print(
        &format!(
            "uniform block {n}x{n}x{n} at 30 %: {} central + {} connecting cells, vf {vf:.4}, verify {passed}",
            gr.central_cells(),
            gr.connecting_cells()
        ),
        &rows,
        mesh.triangles.len(),
    );
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is taken from the command line.
    let cases = std::env::var("FGLC_BENCH_CASES").unwrap_or_else(|_| "cantilever,block".into());
    let n: usize = std::env::var("FGLC_BENCH_BLOCK")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let verify = std::env::var("FGLC_BENCH_VERIFY").map_or(true, |v| v != "0");
    println!(
        "fglc build benchmark, {} threads",
        rayon::current_num_threads()
    );
    for c in cases.split(',') {
        match c.trim() {
            "cantilever" => cantilever(),
            "block" => block(n, verify),
            other => eprintln!("unknown case `{other}` (cantilever, block)"),
        }
    }
}
