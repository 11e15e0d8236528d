//! Checking and lowering: the spanned AST of a spec → `ir::Design`.
//!
//! This pass owns everything LANGUAGE.md says about meaning: which blocks and keys exist,
//! their types, units, ranges and defaults; unit conversion to mm / N / MPa / rad;
//! selections resolved to grid nodes; `void`/`solid` regions resolved to voxel kinds; the
//! cross-key rules; duplicates. It collects every independent error of a file (each reader
//! returns `None` after reporting, and lowering goes on) and returns them sorted by
//! position, so one run shows them all.
//!
//! The DFAM rule that needs the cell's volume-fraction → strut-diameter map lives in
//! [`check_dfam_against_map`], which takes the map as a parameter: the map belongs to the
//! cell stage, and the front end must not depend on it.

mod domain;
mod keys;
pub mod polygon;
pub mod rigid;
mod select;
pub mod suggest;
pub mod values;

pub use domain::{MAX_VOXELS, WHOLE_VOXELS_REL_TOL};
pub use polygon::MAX_POLYGON_VERTICES;
pub use select::SELECT_REL_TOL;

use crate::diag::{Diagnostic, SourceFile, Span};
use crate::ir::*;
use crate::syntax::ast::{self, Item, Value, ValueKind};
use keys::Keys;
use std::collections::BTreeMap;
use std::path::PathBuf;
use values::{list, num, Bound, Dim};

/// The blocks a `design` holds.
pub const TOP_BLOCKS: &[&str] = &[
    "domain", "material", "support", "load", "optimize", "lattice", "dfam", "analyze", "output",
];

/// Most optimizer iterations a spec may ask for; a bound so that a typo (`2000000`) cannot
/// make a run last days. top3d-style problems converge in tens to hundreds.
pub const MAX_ITERATIONS: u64 = 10_000;

/// Most sides of a strut control polygon. The paper uses 8; more than 64 only multiplies
/// triangles without a visible change.
pub const MAX_SIDES: u64 = 64;

/// The finest chord tolerance, relative to the voxel edge. Below it the tessellation of a
/// large lattice would not fit in memory; 1e-4 of a cell is far below any printer's
/// resolution.
pub const MIN_TOLERANCE_REL: f64 = 1e-4;

/// Largest filter radius, in voxels. The density filter's cost grows with the cube of the
/// radius; past 20 voxels it blurs any design into a blob anyway.
pub const MAX_FILTER_RADIUS_VOXELS: f64 = 20.0;

/// Most elements of the `analyze` voxel model (domain volume / resolution³); the same
/// memory budget as [`MAX_VOXELS`].
pub const MAX_ANALYZE_ELEMENTS: f64 = 50.0e6;

/// Spans of the values that checks after lowering point at (the IR has no spans).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DesignSpans {
    /// The design's name.
    pub design: Span,
    pub domain_size: Option<Span>,
    /// The `grading` value as a whole.
    pub grading: Option<Span>,
    /// `density(min = ...)`'s value, or the fraction of `uniform(...)`.
    pub grading_min: Option<Span>,
    /// `density(max = ...)`'s value, or the fraction of `uniform(...)`.
    pub grading_max: Option<Span>,
    /// The value of each `dfam` key that is set, by key name.
    pub dfam: BTreeMap<&'static str, Span>,
    /// The `on` value of each `load` block, by the load's name (`driver::spec` fills it
    /// from the syntax tree).
    pub loads: BTreeMap<String, Span>,
}

/// Parse and lower one spec file: the library entry point of the front end.
pub fn compile(src: &SourceFile) -> Result<Design, Vec<Diagnostic>> {
    compile_with_spans(src).map(|(d, _)| d)
}

/// [`compile`], also returning the spans that later checks (DFAM against the cell map)
/// label.
pub fn compile_with_spans(src: &SourceFile) -> Result<(Design, DesignSpans), Vec<Diagnostic>> {
    let spec = crate::syntax::parse(&src.text)?;
    lower(&spec)
}

/// Lower a parsed spec.
pub fn lower(spec: &ast::Spec) -> Result<(Design, DesignSpans), Vec<Diagnostic>> {
    let mut l = Lowerer::default();
    l.spans.design = spec.name.span;
    let design = l.design(spec);
    let mut diags = l.diags;
    // Source order, so the rendered list reads top to bottom; stable, so two errors at one
    // place keep the order they were found in.
    diags.sort_by_key(|d| d.labels.first().map_or(0, |l| l.span.start));
    match design {
        Some(d) if diags.iter().all(|d| !d.is_error()) => Ok((d, l.spans)),
        _ => {
            if diags.is_empty() {
                diags.push(
                    Diagnostic::error("fgl::lower::internal", "lowering failed without an error")
                        .with_help("this is a bug in fglc; please report it with the spec file"),
                );
            }
            Err(diags)
        }
    }
}

/// The state of one lowering run.
#[derive(Default)]
pub(crate) struct Lowerer {
    diags: Vec<Diagnostic>,
    /// Voxel edge (mm), once `domain` is lowered; `None` if it failed.
    voxel: Option<f64>,
    /// True while lowering `domain`, where the `voxel` unit is not allowed.
    in_domain: bool,
    grid: Option<Grid>,
    kinds: Vec<VoxelKind>,
    spans: DesignSpans,
    /// Names that an unknown name was taken to be a misspelling of (`material`,
    /// `material.youngs_modulus`): their "missing" errors would only repeat the same fix.
    misspelt: std::collections::BTreeSet<String>,
}

/// The top-level blocks of a design, sorted by kind.
#[derive(Default)]
struct TopBlocks<'a> {
    single: BTreeMap<&'a str, &'a ast::Block>,
    supports: Vec<&'a ast::Block>,
    loads: Vec<&'a ast::Block>,
}

impl Lowerer {
    fn design(&mut self, spec: &ast::Spec) -> Option<Design> {
        let top = self.top_blocks(spec);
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
        if let Some(b) = top.single.get("domain") {
            self.domain(b);
        }
        let material = top.single.get("material").and_then(|b| self.material(b));
        let supports = self.supports(&top.supports);
        let loads = self.loads(&top.loads);
        let optimize = top.single.get("optimize").and_then(|b| self.optimize(b));
        let lattice = top.single.get("lattice").and_then(|b| self.lattice(b));
        let dfam = match top.single.get("dfam") {
            Some(b) => self.dfam(b),
            None => Some(Dfam::default()),
        };
        let analyze = top.single.get("analyze").and_then(|b| self.analyze(b));
        let output = match top.single.get("output") {
            Some(b) => self.output(b, &spec.name.name),
            None => Some(default_output(&spec.name.name)),
        };
        self.cross_rules(spec, &top, lattice.as_ref(), dfam.as_ref());
        if let (Some(sup), Some(grid)) = (supports.as_ref(), self.grid) {
            if !sup.is_empty() && (optimize.is_some() || analyze.is_some()) {
                self.held(&top, sup, grid);
            }
        }
        Some(Design {
            name: spec.name.name.clone(),
            grid: self.grid?,
            voxels: std::mem::take(&mut self.kinds),
            material: material?,
            supports: supports?,
            loads: loads?,
            optimize,
            lattice: lattice?,
            dfam: dfam?,
            analyze,
            output: output?,
        })
    }

    fn top_blocks<'a>(&mut self, spec: &'a ast::Spec) -> TopBlocks<'a> {
        let mut top = TopBlocks::default();
        for item in &spec.items {
            let b = match item {
                Item::Block(b) => b,
                Item::Assign(a) => {
                    let key = a.key.name.as_str();
                    let owner = keys::ALL_KEYS
                        .iter()
                        .find(|(_, ks)| ks.contains(&key))
                        .map(|(b, _)| *b);
                    let help = match owner {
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
                    continue;
                }
            };
            let kind = b.kind.name.as_str();
            match kind {
                "support" | "load" => {
                    if b.name.is_none() {
                        self.err(
                            Diagnostic::error(
                                "fgl::lower::missing_name",
                                format!("a `{kind}` block needs a name"),
                            )
                            .with_label(b.kind.span, "no name")
                            .with_help(format!(
                                "write `{kind} {} {{ ... }}`",
                                if kind == "support" { "root" } else { "tip" }
                            )),
                        );
                        // Still listed, so that "optimize needs a load" does not follow;
                        // lowering the block fails quietly for want of the name.
                    }
                    let list = if kind == "support" {
                        &mut top.supports
                    } else {
                        &mut top.loads
                    };
                    list.push(b);
                }
                _ if TOP_BLOCKS.contains(&kind) => {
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
                            .with_label(first.kind.span, "first here")
                            .with_label(b.kind.span, "again here")
                            .with_help(format!("merge them into one `{kind}` block")),
                        );
                        continue;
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
                    let help = match suggest::did_you_mean(kind, TOP_BLOCKS) {
                        Some(s) => {
                            self.misspelt.insert(s.to_string());
                            format!("did you mean `{s}`?")
                        }
                        None => format!("the blocks of a design are {}", list(TOP_BLOCKS)),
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
        top
    }

    fn material(&mut self, b: &ast::Block) -> Option<Material> {
        let keys = self.keys(b, &[]);
        let e = self
            .require(&keys, "youngs_modulus", "21 GPa")
            .and_then(|v| {
                let x = self.quantity(v, Dim::Stress, "youngs_modulus")?;
                self.in_range(x, v, "youngs_modulus", Bound::Open(0.0), Bound::None, "MPa")
            });
        let nu = self.require(&keys, "poisson_ratio", "0.3").and_then(|v| {
            let x = self.number(v, "poisson_ratio")?;
            self.in_range(
                x,
                v,
                "poisson_ratio",
                Bound::Open(-1.0),
                Bound::Open(0.5),
                "",
            )
        });
        Some(Material {
            youngs_modulus: e?,
            poisson_ratio: nu?,
        })
    }

    /// Check that the names of `blocks` are unique; returns false if not.
    fn unique_names(&mut self, blocks: &[&ast::Block]) -> bool {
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
                    .with_label(*first, "first named here")
                    .with_label(n.span, "named again here")
                    .with_help(format!("give each `{}` its own name", b.kind.name)),
                );
                ok = false;
            } else {
                seen.insert(n.name.as_str(), n.span);
            }
        }
        ok
    }

    fn supports(&mut self, blocks: &[&ast::Block]) -> Option<Vec<Support>> {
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
        let nodes = self.require(&keys, "on", "face(x_min)").and_then(|v| {
            let grid = self.grid?;
            self.selection(v, &owner, grid)
        });
        let fix = self.require(&keys, "fix", "all").and_then(|v| self.fix(v));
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

    fn loads(&mut self, blocks: &[&ast::Block]) -> Option<Vec<Load>> {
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

    fn load(&mut self, b: &ast::Block) -> Option<Load> {
        let keys = self.keys(b, &[]);
        let owner = block_title(b);
        let nodes = self
            .require(&keys, "on", "edge(x_max, y_min)")
            .and_then(|v| {
                let grid = self.grid?;
                self.selection(v, &owner, grid)
            });
        let force = self
            .require(&keys, "force", "[0 N, -10 N, 0 N]")
            .and_then(|v| {
                let f = self.vec3(v, Dim::Force, "force")?;
                if f == [0.0; 3] {
                    self.err(
                        Diagnostic::error("fgl::lower::zero_force", "the force of this load is zero")
                            .with_label(v.span, "all three components are zero")
                            .with_help("give the total force on the selection, e.g. `force = [0 N, -10 N, 0 N]`, or remove the load"),
                    );
                    return None;
                }
                Some(f)
            });
        Some(Load {
            name: b.name.as_ref()?.name.clone(),
            nodes: nodes?,
            force: force?,
        })
    }

    fn optimize(&mut self, b: &ast::Block) -> Option<Optimize> {
        let keys = self.keys(b, &[]);
        let vf = self
            .require(&keys, "volume_fraction", "30 %")
            .and_then(|v| {
                let f = self.fraction(v, "volume_fraction")?;
                self.in_range(
                    f,
                    v,
                    "volume_fraction",
                    Bound::Open(0.0),
                    Bound::Closed(1.0),
                    "",
                )
            });
        let penalty = match keys.get("penalty") {
            None => Some(3.0),
            Some(v) => self
                .number(v, "penalty")
                .and_then(|x| self.in_range(x, v, "penalty", Bound::Closed(1.0), Bound::None, "")),
        };
        let filter_radius = match keys.get("filter_radius") {
            None => self.voxel.map(|h| 1.5 * h),
            Some(v) => self
                .quantity(v, Dim::Length, "filter_radius")
                .and_then(|r| {
                    let h = self.voxel?;
                    self.in_range(
                        r,
                        v,
                        "filter_radius",
                        Bound::Open(0.0),
                        Bound::Closed(MAX_FILTER_RADIUS_VOXELS * h),
                        "mm",
                    )
                }),
        };
        let max_iterations = match keys.get("max_iterations") {
            None => Some(200),
            Some(v) => self.integer(v, "max_iterations", 1, MAX_ITERATIONS),
        };
        let tolerance = match keys.get("tolerance") {
            None => Some(0.01),
            Some(v) => self
                .number(v, "tolerance")
                .and_then(|x| self.in_range(x, v, "tolerance", Bound::Open(0.0), Bound::None, "")),
        };
        let move_limit = match keys.get("move_limit") {
            None => Some(0.2),
            Some(v) => self.number(v, "move_limit").and_then(|x| {
                self.in_range(x, v, "move_limit", Bound::Open(0.0), Bound::Closed(1.0), "")
            }),
        };
        Some(Optimize {
            volume_fraction: vf?,
            penalty: penalty?,
            filter_radius: filter_radius?,
            max_iterations: max_iterations?,
            tolerance: tolerance?,
            move_limit: move_limit?,
        })
    }

    fn lattice(&mut self, b: &ast::Block) -> Option<Lattice> {
        let keys = self.keys(b, &[]);
        let cell = self.require(&keys, "cell", "bcc").and_then(|v| {
            match &v.kind {
                ValueKind::Word(w) if w == "bcc" => Some(CellKind::Bcc),
                ValueKind::Word(w) => {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::unknown_cell",
                            format!("unknown cell `{w}`"),
                        )
                        .with_label(v.span, "not a supported cell")
                        .with_help("the supported cells are: `bcc` (body-centred cubic, the source paper's cell)"),
                    );
                    None
                }
                other => {
                    self.wrong_type(v.span, "cell", "a cell name", other.describe(), "bcc");
                    None
                }
            }
        });
        let grading = self
            .require(&keys, "grading", "density(min = 20 %, max = 62 %)")
            .and_then(|v| self.grading(v));
        let sides = match keys.get("sides") {
            None => Some(8),
            Some(v) => self.integer(v, "sides", 3, MAX_SIDES),
        };
        let tolerance = match keys.get("tolerance") {
            None => self.voxel.map(|h| h / 100.0),
            Some(v) => self.quantity(v, Dim::Length, "tolerance").and_then(|t| {
                let h = self.voxel?;
                self.in_range(
                    t,
                    v,
                    "tolerance",
                    Bound::Closed(MIN_TOLERANCE_REL * h),
                    Bound::None,
                    "mm",
                )
            }),
        };
        let trim = match keys.get("trim") {
            None => Some(Trim::Boundary),
            Some(v) => self.word(v, "trim", &["boundary", "none"]).map(|w| {
                if w == "boundary" {
                    Trim::Boundary
                } else {
                    Trim::None
                }
            }),
        };
        Some(Lattice {
            cell: cell?,
            grading: grading?,
            sides: sides?,
            tolerance: tolerance?,
            trim: trim?,
        })
    }

    fn grading(&mut self, v: &Value) -> Option<Grading> {
        self.spans.grading = Some(v.span);
        let example = "density(min = 20 %, max = 62 %)` or `uniform(30 %)";
        let ValueKind::Call { name, args } = &v.kind else {
            self.wrong_type(
                v.span,
                "grading",
                "`density(...)` or `uniform(...)`",
                v.kind.describe(),
                example,
            );
            return None;
        };
        // A cell volume fraction must be positive: a strut of diameter zero is no cell.
        let frac = |s: &mut Self, v: &Value, key: &str| {
            let f = s.fraction(v, key)?;
            s.in_range(f, v, key, Bound::Open(0.0), Bound::Closed(1.0), "")
        };
        match name.name.as_str() {
            "density" => {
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
                                    Some(s) => format!("did you mean `{s}`? write `density(min = 20 %, max = 62 %)`"),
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
                let (min_a, max_a) = (min?, max?);
                self.spans.grading_min = Some(min_a.value.span);
                self.spans.grading_max = Some(max_a.value.span);
                let lo = frac(self, &min_a.value, "min");
                let hi = frac(self, &max_a.value, "max");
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
                frac(self, &args[0].value, "uniform").map(Grading::Uniform)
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

    fn dfam(&mut self, b: &ast::Block) -> Option<Dfam> {
        let keys = self.keys(b, &[]);
        let mut ok = true;
        let mut d = Dfam::default();
        for key in keys::keys_of("dfam") {
            if let Some(v) = keys.get(key) {
                self.spans.dfam.insert(key, v.span);
            }
        }
        let positive_length = |s: &mut Self, key: &str| -> Result<Option<f64>, ()> {
            let Some(v) = keys.get(key) else {
                return Ok(None);
            };
            let x = s.quantity(v, Dim::Length, key).ok_or(())?;
            s.in_range(x, v, key, Bound::Open(0.0), Bound::None, "mm")
                .map(Some)
                .ok_or(())
        };
        match positive_length(self, "min_strut_diameter") {
            Ok(x) => d.min_strut_diameter = x,
            Err(()) => ok = false,
        }
        match positive_length(self, "max_strut_diameter") {
            Ok(x) => d.max_strut_diameter = x,
            Err(()) => ok = false,
        }
        match positive_length(self, "min_pore") {
            Ok(x) => d.min_pore = x,
            Err(()) => ok = false,
        }
        if let Some(v) = keys.get("self_supporting_angle") {
            // Checked in degrees, the unit people think of build angles in.
            match self
                .quantity(v, Dim::Angle, "self_supporting_angle")
                .and_then(|a| {
                    self.in_range(
                        a.to_degrees(),
                        v,
                        "self_supporting_angle",
                        Bound::Closed(0.0),
                        Bound::Closed(90.0),
                        "deg",
                    )
                    .map(|_| a)
                }) {
                Some(a) => d.self_supporting_angle = Some(a),
                None => ok = false,
            }
        }
        if let Some(v) = keys.get("build_direction") {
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
                        "build_direction",
                        "a direction (`+x`, `-x`, `+y`, `-y`, `+z`, `-z`)",
                        other.describe(),
                        "+z",
                    );
                    ok = false;
                }
            }
        }
        if let Some(v) = keys.get("build_volume") {
            match self.vec3(v, Dim::Length, "build_volume") {
                Some(bv) if bv.iter().all(|x| *x > 0.0) => d.build_volume = Some(bv),
                Some(_) => {
                    self.in_range(0.0, v, "build_volume", Bound::Open(0.0), Bound::None, "mm");
                    ok = false;
                }
                None => ok = false,
            }
        }
        if let (Some(lo), Some(hi)) = (d.min_strut_diameter, d.max_strut_diameter) {
            if lo > hi {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::min_above_max",
                        format!(
                            "`min_strut_diameter` ({} mm) is larger than `max_strut_diameter` ({} mm)",
                            num(lo),
                            num(hi)
                        ),
                    )
                    .with_label(self.spans.dfam["min_strut_diameter"], "min")
                    .with_label(self.spans.dfam["max_strut_diameter"], "max")
                    .with_help("no strut could satisfy both; swap them or relax one"),
                );
                ok = false;
            }
        }
        ok.then_some(d)
    }

    fn analyze(&mut self, b: &ast::Block) -> Option<Analyze> {
        let keys = self.keys(b, &[]);
        const COMPARE: &[&str] = &["uniform", "optimized_uniform"];
        let to_compare = |w: &str| {
            if w == "uniform" {
                Compare::Uniform
            } else {
                Compare::OptimizedUniform
            }
        };
        let compare = match keys.get("compare") {
            None => Some(Vec::new()),
            Some(v) => match &v.kind {
                ValueKind::Vector(items) => {
                    let mut out = Vec::new();
                    let mut ok = true;
                    for item in items {
                        match self.word(item, "compare", COMPARE) {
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
                    .word(v, "compare", COMPARE)
                    .map(|w| vec![to_compare(w)]),
            },
        };
        let resolution = match keys.get("resolution") {
            None => self.voxel.map(|h| h / 10.0),
            Some(v) => self.quantity(v, Dim::Length, "resolution").and_then(|r| {
                let h = self.voxel?;
                self.in_range(r, v, "resolution", Bound::Open(0.0), Bound::Closed(h), "mm")
            }),
        };
        if let (Some(r), Some(g)) = (resolution, self.grid) {
            let s = g.size();
            let elements = (s[0] / r) * (s[1] / r) * (s[2] / r);
            if elements > MAX_ANALYZE_ELEMENTS {
                let span = keys.get("resolution").map_or(keys.header, |v| v.span);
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

    fn output(&mut self, b: &ast::Block, design: &str) -> Option<Output> {
        let keys = self.keys(b, &[]);
        let mut out = default_output(design);
        let mut ok = true;
        let mesh_ext = MeshFormat::ALL.map(MeshFormat::extension);
        for key in ["mesh", "report", "preview", "density"] {
            let Some(v) = keys.get(key) else { continue };
            let (allowed, example): (&[&str], &str) = match key {
                "mesh" => (&mesh_ext[..], "\"part.stl\""),
                "report" => (&["json"], "\"part.report.json\""),
                "preview" => (&["png"], "\"part.png\""),
                _ => (&["vti"], "\"part.vti\""),
            };
            let Some(s) = self.string(v, key, example) else {
                ok = false;
                continue;
            };
            let path = PathBuf::from(s);
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .map(|e| e.to_ascii_lowercase());
            let valid_name = !s.trim().is_empty() && !s.ends_with('/') && !s.ends_with('\\');
            match ext {
                Some(e) if valid_name && allowed.contains(&e.as_str()) => match key {
                    "mesh" => {
                        out.mesh_format = MeshFormat::from_extension(&e).unwrap_or(MeshFormat::Stl);
                        out.mesh = path;
                    }
                    "report" => out.report = path,
                    "preview" => out.preview = Some(path),
                    _ => out.density = Some(path),
                },
                _ => {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::bad_extension",
                            format!(
                                "`{key}` must be a file name ending in {}",
                                allowed
                                    .iter()
                                    .map(|e| format!("`.{e}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                        .with_label(v.span, "the format is chosen by the extension")
                        .with_help(format!("for example `{key} = {example}`")),
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    /// The rules between blocks (LANGUAGE.md "Blocks and keys").
    fn cross_rules(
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
                    .with_help(
                        "add `load tip { on = edge(x_max, y_min)  force = [0 N, -10 N, 0 N] }`",
                    ),
                );
            }
        }
        if let (Some(a), None) = (analyze, optimize) {
            let keys: Keys<'_> = self.quiet_keys(a);
            if let Some(v) = keys.get("compare") {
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
        }
        // The part must fit the printer. The box is the part's bounding box (trimming only
        // removes material inside it); rotation about the build direction is free.
        if let (
            Some(Dfam {
                build_volume: Some(bv),
                build_direction,
                ..
            }),
            Some(g),
        ) = (dfam, self.grid)
        {
            let s = g.size();
            let up = match build_direction.axis {
                Axis::X => 0,
                Axis::Y => 1,
                Axis::Z => 2,
            };
            let flat: Vec<f64> = (0..3).filter(|&a| a != up).map(|a| s[a]).collect();
            let fits = s[up] <= bv[2]
                && ((flat[0] <= bv[0] && flat[1] <= bv[1])
                    || (flat[0] <= bv[1] && flat[1] <= bv[0]));
            if !fits {
                let mut d = Diagnostic::error(
                    "fgl::dfam::build_volume",
                    format!(
                        "the part ({} × {} × {} mm) does not fit the build volume ({} × {} × {} mm) when built along {}",
                        num(s[0]), num(s[1]), num(s[2]), num(bv[0]), num(bv[1]), num(bv[2]),
                        direction_text(*build_direction)
                    ),
                )
                .with_help("choose another `build_direction`, a larger printer, or a smaller domain");
                if let Some(sp) = self.spans.domain_size {
                    d = d.with_label(sp, "the part's size");
                }
                if let Some(sp) = self.spans.dfam.get("build_volume") {
                    d = d.with_label(*sp, "the printer's build volume");
                }
                self.err(d);
            }
        }
    }

    /// The supports must hold the part against every rigid motion (see `rigid`).
    fn held(&mut self, top: &TopBlocks<'_>, supports: &[Support], grid: Grid) {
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
        let before = self.diags.len();
        let k = self.keys(b, &[]);
        self.diags.truncate(before);
        k
    }
}

pub fn direction_text(d: Direction) -> String {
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

/// "support `root`" — how messages name a named block.
fn block_title(b: &ast::Block) -> String {
    match &b.name {
        Some(n) => format!("{} `{}`", b.kind.name, n.name),
        None => format!("`{}`", b.kind.name),
    }
}

fn default_output(design: &str) -> Output {
    Output {
        mesh: PathBuf::from(format!("{design}.stl")),
        mesh_format: MeshFormat::Stl,
        report: PathBuf::from(format!("{design}.report.json")),
        preview: None,
        density: None,
        skeleton: None,
    }
}

fn block_example(kind: &str) -> &'static str {
    match kind {
        "domain" => "`domain { size = [20 mm, 10 mm, 1 mm]  voxel = 1 mm }`",
        "material" => "`material { youngs_modulus = 21 GPa  poisson_ratio = 0.3 }`",
        _ => "`lattice { cell = bcc  grading = uniform(30 %) }`",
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
    let (lo, hi) = design.lattice.grading.range();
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

#[cfg(test)]
mod tests;
