//! Whether a mesh can be a body (a design space, or a `mesh` region): the verifier decides,
//! and a mesh that is empty, not closed, not consistently oriented, inside out or
//! self-intersecting is refused with one diagnostic that names the file and lists every
//! problem found, with where the first self-intersection is.

use crate::diag::Diagnostic;
use crate::mesh::Mesh;
use crate::verify;

/// Check `mesh` (read from `file`) as a body.
pub fn check_body(mesh: &Mesh, file: &str) -> Result<(), Diagnostic> {
    if mesh.triangles.is_empty() {
        return Err(Diagnostic::error(
            "fgl::body::empty",
            format!("the body `{file}` has no triangles"),
        )
        .with_help("a body is a closed triangle mesh of the part's design space, in mm"));
    }
    let v = verify::verify(mesh, None);
    let r = &v.verify;
    let mut found = Vec::new();
    if r.boundary_edges > 0 {
        found.push(format!(
            "not closed: {} boundary edge(s) (edges of one triangle)",
            r.boundary_edges
        ));
    }
    if r.nonmanifold_edges > 0 {
        found.push(format!(
            "{} non-manifold edge(s) (edges of three or more triangles)",
            r.nonmanifold_edges
        ));
    }
    if r.nonmanifold_vertices > 0 {
        found.push(format!(
            "{} non-manifold vertex(es) (surfaces touching at a point)",
            r.nonmanifold_vertices
        ));
    }
    if v.details.inconsistent_edges > 0 {
        found.push(format!(
            "not consistently oriented: {} edge(s) traversed the same way by both triangles",
            v.details.inconsistent_edges
        ));
    }
    if r.watertight && r.consistently_oriented && v.details.signed_volume_mm3 <= 0.0 {
        found.push(format!(
            "inside out: its triangles face inward (signed volume {:.6} mm³)",
            v.details.signed_volume_mm3
        ));
    }
    if r.self_intersections > 0 {
        let at = v
            .details
            .self_intersection_examples
            .first()
            .map(|e| {
                let c =
                    e.a.iter()
                        .fold([0.0; 3], |s, p| [s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
                format!(
                    ", the first near ({:.4}, {:.4}, {:.4})",
                    c[0] / 3.0,
                    c[1] / 3.0,
                    c[2] / 3.0
                )
            })
            .unwrap_or_default();
        found.push(format!(
            "self-intersecting: {} pair(s) of triangles cross{at}",
            r.self_intersections
        ));
    }
    if found.is_empty() {
        return Ok(());
    }
    Err(Diagnostic::error(
        "fgl::body::invalid",
        format!("the body `{file}` is not a valid solid: {}", found.join("; ")),
    )
    .with_help(format!(
        "`fglc verify {file}` shows the details; a body must be a closed, consistently and outwardly oriented mesh without self-intersections"
    )))
}
