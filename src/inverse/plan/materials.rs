//! Lights for the materials: the texel plan ([`super::plan`]) counts what each texel still
//! needs, so on a curved object it stops where the next lights add a second highlight to one
//! texel each. But the material step (`methods::materials`) pools the highlights of all texels
//! of one diffuse colour, and a paint that covers a small part of the object (a duck's second
//! body stripe, a pig's snout) can be left with too few near-mirror views to decide a lobe of
//! its own, so it borrows another paint's. Once Method I has measured ρd, the texels are
//! clustered as the material step clusters them, and candidate lights are added greedily where
//! a material has fewer than [`MATERIAL_VIEWS`] T_spec views: a few lights chosen for the
//! paints instead of many for the texels.

use super::Plan;
use crate::inverse::methods::materials::{cluster, clustered_points, nearest, MIN_MATERIAL_SPECULAR};
use glam::Vec3;
use serde::Serialize;

/// T_spec views (under the planner's roughness guess) each material is given lights for:
/// twice the [`MIN_MATERIAL_SPECULAR`] a material's pooled fit needs to count. The plan counts a
/// view at the texel's centre under the guess; the material step counts it at its pixel's own
/// geometry, and under the pooled lobe's α where that is sharper, so it counts fewer (the duck's
/// second body stripe at 32² texels with the added lights: 15 by the plan's count, 2 by the
/// material step's, enough with its other views to reject the lobe it would borrow).
pub const MATERIAL_VIEWS: usize = 2 * MIN_MATERIAL_SPECULAR;

/// Least share of the measured texels a material covers for lights to be added for it (a
/// smaller cluster is mostly texels whose pixels mix two paints, or a crease).
pub const MIN_MATERIAL_SHARE: f64 = 0.01;

/// One material as the light choice saw it.
#[derive(Clone, Debug, Serialize)]
pub struct MaterialViews {
    /// Cluster centre (mean of Method I's ρd).
    pub rho_d: [f32; 3],
    /// Texels with a measured ρd nearest it.
    pub texels: usize,
    /// T_spec views of its texels under the texel plan's lights.
    pub views_planned: usize,
    /// The same with the added lights.
    pub views: usize,
}

/// The lights added for the materials, and what they gave.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MaterialLights {
    /// Light indices added, in the order chosen (not in the plan's `lights`).
    pub lights: Vec<usize>,
    /// The materials large enough to count ([`MIN_MATERIAL_SHARE`]), largest first.
    pub materials: Vec<MaterialViews>,
}

impl MaterialLights {
    /// One line for the progress and the summary, or none when there were no materials.
    pub fn summary(&self) -> Option<String> {
        if self.materials.is_empty() {
            return None;
        }
        let short: Vec<String> = self
            .materials
            .iter()
            .filter(|m| m.views_planned < MATERIAL_VIEWS)
            .map(|m| {
                format!(
                    "ρd ({:.2}, {:.2}, {:.2}) {} → {}",
                    m.rho_d[0], m.rho_d[1], m.rho_d[2], m.views_planned, m.views
                )
            })
            .collect();
        Some(if short.is_empty() {
            format!(
                "lights for materials: none needed (each of {} materials has ≥ {MATERIAL_VIEWS} views near its mirror direction)",
                self.materials.len()
            )
        } else {
            format!(
                "lights for materials: {} added {:?} for {} of {} materials short of {MATERIAL_VIEWS} views near the mirror direction ({})",
                self.lights.len(),
                self.lights,
                short.len(),
                self.materials.len(),
                short.join("; ")
            )
        })
    }
}

/// Chooses up to `max` lights among the plan's candidates, not already planned, for the
/// materials of `rho_d` (Method I's, per texel; `None` where ρd was not measured) that the
/// planned lights leave with fewer than [`MATERIAL_VIEWS`] T_spec views. Greedy: each step
/// takes the light that adds the most views still needed, summed over the materials (of equal
/// gains, the lower candidate), until none adds any.
pub fn for_materials(plan: &Plan, rho_d: &[Option<[f32; 3]>], max: usize) -> MaterialLights {
    let points = clustered_points(rho_d.iter().flatten().copied());
    if points.is_empty() {
        return MaterialLights::default();
    }
    let centres = cluster(&points);
    let of: Vec<Option<usize>> = rho_d.iter().map(|r| r.map(|r| nearest(&centres, Vec3::from(r)))).collect();
    let mut texels = vec![0usize; centres.len()];
    for c in of.iter().flatten() {
        texels[*c] += 1;
    }
    let measured = rho_d.iter().flatten().count();
    let counted: Vec<bool> =
        texels.iter().map(|&n| n as f64 >= MIN_MATERIAL_SHARE * measured as f64).collect();
    // Per candidate, the T_spec views it gives each material.
    let views: Vec<Vec<usize>> = plan
        .candidate_counts
        .iter()
        .map(|(_, counts)| {
            let mut v = vec![0usize; centres.len()];
            for (c, (_, s)) in of.iter().zip(counts) {
                if let Some(c) = c {
                    v[*c] += *s as usize;
                }
            }
            v
        })
        .collect();
    let planned: Vec<usize> =
        (0..views.len()).filter(|&k| plan.lights.contains(&plan.candidate_counts[k].0)).collect();
    let mut have = vec![0usize; centres.len()];
    for &k in &planned {
        for (h, v) in have.iter_mut().zip(&views[k]) {
            *h += v;
        }
    }
    let before = have.clone();
    let mut chosen: Vec<usize> = Vec::new();
    while chosen.len() < max {
        let gain = |k: usize| -> usize {
            (0..centres.len())
                .filter(|&c| counted[c])
                .map(|c| (have[c] + views[k][c]).min(MATERIAL_VIEWS) - have[c].min(MATERIAL_VIEWS))
                .sum()
        };
        let best = (0..views.len())
            .filter(|k| !planned.contains(k) && !chosen.contains(k))
            .map(|k| (gain(k), std::cmp::Reverse(k)))
            .max();
        let Some((g, std::cmp::Reverse(k))) = best else { break };
        if g == 0 {
            break;
        }
        chosen.push(k);
        for (h, v) in have.iter_mut().zip(&views[k]) {
            *h += v;
        }
    }
    let mut materials: Vec<MaterialViews> = (0..centres.len())
        .filter(|&c| counted[c])
        .map(|c| MaterialViews {
            rho_d: centres[c].into(),
            texels: texels[c],
            views_planned: before[c],
            views: have[c],
        })
        .collect();
    materials.sort_by_key(|m| std::cmp::Reverse(m.texels));
    MaterialLights { lights: chosen.iter().map(|&k| plan.candidate_counts[k].0).collect(), materials }
}
