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
    assert_fraction_on_target(r, what)
}

/// A report's achieved `lattice.volume_fraction` within 1 % (relative) of its target.
/// Returns (achieved, target).
pub fn assert_fraction_on_target(r: &serde_json::Value, what: &str) -> (f64, f64) {
    let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
    let target = r["lattice"]["target_volume_fraction"]
        .as_f64()
        .expect("number");
    assert!(
        (achieved - target).abs() < 0.01 * target,
        "{what}: volume fraction {achieved} vs target {target}"
    );
    (achieved, target)
}

/// Points of the bracket's solid boss around its bore (axis at (cx, cy), radii 3.4–5.9 mm,
/// heights 0.05–3.95 mm), `n` of them spread by fixed strides: each must be inside `m`.
pub fn assert_boss_is_material(m: &fglc::mesh::Mesh, (cx, cy): (f64, f64), n: usize) {
    use fglc::body::winding::{InsideTest, Side};
    let out = InsideTest::new(m);
    for k in 0..n {
        let a = k as f64 * 0.37;
        let rr = 3.4 + 2.5 * ((k * 37 % 100) as f64 / 100.0);
        let z = 0.05 + 3.9 * ((k * 53 % 100) as f64 / 100.0);
        let p = [cx + rr * a.cos(), cy + rr * a.sin(), z];
        assert_eq!(
            out.side(p),
            Side::Inside,
            "boss point {p:?} is not material"
        );
    }
}

/// The 3MF model's vertex coordinates (every `<vertex x= y= z=>`), file order.
pub fn model_vertices(path: &Path) -> Vec<[f64; 3]> {
    let model = model_xml(path);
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

/// Sample points of a skinned plate's wall, with their depths: between each face of the
/// box `[0, size]` and t − tol inside it (the top and bottom faces, the x faces, away from
/// the edges), and around a z-axis bore `(cx, cy, rb)` — meshed up to `tol` outside its
/// exact circle, so sampled from there — leaving out face points over the bore.
pub fn skin_points(
    size: [f64; 3],
    (cx, cy, rb): (f64, f64, f64),
    t: f64,
    tol: f64,
) -> Vec<([f64; 3], f64)> {
    let mut out = Vec::new();
    for k in 0..300 {
        let u = ((k * 37) % 100) as f64 / 100.0;
        let v = ((k * 61) % 100) as f64 / 100.0;
        let d = 0.02 + (t - tol - 0.04) * ((k * 29 % 100) as f64 / 100.0);
        let (p, d) = match k % 3 {
            0 => (
                [
                    0.5 + (size[0] - 1.0) * u,
                    0.5 + (size[1] - 1.0) * v,
                    if k % 2 == 0 { d } else { size[2] - d },
                ],
                d,
            ),
            1 => (
                [
                    if k % 2 == 0 { d } else { size[0] - d },
                    0.5 + (size[1] - 1.0) * u,
                    0.5 + (size[2] - 1.0) * v,
                ],
                d,
            ),
            _ => {
                let a = 2.0 * std::f64::consts::PI * u;
                let d = tol + 0.01 + (t - 2.0 * tol - 0.02) * ((k * 29 % 100) as f64 / 100.0);
                (
                    [
                        cx + (rb + d) * a.cos(),
                        cy + (rb + d) * a.sin(),
                        0.5 + (size[2] - 1.0) * v,
                    ],
                    d,
                )
            }
        };
        let over_bore = ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt() < rb + t;
        if k % 3 == 0 && over_bore {
            continue;
        }
        out.push((p, d));
    }
    out
}

/// The text of a 3MF package's model part.
pub fn model_xml(path: &Path) -> String {
    let file = std::fs::File::open(path).expect("written");
    let mut zip = zip::ZipArchive::new(file).expect("a zip package");
    let mut model = String::new();
    std::io::Read::read_to_string(
        &mut zip.by_name("3D/3dmodel.model").expect("the model part"),
        &mut model,
    )
    .expect("utf-8 model");
    model
}

/// Every vertex and triangle centroid of `m`.
pub fn samples(m: &fglc::mesh::Mesh) -> Vec<[f64; 3]> {
    let mut s = m.positions.clone();
    s.extend((0..m.triangles.len()).map(|t| {
        let [a, b, c] = m.triangle_points(t);
        std::array::from_fn(|k| (a[k] + b[k] + c[k]) / 3.0)
    }));
    s
}

/// Distance from the z axis through `(cx, cy)`.
pub fn rho(p: [f64; 3], cx: f64, cy: f64) -> f64 {
    ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt()
}

/// How far outside an exact surface a written point may lie: what rounding to f32 (STL)
/// and the Booleans' tolerance move a vertex, at 30 mm.
pub const SLACK: f64 = 1e-4;

/// No point of `pts` outside the closed mesh `body` by more than [`SLACK`].
pub fn assert_inside_body(what: &str, body: &fglc::mesh::Mesh, pts: &[[f64; 3]]) {
    use fglc::body::winding::{InsideTest, Side};
    let t = InsideTest::new(body);
    for &p in pts {
        if t.side(p) == Side::Outside {
            // Allowed only within SLACK of the surface (a vertex on it, rounded).
            let near = (0..body.triangles.len()).any(|k| {
                let q = fglc::verify::distance::closest_on_triangle(p, body.triangle_points(k));
                (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>().sqrt() < SLACK
            });
            assert!(near, "{what}: material at {p:?}, outside the body");
        }
    }
}

/// The puck's cut follows its round surface (Ø24 about (12, 12)): in each of 12 sectors
/// some point of `pts` lies within 0.1 mm of the rim.
pub fn assert_reaches_the_puck_rim(pts: &[[f64; 3]]) {
    let mut far = [0.0f64; 12];
    for &p in pts {
        let s = (((p[1] - 12.0).atan2(p[0] - 12.0) + std::f64::consts::PI)
            / (2.0 * std::f64::consts::PI)
            * 12.0) as usize;
        far[s.min(11)] = far[s.min(11)].max(rho(p, 12.0, 12.0));
    }
    for (s, d) in far.iter().enumerate() {
        assert!(*d > 11.9, "sector {s}: material reaches only {d} of 12 mm");
    }
}

/// A grid of `nx × ny × nz` voxels of 1 mm.
pub fn unit_grid(nx: usize, ny: usize, nz: usize) -> fglc::ir::Grid {
    fglc::ir::Grid::new(fglc::ir::Dims::new([nx, ny, nz]), 1.0)
}

/// Write `spec` as part.fgl in a temporary folder (with `files` from specs/ beside it) and
/// build it; the build must exit 0. The folder holds its outputs.
pub fn build_in_temp(spec: &str, files: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    for f in files {
        std::fs::copy(root().join("specs").join(f), dir.path().join(f)).expect("copies");
    }
    let path = dir.path().join("part.fgl");
    std::fs::write(&path, spec).expect("writes");
    let out = fglc(&["build", path.to_str().expect("utf-8"), "--quiet"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// Build `spec` in a temporary folder (with `files` from specs/ beside it) and return its
/// report and its mesh as written; the build must succeed and `fglc verify` must pass the
/// written STL (f32 coordinates) as well.
pub fn build_part(spec: &str, files: &[&str]) -> (serde_json::Value, fglc::mesh::Mesh) {
    let dir = build_in_temp(spec, files);
    let stl = dir.path().join("part.stl");
    let verified = fglc(&["verify", stl.to_str().expect("utf-8")]);
    assert_eq!(
        verified.status.code(),
        Some(0),
        "fglc verify on the written part: {}",
        String::from_utf8_lossy(&verified.stdout)
    );
    let read = |p: &Path| std::fs::read(p).expect("output");
    let report: serde_json::Value =
        serde_json::from_slice(&read(&dir.path().join("part.report.json"))).expect("json");
    let mesh = fglc::mesh::io::read_mesh(&read(&stl), "part.stl").expect("mesh");
    (report, fglc::mesh::weld::weld(&mesh))
}

/// 200 points spread through the box [lo, hi] (2 % in from each face): the points a part
/// test expects to be material inside a solid region.
pub fn box_points(lo: [f64; 3], hi: [f64; 3]) -> Vec<[f64; 3]> {
    (0..200)
        .map(|k| {
            std::array::from_fn(|q| {
                let u = (k * [37, 61, 29][q] % 100) as f64 / 100.0;
                lo[q] + (hi[q] - lo[q]) * (0.02 + 0.96 * u)
            })
        })
        .collect()
}
