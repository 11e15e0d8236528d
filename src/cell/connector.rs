//! How a node's strut rings are joined into its Doo–Sabin control mesh: the `Connector`
//! (per ring the straddles a bridging quad joins to a neighbour ring, a band of two rings,
//! or a dome over one), the BCC truncated-cube connector decided exactly from the polygon
//! sectors, the tracing of the connector's polygons from the straddles, and the check
//! that the resulting node mesh is an oriented sphere with one hole per strut (see the
//! `net` module doc for the construction).

use super::ds::PolyMesh;
use super::ds::NO_TAG;
use super::net::{ring_order, sector, strut_direction, strut_frame};
use super::CellError;
use crate::mesh::{dot, norm};

/// How the node's rings are joined (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub enum Connector {
    /// Per ring, its straddles in ring order: (ring position j of the edge j → j + 1, the
    /// neighbour strut whose straddle it is joined to).
    Hull { straddles: Vec<Vec<(usize, usize)>> },
    /// Two struts: a band of P quads, ring 0's position k facing ring 1's position
    /// `offset − k` (mod P).
    Band { offset: usize },
    /// One strut: the innermost ring closed by one polygon (a rounded end).
    Dome,
}

/// The cube corner (signs) of strut s.
fn corner(s: usize) -> [i32; 3] {
    strut_direction(s).map(|x| if x > 0.0 { 1 } else { -1 })
}

/// Cube face index of axis `ax` with sign `sg` (+x, −x, +y, −y, +z, −z).
fn face_index(ax: usize, sg: i32) -> usize {
    2 * ax + usize::from(sg < 0)
}

/// For strut s, the cube axis of each of its 3 sectors (0: vertical, 1: +120°, 2: −120°).
fn sector_axes(s: usize) -> [usize; 3] {
    let f = strut_frame(s);
    let c = corner(s);
    let mut ax = [2, 0, 1];
    // The horizontal face normals project to β = ±120°; find which is which.
    let beta = |axis: usize| {
        let mut n = [0.0; 3];
        n[axis] = c[axis] as f64;
        dot(n, f.w).atan2(dot(n, f.a))
    };
    if beta(0) > 0.0 {
        ax[1] = 0;
        ax[2] = 1;
    } else {
        ax[1] = 1;
        ax[2] = 0;
    }
    debug_assert!(beta(ax[1]) > 0.0 && beta(ax[2]) < 0.0);
    ax
}

/// The BCC connector (truncated cube): straddles where the exact sector changes.
pub fn bcc_connector(sides: usize) -> Result<Connector, CellError> {
    let p = sides;
    // sect[s][j]: cube face of the j-th innermost vertex (ccw order) of strut s.
    let sect: Vec<Vec<usize>> = (0..8)
        .map(|s| {
            let axes = sector_axes(s);
            let c = corner(s);
            ring_order(s, p)
                .iter()
                .map(|&k| {
                    let ax = axes[sector(p, k)];
                    face_index(ax, c[ax])
                })
                .collect()
        })
        .collect();
    // Neighbour of strut s across the cube edge between faces fa and fb.
    let across = |s: usize, fa: usize, fb: usize| -> usize {
        let k = 3 - fa / 2 - fb / 2;
        let mut c = corner(s);
        c[k] = -c[k];
        (0..8).find(|&t| corner(t) == c).unwrap_or(s)
    };
    let straddles: Vec<Vec<(usize, usize)>> = (0..8)
        .map(|s| {
            (0..p)
                .filter(|&j| sect[s][j] != sect[s][(j + 1) % p])
                .map(|j| (j, across(s, sect[s][j], sect[s][(j + 1) % p])))
                .collect()
        })
        .collect();
    if straddles.iter().any(|st| st.len() != 3) {
        return Err(CellError::BadSides { sides: p });
    }
    Ok(Connector::Hull { straddles })
}

/// Newell's normal of a polygon (unnormalised; exact for planar polygons).
fn newell(pos: &[[f64; 3]], poly: &[u32]) -> [f64; 3] {
    let mut nrm = [0.0; 3];
    for i in 0..poly.len() {
        let a = pos[poly[i] as usize];
        let b = pos[poly[(i + 1) % poly.len()] as usize];
        nrm[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nrm[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nrm[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    nrm
}

/// The connector's polygons as cycles of (ring, arc): arc r of ring s runs from after its
/// straddle r to its straddle r + 1; the polygon continues on the neighbour ring of that
/// straddle, with the arc after the neighbour's straddle back to s. Each cycle starts at
/// its lowest ring. Fails if a polygon would visit a ring twice or an arc were empty.
pub fn trace_faces(
    straddles: &[Vec<(usize, usize)>],
    sides: usize,
) -> Result<Vec<Vec<(usize, usize)>>, CellError> {
    let bad = CellError::Internal {
        what: "the connector's straddles do not form simple polygons",
    };
    for st in straddles {
        if st.is_empty() || st.windows(2).any(|w| w[0].0 >= w[1].0) || st[st.len() - 1].0 >= sides {
            return Err(bad);
        }
    }
    let next = |s: usize, r: usize| -> Option<(usize, usize)> {
        let st = &straddles[s];
        let t = st[(r + 1) % st.len()].1;
        let q = straddles.get(t)?.iter().position(|x| x.1 == s)?;
        Some((t, q))
    };
    let mut seen: Vec<Vec<bool>> = straddles.iter().map(|st| vec![false; st.len()]).collect();
    let mut cycles = Vec::new();
    for s0 in 0..straddles.len() {
        for r0 in 0..straddles[s0].len() {
            if seen[s0][r0] {
                continue;
            }
            let mut cyc = Vec::new();
            let (mut s, mut r) = (s0, r0);
            loop {
                if seen[s][r] || cyc.iter().any(|&(x, _)| x == s) {
                    return Err(bad);
                }
                seen[s][r] = true;
                cyc.push((s, r));
                let Some(nx) = next(s, r) else {
                    return Err(bad);
                };
                (s, r) = nx;
                if (s, r) == (s0, r0) {
                    break;
                }
            }
            if cyc.len() < 2 {
                return Err(bad);
            }
            cycles.push(cyc);
        }
    }
    Ok(cycles)
}

/// The node mesh must be a consistently oriented sphere with one open ring per strut.
pub(super) fn check_sphere_with_holes(
    m: &PolyMesh,
    struts: usize,
    sides: usize,
) -> Result<(), CellError> {
    let mut he: Vec<(u32, u32)> = m
        .faces
        .iter()
        .flat_map(|f| (0..f.len()).map(move |i| (f[i], f[(i + 1) % f.len()])))
        .collect();
    he.sort_unstable();
    let once = he.windows(2).all(|w| w[0] != w[1]);
    let unpaired = he
        .iter()
        .filter(|&&(a, b)| he.binary_search(&(b, a)).is_err())
        .count();
    let edges = (he.len() + unpaired) / 2;
    let chi = m.pos.len() as i64 - edges as i64 + m.faces.len() as i64;
    if once && unpaired == struts * sides && chi == 2 - struts as i64 {
        Ok(())
    } else {
        Err(CellError::Internal {
            what: "the node's control mesh is not a sphere with one hole per strut",
        })
    }
}

/// Joins the struts' innermost rings by `conn`: pushes the bridging quads and connector
/// polygons (tagged `NO_TAG`) onto `faces`/`tags` and returns the connector polygons'
/// face indices (see `Net::connector_faces`). `pos` holds rings 3 and 4 of each of the `n`
/// struts, `p` vertices each, in ring order.
pub(super) fn join_rings(
    conn: &Connector,
    n: usize,
    p: usize,
    pos: &[[f64; 3]],
    faces: &mut Vec<Vec<u32>>,
    tags: &mut Vec<u32>,
) -> Result<Vec<usize>, CellError> {
    // Innermost ring (ring 1 of the node strip) position j of strut s.
    let inner = |s: usize, j: usize| ((s * 2 + 1) * p + j % p) as u32;
    let mut connector_faces = Vec::new();
    match conn {
        Connector::Dome => {
            if n != 1 {
                return Err(CellError::Internal {
                    what: "a dome closes exactly one ring",
                });
            }
            connector_faces.push(faces.len());
            faces.push((0..p).map(|j| inner(0, j)).collect());
            tags.push(NO_TAG);
        }
        Connector::Band { offset } => {
            if n != 2 {
                return Err(CellError::Internal {
                    what: "a band joins exactly two rings",
                });
            }
            for k in 0..p {
                let m = (offset + 2 * p - k - 1) % p;
                faces.push(vec![
                    inner(0, k),
                    inner(0, k + 1),
                    inner(1, m),
                    inner(1, m + 1),
                ]);
                tags.push(NO_TAG);
            }
        }
        Connector::Hull { straddles } => {
            if straddles.len() != n {
                return Err(CellError::Internal {
                    what: "connector and struts differ in number",
                });
            }
            // Bridging quads [x, y, y'', x''], once per neighbour pair.
            for s in 0..n {
                for &(j, t) in &straddles[s] {
                    if t < s {
                        continue;
                    }
                    let Some(&(j2, _)) = straddles[t].iter().find(|x| x.1 == s) else {
                        return Err(CellError::Internal {
                            what: "a straddle has no partner on its neighbour ring",
                        });
                    };
                    faces.push(vec![
                        inner(s, j),
                        inner(s, j + 1),
                        inner(t, j2),
                        inner(t, j2 + 1),
                    ]);
                    tags.push(NO_TAG);
                }
            }
            // Connector polygons: the arcs between straddles, linked across the quads.
            let mut polys: Vec<Vec<u32>> = Vec::new();
            for cycle in trace_faces(straddles, p)? {
                let mut poly = Vec::new();
                for &(s, r) in &cycle {
                    let st = &straddles[s];
                    let (j_in, j_out) = (st[r].0, st[(r + 1) % st.len()].0);
                    let mut j = j_in + 1;
                    loop {
                        poly.push(inner(s, j));
                        if j % p == j_out {
                            break;
                        }
                        j += 1;
                    }
                }
                polys.push(poly);
            }
            // Deterministic order by the Newell normal's dominant axis and sign.
            // (dominant axis, negative, the polygon itself) sorts the polygons.
            type Key = (usize, bool, Vec<u32>);
            let mut keyed: Vec<Key> = polys
                .into_iter()
                .map(|poly| {
                    let nrm = newell(pos, &poly);
                    let ax = (1..3).fold(0, |b, k| if nrm[k].abs() > nrm[b].abs() { k } else { b });
                    (ax, nrm[ax] < 0.0, poly)
                })
                .collect();
            keyed.sort();
            for (_, _, poly) in keyed {
                connector_faces.push(faces.len());
                faces.push(poly);
                tags.push(NO_TAG);
            }
        }
    }
    Ok(connector_faces)
}

/// The connector polygons whose normals point most up and most down (`Net::apex_faces`);
/// empty without connector polygons.
pub(super) fn apex_faces(node_mesh: &PolyMesh, connector_faces: &[usize]) -> Vec<usize> {
    let Some(&first) = connector_faces.first() else {
        return Vec::new();
    };
    let nz = |f: usize| {
        let nrm = newell(&node_mesh.pos, &node_mesh.faces[f]);
        nrm[2] / norm(nrm)
    };
    let mut up = first;
    let mut down = first;
    for &f in connector_faces {
        if nz(f) > nz(up) {
            up = f;
        }
        if nz(f) < nz(down) {
            down = f;
        }
    }
    vec![up, down]
}
