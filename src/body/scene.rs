//! From a part's description — a body, void and solid regions, an optional skin — to the
//! meshes the cut needs: the design space `D = body − voids`, the cut space `C` and the
//! solid material `S` (see `cut`'s module doc for `(L ∩ C) ∪ S`).
//!
//! Meshing sides (`shapes::Fit`): the body is meshed inside its exact surface and voids
//! outside theirs, so no material lies outside the exact body or inside an exact void; a
//! solid region is meshed outside its exact surface, so every point of the exact solid is
//! material. With a skin of thickness t, the inner surface of the skin is the body shrunk
//! by t (meshed inside) less the voids grown by t (meshed outside), so the wall is at least
//! t thick everywhere; the lattice is cut inside the wall (`C`: the body shrunk by half
//! the skin, within 0.4 of it, less the voids grown alike) and joined to it by the
//! union. Offsets go through `Shape::offset_mesh`: analytic for the
//! exact shapes, `body::offset` for mesh bodies and mesh voids (on the same sides).

use super::boolean::{self, Op};
use super::cut::{Scene, Surface};
use super::shapes::{Fit, Shape};
use crate::mesh::Mesh;

/// A part: its body and regions, in the grid's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub body: Shape,
    pub voids: Vec<Shape>,
    pub solids: Vec<Shape>,
    /// Skin thickness, mm.
    pub skin: Option<f64>,
}

/// The meshes of a part.
#[derive(Clone, Debug)]
pub struct PartGeometry {
    /// `D`: body less voids.
    pub design: Mesh,
    pub scene: Scene,
}

fn minus_voids(base: Mesh, voids: &[Mesh]) -> Result<Mesh, String> {
    let mut d = base;
    for v in voids {
        d = boolean::boolean(&d, v, Op::Difference)?;
    }
    Ok(d)
}

/// The offsets of the body by `-d` (meshed inside) and of each void by `+d` (outside) that
/// the surfaces at depth `d` are made of, within `tol`. With `near`, the same offsets at a
/// greater depth: each mesh shape's is then moved up from it where that is proven
/// (`offset::shallower`), the analytic ones are meshed anew.
fn offsets(part: &Part, d: f64, tol: f64, near: Option<&[Mesh]>) -> Result<Vec<Mesh>, String> {
    let shapes = std::iter::once((&part.body, -d, Fit::Inner))
        .chain(part.voids.iter().map(|v| (v, d, Fit::Outer)));
    shapes
        .enumerate()
        .map(|(i, (shape, dd, fit))| {
            let what = |e: String| match i {
                0 => format!("the body shrunk by {d} mm: {e}"),
                _ => format!("void {} grown by {d} mm: {e}", i - 1),
            };
            let from = near.and_then(|n| n.get(i));
            shape.offset_mesh_from(from, dd, tol, fit).map_err(what)
        })
        .collect()
}

/// The part's meshes within chord tolerance `tol`.
pub fn geometry(part: &Part, tol: f64) -> Result<PartGeometry, String> {
    let void_meshes: Vec<Mesh> = part.voids.iter().map(|v| v.mesh(tol, Fit::Outer)).collect();
    let design = minus_voids(part.body.mesh(tol, Fit::Inner), &void_meshes)?;
    let surface_of = |o: &[Mesh]| minus_voids(o[0].clone(), &o[1..]);
    let (cut, skin) = match part.skin {
        Some(t) => {
            let deep = offsets(part, t, tol, None)?;
            let inner = surface_of(&deep)?;
            let wall = boolean::boolean(&design, &inner, Op::Difference)?;
            // `C` only has to lie strictly inside the wall (between `D` and `inner`): its
            // surface at depth [t/2, 9t/10] (a tolerance of 0.4 t, or the chord tolerance if
            // coarser) is, and a coarser offset is far cheaper to mesh and to cut by; a mesh
            // shape's is moved up from its offset at depth t where that is proven.
            let half = offsets(part, 0.5 * t, tol.max(0.4 * t), Some(&deep))?;
            (surface_of(&half)?, Some(wall))
        }
        None => (design.clone(), None),
    };
    let mut solid: Option<Mesh> = None;
    for s in &part.solids {
        let m = boolean::boolean(&s.mesh(tol, Fit::Outer), &design, Op::Intersection)?;
        solid = Some(match solid {
            None => m,
            Some(acc) => boolean::boolean(&acc, &m, Op::Union)?,
        });
    }
    if let Some(w) = skin {
        solid = Some(match solid {
            None => w,
            Some(acc) => boolean::boolean(&acc, &w, Op::Union)?,
        });
    }
    let solid = solid.filter(|m| !m.triangles.is_empty());
    Ok(PartGeometry {
        design,
        scene: Scene {
            cut: Surface::new(&cut),
            solid: solid.as_ref().map(Surface::new),
        },
    })
}
