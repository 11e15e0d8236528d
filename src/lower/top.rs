//! The design block itself: its items sorted into blocks by kind (unknown, misplaced,
//! unnamed and duplicate blocks reported), the required blocks, and the rules between
//! blocks (LANGUAGE.md "Blocks and keys"): `density(...)` needs `optimize`, `optimize`
//! and `analyze` need supports and loads that hold the part, `optimized_uniform` needs
//! `optimize`, the part must fit the printer.

use super::keys::Keys;
use super::values::{list_all, num};
use super::{rigid, suggest, table, Lowerer};
use crate::diag::Diagnostic;
use crate::ir::*;
use crate::syntax::ast::{self, Item, Value, ValueKind};
use std::collections::BTreeMap;

/// The top-level blocks of a design, sorted by kind.
#[derive(Default)]
pub(super) struct TopBlocks<'a> {
    pub single: BTreeMap<&'a str, &'a ast::Block>,
    pub supports: Vec<&'a ast::Block>,
    pub loads: Vec<&'a ast::Block>,
    pub cases: Vec<&'a ast::Block>,
}

impl Lowerer {
    pub(super) fn top_blocks<'a>(&mut self, spec: &'a ast::Spec) -> TopBlocks<'a> {
        let mut top = TopBlocks::default();
        for item in &spec.items {
            match item {
                Item::Block(b) => self.top_block(&mut top, b),
                Item::Assign(a) => {
                    let key = a.key.name.as_str();
                    let help = match table::blocks_with(key).next() {
                        Some(b) => {
                            format!("`{key}` belongs in the `{b}` block: `{b} {{ {key} = ... }}`")
                        }
                        None => "a design holds blocks, e.g. `domain { ... }`; keys go inside them"
                            .into(),
                    };
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::key_outside_block",
                            format!("`{key}` is set directly in the design"),
                        )
                        .with_label(a.key.span, "keys belong inside a block")
                        .with_help(help),
                    );
                }
            }
        }
        top
    }

    fn top_block<'a>(&mut self, top: &mut TopBlocks<'a>, b: &'a ast::Block) {
        let kind = b.kind.name.as_str();
        match kind {
            "support" | "load" | "case" => {
                if b.name.is_none() {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::missing_name",
                            format!("a `{kind}` block needs a name"),
                        )
                        .with_label(b.kind.span, "no name")
                        .with_help(format!(
                            "write `{kind} {} {{ ... }}`",
                            match kind {
                                "support" => "root",
                                "load" => "tip",
                                _ => "braking",
                            }
                        )),
                    );
                    // Still listed, so that "optimize needs a load" does not follow;
                    // lowering the block fails quietly for want of the name.
                }
                let list = match kind {
                    "support" => &mut top.supports,
                    "load" => &mut top.loads,
                    _ => &mut top.cases,
                };
                list.push(b);
            }
            _ if table::TOP_BLOCKS.contains(&kind) => {
                if let Some(n) = &b.name {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::unexpected_name",
                            format!("the `{kind}` block takes no name"),
                        )
                        .with_label(n.span, "remove this name")
                        .with_help(format!("write `{kind} {{ ... }}`")),
                    );
                }
                if let Some(first) = top.single.get(kind) {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::duplicate_block",
                            format!("the design has two `{kind}` blocks"),
                        )
                        .with_label(b.kind.span, "defined again here")
                        .with_note(first.kind.span, "first defined here")
                        .with_help(format!("merge them into one `{kind}` block")),
                    );
                    return;
                }
                top.single.insert(kind, b);
            }
            "void" | "solid" => self.err(
                Diagnostic::error(
                    "fgl::lower::unexpected_block",
                    format!("a `{kind}` region belongs inside `domain`"),
                )
                .with_label(b.kind.span, "not allowed directly in the design")
                .with_help(format!(
                    "move it into the domain: `domain {{ ... {kind} NAME {{ ... }} }}`"
                )),
            ),
            _ => {
                let help = match suggest::did_you_mean(kind, table::TOP_BLOCKS) {
                    Some(s) => {
                        self.misspelt.insert(s.to_string());
                        format!("did you mean `{s}`?")
                    }
                    None => format!("the blocks of a design are {}", list_all(table::TOP_BLOCKS)),
                };
                self.err(
                    Diagnostic::error(
                        "fgl::lower::unknown_block",
                        format!("unknown block `{kind}`"),
                    )
                    .with_label(b.kind.span, "not a block of a design")
                    .with_help(help),
                );
            }
        }
    }

    /// `domain`, `material` and `lattice` must be there (unless a misspelt block was
    /// taken for one of them: that error already says so).
    pub(super) fn required_blocks(&mut self, spec: &ast::Spec, top: &TopBlocks<'_>) {
        for required in ["domain", "material", "lattice"] {
            if !top.single.contains_key(required) && !self.misspelt.contains(required) {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::missing_block",
                        format!("the design has no `{required}` block"),
                    )
                    .with_label(spec.name.span, format!("`{required}` is required"))
                    .with_help(format!("add {}", block_example(required))),
                );
            }
        }
    }

    /// The rules between blocks (LANGUAGE.md "Blocks and keys").
    pub(super) fn cross_rules(
        &mut self,
        spec: &ast::Spec,
        top: &TopBlocks<'_>,
        lattice: Option<&Lattice>,
        dfam: Option<&Dfam>,
    ) {
        let optimize = top.single.get("optimize");
        let analyze = top.single.get("analyze");
        if let (
            Some(Lattice {
                grading: Grading::Density { .. },
                ..
            }),
            None,
        ) = (lattice, optimize)
        {
            let span = self.spans.grading.unwrap_or(spec.name.span);
            self.err(
                Diagnostic::error(
                    "fgl::lower::grading_needs_optimize",
                    "`density(...)` grading needs an `optimize` block",
                )
                .with_label(span, "grades by the optimizer's density")
                .with_help(
                    "add `optimize { volume_fraction = 30 % }`, or grade with `uniform(30 %)`",
                ),
            );
        }
        for (block, what) in [(optimize, "optimize"), (analyze, "analyze")] {
            let Some(b) = block else { continue };
            self.needs_supports_and_loads(top, b, what);
        }
        if let (Some(a), None) = (analyze, optimize) {
            self.compare_needs_optimize(a);
        }
        if let (Some(d), Some(g)) = (dfam, self.grid) {
            self.fits_build_volume(d, g);
        }
    }

    fn needs_supports_and_loads(&mut self, top: &TopBlocks<'_>, b: &ast::Block, what: &str) {
        if top.supports.is_empty() {
            self.err(
                Diagnostic::error(
                    "fgl::lower::missing_support",
                    format!("`{what}` needs at least one `support` block"),
                )
                .with_label(b.kind.span, "needs the part to be held somewhere")
                .with_help("add `support root { on = face(x_min)  fix = all }`"),
            );
        }
        if top.loads.is_empty() {
            self.err(
                Diagnostic::error(
                    "fgl::lower::missing_load",
                    format!("`{what}` needs at least one `load` block"),
                )
                .with_label(b.kind.span, "needs a force on the part")
                .with_help("add `load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }`"),
            );
        }
    }

    fn compare_needs_optimize(&mut self, analyze: &ast::Block) {
        let keys: Keys<'_> = self.quiet_keys(analyze);
        let Some(v) = keys.get(table::COMPARE.name) else {
            return;
        };
        let mentions =
            |v: &Value| matches!(&v.kind, ValueKind::Word(w) if w == "optimized_uniform");
        let hit = match &v.kind {
            ValueKind::Vector(items) => items.iter().find(|i| mentions(i)).map(|i| i.span),
            _ => mentions(v).then_some(v.span),
        };
        if let Some(span) = hit {
            self.err(
                Diagnostic::error(
                    "fgl::lower::compare_needs_optimize",
                    "`optimized_uniform` compares with the optimized topology, which needs an `optimize` block",
                )
                .with_label(span, "needs `optimize`")
                .with_help("add an `optimize` block, or compare with `uniform` only"),
            );
        }
    }

    /// The part must fit the printer. The box is the part's bounding box (trimming only
    /// removes material inside it); rotation about the build direction is free.
    fn fits_build_volume(&mut self, dfam: &Dfam, g: Grid) {
        let Some(bv) = dfam.build_volume else {
            return;
        };
        let s = g.size();
        let axis = |a: Axis| match a {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        };
        let fits_along = |up: usize| {
            let flat: Vec<f64> = (0..3).filter(|&a| a != up).map(|a| s[a]).collect();
            s[up] <= bv[2]
                && ((flat[0] <= bv[0] && flat[1] <= bv[1])
                    || (flat[0] <= bv[1] && flat[1] <= bv[0]))
        };
        if fits_along(axis(dfam.build_direction.axis)) {
            return;
        }
        let others: Vec<String> = [Axis::X, Axis::Y, Axis::Z]
            .into_iter()
            .filter(|&a| fits_along(axis(a)))
            .map(|a| {
                let name = direction_text(Direction {
                    axis: a,
                    positive: true,
                });
                format!("`{}` or `-{}`", name, &name[1..])
            })
            .collect();
        let help = if others.is_empty() {
            "the part does not fit in any orientation: use a larger printer or a smaller domain"
                .to_string()
        } else {
            format!(
                "it fits when built along {}: set `build_direction` to one of them, or use a larger printer or a smaller domain",
                others.join(" or ")
            )
        };
        let mut d = Diagnostic::error(
            "fgl::dfam::build_volume",
            format!(
                "the part ({} × {} × {} mm) does not fit the build volume ({} × {} × {} mm) when built along {}",
                num(s[0]), num(s[1]), num(s[2]), num(bv[0]), num(bv[1]), num(bv[2]),
                direction_text(dfam.build_direction)
            ),
        )
        .with_help(help);
        if let Some(sp) = self.spans.domain_size {
            d = d.with_label(sp, "the part's size");
        }
        if let Some(sp) = self.spans.dfam.get("build_volume") {
            d = d.with_label(*sp, "the printer's build volume");
        }
        self.err(d);
    }

    /// The supports must hold the part against every rigid motion (see `rigid`).
    pub(super) fn held(&mut self, top: &TopBlocks<'_>, supports: &[Support], grid: Grid) {
        let f = rigid::freedom(&grid, supports);
        if f.free == 0 {
            return;
        }
        let named: Vec<&str> = f.basis_free.iter().map(|&i| rigid::MOTIONS[i]).collect();
        let what = match (named.len(), f.free - named.len().min(f.free)) {
            (0, n) => format!("rotate about a fixed point ({n} free rigid motions)"),
            (_, 0) => join_and(&named),
            (_, n) => format!("{}, and {n} more rigid motion(s)", named.join(", ")),
        };
        let mut d = Diagnostic::error(
            "fgl::lower::underconstrained",
            "the supports do not hold the part in place",
        )
        .with_help(format!(
            "the part can still {what}; fix more components (`fix = all`) or more nodes (a `face`), so that the displacements have a unique answer"
        ));
        for (i, b) in top.supports.iter().enumerate() {
            let span = b
                .name
                .as_ref()
                .map_or(b.kind.span, |n| b.kind.span.join(n.span));
            let msg = if i == 0 {
                "these supports leave the part free to move".to_string()
            } else {
                "also a support".to_string()
            };
            d = d.with_label(span, msg);
        }
        self.err(d);
    }

    /// The keys of a block already checked once, without reporting its problems again.
    fn quiet_keys<'a>(&mut self, b: &'a ast::Block) -> Keys<'a> {
        let quiet = std::mem::replace(&mut self.quiet, true);
        let k = self.keys(b, &[]);
        self.quiet = quiet;
        k
    }
}

/// `+z`, `-x`: a direction as the spec writes it.
pub(super) fn direction_text(d: Direction) -> String {
    format!(
        "{}{}",
        if d.positive { "+" } else { "-" },
        match d.axis {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    )
}

/// `a, b and c`.
fn join_and(items: &[&str]) -> String {
    match items.len() {
        0 => String::new(),
        1 => items[0].to_string(),
        n => format!("{} and {}", items[..n - 1].join(", "), items[n - 1]),
    }
}

fn block_example(kind: &str) -> &'static str {
    match kind {
        "domain" => "`domain { size = [20 mm, 10 mm, 1 mm]  voxel = 1 mm }`",
        "material" => "`material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }`",
        _ => "`lattice { cell = bcc  grading = uniform(30 %) }`",
    }
}
