//! `Display` for `ir::Design`: the stable, human-readable text of `fglc ir`.
//!
//! Golden files hold this text, so its layout is part of the test contract: one fact per
//! line, fixed order, numbers with at most 12 significant digits (so that a conversion
//! like `0.1 mm × 3` reads `0.3`), node lists in full (ascending, runs of consecutive
//! indices written `a..=b`), and for grids small enough to read a map of the voxel kinds.

use super::*;
use std::fmt::{self, Write};

/// Grids with at most this many voxels, and at most this many along x, get a voxel map.
const MAP_MAX_VOXELS: usize = 20_000;
const MAP_MAX_NX: usize = 120;

/// A number with at most 12 significant digits and no trailing zeros.
fn num(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let r: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let r = if r == 0.0 { 0.0 } else { r };
    format!("{r}")
}

fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2]))
}

fn opt_mm(x: Option<f64>) -> String {
    x.map_or("none".into(), |v| format!("{} mm", num(v)))
}

fn direction(d: Direction) -> String {
    let s = if d.positive { "+" } else { "-" };
    let a = match d.axis {
        Axis::X => "x",
        Axis::Y => "y",
        Axis::Z => "z",
    };
    format!("{s}{a}")
}

/// Node indices, ascending, with runs of consecutive indices as `a..=b`, wrapped at about
/// 90 columns with `indent`.
fn node_list(nodes: &[usize], indent: &str) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < nodes.len() {
        let mut j = i;
        while j + 1 < nodes.len() && nodes[j + 1] == nodes[j] + 1 {
            j += 1;
        }
        if j > i {
            parts.push(format!("{}..={}", nodes[i], nodes[j]));
        } else {
            parts.push(nodes[i].to_string());
        }
        i = j + 1;
    }
    let mut out = String::new();
    let mut line = String::new();
    for p in parts {
        if !line.is_empty() && indent.len() + line.len() + p.len() + 2 > 90 {
            let _ = writeln!(out, "{indent}{line},");
            line.clear();
        }
        if !line.is_empty() {
            line.push_str(", ");
        }
        line.push_str(&p);
    }
    if !line.is_empty() {
        let _ = writeln!(out, "{indent}{line}");
    }
    out
}

/// The bounding box of a node set in node coordinates `(i, j, k)`.
fn node_bounds(grid: &Grid, nodes: &[usize]) -> String {
    let mut lo = [usize::MAX; 3];
    let mut hi = [0usize; 3];
    for &n in nodes {
        let (i, j, k) = grid.node_ijk(n);
        for (a, c) in [i, j, k].into_iter().enumerate() {
            lo[a] = lo[a].min(c);
            hi[a] = hi[a].max(c);
        }
    }
    if nodes.is_empty() {
        return "none".into();
    }
    format!(
        "i {}..={}, j {}..={}, k {}..={}",
        lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
    )
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// A load's nodes grouped by their share (ascending), each group with its share of the
/// total as a reduced fraction, the force on each of its nodes and its node list.
fn write_shares(f: &mut fmt::Formatter<'_>, l: &Load) -> fmt::Result {
    let total = l.total_weight();
    let forces: Vec<(usize, [f64; 3])> = l.node_forces().collect();
    let mut weights: Vec<f64> = l.weights.clone();
    weights.sort_by(f64::total_cmp);
    weights.dedup();
    for w in weights {
        let nodes: Vec<usize> = l
            .nodes
            .iter()
            .zip(&l.weights)
            .filter(|(_, x)| **x == w)
            .map(|(n, _)| *n)
            .collect();
        let per = forces
            .iter()
            .zip(&l.weights)
            .find(|(_, x)| **x == w)
            .map_or([0.0; 3], |(p, _)| p.1);
        let (a, b) = (w as u64, total as u64);
        let d = gcd(a, b).max(1);
        writeln!(
            f,
            "  share {}/{} = {} N on {} node{}:",
            a / d,
            b / d,
            vec3(per),
            nodes.len(),
            if nodes.len() == 1 { "" } else { "s" }
        )?;
        f.write_str(&node_list(&nodes, "    "))?;
    }
    Ok(())
}

impl fmt::Display for Design {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write_grid(f)?;
        self.write_part(f)?;
        self.write_boundary(f)?;
        self.write_settings(f)
    }
}

impl Design {
    /// The name, the grid, the voxel counts and (for small grids) the voxel map.
    fn write_grid(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let g = &self.grid;
        writeln!(f, "design {}", self.name)?;
        writeln!(
            f,
            "grid {} x {} x {} voxels of {} mm; box {} mm; {} nodes",
            g.nx,
            g.ny,
            g.nz,
            num(g.voxel),
            vec3(g.size()),
            g.num_nodes()
        )?;
        let count = |k: VoxelKind| self.voxels.iter().filter(|v| **v == k).count();
        writeln!(
            f,
            "voxels {}: design {}, solid {}, void {}",
            self.voxels.len(),
            count(VoxelKind::Design),
            count(VoxelKind::Solid),
            count(VoxelKind::Void)
        )?;
        if g.num_voxels() <= MAP_MAX_VOXELS && g.nx <= MAP_MAX_NX {
            writeln!(
                f,
                "voxel map (`.` design, `#` solid, ` ` void; one block per z layer, y up):"
            )?;
            for k in 0..g.nz {
                writeln!(f, "  z layer {k}:")?;
                for j in (0..g.ny).rev() {
                    let mut row = String::with_capacity(g.nx + 4);
                    row.push_str("    |");
                    for i in 0..g.nx {
                        row.push(match self.voxels[g.voxel_index(i, j, k)] {
                            VoxelKind::Design => '.',
                            VoxelKind::Solid => '#',
                            VoxelKind::Void => ' ',
                        });
                    }
                    row.push('|');
                    writeln!(f, "{row}")?;
                }
            }
        } else {
            writeln!(
                f,
                "voxel map: omitted (more than {MAP_MAX_VOXELS} voxels or {MAP_MAX_NX} along x)"
            )?;
        }
        Ok(())
    }

    /// The origin and the part's exact geometry, when there is either (box-domain specs
    /// without them print nothing here, so their text is unchanged).
    fn write_part(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.origin != [0.0; 3] || self.part.is_some() {
            writeln!(f, "origin {} mm", vec3(self.origin))?;
        }
        let Some(p) = &self.part else {
            return Ok(());
        };
        let file = |b: &BodyFile| {
            let [lo, hi] = b.mesh.bbox().unwrap_or([[0.0; 3]; 2]);
            format!(
                "mesh {:?}: {} triangles, {} vertices, volume {} mm3, bbox {} to {} mm (grid frame)",
                b.file,
                b.mesh.triangles.len(),
                b.mesh.positions.len(),
                num(b.mesh.signed_volume()),
                vec3(lo),
                vec3(hi)
            )
        };
        match &p.body {
            Some(b) => writeln!(f, "body: {}", file(b))?,
            None => writeln!(f, "body: the grid box")?,
        }
        let shape = |s: &RegionShape| match s {
            RegionShape::Box { lo, hi } => format!("box {} to {} mm", vec3(*lo), vec3(*hi)),
            RegionShape::Cylinder { a, b, r } => {
                format!(
                    "cylinder {} to {} mm, radius {} mm",
                    vec3(*a),
                    vec3(*b),
                    num(*r)
                )
            }
            RegionShape::Mesh(b) => file(b),
        };
        for (what, list) in [("void", &p.voids), ("solid", &p.solids)] {
            for (i, s) in list.iter().enumerate() {
                writeln!(f, "{what} region {i}: {}", shape(s))?;
            }
        }
        Ok(())
    }

    /// The material, the supports and the loads.
    fn write_boundary(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let g = &self.grid;
        writeln!(
            f,
            "material: youngs_modulus {} MPa, poisson_ratio {}",
            num(self.material.youngs_modulus),
            num(self.material.poisson_ratio)
        )?;
        for s in &self.supports {
            let axes: Vec<&str> = ["x", "y", "z"]
                .iter()
                .zip(s.fix)
                .filter(|(_, b)| *b)
                .map(|(a, _)| *a)
                .collect();
            writeln!(
                f,
                "support {}: {} nodes ({}), fix {}",
                s.name,
                s.nodes.len(),
                node_bounds(g, &s.nodes),
                axes.join(" ")
            )?;
            f.write_str(&node_list(&s.nodes, "    "))?;
        }
        for l in &self.loads {
            let case = self.cases.get(l.case).map_or("?", |c| c.name.as_str());
            writeln!(
                f,
                "load {}: {} nodes ({}), total force {} N, case {}",
                l.name,
                l.nodes.len(),
                node_bounds(g, &l.nodes),
                vec3(l.force),
                case
            )?;
            write_shares(f, l)?;
        }
        for c in &self.cases {
            let loads: Vec<&str> = self
                .loads
                .iter()
                .enumerate()
                .filter(|(_, l)| self.cases.get(l.case) == Some(c))
                .map(|(_, l)| l.name.as_str())
                .collect();
            writeln!(
                f,
                "case {}: weight {}, loads {}",
                c.name,
                num(c.weight),
                loads.join(" ")
            )?;
        }
        Ok(())
    }

    /// The optimizer, lattice, DFAM, analysis and output settings.
    fn write_settings(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.optimize {
            Some(o) => writeln!(
                f,
                "optimize: volume_fraction {}, penalty {}, filter_radius {} mm, max_iterations {}, tolerance {}, move_limit {}",
                num(o.target_density),
                num(o.penalty),
                num(o.filter_radius),
                o.max_iterations,
                num(o.tolerance),
                num(o.move_limit)
            )?,
            None => writeln!(f, "optimize: none")?,
        }
        let l = &self.lattice;
        let grading = match l.grading {
            Grading::Density { min, max } => format!("density(min {}, max {})", num(min), num(max)),
            Grading::Uniform(x) => format!("uniform({})", num(x)),
        };
        writeln!(
            f,
            "lattice: cell {}, cell_size {} voxel ({} mm), grading {}, sides {}, tolerance {} mm, trim {}",
            l.cell.name(),
            l.cell_size,
            num(l.cell_edge(self.grid.voxel)),
            grading,
            l.sides,
            num(l.tolerance),
            match l.trim {
                Trim::Boundary => "boundary",
                Trim::None => "none",
            }
        )?;
        if let Some(t) = l.skin {
            writeln!(f, "lattice skin: {} mm", num(t))?;
        }
        let d = &self.dfam;
        writeln!(
            f,
            "dfam: min_strut_diameter {}, max_strut_diameter {}, self_supporting_angle {}, build_direction {}, min_pore {}, build_volume {}, drainable {}",
            opt_mm(d.min_strut_diameter),
            opt_mm(d.max_strut_diameter),
            d.self_supporting_angle.map_or("none".into(), |a| format!(
                "{} rad ({} deg)",
                num(a),
                num(a.to_degrees())
            )),
            direction(d.build_direction),
            opt_mm(d.min_pore),
            d.build_volume.map_or("none".into(), |b| format!("{} mm", vec3(b))),
            d.drainable
        )?;
        match &self.analyze {
            Some(a) => {
                let cmp: Vec<&str> = a
                    .compare
                    .iter()
                    .map(|c| match c {
                        Compare::Uniform => "uniform",
                        Compare::OptimizedUniform => "optimized_uniform",
                    })
                    .collect();
                writeln!(
                    f,
                    "analyze: compare [{}], resolution {} mm",
                    cmp.join(", "),
                    num(a.resolution)
                )?
            }
            None => writeln!(f, "analyze: none")?,
        }
        let o = &self.output;
        let fmt_name = o.mesh_format.extension();
        let path = |p: &std::path::Path| format!("{:?}", p.display().to_string());
        writeln!(
            f,
            "output: mesh {} ({fmt_name}), report {}, preview {}, skeleton {}, density {}",
            path(&o.mesh),
            path(&o.report),
            o.preview.as_deref().map_or("none".into(), path),
            o.skeleton.as_deref().map_or("none".into(), path),
            o.density.as_deref().map_or("none".into(), path)
        )
    }
}
