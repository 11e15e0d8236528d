//! The lattice as a list of cells built one by one, each with the joint rings it shares
//! with its neighbours: what a cut by a part's own surfaces (`body::cut`) needs of a
//! layout, for every cell type.
//!
//! A cell set numbers its cells `0..len()` in a fixed order; cell `id` is built on its own
//! (`build`, pure: same bits on every call and thread) and its strut slot `s` either ends
//! in a joint ring shared bit for bit with exactly one other cell of the set (`partner`)
//! or in a cap (no ring). That is all the cut needs: it classifies each cell by its box,
//! caps the rings whose partner is not cut with it, and welds the cut cells back to the
//! others by exact position. A set may also bound a cell without building it (`bound`,
//! BCC: `spec_bound`), so that the cut drops cells clear outside unbuilt.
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
    /// A box that holds cell `id`'s mesh, known without building it (`None`: not known).
    fn bound(&self, _id: usize) -> Option<[[f64; 3]; 2]> {
        None
    }
}

/// A box that holds the mesh of the cell `spec` describes: the box of its centre and its
/// struts' ends grown by 1.5 times the largest diameter, plus twice the tolerance. The
/// tubes are B-splines and the node a Doo–Sabin limit surface, each inside the convex hull
/// of its control points: rows of regular polygons of the cell's diameters (circumradius
/// at most the diameter, P ≥ 3) centred on the struts between the centre and their ends;
/// the placement moves vertices by less than the tolerance.
pub fn spec_bound(spec: &cell::CellSpec) -> [[f64; 3]; 2] {
    let mut lo = spec.centre;
    let mut hi = spec.centre;
    let mut dmax = spec.diameter;
    for (s, end) in spec.struts.iter().enumerate() {
        let (p, d) = match *end {
            cell::StrutEnd::Cap { length, diameter } => {
                (cell::strut_point(spec.centre, s, length), diameter)
            }
            cell::StrutEnd::Joint { at, diameter, .. } => (at, diameter),
        };
        dmax = dmax.max(d);
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let g = 1.5 * dmax + 2.0 * spec.tolerance;
    [lo.map(|x| x - g), hi.map(|x| x + g)]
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

    fn spec(&self, id: usize) -> cell::CellSpec {
        if id < self.centrals.len() {
            self.layout.central_spec(self.centrals[id])
        } else {
            self.layout.node_spec(self.nodes[id - self.centrals.len()])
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
        cell::build(&self.spec(id)).map_err(|e| e.to_diagnostic())
    }

    fn bound(&self, id: usize) -> Option<[[f64; 3]; 2]> {
        Some(spec_bound(&self.spec(id)))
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
