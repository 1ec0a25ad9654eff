//! Mirror of `shaders/trace_photons.wgsl`: the same paths, the same RNG, traced one after the
//! other; photons come out in path order, each with its link (`prev` indexes this order).

use super::common::{basis, oct_encode, pcg, rand};
use super::trace_rays::texel_of;
use crate::bvh::Bvh;
use crate::gpu::photons::EMIT_DISC;
use crate::layout::{Photon, PhotonLink, PhotonParams, TexelParams, LINK_SPECULAR, NONE};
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

/// Traces the chunk described by `p` and returns its photons and their links in path order.
pub fn trace_photons(bvh: &Bvh, params: &[TexelParams], p: &PhotonParams) -> (Vec<Photon>, Vec<PhotonLink>) {
    let mut out = Vec::new();
    let mut links = Vec::new();
    let v3 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    for idx in 0..p.count {
        let mut rng = pcg((p.first_path + idx) ^ pcg(p.seed));
        let u1 = rand(&mut rng);
        let u2 = rand(&mut rng);
        let (mut o, mut d);
        if p.axis[3] == EMIT_DISC {
            let r = p.bound[3] * u1.sqrt();
            let phi = 2.0 * PI * u2;
            o = v3(p.bound) + basis(v3(p.axis)) * Vec3::new(r * phi.cos(), r * phi.sin(), p.bound[3] * 1.001);
            d = -v3(p.axis);
        } else {
            d = sample_cone(v3(p.axis), p.light_pos[3], u1, u2);
            o = v3(p.light_pos);
            let oc = o - v3(p.bound);
            let b = oc.dot(d);
            let disc = b * b - (oc.dot(oc) - p.bound[3] * p.bound[3]);
            if disc < 0.0 {
                continue;
            }
            let t0 = -b - disc.sqrt();
            if t0 > 0.0 {
                o += d * (t0 - p.bound[3] * 1e-3).max(0.0);
            }
        }
        let mut power = v3(p.power);
        let mut link = PhotonLink { prev: NONE, ..Default::default() };
        for bounce in 0..p.max_depth {
            let hit = bvh.trace_closest(o, d, 3.0e38);
            if hit.tri == NONE {
                break;
            }
            let s = bvh.surface_at(o, d, &hit);
            if s.geo_normal.dot(d) >= 0.0 {
                break;
            }
            let wi = -d;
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
            let mut pd = ((m.rho_d[0] + m.rho_d[1] + m.rho_d[2]) / 3.0).max(MIN_PD);
            let mut ps = m.rho_s.max(MIN_PS);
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
                link.texel = texel;
                link.g = PI / pd;
            } else if xi < pd + ps {
                let h = crate::ward::sample_half(n, m.alpha, v1, v2);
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
                power *= m.rho_s / ps * ih * ch * ch * ch * (co / n.dot(wi)).sqrt();
                link.texel = texel | LINK_SPECULAR;
                link.g = co * 4.0 * ih * PI * m.alpha * m.alpha * ch * ch * ch / (ps * (1.0 - v1));
            } else {
                break;
            }
            if wo.dot(s.geo_normal) <= 0.0 {
                break;
            }
            o = s.pos + s.geo_normal * p.eps;
            d = wo;
        }
    }
    (out, links)
}
