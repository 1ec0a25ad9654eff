//! Shading normals per texel (`estimate --normals`): the fine shape a smooth mesh lacks,
//! recovered from the photographs with the reflectance.
//!
//! Each texel's normal n′ is fitted to its own observations under its current parameters and
//! indirect light, near the mesh's normal n₀:
//!
//! ```text
//! min over n′   Σ ‖L − L̂(n′)‖² / s²  +  θ(n′, n₀)² / σ²
//! ```
//!
//! with L̂ the forward model ([`model`](mod@super::model)) shaded with n′ (the direct irradiance
//! I·cos θ′i/d², the lobe at n′), ρd refitted in closed form for each n′ (so that a ρd found
//! with the wrong normal does not pull the normal toward the bright lights), s² the
//! observations' residual variance at n₀ and σ the mesh's expected error ([`NormalOptions`]).
//! n′ = normalize(n₀ + a·t + b·b̂) in the tangent frame of n₀, fitted by Levenberg–Marquardt
//! on (a, b). The indirect light stays the mesh's: the photon maps keep its geometry for light
//! transport (capture-format.md, `normal.exr`).
//!
//! A fitted normal reaches every later stage without any of them knowing: [`turn`] rotates each
//! observation's directions by the rotation that takes n′ to n₀ and rescales its direct
//! irradiance, so that every angle to n₀ is the angle to n′ (as `observe` turns a pixel's
//! directions into its texel's frame).

use super::model::{diffuse_split, indirect_of, normal_of, Indirect};
use super::{Estimate, Status};
use crate::inverse::observe::{Observation, Observations};
use crate::model::frame::basis;
use crate::model::layout::TexelParams;
use crate::model::maps::ParamMaps;
use crate::scene::Scene;
use glam::{Quat, Vec3};
use rayon::prelude::*;

/// How shading normals are fitted.
#[derive(Clone, Copy, Debug)]
pub struct NormalOptions {
    /// The mesh normal's expected error (radians): the prior's width σ.
    pub prior: f32,
    /// Largest angle a normal may turn from the mesh's (radians).
    pub max_turn: f32,
    /// Least observations a texel needs for a normal of its own (three lights fix a direction
    /// and a scale; more, against noise).
    pub min_observations: usize,
}

impl Default for NormalOptions {
    fn default() -> Self {
        // A wide prior: on the real bear (38 lights) a 6° prior left the blurred mesh's normals
        // 4.25° from the truth and relit held-out lights at 6.52%; 12° 3.88° and 6.19%; 30°
        // 3.77° and 6.05%. The photographs decide wherever they can.
        NormalOptions { prior: 30f32.to_radians(), max_turn: 30f32.to_radians(), min_observations: 6 }
    }
}

/// Least cosine between a fitted normal and any of its texel's view directions: the camera saw
/// the texel, so its normal faces it.
const MIN_VIEW_COS: f32 = 0.05;

/// Levenberg–Marquardt iterations per texel.
const ITERATIONS: usize = 12;

/// Per texel, the fitted shading normal (`None`: the mesh's), for the texels `estimate` measured
/// (status diffuse-only or full) with enough observations. Every view counts, highlights too: on
/// the real bear, fitting to the diffuse-only views alone relit held-out lights at 5.55%, with
/// every view at 4.75% (the mesh's normals: 5.47%).
pub fn fit_normals(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    estimate: &Estimate,
    opts: &NormalOptions,
) -> Vec<Option<Vec3>> {
    (0..obs.texels())
        .into_par_iter()
        .map(|t| {
            if !matches!(estimate.status[t], Status::DiffuseOnly | Status::Full)
                || obs.of(t).len() < opts.min_observations
            {
                return None;
            }
            let first = obs.start[t] as usize;
            let views: Vec<(&Observation, &Indirect)> =
                obs.of(t).iter().enumerate().map(|(k, o)| (o, indirect_of(indirect, first + k))).collect();
            fit_texel(normal_of(scene, t), &estimate.maps.texels[t], &views, opts)
        })
        .collect()
}

/// One texel's normal (see the module's note); `None` where the fit does not move it.
pub(crate) fn fit_texel(
    n0: Vec3,
    p: &TexelParams,
    views: &[(&Observation, &Indirect)],
    opts: &NormalOptions,
) -> Option<Vec3> {
    let frame = basis(n0);
    let normal = |x: [f32; 2]| (n0 + x[0] * frame.x_axis + x[1] * frame.y_axis).normalize();
    let r0 = residuals(n0, n0, p, views)?;
    let sse0: f32 = r0.iter().map(|r| r * r).sum();
    // The data's variance per observation at the mesh's normal, and the prior's weight on
    // (a, b) (≈ the angle) in those units.
    let s2 = (sse0 / views.len() as f32).max(1e-12);
    let w = s2 / (opts.prior * opts.prior);
    let max_t = opts.max_turn.tan();
    let cost =
        |x: [f32; 2], r: &[f32]| r.iter().map(|v| v * v).sum::<f32>() + w * (x[0] * x[0] + x[1] * x[1]);
    let (mut x, mut r) = ([0.0f32; 2], r0);
    let mut c = cost(x, &r);
    let mut mu = 1e-3f32;
    const H: f32 = 1e-3;
    for _ in 0..ITERATIONS {
        // Jacobian by forward differences.
        let (Some(ra), Some(rb)) = (
            residuals(normal(x_plus(x, 0, H)), n0, p, views),
            residuals(normal(x_plus(x, 1, H)), n0, p, views),
        ) else {
            break;
        };
        let (mut jtj, mut jtr) = ([[0.0f32; 2]; 2], [0.0f32; 2]);
        for i in 0..r.len() {
            let j = [(ra[i] - r[i]) / H, (rb[i] - r[i]) / H];
            for a in 0..2 {
                jtr[a] += j[a] * r[i];
                for b in 0..2 {
                    jtj[a][b] += j[a] * j[b];
                }
            }
        }
        for a in 0..2 {
            jtj[a][a] += w;
            jtr[a] += w * x[a];
        }
        let mut improved = false;
        for _ in 0..6 {
            let m = [[jtj[0][0] * (1.0 + mu), jtj[0][1]], [jtj[1][0], jtj[1][1] * (1.0 + mu)]];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            if det.abs() < 1e-30 {
                mu *= 10.0;
                continue;
            }
            let d =
                [-(m[1][1] * jtr[0] - m[0][1] * jtr[1]) / det, -(m[0][0] * jtr[1] - m[1][0] * jtr[0]) / det];
            let mut y = [x[0] + d[0], x[1] + d[1]];
            let len = (y[0] * y[0] + y[1] * y[1]).sqrt();
            if len > max_t {
                y = [y[0] * max_t / len, y[1] * max_t / len];
            }
            let ny = normal(y);
            if let Some(ry) = residuals(ny, n0, p, views).filter(|_| faces_views(ny, views)) {
                let cy = cost(y, &ry);
                if cy < c {
                    let step = ((y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2)).sqrt();
                    (x, r, c) = (y, ry, cy);
                    mu = (mu * 0.3).max(1e-6);
                    improved = step > 1e-5;
                    break;
                }
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (x != [0.0; 2]).then(|| normal(x))
}

fn x_plus(mut x: [f32; 2], k: usize, h: f32) -> [f32; 2] {
    x[k] += h;
    x
}

/// Whether normal `n` faces the camera in every one of `views`.
fn faces_views(n: Vec3, views: &[(&Observation, &Indirect)]) -> bool {
    views.iter().all(|(o, _)| n.dot(o.wo) >= MIN_VIEW_COS)
}

/// The residuals (3 per observation) of texel `p` shaded with normal `n` (`n0` the mesh's, the
/// frame its observations are in), with ρd refitted in closed form; `None` where ρd has no
/// light to rest on.
fn residuals(n: Vec3, n0: Vec3, p: &TexelParams, views: &[(&Observation, &Indirect)]) -> Option<Vec<f32>> {
    let turned: Vec<Observation> = views.iter().map(|(o, _)| turned_to(o, n, n0)).collect();
    // ρd per channel by least squares, the specular part held, as stage (a): L − spec = ρd·x.
    let (mut num, mut den) = (Vec3::ZERO, Vec3::ZERO);
    let mut spec = Vec::with_capacity(views.len());
    for (o, (_, ind)) in turned.iter().zip(views) {
        let (s, x) = diffuse_split(p, n0, o, ind);
        num += x * (o.radiance - s);
        den += x * x;
        spec.push((s, x));
    }
    if den.min_element() <= 0.0 {
        return None;
    }
    let rd = (num / den).max(Vec3::ZERO);
    let mut r = Vec::with_capacity(3 * views.len());
    for ((s, x), o) in spec.iter().zip(&turned) {
        let d = *s + rd * *x - o.radiance;
        r.extend_from_slice(&[d.x, d.y, d.z]);
    }
    Some(r)
}

/// Observation `o` (in the frame of the mesh normal `n0`) as the texel shaded with normal `n`
/// sees it, in `n0`'s frame: its directions turned by the rotation that takes `n` to `n0`, its
/// direct irradiance I·cos θi/d² with θi to `n` (0 where `n` faces away from the light).
pub(crate) fn turned_to(o: &Observation, n: Vec3, n0: Vec3) -> Observation {
    if n == n0 {
        return *o;
    }
    let (c0, c) = (n0.dot(o.wi), n.dot(o.wi));
    let turn = Quat::from_rotation_arc(n, n0);
    Observation {
        wi: (turn * o.wi).normalize(),
        wo: (turn * o.wo).normalize(),
        e_direct: if c0 > 0.0 { o.e_direct * (c.max(0.0) / c0) } else { Vec3::ZERO },
        ..*o
    }
}

/// The observations as texels shaded with `normals` see them (each turned to its normal); texels without a
/// normal keep theirs. The order, and so every list that runs beside them, is unchanged.
pub fn turn(scene: &Scene, obs: &Observations, normals: &[Option<Vec3>]) -> Observations {
    let turn_range = |t: usize, list: &[Observation]| -> Vec<Observation> {
        match normals.get(t).copied().flatten() {
            Some(n) => list.iter().map(|o| turned_to(o, n, normal_of(scene, t))).collect(),
            None => list.to_vec(),
        }
    };
    let obs_turned: Vec<Observation> =
        (0..obs.texels()).into_par_iter().flat_map_iter(|t| turn_range(t, obs.of(t))).collect();
    let censored: Vec<Observation> =
        (0..obs.texels()).into_par_iter().flat_map_iter(|t| turn_range(t, obs.censored_of(t))).collect();
    Observations {
        start: obs.start.clone(),
        obs: obs_turned,
        censored,
        censored_start: obs.censored_start.clone(),
        bad_pixels: obs.bad_pixels,
    }
}

/// Writes `normals` into `maps` as the texels' shading normals: the fitted one, or the mesh's
/// for every other covered texel (so that `normal.exr` is unit wherever a triangle covers it).
pub fn stamp(scene: &Scene, maps: &mut ParamMaps, normals: &[Option<Vec3>]) {
    for (t, p) in maps.texels.iter_mut().enumerate() {
        let mesh = scene.atlas.texels[t].map(|x| x.normal);
        p.set_normal(normals.get(t).copied().flatten().or(mesh));
    }
}

/// Mean angle (degrees) between the fitted normals and the mesh's, over the texels with one.
pub fn mean_turn_deg(scene: &Scene, normals: &[Option<Vec3>]) -> f64 {
    let (sum, n) = normals.iter().enumerate().fold((0.0f64, 0usize), |(s, k), (t, n)| match n {
        Some(n) => (s + (n.dot(normal_of(scene, t)).clamp(-1.0, 1.0) as f64).acos().to_degrees(), k + 1),
        None => (s, k),
    });
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Whether the estimate fits shading normals (`--normals`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalChoice {
    /// The mesh's normals only.
    Off,
    /// Fitted wherever a texel has the views for it.
    On,
    /// Fitted, and kept where they predict lights held out of the fit better than the mesh's.
    Auto,
}

/// `report.json` `normals`: what was asked, whether the maps hold fitted normals, and with
/// `auto` both held-out scores.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NormalReport {
    /// What was asked.
    pub choice: NormalChoice,
    /// Whether the maps hold fitted normals (`normal.exr`).
    pub refined: bool,
    /// Texels with a normal of their own.
    pub texels: usize,
    /// Their mean angle to the mesh's normal, degrees.
    pub mean_turn_deg: f64,
    /// With `auto`: the held-out lights' relative RMSE with the mesh's normals and with fitted
    /// ones (fitted without those lights).
    pub held_out: Option<NormalScores>,
    /// Seconds the fits and checks took.
    pub seconds: f64,
    /// Where the capture's truth maps hold normals (`synth --relief`): how far the final maps'
    /// and the mesh's are from them over the measured texels.
    pub truth: Option<crate::truth::compare::TexelNormalErrors>,
}

/// The held-out scores `--normals auto` decides by.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct NormalScores {
    /// With the mesh's normals.
    pub mesh: f64,
    /// With normals fitted on the other lights.
    pub fitted: f64,
    /// Lights held out.
    pub lights: usize,
}

/// What [`refine`] leaves: the report, and where normals were kept, the observations turned to
/// them, the estimate refitted on those and the normals.
pub struct Refined {
    /// For report.json.
    pub report: NormalReport,
    /// Where fitted normals are kept.
    pub kept: Option<(Observations, Estimate, Vec<Option<Vec3>>)>,
}

/// The refit on the turned observations: a full pass whose materials are clustered afresh (the
/// lobes found with the mesh's normals are the wrong ones to follow).
const REFIT: super::Step =
    super::Step { source: false, classify: true, diffuse: true, specular: true, follow_materials: false };

/// Rounds of (fit the normals, refit the parameters on the turned observations). On the real
/// bear relit on held-out lights, and on its blurred-mesh twin: one round 4.81% and 6.12%, two
/// 4.75% and 6.07%, three 4.76% and 6.15%.
const ROUNDS: usize = 2;

impl NormalReport {
    /// The mesh's normals kept, as `choice` asked, after `held_out`'s check where one ran.
    fn mesh(choice: NormalChoice, held_out: Option<NormalScores>, seconds: f64) -> NormalReport {
        NormalReport { choice, refined: false, texels: 0, mean_turn_deg: 0.0, held_out, seconds, truth: None }
    }
}

/// Fits shading normals from `start` (found from `m`'s observations with their indirect light
/// `indirect`) as `choice` asks. With `Auto` the normals are first fitted without a `share` of
/// the lights, and kept only if the parameters refitted on the turned observations predict
/// those lights better than the mesh's normals do (`mesh_score`: the mesh's check where one was
/// made already, e.g. by the lobe choice on the same estimate and split).
pub fn refine(
    m: super::Measured,
    (start, indirect): (&Estimate, &[Indirect]),
    choice: NormalChoice,
    fit: &super::FitOptions,
    (share, mesh_score): (f32, Option<f64>),
    progress: &mut impl FnMut(&str),
) -> Refined {
    let clock = std::time::Instant::now();
    let opts = NormalOptions::default();
    let mut held_out = None;
    if choice == NormalChoice::Auto {
        held_out = check(m, (start, indirect), fit, (share, mesh_score), &opts, progress);
        if held_out.is_none_or(|s| s.fitted >= s.mesh) {
            let report = NormalReport::mesh(choice, held_out, clock.elapsed().as_secs_f64());
            return Refined { report, kept: None };
        }
    }
    if choice == NormalChoice::Off {
        return Refined { report: NormalReport::mesh(choice, None, 0.0), kept: None };
    }
    let mut estimate = start.clone();
    let mut normals = Vec::new();
    let mut turned = None;
    for round in 0..ROUNDS {
        progress(&format!("normals: fitting a shading normal per texel (round {}/{ROUNDS})", round + 1));
        normals = fit_normals(m.scene, m.obs, indirect, &estimate, &opts);
        let obs = turn(m.scene, m.obs, &normals);
        let alpha: Vec<f32> = estimate.maps.texels.iter().map(|p| p.alpha).collect();
        let mut classes = Vec::new();
        let (next, _) = super::fit_pass(m.scene, &obs, indirect, &estimate, &alpha, REFIT, fit, &mut classes);
        estimate = next;
        turned = Some(obs);
    }
    stamp(m.scene, &mut estimate.maps, &normals);
    let texels = normals.iter().filter(|n| n.is_some()).count();
    let mean_turn_deg = mean_turn_deg(m.scene, &normals);
    progress(&format!(
        "normals: {texels} texels have their own, {mean_turn_deg:.2}° from the mesh's on average"
    ));
    let report = NormalReport {
        choice,
        refined: true,
        texels,
        mean_turn_deg,
        held_out,
        seconds: clock.elapsed().as_secs_f64(),
        truth: None,
    };
    Refined { report, kept: turned.map(|o| (o, estimate, normals)) }
}

/// `--normals auto`'s check: normals fitted without a `share` of the lights, and how the
/// refits with the mesh's normals (`mesh_score` where known) and with those predict them;
/// `None` where nothing can be held out.
fn check(
    m: super::Measured,
    (start, indirect): (&Estimate, &[Indirect]),
    fit: &super::FitOptions,
    (share, mesh_score): (f32, Option<f64>),
    opts: &NormalOptions,
    progress: &mut impl FnMut(&str),
) -> Option<NormalScores> {
    let check = super::validate::Check::new(m, share)?;
    progress("normals: fitting them without the check's lights, to decide whether they pay");
    let mesh = mesh_score
        .or_else(|| check.score(m.scene, m.obs, indirect, start, fit).map(|v| v.rel_rmse))
        .unwrap_or(f64::INFINITY);
    let (kept, index) = check.kept();
    let kept_indirect: Vec<Indirect> =
        if indirect.is_empty() { Vec::new() } else { index.iter().map(|&i| indirect[i as usize]).collect() };
    let normals = fit_normals(m.scene, kept, &kept_indirect, start, opts);
    drop(kept_indirect);
    let turned = turn(m.scene, m.obs, &normals);
    let fitted = super::validate::Check::new(super::Measured { obs: &turned, ..m }, share)
        .and_then(|c| c.score(m.scene, &turned, indirect, start, fit))
        .map_or(f64::INFINITY, |v| v.rel_rmse);
    progress(&format!(
        "normals: held-out lights predicted at {:.2}% with the mesh's normals, {:.2}% with fitted ones: {}",
        mesh * 100.0,
        fitted * 100.0,
        if fitted < mesh { "fitted normals go on" } else { "the mesh's normals stay" }
    ));
    Some(NormalScores { mesh, fitted, lights: check.held_lights().len() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    /// A Lambertian texel whose true normal is tilted 8° from the mesh's, seen under lights
    /// around it: the fit finds the tilt (to well under the prior's pull) and ρd with it.
    #[test]
    fn finds_a_tilted_normal() {
        let n0 = Vec3::Z;
        let truth = Quat::from_rotation_y(8f32.to_radians()) * n0;
        let rho = Vec3::new(0.6, 0.5, 0.4);
        let wo = Vec3::new(0.0, 0.2, 1.0).normalize();
        let obs: Vec<Observation> = (0..12)
            .map(|k| {
                let phi = k as f32 * 0.52;
                let wi = Vec3::new(0.6 * phi.cos(), 0.6 * phi.sin(), 0.8).normalize();
                let e = Vec3::splat(2.0);
                let radiance = rho / PI * e * truth.dot(wi).max(0.0);
                Observation { shot: k, light: k, camera: 0, radiance, wi, wo, e_direct: e * n0.dot(wi) }
            })
            .collect();
        let none = Indirect::default();
        let views: Vec<(&Observation, &Indirect)> = obs.iter().map(|o| (o, &none)).collect();
        let p = TexelParams { rho_d: [0.5; 3], alpha: 0.1, ..Default::default() };
        let n = fit_texel(n0, &p, &views, &NormalOptions::default()).expect("a normal");
        let err = n.dot(truth).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(err < 0.5, "fitted normal {n} is {err:.2}° from the truth {truth}");
        // Turned to it, the observations are explained by ρd alone.
        for o in &obs {
            let t = turned_to(o, n, n0);
            let m = rho / PI * t.e_direct;
            assert!(
                (m - o.radiance).length() < 2e-3 * o.radiance.length().max(1e-3),
                "{m} vs {}",
                o.radiance
            );
        }
    }

    /// Turning an observation to a normal and back keeps its angles to that normal.
    #[test]
    fn turning_keeps_angles_to_the_fitted_normal() {
        let n0 = Vec3::Z;
        let n = Vec3::new(0.1, -0.05, 1.0).normalize();
        let o = Observation {
            shot: 0,
            light: 0,
            camera: 0,
            radiance: Vec3::ONE,
            wi: Vec3::new(0.3, 0.4, 0.8).normalize(),
            wo: Vec3::new(-0.2, 0.1, 0.9).normalize(),
            e_direct: Vec3::splat(0.8),
        };
        let t = turned_to(&o, n, n0);
        assert!((t.wi.dot(n0) - o.wi.dot(n)).abs() < 1e-5);
        assert!((t.wo.dot(n0) - o.wo.dot(n)).abs() < 1e-5);
        assert!((t.wi.dot(t.wo) - o.wi.dot(o.wo)).abs() < 1e-5);
        let expect = o.e_direct * o.wi.dot(n) / o.wi.dot(n0);
        assert!((t.e_direct - expect).length() < 1e-5);
    }
}
