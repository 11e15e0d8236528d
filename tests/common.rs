//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Path of the `fglc` binary built for these tests.
pub fn fglc_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_fglc"))
}

/// Run `fglc` with arguments, no stdin.
pub fn fglc(args: &[&str]) -> Output {
    Command::new(fglc_bin())
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("the fglc binary runs")
}

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `shared/` beside the checkout (the verifier's mesh corpus lives there).
pub fn shared() -> PathBuf {
    if let Ok(p) = std::env::var("FGLC_SHARED") {
        return PathBuf::from(p);
    }
    root().join("..").join("shared")
}

/// The codes a failing input expects: `# expect: a, b` lines in its header
/// (comment and blank lines before the first line of the spec).
pub fn expected_codes(text: &str) -> Vec<String> {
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

/// The JSON report `name` written in `dir`.
pub fn report(dir: &Path, name: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join(name)).expect("report written");
    serde_json::from_str(&text).expect("report is JSON")
}

/// What every build of the source paper's example 1 (specs/cantilever.fgl, whatever its
/// cell type or cell size) must report: verified as one solid of one component, with
/// `central_cells` cells, inside the 20 × 10 × 1 mm domain box, and a volume fraction
/// within 1 % (relative) of its target. Returns (achieved, target).
pub fn assert_example_one_report(
    r: &serde_json::Value,
    central_cells: u64,
    what: &str,
) -> (f64, f64) {
    assert_eq!(r["verify"]["passed"], true, "{what}");
    assert_eq!(r["verify"]["watertight"], true, "{what}");
    assert_eq!(r["verify"]["outward"], true, "{what}");
    assert_eq!(r["verify"]["self_intersections"], 0, "{what}");
    assert_eq!(r["verify"]["solids"], 1, "{what}");
    assert_eq!(r["verify"]["components"], 1, "{what}");
    assert_eq!(r["lattice"]["central_cells"], central_cells, "{what}");
    assert_eq!(
        r["mesh"]["bbox_mm"],
        serde_json::json!([[0.0, 0.0, 0.0], [20.0, 10.0, 1.0]]),
        "{what}"
    );
    let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
    let target = r["lattice"]["target_volume_fraction"]
        .as_f64()
        .expect("number");
    assert!(
        (achieved - target).abs() < 0.01 * target,
        "{what}: {achieved} vs {target}"
    );
    (achieved, target)
}

/// The 3MF model's vertex coordinates (every `<vertex x= y= z=>`), file order.
pub fn model_vertices(path: &Path) -> Vec<[f64; 3]> {
    let file = std::fs::File::open(path).expect("written");
    let mut zip = zip::ZipArchive::new(file).expect("a zip package");
    let mut model = String::new();
    std::io::Read::read_to_string(
        &mut zip.by_name("3D/3dmodel.model").expect("the model part"),
        &mut model,
    )
    .expect("utf-8 model");
    let attr = |tag: &str, key: &str| -> f64 {
        let at = tag.find(&format!(" {key}=\"")).expect("attribute") + key.len() + 3;
        let end = tag[at..].find('"').expect("closing quote");
        tag[at..at + end].parse().expect("a number")
    };
    model
        .split("<vertex ")
        .skip(1)
        .map(|t| {
            let t = format!(" {t}");
            [attr(&t, "x"), attr(&t, "y"), attr(&t, "z")]
        })
        .collect()
}
