//! The verifier: a stage that trusts nothing but the mesh in front of it. It welds the
//! mesh by exact position, then checks that it is a closed, consistently and outwardly
//! oriented 2-manifold without degenerate or duplicate triangles and without
//! self-intersections, counts its components and how they nest (solids and cavities),
//! measures its largest crease, and — given a spec's DFAM limits — checks build volume,
//! overhangs, pore size, strut diameters and drainability. Given the lattice's skeleton
//! (`mesh::skeleton`, on the build path) the DFAM checks read struts from it: strut
//! angles and diameters, which surfaces belong to which strut and which struts share a
//! node. A bare mesh gets the checks it can show (`details.dfam_not_checked` lists the
//! others). Every failed check lists its first places (`Place`, at most [`PLACES`]).
//!
//! Topology and intersection decisions are exact (`exact`, on `robust` predicates); the BVH
//! (`bvh`, obvhs) only narrows candidates. Each check is its own file in `checks/` with its
//! invariant in its doc comment. Work is parallel (rayon) over fixed blocks whose results
//! are combined in order, so the report does not depend on the thread count.

pub(crate) mod bvh;
pub(crate) mod checks;
pub mod distance;
pub(crate) mod exact;
pub mod passes;
pub mod struts;
pub(crate) mod topology;

/// The mesh-side overhang measure (downward area under the self-supporting angle), also
/// used on its own to state each cell type's overhang rule.
pub use checks::overhang::Overhang;
pub use checks::self_intersection::{
    SAMPLE as SELF_INTERSECTION_SAMPLE, SLAB_TRIANGLES as SELF_INTERSECTION_SLAB,
};

use crate::ir::Dfam;
use crate::mesh::skeleton::Skeleton;
use crate::mesh::Mesh;
use checks::*;
use passes::{Pass, Passes, Progress};
use serde::Serialize;
use std::collections::BTreeMap;

/// How many self-intersecting pairs are reported with coordinates.
pub const SI_EXAMPLES: usize = 5;

/// How many places a failed check lists.
pub const PLACES: usize = 10;

/// Where a check found something, for a person or a tool to go and look. `at` is always
/// set; the rest as the check has it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Place {
    /// What is there: `edge`, `vertex`, `triangle`, `pair` (of triangles), `shell`,
    /// `strut`, `surface` (a region of triangles) or `gap` (between two struts).
    pub what: &'static str,
    /// A point of it, mm: an edge's midpoint, the vertex, a triangle's centroid, a shell's
    /// first vertex, a strut's midpoint, a region's centroid, a gap's midpoint.
    pub at: [f64; 3],
    /// Its defining points: an edge's or a strut's two ends, a gap's two closest points.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<[f64; 3]>,
    /// Triangle numbers (the file's order): on the edge, the triangle or pair, the
    /// shell's first, a region's first few, the gap's two.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub triangles: Vec<u32>,
    /// The measure there: a strut's angle (deg) or diameter (mm), a region's area (mm²),
    /// a gap's width (mm), the number of triangles on a non-manifold edge or of fans at a
    /// vertex.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
}

/// A limit as a person reads it: as written for ordinary sizes, in exponent form past
/// them (a limit of `1e300 mm` is not printed as 301 digits).
pub(crate) fn limit_text(x: f64) -> String {
    if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The report's `mesh` object (LANGUAGE.md §3), measured after welding.
pub use crate::mesh::MeshStats;

/// One DFAM limit's outcome: the report's `verify.dfam` entries (`limit`, `passed`,
/// `detail` are the contract; `places` is there when the check has places to show).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DfamResult {
    pub limit: String,
    pub passed: bool,
    pub detail: String,
    /// The first offending places (at most [`PLACES`] of each kind), for a failed limit.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub places: Vec<Place>,
}

impl DfamResult {
    /// The one line a summary shows for this limit (`fglc build` and `fglc verify` alike):
    /// the limit, `ok` or `FAILED`, and the measured detail.
    pub fn line(&self) -> String {
        format!(
            "dfam {:<22} {} — {}",
            self.limit,
            if self.passed { "ok" } else { "FAILED" },
            self.detail
        )
    }
}

/// The report's `verify` object (LANGUAGE.md §3); its field names are the contract.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    pub passed: bool,
    pub watertight: bool,
    pub consistently_oriented: bool,
    pub outward: bool,
    pub self_intersections: usize,
    pub components: usize,
    pub boundary_edges: usize,
    pub nonmanifold_edges: usize,
    pub nonmanifold_vertices: usize,
    pub degenerate_triangles: usize,
    pub max_crease_deg: f64,
    pub dfam: Vec<DfamResult>,
    /// Shells inside no other shell.
    pub solids: usize,
    /// Shells inside another closed shell.
    pub cavities: usize,
}

/// Where a surface stands in the lattice irregular < manifold < oriented < closed: each
/// level adds one property to the one below.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ShellCondition {
    /// Some edge has more than two triangles or some vertex more than one fan.
    Irregular,
    /// A 2-manifold (with or without boundary), not consistently oriented.
    Manifold,
    /// An oriented 2-manifold with boundary.
    Oriented,
    /// An oriented 2-manifold without boundary: the surface of a solid.
    Closed,
}

/// A self-intersecting pair with its coordinates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairExample {
    pub triangles: [u32; 2],
    pub a: [[f64; 3]; 3],
    pub b: [[f64; 3]; 3],
}

/// What the verifier found beyond the contract's keys, for people and tools that want
/// to know where the problems are.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Details {
    pub condition: ShellCondition,
    /// Vertices in the file, before welding.
    pub input_vertices: usize,
    pub components_by_vertex: usize,
    /// V − E + F; for a closed orientable surface of c components and total genus g it is
    /// 2c − 2g (a cube with a tunnel: 0).
    pub euler_characteristic: i64,
    pub inconsistent_edges: usize,
    pub duplicate_triangles: usize,
    pub zero_area_triangles: usize,
    pub repeated_index_triangles: usize,
    pub signed_volume_mm3: f64,
    pub self_intersection_examples: Vec<PairExample>,
    /// The edge of the largest crease, as its two end points.
    pub max_crease_edge: Option<[[f64; 3]; 2]>,
    /// DFAM limits in the spec that a bare mesh cannot show, with the reason.
    pub dfam_not_checked: Vec<String>,
    /// For each check that found something, its first places (at most [`PLACES`]), by the
    /// name of the report key: `boundary_edges`, `nonmanifold_edges`,
    /// `nonmanifold_vertices`, `inconsistent_edges`, `degenerate_triangles`,
    /// `duplicate_triangles`, `self_intersections`, `cavities`, and `solids` when there is
    /// more than one. DFAM limits keep theirs in their `verify.dfam` entry.
    pub places: BTreeMap<&'static str, Vec<Place>>,
}

/// Everything `verify` measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    pub mesh: MeshStats,
    pub verify: Report,
    pub details: Details,
    /// The lowest intersecting pairs (`checks::self_intersection::SAMPLE` of them at
    /// most), ascending; `verify.self_intersections` counts them all. Not serialised.
    #[serde(skip)]
    pub self_intersection_sample: Vec<(u32, u32)>,
}

/// Verify a mesh, with the DFAM limits of a spec if given (a bare mesh: no skeleton).
pub fn verify(input: &Mesh, dfam: Option<&Dfam>) -> Verification {
    verify_with(input, dfam, None)
}

/// Verify a mesh with the DFAM limits of a spec, reading struts from the lattice's
/// skeleton when it is given (the build path).
pub fn verify_with(input: &Mesh, dfam: Option<&Dfam>, skeleton: Option<&Skeleton>) -> Verification {
    verify_reporting(input, dfam, skeleton, None)
}

/// [`verify_with`], telling `sink` how far it is: `(done, total, pass)` in the units of
/// [`passes::Passes`] (triangles through each check pass). The result is the same with
/// or without a sink.
pub fn verify_reporting(
    input: &Mesh,
    dfam: Option<&Dfam>,
    skeleton: Option<&Skeleton>,
    sink: Option<crate::progress::Sink>,
) -> Verification {
    verify_metered(input, input.positions.len(), dfam, skeleton, sink)
}

/// Verify a mesh read welded (`mesh::io::read_mesh_welded`) whose file held
/// `input_vertices` vertices: the same answer as `verify` of the mesh as read, without
/// holding the unwelded copy; `sink` as for [`verify_reporting`].
pub fn verify_welded(
    mesh: &Mesh,
    input_vertices: usize,
    dfam: Option<&Dfam>,
    sink: Option<crate::progress::Sink>,
) -> Verification {
    verify_metered(mesh, input_vertices, dfam, None, sink)
}

fn verify_metered(
    input: &Mesh,
    input_vertices: usize,
    dfam: Option<&Dfam>,
    skeleton: Option<&Skeleton>,
    sink: Option<crate::progress::Sink>,
) -> Verification {
    let passes = Passes::of(input, dfam, skeleton);
    let meter = crate::progress::Meter::new(passes.total(), sink);
    let v = verify_passes(
        input,
        input_vertices,
        dfam,
        skeleton,
        &Progress::new(&passes, &meter),
    );
    meter.finish();
    v
}

fn verify_passes(
    input: &Mesh,
    input_vertices: usize,
    dfam: Option<&Dfam>,
    skeleton: Option<&Skeleton>,
    progress: &Progress,
) -> Verification {
    progress.start(Pass::Weld);
    // Borrowed when the input is already welded (a lattice is, by construction).
    let sorted = progress.share(Pass::Weld, input.positions.len() as u64);
    let mesh = crate::mesh::weld::weld_cow_counted(input, &|v| sorted.add(v));
    progress.start(Pass::Table);
    let topo = topology::Topology::new(&mesh);
    progress.start(Pass::Edges);
    let boundary = boundary_edges::BoundaryEdges::check(&topo);
    let nm_edges = nonmanifold_edges::NonmanifoldEdges::check(&topo);
    progress.start(Pass::Fans);
    let nm_vertices = nonmanifold_vertices::NonmanifoldVertices::check(&mesh, &topo);
    progress.start(Pass::Orientation);
    let orient = orientation::Orientation::check(&mesh, &topo);
    progress.start(Pass::Components);
    let mut comps = components::Components::check(&mesh, &topo);
    progress.start(Pass::Shells);
    let shells = shells::Shells::check(&mesh, &topo, &comps.label);
    // The per-triangle labels are not reported: free them before the larger checks.
    comps.label = Vec::new();
    progress.start(Pass::Creases);
    let crease = crease::Crease::check(&mesh, &topo);
    let euler = mesh.positions.len() as i64 - topo.edge_count() as i64
        + topo.regular.iter().filter(|&&r| r).count() as i64;
    let mut places = topology_places(&mesh, &topo, &boundary, &nm_edges, &orient, &nm_vertices);
    drop(topo);
    let ExactChecks {
        degenerate,
        duplicates,
        outward,
        skip,
        si,
        volume_sign,
    } = exact_checks(&mesh, progress);

    let watertight =
        boundary.edges.is_empty() && nm_edges.edges.is_empty() && nm_vertices.vertices.is_empty();
    let consistently_oriented = nm_edges.edges.is_empty() && orient.inconsistent_edges.is_empty();
    let is_outward = watertight && consistently_oriented && volume_sign > 0.0;
    let condition = ShellCondition::of(&boundary, &nm_edges, &nm_vertices, &orient);
    let bbox = mesh.bbox().unwrap_or([[0.0; 3]; 2]);
    let (dfam_results, dfam_not_checked) = match dfam {
        Some(d) => dfam_checks(
            &DfamInput {
                mesh: &mesh,
                skip: &skip,
                bbox,
                outward: is_outward,
                skeleton,
                shells: &shells,
            },
            d,
            progress,
        ),
        None => (Vec::new(), Vec::new()),
    };
    let passed = is_outward
        && si.count == 0
        && degenerate.count() == 0
        && duplicates.copies.is_empty()
        && dfam_results.iter().all(|r| r.passed);
    let examples = PairExample::first(&mesh, &si.sample);
    triangle_places(&mesh, &degenerate, &duplicates, &si, &shells, &mut places);
    let area = crate::mesh::stats::area_in_blocks(&mesh);
    Verification {
        mesh: MeshStats {
            vertices: mesh.positions.len(),
            triangles: mesh.triangles.len(),
            volume_mm3: outward.signed_volume,
            area_mm2: area,
            bbox_mm: bbox,
        },
        verify: Report {
            passed,
            watertight,
            consistently_oriented,
            outward: is_outward,
            self_intersections: si.count,
            components: comps.by_edge,
            boundary_edges: boundary.edges.len(),
            nonmanifold_edges: nm_edges.edges.len(),
            nonmanifold_vertices: nm_vertices.vertices.len(),
            degenerate_triangles: degenerate.count(),
            max_crease_deg: crease.max_deg,
            dfam: dfam_results,
            solids: shells.solids,
            cavities: shells.cavities,
        },
        details: Details {
            condition,
            input_vertices,
            components_by_vertex: comps.by_vertex,
            euler_characteristic: euler,
            inconsistent_edges: orient.inconsistent_edges.len(),
            duplicate_triangles: duplicates.copies.len(),
            zero_area_triangles: degenerate.zero_area.len(),
            repeated_index_triangles: degenerate.repeated_index.len(),
            signed_volume_mm3: outward.signed_volume,
            self_intersection_examples: examples,
            max_crease_edge: crease
                .at
                .map(|[a, b]| [mesh.positions[a as usize], mesh.positions[b as usize]]),
            dfam_not_checked,
            places,
        },
        self_intersection_sample: si.sample,
    }
}

impl ShellCondition {
    fn of(
        boundary: &boundary_edges::BoundaryEdges,
        nm_edges: &nonmanifold_edges::NonmanifoldEdges,
        nm_vertices: &nonmanifold_vertices::NonmanifoldVertices,
        orient: &orientation::Orientation,
    ) -> ShellCondition {
        if !nm_edges.edges.is_empty() || !nm_vertices.vertices.is_empty() {
            ShellCondition::Irregular
        } else if !orient.inconsistent_edges.is_empty() {
            ShellCondition::Manifold
        } else if !boundary.edges.is_empty() {
            ShellCondition::Oriented
        } else {
            ShellCondition::Closed
        }
    }
}

impl PairExample {
    /// The first [`SI_EXAMPLES`] of the (ascending) intersecting pairs, with coordinates.
    fn first(mesh: &Mesh, sample: &[(u32, u32)]) -> Vec<PairExample> {
        sample
            .iter()
            .take(SI_EXAMPLES)
            .map(|&(a, b)| PairExample {
                triangles: [a, b],
                a: mesh.triangle_points(a as usize),
                b: mesh.triangle_points(b as usize),
            })
            .collect()
    }
}

/// Records `list` under `key` unless it is empty (a check that found nothing has no entry).
fn put_places(
    places: &mut BTreeMap<&'static str, Vec<Place>>,
    key: &'static str,
    list: Vec<Place>,
) {
    if !list.is_empty() {
        places.insert(key, list);
    }
}

/// The first places of each topological finding (edges and vertices), by report key.
fn topology_places(
    mesh: &Mesh,
    topo: &topology::Topology,
    boundary: &boundary_edges::BoundaryEdges,
    nm_edges: &nonmanifold_edges::NonmanifoldEdges,
    orient: &orientation::Orientation,
    nm_vertices: &nonmanifold_vertices::NonmanifoldVertices,
) -> BTreeMap<&'static str, Vec<Place>> {
    let mut places = BTreeMap::new();
    let edge_place = |e: [u32; 2], value: Option<f64>| {
        let (p, q) = (mesh.positions[e[0] as usize], mesh.positions[e[1] as usize]);
        Place {
            what: "edge",
            at: [0, 1, 2].map(|k| 0.5 * (p[k] + q[k])),
            points: vec![p, q],
            triangles: topo.edge_triangles(e),
            value,
        }
    };
    let mut put = |key: &'static str, list: Vec<Place>| put_places(&mut places, key, list);
    put(
        "boundary_edges",
        boundary
            .edges
            .iter()
            .take(PLACES)
            .map(|&e| edge_place(e, None))
            .collect(),
    );
    put(
        "nonmanifold_edges",
        nm_edges
            .edges
            .iter()
            .take(PLACES)
            .map(|&(e, n)| edge_place(e, Some(n as f64)))
            .collect(),
    );
    put(
        "inconsistent_edges",
        orient
            .inconsistent_edges
            .iter()
            .take(PLACES)
            .map(|&e| edge_place(e, None))
            .collect(),
    );
    put(
        "nonmanifold_vertices",
        nm_vertices
            .vertices
            .iter()
            .take(PLACES)
            .map(|&(v, n)| Place {
                what: "vertex",
                at: mesh.positions[v as usize],
                points: Vec::new(),
                triangles: Vec::new(),
                value: Some(n as f64),
            })
            .collect(),
    );
    places
}

/// Adds the first places of the triangle findings (degenerate, duplicate and
/// self-intersecting triangles, cavities, extra solids) to `places`.
fn triangle_places(
    mesh: &Mesh,
    degenerate: &degenerate::Degenerate,
    duplicates: &duplicates::Duplicates,
    si: &self_intersection::SelfIntersection,
    shells: &shells::Shells,
    places: &mut BTreeMap<&'static str, Vec<Place>>,
) {
    let centroid = |t: u32| {
        let p = mesh.triangle_points(t as usize);
        [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0)
    };
    let triangle_place = |what: &'static str, ts: Vec<u32>| Place {
        what,
        at: centroid(ts[0]),
        points: Vec::new(),
        triangles: ts,
        value: None,
    };
    let mut degenerate_ids: Vec<u32> = degenerate
        .repeated_index
        .iter()
        .chain(&degenerate.zero_area)
        .copied()
        .collect();
    degenerate_ids.sort_unstable();
    let mut put = |key: &'static str, list: Vec<Place>| put_places(places, key, list);
    put(
        "degenerate_triangles",
        degenerate_ids
            .iter()
            .take(PLACES)
            .map(|&t| triangle_place("triangle", vec![t]))
            .collect(),
    );
    put(
        "duplicate_triangles",
        duplicates
            .copies
            .iter()
            .take(PLACES)
            .map(|&(a, b)| triangle_place("pair", vec![a, b]))
            .collect(),
    );
    put(
        "self_intersections",
        si.sample
            .iter()
            .take(PLACES)
            .map(|&(a, b)| triangle_place("pair", vec![a, b]))
            .collect(),
    );
    put("cavities", shells.places(true));
    if shells.solids > 1 {
        put("solids", shells.places(false));
    }
}

/// The checks decided with exact predicates, and those that share their inputs.
struct ExactChecks {
    degenerate: degenerate::Degenerate,
    duplicates: duplicates::Duplicates,
    outward: outward::Outward,
    /// Triangles left out of the intersection and pore tests (degenerate ones).
    skip: Vec<bool>,
    si: self_intersection::SelfIntersection,
    /// The signed volume whose sign decides `outward`.
    volume_sign: f64,
}

/// Degenerate, duplicate and self-intersecting triangles and the volume's sign. The exact
/// decisions run on a copy scaled by a power of two into the predicates' range when the
/// mesh is outside it (exact: the signs do not change). Readers refuse meshes that no
/// such scaling serves; for others (not from a file) the largest coordinates are brought
/// into range, so nothing overflows.
fn exact_checks(mesh: &Mesh, progress: &Progress) -> ExactChecks {
    let scaled = match crate::mesh::predicate_scale(&mesh.positions) {
        Ok(0) => None,
        Ok(s) => Some(s),
        Err((_, emax)) => Some(crate::mesh::PREDICATE_EXPONENTS.1 - emax),
    }
    .map(|s| Mesh {
        positions: crate::mesh::scaled_by_power_of_two(&mesh.positions, s),
        triangles: mesh.triangles.clone(),
    });
    let exact_mesh: &Mesh = scaled.as_ref().unwrap_or(mesh);
    progress.start(Pass::Degenerate);
    let degenerate = degenerate::Degenerate::check(exact_mesh);
    progress.start(Pass::Duplicates);
    let duplicates = duplicates::Duplicates::check(mesh);
    progress.start(Pass::Volume);
    let outward = outward::Outward::check(mesh);
    let skip = degenerate.mask(mesh.triangles.len());
    progress.start(Pass::SelfIntersection);
    let si = self_intersection::SelfIntersection::check_metered(
        exact_mesh,
        &skip,
        &duplicates.copies,
        progress.units(Pass::SelfIntersection),
    );
    // The sign of the volume decides `outward`: on the scaled copy too, where the
    // original's volume would overflow or underflow (it is still what is reported).
    let volume_sign = match &scaled {
        Some(m) => outward::Outward::check(m).signed_volume,
        None => outward.signed_volume,
    };
    ExactChecks {
        degenerate,
        duplicates,
        outward,
        skip,
        si,
        volume_sign,
    }
}

/// The self-intersection test alone on `mesh` (welded, degenerate triangles left out,
/// duplicates grouped, as `verify` runs it) with slabs of about `per_slab` triangles:
/// the count and the lowest pairs. Tests show with it that the slabs change nothing;
/// the benchmark times it.
pub fn self_intersections_tiled(mesh: &Mesh, per_slab: usize) -> (usize, Vec<(u32, u32)>) {
    let mesh = crate::mesh::weld::weld_cow(mesh);
    let degenerate = degenerate::Degenerate::check(&mesh);
    let skip = degenerate.mask(mesh.triangles.len());
    let copies = duplicates::Duplicates::check(&mesh).copies;
    let si = self_intersection::SelfIntersection::check_tiled(&mesh, &skip, &copies, per_slab);
    (si.count, si.sample)
}

/// What the DFAM checks read besides the limits.
pub struct DfamInput<'a> {
    /// The welded mesh.
    pub mesh: &'a Mesh,
    /// Triangles left out (degenerate ones).
    pub skip: &'a [bool],
    pub bbox: [[f64; 3]; 2],
    /// Whether the normals can be trusted to point out (closed, oriented, outward): the
    /// overhang and pore checks need that.
    pub outward: bool,
    /// The lattice's skeleton (the build path), or `None` for a bare mesh.
    pub skeleton: Option<&'a Skeleton>,
    pub shells: &'a shells::Shells,
}

/// The DFAM limits, as pure functions of the (welded) mesh, the skeleton if there is one,
/// and the limits. Returns the results and, separately, the limits (or parts of them) that
/// cannot be measured without a skeleton.
pub fn dfam_checks(
    input: &DfamInput,
    dfam: &Dfam,
    progress: &Progress,
) -> (Vec<DfamResult>, Vec<String>) {
    let mut out = Vec::new();
    let mut not_checked = Vec::new();
    let needs_outward = |limit: &str| {
        DfamResult {
        limit: limit.into(),
        passed: false,
        detail: "cannot be checked: the mesh is not a closed surface oriented outward, so its normals do not say which side is outside".into(),
        places: Vec::new(),
    }
    };
    let struts = input.skeleton.map(struts::Struts::new);
    if let Some(v) = dfam.build_volume {
        let c = build_volume::BuildVolume::check(input.bbox, v);
        out.push(DfamResult {
            limit: "build_volume".into(),
            passed: c.passed(),
            detail: c.detail(),
            places: Vec::new(),
        });
    }
    if let Some(angle) = dfam.self_supporting_angle {
        progress.start(Pass::Overhang);
        out.push(if input.outward {
            let c = overhang::SelfSupporting::check(
                input.mesh,
                input.skip,
                dfam.build_direction.unit(),
                angle,
                struts.as_ref(),
            );
            DfamResult {
                limit: "self_supporting_angle".into(),
                passed: c.passed(),
                detail: c.detail(),
                places: if c.passed() { Vec::new() } else { c.places() },
            }
        } else {
            needs_outward("self_supporting_angle")
        });
        if struts.is_none() {
            not_checked.push(
                "self_supporting_angle (strut angles): a bare mesh has no strut skeleton; its downward surface is checked".into(),
            );
        }
    }
    if let Some(pore) = dfam.min_pore {
        progress.start(Pass::MinPore);
        match &struts {
            Some(st) => out.push(if input.outward {
                let measured = progress.share(Pass::MinPore, st.strut_count() as u64);
                let c = min_pore::MinPore::check(input.mesh, input.skip, st, pore, &|n| {
                    measured.add(n)
                });
                DfamResult {
                    limit: "min_pore".into(),
                    passed: c.passed(),
                    detail: c.detail(),
                    places: c.places(),
                }
            } else {
                needs_outward("min_pore")
            }),
            None => not_checked.push(
                "min_pore: a bare mesh does not say which surfaces belong to which strut, nor which struts share a node; `fglc build` checks it on the lattice's skeleton".into(),
            ),
        }
    }
    for (name, limit, minimum) in [
        ("min_strut_diameter", dfam.min_strut_diameter, true),
        ("max_strut_diameter", dfam.max_strut_diameter, false),
    ] {
        let Some(limit) = limit else { continue };
        match &struts {
            Some(st) => {
                let c = strut_diameter::StrutDiameters::check(st, limit, minimum);
                out.push(DfamResult {
                    limit: name.into(),
                    passed: c.passed(),
                    detail: c.detail(),
                    places: c.places(),
                });
            }
            None => not_checked.push(format!(
                "{name}: a bare mesh has no strut skeleton to measure; `fglc build` checks it on the lattice's diameters"
            )),
        }
    }
    if dfam.drainable {
        let s = input.shells;
        out.push(DfamResult {
            limit: "drainable".into(),
            passed: s.cavities == 0,
            detail: if s.cavities == 0 {
                "no enclosed cavity".into()
            } else {
                format!(
                    "{} enclosed cavities hold powder or resin that cannot drain",
                    s.cavities
                )
            },
            places: s.places(true),
        });
    }
    (out, not_checked)
}
