//! The `dfam` block (design-for-AM limits, each optional), and the DFAM rule that needs
//! the cell stage's map from volume fraction to strut diameter, which the driver calls
//! with that map ([`check_dfam_against_map`]).
//!
//! Invariant: a limit the spec itself breaks is a compile error with labels on both the
//! breaking value and the limit; what only the finished mesh can show is left to `verify`.

use super::table::{
    self, BUILD_DIRECTION, BUILD_VOLUME, DRAINABLE, MAX_STRUT_DIAMETER, MIN_PORE,
    MIN_STRUT_DIAMETER, SELF_SUPPORTING_ANGLE,
};
use super::values::{num, Bound, Dim};
use super::{DesignSpans, Lowerer};
use crate::diag::{Diagnostic, Span};
use crate::ir::{Axis, Design, Dfam, Direction};
use crate::syntax::ast::{Block, ValueKind};

impl Lowerer {
    pub(super) fn dfam(&mut self, b: &Block) -> Option<Dfam> {
        let keys = self.keys(b, &[]);
        let mut ok = true;
        let mut d = Dfam::default();
        for key in table::key_names("dfam") {
            if let Some(v) = keys.get(key) {
                self.spans.dfam.insert(key, v.span);
            }
        }
        let mut limit =
            |s: &mut Self, key: &table::Key, slot: &mut Option<f64>| match s.optional(&keys, key) {
                Ok(x) => *slot = x,
                Err(()) => ok = false,
            };
        limit(self, &MIN_STRUT_DIAMETER, &mut d.min_strut_diameter);
        limit(self, &MAX_STRUT_DIAMETER, &mut d.max_strut_diameter);
        limit(self, &MIN_PORE, &mut d.min_pore);
        // Checked in degrees (the table's unit for angles), the unit people think of
        // build angles in.
        limit(self, &SELF_SUPPORTING_ANGLE, &mut d.self_supporting_angle);
        if let Some(v) = keys.get(BUILD_DIRECTION.name) {
            match &v.kind {
                ValueKind::Direction { positive, axis } => {
                    d.build_direction = Direction {
                        axis: match axis {
                            'x' => Axis::X,
                            'y' => Axis::Y,
                            _ => Axis::Z,
                        },
                        positive: *positive,
                    };
                }
                other => {
                    self.wrong_type(
                        v.span,
                        BUILD_DIRECTION.name,
                        "a direction (`+x`, `-x`, `+y`, `-y`, `+z`, `-z`)",
                        other.describe(),
                        "+z",
                    );
                    ok = false;
                }
            }
        }
        if let Some(v) = keys.get(BUILD_VOLUME.name) {
            match self.vec3(v, Dim::Length, BUILD_VOLUME.name) {
                Some(bv) if bv.iter().all(|x| *x > 0.0) => d.build_volume = Some(bv),
                Some(_) => {
                    self.in_range(
                        0.0,
                        v,
                        BUILD_VOLUME.name,
                        Bound::Open(0.0),
                        Bound::None,
                        "mm",
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        if let Some(v) = keys.get(DRAINABLE.name) {
            match self.word(v, DRAINABLE.name, &["true", "false"]) {
                Some(w) => d.drainable = w == "true",
                None => ok = false,
            }
        }
        if let (Some(lo), Some(hi)) = (d.min_strut_diameter, d.max_strut_diameter) {
            if lo > hi {
                // Both keys are set, so both spans were recorded above.
                let span = |k: &str| self.spans.dfam.get(k).copied().unwrap_or(keys.header);
                self.err(
                    Diagnostic::error(
                        "fgl::lower::min_above_max",
                        format!(
                            "`min_strut_diameter` ({} mm) is larger than `max_strut_diameter` ({} mm)",
                            num(lo),
                            num(hi)
                        ),
                    )
                    .with_label(span(MIN_STRUT_DIAMETER.name), "min")
                    .with_label(span(MAX_STRUT_DIAMETER.name), "max")
                    .with_help("no strut could satisfy both; swap them or relax one"),
                );
                ok = false;
            }
        }
        ok.then_some(d)
    }
}

/// The DFAM rule that needs the cell's map from volume fraction to strut diameter: a
/// grading whose smallest volume fraction maps to a strut thinner than
/// `min_strut_diameter` (or whose largest maps to one thicker than `max_strut_diameter`)
/// violates the limit before any geometry exists, so it is a compile error with labels on
/// both the grading value and the limit (LANGUAGE.md, `dfam`).
///
/// `diameter_of` maps a cell volume fraction to the strut diameter in mm for this design's
/// cell size; the cell stage provides it. Solid voxels get cells at the grading maximum, so
/// the maximum check covers them too.
pub fn check_dfam_against_map(
    design: &Design,
    spans: &DesignSpans,
    diameter_of: &dyn Fn(f64) -> f64,
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let (lo, hi) = design.lattice.grading.cell_fraction_range();
    let what = |span: Option<Span>| span.or(spans.grading).unwrap_or(spans.design);
    if let Some(limit) = design.dfam.min_strut_diameter {
        let d = diameter_of(lo);
        // A NaN from a broken map fails too, rather than passing silently.
        if d.is_nan() || d < limit {
            let mut diag = Diagnostic::error(
                "fgl::dfam::min_strut",
                format!(
                    "the grading's smallest volume fraction {} gives struts of {} mm, thinner than `min_strut_diameter` = {} mm",
                    num(lo),
                    num(d),
                    num(limit)
                ),
            )
            .with_label(what(spans.grading_min), format!("{} → {} mm struts", num(lo), num(d)))
            .with_help("raise the grading's minimum, lower `min_strut_diameter`, or use a larger voxel (bigger cells have thicker struts at the same volume fraction)");
            if let Some(sp) = spans.dfam.get("min_strut_diameter") {
                diag = diag.with_label(*sp, "the printer's thinnest strut");
            }
            out.push(diag);
        }
    }
    if let Some(limit) = design.dfam.max_strut_diameter {
        let d = diameter_of(hi);
        if d.is_nan() || d > limit {
            let mut diag = Diagnostic::error(
                "fgl::dfam::max_strut",
                format!(
                    "the grading's largest volume fraction {} gives struts of {} mm, thicker than `max_strut_diameter` = {} mm",
                    num(hi),
                    num(d),
                    num(limit)
                ),
            )
            .with_label(what(spans.grading_max), format!("{} → {} mm struts", num(hi), num(d)))
            .with_help("lower the grading's maximum, raise `max_strut_diameter`, or use a smaller voxel");
            if let Some(sp) = spans.dfam.get("max_strut_diameter") {
                diag = diag.with_label(*sp, "the thickest strut allowed");
            }
            out.push(diag);
        }
    }
    out
}
