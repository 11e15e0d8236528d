//! The mesh's surface split by strut, and the gap between two struts' surfaces measured on
//! the mesh.
//!
//! **Invariants:**
//! - Each vertex belongs to the strut whose beam surface is nearest, if it lies within that
//!   beam's radius of the surface; each triangle to its first labelled vertex's strut.
//! - Each strut's triangles sit under a tree of boxes (`Node`, f32 rounded outward, so a
//!   box always holds its f64 triangles): a median split of the centroids along the box's
//!   longest axis, leaves of at most [`LEAF`] triangles, so its depth is at most
//!   log2(triangles) — no input makes it deep.
//! - [`Surfaces::measure`] returns exactly the pair that testing every triangle of one
//!   strut against every triangle of the other would: the least distance over pairs with
//!   no shared vertex whose closest points face each other (or that meet: distance 0),
//!   ties broken by each triangle's rank (its lower bound from the other strut's
//!   skeleton, then its number). The trees only prune: a pair of boxes farther apart than
//!   the best distance so far holds no better pair.

use super::{ball, Gap};
use crate::mesh::{dot, norm, sub, Mesh};
use crate::verify::bvh::{f32_down, f32_up};
use crate::verify::distance::closest_between_triangles;
use crate::verify::exact::{shared, triangles_meet, Shared};
use crate::verify::struts::{Struts, NONE};
use rayon::prelude::*;

/// Vertices labelled per parallel work item (consecutive vertices are near each other in
/// a lattice's mesh, so one BVH query serves a block).
const VERTEX_BLOCK: usize = 256;

/// Triangles in a leaf of a strut's tree.
const LEAF: usize = 8;

/// Which strut each vertex belongs to (`NONE`: none within a radius of its surface).
fn label_vertices(mesh: &Mesh, st: &Struts) -> Vec<u32> {
    let reach = st.radius_max;
    let blocks: Vec<Vec<u32>> = mesh
        .positions
        .par_chunks(VERTEX_BLOCK)
        .map(|block| {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in block {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let mut near = Vec::new();
            st.beams_near([lo.map(|x| x - reach), hi.map(|x| x + reach)], |b| {
                near.push(b);
                true
            });
            near.sort_unstable();
            block
                .iter()
                .map(|&p| {
                    let mut best: Option<(f64, u32)> = None;
                    for &b in &near {
                        let (d, _) = st.beam_distance(b, p);
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, b));
                        }
                    }
                    match best {
                        Some((d, b)) => {
                            let beam = st.skeleton.beams[b as usize];
                            if d <= beam.r1.max(beam.r2) {
                                st.strut_of[b as usize]
                            } else {
                                NONE
                            }
                        }
                        None => NONE,
                    }
                })
                .collect()
        })
        .collect();
    blocks.concat()
}

/// A box of a strut's tree over `order[start..end]`; `right` is the second child's index
/// (the first follows the node), `NONE` for a leaf.
#[derive(Clone, Copy)]
struct Node {
    lo: [f32; 3],
    hi: [f32; 3],
    start: u32,
    end: u32,
    right: u32,
}

fn leaf(n: &Node) -> bool {
    n.right == NONE
}

/// The distance between two boxes (0 when they meet): never more than the distance between
/// anything inside them.
fn box_distance(a: &Node, b: &Node) -> f64 {
    let mut s = 0.0f64;
    for k in 0..3 {
        let g = (a.lo[k] as f64 - b.hi[k] as f64).max(b.lo[k] as f64 - a.hi[k] as f64);
        if g > 0.0 {
            s += g * g;
        }
    }
    s.sqrt()
}

/// A triangle's f64 box: (minimum, maximum).
type Aabb = ([f64; 3], [f64; 3]);

fn triangle_box(p: &[[f64; 3]; 3]) -> Aabb {
    let lo = [0, 1, 2].map(|k| p[0][k].min(p[1][k]).min(p[2][k]));
    let hi = [0, 1, 2].map(|k| p[0][k].max(p[1][k]).max(p[2][k]));
    (lo, hi)
}

fn f64_box_distance(a: &Aabb, b: &Aabb) -> f64 {
    let mut s = 0.0f64;
    for k in 0..3 {
        let g = (a.0[k] - b.1[k]).max(b.0[k] - a.1[k]);
        if g > 0.0 {
            s += g * g;
        }
    }
    s.sqrt()
}

/// A lower bound more than `cut` (with a margin for rounding): nothing inside is as near.
fn beyond(lb: f64, cut: f64) -> bool {
    lb * (1.0 - 1e-12) > cut
}

/// The tree over `tris` (reordered in place; node ranges are `base +` positions in
/// `tris`), appended to `nodes` in preorder: a node's first child follows it.
fn build_tree(mesh: &Mesh, tris: &mut [u32], base: u32, nodes: &mut Vec<Node>) {
    let mut items: Vec<(u32, [f64; 3], Aabb)> = tris
        .iter()
        .map(|&t| {
            let p = mesh.triangle_points(t as usize);
            let c = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
            (t, c, triangle_box(&p))
        })
        .collect();
    // (node whose `right` this one is, or NONE; start; end). Explicit stack; the depth of
    // the tree is at most log2 of the count (median splits).
    let mut todo = vec![(NONE, 0usize, items.len())];
    while let Some((parent, s, e)) = todo.pop() {
        let at = nodes.len() as u32;
        if parent != NONE {
            nodes[parent as usize].right = at;
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for it in &items[s..e] {
            for k in 0..3 {
                lo[k] = lo[k].min(it.2 .0[k]);
                hi[k] = hi[k].max(it.2 .1[k]);
            }
        }
        nodes.push(Node {
            lo: lo.map(f32_down),
            hi: hi.map(f32_up),
            start: base + s as u32,
            end: base + e as u32,
            right: NONE,
        });
        if e - s <= LEAF {
            continue;
        }
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
            .unwrap_or(0);
        let mid = s + (e - s) / 2;
        items[s..e].select_nth_unstable_by(mid - s, |a, b| {
            a.1[axis].total_cmp(&b.1[axis]).then(a.0.cmp(&b.0))
        });
        todo.push((at, mid, e));
        todo.push((NONE, s, mid));
    }
    for (k, it) in items.iter().enumerate() {
        tris[k] = it.0;
    }
}

/// What the measurements cost: a count of work that depends on the mesh and the skeleton,
/// not on the limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// Strut pairs measured on the mesh.
    pub strut_pairs: u64,
    /// Pairs of boxes (one of each strut's tree) opened.
    pub box_pairs: u64,
    /// Triangle pairs whose distance was computed.
    pub triangle_pairs: u64,
}

impl Work {
    pub fn add(self, o: Work) -> Work {
        Work {
            strut_pairs: self.strut_pairs + o.strut_pairs,
            box_pairs: self.box_pairs + o.box_pairs,
            triangle_pairs: self.triangle_pairs + o.triangle_pairs,
        }
    }
}

/// The mesh's triangles grouped by strut, each strut's under its tree, and how far each
/// strut's triangles stand out of its beams' surfaces.
pub struct Surfaces<'a> {
    mesh: &'a Mesh,
    st: &'a Struts<'a>,
    /// Per strut, its triangles in its tree's order.
    order: Vec<u32>,
    /// Per strut, its tree's root in `nodes` (`NONE`: no triangle).
    root: Vec<u32>,
    nodes: Vec<Node>,
    /// Per strut: the largest distance of a vertex of its triangles outside its surface
    /// (0 when none is outside), mm.
    pub stand_out: Vec<f64>,
    pub stand_out_max: f64,
    /// What rounding may take from a distance or a plane offset computed here, mm.
    slack: f64,
    /// Vertices that belong to no strut.
    pub unlabelled_vertices: usize,
}

impl<'a> Surfaces<'a> {
    /// `skip[t]` marks triangles to leave out (degenerate ones).
    pub fn new(mesh: &'a Mesh, skip: &[bool], st: &'a Struts<'a>) -> Self {
        let labels = label_vertices(mesh, st);
        let unlabelled_vertices = labels.iter().filter(|&&l| l == NONE).count();
        let ns = st.strut_count();
        let label_of = |t: usize| {
            mesh.triangles[t]
                .iter()
                .map(|&v| labels[v as usize])
                .find(|&l| l != NONE)
                .unwrap_or(NONE)
        };
        let mut start = vec![0u32; ns + 1];
        for t in 0..mesh.triangles.len() {
            let l = label_of(t);
            if !skip[t] && l != NONE {
                start[l as usize + 1] += 1;
            }
        }
        for s in 0..ns {
            start[s + 1] += start[s];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; start[ns] as usize];
        for t in 0..mesh.triangles.len() {
            let l = label_of(t);
            if !skip[t] && l != NONE {
                order[fill[l as usize] as usize] = t as u32;
                fill[l as usize] += 1;
            }
        }
        drop(fill);
        drop(labels);
        // One tree per strut, built in parallel on disjoint parts of `order`.
        let mut parts: Vec<(u32, &mut [u32])> = Vec::with_capacity(ns);
        let mut rest: &mut [u32] = &mut order;
        for s in 0..ns {
            let (head, tail) = rest.split_at_mut((start[s + 1] - start[s]) as usize);
            parts.push((start[s], head));
            rest = tail;
        }
        let trees: Vec<Vec<Node>> = parts
            .into_par_iter()
            .map(|(base, tris)| {
                let mut nodes = Vec::new();
                if !tris.is_empty() {
                    build_tree(mesh, tris, base, &mut nodes);
                }
                nodes
            })
            .collect();
        let mut nodes = Vec::with_capacity(trees.iter().map(Vec::len).sum());
        let mut root = vec![NONE; ns];
        for (s, tree) in trees.into_iter().enumerate() {
            if tree.is_empty() {
                continue;
            }
            let offset = nodes.len() as u32;
            root[s] = offset;
            nodes.extend(tree.into_iter().map(|n| Node {
                right: if leaf(&n) { NONE } else { n.right + offset },
                ..n
            }));
        }
        let stand_out: Vec<f64> = (0..ns as u32)
            .into_par_iter()
            .map(|s| {
                let mut m = 0.0f64;
                let (a, b) = (start[s as usize] as usize, start[s as usize + 1] as usize);
                for &t in &order[a..b] {
                    for &v in &mesh.triangles[t as usize] {
                        m = m.max(st.strut_distance(s, mesh.positions[v as usize]));
                    }
                }
                m
            })
            .collect();
        let stand_out_max = stand_out.iter().copied().fold(0.0, f64::max);
        let scale = order
            .iter()
            .flat_map(|&t| mesh.triangles[t as usize])
            .map(|v| {
                mesh.positions[v as usize]
                    .iter()
                    .fold(0.0f64, |m, x| m.max(x.abs()))
            })
            .fold(0.0f64, f64::max);
        Surfaces {
            slack: 64.0 * f64::EPSILON * scale,
            mesh,
            st,
            order,
            root,
            nodes,
            stand_out,
            stand_out_max,
            unlabelled_vertices,
        }
    }

    /// Strut `s` has triangles.
    pub fn has_surface(&self, s: u32) -> bool {
        self.root[s as usize] != NONE
    }

    /// Triangle `t`'s rank among strut `s`'s triangles as seen from strut `other`: its
    /// lower bound from `other`'s skeleton surface, then its number.
    fn rank(&self, t: u32, other: u32) -> (f64, u32) {
        let (c, r) = ball(self.mesh, t);
        (
            self.st.strut_distance(other, c) - r - self.stand_out[other as usize],
            t,
        )
    }

    /// The gap between struts `i` and `j` on the mesh (points and triangles in that order),
    /// if one is at most `bound` wide; `work` counts what it cost.
    pub fn measure(&self, i: u32, j: u32, bound: f64, work: &mut Work) -> Option<Gap> {
        let (ra, rb) = (self.root[i as usize], self.root[j as usize]);
        if ra == NONE || rb == NONE {
            return None;
        }
        work.strut_pairs += 1;
        let nodes = &self.nodes;
        let mut stack = vec![(
            box_distance(&nodes[ra as usize], &nodes[rb as usize]),
            ra,
            rb,
        )];
        let mut search = Search {
            i,
            j,
            cut: bound,
            best: None,
            best_rank: None,
        };
        let (mut pa, mut pb) = (Vec::with_capacity(LEAF), Vec::with_capacity(LEAF));
        while let Some((lb, na, nb)) = stack.pop() {
            if beyond(lb, search.cut) {
                continue;
            }
            work.box_pairs += 1;
            let (a, b) = (&nodes[na as usize], &nodes[nb as usize]);
            if leaf(a) && leaf(b) {
                self.load(a, &mut pa);
                self.load(b, &mut pb);
                for ta in &pa {
                    for tb in &pb {
                        self.try_pair(&mut search, ta, tb, work);
                    }
                }
                continue;
            }
            // Open the larger box (a leaf is never opened); the nearer pair goes on top.
            let open_a = !leaf(a) && (leaf(b) || a.end - a.start >= b.end - b.start);
            let kids = |n: u32| [n + 1, nodes[n as usize].right];
            let pairs = if open_a {
                kids(na).map(|c| (c, nb))
            } else {
                kids(nb).map(|c| (na, c))
            };
            let d = pairs.map(|(x, y)| box_distance(&nodes[x as usize], &nodes[y as usize]));
            let (first, second) = if d[0] <= d[1] { (0, 1) } else { (1, 0) };
            for k in [second, first] {
                if !beyond(d[k], search.cut) {
                    stack.push((d[k], pairs[k].0, pairs[k].1));
                }
            }
        }
        search.best
    }

    /// A leaf's triangles with what the pair test reads.
    fn load(&self, n: &Node, out: &mut Vec<Probe>) {
        out.clear();
        out.extend(
            self.order[n.start as usize..n.end as usize]
                .iter()
                .map(|&t| {
                    let p = self.mesh.triangle_points(t as usize);
                    Probe {
                        t,
                        p,
                        bx: triangle_box(&p),
                        plane: std::cell::Cell::new(None),
                    }
                }),
        );
    }

    /// Measures triangles `a` (strut i's) and `b` (strut j's) unless bounds show they
    /// cannot beat the best pair so far.
    fn try_pair(&self, s: &mut Search, a: &Probe, b: &Probe, work: &mut Work) {
        let bd = f64_box_distance(&a.bx, &b.bx);
        if beyond(bd, s.cut) {
            return;
        }
        let tt = self.mesh.triangles[a.t as usize];
        let tu = self.mesh.triangles[b.t as usize];
        if shared(tt, tu) != Shared::Nothing {
            return;
        }
        let slack = self.slack;
        let (na, ha) = a.plane(self.mesh);
        let (nb, hb) = b.plane(self.mesh);
        // How far each corner of one lies in front of the other's plane.
        let ahead_b = b.p.map(|v| dot(na, v) - ha);
        let ahead_a = a.p.map(|v| dot(nb, v) - hb);
        let max = |x: [f64; 3]| x[0].max(x[1]).max(x[2]);
        let min = |x: [f64; 3]| x[0].min(x[1]).min(x[2]);
        // Apart when their boxes are, or one lies wholly on one side of the other's plane.
        let apart = bd > 0.0
            || min(ahead_b) > slack
            || max(ahead_b) < -slack
            || min(ahead_a) > slack
            || max(ahead_a) < -slack;
        let mut lb = bd;
        if apart {
            // The closest points face each other only if some of `b` lies in front of
            // `a`'s plane and some of `a` in front of `b`'s; and the gap is at least how
            // far all of one lies in front of the other's plane.
            if max(ahead_b) < -slack || max(ahead_a) < -slack {
                return;
            }
            lb = lb.max(min(ahead_b) - slack).max(min(ahead_a) - slack);
            if beyond(lb, s.cut) {
                return;
            }
        }
        // Within rounding of the best: only a tie can win, and only an earlier one.
        if s.best.is_some() && lb >= s.cut - slack && !self.ranks_earlier(s, a.t, b.t) {
            return;
        }
        work.triangle_pairs += 1;
        let Some((p, q, d)) = self.gap_of(a, b, apart) else {
            return;
        };
        let better = match s.best {
            None => d <= s.cut,
            Some(_) => d < s.cut || (d == s.cut && self.ranks_earlier(s, a.t, b.t)),
        };
        if better {
            s.cut = d;
            s.best_rank = None;
            s.best = Some(Gap {
                width: d,
                points: [p, q],
                struts: [s.i, s.j],
                triangles: Some([a.t, b.t]),
            });
        }
    }

    /// The pair `(t, u)` comes before the best pair among pairs of one distance.
    fn ranks_earlier(&self, s: &mut Search, t: u32, u: u32) -> bool {
        let Some([bt, bu]) = s.best.and_then(|g| g.triangles) else {
            return false;
        };
        let best = *s
            .best_rank
            .get_or_insert_with(|| (self.rank(bt, s.j), self.rank(bu, s.i)));
        let ra = self.rank(t, s.j);
        let cmp = |a: (f64, u32), b: (f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        match cmp(ra, best.0) {
            std::cmp::Ordering::Equal => cmp(self.rank(u, s.i), best.1).is_lt(),
            o => o.is_lt(),
        }
    }

    /// The closest points of triangles `a` (strut i's) and `b` and their distance, when
    /// they meet (0; never when `apart`) or their closest points face each other (each
    /// surface's outward normal towards the other).
    fn gap_of(&self, a: &Probe, b: &Probe, apart: bool) -> Option<([f64; 3], [f64; 3], f64)> {
        if !apart && triangles_meet(a.p, b.p) {
            let (c, _) = ball(self.mesh, a.t);
            return Some((c, c, 0.0));
        }
        let (p, q) = closest_between_triangles(a.p, b.p);
        let w = sub(q, p);
        if dot(a.plane(self.mesh).0, w) <= 0.0 || dot(b.plane(self.mesh).0, w) >= 0.0 {
            return None;
        }
        Some((p, q, norm(w)))
    }
}

/// One triangle of a leaf: number, corners, box, and its unit normal and plane offset
/// once asked for.
struct Probe {
    t: u32,
    p: [[f64; 3]; 3],
    bx: Aabb,
    plane: std::cell::Cell<Option<([f64; 3], f64)>>,
}

impl Probe {
    fn plane(&self, mesh: &Mesh) -> ([f64; 3], f64) {
        if let Some(p) = self.plane.get() {
            return p;
        }
        let n = mesh.unit_normal(self.t as usize);
        let p = (n, dot(n, self.p[0]));
        self.plane.set(Some(p));
        p
    }
}

/// A measurement between struts `i` and `j` under way.
struct Search {
    i: u32,
    j: u32,
    /// The best distance so far (or the bound asked for).
    cut: f64,
    best: Option<Gap>,
    /// The best pair's triangles' ranks, once computed.
    best_rank: Option<((f64, u32), (f64, u32))>,
}
