//! Exact region shapes and their triangle meshes: boxes, cylinders, rounded blocks (a box
//! whose four vertical edges are rounded), and closed meshes from a file.
//!
//! A shape is meshed within a chord tolerance, on the side the caller asks for: `Fit::Inner`
//! puts every vertex on the exact surface, so the mesh lies inside the exact shape (a body:
//! no material outside it); `Fit::Outer` puts every edge midpoint of a round outline on the
//! exact circle's tangents, so the mesh contains the exact shape (a void: no material in the
//! exact bore; a solid: every point of the exact solid is material). Either way the mesh is
//! within the tolerance of the exact surface, closed, outward, and free of self-intersection
//! (convex outlines, fan caps from the centre).
//!
//! `offset` is the exact parallel shape at signed distance `d` (outward for d > 0) for the
//! analytic shapes; a mesh shape has no exact one. `offset_mesh` meshes the offset of any
//! shape within a tolerance on a chosen side: the analytic offset meshed, or for a mesh
//! shape `body::offset` (a distance-field contour proven to lie in the tolerance band).

use crate::mesh::Mesh;
use crate::mesh::{cross, sub};

/// Which side of the exact surface a mesh may deviate to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fit {
    /// The mesh lies inside the exact shape (vertices on the surface).
    Inner,
    /// The mesh contains the exact shape (round outlines circumscribed).
    Outer,
}

/// A region's exact shape, in the grid's frame (mm).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Box {
        lo: [f64; 3],
        hi: [f64; 3],
    },
    /// Axis from `a` to `b`, radius `r`, flat ends.
    Cylinder {
        a: [f64; 3],
        b: [f64; 3],
        r: f64,
    },
    /// The box `[lo, hi]` with its four edges parallel to z rounded to radius `r`
    /// (0 ≤ r ≤ half the smaller of its x and y extents).
    RoundedBox {
        lo: [f64; 3],
        hi: [f64; 3],
        r: f64,
    },
    /// A closed, outward mesh (checked by `check::check_body`).
    Mesh(Mesh),
}

/// Sides of a polygon approximating a circle of radius `r` within chord error `tol`
/// (the sagitta r·(1 − cos(π/n)) ≤ tol), a multiple of 4 and at least 8.
pub fn circle_sides(r: f64, tol: f64) -> usize {
    if r.is_nan() || tol.is_nan() || r <= 0.0 || tol <= 0.0 {
        return 8;
    }
    let x = (1.0 - tol / r).clamp(-1.0, 1.0);
    let n = (std::f64::consts::PI / x.acos()).ceil();
    let n = if n.is_finite() { n as usize } else { 4096 };
    n.clamp(8, 4096).div_ceil(4) * 4
}

/// Vertex radius of an n-gon for a circle of radius r on the given side.
fn vertex_radius(r: f64, n: usize, fit: Fit) -> f64 {
    match fit {
        Fit::Inner => r,
        Fit::Outer => r / (std::f64::consts::PI / n as f64).cos(),
    }
}

/// A prism over a convex, counter-clockwise outline in a local frame: `frame(x, y, h)` maps
/// outline point (x, y) at height h ∈ {0, 1} to the world. Caps are fans from the outline's
/// centroid; the side quads split on one diagonal.
fn prism(outline: &[[f64; 2]], frame: &dyn Fn(f64, f64, f64) -> [f64; 3]) -> Mesh {
    let n = outline.len();
    let mut m = Mesh::new();
    let c = outline
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    let c = [c[0] / n as f64, c[1] / n as f64];
    for h in [0.0, 1.0] {
        for p in outline {
            m.positions.push(frame(p[0], p[1], h));
        }
    }
    let (c0, c1) = (2 * n as u32, 2 * n as u32 + 1);
    m.positions.push(frame(c[0], c[1], 0.0));
    m.positions.push(frame(c[0], c[1], 1.0));
    for i in 0..n as u32 {
        let j = (i + 1) % n as u32;
        let (b0, b1, t0, t1) = (i, j, i + n as u32, j + n as u32);
        m.triangles.push([c0, b1, b0]);
        m.triangles.push([c1, t0, t1]);
        m.triangles.push([b0, b1, t1]);
        m.triangles.push([b0, t1, t0]);
    }
    m
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// An orthonormal pair perpendicular to the unit vector `w`, with (u, v, w) right-handed.
pub fn frame_of(w: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let helper = if w[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = unit(cross(helper, w));
    let v = cross(w, u);
    (u, v)
}

/// Counter-clockwise outline of the rectangle [x0, x1]×[y0, y1] with corners rounded to r
/// (r = 0: the plain rectangle), arcs meshed within `tol` on the `fit` side.
fn rounded_rect(x0: f64, x1: f64, y0: f64, y1: f64, r: f64, tol: f64, fit: Fit) -> Vec<[f64; 2]> {
    if r <= 0.0 {
        return vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    }
    let n = circle_sides(r, tol);
    let q = n / 4;
    let rv = vertex_radius(r, n, fit);
    let centres = [
        [x1 - r, y0 + r],
        [x1 - r, y1 - r],
        [x0 + r, y1 - r],
        [x0 + r, y0 + r],
    ];
    let mut out = Vec::new();
    for (c, cen) in centres.iter().enumerate() {
        // Corner c spans angles from (c·90° − 90°) to c·90°.
        let a0 = (c as f64 - 1.0) * std::f64::consts::FRAC_PI_2;
        let step = std::f64::consts::FRAC_PI_2 / q as f64;
        match fit {
            Fit::Inner => {
                for k in 0..=q {
                    let a = a0 + k as f64 * step;
                    out.push([cen[0] + r * a.cos(), cen[1] + r * a.sin()]);
                }
            }
            Fit::Outer => {
                // Tangent points at the arc ends, circumscribed vertices between.
                out.push([cen[0] + r * a0.cos(), cen[1] + r * a0.sin()]);
                for k in 0..q {
                    let a = a0 + (k as f64 + 0.5) * step;
                    out.push([cen[0] + rv * a.cos(), cen[1] + rv * a.sin()]);
                }
                let a1 = a0 + std::f64::consts::FRAC_PI_2;
                out.push([cen[0] + r * a1.cos(), cen[1] + r * a1.sin()]);
            }
        }
    }
    // Where r fills a whole side the arc ends of two corners coincide: drop repeats.
    out.dedup_by(|a, b| a == b);
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

impl Shape {
    /// The closed outward mesh of the shape within `tol` on the `fit` side.
    pub fn mesh(&self, tol: f64, fit: Fit) -> Mesh {
        match self {
            Shape::Box { lo, hi } => Mesh::cuboid(*lo, *hi),
            Shape::RoundedBox { lo, hi, r } => {
                let outline = rounded_rect(lo[0], hi[0], lo[1], hi[1], *r, tol, fit);
                let (z0, z1) = (lo[2], hi[2]);
                prism(&outline, &|x, y, h| [x, y, if h == 0.0 { z0 } else { z1 }])
            }
            Shape::Cylinder { a, b, r } => {
                let n = circle_sides(*r, tol);
                let rv = vertex_radius(*r, n, fit);
                let w = unit(sub(*b, *a));
                let (u, v) = frame_of(w);
                let outline: Vec<[f64; 2]> = (0..n)
                    .map(|k| {
                        let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                        [rv * t.cos(), rv * t.sin()]
                    })
                    .collect();
                let (a, b) = (*a, *b);
                prism(&outline, &|x, y, h| {
                    let base = if h == 0.0 { a } else { b };
                    std::array::from_fn(|k| base[k] + x * u[k] + y * v[k])
                })
            }
            Shape::Mesh(m) => m.clone(),
        }
    }

    /// The mesh of the parallel shape at signed distance `d` (outward for d > 0), within
    /// `tol` on the `fit` side of the exact offset surface; an error says why there is
    /// none (empty offset, or too fine a grid for a mesh shape).
    pub fn offset_mesh(&self, d: f64, tol: f64, fit: Fit) -> Result<Mesh, String> {
        match self {
            Shape::Mesh(m) => super::offset::offset(m, d, tol, fit).map_err(|e| e.to_string()),
            _ => self
                .offset(d)
                .map(|s| s.mesh(tol, fit))
                .ok_or_else(|| "the offset surface is empty".to_string()),
        }
    }

    /// `offset_mesh`, given (for a mesh shape) its offset `from` by a larger |d| on the same
    /// side: moved up from it when that is proven in the band (`offset::shallower`), else
    /// meshed anew.
    pub fn offset_mesh_from(
        &self,
        from: Option<&Mesh>,
        d: f64,
        tol: f64,
        fit: Fit,
    ) -> Result<Mesh, String> {
        match (self, from) {
            (Shape::Mesh(m), Some(f)) => match super::offset::shallower(m, f, d, tol, fit) {
                Some(moved) => Ok(moved),
                None => self.offset_mesh(d, tol, fit),
            },
            _ => self.offset_mesh(d, tol, fit),
        }
    }

    /// The exact parallel shape at signed distance `d` (outward for d > 0), or `None` when
    /// it is empty or not analytic (a mesh: see `offset_mesh`).
    pub fn offset(&self, d: f64) -> Option<Shape> {
        let grow = |lo: &[f64; 3], hi: &[f64; 3]| {
            let lo = lo.map(|x| x - d);
            let hi = hi.map(|x| x + d);
            (0..3).all(|k| lo[k] < hi[k]).then_some((lo, hi))
        };
        match self {
            Shape::Box { lo, hi } => grow(lo, hi).map(|(lo, hi)| Shape::Box { lo, hi }),
            Shape::RoundedBox { lo, hi, r } => grow(lo, hi).map(|(lo, hi)| Shape::RoundedBox {
                lo,
                hi,
                r: (r + d).max(0.0),
            }),
            Shape::Cylinder { a, b, r } => {
                let w = unit(sub(*b, *a));
                let len = sub(*b, *a);
                let len = (len[0] * len[0] + len[1] * len[1] + len[2] * len[2]).sqrt();
                (r + d > 0.0 && len + 2.0 * d > 0.0).then(|| Shape::Cylinder {
                    a: std::array::from_fn(|k| a[k] - d * w[k]),
                    b: std::array::from_fn(|k| b[k] + d * w[k]),
                    r: r + d,
                })
            }
            Shape::Mesh(_) => None,
        }
    }

    /// Whether `p` lies inside the exact shape (closed), for the analytic shapes; `None`
    /// for a mesh (use `winding::InsideTest`).
    pub fn contains(&self, p: [f64; 3], slack: f64) -> Option<bool> {
        match self {
            Shape::Box { lo, hi } => {
                Some((0..3).all(|k| p[k] >= lo[k] - slack && p[k] <= hi[k] + slack))
            }
            Shape::RoundedBox { lo, hi, r } => {
                if !(p[2] >= lo[2] - slack && p[2] <= hi[2] + slack) {
                    return Some(false);
                }
                let cx = p[0].clamp(lo[0] + r, hi[0] - r);
                let cy = p[1].clamp(lo[1] + r, hi[1] - r);
                let (dx, dy) = (p[0] - cx, p[1] - cy);
                Some((dx * dx + dy * dy).sqrt() <= r + slack)
            }
            Shape::Cylinder { .. } => {
                let (t, rho, len, r) = self.cylinder_coords(p)?;
                Some(t >= -slack && t <= len + slack && rho <= r + slack)
            }
            Shape::Mesh(_) => None,
        }
    }

    /// For a cylinder: (axial position from `a`, distance from the axis, length, radius).
    pub fn cylinder_coords(&self, p: [f64; 3]) -> Option<(f64, f64, f64, f64)> {
        let Shape::Cylinder { a, b, r } = self else {
            return None;
        };
        let ab = sub(*b, *a);
        let len = (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]).sqrt();
        let w = ab.map(|x| x / len);
        let ap = sub(p, *a);
        let t = ap[0] * w[0] + ap[1] * w[1] + ap[2] * w[2];
        let radial: [f64; 3] = std::array::from_fn(|k| ap[k] - t * w[k]);
        let rho = (radial[0] * radial[0] + radial[1] * radial[1] + radial[2] * radial[2]).sqrt();
        Some((t, rho, len, *r))
    }
}
