//! The exact inside test of a point against a closed, oriented triangle mesh: the winding
//! number along a ray in +x, decided with exact predicates only.
//!
//! The ray from `p` in +x meets a triangle when the triangle's projection on the y-z plane
//! contains `(p.y, p.z)` and its plane lies at x > p.x. Ties — the ray through an edge or a
//! vertex of the projection — are broken by simulation of simplicity: the ray starts at
//! `q = (p.y + ε, p.z + ε²)` for an infinitesimal ε, so every `orient2d(a, b, q)` that is
//! zero at `p` takes the sign of its first non-zero ε-coefficient, `−(b.z − a.z)` then
//! `b.y − a.y` (exact float comparisons). The perturbed ray meets no edge, so every crossing
//! is counted once; triangles seen edge-on (zero projected area) are never met. A crossing
//! adds the sign of the triangle's projected orientation (the x component of its normal):
//! +1 leaving an outward mesh, −1 entering. A point on the plane of a triangle whose
//! projection holds the perturbed point is ON the surface and is reported as such; a point
//! on the surface where every triangle is seen edge-on (a face parallel to x) takes the
//! side of its perturbation instead — callers that care measure distance to the surface.
//!
//! Invariant: for a closed, consistently oriented, outward mesh the winding number is 1 at
//! every point strictly inside and 0 at every point strictly outside, with no tolerance.
//! Triangles are bucketed by their y-z box into a uniform grid, so a query reads only the
//! triangles over its bucket.

use crate::mesh::Mesh;
use crate::verify::exact::orient3d;
use robust::Coord;
use std::cmp::Ordering;

/// Where a point is relative to a closed surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Inside,
    Outside,
    /// On a triangle (closed), exactly.
    Surface,
}

/// A closed mesh prepared for inside tests.
#[derive(Clone, Debug)]
pub struct InsideTest {
    mesh: Mesh,
    /// y-z bucket grid: origin, bucket size, counts.
    lo: [f64; 2],
    size: [f64; 2],
    n: [usize; 2],
    /// Triangles per bucket (CSR).
    start: Vec<u32>,
    tris: Vec<u32>,
}

fn orient2d_yz(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Ordering {
    robust::orient2d(
        Coord { x: a[1], y: a[2] },
        Coord { x: b[1], y: b[2] },
        Coord { x: c[1], y: c[2] },
    )
    .partial_cmp(&0.0)
    .unwrap_or(Ordering::Equal)
}

/// `orient2d(a, b, q)` on the y-z projection with `q` the perturbed `p` (never Equal unless
/// `a` and `b` project to the same point).
fn perturbed(a: [f64; 3], b: [f64; 3], p: [f64; 3]) -> Ordering {
    match orient2d_yz(a, b, p) {
        Ordering::Equal => match b[2].partial_cmp(&a[2]) {
            Some(Ordering::Greater) => Ordering::Less,
            Some(Ordering::Less) => Ordering::Greater,
            _ => b[1].partial_cmp(&a[1]).unwrap_or(Ordering::Equal),
        },
        s => s,
    }
}

impl InsideTest {
    /// Prepare `mesh` (not checked here: see `check::check_body`).
    pub fn new(mesh: &Mesh) -> InsideTest {
        let m = mesh.clone();
        let nt = m.triangles.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &m.positions {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a + 1]);
                hi[a] = hi[a].max(p[a + 1]);
            }
        }
        if nt == 0 || !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
            return InsideTest {
                mesh: m,
                lo: [0.0; 2],
                size: [1.0; 2],
                n: [1, 1],
                start: vec![0, 0],
                tris: Vec::new(),
            };
        }
        let side = (nt as f64).sqrt().ceil().clamp(1.0, 1024.0) as usize;
        let n = [side, side];
        let size = [
            ((hi[0] - lo[0]) / side as f64).max(f64::MIN_POSITIVE),
            ((hi[1] - lo[1]) / side as f64).max(f64::MIN_POSITIVE),
        ];
        let mut t = InsideTest {
            mesh: m,
            lo,
            size,
            n,
            start: Vec::new(),
            tris: Vec::new(),
        };
        let ranges: Vec<[usize; 4]> = (0..nt)
            .map(|i| {
                let pts = t.mesh.triangle_points(i);
                let mut b = [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ];
                for p in pts {
                    b[0] = b[0].min(p[1]);
                    b[1] = b[1].min(p[2]);
                    b[2] = b[2].max(p[1]);
                    b[3] = b[3].max(p[2]);
                }
                let (i0, j0) = t.bucket(b[0], b[1]);
                let (i1, j1) = t.bucket(b[2], b[3]);
                [i0, j0, i1, j1]
            })
            .collect();
        let mut count = vec![0u32; n[0] * n[1] + 1];
        for r in &ranges {
            for j in r[1]..=r[3] {
                for i in r[0]..=r[2] {
                    count[i + n[0] * j + 1] += 1;
                }
            }
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut tris = vec![0u32; count[n[0] * n[1]] as usize];
        for (ti, r) in ranges.iter().enumerate() {
            for j in r[1]..=r[3] {
                for i in r[0]..=r[2] {
                    let b = i + n[0] * j;
                    tris[fill[b] as usize] = ti as u32;
                    fill[b] += 1;
                }
            }
        }
        t.start = count;
        t.tris = tris;
        t
    }

    /// The bucket holding (y, z), clamped to the grid (a point outside the grid's y-z box
    /// still gets a bucket; its triangles are then only candidates and tested exactly).
    fn bucket(&self, y: f64, z: f64) -> (usize, usize) {
        let f = |v: f64, a: usize| {
            let x = ((v - self.lo[a]) / self.size[a]).floor();
            if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize).min(self.n[a] - 1)
            }
        };
        (f(y, 0), f(z, 1))
    }

    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The winding number of the surface around `p`, or `None` when `p` is on it.
    pub fn winding(&self, p: [f64; 3]) -> Option<i64> {
        if self.tris.is_empty() {
            return Some(0);
        }
        let (i, j) = self.bucket(p[1], p[2]);
        let b = i + self.n[0] * j;
        let mut w = 0i64;
        for &t in &self.tris[self.start[b] as usize..self.start[b + 1] as usize] {
            let [a, bb, c] = self.mesh.triangle_points(t as usize);
            // Quick reject on the y-z box (exact comparisons: the box test is exact).
            let ymin = a[1].min(bb[1]).min(c[1]);
            let ymax = a[1].max(bb[1]).max(c[1]);
            let zmin = a[2].min(bb[2]).min(c[2]);
            let zmax = a[2].max(bb[2]).max(c[2]);
            if p[1] < ymin || p[1] > ymax || p[2] < zmin || p[2] > zmax {
                continue;
            }
            if a[0].max(bb[0]).max(c[0]) < p[0] {
                continue;
            }
            let s = orient2d_yz(a, bb, c);
            if s == Ordering::Equal {
                continue;
            }
            if perturbed(a, bb, p) != s || perturbed(bb, c, p) != s || perturbed(c, a, p) != s {
                continue;
            }
            // The perturbed ray crosses the triangle's projection; where is the plane?
            match orient3d(a, bb, c, p) {
                Ordering::Equal => return None,
                o if o == s => w += if s == Ordering::Greater { 1 } else { -1 },
                _ => {}
            }
        }
        Some(w)
    }

    pub fn side(&self, p: [f64; 3]) -> Side {
        match self.winding(p) {
            None => Side::Surface,
            Some(0) => Side::Outside,
            Some(_) => Side::Inside,
        }
    }
}
