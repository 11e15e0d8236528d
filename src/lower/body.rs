//! The part's own geometry in the `domain` block: the `body` mesh (as the driver read it),
//! the grid it implies without `size`, its design voxels by exact winding number, the
//! `cylinder` and `mesh` region shapes, and moving spec coordinates into the grid's frame.

use super::domain::{Columns, GridTooLarge, Region, MAX_VOXELS, WHOLE_VOXELS_REL_TOL};
use super::table::BODY;
use super::values::{num, Dim};
use super::Lowerer;
use crate::body::shapes::Shape;
use crate::body::winding::{InsideTest, Side};
use crate::diag::{Diagnostic, Span};
use crate::ir::{BodyFile, Grid, RegionShape, VoxelKind};
use crate::mesh::Mesh;
use crate::syntax::ast::{Value, ValueKind};

impl Lowerer {
    /// `body = "file"`: the mesh the driver read for it.
    pub(super) fn body_file(&mut self, v: &Value) -> Option<BodyFile> {
        let file = self.string(v, BODY.name, "\"part.stl\"")?.to_string();
        match self.files.get(&file) {
            Some(m) => Some(BodyFile {
                file,
                mesh: m.clone(),
            }),
            None => {
                self.err(
                    Diagnostic::error(
                        "fgl::io::not_read",
                        format!("the mesh `{file}` was not read"),
                    )
                    .with_label(v.span, "this file")
                    .with_help("`fglc` reads the files a spec names; the library's `compile` reads none: use `driver::spec::load_design`"),
                );
                None
            }
        }
    }

    /// The grid of a body without `size`: its box from the origin, rounded up to whole
    /// voxels (a box that already is, within the whole-voxels tolerance, is kept).
    pub(super) fn body_grid(&mut self, h: f64, body: &BodyFile, span: Span) -> Option<Grid> {
        let [_, hi] = body.mesh.bbox()?;
        let mut n = [0usize; 3];
        let mut total = 1.0f64;
        for axis in 0..3 {
            let r = hi[axis] / h;
            let k = if (r - r.round()).abs() <= WHOLE_VOXELS_REL_TOL * r.abs() {
                r.round()
            } else {
                r.ceil()
            };
            if k < 1.0 {
                self.err(
                    Diagnostic::error(
                        "fgl::lower::body_below_origin",
                        format!(
                            "the body lies wholly below the origin along {}",
                            ["x", "y", "z"][axis]
                        ),
                    )
                    .with_label(span, "this body")
                    .with_help("move `origin` to the body's minimum corner, or leave it out"),
                );
                return None;
            }
            total *= k;
            n[axis] = k.min(MAX_VOXELS as f64) as usize;
        }
        if self.too_many_voxels(total, GridTooLarge::BODY, span) {
            return None;
        }
        Some(self.all_design(n, h))
    }

    /// The body's voxels: design where the centre is inside the body or on its surface
    /// (exact winding number), void elsewhere.
    pub(super) fn body_kinds(&mut self, grid: Grid, body: &BodyFile, span: Span) {
        let inside = voxels_inside(grid, &body.mesh);
        for (k, inside) in self.kinds.iter_mut().zip(&inside) {
            if !inside {
                *k = VoxelKind::Void;
            }
        }
        if !inside.iter().any(|b| *b) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::body_holds_no_voxel",
                    format!("no voxel centre lies inside the body `{}`", body.file),
                )
                .with_label(span, "this body")
                .with_help("a voxel is design space when its centre is inside the body: use a smaller `voxel`, or check `origin` and `size`"),
            );
        }
    }

    /// A `cylinder` (`mesh = false`) or `mesh` region: its exact shape recorded, and the
    /// voxels whose centres are inside it.
    pub(super) fn exact_region(
        &mut self,
        sv: &Value,
        mesh: bool,
        solid: bool,
        grid: Grid,
    ) -> Option<Region> {
        let mask = if mesh {
            let f = self.body_file(sv)?;
            let f = BodyFile {
                mesh: translated(&f.mesh, self.origin),
                file: f.file,
            };
            let mask = voxels_inside(grid, &f.mesh);
            self.push_shape(solid, RegionShape::Mesh(f));
            mask
        } else {
            let [a, b, r] = self.cylinder_args(sv, "cylinder")?;
            let (a, b) = (self.to_grid(a), self.to_grid(b));
            let c = Shape::Cylinder { a, b, r: r[0] };
            let mask = (0..grid.num_voxels())
                .map(|v| c.contains(grid.voxel_centre(v), 0.0) == Some(true))
                .collect();
            self.push_shape(solid, RegionShape::Cylinder { a, b, r: r[0] });
            mask
        };
        self.exact_spans.push(sv.span);
        Some(Region {
            solid,
            columns: Columns::Voxels(mask),
            layers: 0..1,
        })
    }

    /// A point of the spec's frame in the grid's.
    pub(super) fn to_grid(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| p[k] - self.origin[k])
    }

    pub(super) fn push_shape(&mut self, solid: bool, s: RegionShape) {
        if solid {
            self.solid_shapes.push(s);
        } else {
            self.void_shapes.push(s);
        }
    }

    /// `cylinder([x0, y0, z0], [x1, y1, z1], r)` → the two axis points (spec frame) and
    /// `[r, r, r]`; the axis must have a length and the radius must be positive.
    pub(super) fn cylinder_args(&mut self, v: &Value, key: &str) -> Option<[[f64; 3]; 3]> {
        let form = "cylinder([x0, y0, z0], [x1, y1, z1], r)";
        let example = "cylinder([20 mm, 8 mm, 0 mm], [20 mm, 8 mm, 4 mm], 3.3 mm)";
        let ValueKind::Call { name, args } = &v.kind else {
            self.wrong_type(v.span, key, "a cylinder", v.kind.describe(), example);
            return None;
        };
        if name.name != "cylinder" || args.len() != 3 || args.iter().any(|a| a.name.is_some()) {
            self.err(
                Diagnostic::error(
                    "fgl::lower::bad_cylinder",
                    format!("`{key}` needs `{form}`"),
                )
                .with_label(v.span, "not a cylinder with two axis points and a radius")
                .with_help(format!("write `{form}`, e.g. `{example}`")),
            );
            return None;
        }
        let a = self.vec3(&args[0].value, Dim::Length, key);
        let b = self.vec3(&args[1].value, Dim::Length, key);
        let r = self.quantity(&args[2].value, Dim::Length, key);
        let (a, b, r) = (a?, b?, r?);
        if r.is_nan() || r <= 0.0 || a == b {
            self.err(
                Diagnostic::error(
                    "fgl::lower::bad_cylinder",
                    if a == b {
                        "the cylinder's axis has no length".to_string()
                    } else {
                        format!(
                            "the cylinder's radius must be positive, found {} mm",
                            num(r)
                        )
                    },
                )
                .with_label(if a == b { v.span } else { args[2].value.span }, "here")
                .with_help(format!(
                    "write `{form}` with two different points and r > 0, e.g. `{example}`"
                )),
            );
            return None;
        }
        Some([a, b, [r; 3]])
    }
}

/// `m` moved by `-origin` (into the grid's frame).
pub(super) fn translated(m: &Mesh, origin: [f64; 3]) -> Mesh {
    if origin == [0.0; 3] {
        return m.clone();
    }
    Mesh {
        positions: m
            .positions
            .iter()
            .map(|p| std::array::from_fn(|k| p[k] - origin[k]))
            .collect(),
        triangles: m.triangles.clone(),
    }
}

/// Per voxel: is its centre inside the closed mesh or on it (exact winding number)?
pub(super) fn voxels_inside(grid: Grid, m: &Mesh) -> Vec<bool> {
    let t = InsideTest::new(m);
    (0..grid.num_voxels())
        .map(|v| t.side(grid.voxel_centre(v)) != Side::Outside)
        .collect()
}
