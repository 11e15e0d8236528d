//! The preview picture (`output.preview`): a shaded render of the mesh from a fixed
//! three-quarter view, drawn headless by a small software rasterizer (orthographic
//! camera, z-buffer, smooth shading with crease-aware vertex normals, 2×2 supersampling)
//! and encoded as PNG. No GPU, no window, no randomness: the same mesh gives the same
//! bytes.
//!
//! The view looks down at the part from the front-right (azimuth −35° from +x, elevation
//! 28°: off the BCC body diagonals, so struts do not line up with the line of sight) with
//! +z up, the way a part is shown on a build plate; the mesh is scaled to fill 90 % of
//! the frame.

use crate::mesh::Mesh;

/// Default picture size, pixels.
pub const WIDTH: u32 = 960;
pub const HEIGHT: u32 = 720;
/// Samples per pixel along each axis (anti-aliasing).
const SUPERSAMPLE: u32 = 2;
/// Shading normals average only the triangles around a vertex whose normals are within
/// this of each other, so that sharp edges (a cut face meeting a strut, a stub cap) stay
/// crisp while the smooth B-spline surface shades smoothly.
const CREASE_COS: f64 = 0.766; // cos 40°
/// Fraction of the frame the part fills.
const FILL: f64 = 0.9;

/// Material and light colours (linear RGB).
const ALBEDO: [f64; 3] = [0.55, 0.62, 0.74];
const AMBIENT: f64 = 0.12;
const KEY: f64 = 0.85;
const FILL_LIGHT: f64 = 0.28;
const SPECULAR: f64 = 0.22;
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

/// The fixed camera: `toward` points from the part to the camera.
struct Camera {
    right: V3,
    up: V3,
    toward: V3,
}

impl Camera {
    fn three_quarter() -> Self {
        let (az, el) = (-35f64.to_radians(), 28f64.to_radians());
        let toward = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let right = normalize(cross([0.0, 0.0, 1.0], toward));
        let up = cross(toward, right);
        Camera { right, up, toward }
    }
}

/// An RGB8 picture.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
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
}

/// Camera space → screen samples: the projected vertices (of used triangles) fit into the
/// frame.
struct Screen {
    scale: f64,
    centre: [f64; 2],
    w: f64,
    h: f64,
}

impl Screen {
    /// `None` for a mesh without triangles.
    fn fit(mesh: &Mesh, cam: &Camera, w: usize, h: usize) -> Option<Screen> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for t in &mesh.triangles {
            for &v in t {
                let p = mesh.positions[v as usize];
                let s = [dot(p, cam.right), dot(p, cam.up)];
                for k in 0..2 {
                    lo[k] = lo[k].min(s[k]);
                    hi[k] = hi[k].max(s[k]);
                }
            }
        }
        if lo[0] > hi[0] {
            return None;
        }
        let span = [(hi[0] - lo[0]).max(1e-12), (hi[1] - lo[1]).max(1e-12)];
        Some(Screen {
            scale: FILL * (w as f64 / span[0]).min(h as f64 / span[1]),
            centre: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
            w: w as f64,
            h: h as f64,
        })
    }

    fn at(&self, cam: &Camera, p: V3) -> V3 {
        [
            self.w / 2.0 + self.scale * (dot(p, cam.right) - self.centre[0]),
            self.h / 2.0 - self.scale * (dot(p, cam.up) - self.centre[1]),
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

    fn shade(&self, n: V3) -> [f32; 3] {
        let d1 = dot(n, self.key).max(0.0);
        let d2 = dot(n, self.fill).max(0.0);
        let sp = dot(n, self.half).max(0.0).powi(SHININESS) * SPECULAR;
        let l = AMBIENT + KEY * d1 + FILL_LIGHT * d2;
        ALBEDO.map(|a| ((a * l + sp).min(1.0)) as f32)
    }
}

/// Draw one screen triangle `s` with corner `normals` into the frame (z-buffered).
fn rasterize(frame: &mut Frame, s: [V3; 3], normals: [V3; 3], lights: &Lights) {
    let (sa, sb, sc) = (s[0], s[1], s[2]);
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
                let n = normalize(comb(normals[0], l0, normals[1], l1, normals[2], l2));
                frame.color[i] = lights.shade(n);
            }
        }
    }
}

/// Render `mesh` at `width × height`.
pub fn render(mesh: &Mesh, width: u32, height: u32) -> Image {
    let cam = Camera::three_quarter();
    let ss = SUPERSAMPLE as usize;
    let mut frame = Frame::new(width as usize * ss, height as usize * ss);
    if let Some(screen) = Screen::fit(mesh, &cam, frame.w, frame.h) {
        let normals = CornerNormals::new(mesh);
        let lights = Lights::new(&cam);
        for t in 0..mesh.triangles.len() {
            let tri = mesh.triangles[t];
            let [a, b, c] = mesh.triangle_points(t);
            let fnormal = normalize(cross(sub(b, a), sub(c, a)));
            // Closed outward meshes: faces turned away are hidden behind front faces.
            if dot(fnormal, cam.toward) <= 0.0 {
                continue;
            }
            let corner = tri.map(|v| normals.at(t, v));
            let s = [a, b, c].map(|p| screen.at(&cam, p));
            rasterize(&mut frame, s, corner, &lights);
        }
    }
    frame.downsample(width, height, ss)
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

/// Render at the default size and encode as PNG.
pub fn write_preview(mesh: &Mesh, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    encode_png(&render(mesh, WIDTH, HEIGHT), out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Mesh {
        Mesh::cuboid([0.0; 3], [1.0; 3])
    }

    #[test]
    fn renders_deterministically_with_the_part_in_the_middle() {
        let m = cube();
        assert!(m.signed_volume() > 0.0);
        let a = render(&m, 120, 90);
        let b = render(&m, 120, 90);
        assert_eq!(a.rgb, b.rgb);
        // The centre pixel is the part, a corner pixel is the background.
        let px = |img: &Image, x: usize, y: usize| {
            let i = (y * img.width as usize + x) * 3;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        assert_ne!(px(&a, 60, 45), px(&a, 1, 1));
        // Three faces of a cube are visible from a three-quarter view, in three shades.
        let mut shades: Vec<[u8; 3]> = [(60, 25), (40, 55), (80, 55)]
            .iter()
            .map(|&(x, y)| px(&a, x, y))
            .collect();
        shades.sort();
        shades.dedup();
        assert_eq!(shades.len(), 3, "{shades:?}");
        let mut bytes = Vec::new();
        encode_png(&a, &mut bytes).expect("encodes");
        assert_eq!(&bytes[1..4], b"PNG");
    }

    #[test]
    fn empty_mesh_is_background_only() {
        let img = render(&Mesh::new(), 16, 12);
        assert_eq!(img.rgb.len(), 16 * 12 * 3);
    }
}
