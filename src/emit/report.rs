//! The report (LANGUAGE.md §3) of `fglc build` and `fglc optimize` as serde types. The key
//! names are a contract that CI scripts rely on: both commands write through these types
//! and no other code spells a key; a golden test pins them. Optional parts are omitted
//! when the command did not produce them (`fglc optimize` writes only `design`,
//! `optimizer` and `timings_s`; `analyze` appears only when the spec asks for it).
//!
//! The `verify` and `analyze` objects are whatever the verifier's and the analysis' report
//! types serialize to: `Report` is generic over them (defaulting to a plain JSON value), so
//! this module does not depend on those stages. The build passes the verifier's report
//! as is (its key order kept) and the analysis as a `serde_json::Value`.

use crate::ir::Case;
use crate::optimize::Densities;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report<V = serde_json::Value, A = serde_json::Value> {
    pub design: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<OptimizerReport>,
    /// The design space's body file and what the verifier found in it (a spec with
    /// `domain.body` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodyReport<V>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<LatticeReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verify: Option<V>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub analyze: Option<A>,
    pub timings_s: Timings,
}

impl<V: Serialize, A: Serialize> Report<V, A> {
    pub fn new(design: impl Into<String>) -> Self {
        Report {
            design: design.into(),
            optimizer: None,
            body: None,
            lattice: None,
            mesh: None,
            verify: None,
            analyze: None,
            timings_s: Timings::default(),
        }
    }

    /// Pretty JSON with a trailing newline (stable key order: the field order above).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| format!("{{\"error\": \"report not serializable: {e}\"}}"));
        s.push('\n');
        s
    }
}

/// `optimizer`: the SIMP run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizerReport {
    pub iterations: usize,
    /// With load cases, the weighted sum of their compliances.
    pub compliance: f64,
    /// Mean density over the design voxels at the end.
    pub volume_fraction: f64,
    pub converged: bool,
    /// Each load case by name: its weight and its (unweighted) compliance. Present when
    /// the design has load cases, i.e. anything but the one implicit case `default` of
    /// weight 1 (whose figure is `compliance` itself).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cases: Option<BTreeMap<String, CaseReport>>,
}

/// One entry of `optimizer.cases`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseReport {
    pub weight: f64,
    pub compliance: f64,
}

impl OptimizerReport {
    /// The report of an optimizer run on a design with these load cases.
    pub fn of(d: &Densities, cases: &[Case]) -> Self {
        let listed = !Case::only_the_default(cases);
        OptimizerReport {
            iterations: d.iterations,
            compliance: d.compliance,
            volume_fraction: d.volume_fraction,
            converged: d.converged,
            cases: listed.then(|| {
                cases
                    .iter()
                    .zip(&d.case_compliances)
                    .map(|(c, &compliance)| {
                        let r = CaseReport {
                            weight: c.weight,
                            compliance,
                        };
                        (c.name.clone(), r)
                    })
                    .collect()
            }),
        }
    }
}

/// `body`: the body file as the spec names it, its measures and its verification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyReport<V = serde_json::Value> {
    pub file: String,
    pub mesh: MeshReport,
    pub verify: V,
}

/// `lattice`: what the grading and assembly produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeReport {
    pub central_cells: usize,
    pub connecting_cells: usize,
    /// Mesh volume / volume of the non-void voxels.
    pub volume_fraction: f64,
    /// Mean of the voxels' cell volume fractions over the non-void voxels.
    pub target_volume_fraction: f64,
    pub min_diameter_mm: f64,
    pub max_diameter_mm: f64,
    /// Length of a connecting strut (the central struts stop this far before the corner).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_offset_mm: Option<f64>,
    /// Connecting struts that end in a capped stub (toward a voxel without a cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stubs: Option<usize>,
    /// Shared joint rings between central and connecting struts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<usize>,
    /// Whether the mesh was trimmed at the box faces (`trim = boundary`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trimmed: Option<bool>,
    /// Mean of the grading's fractions as the spec asked, before clamping to what the
    /// cell reaches (equal to `target_volume_fraction` when nothing was clamped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub requested_volume_fraction: Option<f64>,
    /// Voxels whose fraction was outside the cell's reach and was clamped into it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clamped_voxels: Option<usize>,
    /// The (smallest, largest) cell volume fraction this voxel size and cell reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reachable_volume_fraction: Option<[f64; 2]>,
    /// With the part's own geometry: the volume of the design space (body less voids),
    /// mm³, that both fractions are over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_space_mm3: Option<f64>,
    /// With the part's own geometry: the solid material (solid regions and the skin), mm³.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solid_mm3: Option<f64>,
    /// With the part's own geometry: cells cut by its surfaces (the rest are whole or
    /// dropped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cut_cells: Option<usize>,
}

/// `mesh`: measures of the emitted mesh (the type the verifier reports too).
pub use crate::mesh::MeshStats as MeshReport;

/// `timings_s`: wall time per stage, seconds. Stages that did not run are omitted.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parse: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimize: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grade: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verify: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub analyze: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emit: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_the_contract() {
        let mut r = Report::new("cantilever");
        r.optimizer = Some(OptimizerReport {
            iterations: 57,
            compliance: 1.23,
            volume_fraction: 0.3,
            converged: true,
            cases: None,
        });
        r.lattice = Some(LatticeReport {
            central_cells: 200,
            connecting_cells: 231,
            volume_fraction: 0.3251,
            target_volume_fraction: 0.326,
            min_diameter_mm: 0.21,
            max_diameter_mm: 0.38,
            joint_offset_mm: None,
            stubs: None,
            joints: None,
            trimmed: None,
            requested_volume_fraction: None,
            clamped_voxels: None,
            reachable_volume_fraction: None,
            design_space_mm3: None,
            solid_mm3: None,
            cut_cells: None,
        });
        r.mesh = Some(MeshReport {
            vertices: 0,
            triangles: 0,
            volume_mm3: 0.0,
            area_mm2: 0.0,
            bbox_mm: [[0.0; 3], [20.0, 10.0, 1.0]],
        });
        r.timings_s.optimize = Some(0.1);
        r.verify = Some(serde_json::json!({ "passed": true }));
        let expect = r#"{
  "design": "cantilever",
  "optimizer": {
    "iterations": 57,
    "compliance": 1.23,
    "volume_fraction": 0.3,
    "converged": true
  },
  "lattice": {
    "central_cells": 200,
    "connecting_cells": 231,
    "volume_fraction": 0.3251,
    "target_volume_fraction": 0.326,
    "min_diameter_mm": 0.21,
    "max_diameter_mm": 0.38
  },
  "mesh": {
    "vertices": 0,
    "triangles": 0,
    "volume_mm3": 0.0,
    "area_mm2": 0.0,
    "bbox_mm": [
      [
        0.0,
        0.0,
        0.0
      ],
      [
        20.0,
        10.0,
        1.0
      ]
    ]
  },
  "verify": {
    "passed": true
  },
  "timings_s": {
    "optimize": 0.1
  }
}
"#;
        assert_eq!(r.to_json(), expect);
        let back: Report = serde_json::from_str(&r.to_json()).expect("round trip");
        assert_eq!(back, r);
    }

    fn densities(compliances: Vec<f64>) -> Densities {
        Densities {
            grid: crate::ir::Grid::new(crate::ir::Dims::new([1, 1, 1]), 1.0),
            rho: vec![0.3],
            history: Vec::new(),
            iterations: 3,
            compliance: compliances.iter().sum(),
            case_compliances: compliances,
            volume_fraction: 0.3,
            converged: true,
        }
    }

    /// `optimizer.cases` lists each case by name with its weight and compliance; a spec
    /// without load cases (the implicit `default` at weight 1) has no `cases` key.
    #[test]
    fn load_cases_are_listed_by_name() {
        let case = |name: &str, weight: f64| Case {
            name: name.into(),
            weight,
        };
        let two = [case("braking", 2.0), case("cornering", 1.0)];
        let o = OptimizerReport::of(&densities(vec![4.0, 1.5]), &two);
        let json = serde_json::to_value(&o).expect("serializes");
        assert_eq!(
            json["cases"],
            serde_json::json!({
                "braking": { "weight": 2.0, "compliance": 4.0 },
                "cornering": { "weight": 1.0, "compliance": 1.5 },
            })
        );
        let one = OptimizerReport::of(&densities(vec![4.0]), &[case("default", 1.0)]);
        let json = serde_json::to_value(&one).expect("serializes");
        assert!(json.get("cases").is_none(), "{json}");
        let weighted = OptimizerReport::of(&densities(vec![4.0]), &[case("default", 2.0)]);
        assert!(weighted.cases.is_some());
    }
}
