//! The `analyze` block: the finite-element check of the finished lattice — which
//! comparison lattices to build, and the element size of the voxel model.

use super::table::{COMPARE, RESOLUTION};
use super::Lowerer;
use crate::diag::Diagnostic;
use crate::ir::{Analyze, Compare};
use crate::syntax::ast::{Block, ValueKind};

/// Most elements of the `analyze` voxel model (domain volume / resolution³); the same
/// memory budget as [`super::domain::MAX_VOXELS`].
pub const MAX_ANALYZE_ELEMENTS: f64 = 50.0e6;

impl Lowerer {
    pub(super) fn analyze(&mut self, b: &Block) -> Option<Analyze> {
        let keys = self.keys(b, &[]);
        const COMPARISONS: &[&str] = &["uniform", "optimized_uniform"];
        let to_compare = |w: &str| {
            if w == "uniform" {
                Compare::Uniform
            } else {
                Compare::OptimizedUniform
            }
        };
        let compare = match keys.get(COMPARE.name) {
            None => Some(Vec::new()),
            Some(v) => match &v.kind {
                ValueKind::Vector(items) => {
                    let mut out = Vec::new();
                    let mut ok = true;
                    for item in items {
                        match self.word(item, COMPARE.name, COMPARISONS) {
                            Some(w) => {
                                let c = to_compare(w);
                                if out.contains(&c) {
                                    self.err(
                                        Diagnostic::error(
                                            "fgl::lower::duplicate_compare",
                                            format!("`{w}` is listed twice in `compare`"),
                                        )
                                        .with_label(item.span, "repeated")
                                        .with_help("list each comparison once"),
                                    );
                                    ok = false;
                                }
                                out.push(c);
                            }
                            None => ok = false,
                        }
                    }
                    ok.then_some(out)
                }
                _ => self
                    .word(v, COMPARE.name, COMPARISONS)
                    .map(|w| vec![to_compare(w)]),
            },
        };
        let resolution = self.setting(&keys, &RESOLUTION);
        if let (Some(r), Some(g)) = (resolution, self.grid) {
            let s = g.size();
            let elements = (s[0] / r) * (s[1] / r) * (s[2] / r);
            if elements > MAX_ANALYZE_ELEMENTS {
                let span = keys.get(RESOLUTION.name).map_or(keys.header, |v| v.span);
                self.err(
                    Diagnostic::error(
                        "fgl::lower::analysis_too_large",
                        format!(
                            "the analysis model would have about {elements:.3e} elements; fglc handles at most {MAX_ANALYZE_ELEMENTS:.0}"
                        ),
                    )
                    .with_label(span, "too fine for this domain")
                    .with_help("set a coarser `resolution` (the default is voxel / 10)"),
                );
                return None;
            }
        }
        Some(Analyze {
            compare: compare?,
            resolution: resolution?,
        })
    }
}
