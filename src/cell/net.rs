//! The BCC control polyhedron (paper §3.1.1–3.1.3, Eqs. 2–6): one row per section, each row
//! `4·(P+2)` control points — four blocks of `P+2` (a regular P-gon `[p1 … pP, p1, p2]`), one
//! block per strut of the half. Rows run from the top strut ends (u = 0) through the node to
//! the bottom strut ends, so column block `b` joins top strut `b` to bottom strut `b`.
//!
//! Row layout (top half; the bottom half mirrors it through z = 0):
//!
//! | rows | what | where |
//! |---|---|---|
//! | 0–4 | strut rows | Cap: sandwich point, end polygon twice, two node-side rows; Joint: end polygon, its neighbour at `spacing`, one middle row, two node-side rows |
//! | 5 | special row 1 | the polygon at the skeleton's end (horizontal distance T2), its two axis-nearest vertices moved onto ONE axis point |
//! | 6 | special row 2 | the outer vertices of row 5 projected flat at half the gap height, axis pair on the axis |
//! | 7 | stem row | the outer vertices projected on a horizontal plane in the gap; the four "bridge" columns between two blocks on the segment joining the neighbouring lobes |
//!
//! The two node-side strut rows sit at fixed distances (`NODE_ROW_STEP·D`) from the skeleton
//! end, so the node's shape does not depend on the strut length: between the end rows and
//! the node rows every row is a translate of the same polygon, and the surface there is an
//! exact translational tube. That makes the cell volume affine in the strut length, which
//! the volume-fraction map relies on.

use super::bspline::Surface;
use super::{CellError, StrutEnd};
use crate::mesh::{cross, dot, norm, sub};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// sin and cos of the BCC strut angle to the horizontal, 35.26° = atan(1/√2).
pub const SIN_PHI: f64 = 0.577_350_269_189_625_8; // 1/√3
pub const COS_PHI: f64 = 0.816_496_580_927_726; // √(2/3)

/// Rows before the first special row in each half (see the table in the module doc).
pub const STRUT_ROWS: usize = 5;
/// Stem rows between the two second special rows (one per half, so each pinch can shape
/// its own side of the stem).
pub const STEM_ROWS: usize = 2;
/// Total rows: 5 strut + special 1 + special 2 + 2 stem + special 2 + special 1 + 5 strut.
pub const ROWS: usize = 2 * STRUT_ROWS + 4 + STEM_ROWS;
/// Index of the top first special row; the top pinch is at knot u = this.
pub const ROW_S1_TOP: usize = STRUT_ROWS;
/// Index of the bottom second special row; the bottom pinch is at knot u = this.
pub const ROW_S2_BOT: usize = STRUT_ROWS + 2 + STEM_ROWS;

/// Spacing of the two node-side strut rows, in node diameters. Small enough that a fat
/// strut's node fits inside half a cell diagonal (the lattice puts two nodes on one
/// diagonal), large enough that the strut-to-node blend is not a kink.
pub const NODE_ROW_STEP: f64 = 0.05;

/// T2 (horizontal distance of the skeleton end from the axis) must keep each strut's control
/// points inside its own 90° sector around the axis, |tangential| < radial: then every
/// strut-side span lies in the convex hull of points of one sector (the hull of a convex
/// wedge's points stays in the wedge), and neighbouring tubes can meet only on the axis. A
/// vertex at angle β of a polygon at horizontal distance T from the axis has radial
/// T − R sin φ cos β and tangential R sin β. Checked for the outer vertices of the first
/// special polygon (its axis pair is on the axis) and for every vertex of the node-side strut
/// row. This factor is the margin (|tangential| · margin < radial).
pub const SECTOR_MARGIN: f64 = 1.03;
/// Smallest half-gap between the lowest outer vertex of a top special polygon and z = 0, in
/// node diameters: the second special and stem rows live in this gap (DESIGN.md: a folded
/// net self-intersects). Used only for the fattest struts, where the node must be compact.
pub const GAP_MIN: f64 = 0.03;
/// Half-gap for struts thin enough to afford it. The stem's side wall between two lobes is
/// as tall as the gap; a short wall turns the bridge into a fin whose edge radius is far
/// below the tolerance (measured: a 140–150° crease that refinement does not remove at
/// half-gap 0.03 D).
pub const GAP_SMOOTH: f64 = 0.35;

/// The node half-gap (in node diameters) a cell of edge `size` uses for diameter `d`: as
/// close to `GAP_SMOOTH` as still lets a node, its rows and a joint fit on half a body
/// diagonal (the lattice puts two nodes on one diagonal), never below `GAP_MIN`.
pub fn default_node_gap(size: f64, sides: usize, d: f64) -> f64 {
    let half = 0.25 * 3f64.sqrt() * size;
    let rest = 2.0 * NODE_ROW_STEP + STRUT_CLEARANCE + super::map::JOINT_SPACING_REL;
    let t2_max = (half / d - rest) * COS_PHI;
    let r = 0.5 / (PI / sides as f64).cos();
    let c_low = lowest_outer_cos(sides);
    // Invert T2 = √2 (gap + R cos φ c_low) (all in units of D).
    let gap = t2_max / std::f64::consts::SQRT_2 + r * COS_PHI * c_low;
    gap.clamp(GAP_MIN, GAP_SMOOTH)
}

fn lowest_outer_cos(sides: usize) -> f64 {
    (1..sides - 1)
        .map(|k| vertex_angle(sides, k).cos())
        .fold(f64::INFINITY, f64::min)
}

/// Geometry shared by every row of one cell's node.
#[derive(Clone, Copy, Debug)]
pub struct NodeGeom {
    pub sides: usize,
    pub diameter: f64,
    /// Circumradius of the P-gon whose incircle has diameter D.
    pub circumradius: f64,
    pub t2: f64,
    /// Skeleton distance (from the cell centre) of the first special polygon's centroid.
    pub t_node: f64,
    /// Height of the lowest outer vertex of the top first special polygon.
    pub z_low: f64,
}

/// The paper's Eq. 3, T2 = (D/2)/cos(Φ/2), Φ the interior angle of the P-gon.
pub fn paper_t2(sides: usize, diameter: f64) -> f64 {
    let interior = PI * (sides as f64 - 2.0) / sides as f64;
    0.5 * diameter / (0.5 * interior).cos()
}

/// Polygon vertex angles β_k = π/P + 2πk/P, measured from the in-plane direction that points
/// toward the cell axis; vertices P−1 and 0 (at ∓π/P) are the axis pair.
pub fn vertex_angle(sides: usize, k: usize) -> f64 {
    PI * (2 * k + 1) as f64 / sides as f64
}

impl NodeGeom {
    pub fn new(sides: usize, diameter: f64, gap: f64) -> NodeGeom {
        let p = sides as f64;
        let r = 0.5 * diameter / (PI / p).cos();
        // Lowest outer vertex relative to the centroid, in units of R·cos φ.
        let c_low = lowest_outer_cos(sides);
        let need = |k: usize| {
            let b = vertex_angle(sides, k);
            SECTOR_MARGIN * r * b.sin().abs() + r * SIN_PHI * b.cos()
        };
        let t2_special = (1..sides - 1).map(need).fold(0.0, f64::max);
        // The node-side strut row sits NODE_ROW_STEP·D further out along the strut.
        let t2_row = (0..sides).map(need).fold(0.0, f64::max) - NODE_ROW_STEP * diameter * COS_PHI;
        let t2_sector = t2_special.max(t2_row);
        // z_n = T2·tan φ = T2/√2; z_low = z_n + R cos φ · c_low ≥ GAP_MIN·D.
        let t2_gap = std::f64::consts::SQRT_2 * (gap * diameter - r * COS_PHI * c_low);
        let t2 = t2_sector.max(t2_gap);
        let t_node = t2 / COS_PHI;
        let z_n = t_node * SIN_PHI;
        NodeGeom {
            sides,
            diameter,
            circumradius: r,
            t2,
            t_node,
            z_low: z_n + r * COS_PHI * c_low,
        }
    }
    /// Shortest strut (skeleton distance of its end from the cell centre) whose rows fit.
    pub fn min_cap_length(&self) -> f64 {
        self.t_node + 2.0 * NODE_ROW_STEP * self.diameter + STRUT_CLEARANCE * self.diameter
    }
}

/// Clearance between the node-side rows and the end rows, in node diameters, so that a
/// strut's rows stay ordered along it.
pub const STRUT_CLEARANCE: f64 = 0.01;

/// Frame of one strut: `s` from the centre toward the end, `a` in the section plane pointing
/// toward the cell axis, `w` the other in-plane direction (the horizontal tangential one).
#[derive(Clone, Copy, Debug)]
pub struct StrutFrame {
    pub s: [f64; 3],
    pub a: [f64; 3],
    pub w: [f64; 3],
}

/// Azimuth of block b (blocks go clockwise seen from +z so that the stem ring, traversed by
/// increasing β inside each block, winds once around the axis without doubling back).
pub fn block_azimuth(b: usize) -> f64 {
    FRAC_PI_4 - FRAC_PI_2 * b as f64
}

/// Strut index: 0–3 top blocks 0–3, 4–7 bottom blocks 0–3.
pub fn strut_frame(strut: usize) -> StrutFrame {
    let b = strut % 4;
    let top = strut < 4;
    let th = block_azimuth(b);
    let er = [th.cos(), th.sin(), 0.0];
    let et = [-th.sin(), th.cos(), 0.0];
    let sz = if top { 1.0 } else { -1.0 };
    StrutFrame {
        s: [COS_PHI * er[0], COS_PHI * er[1], sz * SIN_PHI],
        a: [-SIN_PHI * er[0], -SIN_PHI * er[1], sz * COS_PHI],
        w: et,
    }
}

/// Unit direction from the cell centre along strut `strut` (a body diagonal).
pub fn strut_direction(strut: usize) -> [f64; 3] {
    strut_frame(strut).s
}

/// The canonical section frame of a strut's line (shared by the two cells of a joint):
/// the body diagonal with positive z, `fa` the projection of +z into the section plane,
/// `ft = d × fa`. Struts are body diagonals, so the line is rebuilt from the signs of `dir`
/// alone: two cells that hold the same line with opposite (and differently rounded)
/// directions get bit-identical frames.
pub fn canonical_frame(dir: [f64; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let flip = if dir[2] < 0.0 { -1.0 } else { 1.0 };
    let sg = |x: f64| if x * flip < 0.0 { -1.0 } else { 1.0 };
    let k = 1.0 / 3f64.sqrt();
    let d = [sg(dir[0]) * k, sg(dir[1]) * k, k];
    let z = [0.0, 0.0, 1.0];
    let fa = normalize(sub(z, scale(d, dot(z, d))));
    let ft = normalize(cross(d, fa));
    (d, fa, ft)
}

pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm(a))
}

/// What the tessellator needs to know about one strut end.
#[derive(Clone, Debug)]
pub enum EndRows {
    /// Row 0 (or the last row) is collapsed to this point: a flat sandwich cap.
    Cap { centre: [f64; 3] },
    /// The end row is an open ring in the joint plane.
    Joint {
        at: [f64; 3],
        diameter: f64,
        /// Own polygon phase offset (radians) that makes the end polygon the canonical one.
        twist: f64,
    },
}

/// The control net of one cell and what the tessellator needs to know about it.
#[derive(Clone, Debug)]
pub struct Net {
    pub surf: Surface,
    pub sides: usize,
    pub node: NodeGeom,
    /// The pinch points (top, bottom): where every block's axis pair collapses.
    pub apex: [[f64; 3]; 2],
    pub ends: Vec<EndRows>,
    pub centre: [f64; 3],
}

/// One polygon row of one block: centroid, diameter, phase twist.
fn polygon(f: &StrutFrame, c: [f64; 3], diameter: f64, sides: usize, twist: f64) -> Vec<[f64; 3]> {
    let r = 0.5 * diameter / (PI / sides as f64).cos();
    (0..sides)
        .map(|k| {
            let b = vertex_angle(sides, k) + twist;
            add(c, add(scale(f.a, r * b.cos()), scale(f.w, r * b.sin())))
        })
        .collect()
}

/// Block columns from polygon vertices: `[v_{P−1}, v_0, v_1, …, v_{P−2}, v_{P−1}, v_0]` —
/// the axis pair first, the first two repeated at the end.
fn block_from_polygon(v: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let p = v.len();
    let mut out = Vec::with_capacity(p + 2);
    for j in 0..p + 2 {
        out.push(v[(j + p - 1) % p]);
    }
    out
}

/// How the net treats the collapsed axis points (see the module doc of `cell`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PinchStyle {
    /// The paper's reading: the two special rows' axis points differ (each keeps the height
    /// of the vertices it replaces); the pinch is their midpoint.
    Collapsed,
    /// The tangent-plane condition, blended by the factor (0 = `Collapsed` heights, 1 = the
    /// full condition): both special rows share the axis point, and the net neighbours of
    /// the collapsed points (node-side strut row, special rows, the half's stem row) are
    /// moved toward the apex's height, so the second-order cone at the apex flattens.
    TangentPlane(f64),
}

/// The style the cell uses (decided by measurement; see ARCHITECTURE.md).
pub const PINCH: PinchStyle = PinchStyle::Collapsed;

pub fn build_net(
    centre: [f64; 3],
    sides: usize,
    diameter: f64,
    ends: &[StrutEnd; 8],
    gap: f64,
    style: PinchStyle,
) -> Result<Net, CellError> {
    let node = NodeGeom::new(sides, diameter, gap);
    let p = sides;
    let blk = p + 2;
    let cols = 4 * blk;
    let mut rows = vec![vec![[0.0; 3]; cols]; ROWS];
    let mut end_rows = Vec::with_capacity(8);

    // Strut rows, per strut, in the cell's local frame (centre at the origin).
    for strut in 0..8 {
        let f = strut_frame(strut);
        let b = strut % 4;
        let top = strut < 4;
        let row_of = |i: usize| if top { i } else { ROWS - 1 - i };
        let dn = NODE_ROW_STEP * diameter;
        let t_n1 = node.t_node + dn;
        let t_n2 = node.t_node + 2.0 * dn;
        let at = |t: f64| scale(f.s, t);
        let mut set_row = |i: usize, poly: Vec<[f64; 3]>| {
            let blkv = block_from_polygon(&poly);
            rows[row_of(i)][b * blk..(b + 1) * blk].copy_from_slice(&blkv);
        };
        match &ends[strut] {
            StrutEnd::Cap {
                length,
                diameter: de,
            } => {
                let t_end = *length;
                if t_end < node.min_cap_length() {
                    return Err(CellError::StrutTooShort {
                        strut,
                        length: t_end,
                        min: node.min_cap_length(),
                    });
                }
                let e = at(t_end);
                set_row(0, vec![e; p]);
                set_row(1, polygon(&f, e, *de, p, 0.0));
                set_row(2, polygon(&f, e, *de, p, 0.0));
                set_row(3, polygon(&f, at(t_n2), diameter, p, 0.0));
                set_row(4, polygon(&f, at(t_n1), diameter, p, 0.0));
                end_rows.push(EndRows::Cap {
                    centre: add(centre, e),
                });
            }
            StrutEnd::Joint {
                at: jat,
                diameter: de,
                spacing,
            } => {
                let rel = sub(*jat, centre);
                let t_end = dot(rel, f.s);
                let off = norm(sub(rel, scale(f.s, t_end)));
                let scale_len = t_end.abs().max(diameter);
                if off > JOINT_ON_AXIS_REL * scale_len || t_end <= 0.0 {
                    return Err(CellError::JointOffAxis { strut, offset: off });
                }
                let min = node.min_cap_length() + *spacing;
                if t_end < min {
                    return Err(CellError::StrutTooShort {
                        strut,
                        length: t_end,
                        min,
                    });
                }
                let (_, fa, _) = canonical_frame(f.s);
                // Own polygon angles are measured from f.a; the canonical ones from fa.
                // For even P the P-gon is symmetric under a half turn, so the own polygon
                // is the canonical one either way; for odd P a reversed frame needs π/P.
                let twist = if dot(fa, f.a) < 0.0 && p % 2 == 1 {
                    PI / p as f64
                } else {
                    0.0
                };
                let e = at(t_end);
                let t_mid = 0.5 * (t_end - spacing + t_n2);
                set_row(0, polygon(&f, e, *de, p, twist));
                set_row(1, polygon(&f, at(t_end - spacing), *de, p, twist));
                // The middle row keeps the end diameter: the three rows next to the joint
                // are translates, so each side of the joint is a straight tube there and the
                // taper toward the node diameter happens away from the joint.
                set_row(2, polygon(&f, at(t_mid), *de, p, 0.5 * twist));
                set_row(3, polygon(&f, at(t_n2), diameter, p, 0.0));
                set_row(4, polygon(&f, at(t_n1), diameter, p, 0.0));
                end_rows.push(EndRows::Joint {
                    at: *jat,
                    diameter: *de,
                    twist,
                });
            }
        }
    }

    // Special and stem rows. The gap [−z_low, z_low] holds, evenly spaced: second special
    // (top), stem (top), stem (bottom), second special (bottom).
    let z2 = Z_S2 * node.z_low;
    let z_stem = Z_STEM * node.z_low;
    let mut apex = [[0.0; 3]; 2];
    let lam = match style {
        PinchStyle::Collapsed => 0.0,
        PinchStyle::TangentPlane(l) => l,
    };
    for half in 0..2 {
        let top = half == 0;
        let sz = if top { 1.0 } else { -1.0 };
        let r_s1 = if top {
            ROW_S1_TOP
        } else {
            ROWS - 1 - ROW_S1_TOP
        };
        let r_s2 = if top {
            ROW_S1_TOP + 1
        } else {
            ROWS - 2 - ROW_S1_TOP
        };
        let r_stem = if top {
            ROW_S1_TOP + 2
        } else {
            ROWS - 3 - ROW_S1_TOP
        };
        let r_n1 = if top {
            ROW_S1_TOP - 1
        } else {
            ROWS - ROW_S1_TOP
        };
        // The axis pair keeps the height of the vertices it replaces.
        let z_a1 = sz * (node.t_node * SIN_PHI + 0.5 * diameter * COS_PHI);
        // The pinch lies where only the two special rows are nonzero: their midpoint.
        let z_apex = 0.5 * (z_a1 + sz * z2);
        let toward = |z: f64| (1.0 - lam) * z + lam * z_apex;
        let a1 = [0.0, 0.0, toward(z_a1)];
        let a2 = [0.0, 0.0, toward(sz * z2)];
        apex[half] = scale(add(a1, a2), 0.5);
        for b in 0..4 {
            let f = strut_frame(b + 4 * half);
            let poly = polygon(&f, scale(f.s, node.t_node), diameter, p, 0.0);
            let mut s1 = block_from_polygon(&poly);
            for j in [0, 1, p, p + 1] {
                s1[j] = a1;
            }
            let mut s2 = s1.clone();
            for (j, q) in s2.iter_mut().enumerate() {
                if [0, 1, p, p + 1].contains(&j) {
                    *q = a2;
                } else {
                    q[2] = sz * z2;
                }
            }
            // Stem: the outer vertices projected on the stem plane.
            let mut st = s1.clone();
            for q in st.iter_mut() {
                q[2] = sz * z_stem;
            }
            if lam > 0.0 {
                for j in [2, p - 1] {
                    s1[j][2] = toward(s1[j][2]);
                    s2[j][2] = toward(s2[j][2]);
                    st[j][2] = toward(st[j][2]);
                }
                let base = b * blk;
                for j in [p - 1, p, p + 1, 0, 1, 2] {
                    rows[r_n1][base + j][2] = toward(rows[r_n1][base + j][2]);
                }
            }
            rows[r_s1][b * blk..(b + 1) * blk].copy_from_slice(&s1);
            rows[r_s2][b * blk..(b + 1) * blk].copy_from_slice(&s2);
            rows[r_stem][b * blk..(b + 1) * blk].copy_from_slice(&st);
        }
        // Bridge columns evenly on the segment between neighbouring lobes.
        for b in 0..4 {
            let nb = (b + 1) % 4;
            let from = rows[r_stem][b * blk + p - 1];
            let to = rows[r_stem][nb * blk + 2];
            let slots = [b * blk + p, b * blk + p + 1, nb * blk, nb * blk + 1];
            for (i, &c) in slots.iter().enumerate() {
                let f = (i + 1) as f64 / 5.0;
                let mut q = add(scale(from, 1.0 - f), scale(to, f));
                q[2] = toward(sz * z_stem);
                rows[r_stem][c] = q;
            }
        }
    }

    let mut ctrl = Vec::with_capacity(ROWS * cols);
    for r in rows {
        for q in r {
            ctrl.push(add(q, centre));
        }
    }
    Ok(Net {
        surf: Surface {
            rows: ROWS,
            cols,
            ctrl,
        },
        sides,
        node,
        apex: [add(apex[0], centre), add(apex[1], centre)],
        ends: end_rows,
        centre,
    })
}

/// Heights of the second special row and of the stem rows, in units of the half-gap: the
/// stem rows far apart (a tall side wall), the second special row close under the first.
pub const Z_S2: f64 = 0.8;
pub const Z_STEM: f64 = 0.4;

/// A joint's end centre must lie on the strut's skeleton line, to this relative accuracy.
pub const JOINT_ON_AXIS_REL: f64 = 1e-9;
