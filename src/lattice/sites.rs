//! The lattice of every cell type but BCC (`bccz`, `fcc`, `fccz`, `octet`; LANGUAGE.md v2
//! `lattice.cell`) on the voxel grid: one node per lattice site, one strut per bond, every
//! strut joined G1 at one joint ring shared by its two nodes, the whole welded into ONE
//! mesh and trimmed as BCC's (`assemble`). A part with its own geometry (or a `box` void)
//! takes the same nodes one by one as a cell set (`Plan` is a `cellset::CellSet`: a node's
//! joint strut shares its ring with the bond's other node) and cuts them exactly
//! (`body::cut`).
//!
//! Sites are in half-voxel units: voxel (i, j, k) spans sites 2i…2i+2 along x (and so on),
//! its corners are the sites with three even coordinates, its body centre the one with
//! three odd ones, its face centres those with one even coordinate (the face's axis). A
//! cell's struts (`CellType::struts`, in local half-cell units about its centre) are bonds
//! between sites; neighbouring cells share them: a face diagonal belongs to the 2 cells of
//! its face, a vertical edge to the 4 around it, a body diagonal or octahedron edge to 1.
//! Nodes are shared the same way: a corner by up to 8 cells, a face centre by 2.
//!
//! Grading (the paper's connecting-cell idea, as `grade` does for BCC): a bond's diameter
//! is the mean of the diameters of the cells that own it and have a cell, a node's the mean
//! of those around it that have a cell, each summed in voxel order. The node's rows use the
//! node's diameter; the joint's end polygon the bond's.
//!
//! Each node holds, of its site class's full direction set (`CellType::unit_nodes`, in that
//! order), a joint toward every bond some cell owns, a capped stub (as short as the node
//! allows) toward every bond whose cells all lie outside the grid — so that the box trim
//! cuts a boundary node exactly as it cuts the full node, and the lattice's volume at the
//! box is the uniform lattice's share — and nothing toward a bond whose cells inside the
//! grid are all void (the node on the remaining directions; not cut flush with the void
//! here, `docs/cells.md`).
//!
//! Joints. The joint of a bond is computed once, from the bond alone, and handed to both
//! nodes: at the bond's midpoint when both nodes fit in their half (the uniform lattice the
//! volume-fraction map measures), otherwise in the middle of the length the two nodes leave
//! free, or a diagnostic when they cannot both fit. The two nodes hold exactly opposite
//! integer direction vectors, so their joint rings are bit-identical in canonical order and
//! welding is an index map (`cell` module doc), as for BCC.
//!
//! Determinism: nodes are built in parallel batches and appended in site order (x, then y,
//! then z, of the half-voxel coordinates); the mesh does not depend on the thread count.

use super::assemble::{joint_spacing, Assembly, LatticeParams, STUB_MARGIN};
use super::cellset::CellSet;
use super::grade::VoxelGrading;
use super::skeleton::{Beam, Skeleton};
use crate::cell::{self, node, CellType, NodeSpec, NodeStrut, StrutEnd};
use crate::diag::Diagnostic;
use crate::ir::{Grid, Trim};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// A lattice site or bond vector in half-voxel units.
type Site = [i64; 3];

/// Nodes built per parallel batch (bounds the memory of not-yet-welded nodes).
const BATCH: usize = 512;

/// How one strut of a node ends.
#[derive(Clone, Copy, Debug)]
enum End {
    /// The joint of bond `b`.
    Joint(usize),
    /// A capped stub toward cells outside the grid, of this length.
    Stub(f64),
}

struct PlanNode {
    site: Site,
    diameter: f64,
    /// (direction from the node, its end), in the site class's direction order.
    struts: Vec<(Site, End)>,
}

struct Bond {
    a: Site,
    b: Site,
    diameter: f64,
    at: [f64; 3],
}

/// Every node and bond of a graded lattice of a non-BCC type, with its joints placed.
pub struct Plan {
    kind: CellType,
    half: f64,
    sides: usize,
    tolerance: f64,
    cells: usize,
    nodes: Vec<PlanNode>,
    bonds: Vec<Bond>,
}

fn add(a: Site, b: Site) -> Site {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn site_of(s: cell::kinds::Site) -> Site {
    s.map(i64::from)
}

fn centre_of(grid: &Grid, v: usize) -> Site {
    let (i, j, k) = grid.voxel_ijk(v);
    [2 * i as i64 + 1, 2 * j as i64 + 1, 2 * k as i64 + 1]
}

/// The bond key: its two sites in order.
fn key(a: Site, b: Site) -> (Site, Site) {
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

/// Whether the voxel of centre site `c` lies inside the grid.
fn inside(grid: &Grid, c: Site) -> bool {
    let n = [grid.nx, grid.ny, grid.nz];
    (0..3).all(|q| c[q] > 0 && ((c[q] - 1) / 2) < n[q] as i64)
}

impl Plan {
    /// The plan of `kind`'s lattice on a graded grid (`kind` must not be BCC).
    pub fn new(
        grid: &Grid,
        grading: &VoxelGrading,
        kind: CellType,
        params: &LatticeParams,
    ) -> Result<Plan, Diagnostic> {
        let struts: Vec<(Site, Site)> = kind
            .struts()
            .into_iter()
            .map(|(a, b)| (site_of(a), site_of(b)))
            .collect();
        let mut cell_sites: Vec<Site> = struts.iter().flat_map(|&(a, b)| [a, b]).collect();
        cell_sites.sort_unstable();
        cell_sites.dedup();
        // Sums in voxel order: bond and node diameters.
        let mut bond_sum: BTreeMap<(Site, Site), (f64, usize)> = BTreeMap::new();
        let mut node_sum: BTreeMap<Site, (f64, usize)> = BTreeMap::new();
        let mut cells = 0;
        for v in 0..grid.num_voxels() {
            let Some(d) = grading.diameter[v] else {
                continue;
            };
            cells += 1;
            let c = centre_of(grid, v);
            for &(a, b) in &struts {
                let e = bond_sum
                    .entry(key(add(c, a), add(c, b)))
                    .or_insert((0.0, 0));
                e.0 += d;
                e.1 += 1;
            }
            for &s in &cell_sites {
                let e = node_sum.entry(add(c, s)).or_insert((0.0, 0));
                e.0 += d;
                e.1 += 1;
            }
        }
        let bond_ids: BTreeMap<(Site, Site), usize> =
            bond_sum.keys().enumerate().map(|(i, &k)| (k, i)).collect();
        let classes: Vec<(Site, Vec<Site>)> = kind
            .unit_nodes()
            .into_iter()
            .map(|(s, dirs)| (site_of(s), dirs.into_iter().map(site_of).collect()))
            .collect();
        let mut nodes = Vec::with_capacity(node_sum.len());
        for (&site, &(sum, n)) in &node_sum {
            let dirs = class_dirs(&classes, site).ok_or_else(|| internal("a site of no class"))?;
            let mut ns = Vec::with_capacity(dirs.len());
            for &d in dirs {
                let far = add(site, d);
                match bond_ids.get(&key(site, far)) {
                    Some(&b) => ns.push((d, End::Joint(b))),
                    None if bond_cells_outside(grid, &struts, site, far) => {
                        ns.push((d, End::Stub(0.0)));
                    }
                    None => {}
                }
            }
            nodes.push(PlanNode {
                site,
                diameter: sum / n as f64,
                struts: ns,
            });
        }
        let bonds = bond_sum
            .iter()
            .map(|(&(a, b), &(sum, n))| Bond {
                a,
                b,
                diameter: sum / n as f64,
                at: [0.0; 3],
            })
            .collect();
        let mut plan = Plan {
            kind,
            half: 0.5 * grid.voxel,
            sides: params.sides,
            tolerance: params.tolerance,
            cells,
            nodes,
            bonds,
        };
        plan.place_joints()?;
        Ok(plan)
    }

    fn position(&self, s: Site) -> [f64; 3] {
        s.map(|x| x as f64 * self.half)
    }

    /// Stub lengths and joint points, from each node's layout (cached per direction set).
    fn place_joints(&mut self) -> Result<(), Diagnostic> {
        let mut layouts: BTreeMap<Vec<Site>, node::Layout> = BTreeMap::new();
        // Per bond, the room its first and second node need (skeleton lengths, mm), and
        // the room they want: the need plus `taper_room`.
        let mut need = vec![[f64::NAN; 2]; self.bonds.len()];
        let mut want = vec![[f64::NAN; 2]; self.bonds.len()];
        for n in &mut self.nodes {
            let dirs: Vec<Site> = n.struts.iter().map(|s| s.0).collect();
            if !layouts.contains_key(&dirs) {
                let f: Vec<[f64; 3]> = dirs.iter().map(|d| d.map(|x| x as f64)).collect();
                let lay = node::layout(&f, self.sides)
                    .map_err(|e| cell_failure(&format!("node at site {:?}", n.site), e))?;
                layouts.insert(dirs.clone(), lay);
            }
            let lay = &layouts[&dirs];
            for (i, (_, end)) in n.struts.iter_mut().enumerate() {
                match end {
                    End::Joint(b) => {
                        let bond = &self.bonds[*b];
                        let side = usize::from(bond.a != n.site);
                        let min = lay.min_joint_length(i, n.diameter, joint_spacing(bond.diameter));
                        need[*b][side] = min;
                        want[*b][side] = min + taper_room(n.diameter, bond.diameter);
                    }
                    End::Stub(len) => {
                        *len = lay.min_cap_length(i, n.diameter) * (1.0 + STUB_MARGIN);
                    }
                }
            }
        }
        for (b, bond) in self.bonds.iter_mut().enumerate() {
            let [na, nb] = need[b];
            let d = [0, 1, 2].map(|q| (bond.b[q] - bond.a[q]) as f64 * self.half);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if !(na.is_finite() && nb.is_finite()) {
                return Err(internal("a bond without its two nodes"));
            }
            let [wa, wb] = want[b];
            let t = if wa <= 0.5 * len && wb <= 0.5 * len {
                0.5
            } else if wa + wb < len {
                (wa + 0.5 * (len - wa - wb)) / len
            } else if na <= 0.5 * len && nb <= 0.5 * len {
                // No room for both tapers: as without them.
                0.5
            } else if na + nb < len {
                (na + 0.5 * (len - na - nb)) / len
            } else {
                return Err(Diagnostic::error(
                    "fgl::lattice::nodes_do_not_fit",
                    format!(
                        "the {} strut from site {:?} to {:?} (half-voxel units) is {len:.4} mm long, but its two nodes need {:.4} mm",
                        self.kind.name(),
                        bond.a,
                        bond.b,
                        na + nb
                    ),
                )
                .with_help(format!(
                    "the largest strut diameter a {} lattice of this voxel size allows is {:.4} mm: lower the grading's largest volume fraction, or use larger voxels",
                    self.kind.name(),
                    cell::map::diameter_range_of(self.kind, 2.0 * self.half, self.sides)
                        .map_or(0.0, |r| r.1)
                )));
            };
            let pa = bond.a.map(|x| x as f64 * self.half);
            bond.at = [0, 1, 2].map(|q| pa[q] + t * d[q]);
        }
        Ok(())
    }

    /// The node spec of node `i`.
    fn spec(&self, i: usize) -> NodeSpec {
        let n = &self.nodes[i];
        NodeSpec {
            centre: self.position(n.site),
            diameter: n.diameter,
            sides: self.sides,
            tolerance: self.tolerance,
            struts: n
                .struts
                .iter()
                .map(|&(d, end)| NodeStrut {
                    dir: d.map(|x| x as f64),
                    end: match end {
                        End::Joint(b) => {
                            let bond = &self.bonds[b];
                            StrutEnd::Joint {
                                at: bond.at,
                                diameter: bond.diameter,
                                spacing: joint_spacing(bond.diameter),
                            }
                        }
                        End::Stub(length) => StrutEnd::Cap {
                            length,
                            diameter: n.diameter,
                        },
                    },
                })
                .collect(),
        }
    }

    /// Nodes of the plan.
    pub fn nodes(&self) -> usize {
        self.nodes.len()
    }
}

impl CellSet for Plan {
    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn build(&self, id: usize) -> Result<cell::Cell, Diagnostic> {
        cell::build_node(&self.spec(id)).map_err(|e| {
            cell_failure(
                &format!(
                    "{} node at site {:?}",
                    self.kind.name(),
                    self.nodes[id].site
                ),
                e,
            )
        })
    }

    /// The other node of the strut's bond (a stub has none).
    fn partner(&self, id: usize, s: usize) -> Option<usize> {
        let n = &self.nodes[id];
        let End::Joint(b) = n.struts.get(s)?.1 else {
            return None;
        };
        let bond = &self.bonds[b];
        let other = if bond.a == n.site { bond.b } else { bond.a };
        self.nodes.binary_search_by(|m| m.site.cmp(&other)).ok()
    }
}

/// Room for a node's taper, per unit of `|D_node − D_bond|` (`taper_room`).
const TAPER_ROOM: f64 = 3.0;

/// Extra room a node wants on a joint strut beyond its bare need
/// (`node::Layout::min_joint_length`) when its diameter differs from the bond's: the tube
/// tapers from the node's rows (row 3, node diameter) to the joint's middle row (row 2, the
/// bond's diameter), and at the bare need those rows are only the clearance and the twist
/// room apart along the strut — a radius step over almost no length, which the
/// tessellation's zipper between the nearly coincident rings folds into a sliver. With
/// `TAPER_ROOM · |D_node − D_bond|` more, row 2 lies at least `3 |ΔD| / 2 = 3 |Δr|` past
/// row 3 (row 2 is midway between row 3 and row 1), so the control polygon's taper is at
/// most atan(1/3) ≈ 18° to the axis. Zero in a uniform lattice, so the volume-fraction
/// map's lattice keeps its joints at the bond midpoints. A bond too short for both wants
/// falls back to the bare needs (`place_joints`).
fn taper_room(node_diameter: f64, bond_diameter: f64) -> f64 {
    TAPER_ROOM * (node_diameter - bond_diameter).abs()
}

/// The full direction set of the site class of `site` (the class whose local site has the
/// opposite parity per coordinate: a cell centre's coordinates are odd).
fn class_dirs(classes: &[(Site, Vec<Site>)], site: Site) -> Option<&Vec<Site>> {
    classes
        .iter()
        .find(|(u, _)| (0..3).all(|q| u[q].rem_euclid(2) != site[q].rem_euclid(2)))
        .map(|(_, d)| d)
}

/// Whether every cell that owns the bond `a`–`b` lies outside the grid.
fn bond_cells_outside(grid: &Grid, struts: &[(Site, Site)], a: Site, b: Site) -> bool {
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let c = add(a, [dx, dy, dz]);
                if c.iter().any(|x| x.rem_euclid(2) != 1) {
                    continue;
                }
                let (la, lb) = (
                    [0, 1, 2].map(|q| a[q] - c[q]),
                    [0, 1, 2].map(|q| b[q] - c[q]),
                );
                let owns = struts
                    .iter()
                    .any(|&(p, q)| (p, q) == (la, lb) || (p, q) == (lb, la));
                if owns && inside(grid, c) {
                    return false;
                }
            }
        }
    }
    true
}

fn internal(what: &str) -> Diagnostic {
    Diagnostic::error(
        "fgl::lattice::internal",
        format!("the lattice layout failed an internal check: {what}"),
    )
    .with_help("this is a bug in fglc; please report the spec")
}

fn cell_failure(what: &str, e: cell::CellError) -> Diagnostic {
    let d = e.to_diagnostic();
    let help = d.help.clone().unwrap_or_default();
    Diagnostic::error(d.code, format!("{what}: {}", d.message)).with_help(help)
}

/// The welded, untrimmed lattice mesh of a plan: the welded joints, the stubs, every
/// shared ring edge and the rings (first node's ids), the seconds spent building nodes.
struct Welded {
    mesh: Mesh,
    joints: usize,
    stubs: usize,
    ring_edges: Vec<[u32; 2]>,
    joint_rings: Vec<Vec<u32>>,
    seconds: f64,
}

/// Build every node (parallel batches) and weld it in, in site order.
fn weld_nodes(plan: &Plan, progress: &(dyn Fn(usize) + Sync)) -> Result<Welded, Vec<Diagnostic>> {
    let mut out = Welded {
        mesh: Mesh::new(),
        joints: 0,
        stubs: 0,
        ring_edges: Vec::new(),
        joint_rings: Vec::new(),
        seconds: 0.0,
    };
    // The first node's global ring ids per bond, until the second node takes them.
    let mut first: Vec<Vec<u32>> = vec![Vec::new(); plan.bonds.len()];
    let done = std::sync::atomic::AtomicUsize::new(0);
    let ids: Vec<usize> = (0..plan.nodes.len()).collect();
    let mut errors = Vec::new();
    for chunk in ids.chunks(BATCH) {
        let t = std::time::Instant::now();
        let built: Vec<Result<cell::Cell, Diagnostic>> = chunk
            .par_iter()
            .map(|&i| {
                let r = CellSet::build(plan, i);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                r
            })
            .collect();
        out.seconds += t.elapsed().as_secs_f64();
        for (&i, r) in chunk.iter().zip(built) {
            match r {
                Ok(c) => {
                    if let Err(e) = weld_one(plan, i, &c, &mut first, &mut out) {
                        errors.push(e);
                    }
                }
                Err(e) => errors.push(e),
            }
            if errors.len() >= 8 {
                return Err(errors);
            }
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// Append node `i` to the mesh: its rings on bonds already seen become the first node's
/// ring ids (sample k is sample k, checked bit for bit), the rest fresh ids.
fn weld_one(
    plan: &Plan,
    i: usize,
    c: &cell::Cell,
    first: &mut [Vec<u32>],
    out: &mut Welded,
) -> Result<(), Diagnostic> {
    let m = &c.mesh;
    let mut map = vec![u32::MAX; m.positions.len()];
    // Rings of bonds this node is the first of (its site is the bond's first, in site
    // order, so it is built first): recorded once the node's ids are known.
    let mut pending: Vec<(usize, &Vec<u32>)> = Vec::new();
    for (s, &(_, end)) in plan.nodes[i].struts.iter().enumerate() {
        let End::Joint(b) = end else {
            out.stubs += 1;
            continue;
        };
        let ring = c
            .rings
            .get(s)
            .and_then(|r| r.as_ref())
            .ok_or_else(|| internal("a joint strut without its ring"))?;
        if plan.bonds[b].a == plan.nodes[i].site {
            pending.push((b, ring));
            continue;
        }
        let t = std::mem::take(&mut first[b]);
        if t.len() != ring.len() {
            return Err(internal(
                "the two nodes of a strut have rings of different lengths",
            ));
        }
        for (k, &local) in ring.iter().enumerate() {
            if m.positions[local as usize] != out.mesh.positions[t[k] as usize] {
                return Err(internal(
                    "the two nodes of a strut disagree on their joint ring",
                ));
            }
            map[local as usize] = t[k];
        }
        for k in 0..t.len() {
            out.ring_edges.push([t[k], t[(k + 1) % t.len()]]);
        }
        out.joint_rings.push(t);
        out.joints += 1;
    }
    for (local, p) in m.positions.iter().enumerate() {
        if map[local] == u32::MAX {
            map[local] = out.mesh.positions.len() as u32;
            out.mesh.positions.push(*p);
        }
    }
    for (b, ring) in pending {
        first[b] = ring.iter().map(|&v| map[v as usize]).collect();
    }
    out.mesh
        .triangles
        .extend(m.triangles.iter().map(|t| t.map(|i| map[i as usize])));
    Ok(())
}

/// Build, weld and (with `trim = boundary`) trim the lattice of a non-BCC cell type.
/// `progress` counts in the grading's cells (central plus connecting, as the caller of
/// `assemble` expects): the nodes built, scaled so that the last one reports that total.
pub fn assemble(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Assembly, Vec<Diagnostic>> {
    let plan = Plan::new(grid, grading, params.cell, params).map_err(|e| vec![e])?;
    let expected = grading.central_cells() + grading.connecting_cells();
    let nodes = plan.nodes.len().max(1);
    let scaled = |k: usize| progress(k * expected / nodes);
    let w = weld_nodes(&plan, &scaled)?;
    let t_crease = std::time::Instant::now();
    let max_joint_crease_deg = super::assemble::max_dihedral_deg(&w.mesh, &w.ring_edges);
    let crease_s = t_crease.elapsed().as_secs_f64();
    let t_trim = std::time::Instant::now();
    let (mesh, trim, joint_rings) = if params.trim == Trim::Boundary {
        let (m, stats) = super::assemble::trim_box(w.mesh, grid, params)?;
        (m, Some(stats), Vec::new())
    } else {
        (w.mesh, None, w.joint_rings)
    };
    Ok(Assembly {
        mesh,
        central_cells: plan.cells,
        connecting_cells: plan.nodes.len(),
        joints: w.joints,
        stubs: w.stubs,
        max_joint_crease_deg,
        joint_rings,
        trim,
        void_cut: Default::default(),
        cells_s: w.seconds,
        trim_s: t_trim.elapsed().as_secs_f64(),
        crease_s,
    })
}

/// The node-and-beam skeleton of the lattice `assemble` builds: the nodes (site order),
/// then per bond its joint point with a beam from each node to it (node radius → bond
/// radius), and a stub beam per capped strut that stays in the box (all of them without
/// a trim).
pub fn skeleton(grid: &Grid, grading: &VoxelGrading, params: &LatticeParams) -> Skeleton {
    let mut sk = Skeleton::default();
    let Ok(plan) = Plan::new(grid, grading, params.cell, params) else {
        return sk;
    };
    let mut id: BTreeMap<Site, u32> = BTreeMap::new();
    for n in &plan.nodes {
        id.insert(n.site, sk.nodes.len() as u32);
        sk.nodes.push(plan.position(n.site));
    }
    let radius = |s: Site| {
        plan.nodes
            .binary_search_by(|n| n.site.cmp(&s))
            .map_or(0.0, |i| plan.nodes[i].diameter / 2.0)
    };
    for bond in &plan.bonds {
        let j = sk.nodes.len() as u32;
        sk.nodes.push(bond.at);
        let rb = bond.diameter / 2.0;
        for s in [bond.a, bond.b] {
            sk.beams.push(Beam {
                a: id[&s],
                b: j,
                r1: radius(s),
                r2: rb,
            });
        }
    }
    let size = params.trim_box.unwrap_or_else(|| grid.size());
    let in_box = |p: [f64; 3]| (0..3).all(|k| p[k] >= 0.0 && p[k] <= size[k]);
    for n in &plan.nodes {
        let p = plan.position(n.site);
        for &(d, end) in &n.struts {
            let End::Stub(len) = end else { continue };
            let f = d.map(|x| x as f64);
            let l = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            let e = [0, 1, 2].map(|q| p[q] + len * f[q] / l);
            if params.trim == Trim::Boundary && !in_box(e) {
                continue;
            }
            let b = sk.nodes.len() as u32;
            sk.nodes.push(e);
            sk.beams.push(Beam {
                a: id[&n.site],
                b,
                r1: n.diameter / 2.0,
                r2: n.diameter / 2.0,
            });
        }
    }
    sk
}

/// Whether the graded lattice of `params.cell` fits (every bond holds its two nodes), with
/// the diagnostic `assemble` would give.
pub fn check_fit(
    grid: &Grid,
    grading: &VoxelGrading,
    params: &LatticeParams,
) -> Result<(), Diagnostic> {
    Plan::new(grid, grading, params.cell, params).map(|_| ())
}
