//! DFAM: build volume.
//!
//! **Invariant:** the part's axis-aligned bounding box fits in the printer's build volume
//! `[lx, ly, lz]` as the part is placed (no rotation is tried: the build direction fixes
//! the orientation).

pub struct BuildVolume {
    pub extent: [f64; 3],
    pub limit: [f64; 3],
}

impl BuildVolume {
    pub fn check(bbox: [[f64; 3]; 2], limit: [f64; 3]) -> Self {
        BuildVolume {
            extent: [0, 1, 2].map(|k| bbox[1][k] - bbox[0][k]),
            limit,
        }
    }
    pub fn passed(&self) -> bool {
        (0..3).all(|k| self.extent[k] <= self.limit[k])
    }
    pub fn detail(&self) -> String {
        format!(
            "part is {:.3} x {:.3} x {:.3} mm; build volume is {:.3} x {:.3} x {:.3} mm",
            self.extent[0],
            self.extent[1],
            self.extent[2],
            self.limit[0],
            self.limit[1],
            self.limit[2]
        )
    }
}
