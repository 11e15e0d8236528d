//! The lattice of a body: cells cut by the exact (tessellated) surface of the design
//! space, joined to the part's solid material, as one closed mesh.
//!
//! The part is `(L ∩ C) ∪ S`: `L` the lattice, `C` the cut space (the design space — body
//! less voids — or, with a skin, the design space shrunk by half the skin so that the
//! struts end inside the skin wall rather than on its surface), `S` the solid material
//! (solid regions clipped to the design space, and the skin). Requirements on the scene:
//! `C ⊆ design space` and `design space − C ⊆ S`.
//!
//! Only the cells the surfaces cross are cut. Each cell is built on its own and classified
//! against the surfaces of `C` and `S` (`classify`): the cell closed by a fan cap on each
//! of its joint rings (`Q`) is tested triangle by triangle against the surface triangles
//! near it (a conservative separating-axis test, each box grown by `MARGIN_REL` of the
//! voxel), and a whole connected part of a surface within the cell's box counts as met:
//! - `Keep`: `Q` wholly inside `C` and outside `S` — appended untouched;
//! - `Drop`: `Q` wholly outside `C`, or wholly inside `S` (absorbed by the solid);
//! - `Band`: `Q` meets either surface (or a whole part of one lies in its box).
//!
//! A band cell is then split into its pieces (`piece`: each strut's tube, from its end to
//! the interface ring where the node begins, and the node), each closed by fan caps on its
//! rings and classified the same way, so that only the pieces a surface meets are band
//! pieces; the others are kept or dropped whole. Band pieces are welded into one mesh,
//! every ring no other band piece shares (named by its centroid, the same bits from both
//! sides) is closed by a temporary fan cap, and the Booleans `(band ∩ C) ∪ S` run on that
//! mesh only. A cell whose bound from its spec alone (`CellSet::bound`) is clear of every
//! surface by the margin, holds no part of one, and lies outside `C` or inside `S` is
//! dropped without being built.
//!
//! A band cell near which `C` is the intersection of a few half-spaces — the surface
//! triangles meeting its grown box on a few planes and locally convex, no solid near, each
//! of its joint rings inside all of them or beyond one by the margin — is clipped by those
//! planes and capped flat instead (`planar`: on axis planes the box trim's operation), and
//! joins the kept mesh; failing that, each band piece is tried the same way. A face of the
//! body on a grid plane passes through every node there, and those cells, the band's
//! largest, no longer go to the Booleans, nor do most cells at a convex wall or rim (a
//! wall crossing a cell seldom comes near its joint rings, far from its node; it often
//! crosses an interface ring, which keeps those pieces in the Booleans). Their rings are
//! clear of every surface by the margin, like a kept piece's, so the rule below holds for
//! them too.
//!
//! A ring between a band piece and a kept piece (or cell) is on the kept one's `Q`, and so
//! is (to rounding far below the margin) the band piece's cap on it: clear of every surface
//! by the margin, the cap comes out of the Booleans untouched, with its ring vertices' bits
//! unchanged; the caps are then removed (every triangle on a cap centre) and the band
//! welded back to the kept pieces by exact position. A ring to a dropped piece is on that
//! piece's `Q`, outside `C` or inside `S`, where the Booleans remove its cap. (A kept and a
//! dropped piece never share a ring: its vertices would be on both sides.) Testing `Q`
//! rather than the cell's box keeps out of the band the cells whose box a surface crosses
//! between their struts.
//!
//! The cells come from the cell type's `lattice::cellset` (BCC's central and connecting
//! cells, the other types' site nodes): each built on its own, its joint rings shared bit
//! for bit with one partner cell. Nothing here depends on the type.
//!
//! Needles the Booleans leave in the band (a strut cap coplanar with a face of `S`) are
//! flipped into their neighbours (`boolean::swap_needles`), and then the fans of triangles
//! that are flat once rounded to f32 (`boolean::swap_degenerate`, down to a quarter of the
//! Booleans' tolerance), the temporary caps excepted.
//!
//! Determinism: cells are built in parallel but classified and appended in the cell set's
//! order (BCC: central cells in voxel order, then connecting cells in node order; the other
//! types: nodes in site order), each band cell's pieces in their order; Boolean results are
//! canonicalised (`boolean::canonical`).

use super::boolean::{self, Op};
pub use super::islands::{drop_islands, Islands, FILL_REL};
use super::nudge;
use super::piece::{self, Piece};
use super::planar;
pub use super::surface::Surface;
use super::winding::Side;
use crate::cell;
use crate::diag::Diagnostic;
use crate::ir::{Grid, VoxelKind};
use crate::lattice::assemble::LatticeParams;
use crate::lattice::cellset::{self, CellSet};
use crate::lattice::grade::VoxelGrading;
use crate::lattice::trim::SNAP_REL;
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// A cell's box is grown by this fraction of the voxel before it is tested against the
/// surfaces: far above the rounding of the test (1e-16 relative) and of the Booleans'
/// symbolic perturbation, far below any feature of a cell.
pub const MARGIN_REL: f64 = 1e-4;

const BATCH: usize = 512;

/// The Booleans' tolerance, relative to the largest coordinate: 16 half-units of f32's last
/// place (2⁻²⁰). New edges shorter than it are collapsed and flatter triangles swapped, so
/// that rounding the result to f32 (what STL holds) moves no vertex across a neighbour.
pub const EPS_REL: f64 = 1.0 / (1u64 << 20) as f64;

/// The geometry a body lattice is cut by and joined to (see the module doc).
#[derive(Clone, Debug)]
pub struct Scene {
    /// `C`: the lattice is kept inside it.
    pub cut: Surface,
    /// `S`: solid material joined to the lattice (solid regions, skin), if any.
    pub solid: Option<Surface>,
}

/// How a cell relates to the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Keep,
    Band,
    Drop,
}

/// What a body lattice build produced.
#[derive(Clone, Debug)]
pub struct BodyLattice {
    pub mesh: Mesh,
    pub kept_cells: usize,
    pub band_cells: usize,
    pub dropped_cells: usize,
    /// Pieces of the band cells (`piece`) that went through the Booleans.
    pub band_pieces: usize,
    /// Band cells (whole) and band pieces cut by the planes near them instead (`planar`).
    pub planar_pieces: usize,
    /// Dropped cells decided by their bound alone (`CellSet::bound`), never built.
    pub unbuilt_cells: usize,
    /// Triangles fed to the Booleans (band cells with their temporary caps).
    pub band_triangles: usize,
    pub temporary_caps: usize,
    /// Which attempt of the band's Booleans was taken (`nudge`: 0 the band as built, k ≥ 1
    /// the band moved off the surfaces) and the flaws its result kept (0 unless every
    /// attempt had some).
    pub band_attempt: usize,
    pub band_flaws: usize,
    /// Loose fragments dropped, tiny sealed pockets filled and slivers pinned to the part
    /// at a vertex removed (`body::islands`).
    pub islands: Islands,
    pub cells_s: f64,
    pub boolean_s: f64,
}

/// The class of a point clear of every surface: which side of each it is on.
fn side_class(scene: &Scene, probe: [f64; 3]) -> Class {
    if scene.cut.inside.side(probe) != Side::Inside {
        return Class::Drop;
    }
    match &scene.solid {
        Some(s) if s.inside.side(probe) == Side::Inside => Class::Drop,
        _ => Class::Keep,
    }
}

/// Classify a cell against the scene (`m`: the margin, mm): `Band` when the cell closed by
/// a fan cap on every joint ring (`Q`) comes within the margin of a surface, or a whole
/// connected part of a surface lies in its box (it could lie inside `Q`); otherwise `Q` is
/// wholly on one side of each surface, decided at one of its vertices.
///
/// Only cells whose box meets a surface are tested triangle by triangle, against the
/// surface triangles near that box.
pub fn classify(scene: &Scene, cell: &cell::Cell, m: f64) -> Class {
    classify_closed(scene, &cell.mesh, cell.rings.iter().flatten(), m)
}

/// `classify` for any mesh closed by fan caps on `rings` (a cell, or a piece of one).
fn classify_closed<'a>(
    scene: &Scene,
    mesh: &Mesh,
    rings: impl Iterator<Item = &'a Vec<u32>>,
    m: f64,
) -> Class {
    let (lo, hi) = bbox_of(mesh);
    let surfaces = || std::iter::once(&scene.cut).chain(scene.solid.as_ref());
    let near: Vec<(&Surface, Vec<u32>)> = surfaces()
        .filter(|s| s.touches(lo, hi, m))
        .map(|s| (s, s.near(lo, hi, m)))
        .collect();
    if !near.is_empty() {
        if near.iter().any(|(s, _)| s.part_within(lo, hi, m)) {
            return Class::Band;
        }
        let mut caps = Mesh::new();
        for ring in rings {
            cap_ring(mesh, ring, &mut caps);
        }
        let meets = |q: &Mesh| {
            (0..q.triangles.len()).any(|t| {
                let p = q.triangle_points(t);
                near.iter().any(|(s, cand)| s.near_triangle(cand, p, m))
            })
        };
        if meets(&caps) || meets(mesh) {
            return Class::Band;
        }
    }
    side_class(scene, mesh.positions[0])
}

/// A band cell's pieces (`piece`) classified one by one; the cell's class is `Band` if
/// any piece is, else that of its pieces (all `Keep` or all `Drop`: two clear pieces that
/// share a ring are on the same side of every surface). Pieces that disagree without a
/// band piece between them (which would take rounding far below the margin) all go
/// through the Booleans.
fn classify_pieces(scene: &Scene, cell: &cell::Cell, m: f64) -> (Class, Vec<(Class, Piece)>) {
    let mut ps: Vec<(Class, Piece)> = piece::pieces(cell)
        .into_iter()
        .map(|p| (classify_closed(scene, &p.mesh, p.rings.iter(), m), p))
        .collect();
    let first = ps[0].0;
    if ps.iter().any(|(k, _)| *k == Class::Band) {
        (Class::Band, ps)
    } else if ps.iter().all(|(k, _)| *k == first) {
        (first, ps)
    } else {
        for (k, _) in &mut ps {
            *k = Class::Band;
        }
        (Class::Band, ps)
    }
}

/// Whether the box `[lo, hi]` is clear of every surface by the margin `m`, holds no whole
/// part of one, and is outside `C` or inside `S`: a cell inside it is dropped unbuilt.
fn clear_outside(scene: &Scene, lo: [f64; 3], hi: [f64; 3], m: f64) -> bool {
    let clear = |s: &Surface| !s.touches(lo, hi, m) && !s.part_within(lo, hi, m);
    let probe: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let outside = clear(&scene.cut) && scene.cut.inside.side(probe) != Side::Inside;
    let absorbed = scene
        .solid
        .as_ref()
        .is_some_and(|s| clear(s) && s.inside.side(probe) == Side::Inside);
    outside || absorbed
}

/// The lattice voxels of a grid: those whose box is not wholly outside `C` (`Design`), the
/// rest `Void`. (The optimizer's design voxels are those whose centre is inside; a voxel
/// the surface crosses with its centre outside still carries a cell, to be cut.)
pub fn lattice_voxels(grid: &Grid, scene: &Scene) -> Vec<VoxelKind> {
    let m = MARGIN_REL * grid.voxel;
    (0..grid.num_voxels())
        .into_par_iter()
        .map(|v| {
            let c = grid.voxel_centre(v);
            let h = 0.5 * grid.voxel;
            let lo = c.map(|x| x - h);
            let hi = c.map(|x| x + h);
            if scene.cut.touches(lo, hi, m) || scene.cut.inside.side(c) == Side::Inside {
                VoxelKind::Design
            } else {
                VoxelKind::Void
            }
        })
        .collect()
}

fn bbox_of(m: &Mesh) -> ([f64; 3], [f64; 3]) {
    let [lo, hi] = m.bbox().unwrap_or([[0.0; 3]; 2]);
    (lo, hi)
}

/// Close ring `r` of `cell` with a fan from its centroid, oriented against the cell's own
/// traversal of the ring edges. Returns the centroid.
fn cap_ring(cell: &Mesh, r: &[u32], out: &mut Mesh) -> [f64; 3] {
    let n = r.len();
    let c = piece::ring_centroid(cell, r);
    // Does the cell traverse r[0] → r[1]?
    let forward = cell
        .triangles
        .iter()
        .any(|t| (0..3).any(|k| t[k] == r[0] && t[(k + 1) % 3] == r[1]));
    let off = out.positions.len() as u32;
    out.positions
        .extend(r.iter().map(|&i| cell.positions[i as usize]));
    out.positions.push(c);
    let ci = off + n as u32;
    for k in 0..n as u32 {
        let (a, b) = (off + k, off + (k + 1) % n as u32);
        out.triangles
            .push(if forward { [ci, b, a] } else { [ci, a, b] });
    }
    c
}

/// The band cells (welded, joint rings to untouched cells capped) cut by the design
/// space and joined with the solid material.
fn cut_band(band_mesh: &Mesh, scene: &Scene, eps: f64) -> Result<Mesh, Vec<Diagnostic>> {
    let fail = |e: String| {
        vec![Diagnostic::error(
            "fgl::body::boolean",
            format!("cutting the lattice by the body failed: {e}"),
        )]
    };
    let mut r = if band_mesh.triangles.is_empty() {
        Mesh::new()
    } else {
        boolean::boolean_eps(band_mesh, scene.cut.mesh(), Op::Intersection, Some(eps))
            .map_err(fail)?
    };
    if let Some(s) = &scene.solid {
        r = if r.triangles.is_empty() {
            s.mesh().clone()
        } else {
            boolean::boolean_eps(&r, s.mesh(), Op::Union, Some(eps)).map_err(fail)?
        };
    }
    Ok(r)
}

/// Every cell of the set, built in parallel batches and classified against the scene,
/// the band cells piece by piece (a cell whose bound is clear outside is dropped unbuilt;
/// a band piece whose only nearby surface is one axis plane is cut by it, `planar`):
/// per cell id its class, the mesh of the kept cells and pieces (the plane-cut ones
/// included), the band pieces (in cell order, each cell's pieces in their order), how
/// many cells were not built and how many pieces were cut by a plane.
struct Classified {
    class: Vec<Class>,
    kept: Mesh,
    band: Vec<Piece>,
    unbuilt: usize,
    planar: usize,
}

/// What one cell of `build_cells` became: its class and its pieces, each kept (a mesh to
/// append: whole or cut by a plane), in the band, or dropped.
enum Fate {
    Keep(Mesh),
    Planar(Mesh),
    Band(Piece),
    Drop,
}

/// The fate of a classified piece: a band piece with one nearby plane is cut by it.
fn fate(scene: &Scene, k: Class, p: Piece, m: f64, snap: f64) -> Fate {
    match k {
        Class::Keep => Fate::Keep(p.mesh),
        Class::Drop => Fate::Drop,
        Class::Band => {
            match planar::planes_near(scene, &p, m).and_then(|pl| planar::clip(&p, &pl, snap)) {
                Some(mesh) => Fate::Planar(mesh),
                None => Fate::Band(p),
            }
        }
    }
}

/// A classified cell's class and its pieces' fates: a band cell cut by planes as a whole
/// when it qualifies (`planar`: its joint rings, far from its node, are seldom where a wall
/// crosses it), else piece by piece.
fn cell_fates(scene: &Scene, c: &cell::Cell, m: f64, snap: f64) -> (Class, Vec<Fate>) {
    let (k, pieces) = match classify(scene, c, m) {
        Class::Band => {
            let whole = piece::whole(c);
            if let Some(mesh) =
                planar::planes_near(scene, &whole, m).and_then(|pl| planar::clip(&whole, &pl, snap))
            {
                return (Class::Band, vec![Fate::Planar(mesh)]);
            }
            classify_pieces(scene, c, m)
        }
        k => (k, vec![(k, piece::whole(c))]),
    };
    let fates = pieces
        .into_iter()
        .map(|(k, p)| fate(scene, k, p, m, snap))
        .collect();
    (k, fates)
}

fn build_cells(
    cells: &dyn CellSet,
    scene: &Scene,
    m: f64,
    snap: f64,
) -> Result<Classified, Vec<Diagnostic>> {
    let total = cells.len();
    let mut out = Classified {
        class: vec![Class::Drop; total],
        kept: Mesh::new(),
        band: Vec::new(),
        unbuilt: 0,
        planar: 0,
    };
    let mut errors = Vec::new();
    let ids: Vec<usize> = (0..total).collect();
    for chunk in ids.chunks(BATCH) {
        let built: Vec<_> = chunk
            .par_iter()
            .map(|&id| {
                if cells
                    .bound(id)
                    .is_some_and(|[lo, hi]| clear_outside(scene, lo, hi, m))
                {
                    return Ok(None);
                }
                cells
                    .build(id)
                    .map(|c| Some(cell_fates(scene, &c, m, snap)))
            })
            .collect();
        for (&id, r) in chunk.iter().zip(built) {
            match r {
                Ok(None) => out.unbuilt += 1,
                Ok(Some((k, fates))) => {
                    out.class[id] = k;
                    for f in fates {
                        match f {
                            Fate::Keep(mesh) => out.kept.append(&mesh),
                            Fate::Planar(mesh) => {
                                out.planar += 1;
                                out.kept.append(&mesh);
                            }
                            Fate::Band(p) => out.band.push(p),
                            Fate::Drop => {}
                        }
                    }
                }
                Err(e) => errors.push(e),
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
    }
    Ok(out)
}

/// Build the lattice of `grid`/`grading` (any cell type, `params.cell`) cut by and joined
/// to `scene`.
pub fn body_lattice(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    scene: &Scene,
) -> Result<BodyLattice, Vec<Diagnostic>> {
    let cells = cellset::of(grid, grading, params).map_err(|d| vec![d])?;
    let m = MARGIN_REL * grid.voxel;
    let t_cells = std::time::Instant::now();

    // The box trim's snap distance (`lattice::trim`), for the pieces cut by a plane.
    let snap = SNAP_REL
        * grid
            .size()
            .iter()
            .fold(0.0f64, |a, &b| a.max(b))
            .max(f64::MIN_POSITIVE);
    let Classified {
        class,
        mut kept,
        band,
        unbuilt: unbuilt_cells,
        planar: planar_pieces,
    } = build_cells(&*cells, scene, m, snap)?;
    let cells_s = t_cells.elapsed().as_secs_f64();

    let t_bool = std::time::Instant::now();
    // A ring is named by its centroid (the same bits from both pieces on it); a band
    // piece's ring that no other band piece has is closed by a temporary cap.
    let mut rings_in_band: HashMap<[u64; 3], u32> = HashMap::new();
    for p in &band {
        for r in &p.rings {
            let key = piece::ring_centroid(&p.mesh, r).map(f64::to_bits);
            *rings_in_band.entry(key).or_default() += 1;
        }
    }
    let mut band_mesh = Mesh::new();
    let mut centres: HashSet<[u64; 3]> = HashSet::new();
    // The capped rings' vertices and the caps' centres: what the band keeps bit for bit.
    let mut frozen: HashSet<[u64; 3]> = HashSet::new();
    let mut caps = 0;
    for p in &band {
        band_mesh.append(&p.mesh);
        for r in &p.rings {
            let key = piece::ring_centroid(&p.mesh, r).map(f64::to_bits);
            if rings_in_band.get(&key) == Some(&1) {
                let centre = cap_ring(&p.mesh, r, &mut band_mesh);
                centres.insert(centre.map(f64::to_bits));
                frozen.insert(centre.map(f64::to_bits));
                frozen.extend(
                    r.iter()
                        .map(|&i| p.mesh.positions[i as usize].map(f64::to_bits)),
                );
                caps += 1;
            }
        }
    }
    let band_mesh = crate::mesh::weld::weld(&band_mesh);
    let extent = [&band_mesh, scene.cut.mesh()]
        .into_iter()
        .chain(scene.solid.as_ref().map(|s| s.mesh()))
        .flat_map(|m| m.positions.iter().flatten())
        .fold(0.0f64, |a, x| a.max(x.abs()));
    let eps = EPS_REL * extent;
    let band_triangles = band_mesh.triangles.len();
    let finish = |mut r: Mesh| {
        let on_centre: Vec<bool> = r
            .positions
            .iter()
            .map(|p| centres.contains(&p.map(f64::to_bits)))
            .collect();
        // Needles the Booleans left (a cap coplanar with a solid's face) flipped away; the
        // temporary caps are left as they are.
        boolean::swap_needles(&mut r, eps, &|v| on_centre[v as usize]);
        boolean::swap_degenerate(&mut r, 0.25 * eps, &|v| on_centre[v as usize]);
        // Remove the temporary caps (every triangle on a cap centre).
        r.triangles
            .retain(|t| !t.iter().any(|&i| on_centre[i as usize]));
        r
    };
    let cut = |b: &Mesh| cut_band(b, scene, eps);
    let surfaces: Vec<&Surface> = std::iter::once(&scene.cut)
        .chain(scene.solid.as_ref())
        .collect();
    let outcome = nudge::robust(
        &band_mesh,
        &frozen,
        &surfaces,
        (eps, m, 0.1 * params.tolerance),
        &cut,
        &finish,
    )?;
    let r = outcome.mesh;
    let boolean_s = t_bool.elapsed().as_secs_f64();
    kept.append(&r);
    let fill_below = FILL_REL * grid.voxel.powi(3);
    let (mesh, islands) = drop_islands(&crate::mesh::weld::weld(&kept), fill_below);
    Ok(BodyLattice {
        mesh,
        islands,
        kept_cells: class.iter().filter(|&&k| k == Class::Keep).count(),
        band_cells: class.iter().filter(|&&k| k == Class::Band).count(),
        band_pieces: band.len(),
        planar_pieces,
        unbuilt_cells,
        dropped_cells: class.iter().filter(|&&k| k == Class::Drop).count(),
        band_triangles,
        temporary_caps: caps,
        band_attempt: outcome.attempt,
        band_flaws: outcome.flaws,
        cells_s,
        boolean_s,
    })
}

/// Every coordinate rounded to the nearest f32 (what an STL file holds).
pub fn round_f32(m: &Mesh) -> Mesh {
    Mesh {
        positions: m
            .positions
            .iter()
            .map(|p| p.map(|x| x as f32 as f64))
            .collect(),
        triangles: m.triangles.clone(),
    }
}
