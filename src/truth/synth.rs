//! Procedural scenes with UV atlases: a plane, a closed sphere seen from inside, and the paper's
//! Object A (two plates folded at 90°).

use crate::capture::image_io::{self, RgbImage};
use crate::capture::mesh::{Mesh, Triangle};
use crate::capture::{
    Camera, Capture, CaptureDesc, ImageEncoding, Light, Saturation, Shot, TextureSize, Truth, FORMAT,
    FORMAT_V1,
};
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
use crate::model::lobe::Lobe;
use crate::model::maps::ParamMaps;
use crate::scene::camera::Frame;
use crate::scene::Scene;
use crate::truth::pathtrace::{self, PathOptions, Surface};
use glam::{Vec2, Vec3};
use std::collections::BTreeMap;
use std::f32::consts::PI;
use std::path::Path;

/// A flat rectangular patch `origin + a·s + b·t` (s, t ∈ [0, 1]) split into `nu × nv` quads,
/// wound so its front faces `front`, mapped onto the UV rectangle `uv0..uv1`.
pub fn patch(
    origin: Vec3,
    a: Vec3,
    b: Vec3,
    front: Vec3,
    n: (u32, u32),
    uv0: Vec2,
    uv1: Vec2,
) -> Vec<Triangle> {
    let (nu, nv) = n;
    let normal = front.normalize();
    let flip = a.cross(b).dot(front) < 0.0;
    let vert = |i: u32, j: u32| {
        let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
        (origin + a * s + b * t, uv0 + (uv1 - uv0) * Vec2::new(s, t))
    };
    let mut out = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let q = [vert(i, j), vert(i + 1, j), vert(i + 1, j + 1), vert(i, j + 1)];
            for tri in [[0, 1, 2], [0, 2, 3]] {
                let mut idx = tri;
                if flip {
                    idx.swap(1, 2);
                }
                out.push(Triangle { p: idx.map(|k| q[k].0), n: [normal; 3], uv: idx.map(|k| q[k].1) });
            }
        }
    }
    out
}

/// A square plate of side `size` in the z = 0 plane facing +z, centred at the origin.
pub fn plane(size: f32, n: u32) -> Mesh {
    let h = size * 0.5;
    Mesh::from_triangles(patch(
        Vec3::new(-h, -h, 0.0),
        Vec3::X * size,
        Vec3::Y * size,
        Vec3::Z,
        (n, n),
        Vec2::ZERO,
        Vec2::ONE,
    ))
}

/// A closed UV sphere of radius `r` whose front faces point inward, with smooth inward normals.
/// u = φ / 2π, v = 1 − θ / π.
pub fn sphere_inside(r: f32, n_theta: u32, n_phi: u32) -> Mesh {
    let dir = |s: f32, t: f32| {
        let (theta, phi) = (PI * t, 2.0 * PI * s);
        Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    Mesh::from_triangles(param_surface(
        |s, t| dir(s, t) * r,
        |s, t| -dir(s, t),
        (n_phi, n_theta),
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 0.0),
    ))
}

/// The paper's Object A: two square plates of side `size` meeting at 90° along the y axis,
/// opening toward +z. Plate A (x < 0) maps to u ∈ [0, 0.5), plate B to u ∈ [0.5, 1), with a
/// one-texel-wide gap at `tex` texels so the charts never share a texel.
pub fn fold(size: f32, n: u32, tex: u32) -> Mesh {
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let (a_dir, b_dir) = (Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s));
    let down = Vec3::new(0.0, -size * 0.5, 0.0);
    let gap = 1.0 / tex.max(2) as f32;
    let mut tris = patch(
        down,
        a_dir * size,
        Vec3::Y * size,
        Vec3::new(s, 0.0, s),
        (n, n),
        Vec2::new(0.5 - gap, gap),
        Vec2::new(gap, 1.0 - gap),
    );
    tris.extend(patch(
        down,
        b_dir * size,
        Vec3::Y * size,
        Vec3::new(-s, 0.0, s),
        (n, n),
        Vec2::new(0.5 + gap, gap),
        Vec2::new(1.0 - gap, 1.0 - gap),
    ));
    Mesh::from_triangles(tris)
}

/// Built-in scenes of `gpu-reflect synth`.
pub const SCENES: &[&str] = &[
    "fold-diffuse",
    "fold-glossy",
    "corner",
    "box",
    "duck",
    "pig",
    "ball",
    "ball-directional",
    "plastic-ball",
    "fold-plastic",
];

/// Radius of the real-capture look-alike's ball (m).
/// Radius of the ball look-alikes, metres (the real ball's).
pub const BALL_RADIUS: f32 = 0.05;

/// An open, camera-facing hemisphere of radius `r` (+z side), as a scan of a ball's front half
/// gives: a centre vertex and `rings × segments` more (4 097 vertices, 8 128 triangles at 64 ×
/// 64), smooth outward normals, one UV chart by orthographic projection along z.
pub fn hemisphere(r: f32, rings: u32, segments: u32) -> Mesh {
    let vertex = |i: u32, j: u32| {
        let theta = (i as f32 / rings as f32) * 0.5 * PI;
        let phi = 2.0 * PI * j as f32 / segments as f32;
        let n = Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
        (n * r, n, Vec2::new(0.5 + 0.49 * n.x, 0.5 + 0.49 * n.y))
    };
    let tri = |a: (Vec3, Vec3, Vec2), b: (Vec3, Vec3, Vec2), c: (Vec3, Vec3, Vec2)| Triangle {
        p: [a.0, b.0, c.0],
        n: [a.1, b.1, c.1],
        uv: [a.2, b.2, c.2],
    };
    let mut tris = Vec::new();
    for j in 0..segments {
        let j1 = (j + 1) % segments;
        tris.push(tri(vertex(0, 0), vertex(1, j), vertex(1, j1)));
        for i in 1..rings {
            let (a, b, c, d) = (vertex(i, j), vertex(i + 1, j), vertex(i + 1, j1), vertex(i, j1));
            tris.push(tri(a, b, c));
            tris.push(tri(a, c, d));
        }
    }
    Mesh::from_triangles(tris)
}

/// The real-capture look-alike: a glossy ball's scanned front half painted in two colours
/// (bands across it), one ρs and α (a highlight a few pixels across).
pub fn ball(size: u32) -> (Mesh, ParamMaps) {
    let mesh = hemisphere(BALL_RADIUS, 64, 64);
    let orange = mat([0.65, 0.32, 0.18], 0.25, 0.08);
    let blue = mat([0.22, 0.4, 0.68], 0.25, 0.08);
    let regions = vec![ChartPaint {
        chart: Chart(Vec2::ZERO, Vec2::ONE),
        material: Box::new(move |u, v| if ((u + 0.5 * v) * 5.0) as i32 % 2 == 0 { orange } else { blue }),
    }];
    (mesh, paint(size, &regions))
}

/// Refractive index of the plastic ball's coat.
const COAT_IOR: f32 = 1.5;

/// The look-alike whose truth is not the estimator's model: the ball's shape and colour bands,
/// painted as a rough plastic ([`Surface::Coated`]: GGX α 0.04 under a clear coat of index 1.5,
/// so F0 = 0.04). The maps are its truth in the coated lobe's terms (`maps.json` `ggx`): the
/// base's ρd, ρs = 1 (a clear coat), the GGX α; not Ward's.
pub fn plastic_ball(size: u32) -> (Mesh, ParamMaps) {
    let mesh = hemisphere(BALL_RADIUS, 64, 64);
    let orange = mat([0.65, 0.32, 0.18], 1.0, 0.04);
    let blue = mat([0.22, 0.4, 0.68], 1.0, 0.04);
    let regions = vec![ChartPaint {
        chart: Chart(Vec2::ZERO, Vec2::ONE),
        material: Box::new(move |u, v| if ((u + 0.5 * v) * 5.0) as i32 % 2 == 0 { orange } else { blue }),
    }];
    (mesh, paint(size, &regions).with_lobe(Lobe::Ggx { ior: COAT_IOR }))
}

/// How a scene's camera records light, beyond the path tracer's radiance: what makes photographs
/// differ from renders.
#[derive(Clone, Copy, Debug)]
pub struct Sensor {
    /// Sub-pixel positions per side over which a pixel averages (mixed pixels on the silhouette).
    pub pixel_samples: u32,
    /// The clipping level, as a multiple of the brightest diffuse radiance the rig can give
    /// (max ρd × max irradiance / π); highlights above it clip, and `capture.json` declares it
    /// as `saturation`.
    pub headroom: f32,
    /// Shot noise: the relative standard deviation of a pixel at the clipping level (it grows
    /// as √value).
    pub shot_noise: f32,
    /// Read noise: its standard deviation, relative to the clipping level.
    pub read_noise: f32,
}

/// The look-alike's sensor: 4 × 4 sub-pixels, clipping at 2× the brightest diffuse radiance,
/// 1% shot noise at the clipping level and 0.1% read noise. The background stays 0, as a masked
/// photograph's does.
pub const PHOTO_SENSOR: Sensor =
    Sensor { pixel_samples: 4, headroom: 2.0, shot_noise: 0.01, read_noise: 0.001 };

/// The ball's camera: a long lens 10 m away (fov_y ≈ 0.78°), a little off the ball's axis and
/// rolled, calibrated as a real one is, with fx ≠ fy and the principal point off the image centre
/// (set per image size in `write_capture`).
fn ball_cameras() -> Vec<(String, Camera)> {
    let origin = Vec3::new(0.12, 0.08, 1.0).normalize() * 10.0;
    vec![("tele".into(), Camera::look_at(origin, Vec3::ZERO, Vec3::new(0.1, 1.0, 0.0), 0.78, 192, 192))]
}

/// The ball's rig: 64 lights on an 8 × 8 grid of directions within ±24° of the view, 1 km away
/// (point lights of intensity 10⁶, irradiance 1 at the ball) or directional (irradiance 1).
pub fn ball_rig(directional: bool) -> Vec<Light> {
    let mut lights = Vec::new();
    for j in 0..8 {
        for i in 0..8 {
            let (ax, ay) = ((i as f32 - 3.5) / 3.5 * 24.0, (j as f32 - 3.5) / 3.5 * 24.0);
            let d = Vec3::new(ax.to_radians().tan(), ay.to_radians().tan(), 1.0).normalize();
            lights.push(if directional {
                Light::directional(d, Vec3::ONE)
            } else {
                Light::point(d * 1000.0, Vec3::splat(1.0e6))
            });
        }
    }
    lights
}

/// Settings of a synthetic capture.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// Texels per side of the parameter maps.
    pub size: u32,
    /// Image width and height in pixels.
    pub image: u32,
    /// Path-tracing samples per pixel.
    pub spp: u32,
    /// Gaussian noise, relative to each pixel's value.
    pub noise: f32,
    /// Seed.
    pub seed: u64,
    /// How the images are stored.
    pub images: ImageKind,
    /// Only the shots of these lights (indices into the full rig list); `None`: every shot.
    /// Unrendered shots are left out of `capture.json`; the lights all stay.
    pub lights: Option<Vec<usize>>,
    /// Write `capture.json` (all shots) and `mesh.obj` only, without rendering any image: for
    /// planning from geometry before anything is photographed. `capture.json` then names
    /// images that do not exist.
    pub plan_only: bool,
    /// Nudge every pixel channel by −1, 0 or +1 ulp, chosen by this seed (0: none): the
    /// images as another machine's floating point might have made them, for checking that the
    /// estimate takes the same decisions from them (`bench --perturb`).
    pub perturb: u64,
    /// Shoot the scene with the cameras and lights of this capture set (its `capture.json`)
    /// instead of the scene's own: the object in the rig of a real capture. The cameras keep
    /// their own image size.
    pub rig: Option<std::path::PathBuf>,
    /// Fine relief the mesh lacks (radians, 0: none): the images are rendered with the mesh's
    /// shading normals turned by up to this angle in a smooth pattern ([`relief`]), a bump map,
    /// while `mesh.obj` keeps the smooth normals; the truth's `normal.exr` holds the turned ones.
    pub relief: f32,
}

/// `mesh` with its shading normals turned by up to `amplitude` radians in a smooth pattern of
/// about one and a half bumps per bounding radius: the relief of `SynthOptions::relief`.
pub fn relief(mesh: &Mesh, amplitude: f32) -> Mesh {
    let (lo, hi) = mesh
        .triangles
        .iter()
        .flat_map(|t| t.p)
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let (centre, radius) = (0.5 * (lo + hi), (0.5 * (hi - lo).length()).max(1e-6));
    let f = 8.0 / radius;
    let turn = |p: Vec3, n: Vec3| {
        let q = p - centre;
        let axis = Vec3::new((f * q.y).sin(), (f * q.z).sin(), (f * q.x).sin());
        let axis = axis - n * axis.dot(n);
        match axis.try_normalize() {
            // The turn grows with the pattern's strength there: smooth bumps, not a constant tilt.
            Some(a) => (glam::Quat::from_axis_angle(a, amplitude * axis.length().min(1.0)) * n).normalize(),
            None => n,
        }
    };
    Mesh::from_triangles(mesh.triangles.iter().map(|t| {
        let n = [0, 1, 2].map(|k| turn(t.p[k], t.n[k].normalize_or(t.face_normal())));
        Triangle { n, ..*t }
    }))
}

/// Image files of a synthetic capture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImageKind {
    /// Float32 linear OpenEXR.
    #[default]
    Exr,
    /// 8-bit PNG with the sRGB curve (`image_encoding: "srgb"`).
    Png8,
    /// 16-bit linear PNG.
    Png16,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            size: 64,
            image: 64,
            spp: 64,
            noise: 0.0,
            seed: 1,
            images: ImageKind::Exr,
            lights: None,
            plan_only: false,
            perturb: 0,
            rig: None,
            relief: 0.0,
        }
    }
}

/// Writes `img` as a PNG of `kind` (values clipped to [0, 1]).
fn write_png_image(path: &Path, img: &RgbImage, kind: ImageKind) -> Result<()> {
    let q = |v: f32, max: f32| (v.clamp(0.0, 1.0) * max + 0.5) as u32;
    let (dynimg, colour) = match kind {
        ImageKind::Png16 => {
            let mut buf = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::new(img.width, img.height);
            for (d, p) in buf.pixels_mut().zip(&img.pixels) {
                d.0 = p.map(|v| q(v, 65535.0) as u16);
            }
            (image::DynamicImage::ImageRgb16(buf), image_io::PngColour::Linear)
        }
        _ => {
            let mut buf = image::RgbImage::new(img.width, img.height);
            for (d, p) in buf.pixels_mut().zip(&img.pixels) {
                d.0 = p.map(|v| q(image_io::linear_to_srgb(v), 255.0) as u8);
            }
            (image::DynamicImage::ImageRgb8(buf), image_io::PngColour::Srgb)
        }
    };
    image_io::write_png(path, dynimg, colour)
}

/// A parametric surface `point(s, t)`, (s, t) ∈ [0, 1]², with unit front normals `normal(s, t)`,
/// split into `n.0 × n.1` quads and mapped onto the UV rectangle `uv0..uv1`; each triangle is
/// wound so its front faces the given normal.
pub fn param_surface(
    point: impl Fn(f32, f32) -> Vec3,
    normal: impl Fn(f32, f32) -> Vec3,
    n: (u32, u32),
    uv0: Vec2,
    uv1: Vec2,
) -> Vec<Triangle> {
    let vert = |i: u32, j: u32| {
        let (s, t) = (i as f32 / n.0 as f32, j as f32 / n.1 as f32);
        (point(s, t), normal(s, t), uv0 + (uv1 - uv0) * Vec2::new(s, t))
    };
    let mut tris = Vec::new();
    for j in 0..n.1 {
        for i in 0..n.0 {
            let q = [vert(i, j), vert(i + 1, j), vert(i + 1, j + 1), vert(i, j + 1)];
            for idx in [[0usize, 1, 2], [0, 2, 3]] {
                let mut t =
                    Triangle { p: idx.map(|k| q[k].0), n: idx.map(|k| q[k].1), uv: idx.map(|k| q[k].2) };
                if t.face_normal().dot(t.n[0] + t.n[1] + t.n[2]) < 0.0 {
                    t.p.swap(1, 2);
                    t.n.swap(1, 2);
                    t.uv.swap(1, 2);
                }
                tris.push(t);
            }
        }
    }
    tris
}

/// A rectangle of the UV atlas: a chart's `uv0..uv1`, inset by `gap`.
#[derive(Clone, Copy)]
struct Chart(Vec2, Vec2);

fn chart(u0: f32, v0: f32, u1: f32, v1: f32, gap: f32) -> Chart {
    Chart(Vec2::new(u0 + gap, v0 + gap), Vec2::new(u1 - gap, v1 - gap))
}

/// An ellipsoid with centre `c` and radii `r`, outward-facing; s runs around (φ), t from top to bottom (θ).
fn ellipsoid(c: Vec3, r: Vec3, n: (u32, u32), ch: Chart) -> Vec<Triangle> {
    let dir = |s: f32, t: f32| {
        let (theta, phi) = (PI * t, 2.0 * PI * s);
        Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    param_surface(|s, t| c + r * dir(s, t), |s, t| (dir(s, t) / r).normalize(), n, ch.0, ch.1)
}

/// An open vertical cylinder (a leg) of radius `rad` from height `y0` to `y1` at (x, z), outward-facing.
fn cylinder_y(x: f32, z: f32, rad: f32, y0: f32, y1: f32, n: (u32, u32), ch: Chart) -> Vec<Triangle> {
    let around = |s: f32| Vec3::new((2.0 * PI * s).cos(), 0.0, (2.0 * PI * s).sin());
    param_surface(
        |s, t| Vec3::new(x, y0 + (y1 - y0) * t, z) + around(s) * rad,
        |s, _| around(s),
        n,
        ch.0,
        ch.1,
    )
}

/// An open cylinder along +x (a snout) of radius `rad` from `x0` to `x1` at height `y`, outward-facing.
fn cylinder_x(y: f32, rad: f32, x0: f32, x1: f32, n: (u32, u32), ch: Chart) -> Vec<Triangle> {
    let around = |s: f32| Vec3::new(0.0, (2.0 * PI * s).cos(), (2.0 * PI * s).sin());
    param_surface(
        |s, t| Vec3::new(x0 + (x1 - x0) * t, y, 0.0) + around(s) * rad,
        |s, _| around(s),
        n,
        ch.0,
        ch.1,
    )
}

/// A disc of radius `rad` at `c` facing +x (the snout's end).
fn disc_x(c: Vec3, rad: f32, n: (u32, u32), ch: Chart) -> Vec<Triangle> {
    param_surface(
        |s, t| c + Vec3::new(0.0, (2.0 * PI * s).cos(), (2.0 * PI * s).sin()) * rad * t.max(1e-3),
        |_, _| Vec3::X,
        n,
        ch.0,
        ch.1,
    )
}

/// The ground plate the animals stand on: side `size`, at y = 0, facing up.
fn ground(size: f32, n: u32, ch: Chart) -> Vec<Triangle> {
    let h = size * 0.5;
    patch(Vec3::new(-h, 0.0, -h), Vec3::X * size, Vec3::Z * size, Vec3::Y, (n, n), ch.0, ch.1)
}

/// Regions of a non-uniform object: which chart (by UV rectangle) gets which material, with an
/// optional pattern inside the chart.
struct ChartPaint {
    chart: Chart,
    /// (u, v) within the chart in [0, 1]² → parameters.
    material: Box<dyn Fn(f32, f32) -> TexelParams>,
}

fn mat(rho_d: [f32; 3], rho_s: f32, alpha: f32) -> TexelParams {
    TexelParams { rho_d, rho_s, alpha, ..Default::default() }
}

fn paint(size: u32, regions: &[ChartPaint]) -> ParamMaps {
    let mut maps = ParamMaps::uniform(size, size, [0.0; 3], 0.0, 0.1);
    for j in 0..size {
        for i in 0..size {
            let uv = Vec2::new((i as f32 + 0.5) / size as f32, 1.0 - (j as f32 + 0.5) / size as f32);
            // The chart whose rectangle (grown by a texel, so edge texels get its material) holds uv.
            let grow = Vec2::splat(1.5 / size as f32);
            if let Some(r) =
                regions.iter().find(|r| uv.cmpge(r.chart.0 - grow).all() && uv.cmple(r.chart.1 + grow).all())
            {
                // Within [0, 1): the texels grown past the far edge continue its pattern.
                let local =
                    ((uv - r.chart.0) / (r.chart.1 - r.chart.0)).clamp(Vec2::ZERO, Vec2::splat(0.9999));
                maps.texels[(j * size + i) as usize] = (r.material)(local.x, local.y);
            }
        }
    }
    maps
}

/// A duck-like object: an ellipsoid body with a head, a beak and two legs standing on a ground
/// plate — concave where the head meets the body, under the body and around the legs. The body
/// is striped; every part has its own ρd, ρs and α.
pub fn duck(size: u32) -> (Mesh, ParamMaps) {
    let g = 1.5 / size as f32;
    let body_c = chart(0.0, 0.5, 0.5, 1.0, g);
    let ground_c = chart(0.5, 0.5, 1.0, 1.0, g);
    let head_c = chart(0.0, 0.0, 0.34, 0.5, g);
    let beak_c = chart(0.34, 0.25, 0.5, 0.5, g);
    let leg1_c = chart(0.5, 0.0, 0.75, 0.5, g);
    let leg2_c = chart(0.75, 0.0, 1.0, 0.5, g);
    let mut tris = ellipsoid(Vec3::new(0.0, 0.085, 0.0), Vec3::new(0.09, 0.05, 0.06), (32, 16), body_c);
    tris.extend(ellipsoid(Vec3::new(0.075, 0.15, 0.0), Vec3::splat(0.038), (24, 12), head_c));
    tris.extend(ellipsoid(Vec3::new(0.118, 0.148, 0.0), Vec3::new(0.03, 0.009, 0.016), (12, 6), beak_c));
    tris.extend(cylinder_y(0.0, 0.028, 0.011, 0.0, 0.05, (12, 4), leg1_c));
    tris.extend(cylinder_y(0.0, -0.028, 0.011, 0.0, 0.05, (12, 4), leg2_c));
    tris.extend(ground(0.32, 8, ground_c));
    let regions = vec![
        ChartPaint {
            chart: body_c,
            material: Box::new(|_, t| {
                if ((t * 6.0) as i32) % 2 == 0 {
                    mat([0.85, 0.72, 0.22], 0.06, 0.15)
                } else {
                    mat([0.75, 0.35, 0.18], 0.10, 0.09)
                }
            }),
        },
        ChartPaint { chart: head_c, material: Box::new(|_, _| mat([0.18, 0.45, 0.25], 0.12, 0.07)) },
        ChartPaint { chart: beak_c, material: Box::new(|_, _| mat([0.9, 0.5, 0.1], 0.15, 0.1)) },
        ChartPaint { chart: leg1_c, material: Box::new(|_, _| mat([0.9, 0.55, 0.15], 0.03, 0.25)) },
        ChartPaint { chart: leg2_c, material: Box::new(|_, _| mat([0.9, 0.55, 0.15], 0.03, 0.25)) },
        ChartPaint { chart: ground_c, material: Box::new(|_, _| mat([0.6, 0.6, 0.62], 0.05, 0.2)) },
    ];
    (Mesh::from_triangles(tris), paint(size, &regions))
}

/// A pig-like object: an ellipsoid body and head with a cylindrical snout (concave where it
/// meets the head), four legs on a ground plate, and dark spots on the pink body.
pub fn pig(size: u32) -> (Mesh, ParamMaps) {
    let g = 1.5 / size as f32;
    let body_c = chart(0.0, 0.5, 0.5, 1.0, g);
    let ground_c = chart(0.5, 0.5, 1.0, 1.0, g);
    let head_c = chart(0.0, 0.2, 0.3, 0.5, g);
    let snout_c = chart(0.3, 0.35, 0.5, 0.5, g);
    let cap_c = chart(0.3, 0.2, 0.4, 0.35, g);
    let legs_c: Vec<Chart> =
        (0..4).map(|k| chart(0.5 + 0.125 * k as f32, 0.0, 0.625 + 0.125 * k as f32, 0.5, g)).collect();
    let mut tris = ellipsoid(Vec3::new(0.0, 0.09, 0.0), Vec3::new(0.1, 0.055, 0.06), (32, 16), body_c);
    tris.extend(ellipsoid(Vec3::new(0.095, 0.11, 0.0), Vec3::splat(0.045), (24, 12), head_c));
    tris.extend(cylinder_x(0.105, 0.02, 0.125, 0.16, (16, 3), snout_c));
    tris.extend(disc_x(Vec3::new(0.16, 0.105, 0.0), 0.02, (16, 3), cap_c));
    for (k, (x, z)) in
        [(0.055, 0.032), (0.055, -0.032), (-0.055, 0.032), (-0.055, -0.032)].into_iter().enumerate()
    {
        tris.extend(cylinder_y(x, z, 0.012, 0.0, 0.06, (12, 4), legs_c[k]));
    }
    tris.extend(ground(0.34, 8, ground_c));
    let mut regions = vec![
        ChartPaint {
            chart: body_c,
            material: Box::new(|s, t| {
                let spot = [(0.3, 0.4), (0.6, 0.55), (0.8, 0.3)]
                    .iter()
                    .any(|(a, b)| Vec2::new((s - a) * 2.0, t - b).length() < 0.12);
                if spot {
                    mat([0.35, 0.22, 0.2], 0.04, 0.2)
                } else {
                    mat([0.92, 0.62, 0.6], 0.08, 0.12)
                }
            }),
        },
        ChartPaint { chart: head_c, material: Box::new(|_, _| mat([0.92, 0.62, 0.6], 0.08, 0.12)) },
        ChartPaint { chart: snout_c, material: Box::new(|_, _| mat([0.8, 0.45, 0.45], 0.12, 0.08)) },
        ChartPaint { chart: cap_c, material: Box::new(|_, _| mat([0.7, 0.35, 0.38], 0.12, 0.08)) },
        ChartPaint { chart: ground_c, material: Box::new(|_, _| mat([0.5, 0.55, 0.5], 0.04, 0.25)) },
    ];
    for c in legs_c {
        regions.push(ChartPaint { chart: c, material: Box::new(|_, _| mat([0.6, 0.4, 0.4], 0.03, 0.25)) });
    }
    (Mesh::from_triangles(tris), paint(size, &regions))
}

/// Side of the painted corner's plates (m).
const CORNER_SIDE: f32 = 0.2;

/// A painted box corner: a floor and two walls meeting at right angles at the origin (concave
/// everywhere: each plate sees the other two), each painted in two materials with their own ρd,
/// ρs and α — a checkerboard on the floor, stripes on one wall, a disc on the other. Glossy
/// plates facing each other make strong diffuse and specular interreflections, as the paper's
/// fold does, on a non-uniform object.
pub fn corner(size: u32) -> (Mesh, ParamMaps) {
    let s = CORNER_SIDE;
    let g = 1.5 / size as f32;
    let floor_c = chart(0.0, 0.0, 0.5, 0.5, g);
    let wall_x_c = chart(0.5, 0.0, 1.0, 0.5, g);
    let wall_z_c = chart(0.0, 0.5, 0.5, 1.0, g);
    let n = (16, 16);
    let mut tris = patch(Vec3::ZERO, Vec3::X * s, Vec3::Z * s, Vec3::Y, n, floor_c.0, floor_c.1);
    tris.extend(patch(Vec3::ZERO, Vec3::Z * s, Vec3::Y * s, Vec3::X, n, wall_x_c.0, wall_x_c.1));
    tris.extend(patch(Vec3::ZERO, Vec3::X * s, Vec3::Y * s, Vec3::Z, n, wall_z_c.0, wall_z_c.1));
    let red = mat([0.7, 0.2, 0.15], 0.15, 0.08);
    let cream = mat([0.8, 0.75, 0.6], 0.08, 0.15);
    let blue = mat([0.2, 0.3, 0.7], 0.1, 0.1);
    let green = mat([0.25, 0.6, 0.3], 0.12, 0.12);
    let grey = mat([0.55, 0.55, 0.55], 0.05, 0.2);
    let regions = vec![
        ChartPaint {
            chart: floor_c,
            material: Box::new(
                move |u, v| {
                    if ((u * 4.0) as i32 + (v * 4.0) as i32) % 2 == 0 {
                        red
                    } else {
                        cream
                    }
                },
            ),
        },
        ChartPaint {
            chart: wall_x_c,
            material: Box::new(move |u, _| if ((u * 5.0) as i32) % 2 == 0 { blue } else { cream }),
        },
        ChartPaint {
            chart: wall_z_c,
            material: Box::new(
                move |u, v| {
                    if Vec2::new(u - 0.55, v - 0.5).length() < 0.3 {
                        green
                    } else {
                        grey
                    }
                },
            ),
        },
    ];
    (Mesh::from_triangles(tris), paint(size, &regions))
}

/// Side of the painted box (m).
const BOX_SIDE: f32 = 0.2;

/// An open box: a floor, a back wall and two side walls (open at the top and the front), in 15
/// patches of their own ρd, ρs and α — the floor, the back and the left wall each in 2 × 2
/// quarters, the right wall in three stripes. Every face sees three others, so diffuse and
/// specular light bounces between patches of different materials.
pub fn open_box(size: u32) -> (Mesh, ParamMaps) {
    let s = BOX_SIDE;
    let g = 1.5 / size as f32;
    let floor_c = chart(0.0, 0.0, 0.5, 0.5, g);
    let back_c = chart(0.5, 0.0, 1.0, 0.5, g);
    let left_c = chart(0.0, 0.5, 0.5, 1.0, g);
    let right_c = chart(0.5, 0.5, 1.0, 1.0, g);
    let n = (16, 16);
    let mut tris = patch(Vec3::ZERO, Vec3::X * s, Vec3::Z * s, Vec3::Y, n, floor_c.0, floor_c.1);
    tris.extend(patch(Vec3::ZERO, Vec3::X * s, Vec3::Y * s, Vec3::Z, n, back_c.0, back_c.1));
    tris.extend(patch(Vec3::ZERO, Vec3::Z * s, Vec3::Y * s, Vec3::X, n, left_c.0, left_c.1));
    tris.extend(patch(Vec3::X * s, Vec3::Z * s, Vec3::Y * s, -Vec3::X, n, right_c.0, right_c.1));
    // Fifteen materials: ρd over the colour wheel and two greys, ρs 0.04–0.18, α 0.06–0.22.
    let m: Vec<TexelParams> = (0..15)
        .map(|i| {
            let hue = i as f32 / 13.0 * 2.0 * PI;
            let rho_d = if i >= 13 {
                [0.35 + 0.3 * (i - 13) as f32; 3]
            } else {
                [0, 1, 2].map(|c| 0.45 + 0.3 * (hue + c as f32 * 2.0 * PI / 3.0).cos())
            };
            let rho_s = 0.04 + 0.14 * ((i * 7) % 15) as f32 / 14.0;
            let alpha = 0.06 + 0.16 * ((i * 4) % 15) as f32 / 14.0;
            mat(rho_d, rho_s, alpha)
        })
        .collect();
    let quarters = |first: usize| {
        let m = m.clone();
        Box::new(move |u: f32, v: f32| m[first + (u >= 0.5) as usize + 2 * (v >= 0.5) as usize])
            as Box<dyn Fn(f32, f32) -> TexelParams>
    };
    let stripes = {
        let m = m.clone();
        Box::new(move |u: f32, _: f32| m[12 + ((u * 3.0) as usize).min(2)])
    };
    let regions = vec![
        ChartPaint { chart: floor_c, material: quarters(0) },
        ChartPaint { chart: back_c, material: quarters(4) },
        ChartPaint { chart: left_c, material: quarters(8) },
        ChartPaint { chart: right_c, material: stripes },
    ];
    (Mesh::from_triangles(tris), paint(size, &regions))
}

/// The box's three stations, all on its open side: one high on the diagonal that sees every
/// face obliquely (diffuse-only light), one 8° off the floor's normal and one 8° off the back
/// wall's (their highlights within the rig's reach); the side walls show highlights only where
/// the rig reaches past the opposite wall.
fn box_cameras() -> Vec<(String, Camera)> {
    let s = BOX_SIDE;
    let h = 0.5 * s;
    let floor_c = Vec3::new(h, 0.0, h);
    let back_c = Vec3::new(h, h, 0.0);
    let mut floor = look(floor_c + off_normal(Vec3::Y, Vec3::Z).0 * 0.45, floor_c, 30.0);
    floor.up = Some((-Vec3::Z).into());
    let centre = Vec3::new(h, 0.35 * s, 0.35 * s);
    vec![
        ("diagonal".into(), look(centre + Vec3::new(0.35, 0.8, 1.0).normalize() * 0.55, centre, 42.0)),
        ("floor".into(), floor),
        ("back".into(), look(back_c + off_normal(Vec3::Z, Vec3::Y).0 * 0.45, back_c, 30.0)),
    ]
}

/// A station's view direction 8° off a plate's `normal`, leaning toward `toward` (its part
/// across the normal), and that lean.
fn off_normal(normal: Vec3, toward: Vec3) -> (Vec3, Vec3) {
    let lean = (toward - normal * toward.dot(normal)).normalize();
    (normal * 8f32.to_radians().cos() + lean * 8f32.to_radians().sin(), lean)
}

/// The corner's four stations: one on its diagonal that sees every plate at 55° (diffuse-only
/// light) and one 8° off each plate's normal, leaning toward the open side (highlights within
/// the rig's reach), as the fold's stations are.
fn corner_cameras() -> Vec<(String, Camera)> {
    let s = CORNER_SIDE;
    let diagonal = Vec3::ONE.normalize();
    let centre = Vec3::splat(0.35 * s);
    let station = |normal: Vec3, centre: Vec3| {
        let (dir, lean) = off_normal(normal, diagonal);
        let mut cam = look(centre + dir * 0.45, centre, 30.0);
        if normal.y > 0.5 {
            // Looking down at the floor: "up" is along the walls' diagonal, not the view.
            cam.up = Some((-lean).into());
        }
        cam
    };
    let h = 0.5 * s;
    vec![
        ("diagonal".into(), look(centre + diagonal * 0.55, centre, 40.0)),
        ("floor".into(), station(Vec3::Y, Vec3::new(h, 0.0, h))),
        ("wall_x".into(), station(Vec3::X, Vec3::new(0.0, h, h))),
        ("wall_z".into(), station(Vec3::Z, Vec3::new(h, h, 0.0))),
    ]
}

/// Twelve stations around an animal on its plate, every 30° at 35° elevation: on a curved
/// object a station's rig puts highlights only where the normal is within ~20° of its view, so
/// covering most of the surface with ≥ 2 highlights takes many viewpoints (a turntable).
fn animal_cameras() -> Vec<(String, Camera)> {
    let target = Vec3::new(0.02, 0.07, 0.0);
    (0..12)
        .map(|k| {
            let (a, el) = ((k as f32 * 30.0).to_radians(), 35f32.to_radians());
            let dir = Vec3::new(a.cos() * el.cos(), el.sin(), a.sin() * el.cos());
            (format!("az{:03}", k * 30), look(target + dir * 0.55, target, 34.0))
        })
        .collect()
}

/// A built-in scene: mesh, truth maps and camera stations (each with its own light rig, or all
/// under one shared rig).
pub struct SynthScene {
    /// Geometry with its UV atlas.
    pub mesh: Mesh,
    /// True reflectance.
    pub truth: ParamMaps,
    /// Camera stations by name.
    pub cameras: Vec<(String, Camera)>,
    /// A rig every station is shot under; `None`: the paper's rig around each station.
    pub rig: Option<Vec<Light>>,
    /// Whether the scene stands for real photographs: calibrated cameras (fx ≠ fy, principal
    /// point off centre) written as world_to_camera + intrinsics, and PNG images exposed so that
    /// the brightest highlights clip.
    pub real: bool,
    /// The surfaces' reflectance model.
    pub surface: Surface,
    /// A sensor model (sub-pixels, clipping, noise); `None`: the path tracer's radiance as it is.
    pub sensor: Option<Sensor>,
}

fn look(origin: Vec3, target: Vec3, fov_y_deg: f32) -> Camera {
    Camera::look_at(origin, target, Vec3::Y, fov_y_deg, 64, 64)
}

/// The fold's three stations: one on the bisector that sees both plates at 45° (diffuse-only
/// light), and one 8° off each plate's normal (highlights within the rig's reach).
fn fold_cameras() -> Vec<(String, Camera)> {
    let centre = Vec3::new(0.0, 0.0, 0.07);
    let plate = |side: f32| {
        let c = Vec3::new(side * 0.0707, 0.0, 0.0707);
        let az = (-side * (45.0f32 - 8.0)).to_radians();
        let dir = Vec3::new(az.sin(), 0.1, az.cos()).normalize();
        look(c + dir * 0.45, c, 30.0)
    };
    vec![
        ("mid".into(), look(Vec3::new(0.0, 0.12, 0.5), centre, 44.0)),
        ("a".into(), plate(-1.0)),
        ("b".into(), plate(1.0)),
    ]
}

/// Mesh, truth maps and cameras of a built-in scene with `size × size` texels.
pub fn scene(name: &str, size: u32) -> Result<SynthScene> {
    let plain = |mesh, truth, cameras| SynthScene {
        mesh,
        truth,
        cameras,
        rig: None,
        real: false,
        surface: Surface::Ward,
        sensor: None,
    };
    if name == "corner" {
        let (mesh, truth) = corner(size);
        return Ok(plain(mesh, truth, corner_cameras()));
    }
    if name == "box" {
        let (mesh, truth) = open_box(size);
        return Ok(plain(mesh, truth, box_cameras()));
    }
    if name == "duck" || name == "pig" {
        let (mesh, truth) = if name == "duck" { duck(size) } else { pig(size) };
        return Ok(plain(mesh, truth, animal_cameras()));
    }
    if name == "ball" || name == "ball-directional" {
        let (mesh, truth) = ball(size);
        let rig = Some(ball_rig(name == "ball-directional"));
        let (cameras, surface, sensor) = (ball_cameras(), Surface::Ward, None);
        return Ok(SynthScene { mesh, truth, cameras, rig, real: true, surface, sensor });
    }
    if name == "plastic-ball" {
        let (mesh, truth) = plastic_ball(size);
        return Ok(SynthScene {
            mesh,
            truth,
            cameras: ball_cameras(),
            rig: Some(ball_rig(false)),
            real: true,
            surface: Surface::Coated { ior: COAT_IOR },
            sensor: Some(PHOTO_SENSOR),
        });
    }
    if name == "fold-plastic" {
        // The glossy fold's shape and rig in one rough plastic: GGX α 0.12 under a clear coat of
        // index 1.5 over the glossy fold's base (the coated lobe's terms, as the plastic ball's).
        let truth = ParamMaps::uniform(size, size, [0.72, 0.68, 0.62], 1.0, 0.12)
            .with_lobe(Lobe::Ggx { ior: COAT_IOR });
        return Ok(SynthScene {
            surface: Surface::Coated { ior: COAT_IOR },
            ..plain(fold(0.2, 16, size), truth, fold_cameras())
        });
    }
    let (mesh, truth) = match name {
        "fold-diffuse" => (fold(0.2, 16, size), ParamMaps::uniform(size, size, [0.8, 0.8, 0.8], 0.0, 0.2)),
        "fold-glossy" => {
            (fold(0.2, 16, size), ParamMaps::uniform(size, size, [0.72, 0.68, 0.62], 0.12, 0.12))
        }
        other => {
            return Err(Error::Argument(format!(
                "unknown scene \"{other}\"; built-in scenes: {}",
                SCENES.join(", ")
            )))
        }
    };
    Ok(plain(mesh, truth, fold_cameras()))
}

/// The paper's rig: 60 point lights on a 10 × 6 grid at 5 cm spacing around the camera.
pub fn rig(cam: &Camera, intensity: f32) -> Vec<Light> {
    let frame = Frame::new(cam);
    let (right, up) = (frame.x_axis, frame.up());
    let mut lights = Vec::new();
    for j in 0..6 {
        for i in 0..10 {
            let p = frame.origin + right * (i as f32 - 4.5) * 0.05 + up * (j as f32 - 2.5) * 0.05;
            lights.push(Light::point(p, Vec3::splat(intensity)));
        }
    }
    lights
}

/// `cam` as a calibrated real camera: fy 0.3% above fx and the principal point off the image
/// centre (1.3% of the width right, 0.9% of the height up), in the version-2 form.
fn calibrated(cam: &Camera) -> Camera {
    let mut p = cam.pinhole();
    let (w, h) = (p.width as f64, p.height as f64);
    p.k.fy = p.k.fx * 1.003;
    p.k.cx = 0.5 * w + 0.013 * w;
    p.k.cy = 0.5 * h - 0.009 * h;
    Camera::from_pinhole(&p)
}

/// The xorshift64 stream of the images' noise and nudges, seeded by `seed`.
fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    }
}

/// Standard normal numbers (Box–Muller on the xorshift stream of `seed`).
fn gaussians(seed: u64) -> impl FnMut() -> f64 {
    let mut bits = xorshift(seed);
    let mut next = move || ((bits() >> 11) as f64 / (1u64 << 53) as f64).max(1e-300);
    move || (-2.0 * next().ln()).sqrt() * (2.0 * std::f64::consts::PI * next()).cos()
}

fn add_noise(img: &mut RgbImage, sigma: f32, seed: u64) {
    let mut gauss = gaussians(seed);
    for p in &mut img.pixels {
        for v in p.iter_mut() {
            let g = gauss();
            *v = (*v * (1.0 + sigma * g as f32)).max(0.0);
        }
    }
}

/// What `sensor` makes of the radiance `img`: shot and read noise on every lit pixel, then
/// clipping at `level`. The background (0) stays 0, as a masked photograph's does.
fn expose(img: &mut RgbImage, sensor: &Sensor, level: f32, seed: u64) {
    let mut gauss = gaussians(seed ^ 0x5E45_0A11);
    for p in &mut img.pixels {
        for v in p.iter_mut() {
            if *v <= 0.0 {
                continue;
            }
            let g = gauss() as f32;
            let var = sensor.shot_noise.powi(2) * level * *v + (sensor.read_noise * level).powi(2);
            *v = (*v + var.sqrt() * g).clamp(0.0, level);
        }
    }
}

/// Moves every channel of `img` to its next float below or above, or leaves it, by a seeded hash.
fn nudge_ulps(img: &mut RgbImage, seed: u64) {
    let mut bits = xorshift(seed);
    for p in &mut img.pixels {
        for v in p.iter_mut() {
            let step = (bits() % 3) as i64 - 1;
            if *v > 0.0 && v.is_finite() {
                *v = f32::from_bits((v.to_bits() as i64 + step) as u32);
            }
        }
    }
}

/// Writes a complete capture set of a built-in scene into `out`, images path-traced: every
/// camera station is shot under each light of its own rig.
pub fn write_capture(
    name: &str,
    out: &Path,
    opts: &SynthOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<()> {
    let SynthScene { mesh, truth, cameras: stations, rig: shared_rig, real, surface, sensor } =
        scene(name, opts.size)?;
    // With relief, the images see the turned normals and the capture the smooth mesh.
    let shaded = (opts.relief > 0.0).then(|| Scene::new(relief(&mesh, opts.relief), opts.size, opts.size));
    let scene = Scene::new(mesh, opts.size, opts.size);
    let mut truth = truth;
    if let Some(s) = &shaded {
        for (p, x) in truth.texels.iter_mut().zip(&s.atlas.texels) {
            p.set_normal(x.map(|x| x.normal));
        }
    }
    let mut cameras = BTreeMap::new();
    let mut lights = Vec::new();
    let mut shots = Vec::new();
    let (stations, shared_rig, own_cameras) = match &opts.rig {
        Some(dir) => {
            let rig = Capture::load(dir)?.desc;
            (rig.cameras.into_iter().collect(), Some(rig.lights), false)
        }
        None => (stations, shared_rig, true),
    };
    for (name, mut cam) in stations {
        if own_cameras {
            cam.width = opts.image;
            cam.height = opts.image;
            if real {
                cam = calibrated(&cam);
            }
        }
        let range = match &shared_rig {
            Some(r) => {
                lights = r.clone();
                0..r.len()
            }
            None => {
                let first = lights.len();
                lights.extend(rig(&cam, 0.25));
                first..lights.len()
            }
        };
        for li in range {
            if opts.lights.as_ref().is_some_and(|l| !l.contains(&li)) {
                continue;
            }
            shots.push(Shot::new(
                name.clone(),
                li,
                format!(
                    "images/{name}_l{li:03}.{}",
                    if opts.images == ImageKind::Exr { "exr" } else { "png" }
                ),
            ));
        }
        cameras.insert(name, cam);
    }
    if let Some(&bad) = opts.lights.as_ref().and_then(|l| l.iter().find(|&&l| l >= lights.len())) {
        return Err(Error::Argument(format!(
            "lights: {bad} is not in the {name} rig (its lights are 0 to {})",
            lights.len() - 1
        )));
    }
    scene.mesh.save_obj(&out.join("mesh.obj"))?;
    let covered: Vec<bool> = scene.atlas.texels.iter().map(Option::is_some).collect();
    truth.save(&out.join("truth"))?;
    crate::report::map_figures::save(&truth, &out.join("truth/figures"), &covered, None, None)?;
    if let Surface::Coated { ior } = surface {
        let f0 = pathtrace::fresnel(ior, 1.0);
        let note = format!(
            "# Truth of a coated surface\n\nThese maps are the truth of the model that rendered the \
             images, not of Ward's, so `capture.json` does not declare them: a dielectric coat of \
             index {ior} (GGX microfacets, Smith shadowing, exact Fresnel) over a Lambertian base.\n\n\
             - `diffuse.exr`: the base's albedo at normal incidence (ρd); at other angles it is \
             weighted by the coat's transmission in and out, (1 − F(θi))(1 − F(θo)) / (1 − F0)².\n\
             - `specular.exr`: ρs = 1, a clear coat of that index (F0 = {f0:.3}), in the coated \
             lobe's terms (`maps.json` says `ggx`; not a Ward ρs).\n\
             - `roughness.exr`: GGX α (not a Ward α).\n\n\
             Score an estimate on it by relighting (`estimate --holdout`), not by these maps.\n"
        );
        crate::util::fsutil::write_atomic(&out.join("truth/README.md"), note.as_bytes())?;
    }
    let mut rendered = Vec::new();
    let render = if opts.plan_only { &shots[..0] } else { &shots[..] };
    // The sensor's clipping level: its headroom over the brightest diffuse radiance.
    let mut saturation = sensor.map(|s| {
        let rho =
            truth.texels.iter().map(|t| t.rho_d.iter().fold(0.0f32, |m, v| m.max(*v))).fold(0.0, f32::max);
        let e = lights.iter().map(|l| l.emitter().incident(Vec3::ZERO).2.max_element()).fold(0.0, f32::max);
        s.headroom * rho * e / PI
    });
    for (k, shot) in render.iter().enumerate() {
        crate::util::cancel::check()?;
        let frame = Frame::new(&cameras[&shot.camera]);
        let light = lights[shot.light].emitter();
        let popts = PathOptions {
            spp: opts.spp,
            seed: opts.seed ^ (k as u64) << 32,
            surface,
            pixel_samples: sensor.map_or(1, |s| s.pixel_samples),
            ..Default::default()
        };
        let mut img = pathtrace::render(shaded.as_ref().unwrap_or(&scene), &truth, &frame, &light, &popts);
        if let (Some(s), Some(level)) = (sensor, saturation) {
            expose(&mut img, &s, level, opts.seed + k as u64);
        }
        if opts.noise > 0.0 {
            add_noise(&mut img, opts.noise, opts.seed + k as u64);
        }
        if opts.perturb != 0 {
            nudge_ulps(&mut img, opts.perturb ^ (k as u64) << 32);
        }
        if opts.images == ImageKind::Exr {
            image_io::write_rgb_exr(&out.join(&shot.image), &img)?;
        } else {
            rendered.push(img);
        }
        progress(k + 1, render.len());
    }
    if opts.images != ImageKind::Exr && !opts.plan_only {
        // PNG holds [0, 1]: scale every image and every light alike (radiance is linear in the
        // intensity) so the brightest pixel fits; a real-looking capture is exposed as a
        // photographer would, for the diffuse body, so the brightest highlights clip.
        let scale = if real {
            let mut v: Vec<f32> = rendered
                .iter()
                .flat_map(|i| i.pixels.iter().flatten().copied())
                .filter(|v| *v > 0.0)
                .collect();
            v.sort_by(f32::total_cmp);
            v.get(v.len().saturating_sub(1) * 995 / 1000).map_or(1.0, |q| 0.9 / q)
        } else {
            let max = rendered.iter().flat_map(|i| i.pixels.iter().flatten()).fold(0.0f32, |m, v| m.max(*v));
            if max > 0.98 {
                0.98 / max
            } else {
                1.0
            }
        };
        for l in &mut lights {
            *l = l.scaled(scale);
        }
        // PNG clips at 1, where the format's default saturation already says so.
        saturation = saturation.map(|l| l * scale).filter(|l| *l < 1.0);
        for (shot, img) in shots.iter().zip(&mut rendered) {
            img.pixels.iter_mut().flatten().for_each(|v| *v *= scale);
            write_png_image(&out.join(&shot.image), img, opts.images)?;
        }
    }
    let desc = CaptureDesc {
        // Version 1 where its fields say everything, so older readers keep reading them.
        format: if real { FORMAT } else { FORMAT_V1 }.into(),
        mesh: "mesh.obj".into(),
        texture: TextureSize { width: opts.size, height: opts.size },
        cameras,
        lights,
        shots,
        image_encoding: Some(if opts.images == ImageKind::Png8 {
            ImageEncoding::Srgb
        } else {
            ImageEncoding::Linear
        }),
        saturation: saturation.map(Saturation::All),
        // Truth in the estimator's terms only where the estimator's model made the images.
        truth: (surface == Surface::Ward).then(|| Truth {
            diffuse: "truth/diffuse.exr".into(),
            specular: "truth/specular.exr".into(),
            roughness: "truth/roughness.exr".into(),
        }),
    };
    // capture.json last: a folder without it is visibly unfinished.
    crate::capture::Capture::save_desc(out, &desc)
}
