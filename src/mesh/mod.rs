//! The indexed triangle mesh shared by the whole project, and its exact measures.
//!
//! Positions are f64 millimetres; triangles index into them, counter-clockwise seen from
//! outside (outward normals by the right-hand rule). Readers and writers for mesh files
//! live in `io`; they produce or consume bytes, and the driver does the file I/O.

pub mod io;
pub mod skeleton;
pub mod stats;
pub mod weld;

pub use stats::MeshStats;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn new() -> Self {
        Mesh::default()
    }

    /// The axis-aligned box [lo, hi] as 8 vertices (vertex `i` takes `hi` on axis `a` when
    /// bit `a` of `i` is set) and 12 outward triangles.
    pub fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> Mesh {
        let positions = (0..8)
            .map(|i| std::array::from_fn(|a| if i >> a & 1 == 0 { lo[a] } else { hi[a] }))
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = lo
            [4, 5, 7, 6], // z = hi
            [0, 1, 5, 4], // y = lo
            [2, 6, 7, 3], // y = hi
            [0, 4, 6, 2], // x = lo
            [1, 3, 7, 5], // x = hi
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        Mesh {
            positions,
            triangles,
        }
    }

    /// Every coordinate rounded to the nearest f32 (ties to even), kept as f64: the
    /// vertices a binary STL stores, exactly. Idempotent, and the same bits on every
    /// machine. Vertices that come to coincide are merged (`weld`, first-use order), so a
    /// welded mesh stays welded; triangles are kept as they are, even those that rounding
    /// made degenerate (the verifier counts them). Returns how many coordinates moved.
    pub fn round_to_f32(&mut self) -> usize {
        let mut moved = 0;
        for x in self.positions.iter_mut().flatten() {
            let r = *x as f32 as f64;
            if r.to_bits() != x.to_bits() {
                moved += 1;
                *x = r;
            }
        }
        if moved > 0 {
            if let std::borrow::Cow::Owned(w) = weld::weld_cow(self) {
                *self = w;
            }
        }
        moved
    }

    pub fn triangle_points(&self, t: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// The unit normal of triangle `t` by the right-hand rule (zero for a degenerate one).
    pub fn unit_normal(&self, t: usize) -> [f64; 3] {
        let [a, b, c] = self.triangle_points(t);
        let n = cross(sub(b, a), sub(c, a));
        let l = norm(n);
        if l > 0.0 {
            n.map(|x| x / l)
        } else {
            [0.0; 3]
        }
    }

    /// Signed volume by the divergence theorem (positive for a closed, outward mesh).
    /// Summed in triangle order, so the result is deterministic.
    pub fn signed_volume(&self) -> f64 {
        let mut v = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle_points(t);
            v += dot(a, cross(b, c));
        }
        v / 6.0
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle_points(t);
                0.5 * norm(cross(sub(b, a), sub(c, a)))
            })
            .sum()
    }

    /// Axis-aligned bounding box `[min, max]` of the vertices that triangles use; `None` for
    /// a mesh with no triangle.
    pub fn bbox(&self) -> Option<[[f64; 3]; 2]> {
        let mut it = self.triangles.iter().flatten();
        let first = self.positions[*it.next()? as usize];
        let mut lo = first;
        let mut hi = first;
        for &i in it {
            let p = self.positions[i as usize];
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some([lo, hi])
    }

    /// Append another mesh (its indices shifted).
    pub fn append(&mut self, other: &Mesh) {
        let off = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + off, t[1] + off, t[2] + off]),
        );
    }
}

/// Binary exponents (of the nonzero coordinates, `x = m·2^e` with 1 ≤ m < 2) inside which
/// the exact orientation predicates (`robust`'s orient2d/orient3d, used by the verifier
/// and the cuts) are exact: their products of up to three coordinate differences and the
/// expansions of those neither overflow (2^(3·320) is far below 2^1023) nor lose bits to
/// underflow (the smallest bit of such a product, 2^(3·(−270 − 52)), is above 2^−1022).
pub const PREDICATE_EXPONENTS: (i32, i32) = (-270, 320);

/// The smallest and largest binary exponent of the nonzero coordinates (subnormal ones
/// count as −1023), or `None` when every coordinate is zero.
pub fn exponent_range(positions: &[[f64; 3]]) -> Option<(i32, i32)> {
    let mut range: Option<(i32, i32)> = None;
    for x in positions.iter().flatten() {
        if *x == 0.0 {
            continue;
        }
        let e = ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023;
        range = Some(match range {
            None => (e, e),
            Some((lo, hi)) => (lo.min(e), hi.max(e)),
        });
    }
    range
}

/// The power of two `s` that brings every nonzero coordinate's exponent into
/// [`PREDICATE_EXPONENTS`] (0 when they already are); `Err` with the exponent range when
/// it spans more than that range, so that no exact scaling serves.
pub fn predicate_scale(positions: &[[f64; 3]]) -> Result<i32, (i32, i32)> {
    let (lo, hi) = PREDICATE_EXPONENTS;
    let Some((emin, emax)) = exponent_range(positions) else {
        return Ok(0);
    };
    if emin >= lo && emax <= hi {
        return Ok(0);
    }
    if emax - emin > hi - lo {
        return Err((emin, emax));
    }
    // Centre the range: both ends then land inside.
    Ok((lo + hi) / 2 - (emin + emax) / 2)
}

/// `positions` times 2^`s`: exact, for an `s` from [`predicate_scale`].
pub fn scaled_by_power_of_two(positions: &[[f64; 3]], s: i32) -> Vec<[f64; 3]> {
    // 2^s in two factors, so that each is a normal number for any |s| < 2046.
    let (a, b) = (s / 2, s - s / 2);
    let (fa, fb) = (2f64.powi(a), 2f64.powi(b));
    positions.iter().map(|p| p.map(|x| x * fa * fb)).collect()
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_tetra() -> Mesh {
        Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn tetra_volume_and_area() {
        let m = unit_tetra();
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
        let expect = 1.5 + 3f64.sqrt() / 2.0;
        assert!((m.area() - expect).abs() < 1e-14);
        assert_eq!(m.bbox(), Some([[0.0; 3], [1.0; 3]]));
    }
}
