//! The optimizer's density as a picture (`output.density` beside `output.preview`).

use super::*;
/// Grey of a density (1 black, 0 white: solid is ink, as top3d draws it), sRGB.
pub fn density_grey(rho: f64) -> [u8; 3] {
    let g = (255.0 * (1.0 - rho.clamp(0.0, 1.0))).round() as u8;
    [g, g, g]
}

/// The void voxels' colour in the density picture.
pub const VOID_RGB: [u8; 3] = [150, 190, 230];

/// The optimizer's density as a map: the mean density of each column of design voxels
/// along the grid's thinnest axis (one voxel thick: the density itself), each voxel a
/// square of pixels, void columns in [`VOID_RGB`], with a legend from 0 to 1.
pub fn render_density(grid: &Grid, rho: &[f64], kinds: &[VoxelKind]) -> Image {
    let n = [grid.nx, grid.ny, grid.nz];
    let mut order = [0usize, 1, 2];
    order.sort_by_key(|&k| n[k]);
    let a = order[0];
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    let (r, u) = if n[b] >= n[c] { (b, c) } else { (c, b) };
    let px = (LONG_SIDE as usize / n[r].max(n[u]).max(1)).clamp(1, 48);
    let (pw, ph) = (n[r] * px, n[u] * px);
    let width = (pw + 40).max(SHORT_SIDE as usize) as u32 + LEGEND_W;
    let height = (ph + HEADER_H as usize + 60).max(SHORT_SIDE as usize) as u32;
    let mut img = Image {
        width,
        height,
        rgb: vec![245; width as usize * height as usize * 3],
    };
    let (x0, y0) = (20i64, HEADER_H as i64 + 10);
    for iu in 0..n[u] {
        for ir in 0..n[r] {
            let (mut sum, mut count) = (0.0, 0usize);
            for ia in 0..n[a] {
                let mut ijk = [0usize; 3];
                ijk[a] = ia;
                ijk[r] = ir;
                ijk[u] = iu;
                let v = grid.voxel_index(ijk[0], ijk[1], ijk[2]);
                if kinds.get(v).is_some_and(|k| *k != VoxelKind::Void) {
                    sum += rho.get(v).copied().unwrap_or(0.0);
                    count += 1;
                }
            }
            let colour = if count == 0 {
                VOID_RGB
            } else {
                density_grey(sum / count as f64)
            };
            // Up on the picture is +u.
            let y = y0 + ((n[u] - 1 - iu) * px) as i64;
            img.rect(x0 + (ir * px) as i64, y, px as i64, px as i64, colour);
        }
    }
    let names = ["x", "y", "z"];
    let how = if n[a] > 1 { "mean over" } else { "along" };
    img.text(
        10,
        6,
        &format!(
            "density, {how} {} ({} right, {} up)",
            names[a], names[r], names[u]
        ),
        INK,
    );
    let lx = (pw as i64 + 60).max(SHORT_SIDE as i64 + 20);
    let mut y = HEADER_H as i64 + 10;
    img.text(lx, y, "density", INK);
    y += 30;
    let bar_h = (height as i64 - y - 70).clamp(60, 300);
    img.rect(lx - 1, y - 1, 30, bar_h + 2, INK);
    for row in 0..bar_h {
        let t = 1.0 - row as f64 / (bar_h - 1).max(1) as f64;
        img.rect(lx, y + row, 28, 1, density_grey(t));
    }
    for (f, label) in [(0.0, "0"), (0.5, "0.5"), (1.0, "1")] {
        let ty = y + ((1.0 - f) * (bar_h - 1) as f64).round() as i64;
        img.rect(lx + 28, ty, 6, 2, INK);
        img.text(lx + 40, ty - 7, label, INK);
    }
    y += bar_h + 20;
    img.rect(lx + 4, y + 2, 11, 11, INK);
    img.rect(lx + 5, y + 3, 9, 9, VOID_RGB);
    img.text(lx + 26, y, "void", INK);
    img
}

/// [`render_density`] encoded as PNG.
pub fn write_density_preview(
    grid: &Grid,
    rho: &[f64],
    kinds: &[VoxelKind],
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    encode_png(&render_density(grid, rho, kinds), out)
}
