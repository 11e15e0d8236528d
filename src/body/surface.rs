//! A closed surface prepared for the questions the body cut asks of it: does it come
//! within a margin of a box, or of a triangle; does a whole connected part of it lie
//! within a box; which side of it is a point on (exact winding number, `winding`).
//!
//! The proximity tests are conservative in floating point: callers grow boxes by a margin
//! far above the rounding (see `cut::MARGIN_REL`), so a `false` is certain and a `true`
//! may be a near miss.
//!
//! Triangles are bucketed in a uniform 3-D grid over the mesh's box (each triangle in every
//! bucket its own box overlaps); a query visits the buckets its box overlaps and tests each
//! triangle once, in the first visited bucket that holds it (no set of seen triangles).

use super::winding::InsideTest;
use crate::mesh::Mesh;
use crate::mesh::{cross, dot, sub};

/// A closed surface with its proximity index (see the module doc).
#[derive(Clone, Debug)]
pub struct Surface {
    pub inside: InsideTest,
    index: BoxIndex,
    /// The box of each vertex-connected part of the mesh.
    parts: Vec<[[f64; 3]; 2]>,
}

impl Surface {
    pub fn new(mesh: &Mesh) -> Surface {
        Surface {
            inside: InsideTest::new(mesh),
            index: BoxIndex::new(mesh),
            parts: part_boxes(mesh),
        }
    }
    pub fn mesh(&self) -> &Mesh {
        self.inside.mesh()
    }
    /// Whether some triangle meets the closed box `[lo − m, hi + m]`.
    pub fn touches(&self, lo: [f64; 3], hi: [f64; 3], m: f64) -> bool {
        let (lo, hi) = (lo.map(|x| x - m), hi.map(|x| x + m));
        let mut hit = false;
        self.index.visit(lo, hi, &mut |t| {
            hit = tri_box(self.mesh().triangle_points(t as usize), lo, hi);
            hit
        });
        hit
    }
    /// The triangles whose box meets `[lo − m, hi + m]` (a superset of those that meet it),
    /// in index order.
    pub fn near(&self, lo: [f64; 3], hi: [f64; 3], m: f64) -> Vec<u32> {
        let (lo, hi) = (lo.map(|x| x - m), hi.map(|x| x + m));
        let mut out = Vec::new();
        self.index.visit(lo, hi, &mut |t| {
            out.push(t);
            false
        });
        out.sort_unstable();
        out
    }
    /// Whether one of the triangles `cand` (from `near`) meets the box of triangle `p` grown
    /// by `m`.
    pub fn near_triangle(&self, cand: &[u32], p: [[f64; 3]; 3], m: f64) -> bool {
        let lo: [f64; 3] = std::array::from_fn(|k| p[0][k].min(p[1][k]).min(p[2][k]) - m);
        let hi: [f64; 3] = std::array::from_fn(|k| p[0][k].max(p[1][k]).max(p[2][k]) + m);
        cand.iter().any(|&t| {
            let b = self.index.boxes[t as usize];
            (0..3).all(|k| b[0][k] <= hi[k] && b[1][k] >= lo[k])
                && tri_box(self.mesh().triangle_points(t as usize), lo, hi)
        })
    }
    /// Whether a whole connected part of the surface lies in the box `[lo − m, hi + m]`.
    pub fn part_within(&self, lo: [f64; 3], hi: [f64; 3], m: f64) -> bool {
        self.parts
            .iter()
            .any(|b| (0..3).all(|k| b[0][k] >= lo[k] - m && b[1][k] <= hi[k] + m))
    }
}

/// The box of each vertex-connected set of triangles of `mesh`.
fn part_boxes(mesh: &Mesh) -> Vec<[[f64; 3]; 2]> {
    let mut uf = crate::union_find::UnionFind::new(mesh.positions.len());
    for t in &mesh.triangles {
        uf.union(t[0], t[1]);
        uf.union(t[0], t[2]);
    }
    let mut boxes: std::collections::BTreeMap<u32, [[f64; 3]; 2]> = Default::default();
    for t in &mesh.triangles {
        let b = boxes
            .entry(uf.find(t[0]))
            .or_insert([[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]]);
        for &i in t {
            let p = mesh.positions[i as usize];
            for k in 0..3 {
                b[0][k] = b[0][k].min(p[k]);
                b[1][k] = b[1][k].max(p[k]);
            }
        }
    }
    boxes.into_values().collect()
}

#[derive(Clone, Debug)]
struct BoxIndex {
    /// The mesh's box (`None`: no triangles).
    bbox: Option<[[f64; 3]; 2]>,
    lo: [f64; 3],
    size: [f64; 3],
    n: [usize; 3],
    start: Vec<u32>,
    tris: Vec<u32>,
    /// Per triangle, its box and its first bucket.
    boxes: Vec<[[f64; 3]; 2]>,
    first: Vec<[usize; 3]>,
}

impl BoxIndex {
    fn new(mesh: &Mesh) -> BoxIndex {
        let nt = mesh.triangles.len();
        let bbox = mesh.bbox().filter(|_| nt > 0);
        let [lo, hi] = bbox.unwrap_or([[0.0; 3], [1.0; 3]]);
        let side = ((nt as f64).cbrt().ceil() as usize).clamp(1, 128);
        let n = [side; 3];
        let size: [f64; 3] =
            std::array::from_fn(|k| ((hi[k] - lo[k]) / side as f64).max(f64::MIN_POSITIVE));
        let mut idx = BoxIndex {
            bbox,
            lo,
            size,
            n,
            start: Vec::new(),
            tris: Vec::new(),
            boxes: Vec::with_capacity(nt),
            first: Vec::with_capacity(nt),
        };
        let mut last = Vec::with_capacity(nt);
        for t in 0..nt {
            let p = mesh.triangle_points(t);
            let tlo: [f64; 3] = std::array::from_fn(|k| p[0][k].min(p[1][k]).min(p[2][k]));
            let thi: [f64; 3] = std::array::from_fn(|k| p[0][k].max(p[1][k]).max(p[2][k]));
            idx.boxes.push([tlo, thi]);
            idx.first.push(idx.cell(tlo));
            last.push(idx.cell(thi));
        }
        let nb = n[0] * n[1] * n[2];
        let mut count = vec![0u32; nb + 1];
        let each = |a: [usize; 3], b: [usize; 3], f: &mut dyn FnMut(usize)| {
            for k in a[2]..=b[2] {
                for j in a[1]..=b[1] {
                    for i in a[0]..=b[0] {
                        f(i + n[0] * (j + n[1] * k));
                    }
                }
            }
        };
        for t in 0..nt {
            each(idx.first[t], last[t], &mut |b| count[b + 1] += 1);
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut tris = vec![0u32; count[nb] as usize];
        for t in 0..nt {
            each(idx.first[t], last[t], &mut |b| {
                tris[fill[b] as usize] = t as u32;
                fill[b] += 1;
            });
        }
        idx.start = count;
        idx.tris = tris;
        idx
    }

    fn cell(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|k| {
            let x = ((p[k] - self.lo[k]) / self.size[k]).floor();
            if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize).min(self.n[k] - 1)
            }
        })
    }

    /// Call `f` once for every triangle whose box meets the closed box `[lo, hi]`, until it
    /// returns true.
    fn visit(&self, lo: [f64; 3], hi: [f64; 3], f: &mut dyn FnMut(u32) -> bool) {
        let Some([mlo, mhi]) = self.bbox else {
            return;
        };
        if (0..3).any(|k| hi[k] < mlo[k] || lo[k] > mhi[k]) {
            return;
        }
        let (a, b) = (self.cell(lo), self.cell(hi));
        for k in a[2]..=b[2] {
            for j in a[1]..=b[1] {
                for i in a[0]..=b[0] {
                    let bi = i + self.n[0] * (j + self.n[1] * k);
                    for &t in &self.tris[self.start[bi] as usize..self.start[bi + 1] as usize] {
                        // Its first bucket within the query's range: test it there only.
                        let fst = self.first[t as usize];
                        if [i, j, k] != std::array::from_fn(|d| fst[d].max(a[d])) {
                            continue;
                        }
                        let tb = self.boxes[t as usize];
                        if (0..3).all(|d| tb[0][d] <= hi[d] && tb[1][d] >= lo[d]) && f(t) {
                            return;
                        }
                    }
                }
            }
        }
    }
}

/// Separating-axis triangle–box overlap (Akenine-Möller), closed sets, in floating point:
/// callers grow the box by a margin far above the rounding, so a miss is certain.
fn tri_box(t: [[f64; 3]; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
    let c: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let h: [f64; 3] = std::array::from_fn(|k| 0.5 * (hi[k] - lo[k]));
    let v = t.map(|p| sub(p, c));
    for k in 0..3 {
        let mn = v[0][k].min(v[1][k]).min(v[2][k]);
        let mx = v[0][k].max(v[1][k]).max(v[2][k]);
        if mn > h[k] || mx < -h[k] {
            return false;
        }
    }
    let e = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    let sep = |axis: [f64; 3]| {
        let p = v.map(|q| dot(q, axis));
        let r = h[0] * axis[0].abs() + h[1] * axis[1].abs() + h[2] * axis[2].abs();
        let mn = p[0].min(p[1]).min(p[2]);
        let mx = p[0].max(p[1]).max(p[2]);
        mn > r || mx < -r
    };
    if sep(cross(e[0], e[1])) {
        return false;
    }
    for ei in e {
        for k in 0..3 {
            let mut ax = [0.0; 3];
            ax[k] = 1.0;
            let a = cross(ei, ax);
            if a != [0.0; 3] && sep(a) {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn touches_near_and_parts_agree_with_brute_force() {
        let a = Mesh::cuboid([0.0; 3], [4.0, 3.0, 2.0]);
        let mut m = a.clone();
        m.append(&Mesh::cuboid([1.0, 1.0, 0.5], [1.5, 1.5, 1.0]));
        let s = Surface::new(&m);
        for (lo, hi, want) in [
            ([0.5, 0.5, 0.2], [0.8, 0.8, 0.4], false),
            ([0.9, 0.9, 0.2], [1.1, 1.1, 0.6], true),
            ([-1.0, -1.0, -1.0], [-0.5, -0.5, -0.5], false),
            ([3.9, 0.5, 0.5], [4.5, 0.6, 0.6], true),
        ] {
            assert_eq!(s.touches(lo, hi, 1e-6), want, "{lo:?} {hi:?}");
            let brute = (0..m.triangles.len()).any(|t| tri_box(m.triangle_points(t), lo, hi));
            assert_eq!(brute, want);
        }
        let all = s.near([-1.0; 3], [5.0; 3], 0.0);
        assert_eq!(all, (0..m.triangles.len() as u32).collect::<Vec<_>>());
        assert!(s.part_within([0.9, 0.9, 0.4], [1.6, 1.6, 1.1], 0.0));
        assert!(!s.part_within([0.9, 0.9, 0.4], [1.6, 1.6, 0.9], 0.0));
    }
}
