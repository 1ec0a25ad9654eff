//! Mirror of `shaders/common.wgsl`: RNG, bases, normal packing and the BRDFs (Ward's and the
//! coated GGX lobe, per texel).

use crate::model::ggx;
use crate::model::layout::TexelParams;
use crate::model::lobe::{Lobe, LobeGeometry, LOBE_GGX};
use glam::Vec3;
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
pub use crate::model::frame::{oct_decode, oct_encode};
pub use crate::model::ward::basis;

/// The Ward specular lobe with ρs = 1.
pub fn ward_lobe(n: Vec3, wi: Vec3, wo: Vec3, alpha: f32) -> f32 {
    Lobe::Ward.at(n, wi, wo, alpha)
}

/// The ρs = 1 lobe of texel `m` (the lobe it holds), as `spec_lobe` in common.wgsl: through the
/// same two factors the disc lists keep ([`list_factors`], [`list_lobe`]).
pub fn spec_lobe(m: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> f32 {
    list_lobe(m, list_factors(m, n, wi, wo), n.dot(wo), m.alpha)
}

/// The two factors of texel `m`'s ρs = 1 lobe that depend on the directions only, as
/// `list_factors` in common.wgsl writes them into disc entries: Ward's (tan²θh, 1 / (4π
/// √(cos θi cos θo))), the coated lobe's (tan²θh, cos θi); (0, 0) where the lobe vanishes.
pub fn list_factors(m: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> [f32; 2] {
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
    let tan2 = (1.0 - c2) / c2;
    if m.lobe == LOBE_GGX {
        [tan2, ci]
    } else {
        [tan2, 1.0 / (4.0 * PI * (ci * co).sqrt())]
    }
}

/// Texel `m`'s ρs = 1 lobe under α from its [`list_factors`] `f` and cos θo = `co`, as
/// `list_lobe` in common.wgsl ([`crate::model::ward::lobe`], [`crate::model::ggx::lobe`]). The
/// coated lobe recovers ωi·h as (cos θi + cos θo) / (2 cos θh).
pub fn list_lobe(m: &TexelParams, f: [f32; 2], co: f32, alpha: f32) -> f32 {
    if m.lobe != LOBE_GGX {
        return crate::model::ward::lobe(&LobeGeometry { tan2: f[0], k: f[1], ..Default::default() }, alpha);
    }
    let (tan2, ci) = (f[0], f[1]);
    if ci <= 0.0 || co <= 0.0 {
        return 0.0;
    }
    let ih = ((ci + co) * 0.5 * (1.0 + tan2).sqrt()).min(1.0);
    let t2 = |c: f32| (1.0 - c * c).max(0.0) / (c * c);
    let g = LobeGeometry { tan2, k: ggx::fresnel(m.ior, ih) / (4.0 * ci * co), ti2: t2(ci), to2: t2(co) };
    ggx::lobe(&g, alpha)
}

/// The full BRDF of texel `p` per RGB channel, under the lobe it holds.
pub fn brdf(p: &TexelParams, n: Vec3, wi: Vec3, wo: Vec3) -> Vec3 {
    if n.dot(wi) <= 0.0 || n.dot(wo) <= 0.0 {
        return Vec3::ZERO;
    }
    Vec3::from(p.rho_d) / PI * base_weight(p, n.dot(wi), n.dot(wo))
        + Vec3::splat(p.rho_s * spec_lobe(p, n, wi, wo))
}

/// What texel `p`'s base passes of light arriving at cos θi = `ci` and leaving at `co`: 1 for
/// Ward, what its coat lets through in and out (as `base_weight` in common.wgsl).
pub fn base_weight(p: &TexelParams, ci: f32, co: f32) -> f32 {
    if p.lobe == LOBE_GGX {
        ggx::coat_transmission(p.ior, p.rho_s, ci) * ggx::coat_transmission(p.ior, p.rho_s, co)
    } else {
        1.0
    }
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
