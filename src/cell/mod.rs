//! The B-spline unit cell (source paper §3.1) and its generalisation to any strut
//! topology: degree-2 tensor-product B-spline tubes — clamped along u at the strut end,
//! periodic along v — from the paper's strut and end rows, and a node that is the
//! Doo–Sabin limit (the order-3 generalisation of the same B-splines) of a control mesh
//! with a proper node topology, tessellated into one watertight indexed mesh at a chord
//! tolerance. Modules: the B-spline basis (`bspline`), Doo–Sabin subdivision (`ds`), the
//! control structure (`net`), the node of any strut directions (`node`, on the convex
//! hull of `hull`), the tessellation (`tess`), the cell types of LANGUAGE.md v2 (`kinds`),
//! the volume-fraction ↔ diameter maps (`map`), and here the API the lattice uses.
//!
//! # Construction
//!
//! A node is a centre, a node diameter D, P, a tolerance and its struts, each a direction
//! and an end (a flat cap, or an open joint ring). Each strut has a tube net of regular
//! P-gon rows (`net` module doc): the paper's sandwich cap rows or the joint rows at its
//! end, then two node rows of diameter D at t₀ + 0.05 D and t₀. The tube is tessellated
//! from its end to the knot line midway between the two node rows (the interface). The
//! node is a Doo–Sabin control mesh: the two node rows of every strut (one strip of P
//! quads each) and a connector between the innermost rings — the truncated convex hull of
//! the unit directions: a bridging quad per hull edge, one polygon per hull face made of
//! the arcs its rings turn toward it (`node`). Along a strip Doo–Sabin is Chaikin across
//! it, so the node's limit meets the tube at the interface with the same position and
//! cross-derivative: G1. Every connector polygon's centroid and every ring vertex of
//! valence 3 or 5 is an extraordinary point, where Doo–Sabin is G1: there is no collapsed
//! point anywhere. Two struts make a band (a straight or bent tube), one a dome.
//!
//! The paper's BCC cell (`build`, `CellSpec`: 8 body-diagonal struts) is this node on the
//! cube's 8 corners — the truncated cube, each cube face one polygon — built with the
//! frames, ring distance (`net::NodeGeom`) and exact integer sector rule it always had, so
//! its output is bit for bit what it was. The general node on the same directions gives
//! the same node up to rounding (`tests/cell.rs`, `general_node_reduces_to_the_bcc_node`).
//!
//! Ring distances: each innermost ring keeps `net::RING_FILL` = 0.9 of the room toward
//! each hull neighbour (its support toward the neighbour ≤ 0.9 · t₀ · tan(θ/2), θ the
//! angle between the struts). All node lengths are proportional to D, so a node is similar
//! at every diameter, and the crease at a node depends only on its Doo–Sabin level.
//!
//! Tessellation (`tess`): the tubes by the exact second-derivative bounds of their nets,
//! the node by `k` Doo–Sabin steps and the centroid mesh (every face centroid at every
//! level is a limit point; an n-gon face gives a vertex of valence n). `k` starts at the
//! fewest steps for which `tess::DS_ERROR_FACTOR`·M₁/4^(k−1) ≤ tolerance, M₁ the largest
//! second difference after one step (the regular-grid bound, far from tight where the node
//! is gently curved), and steps down while the next coarser centroid mesh, measured at the
//! limit points of the level above it (`ds::measured_dual_error`), stays within
//! `tess::NODE_MEASURED_SHARE` of the tolerance; a general node (not BCC's paper node,
//! `net::Net::paper_node`) then refines further while its facets turn more than a strut's
//! at that tolerance (`tess::crease_node_level`); the tube's last ring samples the interface
//! at the same 2^k points per span, and each node rim centroid is replaced by the tube
//! vertex at its point (`Cell::interface_gap_mm`). Then every vertex is moved off the
//! surface along its normal so that the mesh encloses the exact volume (`place`,
//! docs/tessellation.md).
//!
//! Measured figures (chord errors, creases under refinement, maps, thin-strut checks, the
//! independent mesh checks) are in `bench/RESULTS.md`, with the tests that produce them.
//!
//! # Invariants
//!
//! - Every cell `build`, `build_node` or `standalone_of` returns is closed where every end
//!   is a Cap, consistently oriented outward (CCW), and its node's control mesh is a sphere
//!   with one hole per strut (`net::assemble_net` checks χ = 2 − n and refuses otherwise).
//! - A node depends on its directions only through their unit vectors and exact line
//!   vectors; every length in it is proportional to D.
//! - Two cells of a joint that are handed the same `at`, diameter, spacing and line (with
//!   exactly opposite direction vectors) produce bit-identical joint rings in the same
//!   canonical order.
//! - No panic on any input: bad parameters are `CellError`s with diagnostics.
//!
//! # API for the lattice
//!
//! BCC: a cell is a `CellSpec`: centre, node diameter, sides P, chord tolerance, and for
//! each of the 8 struts (index 0–3 top, 4–7 bottom; `strut_direction(i)` gives its unit
//! direction from the centre) a `StrutEnd`:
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
//! Any topology: a node is a `NodeSpec` (centre, D, P, tolerance, and per strut a
//! `NodeStrut`: an exact direction vector and a `StrutEnd`), built by `build_node`. The
//! joint contract is the same, with the ring canonical on the line of the direction vector
//! (`net::line_frame`): the two nodes of a strut must pass exactly opposite vectors (the
//! integer lattice vectors of `kinds`). `node::layout(dirs, P)` gives, per unit D, each
//! strut's shortest Cap and Joint lengths (`Layout::min_cap_length`, `min_joint_length`)
//! for placing joints and checking a graded pair before building.
//!
//! Where to put BCC joints: at the middle of each half-diagonal, `t = √3/4 · L` from the
//! voxel centre (`strut_point`). With the default joint spacing (`map::default_joint_spacing`)
//! every diameter up to `map::diameter_range(L, P).1` then fits on both sides; check a
//! graded pair with `min_joint_length`. Strut `i` of one cell meets strut `(i + 2) % 4 + 4`
//! (i < 4) or `(i − 4 + 2) % 4` (i ≥ 4) of the cell at its far end: the same line,
//! opposite `strut_direction`.
//!
//! `build(&spec)` / `build_node(&spec)` return a `Cell`: the mesh and, per Joint strut,
//! `rings[i]` — the end ring's vertex indices in CANONICAL order: both cells of a joint
//! compute the ring from the same (at, line, diameter, P, tolerance) only, with
//! `ring_samples_per_span(P, tolerance, diameter)` samples per polygon span, sample 0 at
//! the midpoint of canonical vertices 0 and 1 (`tess::line_ring_point`), and the ring's
//! positions are set to those canonical values. So `a.rings[i][k]` and `b.rings[j][k]` are
//! bit-identical points for every k, and the lattice welds the two cells by mapping one
//! ring's indices onto the other's: no Boolean, no search. The two cells traverse the
//! shared ring edges in opposite directions, as a closed surface needs.

pub mod bspline;
pub mod connector;
pub mod ds;
pub mod hull;
pub mod kinds;
pub mod map;
pub mod net;
pub mod node;
pub mod place;
pub mod tess;

use crate::diag::Diagnostic;
use crate::mesh::{dot, Mesh};
pub use kinds::CellType;
pub use net::{strut_direction, NodeGeom};
pub use tess::{canonical_ring_point, line_ring_point, ring_samples_per_span};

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
    /// The centroids of the connector polygons facing most up and most down (BCC: the ±z
    /// cube faces, on the cell axis; extraordinary points of the Doo–Sabin surface); empty
    /// for a band (two struts).
    pub apex: Vec<u32>,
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
    /// Per strut, its tube: the triangles from the strut's end to the interface ring, where
    /// the node begins. The tubes' triangles come first in `mesh`, in strut order, and the
    /// node's follow them. Empty for a cell merged from several nodes (`kinds`).
    pub tubes: Vec<Tube>,
}

/// A strut's tube within its cell (`Cell::tubes`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tube {
    /// Its triangles, `mesh.triangles[triangles]`.
    pub triangles: std::ops::Range<usize>,
    /// The interface ring: the closed loop of vertices (in order around the strut) the tube
    /// shares with the node, the tube's triangles on one side of it and the node's on the
    /// other.
    pub interface: Vec<u32>,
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
    /// A node needs 1 to `hull::MAX_DIRECTIONS` struts.
    BadValence {
        struts: usize,
    },
    /// Two struts of a node are closer than `node::MIN_STRUT_ANGLE_DEG`.
    StrutsTooClose {
        a: usize,
        b: usize,
        angle_deg: f64,
        min_deg: f64,
    },
    /// The node's rings cannot straddle all its hull edges with this few sides.
    TooFewSides {
        sides: usize,
        valence: usize,
    },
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
            CellError::BadValence { struts } => Diagnostic::error(
                "fgl::cell::bad_valence",
                format!(
                    "a node joins 1 to {} struts, this one has {struts}",
                    hull::MAX_DIRECTIONS
                ),
            )
            .with_help("this is a bug in fglc's cell topology; please report the spec"),
            CellError::StrutsTooClose {
                a,
                b,
                angle_deg,
                min_deg,
            } => Diagnostic::error(
                "fgl::cell::struts_too_close",
                format!(
                    "struts {a} and {b} of a node are {angle_deg:.2}° apart, less than the {min_deg}° a node can join"
                ),
            )
            .with_help("this is a bug in fglc's cell topology; please report the spec"),
            CellError::TooFewSides { sides, valence } => Diagnostic::error(
                "fgl::cell::too_few_sides",
                format!(
                    "a node of {valence} struts cannot be joined smoothly with {sides}-sided strut polygons"
                ),
            )
            .with_help("use more sides (`sides = 6` or more always works)"),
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

/// Build and tessellate one BCC cell (the paper's cell: 8 body-diagonal struts).
pub fn build(spec: &CellSpec) -> Result<Cell, CellError> {
    check_common(
        spec.diameter,
        spec.tolerance,
        spec.sides,
        spec.centre,
        &spec.struts,
    )?;
    let net = net::build_net(spec.centre, spec.sides, spec.diameter, &spec.struts)?;
    finish(net, &spec.struts, spec.sides, spec.tolerance)
}

/// One strut of a general node: its direction from the centre as an EXACT vector (any
/// length > 0; the two nodes of a joint must hand over exactly opposite vectors — e.g.
/// the integer lattice vectors of `kinds` — since the joint ring is canonical on the line
/// of that vector, `net::line_frame`), and how it ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeStrut {
    pub dir: [f64; 3],
    pub end: StrutEnd,
}

/// A node of any valence (1 to `hull::MAX_DIRECTIONS` struts) and its struts.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeSpec {
    pub centre: [f64; 3],
    /// Node diameter D (the node rows; each strut end has its own diameter).
    pub diameter: f64,
    pub sides: usize,
    pub tolerance: f64,
    pub struts: Vec<NodeStrut>,
}

/// Build and tessellate a node of any strut directions (`node` module doc). `rings[i]`
/// is strut i's joint ring in canonical order, as for `build`.
pub fn build_node(spec: &NodeSpec) -> Result<Cell, CellError> {
    let ends: Vec<StrutEnd> = spec.struts.iter().map(|s| s.end).collect();
    check_common(
        spec.diameter,
        spec.tolerance,
        spec.sides,
        spec.centre,
        &ends,
    )?;
    let dirs: Vec<[f64; 3]> = spec.struts.iter().map(|s| s.dir).collect();
    let lay = node::layout(&dirs, spec.sides)?;
    let geoms = lay.scaled(spec.diameter);
    let net = net::assemble_net(
        spec.centre,
        spec.sides,
        spec.diameter,
        &geoms,
        &ends,
        &lay.connector,
    )?;
    finish(net, &ends, spec.sides, spec.tolerance)
}

fn check_common(
    diameter: f64,
    tolerance: f64,
    sides: usize,
    centre: [f64; 3],
    struts: &[StrutEnd],
) -> Result<(), CellError> {
    positive("diameter", diameter)?;
    positive("tolerance", tolerance)?;
    if !(MIN_SIDES..=MAX_SIDES).contains(&sides) {
        return Err(CellError::BadSides { sides });
    }
    for c in centre {
        if !c.is_finite() {
            return Err(CellError::BadParameter {
                name: "centre",
                value: c,
            });
        }
    }
    for s in struts {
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
    Ok(())
}

/// Tessellate a net and set its joint rings to their canonical positions.
fn finish(
    net: net::Net,
    ends: &[StrutEnd],
    sides: usize,
    tolerance: f64,
) -> Result<Cell, CellError> {
    let t = tess::tessellate(&net, tolerance)?;
    let mut mesh = t.mesh;
    place::place(&net, &mut mesh, &t.tri_params, &t.node_normals, tolerance);
    let mut ring_snap_mm: f64 = 0.0;
    for (s, ring) in t.rings.iter().enumerate() {
        if let (Some(ring), StrutEnd::Joint { at, diameter, .. }) = (ring, ends[s]) {
            let line = net.struts[s].line;
            let moved = tess::snap_ring(&mut mesh, ring, at, line, diameter, sides, tolerance);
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
        tubes: t.tubes,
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
    check_standalone(CellType::Bcc, size, diameter, sides)?;
    build(&standalone_struts(
        [0.0; 3],
        corner_distance(size),
        diameter,
        sides,
        tolerance,
    ))
}

/// The standalone cell of any type (`kinds` module doc); BCC is `standalone`.
pub fn standalone_of(
    kind: CellType,
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<Cell, CellError> {
    kinds::standalone(kind, size, diameter, sides, tolerance)
}

/// A standalone cell's size and diameter must lie in what its map covers.
pub(crate) fn check_standalone(
    kind: CellType,
    size: f64,
    diameter: f64,
    sides: usize,
) -> Result<(), CellError> {
    positive("size", size)?;
    if size > MAX_SIZE_MM {
        return Err(CellError::OutOfRange {
            what: "cell size (mm)",
            value: size,
            min: 0.0,
            max: MAX_SIZE_MM,
        });
    }
    let p = sides.clamp(MIN_SIDES, MAX_SIDES);
    let (_, map_max) = map::diameter_range_of(kind, size, p)?;
    // The standalone cell's own nodes (fewer struts at its corners) may need more room.
    let d_max = map_max.min(kinds::standalone_max_diameter(kind, p)? * size);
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
    Ok(())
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
        .map(|t| mesh.unit_normal(t))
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
