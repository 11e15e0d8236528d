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
        "{what}: d {d} tol {tol} {fit:?}: {} triangles (contour {}, input {}), h {:.4}, attempts {}, band blocks {}, proven [{:.4}, {:.4}], {secs:.2}s; verify passed {} components {} euler {}",
        out.triangles.len(),
        stats.contour_triangles,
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
    assert!(
        umin >= lo - 1e-9 && umax <= hi + 1e-9,
        "{what}: [{umin}, {umax}] not in [{lo}, {hi}]"
    );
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
    let exact = Shape::Box {
        lo: [0.0; 3],
        hi: [s; 3],
    }
    .offset(-d)
    .unwrap();
    let bb = inner.bbox().unwrap();
    let Shape::Box { lo, hi } = exact else {
        unreachable!()
    };
    for k in 0..3 {
        assert!(
            bb[0][k] >= lo[k] - 1e-9 && bb[0][k] <= lo[k] + tol,
            "{bb:?}"
        );
        assert!(
            bb[1][k] <= hi[k] + 1e-9 && bb[1][k] >= hi[k] - tol,
            "{bb:?}"
        );
    }
    // Outward: the box with rounded edges and corners (volume of the Minkowski sum).
    let outer = check("cube out", &cube(s), d, tol, Fit::Outer, 3000);
    let mink = |r: f64| {
        s.powi(3)
            + 6.0 * s * s * r
            + 3.0 * std::f64::consts::PI * r * r * s
            + 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
    };
    let v = outer.signed_volume();
    eprintln!(
        "cube out: volume {v:.4} in [{:.4}, {:.4}]",
        mink(d),
        mink(d + tol)
    );
    assert!(v >= mink(d) && v <= mink(d + tol));
}

#[test]
fn offset_of_the_shipped_parts_in_and_out() {
    use fglc::body::parts;
    let tol = 0.25;
    let block = parts::body_mesh(&parts::skinned_block(), 0.05);
    check("rounded block in", &block, -1.0, tol, Fit::Inner, 1500);
    let pad = parts::body_mesh(&parts::pad(), 0.05);
    check("puck in", &pad, -1.0, tol, Fit::Inner, 1500);
    let bracket = parts::bracket().unwrap();
    let bore = bracket.voids[0].mesh(0.05, Fit::Outer);
    let body = boolean(&parts::body_mesh(&bracket, 0.05), &bore, Op::Difference).unwrap();
    check("bracket in", &body, -1.0, tol, Fit::Inner, 1500);
    check("bracket out", &body, 1.0, tol, Fit::Outer, 1500);
}

/// An L-shaped block: base 4 × 2 × 1, upright 1 × 2 × 3 (one concave edge).
fn l_block() -> Mesh {
    let base = Mesh::cuboid([0.0; 3], [4.0, 2.0, 1.0]);
    let upright = Mesh::cuboid([0.0; 3], [1.0, 2.0, 3.0]);
    boolean(&base, &upright, Op::Union).unwrap()
}

#[test]
fn offset_of_a_concave_l_block_in_and_out() {
    let m = l_block();
    let inner = check("L in", &m, -0.3, 0.05, Fit::Inner, 3000);
    let outer = check("L out", &m, 0.3, 0.05, Fit::Outer, 3000);
    // Inward the concave edge (x = 1, z = 1) is rounded: a point at (0.72, 0.72) is 0.40
    // from the edge, in the offset although 0.28 from both faces' planes; one at
    // (0.8, 0.8) is 0.28 from the edge, not in it.
    let t_in = InsideTest::new(&inner);
    assert_eq!(t_in.side([0.72, 1.0, 0.72]), Side::Inside);
    assert_eq!(t_in.side([0.8, 1.0, 0.8]), Side::Outside);
    // Outward it stays sharp: (1.28, 1.28) is 0.28 from both faces, in the offset; a
    // fillet of the crease would cut it off. (1.36, 1.36) is past the band.
    let t_out = InsideTest::new(&outer);
    assert_eq!(t_out.side([1.28, 1.0, 1.28]), Side::Inside);
    assert_eq!(t_out.side([1.36, 1.0, 1.36]), Side::Outside);
    // And the convex edges the other way round: inward the corner of the base (x = 4,
    // z = 1) moves in sharp, outward it is rounded.
    assert_eq!(t_in.side([3.7 - 0.06, 1.0, 0.7 - 0.06]), Side::Inside);
    assert_eq!(t_out.side([4.0 + 0.25, 1.0, 1.0 + 0.25]), Side::Outside);
}

/// The block of `tests/bodies.rs`' skin case, as a mesh, shrunk by its skin.
#[test]
fn offset_of_the_skin_block_mesh() {
    let m = Shape::RoundedBox {
        lo: [0.0; 3],
        hi: [6.0, 5.0, 3.0],
        r: 1.5,
    }
    .mesh(0.03, Fit::Inner);
    check("skin block in", &m, -0.3, 0.03, Fit::Inner, 2000);
}

#[test]
fn inward_offset_of_a_plate_grows_its_bore() {
    let plate = Mesh::cuboid([0.0; 3], [6.0, 6.0, 2.0]);
    let bore = Shape::Cylinder {
        a: [3.0, 3.0, -1.0],
        b: [3.0, 3.0, 3.0],
        r: 1.2,
    }
    .mesh(0.03, Fit::Outer);
    let m = boolean(&plate, &bore, Op::Difference).unwrap();
    let (d, tol) = (-0.3, 0.05);
    let out = check("plate with bore in", &m, d, tol, Fit::Inner, 3000);
    let r = fglc::verify::verify(&out, None);
    assert_eq!(r.details.euler_characteristic, 0, "a ring (genus 1)");
    let t = InsideTest::new(&out);
    for k in 0..24 {
        let a = k as f64 * std::f64::consts::TAU / 24.0;
        let at = |rho: f64| [3.0 + rho * a.cos(), 3.0 + rho * a.sin(), 1.0];
        // The bore's mesh lies outside the exact circle by at most 0.03.
        assert_eq!(t.side(at(1.2 + 0.3 - 0.01)), Side::Outside);
        assert_eq!(t.side(at(1.2 + 0.03 + 0.3 + tol + 0.01)), Side::Inside);
    }
}

#[test]
fn inward_offset_past_half_a_thin_plate_is_empty() {
    let plate = Mesh::cuboid([0.0; 3], [4.0, 4.0, 0.4]);
    let e = offset_with_stats(&plate, -0.25, 0.05, Fit::Inner).unwrap_err();
    assert_eq!(e, OffsetError::Empty);
    check("thin plate in", &plate, -0.15, 0.04, Fit::Inner, 2000);
}

#[test]
fn offset_refuses_absurd_tolerances_and_bad_numbers() {
    let e = offset_with_stats(&cube(2.0), -0.3, 1e-5, Fit::Inner).unwrap_err();
    assert!(matches!(e, OffsetError::TooFine { .. }), "{e:?}");
    eprintln!("{e}");
    let e = offset_with_stats(&cube(2.0), 1e12, 0.05, Fit::Outer).unwrap_err();
    assert!(matches!(e, OffsetError::TooFine { .. }), "{e:?}");
    for (d, tol) in [(f64::NAN, 0.05), (0.3, 0.0), (0.3, f64::INFINITY)] {
        let e = offset_with_stats(&cube(2.0), d, tol, Fit::Inner).unwrap_err();
        assert!(matches!(e, OffsetError::Input(_)), "{e:?}");
    }
    let e = offset_with_stats(&Mesh::new(), -0.3, 0.05, Fit::Inner).unwrap_err();
    assert!(matches!(e, OffsetError::Input(_)), "{e:?}");
}

#[test]
fn offset_is_the_same_at_any_thread_count() {
    let m = l_block();
    let run = || offset_with_stats(&m, -0.3, 0.05, Fit::Inner).unwrap().0;
    let first = run();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(run);
    let again = run();
    for other in [&one, &again] {
        assert!(other.positions == first.positions && other.triangles == first.triangles);
    }
}

/// An inward offset of a box is contoured on the grid its flat faces allow and refined at
/// its creases only (the uniform grid the creases would need is 4× finer here): the
/// spacing taken is the coarse one, and `check` verifies it and samples it in the band.
#[test]
fn creases_are_refined_locally_not_by_a_finer_grid() {
    let (d, tol) = (-0.5, 0.05);
    check(
        "plate in, local",
        &Mesh::cuboid([0.0; 3], [8.0, 5.0, 3.0]),
        d,
        tol,
        Fit::Inner,
        3000,
    );
    let (_, stats) =
        offset_with_stats(&Mesh::cuboid([0.0; 3], [8.0, 5.0, 3.0]), d, tol, Fit::Inner)
            .expect("offset");
    let (lo, hi) = (0.5f64, 0.55f64);
    let smooth = (0.5 * lo).min(0.6 * (hi * hi - lo * lo).sqrt());
    assert_eq!(stats.spacing, smooth, "{stats:?}");
    assert!(stats.spacing > 3.0 * tol / 1.5, "{stats:?}");
}

/// The cut surface inside a skin wall, moved up from the skin's inner surface
/// (`offset::shallower`): proven in its band, verified, and on the inside of the body.
#[test]
fn a_shallower_offset_is_moved_up_from_a_deeper_one() {
    use fglc::body::offset::shallower;
    let m = l_block();
    let deep = check("L in, deep", &m, -0.4, 0.04, Fit::Inner, 500);
    let (d, tol) = (-0.2, 0.16);
    let up = shallower(&m, &deep, d, tol, Fit::Inner).expect("moved up");
    assert!(fglc::verify::verify(&up, None).verify.passed);
    let (lo, hi) = allowed(d, tol, Fit::Inner);
    let inside = InsideTest::new(&m);
    for p in samples(&up, 3000) {
        assert_eq!(inside.side(p), Side::Inside, "{p:?}");
        let u = distance_to(&m, p);
        assert!(
            u >= lo - 1e-9 && u <= hi + 1e-9,
            "{p:?} at {u} not in [{lo}, {hi}]"
        );
    }
    // Moving the wrong way (the "deeper" mesh shallower than asked) is refused.
    assert!(shallower(&m, &deep, -0.6, 0.04, Fit::Inner).is_none());
}
