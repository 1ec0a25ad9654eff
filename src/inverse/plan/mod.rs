//! Light planning (the paper's step B): from geometry alone, choose a few of the rig's candidate
//! lights so that nearly every visible texel has ≥ 1 diffuse-only (T_diff) and ≥ 2 specular
//! (T_spec) observations — a greedy multi-cover of the texels.

pub mod advice;
pub mod materials;

use crate::capture::Capture;
use crate::inverse::observe::{classify, Class, ClassifyOptions, Geometry};
use crate::scene::Scene;
use rayon::prelude::*;
use serde::Serialize;

/// T_diff observations a texel needs.
pub const NEED_DIFFUSE: u32 = 1;
/// T_spec observations a texel needs.
pub const NEED_SPECULAR: u32 = 2;

/// Settings of the planner.
#[derive(Clone, Copy, Debug)]
pub struct PlanOptions {
    /// Roughness assumed when classifying (nothing is estimated yet).
    pub alpha: f32,
    /// Classification thresholds.
    pub classify: ClassifyOptions,
    /// Most lights to select.
    pub max_lights: usize,
    /// Stop when the best light adds less than this share of the visible texels' needs.
    pub min_gain: f64,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions { alpha: 0.15, classify: ClassifyOptions::default(), max_lights: 16, min_gain: 0.002 }
    }
}

/// The chosen lights and the measurability they give (the paper's Fig. 4(d)).
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// Selected light indices, in the order chosen.
    pub lights: Vec<usize>,
    /// Lights the diffuse component alone needs (greedy, on its own).
    pub diffuse_lights: usize,
    /// Texels seen by at least one camera.
    pub visible: usize,
    /// Share (%) of visible texels with ≥ 1 T_diff observation under the selected lights.
    pub measurable_diffuse: f64,
    /// Share (%) of visible texels with ≥ 1 T_diff and ≥ 2 T_spec observations.
    pub measurable_specular: f64,
    /// The same two figures with every candidate light.
    pub measurable_all: [f64; 2],
    /// Lights the plan takes without a cap or a least gain (`--max-lights` large, `--min-gain
    /// 0`): as many as it takes to give the texels all that every candidate light gives.
    pub lights_for_all: usize,
    /// Where even every candidate light leaves texels unmeasurable, grouped by the way they
    /// face, each with a station that would measure them (largest first).
    pub unmeasurable: Vec<advice::Region>,
    /// Lights `estimate` added for the materials the texel plan leaves short of near-mirror
    /// views, once Method I has measured ρd ([`materials::for_materials`]; not in `lights`).
    pub for_materials: materials::MaterialLights,
    /// Per candidate light (its index), per texel: the (T_diff, T_spec) counts it gives (the
    /// estimate empties it once the materials' lights are planned: 2 bytes a texel a light).
    #[serde(skip)]
    pub candidate_counts: Vec<(usize, Vec<(u8, u8)>)>,
    /// Per texel: (T_diff, T_spec) counts under the selected lights (saturating).
    #[serde(skip)]
    pub counts: Vec<(u8, u8)>,
    /// Per texel: seen by at least one camera.
    #[serde(skip)]
    pub seen: Vec<bool>,
}

/// Per texel, the (T_diff, T_spec) observations light `l` gives over the cameras that have a shot with it.
pub fn light_counts(
    scene: &Scene,
    capture: &Capture,
    geo: &Geometry,
    l: usize,
    alpha: impl Fn(usize) -> f32 + Sync,
    opts: &ClassifyOptions,
) -> Vec<(u8, u8)> {
    let light = capture.desc.lights[l].emitter();
    let cams: Vec<usize> = capture
        .desc
        .shots
        .iter()
        .filter(|s| s.light == l)
        .filter_map(|s| geo.camera_index(&s.camera))
        .collect();
    let lit = &geo.lit[l];
    scene
        .atlas
        .texels
        .par_iter()
        .enumerate()
        .map(|(t, texel)| {
            let Some(texel) = texel else { return (0, 0) };
            if lit.is_empty() || !lit[t] {
                return (0, 0);
            }
            let wi = light.incident(texel.pos).0;
            let (mut d, mut s) = (0u8, 0u8);
            for &c in &cams {
                let view = &geo.cameras[c];
                if !view.visible[t] {
                    continue;
                }
                let wo = (view.frame.origin - texel.pos).normalize();
                match classify(texel.normal, wi, wo, alpha(t), opts) {
                    Class::Diffuse => d = d.saturating_add(1),
                    Class::Specular => s = s.saturating_add(1),
                    Class::None => {}
                }
            }
            (d, s)
        })
        .collect()
}

fn measurability(totals: &[(u32, u32)], visible: &[bool]) -> (f64, f64) {
    let n = visible.iter().filter(|v| **v).count().max(1) as f64;
    let d = totals.iter().zip(visible).filter(|(c, v)| **v && c.0 >= NEED_DIFFUSE).count() as f64;
    let s = totals
        .iter()
        .zip(visible)
        .filter(|(c, v)| **v && c.0 >= NEED_DIFFUSE && c.1 >= NEED_SPECULAR)
        .count() as f64;
    (100.0 * d / n, 100.0 * s / n)
}

/// Greedy choice among the candidates of `counts`: each step takes the light that adds the
/// most of what the visible texels still need (`need` diffuse-only and specular observations),
/// until none adds anything. Returns the lights in the order taken, each with what it added.
/// A plan with a cap or a least gain is a prefix of it: the choice at each step does not
/// depend on when the plan will stop.
fn greedy(counts: &[(usize, Vec<(u8, u8)>)], visible: &[bool], need: (u32, u32)) -> Vec<(usize, u64)> {
    let mut totals = vec![(0u32, 0u32); visible.len()];
    let mut chosen: Vec<usize> = Vec::new();
    let mut gains = Vec::new();
    loop {
        let best = counts
            .par_iter()
            .enumerate()
            .filter(|(k, _)| !chosen.contains(k))
            .map(|(k, (_, c))| {
                let g: u64 = c
                    .iter()
                    .zip(&totals)
                    .zip(visible)
                    .filter(|(_, v)| **v)
                    .map(|((a, t), _)| {
                        let d = (t.0 + a.0 as u32).min(need.0) - t.0.min(need.0);
                        let s = (t.1 + a.1 as u32).min(need.1) - t.1.min(need.1);
                        (d + s) as u64
                    })
                    .sum();
                (g, std::cmp::Reverse(k))
            })
            .max();
        let Some((g, std::cmp::Reverse(k))) = best else { break };
        if g == 0 {
            break;
        }
        chosen.push(k);
        gains.push(g);
        for (t, a) in totals.iter_mut().zip(&counts[k].1) {
            t.0 += a.0 as u32;
            t.1 += a.1 as u32;
        }
    }
    chosen.into_iter().zip(gains).collect()
}

/// Plans the lights among `candidates` (indices into the capture's lights, traced in `geo`).
pub fn plan(
    scene: &Scene,
    capture: &Capture,
    geo: &Geometry,
    candidates: &[usize],
    opts: &PlanOptions,
) -> Plan {
    let visible: Vec<bool> =
        (0..scene.atlas.texels.len()).map(|t| geo.cameras.iter().any(|c| c.visible[t])).collect();
    let counts: Vec<(usize, Vec<(u8, u8)>)> = candidates
        .iter()
        .map(|&l| (l, light_counts(scene, capture, geo, l, |_| opts.alpha, &opts.classify)))
        .collect();
    let sum = |picked: &[usize]| -> Vec<(u32, u32)> {
        let mut totals = vec![(0u32, 0u32); visible.len()];
        for &k in picked {
            for (t, a) in totals.iter_mut().zip(&counts[k].1) {
                t.0 += a.0 as u32;
                t.1 += a.1 as u32;
            }
        }
        totals
    };
    let diffuse = greedy(&counts, &visible, (NEED_DIFFUSE, 0));
    let every = greedy(&counts, &visible, (NEED_DIFFUSE, NEED_SPECULAR));
    // The plan stops at its cap or at the first light that adds less than the least gain.
    let needs = visible.iter().filter(|v| **v).count().max(1) as f64 * (NEED_DIFFUSE + NEED_SPECULAR) as f64;
    let picked: Vec<usize> = every
        .iter()
        .take(opts.max_lights)
        .take_while(|(_, g)| *g as f64 >= opts.min_gain * needs)
        .map(|(k, _)| *k)
        .collect();
    let totals = sum(&picked);
    let (md, ms) = measurability(&totals, &visible);
    let all: Vec<usize> = (0..counts.len()).collect();
    let all_totals = sum(&all);
    let (ad, as_) = measurability(&all_totals, &visible);
    let unmeasurable = advice::unmeasurable(scene, geo, &all_totals, opts.alpha, &opts.classify);
    Plan {
        lights: picked.iter().map(|&k| counts[k].0).collect(),
        diffuse_lights: diffuse.len(),
        visible: visible.iter().filter(|v| **v).count(),
        measurable_diffuse: md,
        measurable_specular: ms,
        measurable_all: [ad, as_],
        lights_for_all: every.len(),
        unmeasurable,
        for_materials: materials::MaterialLights::default(),
        counts: totals.iter().map(|t| (t.0.min(255) as u8, t.1.min(255) as u8)).collect(),
        seen: visible,
        candidate_counts: counts,
    }
}

/// The measurability every one of `candidates` gives together, as a [`Plan`] that takes them all
/// (`estimate --lights all`): its map and figures are what the estimate's lights measure, and
/// its advice names what no candidate measures.
pub fn every_light(
    scene: &Scene,
    capture: &Capture,
    geo: &Geometry,
    candidates: &[usize],
    opts: &PlanOptions,
) -> Plan {
    // Without a cap or a least gain the greedy plan runs until no light adds anything a texel
    // still needs: its counts, up to the needs, and its measurability are every light's.
    let unbounded = PlanOptions { max_lights: usize::MAX, min_gain: 0.0, ..*opts };
    let mut p = plan(scene, capture, geo, candidates, &unbounded);
    p.lights = candidates.to_vec();
    p
}

impl Plan {
    /// The Fig. 4(d) map as 8-bit grey per texel: 255 diffuse and specular measurable, 160
    /// diffuse only, 80 visible but not measurable, 0 not visible or uncovered.
    pub fn measurability_map(&self) -> Vec<u8> {
        self.counts
            .iter()
            .zip(&self.seen)
            .map(|(c, seen)| {
                if !seen {
                    0
                } else if c.0 as u32 >= NEED_DIFFUSE && c.1 as u32 >= NEED_SPECULAR {
                    255
                } else if c.0 as u32 >= NEED_DIFFUSE {
                    160
                } else {
                    80
                }
            })
            .collect()
    }

    /// One line in the paper's Fig. 4(d) terms.
    pub fn summary(&self) -> String {
        let more = self.lights_for_all.saturating_sub(self.lights.len());
        let gain = self.measurable_all[1] - self.measurable_specular;
        let hint = if more > 0 && gain >= 0.1 {
            format!(
                "; {} lights give that, which the planner takes when asked for them: plan --max-lights {} --min-gain 0",
                self.lights_for_all, self.lights_for_all
            )
        } else {
            String::new()
        };
        format!(
            "lights selected: {} ({} for the diffuse component alone); measurability: diffuse {:.1}%, specular {:.1}% of {} visible texels (all candidates: {:.1}%, {:.1}%{hint})",
            self.lights.len(),
            self.diffuse_lights,
            self.measurable_diffuse,
            self.measurable_specular,
            self.visible,
            self.measurable_all[0],
            self.measurable_all[1]
        )
    }

    /// Lines naming the regions no candidate light can measure and the stations that would,
    /// empty when there are none.
    pub fn advice_lines(&self) -> Vec<String> {
        if self.unmeasurable.is_empty() {
            return Vec::new();
        }
        let texels: usize = self.unmeasurable.iter().map(|r| r.texels).sum();
        let mut lines = vec![format!(
            "unmeasurable with every candidate light (fewer than {NEED_DIFFUSE} diffuse-only and {NEED_SPECULAR} specular observations): {texels} texels in {} regions; their ρs and α can only be borrowed from their material or interpolated",
            self.unmeasurable.len()
        )];
        lines.extend(self.unmeasurable.iter().map(|r| format!("  {}", r.describe())));
        lines
    }
}
