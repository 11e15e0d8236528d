//! Where outputs go and how they land: the output folder, the rule that keeps every output
//! inside it, and all-or-nothing writing.
//!
//! The rule (docs/build.md): an output path from a spec is relative to the output folder
//! (`-o DIR`, else the spec's folder) and stays inside it — no absolute path, no `..`, no
//! control character, no symbolic link on the way out of the folder. `lower` refuses such
//! paths with a span; [`resolve`] refuses them again on its own, so that no caller can
//! write outside the folder whatever it was handed.
//!
//! All or nothing: [`Outputs`] writes each output to a temporary file beside its target
//! (`.fglc-<pid>-<random>.tmp`) and renames them all into place only in
//! [`Outputs::commit`]; a failed rename puts back what the earlier ones replaced. Until
//! then no target is touched, and dropping the set (an error, a panic) removes the
//! temporaries. SIGINT, SIGTERM and SIGHUP remove them too before the process dies (a
//! thread of its own waits for them; temporaries are registered under the same lock the
//! commit holds, so a signal sees either no renamed file or all of them). Temporaries of
//! fglc's naming whose process is gone are cleared from an output folder before a new run
//! writes there.

use crate::diag::{Diagnostic, Failure};
use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::{Mutex, MutexGuard, Once};

/// The folder outputs go to: `-o DIR` (created if missing) or the spec's folder.
pub fn output_dir(spec: &Path, out_dir: Option<&Path>) -> Result<PathBuf, Failure> {
    match out_dir {
        Some(d) => {
            std::fs::create_dir_all(d).map_err(|e| {
                Failure::input(
                    Diagnostic::error(
                        "fgl::io::unwritable",
                        format!("cannot create the output folder `{}`: {e}", d.display()),
                    )
                    .with_help("check the path and its permissions"),
                )
            })?;
            Ok(d.to_path_buf())
        }
        None => Ok(match spec.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }),
    }
}

/// `s` with every control character escaped, so that a name from a spec cannot drive
/// the terminal it is printed on.
fn printable(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

fn outside(key: &str, path: &Path, why: &str) -> Failure {
    Failure::input(
        Diagnostic::error(
            "fgl::io::outside_output_folder",
            format!(
                "`output.{key}` = `{}` {why}",
                printable(&path.to_string_lossy())
            ),
        )
        .with_help(
            "output paths are relative to the output folder (the spec's folder, or `-o DIR`) \
             and stay inside it: no absolute path, no `..`, no control character",
        ),
    )
}

/// The output `rel` (the spec's `output.<key>`) inside `dir`, or a refusal when it could
/// land anywhere else. The folder that will hold it must exist inside `dir` (symbolic
/// links resolved); the target itself may be a link, which the final rename replaces
/// rather than follows.
pub fn resolve(dir: &Path, rel: &Path, key: &str) -> Result<PathBuf, Failure> {
    let text = rel.to_string_lossy();
    if text.is_empty() {
        return Err(outside(key, rel, "is empty"));
    }
    if text.chars().any(char::is_control) {
        return Err(outside(key, rel, "holds a control character"));
    }
    for c in rel.components() {
        match c {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => return Err(outside(key, rel, "climbs out with `..`")),
            Component::RootDir | Component::Prefix(_) => {
                return Err(outside(key, rel, "is an absolute path"))
            }
        }
    }
    let target = dir.join(rel);
    let Some(name) = target.file_name() else {
        return Err(outside(key, rel, "names no file"));
    };
    let parent = target.parent().unwrap_or(dir);
    let folder = std::fs::canonicalize(dir).map_err(|e| unwritable(dir, &e))?;
    let holder = std::fs::canonicalize(parent).map_err(|e| {
        let why = if e.kind() == std::io::ErrorKind::NotFound {
            "is not there".to_string()
        } else {
            format!("cannot be opened ({e})")
        };
        Failure::input(
            Diagnostic::error(
                "fgl::io::unwritable",
                format!(
                    "`output.{key}` = `{}` cannot be written: its folder `{}` {why}",
                    printable(&text),
                    parent.display()
                ),
            )
            .with_help(
                "create the folder first: a subfolder named in an output path must already exist",
            ),
        )
    })?;
    if !holder.starts_with(&folder) {
        return Err(outside(
            key,
            rel,
            "leaves the output folder through a symbolic link",
        ));
    }
    if !holder.is_dir() {
        return Err(unwritable(parent, &"it is not a folder"));
    }
    let resolved = holder.join(name);
    if resolved.is_dir() {
        return Err(unwritable(&resolved, &"it is a folder"));
    }
    Ok(target)
}

fn unwritable(path: &Path, e: &dyn std::fmt::Display) -> Failure {
    Failure::input(
        Diagnostic::error(
            "fgl::io::unwritable",
            format!("cannot write `{}`: {e}", path.display()),
        )
        .with_help("check that the folder exists and is writable"),
    )
}

/// Temporaries not yet renamed, for the signal thread. Held while a temporary is created
/// and during a commit.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static SIGNALS: Once = Once::new();

fn pending() -> MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Start the thread that removes pending temporaries on SIGINT, SIGTERM or SIGHUP and
/// then lets the signal do what it would have done.
fn watch_signals() {
    #[cfg(unix)]
    SIGNALS.call_once(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
            return; // No watcher: an interrupted run may leave temporaries, cleared next run.
        };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let list = pending();
                for p in list.iter() {
                    let _ = std::fs::remove_file(p);
                }
                // Die of the signal (the lock is held: no new temporary, no rename).
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        });
    });
}

/// Prefix of fglc's temporaries: `.fglc-<pid>-`.
const TEMP_PREFIX: &str = ".fglc-";
const TEMP_SUFFIX: &str = ".tmp";

/// Is the temporary `name` (of fglc's naming) left by a process that is gone? Names of
/// this version carry the process id; the earlier `.fglc-XXXXXX.tmp` only its age.
fn stale(name: &str, path: &Path) -> bool {
    let Some(mid) = name
        .strip_prefix(TEMP_PREFIX)
        .and_then(|s| s.strip_suffix(TEMP_SUFFIX))
    else {
        return false;
    };
    match mid.split_once('-') {
        Some((pid, _)) if !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) => {
            let proc = Path::new("/proc");
            if proc.join("self").exists() {
                pid != std::process::id().to_string() && !proc.join(pid).exists()
            } else {
                older_than(path, 24 * 3600)
            }
        }
        None if mid.len() == 6 && mid.bytes().all(|b| b.is_ascii_alphanumeric()) => {
            older_than(path, 3600)
        }
        _ => false,
    }
}

fn older_than(path: &Path, seconds: u64) -> bool {
    std::fs::symlink_metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age.as_secs() > seconds)
}

/// Remove fglc's stale temporaries from `dir` (regular files only); returns how many.
pub fn clear_stale(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let path = e.path();
        let regular = e.file_type().is_ok_and(|t| t.is_file());
        if regular && stale(name, &path) && std::fs::remove_file(&path).is_ok() {
            n += 1;
        }
    }
    n
}

/// One output written to its temporary, waiting for the commit.
struct Staged {
    temp: tempfile::NamedTempFile,
    target: PathBuf,
}

/// A set of outputs that land together or not at all (module doc).
#[derive(Default)]
pub struct Outputs {
    staged: Vec<Staged>,
}

impl Outputs {
    pub fn new() -> Self {
        watch_signals();
        Outputs::default()
    }

    /// Check before any work that `targets` can be written: distinct, and each folder
    /// accepts a temporary file (which is removed at once). Stale temporaries of fglc's
    /// naming are cleared from those folders first.
    pub fn check(targets: &[PathBuf]) -> Result<(), Failure> {
        for (i, t) in targets.iter().enumerate() {
            if targets[..i].iter().any(|u| same_file(t, u)) {
                return Err(Failure::input(
                    Diagnostic::error(
                        "fgl::io::same_output",
                        format!("two outputs are the same file `{}`", t.display()),
                    )
                    .with_help("give each of `output`'s files its own name"),
                ));
            }
        }
        let mut folders: Vec<&Path> = targets.iter().map(|t| folder_of(t)).collect();
        folders.dedup();
        for f in folders {
            clear_stale(f);
            let probe = new_temp(f, None).map_err(|e| unwritable(f, &e))?;
            drop(probe);
        }
        Ok(())
    }

    /// Write `target`'s content to a temporary beside it, to get the usual permissions of
    /// a new file (0666 less the umask).
    pub fn stage(
        &mut self,
        target: &Path,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), Failure> {
        self.stage_as(target, None, fill)
    }

    /// [`Outputs::stage`] keeping `permissions` (a file rewritten in place).
    pub fn stage_with_permissions(
        &mut self,
        target: &Path,
        permissions: std::fs::Permissions,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), Failure> {
        self.stage_as(target, Some(permissions), fill)
    }

    fn stage_as(
        &mut self,
        target: &Path,
        permissions: Option<std::fs::Permissions>,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), Failure> {
        let cannot = |e: &dyn std::fmt::Display| unwritable(target, e);
        let mut temp = new_temp(folder_of(target), permissions.clone()).map_err(|e| cannot(&e))?;
        if let Some(p) = permissions {
            // Exactly these, whatever the umask did to the new file.
            temp.temp
                .as_file()
                .set_permissions(p)
                .map_err(|e| cannot(&e))?;
        }
        {
            let mut buf = std::io::BufWriter::new(temp.temp.as_file_mut());
            fill(&mut buf).map_err(|e| cannot(&e))?;
            buf.flush().map_err(|e| cannot(&e))?;
        }
        temp.temp.as_file().sync_all().map_err(|e| cannot(&e))?;
        temp.target = target.to_path_buf();
        self.staged.push(temp);
        Ok(())
    }

    /// Rename every staged output into place. If one rename fails, the targets renamed
    /// before it get their previous content back (or are removed if they had none) and
    /// the error names the output that failed.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, Failure> {
        let mut list = pending();
        let staged = std::mem::take(&mut self.staged);
        let mut done: Vec<(PathBuf, Option<PathBuf>)> = Vec::new();
        let mut failure = None;
        let mut rest = staged.into_iter();
        for s in rest.by_ref() {
            // Keep the old content under a second name until the whole set is in place.
            let backup = backup_of(&s.target, &mut list);
            let path = s.temp.path().to_path_buf();
            match s.temp.persist(&s.target) {
                Ok(_) => {
                    list.retain(|p| *p != path);
                    done.push((s.target, backup));
                }
                Err(e) => {
                    list.retain(|p| *p != path);
                    if let Some(b) = backup {
                        let _ = std::fs::remove_file(&b);
                        list.retain(|p| *p != b);
                    }
                    failure = Some(unwritable(&s.target, &e.error));
                    break;
                }
            }
        }
        // The unrenamed temporaries delete themselves on drop.
        for s in rest {
            let path = s.temp.path().to_path_buf();
            drop(s);
            list.retain(|p| *p != path);
        }
        for (target, backup) in &done {
            match (&failure, backup) {
                (None, Some(b)) => {
                    let _ = std::fs::remove_file(b);
                }
                (Some(_), Some(b)) => {
                    let _ = std::fs::rename(b, target);
                }
                (Some(_), None) => {
                    let _ = std::fs::remove_file(target);
                }
                (None, None) => {}
            }
            if let Some(b) = backup {
                list.retain(|p| p != b);
            }
        }
        match failure {
            Some(f) => Err(f),
            None => Ok(done.into_iter().map(|(t, _)| t).collect()),
        }
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        let mut list = pending();
        for s in self.staged.drain(..) {
            let path = s.temp.path().to_path_buf();
            drop(s);
            list.retain(|p| *p != path);
        }
    }
}

fn folder_of(target: &Path) -> &Path {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    if a == b {
        return true;
    }
    let canon = |p: &Path| {
        let parent = std::fs::canonicalize(folder_of(p)).ok()?;
        Some(parent.join(p.file_name()?))
    };
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

/// A new registered temporary in `dir` with `permissions`, by default those of a new
/// output file (0666 less the umask; a temporary file is private otherwise).
fn new_temp(dir: &Path, permissions: Option<std::fs::Permissions>) -> std::io::Result<Staged> {
    let mut list = pending();
    let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(permissions.unwrap_or_else(|| std::fs::Permissions::from_mode(0o666)));
    }
    #[cfg(not(unix))]
    if let Some(p) = permissions {
        builder.permissions(p);
    }
    let temp = builder.tempfile_in(dir)?;
    list.push(temp.path().to_path_buf());
    Ok(Staged {
        temp,
        target: PathBuf::new(),
    })
}

/// A hard link to `target`'s current file under a registered temporary name, or `None`
/// when there is no regular file there (or the file system has no hard links).
fn backup_of(target: &Path, list: &mut Vec<PathBuf>) -> Option<PathBuf> {
    let meta = std::fs::symlink_metadata(target).ok()?;
    if !meta.is_file() {
        return None;
    }
    let name = format!(
        "{TEMP_PREFIX}{}-{}{TEMP_SUFFIX}",
        std::process::id(),
        target.file_name()?.to_string_lossy().replace('-', "_")
    );
    let backup = folder_of(target).join(name);
    let _ = std::fs::remove_file(&backup);
    std::fs::hard_link(target, &backup).ok()?;
    list.push(backup.clone());
    Some(backup)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_that_leave_the_folder_are_refused() {
        let dir = tempfile::tempdir().expect("dir");
        for bad in [
            "../x.stl",
            "/tmp/x.stl",
            "a/../../x.stl",
            "x\n.stl",
            "",
            "a\u{1b}]0;x.stl",
        ] {
            let e = resolve(dir.path(), Path::new(bad), "mesh").expect_err(bad);
            assert_eq!(e.exit, 2);
            assert_eq!(
                e.diagnostics[0].code, "fgl::io::outside_output_folder",
                "{bad}"
            );
        }
        assert!(resolve(dir.path(), Path::new("./part.stl"), "mesh").is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_link_out_of_the_folder_is_refused() {
        let dir = tempfile::tempdir().expect("dir");
        let elsewhere = tempfile::tempdir().expect("dir");
        std::os::unix::fs::symlink(elsewhere.path(), dir.path().join("out")).expect("link");
        let e = resolve(dir.path(), Path::new("out/part.stl"), "mesh").expect_err("escapes");
        assert_eq!(e.diagnostics[0].code, "fgl::io::outside_output_folder");
    }

    #[test]
    fn stale_names_are_recognised() {
        let p = Path::new("/nonexistent");
        assert!(stale(".fglc-999999999-abc123.tmp", p));
        assert!(!stale(
            &format!(".fglc-{}-abc123.tmp", std::process::id()),
            p
        ));
        assert!(!stale("part.stl", p));
        assert!(!stale(".fglc-notes.txt", p));
    }

    #[test]
    fn a_failed_commit_puts_back_what_it_replaced() {
        let dir = tempfile::tempdir().expect("dir");
        let a = dir.path().join("a.txt");
        std::fs::write(&a, "old a").expect("write");
        let b = dir.path().join("b");
        std::fs::create_dir(&b).expect("a folder where a file should go");
        let mut out = Outputs::new();
        out.stage(&a, |w| w.write_all(b"new a")).expect("stage a");
        out.stage(&b, |w| w.write_all(b"new b")).expect("stage b");
        assert!(out.commit().is_err());
        assert_eq!(std::fs::read_to_string(&a).expect("a"), "old a");
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .expect("dir")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(left.len(), 2, "{left:?}");
    }
}
