//! Load cases (LANGUAGE.md `case NAME` and `load.case`): each load belongs to the case it
//! names, or to `default`; a `case` block gives a case its weight (default 1), a case no
//! block names has weight 1, and a `case` block that no load names is an error (with a
//! "did you mean" when a load names a case of a similar name: a misspelling).
//!
//! Invariants: the IR's cases are sorted by name, every load's index points at its case,
//! and every case has at least one load; a design without loads has no case.

use super::table::CASE_WEIGHT;
use super::values::list_all;
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::ir::{Case, Load};
use crate::syntax::ast::{self, Value, ValueKind};
use std::collections::BTreeMap;

/// The case a load belongs to when it names none.
pub const DEFAULT_CASE: &str = Case::DEFAULT;

/// A name as written, with its span.
pub(super) struct Named {
    pub name: String,
    pub span: Span,
}

impl Lowerer {
    /// A load's `case = NAME`: a bare word.
    pub(super) fn case_name(&mut self, v: &Value) -> Option<Named> {
        match &v.kind {
            ValueKind::Word(w) => Some(Named {
                name: w.clone(),
                span: v.span,
            }),
            other => {
                self.wrong_type(
                    v.span,
                    "case",
                    "the name of a load case",
                    other.describe(),
                    "braking",
                );
                None
            }
        }
    }

    /// The cases of `blocks` and of the loads' names; sets each load's case index. With
    /// `loads` `None` (a load failed to lower) only the blocks themselves are checked.
    pub(super) fn cases(
        &mut self,
        blocks: &[&ast::Block],
        loads: Option<Vec<(Load, Option<Named>)>>,
    ) -> Option<(Vec<Load>, Vec<Case>)> {
        let mut ok = self.unique_names(blocks);
        // Name → (weight, the block's name span when a block declares it).
        let mut declared: BTreeMap<String, (f64, Span)> = BTreeMap::new();
        for b in blocks {
            let keys = self.keys(b, &[]);
            let weight = self.setting(&keys, &CASE_WEIGHT);
            match (&b.name, weight) {
                (Some(n), Some(w)) => {
                    declared.entry(n.name.clone()).or_insert((w, n.span));
                }
                _ => ok = false,
            }
        }
        let loads = loads?;
        let named: BTreeMap<&str, Span> = loads
            .iter()
            .filter_map(|(_, c)| c.as_ref().map(|c| (c.name.as_str(), c.span)))
            .collect();
        let used = |name: &str| {
            named.contains_key(name)
                || (name == DEFAULT_CASE && loads.iter().any(|(_, c)| c.is_none()))
        };
        for (name, (_, span)) in &declared {
            if !used(name) {
                self.unused_case(name, *span, &named, &declared);
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        let mut names: Vec<String> = loads
            .iter()
            .map(|(_, c)| {
                c.as_ref()
                    .map_or(DEFAULT_CASE, |c| c.name.as_str())
                    .to_string()
            })
            .collect();
        names.sort_unstable();
        names.dedup();
        let cases: Vec<Case> = names
            .iter()
            .map(|n| Case {
                name: n.clone(),
                weight: declared.get(n).map_or(1.0, |d| d.0),
            })
            .collect();
        let loads = loads
            .into_iter()
            .map(|(mut l, c)| {
                let name = c.as_ref().map_or(DEFAULT_CASE, |c| c.name.as_str());
                l.case = names
                    .binary_search_by(|n| n.as_str().cmp(name))
                    .unwrap_or(0);
                l
            })
            .collect();
        Some((loads, cases))
    }

    fn unused_case(
        &mut self,
        name: &str,
        span: Span,
        named: &BTreeMap<&str, Span>,
        declared: &BTreeMap<String, (f64, Span)>,
    ) {
        // A load naming a similar case that no block declares is the likely misspelling.
        let undeclared: Vec<&str> = named
            .keys()
            .copied()
            .filter(|n| !declared.contains_key(*n))
            .collect();
        let mut d = Diagnostic::error(
            "fgl::lower::unused_case",
            format!("no load belongs to the case `{name}`"),
        )
        .with_label(span, "declared here, but no load names it");
        match super::suggest::did_you_mean(name, &undeclared) {
            Some(s) => {
                d = d
                    .with_note(named[s], format!("this load names `{s}`"))
                    .with_help(format!(
                        "did you mean `case = {name}` there? A case with no block gets weight 1"
                    ));
            }
            None if name == DEFAULT_CASE => {
                d = d.with_help(
                    "`default` is the case of the loads without `case`; every load here names \
                     another case, so remove this block",
                );
            }
            None => {
                let help = if named.is_empty() {
                    format!("add `case = {name}` to the loads of this case, or remove the block")
                } else {
                    format!(
                        "add `case = {name}` to the loads of this case, or remove the block (the \
                         loads name {})",
                        list_all(&named.keys().copied().collect::<Vec<_>>())
                    )
                };
                d = d.with_help(help);
            }
        }
        self.err(d);
    }
}
