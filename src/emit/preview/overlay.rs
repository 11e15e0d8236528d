//! What is drawn over the part: the build plate, the support and load marks, the axes,
//! the caption and the legend (after the downsampling, in exact colours).

use super::raster::{text_width, Frame, Screen};
use super::*;
/// The build plate: a rectangle under the part, normal to the build direction, a little
/// larger than the part's footprint. Its four corners, in order.
pub(super) fn plate_corners(lo: V3, hi: V3, up: V3) -> [V3; 4] {
    let a = (0..3)
        .max_by(|&i, &j| up[i].abs().total_cmp(&up[j].abs()))
        .unwrap_or(2);
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    let margin = 0.06 * (hi[b] - lo[b]).max(hi[c] - lo[c]);
    let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let level = if up[a] >= 0.0 {
        lo[a] - 1e-3 * size
    } else {
        hi[a] + 1e-3 * size
    };
    let corner = |sb: f64, sc: f64| {
        let mut p = [0.0; 3];
        p[a] = level;
        p[b] = if sb < 0.0 {
            lo[b] - margin
        } else {
            hi[b] + margin
        };
        p[c] = if sc < 0.0 {
            lo[c] - margin
        } else {
            hi[c] + margin
        };
        p
    };
    [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ]
}

/// A round grid spacing of about a tenth of `span`: 1, 2 or 5 × 10ⁿ.
pub(super) fn grid_step(span: f64) -> f64 {
    let raw = (span / 10.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// The plate: filled, then its grid lines, depth-tested like the part.
pub(super) fn draw_plate(frame: &mut Frame, screen: &Screen, cam: &Camera, corners: [V3; 4]) {
    if dot(
        cam.toward,
        normalize(cross(
            sub(corners[1], corners[0]),
            sub(corners[3], corners[0]),
        )),
    )
    .abs()
        < 1e-3
    {
        return; // edge-on: nothing to see
    }
    let s = corners.map(|p| screen.at(cam, p));
    for tri in [[0, 1, 2], [0, 2, 3]] {
        let flat = |i: usize| Corner {
            s: s[i],
            n: cam.toward,
            albedo: PLATE.map(f64::from),
        };
        rasterize(frame, [flat(tri[0]), flat(tri[1]), flat(tri[2])], None);
    }
    let (u, v) = (sub(corners[1], corners[0]), sub(corners[3], corners[0]));
    let (lu, lv) = (dot(u, u).sqrt(), dot(v, v).sqrt());
    let step = grid_step(lu.max(lv));
    let bias = |p: V3| comb(p, 1.0, cam.toward, 1e-6 * (lu + lv), [0.0; 3], 0.0);
    let lines = |len: f64| (0..=(len / step).floor() as usize).map(move |i| i as f64 * step / len);
    // Lines across v at steps along u, then across u at steps along v.
    for (along, across, len) in [(u, v, lu), (v, u, lv)] {
        for t in lines(len) {
            let a = comb(corners[0], 1.0, along, t, [0.0; 3], 0.0);
            let b = comb(a, 1.0, across, 1.0, [0.0; 3], 0.0);
            frame.line(
                screen.at(cam, bias(a)),
                screen.at(cam, bias(b)),
                2,
                PLATE_LINE,
            );
        }
    }
}

pub(super) fn scale01(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (v - lo) / (hi - lo)
    } else {
        0.5
    }
}

/// At most this many markers of one kind (every k-th node beyond it).
pub(super) const MAX_MARKS: usize = 4000;

pub(super) fn draw_marks(
    img: &mut Image,
    scene: &Scene,
    cam: &Camera,
    to_px: &dyn Fn(V3) -> [f64; 2],
    extent: V3,
) {
    let stride = |n: usize| n.div_ceil(MAX_MARKS).max(1);
    let st = stride(scene.supports.len());
    for p in scene.supports.iter().step_by(st) {
        let [x, y] = to_px(*p);
        let (x, y) = (x.round() as i64, y.round() as i64);
        img.rect(x - 5, y - 5, 11, 11, INK);
        img.rect(x - 4, y - 4, 9, 9, SUPPORT_RGB);
    }
    let size = extent.iter().fold(0.0f64, |a, &b| a.max(b));
    for l in &scene.loads {
        let st = stride(l.nodes.len());
        for p in l.nodes.iter().step_by(st) {
            let [x, y] = to_px(*p);
            img.disc(x, y, 4.5, INK);
            img.disc(x, y, 3.5, LOAD_RGB);
        }
        // One arrow per load, ending at the centroid of its nodes, along its force.
        if l.nodes.is_empty() || dot(l.force, l.force) == 0.0 {
            continue;
        }
        let n = l.nodes.len() as f64;
        let c = l
            .nodes
            .iter()
            .fold([0.0; 3], |a, p| comb(a, 1.0, *p, 1.0 / n, [0.0; 3], 0.0));
        let dir = normalize(l.force);
        let tip = to_px(c);
        let tail = to_px(comb(c, 1.0, dir, -0.18 * size, [0.0; 3], 0.0));
        let (dx, dy) = (tip[0] - tail[0], tip[1] - tail[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 12.0 {
            // Along the line of sight: a ring with a dot (toward the viewer) or a cross.
            img.disc(tip[0], tip[1], 14.0, LOAD_RGB);
            img.disc(tip[0], tip[1], 10.0, [255, 255, 255]);
            if dot(dir, cam.toward) > 0.0 {
                img.disc(tip[0], tip[1], 4.0, LOAD_RGB);
            } else {
                img.line(
                    [tip[0] - 7.0, tip[1] - 7.0],
                    [tip[0] + 7.0, tip[1] + 7.0],
                    3.0,
                    LOAD_RGB,
                );
                img.line(
                    [tip[0] - 7.0, tip[1] + 7.0],
                    [tip[0] + 7.0, tip[1] - 7.0],
                    3.0,
                    LOAD_RGB,
                );
            }
            continue;
        }
        // A fixed on-screen length, so that a short projection still reads as an arrow.
        let (ux, uy) = (dx / len, dy / len);
        let l_px = 90.0;
        let tail = [tip[0] - ux * l_px, tip[1] - uy * l_px];
        let head = 22.0;
        let base = [tip[0] - ux * head, tip[1] - uy * head];
        img.line(tail, base, 5.0, LOAD_RGB);
        img.triangle(
            [
                tip,
                [base[0] - uy * 10.0, base[1] + ux * 10.0],
                [base[0] + uy * 10.0, base[1] - ux * 10.0],
            ],
            LOAD_RGB,
        );
    }
}

/// The axis triad at `origin` (pixels): x, y, z in their colours, labelled.
pub(super) fn draw_axes(img: &mut Image, cam: &Camera, origin: [f64; 2]) {
    let len = 34.0;
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        let e = unit(k);
        let d = [dot(e, cam.right), -dot(e, cam.up)];
        let tip = [origin[0] + len * d[0], origin[1] + len * d[1]];
        let c = AXIS_RGB[k];
        if (d[0] * d[0] + d[1] * d[1]).sqrt() < 0.15 {
            img.disc(origin[0], origin[1], 5.0, c);
        } else {
            img.line(origin, tip, 3.0, c);
        }
        let lx = origin[0] + (len + 10.0) * d[0] - 8.0;
        let ly = origin[1] + (len + 10.0) * d[1] - 8.0;
        img.text(lx.round() as i64, ly.round() as i64, name, c);
    }
}

pub(super) fn draw_caption(img: &mut Image, scene: &Scene, view: View) {
    let text = if scene.name.is_empty() {
        view.describe()
    } else {
        format!("{}: {}", scene.name, view.describe())
    };
    img.text(10, 6, &text, INK);
}

/// The legend's column right of the part: the colour bar with its values, then the
/// markers' meanings.
pub(super) fn draw_legend(img: &mut Image, scene: &Scene, range: Option<(f64, f64)>, part_w: u32) {
    let x0 = part_w as i64 + 14;
    let mut y = HEADER_H as i64 + 10;
    if let (Some(c), Some((lo, hi))) = (&scene.colors, range) {
        img.text(x0, y, c.title, INK);
        y += 20;
        img.text(x0, y, &format!("({})", c.unit), INK);
        y += 28;
        let bar_h = (img.height as i64 - y - 150).clamp(60, 360);
        img.rect(x0 - 1, y - 1, 30, bar_h + 2, INK);
        for r in 0..bar_h {
            let t = if hi > lo {
                1.0 - r as f64 / (bar_h - 1).max(1) as f64
            } else {
                0.5
            };
            img.rect(x0, y + r, 28, 1, palette(t));
        }
        let ticks = if hi > lo { 5 } else { 1 };
        for i in 0..ticks {
            let f = if ticks > 1 {
                i as f64 / (ticks - 1) as f64
            } else {
                0.5
            };
            let v = lo + (hi - lo) * f;
            let ty = y + ((1.0 - f) * (bar_h - 1) as f64).round() as i64;
            img.rect(x0 + 28, ty, 6, 2, INK);
            img.text(x0 + 40, ty - 7, &format!("{v:.3}"), INK);
        }
        y += bar_h + 24;
    }
    if !scene.supports.is_empty() {
        img.rect(x0 + 4, y + 2, 11, 11, INK);
        img.rect(x0 + 5, y + 3, 9, 9, SUPPORT_RGB);
        img.text(x0 + 26, y, "support", INK);
        y += 26;
    }
    if !scene.loads.is_empty() {
        img.line(
            [x0 as f64, (y + 8) as f64],
            [(x0 + 12) as f64, (y + 8) as f64],
            4.0,
            LOAD_RGB,
        );
        img.triangle(
            [
                [(x0 + 20) as f64, (y + 8) as f64],
                [(x0 + 10) as f64, (y + 2) as f64],
                [(x0 + 10) as f64, (y + 14) as f64],
            ],
            LOAD_RGB,
        );
        img.text(x0 + 26, y, "load", INK);
        y += 26;
    }
    let plate =
        [PLATE[0], PLATE[1], PLATE[2]].map(|c| ((c as f64).powf(1.0 / 2.2) * 255.0 + 0.5) as u8);
    img.rect(x0 + 4, y + 2, 11, 11, INK);
    img.rect(x0 + 5, y + 3, 9, 9, plate);
    img.text(x0 + 26, y, "build plate", INK);
    let _ = text_width;
}
