//! Mirror of `shaders/reweight.wgsl`: each photon's power recomputed from the emitted power and
//! the links of its path, for the texel parameters `params`, and the effective sample size of
//! the powers.

use super::common::{base_weight, oct_decode, spec_lobe};
use crate::model::layout::{Photon, PhotonLink, TexelParams, LINK_SPECULAR, NONE};
use glam::Vec3;
use std::f32::consts::PI;

/// The powers of `photons` (linked by `links`, same indices) for emitted power `power`.
pub fn reweight(params: &[TexelParams], photons: &[Photon], links: &[PhotonLink], power: Vec3) -> Vec<Vec3> {
    (0..photons.len())
        .map(|i| {
            let mut w = power;
            let mut j = i;
            for _ in 0..32 {
                let l = &links[j];
                let m = &params[(l.texel & !LINK_SPECULAR) as usize];
                let (n, wi, wo) =
                    (oct_decode(l.normal_oct), oct_decode(l.wi_oct), -Vec3::from(photons[j].dir));
                if l.texel & LINK_SPECULAR != 0 {
                    w *= m.rho_s * spec_lobe(m, n, wi, wo) * l.g;
                } else {
                    w *= Vec3::from(m.rho_d) * (l.g / PI) * base_weight(m, n.dot(wi), n.dot(wo));
                }
                if l.prev == NONE {
                    break;
                }
                j = l.prev as usize;
            }
            w
        })
        .collect()
}

/// (ΣY)² / (n ΣY²) of the powers' channel means Y (`PhotonTracer::effective_sizes`).
pub fn effective_size(powers: &[Vec3]) -> f64 {
    let (mut sy, mut syy) = (0f64, 0f64);
    for p in powers {
        let y = (p.x + p.y + p.z) as f64 / 3.0;
        sy += y;
        syy += y * y;
    }
    effective_size_of_sums(powers.len() as f64, sy, syy)
}

/// (Σy)² / (n Σy²) of `n` values with sum `sy` and sum of squares `syy`: 1 when all are
/// equal, 1/n when one carries everything (1 when there are none).
pub fn effective_size_of_sums(n: f64, sy: f64, syy: f64) -> f64 {
    if n <= 0.0 || syy <= 0.0 {
        return 1.0;
    }
    (sy * sy / (n * syy)).clamp(0.0, 1.0)
}
