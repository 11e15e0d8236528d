//! Degenerate triangles.
//!
//! **Invariant:** every triangle has three distinct vertices that are not collinear, i.e.
//! a non-zero area, decided exactly (all three coordinate-plane projections collinear by
//! `orient2d`, which happens exactly when the 3D points are collinear). A sliver of area
//! 1e-20 is not degenerate; one of area zero is. Degenerate triangles have no normal and no
//! well-defined side, so the self-intersection test leaves them out.

use crate::mesh::Mesh;
use crate::verify::exact::is_collinear;
use rayon::prelude::*;

pub struct Degenerate {
    /// Triangles with a repeated vertex index (after welding), ascending.
    pub repeated_index: Vec<u32>,
    /// Triangles with three distinct but collinear vertices, ascending.
    pub zero_area: Vec<u32>,
}

impl Degenerate {
    pub fn check(mesh: &Mesh) -> Self {
        let repeated_index = (0..mesh.triangles.len() as u32)
            .filter(|&t| {
                let [a, b, c] = mesh.triangles[t as usize];
                a == b || b == c || c == a
            })
            .collect::<Vec<_>>();
        let zero_area = (0..mesh.triangles.len() as u32)
            .into_par_iter()
            .filter(|&t| {
                let [a, b, c] = mesh.triangles[t as usize];
                if a == b || b == c || c == a {
                    return false;
                }
                let [p, q, r] = mesh.triangle_points(t as usize);
                is_collinear(p, q, r)
            })
            .collect::<Vec<_>>();
        Degenerate {
            repeated_index,
            zero_area,
        }
    }

    pub fn count(&self) -> usize {
        self.repeated_index.len() + self.zero_area.len()
    }

    /// Per triangle: is it degenerate?
    pub fn mask(&self, n: usize) -> Vec<bool> {
        let mut m = vec![false; n];
        for &t in self.repeated_index.iter().chain(&self.zero_area) {
            m[t as usize] = true;
        }
        m
    }
}
