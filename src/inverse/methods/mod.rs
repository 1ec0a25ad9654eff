//! The inverse methods as one driver loop: each iteration asks a *source of indirect light*
//! for every observation's indirect light under the current estimate, refits the parameters
//! (stage (a) ρd, stage (b) ρs and α, then the materials' lobes for texels without their own),
//! measures the residual of Eq. (5) and keeps the best estimate. The three methods differ only
//! in the source ([`indirect`]) and in their schedule ([`Schedule`]):
//!
//! - Method I, inverse local rendering: no indirect light, two passes (the second classifies
//!   the observations by the fitted roughness);
//! - Method II, inverse radiosity: diffuse interreflection solved from the current ρd, a few
//!   passes of stage (a), then stage (b) once;
//! - Method III, inverse photon mapping: diffuse and specular interreflection gathered from
//!   photon maps traced with the current estimate, `th` iterations, the least residual kept.
//!
//! The forward model of one observation is in [`model`](mod@model), the refit's stages in [`refit`], the
//! interpolation of unmeasured texels in [`fill`](mod@fill) and the shared lobes of materials in
//! [`materials`].

pub mod fill;
pub mod indirect;
pub mod materials;
pub mod model;
pub mod normals;
pub mod refit;
pub mod validate;

pub use fill::{fill, fill_unmeasured, Fill};
pub use model::{model, physical, Indirect};
pub use refit::{classify_texels, fit_diffuse, fit_specular, residual};

use crate::capture::Capture;
use crate::error::Result;
use crate::inverse::observe::{Class, ClassifyOptions, Geometry, Observations};
use crate::inverse::photon::PhotonStages;
use crate::model::lobe::Lobe;
use crate::model::maps::ParamMaps;
use crate::scene::Scene;
use crate::util::simplex::SimplexOptions;
use indirect::none::NoIndirect;
use indirect::photon::{PhotonMethodOptions, PhotonSource};
use indirect::radiosity::{Links, RadiosityOptions, RadiositySource};
use indirect::IndirectSource;
use serde::Serialize;
use std::time::Instant;

/// What a texel's parameters rest on (the values of `status.png`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Status {
    /// No triangle covers the texel.
    Uncovered = 0,
    /// Covered but without a diffuse-only observation: every parameter interpolated.
    Unobserved = 64,
    /// ρd measured; ρs and α interpolated (the highlight was not observable).
    DiffuseOnly = 128,
    /// ρd, ρs and α all measured.
    Full = 255,
}

/// Largest roughness the fit accepts.
pub const MAX_ALPHA: f32 = 1.0;

/// Least F statistic (explained variance of the two specular parameters over the residual
/// variance) for a fitted lobe to be kept; below it the texel is measured as ρs = 0.
pub const MIN_SPECULAR_F: f64 = 20.0;

/// Largest ρs the fit accepts (a passive surface reflects at most what it receives).
pub const MAX_RHO_S: f32 = 1.0;

/// Largest ρs a texel or material of diffuse albedo `rho_d` may take in `lobe`. Ward: a passive
/// surface reflects at most what it receives, ρd + ρs ≤ 1 in every channel, and ρs is one grey
/// value. The coated lobe: the base gets only what the coat lets through, so any ρd ≤ 1 goes
/// with any ρs up to [`MAX_COAT_RHO_S`].
pub fn max_rho_s(rho_d: [f32; 3], lobe: Lobe) -> f32 {
    match lobe {
        Lobe::Ward => (1.0 - rho_d[0].max(rho_d[1]).max(rho_d[2])).clamp(0.0, MAX_RHO_S),
        Lobe::Ggx { .. } => MAX_COAT_RHO_S,
    }
}

/// Largest ρs of the coated lobe: a clear coat of the maps' index, which reflects F and lets
/// 1 − F through (a coat of higher index wants `--ior`).
pub const MAX_COAT_RHO_S: f32 = 1.0;

/// Settings shared by the methods.
#[derive(Clone, Copy, Debug)]
pub struct FitOptions {
    /// Observation classes.
    pub classify: ClassifyOptions,
    /// Roughness assumed before anything is fitted.
    pub alpha_guess: f32,
    /// The simplex's stopping rule.
    pub simplex: SimplexOptions,
    /// How texels without a specular measurement of their own get ρs and α.
    pub specular_fill: materials::SpecularFill,
    /// The lobe the maps are fitted in (the first estimate's texels carry it on).
    pub lobe: Lobe,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            classify: ClassifyOptions::default(),
            alpha_guess: 0.15,
            simplex: SimplexOptions { max_evals: 300, f_tol: 1e-7, f_abs: 1e-14, x_tol: 1e-5 },
            specular_fill: materials::SpecularFill::default(),
            lobe: Lobe::Ward,
        }
    }
}

/// An estimate: the maps and what each texel rests on.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// Parameter maps.
    pub maps: ParamMaps,
    /// Per texel.
    pub status: Vec<Status>,
    /// The materials whose pooled lobes filled the texels without a specular measurement (empty
    /// when they were interpolated along rows).
    pub materials: Vec<materials::Material>,
    /// Per texel: whether it kept its own lobe against its material's (empty before any fill).
    pub own_lobe: Vec<bool>,
    /// Per texel: its material, an index into `materials` (empty before any fill).
    pub material: Vec<Option<usize>>,
}

impl Estimate {
    /// Texels per status: uncovered, unobserved, diffuse only, full.
    pub fn status_counts(&self) -> [usize; 4] {
        let mut c = [0; 4];
        for s in &self.status {
            c[match s {
                Status::Uncovered => 0,
                Status::Unobserved => 1,
                Status::DiffuseOnly => 2,
                Status::Full => 3,
            }] += 1;
        }
        c
    }

    /// `status.png` values.
    pub fn status_bytes(&self) -> Vec<u8> {
        self.status.iter().map(|s| *s as u8).collect()
    }
}

/// Largest albedo the forward simulations use: an estimate above it (noise, or a local model's
/// overestimate) would make light multiply between surfaces.
pub const MAX_ALBEDO: f32 = 0.98;

pub use crate::util::stats::IterationStats;

/// What one pass of the driver loop does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    /// Bring the indirect light up to the current estimate first.
    pub source: bool,
    /// Classify the observations anew under the current roughness (else keep the classes and
    /// statuses of the previous pass).
    pub classify: bool,
    /// Stage (a): ρd, then ρd filled where it was not measured.
    pub diffuse: bool,
    /// Stage (b): the fully observed texels' own lobes.
    pub specular: bool,
    /// Start the materials from the previous pass's (else cluster ρd afresh).
    pub follow_materials: bool,
}

/// Which pass's estimate a method returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// The last.
    Last,
    /// The one with the least residual (the first of equals).
    LeastResidual,
}

/// Why a method's loop ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Stop {
    /// Its schedule ran out (for Method III: `--iterations` reached).
    Schedule {
        /// Passes run.
        passes: usize,
    },
    /// The least residual did not improve by more than the residual's noise scale over the last
    /// `window` passes.
    Converged {
        /// Passes run.
        passes: usize,
        /// The window k.
        window: usize,
        /// How much the last `window` passes lowered the least residual (≤ 0: not at all).
        improvement: f64,
        /// The residual's noise scale from pass to pass (see [`noise_scale`]).
        noise: f64,
    },
    /// The last pass lowered the least residual by less than the share `pass_gain` of it:
    /// another would buy less than that ([`converged`]).
    SmallGain {
        /// Passes run.
        passes: usize,
        /// How much the last pass lowered the least residual, as a share of it (≤ 0: not at all).
        gain: f64,
        /// The share below which a pass does not pay for itself.
        pass_gain: f64,
    },
    /// The last pass lowered the least error on lights held out of a refit
    /// ([`validate::Check`]) by less than the share `pass_gain` of it.
    HeldOutGain {
        /// Passes run.
        passes: usize,
        /// How much the last pass lowered the least held-out error, as a share of it.
        gain: f64,
        /// The share below which a pass does not pay for itself.
        pass_gain: f64,
    },
    /// No hemisphere ray from the object's texels comes back to it (at most [`CONVEX_HITS`] of
    /// them): the object is convex and sends none of its light back to itself, so Method III
    /// was not run and Method II's maps are kept.
    Convex {
        /// The share of hemisphere rays that hit the object again.
        hit_share: f64,
    },
    /// The interreflected light the first pass gathered changes the modelled radiance by less
    /// than [`NO_INDIRECT_SHARE`] of the start's residual (a convex object): iterating would fit
    /// noise, so the start's maps (Method II's) are kept.
    NoIndirect {
        /// [`refit::indirect_share`] of the first pass's light under the start's maps.
        share: f64,
        /// The start's residual under that light.
        residual: f64,
    },
}

/// At most this share of the hemisphere rays coming back to the object counts as none
/// ([`Stop::Convex`]): on the real ball 0, on the bear and the fold several percent.
pub const CONVEX_HITS: f64 = 1e-4;

/// Below this share of the start's residual, the interreflected light Method III gathers is not
/// worth iterating on ([`Stop::NoIndirect`]). On the concave scenes it is many times the residual
/// (the glossy fold: Method II's 6.75% relit against Method III's 2.40%); on a convex ball it is
/// 0.
pub const NO_INDIRECT_SHARE: f64 = 0.1;

impl Stop {
    /// What the kept estimate is, for the terminal and the report: the iteration kept (`chosen`
    /// counts from 0) of `passes`, or the start's maps.
    pub fn kept(&self, chosen: usize, passes: usize) -> String {
        match self {
            Stop::NoIndirect { .. } | Stop::Convex { .. } => "kept Method II's maps".to_string(),
            _ => format!("kept iteration {} of {passes}", chosen + 1),
        }
    }

    /// One line for the terminal.
    pub fn describe(&self) -> String {
        match self {
            Stop::Schedule { passes } => format!("stopped at the iteration limit ({passes})"),
            Stop::Converged { passes, window, improvement, noise } => format!(
                "converged after {passes} iterations: the last {window} lowered the least residual by {:.4} points, within its noise scale {:.4}",
                improvement.max(0.0) * 100.0,
                noise * 100.0
            ),
            Stop::SmallGain { passes, gain, pass_gain } => format!(
                "stopped after {passes} iterations: the last lowered the least residual by {:.2}% of it, under the {:.2}% a pass must gain (--pass-gain)",
                gain.max(0.0) * 100.0,
                pass_gain * 100.0
            ),
            Stop::HeldOutGain { passes, gain, pass_gain } => format!(
                "stopped after {passes} iterations: the last lowered the least error on the lights held out of the check by {:.2}% of it, under the {:.2}% a pass must gain (--pass-gain)",
                gain.max(0.0) * 100.0,
                pass_gain * 100.0
            ),
            Stop::Convex { hit_share } => format!(
                "not run: {:.3}% of the hemisphere rays from the object's texels come back to it (a convex object sends none of its light back to itself), so Method II's maps are kept",
                hit_share * 100.0
            ),
            Stop::NoIndirect { share, residual } => format!(
                "stopped after one iteration: the interreflected light it gathers changes the modelled radiance by {:.4}%, under a tenth of the residual ({:.3}%), so there is none to take out (a convex object); Method II's maps are kept",
                share * 100.0,
                residual * 100.0
            ),
        }
    }
}

/// Noise scale of a residual series from pass to pass: the robust standard deviation of its
/// second differences over the last `3·window` passes (1.4826 · median |r″| / √6 — a second
/// difference of independent noise has variance 6σ², and a steady trend cancels out), or `None`
/// with fewer than three of them.
pub fn noise_scale(residuals: &[f64], window: usize) -> Option<f64> {
    let tail = &residuals[residuals.len().saturating_sub(3 * window.max(1))..];
    let mut d: Vec<f64> = tail.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs()).collect();
    if d.len() < 3 {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let median = if d.len() % 2 == 1 { d[d.len() / 2] } else { 0.5 * (d[d.len() / 2 - 1] + d[d.len() / 2]) };
    Some(1.4826 * median / 6f64.sqrt())
}

/// The stopping rules of a loop that keeps its least residual (none with `window` 0):
/// - from the second pass on, stop at the first that lowers the least residual by less than the
///   share `pass_gain` of it ([`Stop::SmallGain`]; 0 turns this rule off);
/// - stop once the last `window` passes have not lowered the least residual by more than
///   [`noise_scale`], after at least `window + 3` passes ([`Stop::Converged`]).
///
/// `None` while the loop should go on.
pub fn converged(residuals: &[f64], window: usize, pass_gain: f64) -> Option<Stop> {
    let n = residuals.len();
    if window == 0 {
        return None;
    }
    let least = |r: &[f64]| r.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(stop) = small_gain(residuals, pass_gain) {
        return Some(stop);
    }
    if n < window + 3 {
        return None;
    }
    let noise = noise_scale(residuals, window)?;
    let improvement = least(&residuals[..n - window]) - least(&residuals[n - window..]);
    (improvement <= noise).then_some(Stop::Converged { passes: n, window, improvement, noise })
}

/// The pass-gain rule alone ([`converged`]'s first): from the second pass on, [`Stop::SmallGain`]
/// at the first that lowers the least residual by less than the share `pass_gain` of it (0: never).
pub fn small_gain(residuals: &[f64], pass_gain: f64) -> Option<Stop> {
    let n = residuals.len();
    if pass_gain <= 0.0 || n < 2 {
        return None;
    }
    let least = |r: &[f64]| r.iter().copied().fold(f64::INFINITY, f64::min);
    let before = least(&residuals[..n - 1]);
    let gain = (before - least(residuals)) / before;
    (gain < pass_gain).then_some(Stop::SmallGain { passes: n, gain, pass_gain })
}

/// A method's passes: `rounds` of `step`, then `finish` once.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// Passes of `step` (at most, with `stop_window`).
    pub rounds: usize,
    /// Each of those passes.
    pub step: Step,
    /// A last pass.
    pub finish: Option<Step>,
    /// Which pass's estimate is returned.
    pub keep: Keep,
    /// The window of the stopping rule ([`converged`]); 0 runs every pass.
    pub stop_window: usize,
    /// The least share of the residual a pass must gain ([`converged`]; 0: no such rule).
    pub pass_gain: f64,
    /// Stop after the first pass, keeping the start's maps, where the light that pass's source
    /// gathered is negligible ([`Stop::NoIndirect`]).
    pub stop_without_indirect: bool,
}

impl Schedule {
    /// Method I: two full passes, the first under the roughness guess.
    pub fn local() -> Schedule {
        Schedule {
            rounds: 2,
            step: Step {
                source: false,
                classify: true,
                diffuse: true,
                specular: true,
                follow_materials: false,
            },
            finish: None,
            keep: Keep::Last,
            stop_window: 0,
            pass_gain: 0.0,
            stop_without_indirect: false,
        }
    }

    /// Method II: `rounds` of stage (a) against the solved indirect irradiance, then stage (b).
    ///
    /// The rounds stop early, before the finish, at the first from the second on that lowers
    /// the residual by less than the share `pass_gain` of it (0: all `rounds`).
    pub fn radiosity(rounds: usize, pass_gain: f64) -> Schedule {
        Schedule {
            rounds,
            step: Step {
                source: true,
                classify: true,
                diffuse: true,
                specular: false,
                follow_materials: false,
            },
            finish: Some(Step {
                source: false,
                classify: false,
                diffuse: false,
                specular: true,
                follow_materials: false,
            }),
            keep: Keep::Last,
            stop_window: 0,
            pass_gain,
            stop_without_indirect: false,
        }
    }

    /// Method III: at most `iterations` full passes on fresh indirect light, the least
    /// residual kept, stopped by [`converged`] over `stop_window` passes, and (with a stopping
    /// rule, `stop_window` > 0) after the first where it gathers no interreflected light worth
    /// iterating on ([`Stop::NoIndirect`]).
    pub fn photon(iterations: usize, stop_window: usize, pass_gain: f64) -> Schedule {
        Schedule {
            rounds: iterations,
            step: Step {
                source: true,
                classify: true,
                diffuse: true,
                specular: true,
                follow_materials: true,
            },
            finish: None,
            keep: Keep::LeastResidual,
            stop_window,
            // `stop_window` 0 runs every iteration: no rule of any kind.
            pass_gain: if stop_window > 0 { pass_gain } else { 0.0 },
            stop_without_indirect: stop_window > 0,
        }
    }

    /// Passes in all.
    pub fn passes(&self) -> usize {
        self.rounds + self.finish.is_some() as usize
    }
}

/// What a method returns.
#[derive(Clone, Debug)]
pub struct MethodResult {
    /// The kept estimate.
    pub estimate: Estimate,
    /// Every observation's indirect light in the kept pass (empty for Method I).
    pub indirect: Vec<Indirect>,
    /// With a check ([`run_loop`]): the kept pass's prediction of the held-out lights.
    pub validation: Option<validate::Validation>,
    /// Its relative residual.
    pub residual: f64,
    /// Per pass.
    pub iterations: Vec<IterationStats>,
    /// Index of the kept pass.
    pub chosen: usize,
    /// Simplex evaluations spent.
    pub evals: u64,
    /// Why the loop ended.
    pub stop: Stop,
}

/// The pass a loop keeps: its score (the residual, or the held-out error with a check), its estimate and indirect light (`None`: the current
/// ones) and its index.
type Kept = (f64, Option<(Estimate, Vec<Indirect>)>, usize);

/// One pass's fits against `indirect`, from `current`: the observations classed under
/// `class_alpha` (with `step.classify`; else `classes` and the statuses stay), stage (a) and the
/// fill of ρd, stage (b), then the lobes of the texels without their own. Returns the new
/// estimate and the simplex evaluations spent.
#[expect(clippy::too_many_arguments, reason = "a pass's inputs, its step and the classes it carries")]
pub(crate) fn fit_pass(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    current: &Estimate,
    class_alpha: &[f32],
    step: Step,
    fit: &FitOptions,
    classes: &mut Vec<Class>,
) -> (Estimate, u64) {
    let mut next = Estimate {
        maps: current.maps.clone(),
        status: current.status.clone(),
        materials: Vec::new(),
        own_lobe: Vec::new(),
        material: Vec::new(),
    };
    let mut evals = 0;
    if step.classify {
        (*classes, next.status) = classify_texels(scene, obs, Some((class_alpha, &current.status)), fit);
    }
    if step.diffuse {
        fit_diffuse(scene, obs, classes, indirect, &next.status, &mut next.maps);
        fill_unmeasured(scene, &mut next.maps, &next.status, Fill::Diffuse);
    }
    if step.specular {
        evals += fit_specular(scene, obs, indirect, &next.status, &mut next.maps, fit);
    }
    let prior = if step.follow_materials {
        materials::Prior {
            materials: &current.materials,
            own_lobe: &current.own_lobe,
            material: &current.material,
        }
    } else {
        materials::Prior::default()
    };
    let filled = materials::fill_specular(scene, obs, indirect, &next.status, &mut next.maps, fit, prior);
    next.own_lobe = filled.own_lobe;
    next.material = filled.material;
    next.materials = filled.materials;
    (next, evals + filled.evals)
}

/// The driver loop: `schedule`'s passes from `start`, each getting its indirect light from
/// `source`, then refitting. `progress(done, total, pass)` after every pass.
///
/// With a `check`, every pass is also scored on lights held out of a refit
/// ([`validate::Check`]), and the kept pass and the stopping rules follow that prediction error
/// instead of the residual on the fitted photographs: a pass pays for itself only by predicting
/// light it was not fitted to better.
#[expect(clippy::too_many_arguments, reason = "the loop's data, its source, schedule and check")]
pub fn run_loop(
    scene: &Scene,
    obs: &Observations,
    source: &mut dyn IndirectSource,
    start: &Estimate,
    schedule: &Schedule,
    fit: &FitOptions,
    check: Option<&validate::Check>,
    mut progress: impl FnMut(usize, usize, &IterationStats),
) -> Result<MethodResult> {
    // One per observation where a source gives indirect light; none for Method I.
    let sourced = schedule.step.source || schedule.finish.is_some_and(|f| f.source);
    let mut indirect = if sourced { vec![Indirect::default(); obs.obs.len()] } else { Vec::new() };
    let mut current = start.clone();
    // The α a fully estimated texel's classes are taken under: its lobe's; but where the loop
    // follows its materials, for a texel that takes its material's lobe, the one it started with.
    // (Which material such a texel is in follows its ρd, and its ρd the views that count as
    // diffuse-only: on the pig at 64² a body texel at a grazing edge had ρd 0.70 under the
    // body's α 0.12, nearest the snout, and 0.89 under the snout's 0.08, nearest the body, and
    // went from one to the other every pass, the residual ±0.3 points with it.)
    let step_follows = schedule.step.follow_materials;
    let class_alpha = |e: &Estimate| -> Vec<f32> {
        (0..e.maps.texels.len())
            .map(|t| {
                let borrowed = step_follows && e.own_lobe.get(t) == Some(&false);
                if borrowed {
                    start.maps.texels[t].alpha
                } else {
                    e.maps.texels[t].alpha
                }
            })
            .collect()
    };
    let mut classes: Vec<Class> = Vec::new();
    // The kept pass: its residual, its estimate and indirect light (`None`: the current ones, as
    // `Keep::Last` keeps without a copy) and its index.
    let mut kept: Option<Kept> = None;
    // The kept pass's validation, with a check.
    let mut kept_check = None;
    let mut iterations = Vec::new();
    let mut evals = 0;
    let total = schedule.passes();
    let mut stop = Stop::Schedule { passes: 0 };
    // The rounds, cut short where a stopping rule says so, then the finish once.
    let (mut finish, mut rounds_over) = (schedule.finish, false);
    for it in 0.. {
        let step = if !rounds_over && it < schedule.rounds {
            schedule.step
        } else if let Some(f) = finish.take() {
            rounds_over = true;
            f
        } else {
            break;
        };
        let mut st = IterationStats::default();
        if step.source {
            source.update(&current, it, &mut indirect, &mut st)?;
            if it == 0 && schedule.stop_without_indirect {
                let share = refit::indirect_share(scene, obs, &indirect, &start.status, &start.maps);
                let residual = residual(scene, obs, &indirect, &start.status, &start.maps);
                if share < NO_INDIRECT_SHARE * residual {
                    st.residual = residual;
                    progress(1, total, &st);
                    iterations.push(st);
                    let stop = Stop::NoIndirect { share, residual };
                    return Ok(MethodResult {
                        estimate: start.clone(),
                        indirect,
                        validation: None,
                        residual,
                        iterations,
                        chosen: 0,
                        evals,
                        stop,
                    });
                }
            }
        }
        let t = Instant::now();
        let (next, e) =
            fit_pass(scene, obs, &indirect, &current, &class_alpha(&current), step, fit, &mut classes);
        evals += e;
        if step.specular {
            st.simplex_fits = next.status.iter().filter(|s| **s == Status::Full).count() as u64;
        }
        st.own_lobes = next.own_lobe.iter().filter(|o| **o).count() as u64;
        st.borrowing_materials = next.materials.iter().filter(|m| m.borrowed_from.is_some()).count() as u64;
        let rel = residual(scene, obs, &indirect, &next.status, &next.maps);
        st.fit_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let checked = check.and_then(|c| c.score(scene, obs, &indirect, &next, fit));
        st.held_out = checked.as_ref().map(|v| v.rel_rmse);
        st.check_s = t.elapsed().as_secs_f64();
        current = next;
        // What the kept pass and the stopping rules look at.
        let score = st.held_out.unwrap_or(rel);
        let better = match schedule.keep {
            Keep::Last => true,
            Keep::LeastResidual => kept.as_ref().is_none_or(|k| score < k.0),
        };
        if better {
            let copy =
                matches!(schedule.keep, Keep::LeastResidual).then(|| (current.clone(), indirect.clone()));
            kept = Some((score, copy, it));
            kept_check = checked;
        }
        st.residual = rel;
        log::info!("pass {}: residual {:.4}%, held out {:?}", it + 1, rel * 100.0, st.held_out);
        progress(it + 1, total, &st);
        iterations.push(st);
        if !rounds_over && it < schedule.rounds {
            let scores: Vec<f64> = iterations.iter().map(|i| i.held_out.unwrap_or(i.residual)).collect();
            let rule = if schedule.stop_window > 0 {
                converged(&scores, schedule.stop_window, schedule.pass_gain)
            } else {
                small_gain(&scores, schedule.pass_gain)
            };
            if let Some(s) = rule {
                stop = match s {
                    Stop::SmallGain { passes, gain, pass_gain } if check.is_some() => {
                        Stop::HeldOutGain { passes, gain, pass_gain }
                    }
                    s => s,
                };
                // The finish (Method II's stage (b)) still runs.
                rounds_over = true;
            }
        }
    }
    if let Stop::Schedule { passes } = &mut stop {
        *passes = iterations.len();
    }
    let ((estimate, indirect), chosen) = match kept {
        Some((_, copy, chosen)) => (copy.unwrap_or((current, indirect)), chosen),
        None => ((start.clone(), indirect), 0),
    };
    let residual = iterations.get(chosen).map_or(f64::NAN, |i| i.residual);
    Ok(MethodResult { estimate, indirect, residual, iterations, chosen, evals, stop, validation: kept_check })
}

/// Method I — inverse local rendering, from uniform maps.
pub fn local(scene: &Scene, obs: &Observations, fit: &FitOptions) -> Result<MethodResult> {
    let (w, h) = (scene.tex_w(), scene.tex_h());
    let start = Estimate {
        maps: ParamMaps::uniform(w, h, [0.0; 3], 0.0, fit.alpha_guess).with_lobe(fit.lobe),
        status: vec![Status::Uncovered; scene.atlas.texels.len()],
        materials: Vec::new(),
        own_lobe: Vec::new(),
        material: Vec::new(),
    };
    run_loop(scene, obs, &mut NoIndirect, &start, &Schedule::local(), fit, None, |_, _, _| {})
}

/// What a capture measured, as Methods II and III take it: the scene, the capture, what its
/// cameras see and its lights reach, the observations and the lights they came from.
#[derive(Clone, Copy)]
pub struct Measured<'a> {
    /// The scene (mesh, BVH, texel atlas).
    pub scene: &'a Scene,
    /// The capture.
    pub capture: &'a Capture,
    /// What each camera sees and each light reaches.
    pub geo: &'a Geometry,
    /// The observations.
    pub obs: &'a Observations,
    /// The lights they were taken under.
    pub lights: &'a [usize],
}

/// Method II — inverse radiosity, from Method I's estimate `start`.
pub fn radiosity(
    m: Measured,
    links: &Links,
    start: &Estimate,
    fit: &FitOptions,
    opts: &RadiosityOptions,
) -> Result<MethodResult> {
    let mut source = RadiositySource::new(m.scene, m.capture, m.geo, m.obs, links, m.lights, opts);
    run_loop(
        m.scene,
        m.obs,
        &mut source,
        start,
        &Schedule::radiosity(opts.rounds, opts.pass_gain),
        fit,
        None,
        |_, _, _| {},
    )
}

/// Method III — inverse photon mapping, from Method II's estimate `start`.
///
/// With `check` ([`validate::Check`], made from `m`), every pass is scored on the lights it
/// holds out and the loop keeps and stops by that score ([`run_loop`]).
pub fn photon(
    stages: PhotonStages,
    m: Measured,
    start: &Estimate,
    opts: &PhotonMethodOptions,
    fit: &FitOptions,
    check: Option<&validate::Check>,
    progress: impl FnMut(usize, usize, &IterationStats),
) -> Result<MethodResult> {
    let mut source = PhotonSource::new(stages, m.scene, m.capture, m.obs, m.lights, opts)?;
    run_loop(
        m.scene,
        m.obs,
        &mut source,
        start,
        &Schedule::photon(opts.iterations, opts.stop_window, opts.pass_gain),
        fit,
        check,
        progress,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_descent_does_not_stop() {
        // 1% lower every pass: each window improves the least residual by ~5 noise-free steps.
        let r: Vec<f64> = (0..40).map(|i| 0.05 * 0.99f64.powi(i)).collect();
        for n in 1..=r.len() {
            assert_eq!(converged(&r[..n], 5, 0.0), None, "stopped at {n} during a steady descent");
        }
    }

    #[test]
    fn noise_around_a_plateau_stops_within_a_few_windows() {
        // A plateau with independent noise of σ = 1e-4 after a descent.
        let mut s = 0x1234_5678u32;
        let mut noise = || {
            s = crate::cpu::common::pcg(s);
            (s as f64 / u32::MAX as f64 - 0.5) * 2.0 * 1.7e-4
        };
        let r: Vec<f64> = (0..50).map(|i| 0.02 + 0.01 * (-(i as f64) / 2.0).exp() + noise()).collect();
        let stop = (1..=r.len()).find_map(|n| converged(&r[..n], 5, 0.0)).expect("the plateau stops");
        let Stop::Converged { passes, noise, .. } = stop else { unreachable!() };
        assert!((8..=25).contains(&passes), "stopped after {passes}");
        assert!(noise > 2e-5 && noise < 5e-4, "noise scale {noise}");
    }

    #[test]
    fn a_pass_that_gains_too_little_stops_the_loop() {
        // The real bear's first three passes: −0.42% and −0.11% of the residual.
        let r = [0.047096, 0.046896, 0.046844, 0.046830];
        assert_eq!(converged(&r[..1], 5, 0.002), None, "one pass says nothing");
        assert_eq!(converged(&r[..2], 5, 0.002), None, "0.42% pays for the pass");
        let Some(Stop::SmallGain { passes, gain, .. }) = converged(&r[..3], 5, 0.002) else {
            panic!("0.11% does not pay for a pass")
        };
        assert_eq!(passes, 3);
        assert!((gain - 0.00111).abs() < 1e-4, "{gain}");
        // A pass that is worse than the best gains nothing.
        assert!(matches!(converged(&[0.05, 0.04, 0.041], 5, 0.002), Some(Stop::SmallGain { .. })));
        // Without the rule (0), or without any stopping rule (window 0), the loop goes on.
        assert_eq!(converged(&r, 5, 0.0), None);
        assert_eq!(converged(&r, 0, 0.002), None);
    }

    #[test]
    fn the_noise_scale_ignores_a_linear_trend() {
        let r: Vec<f64> = (0..20).map(|i| 1.0 - 0.01 * i as f64).collect();
        assert!(noise_scale(&r, 5).unwrap() < 1e-12);
        assert_eq!(noise_scale(&r[..4], 5), None);
    }
}
