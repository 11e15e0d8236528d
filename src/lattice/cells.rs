//! Cells coarser than voxels (LANGUAGE.md `lattice.cell_size = k voxel`): the optimizer
//! runs on the voxel grid, the lattice on a grid of cells of `k × k × k` voxels. The
//! lattice stages are unchanged: they get a *cell design* — the design on the cell grid —
//! and the cells' densities, and build one unit cell per cell of it exactly as they build
//! one per voxel of a design with `k = 1`.
//!
//! Rules:
//! - cells start at the grid's minimum corner; along an axis that is not a whole number
//!   of cells the last layer of cells reaches past the domain box and is cut by the box
//!   trim at the box ([`trim_box`]);
//! - a cell's density is the mean filtered density of its non-void voxels (solid voxels
//!   count at their density 1), summed in voxel order; its volume fraction follows from it
//!   by the grading as a voxel's does;
//! - for a part's exact cut the density is the mean over the cell's design voxels only
//!   ([`part_cell_densities`]): the cut keeps the cell's struts inside the design space
//!   and outside the solids, so its other voxels carry no lattice;
//! - a cell is void when all its voxels are, solid when all its non-void voxels are solid,
//!   and a design cell otherwise (lowering refuses a cell partly void unless a part's
//!   exact cut builds it, `lower::cell_size`);
//! - supports and loads move to the nearest cell-grid node (they only mark the preview:
//!   no stage after the optimizer solves on the cell grid).
//!
//! Invariant: with `k = 1` there is no cell design ([`cell_design`] is `None`) and every
//! stage sees the design itself, bit for bit as before cells existed.

use crate::ir::{Design, Dims, Grid, Load, Support, VoxelKind};

/// The design on the cell grid, or `None` when a cell is one voxel.
pub fn cell_design(design: &Design) -> Option<Design> {
    let k = design.lattice.cell_size;
    if k <= 1 {
        return None;
    }
    let fine = design.grid;
    let grid = Grid::new(
        Dims::new(fine.dims().n.map(|n| n.div_ceil(k))),
        design.lattice.cell_edge(fine.voxel),
    );
    let voxels = (0..grid.num_voxels())
        .map(|c| {
            let kinds: Vec<VoxelKind> = voxels_of(design, c).map(|v| design.voxels[v]).collect();
            if kinds.iter().all(|x| *x == VoxelKind::Void) {
                VoxelKind::Void
            } else if kinds.iter().all(|x| *x != VoxelKind::Design) {
                VoxelKind::Solid
            } else {
                VoxelKind::Design
            }
        })
        .collect();
    let to_cell_nodes = |nodes: &[usize]| -> Vec<usize> {
        let mut out: Vec<usize> = nodes
            .iter()
            .map(|&n| {
                let [i, j, l] = fine.dims().node_ijk(n);
                let c = |x: usize, a: usize| ((x + k / 2) / k).min(grid.dims().n[a]);
                grid.node_index(c(i, 0), c(j, 1), c(l, 2))
            })
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    };
    let supports = design
        .supports
        .iter()
        .map(|s| Support {
            nodes: to_cell_nodes(&s.nodes),
            ..s.clone()
        })
        .collect();
    let loads = design
        .loads
        .iter()
        .map(|l| Load {
            case: l.case,
            ..Load::equal(&l.name, to_cell_nodes(&l.nodes), l.force)
        })
        .collect();
    let mut lattice = design.lattice;
    lattice.cell_size = 1;
    Some(Design {
        grid,
        voxels,
        supports,
        loads,
        lattice,
        ..design.clone()
    })
}

/// The voxels of cell `c` of the cell grid of `design` (ascending), inside the domain.
fn voxels_of(design: &Design, c: usize) -> impl Iterator<Item = usize> + '_ {
    let k = design.lattice.cell_size.max(1);
    let fine = design.grid.dims();
    let cells = Dims::new(fine.n.map(|n| n.div_ceil(k)));
    let [ci, cj, ck] = cells.voxel_ijk(c);
    let range = move |x: usize, a: usize| x * k..((x + 1) * k).min(fine.n[a]);
    range(ck, 2).flat_map(move |l| {
        range(cj, 1).flat_map(move |j| range(ci, 0).map(move |i| fine.voxel(i, j, l)))
    })
}

/// Each cell's density: the mean of `rho` (per voxel of `design`) over its non-void
/// voxels, 0 for a void cell.
pub fn cell_densities(design: &Design, cells: &Design, rho: &[f64]) -> Vec<f64> {
    (0..cells.grid.num_voxels())
        .map(|c| mean_over_non_void(design, rho, voxels_of(design, c)))
        .collect()
}

/// Each cell's density for a part's exact cut (`pipeline::body`), where a cell may reach
/// past the body or into a void and solid regions are built solid whatever the cells: the
/// mean of `rho` over the cell's design voxels (centre in the design space, not in a
/// solid region), summed in voxel order; a cell with none takes the mean over its non-void
/// voxels (its solid ones, at 1), and a cell with no non-void voxel 0 (`pipeline::body`
/// then gives a cell the cut space reaches the mean of its neighbours').
pub fn part_cell_densities(design: &Design, cells: &Design, rho: &[f64]) -> Vec<f64> {
    (0..cells.grid.num_voxels())
        .map(|c| {
            let (mut sum, mut n) = (0.0, 0usize);
            for v in voxels_of(design, c) {
                if design.voxels[v] == VoxelKind::Design {
                    sum += rho[v];
                    n += 1;
                }
            }
            if n == 0 {
                mean_over_non_void(design, rho, voxels_of(design, c))
            } else {
                sum / n as f64
            }
        })
        .collect()
}

/// The mean of `rho` over the non-void voxels of `design` among `voxels` (summed in the
/// order given), 0 when there are none.
pub fn mean_over_non_void(
    design: &Design,
    rho: &[f64],
    voxels: impl IntoIterator<Item = usize>,
) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in voxels {
        if design.voxels[v] != VoxelKind::Void {
            sum += rho[v];
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Per voxel of `design`, the value of its cell in `per_cell` (a field of the cell grid
/// shown on the voxel grid, e.g. the cells' volume fractions).
pub fn on_voxels<T: Copy>(design: &Design, cells: &Design, per_cell: &[T]) -> Vec<Option<T>> {
    let mut out = vec![None; design.grid.num_voxels()];
    for c in 0..cells.grid.num_voxels() {
        for v in voxels_of(design, c) {
            out[v] = per_cell.get(c).copied();
        }
    }
    out
}

/// The box the lattice of a cell design is trimmed to: the domain box of the voxel grid
/// (the cell grid's reaches past it where the domain is not whole cells).
pub fn trim_box(design: &Design) -> [f64; 3] {
    design.grid.size()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(n: [usize; 3], k: usize) -> Design {
        let text = format!(
            "design b {{
  domain {{ size = [{} mm, {} mm, {} mm]  voxel = 1 mm }}
  material {{ youngs_modulus = 1 MPa  poisson_ratio = 0.3 }}
  lattice {{ cell = bcc  grading = uniform(30 %)  cell_size = {k} voxel }}
}}",
            n[0], n[1], n[2]
        );
        crate::lower::compile(&crate::diag::SourceFile::new("b.fgl", text.as_str()))
            .expect("lowers")
    }

    /// A 5 × 4 × 1 grid in cells of 2: 3 × 2 × 1 cells of 2 mm, the last column and the
    /// one layer partial; each cell's density the mean of its voxels'.
    #[test]
    fn cells_cover_the_grid_and_average_their_voxels() {
        let d = block([5, 4, 1], 2);
        let c = cell_design(&d).expect("cells of 2 voxels");
        assert_eq!(c.grid.dims().n, [3, 2, 1]);
        assert_eq!(c.grid.voxel, 2.0);
        assert_eq!(trim_box(&d), [5.0, 4.0, 1.0]);
        let rho: Vec<f64> = (0..d.grid.num_voxels()).map(|v| v as f64).collect();
        let m = cell_densities(&d, &c, &rho);
        // Cell (0, 0): voxels 0, 1, 5, 6; cell (2, 1): voxels 14, 19.
        assert_eq!(m[0], (0.0 + 1.0 + 5.0 + 6.0) / 4.0);
        assert_eq!(m[5], (14.0 + 19.0) / 2.0);
        let back = on_voxels(&d, &c, &m);
        assert!(back.iter().all(Option::is_some));
        assert_eq!(back[19], Some(m[5]));
        assert!(cell_design(&block([5, 4, 1], 1)).is_none());
    }

    /// For a part's cut a cell averages its design voxels only: void and solid voxels
    /// leave it; a cell without design voxels averages its solid ones, and one without
    /// either is 0.
    #[test]
    fn part_cells_average_their_design_voxels() {
        let mut d = block([4, 2, 1], 2);
        // Cell 0: voxels 0, 1, 4, 5; cell 1: voxels 2, 3, 6, 7.
        d.voxels[1] = VoxelKind::Void;
        d.voxels[4] = VoxelKind::Solid;
        let c = cell_design(&d).expect("cells of 2 voxels");
        let rho: Vec<f64> = (0..8).map(|v| v as f64 / 10.0).collect();
        let m = part_cell_densities(&d, &c, &rho);
        assert_eq!(m[0], (0.0 + 0.5) / 2.0);
        assert_eq!(m[1], (0.2 + 0.3 + 0.6 + 0.7) / 4.0);
        for v in [0, 5] {
            d.voxels[v] = VoxelKind::Void;
        }
        assert_eq!(part_cell_densities(&d, &c, &rho)[0], 0.4);
        d.voxels[4] = VoxelKind::Void;
        assert_eq!(part_cell_densities(&d, &c, &rho)[0], 0.0);
    }
}
