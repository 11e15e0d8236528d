//! Exact-position vertex merging. Two vertices are the same vertex when their coordinates
//! are equal as numbers (bit-identical, except that −0.0 and +0.0 — the same point — are
//! merged too). No tolerance: a checker that snaps near points together would hide the
//! very cracks it is meant to find.

use super::Mesh;
use rayon::prelude::*;
use std::borrow::Cow;
use std::collections::TryReserveError;

/// The key of a position: its coordinates' bits, with −0.0 mapped to +0.0.
fn key(p: &[f64; 3]) -> [u64; 3] {
    p.map(|x| if x == 0.0 { 0 } else { x.to_bits() })
}

/// Merge vertices with equal positions and drop vertices no triangle uses. New vertex
/// numbers follow the order of each position's first use in the input's vertex list, so
/// the result does not depend on the thread count and an already-welded mesh comes back
/// unchanged (apart from unused vertices). Triangles keep their order and winding; a
/// triangle whose corners merge keeps its repeated index (the verifier reports it as
/// degenerate).
pub fn weld(mesh: &Mesh) -> Mesh {
    weld_cow(mesh).into_owned()
}

/// As `weld`, but an input that welding would not change (every vertex used, no two equal
/// positions, no −0.0) comes back borrowed: the verifier of a 200 M-triangle lattice,
/// which is welded by construction, then holds one copy of it instead of two.
pub fn weld_cow(mesh: &Mesh) -> Cow<'_, Mesh> {
    weld_cow_counted(mesh, &|_| {})
}

/// As `weld_cow`, calling `sorted(n)` as each block of `n` vertices is sorted (from worker
/// threads, in any order; the blocks add up to the used vertices) — for a progress
/// display. The result is `weld_cow`'s.
pub fn weld_cow_counted<'m>(mesh: &'m Mesh, sorted: &(dyn Fn(u64) + Sync)) -> Cow<'m, Mesh> {
    let n = mesh.positions.len();
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let order: Vec<u32> = (0..n as u32).filter(|&i| used[i as usize]).collect();
    // Ties broken by index: the first of each run is the smallest original index.
    let order = sample_sort(
        order,
        &|a, b| {
            key(&mesh.positions[a as usize])
                .cmp(&key(&mesh.positions[b as usize]))
                .then(a.cmp(&b))
        },
        sorted,
    );
    let all_used = order.len() == n;
    let distinct = order
        .windows(2)
        .all(|w| key(&mesh.positions[w[0] as usize]) != key(&mesh.positions[w[1] as usize]));
    let no_negative_zero = mesh
        .positions
        .iter()
        .all(|p| p.iter().all(|x| *x != 0.0 || x.is_sign_positive()));
    if all_used && distinct && no_negative_zero {
        return Cow::Borrowed(mesh);
    }
    // `rep[i]` = the smallest original index with i's position.
    let mut rep = vec![u32::MAX; n];
    let mut run = 0;
    while run < order.len() {
        let first = order[run];
        let k = key(&mesh.positions[first as usize]);
        let mut end = run;
        while end < order.len() && key(&mesh.positions[order[end] as usize]) == k {
            rep[order[end] as usize] = first;
            end += 1;
        }
        run = end;
    }
    drop(order);
    // Number the representatives in input order.
    let mut new_id = vec![u32::MAX; n];
    let mut positions = Vec::new();
    for i in 0..n {
        if used[i] && rep[i] == i as u32 {
            new_id[i] = positions.len() as u32;
            let p = mesh.positions[i];
            positions.push(p.map(|x| if x == 0.0 { 0.0 } else { x }));
        }
    }
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| new_id[rep[i as usize] as usize]))
        .collect();
    Cow::Owned(Mesh {
        positions,
        triangles,
    })
}

/// Elements per bucket that [`sample_sort`] aims at.
const BUCKET: usize = 1 << 16;

/// `v` sorted by `cmp`, a strict total order (no two elements equal), so the result is the
/// one sorted order whatever the buckets or the threads. A sample sort: splitters from
/// every k-th element, each element into the bucket between two splitters, the buckets
/// sorted in parallel — each reported to `sorted` when done, so a display can follow a
/// sort of many millions.
fn sample_sort(
    v: Vec<u32>,
    cmp: &(dyn Fn(u32, u32) -> std::cmp::Ordering + Sync),
    sorted: &(dyn Fn(u64) + Sync),
) -> Vec<u32> {
    let n = v.len();
    let buckets = n / BUCKET;
    if buckets < 2 {
        let mut v = v;
        v.sort_unstable_by(|&a, &b| cmp(a, b));
        sorted(n as u64);
        return v;
    }
    // Sixteen samples a bucket, evenly spaced in the input: splitters that are
    // distinct elements, so equal keys (ties by index) spread over buckets too.
    let stride = n / (16 * buckets);
    let mut sample: Vec<u32> = v.iter().step_by(stride.max(1)).copied().collect();
    sample.sort_unstable_by(|&a, &b| cmp(a, b));
    let splitters: Vec<u32> = (1..buckets)
        .map(|i| sample[i * sample.len() / buckets])
        .collect();
    drop(sample);
    // Bucket b holds the elements x with splitters[b-1] <= x < splitters[b].
    let bucket_of = |x: u32| splitters.partition_point(|&s| cmp(s, x).is_le()) as u32;
    let of: Vec<u32> = v.par_iter().map(|&x| bucket_of(x)).collect();
    let mut start = vec![0usize; buckets + 1];
    for &b in &of {
        start[b as usize + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    let mut out = vec![0u32; n];
    let mut fill = start.clone();
    for (&x, &b) in v.iter().zip(&of) {
        out[fill[b as usize]] = x;
        fill[b as usize] += 1;
    }
    drop((v, of, fill));
    let mut pieces: Vec<&mut [u32]> = Vec::with_capacity(buckets);
    let mut rest: &mut [u32] = &mut out;
    for b in 0..buckets {
        let (piece, tail) = rest.split_at_mut(start[b + 1] - start[b]);
        pieces.push(piece);
        rest = tail;
    }
    pieces.into_par_iter().for_each(|piece| {
        piece.sort_unstable_by(|&a, &b| cmp(a, b));
        sorted(piece.len() as u64);
    });
    out
}

/// Welding while a mesh is read, one corner at a time: [`Welder::vertex`] returns the
/// number of a position, new positions numbered in the order they first come. For a mesh
/// whose vertex list is its triangles' corners in order (an STL file), the result is what
/// [`weld`] gives for the unwelded mesh, without ever holding the unwelded one. The table
/// holds vertex numbers only (4 bytes a slot, at most half full), the keys are read back
/// from the positions. Its memory is reserved fallibly (the sizes come from the input).
pub struct Welder {
    pub positions: Vec<[f64; 3]>,
    table: Vec<u32>,
}

const EMPTY: u32 = u32::MAX;

fn slot(k: &[u64; 3], mask: usize) -> usize {
    // splitmix64's finaliser over the three words.
    let mut h = k[0] ^ k[1].rotate_left(21) ^ k[2].rotate_left(42);
    h ^= h >> 30;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h ^= h >> 27;
    h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^= h >> 31;
    h as usize & mask
}

impl Welder {
    /// Room for about `vertices` distinct positions before the table grows.
    pub fn new(vertices: usize) -> Result<Welder, TryReserveError> {
        Ok(Welder {
            positions: Vec::new(),
            table: empty_table((2 * vertices.max(8)).next_power_of_two())?,
        })
    }

    /// The number of position `p` (−0.0 stored as +0.0).
    pub fn vertex(&mut self, p: [f64; 3]) -> Result<u32, TryReserveError> {
        let k = key(&p);
        let mask = self.table.len() - 1;
        let mut i = slot(&k, mask);
        loop {
            let v = self.table[i];
            if v == EMPTY {
                break;
            }
            if key(&self.positions[v as usize]) == k {
                return Ok(v);
            }
            i = (i + 1) & mask;
        }
        let id = self.positions.len() as u32;
        if self.positions.len() == self.positions.capacity() {
            self.positions.try_reserve(self.positions.len().max(1024))?;
        }
        self.table[i] = id;
        self.positions
            .push(p.map(|x| if x == 0.0 { 0.0 } else { x }));
        if 2 * self.positions.len() > self.table.len() {
            self.grow()?;
        }
        Ok(id)
    }

    fn grow(&mut self) -> Result<(), TryReserveError> {
        let mut table = empty_table(2 * self.table.len())?;
        let mask = table.len() - 1;
        for (id, p) in self.positions.iter().enumerate() {
            let mut i = slot(&key(p), mask);
            while table[i] != EMPTY {
                i = (i + 1) & mask;
            }
            table[i] = id as u32;
        }
        self.table = table;
        Ok(())
    }
}

fn empty_table(n: usize) -> Result<Vec<u32>, TryReserveError> {
    let mut t = Vec::new();
    t.try_reserve_exact(n)?;
    t.resize(n, EMPTY);
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_equal_positions_and_keeps_near_ones() {
        let m = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [-0.0, 0.0, 0.0],
                [1.0, 1e-300, 0.0],
                [5.0, 5.0, 5.0],
            ],
            triangles: vec![[0, 1, 2], [3, 2, 4]],
        };
        let w = weld(&m);
        assert_eq!(w.positions.len(), 4, "{w:?}");
        assert_eq!(w.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(weld(&w), w);
    }

    /// The sample sort gives the one sorted order (the comparison is total), with keys
    /// repeated many times over and spread unevenly, and reports every element once.
    #[test]
    fn sample_sort_sorts_and_reports_every_element() {
        let n = 5 * BUCKET + 123;
        // Few distinct keys, clustered: ties are broken by the element itself.
        let keys: Vec<u64> = (0..n as u64).map(|i| (i * 7919 % 97) / 40).collect();
        let cmp = |a: u32, b: u32| keys[a as usize].cmp(&keys[b as usize]).then(a.cmp(&b));
        let input: Vec<u32> = (0..n as u32).rev().collect();
        let reported = std::sync::atomic::AtomicU64::new(0);
        let got = sample_sort(input.clone(), &cmp, &|k| {
            reported.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
        });
        let mut want = input;
        want.sort_unstable_by(|&a, &b| cmp(a, b));
        assert_eq!(got, want);
        assert_eq!(reported.into_inner(), n as u64);
    }

    /// Welding while reading gives what welding the unwelded mesh gives, through table
    /// growth and −0.0.
    #[test]
    fn welder_matches_weld() {
        let mut unwelded = Mesh::new();
        let mut welder = Welder::new(1).unwrap();
        let mut tris = Vec::new();
        for t in 0..500u32 {
            let mut tri = [0u32; 3];
            for (c, v) in tri.iter_mut().enumerate() {
                let x = ((t * 7 + c as u32 * 13) % 97) as f64;
                let p = [if x == 0.0 { -0.0 } else { x }, (t % 5) as f64, 0.5];
                unwelded.positions.push(p);
                *v = welder.vertex(p).unwrap();
            }
            unwelded.triangles.push([3 * t, 3 * t + 1, 3 * t + 2]);
            tris.push(tri);
        }
        let w = weld(&unwelded);
        assert_eq!(welder.positions, w.positions);
        assert_eq!(tris, w.triangles);
    }
}
