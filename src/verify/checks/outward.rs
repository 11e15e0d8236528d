//! Outward orientation.
//!
//! **Invariant:** a watertight, consistently oriented mesh encloses positive signed volume
//! (divergence theorem), i.e. its normals point out of the solid. The volume is summed
//! about the bounding box centre (less cancellation than about the origin for parts far
//! from it) in fixed blocks added in order, so it does not depend on the thread count.

use crate::mesh::{cross, dot, sub, Mesh};
use rayon::prelude::*;

/// Triangles per block of the volume sum; fixed so the summation order is too.
const BLOCK: usize = 4096;

pub struct Outward {
    pub signed_volume: f64,
}

impl Outward {
    pub fn check(mesh: &Mesh) -> Self {
        let o = match mesh.bbox() {
            Some([lo, hi]) => [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])),
            None => [0.0; 3],
        };
        let partial: Vec<f64> = mesh
            .triangles
            .par_chunks(BLOCK)
            .enumerate()
            .map(|(c, tris)| {
                let mut s = 0.0;
                for t in 0..tris.len() {
                    let [a, b, cc] = mesh.triangle_points(c * BLOCK + t);
                    s += dot(sub(a, o), cross(sub(b, o), sub(cc, o)));
                }
                s
            })
            .collect();
        Outward {
            signed_volume: partial.iter().sum::<f64>() / 6.0,
        }
    }
}
