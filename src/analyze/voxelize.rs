//! Voxelization of a closed triangle mesh on a regular grid of cubes, exactly: which
//! sample points are inside (`voxelize`, `sample_counts`, `voxelize_matched` — the
//! thresholded solid/void model) and what fraction of each element is inside
//! (`inside_fractions` — the partial-volume model). Which one `analyze` uses, and why, is
//! in the `analyze` module doc; both are kept so the convergence study can compare them.
//!
//! Method: vertical lines (one per column of sample points), cast along +z. Every triangle
//! is tested only against the lines under its xy bounding box; the point-in-triangle
//! decision uses exact orientation predicates (`robust::orient2d`) with a symbolic
//! perturbation of the query point, `p + (ε, ε²)`, so a line through an edge or a vertex
//! is counted exactly once by a closed mesh — never twice, never zero times. Crossings
//! carry the sign of the triangle's z-normal, and a point is inside when the winding
//! number of the crossings below it is positive; this is right for nested or overlapping
//! closed bodies too. The inside intervals of a line (winding > 0) are therefore exact up
//! to the rounding of each crossing height, and a fraction integrates them exactly in z.

use crate::ir::Grid;
use crate::mesh::Mesh;
use rayon::prelude::*;

/// One ray crossing: height and +1 (entering, the surface faces down) or −1 (leaving).
#[derive(Clone, Copy, Debug)]
struct Crossing {
    column: usize,
    z: f64,
    sign: i32,
}

/// Sign of `orient2d(a, b, p + (ε, ε²))` for an infinitesimal ε > 0: never zero for a
/// non-degenerate edge `a ≠ b`.
fn perturbed_orient(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> i32 {
    let o = robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: p[0], y: p[1] },
    );
    if o > 0.0 {
        return 1;
    }
    if o < 0.0 {
        return -1;
    }
    // d/dpx of the determinant is −(by − ay), d/dpy is (bx − ax).
    let dx = -(b[1] - a[1]);
    if dx != 0.0 {
        return if dx > 0.0 { 1 } else { -1 };
    }
    let dy = b[0] - a[0];
    if dy > 0.0 {
        1
    } else if dy < 0.0 {
        -1
    } else {
        0
    }
}

/// Per column of a regular grid of vertical lines (line `(i, j)` at x = (i + ½)·`spacing`,
/// y = (j + ½)·`spacing`, `i < cols[0]`, `j < cols[1]`), every crossing of the mesh
/// surface along +z: height and winding step, sorted by height (ties: leaving first, so a
/// zero-length touch adds nothing). Index `i + cols[0]·j`.
fn column_hits(mesh: &Mesh, cols: [usize; 2], spacing: f64) -> Vec<Vec<(f64, i32)>> {
    let h = spacing;
    let cx = |i: usize| (i as f64 + 0.5) * h;
    // Crossings per triangle chunk, gathered in triangle order: deterministic.
    const CHUNK: usize = 4096;
    let chunks: Vec<Vec<Crossing>> = mesh
        .triangles
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, tris)| {
            let mut out = Vec::new();
            for (o, _) in tris.iter().enumerate() {
                let t = c * CHUNK + o;
                let [a, b, cc] = mesh.triangle_points(t);
                let (a2, b2, c2) = ([a[0], a[1]], [b[0], b[1]], [cc[0], cc[1]]);
                let area = robust::orient2d(
                    robust::Coord { x: a2[0], y: a2[1] },
                    robust::Coord { x: b2[0], y: b2[1] },
                    robust::Coord { x: c2[0], y: c2[1] },
                );
                if area == 0.0 {
                    continue; // vertical in projection: a ray never crosses it
                }
                // Up-facing (area > 0) triangles are left when going up: −1.
                let sign = if area > 0.0 { -1 } else { 1 };
                let s = if area > 0.0 { 1 } else { -1 };
                let lo_x = a[0].min(b[0]).min(cc[0]);
                let hi_x = a[0].max(b[0]).max(cc[0]);
                let lo_y = a[1].min(b[1]).min(cc[1]);
                let hi_y = a[1].max(b[1]).max(cc[1]);
                let i0 = ((lo_x / h - 0.5).floor().max(0.0)) as usize;
                let i1 = ((hi_x / h - 0.5).ceil()).min(cols[0] as f64 - 1.0);
                let j0 = ((lo_y / h - 0.5).floor().max(0.0)) as usize;
                let j1 = ((hi_y / h - 0.5).ceil()).min(cols[1] as f64 - 1.0);
                if i1 < 0.0 || j1 < 0.0 {
                    continue;
                }
                let (i1, j1) = (i1 as usize, j1 as usize);
                let n = crate::mesh::cross(crate::mesh::sub(b, a), crate::mesh::sub(cc, a));
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        let p = [cx(i), cx(j)];
                        if perturbed_orient(a2, b2, p) == s
                            && perturbed_orient(b2, c2, p) == s
                            && perturbed_orient(c2, a2, p) == s
                        {
                            // Height of the triangle's plane over p.
                            let z = a[2] - (n[0] * (p[0] - a[0]) + n[1] * (p[1] - a[1])) / n[2];
                            out.push(Crossing {
                                column: i + cols[0] * j,
                                z,
                                sign,
                            });
                        }
                    }
                }
            }
            out
        })
        .collect();
    let mut per_column: Vec<Vec<(f64, i32)>> = vec![Vec::new(); cols[0] * cols[1]];
    for chunk in chunks {
        for c in chunk {
            per_column[c.column].push((c.z, c.sign));
        }
    }
    per_column.par_iter_mut().for_each(|hits| {
        hits.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    });
    per_column
}

/// `true` for element centres inside `mesh`, indexed like `grid`'s voxels (`Grid::voxel_index`; the grid's origin is (0, 0, 0)).
///
/// The mesh should be closed and outward; for an open mesh the answer is that of its
/// winding number, which is still well defined but may not mean "inside".
pub fn voxelize(mesh: &Mesh, grid: Grid) -> Vec<bool> {
    let h = grid.voxel;
    let per_column = column_hits(mesh, [grid.nx, grid.ny], h);
    let mut solid = vec![false; grid.num_voxels()];
    let layer = grid.nx * grid.ny;
    // Columns are independent; each writes only its own cells.
    let column_solid: Vec<Vec<bool>> = per_column
        .into_par_iter()
        .map(|hits| {
            let mut out = vec![false; grid.nz];
            let mut w = 0i32;
            let mut next = 0;
            for (k, cell) in out.iter_mut().enumerate() {
                let zc = (k as f64 + 0.5) * h;
                while next < hits.len() && hits[next].0 < zc {
                    w += hits[next].1;
                    next += 1;
                }
                *cell = w > 0;
            }
            out
        })
        .collect();
    for (col, cells) in column_solid.into_iter().enumerate() {
        for (k, s) in cells.into_iter().enumerate() {
            solid[col + layer * k] = s;
        }
    }
    solid
}

/// Sample lines per element edge of [`inside_fractions`]: 4 × 4 = 16 vertical lines per
/// element, each integrated exactly in z. Why 4 (with the 27 points of the thresholded
/// model as the other reference): the fraction is exact in z and a 16-point midpoint rule
/// in x and y, whose error for a surface crossing the element is a fraction of one line's
/// share (1/16); along a strut these errors have both signs and average out. On the
/// lattices the model's volume is within 0.5 % (relative) of the mesh's at voxel/10
/// (`voxel_volume_fraction`, docs/paper-reproduction.md).
pub const FRACTION_LINES_PER_EDGE: usize = 4;

/// Per element, the fraction of its volume inside `mesh`: the mean over `s × s` vertical
/// lines through the element (at the centres of an `s × s` subdivision of its xy square)
/// of the length of the line inside the mesh within the element, over `h`. Along each line
/// the inside intervals come from the exact crossings of [`column_hits`] (winding number
/// > 0), so the fraction is exact in z and a midpoint rule of `s²` points in x and y.
pub fn inside_fractions(mesh: &Mesh, grid: Grid, s: usize) -> Vec<f64> {
    let s = s.max(1);
    let h = grid.voxel;
    let cols = [grid.nx * s, grid.ny * s];
    let per_column = column_hits(mesh, cols, h / s as f64);
    let layer = grid.nx * grid.ny;
    // Inside length per element of one element column (i, j), summed over its s² lines.
    let columns: Vec<Vec<f64>> = (0..layer)
        .into_par_iter()
        .map(|col| {
            let (i, j) = (col % grid.nx, col / grid.nx);
            let mut len = vec![0.0f64; grid.nz];
            for b in 0..s {
                for a in 0..s {
                    let hits = &per_column[(i * s + a) + cols[0] * (j * s + b)];
                    let mut w = 0i32;
                    let mut from = 0.0f64; // start of the current inside interval
                    for &(z, step) in hits {
                        let was = w > 0;
                        w += step;
                        let is = w > 0;
                        if !was && is {
                            from = z;
                        } else if was && !is {
                            add_interval(&mut len, h, from, z);
                        }
                    }
                    if w > 0 {
                        add_interval(&mut len, h, from, grid.nz as f64 * h);
                    }
                }
            }
            let norm = 1.0 / ((s * s) as f64 * h);
            len.iter().map(|l| (l * norm).clamp(0.0, 1.0)).collect()
        })
        .collect();
    let mut out = vec![0.0; grid.num_voxels()];
    for (col, f) in columns.into_iter().enumerate() {
        for (k, v) in f.into_iter().enumerate() {
            out[col + layer * k] = v;
        }
    }
    out
}

/// Add the part of `[z0, z1]` inside each element `[k·h, (k+1)·h]` of a column to `len`.
fn add_interval(len: &mut [f64], h: f64, z0: f64, z1: f64) {
    let nz = len.len();
    let top = nz as f64 * h;
    let (z0, z1) = (z0.max(0.0), z1.min(top));
    if z1 <= z0 {
        return;
    }
    let k0 = ((z0 / h).floor() as usize).min(nz - 1);
    let k1 = ((z1 / h).ceil() as usize).clamp(k0 + 1, nz);
    for (k, l) in len.iter_mut().enumerate().take(k1).skip(k0) {
        let lo = (k as f64 * h).max(z0);
        let hi = ((k + 1) as f64 * h).min(z1);
        if hi > lo {
            *l += hi - lo;
        }
    }
}

/// Sample points per element edge of [`voxelize_matched`].
pub const SAMPLES_PER_EDGE: usize = 3;

/// Per element, how many of its `s³` sample points (the centres of a regular
/// `s × s × s` subdivision) are inside `mesh`, each decided exactly by [`voxelize`].
pub fn sample_counts(mesh: &Mesh, grid: Grid, s: usize) -> Vec<u16> {
    let s = s.max(1);
    let sub = Grid {
        nx: grid.nx * s,
        ny: grid.ny * s,
        nz: grid.nz * s,
        voxel: grid.voxel / s as f64,
    };
    let inside = voxelize(mesh, sub);
    (0..grid.num_voxels())
        .into_par_iter()
        .map(|e| {
            let (i, j, k) = grid.voxel_ijk(e);
            let mut count = 0;
            for c in 0..s {
                for b in 0..s {
                    let row = sub.voxel_index(i * s, j * s + b, k * s + c);
                    count += inside[row..row + s].iter().filter(|x| **x).count();
                }
            }
            count as u16
        })
        .collect()
}

/// Volume-preserving voxelization: elements whose sample count is at least a threshold,
/// with the one threshold (the same everywhere) whose solid volume is closest to `volume`
/// (mm³, the mesh's exact volume).
///
/// Why: a lattice is periodic with the design voxel and the analysis grid nests in it, so
/// any fixed inside rule samples every cell at the same relative points and its volume
/// error aliases instead of averaging out — and its sign depends on the strut diameter.
/// Measured on example 1 at voxel/10 (FGL 27.3 %, uniform lattice 27.3 % by mesh volume):
/// the centre test gave 30.6 % and 24.8 %, the majority of 27 samples 27.3 % and 23.2 %,
/// a bias that alone favours one lattice in the paper's comparison (a bending-dominated
/// lattice's stiffness goes like the square of its density). One global threshold keeps
/// the rule local and unbiased in space, and makes the model's volume the mesh's to
/// within one threshold step.
pub fn voxelize_matched(mesh: &Mesh, grid: Grid, s: usize, volume: f64) -> Vec<bool> {
    let s = s.max(1);
    let counts = sample_counts(mesh, grid, s);
    let levels = s * s * s;
    let mut hist = vec![0usize; levels + 1];
    for &c in &counts {
        hist[c as usize] += 1;
    }
    let target = volume / grid.voxel.powi(3);
    // at_least[k] = elements with count ≥ k, for k = 1..=levels; pick the closest (ties:
    // the higher threshold, i.e. the majority side).
    let mut best = (levels / 2 + 1, f64::INFINITY);
    let mut at_least = 0usize;
    for k in (1..=levels).rev() {
        at_least += hist[k];
        let err = (at_least as f64 - target).abs();
        if err < best.1 {
            best = (k, err);
        }
    }
    let threshold = best.0 as u16;
    counts.into_iter().map(|c| c >= threshold).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube in 10 × 10 × 10 voxels.
    fn tenths() -> Grid {
        Grid {
            nx: 10,
            ny: 10,
            nz: 10,
            voxel: 0.1,
        }
    }

    #[test]
    fn cuboid_fills_exactly_its_centres() {
        let m = Mesh::cuboid([0.2, 0.2, 0.2], [0.8, 0.6, 0.9]);
        assert!(m.signed_volume() > 0.0);
        let g = tenths();
        let s = voxelize(&m, g);
        for k in 0..10 {
            for j in 0..10 {
                for i in 0..10 {
                    let c = [
                        (i as f64 + 0.5) * 0.1,
                        (j as f64 + 0.5) * 0.1,
                        (k as f64 + 0.5) * 0.1,
                    ];
                    let inside = c[0] > 0.2
                        && c[0] < 0.8
                        && c[1] > 0.2
                        && c[1] < 0.6
                        && c[2] > 0.2
                        && c[2] < 0.9;
                    assert_eq!(s[g.voxel_index(i, j, k)], inside, "element {i} {j} {k}");
                }
            }
        }
    }

    #[test]
    fn rays_through_shared_edges_and_vertices_count_once() {
        // The diagonals of the top and bottom faces of the unit cube pass exactly through
        // the centres (c, c): those columns hit a shared edge of two triangles.
        let g = tenths();
        let s = voxelize(&Mesh::cuboid([0.0; 3], [1.0; 3]), g);
        assert!(s.iter().all(|&x| x), "all centres lie strictly inside");
        // Side faces through centre columns, corners on centres: the perturbation
        // p + (ε, ε²) puts columns on the low faces inside and on the high faces outside.
        let s = voxelize(&Mesh::cuboid([0.15, 0.15, 0.0], [0.55, 0.55, 1.0]), g);
        for k in 0..10 {
            for j in 0..10 {
                for i in 0..10 {
                    let inside = (1..=4).contains(&i) && (1..=4).contains(&j);
                    assert_eq!(s[g.voxel_index(i, j, k)], inside, "element {i} {j} {k}");
                }
            }
        }
    }

    #[test]
    fn nested_and_flipped_bodies_follow_winding() {
        // Two disjoint boxes, one with inverted orientation (a cavity), none overlapping.
        let mut m = Mesh::cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        let mut hole = Mesh::cuboid([0.3, 0.3, 0.3], [0.7, 0.7, 0.7]);
        for t in &mut hole.triangles {
            t.swap(1, 2);
        }
        m.append(&hole);
        let g = tenths();
        let s = voxelize(&m, g);
        let count = s.iter().filter(|&&x| x).count();
        assert_eq!(count, 1000 - 64);
        assert!(!s[g.voxel_index(5, 5, 5)]);
        assert!(s[g.voxel_index(0, 0, 0)]);
    }
}
