//! File access for the driver: reading inputs with clear errors, writing outputs
//! atomically (a temporary file in the same folder, then a rename), so that no run leaves
//! a half-written output behind.

use crate::diag::{Diagnostic, Failure};
use std::io::Write;
use std::path::Path;

/// Input files larger than this are refused before reading (a spec is a few kB; a mesh of
/// 50 M triangles in binary STL is 2.5 GB).
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// Read a whole file, refusing directories and absurd sizes.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, Failure> {
    let meta = std::fs::metadata(path).map_err(|e| unreadable(path, &e.to_string()))?;
    if meta.is_dir() {
        return Err(unreadable(path, "it is a directory"));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(unreadable(
            path,
            &format!(
                "it is {} bytes, more than the {} bytes fglc reads",
                meta.len(),
                MAX_INPUT_BYTES
            ),
        ));
    }
    std::fs::read(path).map_err(|e| unreadable(path, &e.to_string()))
}

/// Read a UTF-8 text file (a spec).
pub fn read_text(path: &Path) -> Result<String, Failure> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        Failure::input(
            Diagnostic::error(
                "fgl::io::not_utf8",
                format!(
                    "`{}` is not UTF-8 text (invalid byte at offset {})",
                    path.display(),
                    e.utf8_error().valid_up_to()
                ),
            )
            .with_help("a spec file must be UTF-8 text; is this the right file?"),
        )
    })
}

fn unreadable(path: &Path, why: &str) -> Failure {
    Failure::input(
        Diagnostic::error(
            "fgl::io::unreadable",
            format!("cannot read `{}`: {why}", path.display()),
        )
        .with_help("check the path and the file's permissions"),
    )
}

/// Write `path` atomically: the content goes to a temporary file in the same folder, which
/// is then renamed over `path`. On any error nothing is left at `path` that was not there.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Failure> {
    let cannot = |e: &dyn std::fmt::Display| {
        Failure::input(
            Diagnostic::error(
                "fgl::io::unwritable",
                format!("cannot write `{}`: {e}", path.display()),
            )
            .with_help("check that the folder exists and is writable"),
        )
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".fglc-").suffix(".tmp");
    // A temporary file is private (0600) by default; an output file should get the
    // usual permissions (0666 less the umask), as any other tool's output does.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(|e| cannot(&e))?;
    {
        let mut buf = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut buf).map_err(|e| cannot(&e))?;
        buf.flush().map_err(|e| cannot(&e))?;
    }
    tmp.as_file().sync_all().map_err(|e| cannot(&e))?;
    tmp.persist(path).map_err(|e| cannot(&e.error))?;
    Ok(())
}
