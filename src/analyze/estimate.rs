//! The analysis' own error estimate: every lattice is solved twice, at the element size
//! `h = analyze.resolution` and at `h / 2`, and the converging figures (max displacement
//! outside the load zone, compliance, the struts' 99th-percentile von Mises) are
//! extrapolated to `h → 0` by Richardson's rule with an assumed order of convergence:
//!
//! `q(p) = q_{h/2} + (q_{h/2} − q_h) / (2^p − 1)`.
//!
//! The order is not the element's textbook one: the error of the partial-volume voxel
//! model on a lattice is dominated by the geometry (smeared strut surfaces, stiff knots at
//! the nodes), not by the element, and its observed order on the lattices fglc builds is
//! between the first-order geometric error and the second-order element error. [`ORDER`]
//! is the order observed against converged CalculiX references (bench/ccx, numbers in
//! bench/RESULTS.md), and the estimate is the spread of the extrapolation over
//! [`ORDER_RANGE`] (the stress percentile, which converges more slowly, over
//! [`STRESS_ORDER_RANGE`]): the relative distance from `q(ORDER)` to the farther end. That is honest only in the range where the sequence converges monotonically
//! (both solves on the same side of the answer); [`Extrapolation::monotone`] says whether
//! the two solves at least move the way the model's bias does (up for displacement and
//! compliance: the voxel model is too stiff), and the estimate is not trusted otherwise.

use super::model::CaseResults;
use serde::Serialize;

/// The order of convergence the extrapolation assumes (module doc).
pub const ORDER: f64 = 1.75;

/// The range of orders the error estimate of the displacement and the compliance covers.
pub const ORDER_RANGE: [f64; 2] = [1.5, 2.0];

/// The range of orders the stress percentile's estimate covers: it converges more slowly
/// (its observed order from voxel/10 over /20 to /40 is 0.92 on the uniform reference
/// lattice, bench/RESULTS.md), so its estimate spans that order to second order.
pub const STRESS_ORDER_RANGE: [f64; 2] = [0.9, 2.0];

/// One figure at both resolutions and extrapolated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Extrapolation {
    /// At `h` (the model at `analyze.resolution`).
    pub coarse: f64,
    /// At `h / 2`.
    pub fine: f64,
    /// Extrapolated with [`ORDER`]: the figure reported.
    pub value: f64,
    /// Relative error estimate of `value` (module doc), e.g. 0.02 = 2 %.
    pub relative_error: f64,
    /// The orders the estimate spans.
    pub order_range: [f64; 2],
    /// Whether the figure grew from `h` to `h / 2` (the voxel model's bias is too stiff);
    /// when false the extrapolation is outside its range and `relative_error` is
    /// `|fine − coarse| / |fine|`, the change itself.
    pub monotone: bool,
}

impl Extrapolation {
    /// Extrapolate `coarse` (at h) and `fine` (at h / 2), the estimate spanning the
    /// orders `range`.
    pub fn of(coarse: f64, fine: f64, range: [f64; 2]) -> Extrapolation {
        let at = |p: f64| fine + (fine - coarse) / (2f64.powf(p) - 1.0);
        let monotone = fine >= coarse;
        let (value, relative_error) = if monotone {
            let value = at(ORDER);
            let spread = range
                .iter()
                .map(|&p| (at(p) - value).abs())
                .fold(0.0, f64::max);
            (value, relative(spread, value))
        } else {
            (fine, relative(fine - coarse, fine))
        };
        Extrapolation {
            coarse,
            fine,
            value,
            relative_error,
            order_range: range,
            monotone,
        }
    }

    /// Whether `truth` lies within the estimate of `value`.
    pub fn brackets(&self, truth: f64) -> bool {
        (truth - self.value).abs() <= self.relative_error * self.value.abs()
    }
}

fn relative(d: f64, v: f64) -> f64 {
    if v != 0.0 {
        (d / v).abs()
    } else {
        0.0
    }
}

/// The report's `error_estimate`: the refined model's element size, the order, and each
/// extrapolated figure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// Element size of the refined model, mm (half of `element_size_mm`).
    pub refined_element_size_mm: f64,
    pub order: f64,
    pub max_displacement: Extrapolation,
    pub compliance: Extrapolation,
    pub von_mises_p99_struts: Extrapolation,
    /// Free DOFs and CG iterations of the refined model.
    pub refined_dofs: usize,
    pub refined_cg_iterations: usize,
}

impl Estimate {
    /// The largest relative error estimate of the displacement and the compliance.
    pub fn displacement_and_compliance(&self) -> f64 {
        self.max_displacement
            .relative_error
            .max(self.compliance.relative_error)
    }
}

/// The figures reported for a lattice solved at `h` (`coarse`) and `h / 2` (`fine`): the
/// coarse model's numbers, with the three converging figures replaced by their
/// extrapolations, the solve time of both, and the estimate.
pub fn combine(coarse: &CaseResults, fine: &CaseResults) -> CaseResults {
    let est = Estimate {
        refined_element_size_mm: fine.element_size_mm,
        order: ORDER,
        max_displacement: Extrapolation::of(
            coarse.max_displacement_mm,
            fine.max_displacement_mm,
            ORDER_RANGE,
        ),
        compliance: Extrapolation::of(coarse.compliance, fine.compliance, ORDER_RANGE),
        von_mises_p99_struts: Extrapolation::of(
            coarse.von_mises_p99_struts_mpa,
            fine.von_mises_p99_struts_mpa,
            STRESS_ORDER_RANGE,
        ),
        refined_dofs: fine.dofs,
        refined_cg_iterations: fine.cg_iterations,
    };
    CaseResults {
        max_displacement_mm: est.max_displacement.value,
        compliance: est.compliance.value,
        von_mises_p99_struts_mpa: est.von_mises_p99_struts.value,
        solve_s: coarse.solve_s + fine.solve_s,
        error_estimate: Some(est),
        ..coarse.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sequence that converges with exactly order p is extrapolated exactly at
    /// p = ORDER, and bracketed for any p inside the range (the ends are the estimate's
    /// edge, equal up to rounding).
    #[test]
    fn power_law_sequences_are_bracketed() {
        for p in [1.55, 1.75, 1.95] {
            let q = |h: f64| 1.0 - 0.4 * h.powf(p);
            let e = Extrapolation::of(q(1.0), q(0.5), ORDER_RANGE);
            assert!(e.monotone);
            assert!(e.brackets(1.0), "p = {p}: {e:?}");
            if p == ORDER {
                assert!((e.value - 1.0).abs() < 1e-12);
            }
        }
        // Outside the range (first order) the estimate does not claim to bracket.
        let q = |h: f64| 1.0 - 0.4 * h;
        assert!(!Extrapolation::of(q(1.0), q(0.5), ORDER_RANGE).brackets(1.0));
        assert!(Extrapolation::of(q(1.0), q(0.5), STRESS_ORDER_RANGE).brackets(1.0));
    }

    #[test]
    fn a_falling_sequence_is_not_extrapolated() {
        let e = Extrapolation::of(1.1, 1.0, ORDER_RANGE);
        assert!(!e.monotone);
        assert_eq!(e.value, 1.0);
        assert!((e.relative_error - 0.1).abs() < 1e-12);
    }
}
