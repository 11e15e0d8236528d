//! `support NAME` and `load NAME` blocks: the boundary conditions. Names are unique per
//! kind; selections are resolved by `select.rs`; a load's force is the total on its
//! selection (shared by the nodes' weights, `select.rs`) and must not be zero.

use super::cases::Named;
use super::table::{FIX, FORCE, LOAD_CASE, LOAD_ON, MIN_FORCE_N, SUPPORT_ON};
use super::values::{num, Dim};
use super::{block_title, Lowerer};
use crate::diag::{Diagnostic, Span};
use crate::ir::{Load, Support};
use crate::syntax::ast::{self, Value, ValueKind};
use std::collections::BTreeMap;

impl Lowerer {
    /// Check that the names of `blocks` are unique; returns false if not.
    pub(super) fn unique_names(&mut self, blocks: &[&ast::Block]) -> bool {
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        let mut ok = true;
        for b in blocks {
            let Some(n) = &b.name else { continue };
            if let Some(first) = seen.get(n.name.as_str()) {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::duplicate_name",
                        format!("two `{}` blocks are named `{}`", b.kind.name, n.name),
                    )
                    .with_label(n.span, "named again here")
                    .with_note(*first, "first named here")
                    .with_help(format!("give each `{}` its own name", b.kind.name)),
                );
                ok = false;
            } else {
                seen.insert(n.name.as_str(), n.span);
            }
        }
        ok
    }

    pub(super) fn supports(&mut self, blocks: &[&ast::Block]) -> Option<Vec<Support>> {
        let mut ok = self.unique_names(blocks);
        let mut out = Vec::new();
        for b in blocks {
            match self.support(b) {
                Some(s) => out.push(s),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn support(&mut self, b: &ast::Block) -> Option<Support> {
        let keys = self.keys(b, &[]);
        let owner = block_title(b);
        let nodes = self.value(&keys, &SUPPORT_ON).and_then(|v| {
            let grid = self.grid?;
            self.selection(v, &owner, grid).map(|p| p.nodes)
        });
        let fix = self.value(&keys, &FIX).and_then(|v| self.fix(v));
        Some(Support {
            name: b.name.as_ref()?.name.clone(),
            nodes: nodes?,
            fix: fix?,
        })
    }

    fn fix(&mut self, v: &Value) -> Option<[bool; 3]> {
        const AXES: &[&str] = &["x", "y", "z"];
        match &v.kind {
            ValueKind::Vector(items) if !items.is_empty() => {
                let mut fix = [false; 3];
                let mut ok = true;
                for item in items {
                    match self.word(item, "fix", AXES) {
                        Some(w) => {
                            let a = AXES.iter().position(|x| *x == w).unwrap_or(0);
                            if fix[a] {
                                self.err(
                                    Diagnostic::error(
                                        "fgl::lower::duplicate_axis",
                                        format!("`{w}` is listed twice in `fix`"),
                                    )
                                    .with_label(item.span, "repeated")
                                    .with_help("list each axis once, e.g. `fix = [x, y]`"),
                                );
                                ok = false;
                            }
                            fix[a] = true;
                        }
                        None => ok = false,
                    }
                }
                ok.then_some(fix)
            }
            _ => {
                let w = self.word(v, "fix", &["all", "x", "y", "z"])?;
                Some(match w {
                    "all" => [true; 3],
                    "x" => [true, false, false],
                    "y" => [false, true, false],
                    _ => [false, false, true],
                })
            }
        }
    }

    /// The loads, each with the case it names (`None`: the case `default`); their
    /// [`Load::case`] indices are set by `case.rs`.
    pub(super) fn loads(&mut self, blocks: &[&ast::Block]) -> Option<Vec<(Load, Option<Named>)>> {
        let mut ok = self.unique_names(blocks);
        let mut out = Vec::new();
        for b in blocks {
            match self.load(b) {
                Some(s) => out.push(s),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn load(&mut self, b: &ast::Block) -> Option<(Load, Option<Named>)> {
        let keys = self.keys(b, &[]);
        let owner = block_title(b);
        let nodes = self.value(&keys, &LOAD_ON).and_then(|v| {
            let grid = self.grid?;
            self.selection(v, &owner, grid)
        });
        let force = self.value(&keys, &FORCE).and_then(|v| {
            let f = self.vec3(v, Dim::Force, "force")?;
            if f == [0.0; 3] {
                self.err(
                    Diagnostic::error("fgl::lower::zero_force", "the force of this load is zero")
                        .with_label(v.span, "all three components are zero")
                        .with_help("give the total force on the selection, e.g. `force = [0 N, -10 N, 0 N]`, or remove the load"),
                );
                return None;
            }
            let largest = f.iter().fold(0.0f64, |m, c| m.max(c.abs()));
            if largest < MIN_FORCE_N {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::out_of_range",
                        format!(
                            "the force of this load is at most {} N in each direction; fglc needs at least {} N",
                            num(largest),
                            num(MIN_FORCE_N)
                        ),
                    )
                    .with_label(v.span, "too small a force")
                    .with_help("scale the loads up: the optimized shape does not depend on their size, and displacements and stresses scale with it"),
                );
                return None;
            }
            Some(f)
        });
        let case = match keys.get(LOAD_CASE.name) {
            None => Some(None),
            Some(v) => self.case_name(v).map(Some),
        };
        let picked = nodes?;
        let load = Load {
            name: b.name.as_ref()?.name.clone(),
            nodes: picked.nodes,
            weights: picked.weights,
            force: force?,
            case: 0,
        };
        Some((load, case?))
    }
}
