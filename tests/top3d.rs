//! top3d's cantilever (Liu & Tovar 2014, `top3d(nelx, nely, nelz, ...)`) as an IR
//! `Design`, built directly (no spec text) so that any grid size can be made: the
//! optimizer tests compare against top3d with it, and benches/optimize.rs times it
//! (included there with `#[path]`, so this file uses the library's public API only).

use fglc::ir::{
    Case, CellKind, Design, Dfam, Grading, Grid, Lattice, Load, Material, MeshFormat, Optimize,
    Output, Support, Trim, VoxelKind,
};
use std::path::PathBuf;

/// top3d's cantilever on `nx × ny × nz` unit voxels: fixed face x = 0, −1 N on every node
/// of the edge x = nx, y = 0; top3d's volume fraction 0.3, penalty 3, filter radius 1.5,
/// E = 1, ν = 0.3; up to 200 iterations, stopping at a change of 0.01 (top3d's rule).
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
        // top3d loads every tip node fully: equal shares (a `box` selection in the
        // specs), not the tributary lengths of an `edge`.
        loads: vec![Load::equal("tip", tip, [0.0, -((nz + 1) as f64), 0.0])],
        cases: vec![Case {
            name: "default".into(),
            weight: 1.0,
        }],
        optimize: Some(Optimize {
            target_density: 0.3,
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
            cell_size: 1,
            skin: None,
        },
        dfam: Dfam::default(),
        analyze: None,
        output: Output {
            mesh: PathBuf::from("out.stl"),
            mesh_format: MeshFormat::Stl,
            report: PathBuf::from("out.report.json"),
            preview: None,
            density: None,
            skeleton: None,
        },
        origin: [0.0; 3],
        part: None,
    }
}
