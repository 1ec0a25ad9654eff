//! Mirror of `shaders/common.wgsl`: RNG, bases, normal packing and the isotropic Ward BRDF.

use crate::model::layout::TexelParams;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// PCG hash (Jarzynski & Olano 2020), as in the shaders.
pub fn pcg(v: u32) -> u32 {
    let state = v.wrapping_mul(747796405).wrapping_add(2891336453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277803737);
    (word >> 22) ^ word
}

/// Uniform in [0, 1) from a PCG state, as `rand` in the shaders.
pub fn rand(s: &mut u32) -> f32 {
    *s = pcg(*s);
    (*s >> 8) as f32 * (1.0 / 16777216.0)
}

/// The tangent frame, defined beside the lobe it serves.
pub use crate::model::ward::basis;

fn pack_snorm(v: f32) -> u32 {
    ((v.clamp(-1.0, 1.0) * 32767.0).round() as i32 as u32) & 0xffff
}

fn unpack_snorm(v: u32) -> f32 {
    ((v & 0xffff) as u16 as i16 as f32 / 32767.0).max(-1.0)
}

/// Octahedral normal packing, as `oct_encode` in the shaders.
pub fn oct_encode(n: Vec3) -> u32 {
    let mut p = Vec2::new(n.x, n.y) / (n.x.abs() + n.y.abs() + n.z.abs());
    if n.z < 0.0 {
        let sign = Vec2::new(if p.x >= 0.0 { 1.0 } else { -1.0 }, if p.y >= 0.0 { 1.0 } else { -1.0 });
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * sign;
    }
    pack_snorm(p.x) | (pack_snorm(p.y) << 16)
}

/// Inverse of [`oct_encode`].
pub fn oct_decode(e: u32) -> Vec3 {
    let p = Vec2::new(unpack_snorm(e), unpack_snorm(e >> 16));
    let mut n = Vec3::new(p.x, p.y, 1.0 - p.x.abs() - p.y.abs());
    let t = (-n.z).max(0.0);
    n.x += if n.x >= 0.0 { -t } else { t };
    n.y += if n.y >= 0.0 { -t } else { t };
    n.normalize()
}

/// The Ward specular lobe with ρs = 1.
pub fn ward_lobe(n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
    lobe_at(lobe_geometry(n, wi, wo), alpha)
}

/// The factor of the ρs = 1 lobe that depends on the directions only: (tan²θh, 1 / (4π
/// √(cos θi cos θo))), or (0, 0) where the lobe vanishes — as `lobe_geometry` in common.wgsl
/// writes it into disc entries ([`crate::model::ward::geometry`] keeps tan²θh there too).
pub fn lobe_geometry(n: Vec3, wi: Vec3, wo: Vec3) -> [f32; 2] {
    let (ci, co) = (n.dot(wi), n.dot(wo));
    if ci <= 0.0 || co <= 0.0 {
        return [0.0; 2];
    }
    let h = (wi + wo).normalize();
    let ch = n.dot(h);
    if ch <= 0.0 {
        return [0.0; 2];
    }
    let c2 = ch * ch;
    [(1.0 - c2) / c2, 1.0 / (4.0 * PI * (ci * co).sqrt())]
}

/// The lobe from its geometric factor `g` (`lobe_geometry`) and α ([`crate::model::ward::lobe`]).
pub fn lobe_at(g: [f32; 2], alpha: f32) -> f32 {
    crate::model::ward::lobe(&crate::model::ward::LobeGeometry { tan2: g[0], k: g[1] }, alpha)
}

/// The full isotropic Ward BRDF per RGB channel.
pub fn ward(p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    if n.dot(wi) <= 0.0 || n.dot(wo) <= 0.0 {
        return Vec3::ZERO;
    }
    Vec3::from(p.rho_d) / PI + Vec3::splat(p.rho_s * ward_lobe(n, wi, wo, p.alpha))
}

/// Direction toward a light from `p`, the distance to it (3e38 for a directional light) and the
/// irradiance a surface facing it receives, as `light_at` in common.wgsl.
pub fn light_at(light: [f32; 4], power: Vec3, p: Vec3) -> (Vec3, f32, Vec3) {
    if light[3] == 0.0 {
        return (Vec3::new(light[0], light[1], light[2]), 3.0e38, power);
    }
    let to = Vec3::new(light[0], light[1], light[2]) - p;
    let d2 = to.length_squared();
    let d = d2.sqrt();
    (to / d, d, power / d2)
}
