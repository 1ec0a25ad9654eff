//! An independent CPU path tracer: the ground-truth renderer for synthetic captures and the
//! oracle of the photon-mapping renderer. It shares only the scene loading (mesh, BVH, texel
//! lookup) with the estimator; its BRDF code, sampling and RNG are its own, and it estimates the
//! indirect light by path tracing with next-event estimation rather than by photon density.

use crate::bvh::Bvh;
use crate::camera::Frame;
use crate::capture::image_io::RgbImage;
use crate::capture::Emitter;
use crate::cpu::trace_rays::texel_of;
use crate::layout::{TexelParams, NONE};
use crate::maps::ParamMaps;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Path tracing settings.
#[derive(Clone, Copy, Debug)]
pub struct PathOptions {
    /// Paths per pixel.
    pub spp: u32,
    /// Longest path (surface hits).
    pub max_depth: u32,
    /// Seed.
    pub seed: u64,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions { spp: 64, max_depth: 12, seed: 7 }
    }
}

/// SplitMix64: a different generator from the GPU's PCG hash, on purpose.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Ward BRDF written out from the spec again: f = ρd/π + ρs e^{−tan²θh/α²} / (4πα²√(cosθi cosθo)).
fn brdf(p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    let (ci, co) = (n.dot(wi), n.dot(wo));
    if ci <= 0.0 || co <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (wi + wo).normalize();
    let cos_h = n.dot(h).clamp(1e-6, 1.0);
    let theta = cos_h.acos();
    let spec = (-(theta.tan().powi(2)) / (p.alpha * p.alpha)).exp()
        / (4.0 * PI * p.alpha * p.alpha * (ci * co).sqrt());
    Vec3::from(p.rho_d) / PI + Vec3::splat(p.rho_s * spec)
}

fn frame_of(n: Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() > 0.9 { Vec3::Y } else { Vec3::X };
    let t = n.cross(a).normalize();
    (t, n.cross(t))
}

/// Mixture of cosine and Ward half-vector sampling; returns (direction, pdf).
/// `u` are three uniform numbers: the lobe choice and the 2-D direction.
fn sample(p: &TexelParams, n: Vec3, wo: Vec3, u: [f32; 3]) -> Option<(Vec3, f32)> {
    let spec_prob = if p.rho_s > 0.0 { 0.5 } else { 0.0 };
    let (t, b) = frame_of(n);
    let [u1, u2, u3] = u;
    let wi = if u1 < spec_prob {
        let theta = (p.alpha * (-(1.0 - u2).ln()).sqrt()).atan();
        let phi = 2.0 * PI * u3;
        let h = (t * phi.cos() + b * phi.sin()) * theta.sin() + n * theta.cos();
        2.0 * wo.dot(h) * h - wo
    } else {
        let (r, phi) = (u2.sqrt(), 2.0 * PI * u3);
        t * r * phi.cos() + b * r * phi.sin() + n * (1.0 - u2).max(0.0).sqrt()
    };
    let ci = n.dot(wi);
    if ci <= 0.0 {
        return None;
    }
    let h = (wi + wo).normalize();
    let cos_h = n.dot(h).max(1e-6);
    let tan2 = (1.0 - cos_h * cos_h) / (cos_h * cos_h);
    let pdf_h = (-tan2 / (p.alpha * p.alpha)).exp() / (PI * p.alpha * p.alpha * cos_h.powi(3));
    let pdf_spec = pdf_h / (4.0 * wo.dot(h).max(1e-6));
    Some((wi, spec_prob * pdf_spec + (1.0 - spec_prob) * ci / PI))
}

fn lookup<'a>(scene: &Scene, maps: &'a ParamMaps, uv: glam::Vec2) -> &'a TexelParams {
    &maps.texels[texel_of(uv, scene.tex_w(), scene.tex_h()) as usize]
}

/// Radiance along the ray (o, d) under one light.
#[expect(clippy::too_many_arguments, reason = "the per-path state of a small recursive estimator")]
fn radiance(
    scene: &Scene,
    bvh: &Bvh,
    maps: &ParamMaps,
    light: &Emitter,
    o: Vec3,
    d: Vec3,
    opts: &PathOptions,
    rng: &mut SplitMix,
    direct: bool,
    first: Option<[f32; 3]>,
) -> Vec3 {
    let (mut o, mut d) = (o, d);
    let mut throughput = Vec3::ONE;
    let mut total = Vec3::ZERO;
    for depth in 0..opts.max_depth {
        let hit = bvh.trace_closest(o, d, f32::MAX);
        if hit.tri == NONE {
            break;
        }
        let s = bvh.surface_at(o, d, &hit);
        if s.geo_normal.dot(d) >= 0.0 {
            break; // back faces are black and absorb
        }
        let wo = -d;
        let n = s.normal;
        let p = lookup(scene, maps, s.uv);
        // Next-event estimation toward the light; the offset grows with the hit's own error
        // (a far camera's rays).
        let (wl, dist, e) = light.incident(s.pos);
        let eps = scene.eps + s.err;
        if (direct || depth > 0) && s.geo_normal.dot(wl) > 0.0 && n.dot(wl) > 0.0 {
            let origin = s.pos + s.geo_normal * eps;
            if !bvh.trace_any(origin, wl, dist.min(f32::MAX) - 2.0 * eps) {
                total += throughput * brdf(p, n, wl, wo) * e * n.dot(wl);
            }
        }
        let u = match (depth, first) {
            (0, Some(u)) => u,
            _ => [rng.next(), rng.next(), rng.next()],
        };
        let Some((wi, pdf)) = sample(p, n, wo, u) else { break };
        if wi.dot(s.geo_normal) <= 0.0 || pdf <= 0.0 {
            break;
        }
        throughput *= brdf(p, n, wi, wo) * n.dot(wi) / pdf;
        if depth >= 2 {
            let q = throughput.max_element().min(0.95);
            if rng.next() >= q {
                break;
            }
            throughput /= q;
        }
        o = s.pos + s.geo_normal * eps;
        d = wi;
    }
    total
}

/// Sample `k` of `n` for the first bounce: alternate lobes (half the samples each, matching the
/// mixture's probability ½, so the mixture-pdf estimator stays unbiased) and stratify the 2-D
/// direction on a √(n/2) grid per lobe; samples beyond the grid are uniform.
fn stratified(k: u32, n: u32, rng: &mut SplitMix) -> [f32; 3] {
    let lobe = k % 2;
    let j = k / 2;
    let per = n.div_ceil(2);
    let m = (per as f32).sqrt().floor().max(1.0) as u32;
    let u1 = if lobe == 0 { 0.25 } else { 0.75 };
    if j < m * m {
        let (cx, cy) = (j % m, j / m);
        [u1, (cx as f32 + rng.next()) / m as f32, (cy as f32 + rng.next()) / m as f32]
    } else {
        [u1, rng.next(), rng.next()]
    }
}

/// Renders one view under one light: pixel-centre rays, as the capture format defines pixels.
pub fn render(
    scene: &Scene,
    maps: &ParamMaps,
    frame: &Frame,
    light: &Emitter,
    opts: &PathOptions,
) -> RgbImage {
    render_parts(scene, maps, frame, light, opts, true)
}

/// As [`render`], optionally without the direct light of the first hit (indirect only).
pub fn render_parts(
    scene: &Scene,
    maps: &ParamMaps,
    frame: &Frame,
    light: &Emitter,
    opts: &PathOptions,
    direct: bool,
) -> RgbImage {
    let bvh = &scene.bvh;
    let pixels = (0..frame.width * frame.height)
        .into_par_iter()
        .map(|i| {
            let (px, py) = (i % frame.width, i / frame.width);
            let d = frame.ray(px, py);
            let mut rng = SplitMix(opts.seed ^ (i as u64).wrapping_mul(0x2545F4914F6CDD1D));
            // The direct light at the pixel-centre hit is deterministic: computed once.
            let once = PathOptions { max_depth: 1, ..*opts };
            let lit = if direct {
                radiance(scene, bvh, maps, light, frame.origin, d, &once, &mut rng, true, Some([0.0; 3]))
            } else {
                Vec3::ZERO
            };
            // Every sample goes to the indirect light, the first bounce stratified; an even count
            // keeps the two lobes' shares at exactly ½.
            let spp = opts.spp.max(2).next_multiple_of(2);
            let mut sum = Vec3::ZERO;
            for k in 0..spp {
                let u = stratified(k, spp, &mut rng);
                sum += radiance(scene, bvh, maps, light, frame.origin, d, opts, &mut rng, false, Some(u));
            }
            (lit + sum / spp as f32).into()
        })
        .collect();
    RgbImage { width: frame.width, height: frame.height, pixels }
}
