//! The verifier: a stage that trusts nothing but the mesh in front of it. It welds the
//! mesh by exact position, then checks that it is a closed, consistently and outwardly
//! oriented 2-manifold without degenerate or duplicate triangles and without
//! self-intersections, counts its components, measures its largest crease, and — given a
//! spec's DFAM limits — checks build volume, overhangs and pore size.
//!
//! Topology and intersection decisions are exact (`exact`, on `robust` predicates); the BVH
//! (`bvh`, obvhs) only narrows candidates. Each check is its own file in `checks/` with its
//! invariant in its doc comment. Work is parallel (rayon) over fixed blocks whose results
//! are combined in order, so the report does not depend on the thread count.

pub(crate) mod bvh;
pub(crate) mod checks;
pub(crate) mod exact;
pub(crate) mod topology;

/// The mesh-side overhang measure (downward area under the self-supporting angle), also
/// used on its own to state each cell type's overhang rule.
pub use checks::overhang::Overhang;
pub use checks::self_intersection::{
    SAMPLE as SELF_INTERSECTION_SAMPLE, SLAB_TRIANGLES as SELF_INTERSECTION_SLAB,
};

use crate::ir::Dfam;
use crate::mesh::Mesh;
use checks::*;
use serde::Serialize;

/// How many self-intersecting pairs are reported with coordinates.
pub const SI_EXAMPLES: usize = 5;

/// The report's `mesh` object (LANGUAGE.md §3), measured after welding.
pub use crate::mesh::MeshStats;

/// One DFAM limit's outcome: the report's `verify.dfam` entries.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DfamResult {
    pub limit: String,
    pub passed: bool,
    pub detail: String,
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

/// Verify a mesh, with the DFAM limits of a spec if given.
pub fn verify(input: &Mesh, dfam: Option<&Dfam>) -> Verification {
    // Borrowed when the input is already welded (a lattice is, by construction).
    let mesh = crate::mesh::weld::weld_cow(input);
    let topo = topology::Topology::new(&mesh);
    let boundary = boundary_edges::BoundaryEdges::check(&topo);
    let nm_edges = nonmanifold_edges::NonmanifoldEdges::check(&topo);
    let nm_vertices = nonmanifold_vertices::NonmanifoldVertices::check(&mesh, &topo);
    let orient = orientation::Orientation::check(&mesh, &topo);
    let mut comps = components::Components::check(&mesh, &topo);
    // The per-triangle labels are not reported: free them before the larger checks.
    comps.label = Vec::new();
    let crease = crease::Crease::check(&mesh, &topo);
    let euler = mesh.positions.len() as i64 - topo.edge_count() as i64
        + topo.regular.iter().filter(|&&r| r).count() as i64;
    drop(topo);
    let ExactChecks {
        degenerate,
        duplicates,
        outward,
        skip,
        si,
        volume_sign,
    } = exact_checks(&mesh);

    let watertight =
        boundary.edges.is_empty() && nm_edges.edges.is_empty() && nm_vertices.vertices.is_empty();
    let consistently_oriented = nm_edges.edges.is_empty() && orient.inconsistent_edges.is_empty();
    let is_outward = watertight && consistently_oriented && volume_sign > 0.0;
    let condition = if !nm_edges.edges.is_empty() || !nm_vertices.vertices.is_empty() {
        ShellCondition::Irregular
    } else if !orient.inconsistent_edges.is_empty() {
        ShellCondition::Manifold
    } else if !boundary.edges.is_empty() {
        ShellCondition::Oriented
    } else {
        ShellCondition::Closed
    };
    let bbox = mesh.bbox().unwrap_or([[0.0; 3]; 2]);
    let (dfam_results, dfam_not_checked) = match dfam {
        Some(d) => dfam_checks(&mesh, &skip, bbox, d, is_outward),
        None => (Vec::new(), Vec::new()),
    };
    let passed = is_outward
        && si.count == 0
        && degenerate.count() == 0
        && duplicates.copies.is_empty()
        && dfam_results.iter().all(|r| r.passed);
    let examples = si
        .sample
        .iter()
        .take(SI_EXAMPLES)
        .map(|&(a, b)| PairExample {
            triangles: [a, b],
            a: mesh.triangle_points(a as usize),
            b: mesh.triangle_points(b as usize),
        })
        .collect();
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
        },
        details: Details {
            condition,
            input_vertices: input.positions.len(),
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
        },
        self_intersection_sample: si.sample,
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
fn exact_checks(mesh: &Mesh) -> ExactChecks {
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
    let degenerate = degenerate::Degenerate::check(exact_mesh);
    let duplicates = duplicates::Duplicates::check(mesh);
    let outward = outward::Outward::check(mesh);
    let skip = degenerate.mask(mesh.triangles.len());
    let si = self_intersection::SelfIntersection::check(exact_mesh, &skip, &duplicates.copies);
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

/// The DFAM limits a mesh can show, as pure functions of the (welded) mesh and the limits.
/// `outward` says whether normals can be trusted to point out (overhang and pore checks
/// need that). Returns the results and, separately, the limits that cannot be measured on
/// a bare mesh (strut diameters: a mesh has no skeleton; `fglc build` checks them on the
/// lattice's diameters).
pub fn dfam_checks(
    mesh: &Mesh,
    skip: &[bool],
    bbox: [[f64; 3]; 2],
    dfam: &Dfam,
    outward: bool,
) -> (Vec<DfamResult>, Vec<String>) {
    let mut out = Vec::new();
    let mut not_checked = Vec::new();
    let needs_outward = |limit: &str| {
        DfamResult {
        limit: limit.into(),
        passed: false,
        detail: "cannot be checked: the mesh is not a closed surface oriented outward, so its normals do not say which side is outside".into(),
    }
    };
    if let Some(v) = dfam.build_volume {
        let c = build_volume::BuildVolume::check(bbox, v);
        out.push(DfamResult {
            limit: "build_volume".into(),
            passed: c.passed(),
            detail: c.detail(),
        });
    }
    if let Some(angle) = dfam.self_supporting_angle {
        out.push(if outward {
            let c = overhang::Overhang::check(mesh, dfam.build_direction.unit(), angle);
            DfamResult {
                limit: "self_supporting_angle".into(),
                passed: c.passed(),
                detail: c.detail(),
            }
        } else {
            needs_outward("self_supporting_angle")
        });
    }
    if let Some(pore) = dfam.min_pore {
        out.push(if outward {
            let c = min_pore::MinPore::check(mesh, skip, pore);
            DfamResult {
                limit: "min_pore".into(),
                passed: c.passed(),
                detail: c.detail(),
            }
        } else {
            needs_outward("min_pore")
        });
    }
    for (name, set) in [
        ("min_strut_diameter", dfam.min_strut_diameter.is_some()),
        ("max_strut_diameter", dfam.max_strut_diameter.is_some()),
    ] {
        if set {
            not_checked.push(format!(
                "{name}: a bare mesh has no strut skeleton to measure; `fglc build` checks it on the lattice's diameters"
            ));
        }
    }
    (out, not_checked)
}
