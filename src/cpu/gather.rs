//! Reference of `shaders/gather.wgsl`: the same estimate by an O(N) scan over all photons.

use super::common::{oct_decode, ward_lobe};
use crate::layout::{GatherQuery, GatherResult, Photon, TexelParams, NONE};
use glam::Vec3;

/// Estimates E and S at `q` from every photon within `radius` (brute force).
pub fn gather_brute_force(
    photons: &[Photon],
    q: &GatherQuery,
    params: &[TexelParams],
    radius: f32,
    cos_normal: f32,
) -> GatherResult {
    if q.texel == NONE {
        return GatherResult::default();
    }
    let (qp, qn, wo) = (Vec3::from(q.pos), Vec3::from(q.normal), Vec3::from(q.wo));
    let alpha = params[q.texel as usize].alpha;
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    for p in photons {
        let dir = Vec3::from(p.dir);
        if Vec3::from(p.pos).distance_squared(qp) > radius * radius
            || dir.dot(qn) <= 0.0
            || oct_decode(p.normal_oct).dot(qn) < cos_normal
        {
            continue;
        }
        e += Vec3::from(p.power);
        s += Vec3::from(p.power) * ward_lobe(qn, dir, wo, alpha);
    }
    let inv_area = 1.0 / (std::f32::consts::PI * radius * radius);
    GatherResult {
        irradiance: (e * inv_area).extend(0.0).into(),
        specular: (s * inv_area).extend(0.0).into(),
    }
}
