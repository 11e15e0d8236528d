//! Assembly of the lattice (paper §3.4, Figs. 8–9): a central cell in every voxel that has
//! a cell, a connecting cell at every grid node such a voxel touches, each central strut
//! joined to the connecting strut that runs toward it, stubs where a connecting strut
//! points at a voxel without a cell, and the whole welded into ONE indexed mesh, then
//! trimmed at the domain box when `trim = boundary`.
//!
//! Joints. The central strut of voxel `v` toward its corner node `n` stops at the joint
//! point `J = n + δ·d`, with `d` the unit diagonal from `n` toward `v`'s centre; the
//! connecting cell at `n` runs its strut along `d` to the same `J`. `J` is computed once
//! per joint and handed to both cells, with the central cell's diameter `D_v` as the end
//! polygon of both and the same row spacing: the cell stage then puts mirrored end-row
//! pairs on the two sides (G1 across the joint plane) and computes the end ring of each
//! from the joint data only, in canonical order. Welding is therefore an index map — ring
//! sample `k` of the connecting cell IS ring sample `k` of the central cell — and the two
//! surfaces traverse the shared ring edges in opposite directions, as one closed surface
//! does. No Boolean, no search, no tolerance.
//!
//! δ, the joint offset, is not a fixed small number: the node of the connecting cell and
//! the node of the central cell both sit on the same half-diagonal, each needs
//! `NodeGeom::min_cap_length` plus the end-row spacing, and the diameters can be as large
//! as the grading's largest fraction maps to. `joint_offset` chooses δ from that largest
//! diameter and refuses (with a diagnostic) a grading whose fattest cells could not keep
//! both nodes clear of the joint.
//!
//! Determinism: cells are built in parallel (rayon) but appended in a fixed order — all
//! central cells in voxel order, then all connecting cells in node order — so the mesh
//! does not depend on the thread count.

use super::grade::VoxelGrading;
use super::skeleton::Skeleton;
use super::trim::{trim_to_box, Aabb, TrimStats, SNAP_REL};
use super::voidcut::{self, VoidCutStats};
use crate::cell::{self, CellSpec, CellType, NodeGeom, StrutEnd};
use crate::diag::Diagnostic;
use crate::ir::{Grid, Trim};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Cells built per parallel batch: bounds the memory held by not-yet-appended cells while
/// keeping both cores busy.
const BATCH: usize = 512;

/// Settings of one assembly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeParams {
    /// The cell type: BCC is this module's central and connecting cells, every other type
    /// `sites`' node per lattice site.
    pub cell: CellType,
    pub sides: usize,
    pub tolerance: f64,
    pub trim: Trim,
    /// δ: distance from a connecting node to its joints, mm (from `joint_offset`).
    pub joint_offset: f64,
    /// The far corner of the box `trim = boundary` cuts to (the near one is the origin);
    /// `None`: the grid's box. Cells of several voxels reach past the domain box where it
    /// is not whole cells (`lattice::cells`).
    pub trim_box: Option<[f64; 3]>,
}

/// The row spacing at a joint of diameter `d` (the cell's default, which its map assumes).
pub fn joint_spacing(d: f64) -> f64 {
    cell::map::default_joint_spacing(d)
}

/// The shortest skeleton distance from a cell of diameter `d` to a joint of diameter
/// `d_joint`: its node, its node-side rows, and the joint's row pair.
fn min_joint_length(sides: usize, d: f64, d_joint: f64) -> f64 {
    cell::min_joint_length(sides, d, joint_spacing(d_joint))
}

/// Relative length a capped stub adds over its node's shortest capped strut
/// (`stub_length`): a guard so that the cell's own check `length ≥ min_cap_length` cannot
/// refuse the stub by rounding; 1e-6 is ten orders above that rounding and changes a
/// stub's volume by nothing measurable.
pub const STUB_MARGIN: f64 = 1e-6;

/// δ for a graded grid: every connecting node must reach its joints (δ ≥ its node plus the
/// joint rows, for the fattest joint it has) and every central node must too (δ ≤ the
/// half-diagonal minus the same for the central cell). The cell sizes its node so that a
/// node and a joint fit in half a half-diagonal, so δ = half of it is the natural choice
/// — the uniform lattice the volume-fraction map measures — and it is kept whenever it
/// lies in the feasible interval; otherwise the middle of that interval, or an error when
/// the fattest cells cannot keep both nodes clear of a joint.
pub fn joint_offset(grid: &Grid, grading: &VoxelGrading, sides: usize) -> Result<f64, Diagnostic> {
    let h = grid.voxel;
    let half = cell::corner_distance(h);
    let layout_table = StrutTable::new();
    let (mut lo, mut hi) = (0.0f64, half);
    let mut worst_central: Option<f64> = None;
    for v in 0..grid.num_voxels() {
        if let Some(d) = grading.diameter[v] {
            let need = min_joint_length(sides, d, d);
            if half - need < hi {
                hi = half - need;
                worst_central = Some(d);
            }
        }
    }
    for n in 0..grid.num_nodes() {
        let Some(dn) = grading.node_diameter[n] else {
            continue;
        };
        for dj in joint_diameters(grid, grading, &layout_table, n) {
            // A stub only needs its node and cap rows; a joint its node and row pair.
            let need = match dj {
                Some(dj) => min_joint_length(sides, dn, dj),
                None => stub_length(sides, dn),
            };
            lo = lo.max(need);
        }
    }
    if lo <= half / 2.0 && half / 2.0 <= hi {
        return Ok(half / 2.0);
    }
    if lo < hi {
        return Ok(0.5 * (lo + hi));
    }
    let d = worst_central.unwrap_or(0.0);
    Err(Diagnostic::error(
        "fgl::lattice::nodes_do_not_fit",
        format!(
            "the joints need at least {lo:.4} mm from the connecting nodes and at most {hi:.4} mm (struts of {d:.4} mm at the central nodes): no joint position fits both on a half-diagonal of {half:.4} mm"
        ),
    )
    .with_help(format!(
        "the largest strut diameter this voxel size allows is {:.4} mm: lower the grading's largest volume fraction, or use larger voxels",
        max_diameter(h, sides)
    )))
}

/// δ for the lattice of `params.cell`: BCC's [`joint_offset`]; the other types place a
/// joint per strut (`sites`), so this checks that every strut holds its two nodes and
/// returns 0 (δ is not used).
pub fn joint_offset_of(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
) -> Result<f64, Diagnostic> {
    match params.cell {
        CellType::Bcc => joint_offset(grid, grading, params.sides),
        _ => super::sites::check_fit(grid, grading, params).map(|_| 0.0),
    }
}

/// Length of a capped stub (skeleton distance from its node): the node's shortest capped
/// strut, with `STUB_MARGIN`.
pub fn stub_length(sides: usize, d: f64) -> f64 {
    NodeGeom::new(sides, d).min_cap_length() * (1.0 + STUB_MARGIN)
}

/// The diameters of the central cells that node `n`'s 8 struts point at (`None`: no cell).
fn joint_diameters(
    grid: &Grid,
    grading: &VoxelGrading,
    table: &StrutTable,
    n: usize,
) -> [Option<f64>; 8] {
    std::array::from_fn(|s| grading.diameter[voxel_beyond(grid, table, n, s)?])
}

/// The voxel that node `n`'s strut `s` points at, if it is inside the grid.
fn voxel_beyond(grid: &Grid, table: &StrutTable, n: usize, s: usize) -> Option<usize> {
    let (i, j, k) = grid.node_ijk(n);
    let c = [i, j, k];
    let lim = [grid.nx, grid.ny, grid.nz];
    let mut v = [0usize; 3];
    for a in 0..3 {
        v[a] = if table.sign[s][a] > 0 {
            c[a]
        } else {
            c[a].checked_sub(1)?
        };
        if v[a] >= lim[a] {
            return None;
        }
    }
    Some(grid.voxel_index(v[0], v[1], v[2]))
}

/// The largest strut diameter a lattice of this voxel and P can hold (the cell map's range).
pub fn max_diameter(voxel: f64, sides: usize) -> f64 {
    cell::map::diameter_range(voxel, sides).1
}

/// What an assembly produced.
#[derive(Clone, Debug)]
pub struct Assembly {
    pub mesh: Mesh,
    pub central_cells: usize,
    pub connecting_cells: usize,
    pub joints: usize,
    pub stubs: usize,
    /// Largest dihedral angle across a joint ring edge, degrees (measured before trimming).
    pub max_joint_crease_deg: f64,
    /// The shared joint rings as global vertex ids (central side's ring order). Valid for
    /// an untrimmed assembly; empty after trimming, which renumbers vertices.
    pub joint_rings: Vec<Vec<u32>>,
    pub trim: Option<TrimStats>,
    /// What cutting the connecting cells flush with void faces did (`trim = boundary`).
    pub void_cut: VoidCutStats,
    /// Wall time spent building cells (the rest of `assemble` is welding and trimming), s.
    pub cells_s: f64,
    /// Wall time of the box trim, s (0 without it).
    pub trim_s: f64,
    /// Wall time of the joint-crease measure (`max_joint_crease_deg`), s.
    pub crease_s: f64,
}

/// What happened to one connecting cell beside a void.
enum CutOutcome {
    /// No void octant, or `trim = none`.
    Whole,
    /// Cut flush (`added` void octants kept for manifoldness, `caps` cap triangles).
    Cut { added: usize, caps: usize },
    /// The cut was not made (see `voidcut`'s fallback, or every void octant had to stay).
    Fallback { added: usize },
}

/// The index of the strut with the opposite direction, and each strut's octant signs.
struct StrutTable {
    opposite: [usize; 8],
    sign: [[i64; 3]; 8],
    dir: [[f64; 3]; 8],
}

impl StrutTable {
    fn new() -> Self {
        let dir: [[f64; 3]; 8] = std::array::from_fn(cell::strut_direction);
        let sign = dir.map(|d| d.map(|x| if x > 0.0 { 1 } else { -1 }));
        let opposite = std::array::from_fn(|s| {
            (0..8)
                .find(|&t| (0..3).all(|k| sign[t][k] == -sign[s][k]))
                .unwrap_or(s)
        });
        StrutTable {
            opposite,
            sign,
            dir,
        }
    }
}

fn cell_failure(what: String, e: cell::CellError) -> Diagnostic {
    let d = e.to_diagnostic();
    let help = d.help.clone().unwrap_or_default();
    Diagnostic::error(d.code, format!("{what}: {}", d.message)).with_help(help)
}

/// Where every cell goes and how each of its struts ends: the pure layout of the lattice,
/// shared by `assemble` and by tests that rebuild the two cells of one joint.
pub struct Layout<'a> {
    grid: &'a Grid,
    grading: &'a VoxelGrading,
    params: LatticeParams,
    table: StrutTable,
}

impl<'a> Layout<'a> {
    pub fn new(grid: &'a Grid, grading: &'a VoxelGrading, params: &LatticeParams) -> Self {
        Layout {
            grid,
            grading,
            params: *params,
            table: StrutTable::new(),
        }
    }

    /// The voxels with a central cell, in voxel order.
    pub fn centrals(&self) -> Vec<usize> {
        (0..self.grid.num_voxels())
            .filter(|&v| self.grading.diameter[v].is_some())
            .collect()
    }

    /// The grid nodes with a connecting cell, in node order.
    pub fn nodes(&self) -> Vec<usize> {
        (0..self.grid.num_nodes())
            .filter(|&n| self.grading.node_diameter[n].is_some())
            .collect()
    }

    /// The strut of the other cell of a joint (the opposite direction).
    pub fn opposite(&self, s: usize) -> usize {
        self.table.opposite[s]
    }

    /// Corner node of voxel `v` along its strut `s`.
    pub fn corner_of(&self, v: usize, s: usize) -> usize {
        let (i, j, k) = self.grid.voxel_ijk(v);
        let c = [i, j, k];
        let idx: [usize; 3] = std::array::from_fn(|a| c[a] + (self.table.sign[s][a] > 0) as usize);
        self.grid.node_index(idx[0], idx[1], idx[2])
    }

    /// The voxel that node `n`'s strut `s` points at, if it is inside the grid.
    pub fn voxel_beyond(&self, n: usize, s: usize) -> Option<usize> {
        voxel_beyond(self.grid, &self.table, n, s)
    }

    pub fn grid(&self) -> &Grid {
        self.grid
    }

    pub fn grading(&self) -> &VoxelGrading {
        self.grading
    }

    pub fn params(&self) -> &LatticeParams {
        &self.params
    }

    /// Unit direction of strut `s` from its cell's centre.
    pub fn strut_direction(&self, s: usize) -> [f64; 3] {
        self.table.dir[s]
    }

    /// The joint between voxel `v`'s strut `s` and the node at its corner: computed from
    /// the node side only, so both cells receive the same bits.
    pub fn joint_point(&self, v: usize, s: usize) -> [f64; 3] {
        let n = self.corner_of(v, s);
        let p = self.grid.node_position(n);
        let d = self.table.dir[self.table.opposite[s]];
        let delta = self.params.joint_offset;
        [
            p[0] + delta * d[0],
            p[1] + delta * d[1],
            p[2] + delta * d[2],
        ]
    }

    /// The octants around node `n` to keep (bit `o` as in `voidcut::octant_of_signs`):
    /// those whose voxel has a cell or lies outside the grid (the box trim handles those).
    pub fn kept_octants(&self, n: usize) -> u8 {
        let mut kept = 0u8;
        for s in 0..8 {
            let o = voidcut::octant_of_signs(self.table.sign[s].map(|x| x > 0));
            let keep = match self.voxel_beyond(n, s) {
                None => true,
                Some(w) => self.grading.diameter[w].is_some(),
            };
            kept |= (keep as u8) << o;
        }
        kept
    }

    /// The central cell of voxel `v`: every strut ends in a joint of its own diameter.
    pub fn central_spec(&self, v: usize) -> CellSpec {
        let d = self.grading.diameter[v].unwrap_or(0.0);
        CellSpec {
            centre: self.grid.voxel_centre(v),
            diameter: d,
            sides: self.params.sides,
            tolerance: self.params.tolerance,
            struts: std::array::from_fn(|s| StrutEnd::Joint {
                at: self.joint_point(v, s),
                diameter: d,
                spacing: joint_spacing(d),
            }),
        }
    }

    /// The connecting cell at node `n`: a joint (with the central cell's end polygon) toward
    /// every voxel with a cell, a capped stub (`stub_length`) toward every other.
    pub fn node_spec(&self, n: usize) -> CellSpec {
        let dn = self.grading.node_diameter[n].unwrap_or(0.0);
        CellSpec {
            centre: self.grid.node_position(n),
            diameter: dn,
            sides: self.params.sides,
            tolerance: self.params.tolerance,
            struts: std::array::from_fn(|s| {
                match self
                    .voxel_beyond(n, s)
                    .and_then(|w| self.grading.diameter[w].map(|dw| (w, dw)))
                {
                    Some((w, dw)) => StrutEnd::Joint {
                        at: self.joint_point(w, self.table.opposite[s]),
                        diameter: dw,
                        spacing: joint_spacing(dw),
                    },
                    // As short as the node allows: a stub into a void adds volume the
                    // part's budget does not count, so it should be no longer than it
                    // must be to close the node.
                    None => StrutEnd::Cap {
                        length: stub_length(self.params.sides, dn),
                        diameter: dn,
                    },
                }
            }),
        }
    }
}

/// At most this many cell failures are reported (one bad cell usually means many).
const MAX_ERRORS: usize = 8;

/// Diagnostics of one assembly, capped at [`MAX_ERRORS`].
#[derive(Default)]
struct Errors(Vec<Diagnostic>);

impl Errors {
    fn push(&mut self, d: Diagnostic) {
        if self.0.len() < MAX_ERRORS {
            self.0.push(d);
        }
    }
    fn check(&mut self) -> Result<(), Vec<Diagnostic>> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(std::mem::take(&mut self.0))
        }
    }
}

/// Builds cells in parallel batches, counting them for the progress callback and timing
/// the batches (`Assembly::cells_s`).
struct CellBatches<'p> {
    progress: &'p (dyn Fn(usize) + Sync),
    done: std::sync::atomic::AtomicUsize,
    seconds: f64,
}

/// A built cell: its mesh and its joint rings (local ids, per strut).
type BuiltCell = (Mesh, Vec<Option<Vec<u32>>>);

impl CellBatches<'_> {
    /// Build `spec(item)` for every item of `chunk` in parallel, then `finish` each result
    /// (still in parallel); results come back in chunk order.
    fn run<T: Send>(
        &mut self,
        chunk: &[usize],
        spec: impl Fn(usize) -> (CellSpec, String) + Sync,
        finish: impl Fn(usize, BuiltCell) -> T + Sync,
    ) -> Vec<Result<T, Diagnostic>> {
        let t = std::time::Instant::now();
        let (done, progress) = (&self.done, self.progress);
        let built = chunk
            .par_iter()
            .map(|&item| {
                let (s, what) = spec(item);
                let r = cell::build(&s)
                    .map(|c| finish(item, (c.mesh, c.rings)))
                    .map_err(|e| cell_failure(what, e));
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                r
            })
            .collect();
        self.seconds += t.elapsed().as_secs_f64();
        built
    }
}

/// Build the lattice mesh of a graded grid. `progress` is told how many cells are done.
pub fn assemble(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Assembly, Vec<Diagnostic>> {
    if params.cell != CellType::Bcc {
        return super::sites::assemble(grid, grading, params, progress);
    }
    let layout = Layout::new(grid, grading, params);
    let centrals = layout.centrals();
    let nodes = layout.nodes();
    let mut batches = CellBatches {
        progress,
        done: std::sync::atomic::AtomicUsize::new(0),
        seconds: 0.0,
    };
    let mut errors = Errors::default();
    let mut mesh = Mesh::new();
    let rings = append_central_cells(&layout, &centrals, &mut batches, &mut mesh, &mut errors);
    errors.check()?;
    let welded = append_connecting_cells(
        &layout,
        &nodes,
        &rings,
        &mut batches,
        &mut mesh,
        &mut errors,
    );
    errors.check()?;
    drop(rings);

    let t_crease = std::time::Instant::now();
    let max_joint_crease_deg = max_dihedral_deg(&mesh, &welded.ring_edges);
    let crease_s = t_crease.elapsed().as_secs_f64();

    let mut joint_rings = welded.joint_rings;
    let mut trim_stats = None;
    let t_trim = std::time::Instant::now();
    if params.trim == Trim::Boundary {
        let (trimmed, stats) = trim_box(mesh, grid, params)?;
        mesh = trimmed;
        trim_stats = Some(stats);
        joint_rings.clear();
    }
    let trim_s = t_trim.elapsed().as_secs_f64();
    Ok(Assembly {
        mesh,
        central_cells: centrals.len(),
        connecting_cells: nodes.len(),
        joints: welded.joints,
        stubs: welded.stubs,
        max_joint_crease_deg,
        joint_rings,
        trim: trim_stats,
        void_cut: welded.void_cut,
        cells_s: batches.seconds,
        trim_s,
        crease_s,
    })
}

/// The box trim of `trim = boundary`: to `params.trim_box`, or the grid's box.
pub(super) fn trim_box(
    mesh: Mesh,
    grid: &Grid,
    params: &LatticeParams,
) -> Result<(Mesh, TrimStats), Vec<Diagnostic>> {
    let bbox = Aabb {
        min: [0.0; 3],
        max: params.trim_box.unwrap_or_else(|| grid.size()),
    };
    trim_to_box(mesh, &bbox).map_err(|e| vec![e.to_diagnostic()])
}

/// The node-and-beam skeleton of the lattice that [`assemble`] builds with the same
/// arguments (built on request: the mesh does not need it).
pub fn skeleton_of(grid: &Grid, grading: &VoxelGrading, params: &LatticeParams) -> Skeleton {
    if params.cell != CellType::Bcc {
        return super::sites::skeleton(grid, grading, params);
    }
    let layout = Layout::new(grid, grading, params);
    super::skeleton::of_layout(&layout, &layout.centrals(), &layout.nodes())
}

/// Build every central cell and append it to `mesh` in voxel order. Returns the global ids
/// of each central strut's joint ring, at `v·8 + s` (empty where there is none).
fn append_central_cells(
    layout: &Layout,
    centrals: &[usize],
    batches: &mut CellBatches,
    mesh: &mut Mesh,
    errors: &mut Errors,
) -> Vec<Vec<u32>> {
    let grid = layout.grid;
    let mut rings: Vec<Vec<u32>> = vec![Vec::new(); grid.num_voxels() * 8];
    for chunk in centrals.chunks(BATCH) {
        let spec = |v: usize| {
            let (i, j, k) = grid.voxel_ijk(v);
            (
                layout.central_spec(v),
                format!("central cell of voxel ({i}, {j}, {k})"),
            )
        };
        let built = batches.run(chunk, spec, |_, c| c);
        for (&v, r) in chunk.iter().zip(built) {
            match r {
                Ok((m, cell_rings)) => {
                    let off = mesh.positions.len() as u32;
                    for (s, ring) in cell_rings.into_iter().enumerate().take(8) {
                        if let Some(ring) = ring {
                            rings[v * 8 + s] = ring.into_iter().map(|i| i + off).collect();
                        }
                    }
                    mesh.append(&m);
                }
                Err(e) => errors.push(e),
            }
        }
    }
    rings
}

/// What welding the connecting cells in produced.
#[derive(Default)]
struct NodeWelds {
    joints: usize,
    stubs: usize,
    void_cut: VoidCutStats,
    /// Every shared ring edge (global ids), for the joint-crease measure.
    ring_edges: Vec<[u32; 2]>,
    /// The shared rings as global ids (central side's order).
    joint_rings: Vec<Vec<u32>>,
}

/// Build every connecting cell (cut flush with void faces under `trim = boundary`) and
/// weld it into `mesh` in node order: ring samples map onto the central cells' rings
/// `rings`, every other used vertex gets the next fresh id.
fn append_connecting_cells(
    layout: &Layout,
    nodes: &[usize],
    rings: &[Vec<u32>],
    batches: &mut CellBatches,
    mesh: &mut Mesh,
    errors: &mut Errors,
) -> NodeWelds {
    let grid = layout.grid;
    // The box trim's snap distance, so that a void cut and a box cut agree on a plane.
    let snap = SNAP_REL
        * grid
            .size()
            .iter()
            .fold(0.0f64, |a, &b| a.max(b))
            .max(f64::MIN_POSITIVE);
    let mut out = NodeWelds::default();
    for chunk in nodes.chunks(BATCH) {
        let spec = |n: usize| {
            let (i, j, k) = grid.node_ijk(n);
            (
                layout.node_spec(n),
                format!("connecting cell at node ({i}, {j}, {k})"),
            )
        };
        let built = batches.run(chunk, spec, |n, c| cut_at_voids(layout, n, c, snap));
        for (&n, r) in chunk.iter().zip(built) {
            let ((m, cell_rings), outcome) = match r {
                Ok(x) => x,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            match outcome {
                CutOutcome::Whole => {}
                CutOutcome::Cut { added, caps } => {
                    out.void_cut.cut_cells += 1;
                    out.void_cut.octants_kept_for_manifold += added;
                    out.void_cut.cap_triangles += caps;
                }
                CutOutcome::Fallback { added } => {
                    out.void_cut.uncut += 1;
                    out.void_cut.octants_kept_for_manifold += added;
                }
            }
            weld_connecting_cell(layout, n, &m, &cell_rings, rings, mesh, &mut out, errors);
        }
    }
    out
}

/// The void cut of one connecting cell (`trim = boundary`; see `voidcut`).
fn cut_at_voids(layout: &Layout, n: usize, cell: BuiltCell, snap: f64) -> (BuiltCell, CutOutcome) {
    let (m, rings) = cell;
    if layout.params.trim != Trim::Boundary {
        return ((m, rings), CutOutcome::Whole);
    }
    let raw = layout.kept_octants(n);
    if raw == 0xff {
        return ((m, rings), CutOutcome::Whole);
    }
    let safe = voidcut::manifold_superset(raw);
    let added = (safe & !raw).count_ones() as usize;
    let centre = layout.grid.node_position(n);
    match voidcut::cut_cell(&m, &rings, centre, safe, snap) {
        Some(c) => (
            (c.mesh, rings),
            CutOutcome::Cut {
                added,
                caps: c.cap_triangles,
            },
        ),
        None => ((m, rings), CutOutcome::Fallback { added }),
    }
}

/// Append connecting cell `n` (local mesh `m`, rings `cell_rings`) to `mesh`: its joint
/// rings become the central cells' ring ids (by index: sample k is sample k), the rest of
/// its used vertices are appended in local order.
fn weld_connecting_cell(
    layout: &Layout,
    n: usize,
    m: &Mesh,
    cell_rings: &[Option<Vec<u32>>],
    rings: &[Vec<u32>],
    mesh: &mut Mesh,
    out: &mut NodeWelds,
    errors: &mut Errors,
) {
    let mut map = vec![u32::MAX; m.positions.len()];
    for s in 0..8 {
        let Some(ring) = cell_rings.get(s).and_then(|r| r.as_ref()) else {
            out.stubs += 1;
            continue;
        };
        let target = layout
            .voxel_beyond(n, s)
            .map(|w| &rings[w * 8 + layout.opposite(s)]);
        match target {
            Some(t) if t.len() == ring.len() && !t.is_empty() => {
                for (k, &local) in ring.iter().enumerate() {
                    map[local as usize] = t[k];
                }
                for k in 0..t.len() {
                    out.ring_edges.push([t[k], t[(k + 1) % t.len()]]);
                }
                out.joint_rings.push(t.clone());
                out.joints += 1;
            }
            _ => {
                let (i, j, k) = layout.grid.node_ijk(n);
                errors.push(Diagnostic::error(
                    "fgl::lattice::joint_mismatch",
                    format!(
                        "the joint ring of the connecting cell at node ({i}, {j}, {k}), strut {s}, has {} samples and its central strut's has {}",
                        ring.len(),
                        target.map_or(0, |t| t.len())
                    ),
                )
                .with_help("this is a bug between the cell and lattice stages; please report the spec"));
            }
        }
    }
    // Only vertices a triangle uses (a void cut leaves the dropped ones behind).
    let mut used = vec![false; m.positions.len()];
    for t in &m.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut next = mesh.positions.len() as u32;
    for (local, p) in m.positions.iter().enumerate() {
        if map[local] == u32::MAX && used[local] {
            map[local] = next;
            next += 1;
            mesh.positions.push(*p);
        }
    }
    mesh.triangles
        .extend(m.triangles.iter().map(|t| t.map(|i| map[i as usize])));
}

/// Largest dihedral angle (degrees) across the given edges: the angle between the
/// normals of the two triangles that share each edge. Edges with other than two
/// triangles are skipped (topology is the verifier's job).
pub fn max_dihedral_deg(mesh: &Mesh, edges: &[[u32; 2]]) -> f64 {
    let mut want: Vec<(u32, u32)> = edges
        .iter()
        .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
        .collect();
    want.sort_unstable();
    want.dedup();
    // Only edges between two ring vertices can be ring edges: a vertex mark spares the
    // binary search on every other edge (most edges of a large lattice).
    let mut on_ring = vec![false; mesh.positions.len()];
    for e in edges {
        for &v in e {
            if let Some(m) = on_ring.get_mut(v as usize) {
                *m = true;
            }
        }
    }
    let mut found: Vec<(u32, u32, u32)> = Vec::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if !(on_ring[a as usize] && on_ring[b as usize]) {
                continue;
            }
            let key = (a.min(b), a.max(b));
            if want.binary_search(&key).is_ok() {
                found.push((key.0, key.1, t as u32));
            }
        }
    }
    found.sort_unstable();
    let normal = |t: u32| {
        let [a, b, c] = mesh.triangle_points(t as usize);
        let n = crate::mesh::cross(crate::mesh::sub(b, a), crate::mesh::sub(c, a));
        let l = crate::mesh::norm(n);
        if l > 0.0 {
            [n[0] / l, n[1] / l, n[2] / l]
        } else {
            [0.0; 3]
        }
    };
    let mut worst: f64 = 0.0;
    let mut i = 0;
    while i < found.len() {
        let mut j = i + 1;
        while j < found.len() && found[j].0 == found[i].0 && found[j].1 == found[i].1 {
            j += 1;
        }
        if j - i == 2 {
            let c = crate::mesh::dot(normal(found[i].2), normal(found[i + 1].2));
            worst = worst.max(c.clamp(-1.0, 1.0).acos().to_degrees());
        }
        i = j;
    }
    worst
}
