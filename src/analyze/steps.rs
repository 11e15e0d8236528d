//! How far the analysis is, for a progress display. Its work is a plan fixed before the
//! first step: for each case (the lattice, then each comparison of `compare`) in order,
//!
//! - comparisons only: [`MAX_MATCH_BUILDS`] steps, one per lattice build while matching
//!   the volume (the builds matching does not need are counted done when it stops);
//! - 1 step: the voxel model (inside fractions of the mesh);
//! - 1 step: the solver's setup (moduli, multigrid hierarchy);
//! - [`CG_STEPS`] steps: the conjugate-gradient solve, one step per tenth of a decade by
//!   which its relative residual has fallen from 1 toward `model::SOLVE_TOLERANCE` (so the
//!   solve's steps end exactly when it converges, whatever its iteration count; CG's
//!   residual falls about geometrically, so these steps take about equal time).
//!
//! The note names the case and the step (with the CG iteration and residual). Counting
//! changes no result (`crate::progress`).

use super::MAX_MATCH_BUILDS;
use crate::ir::Compare;
use crate::progress::{Meter, Sink};
use std::cell::Cell;

/// Steps of one solve: tenths of a decade of the residual, from 1 to the tolerance
/// (`SOLVE_TOLERANCE` = 1e-7: 70; a test keeps the two together).
pub const CG_STEPS: u64 = 70;

/// Steps of one solve (voxel model, setup, CG).
const SOLVE_CASE: u64 = 2 + CG_STEPS;

/// Solves per analysed lattice: the model at `resolution` and the refined one at half of
/// it (`super::estimate`).
const SOLVES: u64 = 2;

/// The analysis' plan and where it stands.
pub struct Steps<'a> {
    meter: Meter<'a>,
    /// First step of the current case and whether it is a comparison (has builds).
    base: Cell<u64>,
    builds: Cell<u64>,
    case: Cell<&'static str>,
}

impl<'a> Steps<'a> {
    /// The plan for the lattice and the comparisons `compare`, each for `load_cases`
    /// load cases and at two resolutions, reported to `sink`.
    pub fn new(compare: &[Compare], load_cases: usize, sink: Option<Sink<'a>>) -> Steps<'a> {
        let per_case = SOLVES * SOLVE_CASE
            + compare.len() as u64 * (MAX_MATCH_BUILDS as u64 + SOLVES * SOLVE_CASE);
        let total = load_cases.max(1) as u64 * per_case;
        Steps {
            meter: Meter::new(total, sink),
            base: Cell::new(0),
            builds: Cell::new(0),
            case: Cell::new("lattice"),
        }
    }

    /// A plan of one case without builds, reporting to nobody.
    pub fn silent() -> Steps<'static> {
        Steps::new(&[], 1, None)
    }

    /// The next case begins: `name`, with lattice builds when it is a comparison. (The
    /// refined solve of a case is a case of its own, without builds.)
    pub fn case(&self, name: &'static str, comparison: bool) {
        if self.case.get() != name {
            self.base
                .set(self.base.get() + self.builds.get() + SOLVE_CASE);
        }
        self.builds.set(if comparison {
            MAX_MATCH_BUILDS as u64
        } else {
            0
        });
        self.case.set(name);
        self.at(0, "");
    }

    /// Lattice build `k` (from 0) of the current comparison begins.
    pub fn build(&self, k: usize) {
        self.at(k as u64, &format!("lattice build {}", k + 1));
    }

    /// The voxel model of the current case begins.
    pub fn voxels(&self) {
        self.at(self.builds.get(), "voxel model");
    }

    /// The solver's setup begins.
    pub fn setup(&self) {
        self.at(self.builds.get() + 1, "solver setup");
    }

    /// CG iteration `it` has left the relative residual `rel`.
    pub fn iterated(&self, it: usize, rel: f64) {
        let tenths = if rel > 0.0 && rel.is_finite() {
            (-rel.log10() * 10.0).clamp(0.0, CG_STEPS as f64) as u64
        } else {
            0
        };
        self.at(
            self.builds.get() + 2 + tenths,
            &format!("CG iteration {it}, residual {rel:.1e}"),
        );
    }

    /// The whole plan is done.
    pub fn finish(&self) {
        self.meter.finish();
    }

    /// Step `k` of the current case, with its note.
    fn at(&self, k: u64, what: &str) {
        let target = self.base.get() + k;
        self.meter.add(target.saturating_sub(self.meter.done()));
        let case = self.case.get();
        if what.is_empty() {
            self.meter.phase(case);
        } else {
            self.meter.phase(&format!("{case}: {what}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::SOLVE_TOLERANCE;
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn cg_steps_span_the_tolerance() {
        assert_eq!(CG_STEPS as f64, (-SOLVE_TOLERANCE.log10() * 10.0).round());
    }

    /// Builds left out and a solve that stops short of its steps still leave the plan
    /// complete, and the count never goes down.
    #[test]
    fn the_plan_is_counted_to_its_total() {
        let seen = Mutex::new(Vec::new());
        let sink = |d: u64, t: u64, n: &str| seen.lock().unwrap().push((d, t, n.to_string()));
        let steps = Steps::new(&[Compare::Uniform], 1, Some(&sink));
        steps.case("lattice", false);
        steps.voxels();
        steps.setup();
        for (it, rel) in [(1, 0.3), (2, 1e-3), (3, 5e-8)] {
            steps.iterated(it, rel);
        }
        steps.case("lattice, refined", false);
        steps.voxels();
        steps.case("uniform", true);
        steps.build(0);
        steps.build(1);
        steps.voxels();
        steps.setup();
        steps.iterated(1, 0.5);
        steps.finish();
        let seen = seen.into_inner().unwrap();
        let total = 4 * (2 + CG_STEPS) + MAX_MATCH_BUILDS as u64;
        assert!(seen.iter().all(|s| s.1 == total));
        assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(seen.last().map(|s| s.0), Some(total));
        let at = |note: &str| seen.iter().find(|s| s.2 == note).map(|s| s.0);
        assert_eq!(
            at("lattice: CG iteration 3, residual 5.0e-8"),
            Some(2 + CG_STEPS)
        );
        assert_eq!(at("lattice, refined: voxel model"), Some(2 + CG_STEPS));
        assert_eq!(at("uniform: lattice build 2"), Some(2 * (2 + CG_STEPS) + 1));
        assert_eq!(
            at("uniform: voxel model"),
            Some(2 * (2 + CG_STEPS) + MAX_MATCH_BUILDS as u64)
        );
    }
}
