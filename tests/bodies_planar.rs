//! Band pieces cut by their one nearby plane (`body::planar`) instead of the Booleans:
//! exact where it applies (the box route's volume), and the Booleans still cut the pieces a
//! plane and a curved surface both cross.

use crate::bodies::{build, samples, solids_and_cavities, worst_outside};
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

/// A box body whose faces lie on grid planes (through the node centres there): the face
/// pieces are cut by their plane, the pieces at the box's edges and corners by the
/// Booleans, and the part has the volume of the same grid trimmed to the same box by the
/// box route (`trim = boundary`, `trim_box`) to 1e-6.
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
    assert!(
        b.lattice.band_pieces > 0,
        "edges and corners go to the Booleans"
    );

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
        "box body: {} pieces cut by their plane, {} by the Booleans; volume {body:.9} mm³, box route {plain:.9} mm³",
        b.lattice.planar_pieces, b.lattice.band_pieces
    );
    assert!(
        (body - plain).abs() <= 1e-6 * plain,
        "body {body} against box route {plain}"
    );
}

/// A round pad whose flat ends lie on grid planes: the nodes on the ends inside the rim are
/// cut by their plane; the pieces at the rim, which the end plane and the curved wall both
/// cross, go through the Booleans, which make the rim's corner — output vertices on the end
/// plane and on the wall at once (the plane cut never sees the wall).
#[test]
fn rim_pieces_crossed_by_a_plane_and_the_wall_go_through_the_booleans() {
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
    let b = build(&part, [6, 6, 3], 0.3);
    passes(&b, "pad");
    assert!(
        b.lattice.planar_pieces > 0,
        "no end piece was cut by its plane"
    );
    assert!(b.lattice.band_pieces > 0);
    let design = &b.geometry.design;
    let wall: Vec<usize> = (0..design.triangles.len())
        .filter(|&t| {
            let p = design.triangle_points(t);
            !(p[0][2] == p[1][2] && p[1][2] == p[2][2])
        })
        .collect();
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
        .filter(|q| (q[2] == 0.0 || q[2] == 3.0) && on_wall(**q))
        .count();
    eprintln!(
        "pad: {} pieces cut by their plane, {} by the Booleans, {rim} rim vertices",
        b.lattice.planar_pieces, b.lattice.band_pieces
    );
    assert!(rim > 0, "no vertex on both the end plane and the wall");
}
