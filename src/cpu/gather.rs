//! Reference of `shaders/gather.wgsl`: the same estimate by an O(N) scan over all photons, and
//! the disc lists (which photons a query's disc holds) with the estimate summed from them.

use super::common::{lobe_at, lobe_geometry, oct_decode, ward_lobe};
use crate::layout::{DiscEntry, GatherQuery, GatherResult, Photon, TexelParams, NONE};
use glam::Vec3;

/// Whether photon `p` counts toward the disc of `q` (as `in_disc` in common.wgsl).
fn in_disc(p: &Photon, q: &GatherQuery, radius: f32, cos_normal: f32) -> bool {
    let qn = Vec3::from(q.normal);
    Vec3::from(p.pos).distance_squared(Vec3::from(q.pos)) <= radius * radius
        && Vec3::from(p.dir).dot(qn) > 0.0
        && oct_decode(p.normal_oct).dot(qn) >= cos_normal
}

/// The photons of `q`'s disc, in index order, with their lobes' α-free factors toward its viewer.
pub fn disc_list(photons: &[Photon], q: &GatherQuery, radius: f32, cos_normal: f32) -> Vec<DiscEntry> {
    if q.texel == NONE {
        return Vec::new();
    }
    let (qn, wo) = (Vec3::from(q.normal), Vec3::from(q.wo));
    (0..photons.len())
        .filter(|&i| in_disc(&photons[i], q, radius, cos_normal))
        .map(|i| {
            let [tan2, k] = lobe_geometry(qn, Vec3::from(photons[i].dir), wo);
            DiscEntry { photon: i as u32, tan2, k }
        })
        .collect()
}

/// E and S at `q` summed over the photons `list` names.
pub fn gather_list(
    photons: &[Photon],
    list: &[DiscEntry],
    q: &GatherQuery,
    params: &[TexelParams],
    radius: f32,
) -> GatherResult {
    if q.texel == NONE {
        return GatherResult::default();
    }
    let alpha = params[q.texel as usize].alpha;
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    for d in list {
        let power = Vec3::from(photons[d.photon as usize].power);
        e += power;
        s += power * lobe_at([d.tan2, d.k], alpha);
    }
    let inv_area = 1.0 / (std::f32::consts::PI * radius * radius);
    GatherResult {
        irradiance: (e * inv_area).extend(0.0).into(),
        specular: (s * inv_area).extend(0.0).into(),
    }
}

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
    let (qn, wo) = (Vec3::from(q.normal), Vec3::from(q.wo));
    let alpha = params[q.texel as usize].alpha;
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    for p in photons.iter().filter(|p| in_disc(p, q, radius, cos_normal)) {
        e += Vec3::from(p.power);
        s += Vec3::from(p.power) * ward_lobe(qn, Vec3::from(p.dir), wo, alpha);
    }
    let inv_area = 1.0 / (std::f32::consts::PI * radius * radius);
    GatherResult {
        irradiance: (e * inv_area).extend(0.0).into(),
        specular: (s * inv_area).extend(0.0).into(),
    }
}
