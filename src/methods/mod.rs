//! The inverse methods and what they share: the per-observation forward model, stage (a) (ρd by
//! linear least squares on T_diff observations), stage (b) (ρs and α by downhill simplex), the
//! residual of Eq. (5), and the interpolation of parameters a texel could not measure.
//!
//! Forward model of one observation (light l, camera c) at a texel with normal n:
//!
//! ```text
//! L = ρd/π · (E_direct + E_ind) + ρs · (lobe(ωi, ωo; α) · E_direct + S_ind)
//! ```
//!
//! with `lobe` the Ward specular term for ρs = 1, `E_ind` the indirect irradiance and `S_ind` the
//! indirect radiance through the ρs = 1 lobe toward the camera. Method I sets both indirect terms
//! to 0, Method II takes `E_ind` from inverse radiosity (`S_ind` = 0), Method III gathers both
//! from photon maps traced with the current estimate.

pub mod local;
pub mod materials;
pub mod photon;
pub mod radiosity;

use crate::layout::TexelParams;
use crate::maps::{ParamMaps, MIN_ALPHA};
use crate::observe::{classify, Class, ClassifyOptions, Observation, Observations};
use crate::plan::{NEED_DIFFUSE, NEED_SPECULAR};
use crate::scene::Scene;
use crate::simplex::{self, SimplexOptions};
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;
use std::f32::consts::PI;

/// Indirect light of one observation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Indirect {
    /// Indirect irradiance (RGB).
    pub e: Vec3,
    /// Indirect radiance through the ρs = 1 lobe toward the camera (RGB).
    pub s: Vec3,
}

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
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            classify: ClassifyOptions::default(),
            alpha_guess: 0.15,
            simplex: SimplexOptions { max_evals: 300, f_tol: 1e-7, f_abs: 1e-14, x_tol: 1e-5 },
            specular_fill: materials::SpecularFill::default(),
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

/// `p` limited to what a passive surface can do, for the forward simulations (radiosity solve,
/// photon tracing); the maps themselves keep the fitted values.
pub fn physical(p: &TexelParams) -> TexelParams {
    TexelParams {
        rho_d: p.rho_d.map(|v| v.clamp(0.0, MAX_ALBEDO)),
        rho_s: p.rho_s.clamp(0.0, MAX_ALBEDO),
        alpha: p.alpha.clamp(MIN_ALPHA, MAX_ALPHA),
        _pad: p._pad,
    }
}

/// The ρs = 1 Ward specular term from its α-free factors (`lobe_geometry`).
fn lobe(g: &LobeGeometry, alpha: f32) -> f32 {
    if g.k == 0.0 {
        return 0.0;
    }
    // By 1/α²: a loop over many observations at one α hoists it (no division per term).
    let inv_a2 = 1.0 / (alpha * alpha);
    g.k * (-g.tan2 * inv_a2).exp() * inv_a2
}

/// Geometry of one observation for the specular term: tan²θh and 1 / (4π √(cos θi cos θo)) (0
/// where either cosine is not positive: no lobe).
#[derive(Clone, Copy)]
struct LobeGeometry {
    tan2: f32,
    k: f32,
}

fn lobe_geometry(n: Vec3, o: &Observation) -> LobeGeometry {
    let h = (o.wi + o.wo).normalize_or_zero();
    let c = n.dot(h).max(1e-6);
    let (ci, co) = (n.dot(o.wi), n.dot(o.wo));
    let k = if ci > 0.0 && co > 0.0 { 1.0 / (4.0 * PI * (ci * co).sqrt()) } else { 0.0 };
    LobeGeometry { tan2: (1.0 - c * c).max(0.0) / (c * c), k }
}

/// Modelled radiance of an observation.
pub fn model(p: &TexelParams, n: Vec3, o: &Observation, ind: &Indirect) -> Vec3 {
    let g = lobe_geometry(n, o);
    Vec3::from(p.rho_d) / PI * (o.e_direct + ind.e) + p.rho_s * (lobe(&g, p.alpha) * o.e_direct + ind.s)
}

/// Class of every observation under the current roughness — the fitted α of fully estimated
/// texels, `alpha_guess` elsewhere (an interpolated α must not decide what is measured, or a poor
/// fill could take a texel's diffuse-only observations away) — and the status each texel's class
/// counts give it.
pub fn classify_texels(
    scene: &Scene,
    obs: &Observations,
    current: Option<(&ParamMaps, &[Status])>,
    opts: &FitOptions,
) -> (Vec<Class>, Vec<Status>) {
    let classes: Vec<Class> = (0..obs.texels())
        .into_par_iter()
        .flat_map_iter(|t| {
            let n = scene.atlas.texels[t].map(|x| x.normal).unwrap_or(Vec3::Z);
            let a = match current {
                Some((m, s)) if s[t] == Status::Full => m.texels[t].alpha,
                _ => opts.alpha_guess,
            };
            obs.of(t).iter().map(move |o| classify(n, o.wi, o.wo, a, &opts.classify)).collect::<Vec<_>>()
        })
        .collect();
    let status = (0..obs.texels())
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
        let n = scene.atlas.texels[t].map(|x| x.normal).unwrap_or(Vec3::Z);
        let (mut num, mut den) = (Vec3::ZERO, Vec3::ZERO);
        let first = obs.start[t] as usize;
        for (k, o) in obs.of(t).iter().enumerate() {
            if classes[first + k] != Class::Diffuse {
                continue;
            }
            let ind = &indirect[first + k];
            let g = lobe_geometry(n, o);
            let spec = p.rho_s * (lobe(&g, p.alpha) * o.e_direct + ind.s);
            let x = (o.e_direct + ind.e) / PI;
            num += x * (o.radiance - spec);
            den += x * x;
        }
        let rd = Vec3::select(den.cmpgt(Vec3::ZERO), num / den.max(Vec3::splat(1e-30)), Vec3::ZERO);
        p.rho_d = rd.max(Vec3::ZERO).into();
    });
}

/// One observation as stage (b) sees it: the radiance left after the diffuse part, the lobe's
/// geometry, the direct irradiance and the indirect radiance through the ρs = 1 lobe.
#[derive(Clone, Copy)]
pub(crate) struct SpecularTerm {
    rest: Vec3,
    geometry: LobeGeometry,
    e_direct: Vec3,
    s_ind: Vec3,
}

/// Texel `t`'s observations as stage (b) terms, with its current ρd.
pub(crate) fn specular_terms<'a>(
    scene: &'a Scene,
    obs: &'a Observations,
    indirect: &'a [Indirect],
    t: usize,
    rho_d: [f32; 3],
) -> impl Iterator<Item = SpecularTerm> + 'a {
    let n = scene.atlas.texels[t].map(|x| x.normal).unwrap_or(Vec3::Z);
    let first = obs.start[t] as usize;
    let rd = Vec3::from(rho_d) / PI;
    obs.of(t).iter().enumerate().map(move |(k, o)| {
        let ind = &indirect[first + k];
        SpecularTerm {
            rest: o.radiance - rd * (o.e_direct + ind.e),
            geometry: lobe_geometry(n, o),
            e_direct: o.e_direct,
            s_ind: ind.s,
        }
    })
}

/// Squared error of `terms` under the lobe (ρs, α).
pub(crate) fn lobe_sse(terms: &[SpecularTerm], rho_s: f32, alpha: f32) -> f64 {
    let sse = |terms: &[SpecularTerm]| -> f64 {
        terms
            .iter()
            .map(|t| {
                let d = t.rest - rho_s * (lobe(&t.geometry, alpha) * t.e_direct + t.s_ind);
                d.length_squared() as f64
            })
            .sum()
    };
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

/// F statistic of a model with two more free parameters (`sse_free`, fitted to `n` terms of 3
/// channels) against a fixed one (`sse_fixed`).
pub(crate) fn f_statistic(sse_fixed: f64, sse_free: f64, n: usize) -> f64 {
    let dof = (3 * n).saturating_sub(2).max(1) as f64;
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
pub(crate) fn fit_lobe(terms: &[SpecularTerm], start: (f32, f32), opts: &FitOptions) -> LobeFit {
    let sse = |rho_s: f32, alpha: f32| lobe_sse(terms, rho_s, alpha);
    let closed_form = |alpha: f32| -> f32 {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for t in terms {
            let g = &t.geometry;
            let x = lobe(g, alpha) * t.e_direct + t.s_ind;
            num += x.dot(t.rest) as f64;
            den += x.dot(x) as f64;
        }
        if den > 0.0 {
            ((num / den) as f32).clamp(0.0, MAX_RHO_S)
        } else {
            0.0
        }
    };
    let mut start = (start.0.clamp(0.0, MAX_RHO_S), start.1.clamp(MIN_ALPHA, MAX_ALPHA));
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
        if x[0] < 0.0 || x[0] > MAX_RHO_S as f64 || x[1] < lo || x[1] > hi {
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
            let terms: Vec<SpecularTerm> = specular_terms(scene, obs, indirect, t, p.rho_d).collect();
            let fit = fit_lobe(&terms, (p.rho_s, p.alpha), opts);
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
    let (sse, norm) = (0..obs.texels())
        .into_par_iter()
        .filter(|t| matches!(status[*t], Status::DiffuseOnly | Status::Full))
        .map(|t| {
            let n = scene.atlas.texels[t].map(|x| x.normal).unwrap_or(Vec3::Z);
            let first = obs.start[t] as usize;
            obs.of(t).iter().enumerate().fold((0.0, 0.0), |acc, (k, o)| {
                let d = o.radiance - model(&maps.texels[t], n, o, &indirect[first + k]);
                (acc.0 + d.length_squared() as f64, acc.1 + o.radiance.length_squared() as f64)
            })
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    (sse / norm.max(1e-30)).sqrt()
}

/// Which parameters [`fill`] interpolates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fill {
    /// ρd (texels without a diffuse measurement).
    Diffuse,
    /// ρs and α (texels without a specular measurement).
    Specular,
}

/// Fills the texels where `known` is false (and a triangle covers them) from the nearest known
/// texels of the same chart along their row and their column. ρs and α are interpolated
/// linearly between the two sides of each line (the paper interpolates along rows), row and
/// column weighted by inverse distance. ρd takes the nearest known texel of the four directions
/// (the mean of those at the same distance): an unobserved texel is mostly one at a chart's edge
/// whose neighbour inward is measured, and a linear blend along the edge would mix materials.
/// Texels with no known texel in either line take the median of their chart's known texels,
/// else of all known texels — each only with enough of them (1% of the covered texels, at least
/// 16) — else ρs = 0 (ρd = 0) and α = 0.15.
pub fn fill(scene: &Scene, maps: &mut ParamMaps, known: &[bool], what: Fill) {
    let (w, h) = (maps.width as usize, maps.height as usize);
    let covered = |i: usize| scene.atlas.texels[i].is_some();
    let get = |p: &TexelParams| -> [f32; 3] {
        match what {
            Fill::Diffuse => p.rho_d,
            Fill::Specular => [p.rho_s, p.alpha.ln(), 0.0],
        }
    };
    let src = maps.texels.clone();
    let spacing = texel_spacing(scene);
    // Neighbouring texels of one chart: close on the surface and facing alike.
    let joined = |a: usize, b: usize| match (scene.atlas.texels[a], scene.atlas.texels[b]) {
        (Some(p), Some(q)) => p.pos.distance(q.pos) <= 4.0 * spacing && p.normal.dot(q.normal) >= 0.5,
        _ => false,
    };
    // Nearest known texel walking from (x, y) by (dx, dy) without leaving the chart.
    let walk = |x: usize, y: usize, dx: i64, dy: i64| -> Option<(usize, f32)> {
        let (mut cx, mut cy, mut steps) = (x as i64, y as i64, 0usize);
        let mut prev = y * w + x;
        loop {
            cx += dx;
            cy += dy;
            steps += 1;
            if cx < 0 || cy < 0 || cx >= w as i64 || cy >= h as i64 {
                return None;
            }
            let i = cy as usize * w + cx as usize;
            if !covered(i) || !joined(prev, i) {
                return None;
            }
            if known[i] {
                return Some((i, steps as f32));
            }
            prev = i;
        }
    };
    let line = |x: usize, y: usize, dx: i64, dy: i64| -> Option<([f32; 3], f32)> {
        let a = walk(x, y, -dx, -dy);
        let b = walk(x, y, dx, dy);
        let v = |i: usize| get(&src[i]);
        match (a, b) {
            (Some((i, da)), Some((j, db))) => {
                let t = da / (da + db);
                let (va, vb) = (v(i), v(j));
                Some(([0, 1, 2].map(|c| va[c] + (vb[c] - va[c]) * t), da.min(db)))
            }
            (Some((i, d)), None) | (None, Some((i, d))) => Some((v(i), d)),
            (None, None) => None,
        }
    };
    // A median of a handful of texels is no estimate: below this many, unmeasured texels get no
    // specular lobe (and no ρd) rather than a few texels' noise.
    let enough = (scene.atlas.covered() / 100).max(16);
    let median_of = |mut vals: Vec<[f32; 3]>| -> Option<[f32; 3]> {
        (vals.len() >= enough).then(|| {
            [0, 1, 2].map(|c| {
                vals.sort_by(|a, b| a[c].total_cmp(&b[c]));
                vals[vals.len() / 2][c]
            })
        })
    };
    let default = match what {
        Fill::Specular => [0.0, 0.15f32.ln(), 0.0],
        Fill::Diffuse => [0.0; 3],
    };
    let global =
        median_of((0..w * h).filter(|&i| known[i]).map(|i| get(&src[i])).collect()).unwrap_or(default);
    // Charts: connected texels (4-neighbours joined on the surface); each falls back to its own
    // median before the global one.
    let mut chart = vec![u32::MAX; w * h];
    let mut chart_median: Vec<[f32; 3]> = Vec::new();
    for seed in 0..w * h {
        if chart[seed] != u32::MAX || !covered(seed) {
            continue;
        }
        let id = chart_median.len() as u32;
        let (mut stack, mut vals) = (vec![seed], Vec::new());
        chart[seed] = id;
        while let Some(i) = stack.pop() {
            if known[i] {
                vals.push(get(&src[i]));
            }
            let (x, y) = (i % w, i / w);
            let mut nb = Vec::with_capacity(4);
            if x > 0 {
                nb.push(i - 1);
            }
            if x + 1 < w {
                nb.push(i + 1);
            }
            if y > 0 {
                nb.push(i - w);
            }
            if y + 1 < h {
                nb.push(i + w);
            }
            for j in nb {
                if chart[j] == u32::MAX && covered(j) && joined(i, j) {
                    chart[j] = id;
                    stack.push(j);
                }
            }
        }
        chart_median.push(median_of(vals).unwrap_or(global));
    }
    // ρd: the nearest known texel along the four directions (the mean of ties).
    let nearest = |x: usize, y: usize| -> Option<[f32; 3]> {
        let found: Vec<(usize, f32)> =
            [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().filter_map(|&(dx, dy)| walk(x, y, dx, dy)).collect();
        let d = found.iter().map(|f| f.1).fold(f32::INFINITY, f32::min);
        let near: Vec<[f32; 3]> = found.iter().filter(|f| f.1 <= d).map(|f| get(&src[f.0])).collect();
        (!near.is_empty())
            .then(|| [0, 1, 2].map(|c| near.iter().map(|v| v[c]).sum::<f32>() / near.len() as f32))
    };
    maps.texels.par_iter_mut().enumerate().for_each(|(i, p)| {
        if known[i] || !covered(i) {
            return;
        }
        let (x, y) = (i % w, i / w);
        let v = match what {
            Fill::Diffuse => nearest(x, y),
            Fill::Specular => match (line(x, y, 1, 0), line(x, y, 0, 1)) {
                (Some((a, da)), Some((b, db))) => {
                    let (wa, wb) = (1.0 / da, 1.0 / db);
                    Some([0, 1, 2].map(|c| (a[c] * wa + b[c] * wb) / (wa + wb)))
                }
                (Some((a, _)), None) | (None, Some((a, _))) => Some(a),
                (None, None) => None,
            },
        }
        .unwrap_or(chart_median[chart[i] as usize]);
        match what {
            Fill::Diffuse => p.rho_d = v,
            Fill::Specular => {
                p.rho_s = v[0].max(0.0);
                p.alpha = v[1].exp().clamp(MIN_ALPHA, MAX_ALPHA);
            }
        }
    });
}

/// Median distance on the surface between horizontally adjacent covered texels.
fn texel_spacing(scene: &Scene) -> f32 {
    let w = scene.tex_w() as usize;
    let t = &scene.atlas.texels;
    let mut d: Vec<f32> = (0..t.len())
        .filter(|i| (i + 1) % w != 0)
        .filter_map(|i| match (t[i], t[i + 1]) {
            (Some(a), Some(b)) => Some(a.pos.distance(b.pos)),
            _ => None,
        })
        .collect();
    if d.is_empty() {
        return f32::MAX;
    }
    d.sort_by(f32::total_cmp);
    d[d.len() / 2]
}

/// Fills the parameters `what` of the texels whose status says they were not measured.
pub fn fill_unmeasured(scene: &Scene, maps: &mut ParamMaps, status: &[Status], what: Fill) {
    let known: Vec<bool> = status
        .iter()
        .map(|s| match what {
            Fill::Diffuse => matches!(s, Status::DiffuseOnly | Status::Full),
            Fill::Specular => *s == Status::Full,
        })
        .collect();
    fill(scene, maps, &known, what);
}
