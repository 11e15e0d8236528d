//! Front-end timings: parse + lower of the shipped specs, `fglc fmt`'s formatter, and the
//! largest domain the front end accepts (just under 50 million voxels, with a polygon
//! region). Run with `cargo bench --bench frontend`; prints a table.

use fglc::diag::SourceFile;
use std::time::Instant;

fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    // One warm-up run, then the median of `reps`.
    std::hint::black_box(f());
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            std::hint::black_box(f());
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    println!("{:<40} {:>14}", "case", "median");
    for name in ["cantilever.fgl", "cantilever_hole.fgl", "uniform_block.fgl"] {
        let text = std::fs::read_to_string(root.join("specs").join(name)).expect("spec");
        let src = SourceFile::new(name, text.as_str());
        let t = time(200, || fglc::lower::compile(&src).expect("lowers"));
        println!("{:<40} {:>11.1} µs", format!("compile {name}"), t * 1e6);
        let ast = fglc::syntax::parse(&text).expect("parses");
        let t = time(200, || fglc::syntax::format::format(&ast, &text));
        println!("{:<40} {:>11.1} µs", format!("format {name}"), t * 1e6);
    }
    let text = std::fs::read_to_string(root.join("specs/cantilever.fgl"))
        .expect("spec")
        .replace("[20 mm, 10 mm, 1 mm]", "[368 mm, 368 mm, 368 mm]")
        .replace(
            "    voxel = 1 mm\n",
            "    voxel = 1 mm\n    void hole {\n      polygon = [[5 mm, 2 mm], [300 mm, 2 mm], [7 mm, 300 mm]]\n    }\n",
        );
    let src = SourceFile::new("big.fgl", text.as_str());
    let t = time(3, || fglc::lower::compile(&src).expect("lowers"));
    println!(
        "{:<40} {:>11.1} ms",
        "compile 368³ = 49.8 M voxels + polygon",
        t * 1e3
    );
}
