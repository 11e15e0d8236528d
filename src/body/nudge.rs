//! The band's Booleans made robust where a surface holds lattice vertices exactly.
//!
//! A surface of the scene can pass exactly through vertices of the band: a skin's inner
//! wall through the vertices of joint rings that lie in it (fccz, 2 mm voxels, skin
//! 0.5 mm: the face diagonals' rings are centred at z = 0.5 and hold vertices there), a
//! void through a node, a face coplanar with a strut cap. The Booleans' symbolic
//! perturbation keeps the topology of such a result consistent, but the face
//! triangulation can then cover a face's holes with triangles crossing the struts that
//! enter it (self-intersecting pairs on that face) — as it can when the surface passes
//! within a few tolerances of such vertices, not only exactly through them.
//!
//! So every band result is checked where it is made: its self-intersecting pairs and
//! degenerate triangles after rounding to f32 (what the output holds), the check the
//! verifier runs — on the band as built, over the triangles the Booleans made and those
//! whose box meets theirs (`made_flaws`: a pair of two of the cells' own triangles is the
//! lattice's, as the box route has it, and the build's verifier checks it), on a shifted
//! band over all of it. A result with none is taken as it is — the first attempt has the band as
//! built, so every part that cuts cleanly keeps its bytes. Otherwise the Booleans are run
//! again on the band moved (`shifted`): every vertex by a small fixed vector (`offset`, no
//! zero and no two equal components) plus a jitter of half its length that is a function of
//! the vertex's position bits (so vertices that lined up along a coordinate line — a
//! strut's generators in a grid plane — no longer do), and then every vertex within the
//! clearance `h` of a surface (`clearance`: some tens of the Booleans' tolerance, doubling
//! with the attempt, at most a tenth of the chord tolerance) pushed away from its nearest
//! surface point to distance `h`, on the side it was on. The surfaces then cross the band's
//! edges only at points at least `h` from its vertices (measured along the edge), so the
//! Booleans make no new edge shorter than about `h` there. Nothing crosses a surface (a
//! vertex stays on its side), the lattice moves by far less than the chord tolerance, and
//! the surfaces themselves never move: the part stays exact. Vertices that must keep their
//! bits are not moved (`frozen`: the rings where the band is welded back to kept cells, and
//! the temporary caps' centres); they lie on cells clear of every surface by the margin.
//!
//! Attempts are tried in a fixed order and the first clean one wins (failing all, the one
//! with the fewest flaws, the earliest on ties, which the verifier then reports): the
//! result depends on the inputs alone.

use super::cut::round_f32;
use super::surface::Surface;
use crate::mesh::{dot, sub, Mesh};
use crate::verify::distance::closest_on_triangle;
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::HashSet;

/// Attempts after the first (the band as built).
pub const RETRIES: usize = 3;

/// The shift of attempt `k` (≥ 1) is `k · NUDGE_EPS` tolerances long (bounded by half the
/// margin): long enough that no new edge it makes is collapsed, short enough to be
/// invisible at the chord tolerance.
pub const NUDGE_EPS: f64 = 4.0;

/// The clearance of the first retry, in tolerances: new edges the surfaces make on the
/// band are then some tens of tolerances long, not one or two.
pub const PUSH_EPS: f64 = 32.0;

/// The direction of every shift: components in the ratios 1 : ρ⁻¹ : ρ⁻² of the plastic
/// number ρ (no two equal, none zero, no small rational relation between them), signs
/// alternating with the attempt.
const DIRECTION: [f64; 3] = [1.0, 0.754_877_666_246_692_7, 0.569_840_290_998_053_3];

/// The translation of attempt `k` (0: none), `eps` the Booleans' tolerance, `margin` the
/// classification margin (mm).
pub fn offset(k: usize, eps: f64, margin: f64) -> [f64; 3] {
    if k == 0 {
        return [0.0; 3];
    }
    let len = (k as f64 * NUDGE_EPS * eps).min(0.5 * margin);
    let n = DIRECTION.iter().map(|x| x * x).sum::<f64>().sqrt();
    let sign = [
        1.0,
        if k.is_multiple_of(2) { -1.0 } else { 1.0 },
        if k.is_multiple_of(3) { -1.0 } else { 1.0 },
    ];
    std::array::from_fn(|i| sign[i] * DIRECTION[i] * len / n)
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// How far attempt `k` (≥ 1) keeps the band's vertices from the surfaces: `PUSH_EPS · 2^(k−1)`
/// tolerances.
pub fn clearance(k: usize, eps: f64) -> f64 {
    PUSH_EPS * eps * (1u64 << (k.max(1) - 1)) as f64
}

/// Self-intersecting pairs and degenerate triangles of `m` rounded to f32.
pub fn flaws(m: &Mesh) -> usize {
    let r = round_f32(m);
    let w = crate::mesh::weld::weld_cow(&r);
    let degenerate = crate::verify::checks::degenerate::Degenerate::check(&w).count();
    degenerate + crate::verify::self_intersections_tiled(&w, 1 << 20).0
}

/// `flaws` of the triangles of `m` the Booleans made from `input`: `m`'s triangles that are
/// not `input`'s (by their corners' position bits, in cyclic order) together with every
/// triangle of `m` whose f32 box meets one of theirs (all of `m` when the new triangles are
/// too unequal in size for `Buckets`). A pair of `input`'s own triangles is
/// left out of the count (it is a pair of the lattice's cells, as the box route has them,
/// and the build's verifier checks it); any other intersecting pair, and any degenerate new
/// triangle, is in it: two triangles that meet have boxes that meet.
pub fn made_flaws(m: &Mesh, input: &Mesh) -> usize {
    type Key = [[u64; 3]; 3];
    let key = |mesh: &Mesh, t: [u32; 3]| -> Key {
        let p = t.map(|i| mesh.positions[i as usize].map(f64::to_bits));
        let k = (0..3).min_by_key(|&k| p[k]).unwrap_or(0);
        std::array::from_fn(|i| p[(k + i) % 3])
    };
    let old: HashSet<Key> = input.triangles.iter().map(|&t| key(input, t)).collect();
    let made: Vec<bool> = m
        .triangles
        .par_iter()
        .map(|&t| !old.contains(&key(m, t)))
        .collect();
    drop(old);
    if !made.contains(&true) {
        return 0;
    }
    let r = round_f32(m);
    let boxes: Vec<[[f64; 3]; 2]> = (0..r.triangles.len())
        .map(|t| {
            let p = r.triangle_points(t);
            [
                std::array::from_fn(|k| p[0][k].min(p[1][k]).min(p[2][k])),
                std::array::from_fn(|k| p[0][k].max(p[1][k]).max(p[2][k])),
            ]
        })
        .collect();
    let made_boxes = made.iter().zip(&boxes).filter(|(&n, _)| n).map(|(_, b)| *b);
    let Some(index) = Buckets::new(made_boxes.collect()) else {
        return flaws(m);
    };
    let sub = Mesh {
        positions: r.positions.clone(),
        triangles: (0..r.triangles.len())
            .filter(|&t| made[t] || index.meets(boxes[t]))
            .map(|t| r.triangles[t])
            .collect(),
    };
    flaws(&sub)
}

/// Boxes in a uniform grid of buckets (about as many as boxes, each box in every bucket it
/// overlaps), for the question whether a box meets any of them.
struct Buckets {
    boxes: Vec<[[f64; 3]; 2]>,
    lo: [f64; 3],
    size: f64,
    n: [usize; 3],
    cells: std::collections::HashMap<[usize; 3], Vec<u32>>,
}

impl Buckets {
    /// `None` when the boxes would fill more than 8 buckets each on average (a few boxes
    /// far larger than the rest).
    fn new(boxes: Vec<[[f64; 3]; 2]>) -> Option<Buckets> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for b in &boxes {
            for k in 0..3 {
                lo[k] = lo[k].min(b[0][k]);
                hi[k] = hi[k].max(b[1][k]);
            }
        }
        let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f64, f64::max);
        let size = (span / (boxes.len() as f64).cbrt().max(1.0)).max(f64::MIN_POSITIVE);
        let n = std::array::from_fn(|k| ((hi[k] - lo[k]) / size) as usize + 1);
        let mut b = Buckets {
            boxes: Vec::new(),
            lo,
            size,
            n,
            cells: Default::default(),
        };
        let fills: usize = boxes
            .iter()
            .map(|bx| {
                let (a, z) = b.range(*bx);
                (0..3).map(|k| z[k] - a[k] + 1).product::<usize>()
            })
            .sum();
        if fills > 8 * boxes.len() + 4096 {
            return None;
        }
        for (i, bx) in boxes.iter().enumerate() {
            let (a, z) = b.range(*bx);
            for x in a[0]..=z[0] {
                for y in a[1]..=z[1] {
                    for w in a[2]..=z[2] {
                        b.cells.entry([x, y, w]).or_default().push(i as u32);
                    }
                }
            }
        }
        b.boxes = boxes;
        Some(b)
    }
    /// The buckets `[a, z]` (inclusive) the box overlaps, clamped to the grid.
    fn range(&self, b: [[f64; 3]; 2]) -> ([usize; 3], [usize; 3]) {
        let at = |x: f64, k: usize| {
            (((x - self.lo[k]) / self.size).max(0.0) as usize).min(self.n[k] - 1)
        };
        (
            std::array::from_fn(|k| at(b[0][k], k)),
            std::array::from_fn(|k| at(b[1][k], k)),
        )
    }
    fn meets(&self, b: [[f64; 3]; 2]) -> bool {
        if (0..3)
            .any(|k| b[1][k] < self.lo[k] || b[0][k] > self.lo[k] + self.n[k] as f64 * self.size)
        {
            return false;
        }
        let (a, z) = self.range(b);
        for x in a[0]..=z[0] {
            for y in a[1]..=z[1] {
                for w in a[2]..=z[2] {
                    let Some(list) = self.cells.get(&[x, y, w]) else {
                        continue;
                    };
                    if list.iter().any(|&i| {
                        let c = self.boxes[i as usize];
                        (0..3).all(|k| c[0][k] <= b[1][k] && c[1][k] >= b[0][k])
                    }) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// A number in [-1, 1) from the bits of `p` and `salt` (splitmix64 of their mix): the same
/// position gives the same number in every run.
fn jitter(p: &[f64; 3], salt: u64) -> [f64; 3] {
    let mut h = salt.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    for x in p {
        h ^= x.to_bits();
        h = h.wrapping_add(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 31;
    }
    std::array::from_fn(|i| {
        let b = (h >> (21 * i)) & ((1 << 21) - 1);
        b as f64 / (1u64 << 20) as f64 - 1.0
    })
}

/// `band` with every vertex whose position bits are not in `frozen` moved by `d` and by a
/// jitter of up to `|d|/2` per component (a function of its position), and then, if it is
/// within `h` of a triangle of `surfaces`, pushed away from the nearest one to distance `h`
/// on the side it is on (along that triangle's normal when it lies on it).
fn shifted(
    band: &Mesh,
    frozen: &HashSet<[u64; 3]>,
    surfaces: &[&Surface],
    (d, h): ([f64; 3], f64),
    salt: u64,
) -> Mesh {
    let len = norm(d);
    let positions = band
        .positions
        .par_iter()
        .map(|p| {
            if frozen.contains(&p.map(f64::to_bits)) {
                return *p;
            }
            let j = jitter(p, salt);
            let mut q: [f64; 3] = std::array::from_fn(|i| p[i] + d[i] + 0.5 * len * j[i]);
            for s in surfaces {
                q = pushed_off(s, q, h);
            }
            q
        })
        .collect();
    Mesh {
        positions,
        triangles: band.triangles.clone(),
    }
}

/// `p`, or if it is within `h` of `s`, the point at distance `h` from the nearest point of
/// `s`, away from it.
fn pushed_off(s: &Surface, p: [f64; 3], h: f64) -> [f64; 3] {
    let m = s.mesh();
    let (mut best, mut at) = (f64::INFINITY, None);
    for t in s.near(p, p, h) {
        let c = closest_on_triangle(p, m.triangle_points(t as usize));
        let dist = norm(sub(p, c));
        if dist < best {
            (best, at) = (dist, Some((t, c)));
        }
    }
    let Some((t, c)) = at.filter(|_| best < h) else {
        return p;
    };
    let away = if best > 1e-6 * h {
        sub(p, c).map(|x| x / best)
    } else {
        m.unit_normal(t as usize)
    };
    std::array::from_fn(|i| c[i] + h * away[i])
}

/// What `robust` returns: the band's result (`finish` applied), its flaws, and the
/// attempt it came from (0: the band as built).
pub struct Outcome {
    pub mesh: Mesh,
    pub flaws: usize,
    pub attempt: usize,
}

/// Run `cut` (the band's Booleans) and then `finish` (what follows them on the result:
/// needle flips, removing the temporary caps) on `band`, and on `band` shifted as the
/// module doc says while the result has flaws. `eps`: the Booleans' tolerance; `margin`:
/// the classification margin (bounds the shift); `most`: the largest clearance (a tenth of
/// the chord tolerance, so that a large part's tolerance cannot push the lattice visibly).
pub fn robust<E>(
    band: &Mesh,
    frozen: &HashSet<[u64; 3]>,
    surfaces: &[&Surface],
    (eps, margin, most): (f64, f64, f64),
    cut: &dyn Fn(&Mesh) -> Result<Mesh, E>,
    finish: &dyn Fn(Mesh) -> Mesh,
) -> Result<Outcome, E> {
    let run = |k: usize| -> Result<Outcome, E> {
        let input = if k == 0 {
            Cow::Borrowed(band)
        } else {
            Cow::Owned(shifted(
                band,
                frozen,
                surfaces,
                (offset(k, eps, margin), clearance(k, eps).min(most)),
                k as u64,
            ))
        };
        let mesh = finish(cut(&input)?);
        // The band as built holds the cells' own triangles, clean among themselves: only
        // what the Booleans made is checked. A shifted band is checked whole.
        Ok(Outcome {
            flaws: if k == 0 {
                made_flaws(&mesh, band)
            } else {
                flaws(&mesh)
            },
            mesh,
            attempt: k,
        })
    };
    let mut best = run(0)?;
    for k in 1..=RETRIES {
        if best.flaws == 0 || band.triangles.is_empty() {
            break;
        }
        let next = run(k)?;
        if next.flaws < best.flaws {
            best = next;
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::boolean;

    /// The shifts: none first, then growing, each off every axis and diagonal plane,
    /// within half the margin.
    #[test]
    fn shifts_are_small_generic_and_fixed() {
        assert_eq!(offset(0, 1e-5, 1e-4), [0.0; 3]);
        for k in 1..=RETRIES {
            let d = offset(k, 1e-5, 1e-4);
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(len > 1e-5 && len <= 0.5e-4 + 1e-18, "{k}: {len}");
            for i in 0..3 {
                assert!(d[i] != 0.0);
                for j in 0..i {
                    assert!(d[i].abs() != d[j].abs());
                }
            }
            assert_eq!(d, offset(k, 1e-5, 1e-4));
        }
        assert_ne!(offset(1, 1e-5, 1e-4), offset(2, 1e-5, 1e-4));
    }

    /// A frozen vertex keeps its bits; the others move by the shift and their jitter (the
    /// same for the same salt); a vertex on a surface is pushed off it to the clearance.
    #[test]
    fn frozen_vertices_keep_their_bits_and_the_others_clear_the_surfaces() {
        let m = Mesh::cuboid([0.0; 3], [1.0; 3]);
        let frozen: HashSet<[u64; 3]> = [m.positions[0].map(f64::to_bits)].into();
        let d = offset(1, 1e-5, 1e-4);
        let s = shifted(&m, &frozen, &[], (d, 0.0), 1);
        assert_eq!(s.positions[0], m.positions[0]);
        for (p, q) in m.positions.iter().zip(&s.positions).skip(1) {
            let moved = norm(sub(*q, *p));
            assert!(moved > 0.0 && moved <= 2.0 * norm(d), "{moved}");
        }
        assert_eq!(s.triangles, m.triangles);
        assert_eq!(
            s.positions,
            shifted(&m, &frozen, &[], (d, 0.0), 1).positions
        );
        assert_ne!(
            s.positions,
            shifted(&m, &frozen, &[], (d, 0.0), 2).positions
        );
        // The band's corner (1, 1, 1) lies on the cutter's corner; pushed off it.
        let cutter = Surface::new(&Mesh::cuboid([1.0; 3], [2.0; 3]));
        let h = 1e-3;
        let p = shifted(&m, &HashSet::new(), &[&cutter], ([0.0; 3], h), 1);
        for q in &p.positions {
            let c = (0..cutter.mesh().triangles.len())
                .map(|t| {
                    norm(sub(
                        *q,
                        closest_on_triangle(*q, cutter.mesh().triangle_points(t)),
                    ))
                })
                .fold(f64::INFINITY, f64::min);
            assert!(c >= h * (1.0 - 1e-9), "{q:?} is {c} from the cutter");
        }
    }

    /// `made_flaws` counts what the new triangles bring, not the input's own: the input
    /// alone has none made; a new box through it has the crossings the full check counts;
    /// two old boxes overlapping each other, unchanged, are left to the build's verifier.
    #[test]
    fn made_flaws_counts_the_pairs_with_a_new_triangle() {
        let mut input = Mesh::cuboid([0.0; 3], [1.0; 3]);
        assert_eq!(made_flaws(&input, &input), 0);
        let mut out = input.clone();
        out.append(&Mesh::cuboid([0.5, 0.2, 0.2], [1.5, 0.8, 0.8]));
        let all = flaws(&out);
        assert!(all > 0);
        assert_eq!(made_flaws(&out, &input), all);
        input.append(&Mesh::cuboid([0.5, 0.2, 0.2], [1.5, 0.8, 0.8]));
        assert_eq!(made_flaws(&input, &input), 0);
    }

    /// A clean cut is taken at the first attempt; a flawed one is retried on the shifted
    /// band, and the first clean attempt wins.
    #[test]
    fn a_flawed_result_is_redone_on_the_shifted_band() {
        let band = Mesh::cuboid([0.0; 3], [1.0; 3]);
        let cutter = Mesh::cuboid([0.5, -1.0, -1.0], [2.0, 2.0, 2.0]);
        let frozen = HashSet::new();
        let cut = |m: &Mesh| boolean::boolean(m, &cutter, boolean::Op::Intersection);
        let clean = robust(&band, &frozen, &[], (1e-6, 1e-4, 1e-3), &cut, &|m| m).expect("cuts");
        assert_eq!((clean.attempt, clean.flaws), (0, 0));
        // A result that overlaps itself while the band is where it was built.
        let fold = |m: Mesh| {
            if m.positions.iter().any(|p| p[1] == 0.0) {
                let mut twice = m.clone();
                twice.append(&Mesh::cuboid([0.6, 0.2, 0.2], [0.9, 0.8, 1.5]));
                twice
            } else {
                m
            }
        };
        let redone = robust(&band, &frozen, &[], (1e-6, 1e-4, 1e-3), &cut, &fold).expect("cuts");
        assert_eq!(redone.flaws, 0);
        assert_eq!(redone.attempt, 1);
        assert!(redone.mesh.positions.iter().all(|p| p[1] != 0.0));
    }
}
