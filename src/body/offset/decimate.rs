//! Half-edge collapses that keep every triangle in the band: a vertex merges into a
//! neighbour when the edge's link is just its two opposite corners (the surface stays a
//! 2-manifold), each moved triangle keeps its orientation against the old one and against
//! the distance gradient at its corners, and each is proven in the band as the contour's
//! are. Edges are tried shortest first, in passes, sequentially (deterministic). Frozen
//! vertices are neither merged nor merged into (the caller freezes where an earlier
//! decimation left sheets crossing).

use super::{triangle_band, Field, Vertex};
use crate::mesh::{cross, dot, norm, sub};

const PASSES: usize = 6;

struct State<'a> {
    field: &'a Field,
    v: &'a [Vertex],
    band: (f64, f64),
    /// +1 when the outward normal points away from the input surface (d > 0).
    sign: f64,
    t: Vec<[u32; 3]>,
    alive: Vec<bool>,
    inc: Vec<Vec<u32>>,
    dead: Vec<bool>,
    frozen: &'a [bool],
}

pub fn decimate(
    field: &Field,
    v: &[Vertex],
    tris: &[[u32; 3]],
    band: (f64, f64),
    frozen: &[bool],
) -> Vec<[u32; 3]> {
    let mut inc = vec![Vec::new(); v.len()];
    for (i, t) in tris.iter().enumerate() {
        for &x in t {
            inc[x as usize].push(i as u32);
        }
    }
    let sign = if field.is_inside(v[tris[0][0] as usize].x) {
        -1.0
    } else {
        1.0
    };
    let mut s = State {
        field,
        v,
        band,
        sign,
        t: tris.to_vec(),
        alive: vec![true; tris.len()],
        inc,
        dead: vec![false; v.len()],
        frozen,
    };
    for _ in 0..PASSES {
        let mut edges: Vec<(f64, u32, u32)> = Vec::new();
        for (i, t) in s.t.iter().enumerate() {
            if !s.alive[i] {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a < b {
                    edges.push((norm(sub(v[a as usize].x, v[b as usize].x)), a, b));
                }
            }
        }
        edges.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        let mut done = 0usize;
        for &(_, a, b) in &edges {
            if s.collapse(a, b) || s.collapse(b, a) {
                done += 1;
            }
        }
        if done * 50 < edges.len() {
            break;
        }
    }
    (0..s.t.len())
        .filter(|&i| s.alive[i])
        .map(|i| s.t[i])
        .collect()
}

impl State<'_> {
    fn normal(&self, t: [u32; 3]) -> [f64; 3] {
        let [a, b, c] = t.map(|i| self.v[i as usize].x);
        cross(sub(b, a), sub(c, a))
    }

    /// Merge `a` into `b` if that keeps the surface manifold, oriented and in the band.
    fn collapse(&mut self, a: u32, b: u32) -> bool {
        if self.dead[a as usize]
            || self.dead[b as usize]
            || self.frozen[a as usize]
            || self.frozen[b as usize]
        {
            return false;
        }
        let ta = &self.inc[a as usize];
        let shared: Vec<u32> = ta
            .iter()
            .copied()
            .filter(|&i| self.t[i as usize].contains(&b))
            .collect();
        if shared.len() != 2 {
            return false;
        }
        let third = |i: u32| {
            self.t[i as usize]
                .iter()
                .copied()
                .find(|&x| x != a && x != b)
                .unwrap_or(a)
        };
        let opp = [third(shared[0]), third(shared[1])];
        if opp[0] == opp[1] || opp.iter().any(|&o| self.inc[o as usize].len() < 4) {
            return false;
        }
        // Link condition: the common neighbours of a and b are the two opposite corners.
        let nb: Vec<u32> = self.inc[b as usize]
            .iter()
            .flat_map(|&i| self.t[i as usize])
            .collect();
        for &i in ta {
            for x in self.t[i as usize] {
                if x != a && x != b && !opp.contains(&x) && nb.contains(&x) {
                    return false;
                }
            }
        }
        let moved: Vec<u32> = ta.iter().copied().filter(|i| !shared.contains(i)).collect();
        for &i in &moved {
            let old = self.t[i as usize];
            let new = old.map(|x| if x == a { b } else { x });
            let (no, nn) = (self.normal(old), self.normal(new));
            let ln = norm(nn);
            if !(dot(no, nn) > 0.0 && ln > 0.0) {
                return false;
            }
            for x in new {
                let w = &self.v[x as usize];
                if self.sign * dot(nn, sub(w.x, w.at.q)) <= 0.0 {
                    return false;
                }
            }
            let [l, h] = triangle_band(self.field, new.map(|x| &self.v[x as usize]), self.band);
            if l < self.band.0 || h > self.band.1 {
                return false;
            }
        }
        for &i in &shared {
            self.alive[i as usize] = false;
            for x in self.t[i as usize] {
                self.inc[x as usize].retain(|&j| j != i);
            }
        }
        for &i in &moved {
            let t = &mut self.t[i as usize];
            for x in t.iter_mut() {
                if *x == a {
                    *x = b;
                }
            }
            self.inc[b as usize].push(i);
        }
        self.inc[a as usize].clear();
        self.dead[a as usize] = true;
        true
    }
}
