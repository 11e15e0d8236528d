//! The convex hull of a node's unit strut directions: the combinatorics of the node's
//! connector (`node`). Every direction is a hull vertex (points on a sphere are in convex
//! position); faces are convex polygons of cocircular directions (the cube's squares for
//! BCC, squares and triangles for the cuboctahedral FCC and octet nodes).
//!
//! Brute force over triples with a plane test at `COPLANAR_EPS`: node valences are small
//! (≤ `MAX_DIRECTIONS`), and a tolerance — not an exact predicate — is what keeps a face of
//! cocircular directions one polygon when their normalised coordinates are rounded.
//!
//! A flat set (every direction in one plane: valence 3, or the 4 in-plane struts of an FCC
//! face centre) has two faces, the polygon seen from either side, with opposite normals;
//! each of its edges lies in both. That is a sphere too (V − E + F = 2), so the connector
//! needs no special case for it. Fewer than 3 directions have no hull (`node` builds those
//! as a band or a dome).

use crate::mesh::{cross, dot, norm, sub};

/// Distance below which a direction counts as on a face's plane (unit vectors).
pub const COPLANAR_EPS: f64 = 1e-9;

/// Most directions a hull is computed for (the 26 neighbours of a cubic grid point).
pub const MAX_DIRECTIONS: usize = 26;

/// One face: its vertices counter-clockwise seen from outside, and its outward unit normal.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    pub verts: Vec<usize>,
    pub normal: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct Hull {
    pub faces: Vec<Face>,
    /// All directions in one plane (two faces, opposite normals).
    pub flat: bool,
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = norm(a);
    [a[0] / l, a[1] / l, a[2] / l]
}

/// The hull of `dirs` (unit vectors, pairwise distinct, at least 3 of them).
pub fn hull(dirs: &[[f64; 3]]) -> Option<Hull> {
    let n = dirs.len();
    if !(3..=MAX_DIRECTIONS).contains(&n) {
        return None;
    }
    let mut faces: Vec<Face> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let c = cross(sub(dirs[j], dirs[i]), sub(dirs[k], dirs[i]));
                if norm(c) < COPLANAR_EPS {
                    continue;
                }
                let nrm = unit(c);
                let off = dot(nrm, dirs[i]);
                let dist: Vec<f64> = dirs.iter().map(|&d| dot(nrm, d) - off).collect();
                let above = dist.iter().any(|&x| x > COPLANAR_EPS);
                let below = dist.iter().any(|&x| x < -COPLANAR_EPS);
                let on: Vec<usize> = (0..n).filter(|&m| dist[m].abs() <= COPLANAR_EPS).collect();
                for (ok, sign) in [(!above, 1.0), (!below, -1.0)] {
                    if !ok {
                        continue;
                    }
                    let fnrm = [sign * nrm[0], sign * nrm[1], sign * nrm[2]];
                    let dup = faces.iter().any(|f| {
                        let mut a = f.verts.clone();
                        a.sort_unstable();
                        a == on && dot(f.normal, fnrm) > 0.0
                    });
                    if !dup {
                        faces.push(Face {
                            verts: ccw(dirs, &on, fnrm),
                            normal: fnrm,
                        });
                    }
                }
            }
        }
    }
    let flat = faces.len() == 2 && faces[0].verts.len() == n;
    // Every direction must be a vertex and every edge in exactly two faces.
    let mut edges: Vec<(usize, usize)> = faces
        .iter()
        .flat_map(|f| {
            let m = f.verts.len();
            (0..m).map(move |q| (f.verts[q], f.verts[(q + 1) % m]))
        })
        .collect();
    edges.sort_unstable();
    let paired = edges.windows(2).all(|w| w[0] != w[1])
        && edges
            .iter()
            .all(|&(a, b)| edges.binary_search(&(b, a)).is_ok());
    let covered = (0..n).all(|v| faces.iter().any(|f| f.verts.contains(&v)));
    (paired && covered && !faces.is_empty()).then_some(Hull { faces, flat })
}

/// The vertices `on` of a face ordered counter-clockwise around `normal`, starting from the
/// lowest index.
fn ccw(dirs: &[[f64; 3]], on: &[usize], normal: [f64; 3]) -> Vec<usize> {
    let mut c = [0.0; 3];
    for &v in on {
        for k in 0..3 {
            c[k] += dirs[v][k] / on.len() as f64;
        }
    }
    let e1 = unit(sub(dirs[on[0]], c));
    let e2 = cross(normal, e1);
    let mut keyed: Vec<(f64, usize)> = on
        .iter()
        .map(|&v| {
            let d = sub(dirs[v], c);
            (
                dot(d, e2)
                    .atan2(dot(d, e1))
                    .rem_euclid(std::f64::consts::TAU),
                v,
            )
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let order: Vec<usize> = keyed.into_iter().map(|(_, v)| v).collect();
    let start = order
        .iter()
        .enumerate()
        .min_by_key(|&(_, &v)| v)
        .map_or(0, |(i, _)| i);
    (0..order.len())
        .map(|q| order[(start + q) % order.len()])
        .collect()
}

impl Hull {
    /// The two neighbours of `v` in face `f` (previous, next in its ccw order).
    pub fn around(&self, f: usize, v: usize) -> Option<(usize, usize)> {
        let vs = &self.faces[f].verts;
        let m = vs.len();
        let q = vs.iter().position(|&x| x == v)?;
        Some((vs[(q + m - 1) % m], vs[(q + 1) % m]))
    }

    /// Every hull edge once, as (lower, higher) vertex index, sorted.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut e: Vec<(usize, usize)> = self
            .faces
            .iter()
            .flat_map(|f| {
                let m = f.verts.len();
                (0..m).map(move |q| {
                    let (a, b) = (f.verts[q], f.verts[(q + 1) % m]);
                    (a.min(b), a.max(b))
                })
            })
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn units(v: &[[f64; 3]]) -> Vec<[f64; 3]> {
        v.iter().map(|&d| unit(d)).collect()
    }

    fn cube() -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    v.push([x, y, z]);
                }
            }
        }
        units(&v)
    }

    fn cuboctahedron() -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for a in [-1.0, 1.0] {
            for b in [-1.0, 1.0] {
                v.push([a, b, 0.0]);
                v.push([a, 0.0, b]);
                v.push([0.0, a, b]);
            }
        }
        units(&v)
    }

    #[test]
    fn cube_has_six_squares() {
        let h = hull(&cube()).expect("hull");
        assert!(!h.flat);
        assert_eq!(h.faces.len(), 6);
        assert!(h.faces.iter().all(|f| f.verts.len() == 4));
        assert_eq!(h.edges().len(), 12);
    }

    #[test]
    fn cuboctahedron_has_squares_and_triangles() {
        let h = hull(&cuboctahedron()).expect("hull");
        let sq = h.faces.iter().filter(|f| f.verts.len() == 4).count();
        let tr = h.faces.iter().filter(|f| f.verts.len() == 3).count();
        assert_eq!((sq, tr, h.edges().len()), (6, 8, 24));
    }

    #[test]
    fn flat_sets_have_two_faces() {
        let sq = units(&[
            [1.0, 1.0, 0.0],
            [-1.0, 1.0, 0.0],
            [-1.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
        ]);
        let h = hull(&sq).expect("hull");
        assert!(h.flat);
        assert_eq!(h.faces.len(), 2);
        assert!(dot(h.faces[0].normal, h.faces[1].normal) < -0.999);
        // Valence 3 is always flat; a T-junction's hull edge passes through the centre.
        let t = units(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]);
        let h = hull(&t).expect("hull");
        assert!(h.flat && h.edges().len() == 3);
    }

    #[test]
    fn outward_and_ccw() {
        for dirs in [cube(), cuboctahedron()] {
            let h = hull(&dirs).expect("hull");
            for f in &h.faces {
                let c = f.verts.iter().fold([0.0; 3], |a, &v| {
                    [a[0] + dirs[v][0], a[1] + dirs[v][1], a[2] + dirs[v][2]]
                });
                assert!(dot(c, f.normal) > 0.0);
                let (a, b, d) = (dirs[f.verts[0]], dirs[f.verts[1]], dirs[f.verts[2]]);
                assert!(dot(cross(sub(b, a), sub(d, a)), f.normal) > 0.0);
            }
        }
    }
}
