//! DFAM: overhangs.
//!
//! **Invariant:** no downward-facing surface makes a smaller angle with the build plate than
//! `self_supporting_angle`, except where it lies on the plate. A triangle with outward unit
//! normal n and build direction d faces down when n·d < 0; its angle with the plate is
//! acos(−n·d) (0° for a face looking straight down, 90° for a wall). Triangles whose three
//! vertices all lie on the lowest level along d rest on the plate and need no support.
//! Meaningful only for an outward-oriented mesh (the normals must point out).

use crate::mesh::{cross, dot, norm, sub, Mesh};
use rayon::prelude::*;

pub struct Overhang {
    /// Triangles that need support, ascending.
    pub triangles: Vec<u32>,
    /// Their total area, mm².
    pub area: f64,
    /// The smallest angle with the plate among them, degrees.
    pub worst_deg: f64,
    pub limit_deg: f64,
}

impl Overhang {
    pub fn check(mesh: &Mesh, build_direction: [f64; 3], self_supporting: f64) -> Self {
        let height = |p: [f64; 3]| dot(p, build_direction);
        let floor = mesh
            .triangles
            .iter()
            .flatten()
            .map(|&v| height(mesh.positions[v as usize]))
            .fold(f64::INFINITY, f64::min);
        let found: Vec<(u32, f64, f64)> = (0..mesh.triangles.len() as u32)
            .into_par_iter()
            .filter_map(|t| {
                let [a, b, c] = mesh.triangle_points(t as usize);
                let n = cross(sub(b, a), sub(c, a));
                let len = norm(n);
                if len == 0.0 {
                    return None;
                }
                let down = -dot(n, build_direction) / len;
                if down <= 0.0 || [a, b, c].iter().all(|&p| height(p) == floor) {
                    return None;
                }
                let angle = down.clamp(-1.0, 1.0).acos();
                (angle < self_supporting).then_some((t, 0.5 * len, angle.to_degrees()))
            })
            .collect();
        Overhang {
            triangles: found.iter().map(|f| f.0).collect(),
            area: found.iter().map(|f| f.1).sum(),
            worst_deg: found.iter().map(|f| f.2).fold(f64::INFINITY, f64::min),
            limit_deg: self_supporting.to_degrees(),
        }
    }
    pub fn passed(&self) -> bool {
        self.triangles.is_empty()
    }
    pub fn detail(&self) -> String {
        if self.passed() {
            format!(
                "no downward-facing surface is flatter than {:.1} deg off the plate",
                self.limit_deg
            )
        } else {
            format!(
                "{} triangles ({:.4} mm2) face down at less than {:.1} deg to the plate (flattest {:.1} deg); they need support",
                self.triangles.len(),
                self.area,
                self.limit_deg,
                self.worst_deg
            )
        }
    }
}
