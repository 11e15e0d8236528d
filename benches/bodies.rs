//! `cargo bench --bench bodies`: the cost of a body-domain lattice (cells cut by the
//! body's surface: band cells through the Booleans, the rest untouched) against the same
//! grid built as a plain box (`trim = boundary`), per cell of each (the body's cells
//! include those dropped, built or decided unbuilt by their bound); and what the band holds
//! (its cells, the cells or pieces cut by planes, the pieces and triangles the Booleans see).
//!
//! Environment: `FGLC_BENCH_BODY_N=N` (default 8): an N×N×(N/2) grid of 1 mm voxels with a
//! round pad (cylinder of radius 0.45 N, the grid's height) as the body; uniform cells at
//! 30 %, P = 8, tolerance 0.01 mm.

mod common;

use common::cpu_seconds;
use fglc::body::cut;
use fglc::body::scene::{self, Part};
use fglc::body::shapes::Shape;
use fglc::cell::map::VolumeFractionMap;
use fglc::ir::{Grading, Grid, Trim, VoxelKind};
use fglc::lattice::assemble::{self, LatticeParams};
use fglc::lattice::grade;
use std::time::Instant;

fn main() {
    let n: usize = std::env::var("FGLC_BENCH_BODY_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8)
        .max(2);
    let nz = (n / 2).max(1);
    let map = VolumeFractionMap::new(1.0, 8, 0.01).expect("map");
    let grid = Grid {
        nx: n,
        ny: n,
        nz,
        voxel: 1.0,
    };
    let h = n as f64;
    let part = Part {
        body: Shape::Cylinder {
            a: [h / 2.0, h / 2.0, 0.0],
            b: [h / 2.0, h / 2.0, nz as f64],
            r: 0.45 * h,
        },
        voids: vec![],
        solids: vec![],
        skin: None,
    };
    let diameter = |x: f64| map.diameter(x).ok();
    // Every cell of the given kinds at volume fraction 0.3, both lattices alike.
    let uniform = |kinds: &[VoxelKind]| {
        grade::grade(
            &grid,
            kinds,
            &Grading::Uniform(0.3),
            None,
            (0.0, 1.0),
            &diameter,
        )
        .expect("grades")
    };

    // Body.
    let (t, c) = (Instant::now(), cpu_seconds());
    let geo = scene::geometry(&part, 0.01).expect("scene");
    let kinds = cut::lattice_voxels(&grid, &geo.scene);
    let gr = uniform(&kinds);
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: 0.01,
        trim: Trim::None,
        trim_box: None,
        joint_offset: assemble::joint_offset(&grid, &gr, 8).expect("fits"),
    };
    let bl = cut::body_lattice(&grid, &gr, &params, &geo.scene).expect("cuts");
    let (body_s, body_cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
    let body_cells = bl.kept_cells + bl.band_cells + bl.dropped_cells;

    // Plain box of the same grid.
    let kinds = vec![VoxelKind::Design; grid.num_voxels()];
    let (t, c) = (Instant::now(), cpu_seconds());
    let gr = uniform(&kinds);
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        trim: Trim::Boundary,
        trim_box: None,
        joint_offset: assemble::joint_offset(&grid, &gr, 8).expect("fits"),
        ..params
    };
    let a = assemble::assemble(&grid, &gr, &params, &|_| {}).expect("assembles");
    let (box_s, box_cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
    let box_cells = a.central_cells + a.connecting_cells;

    println!("grid {n}x{n}x{nz}, round pad r = {:.2} mm", 0.45 * h);
    let dv = geo.design.signed_volume();
    println!(
        "design space {:.4} mm³, lattice {:.4} mm³: volume fraction {:.4} (cells at 0.30)",
        dv,
        bl.mesh.signed_volume(),
        bl.mesh.signed_volume() / dv
    );
    println!(
        "body: {body_cells} cells (keep {} / band {} / drop {}, {} of them dropped unbuilt), {} band cells or pieces cut by planes, band {} pieces, {} triangles, {} temporary caps, attempt {} ({} flaws), {:?}; cells {:.3} s, Booleans {:.3} s; wall {:.3} s, CPU {:.3} s; {} triangles out",
        bl.kept_cells, bl.band_cells, bl.dropped_cells, bl.unbuilt_cells, bl.planar_pieces,
        bl.band_pieces, bl.band_triangles, bl.temporary_caps, bl.band_attempt, bl.band_flaws,
        bl.islands,
        bl.cells_s, bl.boolean_s, body_s, body_cpu, bl.mesh.triangles.len()
    );
    println!(
        "box:  {box_cells} cells built; cells {:.3} s, trim {:.3} s; wall {:.3} s, CPU {:.3} s; {} triangles out",
        a.cells_s, a.trim_s, box_s, box_cpu, a.mesh.triangles.len()
    );
    println!(
        "per cell: body {:.2} ms wall / {:.2} ms CPU, box {:.2} / {:.2}; ratio wall {:.2}, CPU {:.2}",
        1e3 * body_s / body_cells as f64,
        1e3 * body_cpu / body_cells as f64,
        1e3 * box_s / box_cells as f64,
        1e3 * box_cpu / box_cells as f64,
        (body_s / body_cells as f64) / (box_s / box_cells as f64),
        (body_cpu / body_cells as f64) / (box_cpu / box_cells as f64)
    );
}
