//! Reading a spec file for any command: read (UTF-8, size-limited, regular files only),
//! parse, lower. Every command that takes a spec (`check`, `ir`, `optimize`, `build`,
//! `verify --spec`) goes through [`load_design`] or [`load_design_with_spans`], so they all
//! report the same diagnostics for the same file. The checks that need the cell map run in
//! `pipeline::run`.
//!
//! The meshes a spec names (`domain.body`, `mesh` regions) are read here, relative to the
//! spec's folder, welded, and checked to be valid bodies (`body::check`) before lowering,
//! which gets them as plain data: a missing or unreadable file, a file that is not a mesh
//! and a mesh that is not a closed, outward, self-intersection-free solid are each a spec
//! error on the path's span.

use super::io;
use crate::diag::{Diagnostic, Failure, SourceFile, Span};
use crate::ir::Design;
use crate::lower::{DesignSpans, Files};
use crate::mesh::Mesh;
use std::path::Path;

/// Read, parse and lower the spec at `path`. The returned `SourceFile` is what later
/// diagnostics (e.g. DFAM checks against the cell map) point into.
pub fn load_design(path: &Path) -> Result<(Design, SourceFile), Failure> {
    load_design_with_spans(path).map(|(d, _, s)| (d, s))
}

/// [`load_design`], also returning the spans of the values later checks label.
pub fn load_design_with_spans(path: &Path) -> Result<(Design, DesignSpans, SourceFile), Failure> {
    let src = load_source(path)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    match compile_in(&src, folder) {
        Ok((design, mut spans)) => {
            load_spans(&src, &mut spans);
            Ok((design, spans, src))
        }
        Err(diags) => Err(Failure::in_source(diags, src)),
    }
}

/// Parse `src`, read the meshes it names from `folder` (the spec's), and lower it.
pub fn compile_in(
    src: &SourceFile,
    folder: &Path,
) -> Result<(Design, DesignSpans), Vec<crate::diag::Diagnostic>> {
    let spec = crate::syntax::parse(&src.text)?;
    let mut files = Files::new();
    let mut diags = Vec::new();
    for (file, span) in crate::lower::referenced_files(&spec) {
        if files.contains_key(&file) {
            continue;
        }
        match read_body(&folder.join(&file), &file, span) {
            Ok(m) => {
                files.insert(file, m);
            }
            Err(d) => diags.push(d),
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    crate::lower::lower_with(&spec, &files)
}

/// Read the mesh file `file` (at `path`), weld it and check it is a valid body; errors
/// label `span` (the path in the spec).
fn read_body(path: &Path, file: &str, span: Span) -> Result<Mesh, Diagnostic> {
    let bytes = io::read_bytes(path).map_err(|f| {
        f.diagnostics
            .into_iter()
            .next()
            .unwrap_or_else(|| {
                Diagnostic::error("fgl::io::unreadable", format!("cannot read `{file}`"))
            })
            .with_label(span, "this file")
    })?;
    let mesh = crate::mesh::io::read_mesh(&bytes, file).map_err(|e| {
        Diagnostic::error(
            "fgl::body::not_a_mesh",
            format!("`{file}` is not a mesh fglc reads: {e}"),
        )
        .with_label(span, "this file")
        .with_help(
            "a body is a closed triangle mesh in mm: binary/ASCII STL, OBJ, PLY (ASCII or binary), OFF or 3MF, of the format its extension says",
        )
    })?;
    let mesh = crate::mesh::weld::weld(&mesh);
    crate::body::check::check_body(&mesh, file).map_err(|d| d.with_label(span, "this body"))?;
    Ok(mesh)
}

/// The `on` value of each `load NAME { ... }` block, for the checks after lowering that
/// point at a load (the source lowered, so it parses).
fn load_spans(src: &SourceFile, spans: &mut DesignSpans) {
    use crate::syntax::ast::Item;
    let Ok(ast) = crate::syntax::parse(&src.text) else {
        return;
    };
    for item in &ast.items {
        let Item::Block(b) = item else { continue };
        let Some(name) = b.name.as_ref().filter(|_| b.kind.name == "load") else {
            continue;
        };
        let on = b.items.iter().find_map(|i| match i {
            Item::Assign(a) if a.key.name == "on" => Some(a.value.span),
            _ => None,
        });
        spans
            .loads
            .entry(name.name.clone())
            .or_insert(on.unwrap_or(b.span));
    }
}

/// Read a spec file as a named source.
pub fn load_source(path: &Path) -> Result<SourceFile, Failure> {
    let text = io::read_text(path)?;
    Ok(SourceFile::new(path.display().to_string(), text))
}
