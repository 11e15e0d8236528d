//! The cell's control structure: per strut a tensor-product tube net (the paper's strut and
//! end rows, Eqs. 5–6), and at the centre a Doo–Sabin control mesh of the node made of the
//! tubes' innermost rows and a connector with a proper node topology (no collapsed points).
//!
//! Strut rows, from the strut end toward the node (row i at skeleton distance t_i):
//!
//! | row | Cap end | Joint end |
//! |---|---|---|
//! | 0 | sandwich point (the cap centre) | end polygon at `at` |
//! | 1, 2 | end polygon twice (flat cap, rim at u = 1) | end polygon `spacing` back; a middle row of the end diameter |
//! | 3 | node polygon at t₀ + s | the same |
//! | 4 | innermost node ring at t₀ | the same |
//!
//! (s = `NODE_ROW_STEP`·D.) The tube surface (u clamped at the strut end, v periodic) is
//! tessellated over u ∈ [0, 3]; its span 2 (rows 2–4) is a uniform span and ends at the
//! knot line midway between rows 3 and 4 — the interface. The node mesh holds rows 3 and 4
//! of every strut plus the connector. Along a boundary strip of quads Doo–Sabin is Chaikin
//! across the strip: the strip's two rows of new points depend on the strip alone at every
//! level, so the limit's boundary curve (the B-spline of the row midpoints) and its
//! cross-boundary derivative (row 4 − row 3) are the tube's at its knot u = 3. The two
//! meet along the interface with one tangent plane (C1 in the tube's parametrisation),
//! whatever the connector does inside.
//!
//! Connector. `assemble_net` builds the node mesh from per-strut frames and ring
//! distances (`StrutGeom`) and a `Connector`: for each ring, its straddles — the ring edges,
//! in ring order, that a bridging quad joins to a neighbour ring's straddle. The arcs of
//! ring vertices between consecutive straddles are linked across the quads into the
//! connector's polygons (`trace_faces`). Two sources of a connector:
//! - BCC (`build_net`, the paper's cell): the truncated cube. Every innermost-ring vertex
//!   goes to one of its corner's 3 cube faces by its polygon angle β (three 120° sectors
//!   centred on the projections of the 3 face normals, decided exactly in integers, see
//!   `sector`); the straddles are where the sector changes, one per cube edge. Each cube
//!   face is ONE polygon (the arcs of its 4 corner rings); V = 8P, E = 8P + 24, F = 18:
//!   χ = −6, a sphere with the 8 tube holes.
//! - any direction set (`node::layout`): the truncated convex hull of the unit directions,
//!   the same construction with the hull's faces for the cube's (see `node`).
//!
//! Every connector polygon's centroid is an extraordinary point (valence = its corner
//! count), as is every ring vertex of valence 3 or 5; Doo–Sabin's limit is G1 at all of
//! them. `assemble_net` checks the node mesh is a consistently oriented sphere with one
//! hole per strut (χ = 2 − n) and returns `CellError::Internal` otherwise.

use super::bspline::{Surface, SurfacePoint};
use super::connector::{apex_faces, check_sphere_with_holes, join_rings};
pub use super::connector::{bcc_connector, trace_faces, Connector};
use super::ds::PolyMesh;
use super::{CellError, StrutEnd};
use crate::mesh::{cross, dot, norm, sub};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// sin and cos of the BCC strut angle to the horizontal, 35.26° = atan(1/√2).
pub const SIN_PHI: f64 = 0.577_350_269_189_625_8; // 1/√3
pub const COS_PHI: f64 = 0.816_496_580_927_726; // √(2/3)

/// Tube rows that the tensor-product surface uses (0–4, see the table above).
pub const TUBE_ROWS: usize = 5;
/// The tube surface's rows including padding: the knot vector is clamped at the strut end
/// only in effect — three unused rows past row 4 keep the knots uniform through span 2, so
/// span 2 is the uniform B-spline that Doo–Sabin reproduces.
pub const TUBE_NET_ROWS: usize = TUBE_ROWS + 3;
/// u of the interface knot line (the end of span 2).
pub const U_INTERFACE: f64 = 3.0;

/// Spacing of the node rows 3 and 4, in node diameters: the strip that holds the
/// interface. Small keeps the node compact on half a body diagonal (two nodes and a
/// joint share it); large makes the strut-to-node blend gentler.
pub const NODE_ROW_STEP: f64 = 0.05;

/// Clearance between the node rows and the end rows, in node diameters, so that a strut's
/// rows stay ordered along it.
pub const STRUT_CLEARANCE: f64 = 0.01;

/// tan of half the angle between neighbouring struts (70.53°): a ring point at skeleton
/// distance t and in-plane distance e toward a neighbour meets the neighbour's ring on the
/// bisector plane when e = t · this.
pub const TAN_HALF_NEIGHBOUR: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The innermost rings keep this fraction of the room toward each neighbour: the edge
/// quad between two rings is then a saddle of width (1 − gap) of the ring distance, not a
/// fold.
pub const RING_FILL: f64 = 0.9;

/// Polygon vertex angles β_k = π/P + 2πk/P, measured from the in-plane direction `a` (the
/// projection of the vertical cube face's normal into the section plane).
pub fn vertex_angle(sides: usize, k: usize) -> f64 {
    PI * (2 * k + 1) as f64 / sides as f64
}

/// Which of its corner's 3 cube faces ring vertex k belongs to: 0 = the vertical face
/// (sector centred on β = 0), 1 = the face at β = +120°, 2 = at β = −120°. Sector
/// boundaries at 60°, 180°, 300°; a vertex exactly on one (P divisible by 3) goes to the
/// sector that starts there. Exact: β_k/2π = (2k+1)/2P is compared in integers.
pub fn sector(sides: usize, k: usize) -> usize {
    let x = 6 * (2 * k + 1);
    let p = sides;
    if x < 2 * p || x >= 10 * p {
        0
    } else if x < 6 * p {
        1
    } else {
        2
    }
}

/// Geometry shared by every row of one cell's node.
#[derive(Clone, Copy, Debug)]
pub struct NodeGeom {
    pub sides: usize,
    pub diameter: f64,
    /// Circumradius of the P-gon whose incircle has diameter D.
    pub circumradius: f64,
    /// Skeleton distance of the innermost node ring from the cell centre.
    pub t0: f64,
}

impl NodeGeom {
    pub fn new(sides: usize, diameter: f64) -> NodeGeom {
        let r = 0.5 * diameter / (PI / sides as f64).cos();
        // Extent of the ring toward each neighbour (the sector boundaries).
        let e = [PI / 3.0, PI, 5.0 * PI / 3.0]
            .iter()
            .map(|&th| {
                (0..sides)
                    .map(|k| r * (vertex_angle(sides, k) - th).cos())
                    .fold(f64::MIN, f64::max)
            })
            .fold(0.0, f64::max);
        NodeGeom {
            sides,
            diameter,
            circumradius: r,
            t0: e / (TAN_HALF_NEIGHBOUR * RING_FILL),
        }
    }
    /// Skeleton distance of node row `i` (3 or 4).
    pub fn row_t(&self, i: usize) -> f64 {
        self.t0 + (4 - i) as f64 * NODE_ROW_STEP * self.diameter
    }
    /// Shortest strut (skeleton distance of its end from the cell centre) whose rows fit.
    pub fn min_cap_length(&self) -> f64 {
        self.row_t(3) + STRUT_CLEARANCE * self.diameter
    }
}

/// Frame of one strut: `s` from the centre toward the end, `a` in the section plane (the
/// projection of +z for a top strut, of −z for a bottom one), `w` the other in-plane
/// direction (the horizontal tangential one).
#[derive(Clone, Copy, Debug)]
pub struct StrutFrame {
    pub s: [f64; 3],
    pub a: [f64; 3],
    pub w: [f64; 3],
}

/// Azimuth of strut b of a half (clockwise seen from +z).
pub fn block_azimuth(b: usize) -> f64 {
    FRAC_PI_4 - FRAC_PI_2 * b as f64
}

/// Strut index: 0–3 top (azimuths 45°, −45°, −135°, 135°), 4–7 bottom, same azimuths.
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
    /// Row 0 is collapsed to this point: a flat sandwich cap.
    Cap { centre: [f64; 3] },
    /// The end row is an open ring in the joint plane.
    Joint {
        at: [f64; 3],
        diameter: f64,
        /// Own polygon phase offset (radians) that makes the end polygon the canonical one.
        twist: f64,
    },
}

/// The tube surfaces of a cell, addressable as one parameter domain (for checks against
/// the exact surface): strut s covers v ∈ [s·(P+1), s·(P+1) + P], u ∈ [0, 3].
#[derive(Clone, Debug)]
pub struct Tubes {
    pub sides: usize,
    pub tubes: Vec<Surface>,
}

impl Tubes {
    /// v offset of strut s in the shared parameter domain.
    pub fn v_offset(&self, s: usize) -> f64 {
        (s * (self.sides + 1)) as f64
    }
    /// Point and partials at a shared-domain parameter (see the type doc).
    pub fn eval(&self, u: f64, v: f64) -> SurfacePoint {
        let stride = (self.sides + 1) as f64;
        let s = ((v / stride).floor().max(0.0) as usize).min(self.tubes.len() - 1);
        self.tubes[s].eval(u, v - self.v_offset(s))
    }
}

/// The control structure of one cell.
#[derive(Clone, Debug)]
pub struct Net {
    /// The tensor-product tubes (`surf.tubes[s]`, `TUBE_NET_ROWS` × P).
    pub surf: Tubes,
    pub sides: usize,
    /// Node diameter D (the node rows' polygons).
    pub diameter: f64,
    /// Per strut: frame, ring distance, the line its joint ring is canonical on.
    pub struts: Vec<StrutGeom>,
    /// The Doo–Sabin control mesh of the node (rows 3 and 4 of every strut, the connector);
    /// its faces are tagged with their strut (tube faces) or `NO_TAG` (connector).
    pub node_mesh: PolyMesh,
    /// The connector's polygons (not the bridging quads), in the order of their normals'
    /// dominant axis (+x, −x, +y, −y, +z, −z: for BCC the cube faces in that order).
    pub connector_faces: Vec<usize>,
    /// The connector polygons whose normals point most up and most down (BCC: the ±z cube
    /// faces, whose centroids are on the cell's axis); empty without connector polygons.
    pub apex_faces: Vec<usize>,
    pub ends: Vec<EndRows>,
    pub centre: [f64; 3],
    /// The paper's BCC node (`build_net`): tessellated and placed by the chord rules alone,
    /// so that BCC output stays bit for bit. Every other node (`node::layout`) is also
    /// refined until its facets turn no more than a strut's (`tess::node_crease_limit_deg`)
    /// and its vertex offsets are capped by their shortest edge (`place`).
    pub paper_node: bool,
}

/// One strut's place in the node: its section frame, whether the frame is mirrored
/// (a × w = +s: the ring runs counter-clockwise seen from outside in DEcreasing β, and the
/// tube's triangles are flipped), the distance of its innermost node ring from the centre,
/// the exact line vector its joint rings are canonical on (`line_frame`), and the phase
/// (radians, in the frame's β) that turns its polygons into the line's canonical ones: the
/// end rows of a Joint are turned by it, the middle row by half of it.
#[derive(Clone, Copy, Debug)]
pub struct StrutGeom {
    pub frame: StrutFrame,
    pub mirrored: bool,
    pub t0: f64,
    pub line: [f64; 3],
    pub twist: f64,
    /// Extra length a Joint end needs between its end rows and node rows for the twist
    /// (0 for the BCC cell, whose odd-P twist the lattice's δ already allows for).
    pub twist_room: f64,
}

impl StrutGeom {
    /// Skeleton distance of node row `i` (3 or 4) for node diameter `d`.
    pub fn row_t(&self, i: usize, d: f64) -> f64 {
        self.t0 + (4 - i) as f64 * NODE_ROW_STEP * d
    }
    /// Shortest strut (skeleton distance of its end from the centre) whose rows fit.
    pub fn min_cap_length(&self, d: f64) -> f64 {
        self.row_t(3, d) + STRUT_CLEARANCE * d
    }
    /// Shortest distance to a Joint end whose last two rows are `spacing` apart.
    pub fn min_joint_length(&self, d: f64, spacing: f64) -> f64 {
        self.min_cap_length(d) + spacing + self.twist_room
    }
    /// Ring position (0 = first in counter-clockwise order seen from outside) of polygon
    /// vertex k, and back (the map is an involution).
    pub fn ring_pos(&self, k: usize, sides: usize) -> usize {
        if self.mirrored {
            (sides - k) % sides
        } else {
            k
        }
    }
}

/// One polygon row: centroid, diameter, phase twist (vertices at β_k + twist).
fn polygon(f: &StrutFrame, c: [f64; 3], diameter: f64, sides: usize, twist: f64) -> Vec<[f64; 3]> {
    let r = 0.5 * diameter / (PI / sides as f64).cos();
    (0..sides)
        .map(|k| {
            let b = vertex_angle(sides, k) + twist;
            add(c, add(scale(f.a, r * b.cos()), scale(f.w, r * b.sin())))
        })
        .collect()
}

/// The exact line vector of BCC strut s (its sign vector: the body diagonal).
pub fn bcc_line(strut: usize) -> [f64; 3] {
    strut_direction(strut).map(|x| if x > 0.0 { 1.0 } else { -1.0 })
}

/// The canonical section frame of a line given by an exact vector `u` (both cells of a
/// joint must hand over exactly opposite vectors, e.g. integer lattice vectors; negation
/// is exact): `u` turned so that its last nonzero component is positive and normalised to
/// `d`, `fa` the projection of +z into the section plane (of +x for a vertical line),
/// `ft = d × fa`. For a body diagonal's sign vector this is `canonical_frame` bit for bit.
pub fn line_frame(u: [f64; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let flip = if u[2] < 0.0 || (u[2] == 0.0 && (u[1] < 0.0 || (u[1] == 0.0 && u[0] < 0.0))) {
        -1.0
    } else {
        1.0
    };
    let d = normalize(scale(u, flip));
    let r = if u[0] == 0.0 && u[1] == 0.0 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let fa = normalize(sub(r, scale(d, dot(r, d))));
    let ft = normalize(cross(d, fa));
    (d, fa, ft)
}

/// The paper's BCC cell: 8 body-diagonal struts, legacy frames (mirrored below), one ring
/// distance t₀ (`NodeGeom`), the truncated-cube connector.
pub fn build_net(
    centre: [f64; 3],
    sides: usize,
    diameter: f64,
    ends: &[StrutEnd; 8],
) -> Result<Net, CellError> {
    let node = NodeGeom::new(sides, diameter);
    let geoms: Vec<StrutGeom> = (0..8)
        .map(|s| {
            let f = strut_frame(s);
            let (_, fa, _) = line_frame(bcc_line(s));
            // Own polygon angles are measured from f.a; the canonical ones from fa. For
            // even P the P-gon is symmetric under a half turn, so the own polygon is the
            // canonical one either way; for odd P a reversed frame needs π/P.
            let twist = if dot(fa, f.a) < 0.0 && sides % 2 == 1 {
                PI / sides as f64
            } else {
                0.0
            };
            StrutGeom {
                frame: f,
                mirrored: s >= 4,
                t0: node.t0,
                line: bcc_line(s),
                twist,
                twist_room: 0.0,
            }
        })
        .collect();
    let conn = bcc_connector(sides)?;
    let mut net = assemble_net(centre, sides, diameter, &geoms, ends, &conn)?;
    net.paper_node = true;
    Ok(net)
}

/// Polygon rows of a tube net, each P points.
type Rows = Vec<Vec<[f64; 3]>>;

/// The end rows (0–2, see the module doc) of strut `strut` with end `end`, relative to the
/// node centre, and the end's record; fails if the strut is too short for its rows or a
/// joint is off the strut's axis.
fn end_rows_of(
    strut: usize,
    g: &StrutGeom,
    end: &StrutEnd,
    centre: [f64; 3],
    diameter: f64,
    p: usize,
) -> Result<(Rows, EndRows), CellError> {
    let f = g.frame;
    let at = |t: f64| scale(f.s, t);
    let min_cap = g.min_cap_length(diameter);
    let mut rows: Rows = Vec::with_capacity(TUBE_NET_ROWS);
    let record = match end {
        StrutEnd::Cap {
            length,
            diameter: de,
        } => {
            let t_end = *length;
            if t_end < min_cap {
                return Err(CellError::StrutTooShort {
                    strut,
                    length: t_end,
                    min: min_cap,
                });
            }
            let e = at(t_end);
            rows.push(vec![e; p]);
            rows.push(polygon(&f, e, *de, p, 0.0));
            rows.push(polygon(&f, e, *de, p, 0.0));
            EndRows::Cap {
                centre: add(centre, e),
            }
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
            let min = g.min_joint_length(diameter, *spacing);
            if t_end < min {
                return Err(CellError::StrutTooShort {
                    strut,
                    length: t_end,
                    min,
                });
            }
            let twist = g.twist;
            let e = at(t_end);
            let t_mid = 0.5 * (t_end - spacing + g.row_t(3, diameter));
            rows.push(polygon(&f, e, *de, p, twist));
            rows.push(polygon(&f, at(t_end - spacing), *de, p, twist));
            // The middle row keeps the end diameter: the rows next to the joint are
            // translates, so each side of the joint is a straight tube there and the
            // taper toward the node diameter happens away from the joint.
            rows.push(polygon(&f, at(t_mid), *de, p, 0.5 * twist));
            EndRows::Joint {
                at: *jat,
                diameter: *de,
                twist,
            }
        }
    };
    Ok((rows, record))
}

/// Tube nets and the node mesh of struts `geoms` with ends `ends`, joined by `conn`.
pub fn assemble_net(
    centre: [f64; 3],
    sides: usize,
    diameter: f64,
    geoms: &[StrutGeom],
    ends: &[StrutEnd],
    conn: &Connector,
) -> Result<Net, CellError> {
    let p = sides;
    let n = geoms.len();
    if ends.len() != n || n == 0 {
        return Err(CellError::Internal {
            what: "strut ends and strut frames differ in number",
        });
    }
    let mut tubes = Vec::with_capacity(n);
    let mut end_rows = Vec::with_capacity(n);
    // Node mesh vertices: per strut, rings 3 and 4 in counter-clockwise order seen from
    // outside (`StrutGeom::ring_pos`).
    let mut pos: Vec<[f64; 3]> = Vec::with_capacity(n * 2 * p);
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut tags: Vec<u32> = Vec::new();
    let vid = |s: usize, ring: usize, k: usize| ((s * 2 + ring) * p + k) as u32;

    for strut in 0..n {
        let g = &geoms[strut];
        let f = g.frame;
        let at = |t: f64| scale(f.s, t);
        let (mut rows, end) = end_rows_of(strut, g, &ends[strut], centre, diameter, p)?;
        end_rows.push(end);
        let node_rows: Vec<Vec<[f64; 3]>> = (3..=4)
            .map(|i| polygon(&f, at(g.row_t(i, diameter)), diameter, p, 0.0))
            .collect();
        rows.push(node_rows[0].clone());
        rows.push(node_rows[1].clone());
        // Padding (never weighted on u ∈ [0, 3]).
        while rows.len() < TUBE_NET_ROWS {
            rows.push(node_rows[1].clone());
        }
        let ctrl = rows
            .iter()
            .flat_map(|r| r.iter().map(|&q| add(q, centre)))
            .collect();
        tubes.push(Surface {
            rows: TUBE_NET_ROWS,
            cols: p,
            ctrl,
        });
        for ring in node_rows {
            for j in 0..p {
                pos.push(add(ring[g.ring_pos(j, p)], centre));
            }
        }
        // Tube quads of the node strip, outward: [outer_k, outer_k+1, inner_k+1, inner_k].
        for k in 0..p {
            let k1 = (k + 1) % p;
            faces.push(vec![
                vid(strut, 0, k),
                vid(strut, 0, k1),
                vid(strut, 1, k1),
                vid(strut, 1, k),
            ]);
            tags.push(strut as u32);
        }
    }

    let connector_faces = join_rings(conn, n, p, &pos, &mut faces, &mut tags)?;
    let node_mesh = PolyMesh { pos, faces, tags };
    check_sphere_with_holes(&node_mesh, n, p)?;
    let apex_faces = apex_faces(&node_mesh, &connector_faces);
    Ok(Net {
        surf: Tubes { sides: p, tubes },
        sides,
        diameter,
        struts: geoms.to_vec(),
        node_mesh,
        connector_faces,
        apex_faces,
        ends: end_rows,
        centre,
        paper_node: false,
    })
}

/// Polygon vertex indices of strut s in counter-clockwise order seen from outside the
/// tube: increasing β on the top struts (where ∂/∂β × (−s) points outward), decreasing on
/// the bottom ones (whose frames are mirrored).
pub fn ring_order(strut: usize, sides: usize) -> Vec<usize> {
    if strut < 4 {
        (0..sides).collect()
    } else {
        (0..sides).map(|j| (sides - j) % sides).collect()
    }
}

/// A joint's end centre must lie on the strut's skeleton line, to this relative accuracy.
pub const JOINT_ON_AXIS_REL: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;

    fn net(p: usize) -> Net {
        let cap = StrutEnd::Cap {
            length: 0.8,
            diameter: 0.2,
        };
        build_net([0.0; 3], p, 0.2, &[cap; 8]).expect("net")
    }

    #[test]
    fn every_sector_holds_a_vertex_and_is_contiguous() {
        for p in 3..=64 {
            let s: Vec<usize> = (0..p).map(|k| sector(p, k)).collect();
            for want in 0..3 {
                assert!(s.contains(&want), "P={p}: {s:?}");
            }
            let changes = (0..p).filter(|&k| s[k] != s[(k + 1) % p]).count();
            assert_eq!(changes, 3, "P={p}: {s:?}");
        }
        // The paper's octagon: 2 vertices toward the vertical face, 3 toward each other.
        let s8: Vec<usize> = (0..8).map(|k| sector(8, k)).collect();
        assert_eq!(s8, vec![0, 1, 1, 1, 2, 2, 2, 0]);
    }

    #[test]
    fn node_mesh_is_a_sphere_with_eight_tube_holes() {
        for p in [3, 4, 5, 6, 8, 12] {
            let n = net(p);
            let m = &n.node_mesh;
            let he: usize = m.faces.iter().map(|f| f.len()).sum();
            let mut edges: Vec<(u32, u32)> = m
                .faces
                .iter()
                .flat_map(|f| (0..f.len()).map(move |i| (f[i], f[(i + 1) % f.len()])))
                .collect();
            edges.sort_unstable();
            // No half-edge twice (consistent orientation); the unpaired ones are the 8 rims.
            assert!(edges.windows(2).all(|w| w[0] != w[1]), "P={p}");
            let unpaired = edges
                .iter()
                .filter(|&&(a, b)| edges.binary_search(&(b, a)).is_err())
                .count();
            assert_eq!(unpaired, 8 * p, "P={p}");
            let e = (he + unpaired) / 2;
            // Two rings per strut; strips, connector: F = 8P + 18, E = 24P + 24, χ = −6.
            assert_eq!(
                (m.pos.len(), e, m.faces.len()),
                (16 * p, 24 * p + 24, 8 * p + 18)
            );
            assert_eq!(m.pos.len() as i64 - e as i64 + m.faces.len() as i64, -6);
            // The +z face's centroid is on the axis, above the centre.
            let c = super::super::ds::centroid(m, n.connector_faces[4]);
            assert!(
                c[0].abs() < 1e-15 && c[1].abs() < 1e-15 && c[2] > 0.0,
                "{c:?}"
            );
        }
    }
}
