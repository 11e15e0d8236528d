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
use crate::mesh::{cross, dot, sub};

mod density;
mod overlay;
mod raster;

pub use density::{density_grey, render_density, write_density_preview, VOID_RGB};
use overlay::*;
pub use raster::Image;
use raster::*;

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
    /// The preview of a build: `mesh` (in the spec's frame) coloured by the grading's strut
    /// diameters on `lattice`'s grid (the design's own, or its cells' with `cell_size`),
    /// the design's supports and loads on its voxel grid's nodes, its build direction.
    /// Grid positions are moved by the design's `origin`, as the mesh was.
    pub fn of_build(
        design: &Design,
        lattice: &Design,
        grading: &'a VoxelGrading,
        mesh: &'a Mesh,
    ) -> Scene<'a> {
        let at = |g: &crate::ir::Grid, n: usize| {
            let p = g.node_position(n);
            [
                p[0] + design.origin[0],
                p[1] + design.origin[1],
                p[2] + design.origin[2],
            ]
        };
        let node = |n: usize| at(&design.grid, n);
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
                grid: lattice.grid,
                origin: at(&lattice.grid, 0),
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
