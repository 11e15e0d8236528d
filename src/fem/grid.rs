//! Node-grid geometry shared by the operators: dimensions of one level of the voxel
//! hierarchy, neighbour offsets, and the 1D trilinear transfer weights between a level
//! and the next coarser one.

pub use crate::ir::Dims;

/// The multigrid's view of a level's [`Dims`].
impl Dims {
    /// Coarsening factor per axis: 2 where the axis has at least two elements, else 1
    /// (a one-element-thick axis, as in a 20×10×1 plate, is not coarsened: semi-coarsening
    /// keeps the coarse operator a good approximation of a thin domain).
    pub fn factors(&self) -> [usize; 3] {
        self.n.map(|n| if n >= 2 { 2 } else { 1 })
    }
    /// The next coarser level.
    pub fn coarsen(&self) -> Dims {
        let f = self.factors();
        Dims {
            n: [0, 1, 2].map(|a| self.n[a].div_ceil(f[a])),
        }
    }
}

/// The 1D prolongation weights of fine node `f` (factor 2 or 1): up to two coarse nodes.
/// The coarse node `c` sits on fine node `factor·c`.
#[inline]
pub fn fine_to_coarse(f: usize, factor: usize) -> [(usize, f64); 2] {
    if factor == 1 {
        [(f, 1.0), (f, 0.0)]
    } else if f.is_multiple_of(2) {
        [(f / 2, 1.0), (f / 2, 0.0)]
    } else {
        [((f - 1) / 2, 0.5), (f.div_ceil(2), 0.5)]
    }
}

/// Every coarse node with a nonzero trilinear weight for one fine node, given its per-axis
/// `fine_to_coarse` pairs: `f(cx, cy, cz, wx, wy, wz)`, z outermost and x innermost (the
/// Galerkin assembly's order; the f32 transfers in `solver` run along whole x rows
/// instead).
#[inline]
pub fn for_each_coarse_corner(
    xc: &[(usize, f64); 2],
    yc: &[(usize, f64); 2],
    zc: &[(usize, f64); 2],
    mut f: impl FnMut(usize, usize, usize, f64, f64, f64),
) {
    for &(cz, wz) in zc.iter().filter(|p| p.1 != 0.0) {
        for &(cy, wy) in yc.iter().filter(|p| p.1 != 0.0) {
            for &(cx, wx) in xc.iter().filter(|p| p.1 != 0.0) {
                f(cx, cy, cz, wx, wy, wz);
            }
        }
    }
}

/// The fine nodes (and weights) that coarse node `c` interpolates to, clipped to the fine
/// node range `0..nf`.
#[inline]
pub fn coarse_support(c: usize, factor: usize, nf: usize) -> ([(usize, f64); 3], usize) {
    let mut out = [(0, 0.0); 3];
    let mut len = 0;
    if factor == 1 {
        out[0] = (c, 1.0);
        return (out, 1);
    }
    let centre = 2 * c;
    if centre >= 1 {
        out[len] = (centre - 1, 0.5);
        len += 1;
    }
    if centre < nf {
        out[len] = (centre, 1.0);
        len += 1;
    }
    if centre + 1 < nf {
        out[len] = (centre + 1, 0.5);
        len += 1;
    }
    (out, len)
}

/// Index of a neighbour offset `(di, dj, dk) ∈ {-1,0,1}³` in a 27-point stencil.
#[inline]
pub fn stencil_slot(di: isize, dj: isize, dk: isize) -> usize {
    ((di + 1) + 3 * (dj + 1) + 9 * (dk + 1)) as usize
}

/// Doubles per node of a 27-point block stencil (27 neighbours × a 3×3 block).
pub const STENCIL_LEN: usize = 27 * 9;

/// Lanes of one block of the f32 preconditioner's kernels: that many consecutive elements
/// (fine level) or nodes (coarse levels) along x are processed together. Fixed, never the
/// machine's vector width, so every build performs the same operations in the same order.
pub const LANES: usize = 16;

/// Layout of one level's vectors in the f32 preconditioner: structure of arrays by node
/// row. Node row `(j, k)` holds its x components, then its y, then its z, each a run of
/// `p` entries (node `i` at `i`; entries `i ≥ nx + 1` are padding and stay exactly zero),
/// so `LANES` consecutive nodes of one component are one contiguous load. `p` leaves room
/// for whole blocks of `LANES` elements whose `+x` nodes are one further along, and for
/// whole blocks of `LANES` nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Soa {
    pub dims: Dims,
    pub p: usize,
}

impl Soa {
    pub fn new(dims: Dims) -> Soa {
        let sx = dims.nodes()[0];
        let p = (LANES * dims.n[0].div_ceil(LANES) + 1).max(LANES * sx.div_ceil(LANES));
        Soa { dims, p }
    }
    /// Entries of one vector.
    pub fn len(&self) -> usize {
        let [_, sy, sz] = self.dims.nodes();
        3 * self.p * sy * sz
    }
    /// Never true (a grid has at least one node); here for the `len` convention.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Entries of one node plane (`k` fixed).
    pub fn plane(&self) -> usize {
        3 * self.p * self.dims.nodes()[1]
    }
    /// Start of node row `(j, k)` (its x components).
    #[inline]
    pub fn row(&self, j: usize, k: usize) -> usize {
        3 * self.p * (j + self.dims.nodes()[1] * k)
    }
    /// Component `d` of node `(i, j, k)`.
    #[inline]
    pub fn at(&self, i: usize, j: usize, k: usize, d: usize) -> usize {
        self.row(j, k) + d * self.p + i
    }
    /// Blocks of `LANES` nodes per node row.
    pub fn node_blocks(&self) -> usize {
        self.dims.nodes()[0].div_ceil(LANES)
    }
    /// Row stride of per-element data (one modulus per element, padded with zeros to
    /// whole blocks).
    pub fn element_stride(&self) -> usize {
        LANES * self.dims.n[0].div_ceil(LANES)
    }
    /// The AoS DOF `3·node + d` (the numbering of `crate::fem`) in this layout.
    pub fn from_dof(&self, dof: usize) -> usize {
        let [sx, sy, _] = self.dims.nodes();
        let (node, d) = (dof / 3, dof % 3);
        self.at(node % sx, (node / sx) % sy, node / (sx * sy), d)
    }
}
