//! The cell types of LANGUAGE.md v2 (`lattice.cell = bcc | bccz | fcc | fccz | octet`) at
//! the level of one unit cell: where each topology puts its nodes and struts, the
//! standalone cell of `fglc cell --cell NAME`, and the node classes of a uniform lattice's
//! repeating unit (what the volume-fraction map measures).
//!
//! Sites are in half-cell units, the cell centred at the origin: the body centre (0,0,0),
//! the corners (±1,±1,±1), the face centres (±1,0,0), (0,±1,0), (0,0,±1). A strut joins two
//! sites; its direction is their integer difference — an exact vector, so the two nodes of
//! a strut hold exactly opposite directions and agree on its joint ring bit for bit.
//!
//! | type | struts in one cell | lattice nodes (valence) |
//! |---|---|---|
//! | bcc | body centre to the 8 corners | centre (8), corner (8) |
//! | bccz | bcc + the 4 vertical edges | centre (8), corner (8 + 2) |
//! | fcc | each face centre to its 4 corners (the 12 face diagonals) | corner (12), face centre (4, in the face's plane) |
//! | fccz | fcc + the 4 vertical edges | corner (12 + 2), face centre (4) |
//! | octet | fcc + the 12 edges of the octahedron of the face centres | corner (12), face centre (12) |
//!
//! Standalone cell: every strut of the cell, a node at every site with two or more of them
//! (the cell's own struts only: a corner of FCC has 3, all in one half-space; a corner of
//! BCCZ 2, bent), a flat cap perpendicular to the strut at a site with one (BCC's corners:
//! the paper's Fig. 1 cell, built by `standalone` exactly as before). A strut between two
//! nodes has a joint at its midpoint, welded by ring identity as in the lattice.
//!
//! Repeating unit: per lattice site class in one cell (BCC: the centre and one corner; FCC:
//! one corner and three face centres), the site's node with ALL its lattice struts, each
//! capped at half its length. In a uniform lattice the two caps of a strut's halves
//! coincide and cancel (the rows between them are translates), so the unit's volume is
//! the sum of those nodes' volumes (`map`).
//!
//! # What a lattice of these types needs
//!
//! - Nodes are shared: a corner by the 8 cells around it, a face centre by 2, a body centre
//!   by 1; struts too: a body diagonal or octahedron edge belongs to 1 cell, a face
//!   diagonal to the 2 cells of its face, a vertical edge to 4. Each lattice node is ONE
//!   `NodeSpec` with a `NodeStrut` per bond toward material, its direction the bond's
//!   integer vector (as f64; the far node holds its exact negation).
//! - Graded diameters meet as in the paper's connecting cell: a bond's diameter is the
//!   mean of the diameters of the cells that share it, a node's the mean of the cells
//!   around it; the node rows use the node's, a joint's end polygon the bond's, and both
//!   nodes of a bond get the same `Joint { at, diameter, spacing }` (`at` computed once).
//! - A joint fits where each node's `node::Layout::min_joint_length` (per direction set
//!   and P, proportional to D: cache it) leaves room; `standalone` puts it in the middle
//!   of the free length. The map's largest diameter is where a uniform lattice's nodes just
//!   fill every half strut.
//! - Welding is by ring index (`Cell::rings[i]` in `NodeSpec` order; `weld` here does it
//!   for one cell); at a void or the box a node keeps capped stubs for the cut (as BCC
//!   does) or drops those struts (a valid node on the remaining half-space set, whose back
//!   does not reach its centre when all its struts lie in one open half-space).
//! - BCC keeps `super::build` (`CellSpec`), whose output is the paper cell's, bit for bit.

use super::{map, CellError, NodeSpec, NodeStrut, StrutEnd};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The strut topologies of LANGUAGE.md v2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CellType {
    Bcc,
    Bccz,
    Fcc,
    Fccz,
    Octet,
}

/// An integer site or direction, in half-cell units.
pub type Site = [i32; 3];

impl From<crate::ir::CellKind> for CellType {
    fn from(k: crate::ir::CellKind) -> Self {
        use crate::ir::CellKind as K;
        match k {
            K::Bcc => CellType::Bcc,
            K::Bccz => CellType::Bccz,
            K::Fcc => CellType::Fcc,
            K::Fccz => CellType::Fccz,
            K::Octet => CellType::Octet,
        }
    }
}

impl CellType {
    pub const ALL: [CellType; 5] = [
        CellType::Bcc,
        CellType::Bccz,
        CellType::Fcc,
        CellType::Fccz,
        CellType::Octet,
    ];

    pub fn name(self) -> &'static str {
        match self {
            CellType::Bcc => "bcc",
            CellType::Bccz => "bccz",
            CellType::Fcc => "fcc",
            CellType::Fccz => "fccz",
            CellType::Octet => "octet",
        }
    }

    pub fn from_name(name: &str) -> Option<CellType> {
        CellType::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The struts of one cell as pairs of sites (lower site first in a fixed order).
    pub fn struts(self) -> Vec<(Site, Site)> {
        let corners: Vec<Site> = signs3();
        let faces: Vec<Site> = face_centres();
        let mut out = Vec::new();
        let bcc = |out: &mut Vec<(Site, Site)>| {
            for &c in &corners {
                out.push(([0, 0, 0], c));
            }
        };
        let verticals = |out: &mut Vec<(Site, Site)>| {
            for x in [-1, 1] {
                for y in [-1, 1] {
                    out.push(([x, y, -1], [x, y, 1]));
                }
            }
        };
        let fcc = |out: &mut Vec<(Site, Site)>| {
            for &f in &faces {
                for &c in &corners {
                    // The corners of face f: the same sign on f's axis.
                    if (0..3).all(|k| f[k] == 0 || f[k] == c[k]) {
                        out.push((f, c));
                    }
                }
            }
        };
        match self {
            CellType::Bcc => bcc(&mut out),
            CellType::Bccz => {
                bcc(&mut out);
                verticals(&mut out);
            }
            CellType::Fcc => fcc(&mut out),
            CellType::Fccz => {
                fcc(&mut out);
                verticals(&mut out);
            }
            CellType::Octet => {
                fcc(&mut out);
                for (i, &a) in faces.iter().enumerate() {
                    for &b in &faces[i + 1..] {
                        // Adjacent face centres (not opposite ones).
                        if dot_i(a, b) == 0 {
                            out.push((a, b));
                        }
                    }
                }
            }
        }
        out
    }

    /// The node classes of the repeating unit: one site per class in a cell and the
    /// directions of ALL its lattice struts.
    pub fn unit_nodes(self) -> Vec<(Site, Vec<Site>)> {
        let diag: Vec<Site> = signs3();
        let vertical: Vec<Site> = vec![[0, 0, -2], [0, 0, 2]];
        let cubo: Vec<Site> = cuboctahedron();
        let in_plane =
            |ax: usize| -> Vec<Site> { cubo.iter().copied().filter(|d| d[ax] == 0).collect() };
        let fcc_faces = || -> Vec<(Site, Vec<Site>)> {
            (0..3)
                .map(|ax| {
                    let mut s = [0, 0, 0];
                    s[ax] = 1;
                    (s, in_plane(ax))
                })
                .collect()
        };
        match self {
            CellType::Bcc => vec![([0, 0, 0], diag.clone()), ([1, 1, 1], diag)],
            CellType::Bccz => {
                let mut corner = diag.clone();
                corner.extend(vertical);
                vec![([0, 0, 0], diag), ([1, 1, 1], corner)]
            }
            CellType::Fcc => {
                let mut v = vec![([1, 1, 1], cubo.clone())];
                v.extend(fcc_faces());
                v
            }
            CellType::Fccz => {
                let mut corner = cubo.clone();
                corner.extend(vertical);
                let mut v = vec![([1, 1, 1], corner)];
                v.extend(fcc_faces());
                v
            }
            CellType::Octet => {
                let mut v = vec![([1, 1, 1], cubo.clone())];
                for ax in 0..3 {
                    let mut s = [0, 0, 0];
                    s[ax] = 1;
                    v.push((s, cubo.clone()));
                }
                v
            }
        }
    }

    /// Total strut length of the lattice per cell, in cell sizes (each strut once).
    pub fn strut_length_per_cell(self) -> f64 {
        0.5 * self
            .unit_nodes()
            .iter()
            .flat_map(|(_, dirs)| dirs.iter().map(|d| 0.5 * len_i(*d)))
            .sum::<f64>()
    }
}

fn dot_i(a: Site, b: Site) -> i32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn len_i(a: Site) -> f64 {
    (dot_i(a, a) as f64).sqrt()
}

/// The 8 corners in the BCC strut order of `net::strut_direction` (azimuths 45°, −45°,
/// −135°, 135°; top, then bottom).
fn signs3() -> Vec<Site> {
    (0..8)
        .map(|s| super::net::bcc_line(s).map(|x| x as i32))
        .collect()
}

fn face_centres() -> Vec<Site> {
    vec![
        [1, 0, 0],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, 0, 1],
        [0, 0, -1],
    ]
}

/// The 12 face-diagonal directions (the FCC nearest neighbours).
fn cuboctahedron() -> Vec<Site> {
    let mut v = Vec::new();
    for a in [1, -1] {
        for b in [1, -1] {
            v.push([a, b, 0]);
            v.push([a, 0, b]);
            v.push([0, a, b]);
        }
    }
    v
}

fn world(s: Site, size: f64) -> [f64; 3] {
    s.map(|x| x as f64 * 0.5 * size)
}

fn fdir(d: Site) -> [f64; 3] {
    d.map(|x| x as f64)
}

/// The standalone cell of type `kind` (module doc): cell edge `size`, every strut of
/// diameter `diameter`. BCC is `super::standalone`, the paper's cell.
pub fn standalone(
    kind: CellType,
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Result<super::Cell, CellError> {
    super::check_standalone(kind, size, diameter, sides)?;
    if kind == CellType::Bcc {
        return super::standalone(size, diameter, sides, tolerance);
    }
    let plan = plan(kind, sides)?;
    let spacing = map::default_joint_spacing(diameter);
    // Per strut between two nodes: the joint, placed in the middle of the length the two
    // nodes leave free, computed once so both nodes receive the same bits.
    let joints: Vec<Option<[f64; 3]>> = plan
        .struts
        .iter()
        .map(|st| {
            let (Some(na), Some(nb)) = (st.need[0], st.need[1]) else {
                return Ok(None);
            };
            let len = len_i(st.dir) * 0.5 * size;
            let (need_a, need_b) = (na * diameter + spacing, nb * diameter + spacing);
            if need_a + need_b > len {
                return Err(CellError::StrutTooShort {
                    strut: st.id,
                    length: len,
                    min: need_a + need_b,
                });
            }
            let t = (need_a + 0.5 * (len - need_a - need_b)) / len;
            let (pa, pb) = (world(st.ends[0], size), world(st.ends[1], size));
            Ok(Some([0, 1, 2].map(|q| pa[q] + t * (pb[q] - pa[q]))))
        })
        .collect::<Result<_, _>>()?;
    let mut specs: Vec<(NodeSpec, Vec<usize>)> = Vec::new();
    for node in &plan.nodes {
        let mut ns = Vec::new();
        for &(k, from_a) in &node.struts {
            let st = &plan.struts[k];
            let d = if from_a { st.dir } else { st.dir.map(|x| -x) };
            let end = match joints[k] {
                Some(at) => StrutEnd::Joint {
                    at,
                    diameter,
                    spacing,
                },
                None => StrutEnd::Cap {
                    length: len_i(d) * 0.5 * size,
                    diameter,
                },
            };
            ns.push(NodeStrut { dir: fdir(d), end });
        }
        specs.push((
            NodeSpec {
                centre: world(node.site, size),
                diameter,
                sides,
                tolerance,
                struts: ns,
            },
            node.struts.iter().map(|x| x.0).collect(),
        ));
    }
    let built: Vec<super::Cell> = specs
        .par_iter()
        .map(|(s, _)| super::build_node(s))
        .collect::<Result<_, _>>()?;
    weld(built, specs.iter().map(|(_, ids)| ids.clone()).collect())
}

/// One strut of the standalone cell: its sites, direction from the first to the second,
/// and per end the node's need per unit diameter (`None`: a capped end, no node).
struct PlanStrut {
    id: usize,
    ends: [Site; 2],
    dir: Site,
    need: [Option<f64>; 2],
}

struct PlanNode {
    site: Site,
    /// (strut, whether this node is the strut's first end).
    struts: Vec<(usize, bool)>,
}

struct Plan {
    struts: Vec<PlanStrut>,
    nodes: Vec<PlanNode>,
}

/// The standalone cell's nodes and the room each needs on each strut (per unit D, the
/// joint's row spacing excluded).
fn plan(kind: CellType, sides: usize) -> Result<Plan, CellError> {
    let struts = kind.struts();
    let mut sites: Vec<Site> = struts.iter().flat_map(|&(a, b)| [a, b]).collect();
    sites.sort_unstable();
    sites.dedup();
    let valence = |s: Site| struts.iter().filter(|&&(a, b)| a == s || b == s).count();
    let mut ps: Vec<PlanStrut> = struts
        .iter()
        .enumerate()
        .map(|(id, &(a, b))| PlanStrut {
            id,
            ends: [a, b],
            dir: [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            need: [None, None],
        })
        .collect();
    let mut nodes = Vec::new();
    for &site in sites.iter().filter(|&&s| valence(s) >= 2) {
        let mine: Vec<(usize, bool)> = struts
            .iter()
            .enumerate()
            .filter(|(_, &(a, b))| a == site || b == site)
            .map(|(k, &(a, _))| (k, a == site))
            .collect();
        let dirs: Vec<[f64; 3]> = mine
            .iter()
            .map(|&(k, from_a)| {
                fdir(if from_a {
                    ps[k].dir
                } else {
                    ps[k].dir.map(|x| -x)
                })
            })
            .collect();
        let lay = super::node::layout(&dirs, sides)?;
        for (i, &(k, from_a)) in mine.iter().enumerate() {
            ps[k].need[usize::from(!from_a)] = Some(lay.min_joint_length(i, 1.0, 0.0));
        }
        nodes.push(PlanNode { site, struts: mine });
    }
    Ok(Plan { struts: ps, nodes })
}

/// The largest diameter (cell sizes) at which every strut of the standalone cell of `kind`
/// holds its two nodes and a joint (BCC: the map's).
pub fn standalone_max_diameter(kind: CellType, sides: usize) -> Result<f64, CellError> {
    if kind == CellType::Bcc {
        return Ok(map::diameter_range(1.0, sides).1);
    }
    let p = plan(kind, sides)?;
    let mut best = f64::INFINITY;
    for st in &p.struts {
        if let (Some(a), Some(b)) = (st.need[0], st.need[1]) {
            let per_d = a + b + 2.0 * map::JOINT_SPACING_REL;
            best = best.min((1.0 - map::RANGE_MARGIN) * len_i(st.dir) * 0.5 / per_d);
        }
    }
    Ok(best)
}

/// Weld nodes whose struts (by global strut id) share joint rings: the first node's ring
/// vertices stand for the second's. The result's `net` and per-node data are the first
/// node's; `rings` is empty (every joint is closed), `rim_edges` and `extraordinary` are
/// all nodes', renumbered.
fn weld(cells: Vec<super::Cell>, ids: Vec<Vec<usize>>) -> Result<super::Cell, CellError> {
    let mut mesh = Mesh::new();
    let mut first_ring: std::collections::BTreeMap<usize, Vec<u32>> = Default::default();
    let mut rim_edges = Vec::new();
    let mut extraordinary = Vec::new();
    let mut apex = Vec::new();
    let mut tri_params = Vec::new();
    let mut level = 0;
    let mut gap: f64 = 0.0;
    let mut snap: f64 = 0.0;
    let mut net = None;
    for (c, ids) in cells.into_iter().zip(ids) {
        let mut map = vec![u32::MAX; c.mesh.positions.len()];
        for (local, &k) in ids.iter().enumerate() {
            let (Some(ring), Some(t)) = (
                c.rings.get(local).and_then(|r| r.as_ref()),
                first_ring.get(&k),
            ) else {
                continue;
            };
            if t.len() != ring.len() {
                return Err(CellError::Internal {
                    what: "the two halves of a strut have rings of different lengths",
                });
            }
            for (q, &v) in ring.iter().enumerate() {
                // Both nodes computed the ring from the same joint data: the same bits.
                if c.mesh.positions[v as usize] != mesh.positions[t[q] as usize] {
                    return Err(CellError::Internal {
                        what: "the two halves of a strut disagree on their joint ring",
                    });
                }
                map[v as usize] = t[q];
            }
        }
        for (v, m) in map.iter_mut().enumerate() {
            if *m == u32::MAX {
                *m = mesh.positions.len() as u32;
                mesh.positions.push(c.mesh.positions[v]);
            }
        }
        for (local, &k) in ids.iter().enumerate() {
            if let Some(ring) = c.rings.get(local).and_then(|r| r.as_ref()) {
                first_ring
                    .entry(k)
                    .or_insert_with(|| ring.iter().map(|&v| map[v as usize]).collect());
            }
        }
        mesh.triangles
            .extend(c.mesh.triangles.iter().map(|t| t.map(|i| map[i as usize])));
        rim_edges.extend(c.rim_edges.iter().map(|e| e.map(|i| map[i as usize])));
        extraordinary.extend(c.extraordinary.iter().map(|&i| map[i as usize]));
        apex.extend(c.apex.iter().map(|&i| map[i as usize]));
        tri_params.extend(c.tri_params.iter().copied());
        level = level.max(c.node_level);
        gap = gap.max(c.interface_gap_mm);
        snap = snap.max(c.ring_snap_mm);
        net.get_or_insert(c.net);
    }
    let net = net.ok_or(CellError::Internal {
        what: "a cell without nodes",
    })?;
    Ok(super::Cell {
        mesh,
        rings: Vec::new(),
        rim_edges,
        apex,
        extraordinary,
        node_level: level,
        interface_gap_mm: gap,
        tri_params,
        net,
        ring_snap_mm: snap,
        tubes: Vec::new(),
    })
}

/// The repeating unit's nodes for a uniform lattice of `kind` (module doc): every strut
/// of diameter `diameter` capped at half its length.
pub fn unit_node_specs(
    kind: CellType,
    size: f64,
    diameter: f64,
    sides: usize,
    tolerance: f64,
) -> Vec<NodeSpec> {
    kind.unit_nodes()
        .into_iter()
        .map(|(site, dirs)| NodeSpec {
            centre: world(site, size),
            diameter,
            sides,
            tolerance,
            struts: dirs
                .iter()
                .map(|&d| NodeStrut {
                    dir: fdir(d),
                    end: StrutEnd::Cap {
                        length: 0.25 * len_i(d) * size,
                        diameter,
                    },
                })
                .collect(),
        })
        .collect()
}

/// Per unit node diameter, the shortest half-strut each node class of the repeating unit
/// needs for a joint (node rows, clearance and the joint's row spacing), over its
/// half-strut length: the map's largest diameter is `size` / the largest of these.
pub fn unit_fit(kind: CellType, sides: usize) -> Result<f64, CellError> {
    let mut worst: f64 = 0.0;
    for (_, dirs) in kind.unit_nodes() {
        let f: Vec<[f64; 3]> = dirs.iter().map(|&d| fdir(d)).collect();
        let lay = super::node::layout(&f, sides)?;
        for (i, &d) in dirs.iter().enumerate() {
            let need = lay.min_joint_length(i, 1.0, map::JOINT_SPACING_REL);
            worst = worst.max(need / (0.25 * len_i(d)));
        }
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strut_counts_and_valences() {
        let count = |k: CellType| k.struts().len();
        assert_eq!(
            CellType::ALL.map(count),
            [8, 12, 24, 28, 36],
            "struts per standalone cell"
        );
        for k in CellType::ALL {
            for (_, dirs) in k.unit_nodes() {
                assert!(dirs.len() >= 4 && dirs.len() <= 14);
            }
            // Every strut is counted from both of its nodes: half-lengths sum to whole.
            assert!(k.strut_length_per_cell() > 0.0);
        }
        // BCC: 8 half-diagonals per cell, √3/2 each.
        assert!((CellType::Bcc.strut_length_per_cell() - 4.0 * 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(CellType::from_name("octet"), Some(CellType::Octet));
        assert_eq!(CellType::from_name("kagome"), None);
    }
}
