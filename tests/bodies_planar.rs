//! Band pieces cut by the planes near them (`body::planar`) instead of the Booleans: exact
//! where it applies (the box route's volume), and the Booleans still cut the pieces where a
//! plane meets a concave curved surface (a bore's rim).

use crate::bodies::{build, plate_with_bore, samples, solids_and_cavities, worst_outside};
use fglc::body::scene::Part;
use fglc::body::shapes::Shape;
use fglc::cell::map::VolumeFractionMap;
use fglc::ir::{Grading, Grid, Trim, VoxelKind};
use fglc::lattice::assemble::{self, LatticeParams};
use fglc::lattice::grade;

/// The cell tolerance of `bodies::build`, mm.
const TOL: f64 = 0.03;

fn passes(b: &crate::bodies::Built, what: &str) {
    let r = &b.report.verify;
    let (solids, cavities, _) = solids_and_cavities(&b.written);
    assert!(
        r.passed && solids == 1 && r.components == 1 + cavities,
        "{what}: {r:?}"
    );
    let out = worst_outside(&b.geometry.design, &samples(&b.written, 4000));
    assert!(out < 1e-5, "{what}: material {out} mm outside the body");
}

/// A box body whose faces lie on grid planes (through the node centres there): the pieces
/// on its faces, edges and corners are cut by their planes, and the part has the volume of
/// the same grid trimmed to the same box by the box route (`trim = boundary`, `trim_box`)
/// to 1e-6.
#[test]
fn box_faces_on_grid_planes_cut_by_their_planes_match_the_box_route() {
    let hi = [3.0, 3.0, 2.0];
    let n = [4, 4, 3];
    let part = Part {
        body: Shape::Box { lo: [0.0; 3], hi },
        voids: vec![],
        solids: vec![],
        skin: None,
    };
    let b = build(&part, n, 0.3);
    passes(&b, "box body");
    assert!(b.lattice.planar_pieces > 0, "no piece was cut by its plane");

    let grid = Grid {
        nx: n[0],
        ny: n[1],
        nz: n[2],
        voxel: 1.0,
    };
    let map = VolumeFractionMap::new(1.0, 8, 0.01).expect("map");
    let gr = grade::grade(
        &grid,
        &vec![VoxelKind::Design; grid.num_voxels()],
        &Grading::Uniform(0.3),
        None,
        (0.0, 1.0),
        &|x| map.diameter(x).ok(),
    )
    .expect("grades");
    let params = LatticeParams {
        cell: fglc::cell::CellType::Bcc,
        sides: 8,
        tolerance: TOL,
        trim: Trim::Boundary,
        trim_box: Some(hi),
        joint_offset: assemble::joint_offset(&grid, &gr, 8).expect("fits"),
    };
    let a = assemble::assemble(&grid, &gr, &params, &|_| {}).expect("assembles");
    let (body, plain) = (b.lattice.mesh.signed_volume(), a.mesh.signed_volume());
    eprintln!(
        "box body: {} cells or pieces cut by planes, {} pieces by the Booleans; volume {body:.9} mm³, box route {plain:.9} mm³",
        b.lattice.planar_pieces, b.lattice.band_pieces
    );
    assert!(
        (body - plain).abs() <= 1e-6 * plain,
        "body {body} against box route {plain}"
    );
}

/// A plate with a bore: the pieces on the plate's faces are cut by their planes; those at
/// the bore's rims, which a face and the bore's wall both cross (concave: not an
/// intersection of half-spaces), go through the Booleans, which make the rim — output
/// vertices on a face's plane and on the wall at once.
#[test]
fn rim_pieces_of_a_bore_go_through_the_booleans() {
    let part = plate_with_bore();
    let b = build(&part, [6, 6, 2], 0.3);
    passes(&b, "bore");
    assert!(
        b.lattice.planar_pieces > 0,
        "no face piece was cut by its plane"
    );
    assert!(b.lattice.band_pieces > 0);
    let design = &b.geometry.design;
    let radius = |q: [f64; 3]| ((q[0] - 3.0).powi(2) + (q[1] - 3.0).powi(2)).sqrt();
    let wall: Vec<usize> = (0..design.triangles.len())
        .filter(|&t| {
            let p = design.triangle_points(t);
            p.iter().all(|&q| radius(q) < 1.5) && !(p[0][2] == p[1][2] && p[1][2] == p[2][2])
        })
        .collect();
    assert!(!wall.is_empty());
    let on_wall = |q: [f64; 3]| {
        wall.iter().any(|&t| {
            let c = fglc::verify::distance::closest_on_triangle(q, design.triangle_points(t));
            (0..3).map(|k| (q[k] - c[k]).powi(2)).sum::<f64>() < 1e-18
        })
    };
    let rim = b
        .lattice
        .mesh
        .positions
        .iter()
        .filter(|q| (q[2] == 0.0 || q[2] == 2.0) && on_wall(**q))
        .count();
    eprintln!(
        "bore: {} cells or pieces cut by planes, {} pieces by the Booleans, {rim} rim vertices",
        b.lattice.planar_pieces, b.lattice.band_pieces
    );
    assert!(rim > 0, "no vertex on both a face's plane and the wall");
}
