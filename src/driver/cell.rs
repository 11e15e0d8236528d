//! `fglc cell`: one standalone unit cell (LANGUAGE.md §2) of the named topology — BCC's node
//! at the centre with 8 struts to the corners, each closed by a flat cap; for the other
//! types every strut of the cell with a node wherever two or more meet (`cell::kinds`).
//! Prints D, volume fraction (volume / L³), triangles and the largest crease angle, and
//! writes the mesh if `-o` is given.

use super::output::Outputs;
use crate::cell;
use crate::diag::{Diagnostic, Failure};
use crate::ir::MeshFormat;
use std::path::Path;

pub fn cell(
    diameter: f64,
    kind: &str,
    size: f64,
    sides: usize,
    tolerance: Option<f64>,
    output: Option<&Path>,
    json: bool,
) -> Result<u8, Failure> {
    let Some(kind) = cell::CellType::from_name(kind) else {
        let names: Vec<&str> = cell::CellType::ALL.iter().map(|c| c.name()).collect();
        return Err(Failure::input(
            Diagnostic::error(
                "fgl::cell::unknown_cell",
                format!("there is no cell type `{kind}`"),
            )
            .with_help(format!("the supported cells are {}", names.join(", "))),
        ));
    };
    // Check the output's format and folder before spending time on geometry.
    let format = match output {
        Some(path) => {
            let f = mesh_format(path)?;
            Outputs::check(&[path.to_path_buf()])?;
            Some(f)
        }
        None => None,
    };
    let tol = tolerance.unwrap_or(size / 100.0);
    let c = cell::standalone_of(kind, size, diameter, sides, tol)
        .map_err(|e| Failure::input(e.to_diagnostic()))?;
    let s = c.summary(size, diameter);
    if let (Some(path), Some(format)) = (output, format) {
        let mut out = Outputs::new();
        out.stage(path, |w| crate::mesh::io::write_mesh(&c.mesh, format, w))?;
        out.commit()?;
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
    MeshFormat::of_path(path).ok_or_else(|| {
        Failure::input(
            Diagnostic::error(
                "fgl::cell::unknown_format",
                format!(
                    "cannot tell the mesh format of `{}` from its extension",
                    path.display()
                ),
            )
            .with_help("use a file name ending in .stl, .obj, .ply or .3mf"),
        )
    })
}
