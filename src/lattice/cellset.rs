//! The lattice as a list of cells built one by one, each with the joint rings it shares
//! with its neighbours: what a cut by a part's own surfaces (`body::cut`) needs of a
//! layout, for every cell type.
//!
//! A cell set numbers its cells `0..len()` in a fixed order; cell `id` is built on its own
//! (`build`, pure: same bits on every call and thread) and its strut slot `s` either ends
//! in a joint ring shared bit for bit with exactly one other cell of the set (`partner`)
//! or in a cap (no ring). That is all the cut needs: it classifies each cell by its box,
//! caps the rings whose partner is not cut with it, and welds the cut cells back to the
//! others by exact position.
//!
//! - BCC (`BccCells`): `assemble`'s layout, the central cells in voxel order, then the
//!   connecting cells in node order; a central strut's partner is the connecting cell at
//!   its corner, a connecting strut's the central cell it points at.
//! - Every other type: `sites::Plan`, one node per lattice site in site order; a joint
//!   strut's partner is the other node of its bond.

use super::assemble::{LatticeParams, Layout};
use super::grade::VoxelGrading;
use crate::cell::{self, CellType};
use crate::diag::Diagnostic;
use crate::ir::Grid;

/// Cells built one by one that share joint rings (see the module doc).
pub trait CellSet: Sync {
    /// How many cells there are.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Build cell `id`.
    fn build(&self, id: usize) -> Result<cell::Cell, Diagnostic>;
    /// The cell that shares the joint ring of `id`'s strut slot `s` (`None`: a cap).
    fn partner(&self, id: usize, s: usize) -> Option<usize>;
}

/// BCC's central and connecting cells as a cell set.
pub struct BccCells<'a> {
    layout: Layout<'a>,
    centrals: Vec<usize>,
    nodes: Vec<usize>,
}

impl<'a> BccCells<'a> {
    pub fn new(grid: &'a Grid, grading: &'a VoxelGrading, params: &LatticeParams) -> Self {
        let layout = Layout::new(grid, grading, params);
        let centrals = layout.centrals();
        let nodes = layout.nodes();
        BccCells {
            layout,
            centrals,
            nodes,
        }
    }

    fn central_id(&self, v: usize) -> Option<usize> {
        self.centrals.binary_search(&v).ok()
    }

    fn node_id(&self, n: usize) -> Option<usize> {
        self.nodes
            .binary_search(&n)
            .ok()
            .map(|i| i + self.centrals.len())
    }
}

impl CellSet for BccCells<'_> {
    fn len(&self) -> usize {
        self.centrals.len() + self.nodes.len()
    }

    fn build(&self, id: usize) -> Result<cell::Cell, Diagnostic> {
        let spec = if id < self.centrals.len() {
            self.layout.central_spec(self.centrals[id])
        } else {
            self.layout.node_spec(self.nodes[id - self.centrals.len()])
        };
        cell::build(&spec).map_err(|e| e.to_diagnostic())
    }

    fn partner(&self, id: usize, s: usize) -> Option<usize> {
        if id < self.centrals.len() {
            self.node_id(self.layout.corner_of(self.centrals[id], s))
        } else {
            let n = self.nodes[id - self.centrals.len()];
            self.layout
                .voxel_beyond(n, s)
                .and_then(|v| self.central_id(v))
        }
    }
}

/// The cell set of `params.cell`'s lattice on a graded grid (a non-BCC type's diagnostic
/// when its nodes do not fit, as `sites::check_fit` gives).
pub fn of<'a>(
    grid: &'a Grid,
    grading: &'a VoxelGrading,
    params: &LatticeParams,
) -> Result<Box<dyn CellSet + 'a>, Diagnostic> {
    Ok(match params.cell {
        CellType::Bcc => Box::new(BccCells::new(grid, grading, params)),
        kind => Box::new(super::sites::Plan::new(grid, grading, kind, params)?),
    })
}
