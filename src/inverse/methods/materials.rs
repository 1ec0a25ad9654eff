//! Specular lobes shared by the texels of one material.
//!
//! On a curved object a rig of lights around the camera puts a highlight on a texel only where
//! the normal is near the camera's view, so few texels get the ≥ 2 T_spec observations of their
//! own that stage (b) needs (about 1% of a turntable animal's texels), and their neighbours
//! along a row (the paper's interpolation) are mostly unmeasured too. Where a texel does have
//! two or three highlights, two parameters fitted to them follow their noise. But objects are
//! made of a few materials, and texels of one diffuse colour usually share a specular lobe (the
//! assumption of Lensch et al., *Image-based reconstruction of spatial appearance*). So:
//!
//! 1. the texels with a measured ρd are clustered by ρd (k-means: the fewest clusters, up to
//!    [`MAX_MATERIALS`], that put 90% of the texels within [`MATERIAL_TOL`] of their centre);
//! 2. each cluster's (ρs, α) is fitted by stage (b)'s simplex to the observations of all its
//!    texels, each with its own ρd taken off;
//! 3. a cluster whose pooled lobe fails the F test against ρs = 0, or is wider than
//!    [`MAX_LOBE_ALPHA`], has ρs = 0 if it was seen
//!    near the mirror direction at least [`MIN_MATERIAL_SPECULAR`] times (where a highlight
//!    would show; nothing is fitted to noise); with fewer it takes the lobe, of the clusters
//!    that decided their own, that explains its observations best (their tails; the last pass's
//!    lender unless another explains them clearly better), unless its own observations reject
//!    that lobe (F test
//!    of its two pooled parameters against it, from at least [`MIN_OWN_HIGHLIGHTS`] near-mirror
//!    observations, as for a texel against its material, both with hysteresis): then it keeps
//!    its pooled lobe, and lends it to no other;
//! 4. a texel without a specular measurement of its own (status 128, which it keeps) takes its
//!    cluster's lobe (the nearest in ρd, or the last pass's unless another is nearer by more
//!    than [`MATERIAL_TOL`]); a fully measured texel keeps its own lobe only where its
//!    observations reject the cluster's (F test of its two parameters against the shared lobe)
//!    with a lobe no wider than [`MAX_LOBE_ALPHA`], so texels that differ from their material
//!    keep what they measured;
//! 5. a texel without a diffuse-only observation (status 64, which it keeps) but with
//!    observations in a lobe's tail takes the material, and the ρd under it, that explains those
//!    best, rather than its neighbours' ρd.

use super::model::{
    geometry, indirect_of, irradiance, lobe_sse, specular, specular_terms, Indirect, SpecularTerm,
};
use super::refit::{cv_sse, f_statistic, fit_lobe, Validated};
use super::{fill_unmeasured, max_rho_s, Fill, FitOptions, Status, MIN_SPECULAR_F};
use crate::inverse::observe::{classify, Class, Observation, Observations};
use crate::model::lobe::Lobe;
use crate::model::maps::{ParamMaps, MIN_ALPHA};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;
use std::f32::consts::PI;

/// How texels without a specular measurement of their own get ρs and α.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecularFill {
    /// The lobe fitted to all observations of the texels of like diffuse colour.
    #[default]
    Materials,
    /// Interpolated from the nearest measured texels of the same chart along rows and columns
    /// (the paper's way).
    Rows,
}

/// Most clusters (materials) the k-means tries.
pub const MAX_MATERIALS: usize = 24;

/// Distance in ρd (RGB) within which 90% of the texels must lie of their cluster's centre.
pub const MATERIAL_TOL: f32 = 0.04;

/// Least observations near the mirror direction (T_spec under the roughness guess, or under the
/// kept pooled lobe's α where that is sharper) for a material's pooled fit, lobe or ρs = 0, to
/// count; a material with fewer takes the lobe of the nearest material (in ρd) that has them.
pub const MIN_MATERIAL_SPECULAR: usize = 8;

/// Widest lobe a material's pooled fit or a texel's own fit keeps (Ward's model describes
/// highlights well up to about α = 0.2–0.3; a fit that runs to the hemisphere-wide α of 1 found
/// no highlight but a tilt of the diffuse term).
pub const MAX_LOBE_ALPHA: f32 = 0.5;

/// Least T_spec observations (under its own α) for a fully estimated texel's own lobe to stand
/// against its material's.
pub const MIN_OWN_HIGHLIGHTS: usize = 3;

/// What a lobe fitted to few near-mirror views (a material's pooled lobe against the one it
/// would borrow, a texel's own against its material's) needs to stand: the least F statistic
/// against the other lobe and the least near-mirror views, [`MIN_SPECULAR_F`] and
/// [`MIN_OWN_HIGHLIGHTS`], or, for one that stood last pass, half of each (the count rounded
/// up), so that a statistic or a count at its limit (the views a material's texels have shift
/// as their ρd, and so their material, follow the estimate) cannot flip the decision every few
/// passes.
fn to_stand(stood_before: bool) -> (f64, usize) {
    if stood_before {
        (0.5 * MIN_SPECULAR_F, MIN_OWN_HIGHLIGHTS.div_ceil(2))
    } else {
        (MIN_SPECULAR_F, MIN_OWN_HIGHLIGHTS)
    }
}

/// Most observations one material's pooled fit uses (an even subsample beyond).
const MAX_POOLED: usize = 1 << 18;

/// Most observations one material's validation over folds of lights uses (an even subsample
/// beyond).
const MAX_VALIDATED: usize = 1 << 15;

/// Texels the clustering looks at (an even subsample beyond).
const MAX_CLUSTERED: usize = 1 << 14;

/// One material: its diffuse colour and the lobe fitted to its texels' observations.
#[derive(Clone, Debug, Serialize)]
pub struct Material {
    /// Cluster centre (mean ρd).
    pub rho_d: [f32; 3],
    /// Covered texels assigned to it.
    pub texels: usize,
    /// Observations the pooled fit used.
    pub observations: usize,
    /// Of them, near the mirror direction (see [`MIN_MATERIAL_SPECULAR`]).
    pub specular_observations: usize,
    /// The material whose lobe it took for want of its own T_spec observations (an index into
    /// the list), if any.
    pub borrowed_from: Option<usize>,
    /// The material whose lobe it would have taken for want of T_spec observations, had its own
    /// observations not rejected that lobe (it keeps its pooled lobe, and lends it to none).
    pub rejected_lobe_of: Option<usize>,
    /// The material whose lobe it took although it decided one of its own: that lobe predicted
    /// its observations as well as its own lobe predicted them from the other lights (folds
    /// over lights), so the two are one lobe within the validation's noise.
    pub shares_lobe_of: Option<usize>,
    /// Cross-validated squared error of its own pooled lobe on its seen observations (0 when
    /// not computed).
    pub cv_own: f64,
    /// The pooled lobe's ρs (0 when it failed the F test).
    pub rho_s: f32,
    /// The pooled lobe's α.
    pub alpha: f32,
    /// F statistic of the pooled lobe against ρs = 0.
    pub f_stat: f64,
}

impl Material {
    /// Where its lobe comes from, when not from a fit of its own that stood: borrowed, its own
    /// because its observations reject another's, or shared with a larger material's. `None`
    /// for a lobe of its own that nothing challenged.
    pub fn lobe_note(&self) -> Option<String> {
        match (self.borrowed_from, self.rejected_lobe_of, self.shares_lobe_of) {
            (Some(k), ..) => Some(format!("borrowed from material {k}: too few highlights of its own")),
            (None, Some(k), _) => Some(format!("its own highlights, which rule out material {k}'s lobe")),
            (None, None, Some(k)) => Some(format!(
                "shared with material {k}: that lobe predicts these highlights as well as their own"
            )),
            (None, None, None) => None,
        }
    }
}

/// Deterministic k-means on `points`: k-means++ seeding from a fixed xorshift, then Lloyd
/// iterations. Returns the centres.
pub fn kmeans(points: &[Vec3], k: usize, seed: u64) -> Vec<Vec3> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let k = k.min(points.len());
    if k == 0 {
        return Vec::new();
    }
    let mut centres = vec![points[(next() * points.len() as f64) as usize % points.len()]];
    let mut d2: Vec<f32> = points.iter().map(|p| p.distance_squared(centres[0])).collect();
    while centres.len() < k {
        let total: f64 = d2.iter().map(|d| *d as f64).sum();
        if total <= 0.0 {
            break;
        }
        let mut r = next() * total;
        let mut pick = points.len() - 1;
        for (i, d) in d2.iter().enumerate() {
            r -= *d as f64;
            if r <= 0.0 {
                pick = i;
                break;
            }
        }
        centres.push(points[pick]);
        for (d, p) in d2.iter_mut().zip(points) {
            *d = d.min(p.distance_squared(points[pick]));
        }
    }
    for _ in 0..50 {
        let mut sum = vec![(Vec3::ZERO, 0usize); centres.len()];
        for p in points {
            let c = nearest(&centres, *p);
            sum[c].0 += *p;
            sum[c].1 += 1;
        }
        let moved: Vec<Vec3> =
            sum.iter().zip(&centres).map(|((s, n), c)| if *n > 0 { *s / *n as f32 } else { *c }).collect();
        let shift = moved.iter().zip(&centres).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
        centres = moved;
        if shift < 1e-6 {
            break;
        }
    }
    centres
}

/// Index of the centre nearest `p`.
pub fn nearest(centres: &[Vec3], p: Vec3) -> usize {
    let mut best = (0, f32::INFINITY);
    for (i, c) in centres.iter().enumerate() {
        let d = c.distance_squared(p);
        if d < best.1 {
            best = (i, d);
        }
    }
    best.0
}

/// The fewest k-means centres (up to [`MAX_MATERIALS`]) that put 90% of `points` within
/// [`MATERIAL_TOL`] of their centre.
pub fn cluster(points: &[Vec3]) -> Vec<Vec3> {
    let stride = points.len().div_ceil(MAX_CLUSTERED).max(1);
    let sample: Vec<Vec3> = points.iter().step_by(stride).copied().collect();
    let mut centres = Vec::new();
    for k in 1..=MAX_MATERIALS {
        centres = kmeans(&sample, k, 0x5EED + k as u64);
        let mut d: Vec<f32> = sample.iter().map(|p| p.distance(centres[nearest(&centres, *p)])).collect();
        if d.is_empty() {
            break;
        }
        d.sort_by(f32::total_cmp);
        if d[(d.len() * 9 / 10).min(d.len() - 1)] <= MATERIAL_TOL {
            break;
        }
    }
    centres
}

/// The measured ρd that make the materials: a measured ρd above what a passive surface reflects
/// ([`MAX_ALBEDO`](super::MAX_ALBEDO)) comes from observations that do not describe the texel
/// (grazing, or mixed with a neighbour's pixels) and would make a material of its own, with
/// none of the real ones' highlights. Its texel is still assigned to the nearest.
pub fn clustered_points(rho_d: impl Iterator<Item = [f32; 3]>) -> Vec<Vec3> {
    rho_d.map(Vec3::from).filter(|rd| rd.max_element() <= super::MAX_ALBEDO).collect()
}

/// One Lloyd step from `prior`'s centres over `points` (each moved to the mean of the points
/// nearest it, kept where none is), then centres that have come within [`MATERIAL_TOL`] of each
/// other merged: the first pass clusters the ρd of Methods I/II, whose errors (an overestimate
/// near a concave fold) can split one material into several that Method III's ρd then brings
/// together; kept apart, each fits its own pooled lobe to a share of the observations. Materials
/// only ever merge, so the count cannot oscillate. Returns the centres and, for each, the prior
/// material it continues (of a merged pair, the one with more points), and for each prior
/// material the centre it went into.
fn follow(prior: &[Material], points: &[Vec3]) -> (Vec<Vec3>, Vec<usize>, Vec<usize>) {
    let centres: Vec<Vec3> = prior.iter().map(|m| Vec3::from(m.rho_d)).collect();
    let mut sum = vec![(Vec3::ZERO, 0usize); centres.len()];
    for p in points {
        let c = nearest(&centres, *p);
        sum[c].0 += *p;
        sum[c].1 += 1;
    }
    // (centre, points, prior index)
    let mut groups: Vec<(Vec3, usize, usize)> = sum
        .iter()
        .zip(&centres)
        .enumerate()
        .map(|(k, ((s, n), c))| (if *n > 0 { *s / *n as f32 } else { *c }, *n, k))
        .collect();
    // The prior materials each group holds.
    let mut held: Vec<Vec<usize>> = (0..groups.len()).map(|k| vec![k]).collect();
    loop {
        let mut closest: Option<(usize, usize, f32)> = None;
        for i in 0..groups.len() {
            for j in i + 1..groups.len() {
                let d = groups[i].0.distance(groups[j].0);
                if d < MATERIAL_TOL && closest.is_none_or(|(_, _, best)| d < best) {
                    closest = Some((i, j, d));
                }
            }
        }
        let Some((i, j, _)) = closest else { break };
        let (a, b) = (groups[i], groups.remove(j));
        let moved = held.remove(j);
        held[i].extend(moved);
        let n = a.1 + b.1;
        let centre = if n > 0 { (a.0 * a.1 as f32 + b.0 * b.1 as f32) / n as f32 } else { 0.5 * (a.0 + b.0) };
        groups[i] = (centre, n, if b.1 > a.1 { b.2 } else { a.2 });
    }
    let mut into = vec![0; prior.len()];
    for (g, ks) in held.iter().enumerate() {
        for &k in ks {
            into[k] = g;
        }
    }
    let (centres, origin) = groups.into_iter().map(|(c, _, k)| (c, k)).unzip();
    (centres, origin, into)
}

/// Gives the texels without a specular measurement of their own (status below full) their ρs and
/// α by `opts.specular_fill`; returns the simplex evaluations spent and the materials found
/// (none for [`SpecularFill::Rows`]). With `prior` (the previous iteration's materials) the
/// materials are those, their centres following the new ρd by one Lloyd step and their lobes
/// refitted from the previous ones: re-clustering every iteration can change their number and
/// make the lobes, and the estimate, jump between iterations.
pub fn fill_specular(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    status: &[Status],
    maps: &mut ParamMaps,
    opts: &FitOptions,
    prior: Prior,
) -> Filled {
    let measured = MaterialInputs { scene, obs, indirect, status, opts };
    let points =
        clustered_points((0..status.len()).filter(|&t| measured.rho_d(t)).map(|t| maps.texels[t].rho_d));
    if opts.specular_fill == SpecularFill::Rows || points.is_empty() {
        fill_unmeasured(scene, maps, status, Fill::Specular);
        let own_lobe = status.iter().map(|s| *s == Status::Full).collect();
        return Filled { evals: 0, materials: Vec::new(), own_lobe, material: Vec::new() };
    }
    let groups = Groups::new(measured, prior, &points, maps);
    let (mut materials, evals) = groups.fit_lobes(maps);
    let mut own: Vec<usize> = (0..materials.len()).filter(|&c| groups.decided(c, &materials[c])).collect();
    groups.share_lobes(&mut materials, &own, maps);
    own.retain(|c| materials[*c].shares_lobe_of.is_none());
    groups.lend_lobes(&mut materials, &own, maps);
    for (c, m) in materials.iter().enumerate() {
        log::debug!(
            "material {c}: ρd {:.3?}, {} texels, {} observations ({} near), ρs {:.4}, α {:.4}, F {:.1}{}",
            m.rho_d,
            m.texels,
            m.observations,
            m.specular_observations,
            m.rho_s,
            m.alpha,
            m.f_stat,
            m.borrowed_from.map_or(String::new(), |b| format!(", lobe of {b}"))
                + &m.rejected_lobe_of.map_or(String::new(), |b| format!(", rejects the lobe of {b}"))
                + &m.shares_lobe_of.map_or(String::new(), |b| format!(", shares the lobe of {b}"))
        );
    }
    let own_lobe = groups.give_lobes(&materials, maps);
    Filled { evals, materials, own_lobe, material: groups.of }
}

/// What the materials are fitted from.
#[derive(Clone, Copy)]
struct MaterialInputs<'a> {
    scene: &'a Scene,
    obs: &'a Observations,
    indirect: &'a [Indirect],
    status: &'a [Status],
    opts: &'a FitOptions,
}

impl MaterialInputs<'_> {
    /// Whether texel `t` has a measured ρd.
    fn rho_d(&self, t: usize) -> bool {
        matches!(self.status[t], Status::DiffuseOnly | Status::Full)
    }
}

/// One pass's materials: their centres, which texels each holds, and what the previous pass
/// decided of each.
struct Groups<'a> {
    m: MaterialInputs<'a>,
    prior: Prior<'a>,
    centres: Vec<Vec3>,
    /// Per centre, the prior material it follows.
    origin: Vec<usize>,
    /// Per prior material, the centre it went into.
    into: Vec<usize>,
    /// Per texel, its centre (none where uncovered).
    of: Vec<Option<usize>>,
    /// Per centre, its texels.
    members: Vec<Vec<usize>>,
}

impl<'a> Groups<'a> {
    /// The materials of `points` (the measured ρd): clustered afresh, or the prior's followed.
    fn new(m: MaterialInputs<'a>, prior: Prior<'a>, points: &[Vec3], maps: &ParamMaps) -> Groups<'a> {
        let (centres, origin, into) = if prior.materials.is_empty() {
            let centres = cluster(points);
            let origin = (0..centres.len()).collect();
            (centres, origin, Vec::new())
        } else {
            follow(prior.materials, points)
        };
        // Where a texel's material went (an index into `centres`).
        let was_in = |t: usize| prior.material.get(t).copied().flatten().and_then(|k| into.get(k).copied());
        // Each covered texel's material: the centre nearest its ρd, or last pass's within the
        // tolerance. (Two materials of near ρd may have different lobes, and a texel's lobe
        // moves its ρd, through the interreflected light its lobe takes off in stage (a): on the
        // pig at 64² with the lights for its materials, texels between the ground's two clusters
        // swapped lobes every pass.)
        let of: Vec<Option<usize>> = (0..m.status.len())
            .map(|t| {
                m.scene.atlas.texels[t]?;
                let rd = Vec3::from(maps.texels[t].rho_d);
                let options: Vec<(usize, f32)> =
                    centres.iter().enumerate().map(|(c, x)| (c, rd.distance_squared(*x))).collect();
                closer(&options, was_in(t), |o| o.0, |o| o.1).map(|o| o.0)
            })
            .collect();
        let mut members = vec![Vec::new(); centres.len()];
        for (t, c) in of.iter().enumerate() {
            if let Some(c) = c {
                members[*c].push(t);
            }
        }
        Groups { m, prior, centres, origin, into, of, members }
    }

    /// Material `c` as the previous pass left it.
    fn before(&self, c: usize) -> Option<&'a Material> {
        self.prior.materials.get(self.origin[c])
    }

    fn rejected_before(&self, c: usize) -> bool {
        self.before(c).is_some_and(|m| m.rejected_lobe_of.is_some())
    }

    /// Whether material `c` decided its own lobe, or its lack of one, last pass.
    fn decided_before(&self, c: usize) -> bool {
        self.before(c).is_some_and(|m| m.borrowed_from.is_none() && m.rejected_lobe_of.is_none())
    }

    /// Whether material `c` kept its own lobe last pass (neither borrowed nor shared).
    fn kept_before(&self, c: usize) -> bool {
        self.before(c).is_some_and(|m| {
            m.borrowed_from.is_none() && m.rejected_lobe_of.is_none() && m.shares_lobe_of.is_none()
        })
    }

    /// A material decides its own lobe, or its lack of one, only when it was seen near the
    /// mirror direction often enough: a small cluster's few observations fit a sharp lobe to
    /// noise. With hysteresis: a material that decided its own lobe last pass keeps deciding
    /// down to half the count, so that a count at the limit cannot make it borrow every other
    /// pass.
    fn decided(&self, c: usize, m: &Material) -> bool {
        let need = if self.decided_before(c) { MIN_MATERIAL_SPECULAR / 2 } else { MIN_MATERIAL_SPECULAR };
        m.specular_observations >= need
    }

    /// The observations of material `c`'s texels with a measured ρd, each with its ρd taken
    /// off (an even subsample of at most [`MAX_POOLED`]).
    fn pooled_of(&self, c: usize, maps: &ParamMaps) -> Vec<SpecularTerm> {
        let MaterialInputs { scene, obs, indirect, .. } = self.m;
        let measured: Vec<usize> = self.members[c].iter().copied().filter(|&t| self.m.rho_d(t)).collect();
        let count: usize = measured.iter().map(|&t| obs.of(t).len()).sum();
        measured
            .iter()
            .flat_map(|&t| specular_terms(scene, obs, indirect, t, &maps.texels[t]))
            .step_by(count.div_ceil(MAX_POOLED).max(1))
            .collect()
    }

    /// Each material's pooled lobe, fitted to all its texels' observations (from last pass's
    /// lobe), and the simplex evaluations spent.
    fn fit_lobes(&self, maps: &ParamMaps) -> (Vec<Material>, u64) {
        let opts = self.m.opts;
        let fits: Vec<(Material, u32)> = self
            .centres
            .par_iter()
            .enumerate()
            .map(|(c, centre)| {
                let pooled = self.pooled_of(c, maps);
                // Near the mirror direction: T_spec under the roughness guess, or under the
                // pooled lobe's α where that is sharper. Not under a wider α: a wide lobe would
                // count views far from the mirror as near and so certify itself.
                let near = |alpha: f32| {
                    let limit = (opts.classify.specular_tan * alpha.min(opts.alpha_guess)).powi(2);
                    pooled.iter().filter(|t| t.geometry.tan2 <= limit).count()
                };
                // Seen near the mirror too seldom even under the guess to show a lobe of its own
                // against the one it would borrow, the material is not fitted (it borrows).
                let fit = (near(opts.alpha_guess) >= to_stand(self.rejected_before(c)).1).then(|| {
                    let start =
                        self.before(c).map_or((0.05, opts.alpha_guess), |m| (m.rho_s.max(0.01), m.alpha));
                    fit_lobe(&pooled, start, max_rho_s((*centre).into(), opts.lobe), opts)
                });
                // A pooled lobe wider than MAX_LOBE_ALPHA is no highlight but a tilt of the
                // diffuse term (it takes up grazing views and ρd's errors): not kept.
                let kept = fit.filter(|f| f.significant() && f.alpha <= MAX_LOBE_ALPHA);
                let material = Material {
                    rho_d: (*centre).into(),
                    texels: self.members[c].len(),
                    observations: pooled.len(),
                    specular_observations: near(kept.map_or(opts.alpha_guess, |f| f.alpha)),
                    borrowed_from: None,
                    rejected_lobe_of: None,
                    shares_lobe_of: None,
                    cv_own: 0.0,
                    rho_s: kept.map_or(0.0, |f| f.rho_s),
                    alpha: kept.map_or(opts.alpha_guess, |f| f.alpha),
                    f_stat: fit.map_or(0.0, |f| f.f_stat),
                };
                (material, fit.map_or(0, |f| f.evals))
            })
            .collect();
        let (materials, evals): (Vec<Material>, Vec<u32>) = fits.into_iter().unzip();
        (materials, evals.iter().map(|e| *e as u64).sum())
    }

    /// Among the materials that decided their own lobe (`own`), those whose lobe the lobe of a
    /// larger one predicts as well share that one.
    ///
    /// One paint seen at different angles (a coat transmits less at grazing views, which Ward
    /// has no term for, so its ρd falls toward a ball's rim) clusters into several materials,
    /// each of which fits a lobe of its own to its share of the views. A material keeps its own
    /// lobe only where that lobe, fitted to the other folds of lights, predicts its observations
    /// better than the lobe of a larger material that keeps its own predicts them: decided in
    /// order of size, so the largest keeps its own. A material whose pooled fit found no lobe
    /// (ρs = 0) is validated the same way: ρs = 0 is fitted to nothing, so its error on the
    /// observations is already out of sample. With hysteresis, as for texels and lenders: those
    /// that kept their own lobe last pass are decided first and keep it down to half the F
    /// margin, and one that shared a lobe keeps sharing it unless another explains its views
    /// clearly better (`lender`); without it the 15-patch box's materials swapped lobes every
    /// pass (period 2).
    fn share_lobes(&self, materials: &mut [Material], own: &[usize], maps: &ParamMaps) {
        let opts = self.m.opts;
        let mut by_size: Vec<usize> = own.to_vec();
        by_size.sort_by_key(|&c| {
            (std::cmp::Reverse(self.kept_before(c)), std::cmp::Reverse(materials[c].texels))
        });
        let mut keepers: Vec<usize> = Vec::new();
        for c in by_size {
            // Validated on an even subsample: four refits per material and pass.
            let all = self.pooled_of(c, maps);
            let pooled: Vec<SpecularTerm> =
                all.iter().step_by(all.len().div_ceil(MAX_VALIDATED).max(1)).copied().collect();
            let (rho_s, alpha) = (materials[c].rho_s, materials[c].alpha);
            let cv_own = if rho_s > 0.0 {
                cv_sse(
                    &pooled,
                    (rho_s, alpha),
                    max_rho_s(materials[c].rho_d, opts.lobe),
                    opts.alpha_guess,
                    opts,
                )
            } else {
                Some(Validated::of(&pooled, 0.0, alpha.max(MIN_ALPHA)))
            };
            // Its highlights from one fold of lights, a lobe of its own cannot be validated: it
            // keeps it, as before.
            let Some(cv_own) = cv_own else {
                keepers.push(c);
                continue;
            };
            materials[c].cv_own = cv_own.seen;
            let lobe_of = |k: usize| (materials[k].rho_s, materials[k].alpha.max(MIN_ALPHA));
            let centre = Vec3::from(materials[c].rho_d);
            let sharers: Vec<(usize, f64, f32)> = keepers
                .iter()
                .map(|&k| {
                    let (rs, a) = lobe_of(k);
                    (
                        k,
                        Validated::of(&pooled, rs, a).seen,
                        Vec3::from(materials[k].rho_d).distance_squared(centre),
                    )
                })
                .collect();
            let shared_before = self.before(c).and_then(|m| m.shares_lobe_of).map(|k| self.into[k]);
            let Some((k, _)) = lender(&sharers, shared_before, pooled.len()) else {
                keepers.push(c);
                continue;
            };
            let other = Validated::of(&pooled, lobe_of(k).0, lobe_of(k).1);
            // Its own lobe stands by the margin a texel's needs (`validated_better`); ρs = 0,
            // fitted to nothing, against a lobe that predicts its views better at all.
            let seen = pooled.iter().filter(|t| !t.censored).count();
            let stands = if rho_s > 0.0 {
                cv_own.stands_against(&other, seen, to_stand(self.kept_before(c)).0)
            } else {
                !other.beats(&cv_own)
            };
            if stands {
                keepers.push(c);
            } else {
                materials[c].rho_s = materials[k].rho_s;
                materials[c].alpha = materials[k].alpha;
                materials[c].shares_lobe_of = Some(k);
            }
        }
    }

    /// The materials that did not decide their own lobe borrow one from those that keep their
    /// own (`own`), or reject it.
    ///
    /// Too seldom seen near the mirror to lend its lobe, a material still keeps its pooled lobe
    /// where its own observations reject the lobe it would borrow: a small, sharp highlight (a
    /// pig's snout: 5 near-mirror views of 106 texels, F = 1 342 against ρs = 0) is not the
    /// body's, and borrowing it was most of the relit error. With hysteresis, as for texels. By
    /// validation, as for a texel: its pooled lobe, refitted to each fold of lights' complement,
    /// must predict the fold's views better than the borrowed lobe does.
    fn lend_lobes(&self, materials: &mut [Material], own: &[usize], maps: &ParamMaps) {
        let opts = self.m.opts;
        let rejects = |c: usize, m: &Material, pooled: &[SpecularTerm], borrowed: (f32, f32)| {
            let (min_f, min_highlights) = to_stand(self.rejected_before(c));
            if m.rho_s <= 0.0 || m.specular_observations < min_highlights {
                return false;
            }
            let own = (m.rho_s, m.alpha.max(MIN_ALPHA));
            validated_better(
                pooled,
                own,
                borrowed,
                max_rho_s(m.rho_d, opts.lobe),
                min_f,
                opts.alpha_guess,
                opts,
            )
            .unwrap_or_else(|| {
                let sse = lobe_sse(pooled, borrowed.0, borrowed.1);
                f_statistic(sse, lobe_sse(pooled, m.rho_s, m.alpha.max(MIN_ALPHA)), pooled.len()) >= min_f
            })
        };
        for c in 0..materials.len() {
            if self.decided(c, &materials[c]) {
                continue;
            }
            let pooled = self.pooled_of(c, maps);
            let centre = Vec3::from(materials[c].rho_d);
            // (lender, squared error of its lobe on this material's observations, distance in ρd)
            let lenders: Vec<(usize, f64, f32)> = own
                .iter()
                .map(|&m| {
                    let sse = lobe_sse(&pooled, materials[m].rho_s, materials[m].alpha.max(MIN_ALPHA));
                    (m, sse, Vec3::from(materials[m].rho_d).distance_squared(centre))
                })
                .collect();
            let lent_before =
                self.before(c).and_then(|m| m.borrowed_from.or(m.rejected_lobe_of)).map(|k| self.into[k]);
            match lender(&lenders, lent_before, pooled.len()) {
                Some((m, _))
                    if rejects(
                        c,
                        &materials[c],
                        &pooled,
                        (materials[m].rho_s, materials[m].alpha.max(MIN_ALPHA)),
                    ) =>
                {
                    materials[c].rejected_lobe_of = Some(m)
                }
                Some((m, _)) => {
                    materials[c].rho_s = materials[m].rho_s;
                    materials[c].alpha = materials[m].alpha;
                    materials[c].borrowed_from = Some(m);
                }
                None => {
                    materials[c].rho_s = 0.0;
                    materials[c].alpha = opts.alpha_guess;
                }
            }
        }
    }

    /// Gives each covered texel its material's lobe, except a fully measured one whose own lobe
    /// stands against it; an unobserved one also its material's ρd. Returns, per texel, whether
    /// it kept its own lobe.
    fn give_lobes(&self, materials: &[Material], maps: &mut ParamMaps) -> Vec<bool> {
        let MaterialInputs { scene, obs, indirect, status, opts } = self.m;
        let own_before = |t: usize| self.prior.own_lobe.get(t).copied().unwrap_or(false);
        maps.texels
            .par_iter_mut()
            .enumerate()
            .map(|(t, p)| {
                let Some(c) = self.of[t] else { return false };
                let (rho_s, alpha) = (materials[c].rho_s, materials[c].alpha.max(MIN_ALPHA));
                if status[t] == Status::Full {
                    // A texel's own lobe stands only where its observations reject its material's: two
                    // parameters fitted to a handful of observations otherwise follow their noise.
                    let terms: Vec<SpecularTerm> = specular_terms(scene, obs, indirect, t, p).collect();
                    // Its views must reach the peak of the sharper of the two lobes, where they
                    // differ most: views only in the tails, where the material's sharp lobe predicts
                    // nothing and a broad one of its own explains a real coat's long tails, cannot
                    // tell whether the texel has that peak (the real ball with every light: 220
                    // texels kept broad lobes by views 5–12° from the mirror, and relit held-out
                    // lights 0.56 point worse than with the material's).
                    let reach = p.alpha.min(alpha);
                    let near = (opts.classify.specular_tan * reach).powi(2);
                    let highlights = terms.iter().filter(|x| x.geometry.tan2 <= near).count();
                    let own = lobe_sse(&terms, p.rho_s, p.alpha);
                    let shared = lobe_sse(&terms, rho_s, alpha);
                    // With hysteresis: a texel that kept its own lobe keeps it down to half the F
                    // threshold and the count, so that neither near its limit switches it every pass.
                    let (min_f, min_highlights) = to_stand(own_before(t));
                    // A lobe wider than MAX_LOBE_ALPHA is no highlight: three near-mirror views at
                    // about one angle fit one as well as the material's (a fold's texel at α 0.88,
                    // ρs 0.58 for a truth of 0.12, 0.12), and the F test of a handful has no power.
                    // And it stands only where it predicts the texel's views from the other lights
                    // better than the material's lobe does: fitted to a clipped highlight's tails, a
                    // lobe whose peak no photograph saw passes the F test on the views it was fitted
                    // to (the real ball: 38 texels, peaks up to 230× the material's). A lobe that no
                    // fold of lights can test (its highlights all from lights of one fold) is not
                    // kept: on the real ball one such texel took ρs 1.0, a peak 89× its material's.
                    if p.rho_s > 0.0
                        && p.alpha <= MAX_LOBE_ALPHA
                        && highlights >= min_highlights
                        && f_statistic(shared, own, terms.len()) >= min_f
                        && validated_better(
                            &terms,
                            (p.rho_s, p.alpha),
                            (rho_s, alpha),
                            max_rho_s(p.rho_d, opts.lobe),
                            min_f,
                            reach,
                            opts,
                        )
                        .unwrap_or(false)
                    {
                        return true;
                    }
                }
                // A material's lobe on a texel brighter than its centre keeps ρd + ρs ≤ 1.
                p.rho_s = rho_s.min(max_rho_s(p.rho_d, opts.lobe));
                p.alpha = alpha;
                if status[t] == Status::Unobserved {
                    if let Some((rho_d, c)) =
                        unobserved_material(scene, obs, indirect, t, &self.centres, materials, opts)
                    {
                        p.rho_d = rho_d;
                        p.rho_s = materials[c].rho_s.min(max_rho_s(rho_d, opts.lobe));
                        p.alpha = materials[c].alpha.max(MIN_ALPHA);
                    }
                }
                false
            })
            .collect()
    }
}

/// The option of least squared distance `d2`, except that `was` (last pass's choice) stays
/// unless another is nearer by more than [`MATERIAL_TOL`]: ρd closer than that are not told
/// apart (the clustering's own tolerance), and a near tie, which the texel's own lobe can tip
/// through its ρd, would otherwise flip the choice, and the lobe with it, every pass.
fn closer<T>(
    options: &[T],
    was: Option<usize>,
    id: impl Fn(&T) -> usize,
    d2: impl Fn(&T) -> f32,
) -> Option<&T> {
    let best = options.iter().min_by(|a, b| d2(a).total_cmp(&d2(b)))?;
    match was.and_then(|w| options.iter().find(|o| id(o) == w)) {
        Some(kept) if d2(best).sqrt() + MATERIAL_TOL >= d2(kept).sqrt() => Some(kept),
        _ => Some(best),
    }
}

/// The lender of a material too seldom seen near the mirror to decide its own lobe, from
/// `lenders` (index, squared error of its lobe on the material's `n` observations, squared
/// distance in ρd): the lobe that explains them best (their tails, where a wide lobe shows and
/// a sharp one does not), the nearest in ρd among equals (no tails at all); and last pass's
/// lender `was` unless another explains them better by the F test a lobe needs to stand
/// ([`MIN_SPECULAR_F`]). (By ρd alone, an unmeasured paint halfway between two lenders took
/// either lobe, and its ρd, which the lobe moves, flipped the choice every pass.) Returns the
/// lender and its error.
fn lender(lenders: &[(usize, f64, f32)], was: Option<usize>, n: usize) -> Option<(usize, f64)> {
    let best = lenders.iter().min_by(|a, b| a.1.total_cmp(&b.1).then(a.2.total_cmp(&b.2)))?;
    let pick = match was.and_then(|w| lenders.iter().find(|l| l.0 == w)) {
        Some(kept) if f_statistic(kept.1, best.1, n) < MIN_SPECULAR_F => kept,
        _ => best,
    };
    Some((pick.0, pick.1))
}

/// Whether a texel's own lobe `own` (fitted to `terms`) stands against its material's `shared`
/// by validation: refitted to each fold of lights' complement, it predicts the fold's views with
/// less error than `shared` does (no more shortfall below clipped views, less error on the seen
/// ones), by the margin a fitted lobe needs: the F statistic of the two parameters on the
/// validated errors at least `min_f`. Fitted to a handful of views, a lobe of its own otherwise
/// wins by noise (the real ball: 127 texels kept lobes of their own by a plain comparison, and
/// relit 0.2 points worse than with none). `None` where no fold of lights can test it
/// ([`cv_sse`]).
fn validated_better(
    terms: &[SpecularTerm],
    own: (f32, f32),
    shared: (f32, f32),
    max_rho_s: f32,
    min_f: f64,
    reach: f32,
    opts: &FitOptions,
) -> Option<bool> {
    let cv = cv_sse(terms, own, max_rho_s, reach, opts)?;
    let seen = terms.iter().filter(|t| !t.censored).count();
    Some(cv.stands_against(&Validated::of(terms, shared.0, shared.1), seen, min_f))
}

/// What [`fill_specular`] did.
pub struct Filled {
    /// Simplex evaluations spent.
    pub evals: u64,
    /// The materials found.
    pub materials: Vec<Material>,
    /// Per texel: whether it kept its own lobe against its material's.
    pub own_lobe: Vec<bool>,
    /// Per texel: its material (an index into `materials`; none where uncovered).
    pub material: Vec<Option<usize>>,
}

/// What the previous pass decided, for [`fill_specular`] to follow (empty: decide afresh).
#[derive(Clone, Copy, Default)]
pub struct Prior<'a> {
    /// Its materials.
    pub materials: &'a [Material],
    /// Per texel, whether it kept its own lobe.
    pub own_lobe: &'a [bool],
    /// Per texel, its material.
    pub material: &'a [Option<usize>],
}

/// ρd by least squares over `observations` with the lobe of `m` (none: no lobe) taken off, and
/// the squared error left.
fn rho_d_under<'a>(
    lobe: Lobe,
    n: Vec3,
    observations: impl Iterator<Item = (&'a Observation, &'a Indirect)> + Clone,
    m: Option<&Material>,
) -> (Vec3, f64) {
    let spec = |o: &Observation, ind: &Indirect| {
        m.map_or(Vec3::ZERO, |m| {
            m.rho_s * specular(lobe, &geometry(lobe, n, o), m.alpha.max(MIN_ALPHA), o, ind)
        })
    };
    let (mut num, mut den) = (Vec3::ZERO, Vec3::ZERO);
    for (o, ind) in observations.clone() {
        let x = irradiance(lobe, m.map_or(0.0, |m| m.rho_s), n, o, ind) / PI;
        num += x * (o.radiance - spec(o, ind));
        den += x * x;
    }
    let rd =
        Vec3::select(den.cmpgt(Vec3::ZERO), num / den.max(Vec3::splat(1e-30)), Vec3::ZERO).max(Vec3::ZERO);
    let sse = observations
        .map(|(o, ind)| {
            (o.radiance - rd * irradiance(lobe, m.map_or(0.0, |m| m.rho_s), n, o, ind) / PI - spec(o, ind))
                .length_squared() as f64
        })
        .sum();
    (rd, sse)
}

/// A texel without a diffuse-only observation: its material and its ρd under that material's
/// lobe, from the observations it has. With a highlight among them (T_spec under the roughness
/// guess), the material whose lobe, with ρd fitted by least squares, explains all of them best
/// (lobes differ most there); with observations in a lobe's tail only, ρd from those with no
/// lobe taken off, then with the lobe of the material nearest that ρd, twice. (Its ρd would
/// otherwise be interpolated from its neighbours, which at a chart's edge or a material's border
/// may be another material.) `None` without observations, or when the ρd found exceeds what a
/// passive surface reflects.
fn unobserved_material(
    scene: &Scene,
    obs: &Observations,
    indirect: &[Indirect],
    t: usize,
    centres: &[Vec3],
    materials: &[Material],
    opts: &FitOptions,
) -> Option<([f32; 3], usize)> {
    let n = scene.atlas.texels[t]?.normal;
    let first = obs.start[t] as usize;
    let all: Vec<(&Observation, &Indirect, Class)> = obs
        .of(t)
        .iter()
        .enumerate()
        .map(|(k, o)| {
            (o, indirect_of(indirect, first + k), classify(n, o.wi, o.wo, opts.alpha_guess, &opts.classify))
        })
        .collect();
    if all.is_empty() || materials.is_empty() {
        return None;
    }
    // ρd under material `m` (none: no lobe) by least squares on the observations `use_it` keeps,
    // and their squared error.
    let fit = |m: Option<&Material>, use_it: &dyn Fn(Class) -> bool| {
        rho_d_under(opts.lobe, n, all.iter().filter(|x| use_it(x.2)).map(|x| (x.0, x.1)), m)
    };
    // Grazing or dim observations can ask for more light than a passive surface returns.
    let plausible = |rd: Vec3| rd.max_element() <= super::MAX_ALBEDO;
    if all.iter().any(|x| x.2 == Class::Specular) {
        let every = |_: Class| true;
        let (c, (rd, _)) = materials
            .iter()
            .enumerate()
            .map(|(c, m)| (c, fit(Some(m), &every)))
            .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
        return plausible(rd).then_some((rd.into(), c));
    }
    let tail = |c: Class| c == Class::None;
    if !all.iter().any(|x| tail(x.2)) {
        return None;
    }
    let mut rd = fit(None, &tail).0;
    let mut c = nearest(centres, rd);
    for _ in 0..2 {
        rd = fit(Some(&materials[c]), &tail).0;
        c = nearest(centres, rd);
    }
    plausible(rd).then_some((rd.into(), c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kmeans_separates_distinct_colours_and_stops_at_their_number() {
        let mut points = Vec::new();
        for i in 0..300 {
            let j = (i % 7) as f32 * 0.002;
            points.push(Vec3::new(0.9 + j, 0.6, 0.6));
            if i % 3 == 0 {
                points.push(Vec3::new(0.35, 0.22 + j, 0.2));
            }
            if i % 5 == 0 {
                points.push(Vec3::new(0.5, 0.55, 0.5 + j));
            }
        }
        let c = cluster(&points);
        assert_eq!(c.len(), 3, "{c:?}");
        for want in [Vec3::new(0.906, 0.6, 0.6), Vec3::new(0.35, 0.226, 0.2), Vec3::new(0.5, 0.55, 0.506)] {
            assert!(c.iter().any(|x| x.distance(want) < 0.01), "{want} not among {c:?}");
        }
    }

    /// The glossy fold at 16² texels, every texel's ρd measured (diffuse-only, or fully
    /// estimated with the lobe `own` gives it as its own fit), seen from 30° with lights at the
    /// half-vector tilts (radians, from the normal) `paint` gives it with its ρd and lobe, with
    /// 0.5% noise, the same for every run; `fill_specular` run on it after `prior`. Returns the
    /// scene, the texels' final parameters and the materials.
    fn painted_fold(
        mut paint: impl FnMut(usize, &crate::scene::texels::Texel) -> (Vec3, (f32, f32), Vec<f32>),
        own: impl Fn(usize) -> Option<(f32, f32)>,
        prior: &[Material],
    ) -> (Scene, ParamMaps, Vec<Material>) {
        // The k-th view is under light k, nothing clips.
        let views = move |t: usize, texel: &crate::scene::texels::Texel| {
            let (rd, lobe, tilts) = paint(t, texel);
            (
                rd,
                lobe,
                tilts.into_iter().enumerate().map(|(k, x)| View { tilt: x, light: k as u32 }).collect(),
            )
        };
        lit_fold(views, own, prior, f32::INFINITY)
    }

    /// One view of a texel in [`lit_fold`]: the half vector's tilt from the normal (radians) and
    /// the light's index.
    #[derive(Clone, Copy)]
    struct View {
        tilt: f32,
        light: u32,
    }

    /// [`painted_fold`] with each view's light given, and a sensor that clips at `level`: a view
    /// whose radiance reaches it in any channel is a censored observation at the clipped value.
    fn lit_fold(
        mut paint: impl FnMut(usize, &crate::scene::texels::Texel) -> (Vec3, (f32, f32), Vec<View>),
        own: impl Fn(usize) -> Option<(f32, f32)>,
        prior: &[Material],
        level: f32,
    ) -> (Scene, ParamMaps, Vec<Material>) {
        let size = 16;
        let scene = Scene::new(crate::truth::synth::scene("fold-glossy", size).unwrap().mesh, size, size);
        let (mut start, mut all, mut status) = (vec![0u32], Vec::new(), Vec::new());
        let (mut censored_start, mut censored) = (vec![0u32], Vec::new());
        let mut maps = ParamMaps::uniform(size, size, [0.5; 3], 0.0, 0.15);
        for (t, texel) in scene.atlas.texels.iter().enumerate() {
            if let Some(texel) = texel {
                let (rd, (rho_s, alpha), tilts) = paint(t, texel);
                maps.texels[t].rho_d = rd.into();
                let n = texel.normal;
                let (u, v) = n.any_orthonormal_pair();
                let wo = (n * 30f32.to_radians().cos() + u * 30f32.to_radians().sin()).normalize();
                for (k, View { tilt, light }) in tilts.into_iter().enumerate() {
                    let h = (n * tilt.cos() + v * tilt.sin()).normalize();
                    let wi = (2.0 * wo.dot(h) * h - wo).normalize();
                    let e = Vec3::splat(n.dot(wi).max(0.0));
                    let g = crate::model::ward::geometry(n, wi, wo);
                    let noise = 1.0 + 0.005 * (((t * 7 + k * 13) % 11) as f32 / 5.0 - 1.0);
                    let radiance = (rd * e / PI
                        + rho_s * crate::model::ward::specular_basis(&g, alpha, e, Vec3::ZERO))
                        * noise;
                    let (shot, camera) = (k as u32, 0);
                    if radiance.max_element() >= level {
                        let radiance = radiance.min(Vec3::splat(level));
                        censored.push(Observation { shot, light, camera, radiance, wi, wo, e_direct: e });
                    } else {
                        all.push(Observation { shot, light, camera, radiance, wi, wo, e_direct: e });
                    }
                }
                match own(t) {
                    Some((rho_s, alpha)) => {
                        (maps.texels[t].rho_s, maps.texels[t].alpha) = (rho_s, alpha);
                        status.push(Status::Full);
                    }
                    None => status.push(Status::DiffuseOnly),
                }
            } else {
                status.push(Status::Uncovered);
            }
            start.push(all.len() as u32);
            censored_start.push(censored.len() as u32);
        }
        let obs = Observations { start, obs: all, censored, censored_start, bad_pixels: 0 };
        let indirect = vec![Indirect::default(); obs.obs.len()];
        let opts = FitOptions::default();
        let prior = Prior { materials: prior, own_lobe: &[], material: &[] };
        let filled = fill_specular(&scene, &obs, &indirect, &status, &mut maps, &opts, prior);
        (scene, maps, filled.materials)
    }

    /// Two materials on the glossy fold's plates: plate A (x < 0) with a highlight in each of 20
    /// texels, plate B with `b_count` highlights in all, fewer than a material needs to lend its
    /// lobe. B's highlights come from `b_lobe`; `prior` is the last pass's materials. The lobes
    /// B's texels end with, B's material and all materials are returned.
    fn two_plates(
        b_lobe: (f32, f32),
        b_count: usize,
        prior: &[Material],
    ) -> (Vec<(f32, f32)>, Material, Vec<Material>) {
        let (a_rd, b_rd) = (Vec3::new(0.9, 0.6, 0.6), Vec3::new(0.8, 0.45, 0.45));
        let a_lobe = (0.08, 0.12);
        let (mut a_highlights, mut b_highlights) = (0, 0);
        let (scene, maps, materials) = painted_fold(
            |_, texel| {
                let on_a = texel.pos.x < 0.0;
                let (rd, lobe) = if on_a { (a_rd, a_lobe) } else { (b_rd, b_lobe) };
                // Three views far from the mirror (diffuse-only), and one near it where this
                // plate's highlights are still to be placed (tanθh from 0 to 0.08).
                let mut tilts = vec![0.5, -0.55, 0.6];
                let count = if on_a { &mut a_highlights } else { &mut b_highlights };
                if *count < if on_a { 20 } else { b_count } {
                    tilts.push((0.02 * (*count % 5) as f32).atan());
                    *count += 1;
                }
                (rd, lobe, tilts)
            },
            |_| None,
            prior,
        );
        let b =
            materials.iter().find(|m| Vec3::from(m.rho_d).distance(b_rd) < 0.01).expect("B is a material");
        let lobes = (0..scene.atlas.texels.len())
            .filter(|&t| scene.atlas.texels[t].is_some_and(|x| x.pos.x >= 0.0))
            .map(|t| (maps.texels[t].rho_s, maps.texels[t].alpha))
            .collect();
        (lobes, b.clone(), materials)
    }

    #[test]
    fn a_material_keeps_a_lobe_its_few_highlights_show_against_its_neighbours() {
        // B's sharp, strong lobe: its five highlights reject A's lobe.
        let (lobes, b, _) = two_plates((0.15, 0.07), 5, &[]);
        assert!(b.borrowed_from.is_none() && b.rejected_lobe_of.is_some(), "{b:?}");
        for (rho_s, alpha) in lobes {
            assert!(
                (rho_s / 0.15 - 1.0).abs() < 0.25 && (alpha / 0.07 - 1.0).abs() < 0.25,
                "{rho_s} {alpha} {b:?}"
            );
        }
        // B's highlights as A's lobe makes them: B ends with that lobe, borrowed or its own (the
        // noise here, as a path tracer's, grows with the radiance, so five bright highlights can
        // reject a lender's lobe by their noise alone; the pooled lobe kept is then the same
        // within it).
        let (lobes, b, _) = two_plates((0.08, 0.12), 5, &[]);
        for (rho_s, alpha) in lobes {
            assert!(
                (rho_s / 0.08 - 1.0).abs() < 0.05 && (alpha / 0.12 - 1.0).abs() < 0.05,
                "{rho_s} {alpha} {b:?}"
            );
        }
    }

    #[test]
    fn a_material_that_kept_its_lobe_keeps_it_down_to_fewer_highlights() {
        // Three highlights of B's sharp lobe reject A's, and B keeps its own.
        let (_, b, materials) = two_plates((0.15, 0.07), 3, &[]);
        assert!(b.rejected_lobe_of.is_some(), "{b:?}");
        // Two are too few to stand against A's lobe for a material deciding afresh…
        let (_, b, _) = two_plates((0.15, 0.07), 2, &[]);
        assert!(b.borrowed_from.is_some(), "{b:?}");
        // …but not for one that kept its lobe last pass: a count at the limit does not flip it.
        let (lobes, b, _) = two_plates((0.15, 0.07), 2, &materials);
        assert!(b.borrowed_from.is_none() && b.rejected_lobe_of.is_some(), "{b:?}");
        for (rho_s, alpha) in lobes {
            assert!(
                (rho_s / 0.15 - 1.0).abs() < 0.25 && (alpha / 0.07 - 1.0).abs() < 0.25,
                "{rho_s} {alpha}"
            );
        }
    }

    #[test]
    fn a_paint_without_highlights_borrows_the_lobe_its_tails_show() {
        // Plate A's texels alternate between two paints that each show a highlight per texel: P,
        // bright with a sharp strong lobe, and Q, dark with a wide weak one. Plate B is nearest P
        // in ρd but has Q's lobe, seen only in its tail (tanθh 0.35, beyond T_spec under the
        // guess, short of T_diff).
        let paints = [
            (Vec3::new(0.9, 0.6, 0.6), (0.12f32, 0.08f32)),
            (Vec3::new(0.35, 0.22, 0.2), (0.04, 0.25)),
            (Vec3::new(0.8, 0.5, 0.5), (0.04, 0.25)),
        ];
        let (_, _, m) = painted_fold(
            |t, texel| {
                let paint = if texel.pos.x >= 0.0 { 2 } else { t % 2 };
                let last = if paint == 2 { 0.35f32.atan() } else { 0.02 * (t % 4) as f32 };
                (paints[paint].0, paints[paint].1, vec![0.5, -0.55, 0.6, last])
            },
            |_| None,
            &[],
        );
        let find = |rd: Vec3| m.iter().position(|x| Vec3::from(x.rho_d).distance(rd) < 0.01).unwrap();
        let (p, q, b) = (find(paints[0].0), find(paints[1].0), find(paints[2].0));
        assert!(m[p].borrowed_from.is_none() && m[q].borrowed_from.is_none(), "{m:?}");
        assert_eq!(m[b].specular_observations, 0, "{:?}", m[b]);
        assert_eq!(m[b].borrowed_from, Some(q), "{m:?}");
        assert!((m[b].alpha / 0.25 - 1.0).abs() < 0.2 && (m[b].rho_s / 0.04 - 1.0).abs() < 0.2, "{:?}", m[b]);
    }

    /// Two plates of ρd 0.15 apart (two materials), each texel with three diffuse-only views and
    /// one near the mirror under a light of its own (so the highlights spread over the folds of
    /// lights), A's lobe `a` and B's `b`. Returns the materials.
    fn two_paints(a: (f32, f32), b: (f32, f32)) -> Vec<Material> {
        let (a_rd, b_rd) = (Vec3::new(0.83, 0.70, 0.45), Vec3::new(0.72, 0.61, 0.40));
        let (_, _, m) = lit_fold(
            |t, texel| {
                let (rd, lobe) = if texel.pos.x < 0.0 { (a_rd, a) } else { (b_rd, b) };
                let mut views: Vec<View> = [0.5, -0.55, 0.6]
                    .iter()
                    .enumerate()
                    .map(|(k, &x)| View { tilt: x, light: k as u32 })
                    .collect();
                views.push(View { tilt: (0.015 * (t % 6) as f32).atan(), light: 3 + (t % 24) as u32 });
                (rd, lobe, views)
            },
            |_| None,
            &[],
            f32::INFINITY,
        );
        m
    }

    #[test]
    fn one_paint_clustered_twice_shares_one_lobe_and_two_paints_keep_theirs() {
        // The real ball's one paint came out as four ρd clusters (its coat transmits less toward
        // the rim), and each fitted a lobe of its own to its views: (0.039, 0.498), (0, 0.150),
        // (0.012, 0.044). With the same lobe on both plates, the larger material's lobe predicts
        // the other's views as well as that one's own lobe predicts them from the other lights:
        // one lobe.
        let lobe = (0.05f32, 0.06f32);
        let m = two_paints(lobe, lobe);
        assert_eq!(m.len(), 2, "{m:?}");
        assert!(m.iter().all(|m| m.specular_observations >= MIN_MATERIAL_SPECULAR), "{m:?}");
        assert!(m.iter().any(|m| m.shares_lobe_of.is_some()), "{m:?}");
        assert_eq!((m[0].rho_s, m[0].alpha), (m[1].rho_s, m[1].alpha), "{m:?}");
        assert!((m[0].rho_s / lobe.0 - 1.0).abs() < 0.1 && (m[0].alpha / lobe.1 - 1.0).abs() < 0.1, "{m:?}");
        // Two paints whose lobes differ keep their own.
        let m = two_paints(lobe, (0.05, 0.12));
        assert!(m.iter().all(|m| m.shares_lobe_of.is_none() && m.borrowed_from.is_none()), "{m:?}");
        let b = m.iter().find(|m| m.rho_d[0] < 0.8).unwrap();
        assert!((b.alpha / 0.12 - 1.0).abs() < 0.1, "{m:?}");
    }

    #[test]
    fn a_texel_keeps_no_own_lobe_wider_than_a_highlight() {
        // One paint whose texels all show its lobe near the mirror; one fully estimated texel's
        // three near-mirror views, at about one angle, are fitted as well by a hemisphere-wide
        // lobe as by a highlight, and its own fit ran there (as a fold's texel at α 0.88 did,
        // from four views). Its views reject the material's lobe, yet it takes that lobe.
        let (rd, lobe, wide) = (Vec3::new(0.7, 0.66, 0.6), (0.12f32, 0.12f32), (0.58f32, 0.88f32));
        let odd = 37;
        let (_, maps, m) = painted_fold(
            |t, _| {
                if t == odd {
                    (rd, wide, vec![0.5, 0.2, 0.21, 0.22])
                } else {
                    (rd, lobe, vec![0.5, -0.55, 0.6, 0.02 * (t % 5) as f32])
                }
            },
            |t| (t == odd).then_some(wide),
            &[],
        );
        assert_eq!(m.len(), 1, "{m:?}");
        assert!(
            (m[0].rho_s / lobe.0 - 1.0).abs() < 0.05 && (m[0].alpha / lobe.1 - 1.0).abs() < 0.05,
            "{m:?}"
        );
        let p = maps.texels[odd];
        assert_eq!((p.rho_s, p.alpha), (m[0].rho_s, m[0].alpha.max(MIN_ALPHA)), "the odd texel kept {p:?}");
    }

    #[test]
    fn a_texel_whose_views_miss_its_materials_peak_keeps_the_materials_lobe() {
        // Shaped like the real ball: one paint with a sharp lobe (α 0.04) that its texels see
        // near the mirror, and one fully estimated texel whose views all fall in the tails
        // (7–12° from its mirror direction), where a broad lobe of its own explains them and
        // the material's predicts nothing. Its folds of lights agree with the broad lobe, but
        // none of them tests the peak the two lobes disagree on: kept, it relit held-out lights
        // whose highlight fell between the fitting ones' (220 texels on the real ball, 7.71%
        // against 7.15% with every light). It takes the material's lobe.
        let (rd, lobe, broad) = (Vec3::new(0.8, 0.68, 0.44), (0.02f32, 0.04f32), (0.05f32, 0.2f32));
        let odd = 37;
        let fold = |tails: Vec<f32>| {
            painted_fold(
                |t, _| {
                    if t == odd {
                        (rd, broad, tails.clone())
                    } else {
                        (rd, lobe, vec![0.5, 0.01, 0.03, 0.05, 0.2])
                    }
                },
                |t| (t == odd).then_some(broad),
                &[],
            )
        };
        let (_, maps, m) = fold(vec![0.5, 0.12, 0.16, 0.2, 0.14, 0.13]);
        assert_eq!(m.len(), 1, "{m:?}");
        assert!((m[0].alpha / lobe.1 - 1.0).abs() < 0.1, "{m:?}");
        let p = maps.texels[odd];
        assert_eq!((p.rho_s, p.alpha), (m[0].rho_s, m[0].alpha.max(MIN_ALPHA)), "the odd texel kept {p:?}");
        // Seen at its mirror direction under lights of two folds (1, 2: fold 2; 3: fold 1), the
        // same texel shows that it has no sharp peak, and its own lobe stands.
        let (_, maps, _) = fold(vec![0.5, 0.0, 0.02, 0.04, 0.1, 0.15]);
        let p = maps.texels[odd];
        assert_eq!((p.rho_s, p.alpha), broad, "the odd texel took {p:?}");
    }

    #[test]
    fn a_lender_stays_until_another_explains_the_observations_clearly_better() {
        // (lender, squared error, squared ρd distance) over 100 observations.
        let lenders = [(3, 1.00, 0.01f32), (5, 0.90, 0.20), (8, 0.90, 0.10)];
        assert_eq!(lender(&lenders, None, 100), Some((8, 0.90)), "least error, then nearest");
        // 10% less error is F = 5.4 on 98 degrees of freedom, short of 20: the last lender stays.
        assert_eq!(lender(&lenders, Some(3), 100), Some((3, 1.00)));
        // Half the error is F = 49: the better lobe takes over.
        let lenders = [(3, 1.00, 0.01f32), (5, 0.50, 0.20)];
        assert_eq!(lender(&lenders, Some(3), 100), Some((5, 0.50)));
        assert_eq!(lender(&[], Some(3), 100), None);
    }

    #[test]
    fn a_choice_stays_until_another_is_nearer_by_the_material_tolerance() {
        let options = [(0, 0.10f32), (1, 0.07), (2, 0.20)];
        let pick = |was| closer(&options, was, |o| o.0, |o| o.1 * o.1).unwrap().0;
        assert_eq!(pick(None), 1);
        // 0.03 nearer is within the tolerance: the last choice stays…
        assert_eq!(pick(Some(0)), 0);
        // …0.13 nearer is not; a last choice that is no option any more decides nothing.
        assert_eq!(pick(Some(2)), 1);
        assert_eq!(pick(Some(7)), 1);
    }

    #[test]
    fn one_colour_is_one_material() {
        let points: Vec<Vec3> = (0..100).map(|i| Vec3::splat(0.5 + (i % 5) as f32 * 0.004)).collect();
        assert_eq!(cluster(&points).len(), 1);
    }
}
