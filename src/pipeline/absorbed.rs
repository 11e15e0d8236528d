//! The lattice the solid material absorbs, and the grading that makes up for it.
//!
//! LANGUAGE.md §3's target over a part's design space `D` counts the solid material `S`
//! (solid regions, the skin) at fraction 1 and the rest of `D` at the cells' mean fraction
//! f̄: it assumes the lattice fills `D − S` at f̄. A cell type whose struts crowd the
//! surfaces breaks that: FCC and FCCZ have face diagonals lying in every boundary face of
//! a box, half of each inside `D` and all of that within a strut radius of the face, so
//! inside a skin — the lattice left in `D − S` is below f̄ by the amount `S` swallowed
//! beyond its share.
//!
//! Estimate (before any cell is built): the lattice's skeleton sampled as thin struts —
//! per beam, cross-sections every half radius, each by 24 points of equal area (3 rings of
//! 8) — gives the shares of its material inside `S` (ρ) and inside the voxels that meet
//! `S` (β, the set `B`), both over its material inside `D`. With the lattice's material in
//! `D` at f̄·|D| (what the cells' exact map gives a lattice that fills `D`), scaling the
//! material of the cells in `B` by g leaves f̄·|D|·((1 − β) + g·(β − ρ)) outside `S`; the
//! target's f̄·(|D| − |S|) asks for g = (β − |S|/|D|) / (β − ρ). The cells in `B` are then
//! built for the fraction f·g (their diameter from the cell's exact map, within its
//! reach); the fraction each voxel records — what the target averages — stays the
//! grading's. Where `S` takes exactly its share (ρ = |S|/|D|), g = 1.
//!
//! BCC is left as it is: its struts are body diagonals (none lies in a face), its parts
//! with skins are within a few tenths of a point of target, and its shipped outputs are
//! part of the project's contract.

use crate::body::cut::Scene;
use crate::body::surface::Surface;
use crate::body::winding::Side;
use crate::cell::map::VolumeFractionMap;
use crate::cell::CellType;
use crate::ir::Grid;
use crate::lattice::assemble::LatticeParams;
use crate::lattice::grade::VoxelGrading;
use crate::mesh::{cross, dot, sub, Mesh};
use rayon::prelude::*;

/// Points per cross-section (3 rings of equal area, 8 points each).
const RINGS: usize = 3;
const SPOKES: usize = 8;

/// The factor g stays within this range of 1 (a guard against an estimate gone wrong on
/// a part where `B` holds almost no lattice outside `S`).
pub const MAX_GAIN: f64 = 2.0;

/// The lattice's material shares, thin-strut estimates (mm³): inside `D`, inside `D ∩ S`,
/// inside `D` within the voxels of `B`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shares {
    pub in_design: f64,
    pub in_solid: f64,
    pub in_band: f64,
}

/// Unit vectors u, v perpendicular to e (unit) and to each other.
fn frame(e: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let t = if e[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = cross(e, t);
    let lu = dot(u, u).sqrt();
    let u = u.map(|x| x / lu);
    (u, cross(e, u))
}

/// The sample points of a beam from `a` (radius `r1`) to `b` (`r2`), each with its volume.
fn beam_samples(a: [f64; 3], b: [f64; 3], r1: f64, r2: f64, out: &mut Vec<([f64; 3], f64)>) {
    let e = sub(b, a);
    let len = dot(e, e).sqrt();
    let rmax = r1.max(r2);
    if len <= 0.0 || rmax <= 0.0 {
        return;
    }
    let (u, v) = frame(e.map(|x| x / len));
    let n = ((len / (0.5 * rmax)).ceil() as usize).clamp(1, 256);
    for i in 0..n {
        let s = (i as f64 + 0.5) / n as f64;
        let r = r1 + s * (r2 - r1);
        let c: [f64; 3] = std::array::from_fn(|k| a[k] + s * e[k]);
        let w = std::f64::consts::PI * r * r * len / n as f64 / (RINGS * SPOKES) as f64;
        for ring in 0..RINGS {
            let rho = r * ((2 * ring + 1) as f64 / (2 * RINGS) as f64).sqrt();
            for j in 0..SPOKES {
                let th =
                    std::f64::consts::TAU * (j as f64 + ring as f64 / RINGS as f64) / SPOKES as f64;
                let (cs, sn) = (rho * th.cos(), rho * th.sin());
                out.push((std::array::from_fn(|k| c[k] + cs * u[k] + sn * v[k]), w));
            }
        }
    }
}

/// Per voxel: does its box meet `S` (its surface within the margin, or its centre inside)?
fn band_voxels(grid: &Grid, solid: &Surface) -> Vec<bool> {
    let m = crate::body::cut::MARGIN_REL * grid.voxel;
    (0..grid.num_voxels())
        .into_par_iter()
        .map(|v| {
            let c = grid.voxel_centre(v);
            let h = 0.5 * grid.voxel;
            let (lo, hi) = (c.map(|x| x - h), c.map(|x| x + h));
            solid.touches(lo, hi, m) || solid.inside.side(c) == Side::Inside
        })
        .collect()
}

/// The shares of the lattice of `grading` (its skeleton) in `D` (`design`), `S` and `B`.
pub fn shares(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    design: &Surface,
    solid: &Surface,
) -> Shares {
    let sk = crate::lattice::sites::skeleton(grid, grading, params);
    let band = band_voxels(grid, solid);
    let voxel_of = |p: [f64; 3]| {
        let ijk: [usize; 3] = std::array::from_fn(|k| {
            let n = [grid.nx, grid.ny, grid.nz][k];
            ((p[k] / grid.voxel).floor().max(0.0) as usize).min(n - 1)
        });
        grid.dims().voxel(ijk[0], ijk[1], ijk[2])
    };
    let per_beam: Vec<Shares> = sk
        .beams
        .par_iter()
        .map(|bm| {
            let (a, b) = (sk.nodes[bm.a as usize], sk.nodes[bm.b as usize]);
            let mut pts = Vec::new();
            beam_samples(a, b, bm.r1, bm.r2, &mut pts);
            let mut s = Shares::default();
            for (p, w) in pts {
                if design.inside.side(p) != Side::Inside {
                    continue;
                }
                s.in_design += w;
                if solid.inside.side(p) == Side::Inside {
                    s.in_solid += w;
                }
                if band[voxel_of(p)] {
                    s.in_band += w;
                }
            }
            s
        })
        .collect();
    // Summed in beam order: the same bits for any thread count.
    per_beam.iter().fold(Shares::default(), |acc, s| Shares {
        in_design: acc.in_design + s.in_design,
        in_solid: acc.in_solid + s.in_solid,
        in_band: acc.in_band + s.in_band,
    })
}

/// g = (β − |S|/|D|) / (β − ρ) (module doc), within [1/MAX_GAIN, MAX_GAIN]; 1 when the
/// lattice has nothing in `D`, or nothing of `B` outside `S`.
pub fn gain(s: &Shares, design_volume: f64, solid_volume: f64) -> f64 {
    if s.in_design <= 0.0 || design_volume <= 0.0 {
        return 1.0;
    }
    let beta = s.in_band / s.in_design;
    let rho = s.in_solid / s.in_design;
    if beta - rho <= 1e-9 {
        return 1.0;
    }
    let g = (beta - solid_volume / design_volume) / (beta - rho);
    if g.is_finite() {
        g.clamp(1.0 / MAX_GAIN, MAX_GAIN)
    } else {
        1.0
    }
}

/// The grading with the cells of `B` rebuilt for g times their fraction (module doc);
/// unchanged for BCC, without solid material, or when g is 1. Returns g.
pub fn compensate(
    grid: &Grid,
    grading: &mut VoxelGrading,
    params: &LatticeParams,
    map: &VolumeFractionMap,
    reach: (f64, f64),
    (design, scene): (&Mesh, &Scene),
) -> f64 {
    let Some(solid) = &scene.solid else {
        return 1.0;
    };
    if params.cell == CellType::Bcc {
        return 1.0;
    }
    let d = Surface::new(design);
    let s = shares(grid, grading, params, &d, solid);
    let g = gain(&s, design.signed_volume(), solid.mesh().signed_volume());
    if g == 1.0 {
        return g;
    }
    let band = band_voxels(grid, solid);
    for v in 0..grid.num_voxels() {
        let (Some(f), true) = (grading.volume_fraction[v], band[v]) else {
            continue;
        };
        if let Ok(dia) = map.diameter((f * g).clamp(reach.0, reach.1)) {
            grading.diameter[v] = Some(dia);
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The samples of a beam add up to its cylinder's volume and lie within its radius.
    #[test]
    fn beam_samples_hold_the_beam_volume() {
        let mut pts = Vec::new();
        let (a, b, r) = ([0.0, 0.0, 0.0], [1.0, 2.0, 2.0], 0.2);
        beam_samples(a, b, r, r, &mut pts);
        let v: f64 = pts.iter().map(|(_, w)| w).sum();
        let exact = std::f64::consts::PI * r * r * 3.0;
        assert!((v - exact).abs() < 1e-12 * exact, "{v} vs {exact}");
        for (p, _) in &pts {
            let t = dot(*p, b) / dot(b, b);
            let q = b.map(|x| x * t);
            let d = sub(*p, q);
            assert!(dot(d, d).sqrt() < r && (0.0..=1.0).contains(&t));
        }
    }

    /// No material swallowed beyond its share: g = 1; more: g > 1; less: g < 1.
    #[test]
    fn gain_makes_up_for_what_the_solid_swallows() {
        let fair = Shares {
            in_design: 100.0,
            in_solid: 10.0,
            in_band: 30.0,
        };
        assert!((gain(&fair, 1000.0, 100.0) - 1.0).abs() < 1e-12);
        let greedy = Shares {
            in_solid: 15.0,
            ..fair
        };
        let g = gain(&greedy, 1000.0, 100.0);
        // The lattice outside S comes back to its share: 100·((1 − β) + g(β − ρ)) = 90.
        assert!((70.0 + g * 15.0 - 90.0).abs() < 1e-9, "{g}");
        assert!(
            gain(
                &Shares {
                    in_solid: 5.0,
                    ..fair
                },
                1000.0,
                100.0
            ) < 1.0
        );
        assert_eq!(gain(&Shares::default(), 1000.0, 100.0), 1.0);
    }
}
