//! VTK XML ImageData (`.vti`) for fields on the design grid: cell data (one value per
//! voxel) and point data (one per grid node), ASCII so the file is deterministic and
//! diffable. VTK orders cells and points x fastest, then y, then z — the IR's voxel and
//! node order — so the arrays are written straight through. ParaView opens it.
//!
//! The writer is generic ([`write_fields`]: named arrays of any number of components);
//! what goes in is the caller's choice. `fglc optimize` writes the optimizer's `density`
//! (filtered) and `kind` (0 design, 1 void, 2 solid) ([`write_density`]); `fglc build`
//! adds the lattice's per-voxel cell volume fraction and strut diameter and, with
//! `analyze`, its displacement (point data) and von Mises stresses (cell data). `density`
//! and `kind` come first and are written the same way in both, so those bytes do not
//! depend on what else the file holds.

use crate::ir::{Grid, VoxelKind};
use std::io::{self, Write};

/// Values per line in the ASCII arrays (keeps lines short for editors and diffs).
const PER_LINE: usize = 8;

/// The numbers of one array.
pub enum Values<'a> {
    Float64(&'a [f64]),
    UInt8(Vec<u8>),
}

impl Values<'_> {
    fn len(&self) -> usize {
        match self {
            Values::Float64(v) => v.len(),
            Values::UInt8(v) => v.len(),
        }
    }
}

/// One named array: `components` numbers per voxel or node, interleaved.
pub struct Field<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: Values<'a>,
}

impl<'a> Field<'a> {
    /// A scalar Float64 array.
    pub fn scalar(name: &'a str, values: &'a [f64]) -> Self {
        Field {
            name,
            components: 1,
            values: Values::Float64(values),
        }
    }
}

/// The `kind` array of a grid's voxels: 0 design, 1 void, 2 solid.
pub fn kind_field(kinds: &[VoxelKind]) -> Field<'static> {
    Field {
        name: "kind",
        components: 1,
        values: Values::UInt8(
            kinds
                .iter()
                .map(|k| match k {
                    VoxelKind::Design => 0,
                    VoxelKind::Void => 1,
                    VoxelKind::Solid => 2,
                })
                .collect(),
        ),
    }
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn write_array(out: &mut dyn Write, f: &Field) -> io::Result<()> {
    match &f.values {
        Values::Float64(v) => {
            writeln!(
                out,
                r#"        <DataArray type="Float64" Name="{}" NumberOfComponents="{}" format="ascii">"#,
                f.name, f.components
            )?;
            for chunk in v.chunks(PER_LINE) {
                let line: Vec<String> = chunk.iter().map(|v| format!("{v}")).collect();
                writeln!(out, "          {}", line.join(" "))?;
            }
        }
        Values::UInt8(v) => {
            writeln!(
                out,
                r#"        <DataArray type="UInt8" Name="{}" NumberOfComponents="{}" format="ascii">"#,
                f.name, f.components
            )?;
            for chunk in v.chunks(PER_LINE * 4) {
                let line: Vec<String> = chunk.iter().map(|v| v.to_string()).collect();
                writeln!(out, "          {}", line.join(" "))?;
            }
        }
    }
    writeln!(out, "        </DataArray>")
}

/// Write `points` (per grid node) and `cells` (per voxel) arrays of `grid`. The first
/// cell array is the active scalar.
pub fn write_fields(
    out: &mut dyn Write,
    grid: &Grid,
    points: &[Field],
    cells: &[Field],
) -> io::Result<()> {
    for (list, n, what) in [
        (points, grid.num_nodes(), "nodes"),
        (cells, grid.num_voxels(), "voxels"),
    ] {
        for f in list {
            if f.components == 0 || f.values.len() != n * f.components {
                return Err(invalid(format!(
                    "`{}` has {} values for {n} {what} of {} components",
                    f.name,
                    f.values.len(),
                    f.components
                )));
            }
        }
    }
    let h = grid.voxel;
    let o = grid.node_position(0);
    let extent = format!("0 {} 0 {} 0 {}", grid.nx, grid.ny, grid.nz);
    writeln!(out, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        out,
        r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(
        out,
        r#"  <ImageData WholeExtent="{extent}" Origin="{} {} {}" Spacing="{h} {h} {h}">"#,
        o[0], o[1], o[2]
    )?;
    writeln!(out, r#"    <Piece Extent="{extent}">"#)?;
    if let Some(first) = points.first() {
        let attr = if first.components == 3 {
            "Vectors"
        } else {
            "Scalars"
        };
        writeln!(out, r#"      <PointData {attr}="{}">"#, first.name)?;
        for f in points {
            write_array(out, f)?;
        }
        writeln!(out, "      </PointData>")?;
    }
    match cells.first() {
        Some(first) => writeln!(out, r#"      <CellData Scalars="{}">"#, first.name)?,
        None => writeln!(out, "      <CellData>")?,
    }
    for f in cells {
        write_array(out, f)?;
    }
    writeln!(out, "      </CellData>")?;
    writeln!(out, "    </Piece>")?;
    writeln!(out, "  </ImageData>")?;
    writeln!(out, "</VTKFile>")?;
    Ok(())
}

/// Write the density field of `grid` (one value per voxel) with the voxel kinds.
pub fn write_density(
    out: &mut dyn Write,
    grid: &Grid,
    density: &[f64],
    kinds: &[VoxelKind],
) -> io::Result<()> {
    write_fields(
        out,
        grid,
        &[],
        &[Field::scalar("density", density), kind_field(kinds)],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_are_checked_and_written_in_order() {
        let g = Grid {
            nx: 2,
            ny: 1,
            nz: 1,
            voxel: 0.5,
        };
        let d = [0.25, 1.0];
        let u = vec![0.0; 3 * g.num_nodes()];
        let mut s = Vec::new();
        let disp = Field {
            name: "displacement_mm",
            components: 3,
            values: Values::Float64(&u),
        };
        write_fields(&mut s, &g, &[disp], &[Field::scalar("density", &d)]).expect("writes");
        let text = String::from_utf8(s).expect("utf-8");
        assert!(text.contains(r#"<PointData Vectors="displacement_mm">"#));
        assert!(text.find("<PointData").expect("points") < text.find("<CellData").expect("cells"));
        assert!(text.contains("          0.25 1\n"));
        let bad = [0.0; 3];
        assert!(write_fields(&mut Vec::new(), &g, &[], &[Field::scalar("x", &bad)]).is_err());
    }
}
