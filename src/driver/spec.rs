//! Reading a spec file for any command: read (UTF-8, size-limited, regular files only),
//! parse, lower. Every command that takes a spec (`check`, `ir`, `optimize`, `build`,
//! `verify --spec`) goes through [`load_design`] or [`load_design_with_spans`], so they all
//! report the same diagnostics for the same file. The checks that need the cell map run in
//! `pipeline::run`.

use super::io;
use crate::diag::{Failure, SourceFile};
use crate::ir::Design;
use crate::lower::DesignSpans;
use std::path::Path;

/// Read, parse and lower the spec at `path`. The returned `SourceFile` is what later
/// diagnostics (e.g. DFAM checks against the cell map) point into.
pub fn load_design(path: &Path) -> Result<(Design, SourceFile), Failure> {
    load_design_with_spans(path).map(|(d, _, s)| (d, s))
}

/// [`load_design`], also returning the spans of the values later checks label.
pub fn load_design_with_spans(path: &Path) -> Result<(Design, DesignSpans, SourceFile), Failure> {
    let src = load_source(path)?;
    match crate::lower::compile_with_spans(&src) {
        Ok((design, mut spans)) => {
            load_spans(&src, &mut spans);
            Ok((design, spans, src))
        }
        Err(diags) => Err(Failure::in_source(diags, src)),
    }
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
