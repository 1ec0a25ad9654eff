//! Mirror of `shaders/trace_photons.wgsl`: the same paths, the same RNG, traced one after the
//! other; photons come out in path order, each with its link (`prev` indexes this order).

use super::common::{base_weight, basis, oct_encode, pcg, rand, spec_lobe};
use super::trace_rays::{texel_of, Surface};
use crate::model::ggx;
use crate::model::layout::{
    GpuHit, Photon, PhotonLink, PhotonParams, TexelParams, EMIT_DISC, EMIT_SURFACE, LINK_SPECULAR, NONE,
};
use crate::model::lobe::LOBE_GGX;
use crate::scene::bvh::Bvh;
use glam::Vec3;
use std::f32::consts::PI;

fn sample_cone(axis: Vec3, omc: f32, u1: f32, u2: f32) -> Vec3 {
    let x = u1 * omc;
    let (cos_t, sin_t) = (1.0 - x, (x * (2.0 - x)).max(0.0).sqrt());
    let phi = 2.0 * PI * u2;
    basis(axis) * Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

fn sample_cosine(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let (r, phi) = (u1.sqrt(), 2.0 * PI * u2);
    basis(n) * Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt())
}

/// Least probabilities of a diffuse and a specular continuation (`MIN_PD`, `MIN_PS` in WGSL).
pub const MIN_PD: f32 = 0.05;
/// See [`MIN_PD`].
pub const MIN_PS: f32 = 0.05;

/// The first ray of a path from the lamp (`start_at_lamp` in WGSL); `None` when it misses the
/// bounding sphere.
fn start_at_lamp(p: &PhotonParams, rng: &mut u32) -> Option<(Vec3, Vec3)> {
    let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let u1 = rand(rng);
    let u2 = rand(rng);
    if p.axis[3] == EMIT_DISC {
        let r = p.bound[3] * u1.sqrt();
        let phi = 2.0 * PI * u2;
        let o = v3(p.bound) + basis(v3(p.axis)) * Vec3::new(r * phi.cos(), r * phi.sin(), p.bound[3] * 1.001);
        return Some((o, -v3(p.axis)));
    }
    let d = sample_cone(v3(p.axis), p.light_pos[3], u1, u2);
    let mut o = v3(p.light_pos);
    let oc = o - v3(p.bound);
    let b = oc.dot(d);
    let disc = b * b - (oc.dot(oc) - p.bound[3] * p.bound[3]);
    if disc < 0.0 {
        return None;
    }
    let t0 = -b - disc.sqrt();
    if t0 > 0.0 {
        o += d * (t0 - p.bound[3] * 1e-3).max(0.0);
    }
    Some((o, d))
}

/// The first hit of a path from the surface (`start_on_surface` in WGSL): the surface, the
/// direction toward the light and the path's weight (0: it carries nothing).
fn start_on_surface(bvh: &Bvh, p: &PhotonParams, emit: &[u32], rng: &mut u32) -> (Surface, Vec3, f32) {
    let n = p.emit_triangles;
    let x = rand(rng) * n as f32;
    let mut i = (x as u32).min(n - 1);
    if x - i as f32 >= f32::from_bits(emit[3 * i as usize]) {
        i = emit[3 * i as usize + 1];
    }
    let r_min = f32::from_bits(emit[3 * i as usize + 2]);
    let a = rand(rng).sqrt();
    let b = rand(rng);
    let (u, v) = (a * (1.0 - b), a * b);
    let tri = &bvh.triangles[i as usize];
    let pos = Vec3::from(tri.v0) + Vec3::from(tri.e1) * u + Vec3::from(tri.e2) * v;
    let s = bvh.surface_at(pos, Vec3::ZERO, &GpuHit { t: 0.0, u, v, tri: tri.id });
    let (mut wi, mut w) = (Vec3::new(p.axis[0], p.axis[1], p.axis[2]), 1.0);
    if p.light_pos[3] != 0.0 {
        let to = Vec3::new(p.light_pos[0], p.light_pos[1], p.light_pos[2]) - pos;
        let r = to.length();
        wi = to / r;
        let q = r_min / r;
        w = q * q * q;
    }
    let texel = texel_of(s.uv, p.tex_w, p.tex_h);
    let lit = (emit[3 * n as usize + texel as usize / 32] >> (texel % 32)) & 1;
    if lit == 0 || s.geo_normal.dot(wi) <= 0.0 {
        w = 0.0;
    }
    (s, wi, w)
}

/// Traces the chunk described by `p` and returns its photons and their links in path order.
/// `emit`: the emission table of paths from the surface (`EMIT_SURFACE`; unread otherwise).
pub fn trace_photons(
    bvh: &Bvh,
    params: &[TexelParams],
    p: &PhotonParams,
    emit: &[u32],
) -> (Vec<Photon>, Vec<PhotonLink>) {
    let mut out = Vec::new();
    let mut links = Vec::new();
    let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    for idx in 0..p.count {
        let mut rng = pcg((p.first_path + idx) ^ pcg(p.seed));
        let mut power = v3(p.power);
        let mut first_weight = 1.0;
        let mut start = None;
        let (mut o, mut d) = (Vec3::ZERO, Vec3::ZERO);
        if p.axis[3] == EMIT_SURFACE {
            let (s, wi, w) = start_on_surface(bvh, p, emit, &mut rng);
            if w <= 0.0 {
                continue;
            }
            start = Some((s, wi));
            first_weight = w;
            power *= w;
        } else {
            let Some(ray) = start_at_lamp(p, &mut rng) else { continue };
            (o, d) = ray;
        }
        let mut link = PhotonLink { prev: NONE, ..Default::default() };
        for bounce in 0..p.max_depth {
            let (s, wi) = match start.take() {
                Some(first) => first,
                None => {
                    let hit = bvh.trace_closest(o, d, 3.0e38);
                    if hit.tri == NONE {
                        break;
                    }
                    let s = bvh.surface_at(o, d, &hit);
                    if s.geo_normal.dot(d) >= 0.0 {
                        break;
                    }
                    (s, -d)
                }
            };
            let n = if s.normal.dot(wi) <= 0.0 { s.geo_normal } else { s.normal };
            let texel = texel_of(s.uv, p.tex_w, p.tex_h);
            if bounce > 0 {
                out.push(Photon {
                    pos: s.pos.into(),
                    texel,
                    dir: wi.into(),
                    normal_oct: oct_encode(n),
                    power: power.into(),
                    key: idx * 32 + bounce,
                });
                links.push(link);
                link.prev = out.len() as u32 - 1;
            }
            let m = &params[texel as usize];
            let ci = n.dot(wi);
            let coated = m.lobe == LOBE_GGX;
            let mut pd = ((m.rho_d[0] + m.rho_d[1] + m.rho_d[2]) / 3.0).max(MIN_PD);
            // The coat reflects about F(θi) of what arrives: choose it that often.
            let mut ps =
                if coated { (m.rho_s * ggx::fresnel(m.ior, ci)).max(MIN_PS) } else { m.rho_s.max(MIN_PS) };
            let total = pd + ps;
            if total > 1.0 {
                pd /= total;
                ps /= total;
            }
            let xi = rand(&mut rng);
            let v1 = rand(&mut rng);
            let v2 = rand(&mut rng);
            let wo;
            link.wi_oct = oct_encode(wi);
            link.normal_oct = oct_encode(n);
            if xi < pd {
                wo = sample_cosine(n, v1, v2);
                power *= Vec3::from(m.rho_d) / pd;
                if coated {
                    power *= base_weight(m, ci, n.dot(wo));
                }
                link.texel = texel;
                link.g = PI / pd;
            } else if xi < pd + ps {
                let h = if coated {
                    ggx::sample_half(n, m.alpha, v1, v2)
                } else {
                    crate::model::ward::sample_half(n, m.alpha, v1, v2)
                };
                let ih = wi.dot(h);
                if ih <= 0.0 {
                    break;
                }
                wo = 2.0 * ih * h - wi;
                let co = n.dot(wo);
                if co <= 0.0 {
                    break;
                }
                let ch = n.dot(h);
                link.texel = texel | LINK_SPECULAR;
                // g = cos θo / (ps · pdf(wo)), pdf(wo) = pdf(h) / (4 ωi·h).
                if coated {
                    link.g = co * 4.0 * ih / (ps * ggx::half_pdf(ch, m.alpha));
                    power *= m.rho_s * spec_lobe(m, n, wi, wo) * link.g;
                } else {
                    power *= m.rho_s / ps * ih * ch * ch * ch * (co / n.dot(wi)).sqrt();
                    link.g = co * 4.0 * ih * PI * m.alpha * m.alpha * ch * ch * ch / (ps * (1.0 - v1));
                }
            } else {
                break;
            }
            if wo.dot(s.geo_normal) <= 0.0 {
                break;
            }
            link.g *= first_weight;
            first_weight = 1.0;
            o = s.pos + s.geo_normal * p.eps;
            d = wo;
        }
    }
    (out, links)
}

/// Paths per block of [`trace_photons_parallel`].
pub const BLOCK_PATHS: u32 = 4096;

/// The photons of [`trace_photons`] over the chunk `p`, traced in blocks of [`BLOCK_PATHS`] paths
/// on every core (rayon) and joined in path order (links left out). A path's random numbers
/// depend only on its index, so these are the photons of one call over the whole chunk, keys
/// included, whatever the number of threads.
pub fn trace_photons_parallel(
    bvh: &Bvh,
    params: &[TexelParams],
    p: &PhotonParams,
    emit: &[u32],
) -> Vec<Photon> {
    use rayon::prelude::*;
    let blocks: Vec<Vec<Photon>> = (0..p.count.div_ceil(BLOCK_PATHS))
        .into_par_iter()
        .map(|b| {
            let first = b * BLOCK_PATHS;
            let block = PhotonParams {
                first_path: p.first_path + first,
                count: BLOCK_PATHS.min(p.count - first),
                ..*p
            };
            let mut photons = trace_photons(bvh, params, &block, emit).0;
            for ph in &mut photons {
                ph.key += first * 32;
            }
            photons
        })
        .collect();
    blocks.concat()
}
