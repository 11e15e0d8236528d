//! The IR: the validated, unit-free description of one design.
//!
//! This is the contract between the front end (`syntax` + `lower`) and every later stage.
//! Everything is resolved: lengths in mm, forces in N, stresses in MPa, angles in rad,
//! fractions in [0, 1]; selections are lists of grid node indices; regions are voxel kinds.
//! No spans, no names that still need looking up. `fglc ir` prints it (see `display.rs`).
//!
//! Indexing (used by every stage): voxel (element) `(i, j, k)` with `0 ≤ i < nx` etc. has
//! index `i + nx·(j + ny·k)`; grid node `(i, j, k)` with `0 ≤ i ≤ nx` has index
//! `i + (nx+1)·(j + (ny+1)·k)`. Voxel `(i, j, k)` spans `[i·h, (i+1)·h] × …` with `h` the
//! voxel edge; the domain box is `[0, nx·h] × [0, ny·h] × [0, nz·h]`.

mod display;

use std::path::PathBuf;

/// A resolved design.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    pub name: String,
    pub grid: Grid,
    /// One entry per voxel, in voxel index order.
    pub voxels: Vec<VoxelKind>,
    pub material: Material,
    pub supports: Vec<Support>,
    pub loads: Vec<Load>,
    pub optimize: Option<Optimize>,
    pub lattice: Lattice,
    pub dfam: Dfam,
    pub analyze: Option<Analyze>,
    pub output: Output,
}

/// The voxel grid of the domain box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    /// Voxel edge length, mm.
    pub voxel: f64,
}

impl Grid {
    pub fn num_voxels(&self) -> usize {
        self.nx * self.ny * self.nz
    }
    pub fn num_nodes(&self) -> usize {
        (self.nx + 1) * (self.ny + 1) * (self.nz + 1)
    }
    pub fn voxel_index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.nx * (j + self.ny * k)
    }
    pub fn node_index(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.nx + 1) * (j + (self.ny + 1) * k)
    }
    /// `(i, j, k)` of a node index.
    pub fn node_ijk(&self, n: usize) -> (usize, usize, usize) {
        let sx = self.nx + 1;
        let sy = self.ny + 1;
        (n % sx, (n / sx) % sy, n / (sx * sy))
    }
    /// `(i, j, k)` of a voxel index.
    pub fn voxel_ijk(&self, v: usize) -> (usize, usize, usize) {
        (
            v % self.nx,
            (v / self.nx) % self.ny,
            v / (self.nx * self.ny),
        )
    }
    /// Position of a node, mm.
    pub fn node_position(&self, n: usize) -> [f64; 3] {
        let (i, j, k) = self.node_ijk(n);
        [
            i as f64 * self.voxel,
            j as f64 * self.voxel,
            k as f64 * self.voxel,
        ]
    }
    /// Centre of a voxel, mm.
    pub fn voxel_centre(&self, v: usize) -> [f64; 3] {
        let (i, j, k) = self.voxel_ijk(v);
        [
            (i as f64 + 0.5) * self.voxel,
            (j as f64 + 0.5) * self.voxel,
            (k as f64 + 0.5) * self.voxel,
        ]
    }
    /// Size of the domain box, mm.
    pub fn size(&self) -> [f64; 3] {
        [
            self.nx as f64 * self.voxel,
            self.ny as f64 * self.voxel,
            self.nz as f64 * self.voxel,
        ]
    }
}

/// What a voxel is for the optimizer and the lattice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VoxelKind {
    /// Free for the optimizer; gets a graded cell.
    Design,
    /// Removed: no material, no cell.
    Void,
    /// Passive solid: ρ = 1 in the optimizer; cell at the grading maximum.
    Solid,
}

/// Isotropic linear elastic material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// MPa.
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

/// Grid nodes with some displacement components held at zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Support {
    pub name: String,
    /// Node indices, ascending, no duplicates, none touching only void voxels.
    pub nodes: Vec<usize>,
    /// Which components (x, y, z) are fixed.
    pub fix: [bool; 3],
}

/// A total force shared equally by the nodes of a selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    pub name: String,
    /// Node indices, ascending, no duplicates, non-empty.
    pub nodes: Vec<usize>,
    /// Total force on the selection, N.
    pub force: [f64; 3],
}

impl Load {
    /// The force on each node of the selection, N.
    pub fn force_per_node(&self) -> [f64; 3] {
        let n = self.nodes.len().max(1) as f64;
        [self.force[0] / n, self.force[1] / n, self.force[2] / n]
    }
}

/// SIMP compliance minimisation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Optimize {
    pub volume_fraction: f64,
    pub penalty: f64,
    /// Density filter radius, mm.
    pub filter_radius: f64,
    pub max_iterations: usize,
    pub tolerance: f64,
    pub move_limit: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellKind {
    Bcc,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grading {
    /// Cell volume fraction `min + (max - min)·ρ`.
    Density { min: f64, max: f64 },
    /// Every design voxel at this volume fraction.
    Uniform(f64),
}

impl Grading {
    /// The (smallest, largest) volume fraction this grading can ask for.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            Grading::Density { min, max } => (min, max),
            Grading::Uniform(f) => (f, f),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trim {
    Boundary,
    None,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub cell: CellKind,
    pub grading: Grading,
    /// Sides P of the strut control polygons (≥ 3).
    pub sides: usize,
    /// Largest allowed distance between triangles and the exact surface, mm.
    pub tolerance: f64,
    pub trim: Trim,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
    Z,
}

/// One of the six axis directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Direction {
    pub axis: Axis,
    pub positive: bool,
}

impl Direction {
    pub const PLUS_Z: Direction = Direction {
        axis: Axis::Z,
        positive: true,
    };
    pub fn unit(&self) -> [f64; 3] {
        let s = if self.positive { 1.0 } else { -1.0 };
        match self.axis {
            Axis::X => [s, 0.0, 0.0],
            Axis::Y => [0.0, s, 0.0],
            Axis::Z => [0.0, 0.0, s],
        }
    }
}

/// Design-for-AM limits; each is optional.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dfam {
    /// mm.
    pub min_strut_diameter: Option<f64>,
    /// mm.
    pub max_strut_diameter: Option<f64>,
    /// rad.
    pub self_supporting_angle: Option<f64>,
    pub build_direction: Direction,
    /// mm.
    pub min_pore: Option<f64>,
    /// mm.
    pub build_volume: Option<[f64; 3]>,
    /// An enclosed cavity fails the part (LANGUAGE.md `dfam.drainable`, default false).
    pub drainable: bool,
}

impl Default for Dfam {
    fn default() -> Self {
        Dfam {
            min_strut_diameter: None,
            max_strut_diameter: None,
            self_supporting_angle: None,
            build_direction: Direction::PLUS_Z,
            min_pore: None,
            build_volume: None,
            drainable: false,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compare {
    Uniform,
    OptimizedUniform,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Analyze {
    pub compare: Vec<Compare>,
    /// Element size of the voxel model of the lattice, mm.
    pub resolution: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Stl,
    Obj,
    Ply,
    ThreeMf,
}

impl MeshFormat {
    /// Every format, in the order docs and messages list them.
    pub const ALL: [MeshFormat; 4] = [
        MeshFormat::Stl,
        MeshFormat::Obj,
        MeshFormat::Ply,
        MeshFormat::ThreeMf,
    ];

    /// The file extension that names the format (lower case, no dot): the one table from
    /// extension to format, used by the spec's `output.mesh`, `fglc cell -o` and the mesh
    /// readers.
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Stl => "stl",
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
            MeshFormat::ThreeMf => "3mf",
        }
    }

    /// The format an extension names, case-insensitive.
    pub fn from_extension(ext: &str) -> Option<MeshFormat> {
        MeshFormat::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(ext))
    }

    /// The format of a file name by its extension.
    pub fn of_path(path: &std::path::Path) -> Option<MeshFormat> {
        MeshFormat::from_extension(path.extension()?.to_str()?)
    }
}

/// Output files, as written in the spec (relative paths are resolved by the driver against
/// the spec's folder or `-o DIR`). Defaults are filled in by lowering.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub mesh: PathBuf,
    pub mesh_format: MeshFormat,
    pub report: PathBuf,
    pub preview: Option<PathBuf>,
    pub density: Option<PathBuf>,
}
