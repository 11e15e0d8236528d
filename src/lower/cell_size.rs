//! `lattice.cell_size` (LANGUAGE.md: the edge of one unit cell, a whole number of voxels,
//! default one voxel) and the rules it brings: the lattice is built on cells of
//! `cell_size³` voxels while the optimizer runs on the voxels, so every cell must be all
//! void or all material (a void region is removed with its cells; a cell half in a void
//! would put struts into it), and `analyze`, whose model is the voxel grid's, takes one
//! voxel per cell.
//!
//! Cells start at the grid's minimum corner; a domain that is not a whole number of cells
//! along an axis ends in a layer of partial cells, cut by the box trim (`lattice::cells`).

use super::keys::Keys;
use super::table::CELL_SIZE;
use super::values::num;
use super::Lowerer;
use crate::diag::Diagnostic;
use crate::ir::VoxelKind;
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

    /// With cells of more than one voxel: each cell all void or all material, and no
    /// `analyze`.
    pub(super) fn cells_fit(&mut self, k: usize, analyze: Option<&ast::Block>) {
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
                        self.partly_void(span, k, [ci, cj, ck], void, grid.voxel);
                        return;
                    }
                }
            }
        }
    }

    fn partly_void(
        &mut self,
        span: crate::diag::Span,
        k: usize,
        c: [usize; 3],
        void: usize,
        h: f64,
    ) {
        let lo = c.map(|x| num((x * k) as f64 * h));
        self.err(
            Diagnostic::error(
                "fgl::lower::cell_partly_void",
                format!(
                    "the cell at [{} mm, {} mm, {} mm] ({k} × {k} × {k} voxels) is partly void ({void} of its voxels)",
                    lo[0], lo[1], lo[2]
                ),
            )
            .with_label(span, "cells of several voxels")
            .with_help(format!(
                "a cell is built whole or not at all: make the void regions cover whole cells (multiples of {} mm from the grid's corner), or use a smaller `cell_size`",
                num(k as f64 * h)
            )),
        );
    }
}
