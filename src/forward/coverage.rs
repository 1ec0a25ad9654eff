//! Boundary correction of photon density estimates. A gather disc of radius r around a query
//! counts photons on the query's own surface; where that surface ends (a plate's edge, a crease
//! whose other side faces elsewhere) part of the disc holds no such surface and the plain
//! estimate Σ Φ / (π r²) is too low — by half at a crease. The fraction of the disc that the
//! surface covers is measured once per query by rays cast down onto stratified points of the
//! disc (GPU ray batch), and the estimate is divided by it.

use crate::cpu::common::basis;
use crate::error::Result;
use crate::gpu::gather::COS_NORMAL;
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::model::layout::{GatherQuery, GpuRay, NONE};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;

/// Rays per query (points of a Fibonacci spiral over the disc).
pub const SAMPLES: usize = 36;

/// Smallest coverage divided by: below it the estimate rests on too little surface to scale up.
pub const MIN_COVERAGE: f32 = 0.25;

/// Queries whose rays are traced at a time (about 1 M rays: 48 MiB of rays and hits; all of a
/// light's at once held 1.3 KB per query on the host, and as much again on lavapipe's device).
const QUERIES_AT_A_TIME: usize = (1 << 20) / SAMPLES;

/// Per query, the share of its gather disc covered by surface that the gather counts (facing
/// within `COS_NORMAL` of the query's normal, within `radius` in 3-D), clamped to
/// [`MIN_COVERAGE`, 1]; 1 for `NONE` queries.
pub fn disc_coverage(
    gpu: &GpuContext,
    tracer: &RayTracer,
    scene: &Scene,
    scene_gpu: &SceneGpu,
    queries: &[GatherQuery],
    radius: f32,
) -> Result<Vec<f32>> {
    let mut out = Vec::with_capacity(queries.len());
    for part in queries.chunks(QUERIES_AT_A_TIME) {
        out.extend(coverage_of(gpu, tracer, (scene, scene_gpu), part, radius)?);
    }
    Ok(out)
}

/// [`disc_coverage`] of one batch of queries.
fn coverage_of(
    gpu: &GpuContext,
    tracer: &RayTracer,
    (scene, scene_gpu): (&Scene, &SceneGpu),
    queries: &[GatherQuery],
    radius: f32,
) -> Result<Vec<f32>> {
    let rays: Vec<GpuRay> = queries
        .par_iter()
        .flat_map_iter(|q| {
            let (p, n) = (Vec3::from(q.pos), Vec3::from(q.normal));
            let b = basis(n);
            (0..SAMPLES).map(move |k| {
                if q.texel == NONE {
                    return GpuRay { tmax: 0.0, dir: [0.0, 0.0, 1.0], ..Default::default() };
                }
                // A Fibonacci spiral: area-uniform, and aligned with no axis or edge.
                let r = radius * ((k as f32 + 0.5) / SAMPLES as f32).sqrt();
                let phi = k as f32 * 2.399_963_2;
                let target = p + b * Vec3::new(r * phi.cos(), r * phi.sin(), 0.0);
                GpuRay { origin: (target + n * radius).into(), tmax: 2.0 * radius, dir: (-n).into(), _pad: 0 }
            })
        })
        .collect();
    let hits = tracer.trace(crate::gpu::GpuScene { gpu, scene, scene_gpu }, &rays)?;
    Ok(queries
        .par_iter()
        .enumerate()
        .map(|(i, q)| {
            if q.texel == NONE {
                return 1.0;
            }
            let (p, n) = (Vec3::from(q.pos), Vec3::from(q.normal));
            let covered = (0..SAMPLES)
                .filter(|k| {
                    let (hit, ray) = (&hits[i * SAMPLES + k], &rays[i * SAMPLES + k]);
                    if hit.tri == NONE {
                        return false;
                    }
                    let tri = &scene.mesh.triangles[hit.tri as usize];
                    let at = Vec3::from(ray.origin) + Vec3::from(ray.dir) * hit.t;
                    tri.normal(hit.u, hit.v).dot(n) >= COS_NORMAL
                        && tri.face_normal().dot(n) > 0.0
                        && at.distance_squared(p) <= radius * radius * 1.0001
                })
                .count();
            (covered as f32 / SAMPLES as f32).clamp(MIN_COVERAGE, 1.0)
        })
        .collect())
}
