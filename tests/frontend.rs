//! The front end, driven by files: every spec in `specs/` must lower, and its IR text is a
//! golden file in `golden/ir/`; every file in `tests/ui/` must fail with the diagnostic
//! codes its `# expect:` header names, and its rendered (colourless) diagnostics are a
//! golden file in `golden/diag/`. Adding a file adds a test.

use crate::common::{fglc, root};
use fglc::diag::{render, SourceFile};
use std::path::Path;

/// The source as tests name it: a path relative to the crate root, so snapshots do not
/// depend on where the checkout lives.
fn source(path: &Path) -> SourceFile {
    let text = std::fs::read_to_string(path).expect("test input is UTF-8");
    let rel = path
        .strip_prefix(root())
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/");
    SourceFile::new(rel, text)
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The codes a failing input expects: `# expect: a, b` lines in its header.
fn expected_codes(text: &str) -> Vec<String> {
    text.lines()
        .take_while(|l| l.trim_start().starts_with('#') || l.trim().is_empty())
        .filter_map(|l| {
            l.trim_start()
                .trim_start_matches('#')
                .trim()
                .strip_prefix("expect:")
        })
        .flat_map(|rest| rest.split(',').map(|c| c.trim().to_string()))
        .filter(|c| !c.is_empty())
        .collect()
}

#[test]
fn specs_lower_to_golden_ir() {
    insta::with_settings!({snapshot_path => "../golden/ir", prepend_module_to_snapshot => false}, {
        insta::glob!("../specs", "*.fgl", |path| {
            let src = source(path);
            let name = file_name(path);
            let diag_snap = root().join("golden/diag").join(format!("diag@{name}.snap"));
            assert!(
                !diag_snap.exists(),
                "{name} lowers, but an error snapshot {} exists",
                diag_snap.display()
            );
            match fglc::lower::compile(&src) {
                Ok(design) => insta::assert_snapshot!("ir", design.to_string()),
                Err(diags) => panic!("{name} fails to lower:\n{}", render(&diags, Some(&src), false)),
            }
        });
    });
}

#[test]
fn invalid_specs_give_golden_diagnostics() {
    insta::with_settings!({snapshot_path => "../golden/diag", prepend_module_to_snapshot => false}, {
        insta::glob!("ui", "*.fgl", |path| {
            let src = source(path);
            let name = file_name(path);
            let expect = expected_codes(&src.text);
            assert!(!expect.is_empty(), "{name} has no `# expect: CODE` header");
            let ir_snap = root().join("golden/ir").join(format!("ir@{name}.snap"));
            assert!(!ir_snap.exists(), "{name} is a failing input, but an IR snapshot exists");
            match fglc::lower::compile(&src) {
                Ok(_) => panic!("{name} lowers, but it is in tests/ui and expects {expect:?}"),
                Err(diags) => {
                    let codes: Vec<&str> = diags.iter().map(|d| d.code).collect();
                    for e in &expect {
                        assert!(codes.contains(&e.as_str()), "{name}: expected {e}, got {codes:?}");
                    }
                    for d in &diags {
                        assert!(d.help.is_some(), "{name}: `{}` has no help", d.code);
                        assert!(!d.labels.is_empty(), "{name}: `{}` has no label", d.code);
                    }
                    insta::assert_snapshot!("diag", render(&diags, Some(&src), false));
                }
            }
        });
    });
}

#[test]
fn paper_example_numbers() {
    for (file, nx, ny) in [("cantilever.fgl", 20, 10), ("cantilever_hole.fgl", 25, 10)] {
        let src = source(&root().join("specs").join(file));
        let d = fglc::lower::compile(&src).expect("paper spec lowers");
        assert_eq!((d.grid.nx, d.grid.ny, d.grid.nz), (nx, ny, 1), "{file}");
        assert_eq!(d.grid.voxel, 1.0);
        assert_eq!(d.material.youngs_modulus, 2.1e4);
        assert_eq!(d.material.poisson_ratio, 0.3);
        // Fixed face x = 0: (ny + 1) × (nz + 1) nodes.
        assert_eq!(d.supports[0].nodes.len(), 11 * 2, "{file}");
        assert_eq!(d.supports[0].fix, [true; 3]);
        // The lower free edge: two nodes, 10 N shared.
        assert_eq!(d.loads[0].nodes.len(), 2, "{file}");
        assert_eq!(d.loads[0].force_per_node(), [0.0, -5.0, 0.0]);
        assert_eq!(
            d.lattice.grading,
            fglc::ir::Grading::Density {
                min: 0.2,
                max: 0.62
            }
        );
        for &n in &d.loads[0].nodes {
            let p = d.grid.node_position(n);
            assert_eq!((p[0], p[1]), (nx as f64, 0.0));
        }
    }
}

#[test]
fn cli_check_exit_codes() {
    for dir in ["specs", "tests/ui"] {
        let mut entries: Vec<_> = std::fs::read_dir(root().join(dir))
            .expect("folder exists")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "fgl"))
            .collect();
        entries.sort();
        for p in entries {
            let ps = p.to_string_lossy().into_owned();
            for cmd in ["check", "ir"] {
                let out = fglc(&[cmd, &ps]);
                let want = if dir == "specs" { 0 } else { 2 };
                assert_eq!(
                    out.status.code(),
                    Some(want),
                    "fglc {cmd} {ps}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }
}

#[test]
fn cli_missing_file_exits_2() {
    let out = fglc(&["check", "/no/such/spec.fgl"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}
