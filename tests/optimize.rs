//! The SIMP optimizer: agreement with top3d (Liu & Tovar 2014), passive voxels, thin
//! domains, mechanisms, determinism.

use fglc::ir::{
    CellKind, Design, Dfam, Grading, Grid, Lattice, Load, Material, MeshFormat, Optimize, Output,
    Support, Trim, VoxelKind,
};
use fglc::optimize::{optimize, Densities};
use std::path::PathBuf;

/// top3d's cantilever: fixed face x = 0, −1 N on every node of the edge x = nx, y = 0.
pub fn cantilever(nx: usize, ny: usize, nz: usize) -> Design {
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
        name: format!("top3d_{nx}x{ny}x{nz}"),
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
            max_iterations: 200,
            tolerance: 0.01,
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
            mesh: PathBuf::from("out.stl"),
            mesh_format: MeshFormat::Stl,
            report: PathBuf::from("out.report.json"),
            preview: None,
            density: None,
        },
    }
}

fn run_with(d: &Design, threads: usize) -> Densities {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| optimize(d, &mut |_, _| {}).expect("optimizes"))
}

fn run(d: &Design) -> Densities {
    run_with(d, 2)
}

fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        ((got - want) / want).abs() <= rel,
        "{what}: got {got}, top3d {want} (tolerance {rel})"
    );
}

#[test]
fn top3d_30x10x2_matches() {
    let r = run(&cantilever(30, 10, 2));
    eprintln!(
        "30x10x2: c = {} after {} iterations, vol {}",
        r.compliance, r.iterations, r.volume_fraction
    );
    assert_close(r.compliance, 2786.88, 0.005, "compliance");
    assert_eq!(r.iterations, 71);
    assert!(r.converged);
    assert!((r.volume_fraction - 0.3).abs() < 1e-3);
}

#[test]
fn top3d_60x20x4_matches() {
    let r = run(&cantilever(60, 20, 4));
    eprintln!(
        "60x20x4: c = {} after {} iterations, vol {}",
        r.compliance, r.iterations, r.volume_fraction
    );
    assert_close(r.compliance, 2416.66, 0.005, "compliance");
    assert_eq!(r.iterations, 200);
    assert!(!r.converged);
}
