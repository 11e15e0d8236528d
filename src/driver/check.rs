//! `fglc check`, `fglc ir`, `fglc fmt`: the front end's commands.

use super::io::write_atomic;
use super::spec::{load_design, load_source};
use crate::diag::Failure;
use std::path::Path;

/// Parse and check; exit 0 when the spec is valid, else the diagnostics (exit 2).
pub fn check(spec: &Path) -> Result<u8, Failure> {
    let (design, _) = load_design(spec)?;
    let g = design.grid;
    println!(
        "{}: ok — design `{}`, {} x {} x {} voxels, {} support(s), {} load(s)",
        spec.display(),
        design.name,
        g.nx,
        g.ny,
        g.nz,
        design.supports.len(),
        design.loads.len()
    );
    Ok(0)
}

/// Print the lowered IR as stable text.
pub fn ir(spec: &Path) -> Result<u8, Failure> {
    let (design, _) = load_design(spec)?;
    print!("{design}");
    Ok(0)
}

/// Rewrite a spec in canonical layout. With `check`, write nothing and exit 1 if the file
/// is not canonical. A file that does not parse is an input error (exit 2), and is never
/// rewritten.
pub fn fmt(spec: &Path, check: bool) -> Result<u8, Failure> {
    let src = load_source(spec)?;
    let ast = crate::syntax::parse(&src.text).map_err(|d| Failure::in_source(d, src.clone()))?;
    let formatted = crate::syntax::format::format(&ast, &src.text);
    if formatted == *src.text {
        return Ok(0);
    }
    if check {
        eprintln!(
            "{}: not in canonical layout (run `fglc fmt {}`)",
            spec.display(),
            spec.display()
        );
        return Ok(1);
    }
    write_atomic(spec, |w| w.write_all(formatted.as_bytes()))?;
    eprintln!("{}: formatted", spec.display());
    Ok(0)
}
