//! How far the verifier is, for a progress display: its work is a list of passes, each
//! reading every triangle of the mesh once, and a pass is worth the mesh's triangle count
//! times its weight (its cost per triangle against a cheap pass, [`Pass::weight`]), so
//! the total is known before the first pass starts and the rate stays about level from
//! pass to pass. A pass counts its triangles as it goes where it is long (welding by
//! vertices sorted, the self-intersection test by BVH leaves joined, `min_pore` by struts
//! measured) and at its end otherwise; a pass that does not run (a DFAM check on a mesh
//! whose normals cannot be trusted) is counted done when the next begins. Counting
//! changes no result (`crate::progress`).

use crate::ir::Dfam;
use crate::mesh::skeleton::Skeleton;
use crate::mesh::Mesh;
use crate::progress::Meter;
use std::sync::atomic::{AtomicU64, Ordering};

/// The verifier's passes, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Merging equal positions (a sort of the vertices).
    Weld,
    /// The sorted half-edge table the topology checks read.
    Table,
    /// Boundary and non-manifold edges.
    Edges,
    /// Non-manifold vertices (fans around each vertex).
    Fans,
    Orientation,
    Components,
    /// Solids and cavities (how the shells nest).
    Shells,
    Creases,
    Degenerate,
    Duplicates,
    /// The signed volume that decides `outward`.
    Volume,
    SelfIntersection,
    /// DFAM `self_supporting_angle`.
    Overhang,
    /// DFAM `min_pore` (with a skeleton only).
    MinPore,
}

impl Pass {
    /// Every pass, in the order they run (the enum's order; a test holds the two equal).
    pub const ALL: [Pass; 14] = [
        Pass::Weld,
        Pass::Table,
        Pass::Edges,
        Pass::Fans,
        Pass::Orientation,
        Pass::Components,
        Pass::Shells,
        Pass::Creases,
        Pass::Degenerate,
        Pass::Duplicates,
        Pass::Volume,
        Pass::SelfIntersection,
        Pass::Overhang,
        Pass::MinPore,
    ];

    /// The name a display shows.
    pub fn name(self) -> &'static str {
        match self {
            Pass::Weld => "welding",
            Pass::Table => "half-edge table",
            Pass::Edges => "edges",
            Pass::Fans => "vertex fans",
            Pass::Orientation => "orientation",
            Pass::Components => "components",
            Pass::Shells => "shells",
            Pass::Creases => "creases",
            Pass::Degenerate => "degenerate triangles",
            Pass::Duplicates => "duplicate triangles",
            Pass::Volume => "volume",
            Pass::SelfIntersection => "self-intersection",
            Pass::Overhang => "overhang",
            Pass::MinPore => "min_pore",
        }
    }

    /// Units a triangle counts for in this pass: about its cost per triangle against the
    /// cheap passes' (one loop over the triangles or the half-edge table), so that the
    /// rate, and with it the ETA, stays about level from pass to pass. From the passes'
    /// times on the uniform block (bench/RESULTS.md): welding an unwelded file costs
    /// about 24 cheap passes, a lattice from the pipeline (welded already) about 4; the
    /// self-intersection test 50–100 (a BVH build and its self-join); `min_pore` about 23;
    /// the overhang check 1.5–3.
    pub fn weight(self) -> u64 {
        match self {
            Pass::Weld => 16,
            Pass::SelfIntersection => 64,
            Pass::MinPore => 16,
            Pass::Overhang => 2,
            _ => 1,
        }
    }
}

/// The passes one run makes and the triangles each reads.
pub struct Passes {
    pub triangles: u64,
    pub list: Vec<Pass>,
}

impl Passes {
    /// The passes `verify` makes on `input` with these limits.
    pub fn of(input: &Mesh, dfam: Option<&Dfam>, skeleton: Option<&Skeleton>) -> Passes {
        let overhang = dfam.is_some_and(|d| d.self_supporting_angle.is_some());
        let min_pore = dfam.is_some_and(|d| d.min_pore.is_some()) && skeleton.is_some();
        let list = Pass::ALL
            .into_iter()
            .filter(|p| match p {
                Pass::Overhang => overhang,
                Pass::MinPore => min_pore,
                _ => true,
            })
            .collect();
        Passes {
            triangles: input.triangles.len() as u64,
            list,
        }
    }

    /// Units of the whole run: triangles × the passes' weights.
    pub fn total(&self) -> u64 {
        self.triangles * self.list.iter().map(|p| p.weight()).sum::<u64>()
    }
}

/// The passes of one run and the meter that counts them.
pub struct Progress<'p> {
    pub passes: &'p Passes,
    pub meter: &'p Meter<'p>,
}

impl<'p> Progress<'p> {
    pub fn new(passes: &'p Passes, meter: &'p Meter<'p>) -> Self {
        Progress { passes, meter }
    }

    /// `pass` begins: whatever the passes before it left uncounted (triangles a pass
    /// skipped or counts only at its end, a pass that did not run) is done now.
    pub fn start(&self, pass: Pass) {
        let Some(k) = self.passes.list.iter().position(|&p| p == pass) else {
            return;
        };
        let weights: u64 = self.passes.list[..k].iter().map(|p| p.weight()).sum();
        let before = weights * self.passes.triangles;
        self.meter.add(before.saturating_sub(self.meter.done()));
        self.meter.phase(pass.name());
    }

    /// The meter in `pass`'s units (its triangles).
    pub fn units(&self, pass: Pass) -> crate::progress::Weighted<'_, 'p> {
        self.meter.weighted(pass.weight())
    }

    /// `pass` counted in other parts (vertices sorted, struts measured): `of` of them
    /// make its triangles.
    pub fn share(&self, pass: Pass, of: u64) -> Share<'_> {
        Share {
            meter: self.meter,
            triangles: self.passes.triangles * pass.weight(),
            of: of.max(1),
            parts: AtomicU64::new(0),
        }
    }
}

/// A pass counted in parts: after `p` of `of` parts, `p · units / of` (rounded down) of
/// its units are done, so the shares add up exactly.
pub struct Share<'p> {
    meter: &'p Meter<'p>,
    triangles: u64,
    of: u64,
    parts: AtomicU64,
}

impl Share<'_> {
    /// `n` more parts are done (from any thread).
    pub fn add(&self, n: u64) {
        let before = self.parts.fetch_add(n, Ordering::Relaxed);
        let at =
            |p: u64| (p.min(self.of) as u128 * self.triangles as u128 / self.of as u128) as u64;
        self.meter.add(at(before + n) - at(before));
    }
}

#[cfg(test)]
mod tests {
    use super::Pass;

    #[test]
    fn all_lists_the_passes_in_declaration_order() {
        for (i, p) in Pass::ALL.into_iter().enumerate() {
            assert_eq!(p as usize, i, "{p:?} is not at its place in Pass::ALL");
        }
    }
}
