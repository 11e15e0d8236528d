//! Reading inputs with clear errors, rewriting a spec in place (`fglc fmt`), and what the
//! machine allows a build to use.
//!
//! Inputs: only regular files are read (a device or a FIFO has no size to check and may
//! never end), through a reader that stops one byte past [`MAX_INPUT_BYTES`], so the cap
//! holds whatever the file claims. Outputs of a build go through `output::Outputs`
//! (all-or-nothing); [`rewrite_in_place`] is the one-file form for `fglc fmt`.

use super::output::Outputs;
use crate::diag::{Diagnostic, Failure};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Input files larger than this are refused (a spec is a few kB; a mesh of 50 M triangles
/// in binary STL is 2.5 GB).
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// Read a whole regular file of at most [`MAX_INPUT_BYTES`].
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, Failure> {
    read_bytes_capped(path, MAX_INPUT_BYTES)
}

fn read_bytes_capped(path: &Path, cap: u64) -> Result<Vec<u8>, Failure> {
    // Looked at before opening: opening a FIFO waits for a writer.
    let meta = std::fs::metadata(path).map_err(|e| unreadable(path, &e.to_string()))?;
    regular(path, &meta)?;
    let too_big = |n: u64| {
        unreadable(
            path,
            &format!("it is {n} bytes or more, more than the {cap} bytes fglc reads"),
        )
    };
    if meta.len() > cap {
        return Err(too_big(meta.len()));
    }
    let file = std::fs::File::open(path).map_err(|e| unreadable(path, &e.to_string()))?;
    // The path may have been replaced between the two looks; trust the open file.
    let meta = file
        .metadata()
        .map_err(|e| unreadable(path, &e.to_string()))?;
    regular(path, &meta)?;
    let mut bytes = Vec::with_capacity(meta.len().min(cap) as usize);
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| unreadable(path, &e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

fn regular(path: &Path, meta: &std::fs::Metadata) -> Result<(), Failure> {
    if meta.is_dir() {
        return Err(unreadable(path, "it is a directory"));
    }
    if !meta.is_file() {
        return Err(unreadable(
            path,
            "it is not a regular file (a device, a FIFO or a socket)",
        ));
    }
    Ok(())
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

/// Replace the content of the file at `path` atomically, keeping what makes it that file:
/// a symbolic link is followed (its target is rewritten, the link stays) and the file's
/// permissions are kept.
pub fn rewrite_in_place(path: &Path, content: &[u8]) -> Result<(), Failure> {
    let target: PathBuf =
        std::fs::canonicalize(path).map_err(|e| unreadable(path, &e.to_string()))?;
    let perms = std::fs::metadata(&target)
        .map_err(|e| unreadable(path, &e.to_string()))?
        .permissions();
    let mut out = Outputs::new();
    out.stage_with_permissions(&target, perms, |w| w.write_all(content))?;
    out.commit()?;
    Ok(())
}

/// Bytes this process may still allocate, from what the system says: the memory
/// available (`/proc/meminfo`), the address-space limit (`ulimit -v`) less the address
/// space in use, and the cgroup's memory limit less its use. `None` when none is known.
pub fn memory_available() -> Option<u64> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let mut limits = Vec::new();
    if let Some(m) = read("/proc/meminfo") {
        limits.extend(field_kb(&m, "MemAvailable:"));
    }
    if let (Some(l), Some(s)) = (read("/proc/self/limits"), read("/proc/self/status")) {
        let soft = l
            .lines()
            .find(|x| x.starts_with("Max address space"))
            .and_then(|x| x.split_whitespace().nth(3))
            .and_then(|v| v.parse::<u64>().ok());
        if let (Some(soft), Some(used)) = (soft, field_kb(&s, "VmSize:")) {
            limits.push(soft.saturating_sub(used));
        }
    }
    if let Some(cg) = read("/proc/self/cgroup") {
        // cgroup v2: one line `0::/path`.
        if let Some(rel) = cg.lines().find_map(|l| l.strip_prefix("0::")) {
            let dir = Path::new("/sys/fs/cgroup").join(rel.trim_start_matches('/'));
            let num = |f: &str| {
                std::fs::read_to_string(dir.join(f))
                    .ok()
                    .and_then(|s| s.trim().parse::<u64>().ok())
            };
            if let (Some(max), Some(cur)) = (num("memory.max"), num("memory.current")) {
                limits.push(max.saturating_sub(cur));
            }
        }
    }
    limits.into_iter().min()
}

/// A `Name:  123 kB` field of a /proc file, in bytes.
fn field_kb(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kb: u64 = line[name.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_holds_for_what_is_read() {
        let dir = tempfile::tempdir().expect("dir");
        let p = dir.path().join("f");
        std::fs::write(&p, [7u8; 100]).expect("write");
        assert_eq!(read_bytes_capped(&p, 100).expect("fits").len(), 100);
        let e = read_bytes_capped(&p, 99).expect_err("over the cap");
        assert_eq!(e.exit, 2);
    }

    #[test]
    fn proc_fields_parse() {
        let t = "MemTotal:       24000000 kB\nMemAvailable:   12000 kB\n";
        assert_eq!(field_kb(t, "MemAvailable:"), Some(12000 * 1024));
        assert_eq!(field_kb(t, "VmSize:"), None);
    }
}
