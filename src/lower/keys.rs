//! The keys of one block: unknown keys (with "did you mean"), duplicate keys (pointing at
//! both), sub-blocks where none belong, and missing required keys.

use super::suggest::did_you_mean;
use super::values::list;
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::syntax::ast::{Assign, Block, Item, Value};
use std::collections::BTreeMap;

/// Which block each key of the language belongs to, so that a key in the wrong block gets
/// "`voxel` belongs in `domain`".
pub const ALL_KEYS: &[(&str, &[&str])] = &[
    ("domain", &["size", "voxel"]),
    ("void", &["box", "polygon", "z"]),
    ("solid", &["box", "polygon", "z"]),
    ("material", &["youngs_modulus", "poisson_ratio"]),
    ("support", &["on", "fix"]),
    ("load", &["on", "force"]),
    (
        "optimize",
        &[
            "volume_fraction",
            "penalty",
            "filter_radius",
            "max_iterations",
            "tolerance",
            "move_limit",
        ],
    ),
    (
        "lattice",
        &["cell", "grading", "sides", "tolerance", "trim"],
    ),
    (
        "dfam",
        &[
            "min_strut_diameter",
            "max_strut_diameter",
            "self_supporting_angle",
            "build_direction",
            "min_pore",
            "build_volume",
        ],
    ),
    ("analyze", &["compare", "resolution"]),
    ("output", &["mesh", "report", "preview", "density"]),
];

/// The keys of one block, after unknown and duplicate keys were reported.
pub struct Keys<'a> {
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

pub fn keys_of(kind: &str) -> &'static [&'static str] {
    ALL_KEYS
        .iter()
        .find(|(k, _)| *k == kind)
        .map_or(&[], |(_, keys)| *keys)
}

impl Lowerer {
    /// Sort the items of `block` into keys and allowed sub-blocks, reporting everything
    /// else. `sub_blocks` lists the kinds of sub-block allowed inside.
    pub(super) fn keys<'a>(&mut self, block: &'a Block, sub_blocks: &[&str]) -> Keys<'a> {
        let kind = block.kind.name.as_str();
        let known = keys_of(kind);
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
                            .with_label(first.key.span, "first set here")
                            .with_label(a.key.span, "set again here")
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
        let elsewhere: Vec<&str> = ALL_KEYS
            .iter()
            .filter(|(b, keys)| *b != kind && keys.contains(&key))
            .map(|(b, _)| *b)
            .collect();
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
                list(known)
            ))
        } else {
            d.with_help(format!("the keys of `{kind}` are {}", list(known)))
        };
        self.err(d);
    }

    fn misplaced_block(&mut self, b: &Block, parent: &str, allowed: &[&str]) {
        let name = b.kind.name.as_str();
        let help = if allowed.is_empty() {
            format!("`{parent}` holds only keys (`name = value`), no blocks")
        } else {
            format!("`{parent}` can hold the blocks {}", list(allowed))
        };
        let help = if super::TOP_BLOCKS.contains(&name) {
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

    /// A required key's value, or a "missing key" error.
    pub(super) fn require<'a>(
        &mut self,
        keys: &Keys<'a>,
        key: &str,
        example: &str,
    ) -> Option<&'a Value> {
        let v = keys.get(key);
        if v.is_none() {
            self.missing_key(keys, key, example);
        }
        v
    }
}
