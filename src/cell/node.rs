//! A node for any set of strut directions: frames, ring distances and the connector that
//! `net::assemble_net` turns into the Doo–Sabin control mesh.
//!
//! Frames. Strut i runs along `s = dir/|dir|`; its section frame is the canonical frame of
//! its line (`net::line_frame`: `a` the projection of +z, or of +x for a vertical line) with
//! `w = a × s`, so that `a × w = −s` (never mirrored). Its polygons are then the canonical
//! polygons of the line (β_k is symmetric under β → −β), so a joint needs no twist.
//!
//! Connector: the truncated convex hull of the unit directions (`hull`). Every hull vertex
//! is a strut's innermost ring, every hull edge (i, j) a bridging quad between a straddling
//! ring edge of i and one of j, every hull face one polygon made of the arcs its rings
//! turn toward it. Around ring i the incident faces are ordered by the angle φ_F of their
//! outward normals projected into the section plane (the spherical Voronoi cell of d_i:
//! its vertices are those normals); the straddle of the edge between faces F_r and F_r+1
//! is the ring edge that contains the boundary angle θ — the neighbour's projected
//! direction when it lies strictly between φ_r and φ_r+1 (always, for BCC: 60°, 180°,
//! 300°), else the middle of that interval (an antipodal or nearly antipodal neighbour,
//! e.g. the two collinear struts of a T). A boundary exactly on a vertex (to
//! `ANGLE_SNAP`) goes to the ring edge that ends there, BCC's integer rule. Two boundaries
//! in one ring edge are spread to distinct edges by the order-keeping assignment nearest
//! to the ideal angles (`spread`). For BCC this is the truncated cube of `net::build_net`,
//! straddle for straddle (tests/cell.rs).
//!
//! A ring can straddle at most P edges, so a hull vertex with more neighbours than P
//! (FCCZ's corner at P = 4: 5) drops hull edges first: the longest edge at the first
//! such vertex, preferring a neighbour that is over the limit too, until every degree is
//! ≤ P; the two faces beside a dropped edge become one polygon. A connector that cannot be
//! made simple this way is refused (`CellError::TooFewSides`).
//!
//! Nasty cases. A flat set (valence 3, FCC's 4 in-plane struts) has a two-faced hull; each
//! ring splits into the two arcs facing either side, its two straddles toward its two
//! neighbours on the circle. A hemispherical set (all directions in one half-space, as at a
//! trimmed node) needs nothing special: its hull has faces facing away from every strut,
//! whose polygons close the node's back (the back does not reach the centre point when the
//! origin lies outside the hull; the node is a smooth junction of its struts in front of
//! it). Two struts make a band of P quads between their rings (a straight or bent tube,
//! paired by the reflection that minimises the band's edge lengths); one strut a dome.
//!
//! Ring distances. Ring i at distance t_i keeps `RING_FILL` of the room toward each hull
//! neighbour j: its support in the direction of d_j's projection is at most
//! `RING_FILL · t_i · tan(θ_ij / 2)` (θ_ij the angle between the struts; the bisector
//! plane is at tan(θ/2) of the distance). Per strut, so a strut whose neighbours are far
//! keeps a short node; never below `MIN_RING_DISTANCE`·D. Every length is proportional to
//! D: a node is similar at every diameter.

use super::hull::{self, Hull};
use super::net::RING_FILL;
use super::net::{line_frame, normalize, scale, vertex_angle, Connector, StrutFrame, StrutGeom};
use super::CellError;
use crate::mesh::{cross, dot, norm, sub};
use std::f64::consts::{PI, TAU};

/// Smallest angle between two struts of one node (degrees): below it the node's rings
/// sit many diameters out and the struts overlap long before.
pub const MIN_STRUT_ANGLE_DEG: f64 = 20.0;

/// Shortest innermost-ring distance, in node diameters (a straight pair or a lone strut has
/// no neighbour to keep room from).
pub const MIN_RING_DISTANCE: f64 = 0.5;

/// Boundary angles within this fraction of a polygon span of a vertex count as on it.
pub const ANGLE_SNAP: f64 = 1e-9;

/// A projection shorter than this (unit vectors) has no direction.
const DEGENERATE: f64 = 1e-9;

/// Where every strut of a node goes, per unit node diameter (all lengths scale with D).
#[derive(Clone, Debug)]
pub struct Layout {
    pub struts: Vec<StrutGeom>,
    pub connector: Connector,
}

impl Layout {
    /// The same layout for node diameter `d` (ring distances scale with D).
    pub fn scaled(&self, d: f64) -> Vec<StrutGeom> {
        self.struts
            .iter()
            .map(|g| StrutGeom {
                t0: g.t0 * d,
                twist_room: g.twist_room * d,
                ..*g
            })
            .collect()
    }
    /// Shortest skeleton distance from the centre to a Cap end of strut `i`, for node
    /// diameter `d` (a Joint end needs its row spacing more).
    pub fn min_cap_length(&self, i: usize, d: f64) -> f64 {
        StrutGeom {
            t0: self.struts[i].t0 * d,
            ..self.struts[i]
        }
        .min_cap_length(d)
    }
    /// Shortest distance from the centre to a Joint end of strut `i` whose last rows are
    /// `spacing` apart (the node, its rows, room for the twist to the canonical phase).
    pub fn min_joint_length(&self, i: usize, d: f64, spacing: f64) -> f64 {
        self.min_cap_length(i, d) + spacing + self.struts[i].twist_room * d
    }
}

fn angle_of(v: [f64; 3], f: &StrutFrame) -> f64 {
    dot(v, f.w).atan2(dot(v, f.a)).rem_euclid(TAU)
}

/// The part of `v` perpendicular to unit `s`.
fn perp(v: [f64; 3], s: [f64; 3]) -> [f64; 3] {
    sub(v, scale(s, dot(v, s)))
}

/// Extent of the P-gon of circumradius r toward in-plane angle θ.
fn support(sides: usize, r: f64, theta: f64) -> f64 {
    (0..sides)
        .map(|k| r * (vertex_angle(sides, k) - theta).cos())
        .fold(f64::MIN, f64::max)
}

/// The layout of a node whose struts run along `dirs` (exact vectors, any length > 0),
/// for P = `sides`, per unit node diameter.
pub fn layout(dirs: &[[f64; 3]], sides: usize) -> Result<Layout, CellError> {
    let n = dirs.len();
    if n == 0 || n > hull::MAX_DIRECTIONS {
        return Err(CellError::BadValence { struts: n });
    }
    for d in dirs {
        if !(d.iter().all(|x| x.is_finite()) && norm(*d) > 0.0) {
            return Err(CellError::BadParameter {
                name: "strut direction",
                value: norm(*d),
            });
        }
    }
    let units: Vec<[f64; 3]> = dirs.iter().map(|&d| normalize(d)).collect();
    let min_cos = MIN_STRUT_ANGLE_DEG.to_radians().cos();
    for i in 0..n {
        for j in i + 1..n {
            if dot(units[i], units[j]) > min_cos {
                return Err(CellError::StrutsTooClose {
                    a: i,
                    b: j,
                    angle_deg: dot(units[i], units[j]).clamp(-1.0, 1.0).acos().to_degrees(),
                    min_deg: MIN_STRUT_ANGLE_DEG,
                });
            }
        }
    }
    let base: Vec<StrutFrame> = (0..n)
        .map(|i| {
            let (_, fa, _) = line_frame(dirs[i]);
            let s = units[i];
            StrutFrame {
                s,
                a: fa,
                w: cross(fa, s),
            }
        })
        .collect();
    let r = 0.5 / (PI / sides as f64).cos();
    // Per ring: the node-row phase ψ, the connector, the hull neighbours to keep room from.
    let (psi, connector, neighbours): (Vec<f64>, Connector, Vec<(usize, usize)>) = match n {
        1 => (vec![0.0], Connector::Dome, Vec::new()),
        2 => (
            band_phases(&units, &base, sides),
            Connector::Band { offset: 0 },
            vec![(0, 1)],
        ),
        _ => {
            let h = hull::hull(&units).ok_or(CellError::Internal {
                what: "the convex hull of the strut directions failed",
            })?;
            let bounds = hull_bounds(&h, &units, &base, sides)?;
            let psi: Vec<f64> = bounds
                .iter()
                .map(|b| best_phase(&b.iter().map(|x| x.0).collect::<Vec<_>>(), sides))
                .collect();
            let mut straddles = Vec::with_capacity(n);
            for (i, b) in bounds.iter().enumerate() {
                let th: Vec<f64> = b.iter().map(|x| (x.0 - psi[i]).rem_euclid(TAU)).collect();
                let edges =
                    spread(&th, sides).ok_or(CellError::TooFewSides { sides, valence: n })?;
                let mut st: Vec<(usize, usize)> =
                    edges.into_iter().zip(b.iter().map(|x| x.1)).collect();
                st.sort_unstable();
                straddles.push(st);
            }
            if super::net::trace_faces(&straddles, sides).is_err() {
                return Err(CellError::TooFewSides { sides, valence: n });
            }
            (psi, Connector::Hull { straddles }, h.edges())
        }
    };
    let frames: Vec<StrutFrame> = (0..n).map(|i| rotate(&base[i], psi[i])).collect();
    let mut t0 = vec![MIN_RING_DISTANCE; n];
    // Room toward neighbour j of ring i.
    let room = |i: usize, j: usize, t: &mut [f64]| {
        let c = dot(units[i], units[j]).clamp(-1.0, 1.0);
        let theta = c.acos();
        let pj = perp(units[j], units[i]);
        if theta < PI - 1e-9 && norm(pj) > DEGENERATE {
            let e = support(sides, r, angle_of(pj, &frames[i]));
            let need = e / (RING_FILL * (0.5 * theta).tan());
            t[i] = t[i].max(need);
        }
    };
    for &(i, j) in &neighbours {
        room(i, j, &mut t0);
        room(j, i, &mut t0);
    }
    let connector = match connector {
        Connector::Band { .. } => Connector::Band {
            offset: band_offset(&units, &frames, &t0, sides, r),
        },
        c => c,
    };
    let struts = (0..n)
        .map(|i| StrutGeom {
            frame: frames[i],
            mirrored: false,
            t0: t0[i],
            line: dirs[i],
            twist: -psi[i],
            twist_room: TWIST_ROOM * r * psi[i].abs(),
        })
        .collect();
    Ok(Layout { struts, connector })
}

/// The frame turned by ψ about its strut: a' = a cos ψ + w sin ψ, w' = a' × s.
fn rotate(f: &StrutFrame, psi: f64) -> StrutFrame {
    let (c, s) = (psi.cos(), psi.sin());
    StrutFrame {
        s: f.s,
        a: [0, 1, 2].map(|k| c * f.a[k] + s * f.w[k]),
        w: [0, 1, 2].map(|k| c * f.w[k] - s * f.a[k]),
    }
}

/// Length a Joint end keeps between its end rows and its node rows per unit of twist arc
/// (circumradius × twist angle): a twist squeezed into less folds the tube.
pub const TWIST_ROOM: f64 = 1.0;

/// Weight of the twist (per boundary, rad²/rad²) against the boundaries' distance from
/// ring-edge midpoints in the phase choice: turn a ring only when it buys much more.
pub const TWIST_WEIGHT: f64 = 1.0;

/// Steps of the phase search over one polygon span.
const PHASE_STEPS: usize = 64;

/// The node-row phase that puts the boundaries `theta` nearest to ring-edge midpoints
/// (least squares), searched on `PHASE_STEPS` points of one span, 0 included; on a tie the
/// smallest turn.
fn best_phase(theta: &[f64], sides: usize) -> f64 {
    let span = TAU / sides as f64;
    let cost = |psi: f64| -> f64 {
        theta
            .iter()
            .map(|&t| {
                let x = t - psi;
                let d = x - (x / span).round() * span;
                d * d + TWIST_WEIGHT * psi * psi
            })
            .sum()
    };
    let mut best = (cost(0.0), 0.0f64);
    for q in 0..PHASE_STEPS {
        let psi = span * (q as f64 / PHASE_STEPS as f64 - 0.5);
        let c = cost(psi);
        if c < best.0 - 1e-12 || (c <= best.0 + 1e-12 && psi.abs() < best.1.abs() - 1e-15) {
            best = (c, psi);
        }
    }
    best.1
}

/// Phases of a band's two rings that make them mirror images through the bisector plane
/// (half the mismatch each).
fn band_phases(units: &[[f64; 3]], base: &[StrutFrame], sides: usize) -> Vec<f64> {
    let span = TAU / sides as f64;
    let nb = sub(units[0], units[1]);
    let refl = |x: [f64; 3]| -> [f64; 3] {
        let nb = normalize(nb);
        let k = 2.0 * dot(x, nb);
        [x[0] - k * nb[0], x[1] - k * nb[1], x[2] - k * nb[2]]
    };
    let mis = |p0: f64, p1: f64| -> f64 {
        let f0 = rotate(&base[0], p0);
        let f1 = rotate(&base[1], p1);
        // Vertex 0 of ring 0, reflected, against ring 1's vertex angles.
        let b0 = vertex_angle(sides, 0);
        let v = [0, 1, 2].map(|k| b0.cos() * f0.a[k] + b0.sin() * f0.w[k]);
        let x = angle_of(refl(v), &f1) - b0;
        x - (x / span).round() * span
    };
    let d = mis(0.0, 0.0);
    let mut out = vec![0.0, 0.0];
    let mut slope = (0.0, 0.0);
    for (s0, s1) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let (p0, p1) = (s0 * 0.5 * d, s1 * 0.5 * d);
        if mis(p0, p1).abs() < 1e-9 {
            out = vec![p0, p1];
            slope = (s0, s1);
            break;
        }
    }
    // The common turn that keeps the mirror (ψ0 + x, ψ1 ± x) and puts an edge midpoint of
    // ring 0 toward strut 1 (the inside of the bend: the least support there); a straight
    // pair has no inside and keeps the smallest turns.
    let pj = perp(units[1], units[0]);
    if norm(pj) > DEGENERATE && slope != (0.0, 0.0) {
        let th = angle_of(pj, &base[0]);
        let x = th - out[0];
        let x = x - (x / span).round() * span;
        for c in [1.0, -1.0] {
            let (p0, p1) = (out[0] + x, out[1] + c * x);
            if mis(p0, p1).abs() < 1e-9 {
                // Keep both turns within half a span (the polygons repeat every span).
                let wrap = |p: f64| p - (p / span).round() * span;
                let (w0, w1) = (wrap(p0), wrap(p1));
                if mis(w0, w1).abs() < 1e-9 {
                    return vec![w0, w1];
                }
                return vec![p0, p1];
            }
        }
    }
    out
}

/// Ring vertex positions (relative to the centre, unit node diameter) of strut i.
fn ring(
    units: &[[f64; 3]],
    frames: &[StrutFrame],
    t0: &[f64],
    sides: usize,
    r: f64,
    i: usize,
) -> Vec<[f64; 3]> {
    let f = &frames[i];
    (0..sides)
        .map(|k| {
            let b = vertex_angle(sides, k);
            let c = scale(units[i], t0[i]);
            [
                c[0] + r * (b.cos() * f.a[0] + b.sin() * f.w[0]),
                c[1] + r * (b.cos() * f.a[1] + b.sin() * f.w[1]),
                c[2] + r * (b.cos() * f.a[2] + b.sin() * f.w[2]),
            ]
        })
        .collect()
}

/// The band's pairing: ring 0 position k faces ring 1 position offset − k; the offset with
/// the shortest band edges (lowest on ties).
fn band_offset(
    units: &[[f64; 3]],
    frames: &[StrutFrame],
    t0: &[f64],
    sides: usize,
    r: f64,
) -> usize {
    let a = ring(units, frames, t0, sides, r, 0);
    let b = ring(units, frames, t0, sides, r, 1);
    let mut best = (f64::INFINITY, 0);
    for c in 0..sides {
        let cost: f64 = (0..sides)
            .map(|k| {
                let d = sub(a[k], b[(c + sides - k) % sides]);
                dot(d, d)
            })
            .sum();
        if cost < best.0 - 1e-12 {
            best = (cost, c);
        }
    }
    best.1
}

/// The ring edge (index of its first vertex) that holds boundary angle θ: β_a < θ ≤ β_a+1.
fn edge_of(theta: f64, sides: usize) -> usize {
    let mut t = theta / TAU * sides as f64 - 0.5;
    if (t - t.round()).abs() < ANGLE_SNAP {
        t = t.round();
    }
    (t.ceil() as i64 - 1).rem_euclid(sides as i64) as usize
}

/// Per ring, the boundary angles (in the frame `frames[i]`) and neighbours of its kept
/// hull edges, in ring order (see the module doc).
fn hull_bounds(
    h: &Hull,
    units: &[[f64; 3]],
    frames: &[StrutFrame],
    sides: usize,
) -> Result<Vec<Vec<(f64, usize)>>, CellError> {
    let n = units.len();
    // Per ring: (boundary angle, neighbour) in ring order.
    let mut bounds: Vec<Vec<(f64, usize)>> = Vec::with_capacity(n);
    for i in 0..n {
        let f = &frames[i];
        let mut around: Vec<(f64, usize)> = (0..h.faces.len())
            .filter(|&fi| h.faces[fi].verts.contains(&i))
            .map(|fi| (angle_of(h.faces[fi].normal, f), fi))
            .collect();
        around.sort_by(|a, b| a.0.total_cmp(&b.0));
        let m = around.len();
        let mut b = Vec::with_capacity(m);
        let mut used: Vec<usize> = Vec::new();
        for q in 0..m {
            let (phi0, f0) = around[q];
            let (phi1, f1) = around[(q + 1) % m];
            let len = {
                let l = (phi1 - phi0).rem_euclid(TAU);
                if l == 0.0 {
                    TAU
                } else {
                    l
                }
            };
            let (p0, n0) = h.around(f0, i).unwrap_or((usize::MAX, usize::MAX));
            let (p1, n1) = h.around(f1, i).unwrap_or((usize::MAX, usize::MAX));
            // Common neighbours of i in both faces (one; two for a flat hull).
            let mut common: Vec<usize> = [p0, n0]
                .into_iter()
                .filter(|&x| x != usize::MAX && (x == p1 || x == n1) && !used.contains(&x))
                .collect();
            common.dedup();
            let inside = |j: usize| -> Option<f64> {
                let pj = perp(units[j], units[i]);
                if norm(pj) <= DEGENERATE {
                    return None;
                }
                let th = angle_of(pj, f);
                let rel = (th - phi0).rem_euclid(TAU);
                (rel > 0.0 && rel < len).then_some(th)
            };
            let j = match common.len() {
                1 => common[0],
                // A flat hull: the neighbour whose projection lies in this interval, or
                // the degenerate (antipodal) one when the other lies in the next.
                2 => {
                    let degenerate = |j: usize| norm(perp(units[j], units[i])) <= DEGENERATE;
                    if inside(common[0]).is_some() {
                        common[0]
                    } else if inside(common[1]).is_some() || !degenerate(common[0]) {
                        common[1]
                    } else {
                        common[0]
                    }
                }
                _ => {
                    return Err(CellError::Internal {
                        what: "two faces around a hull vertex share no edge",
                    })
                }
            };
            used.push(j);
            let theta = inside(j).unwrap_or((phi0 + 0.5 * len).rem_euclid(TAU));
            b.push((theta, j));
        }
        bounds.push(b);
    }
    // Degree reduction: a ring straddles at most P edges.
    let mut removed: Vec<(usize, usize)> = Vec::new();
    let deg = |bounds: &Vec<Vec<(f64, usize)>>, removed: &Vec<(usize, usize)>, v: usize| {
        bounds[v]
            .iter()
            .filter(|&&(_, j)| !removed.contains(&(v.min(j), v.max(j))))
            .count()
    };
    while let Some(v) = (0..n).find(|&v| deg(&bounds, &removed, v) > sides) {
        let cand = bounds[v]
            .iter()
            .map(|&(_, j)| j)
            .filter(|&j| !removed.contains(&(v.min(j), v.max(j))) && deg(&bounds, &removed, j) > 2)
            .max_by(|&a, &b| {
                let over = |j: usize| deg(&bounds, &removed, j) > sides;
                let ang = |j: usize| -dot(units[v], units[j]);
                (over(a), ang(a))
                    .partial_cmp(&(over(b), ang(b)))
                    .unwrap_or(std::cmp::Ordering::Equal)
                    .then(b.cmp(&a))
            });
        match cand {
            Some(j) => removed.push((v.min(j), v.max(j))),
            None => return Err(CellError::TooFewSides { sides, valence: n }),
        }
    }
    Ok(bounds
        .iter()
        .enumerate()
        .map(|(i, b)| {
            b.iter()
                .copied()
                .filter(|&(_, j)| !removed.contains(&(i.min(j), i.max(j))))
                .collect()
        })
        .collect())
}

/// Distinct ring edges for boundary angles `theta` (in cyclic ring order), keeping their
/// cyclic order: each boundary's own edge when they are distinct, else the assignment
/// nearest (least squares, edge midpoints) to the ideal angles.
fn spread(theta: &[f64], sides: usize) -> Option<Vec<usize>> {
    let m = theta.len();
    if m == 0 || m > sides {
        return None;
    }
    let ideal: Vec<usize> = theta.iter().map(|&t| edge_of(t, sides)).collect();
    // Distinct and winding once in order: the rotation starting at the smallest is sorted.
    let start = (0..m).min_by_key(|&q| ideal[q]).unwrap_or(0);
    let rot: Vec<usize> = (0..m).map(|q| ideal[(start + q) % m]).collect();
    if rot.windows(2).all(|w| w[0] < w[1]) {
        return Some(ideal);
    }
    // Unrolled angles, increasing from theta[0].
    let mut un = vec![theta[0]];
    for q in 1..m {
        let step = (theta[q] - theta[q - 1]).rem_euclid(TAU);
        un.push(un[q - 1] + step);
    }
    let span = TAU / sides as f64;
    let mid = |a: i64| span * (a as f64 + 1.0);
    let p = sides as i64;
    let mut best: Option<(f64, Vec<i64>)> = None;
    let a0_ideal = ((un[0] / span).floor() as i64) - 1;
    for a0 in a0_ideal - p..=a0_ideal + p {
        // dp[q][a - a0]: least cost with boundary q on unrolled edge a.
        let width = p as usize;
        let mut cost = vec![vec![f64::INFINITY; width]; m];
        let mut from = vec![vec![0usize; width]; m];
        cost[0][0] = (un[0] - mid(a0)).powi(2);
        for q in 1..m {
            for x in q..width {
                let c = (un[q] - mid(a0 + x as i64)).powi(2);
                let (mut bc, mut bx) = (f64::INFINITY, 0);
                for y in q - 1..x {
                    if cost[q - 1][y] < bc {
                        bc = cost[q - 1][y];
                        bx = y;
                    }
                }
                cost[q][x] = bc + c;
                from[q][x] = bx;
            }
        }
        let (mut bc, mut bx) = (f64::INFINITY, 0);
        for x in m - 1..width {
            if cost[m - 1][x] < bc {
                bc = cost[m - 1][x];
                bx = x;
            }
        }
        if bc.is_finite() && best.as_ref().is_none_or(|b| bc < b.0 - 1e-15) {
            let mut xs = vec![0usize; m];
            xs[m - 1] = bx;
            for q in (1..m).rev() {
                xs[q - 1] = from[q][xs[q]];
            }
            best = Some((bc, xs.iter().map(|&x| a0 + x as i64).collect()));
        }
    }
    best.map(|(_, a)| a.iter().map(|&x| x.rem_euclid(p) as usize).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_of_follows_the_integer_rule() {
        // P = 8: 60° lies in edge 0 (22.5°–67.5°); P = 3: 60° is vertex 0 → edge 2.
        assert_eq!(edge_of(PI / 3.0, 8), 0);
        assert_eq!(edge_of(PI / 3.0, 3), 2);
        assert_eq!(edge_of(PI, 8), 3);
        for p in 3..=64 {
            for k in 0..p {
                let b = vertex_angle(p, k);
                assert_eq!(edge_of(b, p), (k + p - 1) % p, "P={p} k={k}");
                assert_eq!(edge_of(b + 1e-6, p), k, "P={p} k={k}");
            }
        }
    }

    #[test]
    fn spread_keeps_order_and_separates() {
        // Two boundaries in one edge of a square.
        let th = [0.1, 0.2, PI, 1.5 * PI];
        let a = spread(&th, 4).expect("fits");
        let mut s = a.clone();
        s.sort_unstable();
        s.dedup();
        assert_eq!(s.len(), 4);
        assert!(spread(&[0.0, 1.0, 2.0, 3.0, 4.0], 4).is_none());
    }

    #[test]
    fn every_cell_node_has_a_connector() {
        let v = |x: f64, y: f64, z: f64| [x, y, z];
        let sets: Vec<Vec<[f64; 3]>> = vec![
            vec![v(1., 0., 0.), v(-1., 0., 0.)],
            vec![v(1., 1., 1.), v(0., 0., 1.)],
            vec![v(1., 0., 0.), v(0., 1., 0.), v(-1., 0., 0.)],
            vec![
                v(1., 1., 0.),
                v(-1., 1., 0.),
                v(-1., -1., 0.),
                v(1., -1., 0.),
            ],
            vec![v(0., -1., -1.), v(-1., 0., -1.), v(-1., -1., 0.)],
        ];
        for p in [3, 4, 6, 8] {
            for s in &sets {
                let l = layout(s, p).expect("layout");
                assert_eq!(l.struts.len(), s.len());
            }
        }
    }
}
