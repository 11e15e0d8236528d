//! Selections (`face`, `edge`, `point`, `box`, `cylinder`) resolved to optimizer grid nodes, the rule
//! that nodes touching only void voxels are dropped, and each node's share of a load on
//! the selection (LANGUAGE.md `load.force`).
//!
//! Shares: a `face` load is a uniform traction on the material of that face of the grid
//! box — the faces of the non-void (design or solid) voxels that lie on it; each such
//! voxel face gives a quarter of its area to each of its corners, so a node's weight is
//! the number of non-void voxels around it (1 at a corner of a flat face, 2 along its
//! rim, 4 inside; fewer beside a void). An `edge` load is a uniform line load on the
//! segments of the edge along non-void voxels, half of each segment to each end, so a
//! node's weight is again the number of non-void voxels around it (1 at an end, 2
//! inside). `point`, `box` and `cylinder` selections share equally (weight 1 each): a `box` is the
//! way to put equal forces on the nodes of a line or a patch, as top3d does on its
//! cantilever's tip edge.

use super::values::{list_all, num, Dim};
use super::Lowerer;
use crate::diag::Diagnostic;
use crate::ir::{Grid, VoxelKind};
use crate::syntax::ast::{Arg, Value, ValueKind};

/// How far outside a `box` selection a node may lie and still count, relative to the voxel
/// edge. Node positions are `i·h`; a box written as `box([0 mm, ...], [20 mm, ...])` must
/// include the nodes at 0 and 20 mm although `20 / h · h` may round.
pub const SELECT_REL_TOL: f64 = 1e-9;

const FACES: &[&str] = &["x_min", "x_max", "y_min", "y_max", "z_min", "z_max"];
const SELECTIONS: &[&str] = &["face", "edge", "point", "box", "cylinder"];

/// One face of the domain box: axis 0..3 and whether it is the max side.
#[derive(Clone, Copy)]
struct Face {
    axis: usize,
    max: bool,
}

/// The nodes of a selection and their load weights (see the module doc).
pub(super) struct Picked {
    /// Ascending, none touching only void voxels, non-empty.
    pub nodes: Vec<usize>,
    /// One whole number ≥ 1 per node.
    pub weights: Vec<f64>,
}

impl Lowerer {
    /// Resolve the selection `v` of the block `key` (e.g. "support `root`") to node indices,
    /// ascending, with their load weights.
    pub(super) fn selection(&mut self, v: &Value, key: &str, grid: Grid) -> Option<Picked> {
        let ValueKind::Call { name, args } = &v.kind else {
            self.err(
                Diagnostic::error(
                    "fgl::lower::not_a_selection",
                    format!("`on` of {key} needs a selection, found {}", v.kind.describe()),
                )
                .with_label(v.span, "not a selection")
                .with_help("a selection is `face(x_min)`, `edge(x_max, y_min)`, `point([x, y, z])`, `box([x0, y0, z0], [x1, y1, z1])` or `cylinder([x0, y0, z0], [x1, y1, z1], r)`"),
            );
            return None;
        };
        let all: Vec<usize> = match name.name.as_str() {
            "face" => self.face_nodes(v, args, grid)?,
            "edge" => self.edge_nodes(v, args, grid)?,
            "point" => self.point_node(v, args, grid)?,
            "box" => self.box_nodes(v, key, grid)?,
            "cylinder" => self.cylinder_nodes(v, key, grid)?,
            other => {
                let help = match super::suggest::did_you_mean(other, SELECTIONS) {
                    Some(s) => format!(
                        "did you mean `{s}`? The selections are {}",
                        list_all(SELECTIONS)
                    ),
                    None => format!("the selections are {}", list_all(SELECTIONS)),
                };
                self.err(
                    Diagnostic::error(
                        "fgl::lower::unknown_selection",
                        format!("unknown selection `{other}`"),
                    )
                    .with_label(name.span, "not a selection")
                    .with_help(help),
                );
                return None;
            }
        };
        let total = all.len();
        let kept: Vec<usize> = all
            .into_iter()
            .filter(|&n| touches_material(grid, &self.kinds, n))
            .collect();
        if kept.is_empty() {
            self.empty_selection(v, key, total);
            return None;
        }
        let by_measure = matches!(name.name.as_str(), "face" | "edge");
        let weights = kept
            .iter()
            .map(|&n| {
                if by_measure {
                    material_around(grid, &self.kinds, n) as f64
                } else {
                    1.0
                }
            })
            .collect();
        Some(Picked {
            nodes: kept,
            weights,
        })
    }

    /// `face(F)`: the nodes on that face of the grid box.
    fn face_nodes(&mut self, v: &Value, args: &[Arg], grid: Grid) -> Option<Vec<usize>> {
        let [f] = self.face_args::<1>(v, args)?;
        let mut lo = [0, 0, 0];
        let mut hi = [grid.nx, grid.ny, grid.nz];
        let at = if f.max { hi[f.axis] } else { 0 };
        lo[f.axis] = at;
        hi[f.axis] = at;
        Some(node_range(grid, lo, hi))
    }

    /// `edge(F1, F2)`: the nodes on both faces, which must be on different axes.
    fn edge_nodes(&mut self, v: &Value, args: &[Arg], grid: Grid) -> Option<Vec<usize>> {
        let [f1, f2] = self.face_args::<2>(v, args)?;
        if f1.axis == f2.axis {
            self.err(
                Diagnostic::error(
                    "fgl::lower::parallel_faces",
                    "an edge needs two faces on different axes",
                )
                .with_label(v.span, "these faces are parallel and share no node")
                .with_help("for example `edge(x_max, y_min)`"),
            );
            return None;
        }
        let mut lo = [0, 0, 0];
        let mut hi = [grid.nx, grid.ny, grid.nz];
        for f in [f1, f2] {
            let at = if f.max { hi[f.axis] } else { 0 };
            lo[f.axis] = at;
            hi[f.axis] = at;
        }
        Some(node_range(grid, lo, hi))
    }

    /// `point([x, y, z])`: the one node nearest a point inside the grid box.
    fn point_node(&mut self, v: &Value, args: &[Arg], grid: Grid) -> Option<Vec<usize>> {
        if args.len() != 1 || args[0].name.is_some() {
            self.selection_arity(v, "point([x, y, z])");
            return None;
        }
        let p = self.vec3(&args[0].value, Dim::Length, "point")?;
        let p = self.to_grid(p);
        let size = grid.size();
        let tol = SELECT_REL_TOL * grid.voxel;
        if (0..3).any(|a| p[a] < -tol || p[a] > size[a] + tol) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::point_outside",
                    format!(
                        "the point [{} mm, {} mm, {} mm] lies outside the domain",
                        num(p[0]),
                        num(p[1]),
                        num(p[2])
                    ),
                )
                .with_label(args[0].value.span, "outside the domain box")
                .with_help(format!(
                    "the domain is [0, {}] × [0, {}] × [0, {}] mm",
                    num(size[0]),
                    num(size[1]),
                    num(size[2])
                )),
            );
            return None;
        }
        let n = [grid.nx, grid.ny, grid.nz];
        let ijk: Vec<usize> = (0..3)
            .map(|a| ((p[a] / grid.voxel).round().max(0.0) as usize).min(n[a]))
            .collect();
        Some(vec![grid.node_index(ijk[0], ijk[1], ijk[2])])
    }

    /// `box([x0, y0, z0], [x1, y1, z1])`: every node inside, boundary included (within
    /// [`SELECT_REL_TOL`]).
    fn box_nodes(&mut self, v: &Value, key: &str, grid: Grid) -> Option<Vec<usize>> {
        let [lo, hi] = self.box_corners(v, "on")?;
        let tol = SELECT_REL_TOL * grid.voxel;
        let n = [grid.nx, grid.ny, grid.nz];
        let mut ilo = [0usize; 3];
        let mut ihi = [0usize; 3];
        for a in 0..3 {
            // Nodes i with lo - tol <= i·h <= hi + tol.
            let first = ((lo[a] - tol) / grid.voxel).ceil().max(0.0);
            let last = ((hi[a] + tol) / grid.voxel).floor().min(n[a] as f64);
            if first > last {
                self.empty_selection(v, key, 0);
                return None;
            }
            ilo[a] = first as usize;
            ihi[a] = last as usize;
        }
        Some(node_range(grid, ilo, ihi))
    }

    /// `cylinder([x0, y0, z0], [x1, y1, z1], r)`: every node within `r` of the axis
    /// segment (within [`SELECT_REL_TOL`] of the voxel), equal shares.
    fn cylinder_nodes(&mut self, v: &Value, key: &str, grid: Grid) -> Option<Vec<usize>> {
        let [a, b, r] = self.cylinder_args(v, "on")?;
        let (a, b, r) = (self.to_grid(a), self.to_grid(b), r[0]);
        let tol = SELECT_REL_TOL * grid.voxel;
        let ab: [f64; 3] = std::array::from_fn(|k| b[k] - a[k]);
        let len2: f64 = ab.iter().map(|x| x * x).sum();
        let nodes: Vec<usize> = (0..grid.num_nodes())
            .filter(|&n| {
                let p = grid.node_position(n);
                let ap: [f64; 3] = std::array::from_fn(|k| p[k] - a[k]);
                let t =
                    (ap.iter().zip(&ab).map(|(x, y)| x * y).sum::<f64>() / len2).clamp(0.0, 1.0);
                let d2: f64 = (0..3).map(|k| (ap[k] - t * ab[k]).powi(2)).sum();
                d2.sqrt() <= r + tol
            })
            .collect();
        if nodes.is_empty() {
            self.empty_selection(v, key, 0);
            return None;
        }
        Some(nodes)
    }

    fn empty_selection(&mut self, v: &Value, key: &str, before_void: usize) {
        let (label, help) = if before_void > 0 {
            (
                format!("all {before_void} nodes of this selection touch only void voxels"),
                "nodes that touch only void voxels are dropped; select nodes on the remaining material",
            )
        } else {
            (
                "selects no grid node".to_string(),
                "selections pick grid nodes (voxel corners, at multiples of the voxel size); widen the box so that it holds one",
            )
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::empty_selection",
                format!("the selection of {key} is empty"),
            )
            .with_label(v.span, label)
            .with_help(help),
        );
    }

    fn selection_arity(&mut self, v: &Value, form: &str) {
        self.err(
            Diagnostic::error(
                "fgl::lower::bad_selection",
                format!("this selection is written `{form}`"),
            )
            .with_label(v.span, "wrong arguments")
            .with_help(format!("write `{form}`")),
        );
    }

    fn face_args<const N: usize>(&mut self, v: &Value, args: &[Arg]) -> Option<[Face; N]> {
        let form = if N == 1 {
            "face(x_min)"
        } else {
            "edge(x_max, y_min)"
        };
        if args.len() != N || args.iter().any(|a| a.name.is_some()) {
            self.selection_arity(v, form);
            return None;
        }
        let mut out = [Face {
            axis: 0,
            max: false,
        }; N];
        let mut ok = true;
        for (k, a) in args.iter().enumerate() {
            match self.word(&a.value, "face", FACES) {
                Some(w) => {
                    let i = FACES.iter().position(|f| *f == w).unwrap_or(0);
                    out[k] = Face {
                        axis: i / 2,
                        max: i % 2 == 1,
                    };
                }
                None => ok = false,
            }
        }
        ok.then_some(out)
    }
}

/// Nodes `(i, j, k)` with `lo ≤ (i, j, k) ≤ hi` componentwise, ascending by index.
fn node_range(grid: Grid, lo: [usize; 3], hi: [usize; 3]) -> Vec<usize> {
    let mut out = Vec::new();
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                out.push(grid.node_index(i, j, k));
            }
        }
    }
    out
}

/// The number of non-void voxels around node `n` (0 to 8). For a node on a face of the
/// grid box every voxel around it has a face on that face with the node at its corner,
/// and for a node on an edge every voxel around it has a segment of that edge: this is
/// the node's load weight on a `face` or an `edge`.
fn material_around(grid: Grid, kinds: &[VoxelKind], n: usize) -> usize {
    let (i, j, k) = grid.node_ijk(n);
    grid.dims()
        .voxels_around(i, j, k)
        .into_iter()
        .flatten()
        .filter(|&v| kinds.get(v).is_some_and(|kd| *kd != VoxelKind::Void))
        .count()
}

/// Does node `n` touch at least one voxel that is not void?
pub fn touches_material(grid: Grid, kinds: &[VoxelKind], n: usize) -> bool {
    let (i, j, k) = grid.node_ijk(n);
    for dk in 0..2 {
        for dj in 0..2 {
            for di in 0..2 {
                // The voxels around node (i, j, k) are (i - 1 + di, ...), inside the grid.
                let (Some(vi), Some(vj), Some(vk)) = (
                    (i + di).checked_sub(1),
                    (j + dj).checked_sub(1),
                    (k + dk).checked_sub(1),
                ) else {
                    continue;
                };
                if vi < grid.nx && vj < grid.ny && vk < grid.nz {
                    let v = grid.voxel_index(vi, vj, vk);
                    if kinds.get(v).is_some_and(|kd| *kd != VoxelKind::Void) {
                        return true;
                    }
                }
            }
        }
    }
    false
}
