//! Bodies (issue 14's geometry core): the exact inside test, body checks, and the lattice
//! cut by a body's surface and joined to solids and skins — every output rounded to f32
//! (what STL holds) and then verified, as the build will verify what it writes.

use fglc::body::check::check_body;
use fglc::body::cut::{self, BodyLattice};
use fglc::body::scene::{self, Part, PartGeometry};
use fglc::body::shapes::{Fit, Shape};
use fglc::body::winding::{InsideTest, Side};
use fglc::cell::map::VolumeFractionMap;
use fglc::ir::{Grading, Grid, Trim};
use fglc::lattice::assemble::{self, LatticeParams};
use fglc::lattice::grade;
use fglc::mesh::Mesh;
use std::sync::OnceLock;

fn map() -> &'static VolumeFractionMap {
    static MAP: OnceLock<VolumeFractionMap> = OnceLock::new();
    MAP.get_or_init(|| VolumeFractionMap::new(1.0, 8, 0.01).expect("map"))
}

/// Chord tolerance of the shapes (and the cells), mm, for 1 mm voxels: coarser than a
/// build's default so that the cut cases stay quick (the cut does not depend on it).
const TOL: f64 = 0.03;

pub struct Built {
    pub geometry: PartGeometry,
    pub lattice: BodyLattice,
    /// The lattice as written (f32 coordinates).
    pub written: Mesh,
    pub report: fglc::verify::Verification,
}

/// Build `part` on an `n`-grid of 1 mm voxels at uniform cell fraction `f`.
pub fn build(part: &Part, n: [usize; 3], f: f64) -> Built {
    let grid = Grid {
        nx: n[0],
        ny: n[1],
        nz: n[2],
        voxel: 1.0,
    };
    let geometry = scene::geometry(part, TOL).expect("scene");
    let kinds = cut::lattice_voxels(&grid, &geometry.scene);
    let gr = grade::grade(
        &grid,
        &kinds,
        &Grading::Uniform(f),
        None,
        (0.0, 1.0),
        &|x| map().diameter(x).ok(),
    )
    .expect("grades");
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: TOL,
        trim: Trim::None,
        trim_box: None,
        joint_offset: assemble::joint_offset(&grid, &gr, 8).expect("fits"),
    };
    let lattice = cut::body_lattice(&grid, &gr, &params, &geometry.scene).expect("cuts");
    let written = cut::round_f32(&lattice.mesh);
    let report = fglc::verify::verify(&written, None);
    Built {
        geometry,
        lattice,
        written,
        report,
    }
}

/// Distance from `p` to the closest point of triangle `t` (found by `verify::distance`).
fn point_triangle_distance(p: [f64; 3], t: [[f64; 3]; 3]) -> f64 {
    let q = fglc::verify::distance::closest_on_triangle(p, t);
    (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
}

pub fn distance_to(m: &Mesh, p: [f64; 3]) -> f64 {
    (0..m.triangles.len())
        .map(|t| point_triangle_distance(p, m.triangle_points(t)))
        .fold(f64::INFINITY, f64::min)
}

/// Sample points of a mesh: every vertex and every triangle centroid, at most `max` of
/// them (evenly strided).
pub fn samples(m: &Mesh, max: usize) -> Vec<[f64; 3]> {
    let mut s: Vec<[f64; 3]> = m.positions.clone();
    s.extend((0..m.triangles.len()).map(|t| {
        let [a, b, c] = m.triangle_points(t);
        std::array::from_fn(|k| (a[k] + b[k] + c[k]) / 3.0)
    }));
    let step = s.len().div_ceil(max).max(1);
    s.into_iter().step_by(step).collect()
}

/// The largest distance outside `region` (0 inside) over the samples.
pub fn worst_outside(region: &Mesh, pts: &[[f64; 3]]) -> f64 {
    let t = InsideTest::new(region);
    pts.iter()
        .filter(|&&p| t.side(p) == Side::Outside)
        .map(|&p| distance_to(region, p))
        .fold(0.0, f64::max)
}

fn assert_passes(b: &Built, what: &str) {
    let r = &b.report.verify;
    let (solids, cavities, volumes) = solids_and_cavities(&b.written);
    eprintln!(
        "{what}: solids {solids}, cavities {cavities}, shell volumes {:?}",
        volumes
            .iter()
            .map(|v| format!("{v:.3e}"))
            .collect::<Vec<_>>()
    );
    assert!(
        r.passed && solids == 1 && r.components == 1 + cavities,
        "{what}: {:?} {:?}",
        r,
        b.report.details.self_intersection_examples
    );
}

// ---------------------------------------------------------------- inside test

#[test]
fn winding_of_a_cube_inside_outside_and_on() {
    let m = Mesh::cuboid([0.0; 3], [1.0; 3]);
    let t = InsideTest::new(&m);
    assert_eq!(t.side([0.5, 0.5, 0.5]), Side::Inside);
    assert_eq!(t.winding([0.5, 0.5, 0.5]), Some(1));
    assert_eq!(t.side([1.5, 0.5, 0.5]), Side::Outside);
    assert_eq!(t.side([-0.5, 0.5, 0.5]), Side::Outside);
    assert_eq!(t.side([0.5, 1.5, 0.5]), Side::Outside);
    // On an x face (seen face-on by the ray): exactly on the surface.
    assert_eq!(t.side([1.0, 0.5, 0.5]), Side::Surface);
    assert_eq!(t.side([0.0, 0.3, 0.7]), Side::Surface);
    // The ray through the face diagonal (an edge of two triangles) and through a corner.
    assert_eq!(t.side([0.2, 0.5, 0.5]), Side::Inside);
    assert_eq!(t.side([0.2, 0.25, 0.25]), Side::Inside);
    assert_eq!(t.side([-1.0, 0.0, 0.0]), Side::Outside);
    assert_eq!(t.side([-1.0, 1.0, 1.0]), Side::Outside);
    // Inside out: −1 inside.
    let mut inv = m.clone();
    for tr in &mut inv.triangles {
        tr.swap(1, 2);
    }
    assert_eq!(InsideTest::new(&inv).winding([0.5, 0.5, 0.5]), Some(-1));
}

#[test]
fn winding_agrees_with_the_exact_cylinder_away_from_its_surface() {
    let s = Shape::Cylinder {
        a: [0.0, 0.0, 0.0],
        b: [0.3, 0.2, 2.0],
        r: 0.7,
    };
    let m = s.mesh(0.001, Fit::Inner);
    let t = InsideTest::new(&m);
    let mut k = 0u64;
    let mut rnd = || {
        k = k
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (k >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    for _ in 0..4000 {
        let p = [rnd() * 2.0 - 1.0, rnd() * 2.0 - 1.0, rnd() * 2.4 - 0.2];
        let (inner, outer) = (s.contains(p, -0.002), s.contains(p, 0.0));
        if inner == outer {
            checked += 1;
            let want = if outer == Some(true) {
                Side::Inside
            } else {
                Side::Outside
            };
            assert_eq!(t.side(p), want, "{p:?}");
        }
    }
    assert!(checked > 3900);
}

// ---------------------------------------------------------------- body checks

#[test]
fn bad_bodies_are_refused_with_what_was_found() {
    let good = Mesh::cuboid([0.0; 3], [1.0; 3]);
    assert!(check_body(&good, "part.stl").is_ok());
    let msg = |m: &Mesh| check_body(m, "part.stl").unwrap_err().message;

    let mut open = good.clone();
    open.triangles.pop();
    let e = msg(&open);
    assert!(e.contains("part.stl") && e.contains("not closed"), "{e}");

    let mut inverted = good.clone();
    for t in &mut inverted.triangles {
        t.swap(1, 2);
    }
    assert!(msg(&inverted).contains("inside out"));

    let mut flipped = good.clone();
    flipped.triangles[0].swap(1, 2);
    assert!(msg(&flipped).contains("not consistently oriented"));

    let mut two = good.clone();
    let mut shifted = good.clone();
    for p in &mut shifted.positions {
        p[0] += 0.5;
        p[1] += 0.25;
        p[2] += 0.125;
    }
    two.append(&shifted);
    assert!(msg(&two).contains("self-intersecting"));

    assert!(check_body(&Mesh::new(), "empty.stl")
        .unwrap_err()
        .message
        .contains("no triangles"));
}

#[test]
fn generated_shapes_are_valid_bodies() {
    for (s, fit) in [
        (
            Shape::Cylinder {
                a: [1.0, 2.0, -1.0],
                b: [1.0, 2.0, 3.0],
                r: 1.2,
            },
            Fit::Outer,
        ),
        (
            Shape::RoundedBox {
                lo: [0.0; 3],
                hi: [5.0, 4.0, 3.0],
                r: 1.0,
            },
            Fit::Inner,
        ),
        (
            Shape::RoundedBox {
                lo: [0.0; 3],
                hi: [5.0, 4.0, 3.0],
                r: 2.0,
            },
            Fit::Outer,
        ),
    ] {
        let m = s.mesh(TOL, fit);
        assert!(check_body(&m, "shape").is_ok(), "{s:?}");
    }
}

// ---------------------------------------------------------------- cuts

pub fn plate_with_bore() -> Part {
    Part {
        body: Shape::Box {
            lo: [0.0; 3],
            hi: [6.0, 6.0, 2.0],
        },
        voids: vec![Shape::Cylinder {
            a: [3.0, 3.0, -1.0],
            b: [3.0, 3.0, 3.0],
            r: 1.2,
        }],
        solids: vec![],
        skin: None,
    }
}

#[test]
fn bore_through_a_plate_is_round_and_verified() {
    let part = plate_with_bore();
    let b = build(&part, [6, 6, 2], 0.3);
    assert_passes(&b, "bore");
    let pts = samples(&b.written, 20000);
    // No material outside the design space (beyond f32 rounding).
    assert!(worst_outside(&b.geometry.design, &pts) < 1e-5);
    // Bore radius: no material within r of the axis; the bore wall within the tolerance.
    let bore = &part.voids[0];
    let mut min_r = f64::INFINITY;
    for p in &pts {
        let (_, rho, _, _) = bore.cylinder_coords(*p).unwrap();
        min_r = min_r.min(rho);
    }
    assert!((1.2 - 1e-5..=1.2 + TOL).contains(&min_r), "{min_r}");
}

// ---------------------------------------------------------------- shells

/// (solids, cavities): shells not inside another shell, and shells inside one (exact
/// winding test of one vertex of each shell against every other shell).
pub fn solids_and_cavities(m: &Mesh) -> (usize, usize, Vec<f64>) {
    let m = fglc::mesh::weld::weld(m);
    let n = m.positions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &m.triangles {
        let a = find(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = find(&mut parent, v as usize);
            parent[b] = a;
        }
    }
    let mut shells: std::collections::BTreeMap<usize, Mesh> = Default::default();
    for t in &m.triangles {
        let r = find(&mut parent, t[0] as usize);
        let s = shells.entry(r).or_insert_with(|| Mesh {
            positions: m.positions.clone(),
            triangles: vec![],
        });
        s.triangles.push(*t);
    }
    let shells: Vec<Mesh> = shells.into_values().collect();
    let tests: Vec<InsideTest> = shells.iter().map(InsideTest::new).collect();
    let mut solids = 0;
    let mut cavities = 0;
    for (i, s) in shells.iter().enumerate() {
        let p = m.positions[s.triangles[0][0] as usize];
        let inside = (0..shells.len()).any(|j| j != i && tests[j].side(p) == Side::Inside);
        if inside {
            cavities += 1;
        } else {
            solids += 1;
        }
    }
    (
        solids,
        cavities,
        shells.iter().map(|s| s.signed_volume()).collect(),
    )
}

// ---------------------------------------------------------------- hard cases

/// Every voxel a design voxel at cell volume fraction 0.3.
fn uniform_grading(grid: &Grid) -> grade::VoxelGrading {
    grade::grade(
        grid,
        &vec![fglc::ir::VoxelKind::Design; grid.num_voxels()],
        &Grading::Uniform(0.3),
        None,
        (0.0, 1.0),
        &|x| map().diameter(x).ok(),
    )
    .unwrap()
}

/// One joint point of the grid (voxel `v`'s strut `s`) and its strut direction.
fn joint_of(grid: &Grid, v: usize, s: usize, delta: f64) -> ([f64; 3], [f64; 3]) {
    let gr = uniform_grading(grid);
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: TOL,
        trim: Trim::None,
        trim_box: None,
        joint_offset: delta,
    };
    let layout = assemble::Layout::new(grid, &gr, &params);
    let j = layout.joint_point(v, s);
    let c = grid.voxel_centre(v);
    let d = [c[0] - j[0], c[1] - j[1], c[2] - j[2]];
    let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    (j, d.map(|x| x / l))
}

fn grid_of(n: [usize; 3]) -> Grid {
    Grid {
        nx: n[0],
        ny: n[1],
        nz: n[2],
        voxel: 1.0,
    }
}

fn delta_at(f: f64) -> f64 {
    let g = grid_of([2, 2, 2]);
    let gr = grade::grade(
        &g,
        &[fglc::ir::VoxelKind::Design; 8],
        &Grading::Uniform(f),
        None,
        (0.0, 1.0),
        &|x| map().diameter(x).ok(),
    )
    .unwrap();
    assemble::joint_offset(&g, &gr, 8).unwrap()
}

/// Every cell of a BCC cell set — joints between design voxels, capped stubs toward void
/// ones, thin and thick struts — lies inside the bound by which the cut drops a cell
/// without building it (`CellSet::bound`), and that bound is no looser than the cell's
/// reach plus three strut diameters.
#[test]
fn every_cell_lies_inside_its_unbuilt_bound() {
    let grid = grid_of([3, 2, 2]);
    let mut kinds = vec![fglc::ir::VoxelKind::Design; grid.num_voxels()];
    kinds[0] = fglc::ir::VoxelKind::Void;
    kinds[10] = fglc::ir::VoxelKind::Void;
    for f in [0.15, 0.45] {
        let gr = grade::grade(
            &grid,
            &kinds,
            &Grading::Uniform(f),
            None,
            (0.0, 1.0),
            &|x| map().diameter(x).ok(),
        )
        .unwrap();
        let params = LatticeParams {
            cell: fglc::cell::CellType::Bcc,
            sides: 8,
            tolerance: TOL,
            trim: Trim::None,
            trim_box: None,
            joint_offset: assemble::joint_offset(&grid, &gr, 8).unwrap(),
        };
        let cells = fglc::lattice::cellset::of(&grid, &gr, &params).unwrap();
        assert!(cells.len() > 20);
        let d = map().diameter(f).unwrap();
        for id in 0..cells.len() {
            let [blo, bhi] = cells.bound(id).expect("BCC bounds its cells");
            let [lo, hi] = cells.build(id).unwrap().mesh.bbox().unwrap();
            for k in 0..3 {
                assert!(
                    lo[k] >= blo[k] && hi[k] <= bhi[k],
                    "f {f}, cell {id}: {lo:?}..{hi:?} outside {blo:?}..{bhi:?}"
                );
                assert!(
                    lo[k] - blo[k] < 3.0 * d && bhi[k] - hi[k] < 3.0 * d,
                    "f {f}, cell {id}: loose bound"
                );
            }
        }
    }
}

fn box_body(hi: [f64; 3]) -> Part {
    Part {
        body: Shape::Box { lo: [0.0; 3], hi },
        voids: vec![],
        solids: vec![],
        skin: None,
    }
}

fn check_case(what: &str, part: &Part, n: [usize; 3]) -> Built {
    let t = std::time::Instant::now();
    let b = build(part, n, 0.3);
    let pts = samples(&b.written, 4000);
    let out = worst_outside(&b.geometry.design, &pts);
    eprintln!(
        "{what}: cells keep/band/drop {}/{}/{}, band tris {}, caps {}, cells {:.3}s bool {:.3}s total {:.3}s; f32: passed {} si {} comps {} outside {:.2e}",
        b.lattice.kept_cells,
        b.lattice.band_cells,
        b.lattice.dropped_cells,
        b.lattice.band_triangles,
        b.lattice.temporary_caps,
        b.lattice.cells_s,
        b.lattice.boolean_s,
        t.elapsed().as_secs_f64(),
        b.report.verify.passed,
        b.report.verify.self_intersections,
        b.report.verify.components,
        out
    );
    assert_passes(&b, what);
    assert!(out < 1e-5, "{what}: material {out} mm outside the body");
    b
}

#[test]
fn face_through_node_centres() {
    check_case("node centres", &box_body([3.0, 3.0, 2.0]), [4, 4, 3]);
}

#[test]
fn face_through_joint_rings() {
    let delta = delta_at(0.3);
    let (j, _) = joint_of(&grid_of([4, 4, 3]), 0, 0, delta);
    // Every joint of a +x strut of the grid has the same fractional x offset.
    let x = 2.0 + (j[0] - j[0].floor());
    check_case("joint rings", &box_body([x, 3.0, 2.0]), [4, 4, 3]);
}

#[test]
fn face_coplanar_with_a_joint_plane() {
    let delta = delta_at(0.3);
    let g = grid_of([4, 4, 4]);
    let v = g.voxel_index(1, 1, 1);
    let (j, d) = joint_of(&g, v, 0, delta);
    // A body whose end face is the plane of that joint ring (perpendicular to its strut).
    let part = Part {
        body: Shape::Cylinder {
            a: j,
            b: std::array::from_fn(|k| j[k] + 3.0 * d[k]),
            r: 2.0,
        },
        voids: vec![],
        solids: vec![],
        skin: None,
    };
    check_case("joint plane", &part, [4, 4, 4]);
}

#[test]
fn face_grazing_a_strut_and_slivers() {
    // The plane through the outermost vertex of a central cell (touching it from inside),
    // then a hair beyond and a hair before it, and a hair off the node centres.
    let g = grid_of([4, 4, 3]);
    let gr = uniform_grading(&g);
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: TOL,
        trim: Trim::None,
        trim_box: None,
        joint_offset: assemble::joint_offset(&g, &gr, 8).unwrap(),
    };
    let layout = assemble::Layout::new(&g, &gr, &params);
    let c = fglc::cell::build(&layout.central_spec(g.voxel_index(1, 1, 1))).unwrap();
    let xmax = c
        .mesh
        .positions
        .iter()
        .map(|p| p[0])
        .fold(f64::MIN, f64::max);
    for (name, x) in [
        ("graze", xmax),
        ("graze+1e-9", xmax + 1e-9),
        ("graze-1e-9", xmax - 1e-9),
        ("node+1e-9", 3.0 + 1e-9),
        ("node-1e-7", 3.0 - 1e-7),
    ] {
        check_case(name, &box_body([x, 3.0, 2.0]), [4, 4, 3]);
    }
}

#[test]
fn curved_body_puck() {
    let part = Part {
        body: Shape::Cylinder {
            a: [3.0, 3.0, 0.0],
            b: [3.0, 3.0, 3.0],
            r: 2.6,
        },
        voids: vec![],
        solids: vec![],
        skin: None,
    };
    check_case("puck", &part, [6, 6, 3]);
}

#[test]
fn bracket_with_bore_and_solid_boss() {
    let mut part = plate_with_bore();
    part.voids[0] = Shape::Cylinder {
        a: [3.0, 3.0, 0.0],
        b: [3.0, 3.0, 2.0],
        r: 1.2,
    };
    part.solids.push(Shape::Cylinder {
        a: [3.0, 3.0, 0.0],
        b: [3.0, 3.0, 2.0],
        r: 2.0,
    });
    let b = check_case("boss (coplanar ends)", &part, [6, 6, 2]);
    // Points inside the solid region (and outside the void) are inside the output.
    let out = InsideTest::new(&b.written);
    for k in 0..200 {
        let a = k as f64 * 0.7;
        let r = 1.25 + 0.7 * ((k * 37 % 100) as f64 / 100.0);
        let z = 0.05 + 1.9 * ((k * 53 % 100) as f64 / 100.0);
        let p = [3.0 + r * a.cos(), 3.0 + r * a.sin(), z];
        assert_eq!(out.side(p), Side::Inside, "{p:?}");
    }
}

#[test]
fn rounded_block_with_skin_is_one_solid_with_a_cavity() {
    let t = 0.3;
    let part = Part {
        body: Shape::RoundedBox {
            lo: [0.0; 3],
            hi: [6.0, 5.0, 3.0],
            r: 1.5,
        },
        voids: vec![],
        solids: vec![],
        skin: Some(t),
    };
    let b = check_case("skin", &part, [6, 5, 3]);
    let (solids, cavities, _) = solids_and_cavities(&b.written);
    assert_eq!((solids, cavities), (1, 1));
    eprintln!("skin: {:?}", b.lattice.islands);
    // Skin thickness ≥ t − tol: every point from depth tol (the body's mesh lies within the
    // chord tolerance inside the exact surface) to depth t below the exact surface is
    // material.
    let out = InsideTest::new(&b.written);
    let exact = &part.body;
    for k in 0..400 {
        let u = (k * 7919 % 400) as f64 / 400.0;
        let w = (k * 104729 % 400) as f64 / 400.0;
        let depth = TOL + (t - TOL) * ((k * 31 % 97) as f64 + 0.5) / 97.0;
        // A point on the side wall at parameter u, height w, `depth` inside.
        let shrunk = exact.offset(-depth).unwrap();
        let Shape::RoundedBox { lo, hi, r } = shrunk else {
            unreachable!()
        };
        let z = lo[2] + 0.01 + (hi[2] - lo[2] - 0.02) * w;
        // Walk the rounded outline by angle from the centre and take its boundary point.
        let ang = u * std::f64::consts::TAU;
        let c = [3.0, 2.5];
        let mut s = 0.0;
        let mut e = 10.0;
        for _ in 0..60 {
            let m = 0.5 * (s + e);
            let p = [c[0] + m * ang.cos(), c[1] + m * ang.sin(), z];
            if (Shape::RoundedBox { lo, hi, r }).contains(p, 0.0) == Some(true) {
                s = m;
            } else {
                e = m;
            }
        }
        let p = [c[0] + s * ang.cos(), c[1] + s * ang.sin(), z];
        assert_eq!(out.side(p), Side::Inside, "depth {depth} at {p:?}");
    }
}

#[test]
fn rounded_block_mesh_body_with_skin_is_one_solid_with_a_cavity() {
    // The same block as above given as a mesh (what a user's STL is): its skin is built
    // from `body::offset`.
    let t = 0.3;
    let body = Shape::RoundedBox {
        lo: [0.0; 3],
        hi: [6.0, 5.0, 3.0],
        r: 1.5,
    }
    .mesh(TOL, Fit::Inner);
    let part = Part {
        body: Shape::Mesh(body.clone()),
        voids: vec![],
        solids: vec![],
        skin: Some(t),
    };
    let b = check_case("mesh skin", &part, [6, 5, 3]);
    let (solids, cavities, _) = solids_and_cavities(&b.written);
    assert_eq!((solids, cavities), (1, 1));
    // Skin thickness ≥ t − tol: points below the body's surface at depths up to t − tol
    // (measured to the body mesh) are material.
    let out = InsideTest::new(&b.written);
    let inside = InsideTest::new(&body);
    let mut tested = 0;
    for (k, tri) in body.triangles.iter().enumerate() {
        let [p0, p1, p2] = tri.map(|i| body.positions[i as usize]);
        let (e1, e2) = (
            [0, 1, 2].map(|j| p1[j] - p0[j]),
            [0, 1, 2].map(|j| p2[j] - p0[j]),
        );
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = n.map(|x| x / l);
        for (s, w) in [(0.2, 0.3), (0.45, 0.1), (0.33, 0.33), (0.1, 0.6)] {
            let depth = 0.02 + (t - TOL - 0.02) * ((k * 37 % 11) as f64 / 10.0);
            let c: [f64; 3] =
                std::array::from_fn(|j| p0[j] + s * (p1[j] - p0[j]) + w * (p2[j] - p0[j]));
            let p: [f64; 3] = std::array::from_fn(|j| c[j] - depth * n[j]);
            let u = distance_to(&body, p);
            if inside.side(p) != Side::Inside || u > t - TOL {
                continue;
            }
            tested += 1;
            assert_eq!(out.side(p), Side::Inside, "depth {u} at {p:?}");
        }
    }
    eprintln!("mesh skin: {tested} points at depth below t - tol are material");
    assert!(tested > 200);
}

#[test]
fn booleans_are_deterministic() {
    // Before ordered ties in the vendored boolmesh, three runs gave three triangulations.
    let grid = grid_of([2, 2, 2]);
    let gr = uniform_grading(&grid);
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: TOL,
        trim: Trim::Boundary,
        trim_box: None,
        joint_offset: assemble::joint_offset(&grid, &gr, 8).unwrap(),
    };
    let a = assemble::assemble(&grid, &gr, &params, &|_| {})
        .unwrap()
        .mesh;
    let c = Shape::Cylinder {
        a: [1.0, 1.0, -1.0],
        b: [1.0, 1.0, 3.0],
        r: 0.77,
    }
    .mesh(TOL, Fit::Inner);
    use fglc::body::boolean::{boolean, Op};
    let first = boolean(&a, &c, Op::Intersection).unwrap();
    for _ in 0..2 {
        assert!(boolean(&a, &c, Op::Intersection).unwrap() == first);
    }
}

#[test]
fn shipped_bodies_survive_stl_and_are_valid() {
    use fglc::body::parts;
    for (name, part) in [
        ("bracket", parts::bracket().unwrap()),
        ("pad", parts::pad()),
        ("skinned_block", parts::skinned_block()),
    ] {
        let bytes = parts::body_stl(&part, 0.02);
        let m = fglc::mesh::io::read_mesh(&bytes, "body.stl").unwrap();
        check_body(&m, name).unwrap();
    }
}
