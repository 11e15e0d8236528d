//! `lattice.cell_size` (LANGUAGE.md: the edge of one unit cell, a whole number of voxels,
//! default one voxel) and the rules it brings: the lattice is built on cells of
//! `cell_size³` voxels while the optimizer runs on the voxels. A cell partly void (the
//! body's or a void's surface crosses it) is built only by the part's exact cut (a part
//! under `trim = boundary`, `pipeline::body`), which cuts it by those surfaces as it cuts
//! a cell of one voxel; elsewhere — `trim = none`, which builds cells whole, or a
//! `polygon` void, which has no exact surface — it would put struts into the void and is
//! refused. `analyze`, whose model is the voxel grid's, takes one voxel per cell.
//!
//! Cells start at the grid's minimum corner; a domain that is not a whole number of cells
//! along an axis ends in a layer of partial cells, cut by the box trim or the part's cut
//! (`lattice::cells`).

use super::keys::Keys;
use super::table::CELL_SIZE;
use super::values::num;
use super::Lowerer;
use crate::diag::Diagnostic;
use crate::ir::{Lattice, Trim, VoxelKind};
use crate::syntax::ast;

/// Relative tolerance of the whole-number-of-voxels rule, as for the domain's sizes.
use super::domain::WHOLE_VOXELS_REL_TOL;

impl Lowerer {
    /// The cell edge in voxels (1 when absent); `None` after reporting.
    pub(super) fn cell_size(&mut self, keys: &Keys<'_>) -> Option<usize> {
        let Some(v) = keys.get(CELL_SIZE.name) else {
            return Some(1);
        };
        self.spans.cell_size = Some(v.span);
        let mm = self.optional(keys, &CELL_SIZE).ok()??;
        let h = self.voxel?;
        let r = mm / h;
        let k = r.round();
        if k >= 1.0 && (r - k).abs() <= WHOLE_VOXELS_REL_TOL * r {
            return Some(k as usize);
        }
        let lo = r.floor().max(1.0);
        let hi = r.ceil().max(1.0);
        let voxels = |n: f64| {
            format!(
                "{} mm ({n} voxel{})",
                num(n * h),
                if n == 1.0 { "" } else { "s" }
            )
        };
        let nearest = if lo == hi {
            voxels(lo)
        } else {
            format!("{} and {}", voxels(lo), voxels(hi))
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::cell_size_not_whole_voxels",
                format!(
                    "the cell size {} mm is not a whole number of voxels ({} mm each): it is {} voxels",
                    num(mm),
                    num(h),
                    num(r)
                ),
            )
            .with_label(v.span, "not a multiple of the voxel size")
            .with_help(format!(
                "a cell is a block of whole voxels; the nearest valid sizes are {nearest}, e.g. `cell_size = {} voxel`",
                k.max(1.0)
            )),
        );
        None
    }

    /// With cells of more than one voxel, the first cell (in cell order: x fastest) that
    /// has both void and material voxels, with its count of void voxels; `None` when every
    /// cell is all void or all material, or a cell is one voxel.
    pub(super) fn partly_void_cell(&self, k: usize) -> Option<([usize; 3], usize)> {
        let grid = self.grid?;
        if k <= 1 {
            return None;
        }
        let n = [grid.nx, grid.ny, grid.nz];
        let cells = n.map(|c| c.div_ceil(k));
        for ck in 0..cells[2] {
            for cj in 0..cells[1] {
                for ci in 0..cells[0] {
                    let (mut void, mut material) = (0usize, 0usize);
                    for k2 in ck * k..((ck + 1) * k).min(n[2]) {
                        for j2 in cj * k..((cj + 1) * k).min(n[1]) {
                            for i2 in ci * k..((ci + 1) * k).min(n[0]) {
                                match self.kinds.get(grid.voxel_index(i2, j2, k2)) {
                                    Some(VoxelKind::Void) => void += 1,
                                    _ => material += 1,
                                }
                            }
                        }
                    }
                    if void > 0 && material > 0 {
                        return Some(([ci, cj, ck], void));
                    }
                }
            }
        }
        None
    }

    /// With cells of more than one voxel: no `analyze`, and a cell partly void
    /// (`partly_void`, from [`Self::partly_void_cell`]) only where the part's exact cut
    /// builds it (`cut`: a part under `trim = boundary`, which cuts the whole cell by the
    /// body's and voids' surfaces as it cuts a cell of one voxel).
    pub(super) fn cells_fit(
        &mut self,
        l: &Lattice,
        analyze: Option<&ast::Block>,
        partly_void: Option<([usize; 3], usize)>,
        cut: bool,
    ) {
        let k = l.cell_size;
        if k <= 1 {
            return;
        }
        let (Some(grid), Some(span)) = (self.grid, self.spans.cell_size) else {
            return;
        };
        if let Some(a) = analyze {
            self.err(
                Diagnostic::error(
                    "fgl::lower::analyze_cell_size",
                    format!("`analyze` needs one voxel per cell, and `cell_size` is {k} voxels"),
                )
                .with_label(
                    a.kind.span,
                    "the lattice analysis is not supported with larger cells",
                )
                .with_note(span, "cells of several voxels set here")
                .with_help("remove `analyze`, or `cell_size` to build cells of one voxel"),
            );
        }
        if let (Some((c, void)), false) = (partly_void, cut) {
            let why = if l.trim == Trim::None {
                PartlyVoid::TrimNone
            } else {
                PartlyVoid::Polygon
            };
            self.partly_void(span, k, c, void, grid.voxel, why);
        }
    }

    fn partly_void(
        &mut self,
        span: crate::diag::Span,
        k: usize,
        c: [usize; 3],
        void: usize,
        h: f64,
        why: PartlyVoid,
    ) {
        let lo = c.map(|x| num((x * k) as f64 * h));
        let whole = num(k as f64 * h);
        let help = match why {
            PartlyVoid::TrimNone => format!(
                "with `trim = none` a cell is built whole, so a cell partly outside the body or in a void would put struts there: use `trim = boundary` (the cells are then cut by the body's and the voids' surfaces), make the void regions cover whole cells (multiples of {whole} mm from the grid's corner), or use a smaller `cell_size`"
            ),
            PartlyVoid::Polygon => format!(
                "a `polygon` region has no exact surface to cut a larger cell by: write it as a `box`, a `cylinder` or a `mesh` (an extruded outline exported as STL), make it cover whole cells (multiples of {whole} mm from the grid's corner), or use a smaller `cell_size`"
            ),
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::cell_partly_void",
                format!(
                    "the cell at [{} mm, {} mm, {} mm] ({k} × {k} × {k} voxels) is partly void ({void} of its voxels)",
                    lo[0], lo[1], lo[2]
                ),
            )
            .with_label(span, "cells of several voxels")
            .with_help(help),
        );
    }
}

/// Why a partly void cell cannot be built.
#[derive(Clone, Copy)]
enum PartlyVoid {
    /// `trim = none`: cells are built whole.
    TrimNone,
    /// A `polygon` region: no exact surface to cut by.
    Polygon,
}
