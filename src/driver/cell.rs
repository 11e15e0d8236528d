//! `fglc cell`: one standalone BCC unit cell (LANGUAGE.md §2) — node at the centre, 8 struts
//! to the corners, each closed by a flat cap; prints D, volume fraction (volume / L³),
//! triangles and the largest crease angle, and writes the mesh if `-o` is given.

use crate::cell;
use crate::diag::{Diagnostic, Failure};
use crate::ir::MeshFormat;
use std::path::Path;

pub fn cell(
    diameter: f64,
    size: f64,
    sides: usize,
    tolerance: Option<f64>,
    output: Option<&Path>,
    json: bool,
) -> Result<u8, Failure> {
    // Check the output's format before spending time on geometry.
    let format = match output {
        Some(path) => Some(mesh_format(path)?),
        None => None,
    };
    let tol = tolerance.unwrap_or_else(|| crate::ir::default_tolerance(size));
    let c = cell::standalone(size, diameter, sides, tol)
        .map_err(|e| Failure::input(e.to_diagnostic()))?;
    let s = c.summary(size, diameter);
    if let (Some(path), Some(format)) = (output, format) {
        super::io::write_atomic(path, |w| crate::mesh::io::write_mesh(&c.mesh, format, w))?;
    }
    if json {
        let v = serde_json::json!({
            "diameter_mm": s.diameter_mm,
            "volume_fraction": s.volume_fraction,
            "triangles": s.triangles,
            "max_crease_deg": s.max_crease_deg,
        });
        println!("{v}");
    } else {
        println!("diameter        {} mm", s.diameter_mm);
        println!("volume fraction {:.6}", s.volume_fraction);
        println!("triangles       {}", s.triangles);
        println!(
            "max crease      {:.2} deg (cap rims, sharp by design, excluded)",
            s.max_crease_deg
        );
    }
    Ok(0)
}

/// The mesh format from the output file's extension (LANGUAGE.md §1: STL is binary).
fn mesh_format(path: &Path) -> Result<MeshFormat, Failure> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("stl") => Ok(MeshFormat::Stl),
        Some("obj") => Ok(MeshFormat::Obj),
        Some("ply") => Ok(MeshFormat::Ply),
        Some("3mf") => Ok(MeshFormat::ThreeMf),
        _ => Err(Failure::input(
            Diagnostic::error(
                "fgl::cell::unknown_format",
                format!(
                    "cannot tell the mesh format of `{}` from its extension",
                    path.display()
                ),
            )
            .with_help("use a file name ending in .stl, .obj, .ply or .3mf"),
        )),
    }
}
