//! The lattices of BCCZ, FCC, FCCZ and octet (`lattice::sites`): closed, verified and at
//! their volume-fraction targets on small graded grids, boundary and void cases, and the
//! paper's example 1 domain graded for every type.

use crate::lattice::check_closed;
use fglc::cell::map::VolumeFractionMap;
use fglc::cell::CellType;
use fglc::ir::{Grid, Trim};
use fglc::lattice::assemble::{self, Assembly, LatticeParams};
use fglc::lattice::grade::{self, VoxelGrading};
use std::collections::BTreeMap;
use std::sync::{Mutex, OnceLock};

const OTHERS: [CellType; 4] = [
    CellType::Bccz,
    CellType::Fcc,
    CellType::Fccz,
    CellType::Octet,
];

/// The map of `kind` at L = 1 mm, P = 8, tolerance 1 % of the voxel, measured once.
fn map(kind: CellType) -> VolumeFractionMap {
    static MAPS: OnceLock<Mutex<BTreeMap<CellType, VolumeFractionMap>>> = OnceLock::new();
    let maps = MAPS.get_or_init(Default::default);
    if let Some(m) = maps.lock().expect("lock").get(&kind) {
        return m.clone();
    }
    let m = VolumeFractionMap::for_cell(kind, 1.0, 8, 0.01).expect("map");
    maps.lock().expect("lock").insert(kind, m.clone());
    m
}

fn grid(nx: usize, ny: usize, nz: usize) -> Grid {
    Grid {
        nx,
        ny,
        nz,
        voxel: 1.0,
    }
}

/// Grade `fractions` (`None`: void) with `kind`'s map.
fn graded(kind: CellType, g: &Grid, fractions: &[Option<f64>]) -> VoxelGrading {
    let m = map(kind);
    grade::grade_fractions(g, fractions, m.vf_range(), &|f| m.diameter(f).ok()).expect("grades")
}

fn params(kind: CellType, trim: Trim) -> LatticeParams {
    LatticeParams {
        cell: kind,
        sides: 8,
        tolerance: 0.01,
        trim,
        joint_offset: 0.0,
        trim_box: None,
    }
}

fn build(kind: CellType, g: &Grid, gr: &VoxelGrading, trim: Trim) -> Assembly {
    let p = params(kind, trim);
    assert_eq!(assemble::joint_offset_of(g, gr, &p).expect("fits"), 0.0);
    assemble::assemble(g, gr, &p, &|_| {}).unwrap_or_else(|e| panic!("{kind:?}: {e:?}"))
}

/// The verifier's full check: watertight, oriented, outward, no self-intersection, one
/// component.
fn assert_valid(kind: CellType, a: &Assembly) {
    check_closed(&a.mesh).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
    let v = fglc::verify::verify(&a.mesh, None);
    let r = &v.verify;
    assert!(
        r.watertight && r.consistently_oriented && r.outward,
        "{kind:?}: {r:?}"
    );
    assert_eq!(r.self_intersections, 0, "{kind:?}");
    assert_eq!(r.components, 1, "{kind:?}");
    assert_eq!(r.nonmanifold_vertices, 0, "{kind:?}");
    eprintln!(
        "{kind:?}: max crease {:.2}° at {:?}",
        r.max_crease_deg, v.details.max_crease_edge
    );
}

/// Fractions 8 %–26 % spread over a grid in voxel order (a graded field).
fn ramp(n: usize) -> Vec<Option<f64>> {
    (0..n)
        .map(|i| Some(0.08 + 0.18 * i as f64 / (n.max(2) - 1) as f64))
        .collect()
}

#[test]
fn graded_lattices_are_closed_verified_and_hit_their_targets() {
    let g = grid(3, 2, 2);
    for kind in OTHERS {
        let gr = graded(kind, &g, &ramp(12));
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        let vf = a.mesh.signed_volume() / 12.0;
        let target = gr.target_volume_fraction();
        eprintln!(
            "{kind:?} 3x2x2 graded: vf {vf:.5} target {target:.5}, joint crease {:.3}°",
            a.max_joint_crease_deg
        );
        assert!(
            (vf - target).abs() < 0.01 * target,
            "{kind:?}: vf {vf} vs target {target}"
        );
        assert_eq!(
            a.mesh.bbox().expect("triangles"),
            [[0.0; 3], [3.0, 2.0, 2.0]]
        );
        // G1 joints: the two sides' rows mirror each other; only the facets' chord
        // angle remains across a ring.
        assert!(
            a.max_joint_crease_deg < 10.0,
            "{kind:?}: {}",
            a.max_joint_crease_deg
        );
    }
}

#[test]
fn uniform_lattices_hit_the_map() {
    let g = grid(2, 2, 2);
    for kind in OTHERS {
        let gr = graded(kind, &g, &[Some(0.2); 8]);
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        let vf = a.mesh.signed_volume() / 8.0;
        eprintln!("{kind:?} 2x2x2 uniform 20 %: vf {vf:.5}");
        assert!((vf - 0.2).abs() < 0.002, "{kind:?}: uniform vf {vf}");
    }
}

#[test]
fn untrimmed_lattices_are_closed_with_their_stubs() {
    let g = grid(2, 1, 1);
    for kind in OTHERS {
        let gr = graded(kind, &g, &[Some(0.1), Some(0.25)]);
        let a = build(kind, &g, &gr, Trim::None);
        assert_valid(kind, &a);
        assert!(a.stubs > 0 && a.joints > 0, "{kind:?}");
        assert_eq!(a.joint_rings.len(), a.joints);
        // Without the trim the stubs reach outside the box.
        let b = a.mesh.bbox().expect("triangles");
        assert!(b[0][0] < 0.0 && b[1][0] > 2.0, "{kind:?}: {b:?}");
    }
}

#[test]
fn void_voxels_get_no_material_and_the_part_stays_valid() {
    // A 3×3×1 plate with the middle voxel void.
    let g = grid(3, 3, 1);
    let mut f = vec![Some(0.2); 9];
    f[4] = None;
    for kind in OTHERS {
        let gr = graded(kind, &g, &f);
        let a = build(kind, &g, &gr, Trim::Boundary);
        assert_valid(kind, &a);
        // No strut crosses the void: nothing deep inside it (its nodes' bulges and the
        // struts on its faces reach in by less than a strut radius).
        let d = gr.diameter_range().expect("cells").1;
        let deep = a
            .mesh
            .positions
            .iter()
            .any(|p| (p[0] - 1.5).abs() < 0.5 - d && (p[1] - 1.5).abs() < 0.5 - d);
        assert!(!deep, "{kind:?}: material deep in the void");
    }
}

#[test]
fn lattices_are_the_same_bytes_on_any_thread_count() {
    let g = grid(2, 2, 1);
    for kind in [CellType::Fcc, CellType::Octet] {
        let gr = graded(kind, &g, &ramp(4));
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
                .install(|| build(kind, &g, &gr, Trim::Boundary).mesh)
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.positions, b.positions, "{kind:?}");
        assert_eq!(a.triangles, b.triangles, "{kind:?}");
    }
}
