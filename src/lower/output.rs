//! The `output` block: the files a build writes, each named by a string whose extension
//! chooses the format. Paths stay as written; the driver resolves them against the spec's
//! folder or `-o DIR`.
//!
//! Invariant: every output path stays inside that folder (LANGUAGE.md `output`): it is
//! relative (no leading `/` or `\`, no drive like `C:`), no part of it is `..` (with `/`
//! and `\` both taken as separators, as Windows does), and it holds no control character —
//! so a spec from an untrusted source cannot make fglc overwrite a file elsewhere.

use super::table::{DENSITY, MESH, PREVIEW, REPORT, SKELETON};
use super::Lowerer;
use crate::diag::Diagnostic;
use crate::ir::{MeshFormat, Output};
use crate::syntax::ast::Block;
use std::path::PathBuf;

impl Lowerer {
    pub(super) fn output(&mut self, b: &Block, design: &str) -> Option<Output> {
        let keys = self.keys(b, &[]);
        let mut out = default_output(design);
        let mut ok = true;
        let mesh_ext = MeshFormat::ALL.map(MeshFormat::extension);
        for key in [
            MESH.name,
            REPORT.name,
            PREVIEW.name,
            SKELETON.name,
            DENSITY.name,
        ] {
            let Some(v) = keys.get(key) else { continue };
            let (allowed, example): (&[&str], &str) = match key {
                "mesh" => (&mesh_ext[..], "\"part.stl\""),
                "report" => (&["json"], "\"part.report.json\""),
                "preview" => (&["png"], "\"part.png\""),
                "skeleton" => (&["3mf"], "\"part.beams.3mf\""),
                _ => (&["vti"], "\"part.vti\""),
            };
            let Some(s) = self.string(v, key, example) else {
                ok = false;
                continue;
            };
            if let Some(problem) = outside(s) {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::path_outside",
                        format!("`{key}` must name a file inside the output folder"),
                    )
                    .with_label(v.span, problem)
                    .with_help(format!(
                        "outputs are written to the spec's folder, or to `-o DIR`: give a relative path without `..`, e.g. `{key} = {example}`"
                    )),
                );
                ok = false;
                continue;
            }
            let path = PathBuf::from(s);
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase());
            let valid_name = !s.trim().is_empty() && !s.ends_with('/') && !s.ends_with('\\');
            match ext {
                Some(e) if valid_name && allowed.contains(&e.as_str()) => match key {
                    "mesh" => {
                        out.mesh_format = MeshFormat::from_extension(&e).unwrap_or(MeshFormat::Stl);
                        out.mesh = path;
                    }
                    "report" => out.report = path,
                    "preview" => out.preview = Some(path),
                    "skeleton" => out.skeleton = Some(path),
                    _ => out.density = Some(path),
                },
                _ => {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::bad_extension",
                            format!(
                                "`{key}` must be a file name ending in {}",
                                allowed
                                    .iter()
                                    .map(|e| format!("`.{e}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                        .with_label(v.span, "the format is chosen by the extension")
                        .with_help(format!("for example `{key} = {example}`")),
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }
}

/// The outputs of a spec without an `output` block: `<design>.stl` and
/// `<design>.report.json` (LANGUAGE.md `output`).
pub(super) fn default_output(design: &str) -> Output {
    Output {
        mesh: PathBuf::from(format!("{design}.stl")),
        mesh_format: MeshFormat::Stl,
        report: PathBuf::from(format!("{design}.report.json")),
        preview: None,
        density: None,
        skeleton: None,
    }
}

/// Why `path` would leave the output folder, or `None` if it stays inside.
fn outside(path: &str) -> Option<&'static str> {
    if path.chars().any(crate::diag::is_control) {
        return Some("holds a control character");
    }
    let bytes = path.as_bytes();
    let drive = bytes.len() >= 2 && bytes[0].is_ascii_alphabetic() && bytes[1] == b':';
    if path.starts_with(['/', '\\']) || drive {
        return Some("an absolute path");
    }
    if path.split(['/', '\\']).any(|part| part == "..") {
        return Some("`..` leads out of the output folder");
    }
    None
}
