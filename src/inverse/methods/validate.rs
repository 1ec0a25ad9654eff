//! The estimate's own validation, on by default and nearly free: a share of the fitted lights is
//! taken out of the per-texel fits, the texels are refitted on the rest in one pass against the
//! indirect light the final pass already gathered (for every light), and the refitted maps
//! predict the observations under the lights they did not see. The written maps still rest on
//! every light; this only says how well such maps predict light they were not fitted to.
//!
//! It is a prediction at the observed texels, not a relit image: the held-out shots' pixels are
//! the observations' (the texel's nearest pixel), their indirect light the gathered one. The
//! photon maps that gathered it were traced from an estimate that saw every light, a
//! second-order share of what is predicted. `estimate --holdout` keeps lights out of everything
//! and relights whole images instead, at the cost of a smaller fit.

use super::model::{indirect_of, normal_of};
use super::{fit_pass, model, Estimate, FitOptions, Indirect, Measured, Status, Step};
use crate::inverse::observe::Observations;
use crate::scene::Scene;
use crate::truth::compare;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The share of the fitted lights the default validation holds out of its refit.
pub const SHARE: f32 = 0.25;

/// The refit's step: a full pass (classes, stage (a), the fill, stage (b), the materials).
pub(crate) const STEP: Step =
    Step { source: false, classify: true, diffuse: true, specular: true, follow_materials: true };

/// How one held-out shot's observations are predicted.
#[derive(Clone, Debug, Serialize)]
pub struct ShotCheck {
    /// Its image, relative to the capture.
    pub image: String,
    /// Its camera.
    pub camera: String,
    /// Its light (an index into the capture's lights).
    pub light: usize,
    /// Observations scored (texels the final maps measured, seen in this shot).
    pub observations: usize,
    /// √(Σ‖L̂ − L‖² / Σ‖L‖²) of the maps refitted without this shot's light.
    pub rel_rmse: f64,
    /// The same for the final maps, which were fitted to it: the gap between the two is what
    /// the fit on these photographs flatters.
    pub fitted_rel_rmse: f64,
}

/// `report.json` `validation`: lights held out of a refit, and how it predicts them.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// The share of the fitted lights held out.
    pub share: f32,
    /// The lights held out of the refit (indices into the capture's lights).
    pub lights: Vec<usize>,
    /// Observations scored, pooled over the held-out shots.
    pub observations: usize,
    /// Pooled relative RMSE of the refitted maps' prediction.
    pub rel_rmse: f64,
    /// Pooled relative RMSE of the final maps on the same observations (fitted to them).
    pub fitted_rel_rmse: f64,
    /// Per held-out shot, in the capture's order.
    pub shots: Vec<ShotCheck>,
    /// Seconds it took.
    pub seconds: f64,
}

/// A split of the observations for validation, made once: the lights held out, the
/// observations under the others (what a refit sees) and where each of those sits in the whole
/// list, and the shots' names for the figures.
pub struct Check {
    share: f32,
    held: Vec<usize>,
    kept: Observations,
    index: Vec<u32>,
    shots: Vec<(String, String, usize)>,
}

impl Check {
    /// Holds `share` of `m.lights` out (spread over the rig as `--holdout` picks them); `None`
    /// where that leaves nothing out.
    pub fn new(m: Measured, share: f32) -> Option<Check> {
        let Measured { scene, capture, obs, lights, .. } = m;
        let held = compare::holdout_lights(&capture.desc.lights, lights, share, scene.center);
        if held.is_empty() {
            return None;
        }
        let (kept, index) = obs.without(|o| held.contains(&(o.light as usize)));
        if kept.obs.len() == obs.obs.len() {
            return None;
        }
        let shots = capture.desc.shots.iter().map(|s| (s.image.clone(), s.camera.clone(), s.light)).collect();
        Some(Check { share, held, kept, index, shots })
    }

    /// The observations a refit sees (those under the lights not held out), with where each sits
    /// in the whole list.
    pub fn kept(&self) -> (&Observations, &[u32]) {
        (&self.kept, &self.index)
    }

    /// The lights held out.
    pub fn held_lights(&self) -> &[usize] {
        &self.held
    }

    /// Refits `estimate` (found from every observation `obs` with their indirect light
    /// `indirect`) on the kept observations alone, and scores its prediction of the held-out
    /// ones over the texels `estimate` measured (status diffuse-only or full); `None` where none
    /// of them was scored.
    pub fn score(
        &self,
        scene: &Scene,
        obs: &Observations,
        indirect: &[Indirect],
        estimate: &Estimate,
        fit: &FitOptions,
    ) -> Option<Validation> {
        let clock = Instant::now();
        let is_held = |light: u32| self.held.contains(&(light as usize));
        let kept_indirect: Vec<Indirect> = if indirect.is_empty() {
            Vec::new()
        } else {
            self.index.iter().map(|&i| indirect[i as usize]).collect()
        };
        let alpha: Vec<f32> = estimate.maps.texels.iter().map(|p| p.alpha).collect();
        let mut classes = Vec::new();
        let (refit, _) =
            fit_pass(scene, &self.kept, &kept_indirect, estimate, &alpha, STEP, fit, &mut classes);
        drop(kept_indirect);
        // Per shot: observations, Σ‖refit − L‖², Σ‖final − L‖², Σ‖L‖².
        let shots = self.shots.len();
        let sums = (0..obs.texels())
            .into_par_iter()
            .filter(|&t| matches!(estimate.status[t], Status::DiffuseOnly | Status::Full))
            .fold(
                || vec![[0.0f64; 4]; shots],
                |mut acc, t| {
                    let n = normal_of(scene, t);
                    let first = obs.start[t] as usize;
                    for (k, o) in obs.of(t).iter().enumerate().filter(|(_, o)| is_held(o.light)) {
                        let ind = indirect_of(indirect, first + k);
                        let a = &mut acc[o.shot as usize];
                        a[0] += 1.0;
                        a[1] +=
                            (model(&refit.maps.texels[t], n, o, ind) - o.radiance).length_squared() as f64;
                        a[2] +=
                            (model(&estimate.maps.texels[t], n, o, ind) - o.radiance).length_squared() as f64;
                        a[3] += o.radiance.length_squared() as f64;
                    }
                    acc
                },
            )
            .reduce(
                || vec![[0.0f64; 4]; shots],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        for c in 0..4 {
                            x[c] += y[c];
                        }
                    }
                    a
                },
            );
        let rel = |num: f64, den: f64| (num / den.max(1e-30)).sqrt();
        let mut pooled = [0.0f64; 4];
        let mut checks = Vec::new();
        for (s, a) in sums.iter().enumerate().filter(|(_, a)| a[0] > 0.0) {
            let (image, camera, light) = &self.shots[s];
            for c in 0..4 {
                pooled[c] += a[c];
            }
            checks.push(ShotCheck {
                image: image.clone(),
                camera: camera.clone(),
                light: *light,
                observations: a[0] as usize,
                rel_rmse: rel(a[1], a[3]),
                fitted_rel_rmse: rel(a[2], a[3]),
            });
        }
        (pooled[0] > 0.0).then(|| Validation {
            share: self.share,
            lights: self.held.clone(),
            observations: pooled[0] as usize,
            rel_rmse: rel(pooled[1], pooled[3]),
            fitted_rel_rmse: rel(pooled[2], pooled[3]),
            shots: checks,
            seconds: clock.elapsed().as_secs_f64(),
        })
    }
}

/// [`Check::new`] then [`Check::score`]: `share` of `m.lights` out of a refit of `estimate`
/// (found from `m`'s observations with their indirect light `indirect`), and its prediction of
/// them. `None` where nothing is held out.
pub fn validate(
    m: Measured,
    indirect: &[Indirect],
    estimate: &Estimate,
    share: f32,
    fit: &FitOptions,
) -> Option<Validation> {
    let clock = Instant::now();
    let check = Check::new(m, share)?;
    let mut v = check.score(m.scene, m.obs, indirect, estimate, fit)?;
    v.seconds = clock.elapsed().as_secs_f64();
    Some(v)
}
