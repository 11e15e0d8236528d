//! Benchmark: `fglc verify`'s self-intersection test on clean meshes of 1 M and 5 M
//! triangles (a fine torus, and a grid of many small tori — a many-body part), on 1
//! thread and on all cores, beside CGAL's `PMP::does_self_intersect` on the same file
//! (bench/cgal/, built by bench/cgal/build.sh) when that harness is built.
//!
//! Each measurement runs in a fresh child process so that its peak memory (VmHWM from
//! /proc/self/status) is its own. Meshes are generated once into target/bench-meshes/ as
//! binary STL with f32-exact coordinates, so both tools read identical numbers.
//!
//! `cargo bench --bench verify` (all cases) or `cargo bench --bench verify -- torus-1m`.

mod common;

use common::{cpu_seconds, vm_hwm_kb};
use fglc::ir::MeshFormat;
use fglc::mesh::io::{read_mesh, write_mesh};
use fglc::mesh::Mesh;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// A torus of `n` × `m` quads (2nm triangles), major radius 100 mm, minor 30 mm, with
/// coordinates rounded to f32, centred at `c`.
fn torus(n: usize, m: usize, c: [f64; 3], scale: f64, out: &mut Mesh) {
    let base = out.positions.len() as u32;
    let (big, small) = (100.0 * scale, 30.0 * scale);
    for i in 0..n {
        let u = std::f64::consts::TAU * i as f64 / n as f64;
        for j in 0..m {
            let v = std::f64::consts::TAU * j as f64 / m as f64;
            let r = big + small * v.cos();
            let p = [
                c[0] + r * u.cos(),
                c[1] + r * u.sin(),
                c[2] + small * v.sin(),
            ];
            out.positions.push(p.map(|x| x as f32 as f64));
        }
    }
    let id = |i: usize, j: usize| base + ((i % n) * m + (j % m)) as u32;
    for i in 0..n {
        for j in 0..m {
            let (a, b, cc, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            out.triangles.push([a, b, cc]);
            out.triangles.push([a, cc, d]);
        }
    }
}

struct Case {
    name: &'static str,
    build: fn() -> Mesh,
}

const CASES: [Case; 3] = [
    Case {
        name: "torus-1m",
        build: || {
            let mut m = Mesh::new();
            torus(1000, 500, [0.0; 3], 1.0, &mut m);
            m
        },
    },
    Case {
        name: "torus-5m",
        build: || {
            let mut m = Mesh::new();
            torus(2500, 1000, [0.0; 3], 1.0, &mut m);
            m
        },
    },
    Case {
        // 10 × 10 × 10 tori of 1 000 triangles each, 1 M in all.
        name: "grid1000-1m",
        build: || {
            let mut m = Mesh::new();
            for i in 0..10 {
                for j in 0..10 {
                    for k in 0..10 {
                        let c = [i as f64 * 300.0, j as f64 * 300.0, k as f64 * 100.0];
                        torus(25, 20, c, 1.0, &mut m);
                    }
                }
            }
            m
        },
    },
];

/// Child: read the file, weld, time the self-intersection check and the whole verify.
fn child(path: &Path, threads: usize) {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .expect("thread pool");
    let bytes = std::fs::read(path).expect("mesh file");
    let mesh = read_mesh(&bytes, &path.display().to_string()).expect("readable");
    drop(bytes);
    let t = Instant::now();
    let welded = fglc::mesh::weld::weld(&mesh);
    drop(mesh);
    let weld_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let c = cpu_seconds();
    let si = fglc::verify::self_intersections_tiled(&welded, fglc::verify::SELF_INTERSECTION_SLAB);
    let si_s = t.elapsed().as_secs_f64();
    let si_cpu = cpu_seconds() - c;
    let si_hwm = vm_hwm_kb().unwrap_or(0);
    let t = Instant::now();
    let v = fglc::verify::verify(&welded, None);
    let verify_s = t.elapsed().as_secs_f64();
    println!(
        "{} {} {:.4} {:.4} {:.4} {} {} {} {:.2}",
        welded.triangles.len(),
        si.0,
        weld_s,
        si_s,
        verify_s,
        si_hwm,
        vm_hwm_kb().unwrap_or(0),
        v.verify.passed,
        si_cpu
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--child") {
        child(
            Path::new(&args[i + 1]),
            args[i + 2].parse().expect("threads"),
        );
        return;
    }
    let filter: Vec<&String> = args[1..].iter().filter(|a| !a.starts_with('-')).collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("target").join("bench-meshes");
    std::fs::create_dir_all(&dir).expect("bench mesh folder");
    let cgal = root.join("bench/cgal/build/cgal_si");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let me = std::env::current_exe().expect("own path");
    println!(
        "verify benchmark: self-intersection on clean meshes; {cores} cores; CGAL harness {}",
        if cgal.exists() {
            "found"
        } else {
            "not built (bench/cgal/build.sh)"
        }
    );
    println!(
        "{:<12} {:>9} {:>3} {:>8} {:>8} {:>9} {:>8} {:>9} {:>6} | {:>8} {:>8} {:>8} {:>5} | {:>6} {:>6}",
        "mesh",
        "tris",
        "thr",
        "si_s",
        "si_cpu",
        "verify_s",
        "si_MB",
        "verify_MB",
        "pairs",
        "cgal_s",
        "cgal_cpu",
        "cgal_MB",
        "cgal",
        "r_wall",
        "r_cpu"
    );
    for case in CASES.iter() {
        if !filter.is_empty() && !filter.iter().any(|f| case.name.contains(f.as_str())) {
            continue;
        }
        let path = dir.join(format!("{}.stl", case.name));
        if !path.exists() {
            let m = (case.build)();
            let mut bytes = Vec::new();
            write_mesh(&m, MeshFormat::Stl, &mut bytes).expect("stl");
            std::fs::write(&path, bytes).expect("write bench mesh");
        }
        for threads in [1, cores] {
            let out = Command::new(&me)
                .args(["--child", path.to_str().unwrap(), &threads.to_string()])
                .output()
                .expect("child runs");
            let text = String::from_utf8_lossy(&out.stdout);
            let f: Vec<&str> = text.split_whitespace().collect();
            if f.len() < 9 {
                println!(
                    "{}: child failed: {}",
                    case.name,
                    String::from_utf8_lossy(&out.stderr)
                );
                continue;
            }
            let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
            let mut cg = [
                "-".to_string(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
            ];
            if cgal.exists() {
                let mut cmd = Command::new(&cgal);
                cmd.arg(&path);
                if threads > 1 {
                    cmd.arg("--parallel");
                }
                if let Ok(o) = cmd.output() {
                    let j = String::from_utf8_lossy(&o.stdout).into_owned();
                    let get = |k: &str| {
                        j.split(&format!("\"{k}\": "))
                            .nth(1)
                            .and_then(|r| r.split([',', '}']).next())
                            .map(|s| s.trim().to_string())
                    };
                    if let (Some(s), Some(c), Some(si), Some(mem)) = (
                        get("si_s"),
                        get("si_cpu_s"),
                        get("does_self_intersect"),
                        get("vmhwm_kb"),
                    ) {
                        cg = [
                            s.clone(),
                            c.clone(),
                            (num(&mem) / 1024.0).round().to_string(),
                            if si == "true" {
                                "SI".into()
                            } else {
                                "clean".into()
                            },
                            format!("{:.2}", num(&s) / num(f[3])),
                            format!("{:.2}", num(&c) / num(f[8])),
                        ];
                    }
                }
            }
            println!(
                "{:<12} {:>9} {:>3} {:>8} {:>8} {:>9} {:>8} {:>9} {:>6} | {:>8} {:>8} {:>8} {:>5} | {:>6} {:>6}",
                case.name,
                f[0],
                threads,
                f[3],
                f[8],
                f[4],
                (num(f[5]) / 1024.0).round(),
                (num(f[6]) / 1024.0).round(),
                f[1],
                cg[0], cg[1], cg[2], cg[3], cg[4], cg[5]
            );
        }
    }
    println!(
        "si_s/si_cpu: fglc self-intersection (BVH build + exact tests), wall / CPU seconds; si_MB / verify_MB: peak memory (VmHWM) after it and after the whole verify \
         (both include reading the file); cgal_*: PMP::does_self_intersect on the same file (Parallel_tag with >1 thread); \
         r_wall, r_cpu = CGAL time / fglc time (> 1: fglc faster)"
    );
}
