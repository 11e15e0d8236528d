//! DFAM: strut diameters (LANGUAGE.md `dfam.min_strut_diameter`, `max_strut_diameter`).
//!
//! **Invariant:** every beam of the skeleton is at least `min_strut_diameter` thick at its
//! thinner end and at most `max_strut_diameter` at its thicker end (twice its end radii).
//! Needs the skeleton: a bare mesh has no strut to measure, and the limits are then listed
//! in `details.dfam_not_checked`.

use crate::verify::struts::{Struts, NONE};
use crate::verify::{limit_text, Place, PLACES};

pub struct StrutDiameters {
    /// `(diameter, beam)` of the thinnest and of the thickest beam.
    pub thinnest: Option<(f64, u32)>,
    pub thickest: Option<(f64, u32)>,
    /// Beams outside the limit, worst first, as `(diameter, beam)`.
    pub outside: Vec<(f64, u32)>,
    pub limit: f64,
    /// Whether the limit is a minimum.
    pub minimum: bool,
    places: Vec<Place>,
}

impl StrutDiameters {
    /// `minimum`: check `limit` as `min_strut_diameter` (else as `max_strut_diameter`).
    pub fn check(st: &Struts, limit: f64, minimum: bool) -> Self {
        let sk = st.skeleton;
        let valid = || (0..sk.beams.len() as u32).filter(|&i| st.strut_of[i as usize] != NONE);
        let thin = |i: u32| 2.0 * sk.beams[i as usize].r1.min(sk.beams[i as usize].r2);
        let thick = |i: u32| 2.0 * sk.beams[i as usize].r1.max(sk.beams[i as usize].r2);
        let by = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let thinnest = valid().map(|i| (thin(i), i)).min_by(by);
        let thickest = valid()
            .map(|i| (thick(i), i))
            .min_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut outside: Vec<(f64, u32)> = if minimum {
            valid()
                .map(|i| (thin(i), i))
                .filter(|x| x.0 < limit)
                .collect()
        } else {
            valid()
                .map(|i| (thick(i), i))
                .filter(|x| x.0 > limit)
                .collect()
        };
        if minimum {
            outside.sort_by(by);
        } else {
            outside.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        }
        let places = outside
            .iter()
            .take(PLACES)
            .map(|&(d, i)| {
                let (p, q, _, _) = st.beam(i);
                Place {
                    what: "strut",
                    at: [0, 1, 2].map(|k| 0.5 * (p[k] + q[k])),
                    points: vec![p, q],
                    triangles: Vec::new(),
                    value: Some(d),
                }
            })
            .collect();
        StrutDiameters {
            thinnest,
            thickest,
            outside,
            limit,
            minimum,
            places,
        }
    }

    pub fn passed(&self) -> bool {
        self.outside.is_empty()
    }

    pub fn detail(&self) -> String {
        let (word, worst) = if self.minimum {
            ("thinnest", self.thinnest)
        } else {
            ("thickest", self.thickest)
        };
        let mut s = match worst {
            Some((d, _)) => format!(
                "{word} strut {d:.4} mm, limit {} mm",
                limit_text(self.limit)
            ),
            None => format!("no strut, limit {} mm", limit_text(self.limit)),
        };
        if !self.passed() {
            s.push_str(&format!(
                "; {} beams are {} than the limit",
                self.outside.len(),
                if self.minimum { "thinner" } else { "thicker" }
            ));
        }
        s
    }

    pub fn places(&self) -> Vec<Place> {
        self.places.clone()
    }
}
