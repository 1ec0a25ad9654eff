//! The per-observation forward model, written once:
//!
//! ```text
//! L = ρd/π · (w · E_direct + w_ind · E_ind) + ρs · (lobe(ωi, ωo; α) · E_direct + S_ind)
//! ```
//!
//! with `lobe` the texel's specular term for ρs = 1 (Ward's or the coated GGX lobe,
//! [`crate::model::lobe`]), `w` and `w_ind` what the base's light passes (1 for Ward, the
//! coat's transmission for the coated lobe), `E_ind` the indirect irradiance and `S_ind` the
//! indirect radiance through the ρs = 1 lobe toward the camera.

use super::{MAX_ALBEDO, MAX_ALPHA};
use crate::inverse::observe::{Observation, Observations};
use crate::model::layout::TexelParams;
use crate::model::lobe::{Lobe, LobeGeometry};
use crate::model::maps::MIN_ALPHA;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Indirect light of one observation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Indirect {
    /// Indirect irradiance (RGB).
    pub e: Vec3,
    /// Indirect radiance through the ρs = 1 lobe toward the camera (RGB).
    pub s: Vec3,
}

/// No indirect light.
static NO_INDIRECT: Indirect = Indirect { e: Vec3::ZERO, s: Vec3::ZERO };

/// Observation `i`'s indirect light in `indirect`: one per observation, or none at all where no
/// source gives any (Method I holds no list of zeros: 24 bytes an observation).
pub(crate) fn indirect_of(indirect: &[Indirect], i: usize) -> &Indirect {
    indirect.get(i).unwrap_or(&NO_INDIRECT)
}

/// `p` limited to what a passive surface can do, for the forward simulations (radiosity solve,
/// photon tracing); the maps themselves keep the fitted values.
pub fn physical(p: &TexelParams) -> TexelParams {
    TexelParams {
        rho_d: p.rho_d.map(|v| v.clamp(0.0, MAX_ALBEDO)),
        rho_s: p.rho_s.clamp(0.0, MAX_ALBEDO),
        alpha: p.alpha.clamp(MIN_ALPHA, MAX_ALPHA),
        ..*p
    }
}

/// The geometry of `lobe` for one observation at a texel with normal `n`.
pub(crate) fn geometry(lobe: Lobe, n: Vec3, o: &Observation) -> LobeGeometry {
    lobe.geometry(n, o.wi, o.wo)
}

/// The specular term of one observation for ρs = 1 (the model's specular part is ρs times it):
/// the lobe times the direct irradiance plus the indirect radiance already through the lobe.
pub(crate) fn specular(lobe: Lobe, g: &LobeGeometry, alpha: f32, o: &Observation, ind: &Indirect) -> Vec3 {
    lobe.eval(g, alpha) * o.e_direct + ind.s
}

/// The diffuse term of one observation for ρd = π (the model's diffuse part is ρd/π times it):
/// the irradiance that reaches the base and leaves it toward the camera, under a lobe of
/// strength `rho_s` (a coat lets less through the stronger it is).
pub(crate) fn irradiance(lobe: Lobe, rho_s: f32, n: Vec3, o: &Observation, ind: &Indirect) -> Vec3 {
    lobe.base_weight(rho_s, n, o.wi, o.wo) * o.e_direct + lobe.indirect_weight(rho_s, n, o.wo) * ind.e
}

/// An observation's model as stage (a) solves it, L = spec + ρd·x: the specular part under
/// `p`'s lobe (direct and indirect), and the diffuse part `x` for ρd = 1 in every channel.
pub(crate) fn diffuse_split(p: &TexelParams, n: Vec3, o: &Observation, ind: &Indirect) -> (Vec3, Vec3) {
    let lobe = Lobe::of(p);
    let spec = p.rho_s * specular(lobe, &geometry(lobe, n, o), p.alpha, o, ind);
    (spec, irradiance(lobe, p.rho_s, n, o, ind) / PI)
}

/// Modelled radiance of an observation.
pub fn model(p: &TexelParams, n: Vec3, o: &Observation, ind: &Indirect) -> Vec3 {
    let lobe = Lobe::of(p);
    let g = geometry(lobe, n, o);
    Vec3::from(p.rho_d) / PI * irradiance(lobe, p.rho_s, n, o, ind)
        + p.rho_s * specular(lobe, &g, p.alpha, o, ind)
}

/// The normal of texel `t` (+z where no triangle covers it).
pub(crate) fn normal_of(scene: &Scene, t: usize) -> Vec3 {
    scene.atlas.texels[t].map(|x| x.normal).unwrap_or(Vec3::Z)
}

/// One observation as stage (b) sees it: the radiance left after the diffuse part, the lobe's
/// geometry, the direct irradiance and the indirect radiance through the ρs = 1 lobe; its light,
/// for folds over lights; and whether it is censored (a clipped pixel: `rest` is a lower bound
/// that the lobe must reach, and only a shortfall counts as error).
#[derive(Clone, Copy)]
pub(crate) struct SpecularTerm {
    pub lobe: Lobe,
    pub rest: Vec3,
    pub geometry: LobeGeometry,
    pub e_direct: Vec3,
    pub s_ind: Vec3,
    pub light: u32,
    pub censored: bool,
}

impl SpecularTerm {
    /// Its specular term for ρs = 1 under roughness `alpha`.
    pub fn basis(&self, alpha: f32) -> Vec3 {
        self.lobe.eval(&self.geometry, alpha) * self.e_direct + self.s_ind
    }

    /// Its squared error under the lobe (ρs, α): of the difference, or for a censored term of
    /// the shortfall below its bound.
    pub fn error(&self, rho_s: f32, alpha: f32) -> f64 {
        let d = self.rest - rho_s * self.basis(alpha);
        if self.censored {
            d.max(Vec3::ZERO).length_squared() as f64
        } else {
            d.length_squared() as f64
        }
    }
}

/// Texel `t`'s observations as stage (b) terms, with its current ρd and lobe (`p`).
pub(crate) fn specular_terms<'a>(
    scene: &'a Scene,
    obs: &'a Observations,
    indirect: &'a [Indirect],
    t: usize,
    p: &TexelParams,
) -> impl Iterator<Item = SpecularTerm> + 'a {
    let n = normal_of(scene, t);
    let first = obs.start[t] as usize;
    let rd = Vec3::from(p.rho_d) / PI;
    let (lobe, rho_s) = (Lobe::of(p), p.rho_s);
    let term = move |o: &Observation, ind: &Indirect, censored: bool| SpecularTerm {
        lobe,
        rest: o.radiance - rd * irradiance(lobe, rho_s, n, o, ind),
        geometry: geometry(lobe, n, o),
        e_direct: o.e_direct,
        s_ind: ind.s,
        light: o.light,
        censored,
    };
    let seen =
        obs.of(t).iter().enumerate().map(move |(k, o)| term(o, indirect_of(indirect, first + k), false));
    // A clipped view's indirect light is not gathered: it is the highlight's, and the bound
    // counts only where the lobe falls short of it.
    seen.chain(obs.censored_of(t).iter().map(move |o| term(o, &Indirect::default(), true)))
}

/// Squared error of `terms` under the lobe (ρs, α).
pub(crate) fn lobe_sse(terms: &[SpecularTerm], rho_s: f32, alpha: f32) -> f64 {
    let sse = |terms: &[SpecularTerm]| -> f64 { terms.iter().map(|t| t.error(rho_s, alpha)).sum() };
    // A material's pooled terms are many: split them over the cores (in fixed pieces, so the
    // sum does not depend on the scheduling).
    if terms.len() >= 2 * POOLED_PIECE {
        terms.par_chunks(POOLED_PIECE).map(sse).collect::<Vec<_>>().iter().sum()
    } else {
        sse(terms)
    }
}

/// Terms per piece when one lobe's error is summed in parallel.
const POOLED_PIECE: usize = 4096;
