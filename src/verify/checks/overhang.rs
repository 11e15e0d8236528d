//! DFAM: overhangs (LANGUAGE.md `dfam.self_supporting_angle`).
//!
//! Two invariants, for build direction d and limit α:
//!
//! **Struts** (needs the skeleton): every beam rises at least α above the build plate —
//! its axis makes an angle of at least α with the plane normal to d. A strut at α has an
//! underside at α; a flatter one sags.
//!
//! **Surface**: no downward-facing surface flatter than α is left with nothing below it.
//! A triangle with outward unit normal n faces down when n·d < 0 and makes the angle
//! acos(−n·d) with the plate (0° looking straight down, 90° a wall). Triangles whose three
//! vertices lie on the lowest level rest on the plate. A flatter downward triangle is
//! *carried* — not an overhang — when it is the underside of a node that a strut below
//! carries: a smooth surface has flat points at every node's underside (the vault between
//! the struts that leave it downwards), and those are built on the struts that rise to
//! them. Everything else flatter than α needs support: a cap, a skin's underside, a node
//! with no strut below, the underside of a strut flatter than α.
//!
//! Which node's underside a triangle is comes from the skeleton: the triangle belongs to
//! the beam whose surface is nearest its centroid (within that beam's radius of it; farther
//! is no strut's surface), and to the end node of that beam's strut nearest to it; the
//! node is carried when it rests on the plate or one of its beams leads down to a lower
//! node at α or steeper, and the triangle is carried when its node is and its own beam
//! rises at α or steeper.
//!
//! **On a bare mesh** (no skeleton) the surface is judged alone, by what the surface shows:
//! the flatter downward triangles form edge-connected regions, and a region is carried
//! when the surface goes on downward from its lowest point (some vertex at its lowest
//! height has a neighbour lower still) — true of a node's underside with a strut below,
//! false of a cap, a node with nothing below and any region that is the bottom of what it
//! belongs to. It cannot tell a node's underside from a flat ledge whose surface also
//! continues downward (a cantilever off a wall, a skin's underside between the struts
//! that meet it): those pass on a bare mesh, and the strut angles are not checked there.
//!
//! Meaningful only for an outward-oriented mesh (the normals must point out).

use crate::mesh::{cross, dot, norm, sub, Mesh};
use crate::verify::struts::{Struts, NONE};
use crate::verify::topology::UnionFind;
use crate::verify::{Place, PLACES};
use rayon::prelude::*;

/// Triangle ids listed per surface place.
const PLACE_TRIANGLES: usize = 5;

/// Beams flatter than the limit.
pub struct StrutAngles {
    /// rad.
    pub limit: f64,
    /// Beams flatter than the limit as `(angle, beam)`, flattest first.
    pub flat: Vec<(f64, u32)>,
    /// The flattest beam of all, `(angle, beam)`.
    pub flattest: Option<(f64, u32)>,
    ends: Vec<[[f64; 3]; 2]>,
}

/// The angle of a beam's axis above the plate normal to `d`, rad.
fn inclination(a: [f64; 3], b: [f64; 3], d: [f64; 3]) -> f64 {
    let u = sub(b, a);
    let l = norm(u);
    if l > 0.0 {
        (dot(u, d).abs() / l).min(1.0).asin()
    } else {
        0.0
    }
}

/// Rounding allowance of the strut-angle check, radians: a strut whose exact elevation
/// equals the limit comes out within about 1e-15 of it; 1e-9 rad (6e-8°) is far above
/// that and far below any angle a printer distinguishes.
pub const AT_LIMIT_RAD: f64 = 1e-9;

impl StrutAngles {
    pub fn check(st: &Struts, d: [f64; 3], limit: f64) -> Self {
        let skeleton = st.skeleton;
        let mut all: Vec<(f64, u32)> = (0..skeleton.beams.len() as u32)
            .filter(|&i| st.strut_of[i as usize] != NONE)
            .map(|i| {
                let (a, b, _, _) = st.beam(i);
                (inclination(a, b, d), i)
            })
            .collect();
        all.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let flattest = all.first().copied();
        // A strut at the limit passes: FCC's vertical-face diagonals rise exactly 45°,
        // which the beam's coordinates give up to rounding.
        let n_flat = all.partition_point(|x| x.0 < limit - AT_LIMIT_RAD);
        all.truncate(n_flat);
        let ends = all
            .iter()
            .take(PLACES)
            .map(|&(_, i)| {
                let (a, b, _, _) = st.beam(i);
                [a, b]
            })
            .collect();
        StrutAngles {
            limit,
            flat: all,
            flattest,
            ends,
        }
    }

    pub fn passed(&self) -> bool {
        self.flat.is_empty()
    }

    fn summary(&self) -> String {
        let lim = self.limit.to_degrees();
        match (self.flattest, self.passed()) {
            (None, _) => "no strut".into(),
            (Some((a, _)), true) => format!(
                "every strut rises at least {lim:.1} deg above the plate (flattest {:.2} deg)",
                a.to_degrees()
            ),
            (Some((a, _)), false) => {
                let [p, q] = self.ends[0];
                format!(
                    "{} struts rise less than {lim:.1} deg above the plate (flattest {:.2} deg, from {} to {})",
                    self.flat.len(),
                    a.to_degrees(),
                    point(p),
                    point(q)
                )
            }
        }
    }

    pub fn places(&self) -> Vec<Place> {
        self.flat
            .iter()
            .zip(&self.ends)
            .map(|(&(a, _), &[p, q])| Place {
                what: "strut",
                at: [0, 1, 2].map(|k| 0.5 * (p[k] + q[k])),
                points: vec![p, q],
                triangles: Vec::new(),
                value: Some(a.to_degrees()),
            })
            .collect()
    }
}

fn point(p: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

/// An edge-connected group of unsupported triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// mm².
    pub area: f64,
    pub triangles: usize,
    /// The area-weighted centroid.
    pub at: [f64; 3],
}

pub struct Overhang {
    pub limit_deg: f64,
    /// Downward triangles flatter than the limit that nothing carries, ascending.
    pub unsupported: Vec<u32>,
    /// Their area, mm².
    pub area: f64,
    /// The flattest of them, degrees from the plate.
    pub flattest_deg: f64,
    /// Downward triangles flatter than the limit that are carried, and their area.
    pub carried: usize,
    pub carried_area: f64,
    /// How many regions the unsupported triangles form.
    pub region_count: usize,
    /// The largest regions, largest first, at most [`PLACES`], each with its first
    /// triangles.
    pub regions: Vec<(Region, Vec<u32>)>,
}

/// A downward triangle flatter than the limit: id, area, angle (rad).
type Flat = (u32, f64, f64);

/// What may carry a downward triangle flatter than the limit.
#[derive(Clone, Copy)]
pub enum Carriers<'a> {
    /// Nothing: every such triangle off the plate is flagged (the raw measure).
    Nothing,
    /// The surface alone (a bare mesh).
    Surface,
    /// The lattice's skeleton.
    Skeleton(&'a Struts<'a>),
}

impl Overhang {
    /// The raw mesh-side measure: every downward triangle flatter than `limit` (rad) that
    /// does not rest on the plate, nothing judged carried (what `docs/cells.md` states
    /// each cell type's overhang rule with). `d` is the unit build direction.
    pub fn check(mesh: &Mesh, d: [f64; 3], limit: f64) -> Self {
        Self::judge(
            mesh,
            &vec![false; mesh.triangles.len()],
            d,
            limit,
            Carriers::Nothing,
        )
    }

    /// `skip[t]` marks triangles to leave out (degenerate ones); `d` is the unit build
    /// direction, `limit` the self-supporting angle (rad); `carriers` what may carry a
    /// flat downward triangle.
    pub fn judge(mesh: &Mesh, skip: &[bool], d: [f64; 3], limit: f64, carriers: Carriers) -> Self {
        let height = |p: [f64; 3]| dot(p, d);
        let floor = mesh
            .triangles
            .iter()
            .flatten()
            .map(|&v| height(mesh.positions[v as usize]))
            .fold(f64::INFINITY, f64::min);
        let flat: Vec<Flat> = (0..mesh.triangles.len() as u32)
            .into_par_iter()
            .filter_map(|t| {
                if skip[t as usize] {
                    return None;
                }
                let [a, b, c] = mesh.triangle_points(t as usize);
                let n = cross(sub(b, a), sub(c, a));
                let len = norm(n);
                if len == 0.0 {
                    return None;
                }
                let down = -dot(n, d) / len;
                if down <= 0.0 || [a, b, c].iter().all(|&p| height(p) == floor) {
                    return None;
                }
                let angle = down.clamp(-1.0, 1.0).acos();
                (angle < limit).then_some((t, 0.5 * len, angle))
            })
            .collect();
        let carried = match carriers {
            Carriers::Nothing => vec![false; flat.len()],
            Carriers::Skeleton(st) => carried_by_skeleton(mesh, &flat, st, d, limit, floor),
            Carriers::Surface => carried_by_surface(mesh, &flat, d),
        };
        let mut unsupported = Vec::new();
        let (mut area, mut carried_area, mut n_carried) = (0.0, 0.0, 0);
        let mut flattest = f64::INFINITY;
        for (f, &c) in flat.iter().zip(&carried) {
            if c {
                n_carried += 1;
                carried_area += f.1;
            } else {
                unsupported.push(f.0);
                area += f.1;
                flattest = flattest.min(f.2);
            }
        }
        let (region_count, regions) = unsupported_regions(mesh, &unsupported);
        Overhang {
            limit_deg: limit.to_degrees(),
            unsupported,
            area,
            flattest_deg: flattest.to_degrees(),
            carried: n_carried,
            carried_area,
            region_count,
            regions,
        }
    }

    pub fn passed(&self) -> bool {
        self.unsupported.is_empty()
    }

    fn summary(&self) -> String {
        let lim = self.limit_deg;
        let carried = if self.carried > 0 {
            format!(
                " ({} triangles, {:.4} mm2, are node undersides carried by struts below)",
                self.carried, self.carried_area
            )
        } else {
            String::new()
        };
        if self.passed() {
            format!("no downward surface flatter than {lim:.1} deg is left unsupported{carried}")
        } else {
            let (r, _) = &self.regions[0];
            format!(
                "{} triangles ({:.4} mm2) of downward surface flatter than {lim:.1} deg have nothing below them (flattest {:.1} deg), in {} places, the largest {:.4} mm2 at {}; they need support{carried}",
                self.unsupported.len(),
                self.area,
                self.flattest_deg,
                self.region_count,
                r.area,
                point(r.at)
            )
        }
    }

    pub fn places(&self) -> Vec<Place> {
        self.regions
            .iter()
            .map(|(r, ids)| Place {
                what: "surface",
                at: r.at,
                points: Vec::new(),
                triangles: ids.clone(),
                value: Some(r.area),
            })
            .collect()
    }
}

/// The `self_supporting_angle` result: strut angles (when there is a skeleton) and the
/// surface.
pub struct SelfSupporting {
    pub struts: Option<StrutAngles>,
    pub surface: Overhang,
}

impl SelfSupporting {
    pub fn check(
        mesh: &Mesh,
        skip: &[bool],
        d: [f64; 3],
        limit: f64,
        struts: Option<&Struts>,
    ) -> Self {
        SelfSupporting {
            struts: struts.map(|st| StrutAngles::check(st, d, limit)),
            surface: Overhang::judge(
                mesh,
                skip,
                d,
                limit,
                struts.map_or(Carriers::Surface, Carriers::Skeleton),
            ),
        }
    }
    pub fn passed(&self) -> bool {
        self.surface.passed() && self.struts.as_ref().is_none_or(|s| s.passed())
    }
    pub fn detail(&self) -> String {
        match &self.struts {
            Some(s) => format!("{}; {}", s.summary(), self.surface.summary()),
            None => format!(
                "{} (judged from the surface alone: the mesh has no skeleton, so strut angles are not checked)",
                self.surface.summary()
            ),
        }
    }
    /// The flattest struts, then the largest unsupported regions.
    pub fn places(&self) -> Vec<Place> {
        let mut p = self.struts.as_ref().map(|s| s.places()).unwrap_or_default();
        p.extend(self.surface.places());
        p
    }
}

/// Per flat triangle: is it the underside of a node that a strut below carries (and on a
/// beam that is not itself too flat)?
fn carried_by_skeleton(
    mesh: &Mesh,
    flat: &[Flat],
    st: &Struts,
    d: [f64; 3],
    limit: f64,
    floor: f64,
) -> Vec<bool> {
    let sk = st.skeleton;
    let height = |p: [f64; 3]| dot(p, d);
    let node_carried: Vec<bool> = (0..sk.nodes.len() as u32)
        .map(|n| {
            let hn = height(sk.nodes[n as usize]);
            hn <= floor
                || st.beams_at(n).iter().any(|&i| {
                    let b = sk.beams[i as usize];
                    let m = if b.a == n { b.b } else { b.a };
                    let (p, q, _, _) = st.beam(i);
                    height(sk.nodes[m as usize]) < hn && inclination(p, q, d) >= limit
                })
        })
        .collect();
    flat.par_iter()
        .map(|&(t, _, _)| {
            let p = mesh.triangle_points(t as usize);
            let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
            let Some((b, dist)) = st.nearest_beam(c, st.radius_max) else {
                return false;
            };
            let beam = sk.beams[b as usize];
            if dist > beam.r1.max(beam.r2) {
                return false;
            }
            let (pa, pb, _, _) = st.beam(b);
            if inclination(pa, pb, d) < limit {
                return false;
            }
            let ends = st.ends[st.strut_of[b as usize] as usize];
            let ends = if ends[0] == NONE {
                [beam.a, beam.b]
            } else if ends[1] == NONE {
                [ends[0], ends[0]]
            } else {
                ends
            };
            let dist_to = |n: u32| norm(sub(sk.nodes[n as usize], c));
            let node = if dist_to(ends[1]) < dist_to(ends[0]) {
                ends[1]
            } else {
                ends[0]
            };
            node_carried[node as usize]
        })
        .collect()
}

/// Edge-connected groups of the triangles `ids` (ascending): per position in `ids`, the
/// position of its group's first triangle.
fn groups(mesh: &Mesh, ids: &[u32]) -> Vec<u32> {
    let mut edges: Vec<(u64, u32)> = Vec::with_capacity(3 * ids.len());
    for (i, &t) in ids.iter().enumerate() {
        let tri = mesh.triangles[t as usize];
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push(((u64::from(a.min(b)) << 32) | u64::from(a.max(b)), i as u32));
        }
    }
    edges.par_sort_unstable();
    let mut uf = UnionFind::new(ids.len());
    for w in edges.windows(2) {
        if w[0].0 == w[1].0 {
            uf.union(w[0].1, w[1].1);
        }
    }
    (0..ids.len() as u32).map(|i| uf.find(i)).collect()
}

/// Per flat triangle, judged by the surface alone: does the surface go on downward from
/// the lowest point of its region?
fn carried_by_surface(mesh: &Mesh, flat: &[Flat], d: [f64; 3]) -> Vec<bool> {
    let height = |v: u32| dot(mesh.positions[v as usize], d);
    let ids: Vec<u32> = flat.iter().map(|f| f.0).collect();
    let group = groups(mesh, &ids);
    let mut lowest = vec![f64::INFINITY; ids.len()];
    for (i, &t) in ids.iter().enumerate() {
        let g = group[i] as usize;
        for &v in &mesh.triangles[t as usize] {
            lowest[g] = lowest[g].min(height(v));
        }
    }
    // The regions' lowest vertices, and whether each has a lower neighbour.
    let mut low = vec![false; mesh.positions.len()];
    for (i, &t) in ids.iter().enumerate() {
        let g = group[i] as usize;
        for &v in &mesh.triangles[t as usize] {
            if height(v) == lowest[g] {
                low[v as usize] = true;
            }
        }
    }
    let mut lower = vec![false; mesh.positions.len()];
    for tri in &mesh.triangles {
        for &v in tri {
            if low[v as usize] && tri.iter().any(|&w| height(w) < height(v)) {
                lower[v as usize] = true;
            }
        }
    }
    let mut carried = vec![false; ids.len()];
    for (i, &t) in ids.iter().enumerate() {
        let g = group[i] as usize;
        if mesh.triangles[t as usize]
            .iter()
            .any(|&v| height(v) == lowest[g] && lower[v as usize])
        {
            carried[g] = true;
        }
    }
    (0..ids.len()).map(|i| carried[group[i] as usize]).collect()
}

/// The regions of the unsupported triangles: how many, and the largest with their first
/// triangles.
fn unsupported_regions(mesh: &Mesh, ids: &[u32]) -> (usize, Vec<(Region, Vec<u32>)>) {
    let group = groups(mesh, ids);
    let mut acc: Vec<(f64, usize, [f64; 3], Vec<u32>)> =
        vec![(0.0, 0, [0.0; 3], Vec::new()); ids.len()];
    for (i, &t) in ids.iter().enumerate() {
        let [a, b, c] = mesh.triangle_points(t as usize);
        let area = 0.5 * norm(cross(sub(b, a), sub(c, a)));
        let r = &mut acc[group[i] as usize];
        r.0 += area;
        r.1 += 1;
        for k in 0..3 {
            r.2[k] += area * (a[k] + b[k] + c[k]) / 3.0;
        }
        if r.3.len() < PLACE_TRIANGLES {
            r.3.push(t);
        }
    }
    let mut regions: Vec<(Region, Vec<u32>)> = acc
        .into_iter()
        .filter(|r| r.1 > 0)
        .map(|(area, n, m, first)| {
            let at = if area > 0.0 {
                m.map(|x| x / area)
            } else {
                [0.0; 3]
            };
            (
                Region {
                    area,
                    triangles: n,
                    at,
                },
                first,
            )
        })
        .collect();
    let count = regions.len();
    regions.sort_by(|a, b| b.0.area.total_cmp(&a.0.area).then(a.1.cmp(&b.1)));
    regions.truncate(PLACES);
    (count, regions)
}
