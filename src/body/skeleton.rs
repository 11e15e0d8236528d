//! A part's skeleton: the lattice's node-and-beam skeleton cut to the struts the part has.
//!
//! The lattice of a part is `(L ∩ C) ∪ S` (`cut`), so a strut exists where it runs inside
//! the cut space `C` and outside the solid material `S`: beyond the body or in a void it was
//! cut away, inside a solid region or the skin it was absorbed. The skeleton the DFAM checks
//! read struts from, and the one `output.skeleton` writes, keep exactly those stretches of
//! each beam: a beam is split where it crosses a triangle of either surface, and each piece
//! is kept when its midpoint is inside `C` and not inside `S` (exact winding numbers). A cut
//! end is a new node with the frustum's radius there; the nodes and beams the part keeps
//! whole are unchanged, in their order.
//!
//! The crossings are found in floating point: a piece shorter than `MIN_PIECE_REL` of its
//! beam is dropped (a strut grazing a surface leaves no sliver beam), which is far below
//! any strut the DFAM limits measure.

use super::cut::Scene;
use super::surface::Surface;
use super::winding::Side;
use crate::mesh::skeleton::{Beam, Skeleton};
use crate::mesh::{cross, dot, sub};
use std::collections::HashMap;

/// Pieces shorter than this fraction of their beam are dropped.
pub const MIN_PIECE_REL: f64 = 1e-6;

/// The stretches of `sk`'s beams that the part `(L ∩ C) ∪ S` has as struts.
pub fn clip(sk: &Skeleton, scene: &Scene) -> Skeleton {
    let mut out = Skeleton::default();
    let mut old_node: HashMap<u32, u32> = HashMap::new();
    let mut node = |out: &mut Skeleton, old: u32| -> u32 {
        *old_node.entry(old).or_insert_with(|| {
            out.nodes.push(sk.nodes[old as usize]);
            (out.nodes.len() - 1) as u32
        })
    };
    for beam in &sk.beams {
        let (a, b) = (sk.nodes[beam.a as usize], sk.nodes[beam.b as usize]);
        let mut ts = vec![0.0, 1.0];
        crossings(&scene.cut, a, b, &mut ts);
        if let Some(s) = &scene.solid {
            crossings(s, a, b, &mut ts);
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|x, y| (*x - *y).abs() < MIN_PIECE_REL);
        let at = |t: f64| std::array::from_fn::<f64, 3, _>(|k| a[k] + t * (b[k] - a[k]));
        let radius = |t: f64| beam.r1 + t * (beam.r2 - beam.r1);
        // Merge consecutive kept pieces into one stretch [t0, t1].
        let mut stretches: Vec<(f64, f64)> = Vec::new();
        for w in ts.windows(2) {
            if w[1] - w[0] < MIN_PIECE_REL || !is_strut(scene, at(0.5 * (w[0] + w[1]))) {
                continue;
            }
            match stretches.last_mut() {
                Some(last) if last.1 == w[0] => last.1 = w[1],
                _ => stretches.push((w[0], w[1])),
            }
        }
        for (t0, t1) in stretches {
            let mut end = |out: &mut Skeleton, t: f64, old: u32| {
                if t == 0.0 || t == 1.0 {
                    node(out, old)
                } else {
                    out.nodes.push(at(t));
                    (out.nodes.len() - 1) as u32
                }
            };
            let na = end(&mut out, t0, beam.a);
            let nb = end(&mut out, t1, beam.b);
            out.beams.push(Beam {
                a: na,
                b: nb,
                r1: radius(t0),
                r2: radius(t1),
            });
        }
    }
    out
}

/// Whether a point is on a strut of the part: inside `C`, not inside `S`.
fn is_strut(scene: &Scene, p: [f64; 3]) -> bool {
    scene.cut.inside.side(p) == Side::Inside
        && scene
            .solid
            .as_ref()
            .is_none_or(|s| s.inside.side(p) == Side::Outside)
}

/// Push the parameters t ∈ (0, 1) where the segment a→b crosses a triangle of `surface`.
fn crossings(surface: &Surface, a: [f64; 3], b: [f64; 3], ts: &mut Vec<f64>) {
    let lo = std::array::from_fn(|k| a[k].min(b[k]));
    let hi = std::array::from_fn(|k| a[k].max(b[k]));
    let d = sub(b, a);
    let scale = dot(d, d).sqrt();
    for t in surface.near(lo, hi, 1e-9 * scale.max(1.0)) {
        let [p, q, r] = surface.mesh().triangle_points(t as usize);
        let (e1, e2) = (sub(q, p), sub(r, p));
        let h = cross(d, e2);
        let det = dot(e1, h);
        if det.abs() <= 1e-300 {
            continue; // parallel to the triangle: the midpoint tests decide
        }
        let s = sub(a, p);
        let u = dot(s, h) / det;
        let qv = cross(s, e1);
        let v = dot(d, qv) / det;
        let tt = dot(e2, qv) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && tt < 1.0 {
            ts.push(tt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::shapes::{Fit, Shape};

    fn cube(lo: f64, hi: f64) -> Surface {
        Surface::new(
            &Shape::Box {
                lo: [lo; 3],
                hi: [hi; 3],
            }
            .mesh(0.01, Fit::Inner),
        )
    }

    /// A beam through a box part keeps only its inside stretch, with the radius there; a
    /// beam wholly inside is kept whole (same nodes); one wholly outside is dropped; a
    /// solid in the middle splits a beam in two.
    #[test]
    fn beams_keep_their_stretches_inside_the_cut_space_and_outside_the_solid() {
        let sk = Skeleton {
            nodes: vec![
                [-1.0, 0.5, 0.5],
                [2.0, 0.5, 0.5],
                [0.2, 0.2, 0.2],
                [0.8, 0.8, 0.8],
                [5.0, 5.0, 5.0],
                [6.0, 5.0, 5.0],
            ],
            beams: vec![
                Beam {
                    a: 0,
                    b: 1,
                    r1: 0.1,
                    r2: 0.4,
                },
                Beam {
                    a: 2,
                    b: 3,
                    r1: 0.2,
                    r2: 0.2,
                },
                Beam {
                    a: 4,
                    b: 5,
                    r1: 0.2,
                    r2: 0.2,
                },
            ],
        };
        let scene = Scene {
            cut: cube(0.0, 1.0),
            solid: None,
        };
        let c = clip(&sk, &scene);
        assert_eq!(c.beams.len(), 2);
        let b0 = c.beams[0];
        let (p, q) = (c.nodes[b0.a as usize], c.nodes[b0.b as usize]);
        assert!(
            (p[0] - 0.0).abs() < 1e-12 && (q[0] - 1.0).abs() < 1e-12,
            "{p:?} {q:?}"
        );
        assert!((b0.r1 - 0.2).abs() < 1e-12 && (b0.r2 - 0.3).abs() < 1e-12);
        let b1 = c.beams[1];
        assert_eq!(c.nodes[b1.a as usize], [0.2, 0.2, 0.2]);
        assert_eq!(c.nodes[b1.b as usize], [0.8, 0.8, 0.8]);
        let with_solid = Scene {
            cut: cube(0.0, 1.0),
            solid: Some(cube(0.4, 0.6)),
        };
        let c = clip(&sk, &with_solid);
        // The first beam crosses the solid at x = 0.4..0.6; the diagonal crosses it too.
        assert_eq!(c.beams.len(), 4, "{:?}", c.beams);
        let total: f64 = (0..c.beams.len()).map(|i| c.beam_length(i)).sum();
        let diag = (3.0f64).sqrt() * 0.6;
        let expect = 1.0 - 0.2 + diag - (3.0f64).sqrt() * 0.2;
        assert!((total - expect).abs() < 1e-9, "{total} vs {expect}");
    }
}
