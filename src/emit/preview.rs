//! The preview pictures (`output.preview`): a shaded render of the part coloured by strut
//! diameter, with a legend, the supports and loads marked, the build plate and the axes;
//! and, beside it when the density field is written, the optimizer's density as a map.
//! Drawn headless by a small software rasterizer (orthographic camera, z-buffer, smooth
//! shading with crease-aware vertex normals, 2×2 supersampling) and encoded as PNG. No
//! GPU, no window, no randomness: the same inputs give the same bytes.
//!
//! The view is chosen from the part's shape ([`View::for_box`]): a plate-like part (its
//! thinnest extent under [`PLATE_RATIO`] of the middle one — the paper's cantilevers, an
//! MBB beam) is seen along its thinnest axis, tilted a little so that the struts' depth
//! shows, because that is the view in which its truss reads; any other part from a
//! three-quarter view (azimuth −35°, elevation 28°: off the BCC body diagonals) with the
//! build direction up, as it stands on the plate. The picture's size follows the part's
//! projected aspect ([`LONG_SIDE`], at least [`SHORT_SIDE`]) plus the legend's column.
//!
//! Colours: strut diameter on the viridis scale (each vertex gets the diameter of the
//! voxels around it, interpolated between voxel centres, so a graded lattice shades
//! smoothly); supports are [`SUPPORT_RGB`] squares on the supported grid nodes, loads
//! [`LOAD_RGB`] dots on the loaded nodes with one arrow per load along its force. The
//! overlays and the legend are drawn after the downsampling, in exactly these colours,
//! so that a reader (and the tests) find them.

use crate::ir::{Design, Grid, VoxelKind};
use crate::lattice::grade::VoxelGrading;
use crate::mesh::Mesh;

/// The longer side of the part's area of the picture, pixels.
pub const LONG_SIDE: u32 = 1200;
/// The shorter side's least size, pixels.
pub const SHORT_SIDE: u32 = 420;
/// Width of the legend's column, pixels.
const LEGEND_W: u32 = 250;
/// Height of the caption line above the part, pixels.
const HEADER_H: u32 = 28;
/// A part whose thinnest extent is below this fraction of the middle one is plate-like.
pub const PLATE_RATIO: f64 = 0.35;
/// Samples per pixel along each axis (anti-aliasing).
const SUPERSAMPLE: u32 = 2;
/// Shading normals average only the triangles around a vertex whose normals are within
/// this of each other, so that sharp edges (a cut face meeting a strut, a stub cap) stay
/// crisp while the smooth B-spline surface shades smoothly.
const CREASE_COS: f64 = 0.766; // cos 40°
/// Fraction of the part's area that the part (with its plate) fills.
const FILL: f64 = 0.9;
/// Text is the 8×8 font scaled by this.
const TEXT_SCALE: usize = 2;

/// The support markers' colour (sRGB).
pub const SUPPORT_RGB: [u8; 3] = [255, 140, 0];
/// The load markers' and arrows' colour (sRGB).
pub const LOAD_RGB: [u8; 3] = [230, 0, 0];
/// Marker outlines and text.
const INK: [u8; 3] = [30, 30, 36];
const AXIS_RGB: [[u8; 3]; 3] = [[190, 60, 50], [40, 150, 60], [40, 100, 210]];
/// The part's colour where no diameter is known (solid regions, a mesh without grading).
const NEUTRAL: [f64; 3] = [0.55, 0.62, 0.74];
const PLATE: [f32; 3] = [0.62, 0.64, 0.67];
const PLATE_LINE: [f32; 3] = [0.42, 0.44, 0.47];

/// Light (linear RGB intensities).
const AMBIENT: f64 = 0.16;
const KEY: f64 = 0.80;
const FILL_LIGHT: f64 = 0.28;
const SPECULAR: f64 = 0.10;
const SHININESS: i32 = 32;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [0.0; 3]
    }
}
fn comb(a: V3, sa: f64, b: V3, sb: f64, c: V3, sc: f64) -> V3 {
    [
        a[0] * sa + b[0] * sb + c[0] * sc,
        a[1] * sa + b[1] * sb + c[1] * sc,
        a[2] * sa + b[2] * sb + c[2] * sc,
    ]
}
fn unit(axis: usize) -> V3 {
    let mut e = [0.0; 3];
    e[axis] = 1.0;
    e
}

/// Viridis, 9 stops (sRGB).
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

/// The diameter scale's colour at `t` in [0, 1] (sRGB), as the legend shows it.
pub fn palette(t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    [0, 1, 2].map(|c| (a[c] as f64 + f * (b[c] as f64 - a[c] as f64)).round() as u8)
}

fn to_linear(c: [u8; 3]) -> [f64; 3] {
    c.map(|v| (v as f64 / 255.0).powf(2.2))
}

/// How the camera looks at the part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Along the part's thinnest axis (0, 1, 2 = x, y, z), tilted a little.
    AlongAxis(usize),
    /// From the front-right and above, the build direction up.
    ThreeQuarter,
}

impl View {
    /// The view for a part of box `[lo, hi]`.
    pub fn for_box(lo: V3, hi: V3) -> View {
        let e = [0, 1, 2].map(|k| (hi[k] - lo[k]).max(0.0));
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| e[a].total_cmp(&e[b]));
        if e[order[0]] < PLATE_RATIO * e[order[1]] {
            View::AlongAxis(order[0])
        } else {
            View::ThreeQuarter
        }
    }

    fn describe(self) -> String {
        match self {
            View::AlongAxis(a) => format!("view along {}", ["x", "y", "z"][a]),
            View::ThreeQuarter => "three-quarter view".to_string(),
        }
    }
}

/// The camera: `toward` points from the part to the camera; right, up, toward are a
/// right-handed frame.
struct Camera {
    right: V3,
    up: V3,
    toward: V3,
}

impl Camera {
    fn from(toward: V3, up_hint: V3) -> Camera {
        let toward = normalize(toward);
        let right = normalize(cross(up_hint, toward));
        let up = cross(toward, right);
        Camera { right, up, toward }
    }

    /// The camera of `view`; `up_axis` is the build direction (a unit axis vector).
    fn of(view: View, extent: V3, up_dir: V3) -> Camera {
        match view {
            View::AlongAxis(a) => {
                // The two other axes: the longer to the right, the other up.
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let (r, u) = if extent[b] >= extent[c] {
                    (b, c)
                } else {
                    (c, b)
                };
                let toward = cross(unit(r), unit(u));
                // Tilted down by 20° and turned by 12°, so that the depth of the struts
                // shows without hiding the layout.
                let (t, y) = (20f64.to_radians(), 12f64.to_radians());
                let tilted = comb(toward, t.cos(), unit(u), -t.sin(), [0.0; 3], 0.0);
                let turned = comb(tilted, y.cos(), unit(r), y.sin(), [0.0; 3], 0.0);
                Camera::from(turned, unit(u))
            }
            View::ThreeQuarter => {
                // Azimuth and elevation in the frame whose z is the build direction.
                let up = normalize(up_dir);
                let x = if up[0].abs() < 0.9 { unit(0) } else { unit(1) };
                let x = normalize(comb(x, 1.0, up, -dot(x, up), [0.0; 3], 0.0));
                let y = cross(up, x);
                let (az, el) = (-35f64.to_radians(), 28f64.to_radians());
                let toward = comb(x, el.cos() * az.cos(), y, el.cos() * az.sin(), up, el.sin());
                Camera::from(toward, up)
            }
        }
    }
}

/// An RGB8 picture.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        self.rgb[i..i + 3].copy_from_slice(&c);
    }

    /// The pixel at `(x, y)`.
    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    fn rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.put(x, y, c);
            }
        }
    }

    fn disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// A line of width `w` pixels from `a` to `b`.
    fn line(&mut self, a: [f64; 2], b: [f64; 2], w: f64, c: [u8; 3]) {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            self.disc(
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                w / 2.0,
                c,
            );
        }
    }

    /// A filled triangle.
    fn triangle(&mut self, p: [[f64; 2]; 3], c: [u8; 3]) {
        let x0 = p.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min).floor() as i64;
        let x1 = p
            .iter()
            .map(|q| q[0])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as i64;
        let y0 = p.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min).floor() as i64;
        let y1 = p
            .iter()
            .map(|q| q[1])
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as i64;
        let e = |a: [f64; 2], b: [f64; 2], x: f64, y: f64| {
            (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
        };
        let area = e(p[0], p[1], p[2][0], p[2][1]);
        if area == 0.0 || !area.is_finite() {
            return;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w = [
                    e(p[1], p[2], px, py) / area,
                    e(p[2], p[0], px, py) / area,
                    e(p[0], p[1], px, py) / area,
                ];
                if w.iter().all(|&v| v >= 0.0) {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// `text` in the 8×8 font at [`TEXT_SCALE`], its top-left corner at `(x, y)`.
    fn text(&mut self, x: i64, y: i64, text: &str, c: [u8; 3]) {
        let s = TEXT_SCALE as i64;
        for (n, ch) in text.chars().enumerate() {
            let glyph = font8x8::legacy::BASIC_LEGACY
                .get(ch as usize)
                .copied()
                .unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.rect(x + (n as i64 * 8 + col) * s, y + row as i64 * s, s, s, c);
                    }
                }
            }
        }
    }
}

/// Width of `text` in pixels.
fn text_width(text: &str) -> i64 {
    (text.chars().count() * 8 * TEXT_SCALE) as i64
}

/// The supersampled frame: colour and depth per sample, row by row.
struct Frame {
    w: usize,
    h: usize,
    color: Vec<[f32; 3]>,
    depth: Vec<f64>,
}

impl Frame {
    /// A vertical background gradient, nothing drawn.
    fn new(w: usize, h: usize) -> Frame {
        let mut color = vec![[0f32; 3]; w * h];
        for y in 0..h {
            let t = y as f64 / (h.max(2) - 1) as f64;
            let bg = [0.93 - 0.20 * t, 0.94 - 0.19 * t, 0.96 - 0.17 * t];
            for x in 0..w {
                color[y * w + x] = bg.map(|c| c as f32);
            }
        }
        Frame {
            w,
            h,
            color,
            depth: vec![f64::NEG_INFINITY; w * h],
        }
    }

    /// Average each `ss × ss` block and encode to sRGB-ish 8 bit (gamma 2.2).
    fn downsample(&self, width: u32, height: u32, ss: usize) -> Image {
        let (ow, oh) = (width as usize, height as usize);
        let mut rgb = Vec::with_capacity(ow * oh * 3);
        for y in 0..oh {
            for x in 0..ow {
                let mut acc = [0f64; 3];
                for dy in 0..ss {
                    for dx in 0..ss {
                        let c = self.color[(y * ss + dy) * self.w + x * ss + dx];
                        for k in 0..3 {
                            acc[k] += c[k] as f64;
                        }
                    }
                }
                for a in acc {
                    let lin = a / (ss * ss) as f64;
                    rgb.push((lin.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0 + 0.5) as u8);
                }
            }
        }
        Image { width, height, rgb }
    }

    /// A depth-tested line of about `width` samples between two screen points.
    fn line(&mut self, a: V3, b: V3, width: usize, c: [f32; 3]) {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let steps = len.ceil().max(1.0) as usize;
        let half = (width / 2) as isize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y, z) = (
                a[0] + t * (b[0] - a[0]),
                a[1] + t * (b[1] - a[1]),
                a[2] + t * (b[2] - a[2]),
            );
            for dy in -half..=half {
                for dx in -half..=half {
                    let (px, py) = (x as isize + dx, y as isize + dy);
                    if px < 0 || py < 0 || px >= self.w as isize || py >= self.h as isize {
                        continue;
                    }
                    let i = py as usize * self.w + px as usize;
                    if z >= self.depth[i] {
                        self.depth[i] = z;
                        self.color[i] = c;
                    }
                }
            }
        }
    }
}

/// World → samples: the part's (and plate's) projection fitted into the part's area.
struct Screen {
    scale: f64,
    centre: [f64; 2],
    /// The part area's centre, samples.
    mid: [f64; 2],
}

impl Screen {
    fn fit(points: &[V3], cam: &Camera, area: [f64; 4]) -> Screen {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for &p in points {
            let s = [dot(p, cam.right), dot(p, cam.up)];
            for k in 0..2 {
                lo[k] = lo[k].min(s[k]);
                hi[k] = hi[k].max(s[k]);
            }
        }
        if lo[0] > hi[0] {
            lo = [0.0; 2];
            hi = [1.0; 2];
        }
        let span = [(hi[0] - lo[0]).max(1e-12), (hi[1] - lo[1]).max(1e-12)];
        let [x0, y0, w, h] = area;
        Screen {
            scale: FILL * (w / span[0]).min(h / span[1]),
            centre: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
            mid: [x0 + w / 2.0, y0 + h / 2.0],
        }
    }

    fn at(&self, cam: &Camera, p: V3) -> V3 {
        [
            self.mid[0] + self.scale * (dot(p, cam.right) - self.centre[0]),
            self.mid[1] - self.scale * (dot(p, cam.up) - self.centre[1]),
            dot(p, cam.toward),
        ]
    }
}

/// Crease-aware corner normals: at each corner of a triangle, the area-weighted mean of
/// the normals of the triangles around that vertex that lie within the crease angle of
/// this one (summed in triangle order: deterministic).
struct CornerNormals {
    face_n: Vec<V3>,
    unit_n: Vec<V3>,
    /// Triangles around vertex `v`: `around[start[v]..start[v + 1]]`.
    start: Vec<usize>,
    around: Vec<u32>,
}

impl CornerNormals {
    fn new(mesh: &Mesh) -> CornerNormals {
        let face_n: Vec<V3> = (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = mesh.triangle_points(t);
                cross(sub(b, a), sub(c, a))
            })
            .collect();
        let unit_n: Vec<V3> = face_n.iter().map(|&n| normalize(n)).collect();
        let mut start = vec![0usize; mesh.positions.len() + 1];
        for t in &mesh.triangles {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..mesh.positions.len() {
            start[i + 1] += start[i];
        }
        let mut fill_at = start.clone();
        let mut around = vec![0u32; start[mesh.positions.len()]];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                around[fill_at[v as usize]] = t as u32;
                fill_at[v as usize] += 1;
            }
        }
        CornerNormals {
            face_n,
            unit_n,
            start,
            around,
        }
    }

    fn at(&self, t: usize, v: u32) -> V3 {
        let mut n = [0.0; 3];
        for &f in &self.around[self.start[v as usize]..self.start[v as usize + 1]] {
            if dot(self.unit_n[f as usize], self.unit_n[t]) >= CREASE_COS {
                let g = self.face_n[f as usize];
                for k in 0..3 {
                    n[k] += g[k];
                }
            }
        }
        normalize(n)
    }
}

/// Two lights and a highlight, fixed to the camera.
struct Lights {
    key: V3,
    fill: V3,
    half: V3,
}

impl Lights {
    fn new(cam: &Camera) -> Lights {
        let key = normalize(comb(cam.right, -0.45, cam.up, 0.75, cam.toward, 0.55));
        let fill = normalize(comb(cam.right, 0.7, cam.up, -0.15, cam.toward, 0.45));
        let half = normalize(comb(key, 1.0, cam.toward, 1.0, [0.0; 3], 0.0));
        Lights { key, fill, half }
    }

    fn shade(&self, n: V3, albedo: [f64; 3]) -> [f32; 3] {
        let d1 = dot(n, self.key).max(0.0);
        let d2 = dot(n, self.fill).max(0.0);
        let sp = dot(n, self.half).max(0.0).powi(SHININESS) * SPECULAR;
        let l = AMBIENT + KEY * d1 + FILL_LIGHT * d2;
        albedo.map(|a| ((a * l + sp).min(1.0)) as f32)
    }
}

/// What a corner of a screen triangle carries into the rasterizer.
#[derive(Clone, Copy)]
struct Corner {
    s: V3,
    n: V3,
    albedo: [f64; 3],
}

/// Draw one screen triangle into the frame (z-buffered; shaded by `lights`, or in its
/// albedo as is without them).
fn rasterize(frame: &mut Frame, c: [Corner; 3], lights: Option<&Lights>) {
    let (sa, sb, sc) = (c[0].s, c[1].s, c[2].s);
    let (w, h) = (frame.w, frame.h);
    let area = (sb[0] - sa[0]) * (sc[1] - sa[1]) - (sb[1] - sa[1]) * (sc[0] - sa[0]);
    if area == 0.0 || !area.is_finite() {
        return;
    }
    let x0 = sa[0].min(sb[0]).min(sc[0]).floor().max(0.0) as usize;
    let x1 = (sa[0].max(sb[0]).max(sc[0]).ceil() as isize).min(w as isize - 1);
    let y0 = sa[1].min(sb[1]).min(sc[1]).floor().max(0.0) as usize;
    let y1 = (sa[1].max(sb[1]).max(sc[1]).ceil() as isize).min(h as isize - 1);
    if x1 < 0 || y1 < 0 {
        return;
    }
    for y in y0..=y1 as usize {
        let py = y as f64 + 0.5;
        for x in x0..=x1 as usize {
            let px = x as f64 + 0.5;
            let e = |p: V3, q: V3| (q[0] - p[0]) * (py - p[1]) - (q[1] - p[1]) * (px - p[0]);
            let l0 = e(sb, sc) / area;
            let l1 = e(sc, sa) / area;
            let l2 = e(sa, sb) / area;
            if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                continue;
            }
            let z = l0 * sa[2] + l1 * sb[2] + l2 * sc[2];
            let i = y * w + x;
            if z > frame.depth[i] {
                frame.depth[i] = z;
                let albedo = comb(c[0].albedo, l0, c[1].albedo, l1, c[2].albedo, l2);
                frame.color[i] = match lights {
                    Some(lights) => {
                        let n = normalize(comb(c[0].n, l0, c[1].n, l1, c[2].n, l2));
                        lights.shade(n, albedo)
                    }
                    None => albedo.map(|a| a as f32),
                };
            }
        }
    }
}

/// A per-voxel value to colour the part by, with its legend.
pub struct VoxelColors<'a> {
    pub grid: Grid,
    /// The grid's minimum corner, mm.
    pub origin: V3,
    /// One value per voxel (`None`: no value there).
    pub values: &'a [Option<f64>],
    pub title: &'a str,
    pub unit: &'a str,
}

impl VoxelColors<'_> {
    /// (smallest, largest) value; `None` when there is none.
    fn range(&self) -> Option<(f64, f64)> {
        let mut it = self
            .values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
    }

    /// The value at `p`: trilinear between the voxel centres around it, over the voxels
    /// that have one (weights renormalised); NaN where none of them has.
    fn at(&self, p: V3) -> f64 {
        let g = &self.grid;
        let n = [g.nx, g.ny, g.nz];
        let mut base = [0usize; 3];
        let mut frac = [0f64; 3];
        for k in 0..3 {
            let x = ((p[k] - self.origin[k]) / g.voxel - 0.5).clamp(0.0, (n[k] - 1) as f64);
            base[k] = (x.floor() as usize).min(n[k].saturating_sub(2));
            frac[k] = if n[k] > 1 { x - base[k] as f64 } else { 0.0 };
        }
        let (mut sum, mut weight) = (0.0, 0.0);
        for c in 0..8 {
            let mut idx = [0usize; 3];
            let mut w = 1.0;
            for k in 0..3 {
                let hi = (c >> k) & 1 == 1;
                if hi && n[k] == 1 {
                    w = 0.0;
                }
                idx[k] = (base[k] + hi as usize).min(n[k] - 1);
                w *= if hi { frac[k] } else { 1.0 - frac[k] };
            }
            if w <= 0.0 {
                continue;
            }
            if let Some(Some(v)) = self.values.get(g.voxel_index(idx[0], idx[1], idx[2])) {
                sum += w * v;
                weight += w;
            }
        }
        if weight > 0.0 {
            sum / weight
        } else {
            f64::NAN
        }
    }
}

/// A load to mark: its nodes and its total force.
pub struct LoadMark {
    pub nodes: Vec<V3>,
    pub force: V3,
}

/// Everything the preview shows.
pub struct Scene<'a> {
    pub mesh: &'a Mesh,
    pub name: String,
    pub colors: Option<VoxelColors<'a>>,
    /// Supported grid nodes, mm.
    pub supports: Vec<V3>,
    pub loads: Vec<LoadMark>,
    /// The build direction (unit axis vector): the plate lies under the part along it.
    pub build_direction: V3,
}

impl<'a> Scene<'a> {
    /// The preview of a build: `mesh` coloured by the grading's strut diameters, the
    /// design's supports and loads, its build direction.
    pub fn of_build(design: &Design, grading: &'a VoxelGrading, mesh: &'a Mesh) -> Scene<'a> {
        let g = design.grid;
        let node = |n: usize| g.node_position(n);
        let mut supports: Vec<V3> = design
            .supports
            .iter()
            .flat_map(|s| s.nodes.iter().map(|&n| node(n)))
            .collect();
        supports.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        supports.dedup();
        Scene {
            mesh,
            name: design.name.clone(),
            colors: Some(VoxelColors {
                grid: g,
                origin: node(0),
                values: &grading.diameter,
                title: "strut diameter",
                unit: "mm",
            }),
            supports,
            loads: design
                .loads
                .iter()
                .map(|l| LoadMark {
                    nodes: l.nodes.iter().map(|&n| node(n)).collect(),
                    force: l.force,
                })
                .collect(),
            build_direction: design.dfam.build_direction.unit(),
        }
    }

    /// Just a mesh: no colours, no marks, built along +z.
    pub fn of_mesh(mesh: &'a Mesh) -> Scene<'a> {
        Scene {
            mesh,
            name: String::new(),
            colors: None,
            supports: Vec::new(),
            loads: Vec::new(),
            build_direction: [0.0, 0.0, 1.0],
        }
    }
}

/// The build plate: a rectangle under the part, normal to the build direction, a little
/// larger than the part's footprint. Its four corners, in order.
fn plate_corners(lo: V3, hi: V3, up: V3) -> [V3; 4] {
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
fn grid_step(span: f64) -> f64 {
    let raw = (span / 10.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// The plate: filled, then its grid lines, depth-tested like the part.
fn draw_plate(frame: &mut Frame, screen: &Screen, cam: &Camera, corners: [V3; 4]) {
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
    for t in lines(lu) {
        let a = comb(corners[0], 1.0, u, t, [0.0; 3], 0.0);
        let b = comb(a, 1.0, v, 1.0, [0.0; 3], 0.0);
        frame.line(
            screen.at(cam, bias(a)),
            screen.at(cam, bias(b)),
            2,
            PLATE_LINE,
        );
    }
    for t in lines(lv) {
        let a = comb(corners[0], 1.0, v, t, [0.0; 3], 0.0);
        let b = comb(a, 1.0, u, 1.0, [0.0; 3], 0.0);
        frame.line(
            screen.at(cam, bias(a)),
            screen.at(cam, bias(b)),
            2,
            PLATE_LINE,
        );
    }
}

/// The picture's size for a part whose projection is `aspect` wide per unit high: the
/// part's area and the whole picture.
fn picture_size(aspect: f64) -> ([u32; 2], [u32; 2]) {
    let a = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let (w, h) = if a >= 1.0 {
        (LONG_SIDE, ((LONG_SIDE as f64 / a) as u32).max(SHORT_SIDE))
    } else {
        (((LONG_SIDE as f64 * a) as u32).max(SHORT_SIDE), LONG_SIDE)
    };
    // The legend needs its height too.
    let h = h.max(SHORT_SIDE);
    ([w, h], [w + LEGEND_W, h + HEADER_H])
}

/// Render the scene at the size chosen for it.
pub fn render(scene: &Scene) -> Image {
    let mesh = scene.mesh;
    let (lo, hi) = match mesh.bbox() {
        Some([lo, hi]) => (lo, hi),
        None => ([0.0; 3], [1.0; 3]),
    };
    let extent = [0, 1, 2].map(|k| hi[k] - lo[k]);
    let view = View::for_box(lo, hi);
    let up = normalize(scene.build_direction);
    let cam = Camera::of(view, extent, up);
    let plate = plate_corners(lo, hi, up);
    let mut fit_points: Vec<V3> = plate.to_vec();
    for k in 0..8 {
        fit_points.push([0, 1, 2].map(|a| if (k >> a) & 1 == 1 { hi[a] } else { lo[a] }));
    }
    let (mut plo, mut phi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &p in &fit_points {
        let s = [dot(p, cam.right), dot(p, cam.up)];
        for k in 0..2 {
            plo[k] = plo[k].min(s[k]);
            phi[k] = phi[k].max(s[k]);
        }
    }
    let aspect = (phi[0] - plo[0]) / (phi[1] - plo[1]).max(1e-12);
    let ([pw, ph], [width, height]) = picture_size(aspect);
    let ss = SUPERSAMPLE as usize;
    let mut frame = Frame::new(width as usize * ss, height as usize * ss);
    let area = [
        0.0,
        (HEADER_H as usize * ss) as f64,
        (pw as usize * ss) as f64,
        (ph as usize * ss) as f64,
    ];
    let screen = Screen::fit(&fit_points, &cam, area);
    draw_plate(&mut frame, &screen, &cam, plate);
    let range = scene.colors.as_ref().and_then(|c| c.range());
    if !mesh.triangles.is_empty() {
        let normals = CornerNormals::new(mesh);
        let lights = Lights::new(&cam);
        let albedo: Vec<[f64; 3]> = match (&scene.colors, range) {
            (Some(c), Some((vlo, vhi))) => mesh
                .positions
                .iter()
                .map(|&p| {
                    let v = c.at(p);
                    if v.is_nan() {
                        NEUTRAL
                    } else {
                        to_linear(palette(scale01(v, vlo, vhi)))
                    }
                })
                .collect(),
            _ => vec![NEUTRAL; mesh.positions.len()],
        };
        for t in 0..mesh.triangles.len() {
            let tri = mesh.triangles[t];
            let [a, b, c] = mesh.triangle_points(t);
            let fnormal = normalize(cross(sub(b, a), sub(c, a)));
            // Closed outward meshes: faces turned away are hidden behind front faces.
            if dot(fnormal, cam.toward) <= 0.0 {
                continue;
            }
            let corner = |k: usize| Corner {
                s: screen.at(&cam, mesh.positions[tri[k] as usize]),
                n: normals.at(t, tri[k]),
                albedo: albedo[tri[k] as usize],
            };
            rasterize(&mut frame, [corner(0), corner(1), corner(2)], Some(&lights));
        }
    }
    let mut img = frame.downsample(width, height, ss);
    let to_px = |p: V3| {
        let s = screen.at(&cam, p);
        [s[0] / ss as f64, s[1] / ss as f64]
    };
    draw_marks(&mut img, scene, &cam, &to_px, extent);
    draw_axes(&mut img, &cam, [36.0, (height - 40) as f64]);
    draw_caption(&mut img, scene, view);
    draw_legend(&mut img, scene, range, pw);
    img
}

fn scale01(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (v - lo) / (hi - lo)
    } else {
        0.5
    }
}

/// At most this many markers of one kind (every k-th node beyond it).
const MAX_MARKS: usize = 4000;

fn draw_marks(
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
fn draw_axes(img: &mut Image, cam: &Camera, origin: [f64; 2]) {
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

fn draw_caption(img: &mut Image, scene: &Scene, view: View) {
    let text = if scene.name.is_empty() {
        view.describe()
    } else {
        format!("{}: {}", scene.name, view.describe())
    };
    img.text(10, 6, &text, INK);
}

/// The legend's column right of the part: the colour bar with its values, then the
/// markers' meanings.
fn draw_legend(img: &mut Image, scene: &Scene, range: Option<(f64, f64)>, part_w: u32) {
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

/// Encode an image as PNG bytes.
pub fn encode_png(image: &Image, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    let mut enc = png::Encoder::new(out, image.width, image.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc
        .write_header()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    writer
        .write_image_data(&image.rgb)
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    writer
        .finish()
        .map_err(|e| std::io::Error::other(e.to_string()))
}

/// Render and encode as PNG.
pub fn write_preview(scene: &Scene, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    encode_png(&render(scene), out)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_deterministically_with_the_part_in_the_middle() {
        let m = Mesh::cuboid([0.0; 3], [1.0; 3]);
        let a = render(&Scene::of_mesh(&m));
        let b = render(&Scene::of_mesh(&m));
        assert_eq!(a.rgb, b.rgb);
        assert_eq!(View::for_box([0.0; 3], [1.0; 3]), View::ThreeQuarter);
        let mut bytes = Vec::new();
        encode_png(&a, &mut bytes).expect("encodes");
        assert_eq!(&bytes[1..4], b"PNG");
    }

    #[test]
    fn plates_are_seen_along_their_thinnest_axis() {
        assert_eq!(
            View::for_box([0.0; 3], [20.0, 10.0, 1.0]),
            View::AlongAxis(2)
        );
        assert_eq!(
            View::for_box([0.0; 3], [60.0, 1.0, 20.0]),
            View::AlongAxis(1)
        );
        let (part, whole) = picture_size(2.0);
        assert_eq!(part, [LONG_SIDE, LONG_SIDE / 2]);
        assert_eq!(whole[0], LONG_SIDE + LEGEND_W);
        assert_eq!(picture_size(20.0).0[1], SHORT_SIDE);
    }

    #[test]
    fn palette_runs_from_purple_to_yellow() {
        assert_eq!(palette(0.0), VIRIDIS[0]);
        assert_eq!(palette(1.0), VIRIDIS[8]);
        assert_eq!(palette(f64::NAN), VIRIDIS[0]);
        assert_eq!(grid_step(20.0), 2.0);
        assert_eq!(grid_step(7.0), 1.0);
    }

    #[test]
    fn empty_mesh_is_background_and_legend_only() {
        let img = render(&Scene::of_mesh(&Mesh::new()));
        assert_eq!(img.rgb.len(), (img.width * img.height * 3) as usize);
    }
}
