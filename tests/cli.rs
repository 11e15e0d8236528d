//! Command-line behaviour common to all commands, and the driver's answers to hostile
//! input: outputs confined to the output folder, all-or-nothing writing, inputs that are
//! not regular files, absurd thread counts, builds too large for memory.

use crate::common::{fglc, fglc_bin};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn usage_error_exits_2() {
    let out = fglc(&["no-such-command"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn help_lists_every_command() {
    let out = fglc(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for cmd in ["build", "optimize", "cell", "check", "ir", "verify", "fmt"] {
        assert!(text.contains(cmd), "help lacks `{cmd}`:\n{text}");
    }
}

/// A 2×2×1 uniform block with the given `output` block and optional `optimize` physics.
fn spec(dir: &Path, output: &str, optimize: bool) -> PathBuf {
    let physics = if optimize {
        "support s { on = face(x_min) fix = all }\n  load l { on = edge(x_max, y_min) force = [0 N, -1 N, 0 N] }\n  optimize { volume_fraction = 40 % max_iterations = 3 }"
    } else {
        ""
    };
    let grading = if optimize {
        "density(min = 12 %, max = 40 %)"
    } else {
        "uniform(18 %)"
    };
    let text = format!(
        "design small {{\n  domain {{ size = [2 mm, 2 mm, 1 mm] voxel = 1 mm }}\n  material {{ youngs_modulus = 2 GPa poisson_ratio = 0.3 }}\n  {physics}\n  lattice {{ cell = bcc grading = {grading} }}\n  output {{ {output} }}\n}}\n"
    );
    let p = dir.join("small.fgl");
    std::fs::write(&p, text).expect("spec written");
    p
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Issue 13 item 1: a spec's output path cannot leave the output folder, for `build` and
/// for `optimize` (report, density), by `..`, an absolute path or a newline; nothing is
/// written anywhere.
#[test]
fn outputs_cannot_leave_the_output_folder() {
    let root = tempfile::tempdir().expect("dir");
    let victim = root.path().join("victim");
    std::fs::create_dir(&victim).expect("dir");
    std::fs::write(victim.join("keep.stl"), "precious").expect("write");
    let work = root.path().join("work");
    std::fs::create_dir(&work).expect("dir");
    let abs = victim.join("abs.json");
    let cases = [
        (
            "build",
            r#"mesh = "../victim/keep.stl" report = "r.json""#.to_string(),
        ),
        ("build", format!(r#"report = "{}""#, abs.display())),
        ("build", r#"mesh = "a\nb.stl""#.to_string()),
        ("optimize", r#"report = "../victim/r.json""#.to_string()),
        ("optimize", r#"density = "../victim/d.vti""#.to_string()),
    ];
    for (cmd, output) in &cases {
        let p = spec(&work, output, *cmd == "optimize");
        let out_dir = work.join("out");
        let o = fglc(&[
            cmd,
            p.to_str().expect("utf-8"),
            "-o",
            out_dir.to_str().expect("utf-8"),
            "--quiet",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd} {output}: {err}");
        assert!(
            err.contains("output") || err.contains(".."),
            "{cmd} {output}: {err}"
        );
        assert_eq!(names(&victim), ["keep.stl"], "{cmd} {output}");
        assert_eq!(
            std::fs::read_to_string(victim.join("keep.stl")).expect("kept"),
            "precious"
        );
        assert!(
            !out_dir.exists() || names(&out_dir).is_empty(),
            "{cmd} {output}: wrote {:?}",
            names(&out_dir)
        );
    }
}

/// Issue 13 item 4: an output that cannot be written is found before any work, and no
/// other output of the set is written (an older mesh stays as it was).
#[test]
fn an_unwritable_output_stops_the_build_before_any_file_changes() {
    let dir = tempfile::tempdir().expect("dir");
    std::fs::write(dir.path().join("small.stl"), "old mesh").expect("write");
    // The report's target is a folder; the preview's folder does not exist.
    std::fs::create_dir(dir.path().join("r.json")).expect("dir");
    for output in [
        r#"mesh = "small.stl" report = "r.json""#,
        r#"mesh = "small.stl" preview = "no/such/p.png""#,
    ] {
        let p = spec(dir.path(), output, false);
        let t = Instant::now();
        let o = fglc(&["build", p.to_str().expect("utf-8"), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{output}: {err}");
        assert!(err.contains("fgl::io::"), "{output}: {err}");
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "refused before the work"
        );
        assert_eq!(
            std::fs::read_to_string(dir.path().join("small.stl")).expect("mesh"),
            "old mesh",
            "{output}"
        );
        assert_eq!(names(dir.path()), ["r.json", "small.fgl", "small.stl"]);
    }
}

/// Issue 13 item 4: temporaries of fglc's naming left by a process that is gone are
/// cleared by the next run in that folder; other files are not touched.
#[test]
fn stale_temporaries_are_cleared_by_the_next_build() {
    let dir = tempfile::tempdir().expect("dir");
    let p = spec(
        dir.path(),
        r#"mesh = "small.stl" report = "small.json""#,
        false,
    );
    // Process ids stop far below this on Linux (pid_max ≤ 2^22).
    let stale = dir.path().join(".fglc-999999999-Ab3dEf.tmp");
    std::fs::write(&stale, "left by a killed run").expect("write");
    let other = dir.path().join(".fglc-notes.tmp.txt");
    std::fs::write(&other, "mine").expect("write");
    let o = fglc(&["build", p.to_str().expect("utf-8"), "--quiet"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!stale.exists(), "the stale temporary is gone");
    assert!(other.exists(), "a file of another naming stays");
    assert_eq!(
        names(dir.path()),
        [
            ".fglc-notes.tmp.txt",
            "small.fgl",
            "small.json",
            "small.stl"
        ]
    );
}

/// Issue 13 item 4: SIGTERM while the outputs are being written leaves no temporary and
/// no partial set: either every output or none.
#[cfg(unix)]
#[test]
fn sigterm_while_writing_leaves_no_temporary_and_no_partial_set() {
    let dir = tempfile::tempdir().expect("dir");
    // An OBJ (slow text) of a finely tessellated block makes the writing take a while.
    let p = spec(
        dir.path(),
        r#"mesh = "small.obj" report = "small.json" preview = "small.png""#,
        false,
    );
    let text = std::fs::read_to_string(&p).expect("spec");
    std::fs::write(
        &p,
        text.replace("cell = bcc", "cell = bcc tolerance = 0.002 mm"),
    )
    .expect("spec");
    let mut child = Command::new(fglc_bin())
        .args(["build", p.to_str().expect("utf-8"), "--quiet"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts");
    let t = Instant::now();
    let mut signalled = false;
    while t.elapsed() < Duration::from_secs(120) {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if names(dir.path()).iter().any(|n| n.ends_with(".tmp")) {
            let ok = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .expect("kill runs");
            assert!(ok.success());
            signalled = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = child.wait().expect("ends");
    let left = names(dir.path());
    assert!(
        !left.iter().any(|n| n.starts_with(".fglc-")),
        "temporaries left: {left:?}"
    );
    let outputs = ["small.json", "small.obj", "small.png"];
    let present: Vec<_> = outputs
        .iter()
        .filter(|o| left.contains(&o.to_string()))
        .collect();
    assert!(
        present.is_empty() || present.len() == outputs.len(),
        "a partial set: {left:?}"
    );
    if signalled && present.is_empty() {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(15), "died of the signal: {status:?}");
    }
}

/// Issue 13 item 2: `fglc fmt` keeps the spec's permissions and writes through a symbolic
/// link to its target, keeping the link.
#[cfg(unix)]
#[test]
fn fmt_keeps_permissions_and_symbolic_links() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("dir");
    let real = spec(dir.path(), r#"mesh = "small.stl""#, false);
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).expect("chmod");
    let link = dir.path().join("link.fgl");
    std::os::unix::fs::symlink("small.fgl", &link).expect("link");
    let o = fglc(&["fmt", link.to_str().expect("utf-8")]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let meta = std::fs::symlink_metadata(&link).expect("link");
    assert!(meta.file_type().is_symlink(), "the link is still a link");
    let mode = std::fs::metadata(&real).expect("spec").permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    let check = fglc(&["fmt", "--check", real.to_str().expect("utf-8")]);
    assert_eq!(
        check.status.code(),
        Some(0),
        "the target itself was formatted"
    );
}

/// Issue 13 item 12: a FIFO and a device are refused at once (exit 2), not read.
#[cfg(unix)]
#[test]
fn inputs_that_are_not_regular_files_are_refused() {
    let dir = tempfile::tempdir().expect("dir");
    let fifo = dir.path().join("pipe.fgl");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let fifo_stl = dir.path().join("pipe.stl");
    assert!(Command::new("mkfifo")
        .arg(&fifo_stl)
        .status()
        .expect("mkfifo runs")
        .success());
    let cases: [(&str, &Path); 4] = [
        ("check", &fifo),
        ("verify", &fifo_stl),
        ("check", Path::new("/dev/zero")),
        ("verify", Path::new("/dev/zero")),
    ];
    for (cmd, path) in cases {
        let t = Instant::now();
        let o = fglc(&[cmd, path.to_str().expect("utf-8")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd} {}: {err}", path.display());
        assert!(err.contains("not a regular file"), "{err}");
        assert!(t.elapsed() < Duration::from_secs(5), "answered at once");
    }
}

/// Issue 13 item 18: an absurd `--threads` is refused at once with exit 2.
#[test]
fn absurd_thread_counts_are_refused_at_once() {
    let dir = tempfile::tempdir().expect("dir");
    let p = spec(dir.path(), r#"mesh = "small.stl""#, false);
    for n in ["65535", "257", "0"] {
        let t = Instant::now();
        let o = fglc(&["build", p.to_str().expect("utf-8"), "--threads", n]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--threads {n}: {err}");
        assert!(err.contains("--threads"), "{err}");
        assert!(t.elapsed() < Duration::from_secs(2));
    }
    assert_eq!(names(dir.path()), ["small.fgl"]);
}

/// A uniform block of n³ 1 mm voxels.
fn block(dir: &Path, n: usize) -> PathBuf {
    let p = dir.join("block.fgl");
    std::fs::write(
        &p,
        format!(
            "design block {{\n  domain {{ size = [{n} mm, {n} mm, {n} mm] voxel = 1 mm }}\n  material {{ youngs_modulus = 1 GPa poisson_ratio = 0.3 }}\n  lattice {{ cell = bcc grading = uniform(30 %) }}\n}}\n"
        ),
    )
    .expect("spec");
    p
}

/// Run `fglc ARGS` under `ulimit -v KB`.
fn fglc_capped(kb: u64, args: &[&str]) -> std::process::Output {
    let mut line = format!("ulimit -v {kb} && exec \"$0\"");
    for i in 0..args.len() {
        line.push_str(&format!(" \"${}\"", i + 1));
    }
    Command::new("sh")
        .arg("-c")
        .arg(line)
        .arg(fglc_bin())
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("sh runs")
}

/// Issue 13 items 6 and 11: a build that cannot fit in memory is refused from its
/// estimate before any work, with exit 2, under a 4 GB address-space cap; `fglc check`
/// refuses it the same way, and prints the estimate for one that fits.
#[test]
fn a_build_too_large_for_memory_is_refused_before_the_work() {
    let dir = tempfile::tempdir().expect("dir");
    // 60³ cells: at the printing default tolerance a cell has about a tenth of the
    // triangles it had at 1 % of the voxel, so 30³ now fits under the 4 GB cap.
    let big = block(dir.path(), 60);
    for cmd in ["build", "check"] {
        let t = Instant::now();
        let o = fglc_capped(4_000_000, &[cmd, big.to_str().expect("utf-8")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert!(err.contains("fgl::lattice::too_large"), "{cmd}: {err}");
        assert!(err.contains("triangles"), "{err}");
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "{cmd} took {:?}",
            t.elapsed()
        );
    }
    assert_eq!(names(dir.path()), ["block.fgl"], "nothing written");
    let small = block(dir.path(), 2);
    let o = fglc(&["check", small.to_str().expect("utf-8")]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        said.contains("estimate: about") && said.contains("STL file about"),
        "{said}"
    );
}

/// The estimate that `check` prints is close to what the build makes.
#[test]
fn the_estimate_is_close_to_the_built_triangle_count() {
    let dir = tempfile::tempdir().expect("dir");
    let p = block(dir.path(), 2);
    let text = std::fs::read_to_string(&p).expect("spec");
    let p2 = dir.path().join("block2.fgl");
    std::fs::write(
        &p2,
        text.replace("lattice {", "output { report = \"b.json\" }\n  lattice {"),
    )
    .expect("spec");
    let (design, spans, _) = fglc::driver::spec::load_design_with_spans(&p2).expect("loads");
    let config = fglc::pipeline::Config::quiet(2);
    let before = fglc::pipeline::estimate(&design, &config).expect("estimates");
    let built = fglc::pipeline::run(&design, &spans, &config).expect("builds");
    let actual = built.assembly.mesh.triangles.len() as f64;
    for (what, e) in [
        ("spec", before.triangles),
        ("grading", built.estimate.triangles),
    ] {
        let ratio = e as f64 / actual;
        assert!(
            (0.9..1.6).contains(&ratio),
            "{what} estimate {e} vs {actual} triangles"
        );
    }
}

/// Issue 15 item 6: everything that can be known before the optimizer runs is an error
/// of `fglc check`, and of `build` before any stage (nothing written): each case in
/// `tests/ui/prework/` fails with the codes its header names, with help, and its rendered
/// diagnostics are a golden file in `golden/prework/`.
#[test]
fn pre_work_errors_give_golden_diagnostics() {
    use crate::common::root;
    insta::with_settings!({snapshot_path => "../golden/prework", prepend_module_to_snapshot => false}, {
        insta::glob!("ui/prework", "*.fgl", |path| {
            let rel = path.strip_prefix(root()).expect("inside the crate");
            let text = std::fs::read_to_string(path).expect("case");
            let expect = crate::common::expected_codes(&text);
            assert!(!expect.is_empty(), "{} has no `# expect:`", rel.display());
            // Relative to the crate root, the test's working folder: stable names.
            let failure = fglc::driver::check::check_spec(rel, None)
                .expect_err("a pre-work error");
            let codes: Vec<&str> = failure.diagnostics.iter().map(|d| d.code).collect();
            for e in &expect {
                assert!(codes.contains(&e.as_str()), "{}: {e} not in {codes:?}", rel.display());
            }
            assert!(failure.diagnostics.iter().all(|d| d.help.is_some()));
            insta::assert_snapshot!(
                "prework",
                fglc::diag::render(&failure.diagnostics, failure.source.as_ref(), false)
            );
            let s = path.to_str().expect("utf-8");
            assert_eq!(fglc(&["check", s]).status.code(), Some(2), "check {s}");
            let out = tempfile::tempdir().expect("dir");
            let t = Instant::now();
            let o = fglc(&["build", s, "-o", out.path().to_str().expect("utf-8"), "--quiet"]);
            assert_eq!(o.status.code(), Some(2), "build {s}");
            assert!(t.elapsed() < Duration::from_secs(20), "refused before the work");
            assert!(names(out.path()).is_empty(), "build {s} wrote {:?}", names(out.path()));
        });
    });
}

/// `fglc check` prints the estimate of the mesh's triangles and file size.
#[test]
fn check_prints_the_estimate() {
    let spec = crate::common::root().join("specs/cantilever.fgl");
    let o = fglc(&["check", spec.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("estimate: about")
            && text.contains("triangles")
            && text.contains("STL file about"),
        "{text}"
    );
}

/// Run `args` under a pseudo-terminal (util-linux `script`), with `env` set; returns what
/// the terminal showed, or `None` when `script` is not there.
fn on_a_terminal(args: &[&str], env: &[(&str, &str)]) -> Option<(i32, String)> {
    let script = ["/usr/bin/script", "/bin/script"]
        .into_iter()
        .find(|p| Path::new(p).exists())?;
    let mut cmd = fglc_bin().display().to_string();
    for a in args {
        cmd.push(' ');
        cmd.push_str(&format!("'{a}'"));
    }
    // A wide terminal, so that no bar wraps.
    let cmd = format!("stty cols 200 rows 50 2>/dev/null; {cmd}");
    let mut c = Command::new(script);
    c.args(["-qec", &cmd, "/dev/null"]).stdin(Stdio::null());
    c.env_remove("NO_COLOR")
        .env_remove("CLICOLOR_FORCE")
        .env_remove("CLICOLOR");
    c.env("TERM", "xterm-256color");
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().ok()?;
    Some((
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    ))
}

/// Issue 19 item 3: on a terminal, diagnostics are coloured unless `NO_COLOR` is set;
/// piped, they are plain unless `CLICOLOR_FORCE` is set.
#[test]
fn no_color_and_clicolor_force_are_honoured() {
    let bad = crate::common::root().join("tests/ui/unknown_key.fgl");
    let bad = bad.to_str().expect("utf-8");
    let esc = |s: &str| s.contains("\u{1b}[");
    if let Some((code, shown)) = on_a_terminal(&["check", bad], &[]) {
        assert_eq!(code, 2);
        assert!(esc(&shown), "coloured on a terminal: {shown:?}");
        let (_, plain) = on_a_terminal(&["check", bad], &[("NO_COLOR", "1")]).expect("script");
        assert!(!esc(&plain), "NO_COLOR on a terminal: {plain:?}");
        assert!(plain.contains("unknown key"), "{plain}");
    } else {
        eprintln!("no `script`: the terminal half of this test did not run");
    }
    let piped = |env: &[(&str, &str)]| {
        let mut c = Command::new(fglc_bin());
        c.args(["check", bad]).stdin(Stdio::null());
        c.env_remove("NO_COLOR").env_remove("CLICOLOR_FORCE");
        for (k, v) in env {
            c.env(k, v);
        }
        String::from_utf8_lossy(&c.output().expect("runs").stderr).into_owned()
    };
    assert!(!esc(&piped(&[])), "plain when piped");
    assert!(
        esc(&piped(&[("CLICOLOR_FORCE", "1")])),
        "CLICOLOR_FORCE colours a pipe"
    );
    assert!(
        !esc(&piped(&[("CLICOLOR_FORCE", "1"), ("NO_COLOR", "1")])),
        "NO_COLOR wins"
    );
}

/// Issue 19 item 1: on a terminal a build shows each stage's progress on stderr; piped or
/// with `--quiet` it shows none.
#[test]
fn progress_shows_on_a_terminal_only() {
    let dir = tempfile::tempdir().expect("dir");
    let p = spec(dir.path(), r#"mesh = "small.stl""#, true);
    let s = p.to_str().expect("utf-8");
    if let Some((code, shown)) = on_a_terminal(&["build", s], &[]) {
        assert_eq!(code, 0, "{shown}");
        for stage in ["optimize", "cells", "verify", "emit"] {
            assert!(shown.contains(stage), "{stage} not shown: {shown:?}");
        }
        assert!(
            shown.contains(" ETA ") && shown.contains("/s "),
            "done / total, rate and ETA: {shown:?}"
        );
        assert!(shown.contains("built and verified"), "{shown}");
        // Colour is SGR (`ESC [ … m`); line clearing (`ESC [2K`) is not colour.
        let sgr = |t: &str| {
            t.split("\u{1b}[").skip(1).any(|rest| {
                let n = rest.find(|c: char| !(c.is_ascii_digit() || c == ';'));
                n.is_some_and(|n| rest[n..].starts_with('m'))
            })
        };
        assert!(sgr(&shown), "coloured bars on a terminal");
        advances(&shown, "verify");
        let (_, plain) = on_a_terminal(&["build", s], &[("NO_COLOR", "1")]).expect("script");
        assert!(plain.contains(" ETA "), "{plain:?}");
        assert!(!sgr(&plain), "NO_COLOR: no colour in the bars: {plain:?}");
        let (_, quiet) = on_a_terminal(&["build", s, "--quiet"], &[]).expect("script");
        assert!(quiet.trim().is_empty(), "--quiet shows nothing: {quiet:?}");
    } else {
        eprintln!("no `script`: the terminal half of this test did not run");
    }
    let o = fglc(&["build", s]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        o.stderr.is_empty(),
        "piped: no progress: {:?}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Issue 19 item 2: `--quiet` says why a build exits 1, one line per reason on stderr.
#[test]
fn quiet_still_says_why_it_failed() {
    let dir = tempfile::tempdir().expect("dir");
    let p = spec(dir.path(), r#"mesh = "small.stl""#, false);
    // A uniform fraction beyond what the cell reaches: built, clamped, exit 1.
    let text = std::fs::read_to_string(&p)
        .expect("spec")
        .replace("uniform(18 %)", "uniform(90 %)");
    std::fs::write(&p, text).expect("spec");
    let o = fglc(&["build", p.to_str().expect("utf-8"), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(o.stdout.is_empty());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("fglc build small: WARNING: ") && lines[0].contains("outside"),
        "{err}"
    );
}

/// The `(done, total)` of every frame of `stage`'s bar that a terminal showed
/// (`STAGE [====>   ] DONE/TOTAL RATE ETA …`), escapes removed.
fn bar_counts(shown: &str, stage: &str) -> Vec<(String, String)> {
    let mut plain = String::new();
    let mut chars = shown.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            // CSI: `ESC [` parameters, then one final letter.
            if chars.next() == Some('[') {
                for c in chars.by_ref() {
                    if c.is_ascii_alphabetic() {
                        break;
                    }
                }
            }
        } else {
            plain.push(c);
        }
    }
    plain
        .split(['\r', '\n'])
        .filter_map(|line| {
            let rest = line.trim_start().strip_prefix(stage)?.strip_prefix(" [")?;
            let after = &rest[rest.find("] ")? + 2..];
            let (done, total) = after.split_whitespace().next()?.split_once('/')?;
            Some((done.to_string(), total.to_string()))
        })
        .collect()
}

/// `stage`'s bar was shown with one total and moved: at least two distinct done values,
/// and a frame with done = total.
fn advances(shown: &str, stage: &str) {
    let counts = bar_counts(shown, stage);
    assert!(!counts.is_empty(), "no {stage} bar: {shown:?}");
    let total = &counts[0].1;
    assert!(counts.iter().all(|c| &c.1 == total), "{stage}: {counts:?}");
    let done: std::collections::BTreeSet<&String> = counts.iter().map(|c| &c.0).collect();
    assert!(done.len() >= 2, "{stage} did not move: {counts:?}");
    assert!(
        done.contains(total),
        "{stage} never reached {total}: {counts:?}"
    );
}

/// Issue 19 item 1: the verifier's and the analysis' bars count real work on a terminal,
/// in `fglc build` and in `fglc verify`; piped, `fglc verify` shows nothing on stderr.
#[test]
fn verify_and_analyze_progress_advance_on_a_terminal() {
    let dir = tempfile::tempdir().expect("dir");
    let p = spec(dir.path(), r#"mesh = "small.stl""#, true);
    let text = std::fs::read_to_string(&p).expect("spec").replace(
        "  output {",
        "  analyze { resolution = 0.25 mm }\n  dfam { self_supporting_angle = 30 deg }\n  output {",
    );
    std::fs::write(&p, text).expect("spec");
    let s = p.to_str().expect("utf-8");
    let mesh = dir.path().join("small.stl");
    let m = mesh.to_str().expect("utf-8");
    // BCC's struts rise 35.26°, above the 30° limit: the part passes, so every run exits 0.
    if let Some((code, shown)) = on_a_terminal(&["build", s], &[("NO_COLOR", "1")]) {
        assert_eq!(code, 0, "{shown}");
        advances(&shown, "verify");
        advances(&shown, "analyze");
        assert!(shown.contains("self-intersection"), "pass names: {shown:?}");
        assert!(
            shown.contains("lattice: CG iteration"),
            "solver steps: {shown:?}"
        );
        let (code, shown) =
            on_a_terminal(&["verify", m, "--spec", s], &[("NO_COLOR", "1")]).expect("script");
        assert_eq!(code, 0, "{shown}");
        advances(&shown, "verify");
        assert!(shown.contains("overhang"), "the DFAM pass: {shown:?}");
    } else {
        eprintln!("no `script`: the terminal half of this test did not run");
        assert_eq!(fglc(&["build", s, "--quiet"]).status.code(), Some(0));
    }
    let o = fglc(&["verify", m]);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        o.stderr.is_empty(),
        "piped: no progress: {:?}",
        String::from_utf8_lossy(&o.stderr)
    );
}
