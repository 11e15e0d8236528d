//! The `lattice` block: the cell, its grading (cell volume fractions from the optimizer's
//! density, or one uniform fraction), the strut polygon's sides, the chord tolerance and
//! trimming, the cell size (`cell_size.rs`).
//!
//! Invariant: a grading's cell fractions lie in (0, 1] and `min ≤ max` — a strut of
//! diameter zero is no cell.

use super::table::{CELL, GRADING, LATTICE_TOLERANCE, SIDES, SKIN, TRIM};
use super::{suggest, Lowerer};
use crate::diag::Diagnostic;
use crate::ir::{CellKind, Grading, Lattice, Trim};
use crate::syntax::ast::{Arg, Block, Value, ValueKind};

impl Lowerer {
    pub(super) fn lattice(&mut self, b: &Block) -> Option<Lattice> {
        let keys = self.keys(b, &[]);
        let cell = self.value(&keys, &CELL).and_then(|v| self.cell(v));
        let grading = self.value(&keys, &GRADING).and_then(|v| self.grading(v));
        // A whole number within the table's range, so the conversion is exact.
        let sides = self.setting(&keys, &SIDES).map(|n| n as usize);
        let cell_size = self.cell_size(&keys);
        let tolerance = match keys.get(LATTICE_TOLERANCE.name) {
            None => self
                .voxel
                .zip(cell_size)
                .map(|(h, k)| crate::ir::printing_tolerance(k as f64 * h)),
            Some(v) => self.scalar(&LATTICE_TOLERANCE, v),
        };
        let trim = match keys.get(TRIM.name) {
            None => Some(Trim::Boundary),
            Some(v) => self.word(v, TRIM.name, &["boundary", "none"]).map(|w| {
                if w == "boundary" {
                    Trim::Boundary
                } else {
                    Trim::None
                }
            }),
        };
        let skin = self.optional(&keys, &SKIN);
        if let Some(v) = keys.get(SKIN.name) {
            self.spans.skin = Some(v.span);
        }
        if let Some(v) = keys.get(CELL.name) {
            self.spans.cell = Some(v.span);
        }
        Some(Lattice {
            skin: skin.ok()?,
            cell: cell?,
            grading: grading?,
            sides: sides?,
            tolerance: tolerance?,
            trim: trim?,
            cell_size: cell_size?,
        })
    }

    fn cell(&mut self, v: &Value) -> Option<CellKind> {
        match &v.kind {
            ValueKind::Word(w) => {
                if let Some(c) = CellKind::ALL.into_iter().find(|c| c.name() == w) {
                    return Some(c);
                }
                let names: Vec<&str> = CellKind::ALL.iter().map(|c| c.name()).collect();
                let help = match suggest::did_you_mean(w, &names) {
                    Some(s) => format!("did you mean `{s}`? "),
                    None => String::new(),
                };
                self.err(
                    Diagnostic::error("fgl::lower::unknown_cell", format!("unknown cell `{w}`"))
                        .with_label(v.span, "not a supported cell")
                        .with_help(format!(
                            "{help}the supported cells are: `bcc` (body-centred cubic, the source paper's cell), `bccz`, `fcc`, `fccz`, `octet` (docs/cells.md)"
                        )),
                );
                None
            }
            other => {
                self.wrong_type(v.span, CELL.name, "a cell name", other.describe(), "bcc");
                None
            }
        }
    }

    fn grading(&mut self, v: &Value) -> Option<Grading> {
        self.spans.grading = Some(v.span);
        let example = "density(min = 20 %, max = 62 %)` or `uniform(30 %)";
        let ValueKind::Call { name, args } = &v.kind else {
            self.wrong_type(
                v.span,
                GRADING.name,
                "`density(...)` or `uniform(...)`",
                v.kind.describe(),
                example,
            );
            return None;
        };
        match name.name.as_str() {
            "density" => self.density_grading(v, args),
            "uniform" => {
                if args.len() != 1 || args[0].name.is_some() {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::bad_argument",
                            "`uniform` takes one volume fraction",
                        )
                        .with_label(v.span, "write one fraction")
                        .with_help("for example `grading = uniform(30 %)`"),
                    );
                    return None;
                }
                self.spans.grading_min = Some(args[0].value.span);
                self.spans.grading_max = Some(args[0].value.span);
                self.cell_fraction(&args[0].value, "uniform")
                    .map(Grading::Uniform)
            }
            other => {
                let help = match suggest::did_you_mean(other, &["density", "uniform"]) {
                    Some(s) => format!("did you mean `{s}`? A grading is `density(min = 20 %, max = 62 %)` or `uniform(30 %)`"),
                    None => "a grading is `density(min = 20 %, max = 62 %)` or `uniform(30 %)`".into(),
                };
                self.err(
                    Diagnostic::error(
                        "fgl::lower::unknown_grading",
                        format!("unknown grading `{other}`"),
                    )
                    .with_label(name.span, "not a grading")
                    .with_help(help),
                );
                None
            }
        }
    }

    /// A cell volume fraction of a grading: a fraction in (0, 1].
    fn cell_fraction(&mut self, v: &Value, key: &str) -> Option<f64> {
        let f = self.fraction(v, key)?;
        self.in_range(
            f,
            v,
            key,
            super::values::Bound::Open(0.0),
            super::values::Bound::Closed(1.0),
            "",
        )
    }

    /// `density(min = f, max = f)`.
    fn density_grading(&mut self, v: &Value, args: &[Arg]) -> Option<Grading> {
        let (min_a, max_a, ok) = self.density_arguments(v, args)?;
        self.spans.grading_min = Some(min_a.value.span);
        self.spans.grading_max = Some(max_a.value.span);
        let lo = self.cell_fraction(&min_a.value, "min");
        let hi = self.cell_fraction(&max_a.value, "max");
        let (lo, hi) = (lo?, hi?);
        if !ok {
            return None;
        }
        if lo > hi {
            self.err(
                Diagnostic::error(
                    "fgl::lower::min_above_max",
                    format!(
                        "the grading's `min` ({}) is larger than its `max` ({})",
                        crate::syntax::format::one_line(&min_a.value),
                        crate::syntax::format::one_line(&max_a.value)
                    ),
                )
                .with_label(min_a.value.span, "min")
                .with_label(max_a.value.span, "max")
                .with_help("swap them, or use `uniform(f)` for one volume fraction"),
            );
            return None;
        }
        Some(Grading::Density { min: lo, max: hi })
    }

    /// The `min` and `max` arguments of `density(...)`, and whether all others were fine;
    /// `None` when one of the two is missing.
    fn density_arguments<'a>(
        &mut self,
        v: &Value,
        args: &'a [Arg],
    ) -> Option<(&'a Arg, &'a Arg, bool)> {
        let mut min = None;
        let mut max = None;
        let mut ok = true;
        for a in args {
            let slot = match a.name.as_ref().map(|n| n.name.as_str()) {
                Some("min") => &mut min,
                Some("max") => &mut max,
                other => {
                    let help = match other {
                        Some(o) => match suggest::did_you_mean(o, &["min", "max"]) {
                            Some(s) => format!(
                                "did you mean `{s}`? write `density(min = 20 %, max = 62 %)`"
                            ),
                            None => "write `density(min = 20 %, max = 62 %)`".into(),
                        },
                        None => "name the arguments: `density(min = 20 %, max = 62 %)`".into(),
                    };
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::bad_argument",
                            "`density` takes the arguments `min` and `max`",
                        )
                        .with_label(a.span, "not `min = ...` or `max = ...`")
                        .with_help(help),
                    );
                    ok = false;
                    continue;
                }
            };
            if slot.is_some() {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::duplicate_argument",
                        "an argument of `density` is given twice",
                    )
                    .with_label(a.span, "given again here")
                    .with_help("give `min` and `max` once each"),
                );
                ok = false;
                continue;
            }
            *slot = Some(a);
        }
        for (slot, key) in [(&min, "min"), (&max, "max")] {
            if slot.is_none() && ok {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::missing_argument",
                        format!("`density` needs `{key}`"),
                    )
                    .with_label(v.span, format!("no `{key}` here"))
                    .with_help("write `density(min = 20 %, max = 62 %)`"),
                );
            }
        }
        Some((min?, max?, ok))
    }
}
