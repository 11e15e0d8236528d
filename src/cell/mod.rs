//! The B-spline BCC unit cell (source paper §3.1): one degree-2 tensor-product B-spline
//! surface — clamped along u, periodic along v — built from a control polyhedron of strut,
//! special and stem rows, tessellated into a watertight indexed mesh at a chord tolerance.
//! This module owns the B-spline basis (`bspline`), the control net (`net`), the
//! tessellation (`tess`), the per-strut cell API the lattice uses (this file), and the
//! volume-fraction ↔ diameter map (`map`).
//!
//! # Construction
//!
//! The cell centre is the origin of the net, the central axis is +z. The 8 struts run along
//! the body diagonals, 35.26° to the horizontal; the four top struts are column blocks 0–3
//! (azimuths 45°, −45°, −135°, 135° — clockwise seen from +z), the four bottom struts the
//! same blocks in the bottom half of the rows. Each row holds the 4 polygons of one half as
//! blocks `[p1 … pP, p1, p2]` (`4·(P+2)` columns, the paper's Eqs. 5–6). The first special
//! row moves each polygon's two axis-nearest vertices onto one axis point; the second
//! special row projects the other vertices flat into the gap between the halves (DESIGN.md:
//! a tilted copy folds the net), with its axis pair on the axis too. Where only those two
//! rows are nonzero (the knot u*) every block's boundary and both bridge spans between
//! blocks collapse to the midpoint of the two axis points: four tubes on one side, one ring
//! on the other, joined at a single pinch vertex. The tessellator builds that vertex once.
//!
//! T2 (the skeleton end's distance from the axis) is NOT the paper's Eq. 3: for P = 8 the
//! paper's `(D/2)/cos(Φ/2)` = 1.31 D puts the node's top above the cell face at the volume
//! fractions a spec asks for (the node of a D = 0.4 L cell would reach z = 0.53 L and
//! overlap the next cell's node), and two nodes would not fit on one body diagonal. T2 is
//! the smallest value that keeps each first special polygon in its own 90° sector (the
//! petals meet only on the axis) and leaves the requested half-gap
//! between the halves for the stem (`net::NodeGeom::new`). The half-gap (`CellSpec::
//! node_gap`, default `net::default_node_gap`) is 0.35 D — a tall stem wall, a rounded node
//! — wherever a node, its rows and a joint still fit on half a body diagonal, shrinking to
//! 0.03 D for the fattest struts (D ≈ 0.47 L at P = 8) where the node must be compact;
//! `net::paper_t2` is kept for comparison. Non-intersection is checked by the tests over
//! the whole map range (default: P ∈ {4, 6, 8}, 6 diameters; `heavy-tests`: P = 4…12, 16
//! diameters, at L/100 and L/200). P = 3 is refused: its special polygon keeps one vertex
//! off the axis, so the petal has no area.
//!
//! # Volume-fraction map (see `map`)
//!
//! Measured at tolerance L/100 (`volume_fraction_map` test): P = 8 covers D = 0.02–0.472 L,
//! volume fraction 0.0019–0.713; P = 6 0.0018–0.713; P = 4 only 0.0020–0.582 (same
//! diameter range, but its node holds less material at the same D). The paper's quadratic fit
//! `D(vf)` misses our curve by up to 0.033 L (P = 8). For thin struts the exact map is
//! ρ/ρ₁ = 0.997 − 0.65·D/L against ρ₁ = √3·π·(D/L)²: the first-order formula counts each
//! node region 8 times; the real nodes hold ≈ 3.5·(D/L)³ less per unit.
//!
//! # The pinch (G1 at the node) — measured, and the decision
//!
//! The pinch as built is a cone point: the surface's u-tangent there runs along the axis
//! (the two special rows' axis points differ) while the petals' run outward. Measured on
//! P = 8, D = 0.25 L (`tests/cell.rs`, `pinch_crease_under_refinement`):
//!
//! | style | exact normals near the apex (ε = 0.1, 0.01, 0.001) | mesh crease at the apex, tol 0.02 / 0.01 / 0.005 / 0.0025 L | largest crease > 0.03 L from it |
//! |---|---|---|---|
//! | `Collapsed` (paper; shipped) | 160.7°, 162.7°, 162.7° apart | 119.4°, 122.2°, 123.1°, 123.6° | 92°, 111°, 101°, 109° |
//! | `TangentPlane(1.0)` | 0.0° (a flat patch) | 0.0° | 131°, 129°, 124°, 106° |
//! | `TangentPlane(0.5)` | 162.7° | 117°, 122°, 123°, 123° | 68°, 66°, 64°, 65° |
//! | `Split` (horizontal ∂S/∂u at u*) | — | 110–180° | self-intersects (168–14 349 pairs) |
//!
//! The tangent-plane condition (all net neighbours of the collapsed points at the apex's
//! height) does make the apex G1 — the exact normals agree — but only by making a flat
//! patch whose rim bends by 106–131° within one sample, and it breaks thin cells (P = 4,
//! D = 0.02 L: 16 non-manifold edges) and lowers the volume fraction the map reaches (P = 6:
//! 0.64); half of it still self-intersects at P = 4, D = 0.40 L (96 pairs) and keeps the
//! cone. None is a tangent plane inside this tensor-product construction without a cost the
//! numbers do not support, so `net::PINCH` is `Collapsed`: a cone point with a ≈ 122° crease
//! at two vertices per cell, valid (closed, oriented, no self-intersection) over the whole
//! sweep. The principled fix is DESIGN.md's Doo–Sabin fallback (same control polyhedron,
//! proper node topology, G1 at extraordinary points), not built yet.
//!
//! # API for the lattice
//!
//! A cell is a `CellSpec`: centre, node diameter, sides P, chord tolerance, and for each of
//! the 8 struts (index 0–3 top, 4–7 bottom; `strut_direction(i)` gives its unit direction
//! from the centre) a `StrutEnd`:
//! - `Cap { length, diameter }` — the strut ends at skeleton distance `length` from the
//!   centre in a flat cap perpendicular to it (the paper's sandwich rows);
//! - `Joint { at, diameter, spacing }` — the strut ends in the plane through the world
//!   point `at` (which must lie on the strut's line) perpendicular to it, with an OPEN end
//!   ring. The last two polygon rows are the end polygon and a copy translated `spacing`
//!   back along the strut, both of `diameter`. A neighbour cell whose strut ends at the same
//!   `at` with the same `diameter` and `spacing` has, as its last two rows, the mirror image
//!   of this pair through the joint plane: the two surfaces meet with one tangent plane along
//!   the whole ring (G1; C1 in fact, the parametrisations match).
//!
//! Where to put joints: at the middle of each half-diagonal, `t = √3/4 · L` from the voxel
//! centre (`strut_point`). With the default node gap and joint spacing
//! (`net::default_node_gap`, `map::default_joint_spacing`) every diameter up to
//! `map::diameter_range(L, P).1` then fits on both sides; check a graded pair with
//! `min_joint_length`. Strut `i` of one cell meets strut `(i + 2) % 4 + 4` (i < 4) or
//! `(i − 4 + 2) % 4` (i ≥ 4) of the cell at its far end: the same line, opposite
//! `strut_direction` (tests/cell.rs welds strut 0 of a central cell to strut 6 of the
//! connecting cell at its corner).
//!
//! `build(&spec)` returns a `Cell`: the mesh (outward CCW winding; closed if every end is a
//! Cap) and, per Joint strut, `rings[i]` — the end ring's vertex indices in CANONICAL order:
//! both cells of a joint compute the ring from the same (at, line direction, diameter, P,
//! tolerance) only, with `ring_samples_per_span(P, tolerance, diameter)` samples per polygon
//! span, sample 0 at the midpoint of canonical vertices 0 and 1 (`tess::canonical_ring_point`),
//! and the ring's positions are set to those canonical values. So `a.rings[i][k]` and
//! `b.rings[j][k]` are bit-identical points for every k, and the lattice welds the two
//! cells by mapping one ring's indices onto the other's: no Boolean, no search. The two
//! cells traverse the shared ring edges in opposite directions, as a closed surface needs.

pub mod bspline;
pub mod ds;
pub mod map;
pub mod net;
pub mod tess;

use crate::diag::Diagnostic;
use crate::mesh::{cross, dot, norm, sub, Mesh};
pub use net::{strut_direction, NodeGeom};
pub use tess::{canonical_ring_point, ring_samples_per_span};

/// How one strut ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StrutEnd {
    /// Flat cap perpendicular to the strut at skeleton distance `length` from the centre.
    Cap { length: f64, diameter: f64 },
    /// Open ring in the plane through `at` (world coordinates, on the strut's line),
    /// perpendicular to the strut; last two rows `spacing` apart.
    Joint {
        at: [f64; 3],
        diameter: f64,
        spacing: f64,
    },
}

/// Everything that defines one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSpec {
    pub centre: [f64; 3],
    /// Node (and default strut) diameter D, mm.
    pub diameter: f64,
    /// Sides P of the control polygons (3 to 64).
    pub sides: usize,
    /// The old collapsed-point node's half-gap, in node diameters. The Doo–Sabin node does
    /// not use it (any positive value builds the same cell); it stays so that the lattice's
    /// layout code keeps compiling unchanged. `net::default_node_gap` gives a value.
    pub node_gap: f64,
    /// Largest allowed distance between the triangles and the exact surface, mm.
    pub tolerance: f64,
    pub struts: [StrutEnd; 8],
}

/// A tessellated cell.
#[derive(Clone, Debug)]
pub struct Cell {
    pub mesh: Mesh,
    /// Per strut, the open end ring of a Joint, canonical order (see the module doc).
    pub rings: Vec<Option<Vec<u32>>>,
    /// Edges of the cap rims: sharp (90°) by design, excluded from the crease figure.
    pub rim_edges: Vec<[u32; 2]>,
    /// The node's vertices on the cell axis (centroids of the +z and −z cube faces; both
    /// extraordinary points of the Doo–Sabin surface).
    pub apex: [u32; 2],
    /// Every extraordinary vertex of the node (see `tess::Tessellation::extraordinary`).
    pub extraordinary: Vec<u32>,
    /// Doo–Sabin level of the node (2^level samples per span at the interface).
    pub node_level: u32,
    /// Largest distance between a node rim point and the tube vertex that replaced it.
    pub interface_gap_mm: f64,
    /// (u, v) of the three corners of every tube triangle in `net.surf`'s shared domain,
    /// for checks against the exact surface; NaN for node triangles.
    pub tri_params: Vec<[[f64; 2]; 3]>,
    /// The control structure the mesh approximates.
    pub net: net::Net,
    /// Largest distance a joint-ring vertex moved when set to its canonical position (the
    /// cell's own evaluation of the same point; rounding-sized when the phases agree).
    pub ring_snap_mm: f64,
}

/// Why a cell cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum CellError {
    BadParameter {
        name: &'static str,
        value: f64,
    },
    BadSides {
        sides: usize,
    },
    StrutTooShort {
        strut: usize,
        length: f64,
        min: f64,
    },
    JointOffAxis {
        strut: usize,
        offset: f64,
    },
    TooManyTriangles {
        estimate: u64,
    },
    OutOfRange {
        what: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    NotMonotone,
    /// A construction invariant failed (a bug, reported instead of a panic).
    Internal {
        what: &'static str,
    },
}

impl CellError {
    pub fn to_diagnostic(&self) -> Diagnostic {
        match self {
            CellError::BadParameter { name, value } => Diagnostic::error(
                "fgl::cell::bad_parameter",
                format!("`{name}` must be a finite number > 0, got {value}"),
            )
            .with_help(format!("give a positive `{name}`")),
            CellError::BadSides { sides } => Diagnostic::error(
                "fgl::cell::bad_sides",
                format!("a strut polygon needs {MIN_SIDES} to {MAX_SIDES} sides, got {sides}"),
            )
            .with_help("the default is 8 sides"),
            CellError::StrutTooShort { strut, length, min } => Diagnostic::error(
                "fgl::cell::strut_too_short",
                format!(
                    "strut {strut} is {length:.4} mm long from the cell centre, but the node of \
                     this diameter needs {min:.4} mm"
                ),
            )
            .with_help("use a thinner strut or a larger cell"),
            CellError::JointOffAxis { strut, offset } => Diagnostic::error(
                "fgl::cell::joint_off_axis",
                format!("the joint of strut {strut} is {offset:e} mm off the strut's line"),
            )
            .with_help("a joint centre must lie on the body diagonal through the cell centre"),
            CellError::TooManyTriangles { estimate } => Diagnostic::error(
                "fgl::cell::too_many_triangles",
                format!(
                    "this tolerance would need about {estimate} triangles for one cell, more \
                     than the {} fglc builds",
                    tess::MAX_CELL_TRIANGLES
                ),
            )
            .with_help("use a larger tolerance"),
            CellError::OutOfRange {
                what,
                value,
                min,
                max,
            } => Diagnostic::error(
                "fgl::cell::out_of_range",
                format!(
                    "{what} {value} is outside the range [{min:.4}, {max:.4}] this cell covers"
                ),
            )
            .with_help("choose a value inside the range"),
            CellError::NotMonotone => Diagnostic::error(
                "fgl::cell::map_not_monotone",
                "the measured volume fraction does not grow with the diameter at this tolerance",
            )
            .with_help("use a finer lattice tolerance"),
            CellError::Internal { what } => Diagnostic::error(
                "fgl::cell::internal",
                format!("the cell construction failed an internal check: {what}"),
            )
            .with_help("this is a bug in fglc; please report the spec"),
        }
    }
}

/// Fewest sides: a triangle. The node's connector gives each of the 3 cube faces at a
/// corner at least one ring vertex for any P ≥ 3.
pub const MIN_SIDES: usize = 3;

/// More sides than this buys nothing (the spline of a 64-gon is round to 1e-4 D) and only
/// multiplies the control net.
pub const MAX_SIDES: usize = 64;

fn positive(name: &'static str, x: f64) -> Result<(), CellError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(CellError::BadParameter { name, value: x })
    }
}

/// Build and tessellate one cell.
pub fn build(spec: &CellSpec) -> Result<Cell, CellError> {
    positive("diameter", spec.diameter)?;
    positive("tolerance", spec.tolerance)?;
    if !(MIN_SIDES..=MAX_SIDES).contains(&spec.sides) {
        return Err(CellError::BadSides { sides: spec.sides });
    }
    for c in spec.centre {
        if !c.is_finite() {
            return Err(CellError::BadParameter {
                name: "centre",
                value: c,
            });
        }
    }
    for s in &spec.struts {
        match *s {
            StrutEnd::Cap { length, diameter } => {
                positive("length", length)?;
                positive("diameter", diameter)?;
            }
            StrutEnd::Joint {
                at,
                diameter,
                spacing,
            } => {
                positive("diameter", diameter)?;
                positive("spacing", spacing)?;
                for c in at {
                    if !c.is_finite() {
                        return Err(CellError::BadParameter {
                            name: "joint",
                            value: c,
                        });
                    }
                }
            }
        }
    }
    positive("node_gap", spec.node_gap)?;
    let net = net::build_net(
        spec.centre,
        spec.sides,
        spec.diameter,
        &spec.struts,
        spec.node_gap,
    )?;
    let t = tess::tessellate(&net, spec.tolerance)?;
    let mut mesh = t.mesh;
    let mut ring_snap_mm: f64 = 0.0;
    for (s, ring) in t.rings.iter().enumerate() {
        if let (Some(ring), StrutEnd::Joint { at, diameter, .. }) = (ring, spec.struts[s]) {
            let moved =
                tess::snap_ring(&mut mesh, ring, at, s, diameter, spec.sides, spec.tolerance);
            ring_snap_mm = ring_snap_mm.max(moved);
        }
    }
    Ok(Cell {
        mesh,
        rings: t.rings,
        rim_edges: t.rim_edges,
        apex: t.apex,
        extraordinary: t.extraordinary,
        node_level: t.node_level,
        interface_gap_mm: t.interface_gap_mm,
        tri_params: t.tri_params,
        net,
        ring_snap_mm,
    })
}

/// Largest standalone cell edge, mm: beyond a kilometre the cube of the size overflows
/// nothing yet, but nothing printable is that large and the volume fraction loses meaning.
pub const MAX_SIZE_MM: f64 = 1e6;
/// Thinnest standalone strut, in cell sizes: below it the node is a speck far under any
/// sensible tolerance and coordinates lose their relative precision.
pub const MIN_DIAMETER_TO_SIZE: f64 = 1e-4;

/// Shortest skeleton distance from a cell's centre to a Joint end on one of its struts, for
/// a cell of node diameter `diameter` and half-gap `node_gap` whose joint rows are `spacing`
/// apart (a Cap end needs `spacing` less). The lattice checks both cells of a joint with it.
pub fn min_joint_length(sides: usize, diameter: f64, node_gap: f64, spacing: f64) -> f64 {
    NodeGeom::new(sides, diameter, node_gap).min_cap_length() + spacing
}

/// The point on strut `strut` at skeleton distance `t` from `centre` (where the lattice
/// puts a joint; compute it ONCE and hand the same value to both cells).
pub fn strut_point(centre: [f64; 3], strut: usize, t: f64) -> [f64; 3] {
    let d = strut_direction(strut);
    [
        centre[0] + t * d[0],
        centre[1] + t * d[1],
        centre[2] + t * d[2],
    ]
}

/// Skeleton distance from the centre to a corner of a cell of edge `size`.
pub fn corner_distance(size: f64) -> f64 {
    0.5 * 3f64.sqrt() * size
}

/// The standalone cell of `fglc cell` (paper Fig. 1): centred at the origin, 8 struts of
/// diameter D to the corners of the L-cube, each closed by a flat cap at the corner.
pub fn standalone(
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<Cell, CellError> {
    positive("size", size)?;
    if size > MAX_SIZE_MM {
        return Err(CellError::OutOfRange {
            what: "cell size (mm)",
            value: size,
            min: 0.0,
            max: MAX_SIZE_MM,
        });
    }
    let (_, d_max) = map::diameter_range(size, sides.clamp(MIN_SIDES, MAX_SIDES));
    let d_min = MIN_DIAMETER_TO_SIZE * size;
    // The relative slack absorbs the rounding of a diameter computed from the range.
    if !(diameter >= d_min && diameter <= d_max * (1.0 + 1e-9)) {
        return Err(CellError::OutOfRange {
            what: "strut diameter (mm)",
            value: diameter,
            min: d_min,
            max: d_max,
        });
    }
    build(&standalone_struts(
        [0.0; 3],
        size,
        corner_distance(size),
        diameter,
        sides,
        tolerance,
    ))
}

/// A cell of edge `size` whose 8 struts of diameter D all end in caps at skeleton distance
/// `length`, with the default node gap.
pub fn standalone_struts(
    centre: [f64; 3],
    size: f64,
    length: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> CellSpec {
    let cap = StrutEnd::Cap { length, diameter };
    CellSpec {
        centre,
        diameter,
        sides,
        tolerance,
        node_gap: net::default_node_gap(size, sides, diameter),
        struts: [cap; 8],
    }
}

/// Largest angle (degrees) between the normals of two triangles sharing an edge, over all
/// interior edges except `exclude` (the designed cap rims). Edges are matched by vertex
/// index; an edge with other than two triangles is skipped (topology is checked elsewhere).
pub fn max_crease_deg(mesh: &Mesh, exclude: &[[u32; 2]]) -> f64 {
    let mut ex: Vec<(u32, u32)> = exclude
        .iter()
        .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
        .collect();
    ex.sort_unstable();
    let normals: Vec<[f64; 3]> = (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.triangle_points(t);
            let n = cross(sub(b, a), sub(c, a));
            let l = norm(n);
            if l > 0.0 {
                [n[0] / l, n[1] / l, n[2] / l]
            } else {
                [0.0; 3]
            }
        })
        .collect();
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(mesh.triangles.len() * 3);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t as u32));
        }
    }
    edges.sort_unstable();
    let mut worst: f64 = 0.0;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        if j - i == 2 && ex.binary_search(&(edges[i].0, edges[i].1)).is_err() {
            let c = dot(
                normals[edges[i].2 as usize],
                normals[edges[i + 1].2 as usize],
            );
            worst = worst.max(c.clamp(-1.0, 1.0).acos().to_degrees());
        }
        i = j;
    }
    worst
}

/// Largest crease angle (degrees) among the edges that touch vertex `v`.
pub fn crease_at_vertex(mesh: &Mesh, v: u32) -> f64 {
    let tris: Vec<usize> = (0..mesh.triangles.len())
        .filter(|&t| mesh.triangles[t].contains(&v))
        .collect();
    let sub_mesh = Mesh {
        positions: mesh.positions.clone(),
        triangles: tris.iter().map(|&t| mesh.triangles[t]).collect(),
    };
    max_crease_deg(&sub_mesh, &[])
}

/// The figures `fglc cell` prints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSummary {
    pub diameter_mm: f64,
    pub volume_fraction: f64,
    pub triangles: usize,
    pub max_crease_deg: f64,
}

impl Cell {
    pub fn summary(&self, size: f64, diameter: f64) -> CellSummary {
        CellSummary {
            diameter_mm: diameter,
            volume_fraction: self.mesh.signed_volume() / (size * size * size),
            triangles: self.mesh.triangles.len(),
            max_crease_deg: max_crease_deg(&self.mesh, &self.rim_edges),
        }
    }
}
