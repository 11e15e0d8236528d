//! The `material` block: an isotropic linear elastic material.

use super::table::{POISSON_RATIO, YOUNGS_MODULUS};
use super::Lowerer;
use crate::ir::Material;
use crate::syntax::ast::Block;

impl Lowerer {
    pub(super) fn material(&mut self, b: &Block) -> Option<Material> {
        let keys = self.keys(b, &[]);
        let e = self.setting(&keys, &YOUNGS_MODULUS);
        let nu = self.setting(&keys, &POISSON_RATIO);
        Some(Material {
            youngs_modulus: e?,
            poisson_ratio: nu?,
        })
    }
}
