//! Splitting triangles along the zero set of a cutting surface.
//!
//! A [`Splitter`] owns one cut of one mesh: it snaps the vertices near the surface onto
//! it, keeps every vertex's signed offset, and turns a triangle that straddles the surface
//! into its pieces on either side, making each edge's cut point once. Which pieces a
//! caller keeps (one side for a clip, both for a split) and where it puts them is the
//! caller's business; so is what to do with a triangle lying in the surface.

use std::collections::HashMap;

/// A surface that cuts a mesh.
pub trait CutSurface {
    /// Signed offset of `p`: negative below, positive above, exactly zero on the surface.
    /// Its magnitude is what snapping compares with the snap distance, so it should be a
    /// distance (or a bound of one) near the surface.
    fn offset(&self, p: [f64; 3]) -> f64;

    /// Put `p`, which is within the snap distance of the surface, exactly on it.
    fn project(&self, p: &mut [f64; 3]);

    /// The point where the edge from `lo` (offset `s_lo`) to `hi` (offset `s_hi`, of the
    /// opposite sign) crosses the surface: linear interpolation of the offsets, then
    /// projected onto it. Always called with `lo` the edge's lower vertex id, so both
    /// triangles of an edge would compute the same bits.
    fn cut_point(&self, lo: [f64; 3], hi: [f64; 3], s_lo: f64, s_hi: f64) -> [f64; 3] {
        let f = s_lo / (s_lo - s_hi);
        let mut p = [
            lo[0] + (hi[0] - lo[0]) * f,
            lo[1] + (hi[1] - lo[1]) * f,
            lo[2] + (hi[2] - lo[2]) * f,
        ];
        self.project(&mut p);
        p
    }
}

/// The plane `x[axis] = value`; "below" is `x[axis] < value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPlane {
    pub axis: usize,
    pub value: f64,
}

impl CutSurface for AxisPlane {
    fn offset(&self, p: [f64; 3]) -> f64 {
        p[self.axis] - self.value
    }
    fn project(&self, p: &mut [f64; 3]) {
        p[self.axis] = self.value;
    }
}

/// One side of a cutting surface, closed: vertices on the surface belong to both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Below,
    Above,
}

impl Side {
    /// Whether an offset lies strictly on this side.
    pub fn strictly(self, s: f64) -> bool {
        match self {
            Side::Below => s < 0.0,
            Side::Above => s > 0.0,
        }
    }
    /// Whether an offset lies on this closed side (on the surface included).
    pub fn closed(self, s: f64) -> bool {
        match self {
            Side::Below => s <= 0.0,
            Side::Above => s >= 0.0,
        }
    }
    pub fn opposite(self) -> Side {
        match self {
            Side::Below => Side::Above,
            Side::Above => Side::Below,
        }
    }
}

/// Why a cut cannot be made as asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplitError {
    /// A vertex has a coordinate that is not finite.
    NotFinite { vertex: usize },
    /// A pinned vertex lies within the snap distance of the surface but not on it, so
    /// snapping would move it.
    PinnedVertexMoves { vertex: usize },
    /// The surface crosses an edge whose two ends are pinned, so splitting would cut it.
    PinnedEdgeCut { edge: [u32; 2] },
    /// A straddling triangle did not yield 3 or 4 corners on a side (cannot happen for
    /// finite input; reported rather than assumed).
    BadPiece { triangle: [u32; 3] },
}

/// Where a triangle lies with respect to the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// Every vertex on the closed side, at least one strictly.
    On(Side),
    /// Vertices strictly on both sides: it must be split.
    Straddles,
    /// All three vertices on the surface.
    InSurface,
}

/// One cut of one mesh: snapped positions, offsets, and the cut points made so far.
pub struct Splitter<'m, S: CutSurface> {
    surface: S,
    positions: &'m mut Vec<[f64; 3]>,
    offsets: Vec<f64>,
    pinned: Option<&'m [bool]>,
    cuts: HashMap<(u32, u32), u32>,
}

impl<'m, S: CutSurface> Splitter<'m, S> {
    /// Snap the vertices within `snap` of the surface (but not on it) onto it and record
    /// every vertex's offset (exactly 0 on the surface). `pinned[v]` marks vertices that
    /// must not move (and edges between two of them that must not be cut); ids past its
    /// end are free.
    pub fn new(
        surface: S,
        positions: &'m mut Vec<[f64; 3]>,
        snap: f64,
        pinned: Option<&'m [bool]>,
    ) -> Result<Self, SplitError> {
        let mut offsets = Vec::with_capacity(positions.len());
        for (v, p) in positions.iter_mut().enumerate() {
            let d = surface.offset(*p);
            if !d.is_finite() {
                return Err(SplitError::NotFinite { vertex: v });
            }
            if d == 0.0 {
                offsets.push(0.0);
            } else if d.abs() <= snap {
                if pinned.is_some_and(|m| m.get(v).copied().unwrap_or(false)) {
                    return Err(SplitError::PinnedVertexMoves { vertex: v });
                }
                surface.project(p);
                offsets.push(0.0);
            } else {
                offsets.push(d);
            }
        }
        Ok(Splitter {
            surface,
            positions,
            offsets,
            pinned,
            cuts: HashMap::new(),
        })
    }

    pub fn positions(&self) -> &[[f64; 3]] {
        self.positions
    }

    /// The offset of every vertex (cut points included, at 0).
    #[cfg(test)]
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    fn s(&self, v: u32) -> f64 {
        self.offsets[v as usize]
    }

    /// Whether some vertex is on the surface or strictly on `side`: when none is, every
    /// triangle lies strictly on the other side and the cut changes nothing.
    pub fn reaches(&self, side: Side) -> bool {
        self.offsets.iter().any(|&s| s == 0.0 || side.strictly(s))
    }

    pub fn placement(&self, t: [u32; 3]) -> Placement {
        let s = t.map(|v| self.s(v));
        let below = s.iter().any(|&x| x < 0.0);
        let above = s.iter().any(|&x| x > 0.0);
        match (below, above) {
            (true, true) => Placement::Straddles,
            (true, false) => Placement::On(Side::Below),
            (false, true) => Placement::On(Side::Above),
            (false, false) => Placement::InSurface,
        }
    }

    fn is_pinned(&self, v: u32) -> bool {
        self.pinned
            .is_some_and(|m| m.get(v as usize).copied().unwrap_or(false))
    }

    /// The cut point of edge `a`–`b` (which the surface crosses), made on first use.
    fn cut(&mut self, a: u32, b: u32) -> Result<u32, SplitError> {
        if self.is_pinned(a) && self.is_pinned(b) {
            return Err(SplitError::PinnedEdgeCut { edge: [a, b] });
        }
        let key = (a.min(b), a.max(b));
        if let Some(&v) = self.cuts.get(&key) {
            return Ok(v);
        }
        let (lo, hi) = (key.0 as usize, key.1 as usize);
        let p = self.surface.cut_point(
            self.positions[lo],
            self.positions[hi],
            self.offsets[lo],
            self.offsets[hi],
        );
        self.positions.push(p);
        self.offsets.push(0.0);
        let v = (self.positions.len() - 1) as u32;
        self.cuts.insert(key, v);
        Ok(v)
    }

    /// Append to `out` the part of the straddling triangle `t` on the closed `side`: its
    /// corners there and the cut points of its crossing edges, in the triangle's winding
    /// (so the piece keeps its orientation), as one triangle or a quad split along its
    /// shorter diagonal. Cut points are made in edge order.
    pub fn piece(
        &mut self,
        t: [u32; 3],
        side: Side,
        out: &mut Vec<[u32; 3]>,
    ) -> Result<(), SplitError> {
        let mut poly = [0u32; 4];
        let mut m = 0;
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let (sa, sb) = (self.s(a), self.s(b));
            if side.closed(sa) {
                poly[m] = a;
                m += 1;
            }
            if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
                if m == 4 {
                    return Err(SplitError::BadPiece { triangle: t });
                }
                poly[m] = self.cut(a, b)?;
                m += 1;
            }
        }
        match m {
            3 => out.push([poly[0], poly[1], poly[2]]),
            4 => {
                let p = |i: usize| self.positions[poly[i] as usize];
                if dist2(p(0), p(2)) <= dist2(p(1), p(3)) {
                    out.push([poly[0], poly[1], poly[2]]);
                    out.push([poly[0], poly[2], poly[3]]);
                } else {
                    out.push([poly[0], poly[1], poly[3]]);
                    out.push([poly[1], poly[2], poly[3]]);
                }
            }
            _ => return Err(SplitError::BadPiece { triangle: t }),
        }
        Ok(())
    }

    /// The offsets, for the caller to keep after the splitter (and its borrow of the
    /// positions) is gone.
    pub fn into_offsets(self) -> Vec<f64> {
        self.offsets
    }
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapping_moves_near_vertices_and_leaves_on_ones() {
        let mut pos = vec![
            [0.5, 0.0, 0.0],
            [1.0 + 1e-9, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [2.0, 0.0, 0.0],
        ];
        let plane = AxisPlane {
            axis: 0,
            value: 1.0,
        };
        let sp = Splitter::new(plane, &mut pos, 1e-6, None).expect("finite");
        assert_eq!(sp.offsets(), &[-0.5, 0.0, 0.0, 1.0]);
        assert_eq!(sp.positions()[1], [1.0, 0.0, 0.0]);
        // A pinned vertex that would move refuses the cut; one on the plane does not.
        let mut pos = vec![[1.0 + 1e-9, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let pins = [true, true];
        assert_eq!(
            Splitter::new(plane, &mut pos, 1e-6, Some(&pins)).err(),
            Some(SplitError::PinnedVertexMoves { vertex: 0 })
        );
        let mut pos = vec![[f64::NAN, 0.0, 0.0]];
        assert_eq!(
            Splitter::new(plane, &mut pos, 1e-6, None).err(),
            Some(SplitError::NotFinite { vertex: 0 })
        );
    }

    #[test]
    fn pieces_share_cut_points_and_keep_winding() {
        // Two triangles sharing the edge 1-2, which x = 1 crosses.
        let mut pos = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [2.0, 2.0, 0.0],
        ];
        let plane = AxisPlane {
            axis: 0,
            value: 1.0,
        };
        let mut sp = Splitter::new(plane, &mut pos, 1e-9, None).expect("finite");
        let (a, b) = ([0, 1, 2], [1, 3, 2]);
        assert_eq!(sp.placement(a), Placement::Straddles);
        let mut below = Vec::new();
        let mut above = Vec::new();
        for t in [a, b] {
            sp.piece(t, Side::Below, &mut below).expect("splits");
            sp.piece(t, Side::Above, &mut above).expect("splits");
        }
        // Cut points: edge 0-1, edge 1-2 (shared), edge 3-2.
        assert_eq!(sp.positions().len(), 7);
        assert_eq!(sp.positions()[5], [1.0, 1.0, 0.0]);
        for t in below.iter().chain(&above) {
            let [p, q, r] = t.map(|v| sp.positions()[v as usize]);
            let z = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
            assert!(z > 0.0, "{t:?} lost its winding");
        }
        let pins = [false, true, true, false];
        let mut pos = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [2.0, 2.0, 0.0],
        ];
        let mut sp = Splitter::new(plane, &mut pos, 1e-9, Some(&pins)).expect("finite");
        assert!(sp.piece(a, Side::Below, &mut below).is_err());
    }
}
