//! The one union–find of the crate (mesh components, shells, struts, face-connected voxel
//! components, a body's islands): path halving, and union by index — the smaller root
//! wins — so every root, and whatever is numbered from the roots, does not depend on the
//! order of the unions.

/// Union–find with path halving and union by index (the smaller root wins, so results do
/// not depend on the order of unions).
pub struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let g = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = g;
            x = g;
        }
        x
    }
    pub fn union(&mut self, a: u32, b: u32) {
        let ra = self.find(a);
        let rb = self.find(b);
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi as usize] = lo;
        }
    }
    pub fn is_root(&self, x: u32) -> bool {
        self.parent[x as usize] == x
    }
}
