//! A cell the surfaces cross, split into the pieces the cut classifies one by one: each
//! strut's tube (from its end to the interface ring where the node begins) and the node.
//!
//! A surface usually meets a few of a cell's pieces only; the others are wholly inside or
//! outside and need no Boolean. Each piece is a closed solid once every one of its open
//! rings (its joint ring, the interface rings between it and the rest of its cell) is
//! closed by a fan cap from the ring's centroid, exactly as a cell is closed on its joint
//! rings (`cut`'s `Q`), so `cut` classifies a piece as it does a cell and caps, in the
//! band, each ring whose piece across it is not in the band.
//!
//! Invariants: the pieces' triangles are the cell's, each in exactly one piece; a ring is
//! shared by exactly two pieces (of this cell, or of this cell and its joint partner),
//! which see the same vertices bit for bit in the same order, so they compute the same
//! centroid (`ring_centroid`) and it names the ring. Pieces keep the cell's triangle
//! order and number their vertices in first-use order, so they depend on the cell alone.

use crate::cell::Cell;
use crate::mesh::Mesh;

/// A closed-by-caps piece of a cell: its triangles (own vertex numbering) and its open
/// rings, each a loop of its vertices.
#[derive(Clone, Debug)]
pub struct Piece {
    pub mesh: Mesh,
    pub rings: Vec<Vec<u32>>,
}

/// The centroid of ring `r` of `mesh`: the mean of its vertices, summed in ring order.
pub fn ring_centroid(mesh: &Mesh, r: &[u32]) -> [f64; 3] {
    let c = r.iter().fold([0.0; 3], |s, &i| {
        let p = mesh.positions[i as usize];
        [s[0] + p[0], s[1] + p[1], s[2] + p[2]]
    });
    c.map(|x| x / r.len() as f64)
}

/// The whole cell as one piece (its joint rings).
pub fn whole(cell: &Cell) -> Piece {
    Piece {
        mesh: cell.mesh.clone(),
        rings: cell.rings.iter().flatten().cloned().collect(),
    }
}

/// The cell's tubes (in strut order) and its node, each with its rings; the whole cell as
/// one piece when it has no tubes on record (a cell merged from several nodes).
pub fn pieces(cell: &Cell) -> Vec<Piece> {
    if cell.tubes.is_empty() {
        return vec![whole(cell)];
    }
    let mut out = Vec::with_capacity(cell.tubes.len() + 1);
    let mut in_tube = vec![false; cell.mesh.triangles.len()];
    for (s, tube) in cell.tubes.iter().enumerate() {
        for t in tube.triangles.clone() {
            in_tube[t] = true;
        }
        let mut rings: Vec<&[u32]> = Vec::with_capacity(2);
        if let Some(Some(r)) = cell.rings.get(s) {
            rings.push(r);
        }
        rings.push(&tube.interface);
        out.push(extract(
            cell,
            tube.triangles.clone().collect::<Vec<_>>(),
            &rings,
        ));
    }
    let node: Vec<usize> = (0..cell.mesh.triangles.len())
        .filter(|&t| !in_tube[t])
        .collect();
    let rings: Vec<&[u32]> = cell.tubes.iter().map(|t| &t.interface[..]).collect();
    out.push(extract(cell, node, &rings));
    out
}

/// Triangles `tris` of `cell` with their vertices renumbered in first-use order, and
/// `rings` in that numbering.
fn extract(cell: &Cell, tris: Vec<usize>, rings: &[&[u32]]) -> Piece {
    let mut map = vec![u32::MAX; cell.mesh.positions.len()];
    let mut mesh = Mesh::new();
    let mut id = |v: u32, mesh: &mut Mesh| {
        let m = &mut map[v as usize];
        if *m == u32::MAX {
            *m = mesh.positions.len() as u32;
            mesh.positions.push(cell.mesh.positions[v as usize]);
        }
        *m
    };
    for t in tris {
        let tri = cell.mesh.triangles[t].map(|v| id(v, &mut mesh));
        mesh.triangles.push(tri);
    }
    let rings = rings
        .iter()
        .map(|r| r.iter().map(|&v| id(v, &mut mesh)).collect())
        .collect();
    Piece { mesh, rings }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::{self, CellSpec, StrutEnd};

    /// A cell with two joint ends and six caps: nine pieces, every triangle in exactly one,
    /// each ring in exactly two pieces (the joint rings once here, their partner being
    /// another cell), the same centroid from both sides, and each piece closed by fan caps
    /// on its rings is a closed, consistently oriented mesh of positive volume whose volumes
    /// add up to the cell's closed the same way.
    #[test]
    fn pieces_partition_the_cell_into_closed_solids() {
        let centre = [0.5; 3];
        let t = cell::corner_distance(1.0);
        let mut struts = [StrutEnd::Cap {
            length: t,
            diameter: 0.25,
        }; 8];
        for s in [0, 5] {
            struts[s] = StrutEnd::Joint {
                at: cell::strut_point(centre, s, t),
                diameter: 0.25,
                spacing: 0.05,
            };
        }
        let c = cell::build(&CellSpec {
            centre,
            diameter: 0.3,
            sides: 8,
            tolerance: 0.01,
            struts,
        })
        .expect("builds");
        let ps = pieces(&c);
        assert_eq!(ps.len(), 9);
        let total: usize = ps.iter().map(|p| p.mesh.triangles.len()).sum();
        assert_eq!(total, c.mesh.triangles.len());
        let mut names: std::collections::BTreeMap<[u64; 3], usize> = Default::default();
        let closed = |p: &Piece| {
            let mut m = p.mesh.clone();
            for r in &p.rings {
                fan(&mut m, r);
            }
            m
        };
        let mut volume = 0.0;
        for p in &ps {
            for r in &p.rings {
                *names
                    .entry(ring_centroid(&p.mesh, r).map(f64::to_bits))
                    .or_default() += 1;
            }
            let m = closed(p);
            let v = crate::verify::verify(&m, None).verify;
            assert!(
                v.watertight && v.consistently_oriented && v.outward,
                "{v:?}"
            );
            assert_eq!(v.self_intersections, 0);
            assert!(m.signed_volume() > 0.0);
            volume += m.signed_volume();
        }
        // 8 interfaces twice, 2 joint rings once.
        assert_eq!(names.len(), 10);
        assert_eq!(names.values().filter(|&&n| n == 2).count(), 8);
        let whole = closed(&whole(&c));
        assert!((volume - whole.signed_volume()).abs() < 1e-9 * whole.signed_volume());
    }

    /// Close ring `r` by a fan from its centroid, oriented against the mesh's traversal.
    fn fan(m: &mut Mesh, r: &[u32]) {
        let c = ring_centroid(m, r);
        let forward = m
            .triangles
            .iter()
            .any(|t| (0..3).any(|k| t[k] == r[0] && t[(k + 1) % 3] == r[1]));
        let ci = m.positions.len() as u32;
        m.positions.push(c);
        let n = r.len();
        for k in 0..n {
            let (a, b) = (r[k], r[(k + 1) % n]);
            m.triangles
                .push(if forward { [ci, b, a] } else { [ci, a, b] });
        }
    }
}
