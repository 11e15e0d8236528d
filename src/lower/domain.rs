//! The `domain` block: the voxel grid (size, voxel edge, the whole-number-of-voxels rule,
//! the size limit) and the `void` / `solid` regions resolved to a kind per voxel.

use super::body::translated;
use super::keys::Keys;
use super::polygon::{self, Defect, MAX_POLYGON_VERTICES};
use super::table::{BODY, BOX, CYLINDER, ORIGIN, POLYGON, REGION_MESH, SIZE, VOXEL, Z};
use super::values::{num, Dim};
use super::Lowerer;
use crate::diag::{Diagnostic, Span};
use crate::ir::{BodyFile, Grid, RegionShape, VoxelKind};
use crate::syntax::ast::{Block, Value, ValueKind};
use std::collections::BTreeMap;

/// Most voxels a domain may have. Every later stage holds a few doubles per voxel and the
/// optimizer three displacement unknowns per node; 50 million voxels is about 8 GB of
/// solver state, the most a large workstation can hold. Past that, fglc refuses with this
/// number instead of failing to allocate.
pub const MAX_VOXELS: usize = 50_000_000;

/// Relative tolerance of the whole-number-of-voxels rule (LANGUAGE.md: 1e-9), so that
/// `size = [0.3 mm, ...]` with `voxel = 0.1 mm` passes although 0.3 / 0.1 ≠ 3 in binary.
pub const WHOLE_VOXELS_REL_TOL: f64 = 1e-9;

/// Most voxel visits all regions of a domain may take together (each region is visited
/// once, to apply it): ten domains' worth. Only a spec with very many
/// regions, each covering most of a large domain, reaches it.
pub const MAX_REGION_WORK: u64 = 10 * MAX_VOXELS as u64;

/// A region after lowering: which voxels it holds, as a set of voxel columns `(i, j)` and
/// a range of layers `k`. Kept in this form, not as a list of voxels, so that a region
/// covering 50 million voxels costs no memory beyond the voxel kinds themselves.
pub(super) struct Region {
    pub(super) solid: bool,
    pub(super) columns: Columns,
    pub(super) layers: std::ops::Range<usize>,
}

pub(super) enum Columns {
    /// `i` in the first range, `j` in the second (a box).
    Rect(std::ops::Range<usize>, std::ops::Range<usize>),
    /// A mask of `nx × ny` columns (a polygon).
    Mask(Vec<bool>),
    /// A mask of every voxel (a cylinder or a mesh); `layers` is then `0..1`.
    Voxels(Vec<bool>),
}

impl Region {
    /// Visit the index of every voxel of the region, in ascending order.
    fn visit(&self, grid: Grid, mut f: impl FnMut(usize)) {
        for k in self.layers.clone() {
            match &self.columns {
                Columns::Rect(ri, rj) => {
                    for j in rj.clone() {
                        for i in ri.clone() {
                            f(grid.voxel_index(i, j, k));
                        }
                    }
                }
                Columns::Mask(m) => {
                    for (c, _) in m.iter().enumerate().filter(|(_, b)| **b) {
                        f(grid.voxel_index(c % grid.nx, c / grid.nx, k));
                    }
                }
                Columns::Voxels(m) => {
                    for (v, _) in m.iter().enumerate().filter(|(_, b)| **b) {
                        f(v);
                    }
                }
            }
        }
    }

    /// The cost of one visit, in steps.
    fn work(&self, grid: Grid) -> u64 {
        let per_layer = match &self.columns {
            Columns::Rect(ri, rj) => (ri.len() * rj.len()) as u64,
            Columns::Mask(_) => (grid.nx * grid.ny) as u64,
            Columns::Voxels(_) => grid.num_voxels() as u64,
        };
        per_layer * self.layers.len() as u64
    }
}

/// The voxel indices `0..n` along one axis whose centres `(idx + ½)·h` lie in `[lo, hi]`,
/// decided with exactly that formula (the first guess from division is only a start).
fn centre_range(lo: f64, hi: f64, h: f64, n: usize) -> std::ops::Range<usize> {
    let centre = |i: usize| (i as f64 + 0.5) * h;
    let guess = |x: f64| (x / h - 0.5).clamp(0.0, n as f64);
    let mut start = (guess(lo).floor() as usize).saturating_sub(1).min(n);
    while start < n && centre(start) < lo {
        start += 1;
    }
    while start > 0 && centre(start - 1) >= lo {
        start -= 1;
    }
    let mut end = ((guess(hi).ceil() as usize) + 2).min(n).max(start);
    while end > start && centre(end - 1) > hi {
        end -= 1;
    }
    while end < n && centre(end) <= hi {
        end += 1;
    }
    start..end
}

/// How a `grid_too_large` error names what is too large.
pub(super) struct GridTooLarge {
    subject: &'static str,
    label: &'static str,
    help: &'static str,
}

impl GridTooLarge {
    pub(super) const DOMAIN: GridTooLarge = GridTooLarge {
        subject: "the domain has",
        label: "too many voxels for this size and voxel",
        help: "use a larger `voxel` or a smaller `size`",
    };
    pub(super) const BODY: GridTooLarge = GridTooLarge {
        subject: "the body's box holds",
        label: "too many voxels for this body and voxel",
        help: "use a larger `voxel`",
    };
}

impl Lowerer {
    /// Lower `domain`: sets `self.voxel`, `self.grid`, `self.kinds`, `self.origin` and the
    /// part's exact geometry (`self.body`, `self.void_shapes`, `self.solid_shapes`).
    pub(super) fn domain(&mut self, block: &Block) {
        self.in_domain = true;
        let keys = self.keys(block, &["void", "solid"]);
        let voxel = self.setting(&keys, &VOXEL);
        let body = keys.get(BODY.name).and_then(|v| {
            self.spans.body = Some(v.span);
            self.body_file(v)
        });
        let body_bad = keys.get(BODY.name).is_some() && body.is_none();
        let origin_v = keys.get(ORIGIN.name);
        let origin = match origin_v {
            Some(v) => self.vec3(v, Dim::Length, ORIGIN.name),
            None => Some(
                body.as_ref()
                    .and_then(|b| b.mesh.bbox())
                    .map_or([0.0; 3], |[lo, _]| lo),
            ),
        };
        let size_v = self.value(&keys, &SIZE);
        if let Some(v) = size_v {
            self.spans.domain_size = Some(v.span);
        } else if keys.get(BODY.name).is_none() {
            self.missing_key(&keys, SIZE.name, "[20 mm, 10 mm, 1 mm]");
        }
        let size = size_v.and_then(|v| self.size(v));
        self.voxel = voxel;
        let Some(origin) = origin else {
            self.in_domain = false;
            return;
        };
        self.origin = origin;
        // The body in the grid's frame.
        let body = body.map(|b| BodyFile {
            mesh: translated(&b.mesh, origin),
            file: b.file,
        });
        match (voxel, size, size_v) {
            (Some(h), Some(size), Some(sv)) => self.grid = self.grid(h, size, sv),
            (Some(h), None, None) => {
                if let (Some(b), Some(bv)) = (&body, keys.get(BODY.name)) {
                    self.grid = self.body_grid(h, b, bv.span);
                }
            }
            _ => {}
        }
        if let (Some(grid), Some(b)) = (self.grid, &body) {
            self.body_kinds(grid, b, keys.get(BODY.name).map_or(keys.header, |v| v.span));
        }
        self.body = body;
        if let Some(grid) = self.grid.filter(|_| !body_bad) {
            self.regions(&keys, grid);
        }
        self.in_domain = false;
    }

    fn size(&mut self, v: &Value) -> Option<[f64; 3]> {
        if self.bare_list(v, Dim::Length, SIZE.name) {
            return None;
        }
        let xs = self.merging(|s| {
            s.vector(v, SIZE.name, 3, "[20 mm, 10 mm, 1 mm]", |s, item| {
                let x = s.quantity(item, Dim::Length, SIZE.name)?;
                s.within(&SIZE, x, item)
            })
        })?;
        Some([xs[0], xs[1], xs[2]])
    }

    fn grid(&mut self, h: f64, size: [f64; 3], size_v: &Value) -> Option<Grid> {
        let ValueKind::Vector(items) = &size_v.kind else {
            return None;
        };
        let mut n = [0usize; 3];
        let mut ok = true;
        let mut total = 1.0f64;
        for axis in 0..3 {
            let r = size[axis] / h;
            total *= r.max(1.0);
            let span = items[axis].span;
            let name = ["x", "y", "z"][axis];
            if r < 1.0 - WHOLE_VOXELS_REL_TOL {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::smaller_than_voxel",
                        format!(
                            "the domain's {name} size {} mm is smaller than one voxel ({} mm)",
                            num(size[axis]),
                            num(h)
                        ),
                    )
                    .with_label(span, "less than one voxel")
                    .with_help(format!(
                        "make the size at least one voxel ({} mm) or the voxel smaller",
                        num(h)
                    )),
                );
                ok = false;
                continue;
            }
            if r > MAX_VOXELS as f64 {
                ok = false;
                continue; // reported below with the total
            }
            let k = r.round();
            if (r - k).abs() > WHOLE_VOXELS_REL_TOL * r {
                let lo = r.floor().max(1.0);
                let hi = r.ceil();
                self.err(
                    Diagnostic::error(
                        "fgl::lower::not_whole_voxels",
                        format!(
                            "the domain's {name} size {} mm is not a whole number of voxels ({} mm each): it is {} voxels",
                            num(size[axis]),
                            num(h),
                            num(r)
                        ),
                    )
                    .with_label(span, "not a multiple of the voxel size")
                    .with_help(format!(
                        "the nearest valid sizes are {} mm ({} voxels) and {} mm ({} voxels)",
                        num(lo * h),
                        lo,
                        num(hi * h),
                        hi
                    )),
                );
                ok = false;
                continue;
            }
            n[axis] = k as usize;
        }
        if self.too_many_voxels(total, GridTooLarge::DOMAIN, size_v.span) || !ok {
            return None;
        }
        Some(self.all_design(n, h))
    }

    /// Whether `total` (the exact voxel count, before any clamping) exceeds `MAX_VOXELS`;
    /// if so, a `grid_too_large` error says so.
    pub(super) fn too_many_voxels(&mut self, total: f64, what: GridTooLarge, span: Span) -> bool {
        if total <= MAX_VOXELS as f64 {
            return false;
        }
        self.err(
            Diagnostic::error(
                "fgl::lower::grid_too_large",
                format!(
                    "{} about {total:.3e} voxels; fglc handles at most {MAX_VOXELS} (50 million)",
                    what.subject
                ),
            )
            .with_label(span, what.label)
            .with_help(what.help),
        );
        true
    }

    /// The grid of `n` voxels of edge `h`, every voxel design space until regions say
    /// otherwise.
    pub(super) fn all_design(&mut self, n: [usize; 3], h: f64) -> Grid {
        let grid = Grid::new(crate::ir::Dims::new(n), h);
        self.kinds = vec![VoxelKind::Design; grid.num_voxels()];
        grid
    }

    fn regions(&mut self, keys: &Keys<'_>, grid: Grid) {
        let mut names: BTreeMap<&str, Span> = BTreeMap::new();
        let mut regions = Vec::new();
        let mut work = 0u64;
        for b in &keys.blocks {
            let kind = b.kind.name.as_str();
            let Some(name) = &b.name else {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::missing_name",
                        format!("a `{kind}` region needs a name"),
                    )
                    .with_label(b.kind.span, "no name")
                    .with_help(format!("write `{kind} hole {{ ... }}`")),
                );
                continue;
            };
            if let Some(first) = names.get(name.name.as_str()) {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::duplicate_name",
                        format!("two regions are named `{}`", name.name),
                    )
                    .with_label(name.span, "named again here")
                    .with_note(*first, "first named here")
                    .with_help("give each `void` and `solid` region its own name"),
                );
                continue;
            }
            names.insert(name.name.as_str(), name.span);
            if let Some(r) = self.region(b, grid) {
                work += r.work(grid);
                if work > MAX_REGION_WORK {
                    self.err(
                        Diagnostic::error(
                            "fgl::lower::regions_too_large",
                            format!(
                                "the regions of this domain would take more than {MAX_REGION_WORK} voxel visits to resolve"
                            ),
                        )
                        .with_label(b.kind.span.join(name.span), "the limit is passed here")
                        .with_help("use fewer or smaller `void` and `solid` regions, or a larger voxel"),
                    );
                    return;
                }
                regions.push(r);
            }
        }
        // Solid regions first, then void: where the two overlap, void wins (removing
        // material is the stronger statement, and a solid rim around a hole is written as
        // a solid region with a void inside it).
        let kinds = &mut self.kinds;
        for r in regions.iter().filter(|r| r.solid) {
            r.visit(grid, |v| kinds[v] = VoxelKind::Solid);
        }
        for r in regions.iter().filter(|r| !r.solid) {
            r.visit(grid, |v| kinds[v] = VoxelKind::Void);
        }
        if !self.kinds.is_empty() && self.kinds.iter().all(|k| *k == VoxelKind::Void) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::all_void",
                    "the `void` regions remove every voxel of the domain",
                )
                .with_label(keys.header, "nothing is left of this domain")
                .with_help("make the void regions smaller"),
            );
        }
    }

    fn region(&mut self, b: &Block, grid: Grid) -> Option<Region> {
        let keys = self.keys(b, &[]);
        let solid = b.kind.name == "solid";
        let what = format!(
            "{} `{}`",
            b.kind.name,
            b.name.as_ref().map_or("", |n| &n.name)
        );
        let z = keys.get(Z.name);
        let shapes: Vec<(&str, &Value)> = [BOX.name, CYLINDER.name, POLYGON.name, REGION_MESH.name]
            .into_iter()
            .filter_map(|k| keys.get(k).map(|v| (k, v)))
            .collect();
        let (shape, sv) = match shapes.as_slice() {
            [] => {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::missing_shape",
                        format!("the {what} region has no shape"),
                    )
                    .with_label(keys.header, "needs `box`, `cylinder`, `polygon` or `mesh`")
                    .with_help(
                        "add `box = box([x0, y0, z0], [x1, y1, z1])`, `cylinder = cylinder([x0, y0, z0], [x1, y1, z1], r)`, `polygon = [[x, y], [x, y], [x, y]]` or `mesh = \"keepout.stl\"`",
                    ),
                );
                return None;
            }
            [(k1, v1), (k2, v2), ..] => {
                let (k1, k2) = (*k1, *k2);
                self.err(
                    Diagnostic::error(
                        "fgl::lower::two_shapes",
                        format!("the {what} region has both a `{k1}` and a `{k2}`"),
                    )
                    .with_label(v1.span, format!("a {k1}"))
                    .with_label(v2.span, format!("and a {k2}"))
                    .with_help("a region holds one shape; split it into two regions"),
                );
                return None;
            }
            [(k, v)] => (*k, *v),
        };
        if let (Some(zv), false) = (z, shape == POLYGON.name) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::z_without_polygon",
                    format!("`z` limits a polygon's extrusion; a {shape} has its own z range"),
                )
                .with_label(zv.span, format!("not used by a {shape}"))
                .with_help(format!(
                    "remove `z`, or give the {shape}'s z range in {}",
                    match shape {
                        "box" => "its corners",
                        "cylinder" => "its axis points",
                        _ => "its file",
                    }
                )),
            );
        }
        let region = match shape {
            "box" => self.box_region(sv, solid, grid)?,
            "polygon" => {
                self.polygon_spans.push(sv.span);
                self.polygon_region(sv, z, solid, grid)?
            }
            "cylinder" => self.exact_region(sv, false, solid, grid)?,
            _ => self.exact_region(sv, true, solid, grid)?,
        };
        let shape_box = Some(sv);
        let shape_poly: Option<&Value> = None;
        let count = match &region.columns {
            Columns::Rect(ri, rj) => ri.len() * rj.len() * region.layers.len(),
            Columns::Mask(m) | Columns::Voxels(m) => {
                m.iter().filter(|b| **b).count() * region.layers.len()
            }
        };
        if count == 0 {
            self.err(
                Diagnostic::error(
                    "fgl::lower::empty_region",
                    format!("the {what} region holds no voxel"),
                )
                .with_label(
                    shape_box.or(shape_poly).map_or(keys.header, |v| v.span),
                    "no voxel centre lies inside this shape",
                )
                .with_help(format!(
                    "a voxel belongs to a region when its centre is inside the shape; the domain is [0, {}] × [0, {}] × [0, {}] mm and voxel centres are at odd multiples of {} mm",
                    num(grid.size()[0]),
                    num(grid.size()[1]),
                    num(grid.size()[2]),
                    num(grid.voxel / 2.0)
                )),
            );
            return None;
        }
        Some(region)
    }

    /// A `box` region: the voxels whose centres lie inside the box.
    fn box_region(&mut self, bv: &Value, solid: bool, grid: Grid) -> Option<Region> {
        let [lo, hi] = self.box_corners(bv, "box")?;
        self.push_shape(solid, RegionShape::Box { lo, hi });
        let h = grid.voxel;
        Some(Region {
            solid,
            columns: Columns::Rect(
                centre_range(lo[0], hi[0], h, grid.nx),
                centre_range(lo[1], hi[1], h, grid.ny),
            ),
            layers: centre_range(lo[2], hi[2], h, grid.nz),
        })
    }

    /// A `polygon` region: the voxel columns whose centres lie inside the polygon,
    /// through the whole height or the layers whose centres lie in `z`.
    fn polygon_region(
        &mut self,
        pv: &Value,
        z: Option<&Value>,
        solid: bool,
        grid: Grid,
    ) -> Option<Region> {
        let o = self.origin;
        let pts: Vec<[f64; 2]> = self
            .polygon(pv)?
            .into_iter()
            .map(|p| [p[0] - o[0], p[1] - o[1]])
            .collect();
        let (z0, z1) = match z {
            None => (f64::NEG_INFINITY, f64::INFINITY),
            Some(zv) => {
                let xs = self.vector(zv, "z", 2, "[0 mm, 1 mm]", |s, item| {
                    s.quantity(item, Dim::Length, "z")
                })?;
                (xs[0].min(xs[1]) - o[2], xs[0].max(xs[1]) - o[2])
            }
        };
        // Decide each column of voxel centres once, then extrude.
        let columns = match polygon::fill_columns(&pts, grid.nx, grid.ny, grid.voxel) {
            Ok(c) => c,
            Err(work) => {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::region_too_complex",
                        format!(
                            "filling this polygon on the voxel grid would take about {work} edge crossings; fglc allows at most {}",
                            polygon::MAX_FILL_CROSSINGS
                        ),
                    )
                    .with_label(pv.span, "too many vertices for this many voxel rows")
                    .with_help("use fewer vertices or a larger voxel"),
                );
                return None;
            }
        };
        Some(Region {
            solid,
            columns: Columns::Mask(columns),
            layers: centre_range(z0, z1, grid.voxel, grid.nz),
        })
    }

    /// `box([x0, y0, z0], [x1, y1, z1])` → (min corner, max corner), corners in any order.
    pub(super) fn box_corners(&mut self, v: &Value, key: &str) -> Option<[[f64; 3]; 2]> {
        let ValueKind::Call { name, args } = &v.kind else {
            self.wrong_type(
                v.span,
                key,
                "a box",
                v.kind.describe(),
                "box([0 mm, 0 mm, 0 mm], [5 mm, 5 mm, 1 mm])",
            );
            return None;
        };
        if name.name != "box" || args.len() != 2 || args.iter().any(|a| a.name.is_some()) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::bad_box",
                    format!("`{key}` needs `box(corner, corner)`"),
                )
                .with_label(v.span, "not a box with two corners")
                .with_help("write `box([x0, y0, z0], [x1, y1, z1])`, e.g. `box([0 mm, 0 mm, 0 mm], [5 mm, 5 mm, 1 mm])`"),
            );
            return None;
        }
        let a = self.vec3(&args[0].value, Dim::Length, key);
        let b = self.vec3(&args[1].value, Dim::Length, key);
        let (a, b) = (self.to_grid(a?), self.to_grid(b?));
        let lo = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
        let hi = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
        Some([lo, hi])
    }

    fn polygon(&mut self, v: &Value) -> Option<Vec<[f64; 2]>> {
        let example = "[[5 mm, 2 mm], [9 mm, 2 mm], [7 mm, 6 mm]]";
        let ValueKind::Vector(items) = &v.kind else {
            self.wrong_type(
                v.span,
                "polygon",
                "a list of points",
                v.kind.describe(),
                example,
            );
            return None;
        };
        if self.bare_list(v, Dim::Length, "polygon") {
            return None;
        }
        let mut pts = Vec::with_capacity(items.len());
        let mut spans = Vec::with_capacity(items.len());
        let ok = self.merging(|s| {
            let mut ok = true;
            for item in items {
                match s.vector(item, "polygon", 2, example, |s, c| {
                    s.quantity(c, Dim::Length, "polygon")
                }) {
                    Some(xy) => {
                        pts.push([xy[0], xy[1]]);
                        spans.push(item.span);
                    }
                    None => ok = false,
                }
            }
            ok
        });
        if !ok {
            return None;
        }
        // A closing vertex equal to the first one is allowed and dropped.
        if pts.len() > 3 && pts.first() == pts.last() {
            pts.pop();
            spans.pop();
        }
        if pts.len() < 3 || pts.len() > MAX_POLYGON_VERTICES {
            self.err(
                Diagnostic::error(
                    "fgl::lower::polygon_vertices",
                    format!(
                        "a polygon needs 3 to {MAX_POLYGON_VERTICES} vertices, found {}",
                        pts.len()
                    ),
                )
                .with_label(v.span, format!("{} vertices", pts.len()))
                .with_help(format!("for example `polygon = {example}`")),
            );
            return None;
        }
        let n = pts.len();
        match polygon::check_simple(&pts) {
            Ok(()) => Some(pts),
            Err(defect) => {
                let d = Diagnostic::error(
                    "fgl::lower::polygon_not_simple",
                    "the polygon is not simple",
                );
                let d = match defect {
                    Defect::RepeatedVertex(i) => d
                        .with_label(spans[i], "this vertex")
                        .with_label(spans[(i + 1) % n], "is repeated here")
                        .with_help("remove the repeated vertex"),
                    Defect::EdgesMeet(i, j) => d
                        .with_label(spans[i].join(spans[(i + 1) % n]), "this edge")
                        .with_label(spans[j].join(spans[(j + 1) % n]), "meets this edge")
                        .with_help("the polygon's edges must not cross or touch; list the vertices in order around the outline"),
                    Defect::ZeroArea => d
                        .with_label(v.span, "all vertices lie on one line")
                        .with_help("a polygon needs an area; move a vertex off the line"),
                };
                self.err(d);
                None
            }
        }
    }
}
