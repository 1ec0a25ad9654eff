//! Observations in texel space: for every shot, each texel the camera sees and the light
//! reaches becomes one observation (radiance, light and view directions, direct irradiance).
//!
//! The geometry part runs on the GPU as ray batches (`trace_rays.wgsl`): the camera's primary
//! hits per pixel, camera visibility per texel (a ray from the texel to the camera meets nothing)
//! and light visibility per texel (a shadow ray). The host projects each texel into the image
//! and looks at the four pixels around the projection whose centre ray (the format defines a
//! pixel's value as the radiance along it) sees the texel's own surface — so pixels across a
//! silhouette or a crease are left out — and whose value is finite and ≥ 0.
//!
//! Where their normals all lie within [`FLAT`] of the texel's (a plane, or a curve many pixels
//! across), the observation is their bilinear average at the texel's own point, which averages
//! out noise. Elsewhere it is the nearest of them, taken with the geometry of the point its
//! centre ray meets: the light and view directions there, turned by the rotation that takes
//! that point's normal to the texel's, so that every angle to the texel's normal is the pixel's
//! own. Interpolating across normals that differ would blur a highlight a pixel or two across:
//! the average of a peak is lower and wider than the peak, and the fit's α comes out too large
//! (on the duck at 32² texels and 64² images the head's α 0.110 for a truth of 0.07; 0.070
//! this way).

use crate::capture::image_io::ShotImage;
use crate::capture::Capture;
use crate::error::{Error, Result};
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::{shadow_test, RayTracer};
use crate::gpu::GpuContext;
use crate::model::layout::{GpuRay, NONE};
use crate::scene::camera::Frame;
use crate::scene::Scene;
use glam::{Quat, Vec3};
use rayon::prelude::*;

/// Least cosine between the normal and the view or light direction for an observation.
pub const MIN_COS: f32 = 0.1;

/// Least share of the bilinear weight that usable pixels must carry for a sample.
pub const MIN_WEIGHT: f32 = 0.3;

/// Rays cast from each light to tell whether it sits inside the object.
const INSIDE_RAYS: u32 = 256;

/// `n` directions spread evenly over the sphere (Fibonacci lattice).
pub fn sphere_directions(n: u32) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Checks that none of `lights` is enclosed by the object: a light whose rays meet the back of
/// the surface in (almost) every direction lights nothing (backs absorb, capture-format.md).
fn check_lights_outside(
    gpu: &GpuContext,
    tracer: &RayTracer,
    scene: &Scene,
    scene_gpu: &SceneGpu,
    capture: &Capture,
    lights: &[usize],
) -> Result<()> {
    let dirs = sphere_directions(INSIDE_RAYS);
    for &l in lights {
        // A directional light stands outside every object.
        let crate::capture::Emitter::Point { position: p, .. } = capture.desc.lights[l].emitter() else {
            continue;
        };
        let rays: Vec<GpuRay> = dirs
            .iter()
            .map(|d| GpuRay { origin: p.into(), tmax: f32::MAX, dir: (*d).into(), _pad: 0 })
            .collect();
        let hits = tracer.trace(crate::gpu::GpuScene { gpu, scene, scene_gpu }, &rays)?;
        let backs = hits
            .iter()
            .zip(&dirs)
            .filter(|(h, d)| {
                h.tri != NONE && scene.mesh.triangles[h.tri as usize].face_normal().dot(**d) > 0.0
            })
            .count();
        if backs as f32 >= 0.95 * INSIDE_RAYS as f32 {
            return Err(Error::invalid(
                capture.root.join("capture.json"),
                format!(
                    "lights[{l}] at ({:.3}, {:.3}, {:.3}) is inside the object: {:.0}% of its rays meet the back of the surface, so it lights nothing; move it outside the mesh or drop its shots",
                    p.x,
                    p.y,
                    p.z,
                    backs as f32 * 100.0 / INSIDE_RAYS as f32
                ),
            ));
        }
    }
    Ok(())
}

/// What one camera's pixels see.
pub struct CameraView {
    /// Camera name in the capture.
    pub name: String,
    /// Its frame.
    pub frame: Frame,
    /// Per pixel: the surface point and normal seen, `None` for background.
    pub hits: Vec<Option<(Vec3, Vec3)>>,
    /// Per texel: in the image, unoccluded from the camera and facing it at a usable angle.
    pub visible: Vec<bool>,
}

/// Geometry of a capture: what every camera sees and what every light reaches, per texel.
pub struct Geometry {
    /// Cameras in the capture's (sorted) order.
    pub cameras: Vec<CameraView>,
    /// Per light of the capture: per texel, lit at a usable angle (empty for lights not traced).
    pub lit: Vec<Vec<bool>>,
}

/// Same surface: normals within ~25° and `q` near the tangent plane at `p`.
fn same_surface(p: Vec3, n: Vec3, q: Vec3, m: Vec3, footprint: f32) -> bool {
    n.dot(m) >= 0.9 && n.dot(q - p).abs() <= (0.1 * (q - p).length()).max(footprint)
}

impl Geometry {
    /// Traces camera and light visibility for `lights` (indices into the capture's lights).
    pub fn build(
        gpu: &GpuContext,
        tracer: &RayTracer,
        scene: &Scene,
        scene_gpu: &SceneGpu,
        capture: &Capture,
        lights: &[usize],
    ) -> Result<Geometry> {
        check_lights_outside(gpu, tracer, scene, scene_gpu, capture, lights)?;
        // Per texel: faces `target(p)` at a usable angle (by its shading normal) and a ray to it
        // meets nothing.
        let visible_from = |target: &dyn Fn(Vec3) -> Vec3| -> Result<Vec<bool>> {
            shadow_test(gpu, tracer, scene, scene_gpu, &|t| {
                let to = target(t.pos);
                (t.normal.dot((to - t.pos).normalize_or_zero()) >= MIN_COS).then_some((t.normal, to))
            })
        };
        let mut cameras = Vec::new();
        for (name, cam) in &capture.desc.cameras {
            let frame = Frame::new(cam);
            let (w, h) = (frame.width, frame.height);
            let rays: Vec<GpuRay> = (0..w * h)
                .map(|i| GpuRay {
                    origin: frame.origin.into(),
                    tmax: f32::MAX,
                    dir: frame.ray(i % w, i / w).into(),
                    _pad: 0,
                })
                .collect();
            let hits_raw = tracer.trace(crate::gpu::GpuScene { gpu, scene, scene_gpu }, &rays)?;
            let hits: Vec<Option<(Vec3, Vec3)>> = hits_raw
                .iter()
                .map(|hit| {
                    (hit.tri != NONE).then(|| {
                        let t = &scene.mesh.triangles[hit.tri as usize];
                        (t.point(hit.u, hit.v), t.normal(hit.u, hit.v))
                    })
                })
                .collect();
            let mut visible = visible_from(&|_| frame.origin)?;
            for (v, t) in visible.iter_mut().zip(&scene.atlas.texels) {
                *v = *v && t.is_some_and(|t| frame.in_frame(t.pos));
            }
            cameras.push(CameraView { name: name.clone(), frame, hits, visible });
        }
        // A camera that a used shot names must see some of the object.
        for view in &cameras {
            let used = capture.desc.shots.iter().any(|s| s.camera == view.name && lights.contains(&s.light));
            if used && !view.visible.iter().any(|v| *v) {
                let c = &capture.desc.cameras[&view.name];
                return Err(Error::invalid(
                    capture.root.join("capture.json"),
                    format!(
                        "camera \"{}\" ({}) sees no texel of the object; check its pose and field of view, or drop its shots",
                        view.name,
                        c.describe()
                    ),
                ));
            }
        }
        let mut lit = vec![Vec::new(); capture.desc.lights.len()];
        for &l in lights {
            let light = capture.desc.lights[l].emitter();
            lit[l] = visible_from(&|p| light.shadow_target(p, scene.center, scene.radius))?;
        }
        Ok(Geometry { cameras, lit })
    }

    /// Index of a camera by name.
    pub fn camera_index(&self, name: &str) -> Option<usize> {
        self.cameras.iter().position(|c| c.name == name)
    }
}

/// One texel seen in one shot.
#[derive(Clone, Copy, Debug)]
pub struct Observation {
    /// Shot index in the capture.
    pub shot: u32,
    /// Light index in the capture.
    pub light: u32,
    /// Camera index in [`Geometry::cameras`].
    pub camera: u32,
    /// Observed radiance (RGB).
    pub radiance: Vec3,
    /// Unit direction toward the light from the point the observation was taken at (the
    /// texel's own, or the nearest pixel's where the surface curves: the module's note), turned
    /// into the texel's frame as that point's normal turns into the texel's.
    pub wi: Vec3,
    /// Unit direction toward the camera from that point, turned likewise.
    pub wo: Vec3,
    /// Irradiance of the direct light at that point, I·cosθi/d² (RGB).
    pub e_direct: Vec3,
}

/// Every observation, grouped by texel.
pub struct Observations {
    /// `obs[start[t]..start[t + 1]]` are texel t's.
    pub start: Vec<u32>,
    /// All observations.
    pub obs: Vec<Observation>,
    /// `censored[censored_start[t]..censored_start[t + 1]]` are texel t's censored observations:
    /// views whose pixel clipped at the sensor's level. Their radiance is what the pixel
    /// recorded, a lower bound of what it saw (the prediction must reach it: a constraint, not a
    /// value). Only the specular fits use them; every other stage sees `obs` alone.
    pub censored: Vec<Observation>,
    /// Offsets into `censored`, as `start` is into `obs`.
    pub censored_start: Vec<u32>,
    /// Pixels masked because their value was NaN, infinite or negative.
    pub bad_pixels: usize,
}

impl Observations {
    /// Texel `t`'s observations.
    pub fn of(&self, t: usize) -> &[Observation] {
        &self.obs[self.start[t] as usize..self.start[t + 1] as usize]
    }

    /// Texel `t`'s censored observations (clipped pixels; none where `censored_start` is empty).
    pub fn censored_of(&self, t: usize) -> &[Observation] {
        match (self.censored_start.get(t), self.censored_start.get(t + 1)) {
            (Some(&a), Some(&b)) => &self.censored[a as usize..b as usize],
            _ => &[],
        }
    }

    /// Number of texels.
    pub fn texels(&self) -> usize {
        self.start.len() - 1
    }

    /// Per light of `lights`, the observations under it as (observation index, texel), in texel
    /// order: [`Self::of_light`] for every light in one pass.
    pub fn by_light(&self, lights: &[u32]) -> Vec<Vec<(u32, u32)>> {
        let mut slot = vec![usize::MAX; lights.iter().max().map_or(0, |&l| l as usize + 1)];
        for (i, &l) in lights.iter().enumerate() {
            slot[l as usize] = i;
        }
        let mut out = vec![Vec::new(); lights.len()];
        for t in 0..self.texels() {
            for (k, o) in self.of(t).iter().enumerate() {
                if let Some(&i) = slot.get(o.light as usize).filter(|&&i| i != usize::MAX) {
                    out[i].push((self.start[t] + k as u32, t as u32));
                }
            }
        }
        out
    }

    /// The observations under light `light`, as (observation index, texel), in texel order.
    pub fn of_light(&self, light: u32) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.texels()).flat_map(move |t| {
            let first = self.start[t] as usize;
            self.of(t)
                .iter()
                .enumerate()
                .filter(move |(_, o)| o.light == light)
                .map(move |(k, _)| (first + k, t))
        })
    }

    /// These observations less those `drop` picks (censored ones alike), with the index in
    /// `obs` of each one kept, for lists that run beside it (the indirect light).
    pub fn without(&self, drop: impl Fn(&Observation) -> bool) -> (Observations, Vec<u32>) {
        let (mut start, mut obs, mut index) = (vec![0u32], Vec::new(), Vec::new());
        let (mut censored_start, mut censored) = (vec![0u32], Vec::new());
        for t in 0..self.texels() {
            for (k, o) in self.of(t).iter().enumerate().filter(|(_, o)| !drop(o)) {
                obs.push(*o);
                index.push(self.start[t] + k as u32);
            }
            start.push(obs.len() as u32);
            censored.extend(self.censored_of(t).iter().filter(|o| !drop(o)));
            censored_start.push(censored.len() as u32);
        }
        if self.censored_start.is_empty() {
            censored_start.clear();
        }
        (Observations { start, obs, censored, censored_start, bad_pixels: self.bad_pixels }, index)
    }

    /// Samples every shot of `capture` whose light is in `lights` (indices into the capture's
    /// lights, each traced in `geo`).
    pub fn build(scene: &Scene, capture: &Capture, geo: &Geometry, lights: &[usize]) -> Result<Observations> {
        let n_texels = scene.atlas.texels.len();
        let shots: Vec<(usize, &crate::capture::Shot)> =
            capture.desc.shots.iter().enumerate().filter(|(_, s)| lights.contains(&s.light)).collect();
        let mut per_shot: Vec<(Vec<Vec<Sampled>>, usize)> = shots
            .par_iter()
            .map(|&(si, shot)| -> Result<(Vec<Vec<Sampled>>, usize)> {
                crate::util::cancel::check()?;
                let path = capture.path(&shot.image);
                let ci = geo.camera_index(&shot.camera).ok_or_else(|| {
                    Error::invalid(
                        capture.root.join("capture.json"),
                        format!("shot {si} names unknown camera \"{}\"", shot.camera),
                    )
                })?;
                let view = &geo.cameras[ci];
                let img = capture.shot_image(si)?;
                let bad = img.bad;
                if bad > 0 {
                    log::warn!(
                        "{}: {bad} of {} pixels are NaN, infinite or negative; they are masked (not used)",
                        path.display(),
                        img.image.pixels.len()
                    );
                }
                if img.clipped > 0 {
                    log::info!(
                        "{}: {} clipped pixels (at the saturation level) give no observation",
                        path.display(),
                        img.clipped
                    );
                }
                let light = capture.desc.lights[shot.light].emitter();
                let lit = &geo.lit[shot.light];
                let mut out: Vec<Vec<Sampled>> = vec![Vec::new(); n_texels.div_ceil(GROUP_TEXELS)];
                for (t, texel) in scene.atlas.texels.iter().enumerate() {
                    let Some(texel) = texel else { continue };
                    // Border texels that a chart only touches stand for a point on its edge (a
                    // crease, a rim): their neighbourhood is half another surface. They are
                    // filled from the chart's inner texels instead.
                    if !texel.centre_inside || !view.visible[t] || !lit[t] {
                        continue;
                    }
                    let Some((pixel, clipped)) = sample(&img, view, texel.pos, texel.normal) else {
                        continue;
                    };
                    let (wi, _, e) = light.incident(pixel.pos);
                    let wo = (view.frame.origin - pixel.pos).normalize();
                    let (cos_i, cos_o) = (pixel.normal.dot(wi), pixel.normal.dot(wo));
                    if cos_i <= 0.0 || cos_o <= 0.0 {
                        continue;
                    }
                    let (wi, wo) = if pixel.normal == texel.normal {
                        (wi, wo)
                    } else {
                        let turn = Quat::from_rotation_arc(pixel.normal, texel.normal);
                        ((turn * wi).normalize(), (turn * wo).normalize())
                    };
                    let radiance = pixel.radiance;
                    let e_direct = e * cos_i;
                    out[t / GROUP_TEXELS].push((
                        t as u32,
                        clipped,
                        Observation {
                            shot: si as u32,
                            light: shot.light as u32,
                            camera: ci as u32,
                            radiance,
                            wi,
                            wo,
                            e_direct,
                        },
                    ));
                }
                Ok((out, bad))
            })
            .collect::<Result<_>>()?;
        let bad_pixels = per_shot.iter().map(|(_, bad)| bad).sum();
        let (start, obs, censored_start, censored) = group_by_texel(&mut per_shot, n_texels);
        Ok(Observations { start, obs, censored, censored_start, bad_pixels })
    }
}

/// One shot's observation of a texel: the texel, whether it is censored (a clipped pixel), the
/// observation.
type Sampled = (u32, bool, Observation);

/// Texels per block of a shot's samples: the samples are grouped by texel a block at a time, each
/// block's let go as it is copied, so that they and the grouped observations are not all held
/// at once (twice the observations' memory).
const GROUP_TEXELS: usize = 1 << 12;

/// Bytes of samples let go between two hand-backs of freed memory to the system.
const GIVE_BACK_BYTES: usize = 64 << 20;

/// Every shot's samples (per shot, per block of [`GROUP_TEXELS`] texels, in texel order) grouped
/// by texel in shot order: the observations' offsets and list, then the censored ones'. Empties
/// the blocks as it goes.
fn group_by_texel(
    per_shot: &mut [(Vec<Vec<Sampled>>, usize)],
    n_texels: usize,
) -> (Vec<u32>, Vec<Observation>, Vec<u32>, Vec<Observation>) {
    let mut starts = [vec![0u32; n_texels + 1], vec![0u32; n_texels + 1]];
    for (blocks, _) in per_shot.iter() {
        for (t, c, _) in blocks.iter().flatten() {
            starts[*c as usize][*t as usize + 1] += 1;
        }
    }
    for start in &mut starts {
        for i in 0..n_texels {
            start[i + 1] += start[i];
        }
    }
    let mut lists: [Vec<Observation>; 2] =
        [Vec::with_capacity(starts[0][n_texels] as usize), Vec::with_capacity(starts[1][n_texels] as usize)];
    let blocks = per_shot.first().map_or(0, |(b, _)| b.len());
    let mut freed = 0;
    for b in 0..blocks {
        let first = b * GROUP_TEXELS;
        let texels = first..(first + GROUP_TEXELS).min(n_texels);
        for (class, list) in lists.iter_mut().enumerate() {
            let base = starts[class][texels.start] as usize;
            let mut fill: Vec<usize> =
                starts[class][texels.clone()].iter().map(|&s| s as usize - base).collect();
            let len = starts[class][texels.end] as usize - base;
            let mut block: Vec<Option<Observation>> = vec![None; len];
            for (shot_blocks, _) in per_shot.iter() {
                for (t, c, o) in &shot_blocks[b] {
                    if *c as usize == class {
                        let slot = &mut fill[*t as usize - first];
                        block[*slot] = Some(*o);
                        *slot += 1;
                    }
                }
            }
            list.extend(block.into_iter().map(|o| o.expect("every slot filled")));
        }
        for (shot_blocks, _) in per_shot.iter_mut() {
            freed += shot_blocks[b].capacity() * std::mem::size_of::<Sampled>();
            shot_blocks[b] = Vec::new();
        }
        if freed >= GIVE_BACK_BYTES {
            crate::util::memory::give_back_freed();
            freed = 0;
        }
    }
    let [start, censored_start] = starts;
    let [obs, censored] = lists;
    (start, obs, censored_start, censored)
}

/// What an observation saw: its radiance and the point and shading normal it was seen at.
struct PixelSample {
    radiance: Vec3,
    pos: Vec3,
    normal: Vec3,
}

/// Most angle (radians) between the texel's normal and those of the pixels around its
/// projection for the pixels to be interpolated: a tenth of a lobe of α = 0.05, under which the
/// average over them is the lobe at the texel's centre within 1% at its peak.
pub const FLAT: f32 = 0.005;

/// The radiance at the projection of `pos`, from the four pixels around it that are usable and
/// see its surface: where their normals are all within [`FLAT`] of `normal` (a plane, or a curve
/// many pixels across), their bilinear average at the texel's own point and normal, which
/// averages out noise; elsewhere the nearest of them, at the point and normal its centre ray
/// meets, since an average over normals that differ would blur a highlight. None where those
/// pixels carry less than [`MIN_WEIGHT`] of the bilinear weight. Where one of the four is
/// clipped (a highlight there is cut off), the heaviest clipped one, at its own point and normal,
/// as a censored sample (`true`): its value is a lower bound, not a measurement.
fn sample(img: &ShotImage, view: &CameraView, pos: Vec3, normal: Vec3) -> Option<(PixelSample, bool)> {
    let f = &view.frame;
    let (px, py, z) = f.project(pos)?;
    let (px, py) = (px - 0.5, py - 0.5);
    let (x0, y0) = (px.floor(), py.floor());
    let (fx, fy) = (px - x0, py - y0);
    let footprint = 2.0 * f.pixel_size(z);
    let (mut sum, mut weight, mut flat) = (Vec3::ZERO, 0.0f32, true);
    let mut nearest: Option<(f32, usize, Vec3, Vec3)> = None;
    let mut clipped: Option<(f32, usize, Vec3, Vec3)> = None;
    for (dx, dy, wgt) in
        [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)]
    {
        let (ix, iy) = (x0 as i64 + dx, y0 as i64 + dy);
        if ix < 0 || iy < 0 || ix >= f.width as i64 || iy >= f.height as i64 || wgt <= 0.0 {
            continue;
        }
        let i = (iy * f.width as i64 + ix) as usize;
        let Some((q, m)) = view.hits[i] else { continue };
        if !same_surface(pos, normal, q, m, footprint) {
            continue;
        }
        if img.saturated[i] {
            if clipped.is_none_or(|(w, ..)| wgt > w) {
                clipped = Some((wgt, i, q, m));
            }
            continue;
        }
        if !img.usable[i] {
            continue;
        }
        sum += Vec3::from(img.image.pixels[i]) * wgt;
        weight += wgt;
        flat &= m.dot(normal) >= FLAT.cos();
        // Ties go to the first in this fixed order.
        if nearest.is_none_or(|(w, ..)| wgt > w) {
            nearest = Some((wgt, i, q, m));
        }
    }
    if let Some((_, i, q, m)) = clipped {
        return Some((PixelSample { radiance: Vec3::from(img.image.pixels[i]), pos: q, normal: m }, true));
    }
    if weight < MIN_WEIGHT {
        return None;
    }
    if flat {
        return Some((PixelSample { radiance: sum / weight, pos, normal }, false));
    }
    let (_, i, q, m) = nearest?;
    Some((PixelSample { radiance: Vec3::from(img.image.pixels[i]), pos: q, normal: m }, false))
}

/// How an observation can be used (the paper's T_diff, T_spec, T_none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// The specular lobe is negligible: ρd alone explains the radiance.
    Diffuse,
    /// A strong highlight is expected.
    Specular,
    /// Neither: in the lobe's tail.
    None,
}

/// Thresholds of the classification, on the lobe's shape exp(−tan²θh/α²) (1 at the peak).
#[derive(Clone, Copy, Debug)]
pub struct ClassifyOptions {
    /// T_diff when tanθh ≥ `diffuse_tan` · α (lobe ≤ e^(−9) ≈ 1.2·10⁻⁴ of its peak at 3).
    pub diffuse_tan: f32,
    /// T_spec when tanθh ≤ `specular_tan` · α (lobe ≥ e^(−2) ≈ 14% of its peak at √2).
    pub specular_tan: f32,
    /// Range the roughness guess is clamped to before classifying.
    pub alpha_range: (f32, f32),
}

impl Default for ClassifyOptions {
    fn default() -> Self {
        ClassifyOptions { diffuse_tan: 3.0, specular_tan: std::f32::consts::SQRT_2, alpha_range: (0.03, 0.3) }
    }
}

/// Class of an observation at normal `n` given the roughness guess `alpha`.
pub fn classify(n: Vec3, wi: Vec3, wo: Vec3, alpha: f32, opts: &ClassifyOptions) -> Class {
    let a = alpha.clamp(opts.alpha_range.0, opts.alpha_range.1);
    let h = (wi + wo).normalize_or_zero();
    let c = n.dot(h).clamp(-1.0, 1.0);
    if c <= 0.0 {
        return Class::Diffuse;
    }
    let tan = (1.0 - c * c).max(0.0).sqrt() / c;
    if tan >= opts.diffuse_tan * a {
        Class::Diffuse
    } else if tan <= opts.specular_tan * a {
        Class::Specular
    } else {
        Class::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(light: u32, v: f32) -> Observation {
        Observation {
            shot: light,
            light,
            camera: 0,
            radiance: Vec3::splat(v),
            wi: Vec3::Z,
            wo: Vec3::Z,
            e_direct: Vec3::ONE,
        }
    }

    #[test]
    fn observations_without_some_lights_keep_the_rest_and_their_places() {
        // Three texels: lights (0, 1, 2), none, (1); texel 0 has a clipped view under light 1.
        let obs = Observations {
            start: vec![0, 3, 3, 4],
            obs: vec![seen(0, 0.1), seen(1, 0.2), seen(2, 0.3), seen(1, 0.4)],
            censored: vec![seen(1, 0.9)],
            censored_start: vec![0, 1, 1, 1],
            bad_pixels: 2,
        };
        let (kept, index) = obs.without(|o| o.light == 1);
        assert_eq!(kept.start, vec![0, 2, 2, 2]);
        assert_eq!(index, vec![0, 2], "each kept one's place in the whole list");
        assert_eq!(kept.of(0).iter().map(|o| o.light).collect::<Vec<_>>(), vec![0, 2]);
        assert!(kept.of(2).is_empty() && kept.censored.is_empty());
        assert_eq!(kept.censored_start, vec![0, 0, 0, 0]);
        assert_eq!(kept.bad_pixels, 2);
        let (all, index) = obs.without(|_| false);
        assert_eq!(
            (all.start, all.censored_start, index),
            (obs.start.clone(), obs.censored_start.clone(), vec![0, 1, 2, 3])
        );
    }
}
