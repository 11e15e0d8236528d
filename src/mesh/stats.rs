//! The measures a report gives of a mesh: LANGUAGE.md §3's `mesh` object, one type for
//! the build report and the verifier's report alike.

use super::{cross, norm, sub, Mesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Counts, volume, area and bounding box of a mesh (field names are the report's keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshStats {
    pub vertices: usize,
    pub triangles: usize,
    pub volume_mm3: f64,
    pub area_mm2: f64,
    pub bbox_mm: [[f64; 3]; 2],
}

impl MeshStats {
    /// The measures of `mesh` as it is, summed in triangle order.
    pub fn of(mesh: &Mesh) -> Self {
        MeshStats {
            vertices: mesh.positions.len(),
            triangles: mesh.triangles.len(),
            volume_mm3: mesh.signed_volume(),
            area_mm2: mesh.area(),
            bbox_mm: mesh.bbox().unwrap_or([[0.0; 3]; 2]),
        }
    }
}

/// Triangles per block of [`area_in_blocks`].
const AREA_BLOCK: usize = 4096;

/// Total area, summed in parallel over fixed blocks of triangles and then over the blocks
/// in order: the same bits for any thread count (not the same bits as `Mesh::area`'s
/// single running sum, which the build report keeps).
pub fn area_in_blocks(mesh: &Mesh) -> f64 {
    let parts: Vec<f64> = mesh
        .triangles
        .par_chunks(AREA_BLOCK)
        .enumerate()
        .map(|(c, tris)| {
            (0..tris.len())
                .map(|t| {
                    let [a, b, cc] = mesh.triangle_points(c * AREA_BLOCK + t);
                    0.5 * norm(cross(sub(b, a), sub(cc, a)))
                })
                .sum::<f64>()
        })
        .collect();
    parts.iter().sum::<f64>()
}
