//! The front end, driven by files: every spec in `specs/` must lower, and its IR text is a
//! golden file in `golden/ir/`; every file in `tests/ui/` must fail with the diagnostic
//! codes its `# expect:` header names, and its rendered (colourless) diagnostics are a
//! golden file in `golden/diag/`. Adding a file adds a test.

use crate::common::{expected_codes, fglc, root};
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
            // Through the driver's front end, which reads the meshes a spec names.
            match fglc::driver::spec::compile_in(&src, path.parent().expect("folder")).map(|(d, _)| d) {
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
            // The folder relative to the crate root (the tests' working folder), so that
            // a path in a message does not depend on where the checkout lives.
            let folder = path.parent().expect("folder");
            let folder = folder.strip_prefix(root()).unwrap_or(folder);
            match fglc::driver::spec::compile_in(&src, folder) {
                Ok(_) => panic!("{name} lowers, but it is in tests/ui and expects {expect:?}"),
                Err(diags) => {
                    let codes: Vec<&str> = diags.iter().map(|d| d.code).collect();
                    if name.contains("several_errors") {
                        assert!(diags.len() >= 3, "{name}: only {} errors reported", diags.len());
                    }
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
        // The lower free edge: two nodes, one segment, 10 N shared by half lengths.
        assert_eq!(d.loads[0].nodes.len(), 2, "{file}");
        assert!(d.loads[0].node_forces().all(|(_, f)| f == [0.0, -5.0, 0.0]));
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
        // The same numbers, as the IR golden file states them.
        let golden = std::fs::read_to_string(root().join(format!("golden/ir/ir@{file}.snap")))
            .expect("IR golden exists");
        for line in [
            format!("grid {nx} x {ny} x 1 voxels of 1 mm"),
            "support root: 22 nodes".to_string(),
            "load tip: 2 nodes".to_string(),
            "total force [0, -10, 0] N, case default".to_string(),
            "share 1/2 = [0, -5, 0] N on 2 nodes:".to_string(),
            "material: youngs_modulus 21000 MPa, poisson_ratio 0.3".to_string(),
            "grading density(min 0.2, max 0.62)".to_string(),
        ] {
            assert!(golden.contains(&line), "{file}: golden lacks `{line}`");
        }
    }
}

#[test]
fn dfam_drainable_lowers_as_a_word() {
    let spec = std::fs::read_to_string(root().join("specs/uniform_block.fgl")).expect("spec");
    let with = |line: &str| {
        let text = spec.replacen("dfam {", &format!("dfam {{\n    {line}"), 1);
        assert_ne!(text, spec, "uniform_block.fgl has a dfam block");
        fglc::lower::compile(&SourceFile::new("drain.fgl", text))
    };
    assert!(
        !fglc::lower::compile(&SourceFile::new("plain.fgl", spec.clone()))
            .expect("lowers")
            .dfam
            .drainable
    );
    assert!(with("drainable = true").expect("lowers").dfam.drainable);
    assert!(!with("drainable = false").expect("lowers").dfam.drainable);
    let errors = with("drainable = 1").expect_err("a number is not a word");
    assert!(
        errors.iter().any(|d| d.code == "fgl::lower::wrong_type"),
        "{errors:?}"
    );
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
fn cli_unreadable_inputs_exit_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let latin1 = dir.path().join("latin1.fgl");
    std::fs::write(&latin1, b"design caf\xe9 { }\n").expect("write");
    let empty = dir.path().join("empty.fgl");
    std::fs::write(&empty, b"").expect("write");
    for (p, says) in [
        (latin1.as_path(), "not UTF-8"),
        (empty.as_path(), "the spec is empty"),
        (dir.path(), "directory"),
    ] {
        for cmd in ["check", "ir", "fmt"] {
            let out = fglc(&[cmd, &p.to_string_lossy()]);
            assert_eq!(out.status.code(), Some(2), "fglc {cmd} {}", p.display());
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains(says), "fglc {cmd} {}: {err}", p.display());
        }
    }
}

/// The binary end to end on mutated specs: every run ends with 0 or 2, never a panic
/// (101) or a signal. The library-level property tests below cover many more inputs.
#[test]
fn cli_mutated_specs_exit_0_or_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = std::fs::read_to_string(root().join("specs/cantilever_hole.fgl")).expect("spec");
    let n = 40;
    for i in 0..n {
        let mut t = text.clone();
        let mut a = i * t.len() / n;
        while !t.is_char_boundary(a) {
            a -= 1;
        }
        let mut b = (a + 1 + i % 9).min(t.len());
        while !t.is_char_boundary(b) {
            b -= 1;
        }
        t.replace_range(a..b, if i % 2 == 0 { "" } else { "]" });
        let p = dir.path().join(format!("m{i}.fgl"));
        std::fs::write(&p, &t).expect("write");
        for cmd in ["check", "ir"] {
            let out = fglc(&[cmd, &p.to_string_lossy()]);
            let code = out.status.code();
            assert!(
                code == Some(0) || code == Some(2),
                "fglc {cmd} on mutation {i} exited {code:?}:\n{t}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

#[test]
fn cli_missing_file_exits_2() {
    let out = fglc(&["check", "/no/such/spec.fgl"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

/// Every file the parser accepts, with its path.
fn parseable_inputs() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for dir in ["specs", "tests/ui"] {
        let mut paths: Vec<_> = std::fs::read_dir(root().join(dir))
            .expect("folder exists")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "fgl"))
            .collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).expect("UTF-8");
            if fglc::syntax::parse(&text).is_ok() {
                out.push((p.display().to_string(), text));
            }
        }
    }
    out
}

/// What lowering makes of a text: the IR text, or the list of diagnostic codes.
fn meaning(text: &str) -> Result<String, Vec<&'static str>> {
    fglc::lower::compile(&SourceFile::new("x.fgl", text))
        .map(|d| d.to_string())
        .map_err(|ds| ds.iter().map(|d| d.code).collect())
}

#[test]
fn fmt_is_idempotent_keeps_comments_and_meaning() {
    let inputs = parseable_inputs();
    assert!(inputs.len() > 40, "only {} parseable inputs", inputs.len());
    for (path, text) in inputs {
        let ast = fglc::syntax::parse(&text).expect("parses");
        let once = fglc::syntax::format::format(&ast, &text);
        let ast2 = fglc::syntax::parse(&once)
            .unwrap_or_else(|_| panic!("{path}: formatted text does not parse:\n{once}"));
        let twice = fglc::syntax::format::format(&ast2, &once);
        assert_eq!(once, twice, "{path}: fmt is not idempotent");
        let texts = |a: &fglc::syntax::ast::Spec| {
            a.comments
                .iter()
                .map(|c| c.text.trim_end().to_string())
                .collect::<Vec<_>>()
        };
        assert_eq!(texts(&ast), texts(&ast2), "{path}: comments changed");
        assert_eq!(
            meaning(&text),
            meaning(&once),
            "{path}: fmt changed the meaning"
        );
    }
}

#[test]
fn shipped_specs_are_canonical() {
    for file in ["cantilever.fgl", "cantilever_hole.fgl", "uniform_block.fgl"] {
        let p = root().join("specs").join(file);
        let out = fglc(&["fmt", "--check", &p.to_string_lossy()]);
        assert_eq!(out.status.code(), Some(0), "{file} is not canonical");
    }
}

#[test]
fn cli_fmt_rewrites_checks_and_refuses_broken_files() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join("messy.fgl");
    let messy = "# keep me\ndesign m{domain{size=[4mm,4 mm,4 mm],voxel=1mm} # trailing\n\
                 material{youngs_modulus=21GPa,poisson_ratio=0.3}\
                 lattice{cell=bcc grading=uniform(30%)}}\n";
    std::fs::write(&p, messy).expect("write");
    let ps = p.to_string_lossy().into_owned();
    assert_eq!(fglc(&["fmt", "--check", &ps]).status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(&p).expect("read"),
        messy,
        "--check wrote"
    );
    assert_eq!(fglc(&["fmt", &ps]).status.code(), Some(0));
    let formatted = std::fs::read_to_string(&p).expect("read");
    assert!(formatted.contains("# keep me") && formatted.contains("  # trailing"));
    assert!(
        formatted.contains("    size  = [4 mm, 4 mm, 4 mm]\n"),
        "{formatted}"
    );
    assert_eq!(fglc(&["fmt", "--check", &ps]).status.code(), Some(0));
    assert_eq!(fglc(&["check", &ps]).status.code(), Some(0));
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.file_name()))
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    // A file that does not parse is an input error and is left alone.
    let broken = "design b { domain { size = [1 mm, 1 mm, 1 mm }\n";
    std::fs::write(&p, broken).expect("write");
    assert_eq!(fglc(&["fmt", &ps]).status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&p).expect("read"), broken);
}

mod no_panic {
    //! Property tests: no input makes the front end panic, and whatever parses formats
    //! to a fixed point. The mutations are edits a user (or a bad merge) makes: deleting,
    //! duplicating and inserting pieces of a valid spec, and splicing in tokens.

    use super::*;
    use proptest::prelude::*;

    const TOKENS: &[&str] = &[
        "{",
        "}",
        "[",
        "]",
        "(",
        ")",
        ",",
        "=",
        "#",
        "\"",
        "\n",
        " ",
        "%",
        "-",
        "+z",
        "1e999",
        "0",
        "-1",
        "1.5",
        "mm",
        "voxel",
        "N",
        "GPa",
        "deg",
        "design",
        "domain",
        "void",
        "solid",
        "box",
        "polygon",
        "face(x_min)",
        "edge(x_max, y_min)",
        "point([1 mm, 0 mm, 0 mm])",
        "density(min = 1 %, max = 2 %)",
        "uniform(50 %)",
        "optimize { }",
        "support s { }",
        "load l { }",
        "\u{0}",
        "é",
        "1e-400",
        "99999999999",
        "[[0 mm, 0 mm], [1 mm, 0 mm]]",
        // Version 2 words, so the mutations reach their (lowered or refused) paths too.
        "body",
        "origin",
        "cylinder([0 mm, 0 mm, 0 mm], [0 mm, 0 mm, 1 mm], 1 mm)",
        "mesh(\"part.stl\")",
        "case c { weight = 2 }",
        "case = c",
        "cell = octet",
        "cell_size = 2 voxel",
        "skin = 0.5 mm",
        "skeleton = \"s.3mf\"",
        "drainable = true",
        "analyze { }",
        "output { }",
        "dfam { }",
    ];

    /// The seeds the mutations start from: every shipped spec and every diagnostic
    /// reproducer of tests/ui (and its prework cases), in name order.
    fn specs() -> &'static [String] {
        static SEEDS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        SEEDS.get_or_init(|| {
            let mut paths = Vec::new();
            for dir in ["specs", "tests/ui", "tests/ui/prework"] {
                for e in std::fs::read_dir(root().join(dir)).expect("seed folder") {
                    let p = e.expect("entry").path();
                    if p.extension().is_some_and(|x| x == "fgl") {
                        paths.push(p);
                    }
                }
            }
            paths.sort();
            paths
                .iter()
                .map(|p| std::fs::read_to_string(p).expect("seed"))
                .collect()
        })
    }

    /// Char boundary at or before `i`.
    fn floor(s: &str, i: usize) -> usize {
        let mut i = i.min(s.len());
        while !s.is_char_boundary(i) {
            i -= 1;
        }
        i
    }

    #[derive(Clone, Debug)]
    enum Edit {
        Delete(usize, usize),
        Duplicate(usize, usize),
        Insert(usize, usize),
    }

    fn edit() -> impl Strategy<Value = Edit> {
        prop_oneof![
            (any::<usize>(), 0usize..40).prop_map(|(a, n)| Edit::Delete(a, n)),
            (any::<usize>(), 0usize..80).prop_map(|(a, n)| Edit::Duplicate(a, n)),
            (any::<usize>(), 0..TOKENS.len()).prop_map(|(a, t)| Edit::Insert(a, t)),
        ]
    }

    fn apply(mut s: String, edits: &[Edit]) -> String {
        for e in edits {
            if s.is_empty() {
                break;
            }
            match *e {
                Edit::Delete(a, n) => {
                    let a = floor(&s, a % s.len());
                    let b = floor(&s, a + n);
                    s.replace_range(a..b, "");
                }
                Edit::Duplicate(a, n) => {
                    let a = floor(&s, a % s.len());
                    let b = floor(&s, a + n);
                    let piece = s[a..b].to_string();
                    s.insert_str(b, &piece);
                }
                Edit::Insert(a, t) => {
                    let a = floor(&s, a % s.len());
                    s.insert_str(a, TOKENS[t]);
                }
            }
        }
        s
    }

    /// The whole front end on one text: must return, never panic; a parse must format to
    /// a fixed point; every error must have a code, a label inside the text and help.
    fn exercise(text: &str) {
        let src = SourceFile::new("fuzz.fgl", text);
        match fglc::lower::compile(&src) {
            Ok(d) => {
                let _ = d.to_string();
            }
            Err(diags) => {
                assert!(!diags.is_empty());
                for d in &diags {
                    assert!(d.code.starts_with("fgl::"), "{}", d.code);
                    assert!(
                        !d.code.ends_with("::internal"),
                        "internal error on:\n{text}"
                    );
                    assert!(d.help.is_some(), "{} has no help", d.code);
                    for l in &d.labels {
                        assert!(l.span.start <= l.span.end && l.span.end <= text.len());
                    }
                }
                let _ = render(&diags, Some(&src), false);
            }
        }
        if let Ok(ast) = fglc::syntax::parse(text) {
            let once = fglc::syntax::format::format(&ast, text);
            let ast2 = fglc::syntax::parse(&once).expect("formatted text parses");
            assert_eq!(once, fglc::syntax::format::format(&ast2, &once));
        }
    }

    proptest! {
        // 400 cases each by default (well under a second); FGLC_FUZZ_CASES=100000 for a
        // long run.
        #![proptest_config(ProptestConfig {
            cases: std::env::var("FGLC_FUZZ_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(400),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn arbitrary_text(text in "\\PC{0,200}") {
            exercise(&text);
        }

        #[test]
        fn arbitrary_token_soup(toks in proptest::collection::vec(0..TOKENS.len(), 0..60)) {
            let text: String = toks.iter().map(|&t| TOKENS[t]).collect::<Vec<_>>().join(" ");
            exercise(&format!("design d {{ {text} }}"));
        }

        #[test]
        fn mutated_specs(which in any::<usize>(), edits in proptest::collection::vec(edit(), 1..6)) {
            let seeds = specs();
            let text = apply(seeds[which % seeds.len()].clone(), &edits);
            exercise(&text);
        }
    }
}

#[test]
fn load_design_and_the_dfam_step() {
    use fglc::driver::spec::{load_design, load_design_with_spans};
    use fglc::lower::check_dfam_against_map;
    let path = root().join("specs/cantilever.fgl");
    let (design, src) = load_design(&path).expect("loads");
    assert_eq!(design.name, "cantilever");
    assert!(src.name.ends_with("cantilever.fgl"));
    let (design, spans, src) = load_design_with_spans(&path).expect("loads");
    // A map giving 0.1 mm struts at every volume fraction breaks min_strut_diameter
    // (0.15 mm); one giving 0.2 mm passes.
    let thin = |_: f64| 0.1;
    let diags = check_dfam_against_map(&design, &spans, &thin);
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0].code, "fgl::dfam::min_strut");
    let text = render(&diags, Some(&src), false);
    assert!(
        text.contains("min = 20 %") && text.contains("min_strut_diameter = 0.15 mm"),
        "{text}"
    );
    let ok = |_: f64| 0.2;
    assert!(check_dfam_against_map(&design, &spans, &ok).is_empty());
    // A broken spec is a Failure with its source, exit 2.
    let bad = root().join("tests/ui/unknown_key.fgl");
    let fail = load_design(&bad).expect_err("fails");
    assert_eq!(fail.exit, 2);
    assert!(fail.source.is_some());
}

/// The cantilever of `specs/` with `extra` lines of keys inserted into its `material`.
fn with_material_keys(n: usize) -> String {
    let text = std::fs::read_to_string(root().join("specs/cantilever.fgl")).expect("spec");
    let keys: String = (0..n).map(|i| format!("    bogus_{i} = 1 mm\n")).collect();
    text.replace(
        "    poisson_ratio  = 0.3\n",
        &format!("    poisson_ratio  = 0.3\n{keys}"),
    )
}

/// Issue 13.9: thousands of errors of meaning print a screenful and take linear time. (The
/// front end once took 21 s of CPU and printed 220 000 lines for 20 000 unknown keys, and
/// did not finish 400 000 in two minutes.)
#[test]
fn many_errors_are_capped_and_take_linear_time() {
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join("many.fgl");
    std::fs::write(&p, with_material_keys(20_000)).expect("write");
    let start = std::time::Instant::now();
    let out = fglc(&["check", &p.to_string_lossy()]);
    let took = start.elapsed();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    let lines = err.lines().count();
    assert!(lines < 400, "{lines} lines for 20 000 errors");
    assert!(err.contains("19980 more errors not shown"), "{err}");
    assert!(took.as_secs_f64() < 20.0, "20 000 errors took {took:?}");

    let text = with_material_keys(400_000);
    let start = std::time::Instant::now();
    let diags = fglc::lower::compile(&SourceFile::new("many.fgl", text.as_str()))
        .expect_err("unknown keys");
    let rendered = render(
        &diags,
        Some(&SourceFile::new("many.fgl", text.as_str())),
        false,
    );
    let took = start.elapsed();
    assert_eq!(diags.len(), fglc::lower::MAX_ERRORS + 1);
    assert_eq!(diags[0].code, "fgl::lower::unknown_key");
    assert!(diags[0].message.contains("bogus_0"), "{}", diags[0].message);
    assert!(
        diags[19].message.contains("bogus_19"),
        "{}",
        diags[19].message
    );
    assert_eq!(diags[20].code, "fgl::lower::too_many_errors");
    assert!(
        diags[20].message.starts_with("399980 more"),
        "{}",
        diags[20].message
    );
    assert!(rendered.lines().count() < 400);
    assert!(took.as_secs_f64() < 30.0, "400 000 errors took {took:?}");
}

/// A spec larger than the front end reads is refused before parsing.
#[test]
fn oversized_spec_is_refused() {
    let mut text = String::from("design big {\n");
    while text.len() <= 16 << 20 {
        text.push_str("# padding padding padding padding padding padding padding padding\n");
    }
    text.push_str("}\n");
    let diags = fglc::syntax::parse(&text).expect_err("too large");
    assert_eq!(diags[0].code, "fgl::syntax::too_large");
}

/// Issue 13.3: no control character from input reaches the terminal through a diagnostic —
/// not from a message, a label, help, the file name, nor the source excerpt.
#[test]
fn diagnostics_escape_control_characters() {
    use fglc::diag::{Diagnostic, Span};
    let hostile = "\u{1b}]0;owned\u{7}\u{1b}[2J\r\u{202e}";
    let text = format!("design d {{ # {hostile}\n}}\n");
    let src = SourceFile::new(format!("a{hostile}.fgl"), text.as_str());
    let d = Diagnostic::error("fgl::test::hostile", format!("message {hostile}"))
        .with_label(Span::new(0, 6), format!("label {hostile}"))
        .with_help(format!("help {hostile}"))
        .with_note(Span::new(13, 14), format!("note {hostile}"));
    let out = render(&[d], Some(&src), false);
    let bad: Vec<char> = out
        .chars()
        .filter(|&c| c != '\n' && fglc::diag::is_control(c))
        .collect();
    assert!(bad.is_empty(), "control characters {bad:?} in:\n{out}");
    assert!(out.contains("message \\u{1b}]0;owned\\u{7}"), "{out}");
    assert!(out.contains("help \\u{1b}"), "{out}");

    // The same through the binary: a file whose name holds an escape sequence.
    let dir = tempfile::tempdir().expect("temp dir");
    let p = dir.path().join("x\u{1b}[2J.fgl");
    std::fs::write(&p, "design d { domain { } }\n").expect("write");
    let out = fglc(&["check", &p.to_string_lossy()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        !out.stderr.contains(&0x1b),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Issue 13.1: an output path that leaves the output folder stops the build before any
/// work, and nothing is written outside.
#[test]
fn build_refuses_output_paths_outside_the_folder() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out_dir = dir.path().join("out");
    let spec = root().join("tests/ui/output_path_parent.fgl");
    let out = fglc(&[
        "build",
        &spec.to_string_lossy(),
        "-o",
        &out_dir.to_string_lossy(),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("fgl::lower::path_outside"));
    assert!(!dir.path().join("victim").exists());
}

/// Issue 13.17: the ranges the front end accepts are ranges the pipeline serves. At the
/// corners of the voxel, Young's modulus and force ranges, a small design optimizes,
/// builds and verifies (exit 0); just outside them, `check` refuses with a span.
#[test]
fn numeric_range_corners_build() {
    let spec = |h: f64, e: &str, f: &str| {
        format!(
            "design t {{
  domain {{ size = [{} mm, {} mm, {} mm]  voxel = {h} mm }}
  material {{ youngs_modulus = {e} MPa  poisson_ratio = 0.3 }}
  support root {{ on = face(x_min)  fix = all }}
  load tip {{ on = edge(x_max, y_min)  force = [0 N, -{f} N, 0 N] }}
  optimize {{ volume_fraction = 30 %  max_iterations = 10 }}
  lattice {{ cell = bcc  grading = density(min = 20 %, max = 62 %) }}
}}
",
            4.0 * h,
            2.0 * h,
            2.0 * h
        )
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let corners = [
        (1e-6, "1e-6", "1e12"),
        (1e-6, "1e7", "1e-9"),
        (2.5e8, "1e7", "1e-9"),
        (2.5e8, "1e-6", "1e12"),
    ];
    for (i, (h, e, f)) in corners.iter().enumerate() {
        let p = dir.path().join(format!("c{i}.fgl"));
        std::fs::write(&p, spec(*h, e, f)).expect("write");
        let o = dir.path().join(format!("out{i}"));
        let out = fglc(&[
            "build",
            &p.to_string_lossy(),
            "-o",
            &o.to_string_lossy(),
            "--quiet",
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "voxel {h} mm, E {e} MPa, F {f} N: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for (h, e, f) in [
        (1e-7, "1", "1"),
        (1.0, "1e8", "1"),
        (1.0, "1e-7", "1"),
        (1.0, "1", "1e13"),
        (1.0, "1", "1e-10"),
    ] {
        let text = spec(h, e, f);
        let codes: Vec<&str> = match fglc::lower::compile(&SourceFile::new("t.fgl", text.as_str()))
        {
            Ok(_) => Vec::new(),
            Err(d) => d.iter().map(|d| d.code).collect(),
        };
        assert_eq!(
            codes,
            vec!["fgl::lower::out_of_range"],
            "voxel {h}, E {e}, F {f}"
        );
    }
}
