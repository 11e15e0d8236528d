//! Duplicate triangles.
//!
//! **Invariant:** no two triangles use the same three vertices (in any order or winding).
//! A doubled triangle is an infinitely thin sliver of volume, or a face counted twice.

use crate::mesh::Mesh;
use rayon::prelude::*;

pub struct Duplicates {
    /// Each extra copy as `(first triangle, copy)`, ordered by the first.
    pub copies: Vec<(u32, u32)>,
}

impl Duplicates {
    pub fn check(mesh: &Mesh) -> Self {
        let mut keys: Vec<([u32; 3], u32)> = mesh
            .triangles
            .par_iter()
            .enumerate()
            .map(|(t, tri)| {
                let mut k = *tri;
                k.sort_unstable();
                (k, t as u32)
            })
            .collect();
        keys.par_sort_unstable();
        let mut copies = Vec::new();
        let mut i = 0;
        while i < keys.len() {
            let mut j = i + 1;
            while j < keys.len() && keys[j].0 == keys[i].0 {
                copies.push((keys[i].1, keys[j].1));
                j += 1;
            }
            i = j;
        }
        copies.sort_unstable();
        Duplicates { copies }
    }
}
