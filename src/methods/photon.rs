//! Method III — inverse photon mapping (the paper's step E). Each iteration traces a photon map
//! per selected light with the current estimate (GPU), gathers each observation's indirect
//! irradiance and its ρs = 1 lobe radiance toward the camera (GPU), then refits: stage (a) ρd,
//! stage (b) ρs and α. The iteration with the least residual is kept.

use super::{
    classify_texels, fill_unmeasured, fit_diffuse, fit_specular, residual, Estimate, Fill, FitOptions,
    Indirect,
};
use crate::capture::Capture;
use crate::coverage::disc_coverage;
use crate::error::Result;
use crate::gpu::gather::Gatherer;
use crate::gpu::photons::{PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::layout::{GatherQuery, GatherResult};
use crate::observe::Observations;
use crate::scene::Scene;
use glam::Vec3;
use serde::Serialize;
use std::time::Instant;

/// Settings of Method III.
#[derive(Clone, Debug)]
pub struct PhotonMethodOptions {
    /// Iterations (`th` in the paper).
    pub iterations: usize,
    /// Photon tracing per light and iteration (its seed is varied per light and iteration).
    pub photons: PhotonOptions,
    /// Least weight of a new iteration's gathered indirect light in the running estimate: the
    /// indirect light used at iteration k is a moving average with weight max(1/k,
    /// `min_weight`), which keeps up with the parameters (they change little after the first
    /// iterations) while averaging out photon noise over ~2/`min_weight` maps. 1 uses only the
    /// latest map, as the paper does.
    pub min_weight: f32,
}

impl Default for PhotonMethodOptions {
    fn default() -> Self {
        PhotonMethodOptions {
            iterations: 50,
            photons: PhotonOptions { photons: 1_000_000, ..Default::default() },
            min_weight: 0.2,
        }
    }
}

/// What one iteration measured.
#[derive(Clone, Debug, Serialize)]
pub struct IterationStats {
    /// Relative residual √(Σ‖L − L̂‖² / Σ‖L‖²) after the iteration's fit.
    pub residual: f64,
    /// Seconds tracing photons and building their grids.
    pub trace_s: f64,
    /// Seconds gathering.
    pub gather_s: f64,
    /// Seconds fitting on the host.
    pub fit_s: f64,
    /// Photons stored over all lights.
    pub photons_stored: u64,
}

/// Method III's result.
pub struct PhotonResult {
    /// The parameters of the iteration with the least residual.
    pub best: Estimate,
    /// Per iteration.
    pub iterations: Vec<IterationStats>,
    /// Index of the kept iteration.
    pub chosen: usize,
    /// Simplex evaluations spent.
    pub evals: u64,
}

/// The gather queries of one light's observations.
struct LightQueries {
    light: u32,
    /// Observation indices, in query order.
    obs: Vec<usize>,
    queries: Vec<GatherQuery>,
    buffers: Vec<(wgpu::Buffer, u32)>,
    /// Disc coverage per query and the radius it was measured for.
    coverage: Option<(f32, Vec<f32>)>,
}

const QUERIES_PER_BUFFER: usize = 1 << 20;

/// Runs Method III from `start` (the Methods I + II estimate). `progress(done, total, residual)`.
#[expect(clippy::too_many_arguments, reason = "the GPU stages, the capture's parts and the options")]
pub fn estimate(
    gpu: &GpuContext,
    tracer: &PhotonTracer,
    gatherer: &Gatherer,
    rays: &RayTracer,
    scene: &Scene,
    scene_gpu: &SceneGpu,
    capture: &Capture,
    obs: &Observations,
    lights: &[usize],
    start: &Estimate,
    opts: &PhotonMethodOptions,
    fit: &FitOptions,
    mut progress: impl FnMut(usize, usize, f64),
) -> Result<PhotonResult> {
    // Queries are geometry: built and uploaded once.
    let mut per_light: Vec<LightQueries> = Vec::new();
    for &l in lights {
        let mut idx = Vec::new();
        let mut queries = Vec::new();
        for t in 0..obs.texels() {
            let Some(x) = scene.atlas.texels[t] else { continue };
            let first = obs.start[t] as usize;
            for (k, o) in obs.of(t).iter().enumerate() {
                if o.light as usize == l {
                    idx.push(first + k);
                    queries.push(GatherQuery {
                        pos: x.pos.into(),
                        texel: t as u32,
                        normal: x.normal.into(),
                        wo: o.wo.into(),
                        ..Default::default()
                    });
                }
            }
        }
        let buffers = queries
            .chunks(QUERIES_PER_BUFFER)
            .map(|c| Ok((gpu.storage("gather queries", c)?, c.len() as u32)))
            .collect::<Result<Vec<_>>>()?;
        per_light.push(LightQueries { light: l as u32, obs: idx, queries, buffers, coverage: None });
    }
    let mut current = start.clone();
    let params = gpu.storage("texel params", &current.maps.texels)?;
    let mut indirect = vec![Indirect::default(); obs.obs.len()];
    let mut best: Option<(f64, Estimate, usize)> = None;
    let mut iterations = Vec::new();
    let mut evals = 0;
    for it in 0..opts.iterations {
        let physical: Vec<_> = current.maps.texels.iter().map(super::physical).collect();
        gpu.queue.write_buffer(&params, 0, bytemuck::cast_slice(&physical));
        let weight = (1.0 / (it + 1) as f32).max(opts.min_weight.clamp(0.0, 1.0));
        let (mut trace_s, mut gather_s, mut stored) = (0.0, 0.0, 0u64);
        for (li, q) in per_light.iter_mut().enumerate() {
            let light = &capture.desc.lights[q.light as usize];
            let mut popts = opts.photons.clone();
            popts.seed = opts.photons.seed.wrapping_add((it * lights.len() + li) as u32 * 7919);
            let t0 = Instant::now();
            let map = tracer.trace(
                gpu,
                scene,
                scene_gpu,
                &params,
                Vec3::from(light.position),
                Vec3::from(light.intensity),
                &popts,
            )?;
            stored += map.stored;
            let t1 = Instant::now();
            let mut results: Vec<GatherResult> = Vec::with_capacity(q.obs.len());
            for (buf, count) in &q.buffers {
                results.extend(gatherer.gather(gpu, &map, buf, *count, &params)?);
            }
            // Boundary correction: measured once per light (again if the radius changes).
            if q.coverage.as_ref().is_none_or(|(r, _)| (r / map.radius - 1.0).abs() > 0.05) {
                let c = disc_coverage(gpu, rays, scene, scene_gpu, &q.queries, map.radius)?;
                q.coverage = Some((map.radius, c));
            }
            let coverage = &q.coverage.as_ref().expect("coverage measured").1;
            for ((&oi, r), f) in q.obs.iter().zip(&results).zip(coverage) {
                let e = Vec3::new(r.irradiance[0], r.irradiance[1], r.irradiance[2]) / *f;
                let s = Vec3::new(r.specular[0], r.specular[1], r.specular[2]) / *f;
                let old = indirect[oi];
                indirect[oi] = Indirect { e: old.e + (e - old.e) * weight, s: old.s + (s - old.s) * weight };
            }
            trace_s += (t1 - t0).as_secs_f64();
            gather_s += t1.elapsed().as_secs_f64();
        }
        let t2 = Instant::now();
        let (classes, status) = classify_texels(scene, obs, Some((&current.maps, &current.status[..])), fit);
        let mut maps = current.maps.clone();
        // Stage (a): ρd with the specular terms of the current ρs, α.
        fit_diffuse(scene, obs, &classes, &indirect, &status, &mut maps);
        fill_unmeasured(scene, &mut maps, &status, Fill::Diffuse);
        // Stage (b): ρs and α with the new ρd, warm-started.
        evals += fit_specular(scene, obs, &indirect, &status, &mut maps, fit);
        fill_unmeasured(scene, &mut maps, &status, Fill::Specular);
        let rel = residual(scene, obs, &indirect, &status, &maps);
        current = Estimate { maps, status };
        if best.as_ref().is_none_or(|b| rel < b.0) {
            best = Some((rel, current.clone(), it));
        }
        iterations.push(IterationStats {
            residual: rel,
            trace_s,
            gather_s,
            fit_s: t2.elapsed().as_secs_f64(),
            photons_stored: stored,
        });
        progress(it + 1, opts.iterations, rel);
    }
    let (_, best, chosen) = best.unwrap_or((0.0, start.clone(), 0));
    Ok(PhotonResult { best, iterations, chosen, evals })
}
