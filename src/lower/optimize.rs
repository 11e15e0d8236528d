//! The `optimize` block: the settings of SIMP compliance minimisation. Every key is a
//! scalar of the key table; this block has no rule of its own.

use super::table::{
    FILTER_RADIUS, MAX_ITERATIONS_KEY, MOVE_LIMIT, OPTIMIZE_TOLERANCE, PENALTY, TARGET_DENSITY,
};
use super::Lowerer;
use crate::ir::Optimize;
use crate::syntax::ast::Block;

impl Lowerer {
    pub(super) fn optimize(&mut self, b: &Block) -> Option<Optimize> {
        let keys = self.keys(b, &[]);
        let target_density = self.setting(&keys, &TARGET_DENSITY);
        let penalty = self.setting(&keys, &PENALTY);
        let filter_radius = self.setting(&keys, &FILTER_RADIUS);
        // A whole number within the table's range, so the conversion is exact.
        let max_iterations = self.setting(&keys, &MAX_ITERATIONS_KEY).map(|n| n as usize);
        let tolerance = self.setting(&keys, &OPTIMIZE_TOLERANCE);
        let move_limit = self.setting(&keys, &MOVE_LIMIT);
        Some(Optimize {
            target_density: target_density?,
            penalty: penalty?,
            filter_radius: filter_radius?,
            max_iterations: max_iterations?,
            tolerance: tolerance?,
            move_limit: move_limit?,
        })
    }
}
