//! VTK XML ImageData (`.vti`) for a voxel field: one cell per voxel, cell data `density`
//! (the optimizer's filtered density) and `kind` (0 design, 1 void, 2 solid), ASCII so the
//! file is deterministic and diffable. VTK orders cells x fastest, then y, then z — the
//! IR's voxel order — so the arrays are written straight through. ParaView opens it.

use crate::ir::{Grid, VoxelKind};
use std::io::{self, Write};

/// Values per line in the ASCII arrays (keeps lines short for editors and diffs).
const PER_LINE: usize = 8;

/// Write the density field of `grid` (one value per voxel) with the voxel kinds.
pub fn write_density(
    out: &mut dyn Write,
    grid: &Grid,
    density: &[f64],
    kinds: &[VoxelKind],
) -> io::Result<()> {
    let n = grid.num_voxels();
    if density.len() != n || kinds.len() != n {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} densities and {} kinds for {n} voxels",
                density.len(),
                kinds.len()
            ),
        ));
    }
    let h = grid.voxel;
    let extent = format!("0 {} 0 {} 0 {}", grid.nx, grid.ny, grid.nz);
    writeln!(out, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        out,
        r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(
        out,
        r#"  <ImageData WholeExtent="{extent}" Origin="0 0 0" Spacing="{h} {h} {h}">"#
    )?;
    writeln!(out, r#"    <Piece Extent="{extent}">"#)?;
    writeln!(out, r#"      <CellData Scalars="density">"#)?;
    writeln!(
        out,
        r#"        <DataArray type="Float64" Name="density" NumberOfComponents="1" format="ascii">"#
    )?;
    for chunk in density.chunks(PER_LINE) {
        let line: Vec<String> = chunk.iter().map(|v| format!("{v}")).collect();
        writeln!(out, "          {}", line.join(" "))?;
    }
    writeln!(out, "        </DataArray>")?;
    writeln!(
        out,
        r#"        <DataArray type="UInt8" Name="kind" NumberOfComponents="1" format="ascii">"#
    )?;
    for chunk in kinds.chunks(PER_LINE * 4) {
        let line: Vec<&str> = chunk
            .iter()
            .map(|k| match k {
                VoxelKind::Design => "0",
                VoxelKind::Void => "1",
                VoxelKind::Solid => "2",
            })
            .collect();
        writeln!(out, "          {}", line.join(" "))?;
    }
    writeln!(out, "        </DataArray>")?;
    writeln!(out, "      </CellData>")?;
    writeln!(out, "    </Piece>")?;
    writeln!(out, "  </ImageData>")?;
    writeln!(out, "</VTKFile>")?;
    Ok(())
}
