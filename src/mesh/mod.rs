//! The indexed triangle mesh shared by the whole project, and its exact measures.
//!
//! Positions are f64 millimetres; triangles index into them, counter-clockwise seen from
//! outside (outward normals by the right-hand rule). Readers and writers for mesh files
//! live in `io`; they produce or consume bytes, and the driver does the file I/O.

pub mod io;
pub mod weld;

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

    pub fn triangle_points(&self, t: usize) -> [[f64; 3]; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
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
