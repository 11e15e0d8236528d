//! `fglc verify MESH [--spec SPEC] [--json]`: read any mesh file, verify it, print a
//! readable summary (or `{ "mesh", "verify", "details" }` as JSON), and exit 0 when it
//! passes, 1 when it fails, 2 when the input cannot be read. On a terminal, stderr shows
//! the verifier's progress as `fglc build` does (`super::progress`).

use super::progress::Bars;
use crate::diag::{Diagnostic, Failure};
use crate::mesh::io::read_mesh_welded;
use crate::pipeline::{Observer, Stage};
use crate::verify::{verify_welded, Verification};
use std::fmt::Write as _;
use std::path::Path;

pub fn verify(mesh_path: &Path, spec: Option<&Path>, json: bool) -> Result<u8, Failure> {
    let dfam = match spec {
        Some(spec) => Some(load_dfam(spec)?),
        None => None,
    };
    let bars = Bars::new(false);
    let name = mesh_path.display().to_string();
    bars.progress(Stage::Verify, 0, 0, &format!("reading {name}"));
    let bytes = super::io::read_bytes(mesh_path)?;
    // Welded as it is read: the unwelded mesh is never held beside the verifier's data.
    let (mesh, input_vertices) = read_mesh_welded(&bytes, &name).map_err(|e| {
        Failure::input(
            Diagnostic::error(
                "fgl::mesh::unreadable",
                format!("cannot read mesh `{name}`: {e}"),
            )
            .with_help(
                "fglc reads binary/ASCII STL, OBJ, PLY (ASCII or binary), OFF and 3MF; \
                     is the file complete and of the format its extension says?",
            ),
        )
    })?;
    drop(bytes);
    let sink = |done: u64, total: u64, pass: &str| bars.progress(Stage::Verify, done, total, pass);
    let v = verify_welded(&mesh, input_vertices, dfam.as_ref(), Some(&sink));
    bars.finished(Stage::Verify);
    let text = if json {
        let mut s =
            serde_json::to_string_pretty(&v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    } else {
        summary(&name, &v)
    };
    print!("{text}");
    Ok(if v.verify.passed { 0 } else { 1 })
}

/// The spec's DFAM limits (`--spec`): the whole spec is loaded and checked, so a spec
/// error is reported as such (exit 2) before any mesh is read.
fn load_dfam(spec: &Path) -> Result<crate::ir::Dfam, Failure> {
    let (design, _source) = super::spec::load_design(spec)?;
    Ok(design.dfam)
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "NO"
    }
}

fn summary(name: &str, v: &Verification) -> String {
    let m = &v.mesh;
    let r = &v.verify;
    let d = &v.details;
    let mut s = String::new();
    let _ = writeln!(s, "{name}: {}", if r.passed { "PASSED" } else { "FAILED" });
    let _ = writeln!(
        s,
        "  mesh        {} vertices ({} before welding), {} triangles",
        m.vertices, d.input_vertices, m.triangles
    );
    let _ = writeln!(
        s,
        "  size        bbox [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}] mm, area {:.6} mm2, volume {:.6} mm3",
        m.bbox_mm[0][0], m.bbox_mm[0][1], m.bbox_mm[0][2], m.bbox_mm[1][0], m.bbox_mm[1][1], m.bbox_mm[1][2],
        m.area_mm2, m.volume_mm3
    );
    let cond = format!("{:?}", d.condition).to_lowercase();
    let _ = writeln!(
        s,
        "  surface     {cond} (irregular < manifold < oriented < closed)"
    );
    let _ = writeln!(
        s,
        "  watertight  {}   boundary edges {}, non-manifold edges {}, non-manifold vertices {}",
        yes(r.watertight),
        r.boundary_edges,
        r.nonmanifold_edges,
        r.nonmanifold_vertices
    );
    let _ = writeln!(
        s,
        "  oriented    {}   inconsistent edges {}",
        yes(r.consistently_oriented),
        d.inconsistent_edges
    );
    let _ = writeln!(s, "  outward     {}", yes(r.outward));
    let _ = writeln!(
        s,
        "  degenerate  {} triangles ({} zero-area, {} repeated vertex), {} duplicate triangles",
        r.degenerate_triangles,
        d.zero_area_triangles,
        d.repeated_index_triangles,
        d.duplicate_triangles
    );
    let _ = writeln!(s, "  self-intersecting pairs {}", r.self_intersections);
    for e in &d.self_intersection_examples {
        let _ = writeln!(
            s,
            "    triangles {} and {}: {:?} / {:?}",
            e.triangles[0], e.triangles[1], e.a, e.b
        );
    }
    let _ = writeln!(
        s,
        "  components  {} by edges, {} by vertices",
        r.components, d.components_by_vertex
    );
    let _ = writeln!(s, "  max crease  {:.3} deg", r.max_crease_deg);
    for f in &r.dfam {
        let _ = writeln!(s, "  {}", f.line());
    }
    for n in &d.dfam_not_checked {
        let _ = writeln!(s, "  dfam not checked: {n}");
    }
    s
}
