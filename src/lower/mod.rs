//! Checking and lowering: the spanned AST of a spec → `ir::Design`.
//!
//! This pass owns everything LANGUAGE.md says about meaning: which blocks and keys exist,
//! their types, units, ranges and defaults (one key table, `table.rs`); unit conversion to
//! mm / N / MPa / rad (`values.rs`); selections resolved to grid nodes (`select.rs`);
//! `void`/`solid` regions resolved to voxel kinds (`domain.rs`); the rules between blocks
//! (`top.rs`); duplicates (`keys.rs`). Each block has its own file.
//!
//! Invariants: lowering collects every independent error of a file (each reader returns
//! `None` after reporting, and lowering goes on) and returns them sorted by position, so
//! one run shows them all; it returns a `Design` only when no error was reported; it
//! depends on no later stage. The DFAM rule that needs the cell's volume-fraction →
//! strut-diameter map lives in [`check_dfam_against_map`], which takes the map as a
//! parameter: the map belongs to the cell stage.

mod analyze;
mod body;
mod boundary;
mod cases;
mod cell_size;
mod dfam;
mod domain;
mod keys;
mod lattice;
mod material;
mod optimize;
mod output;
mod polygon;
pub(crate) mod rigid;
mod select;
mod suggest;
mod table;
mod top;
mod units;
mod values;

pub use dfam::check_dfam_against_map;

use crate::diag::{Diagnostic, SourceFile, Span};
use crate::ir::*;
use crate::syntax::ast;
use std::collections::BTreeMap;

/// Most errors of meaning reported for one file (clang's default error limit); a last one
/// says how many more there are and where the next is. A file with thousands of errors
/// (a generated or corrupted one) then prints a screenful, not a book, and rendering —
/// whose cost grows with the source per error shown — stays linear in the file.
pub const MAX_ERRORS: usize = 20;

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
    /// The value of `lattice.cell_size`, when given.
    pub cell_size: Option<Span>,
    /// The `on` value of each `load` block, by the load's name (`driver::spec` fills it
    /// from the syntax tree).
    pub loads: BTreeMap<String, Span>,
    /// `domain.body`'s value, when given.
    pub body: Option<Span>,
    /// `lattice.skin`'s value, when given.
    pub skin: Option<Span>,
    /// `lattice.cell`'s value, when given.
    pub cell: Option<Span>,
}

/// The meshes a spec names (`domain.body`, `mesh` regions), by the path as written, read and
/// checked by the driver (`driver::spec`): lowering reads no file.
pub type Files = BTreeMap<String, crate::mesh::Mesh>;

/// The files a parsed spec names, with the span of each path, in source order: the
/// `domain.body` string and every region's `mesh` string (other values are left to
/// lowering to report).
pub fn referenced_files(spec: &ast::Spec) -> Vec<(String, Span)> {
    use ast::{Item, ValueKind};
    let mut out = Vec::new();
    let string = |items: &[Item], key: &str, out: &mut Vec<(String, Span)>| {
        for i in items {
            if let Item::Assign(a) = i {
                if let (true, ValueKind::Str { value, .. }) = (a.key.name == key, &a.value.kind) {
                    out.push((value.clone(), a.value.span));
                }
            }
        }
    };
    for item in &spec.items {
        let Item::Block(d) = item else { continue };
        if d.kind.name != "domain" {
            continue;
        }
        string(&d.items, "body", &mut out);
        for i in &d.items {
            if let Item::Block(r) = i {
                if r.kind.name == "void" || r.kind.name == "solid" {
                    string(&r.items, "mesh", &mut out);
                }
            }
        }
    }
    out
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

/// Lower a parsed spec that names no file (a named file is an error: see [`lower_with`]).
pub fn lower(spec: &ast::Spec) -> Result<(Design, DesignSpans), Vec<Diagnostic>> {
    lower_with(spec, &Files::new())
}

/// Lower a parsed spec with the meshes it names (`referenced_files`), as the driver read
/// them.
pub fn lower_with(
    spec: &ast::Spec,
    files: &Files,
) -> Result<(Design, DesignSpans), Vec<Diagnostic>> {
    let mut l = Lowerer {
        files: files.clone(),
        ..Lowerer::default()
    };
    l.spans.design = spec.name.span;
    let design = l.design(spec);
    let mut diags = l.diags;
    // Source order, so the rendered list reads top to bottom; stable, so two errors at one
    // place keep the order they were found in.
    diags.sort_by_key(position);
    cap(&mut diags, l.dropped);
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

/// Where a diagnostic sorts: the start of its first label.
fn position(d: &Diagnostic) -> usize {
    d.labels.first().map_or(0, |l| l.span.start)
}

/// While lowering, at most twice this many diagnostics are held: past that, the ones
/// furthest down the file are dropped (and counted), since only the first
/// [`MAX_ERRORS`] + 1 are shown. So memory stays bounded however many errors a file has.
const KEEP_ERRORS: usize = 1024;

/// Keep the first [`MAX_ERRORS`] diagnostics (sorted) and say how many more there are;
/// `dropped` were dropped earlier for lying further down the file.
fn cap(diags: &mut Vec<Diagnostic>, dropped: usize) {
    if diags.len() <= MAX_ERRORS {
        return;
    }
    let more = diags.len() - MAX_ERRORS + dropped;
    let next = diags[MAX_ERRORS]
        .labels
        .first()
        .map_or(Span::default(), |l| l.span);
    diags.truncate(MAX_ERRORS);
    diags.push(
        Diagnostic::error(
            "fgl::lower::too_many_errors",
            format!(
                "{more} more error{} not shown",
                if more == 1 { "" } else { "s" }
            ),
        )
        .with_label(next, "the next one is here")
        .with_help(format!(
            "fglc shows the first {MAX_ERRORS} errors of a file; fix these and run it again"
        )),
    );
}

/// The state of one lowering run.
#[derive(Default)]
pub(crate) struct Lowerer {
    diags: Vec<Diagnostic>,
    /// Diagnostics dropped for lying further down the file than [`KEEP_ERRORS`] others.
    dropped: usize,
    /// While set, diagnostics are not recorded (a block read a second time).
    quiet: bool,
    /// Voxel edge (mm), once `domain` is lowered; `None` if it failed.
    voxel: Option<f64>,
    /// True while lowering `domain`, where the `voxel` unit is not allowed.
    in_domain: bool,
    grid: Option<Grid>,
    kinds: Vec<VoxelKind>,
    spans: DesignSpans,
    /// The meshes the spec names, as the driver read them.
    files: Files,
    /// The grid's minimum corner in the spec's frame, once `domain` is lowered.
    origin: [f64; 3],
    /// `domain.body` in the grid's frame.
    body: Option<BodyFile>,
    /// The exact shapes of the `void` and `solid` regions, in the grid's frame.
    void_shapes: Vec<RegionShape>,
    solid_shapes: Vec<RegionShape>,
    /// Where `polygon` regions and exact-only (`cylinder`, `mesh`) regions are written.
    polygon_spans: Vec<Span>,
    exact_spans: Vec<Span>,
    /// Names that an unknown name was taken to be a misspelling of (`material`,
    /// `material.youngs_modulus`): their "missing" errors would only repeat the same fix.
    misspelt: std::collections::BTreeSet<String>,
}

impl Lowerer {
    fn design(&mut self, spec: &ast::Spec) -> Option<Design> {
        let top = self.top_blocks(spec);
        self.required_blocks(spec, &top);
        if let Some(b) = top.single.get("domain") {
            self.domain(b);
        }
        let material = top.single.get("material").and_then(|b| self.material(b));
        let supports = self.supports(&top.supports);
        let loads = self.loads(&top.loads);
        let loads = self.cases(&top.cases, loads);
        let optimize = top.single.get("optimize").and_then(|b| self.optimize(b));
        let lattice = top.single.get("lattice").and_then(|b| self.lattice(b));
        let dfam = match top.single.get("dfam") {
            Some(b) => self.dfam(b),
            None => Some(Dfam::default()),
        };
        let analyze = top.single.get("analyze").and_then(|b| self.analyze(b));
        let output = match top.single.get("output") {
            Some(b) => self.output(b, &spec.name.name),
            None => Some(output::default_output(&spec.name.name)),
        };
        self.cross_rules(spec, &top, lattice.as_ref(), dfam.as_ref());
        let partly_void = lattice
            .as_ref()
            .and_then(|l| self.partly_void_cell(l.cell_size));
        if let (Some(sup), Some(grid)) = (supports.as_ref(), self.grid) {
            if !sup.is_empty() && (optimize.is_some() || analyze.is_some()) {
                self.held(&top, sup, grid);
            }
        }
        let (loads, cases) = loads?;
        let part = self.part(lattice.as_ref(), partly_void.is_some());
        if let Some(l) = &lattice {
            let cut = part.is_some() && l.trim == crate::ir::Trim::Boundary;
            self.cells_fit(l, top.single.get("analyze").copied(), partly_void, cut);
        }
        if let (Some(l), Some(grid)) = (&lattice, self.grid) {
            self.skin_fits(l, grid);
        }
        Some(Design {
            name: spec.name.name.clone(),
            grid: self.grid?,
            voxels: std::mem::take(&mut self.kinds),
            material: material?,
            supports: supports?,
            loads,
            cases,
            optimize,
            lattice: lattice?,
            dfam: dfam?,
            analyze,
            output: output?,
            origin: self.origin,
            part,
        })
    }

    /// The part's exact geometry, when the spec needs one (a body, a `cylinder` or `mesh`
    /// region, a skin, or a `box` void under `trim = boundary` with a cell type other than
    /// `bcc` or with a cell of several voxels that the void cuts through (`partly_void`):
    /// neither has a flush cut of its own at a void, so the exact cut makes them flush); a
    /// `polygon` region cannot be part of it.
    fn part(&mut self, lattice: Option<&Lattice>, partly_void: bool) -> Option<Part> {
        let skin = lattice.and_then(|l| l.skin).is_some();
        let flush_voids = lattice.is_some_and(|l| {
            (l.cell != crate::ir::CellKind::Bcc || partly_void)
                && l.trim == crate::ir::Trim::Boundary
        }) && !self.void_shapes.is_empty()
            && self.polygon_spans.is_empty();
        if self.body.is_none() && self.exact_spans.is_empty() && !skin && !flush_voids {
            return None;
        }
        for span in self.polygon_spans.clone() {
            self.err(
                Diagnostic::error(
                    "fgl::lower::polygon_with_body",
                    "a `polygon` region cannot be combined with a `body`, a `cylinder` or `mesh` region or a `skin`",
                )
                .with_label(span, "a polygon region")
                .with_help("the exact cut needs a closed shape: write the region as a `box`, a `cylinder` or a `mesh` (an extruded outline exported as STL)"),
            );
        }
        Some(Part {
            body: self.body.take(),
            voids: std::mem::take(&mut self.void_shapes),
            solids: std::mem::take(&mut self.solid_shapes),
        })
    }

    /// A skin must be thicker than the chord tolerance (else the facets could eat it) and
    /// thinner than a lattice cell (else no lattice is left beside it).
    fn skin_fits(&mut self, l: &Lattice, grid: Grid) {
        let (Some(t), Some(span)) = (l.skin, self.spans.skin) else {
            return;
        };
        let cell = l.cell_edge(grid.voxel);
        if t <= l.tolerance || t >= cell {
            self.err(
                Diagnostic::error(
                    "fgl::lower::skin_thickness",
                    format!(
                        "the skin of {} mm must be thicker than the tolerance ({} mm) and thinner than one lattice cell ({} mm)",
                        values::num(t),
                        values::num(l.tolerance),
                        values::num(cell)
                    ),
                )
                .with_label(span, "this thickness")
                .with_help("a skin thinner than the facets cannot be made; one thicker than a cell leaves no lattice beside it: choose a thickness between the two"),
            );
        }
    }

    fn err(&mut self, d: Diagnostic) {
        if self.quiet {
            return;
        }
        self.diags.push(d);
        if self.diags.len() >= 2 * KEEP_ERRORS {
            // Stable, so the kept ones keep their order of discovery at equal positions.
            self.diags.sort_by_key(position);
            self.dropped += self.diags.len() - KEEP_ERRORS;
            self.diags.truncate(KEEP_ERRORS);
        }
    }
}

/// "support `root`" — how messages name a named block.
fn block_title(b: &ast::Block) -> String {
    match &b.name {
        Some(n) => format!("{} `{}`", b.kind.name, n.name),
        None => format!("`{}`", b.kind.name),
    }
}

#[cfg(test)]
mod tests;
