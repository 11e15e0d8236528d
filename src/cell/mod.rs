//! The B-spline BCC unit cell (source paper §3.1): 8 degree-2 tensor-product B-spline
//! tubes — clamped along u at the strut end, periodic along v — from the paper's strut and
//! end rows, and a node that is the Doo–Sabin limit (the order-3 generalisation of the same
//! B-splines) of a control mesh with a proper node topology, tessellated into one
//! watertight indexed mesh at a chord tolerance. This module owns the B-spline basis
//! (`bspline`), Doo–Sabin subdivision (`ds`), the control structure (`net`), the
//! tessellation (`tess`), the per-strut cell API the lattice uses (this file), and the
//! volume-fraction ↔ diameter map (`map`).
//!
//! # Construction
//!
//! The cell centre is the origin, the central axis is +z. The 8 struts run along the body
//! diagonals, 35.26° to the horizontal; struts 0–3 are the top ones (azimuths 45°, −45°,
//! −135°, 135°), 4–7 the bottom ones. Each strut has a tube net of regular P-gon rows
//! (`net` module doc): the paper's sandwich cap rows or the joint rows at its end, then two
//! node rows of the node diameter at t₀ + 0.05 D and t₀. Its tensor-product surface is
//! tessellated from the end to the knot line midway between the two node rows (the
//! interface). The node is a Doo–Sabin control mesh: the two node rows of every strut
//! (one strip of P quads each) and a connector between the 8 innermost rings with the
//! topology of a truncated cube — each ring vertex goes to one of its corner's three cube
//! faces by its polygon angle (three 120° sectors, decided exactly in integers), each cube
//! face is ONE polygon (the arcs of its 4 corner rings), each cube edge one quad (χ = −6:
//! a sphere with 8 holes). Along the strip Doo–Sabin is Chaikin across it, so the node's
//! limit meets the tube at the interface with the same position and cross-derivative:
//! G1 (C1 in the tube's parametrisation). Every cube-face centroid and every ring vertex of
//! valence 3 or 5 is an extraordinary point, where Doo–Sabin is G1 — there is no collapsed
//! point anywhere. The centroid of the +z face (on the axis, where the paper's pinch was)
//! is `Cell::apex[0]`.
//!
//! t₀ (`net::NodeGeom`) is the smallest distance at which each innermost ring keeps
//! `net::RING_FILL` = 0.9 of the room toward each of its 3 neighbours (its support in the
//! neighbour's direction ≤ 0.9 · t₀ · tan 35.26°): 0.84 D for P = 8, 0.79 D for P = 6,
//! 1.07 D for P = 4, 1.57 D for P = 3 (a triangle points a vertex at each neighbour). All
//! node lengths are proportional to D, so the node is similar at every diameter.
//!
//! Tessellation (`tess`): the tubes by the exact second-derivative bounds of their nets
//! (as before), the node by `k` Doo–Sabin steps and the centroid mesh (every face
//! centroid at every level is a limit point; an n-gon face gives a vertex of valence n).
//! `k` is the fewest steps for which `tess::DS_ERROR_FACTOR`·M₁/4^(k−1) ≤ tolerance, M₁
//! the largest second difference after one step; the tube's last ring samples the
//! interface at the same 2^k points per span, and each node rim centroid is replaced by
//! the tube vertex at its point (they agree to < 1e-13 mm; `Cell::interface_gap_mm`). The
//! bound is the regular-grid one and is not tight: measured node chord error 0.04–0.09 of
//! the tolerance (against the centroids of level k + 2: Doo–Sabin has no cheap exact
//! evaluator). Its margin is kept on purpose: the crease at the node depends only on k
//! (the node is similar at every D), and one level less would raise it from ≈ 23° to
//! ≈ 36° (P = 8).
//!
//! P = 3 builds (every sector of a triangle holds exactly one vertex); its node is large
//! (t₀ = 1.57 D, map up to vf 0.52) and its creases at L/100 are 42–58°.
//!
//! # Measured (tests/cell.rs, `--nocapture`; L = 1, default tolerance L/100)
//!
//! `default_tolerance_table` — level, triangles (all / node), largest crease over the
//! smooth surface (cap rims, 90° by design, left out), unit-lattice volume fraction:
//!
//! | P | D/L | level | triangles | node | crease | vf |
//! |---|---|---|---|---|---|---|
//! | 4 | 0.1 / 0.2 / 0.372 | 2 / 3 / 3 | 2816 / 6912 / 6784 | 1152 / 4608 / 4608 | 34.4° / 28.1° / 24.0° | 0.054 / 0.214 / 0.706 |
//! | 6 | 0.1 / 0.2 / 0.495 | 2 / 3 / 3 | 3264 / 8832 / 8832 | 1536 / 6144 / 6144 | 32.2° / 21.1° / 16.4° | 0.049 / 0.182 / 0.814 |
//! | 8 | 0.1 / 0.2 / 0.464 | 2 / 3 / 4 | 4224 / 10240 / 34048 | 1920 / 7680 / 30720 | 36.4° / 23.4° / 15.4° | 0.049 / 0.182 / 0.756 |
//!
//! More sides make the cube faces high-valence extraordinary points (a 4·⌈P/3⌉-gon, about),
//! where Doo–Sabin's normals converge slowly: at D = 0.2 L the crease is 18.8° for P = 12,
//! 25.1° for 16, 32.4° for 32, 42.0° for 64 (level 3; node chord error 0.03–0.04 of the
//! tolerance throughout). At D = 0.05 L the tolerance is a fifth of the diameter and the tubes are 8-sided
//! prisms (45–53°). The old collapsed pinch had 119–124° at the apex at every tolerance
//! and 92–111° elsewhere in the node; the cantilever example went from 5.5 M to 3.76 M
//! triangles.
//!
//! `node_crease_under_refinement` — largest crease as the tolerance shrinks (L/50, L/100,
//! L/200, L/400), and the spread of the centroid mesh's normals around the extraordinary
//! points as the level grows (G1: it shrinks toward 0, roughly × 0.56 per level; a cone
//! point keeps it):
//!
//! | P, D | crease at L/50 … L/400 | at the extraordinary points | normal spread, levels 1–6 |
//! |---|---|---|---|
//! | 8, 0.25 | 23.4°, 23.4°, 15.4°, 12.6° | 20.6°, 20.6°, 11.6°, 11.6° | 66.0°, 38.6°, 22.1°, 12.5°, 7.1°, 4.0° |
//! | 4, 0.30 | 33.7°, 28.1°, 18.9°, 15.2° | 10.9°, 10.9°, 6.4°, 6.4° | 46.4°, 24.6°, 14.5°, 8.4°, 4.7°, 2.6° |
//! | 6, 0.40 | 21.1°, 21.1°, 13.0°, 11.0° | 5.3°, 5.3°, 2.7°, 2.7° | 22.7°, 10.9°, 5.4°, 2.7°, 1.3°, 0.7° |
//!
//! Volume (`volume_converges_with_tolerance`, P = 8, D = 0.2 L, standalone cell) at
//! tolerance L/25, L/50, L/100, L/200, L/400, L/800: 0.18495, 0.19722, 0.19720, 0.19962,
//! 0.20049, 0.20088 L³ (2688 … 45 824 triangles); |V − V_finest| = 1.6e-2, 3.7e-3, 3.7e-3,
//! 1.3e-3, 4.0e-4 (L/50 and L/100 tie: the node's level steps there, the tubes do not).
//!
//! Chord error (`chord_error_meets_tolerance`): tubes 0.54–0.67 of the tolerance, node
//! 0.04–0.09. Verifier sweep (`sweep_sides_and_diameters_coarse`; `heavy-tests`: P = 4…12,
//! 16 diameters): closed, oriented, outward, 0 self-intersections, 1 component, 0
//! degenerate triangles, for P = 3 too.
//!
//! # Volume-fraction map (see `map`)
//!
//! Measured at tolerance L/100 (`volume_fraction_map`): P = 4 covers D = 0.02–0.372 L,
//! volume fraction 0.0021–0.706; P = 6 0.02–0.495 L, 0.0018–0.814; P = 8 0.02–0.464 L,
//! 0.0019–0.756 (the old pinch node: 0.58, 0.713, 0.713). The paper's quadratic fit `D(vf)`
//! misses our curve by up to 0.030 / 0.035 / 0.033 L (P = 4 / 6 / 8). For thin struts
//! (P = 8, tolerance D/100, `thin_struts_match_first_order_bcc`) ρ/ρ₁ = 0.997 − 0.76·D/L
//! against ρ₁ = √3·π·(D/L)²: the first-order formula counts each node region 8 times, the
//! real nodes hold ≈ 4.1·(D/L)³ less per unit (the 0.3 % at D → 0 is the chord loss of the
//! spline P-gon against a circle).
//!
//! # Decision
//!
//! The tensor-product pinch could not be made G1 without a cost the numbers rejected
//! (tangent-plane and split variants: flat patches with 106–131° rims, non-manifold thin
//! cells, self-intersections; measured last session). The Doo–Sabin node keeps the paper's
//! strut and end rows and the tube surfaces exactly, replaces only the collapsed node,
//! is G1 everywhere, and also raised the map's reach (t₀ from the rings' own room instead
//! of T2 and a stem gap). The old node's half-gap parameter, the `PinchStyle` variants
//! and the old net are gone (git history has them).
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
//! centre (`strut_point`). With the default joint spacing (`map::default_joint_spacing`)
//! every diameter up to `map::diameter_range(L, P).1` then fits on both sides; check a
//! graded pair with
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

/// The range of sides P, with its reasons, is the IR's (one copy, which `lower` checks).
pub use crate::ir::{MAX_SIDES, MIN_SIDES};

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
    let net = net::build_net(spec.centre, spec.sides, spec.diameter, &spec.struts)?;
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
/// a cell of node diameter `diameter` whose joint rows are `spacing` apart (a Cap end needs
/// `spacing` less). The lattice checks both cells of a joint with it.
pub fn min_joint_length(sides: usize, diameter: f64, spacing: f64) -> f64 {
    NodeGeom::new(sides, diameter).min_cap_length() + spacing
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
        corner_distance(size),
        diameter,
        sides,
        tolerance,
    ))
}

/// A cell whose 8 struts of diameter D all end in caps at skeleton distance `length`.
pub fn standalone_struts(
    centre: [f64; 3],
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
