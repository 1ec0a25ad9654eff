//! Reference of `shaders/gather.wgsl`: its grid walk (`main`), the same estimate by an O(N)
//! scan over all photons, and the disc lists (which photons a query's disc holds) with the
//! estimate summed from them.

use super::build_grid::{cell_hash, cell_of, CpuGrid};
use super::common::{list_factors, list_lobe, oct_decode, spec_lobe};
use crate::model::layout::{
    DiscEntry, GatherQuery, GatherResult, GridParams, Photon, TexelParams, NONE, NOT_COUNTED,
};
use glam::Vec3;

/// Whether photon `p` lies within `radius` of `q` (as `in_reach` in common.wgsl).
fn in_reach(p: &Photon, q: &GatherQuery, radius: f32) -> bool {
    Vec3::from(p.pos).distance_squared(Vec3::from(q.pos)) <= radius * radius
}

/// Whether photon `p` arrives at the front of `q` and lies on a surface facing its way (as
/// `faces`).
fn faces(p: &Photon, q: &GatherQuery, cos_normal: f32) -> bool {
    let qn = Vec3::from(q.normal);
    Vec3::from(p.dir).dot(qn) > 0.0 && oct_decode(p.normal_oct).dot(qn) >= cos_normal
}

/// Whether photon `p` counts toward the disc of `q` (as `main` in gather.wgsl tests it).
fn in_disc(p: &Photon, q: &GatherQuery, radius: f32, cos_normal: f32) -> bool {
    in_reach(p, q, radius) && faces(p, q, cos_normal)
}

/// The photons within `radius` of `q`, in index order, with their lobes' α-free factors toward
/// its viewer ([`list_factors`] of the query's texel in `params`); those that fail the facing
/// tests marked [`NOT_COUNTED`] with zero factors.
pub fn disc_list(
    photons: &[Photon],
    q: &GatherQuery,
    params: &[TexelParams],
    radius: f32,
    cos_normal: f32,
) -> Vec<DiscEntry> {
    if q.texel == NONE {
        return Vec::new();
    }
    let (qn, wo) = (Vec3::from(q.normal), Vec3::from(q.wo));
    let m = &params[q.texel as usize];
    (0..photons.len())
        .filter(|&i| in_reach(&photons[i], q, radius))
        .map(|i| {
            if !faces(&photons[i], q, cos_normal) {
                return DiscEntry { photon: i as u32 | NOT_COUNTED, tan2: 0.0, k: 0.0 };
            }
            let [tan2, k] = list_factors(m, qn, Vec3::from(photons[i].dir), wo);
            DiscEntry { photon: i as u32, tan2, k }
        })
        .collect()
}

/// The density estimate over a disc of `radius`: the summed powers `e` (and `s`, through the
/// ρs = 1 lobe) over its area.
fn disc_estimate(e: Vec3, s: Vec3, radius: f32) -> GatherResult {
    let inv_area = 1.0 / (std::f32::consts::PI * radius * radius);
    GatherResult {
        irradiance: (e * inv_area).extend(0.0).into(),
        specular: (s * inv_area).extend(0.0).into(),
    }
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
    let m = &params[q.texel as usize];
    let co = Vec3::from(q.normal).dot(Vec3::from(q.wo));
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    for d in list.iter().filter(|d| d.photon & NOT_COUNTED == 0) {
        let power = Vec3::from(photons[d.photon as usize].power);
        e += power;
        s += power * list_lobe(m, [d.tan2, d.k], co, m.alpha);
    }
    disc_estimate(e, s, radius)
}

/// E and S at `q` from the photons of `grid` (built with `g`, cells of 2 `radius`) in the eight
/// cells around it, walked as `walk` in gather.wgsl does: the same candidates in the same order.
pub fn gather_grid(
    photons: &[Photon],
    grid: &CpuGrid,
    g: &GridParams,
    q: &GatherQuery,
    params: &[TexelParams],
    radius: f32,
    cos_normal: f32,
) -> GatherResult {
    if q.texel == NONE {
        return GatherResult::default();
    }
    let (qn, wo) = (Vec3::from(q.normal), Vec3::from(q.wo));
    let m = &params[q.texel as usize];
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    let base = (Vec3::from(q.pos) * g.inv_cell - 0.5).floor().as_ivec3();
    for c in 0..8 {
        let cell = base + glam::IVec3::new(c & 1, (c >> 1) & 1, c >> 2);
        let b = cell_hash(cell, g.mask) as usize;
        let start = grid.cell_start[b] as usize;
        for &j in &grid.sorted[start..start + grid.cell_count[b] as usize] {
            let p = &photons[j as usize];
            if cell_of(Vec3::from(p.pos), g.inv_cell) != cell || !in_disc(p, q, radius, cos_normal) {
                continue;
            }
            e += Vec3::from(p.power);
            s += Vec3::from(p.power) * spec_lobe(m, qn, Vec3::from(p.dir), wo);
        }
    }
    disc_estimate(e, s, radius)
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
    let m = &params[q.texel as usize];
    let (mut e, mut s) = (Vec3::ZERO, Vec3::ZERO);
    for p in photons.iter().filter(|p| in_disc(p, q, radius, cos_normal)) {
        e += Vec3::from(p.power);
        s += Vec3::from(p.power) * spec_lobe(m, qn, Vec3::from(p.dir), wo);
    }
    disc_estimate(e, s, radius)
}
