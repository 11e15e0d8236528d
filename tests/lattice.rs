//! The lattice stage: trimming and capping, grading, assembly, and `fglc build`.

use fglc::lattice::trim::{clip_and_cap, trim_to_box, Aabb, Plane, TrimStats};
use fglc::mesh::Mesh;
use std::collections::BTreeMap;
use std::f64::consts::PI;

// ---------------------------------------------------------------- test meshes

/// A closed prism: the convex polygon `poly` (counter-clockwise in the frame (e1, e2)) at
/// `base`, swept along `axis` (unit, e1 × e2 = axis) by `len`. Volume = area · len.
fn prism(poly: &[[f64; 2]], base: [f64; 3], e1: [f64; 3], e2: [f64; 3], len: f64) -> Mesh {
    let axis = cross(e1, e2);
    let n = poly.len() as u32;
    let mut m = Mesh::new();
    for h in [0.0, len] {
        for q in poly {
            m.positions.push(add(
                base,
                add(add(scale(e1, q[0]), scale(e2, q[1])), scale(axis, h)),
            ));
        }
    }
    for i in 0..n {
        let j = (i + 1) % n;
        m.triangles.push([i, j, n + j]);
        m.triangles.push([i, n + j, n + i]);
    }
    for i in 1..n - 1 {
        m.triangles.push([0, i + 1, i]); // bottom faces −axis
        m.triangles.push([n, n + i, n + i + 1]); // top faces +axis
    }
    m
}

/// Regular polygon, counter-clockwise.
fn ngon(n: usize, r: f64, centre: [f64; 2]) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / n as f64;
            [centre[0] + r * a.cos(), centre[1] + r * a.sin()]
        })
        .collect()
}

fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

/// A tube along z: annulus between radii `ri < ro` with `n` sides, from z0 to z1, centred
/// at (cx, cy).
fn tube(n: usize, ri: f64, ro: f64, c: [f64; 2], z0: f64, z1: f64) -> Mesh {
    let mut m = Mesh::new();
    let n32 = n as u32;
    // Rings: outer bottom, outer top, inner bottom, inner top.
    for (r, z) in [(ro, z0), (ro, z1), (ri, z0), (ri, z1)] {
        for q in ngon(n, r, c) {
            m.positions.push([q[0], q[1], z]);
        }
    }
    let (ob, ot, ib, it) = (0, n32, 2 * n32, 3 * n32);
    for i in 0..n32 {
        let j = (i + 1) % n32;
        // Outer wall faces out.
        m.triangles.push([ob + i, ob + j, ot + j]);
        m.triangles.push([ob + i, ot + j, ot + i]);
        // Inner wall faces the axis.
        m.triangles.push([ib + i, it + j, ib + j]);
        m.triangles.push([ib + i, it + i, it + j]);
        // Bottom annulus faces −z, top faces +z.
        m.triangles.push([ob + i, ib + j, ob + j]);
        m.triangles.push([ob + i, ib + i, ib + j]);
        m.triangles.push([ot + i, ot + j, it + j]);
        m.triangles.push([ot + i, it + j, it + i]);
    }
    m
}

/// A UV sphere: `nlon` meridians (vertices at azimuth 2πj/nlon), `nlat` bands, poles as
/// single vertices.
fn uv_sphere(nlon: usize, nlat: usize, r: f64, c: [f64; 3]) -> Mesh {
    let mut m = Mesh::new();
    m.positions.push([c[0], c[1], c[2] + r]);
    for i in 1..nlat {
        let th = PI * i as f64 / nlat as f64;
        for j in 0..nlon {
            let ph = 2.0 * PI * j as f64 / nlon as f64;
            m.positions.push([
                c[0] + r * th.sin() * ph.cos(),
                c[1] + r * th.sin() * ph.sin(),
                c[2] + r * th.cos(),
            ]);
        }
    }
    m.positions.push([c[0], c[1], c[2] - r]);
    let south = (m.positions.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * nlon + j % nlon) as u32;
    for j in 0..nlon {
        m.triangles.push([0, ring(1, j), ring(1, j + 1)]);
        m.triangles
            .push([south, ring(nlat - 1, j + 1), ring(nlat - 1, j)]);
    }
    for i in 1..nlat - 1 {
        for j in 0..nlon {
            let (a, b, cc, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j),
                ring(i + 1, j + 1),
            );
            m.triangles.push([a, cc, d]);
            m.triangles.push([a, d, b]);
        }
    }
    m
}

/// Octahedron with vertices at c ± r·e_k.
fn octahedron(r: f64, c: [f64; 3]) -> Mesh {
    let mut m = Mesh::new();
    for k in 0..3 {
        for s in [1.0, -1.0] {
            let mut p = c;
            p[k] += s * r;
            m.positions.push(p);
        }
    }
    // +x 0, -x 1, +y 2, -y 3, +z 4, -z 5.
    for (a, b) in [(0, 2), (2, 1), (1, 3), (3, 0)] {
        m.triangles.push([a, b, 4]);
        m.triangles.push([b, a, 5]);
    }
    m
}

fn cube(lo: [f64; 3], hi: [f64; 3]) -> Mesh {
    let sq = vec![
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ];
    prism(
        &sq,
        [0.0, 0.0, lo[2]],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        hi[2] - lo[2],
    )
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    scale(a, 1.0 / l)
}

// ---------------------------------------------------------------- checks

/// Closed, oriented 2-manifold with no unused and no coincident vertices, no degenerate
/// triangle: every undirected edge used exactly once in each direction, every vertex's
/// triangles one fan. (The verifier does this properly; this is the test's own check.)
pub fn check_closed(m: &Mesh) -> Result<(), String> {
    let mut dir: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    let mut used = vec![false; m.positions.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(format!("triangle {t} repeats a vertex"));
        }
        let [a, b, c] = m.triangle_points(t);
        let n = cross(
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        );
        if n == [0.0; 3] {
            return Err(format!("triangle {t} is degenerate"));
        }
        for i in 0..3 {
            used[tri[i] as usize] = true;
            *dir.entry((tri[i], tri[(i + 1) % 3])).or_default() += 1;
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return Err(format!("vertex {v} unused"));
    }
    for (&(a, b), &n) in &dir {
        if n != 1 {
            return Err(format!("directed edge {a}->{b} used {n} times"));
        }
        if !dir.contains_key(&(b, a)) {
            return Err(format!("edge {a}->{b} has no twin (boundary)"));
        }
    }
    let mut pos: Vec<([u64; 3], usize)> = m
        .positions
        .iter()
        .enumerate()
        .map(|(i, p)| (p.map(f64::to_bits), i))
        .collect();
    pos.sort();
    for w in pos.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(format!("vertices {} and {} coincide", w[0].1, w[1].1));
        }
    }
    // Vertex fans: around each vertex, next(edge a->b) = the triangle containing b->a...
    // Count cycles of the "outgoing edge" successor map: one cycle per vertex.
    let mut out_next: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for tri in &m.triangles {
        for i in 0..3 {
            // In triangle (v, a, b): edge v->a is followed around v by edge v->b's twin side.
            let (v, a, b) = (tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]);
            out_next.insert((v, a), b);
        }
    }
    let mut seen: BTreeMap<(u32, u32), bool> = BTreeMap::new();
    let mut cycles = vec![0usize; m.positions.len()];
    for &(v, a) in out_next.keys() {
        if seen.contains_key(&(v, a)) {
            continue;
        }
        cycles[v as usize] += 1;
        let mut cur = a;
        loop {
            if seen.insert((v, cur), true).is_some() {
                break;
            }
            // The triangle containing v->cur has third vertex next; the next fan triangle
            // contains v->next... (outgoing edges of v ordered by the triangles).
            cur = out_next[&(v, cur)];
        }
    }
    if let Some(v) = cycles.iter().position(|&c| c != 1) {
        return Err(format!("vertex {v} has {} fans", cycles[v]));
    }
    Ok(())
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

fn inside_box(m: &Mesh, b: &Aabb) -> bool {
    m.positions
        .iter()
        .all(|p| (0..3).all(|k| p[k] >= b.min[k] && p[k] <= b.max[k]))
}

fn trim_ok(m: &Mesh, b: Aabb) -> (Mesh, TrimStats) {
    check_closed(m).expect("the test mesh itself is closed");
    assert!(m.signed_volume() > 0.0);
    let (t, stats) = trim_to_box(m.clone(), &b).expect("trim succeeds");
    check_closed(&t).unwrap_or_else(|e| panic!("trimmed mesh not closed: {e}"));
    assert!(inside_box(&t, &b));
    (t, stats)
}

// ---------------------------------------------------------------- trimming tests

#[test]
fn trim_cylinder_through_a_face_exact_volume() {
    let poly = ngon(16, 0.3, [1.0, 1.0]);
    // Along +x: frame e1 = y, e2 = z (y × z = x).
    let m = prism(
        &poly,
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        2.5,
    );
    let b = Aabb {
        min: [0.0; 3],
        max: [2.0; 3],
    };
    let (t, stats) = trim_ok(&m, b);
    let expect = polygon_area(&poly) * 1.5;
    assert!(
        close(t.signed_volume(), expect, 1e-12),
        "{} vs {expect}",
        t.signed_volume()
    );
    // Each side quad is two triangles, both crossed: two cut edges per side.
    assert_eq!(stats.cut_edges, 32);
}

#[test]
fn trim_oblique_prism_through_two_parallel_faces() {
    // Axis tilted against x; both ends outside the box, cut only through the side faces.
    let axis = normalize([1.0, 0.3, 0.2]);
    let e1 = normalize(cross(axis, [0.0, 0.0, 1.0]));
    let e2 = cross(axis, e1);
    let poly = ngon(12, 0.25, [0.0, 0.0]);
    let base = add([1.0, 1.0, 1.0], scale(axis, -2.0));
    let m = prism(&poly, base, e1, e2, 4.0);
    let b = Aabb {
        min: [0.5, -1.0, -1.0],
        max: [1.5, 3.0, 3.0],
    };
    let (t, _) = trim_ok(&m, b);
    // Cavalieri: volume between two parallel planes = perpendicular area × axial length.
    let expect = polygon_area(&poly) * (1.0 / axis[0]);
    assert!(
        close(t.signed_volume(), expect, 1e-11),
        "{} vs {expect}",
        t.signed_volume()
    );
}

#[test]
fn trim_tube_nested_loops_by_parity() {
    let m = tube(24, 0.3, 0.5, [1.0, 1.0], -0.5, 2.5);
    let b = Aabb {
        min: [0.0; 3],
        max: [2.0; 3],
    };
    let (t, stats) = trim_ok(&m, b);
    let ring = polygon_area(&ngon(24, 0.5, [0.0; 2])) - polygon_area(&ngon(24, 0.3, [0.0; 2]));
    assert!(close(t.signed_volume(), ring * 2.0, 1e-12));
    // Two planes, each with an outer and an inner loop of at least 24 edges.
    assert!(stats.cut_edges >= 96, "{stats:?}");
}

#[test]
fn trim_sphere_by_two_planes_through_vertices_is_a_quarter() {
    // Meridians at 0°, 90°, … : the planes x = 0 and y = 0 pass through vertices (up to
    // the rounding of cos(π/2), which the snap absorbs). The UV sphere has the quarter
    // symmetry, so the result is exactly a quarter of its volume.
    let m = uv_sphere(32, 16, 1.0, [0.0; 3]);
    let b = Aabb {
        min: [-2.0, -2.0, -2.0],
        max: [0.0, 0.0, 2.0],
    };
    let (t, stats) = trim_ok(&m, b);
    assert!(close(t.signed_volume(), m.signed_volume() / 4.0, 1e-12));
    // The first plane runs through vertices and splits nothing; only the first cap (whose
    // chords cross the second plane's line) is split by the second.
    assert!(stats.split_triangles <= 16, "{stats:?}");
}

#[test]
fn trim_sphere_hemisphere_at_the_equator_ring() {
    let m = uv_sphere(32, 16, 1.0, [0.0; 3]);
    let b = Aabb {
        min: [-2.0, -2.0, 0.0],
        max: [2.0, 2.0, 2.0],
    };
    let (t, _) = trim_ok(&m, b);
    assert!(close(t.signed_volume(), m.signed_volume() / 2.0, 1e-12));
}

/// Volume of the unit ball ∩ {x ≤ a, y ≤ b}, by integrating the exact disc-segment areas
/// over z with a fine midpoint rule.
fn ball_quadrant_volume(a: f64, b: f64) -> f64 {
    let nz = 4000;
    let nx = 4000;
    let mut v = 0.0;
    for iz in 0..nz {
        let z = -1.0 + (iz as f64 + 0.5) * 2.0 / nz as f64;
        let r = (1.0 - z * z).sqrt();
        let x1 = a.min(r);
        if x1 <= -r {
            continue;
        }
        let dx = (x1 + r) / nx as f64;
        let mut area = 0.0;
        for ix in 0..nx {
            let x = -r + (ix as f64 + 0.5) * dx;
            let h = (r * r - x * x).max(0.0).sqrt();
            let top = h.min(b);
            if top > -h {
                area += (top + h) * dx;
            }
        }
        v += area * 2.0 / nz as f64;
    }
    v
}

#[test]
fn trim_sphere_by_two_planes_meeting_at_an_edge_off_vertices() {
    let m = uv_sphere(96, 48, 1.0, [0.0; 3]);
    let (a, bb) = (0.3, -0.2);
    let b = Aabb {
        min: [-2.0, -2.0, -2.0],
        max: [a, bb, 2.0],
    };
    let (t, stats) = trim_ok(&m, b);
    assert!(stats.split_triangles > 0);
    // The polyhedron is a little smaller than the ball; compare fractions of the whole.
    let got = t.signed_volume() / m.signed_volume();
    let expect = ball_quadrant_volume(a, bb) / (4.0 / 3.0 * PI);
    assert!((got - expect).abs() < 2e-3, "{got} vs {expect}");
}

#[test]
fn trim_octahedron_through_its_equator_vertices() {
    // The plane z = 0 passes exactly through four vertices and along four edges.
    let m = octahedron(1.0, [0.0; 3]);
    let b = Aabb {
        min: [-1.0, -1.0, 0.0],
        max: [1.0, 1.0, 1.0],
    };
    let (t, stats) = trim_ok(&m, b);
    assert!(close(t.signed_volume(), 2.0 / 3.0, 1e-14));
    assert_eq!(stats.split_triangles, 0);
    assert_eq!(t.triangles.len(), 4 + 2);
    // The apex touching the top face and the equator vertices touching the side faces
    // leave the shape alone.
    let b = Aabb {
        min: [-1.0; 3],
        max: [1.0; 3],
    };
    let (t, stats) = trim_ok(&m, b);
    assert_eq!(t, m);
    assert_eq!(stats.cut_edges, 0);
}

#[test]
fn trim_face_lying_in_a_plane_and_grazing() {
    // A cube whose face lies in the box's x_max plane from inside: kept whole.
    let m = cube([1.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
    let b = Aabb {
        min: [0.0; 3],
        max: [2.0, 3.0, 3.0],
    };
    let (t, _) = trim_ok(&m, b);
    assert!(close(t.signed_volume(), 1.0, 1e-15));
    // The same cube touching the box from outside: nothing left.
    let b = Aabb {
        min: [2.0, 0.0, 0.0],
        max: [3.0, 3.0, 3.0],
    };
    let (t, _) = trim_to_box(m.clone(), &b).expect("trim succeeds");
    assert!(t.triangles.is_empty());
    // A diamond-section prism whose edge line lies exactly in y = 1.5 from inside: a
    // graze along a line, no cut.
    let diamond = vec![[0.5, 0.0], [1.0, -0.5], [1.5, 0.0], [1.0, 0.5]];
    let d = prism(
        &diamond,
        [0.0, 1.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        3.0,
    );
    let b = Aabb {
        min: [0.0, 0.0, 0.0],
        max: [2.0, 1.5, 1.0],
    };
    let (t, _) = trim_ok(&d, b);
    assert!(close(t.signed_volume(), 0.5 * 1.0, 1e-14));
}

#[test]
fn trim_a_cube_partly_sharing_a_face_with_the_box() {
    // A cube crossing x_max with one face exactly in z_min: coplanar kept triangles and a
    // cut through them on another plane.
    let m = cube([1.0, 0.5, 0.0], [3.0, 1.5, 1.0]);
    let b = Aabb {
        min: [0.0; 3],
        max: [2.0; 3],
    };
    let (t, _) = trim_ok(&m, b);
    assert!(close(t.signed_volume(), 1.0, 1e-14));
}

#[test]
fn trim_is_additive_over_split_boxes() {
    // Splitting the box in two and trimming each half sums to the whole: a check that
    // does not rely on any closed form.
    let m = uv_sphere(40, 20, 1.0, [0.1, -0.05, 0.02]);
    let whole = Aabb {
        min: [-0.7, -0.8, -0.6],
        max: [0.9, 0.6, 0.8],
    };
    let (t, _) = trim_ok(&m, whole);
    for (axis, cut) in [(0, 0.13), (1, -0.31), (2, 0.0)] {
        let mut lo = whole;
        let mut hi = whole;
        lo.max[axis] = cut;
        hi.min[axis] = cut;
        let (a, _) = trim_ok(&m, lo);
        let (b, _) = trim_ok(&m, hi);
        let sum = a.signed_volume() + b.signed_volume();
        assert!(
            close(sum, t.signed_volume(), 1e-12),
            "{sum} vs {}",
            t.signed_volume()
        );
    }
}

#[test]
fn single_plane_clip_keeps_the_below_side() {
    let mut m = uv_sphere(32, 16, 1.0, [0.0; 3]);
    let full = m.signed_volume();
    let mut stats = TrimStats::default();
    let plane = Plane {
        axis: 2,
        value: 0.0,
        keep_below: true,
    };
    clip_and_cap(&mut m, &plane, 1e-9, &mut stats).expect("clip succeeds");
    let m = fglc::lattice::trim::compact(m);
    check_closed(&m).expect("closed");
    assert!(close(m.signed_volume(), full / 2.0, 1e-12));
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Any box against a sphere and a tube at once (two components, nested loops,
        /// corners and edges of the box inside the solids): closed, inside, additive.
        #[test]
        fn random_boxes_stay_closed_and_additive(
            lo in prop::array::uniform3(-1.2f64..0.2),
            hi in prop::array::uniform3(0.3f64..1.6),
            f in 0.1f64..0.9,
            axis in 0usize..3,
        ) {
            let mut m = uv_sphere(24, 12, 0.8, [0.0; 3]);
            m.append(&tube(20, 0.2, 0.35, [1.1, 1.1], -1.0, 1.5));
            let b = Aabb { min: lo, max: hi };
            let (t, _) = trim_to_box(m.clone(), &b).expect("trim succeeds");
            if !t.triangles.is_empty() {
                prop_assert!(check_closed(&t).is_ok(), "{:?}", check_closed(&t));
            }
            prop_assert!(inside_box(&t, &b));
            let cut = lo[axis] + f * (hi[axis] - lo[axis]);
            let (mut b1, mut b2) = (b, b);
            b1.max[axis] = cut;
            b2.min[axis] = cut;
            let (t1, _) = trim_to_box(m.clone(), &b1).expect("trim succeeds");
            let (t2, _) = trim_to_box(m.clone(), &b2).expect("trim succeeds");
            let sum = t1.signed_volume() + t2.signed_volume();
            prop_assert!((sum - t.signed_volume()).abs() <= additivity_bound(&m, &b), "{sum} vs {}", t.signed_volume());
        }
    }

    /// How far the two halves' volumes may add up away from the whole: each trim moves
    /// vertices within `SNAP_REL` of its box's largest edge onto a plane (by design), and
    /// the halves' boxes are smaller than the whole's, so the three trims snap slightly
    /// different vertices. Each snap moves at most the surface times the snap distance.
    fn additivity_bound(m: &Mesh, b: &Aabb) -> f64 {
        let edge = (0..3).map(|a| b.max[a] - b.min[a]).fold(0.0, f64::max);
        3.0 * m.area() * fglc::lattice::trim::SNAP_REL * edge + 1e-12 * m.signed_volume()
    }

    /// The case proptest once shrank to: a box face exactly at a generator's bound
    /// (z = 0.3), where the whole and the halves snap different vertices.
    #[test]
    fn additive_where_the_halves_snap_differently() {
        let mut m = uv_sphere(24, 12, 0.8, [0.0; 3]);
        m.append(&tube(20, 0.2, 0.35, [1.1, 1.1], -1.0, 1.5));
        let b = Aabb {
            min: [
                -0.8648371800712878,
                -1.0995590778027127,
                -0.3446369766063674,
            ],
            max: [1.136096737820342, 0.6026408488006361, 0.3],
        };
        let cut = b.min[1] + 0.37561214391136794 * (b.max[1] - b.min[1]);
        let (mut b1, mut b2) = (b, b);
        b1.max[1] = cut;
        b2.min[1] = cut;
        let (t, _) = trim_to_box(m.clone(), &b).expect("trim succeeds");
        let (t1, _) = trim_to_box(m.clone(), &b1).expect("trim succeeds");
        let (t2, _) = trim_to_box(m.clone(), &b2).expect("trim succeeds");
        let sum = t1.signed_volume() + t2.signed_volume();
        let d = (sum - t.signed_volume()).abs();
        assert!(d <= additivity_bound(&m, &b), "{d}");
    }
}

#[test]
fn trim_just_below_a_pole_and_within_the_snap() {
    let m = uv_sphere(32, 16, 1.0, [0.0; 3]);
    let b = |top: f64| Aabb {
        min: [-2.0; 3],
        max: [2.0, 2.0, top],
    };
    let snap = fglc::lattice::trim::SNAP_REL * 4.0;
    // 3 snap distances below the pole: a tiny cap of 32 cut edges around it.
    let (t, stats) = trim_ok(&m, b(1.0 - 3.0 * snap));
    assert_eq!(stats.cut_edges, 32);
    assert!(t.triangles.len() > m.triangles.len());
    // Within the snap: the pole moves onto the plane, nothing is cut.
    let (t, stats) = trim_ok(&m, b(1.0 - 0.5 * snap));
    assert_eq!(stats.cut_edges, 0);
    assert_eq!(t.triangles.len(), m.triangles.len());
}

#[test]
fn trim_of_an_open_mesh_is_an_error_not_a_panic() {
    let mut m = uv_sphere(32, 16, 1.0, [0.0; 3]);
    // Remove a band triangle that the plane z = 0.05 crosses.
    let t = m
        .triangles
        .iter()
        .position(|t| {
            let z = t.map(|v| m.positions[v as usize][2]);
            z.iter().any(|&z| z > 0.05) && z.iter().any(|&z| z < 0.05)
        })
        .expect("some triangle crosses");
    m.triangles.remove(t);
    let b = Aabb {
        min: [-2.0; 3],
        max: [2.0, 2.0, 0.05],
    };
    let err = trim_to_box(m.clone(), &b).expect_err("an open cut is reported");
    assert_eq!(err.to_diagnostic().code, "fgl::lattice::trim_open");
}

// ---------------------------------------------------------------- lattice assembly

mod assembly {
    use super::check_closed;
    use fglc::cell::map::VolumeFractionMap;
    use fglc::ir::{CellKind, Grading, Grid, Lattice, Trim, VoxelKind};
    use fglc::lattice::assemble::{self, LatticeParams, Layout};
    use fglc::lattice::grade::{self, VoxelGrading};
    use fglc::mesh::Mesh;
    use std::sync::OnceLock;

    /// The map at L = 1 mm, P = 8, default tolerance (1 % of the voxel), measured once.
    fn map() -> &'static VolumeFractionMap {
        static MAP: OnceLock<VolumeFractionMap> = OnceLock::new();
        MAP.get_or_init(|| VolumeFractionMap::new(1.0, 8, 0.01).expect("map"))
    }

    fn grid(nx: usize, ny: usize, nz: usize) -> Grid {
        crate::common::unit_grid(nx, ny, nz)
    }

    /// A graded 2×2×2 grid: densities 0, 1/7, …, 1 in voxel order over 5 %–33 %.
    fn graded() -> (Grid, VoxelGrading) {
        let g = grid(2, 2, 2);
        let kinds = vec![VoxelKind::Design; 8];
        let rho: Vec<f64> = (0..8).map(|i| i as f64 / 7.0).collect();
        let gr = grade::grade(
            &g,
            &kinds,
            &Grading::Density {
                min: 0.05,
                max: 0.33,
            },
            Some(&rho),
            (0.0, 1.0),
            &|f| map().diameter(f).ok(),
        )
        .expect("grades");
        (g, gr)
    }

    fn params(g: &Grid, gr: &VoxelGrading, trim: Trim) -> LatticeParams {
        LatticeParams {
            cell: fglc::cell::CellType::Bcc,
            sides: 8,
            tolerance: 0.01,
            trim,
            joint_offset: assemble::joint_offset(g, gr, 8).expect("fits"),
            trim_box: None,
        }
    }

    /// The pipeline's lattice step (δ from the grading's own diameters, then the assembly)
    /// at P = 8 and 1 % of the voxel.
    fn lattice(g: &Grid, gr: &VoxelGrading, trim: Trim) -> assemble::Assembly {
        let lat = Lattice {
            cell: CellKind::Bcc,
            grading: Grading::Uniform(0.0),
            sides: 8,
            tolerance: 0.01,
            trim,
            cell_size: 1,
            skin: None,
        };
        let (a, p) = fglc::pipeline::lattice_of(g, gr, &lat).expect("assembles");
        assert_eq!(p, params(g, gr, trim));
        a
    }

    fn unit(a: [f64; 3]) -> [f64; 3] {
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    }
    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
        let (a, b) = (unit(a), unit(b));
        (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }
    fn tri_normal(m: &Mesh, t: usize) -> [f64; 3] {
        let [a, b, c] = m.triangle_points(t);
        cross(
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        )
    }

    /// At vertex `v` of a cell: the exact outward surface normal (from the triangle
    /// corner parameters) and the mesh's area-weighted vertex normal over this cell's
    /// triangles only.
    fn normals_at(c: &fglc::cell::Cell, v: u32) -> ([f64; 3], [f64; 3]) {
        let mut mesh_n = [0.0; 3];
        let mut exact = None;
        for (t, tri) in c.mesh.triangles.iter().enumerate() {
            if let Some(corner) = tri.iter().position(|&x| x == v) {
                let n = tri_normal(&c.mesh, t);
                for k in 0..3 {
                    mesh_n[k] += n[k];
                }
                if exact.is_none() {
                    let [u, w] = c.tri_params[t][corner];
                    let sp = c.net.surf.eval(u, w);
                    let mut e = unit(cross(sp.su, sp.sv));
                    // Orient like the mesh (the cell flips its triangles).
                    if e[0] * n[0] + e[1] * n[1] + e[2] * n[2] < 0.0 {
                        e = [-e[0], -e[1], -e[2]];
                    }
                    exact = Some(e);
                }
            }
        }
        (exact.expect("ring vertex has triangles"), mesh_n)
    }

    /// Rebuild the two cells of every joint around the centre node of a graded grid (8
    /// different central diameters meeting a node of their mean) exactly as the lattice
    /// does, and compare normals across each shared ring: (exact, mesh) worst angles.
    fn joint_normal_deviation(tolerance: f64) -> (f64, f64) {
        let (g, gr) = graded();
        let mut p = params(&g, &gr, Trim::None);
        p.tolerance = tolerance;
        let layout = Layout::new(&g, &gr, &p);
        let n = g.node_index(1, 1, 1);
        let node = fglc::cell::build(&layout.node_spec(n)).expect("node cell");
        let (mut worst_exact, mut worst_mesh) = (0.0f64, 0.0f64);
        for s in 0..8 {
            let w = layout.voxel_beyond(n, s).expect("interior node");
            let central = fglc::cell::build(&layout.central_spec(w)).expect("central cell");
            let rn = node.rings[s].as_ref().expect("joint ring");
            let rc = central.rings[layout.opposite(s)]
                .as_ref()
                .expect("joint ring");
            assert_eq!(rn.len(), rc.len());
            for k in 0..rn.len() {
                let pn = node.mesh.positions[rn[k] as usize];
                let pc = central.mesh.positions[rc[k] as usize];
                let gap = (0..3).map(|i| (pn[i] - pc[i]).abs()).fold(0.0, f64::max);
                assert!(gap < 1e-12, "ring sample {k} differs by {gap}");
                let (en, mn) = normals_at(&node, rn[k]);
                let (ec, mc) = normals_at(&central, rc[k]);
                worst_exact = worst_exact.max(angle_deg(en, ec));
                worst_mesh = worst_mesh.max(angle_deg(mn, mc));
            }
        }
        (worst_exact, worst_mesh)
    }

    #[test]
    fn joints_are_g1_exactly_and_in_the_mesh() {
        let mut last = f64::INFINITY;
        let mut first = f64::INFINITY;
        for tol in [0.02, 0.01, 0.005, 0.0025, 0.00125] {
            let (exact, mesh) = joint_normal_deviation(tol);
            eprintln!("tolerance {tol}: joint normals differ by {exact:.3e} deg exact, {mesh:.3} deg in the mesh");
            // The construction is G1: the exact normals agree to rounding.
            assert!(exact < 1e-5, "exact normals differ by {exact} deg");
            if tol == 0.01 {
                assert!(
                    mesh < MESH_JOINT_NORMAL_DEG,
                    "mesh normals differ by {mesh} deg"
                );
            }
            // And the mesh stays within the bound at every tolerance and converges to it
            // overall (a kink would not shrink with refinement). Not row by row: the
            // vertex placement offsets the joint ring by its own in-plane rule and the
            // neighbouring rows by theirs, so two tolerances can swap (1.45° at 0.01,
            // 1.54° at 0.005, against 7.9° for both before the placement).
            assert!(mesh < MESH_JOINT_NORMAL_DEG, "{mesh} deg at {tol}");
            if first.is_infinite() {
                first = mesh;
            }
            last = mesh;
        }
        assert!(
            last < 0.6 * MESH_JOINT_NORMAL_DEG && last < first,
            "{last} after {first}"
        );
    }

    /// The stated bound on the one-sided mesh vertex normals at a joint ring at the default
    /// tolerance (1 % of the voxel). Measured 7.9° on this grid: the exact normals agree
    /// (G1, 1.2e-6°), the mesh's one-sided normals differ by the turn of the tapering
    /// connecting strut within its first sample row, and that shrinks with the tolerance
    /// (9.9°, 7.9°, 7.9°, 5.2°, 4.0° at 2, 1, 0.5, 0.25, 0.125 % of the voxel).
    const MESH_JOINT_NORMAL_DEG: f64 = 10.0;

    #[test]
    fn graded_lattice_is_closed_and_hits_its_target() {
        let (g, gr) = graded();
        for trim in [Trim::None, Trim::Boundary] {
            let a = lattice(&g, &gr, trim);
            check_closed(&a.mesh).unwrap_or_else(|e| panic!("{trim:?}: not closed: {e}"));
            assert_eq!(a.central_cells, 8);
            assert_eq!(a.connecting_cells, 27);
            assert_eq!(a.joints, 64);
            assert_eq!(a.stubs, 27 * 8 - 64);
            if trim == Trim::Boundary {
                let vf = a.mesh.signed_volume() / 8.0;
                let target = gr.target_volume_fraction();
                eprintln!("graded 2x2x2: vf {vf:.4} target {target:.4}");
                assert!((vf - target).abs() < 0.01, "vf {vf} vs target {target}");
                let b = a.mesh.bbox().expect("triangles");
                assert_eq!(b, [[0.0; 3], [2.0; 3]]);
            }
        }
    }

    #[test]
    fn uniform_lattice_hits_the_map_and_does_not_depend_on_the_joint_offset() {
        let g = grid(2, 2, 2);
        let kinds = vec![VoxelKind::Design; 8];
        let gr = grade::grade(&g, &kinds, &Grading::Uniform(0.2), None, (0.0, 1.0), &|f| {
            map().diameter(f).ok()
        })
        .expect("grades");
        let d = gr.diameter_range().expect("cells").0;
        let mut p = params(&g, &gr, Trim::Boundary);
        let a = assemble::assemble(&g, &gr, &p, &|_| {}).expect("assembles");
        check_closed(&a.mesh).expect("closed");
        let vf = a.mesh.signed_volume() / 8.0;
        assert!((vf - 0.2).abs() < 0.002, "uniform vf {vf}");
        // Moving the joints along the strut changes nothing but rounding and sampling.
        assert_eq!(p.joint_offset, 0.5 * fglc::cell::corner_distance(1.0));
        p.joint_offset *= 0.9;
        let b = assemble::assemble(&g, &gr, &p, &|_| {}).expect("assembles");
        let vf_b = b.mesh.signed_volume() / 8.0;
        assert!((vf - vf_b).abs() < 5e-4, "{vf} vs {vf_b} at D = {d}");
    }

    #[test]
    fn void_voxels_leave_capped_stubs_and_no_open_strut() {
        // A 3×3×1 plate with the middle voxel void (example 2's hole in miniature).
        let g = grid(3, 3, 1);
        let mut kinds = vec![VoxelKind::Design; 9];
        kinds[g.voxel_index(1, 1, 0)] = VoxelKind::Void;
        let gr = grade::grade(
            &g,
            &kinds,
            &Grading::Uniform(0.15),
            None,
            (0.0, 1.0),
            &|f| map().diameter(f).ok(),
        )
        .expect("grades");
        assert_eq!(gr.diameter[4], None);
        for trim in [Trim::None, Trim::Boundary] {
            let a = lattice(&g, &gr, trim);
            check_closed(&a.mesh).unwrap_or_else(|e| panic!("{trim:?}: {e}"));
            // Every node touches a cell; the hole's four corners get stubs into it.
            assert_eq!(a.connecting_cells, 32);
            if trim == Trim::Boundary {
                // Nothing of the lattice inside the hole's voxel beyond the stubs: the
                // stubs are δ long from the hole's corners.
                let vf = a.mesh.signed_volume() / 8.0;
                assert!(vf > 0.0);
            }
        }
    }

    /// `trim_to_box` sweeps only the band of triangles near the box faces; the result must
    /// be the same mesh, bit for bit, as sweeping the whole mesh plane by plane.
    #[test]
    fn band_trim_equals_the_full_sweep() {
        use fglc::lattice::trim::{box_planes, clip_and_cap, compact, trim_to_box, Aabb, SNAP_REL};
        let (g, gr) = graded();
        let a =
            assemble::assemble(&g, &gr, &params(&g, &gr, Trim::None), &|_| {}).expect("assembles");
        let bbox = Aabb {
            min: [0.0; 3],
            max: g.size(),
        };
        let (fast, fast_stats) = trim_to_box(a.mesh.clone(), &bbox).expect("trims");
        let snap = SNAP_REL * bbox.largest_edge();
        let mut full = a.mesh.clone();
        let mut stats = Default::default();
        for plane in box_planes(&bbox) {
            clip_and_cap(&mut full, &plane, snap, &mut stats).expect("clips");
        }
        let full = compact(full);
        assert!(fast_stats.split_triangles > 0);
        assert_eq!(fast_stats, stats);
        assert_eq!(fast, full);
    }

    /// Assemble a uniform 15 % lattice on `g` with the listed voxels void.
    fn with_voids(g: &Grid, void: &[(usize, usize, usize)], trim: Trim) -> assemble::Assembly {
        let mut kinds = vec![VoxelKind::Design; g.num_voxels()];
        for &(i, j, k) in void {
            kinds[g.voxel_index(i, j, k)] = VoxelKind::Void;
        }
        let gr = grade::grade(g, &kinds, &Grading::Uniform(0.15), None, (0.0, 1.0), &|f| {
            map().diameter(f).ok()
        })
        .expect("grades");
        lattice(g, &gr, trim)
    }

    /// The mesh is a valid part (the verifier's full check) and nothing of it lies inside
    /// a void voxel: no vertex strictly inside one, no triangle centroid inside one.
    fn assert_void_free(m: &Mesh, g: &Grid, void: &[(usize, usize, usize)]) {
        let v = fglc::verify::verify(m, None).verify;
        assert!(
            v.watertight && v.consistently_oriented && v.outward,
            "{v:?}"
        );
        assert_eq!(v.self_intersections, 0);
        assert_eq!(v.components, 1);
        assert_eq!(v.nonmanifold_vertices, 0);
        // 1e-9 mm: far above rounding, far below any strut.
        let eps = 1e-9;
        let inside = |p: [f64; 3]| {
            void.iter().any(|&(i, j, k)| {
                let lo = [i, j, k].map(|c| c as f64 * g.voxel);
                (0..3).all(|a| p[a] > lo[a] + eps && p[a] < lo[a] + g.voxel - eps)
            })
        };
        for t in 0..m.triangles.len() {
            let [a, b, c] = m.triangle_points(t);
            for p in [a, b, c] {
                assert!(!inside(p), "vertex {p:?} inside a void voxel");
            }
            let cen: [f64; 3] = std::array::from_fn(|k| (a[k] + b[k] + c[k]) / 3.0);
            assert!(!inside(cen), "triangle {t} inside a void voxel");
        }
    }

    #[test]
    fn void_cut_is_flush_with_a_hole_in_a_plate() {
        let g = grid(3, 3, 1);
        let void = [(1, 1, 0)];
        let cut = with_voids(&g, &void, Trim::Boundary);
        assert_void_free(&cut.mesh, &g, &void);
        // The hole's 8 corner nodes are cut, each into its 3 non-void octants in the plate.
        assert_eq!(cut.void_cut.cut_cells, 8);
        assert_eq!(cut.void_cut.uncut, 0);
        assert!(cut.void_cut.cap_triangles > 0);
        // `trim = none` keeps the whole nodes and stubs: strictly more material.
        let whole = with_voids(&g, &void, Trim::None);
        assert_eq!(whole.void_cut, Default::default());
        assert!(cut.mesh.signed_volume() < whole.mesh.signed_volume());
    }

    #[test]
    fn void_cut_at_concave_corners_of_a_buried_void() {
        // The middle voxel of a 3×3×3 block: its 8 corner nodes keep 7 octants each (a
        // non-convex kept region at every node).
        let g = grid(3, 3, 3);
        let void = [(1, 1, 1)];
        let a = with_voids(&g, &void, Trim::Boundary);
        assert_void_free(&a.mesh, &g, &void);
        assert_eq!(a.void_cut.cut_cells, 8);
        assert_eq!(a.void_cut.uncut, 0);
        assert_eq!(a.void_cut.octants_kept_for_manifold, 0);
    }

    #[test]
    fn void_cut_of_an_l_shaped_void_and_a_void_edge() {
        // Three void voxels in an L in a 3×3×2 block: nodes with 2, 4, 5, 6 and 7 kept
        // octants, and half-axes where the cut turns.
        let g = grid(3, 3, 2);
        let void = [(0, 0, 0), (1, 0, 0), (0, 1, 0)];
        let a = with_voids(&g, &void, Trim::Boundary);
        assert_void_free(&a.mesh, &g, &void);
        assert_eq!(a.void_cut.uncut, 0);
        assert_eq!(a.void_cut.octants_kept_for_manifold, 0);
    }

    #[test]
    fn void_cut_keeps_a_diagonal_void_octant_for_a_manifold_part() {
        // Two void voxels touching along an edge only: at that edge the kept voxels touch
        // along a line too, so a flush cut would be non-manifold; one void octant per node
        // on the edge stays (with its stub).
        let g = grid(2, 2, 1);
        let void = [(0, 0, 0), (1, 1, 0)];
        let a = with_voids(&g, &void, Trim::Boundary);
        let v = fglc::verify::verify(&a.mesh, None).verify;
        assert!(v.watertight && v.outward, "{v:?}");
        assert_eq!(v.self_intersections, 0);
        assert_eq!(v.nonmanifold_vertices, 0);
        assert_eq!(v.components, 1);
        assert!(a.void_cut.octants_kept_for_manifold > 0);
    }

    #[test]
    fn assembly_is_deterministic_across_thread_counts() {
        let (g, gr) = graded();
        let p = params(&g, &gr, Trim::Boundary);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| {
                    assemble::assemble(&g, &gr, &p, &|_| {})
                        .expect("assembles")
                        .mesh
                })
        };
        assert_eq!(run(1), run(2));
    }
}

// ---------------------------------------------------------------- fglc build

mod build {
    use crate::common::{fglc, report};
    use std::path::Path;

    /// Round every float to 6 significant digits and redact the timings, so a golden
    /// pins what the build produced, not the machine it ran on.
    fn normalise(v: &mut serde_json::Value, key: Option<&str>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m.iter_mut() {
                    if key == Some("timings_s") {
                        *x = serde_json::Value::String("[s]".into());
                    } else {
                        normalise(x, Some(k));
                    }
                }
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(|x| normalise(x, key)),
            serde_json::Value::Number(n) if n.is_f64() => {
                let f = n.as_f64().unwrap_or(0.0);
                let r: f64 = format!("{f:.5e}").parse().unwrap_or(f);
                *v = serde_json::json!(r);
            }
            _ => {}
        }
    }

    /// FNV-1a of a file, streamed (the largest shipped mesh is about 0.45 GB).
    fn fnv1a64(path: &Path) -> u64 {
        use std::io::Read;
        let mut f =
            std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(path).expect("file"));
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut buf = vec![0u8; 1 << 20];
        loop {
            let n = f.read(&mut buf).expect("reads");
            if n == 0 {
                return h;
            }
            for &b in &buf[..n] {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }

    /// `fglc build SPEC --quiet`, which must exit 0 (its stderr is the failure message).
    fn build_quiet_ok(spec: &Path) {
        let out = fglc(&["build", spec.to_str().expect("utf-8"), "--quiet"]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// The report of every shipped spec, timings redacted, floats rounded, with a hash of
    /// the emitted mesh file: what `fglc build` ships, checked in the default test run.
    /// top3d_60x20x4 is the long one (about 9 M triangles, a 0.45 GB STL).
    #[test]
    fn shipped_specs_report_goldens() {
        insta::with_settings!({snapshot_path => "../golden/report", prepend_module_to_snapshot => false}, {
            insta::glob!("../specs", "*.fgl", |path| {
                let dir = tempfile::tempdir().expect("temp dir");
                let t = std::time::Instant::now();
                let out = fglc(&["build", path.to_str().expect("utf-8 path"), "-o", dir.path().to_str().expect("utf-8"), "--quiet"]);
                let stderr = String::from_utf8_lossy(&out.stderr);
                assert!(matches!(out.status.code(), Some(0) | Some(1)), "{}: {stderr}", path.display());
                eprintln!("golden {}: built in {:.1} s", path.display(), t.elapsed().as_secs_f64());
                let text = std::fs::read_to_string(path).expect("spec");
                let name = text.split("design ").nth(1).and_then(|s| s.split_whitespace().next()).expect("design name");
                let mut r = report(dir.path(), &format!("{name}.report.json"));
                // Every build must produce a closed, outward, self-intersection-free mesh.
                assert_eq!(r["verify"]["watertight"], true, "{}", path.display());
                assert_eq!(r["verify"]["outward"], true);
                assert_eq!(r["verify"]["self_intersections"], 0);
                // One solid; a skin that closes the lattice in adds its pores as cavities.
                assert_eq!(r["verify"]["solids"], 1, "{}", path.display());
                assert_eq!(r["verify"]["components"].as_u64(), r["verify"]["cavities"].as_u64().map(|c| c + 1));
                let achieved = r["lattice"]["volume_fraction"].as_f64().expect("number");
                let target = r["lattice"]["target_volume_fraction"].as_f64().expect("number");
                // Within 1 % absolute (the issue), voids included: the connecting cells
                // at a void's edge are cut flush with its faces (`lattice::voidcut`).
                assert!((achieved - target).abs() < 0.01, "{}: {achieved} vs {target}", path.display());
                normalise(&mut r, None);
                // Never the whole mesh: a hash of the emitted file pins its bytes.
                let mesh_file = dir.path().join(format!("{name}.stl"));
                r["mesh_fnv1a64"] = serde_json::json!(format!("{:016x}", fnv1a64(&mesh_file)));
                insta::assert_json_snapshot!("report", r);
            });
        });
    }

    /// A small spec with every output, written in a temporary folder. `optimized`: a
    /// 4×2×1 cantilever graded by the optimizer's densities (with the density field),
    /// else a 2×2×1 uniform block.
    fn small_spec(dir: &Path, mesh: &str, extra: &str, optimized: bool) -> std::path::PathBuf {
        let (size, grading, physics, density) = if optimized {
            (
                "[4 mm, 2 mm, 1 mm]",
                "density(min = 12 %, max = 40 %)",
                r#"support root {
    on  = face(x_min)
    fix = all
  }
  load tip {
    on    = edge(x_max, y_min)
    force = [0 N, -1 N, 0 N]
  }
  optimize {
    volume_fraction = 40 %
    max_iterations  = 12
  }"#,
                "density = \"small.vti\"",
            )
        } else {
            ("[2 mm, 2 mm, 1 mm]", "uniform(18 %)", "", "")
        };
        let spec = format!(
            r#"design small {{
  domain {{
    size  = {size}
    voxel = 1 mm
  }}
  material {{
    youngs_modulus = 2 GPa
    poisson_ratio  = 0.3
  }}
  {physics}
  lattice {{
    cell    = bcc
    grading = {grading}
    {extra}
  }}
  output {{
    mesh    = "{mesh}"
    report  = "small.json"
    preview = "small.png"
    {density}
  }}
}}
"#
        );
        let p = dir.join("small.fgl");
        std::fs::write(&p, spec).expect("spec written");
        p
    }

    /// Decode a PNG written by a build.
    fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
        let decoder = png::Decoder::new(std::fs::File::open(path).expect("png written"));
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("a frame");
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    /// Issue 19 item 4: the preview shows the legend's colours, the supports on the fixed
    /// face (x = 0: the left of a plate seen along z) and the load at the loaded edge
    /// (x_max: the right); the density picture is written beside it; the VTI carries the
    /// lattice's fields after the optimizer's.
    #[test]
    fn preview_has_legend_marks_and_density_picture() {
        use fglc::emit::preview::{palette, LOAD_RGB, SUPPORT_RGB};
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", true);
        build_quiet_ok(&spec);
        let (w, h, rgb) = read_png(&dir.path().join("small.png"));
        let pixels = |c: [u8; 3]| -> Vec<(u32, u32)> {
            (0..w * h)
                .filter(|&i| rgb[3 * i as usize..3 * i as usize + 3] == c)
                .map(|i| (i % w, i / w))
                .collect()
        };
        let mean_x =
            |p: &[(u32, u32)]| p.iter().map(|q| q.0 as f64).sum::<f64>() / p.len().max(1) as f64;
        for t in [0.0, 0.5, 1.0] {
            let legend = pixels(palette(t));
            assert!(
                legend.len() >= 20,
                "legend colour at {t}: {} pixels",
                legend.len()
            );
        }
        let supports = pixels(SUPPORT_RGB);
        // 3 × 2 nodes on x = 0, each a 9 × 9 square (some overlap), plus the legend's.
        assert!(supports.len() >= 150, "{} support pixels", supports.len());
        let loads = pixels(LOAD_RGB);
        assert!(loads.len() >= 100, "{} load pixels", loads.len());
        // Supports left of the loads, both in the part's area (left of the legend).
        let part: Vec<_> = supports.iter().copied().filter(|p| p.0 < w - 260).collect();
        let part_loads: Vec<_> = loads.iter().copied().filter(|p| p.0 < w - 260).collect();
        assert!(!part.is_empty() && !part_loads.is_empty());
        assert!(
            mean_x(&part) < mean_x(&part_loads),
            "supports left of the load"
        );
        assert!(mean_x(&part) < (w / 3) as f64, "supports on the fixed face");
        // The density picture, and the VTI's arrays in order.
        let (dw, dh, _) = read_png(&dir.path().join("small.density.png"));
        assert!(dw > 100 && dh > 100);
        let vti = std::fs::read_to_string(dir.path().join("small.vti")).expect("vti");
        let at = |name: &str| vti.find(&format!("Name=\"{name}\"")).unwrap_or(usize::MAX);
        assert!(at("density") < at("kind"));
        assert!(at("kind") < at("cell_volume_fraction"));
        assert!(at("cell_volume_fraction") < at("strut_diameter_mm"));
        assert!(at("strut_diameter_mm") < vti.len());
        assert!(
            !vti.contains("displacement_mm"),
            "no analysis, no displacement"
        );
    }

    /// Issue 19 items 1 and 5: with `analyze`, the VTI carries the displacement per grid
    /// node (a 3-vector) and the von Mises stress per voxel beside the lattice's fields,
    /// and the summary has analyze's time and figures.
    #[test]
    fn analyze_adds_displacement_and_stress_to_the_vti_and_the_summary() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", true);
        let text = std::fs::read_to_string(&spec).expect("spec").replace(
            "  output {",
            "  analyze {\n    resolution = 0.25 mm\n  }\n  output {",
        );
        std::fs::write(&spec, text).expect("spec");
        let out = fglc(&["build", spec.to_str().expect("utf-8")]);
        let summary = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{summary}");
        let timing = summary
            .lines()
            .find(|l| l.trim_start().starts_with("time") && l.contains("analyze"))
            .unwrap_or_else(|| panic!("no time line with analyze: {summary}"));
        assert!(timing.contains("emit"), "{timing}");
        assert!(
            summary
                .lines()
                .any(|l| l.trim_start().starts_with("analyze")
                    && l.contains("max displacement")
                    && l.contains("von Mises")),
            "analyze's figures: {summary}"
        );
        let vti = std::fs::read_to_string(dir.path().join("small.vti")).expect("vti");
        let points = vti.find("<PointData").expect("point data");
        let cells = vti.find("<CellData").expect("cell data");
        let at = |name: &str| {
            vti.find(&format!("Name=\"{name}\""))
                .unwrap_or_else(|| panic!("{name} not in the VTI"))
        };
        let u = at("displacement_mm");
        assert!(
            points < u && (u < cells || cells < points),
            "displacement on the nodes"
        );
        assert!(vti[u..]
            .split('>')
            .next()
            .expect("tag")
            .contains("NumberOfComponents=\"3\""));
        assert!(cells < at("von_mises_mean_mpa") && cells < at("von_mises_max_mpa"));
        assert!(at("strut_diameter_mm") < at("von_mises_mean_mpa"));
    }

    /// Issue 15 item 2: the skeleton of both paper examples as a 3MF Beam Lattice package
    /// is read by lib3mf in strict mode with the skeleton's beams (count, ends, radii to
    /// lib3mf's float precision) and a ball on every node where three or more beams meet.
    /// Needs Python's `lib3mf` (`.ci/run` installs it and sets `FGLC_NEED_LIB3MF`);
    /// without it the test says so and passes, unless `FGLC_NEED_LIB3MF` is set.
    #[test]
    fn skeleton_3mf_is_read_by_lib3mf_in_strict_mode() {
        let probe = std::process::Command::new("python3")
            .args(["-c", "import lib3mf"])
            .output();
        if !probe.is_ok_and(|o| o.status.success()) {
            assert!(
                std::env::var_os("FGLC_NEED_LIB3MF").is_none(),
                "FGLC_NEED_LIB3MF is set but Python cannot import lib3mf"
            );
            eprintln!("python3 with lib3mf not found: the skeleton was not checked by lib3mf");
            return;
        }
        let script = crate::common::root().join("tests/tools/read_beam_3mf.py");
        for file in ["cantilever.fgl", "cantilever_hole.fgl"] {
            let path = crate::common::root().join("specs").join(file);
            let (design, spans, _) =
                fglc::driver::spec::load_design_with_spans(&path).expect("paper spec");
            let config = fglc::pipeline::Config::quiet(2);
            let graded = fglc::pipeline::graded(&design, &spans, &config).expect("grades");
            let sk = graded.skeleton(&design);
            let dir = tempfile::tempdir().expect("dir");
            let out = dir.path().join("beams.3mf");
            let mut bytes = Vec::new();
            fglc::emit::beam3mf::write_beam_3mf(&sk, &design.name, &mut bytes).expect("writes");
            std::fs::write(&out, &bytes).expect("written");
            let o = std::process::Command::new("python3")
                .arg(&script)
                .arg(&out)
                .output()
                .expect("python runs");
            let text = String::from_utf8_lossy(&o.stdout);
            assert!(
                o.status.success(),
                "{file}: lib3mf refused it: {text} {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let v: serde_json::Value = serde_json::from_str(&text).expect("json");
            assert_eq!(
                v["warnings"].as_array().map(Vec::len),
                Some(0),
                "{file}: {text}"
            );
            let obj = &v["objects"][0];
            assert_eq!(
                obj["vertices"].as_u64(),
                Some(sk.nodes.len() as u64),
                "{file}"
            );
            let beams = obj["beams"].as_array().expect("beams");
            assert_eq!(beams.len(), sk.beams.len(), "{file}");
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-3);
            for (b, s) in beams.iter().zip(&sk.beams) {
                assert_eq!(b["v"][0].as_u64(), Some(s.a as u64));
                assert_eq!(b["v"][1].as_u64(), Some(s.b as u64));
                let r = [
                    b["r"][0].as_f64().expect("r1"),
                    b["r"][1].as_f64().expect("r2"),
                ];
                assert!(
                    close(r[0], s.r1) && close(r[1], s.r2),
                    "{file}: {r:?} vs {s:?}"
                );
                assert_eq!(b["cap"], serde_json::json!(["butt", "butt"]));
            }
            let balls = fglc::emit::beam3mf::node_balls(&sk);
            let read = obj["balls"].as_array().expect("balls");
            assert!(!balls.is_empty());
            assert_eq!(read.len(), balls.len(), "{file}");
            for (b, (n, r)) in read.iter().zip(&balls) {
                assert_eq!(b["v"].as_u64(), Some(*n as u64));
                assert!(close(b["r"].as_f64().expect("r"), *r));
            }
            eprintln!(
                "{file}: {} beams, {} balls read by lib3mf",
                beams.len(),
                read.len()
            );
        }
    }

    #[test]
    fn small_spec_report_golden() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", false);
        build_quiet_ok(&spec);
        let mut r = report(dir.path(), "small.json");
        normalise(&mut r, None);
        r["mesh_fnv1a64"] =
            serde_json::json!(format!("{:016x}", fnv1a64(&dir.path().join("small.stl"))));
        insta::with_settings!({snapshot_path => "../golden/report", prepend_module_to_snapshot => false}, {
            insta::assert_json_snapshot!("report@small", r);
        });
    }

    /// Every output file of a build and its report without timings.
    struct Outputs {
        stl: Vec<u8>,
        png: Vec<u8>,
        vti: Vec<u8>,
        report: serde_json::Value,
    }

    fn build_with_threads(spec: &Path, out: &Path, threads: &str) -> Outputs {
        let o = fglc(&[
            "build",
            spec.to_str().expect("utf-8"),
            "-o",
            out.to_str().expect("utf-8"),
            "--threads",
            threads,
            "--quiet",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(o.stdout.is_empty(), "--quiet prints nothing");
        let mut report = report(out, "small.json");
        report
            .as_object_mut()
            .expect("an object")
            .remove("timings_s");
        Outputs {
            stl: std::fs::read(out.join("small.stl")).expect("mesh"),
            png: std::fs::read(out.join("small.png")).expect("preview"),
            vti: std::fs::read(out.join("small.vti")).unwrap_or_default(),
            report,
        }
    }

    /// The optimizer, the grading, the cells, the preview and the density field come out
    /// the same bytes on 1, 2 and 3 threads (3 is more threads than this machine's
    /// cores: the cells' parallel batches split differently, the solver's team is capped
    /// at the cores); and the optimized build is pinned by a golden.
    #[test]
    fn optimized_build_is_the_same_bytes_whatever_the_thread_count() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", true);
        let outs: Vec<Outputs> = ["1", "2", "3"]
            .iter()
            .map(|t| build_with_threads(&spec, &dir.path().join(format!("t{t}")), t))
            .collect();
        let first = &outs[0];
        assert!(first.report["optimizer"]["iterations"].as_u64() > Some(1));
        assert_eq!(&first.png[1..4], b"PNG");
        assert!(first.vti.starts_with(b"<?xml"), "density field written");
        for (o, t) in outs.iter().zip(["1", "2", "3"]).skip(1) {
            assert!(o.stl == first.stl, "STL differs between 1 and {t} threads");
            assert!(
                o.png == first.png,
                "preview differs between 1 and {t} threads"
            );
            assert!(
                o.vti == first.vti,
                "density differs between 1 and {t} threads"
            );
            assert_eq!(
                o.report, first.report,
                "report differs between 1 and {t} threads"
            );
        }
        let mut r = first.report.clone();
        normalise(&mut r, None);
        r["mesh_fnv1a64"] = serde_json::json!(format!(
            "{:016x}",
            fnv1a64(&dir.path().join("t1/small.stl"))
        ));
        r["density_fnv1a64"] = serde_json::json!(format!(
            "{:016x}",
            fnv1a64(&dir.path().join("t1/small.vti"))
        ));
        insta::with_settings!({snapshot_path => "../golden/report", prepend_module_to_snapshot => false}, {
            insta::assert_json_snapshot!("report@small_optimized", r);
        });
        // The emitted file passes the verifier on its own.
        let v = fglc(&[
            "verify",
            dir.path().join("t1/small.stl").to_str().expect("utf-8"),
        ]);
        assert_eq!(
            v.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&v.stdout)
        );
    }

    #[test]
    fn uniform_build_is_the_same_bytes_on_1_and_3_threads() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", false);
        let a = build_with_threads(&spec, &dir.path().join("t1"), "1");
        let b = build_with_threads(&spec, &dir.path().join("t3"), "3");
        assert!(a.stl == b.stl && a.png == b.png, "outputs differ");
        assert_eq!(a.report, b.report);
    }

    /// The library pipeline itself (no binary): the same mesh, densities and findings on
    /// 1, 2 and 3 threads.
    #[test]
    fn pipeline_is_the_same_whatever_the_thread_count() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", true);
        let (design, spans, _) =
            fglc::driver::spec::load_design_with_spans(&spec).expect("the spec loads");
        let run = |threads: usize| {
            fglc::pipeline::run(&design, &spans, &fglc::pipeline::Config::quiet(threads))
                .unwrap_or_else(|e| panic!("{:?}", e.into_diagnostics(&spans)))
        };
        let one = run(1);
        assert!(one.passed(), "{:?}", one.verification.verify);
        assert!(one.estimate.triangles > 0);
        for threads in [2, 3] {
            let other = run(threads);
            assert_eq!(other.assembly.mesh, one.assembly.mesh, "{threads} threads");
            assert_eq!(
                other.densities.as_ref().map(|d| &d.rho),
                one.densities.as_ref().map(|d| &d.rho)
            );
            assert_eq!(other.grading, one.grading);
            assert_eq!(other.verification.verify, one.verification.verify);
        }
    }

    #[test]
    fn every_mesh_format_is_written_and_verifies() {
        let dir = tempfile::tempdir().expect("temp dir");
        for ext in ["obj", "ply", "3mf"] {
            let spec = small_spec(dir.path(), &format!("small.{ext}"), "trim = none", false);
            let out = fglc(&["build", spec.to_str().expect("utf-8")]);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let summary = String::from_utf8_lossy(&out.stdout);
            assert!(summary.contains("built and verified"), "{summary}");
            let v = fglc(&[
                "verify",
                dir.path()
                    .join(format!("small.{ext}"))
                    .to_str()
                    .expect("utf-8"),
            ]);
            assert_eq!(
                v.status.code(),
                Some(0),
                "{ext}: {}",
                String::from_utf8_lossy(&v.stdout)
            );
        }
        // No temporary file is left behind.
        for e in std::fs::read_dir(dir.path()).expect("dir") {
            let name = e.expect("entry").file_name().to_string_lossy().to_string();
            assert!(!name.ends_with(".tmp"), "left {name}");
        }
    }

    /// A grid moved by `origin` moves everything with it: the mesh, the skeleton the DFAM
    /// checks read struts from (so they judge the same struts, with the same verdicts),
    /// the skeleton file, and the preview's marks and colours (the same picture, since
    /// the camera frames the part).
    #[test]
    fn origin_moves_the_mesh_skeleton_dfam_and_preview_together() {
        let origin = [100.0, -20.0, 5.0];
        let build = |shift: Option<[f64; 3]>| {
            let dir = tempfile::tempdir().expect("temp dir");
            let spec = small_spec(dir.path(), "small.stl", "", true);
            let mut text = std::fs::read_to_string(&spec).expect("spec");
            if let Some(o) = shift {
                text = text.replace(
                    "    voxel = 1 mm\n",
                    &format!(
                        "    voxel = 1 mm\n    origin = [{} mm, {} mm, {} mm]\n",
                        o[0], o[1], o[2]
                    ),
                );
                assert!(text.contains("origin"));
            }
            let text = text
                .replace(
                    "preview = \"small.png\"",
                    "preview = \"small.png\"\n    skeleton = \"small.beams.3mf\"",
                )
                .replace(
                    "  output {",
                    "  dfam {\n    min_pore = 0.05 mm\n    self_supporting_angle = 45 deg\n    min_strut_diameter = 0.1 mm\n  }\n  output {",
                );
            std::fs::write(&spec, text).expect("spec written");
            let out = fglc(&["build", spec.to_str().expect("utf-8"), "--quiet"]);
            assert!(
                matches!(out.status.code(), Some(0) | Some(1)),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let r = report(dir.path(), "small.json");
            let beams = crate::common::model_vertices(&dir.path().join("small.beams.3mf"));
            let png = std::fs::read(dir.path().join("small.png")).expect("preview");
            (dir, r, beams, png)
        };
        let (_d0, r0, beams0, png0) = build(None);
        let (_d1, r1, beams1, png1) = build(Some(origin));
        let dfam = |r: &serde_json::Value| -> Vec<(String, bool)> {
            r["verify"]["dfam"]
                .as_array()
                .expect("dfam results")
                .iter()
                .map(|d| {
                    (
                        d["limit"].as_str().expect("name").to_string(),
                        d["passed"] == true,
                    )
                })
                .collect()
        };
        assert_eq!(dfam(&r0).len(), 3, "{}", r0["verify"]);
        assert_eq!(dfam(&r1), dfam(&r0), "{}\n{}", r1["verify"], r0["verify"]);
        for (a, b) in r0["verify"]["dfam"]
            .as_array()
            .expect("dfam")
            .iter()
            .zip(r1["verify"]["dfam"].as_array().expect("dfam"))
        {
            let places =
                |d: &serde_json::Value| d["places"].as_array().cloned().unwrap_or_default();
            assert_eq!(places(a).len(), places(b).len());
            // The mesh is verified as written, in f32: moved by 100 mm its vertices round
            // 64 times coarser, so a surface region's centroid moves by rounding too.
            for (p, q) in places(a).iter().zip(&places(b)) {
                for k in 0..3 {
                    let (p, q) = (
                        p["at"][k].as_f64().expect("at"),
                        q["at"][k].as_f64().expect("at"),
                    );
                    assert!(
                        (q - p - origin[k]).abs() < 1e-3,
                        "{}: {p} -> {q}",
                        a["limit"]
                    );
                }
            }
            let count = |d: &serde_json::Value| {
                d["detail"]
                    .as_str()
                    .expect("detail")
                    .contains("lie on no strut")
            };
            assert_eq!(count(a), count(b), "{}\n{}", a["detail"], b["detail"]);
        }
        let lo =
            |r: &serde_json::Value, k: usize| r["mesh"]["bbox_mm"][0][k].as_f64().expect("number");
        assert_eq!(beams0.len(), beams1.len());
        assert!(!beams0.is_empty());
        for k in 0..3 {
            assert!(
                (lo(&r1, k) - lo(&r0, k) - origin[k]).abs() < 1e-4,
                "mesh axis {k}"
            );
            for (p, q) in beams0.iter().zip(&beams1) {
                assert!(
                    (q[k] - p[k] - origin[k]).abs() < 1e-4,
                    "skeleton {p:?} -> {q:?}"
                );
            }
        }
        // The same picture: the part is drawn from its f32 vertices, which round
        // differently 100 mm away, so a pixel on a silhouette edge may flip; no more than
        // one in a thousand.
        let (img0, img1) = (decode_png(&png0), decode_png(&png1));
        assert_eq!(img0.0, img1.0, "the preview's size changed with the origin");
        let differ = img0
            .1
            .chunks(4)
            .zip(img1.1.chunks(4))
            .filter(|(a, b)| a != b)
            .count();
        eprintln!(
            "preview: {differ} of {} pixels differ with the origin",
            img0.1.len() / 4
        );
        assert!(
            differ * 1000 <= img0.1.len() / 4,
            "the preview changed with the origin: {differ} pixels"
        );
    }

    /// A PNG's (width, height) and its pixels as RGBA bytes.
    fn decode_png(bytes: &[u8]) -> ((u32, u32), Vec<u8>) {
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::ALPHA | png::Transformations::EXPAND);
        let mut reader = dec.read_info().expect("png");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("frame");
        buf.truncate(info.buffer_size());
        ((info.width, info.height), buf)
    }

    #[test]
    fn output_skeleton_writes_the_beam_lattice_3mf() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "", false);
        let text = std::fs::read_to_string(&spec).expect("spec");
        let text = text.replace(
            "preview = \"small.png\"",
            "preview = \"small.png\"\n    skeleton = \"small.beams.3mf\"",
        );
        std::fs::write(&spec, text).expect("spec written");
        build_quiet_ok(&spec);
        let model = crate::common::model_xml(&dir.path().join("small.beams.3mf"));
        assert!(model.contains("<b:beamlattice "), "{model}");
        assert!(model.matches("<b:beam ").count() > 0, "no beam in {model}");
        assert!(
            model.matches("<b:ball ").count() > 0,
            "no node ball in {model}"
        );
    }

    #[test]
    fn a_spec_error_exits_2_and_writes_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = small_spec(dir.path(), "small.stl", "sides = 2", false);
        let out = fglc(&["build", spec.to_str().expect("utf-8")]);
        assert_eq!(out.status.code(), Some(2));
        assert!(!dir.path().join("small.stl").exists());
    }

    /// The source paper's example 1 (specs/cantilever.fgl) with `cell_size = 2 voxel`:
    /// the optimizer on the 20 × 10 × 1 voxels, the lattice on 10 × 5 cells of 2 mm (their
    /// one layer cut at the 1 mm domain, the cells' mid-plane). It builds, verifies, stays
    /// in the domain box, and its volume fraction is within 1 % of its target.
    #[test]
    fn cell_size_two_on_example_one_builds_at_its_target() {
        let text = std::fs::read_to_string(crate::common::root().join("specs/cantilever.fgl"))
            .expect("spec");
        let text = text.replace(
            "    grading = density(min = 20 %, max = 62 %)",
            "    grading = density(min = 20 %, max = 62 %)\n    cell_size = 2 voxel",
        );
        assert!(text.contains("cell_size"));
        let dir = tempfile::tempdir().expect("temp dir");
        let spec = dir.path().join("cantilever.fgl");
        std::fs::write(&spec, text).expect("write spec");
        build_quiet_ok(&spec);
        let r = report(dir.path(), "cantilever.report.json");
        crate::common::assert_example_one_report(&r, 50, "cell_size = 2 voxel");
        // The optimizer ran on the voxels: its result is the one-voxel build's.
        assert_eq!(r["optimizer"]["iterations"], 40);
    }
}
