//! The keys of one block: unknown keys (with "did you mean"), duplicate keys (pointing at
//! both), sub-blocks where none belong, and missing required keys. Which keys a block has
//! comes from the key table (`table.rs`).

use super::suggest::did_you_mean;
use super::table;
use super::values::list_all;
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::syntax::ast::{Assign, Block, Item, Value};
use std::collections::BTreeMap;

/// The keys of one block, after unknown and duplicate keys were reported.
pub(super) struct Keys<'a> {
    pub kind: &'a str,
    /// The block's header (kind and name), for "missing key" labels.
    pub header: Span,
    assigns: BTreeMap<&'a str, &'a Assign>,
    /// Sub-blocks whose kind is allowed here, in source order.
    pub blocks: Vec<&'a Block>,
}

impl<'a> Keys<'a> {
    pub fn get(&self, key: &str) -> Option<&'a Value> {
        self.assigns.get(key).map(|a| &a.value)
    }
}

impl Lowerer {
    /// Sort the items of `block` into keys and allowed sub-blocks, reporting everything
    /// else. `sub_blocks` lists the kinds of sub-block allowed inside.
    pub(super) fn keys<'a>(&mut self, block: &'a Block, sub_blocks: &[&str]) -> Keys<'a> {
        let kind = block.kind.name.as_str();
        let known = table::key_names(kind);
        let known = known.as_slice();
        let header = match &block.name {
            Some(n) => block.kind.span.join(n.span),
            None => block.kind.span,
        };
        let mut out = Keys {
            kind,
            header,
            assigns: BTreeMap::new(),
            blocks: Vec::new(),
        };
        for item in &block.items {
            match item {
                Item::Assign(a) => {
                    let key = a.key.name.as_str();
                    if !known.contains(&key) {
                        self.unknown_key(a, kind, known);
                        continue;
                    }
                    if let Some(first) = out.assigns.get(key) {
                        self.err(
                            Diagnostic::error(
                                "fgl::lower::duplicate_key",
                                format!("`{key}` is set twice in `{kind}`"),
                            )
                            .with_label(a.key.span, "set again here")
                            .with_note(first.key.span, "first set here")
                            .with_help(format!("keep one `{key}`")),
                        );
                        continue;
                    }
                    out.assigns.insert(key, a);
                }
                Item::Block(b) => {
                    if sub_blocks.contains(&b.kind.name.as_str()) {
                        out.blocks.push(b);
                    } else {
                        self.misplaced_block(b, kind, sub_blocks);
                    }
                }
            }
        }
        out
    }

    fn unknown_key(&mut self, a: &Assign, kind: &str, known: &[&str]) {
        let key = a.key.name.as_str();
        let mut d = Diagnostic::error(
            "fgl::lower::unknown_key",
            format!("unknown key `{key}` in `{kind}`"),
        )
        .with_label(a.key.span, "not a key of this block");
        let elsewhere: Vec<&str> = table::blocks_with(key).filter(|b| *b != kind).collect();
        d = if let Some(s) = did_you_mean(key, known) {
            self.misspelt.insert(format!("{kind}.{s}"));
            d.with_help(format!("did you mean `{s}`?"))
        } else if !elsewhere.is_empty() {
            d.with_help(format!(
                "`{key}` belongs in {}; `{kind}` has {}",
                elsewhere
                    .iter()
                    .map(|b| format!("`{b}`"))
                    .collect::<Vec<_>>()
                    .join(" or "),
                list_all(known)
            ))
        } else {
            d.with_help(format!("the keys of `{kind}` are {}", list_all(known)))
        };
        self.err(d);
    }

    fn misplaced_block(&mut self, b: &Block, parent: &str, allowed: &[&str]) {
        let name = b.kind.name.as_str();
        let help = if allowed.is_empty() {
            format!("`{parent}` holds only keys (`name = value`), no blocks")
        } else {
            format!("`{parent}` can hold the blocks {}", list_all(allowed))
        };
        let help = if table::TOP_BLOCKS.contains(&name) {
            format!("`{name}` is a block of its own inside `design`; move it out of `{parent}`")
        } else {
            help
        };
        self.err(
            Diagnostic::error(
                "fgl::lower::unexpected_block",
                format!("a `{name}` block cannot be inside `{parent}`"),
            )
            .with_label(b.kind.span, "not allowed here")
            .with_help(help),
        );
    }

    /// Report a required key that is missing.
    pub(super) fn missing_key(&mut self, keys: &Keys<'_>, key: &str, example: &str) {
        if self.misspelt.contains(&format!("{}.{key}", keys.kind)) {
            return;
        }
        self.err(
            Diagnostic::error(
                "fgl::lower::missing_key",
                format!("`{}` needs the key `{key}`", keys.kind),
            )
            .with_label(keys.header, format!("`{key}` is missing in this block"))
            .with_help(format!("add `{key} = {example}`")),
        );
    }
}
