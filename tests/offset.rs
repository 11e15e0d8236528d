//! Offsets of mesh bodies (`body::offset`): every output verified, its sampled points
//! measured against the input surface (distance by `verify::distance`, side by the exact
//! winding test), and compared with the analytic offsets where there are any.

use crate::bodies::{distance_to, samples};
use fglc::body::boolean::{boolean, Op};
use fglc::body::offset::{offset_with_stats, OffsetError};
use fglc::body::shapes::{Fit, Shape};
use fglc::body::winding::{InsideTest, Side};
use fglc::mesh::Mesh;

/// The band of distances an offset by `d` within `tol` on the `fit` side may take.
fn allowed(d: f64, tol: f64, fit: Fit) -> (f64, f64) {
    let a = d.abs();
    match (d < 0.0, fit) {
        (true, Fit::Inner) | (false, Fit::Outer) => (a, a + tol),
        _ => ((a - tol).max(0.0), a),
    }
}

/// Offset `m`, verify it, and measure up to `n` sampled points of it against `m`.
fn check(what: &str, m: &Mesh, d: f64, tol: f64, fit: Fit, n: usize) -> Mesh {
    let t = std::time::Instant::now();
    let (out, stats) = offset_with_stats(m, d, tol, fit).unwrap_or_else(|e| panic!("{what}: {e}"));
    let secs = t.elapsed().as_secs_f64();
    let r = fglc::verify::verify(&out, None);
    eprintln!(
        "{what}: d {d} tol {tol} {fit:?}: {} triangles (input {}), h {:.4}, attempts {}, band blocks {}, proven [{:.4}, {:.4}], {secs:.2}s; verify passed {} components {} euler {}",
        out.triangles.len(),
        m.triangles.len(),
        stats.spacing,
        stats.attempts,
        stats.band_blocks,
        stats.proven[0],
        stats.proven[1],
        r.verify.passed,
        r.verify.components,
        r.details.euler_characteristic,
    );
    assert!(r.verify.passed, "{what}: {:?}", r.verify);
    let (lo, hi) = allowed(d, tol, fit);
    let inside = InsideTest::new(m);
    let want = if d < 0.0 { Side::Inside } else { Side::Outside };
    let (mut umin, mut umax) = (f64::INFINITY, 0.0f64);
    for p in samples(&out, n) {
        assert_eq!(inside.side(p), want, "{what}: {p:?} on the wrong side");
        let u = distance_to(m, p);
        umin = umin.min(u);
        umax = umax.max(u);
    }
    eprintln!("{what}: sampled distances [{umin:.5}, {umax:.5}] in [{lo}, {hi}]");
    assert!(umin >= lo - 1e-9 && umax <= hi + 1e-9, "{what}: [{umin}, {umax}] not in [{lo}, {hi}]");
    out
}

fn cube(s: f64) -> Mesh {
    Mesh::cuboid([0.0; 3], [s; 3])
}

#[test]
fn offset_cube_matches_the_analytic_box() {
    let (s, d, tol) = (2.0, 0.3, 0.05);
    // Inward: the box shrunk by d (sharp edges moved in).
    let inner = check("cube in", &cube(s), -d, tol, Fit::Inner, 3000);
    let v = inner.signed_volume();
    let (vmin, vmax) = ((s - 2.0 * (d + tol)).powi(3), (s - 2.0 * d).powi(3));
    eprintln!("cube in: volume {v:.4} in [{vmin:.4}, {vmax:.4}]");
    assert!((vmin..=vmax).contains(&v));
    let exact = Shape::Box { lo: [0.0; 3], hi: [s; 3] }.offset(-d).unwrap();
    let bb = inner.bbox().unwrap();
    let Shape::Box { lo, hi } = exact else { unreachable!() };
    for k in 0..3 {
        assert!(bb[0][k] >= lo[k] - 1e-9 && bb[0][k] <= lo[k] + tol, "{bb:?}");
        assert!(bb[1][k] <= hi[k] + 1e-9 && bb[1][k] >= hi[k] - tol, "{bb:?}");
    }
    // Outward: the box with rounded edges and corners (volume of the Minkowski sum).
    let outer = check("cube out", &cube(s), d, tol, Fit::Outer, 3000);
    let mink = |r: f64| s.powi(3) + 6.0 * s * s * r + 3.0 * std::f64::consts::PI * r * r * s
        + 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let v = outer.signed_volume();
    eprintln!("cube out: volume {v:.4} in [{:.4}, {:.4}]", mink(d), mink(d + tol));
    assert!(v >= mink(d) && v <= mink(d + tol));
}
