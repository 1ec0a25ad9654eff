//! The refit of one iteration: classification of the observations, stage (a) (ρd by linear
//! least squares on the T_diff observations), stage (b) (ρs and α by downhill simplex, with an F
//! test against ρs = 0) and the residual of Eq. (5).

use super::model::{
    diffuse_split, indirect_of, lobe_sse, model, normal_of, specular_terms, Indirect, SpecularTerm,
};
use super::{max_rho_s, FitOptions, Status, MAX_ALPHA, MIN_SPECULAR_F};
use crate::inverse::observe::{classify, Class, Observation, Observations};
use crate::inverse::plan::{NEED_DIFFUSE, NEED_SPECULAR};
use crate::model::layout::TexelParams;
use crate::model::maps::{ParamMaps, MIN_ALPHA};
use crate::scene::Scene;
use crate::util::simplex;
use glam::Vec3;
use rayon::prelude::*;

/// Class of every observation, and the status each texel's class counts give it.
///
/// The status — what a texel can measure — is a property of the capture, not of the estimate:
/// it counts the classes under the roughness guess `alpha_guess`, as the planner does. (Under
/// each texel's fitted α, a texel whose fit came out sharper than the guess lost its highlights,
/// fell to diffuse-only, was classified under the guess again the next iteration and regained
/// them: the fitted set, and the residual, flipped with period 2.)
///
/// The classes that stage (a) uses take, for fully estimated texels, the sharper of the guess
/// and `current`'s α (per texel, with the statuses of the pass before; elsewhere the guess): a
/// sharp measured lobe lets more views count as diffuse-only, and never fewer than the status
/// promised. An interpolated α decides nothing.
pub fn classify_texels(
    scene: &Scene,
    obs: &Observations,
    current: Option<(&[f32], &[Status])>,
    opts: &FitOptions,
) -> (Vec<Class>, Vec<Status>) {
    let classes_of = |t: usize, a: f32| -> Vec<Class> {
        let n = normal_of(scene, t);
        obs.of(t).iter().map(|o| classify(n, o.wi, o.wo, a, &opts.classify)).collect()
    };
    let mut classes: Vec<Class> =
        (0..obs.texels()).into_par_iter().flat_map_iter(|t| classes_of(t, opts.alpha_guess)).collect();
    let status: Vec<Status> = (0..obs.texels())
        .map(|t| {
            let c = &classes[obs.start[t] as usize..obs.start[t + 1] as usize];
            let diffuse = c.iter().filter(|c| **c == Class::Diffuse).count() as u32;
            let specular = c.iter().filter(|c| **c == Class::Specular).count() as u32;
            match scene.atlas.texels[t] {
                None => Status::Uncovered,
                Some(_) if diffuse < NEED_DIFFUSE => Status::Unobserved,
                Some(_) if specular < NEED_SPECULAR => Status::DiffuseOnly,
                Some(_) => Status::Full,
            }
        })
        .collect();
    // Only the fully estimated texels fitted sharper than the guess classify differently.
    if let Some((alpha, s)) = current {
        let sharper: Vec<(usize, Vec<Class>)> = (0..obs.texels())
            .into_par_iter()
            .filter(|&t| s[t] == Status::Full && status[t] == Status::Full && alpha[t] < opts.alpha_guess)
            .map(|t| (t, classes_of(t, alpha[t])))
            .collect();
        for (t, c) in sharper {
            classes[obs.start[t] as usize..obs.start[t + 1] as usize].copy_from_slice(&c);
        }
    }
    (classes, status)
}

/// Stage (a): ρd per channel by linear least squares over the T_diff observations of every texel
/// with status ≥ diffuse-only, the specular terms (direct and indirect) of the current ρs and α
/// taken off first.
pub fn fit_diffuse(
    scene: &Scene,
    obs: &Observations,
    classes: &[Class],
    indirect: &[Indirect],
    status: &[Status],
    maps: &mut ParamMaps,
) {
    maps.texels.par_iter_mut().enumerate().for_each(|(t, p)| {
        if !matches!(status[t], Status::DiffuseOnly | Status::Full) {
            return;
        }
        let n = normal_of(scene, t);
        let (mut num, mut den) = (Vec3::ZERO, Vec3::ZERO);
        let first = obs.start[t] as usize;
        for (k, o) in obs.of(t).iter().enumerate() {
            if classes[first + k] != Class::Diffuse {
                continue;
            }
            let (spec, x) = diffuse_split(p, n, o, indirect_of(indirect, first + k));
            num += x * (o.radiance - spec);
            den += x * x;
        }
        let rd = Vec3::select(den.cmpgt(Vec3::ZERO), num / den.max(Vec3::splat(1e-30)), Vec3::ZERO);
        p.rho_d = rd.max(Vec3::ZERO).into();
    });
}

/// F statistic of a model with two more free parameters (`sse_free`, fitted to `n` observations)
/// against a fixed one (`sse_fixed`). An observation's three channels count as one degree of
/// freedom, not three: the specular term is grey (one ρs·lobe in every channel) and a pixel's
/// noise is shared by its channels (the same light paths; demosaicing in a camera), so counting
/// them apart made F up to three times too large, and on a uniform glossy fold a third of the
/// fully estimated texels (1 152 of 3 489) fitted their own lobe to noise instead of sharing the
/// material's (relit under held-out lights 4.5%; with one per observation 154 texels, 2.45%).
pub(crate) fn f_statistic(sse_fixed: f64, sse_free: f64, n: usize) -> f64 {
    let dof = n.saturating_sub(2).max(1) as f64;
    (sse_fixed - sse_free).max(0.0) / 2.0 / (sse_free / dof).max(1e-30)
}

/// A fitted specular lobe.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LobeFit {
    pub rho_s: f32,
    pub alpha: f32,
    /// F statistic of the two specular parameters against ρs = 0.
    pub f_stat: f64,
    /// Objective evaluations spent.
    pub evals: u32,
}

impl LobeFit {
    /// Whether the lobe explains clearly more than noise would ([`MIN_SPECULAR_F`]).
    pub fn significant(&self) -> bool {
        self.f_stat >= MIN_SPECULAR_F
    }
}

/// ρs and α by downhill simplex over (ρs, ln α) on the squared error of `terms`, started from
/// the better of `start` and a coarse scan of α (ρs in closed form at each α), with the F test
/// of the lobe against ρs = 0 (a sharp lobe can always explain one noisy observation; a real
/// highlight explains many times the residual variance).
///
/// Censored terms (clipped pixels) are left out of the fit: as a constraint that the lobe reach
/// the sensor's level they made the real ball's pooled lobe sharper and stronger (ρs 0.019, α
/// 0.022 against 0.013, 0.043) and its relighting under held-out lights worse (10.0% against
/// 7.4% with the same ρd): the real highlight's core is sharper than a Ward lobe that fits its
/// shoulders. They count where a lobe is validated ([`cv_sse`]): a lobe that falls short of a
/// clipped view predicts it wrong.
///
/// ρs stays within `max_rho_s` ([`super::max_rho_s`] of the ρd taken off the terms).
pub(crate) fn fit_lobe(
    terms: &[SpecularTerm],
    start: (f32, f32),
    max_rho_s: f32,
    opts: &FitOptions,
) -> LobeFit {
    if terms.iter().any(|t| t.censored) {
        let seen: Vec<SpecularTerm> = terms.iter().filter(|t| !t.censored).copied().collect();
        return fit_lobe(&seen, start, max_rho_s, opts);
    }
    let sse = |rho_s: f32, alpha: f32| lobe_sse(terms, rho_s, alpha);
    let closed_form = |alpha: f32| -> f32 {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for t in terms {
            let x = t.basis(alpha);
            num += x.dot(t.rest) as f64;
            den += x.dot(x) as f64;
        }
        if den > 0.0 {
            ((num / den) as f32).clamp(0.0, max_rho_s)
        } else {
            0.0
        }
    };
    let mut start = (start.0.clamp(0.0, max_rho_s), start.1.clamp(MIN_ALPHA, MAX_ALPHA));
    let mut best = sse(start.0, start.1);
    for k in 0..12 {
        let a = 0.02 * (MAX_ALPHA / 0.02).powf(k as f32 / 11.0) * 0.6;
        let rs = closed_form(a);
        let f = sse(rs, a);
        if f < best {
            best = f;
            start = (rs, a);
        }
    }
    let (lo, hi) = ((MIN_ALPHA as f64).ln(), (MAX_ALPHA as f64).ln());
    let objective = |x: &[f64; 2]| {
        if x[0] < 0.0 || x[0] > max_rho_s as f64 || x[1] < lo || x[1] > hi {
            return f64::INFINITY;
        }
        sse(x[0] as f32, x[1].exp() as f32)
    };
    let x0 = [start.0 as f64, (start.1 as f64).ln()];
    let m = simplex::minimize(objective, x0, [0.25 * x0[0] + 0.01, 0.2], &opts.simplex);
    let (rho_s, alpha, fitted) = if m.f <= best {
        (m.x[0] as f32, (m.x[1].exp() as f32).clamp(MIN_ALPHA, MAX_ALPHA), m.f)
    } else {
        (start.0, start.1, best)
    };
    let f_stat = f_statistic(sse(0.0, alpha), fitted, terms.len());
    LobeFit { rho_s, alpha, f_stat, evals: m.evals + 13 }
}

/// Folds over lights of the cross-validation that decides the model choices (a texel's own lobe
/// against its material's, a material's own against another's).
pub(crate) const FOLDS: u32 = 4;

/// The fold of `light`: a multiplicative hash, so that a rig's lights in order (rows of a grid,
/// the planner's picks) do not fall into folds by their position.
pub(crate) fn fold_of(light: u32) -> u32 {
    (light.wrapping_add(1).wrapping_mul(0x9E37_79B1) >> 16) % FOLDS
}

/// Cross-validated squared error of a lobe fitted to `terms`: for each fold of lights, the lobe
/// fitted (from `start`) to the other folds' terms predicts the fold's, and the errors add up.
/// It measures how well a lobe of its own predicts views it was not fitted to, which the fit's
/// own residual (or an F test on it) cannot: a lobe extrapolated from a clipped highlight's
/// tails fits them as well as any, and predicts the next light's highlight many times too high.
/// A fold whose complement has no term is predicted by ρs = 0. `None` where the views near
/// the mirror direction (T_spec under the roughness `reach`) fall into fewer than two folds: all
/// of a highlight from one light, no fold of lights can test a lobe fitted to it, and the
/// caller decides as before, by the F test.
pub(crate) fn cv_sse(
    terms: &[SpecularTerm],
    start: (f32, f32),
    max_rho_s: f32,
    reach: f32,
    opts: &FitOptions,
) -> Option<Validated> {
    let near = (opts.classify.specular_tan * reach).powi(2);
    let mut folds = [false; FOLDS as usize];
    for t in terms.iter().filter(|t| t.geometry.tan2 <= near) {
        folds[fold_of(t.light) as usize] = true;
    }
    if folds.iter().filter(|f| **f).count() < 2 {
        return None;
    }
    let mut total = Validated::default();
    for k in 0..FOLDS {
        let (held, fitted): (Vec<SpecularTerm>, Vec<SpecularTerm>) =
            terms.iter().partition(|t| fold_of(t.light) == k);
        if held.is_empty() {
            continue;
        }
        let (rho_s, alpha) = if fitted.is_empty() {
            (0.0, start.1)
        } else {
            let f = fit_lobe(&fitted, start, max_rho_s, opts);
            if f.significant() {
                (f.rho_s, f.alpha)
            } else {
                (0.0, f.alpha)
            }
        };
        total.add(&Validated::of(&held, rho_s, alpha.max(MIN_ALPHA)));
    }
    Some(total)
}

/// A lobe's squared error on views, apart: the seen ones, and the shortfall below the censored
/// ones' bounds (clipped pixels).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Validated {
    pub seen: f64,
    pub censored: f64,
}

impl Validated {
    /// The errors of the lobe (ρs, α) on `terms`.
    pub fn of(terms: &[SpecularTerm], rho_s: f32, alpha: f32) -> Validated {
        let mut v = Validated::default();
        for t in terms {
            let e = t.error(rho_s, alpha);
            if t.censored {
                v.censored += e;
            } else {
                v.seen += e;
            }
        }
        v
    }

    fn add(&mut self, o: &Validated) {
        self.seen += o.seen;
        self.censored += o.censored;
    }

    /// Whether a lobe with these (cross-validated) errors predicts better than one with
    /// `other`'s: less error on the seen views, and no more shortfall on the clipped ones (a
    /// clipped view is a constraint that the prediction must reach, not evidence for a stronger
    /// lobe: a texel whose every near-mirror view clipped would otherwise take a lobe whose peak
    /// grows without bound, as nothing seen says otherwise).
    pub fn beats(&self, other: &Validated) -> bool {
        self.seen < other.seen && self.censored <= other.censored * (1.0 + 1e-6) + 1e-12
    }

    /// Whether a lobe of two fitted parameters with these cross-validated errors stands against
    /// one fitted to nothing here (`other`): it [`beats`](Self::beats) it, by the F statistic of
    /// its two parameters on the validated errors over `seen` views of at least `min_f`.
    pub fn stands_against(&self, other: &Validated, seen: usize, min_f: f64) -> bool {
        self.beats(other) && f_statistic(other.seen, self.seen, seen) >= min_f
    }
}

/// Stage (b): ρs and α per fully observed texel by `fit_lobe` on all its observations with ρd
/// fixed, warm-started from the current values. A lobe that fails the F test against ρs = 0
/// ([`MIN_SPECULAR_F`]) is dropped.
pub fn fit_specular(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    status: &[Status],
    maps: &mut ParamMaps,
    opts: &FitOptions,
) -> u64 {
    let evals: Vec<u32> = maps
        .texels
        .par_iter_mut()
        .enumerate()
        .map(|(t, p)| {
            if status[t] != Status::Full {
                return 0;
            }
            let terms: Vec<SpecularTerm> = specular_terms(scene, obs, indirect, t, p).collect();
            let fit = fit_lobe(&terms, (p.rho_s, p.alpha), max_rho_s(p.rho_d, opts.lobe), opts);
            if fit.significant() {
                p.rho_s = fit.rho_s;
                p.alpha = fit.alpha;
            } else {
                p.rho_s = 0.0;
                p.alpha = opts.alpha_guess;
            }
            fit.evals
        })
        .collect();
    evals.iter().map(|e| *e as u64).sum()
}

/// Relative residual √(Σ‖L − L̂‖² / Σ‖L‖²): the squared differences of Eq. (5) between observed
/// and modelled radiance over every observation of texels with status ≥ diffuse-only.
pub fn residual(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    status: &[Status],
    maps: &ParamMaps,
) -> f64 {
    relative(scene, obs, indirect, status, maps, |p, n, o, ind| o.radiance - model(p, n, o, ind))
}

/// How much the interreflected light changes the modelled radiance, √(Σ‖L̂ − L̂₀‖² / Σ‖L‖²) with
/// L̂₀ the model without the indirect terms, over the observations [`residual`] counts: on a
/// convex object 0, where no light comes back.
pub fn indirect_share(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    status: &[Status],
    maps: &ParamMaps,
) -> f64 {
    relative(scene, obs, indirect, status, maps, |p, n, o, ind| {
        model(p, n, o, ind) - model(p, n, o, &Indirect::default())
    })
}

/// √(Σ‖d‖² / Σ‖L‖²) over every observation of texels with status ≥ diffuse-only, d = `diff` of
/// the texel's parameters, its normal, the observation and its indirect light.
fn relative(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    status: &[Status],
    maps: &ParamMaps,
    diff: impl Fn(&TexelParams, Vec3, &Observation, &Indirect) -> Vec3 + Sync,
) -> f64 {
    let (sum, norm) = (0..obs.texels())
        .into_par_iter()
        .filter(|t| matches!(status[*t], Status::DiffuseOnly | Status::Full))
        .map(|t| {
            let n = normal_of(scene, t);
            let first = obs.start[t] as usize;
            obs.of(t).iter().enumerate().fold((0.0, 0.0), |acc, (k, o)| {
                let d = diff(&maps.texels[t], n, o, indirect_of(indirect, first + k));
                (acc.0 + d.length_squared() as f64, acc.1 + o.radiance.length_squared() as f64)
            })
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    (sum / norm.max(1e-30)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inverse::methods::MAX_RHO_S;
    use crate::model::lobe::{Lobe, LobeGeometry};

    /// A view for the lobe fits: tan²θh `tan2`, under light `light`, with the radiance the lobe
    /// (ρs, α) gives it, or for a censored view the level it clipped at.
    fn view(tan2: f32, light: u32, lobe: (f32, f32), clip: Option<f32>) -> SpecularTerm {
        let geometry = LobeGeometry { tan2, k: 1.0 / (4.0 * std::f32::consts::PI), ..Default::default() };
        let e_direct = Vec3::ONE;
        let mut t = SpecularTerm {
            lobe: Lobe::Ward,
            rest: Vec3::ZERO,
            geometry,
            e_direct,
            s_ind: Vec3::ZERO,
            light,
            censored: false,
        };
        t.rest = lobe.0 * t.basis(lobe.1);
        if let Some(level) = clip {
            t.rest = t.rest.min(Vec3::splat(level));
            t.censored = true;
        }
        t
    }

    #[test]
    fn a_lobe_keeps_rho_d_plus_rho_s_within_one() {
        assert_eq!(max_rho_s([0.8, 0.95, 0.5], Lobe::Ward), 1.0 - 0.95);
        assert_eq!(max_rho_s([1.2, 0.5, 0.5], Lobe::Ward), 0.0);
        // Views that a lobe of ρs 0.3 explains, on a texel whose ρd leaves room for 0.1.
        let views: Vec<SpecularTerm> =
            (0..12).map(|l| view(0.0008 * l as f32, l, (0.3, 0.06), None)).collect();
        let free = fit_lobe(&views, (0.05, 0.1), MAX_RHO_S, &FitOptions::default());
        assert!((free.rho_s / 0.3 - 1.0).abs() < 0.02, "{free:?}");
        let bound = fit_lobe(&views, (0.05, 0.1), 0.1, &FitOptions::default());
        assert!(bound.rho_s <= 0.1 && bound.rho_s > 0.05, "{bound:?}");
    }

    #[test]
    fn a_highlight_from_lights_of_one_fold_cannot_be_validated() {
        let lobe = (0.05, 0.06);
        let lights: Vec<u32> = (0..64).filter(|&l| fold_of(l) == 0).take(4).collect();
        let one_fold: Vec<SpecularTerm> =
            lights.iter().map(|&l| view(0.0004 * l as f32, l, lobe, None)).collect();
        assert!(cv_sse(&one_fold, lobe, MAX_RHO_S, 0.15, &FitOptions::default()).is_none());
        let spread: Vec<SpecularTerm> = (0..8).map(|l| view(0.0004 * l as f32, l, lobe, None)).collect();
        assert!((0..8).map(fold_of).collect::<std::collections::BTreeSet<_>>().len() >= 2);
        assert!(cv_sse(&spread, lobe, MAX_RHO_S, 0.15, &FitOptions::default()).is_some());
    }

    #[test]
    fn a_clipped_view_is_a_bound_the_lobe_must_reach() {
        // The lobe's peak clips at 0.2: a lobe that reaches it has no error there, one that falls
        // short has its shortfall; and no lower error on the views seen makes up for falling
        // short of a clipped one.
        let lobe = (0.05, 0.06);
        let peak = view(0.0, 0, lobe, None).rest.x;
        let clipped = view(0.0, 0, lobe, Some(0.5 * peak));
        assert!(clipped.censored);
        assert_eq!(clipped.error(lobe.0, lobe.1), 0.0);
        assert_eq!(clipped.error(10.0 * lobe.0, lobe.1), 0.0, "overshooting a bound is no error");
        let short = clipped.error(0.25 * lobe.0, lobe.1);
        assert!((short - 3.0 * (0.25 * peak as f64).powi(2)).abs() < 1e-6 * short, "{short}");
        let reaches = Validated { seen: 1.0, censored: 0.0 };
        let falls_short = Validated { seen: 0.5, censored: 0.1 };
        assert!(!falls_short.beats(&reaches) && reaches.beats(&Validated { seen: 2.0, censored: 0.0 }));
        // The fit leaves the bound out: it is fitted to the views seen alone.
        let seen: Vec<SpecularTerm> = (1..12).map(|l| view(0.0008 * l as f32, l, lobe, None)).collect();
        let mut with_clip = seen.clone();
        with_clip.push(view(0.0, 0, lobe, Some(0.1 * peak)));
        let (a, b) = (
            fit_lobe(&seen, (0.02, 0.1), MAX_RHO_S, &FitOptions::default()),
            fit_lobe(&with_clip, (0.02, 0.1), MAX_RHO_S, &FitOptions::default()),
        );
        assert_eq!((a.rho_s, a.alpha), (b.rho_s, b.alpha));
    }
}
