//! The rasterizer: the RGB image, text in the 8×8 font, the supersampled frame with its
//! z-buffer, the camera's screen mapping, crease-aware corner normals, the lights, and the
//! filling of one triangle.

use super::*;
/// An RGB8 picture.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    pub(super) fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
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

    pub(super) fn rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.put(x, y, c);
            }
        }
    }

    pub(super) fn disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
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
    pub(super) fn line(&mut self, a: [f64; 2], b: [f64; 2], w: f64, c: [u8; 3]) {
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
    pub(super) fn triangle(&mut self, p: [[f64; 2]; 3], c: [u8; 3]) {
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
    pub(super) fn text(&mut self, x: i64, y: i64, text: &str, c: [u8; 3]) {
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
pub(super) fn text_width(text: &str) -> i64 {
    (text.chars().count() * 8 * TEXT_SCALE) as i64
}

/// The supersampled frame: colour and depth per sample, row by row.
pub(super) struct Frame {
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) color: Vec<[f32; 3]>,
    pub(super) depth: Vec<f64>,
}

impl Frame {
    /// A vertical background gradient, nothing drawn.
    pub(super) fn new(w: usize, h: usize) -> Frame {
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
    pub(super) fn downsample(&self, width: u32, height: u32, ss: usize) -> Image {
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
    pub(super) fn line(&mut self, a: V3, b: V3, width: usize, c: [f32; 3]) {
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
pub(super) struct Screen {
    pub(super) scale: f64,
    pub(super) centre: [f64; 2],
    /// The part area's centre, samples.
    pub(super) mid: [f64; 2],
}

impl Screen {
    pub(super) fn fit(points: &[V3], cam: &Camera, area: [f64; 4]) -> Screen {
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

    pub(super) fn at(&self, cam: &Camera, p: V3) -> V3 {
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
pub(super) struct CornerNormals {
    pub(super) face_n: Vec<V3>,
    pub(super) unit_n: Vec<V3>,
    /// Triangles around vertex `v`: `around[start[v]..start[v + 1]]`.
    pub(super) start: Vec<usize>,
    pub(super) around: Vec<u32>,
}

impl CornerNormals {
    pub(super) fn new(mesh: &Mesh) -> CornerNormals {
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

    pub(super) fn at(&self, t: usize, v: u32) -> V3 {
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
pub(super) struct Lights {
    pub(super) key: V3,
    pub(super) fill: V3,
    pub(super) half: V3,
}

impl Lights {
    pub(super) fn new(cam: &Camera) -> Lights {
        let key = normalize(comb(cam.right, -0.45, cam.up, 0.75, cam.toward, 0.55));
        let fill = normalize(comb(cam.right, 0.7, cam.up, -0.15, cam.toward, 0.45));
        let half = normalize(comb(key, 1.0, cam.toward, 1.0, [0.0; 3], 0.0));
        Lights { key, fill, half }
    }

    pub(super) fn shade(&self, n: V3, albedo: [f64; 3]) -> [f32; 3] {
        let d1 = dot(n, self.key).max(0.0);
        let d2 = dot(n, self.fill).max(0.0);
        let sp = dot(n, self.half).max(0.0).powi(SHININESS) * SPECULAR;
        let l = AMBIENT + KEY * d1 + FILL_LIGHT * d2;
        albedo.map(|a| ((a * l + sp).min(1.0)) as f32)
    }
}

/// What a corner of a screen triangle carries into the rasterizer.
#[derive(Clone, Copy)]
pub(super) struct Corner {
    pub(super) s: V3,
    pub(super) n: V3,
    pub(super) albedo: [f64; 3],
}

/// Draw one screen triangle into the frame (z-buffered; shaded by `lights`, or in its
/// albedo as is without them).
pub(super) fn rasterize(frame: &mut Frame, c: [Corner; 3], lights: Option<&Lights>) {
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
