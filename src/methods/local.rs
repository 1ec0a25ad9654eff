//! Method I — inverse local rendering: no interreflection. ρd from the T_diff observations
//! (stage a), ρs and α by simplex (stage b), then once more with the observations classified by
//! the fitted roughness.

use super::{
    classify_texels, fill_unmeasured, fit_diffuse, fit_specular, materials, residual, Estimate, Fill,
    FitOptions, Indirect,
};
use crate::maps::ParamMaps;
use crate::observe::Observations;
use crate::scene::Scene;

/// Runs Method I; returns the estimate, the simplex evaluations spent and the relative residual.
pub fn estimate(scene: &Scene, obs: &Observations, opts: &FitOptions) -> (Estimate, u64, f64) {
    let indirect = vec![Indirect::default(); obs.obs.len()];
    let (w, h) = (scene.tex_w(), scene.tex_h());
    let mut maps = ParamMaps::uniform(w, h, [0.0; 3], 0.0, opts.alpha_guess);
    let mut evals = 0;
    let mut status = Vec::new();
    let mut found = Vec::new();
    for round in 0..2 {
        let classes;
        (classes, status) = classify_texels(scene, obs, (round > 0).then_some((&maps, &status[..])), opts);
        fit_diffuse(scene, obs, &classes, &indirect, &status, &mut maps);
        evals += fit_specular(scene, obs, &indirect, &status, &mut maps, opts);
        fill_unmeasured(scene, &mut maps, &status, Fill::Diffuse);
        let e;
        (e, found) = materials::fill_specular(scene, obs, &indirect, &status, &mut maps, opts, &[]);
        evals += e;
    }
    let res = residual(scene, obs, &indirect, &status, &maps);
    (Estimate { maps, status, materials: found }, evals, res)
}
