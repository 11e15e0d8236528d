//! The IR: the validated, unit-free description of one design.
//!
//! This is the contract between the front end (`syntax` + `lower`) and every later stage.
//! Everything is resolved: lengths in mm, forces in N, stresses in MPa, angles in rad,
//! fractions in [0, 1]; selections are lists of grid node indices; regions are voxel kinds
//! (by voxel centre) and, for a part with its own geometry, also exact shapes (`Part`,
//! meshes included as plain data: lowering reads no file). No spans, no names that still
//! need looking up. `fglc ir` prints it (see `display.rs`).
//!
//! Indexing (used by every stage): voxel (element) `(i, j, k)` with `0 ≤ i < nx` etc. has
//! index `i + nx·(j + ny·k)`; grid node `(i, j, k)` with `0 ≤ i ≤ nx` has index
//! `i + (nx+1)·(j + (ny+1)·k)`. Voxel `(i, j, k)` spans `[i·h, (i+1)·h] × …` with `h` the
//! voxel edge; the domain box is `[0, nx·h] × [0, ny·h] × [0, nz·h]`. That is the grid's
//! frame: the spec's own (the body file's) is it moved by `Design::origin`.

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
    /// The load cases, sorted by name; every load names one by index, every case has a
    /// load. A design without loads has none.
    pub cases: Vec<Case>,
    pub optimize: Option<Optimize>,
    pub lattice: Lattice,
    pub dfam: Dfam,
    pub analyze: Option<Analyze>,
    pub output: Output,
    /// The grid's minimum corner in the spec's frame (the body file's), mm. Every position
    /// in this IR (regions, selections, the grid) is in the grid's frame, whose origin is
    /// this point; the finished part is moved back by it (`[0, 0, 0]` for a box domain
    /// without `origin`).
    pub origin: [f64; 3],
    /// The part's own geometry, when the spec has a `body`, a `cylinder` or `mesh` region
    /// or a `skin`: what the lattice is cut by and joined to (`body::scene`). `None`: a box
    /// domain whose regions are boxes and polygons, built by the box trim and void cuts.
    pub part: Option<Part>,
}

/// The exact geometry of a part, in the grid's frame (mm): the body (or the grid box) less
/// the voids is the design space; the solids are solid material. `voxels` holds the same
/// regions as voxel kinds, decided by voxel centres.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// `domain.body`; `None`: the grid box is the body.
    pub body: Option<BodyFile>,
    pub voids: Vec<RegionShape>,
    pub solids: Vec<RegionShape>,
}

/// A closed mesh read from a file (`domain.body`, a `mesh` region), already checked to be a
/// valid body (`body::check`), in the grid's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyFile {
    /// The path as the spec writes it.
    pub file: String,
    pub mesh: crate::mesh::Mesh,
}

/// The exact shape of a `void` or `solid` region, in the grid's frame.
#[derive(Clone, Debug, PartialEq)]
pub enum RegionShape {
    Box {
        lo: [f64; 3],
        hi: [f64; 3],
    },
    /// Axis from `a` to `b`, radius `r`, flat ends.
    Cylinder {
        a: [f64; 3],
        b: [f64; 3],
        r: f64,
    },
    Mesh(BodyFile),
}

/// Voxel and node numbering of a box of `n[0] × n[1] × n[2]` voxels, in the convention of
/// the module doc (x fastest, then y, then z; nodes `n + 1` per axis). The one index type
/// of every grid in fglc: the design grid ([`Grid::dims`]), the analysis model's fine
/// grid, the voxelizer's grid and each level of the solver's multigrid hierarchy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Dims {
    /// Voxels per axis.
    pub n: [usize; 3],
}

impl Dims {
    pub const fn new(n: [usize; 3]) -> Dims {
        Dims { n }
    }
    /// Nodes per axis.
    #[inline]
    pub fn nodes(&self) -> [usize; 3] {
        self.n.map(|c| c + 1)
    }
    pub fn num_voxels(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
    pub fn num_nodes(&self) -> usize {
        let s = self.nodes();
        s[0] * s[1] * s[2]
    }
    /// Index of voxel `(i, j, k)`.
    #[inline]
    pub fn voxel(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    /// Index of node `(i, j, k)`.
    #[inline]
    pub fn node(&self, i: usize, j: usize, k: usize) -> usize {
        let [sx, sy, _] = self.nodes();
        i + sx * (j + sy * k)
    }
    /// `[i, j, k]` of a voxel index.
    #[inline]
    pub fn voxel_ijk(&self, v: usize) -> [usize; 3] {
        let [nx, ny, _] = self.n;
        [v % nx, (v / nx) % ny, v / (nx * ny)]
    }
    /// `[i, j, k]` of a node index.
    #[inline]
    pub fn node_ijk(&self, n: usize) -> [usize; 3] {
        let [sx, sy, _] = self.nodes();
        [n % sx, (n / sx) % sy, n / (sx * sy)]
    }
    /// The nodes of voxel `(i, j, k)` in local order: bit 0 of the local index is +x, bit
    /// 1 is +y, bit 2 is +z (the hex8 element's node order).
    #[inline]
    pub fn voxel_nodes(&self, i: usize, j: usize, k: usize) -> [usize; 8] {
        let base = self.node(i, j, k);
        let [sx, sy, _] = self.nodes();
        let p = sx * sy;
        [0, 1, sx, sx + 1, p, p + 1, p + sx, p + sx + 1].map(|o| base + o)
    }
    /// The voxels around node `(i, j, k)`: entry `b` is the voxel whose local node `b` (the
    /// order of [`Dims::voxel_nodes`]) it is, `None` outside the grid.
    #[inline]
    pub fn voxels_around(&self, i: usize, j: usize, k: usize) -> [Option<usize>; 8] {
        std::array::from_fn(|b| {
            let (di, dj, dk) = (b & 1, (b >> 1) & 1, b >> 2);
            let inside = i >= di && j >= dj && k >= dk;
            let (vi, vj, vk) = (i.wrapping_sub(di), j.wrapping_sub(dj), k.wrapping_sub(dk));
            (inside && vi < self.n[0] && vj < self.n[1] && vk < self.n[2])
                .then(|| self.voxel(vi, vj, vk))
        })
    }
}

/// The voxel grid of the domain box: its numbering ([`Dims`]) and the voxel edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    /// Voxel edge length, mm.
    pub voxel: f64,
}

impl Grid {
    /// A grid of `n` voxels of edge `voxel`.
    pub fn new(dims: Dims, voxel: f64) -> Grid {
        let [nx, ny, nz] = dims.n;
        Grid { nx, ny, nz, voxel }
    }
    /// The grid's numbering.
    #[inline]
    pub fn dims(&self) -> Dims {
        Dims::new([self.nx, self.ny, self.nz])
    }
    pub fn num_voxels(&self) -> usize {
        self.dims().num_voxels()
    }
    pub fn num_nodes(&self) -> usize {
        self.dims().num_nodes()
    }
    pub fn voxel_index(&self, i: usize, j: usize, k: usize) -> usize {
        self.dims().voxel(i, j, k)
    }
    pub fn node_index(&self, i: usize, j: usize, k: usize) -> usize {
        self.dims().node(i, j, k)
    }
    /// `(i, j, k)` of a node index.
    pub fn node_ijk(&self, n: usize) -> (usize, usize, usize) {
        let [i, j, k] = self.dims().node_ijk(n);
        (i, j, k)
    }
    /// `(i, j, k)` of a voxel index.
    pub fn voxel_ijk(&self, v: usize) -> (usize, usize, usize) {
        let [i, j, k] = self.dims().voxel_ijk(v);
        (i, j, k)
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

/// A total force shared by the nodes of a selection in proportion to their weights.
///
/// The weights are LANGUAGE.md's shares: on a `face`, the number of quarter voxel faces a
/// node gets (each face of a non-void voxel lying on that face of the grid box gives a
/// quarter of its area to each of its four corners: 1 at a corner of a flat face, 4
/// inside); on an `edge`, the number of half voxel edges (each segment of the edge along a
/// non-void voxel gives half its length to each end: 1 at an end, 2 inside); on a `point`
/// or `box`, 1 each (equal shares). Whole numbers, so the shares are exact and a load of
/// equal weights gives each node exactly `force / n`.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    pub name: String,
    /// Node indices, ascending, no duplicates, non-empty.
    pub nodes: Vec<usize>,
    /// One weight per node (same order), each a whole number ≥ 1.
    pub weights: Vec<f64>,
    /// Total force on the selection, N.
    pub force: [f64; 3],
    /// Index of the load case this load belongs to, in [`Design::cases`].
    pub case: usize,
}

impl Load {
    /// A load whose nodes share the force equally.
    pub fn equal(name: &str, nodes: Vec<usize>, force: [f64; 3]) -> Load {
        Load {
            name: name.to_string(),
            weights: vec![1.0; nodes.len()],
            nodes,
            force,
            case: 0,
        }
    }

    /// The sum of the weights (exact: whole numbers).
    pub fn total_weight(&self) -> f64 {
        self.weights.iter().sum()
    }

    /// Whether every node gets the same share.
    pub fn equal_shares(&self) -> bool {
        self.weights.windows(2).all(|w| w[0] == w[1])
    }

    /// The force on each node of the selection (N), in node order: `force · w / Σw`.
    pub fn node_forces(&self) -> impl Iterator<Item = (usize, [f64; 3])> + '_ {
        let total = self.total_weight().max(1.0);
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(move |(&n, &w)| (n, self.force.map(|f| f * w / total)))
    }
}

/// A load case: the loads that act together in one elastic problem, and its weight in
/// the optimizer's objective (the weighted sum of the cases' compliances).
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub name: String,
    /// > 0; 1 unless a `case` block says otherwise.
    pub weight: f64,
}

impl Case {
    /// The name of the case of the loads that name none.
    pub const DEFAULT: &'static str = "default";

    /// Whether `cases` is just the implicit case of a spec without load cases: `default`
    /// alone, at weight 1.
    pub fn only_the_default(cases: &[Case]) -> bool {
        matches!(cases, [c] if c.name == Case::DEFAULT && c.weight == 1.0)
    }
}

/// SIMP compliance minimisation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Optimize {
    /// The mean density the optimizer aims at over the design voxels (the spec's
    /// `optimize.volume_fraction`), in (0, 1]. Not a cell's volume fraction (that is the
    /// grading's), nor the part's achieved one (that is the report's).
    pub target_density: f64,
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
    Bccz,
    Fcc,
    Fccz,
    Octet,
}

impl CellKind {
    /// Every cell, in LANGUAGE.md's order.
    pub const ALL: [CellKind; 5] = [
        CellKind::Bcc,
        CellKind::Bccz,
        CellKind::Fcc,
        CellKind::Fccz,
        CellKind::Octet,
    ];

    /// The spec's name of the cell (`lattice.cell`).
    pub fn name(self) -> &'static str {
        match self {
            CellKind::Bcc => "bcc",
            CellKind::Bccz => "bccz",
            CellKind::Fcc => "fcc",
            CellKind::Fccz => "fccz",
            CellKind::Octet => "octet",
        }
    }
}

/// How each design cell's volume fraction (its material volume over its own volume) is
/// chosen. Fractions lie in (0, 1], `min ≤ max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grading {
    /// Cell volume fraction `min + (max - min)·ρ`, ρ the cell's filtered density.
    Density { min: f64, max: f64 },
    /// Every design cell at this volume fraction.
    Uniform(f64),
}

impl Grading {
    /// The (smallest, largest) cell volume fraction this grading can ask for.
    pub fn cell_fraction_range(&self) -> (f64, f64) {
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

/// Fewest sides of a strut control polygon: a triangle. The cell's node connector gives
/// each of the 3 cube faces at a corner at least one ring vertex for any P ≥ 3.
pub const MIN_SIDES: usize = 3;

/// Most sides of a strut control polygon. More buys nothing (the spline of a 64-gon is
/// round to 1e-4 D) and only multiplies the control net and the triangles.
pub const MAX_SIDES: usize = 64;

/// The default chord tolerance of a standalone cell (`fglc cell`, LANGUAGE.md: T = L/100)
/// of edge `cell` (mm): one hundredth of the edge, for looking at one cell closely.
pub fn default_tolerance(cell: f64) -> f64 {
    cell / 100.0
}

/// Largest printing default of `lattice.tolerance`, mm: an eighth of a typical 0.4 mm
/// nozzle line and about one pixel of a typical resin printer — finer facets print the same.
pub const PRINT_TOLERANCE_MM: f64 = 0.05;

/// The printing default as a share of the lattice cell's edge, for parts so small that
/// 0.05 mm would be a visible fraction of a strut.
pub const PRINT_TOLERANCE_REL: f64 = 0.05;

/// The finest printing default as a share of the cell's edge: a part of 5 mm cells and up
/// gets 1 % of the cell, so its triangles per cell stay what they are at 1 mm.
pub const PRINT_TOLERANCE_FLOOR_REL: f64 = 0.01;

/// The default `lattice.tolerance` (LANGUAGE.md: chosen for printing) for lattice cells of
/// edge `cell` (mm; the voxel, or `cell_size` voxels): min(`PRINT_TOLERANCE_MM`,
/// `PRINT_TOLERANCE_REL` · cell), but never below `PRINT_TOLERANCE_FLOOR_REL` · cell. The
/// vertex placement (`cell::place`) keeps the volume exact at any tolerance, so the default
/// is set by what a printer resolves, not by volume. The one place this default is decided
/// (docs/tessellation.md).
pub fn printing_tolerance(cell: f64) -> f64 {
    PRINT_TOLERANCE_MM
        .min(PRINT_TOLERANCE_REL * cell)
        .max(PRINT_TOLERANCE_FLOOR_REL * cell)
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub cell: CellKind,
    pub grading: Grading,
    /// Sides P of the strut control polygons, in `MIN_SIDES..=MAX_SIDES`.
    pub sides: usize,
    /// Largest allowed distance between triangles and the exact surface, mm.
    pub tolerance: f64,
    pub trim: Trim,
    /// Voxels per edge of one unit cell (`lattice.cell_size`), ≥ 1: the lattice is built
    /// on cells of `cell_size³` voxels (see `lattice::cells`), the optimizer on voxels.
    pub cell_size: usize,
    /// `lattice.skin`: the thickness of the solid wall inside every trimmed surface, mm.
    pub skin: Option<f64>,
}

impl Lattice {
    /// The edge of one unit cell, mm, on a grid of voxel edge `voxel`.
    pub fn cell_edge(&self, voxel: f64) -> f64 {
        self.cell_size as f64 * voxel
    }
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
    /// `output.skeleton`: the lattice as a 3MF Beam Lattice Extension package.
    pub skeleton: Option<PathBuf>,
}
