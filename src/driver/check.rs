//! `fglc check`, `fglc ir`, `fglc fmt`: the front end's commands.

use super::spec::load_design;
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

pub fn fmt(_spec: &Path, _check: bool) -> Result<u8, Failure> {
    super::not_built_yet("fmt")
}
