//! Distances between points, segments and triangles, as floating-point measurements (the
//! pore and overhang checks measure with them; no topological decision rests on them).

use crate::mesh::{dot, norm, sub};

/// Closest points of the segments `p1 q1` and `p2 q2`: their parameters `(s, t)` in
/// [0, 1] and the distance between them (Ericson, Real-Time Collision Detection, 5.1.9).
pub fn segment_segment(p1: [f64; 3], q1: [f64; 3], p2: [f64; 3], q2: [f64; 3]) -> (f64, f64, f64) {
    let d1 = sub(q1, p1);
    let d2 = sub(q2, p2);
    let r = sub(p1, p2);
    let a = dot(d1, d1);
    let e = dot(d2, d2);
    let f = dot(d2, r);
    let (s, t) = if a <= 0.0 && e <= 0.0 {
        (0.0, 0.0)
    } else if a <= 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = dot(d1, r);
        if e <= 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = dot(d1, d2);
            let denom = a * e - b * b;
            let mut s = if denom > 0.0 {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let c1 = lerp(p1, q1, s);
    let c2 = lerp(p2, q2, t);
    (s, t, norm(sub(c1, c2)))
}

/// The closest point of segment `a b` to `p`: its parameter in [0, 1] and the distance.
pub fn point_segment(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> (f64, f64) {
    let d = sub(b, a);
    let len2 = dot(d, d);
    let s = if len2 > 0.0 {
        (dot(sub(p, a), d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (s, norm(sub(p, lerp(a, b, s))))
}

pub fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [0, 1, 2].map(|k| a[k] + s * (b[k] - a[k]))
}

fn add_scaled(a: [f64; 3], d: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]]
}

/// The point of triangle `abc` closest to `p` (Ericson, 5.1.5: by the Voronoi regions of
/// the corners, edges and face).
pub fn closest_on_triangle(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add_scaled(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add_scaled(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add_scaled(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom == 0.0 || !denom.is_finite() {
        return a;
    }
    let v = vb / denom;
    let w = vc / denom;
    add_scaled(add_scaled(a, ab, v), ac, w)
}

/// The closest points of two triangles that do not meet (`p` on `s`, `q` on `t`): the
/// distance of two disjoint convex polygons is reached at a corner of one against the
/// other or between two edges. For triangles that meet (test that first, exactly) it is
/// not their distance, which is 0.
pub fn closest_between_triangles(s: [[f64; 3]; 3], t: [[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let mut best = (f64::INFINITY, s[0], t[0]);
    let mut keep = |p: [f64; 3], q: [f64; 3]| {
        let d = norm(sub(p, q));
        if d < best.0 {
            best = (d, p, q);
        }
    };
    for &p in &s {
        keep(p, closest_on_triangle(p, t));
    }
    for &q in &t {
        keep(closest_on_triangle(q, s), q);
    }
    for i in 0..3 {
        for j in 0..3 {
            let (a, b) = (s[i], s[(i + 1) % 3]);
            let (c, d) = (t[j], t[(j + 1) % 3]);
            let (u, v, _) = segment_segment(a, b, c, d);
            keep(lerp(a, b, u), lerp(c, d, v));
        }
    }
    (best.1, best.2)
}
