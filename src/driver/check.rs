//! `fglc check`, `fglc ir`, `fglc fmt`: the front end's commands. `check` makes every check
//! that `build` makes before any stage runs — the spec, the strut limits against the
//! cell's map, loads on fixed nodes, the build's size against the memory this machine
//! allows (`pipeline::check`), and every output path (`build::Targets`) — and says how big
//! the build will be.

use super::io::rewrite_in_place;
use super::spec::{load_design_with_spans, load_source};
use crate::diag::Failure;
use crate::ir::MeshFormat;
use crate::pipeline::{self, estimate, Config};
use std::path::Path;

/// Parse and check; exit 0 when the spec is valid (and its build fits), else the
/// diagnostics (exit 2).
pub fn check(spec: &Path, out_dir: Option<&Path>) -> Result<u8, Failure> {
    let (design, e) = check_spec(spec, out_dir)?;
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
    let format = match design.output.mesh_format {
        MeshFormat::Stl => "STL",
        MeshFormat::Obj => "OBJ",
        MeshFormat::Ply => "PLY",
        MeshFormat::ThreeMf => "3MF",
    };
    println!(
        "  estimate: about {} triangles ({} central + {} connecting cells), {format} file about {}, peak memory about {}",
        estimate::count(e.triangles),
        e.central_cells,
        e.connecting_cells,
        estimate::bytes(e.file_bytes),
        estimate::bytes(e.peak_bytes)
    );
    Ok(0)
}

/// Everything `fglc build` checks before any work, on the spec at `spec` with outputs in
/// `out_dir` (else the spec's folder): the lowered design and its size estimate, or every
/// error found.
pub fn check_spec(
    spec: &Path,
    out_dir: Option<&Path>,
) -> Result<(crate::ir::Design, estimate::Estimate), Failure> {
    let (design, spans, src) = load_design_with_spans(spec)?;
    let config = Config {
        memory_limit: super::io::memory_available(),
        ..Config::quiet(pipeline::threads_or_cores(None))
    };
    let e = pipeline::check(&design, &spans, &config)
        .map_err(|e| Failure::in_source(e.into_diagnostics(&spans), src))?;
    super::build::Targets::of(spec, out_dir, &design)?;
    Ok((design, e))
}

/// Print the lowered IR as stable text.
pub fn ir(spec: &Path) -> Result<u8, Failure> {
    let (design, _) = super::spec::load_design(spec)?;
    print!("{design}");
    Ok(0)
}

/// Rewrite a spec in canonical layout. With `check`, write nothing and exit 1 if the file
/// is not canonical. A file that does not parse is an input error (exit 2), and is never
/// rewritten. The rewrite keeps the file's permissions and, for a symbolic link, rewrites
/// its target and keeps the link.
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
    rewrite_in_place(spec, formatted.as_bytes())?;
    eprintln!("{}: formatted", spec.display());
    Ok(0)
}
