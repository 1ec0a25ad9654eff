//! Photon paths that start on the surface (`EMIT_SURFACE` in `trace_photons.wgsl`). A path from
//! the lamp spends its first ray finding where the light falls, and on an open object about half
//! of a photon pass's rays are these (most paths leave after their first scattering). Where the
//! light falls is known: a point light gives a surface point x the irradiance E(x) = I h / r³
//! (h the distance of x's plane from the light, r its distance), a directional light E cos θ,
//! as far as the light reaches it. So the first hit is sampled on the surface instead:
//!
//! - a triangle with probability ∝ its area times a bound of E over it (h / r_min³ with r_min
//!   the light's least distance to the triangle; cos θ), by an alias table (Vose);
//! - a point x uniform in it;
//! - weight E(x) / bound = (r_min / r)³ (1 for a directional light), times whether the light
//!   reaches x's texel (its centre's shadow ray): every path carries Σ area · bound · I / N
//!   times that weight, and its first scattering is the lamp path's.
//!
//! `--photons N` keeps its meaning: N paths from the lamp stand for N · Σ area · bound / Ω
//! surface paths (Ω the lamp's emission cone), each carrying a lamp path's power, so the maps
//! hold the same photons in expectation and none of the surface's paths is lost to a miss.
//!
//! Backs get nothing (h ≤ 0, cos θ ≤ 0), as a lamp photon meeting a back is absorbed. The one
//! approximation against the lamp is visibility at texel resolution: a texel half in shadow is
//! lit or not as its centre is (`tests/photons.rs` compares the two emissions' photon maps).

use super::scene::SceneGpu;
use super::trace_rays::RayTracer;
use super::GpuContext;
use crate::capture::Emitter;
use crate::error::Result;
use crate::scene::Scene;
use glam::Vec3;

/// The emission of one point light toward the object's bounding sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emission {
    /// 1 − cos θmax of the cone (2 when the light is inside the bounds: the whole sphere).
    pub one_minus_cos: f32,
    /// Cone axis, from the light to the bounds' centre.
    pub axis: Vec3,
}

impl Emission {
    /// The cone from `light` that just contains the sphere (`center`, `radius`).
    pub fn toward(light: Vec3, center: Vec3, radius: f32) -> Emission {
        let to = center - light;
        let d = to.length();
        if d <= radius * 1.0001 {
            return Emission { one_minus_cos: 2.0, axis: Vec3::Z };
        }
        let sin = (radius / d) as f64;
        let cos = (1.0 - sin * sin).sqrt();
        // 1 − cos θ = sin²θ / (1 + cos θ): exact for the tiny cones of far lights.
        Emission { one_minus_cos: (sin * sin / (1.0 + cos)) as f32, axis: to / d }
    }

    /// Solid angle of the cone.
    pub fn solid_angle(&self) -> f32 {
        2.0 * std::f32::consts::PI * self.one_minus_cos
    }
}

/// The emission table of one light, as `trace_photons.wgsl` reads it: per triangle of the BVH's
/// leaf order 3 words (alias probability as f32 bits, alias, r_min as f32 bits), then one bit
/// per texel (the light reaches its centre). 12 bytes a triangle: a table of 10 M triangles
/// fits one 128 MiB binding.
#[derive(Clone, Debug)]
pub struct EmissionTable {
    /// The words.
    pub words: Vec<u32>,
    /// Triangles in the table.
    pub triangles: u32,
    /// Σ area × bound over the triangles: times the light's intensity (irradiance), the power a
    /// path carries before its weight, times the paths.
    pub total: f64,
    /// The same for paths from the lamp: the emission cone's solid angle (the bounding disc's
    /// area for a directional light).
    pub lamp_total: f64,
}

/// Closest distance from `p` to the triangle (a, a + e1, a + e2) (Ericson, Real-Time Collision
/// Detection, 5.1.5).
fn distance_to_triangle(p: Vec3, a: Vec3, e1: Vec3, e2: Vec3) -> f32 {
    let (b, c) = (a + e1, a + e2);
    let closest = || {
        let (ab, ac, ap) = (e1, e2, p - a);
        let (d1, d2) = (ab.dot(ap), ac.dot(ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            return a;
        }
        let bp = p - b;
        let (d3, d4) = (ab.dot(bp), ac.dot(bp));
        if d3 >= 0.0 && d4 <= d3 {
            return b;
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            return a + ab * (d1 / (d1 - d3));
        }
        let cp = p - c;
        let (d5, d6) = (ab.dot(cp), ac.dot(cp));
        if d6 >= 0.0 && d5 <= d6 {
            return c;
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            return a + ac * (d2 / (d2 - d6));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
        }
        let denom = 1.0 / (va + vb + vc);
        a + ab * (vb * denom) + ac * (vc * denom)
    };
    closest().distance(p)
}

/// Vose's alias table of `weights` (not all zero): per entry (probability of keeping it, alias).
fn alias_table(weights: &[f64]) -> Vec<(f32, u32)> {
    let n = weights.len();
    let total: f64 = weights.iter().sum();
    let mut scaled: Vec<f64> = weights.iter().map(|w| w * n as f64 / total).collect();
    let mut table = vec![(1.0f32, 0u32); n];
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        table[s] = (scaled[s] as f32, l as u32);
        scaled[l] -= 1.0 - scaled[s];
        if scaled[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    for i in small.into_iter().chain(large) {
        table[i] = (1.0, i as u32);
    }
    table
}

impl EmissionTable {
    /// The table of `light`, its texels' visibility traced on the device (kept on the host:
    /// each trace uploads it, so a big mesh's tables do not pile up in device memory). `None`
    /// when the light reaches no front (a lamp emission then finds nothing either).
    pub fn traced(
        gpu: &GpuContext,
        rays: &RayTracer,
        scene: &Scene,
        scene_gpu: &SceneGpu,
        light: &Emitter,
    ) -> Result<Option<EmissionTable>> {
        let lit = texel_visibility(gpu, rays, scene, scene_gpu, light)?;
        Ok(EmissionTable::new(scene, light, &lit))
    }

    /// The table of `light` on `scene`, with `lit` per texel (the light reaches its centre).
    /// `None` when the light reaches no front of any triangle.
    pub fn new(scene: &Scene, light: &Emitter, lit: &[bool]) -> Option<EmissionTable> {
        let tris = &scene.bvh.triangles;
        let (weights, r_min): (Vec<f64>, Vec<f32>) = tris
            .iter()
            .map(|t| {
                let (a, e1, e2) = (Vec3::from(t.v0), Vec3::from(t.e1), Vec3::from(t.e2));
                let cross = e1.cross(e2);
                let area = 0.5 * cross.length() as f64;
                let n = cross.normalize_or_zero();
                match *light {
                    Emitter::Point { position, .. } => {
                        let h = n.dot(position - a);
                        let r = distance_to_triangle(position, a, e1, e2);
                        if h <= 0.0 || r <= 0.0 {
                            return (0.0, 0.0);
                        }
                        (area * h as f64 / (r as f64).powi(3), r)
                    }
                    Emitter::Directional { direction, .. } => (area * n.dot(direction).max(0.0) as f64, 0.0),
                }
            })
            .unzip();
        let total: f64 = weights.iter().sum();
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let mut words: Vec<u32> = alias_table(&weights)
            .iter()
            .zip(&r_min)
            .flat_map(|(&(p, alias), r)| [p.to_bits(), alias, r.to_bits()])
            .collect();
        let mut bits = vec![0u32; lit.len().div_ceil(32)];
        for (t, _) in lit.iter().enumerate().filter(|(_, l)| **l) {
            bits[t / 32] |= 1 << (t % 32);
        }
        words.extend(bits);
        let lamp_total = match *light {
            Emitter::Point { position, .. } => {
                Emission::toward(position, scene.center, scene.radius).solid_angle() as f64
            }
            Emitter::Directional { .. } => std::f64::consts::PI * (scene.radius as f64).powi(2),
        };
        Some(EmissionTable { words, triangles: tris.len() as u32, total, lamp_total })
    }

    /// The surface paths that stand for `lamp_paths` paths from the lamp: as many as carry the
    /// same power each (total / lamp_total of them: about the share of lamp paths that reach a
    /// front), so a map of either has the same photons in expectation, and the surface's lose
    /// none to paths that miss.
    pub fn paths(&self, lamp_paths: u32) -> u32 {
        (lamp_paths as f64 * self.total / self.lamp_total).round() as u32
    }
}

/// Per texel: the light reaches its centre (a shadow ray from just off it meets nothing) from
/// the front of its normal. Uncovered texels: false.
pub fn texel_visibility(
    gpu: &GpuContext,
    rays: &RayTracer,
    scene: &Scene,
    scene_gpu: &SceneGpu,
    light: &Emitter,
) -> Result<Vec<bool>> {
    super::trace_rays::shadow_test(gpu, rays, scene, scene_gpu, &|t| {
        // The face's normal decides, as it does for the paths' weights (a shading normal that
        // turns away near the terminator would lose light the lamp delivers).
        let n = scene.mesh.triangles[t.tri as usize].face_normal();
        (n.dot(light.incident(t.pos).0) > 0.0)
            .then(|| (n, light.shadow_target(t.pos, scene.center, scene.radius)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_alias_table_samples_its_weights() {
        let w = [0.5, 3.0, 0.0, 1.5, 1.0];
        let t = alias_table(&w);
        let n = w.len() as f64;
        let mut p = vec![0.0; w.len()];
        for (i, &(keep, alias)) in t.iter().enumerate() {
            p[i] += keep as f64 / n;
            p[alias as usize] += (1.0 - keep as f64) / n;
        }
        let total: f64 = w.iter().sum();
        for (got, want) in p.iter().zip(w.iter().map(|x| x / total)) {
            assert!((got - want).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn triangle_distance_is_the_least_over_the_triangle() {
        let (a, e1, e2) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let mut s = 7u32;
        let mut r = || crate::cpu::common::rand(&mut s);
        for _ in 0..200 {
            let p = Vec3::new(r() * 3.0 - 1.0, r() * 3.0 - 1.0, r() * 2.0 - 1.0);
            let d = distance_to_triangle(p, a, e1, e2);
            let mut least = f32::MAX;
            for i in 0..=100 {
                for j in 0..=(100 - i) {
                    let q = a + e1 * (i as f32 / 100.0) + e2 * (j as f32 / 100.0);
                    least = least.min(q.distance(p));
                }
            }
            assert!(d <= least + 1e-5 && d >= least - 0.01, "{p}: {d} vs grid {least}");
        }
    }
}
