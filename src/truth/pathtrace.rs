//! An independent CPU path tracer: the ground-truth renderer for synthetic captures and the
//! oracle of the photon-mapping renderer. It shares only the scene loading (mesh, BVH, texel
//! lookup) with the estimator; its BRDF code, sampling and RNG are its own, and it estimates the
//! indirect light by path tracing with next-event estimation rather than by photon density.
//!
//! Besides the Ward model the estimator fits, it renders a material the estimator does not fit
//! ([`Surface::Coated`]: a dielectric coat over a diffuse base, GGX specular with Fresnel), so
//! that a synthetic capture can stand for real photographs without an inverse crime.

use crate::capture::image_io::RgbImage;
use crate::capture::Emitter;
use crate::cpu::trace_rays::texel_of;
use crate::model::layout::{TexelParams, NONE};
use crate::model::maps::ParamMaps;
use crate::scene::camera::Frame;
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
    /// The surfaces' reflectance model.
    pub surface: Surface,
    /// Sub-pixel positions per side over which the direct light is averaged (1: the pixel
    /// centre only). Above 1, a pixel on the silhouette mixes object and background, as a
    /// camera's does.
    pub pixel_samples: u32,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions { spp: 64, max_depth: 12, seed: 7, surface: Surface::Ward, pixel_samples: 1 }
    }
}

/// The reflectance model a texel's parameters are read in.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Surface {
    /// Isotropic Ward: ρd/π + ρs e^{−tan²θh/α²} / (4πα²√(cosθi cosθo)), the estimator's model.
    #[default]
    Ward,
    /// "Rough plastic": a smooth-interface dielectric coat of index `ior` (GGX microfacets of
    /// roughness α, Smith shadowing, exact Fresnel) over a Lambertian base of albedo ρd, whose
    /// light is weighted by the coat's transmission in and out, normalised so that the base's
    /// albedo at normal incidence is ρd. ρs is not used: the coat's Fresnel sets the specular
    /// (F0 = ((ior − 1)/(ior + 1))²).
    Coated {
        /// Refractive index of the coat.
        ior: f32,
    },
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

/// The BRDF of `surface` with the texel's parameters `p`.
pub fn brdf(surface: Surface, p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    match surface {
        Surface::Ward => ward(p, n, wi, wo),
        Surface::Coated { ior } => coated(ior, p, n, wi, wo),
    }
}

/// Unpolarised Fresnel reflectance of a dielectric of index `ior` seen from air at cos θ = `c`.
pub fn fresnel(ior: f32, c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    let s2 = (1.0 - c * c) / (ior * ior);
    if s2 >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - s2).sqrt();
    let rs = (c - ior * ct) / (c + ior * ct);
    let rp = (ior * c - ct) / (ior * c + ct);
    0.5 * (rs * rs + rp * rp)
}

/// GGX (Trowbridge–Reitz) normal distribution at cos θh = `c`.
fn ggx_d(alpha: f32, c: f32) -> f32 {
    let a2 = alpha * alpha;
    let t = c * c * (a2 - 1.0) + 1.0;
    a2 / (PI * t * t)
}

/// Smith's GGX shadowing of one direction at cos θ = `c`.
fn ggx_g1(alpha: f32, c: f32) -> f32 {
    let a2 = alpha * alpha;
    2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt())
}

/// The coated surface: F(wi·h) D G / (4 cosθi cosθo) + ρd/π (1 − F(θi))(1 − F(θo)) / (1 − F0)².
fn coated(ior: f32, p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    let (ci, co) = (n.dot(wi), n.dot(wo));
    if ci <= 0.0 || co <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (wi + wo).normalize();
    let alpha = p.alpha.max(1e-4);
    let spec = fresnel(ior, wi.dot(h))
        * ggx_d(alpha, n.dot(h).clamp(0.0, 1.0))
        * ggx_g1(alpha, ci)
        * ggx_g1(alpha, co)
        / (4.0 * ci * co);
    let t0 = 1.0 - fresnel(ior, 1.0);
    let transmit = (1.0 - fresnel(ior, ci)) * (1.0 - fresnel(ior, co)) / (t0 * t0);
    Vec3::from(p.rho_d) * (transmit / PI) + Vec3::splat(spec)
}

/// Ward BRDF written out from the spec again: f = ρd/π + ρs e^{−tan²θh/α²} / (4πα²√(cosθi cosθo)).
fn ward(p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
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

/// Mixture of cosine and half-vector sampling of the surface's lobe (Ward's or GGX);
/// returns (direction, pdf). `u` are three uniform numbers: the lobe choice and the 2-D
/// direction.
fn sample(surface: Surface, p: &TexelParams, n: Vec3, wo: Vec3, u: [f32; 3]) -> Option<(Vec3, f32)> {
    if let Surface::Coated { .. } = surface {
        return sample_ggx(p.alpha.max(1e-4), n, wo, u);
    }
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

/// Half of the samples from GGX's distribution of half-vectors (pdf D cos θh / (4 wo·h)), half
/// cosine-weighted.
fn sample_ggx(alpha: f32, n: Vec3, wo: Vec3, u: [f32; 3]) -> Option<(Vec3, f32)> {
    let (t, b) = frame_of(n);
    let [u1, u2, u3] = u;
    let phi = 2.0 * PI * u3;
    let wi = if u1 < 0.5 {
        let theta = (alpha * (u2 / (1.0 - u2).max(1e-7)).sqrt()).atan();
        let h = (t * phi.cos() + b * phi.sin()) * theta.sin() + n * theta.cos();
        2.0 * wo.dot(h) * h - wo
    } else {
        let r = u2.sqrt();
        t * r * phi.cos() + b * r * phi.sin() + n * (1.0 - u2).max(0.0).sqrt()
    };
    let ci = n.dot(wi);
    if ci <= 0.0 {
        return None;
    }
    let h = (wi + wo).normalize();
    let cos_h = n.dot(h).clamp(0.0, 1.0);
    let pdf_spec = ggx_d(alpha, cos_h) * cos_h / (4.0 * wo.dot(h).max(1e-6));
    Some((wi, 0.5 * pdf_spec + 0.5 * ci / PI))
}

fn lookup<'a>(scene: &Scene, maps: &'a ParamMaps, uv: glam::Vec2) -> &'a TexelParams {
    &maps.texels[texel_of(uv, scene.tex_w(), scene.tex_h()) as usize]
}

/// What a path is traced through: the scene, its maps and the one light.
#[derive(Clone, Copy)]
struct World<'a> {
    scene: &'a Scene,
    maps: &'a ParamMaps,
    light: &'a Emitter,
}

/// Radiance along the ray (o, d) in `world`.
fn radiance(
    world: World,
    (o, d): (Vec3, Vec3),
    opts: &PathOptions,
    rng: &mut SplitMix,
    direct: bool,
    first: Option<[f32; 3]>,
) -> Vec3 {
    let World { scene, maps, light } = world;
    let bvh = &scene.bvh;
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
                total += throughput * brdf(opts.surface, p, n, wl, wo) * e * n.dot(wl);
            }
        }
        let u = match (depth, first) {
            (0, Some(u)) => u,
            _ => [rng.next(), rng.next(), rng.next()],
        };
        let Some((wi, pdf)) = sample(opts.surface, p, n, wo, u) else { break };
        if wi.dot(s.geo_normal) <= 0.0 || pdf <= 0.0 {
            break;
        }
        throughput *= brdf(opts.surface, p, n, wi, wo) * n.dot(wi) / pdf;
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
    let world = World { scene, maps, light };
    let pixels = (0..frame.width * frame.height)
        .into_par_iter()
        .map(|i| {
            let (px, py) = (i % frame.width, i / frame.width);
            let d = frame.ray(px, py);
            let mut rng = SplitMix(opts.seed ^ (i as u64).wrapping_mul(0x2545F4914F6CDD1D));
            // The direct light at a hit is deterministic: computed once per sub-pixel position.
            let once = PathOptions { max_depth: 1, ..*opts };
            let n = opts.pixel_samples.max(1);
            let lit = if !direct {
                Vec3::ZERO
            } else if n == 1 {
                radiance(world, (frame.origin, d), &once, &mut rng, true, Some([0.0; 3]))
            } else {
                let mut sum = Vec3::ZERO;
                for k in 0..n * n {
                    let x = px as f32 + ((k % n) as f32 + 0.5) / n as f32;
                    let y = py as f32 + ((k / n) as f32 + 0.5) / n as f32;
                    let d = frame.ray_at(x, y);
                    sum += radiance(world, (frame.origin, d), &once, &mut rng, true, Some([0.0; 3]));
                }
                sum / (n * n) as f32
            };
            // Every sample goes to the indirect light, the first bounce stratified; an even count
            // keeps the two lobes' shares at exactly ½.
            let spp = opts.spp.max(2).next_multiple_of(2);
            let mut sum = Vec3::ZERO;
            for k in 0..spp {
                let u = stratified(k, spp, &mut rng);
                sum += radiance(world, (frame.origin, d), opts, &mut rng, false, Some(u));
            }
            (lit + sum / spp as f32).into()
        })
        .collect();
    RgbImage { width: frame.width, height: frame.height, pixels }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(rho_d: f32, alpha: f32) -> TexelParams {
        TexelParams { rho_d: [rho_d; 3], rho_s: 0.0, alpha, ..Default::default() }
    }

    /// Directional albedo ∫ f cos θi dωi of `surface` toward `wo`, by midpoint quadrature over
    /// (cos θ, φ) on a fine grid: a reference that shares nothing with the sampler.
    fn albedo_quadrature(surface: Surface, p: &TexelParams, wo: Vec3) -> f32 {
        let (nt, np) = (2000, 400);
        let mut sum = 0.0f64;
        for i in 0..nt {
            let c = (i as f32 + 0.5) / nt as f32;
            let s = (1.0 - c * c).sqrt();
            for j in 0..np {
                let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
                let wi = Vec3::new(s * phi.cos(), s * phi.sin(), c);
                sum += (brdf(surface, p, Vec3::Z, wi, wo).x * c) as f64;
            }
        }
        (sum * 2.0 * PI as f64 / (nt * np) as f64) as f32
    }

    #[test]
    fn fresnel_of_a_dielectric_is_f0_head_on_and_one_at_grazing() {
        assert!((fresnel(1.5, 1.0) - 0.04).abs() < 1e-6);
        assert!((fresnel(1.5, 0.0) - 1.0).abs() < 1e-6);
        // Monotone in the angle, and ≥ F0 everywhere (so the base's transmission weight ≤ 1).
        let f: Vec<f32> = (0..=100).map(|i| fresnel(1.5, i as f32 / 100.0)).collect();
        assert!(f.windows(2).all(|w| w[0] >= w[1]), "{f:?}");
    }

    /// The coated surface is reciprocal, conserves energy at every view angle and its diffuse
    /// albedo head-on is ρd's weighted by the coat's transmission on the way in.
    #[test]
    fn the_coated_surface_is_reciprocal_and_conserves_energy() {
        let coat = Surface::Coated { ior: 1.5 };
        let mut rng = SplitMix(11);
        let dir = |rng: &mut SplitMix| {
            let (c, phi) = (rng.next().max(0.02), 2.0 * PI * rng.next());
            let s = (1.0 - c * c).sqrt();
            Vec3::new(s * phi.cos(), s * phi.sin(), c)
        };
        let p = params(0.8, 0.1);
        for _ in 0..200 {
            let (a, b) = (dir(&mut rng), dir(&mut rng));
            let (ab, ba) = (brdf(coat, &p, Vec3::Z, a, b), brdf(coat, &p, Vec3::Z, b, a));
            assert!((ab - ba).abs().max_element() <= 1e-5 * ab.max_element().max(1.0), "{ab} vs {ba}");
        }
        for c in [1.0f32, 0.7, 0.4, 0.15] {
            let wo = Vec3::new((1.0 - c * c).sqrt(), 0.0, c);
            let white = albedo_quadrature(coat, &params(1.0, 0.1), wo);
            assert!(white <= 1.0, "albedo {white} at cos θo {c}");
        }
        // The base alone: the albedo at ρd 0.5 less the coat's own at ρd 0.
        let head_on = Vec3::Z;
        let base = albedo_quadrature(coat, &params(0.5, 0.3), head_on)
            - albedo_quadrature(coat, &params(0.0, 0.3), head_on);
        // ρd ∫ (1 − F(θi))/(1 − F0) cos θi dωi / π, by the same quadrature's 1-D form.
        let t0 = 1.0 - fresnel(1.5, 1.0);
        let n = 20000;
        let want = 0.5
            * (0..n)
                .map(|i| {
                    let c = (i as f32 + 0.5) / n as f32;
                    (1.0 - fresnel(1.5, c)) / t0 * 2.0 * c
                })
                .sum::<f32>()
            / n as f32;
        assert!((base - want).abs() < 2e-3, "diffuse albedo {base}, want {want}");
    }

    /// The sampler's pdf is the density it draws from: the estimate Σ f cos / pdf of the albedo
    /// matches the quadrature, for both surfaces, a sharp and a broad lobe, head-on and grazing.
    #[test]
    fn the_samplers_estimate_the_albedo_without_bias() {
        let ward = TexelParams { rho_d: [0.3; 3], rho_s: 0.2, alpha: 0.1, ..Default::default() };
        for (surface, p) in [
            (Surface::Coated { ior: 1.5 }, params(0.3, 0.05)),
            (Surface::Coated { ior: 1.5 }, params(0.3, 0.4)),
            (Surface::Ward, ward),
        ] {
            for c in [1.0f32, 0.5, 0.2] {
                let wo = Vec3::new((1.0 - c * c).sqrt(), 0.0, c);
                let want = albedo_quadrature(surface, &p, wo);
                let mut rng = SplitMix(5);
                let n = 400_000;
                let mut sum = 0.0f64;
                for _ in 0..n {
                    let u = [rng.next(), rng.next(), rng.next()];
                    if let Some((wi, pdf)) = sample(surface, &p, Vec3::Z, wo, u) {
                        sum += (brdf(surface, &p, Vec3::Z, wi, wo).x * wi.z / pdf) as f64;
                    }
                }
                let got = (sum / n as f64) as f32;
                assert!(
                    (got - want).abs() <= 0.01 * want,
                    "{surface:?} α {} cos θo {c}: {got} vs {want}",
                    p.alpha
                );
            }
        }
    }
}
