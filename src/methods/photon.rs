//! Method III — inverse photon mapping (the paper's step E). Each iteration brings a photon map
//! per selected light up to the current estimate (GPU), gathers each observation's indirect
//! irradiance and its ρs = 1 lobe radiance toward the camera (GPU), then refits: stage (a) ρd,
//! stage (b) ρs and α. The iteration with the least residual is kept.
//!
//! The paper re-traces every photon every iteration. Here each light's paths are kept in
//! `parts` parts: an iteration re-traces one part with the current estimate and re-weights the
//! others to it (`reweight.wgsl`: exact for any parameters, since each photon keeps its path's
//! sampling weights). Every gather thus sees a whole map valid for the current parameters, and
//! every part is fresh again after `parts` iterations, so re-weighting never reaches far.

use super::{
    classify_texels, fill_unmeasured, fit_diffuse, fit_specular, materials, residual, Estimate, Fill,
    FitOptions, Indirect,
};
use crate::capture::Capture;
use crate::coverage::disc_coverage;
use crate::error::Result;
use crate::gpu::gather::Gatherer;
use crate::gpu::photons::{PhotonMap, PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::layout::{GatherQuery, GatherResult};
use crate::observe::Observations;
use crate::scene::Scene;
use glam::Vec3;
use serde::Serialize;
use std::mem::size_of;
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
    /// Parts each light's photon paths are kept in; one part is re-traced per iteration and the
    /// rest re-weighted. 1 re-traces every path every iteration, as the paper does.
    pub parts: u32,
    /// Most device memory the kept photon maps may hold; lights beyond it are re-traced whole
    /// every iteration instead of kept.
    pub keep_bytes: u64,
}

impl Default for PhotonMethodOptions {
    fn default() -> Self {
        PhotonMethodOptions {
            iterations: 50,
            photons: PhotonOptions { photons: 1_000_000, ..Default::default() },
            min_weight: 0.2,
            parts: 1,
            keep_bytes: 1 << 30,
        }
    }
}

/// What one iteration measured.
#[derive(Clone, Debug, Default, Serialize)]
pub struct IterationStats {
    /// Relative residual √(Σ‖L − L̂‖² / Σ‖L‖²) after the iteration's fit.
    pub residual: f64,
    /// Seconds tracing photons (kernel and counter read-back).
    pub trace_s: f64,
    /// Seconds building photon grids.
    pub grid_s: f64,
    /// Seconds re-weighting kept photons.
    pub reweight_s: f64,
    /// Seconds gathering (kernel).
    pub gather_s: f64,
    /// Seconds moving data between host and device (parameters up, gather results down).
    pub transfer_s: f64,
    /// Seconds measuring gather-disc coverage (once per light).
    pub coverage_s: f64,
    /// Seconds fitting on the host.
    pub fit_s: f64,
    /// Photon paths traced over all lights.
    pub paths_traced: u64,
    /// Photons in the maps gathered from, over all lights.
    pub photons_stored: u64,
    /// Photons re-weighted.
    pub photons_reweighted: u64,
    /// Gather queries.
    pub queries: u64,
    /// Texels fitted by the simplex in stage (b).
    pub simplex_fits: u64,
    /// Device bytes held by photon maps and queries at the end of the iteration.
    pub device_bytes: u64,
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
    /// Disc coverage per query (the radius is fixed by the first trace).
    coverage: Option<Vec<f32>>,
    /// The parts of the light's photon map, kept between iterations (empty when not kept).
    parts: Vec<PhotonMap>,
    /// Whether the parts fit the memory budget and are kept.
    keep: bool,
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
        per_light.push(LightQueries {
            light: l as u32,
            obs: idx,
            queries,
            buffers,
            coverage: None,
            parts: Vec::new(),
            keep: true,
        });
    }
    let mut current = start.clone();
    let params = gpu.storage("texel params", &current.maps.texels)?;
    let mut indirect = vec![Indirect::default(); obs.obs.len()];
    let mut best: Option<(f64, Estimate, usize)> = None;
    let mut iterations = Vec::new();
    let mut evals = 0;
    let parts = opts.parts.clamp(1, opts.photons.photons.max(1));
    let part_paths = opts.photons.photons.div_ceil(parts);
    let mut radius = opts.photons.radius;
    let query_bytes: u64 = per_light.iter().flat_map(|q| q.buffers.iter().map(|(b, _)| b.size())).sum();
    let mut kept_bytes = 0u64;
    for it in 0..opts.iterations {
        let mut st = IterationStats::default();
        let t = Instant::now();
        let physical: Vec<_> = current.maps.texels.iter().map(super::physical).collect();
        gpu.queue.write_buffer(&params, 0, bytemuck::cast_slice(&physical));
        st.transfer_s += t.elapsed().as_secs_f64();
        let weight = (1.0 / (it + 1) as f32).max(opts.min_weight.clamp(0.0, 1.0));
        for (li, q) in per_light.iter_mut().enumerate() {
            crate::cancel::check()?;
            let light = &capture.desc.lights[q.light as usize];
            let mut popts = opts.photons.clone();
            popts.seed = opts.photons.seed.wrapping_add((it * lights.len() + li) as u32 * 7919);
            let mut trace = |part: u32, radius: &mut Option<f32>| -> Result<PhotonMap> {
                popts.radius = *radius;
                let first = part * part_paths;
                let map = tracer.trace_paths(
                    gpu,
                    scene,
                    scene_gpu,
                    &params,
                    Vec3::from(light.position),
                    Vec3::from(light.intensity),
                    &popts,
                    first..first + part_paths,
                )?;
                *radius = Some(map.radius);
                Ok(map)
            };
            // Bring the map up to the current parameters: re-trace one part (all of them at
            // first, or when the map is not kept) and re-weight the rest.
            let fresh: Vec<u32> =
                if q.parts.is_empty() { (0..parts).collect() } else { vec![(it as u32 - 1) % parts] };
            if !q.parts.is_empty() && parts > 1 {
                let t = Instant::now();
                let mut enc = gpu.encoder();
                for (p, map) in q.parts.iter().enumerate() {
                    if !fresh.contains(&(p as u32)) {
                        tracer.record_reweight(gpu, &mut enc, map, &params);
                        st.photons_reweighted += map.stored;
                    }
                }
                gpu.submit_wait(enc)?;
                st.reweight_s += t.elapsed().as_secs_f64();
            }
            for &p in &fresh {
                let map = trace(p, &mut radius)?;
                st.trace_s += map.trace_s;
                st.grid_s += map.grid_s;
                st.paths_traced += map.emitted as u64;
                if (p as usize) < q.parts.len() {
                    q.parts[p as usize] = map;
                } else {
                    q.parts.push(map);
                }
            }
            let radius = q.parts[0].radius;
            st.photons_stored += q.parts.iter().map(|m| m.stored).sum::<u64>();
            // Gather the whole map at this light's observations.
            let t = Instant::now();
            let maps: Vec<&PhotonMap> = q.parts.iter().collect();
            let mut pending = Vec::new();
            let mut enc = gpu.encoder();
            for (buf, count) in &q.buffers {
                let out =
                    gpu.storage_zeroed("gather results", *count as u64 * size_of::<GatherResult>() as u64)?;
                gatherer.record(gpu, &mut enc, &maps, buf, *count, &params, &out);
                pending.push((out, *count));
            }
            gpu.submit_wait(enc)?;
            st.gather_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut results: Vec<GatherResult> = Vec::with_capacity(q.obs.len());
            for (out, count) in &pending {
                results.extend(gpu.read::<GatherResult>(out, *count as usize)?);
            }
            st.transfer_s += t.elapsed().as_secs_f64();
            st.queries += q.obs.len() as u64;
            // Boundary correction: measured once per light (the radius stays fixed).
            let t = Instant::now();
            if q.coverage.is_none() {
                q.coverage = Some(disc_coverage(gpu, rays, scene, scene_gpu, &q.queries, radius)?);
            }
            st.coverage_s += t.elapsed().as_secs_f64();
            let coverage = q.coverage.as_ref().expect("coverage measured");
            for ((&oi, r), f) in q.obs.iter().zip(&results).zip(coverage) {
                let e = Vec3::new(r.irradiance[0], r.irradiance[1], r.irradiance[2]) / *f;
                let s = Vec3::new(r.specular[0], r.specular[1], r.specular[2]) / *f;
                let old = indirect[oi];
                indirect[oi] = Indirect { e: old.e + (e - old.e) * weight, s: old.s + (s - old.s) * weight };
            }
            // Keep the parts while they fit the budget (decided once, on the first iteration).
            if it == 0 {
                let bytes: u64 = q.parts.iter().map(PhotonMap::device_bytes).sum();
                q.keep = parts > 1 && kept_bytes + bytes <= opts.keep_bytes;
                if q.keep {
                    kept_bytes += bytes;
                } else if parts > 1 {
                    log::info!(
                        "light {}: its photon map ({} MiB) does not fit the {} MiB budget; re-traced every iteration",
                        q.light,
                        bytes >> 20,
                        opts.keep_bytes >> 20
                    );
                }
            }
            if !q.keep {
                q.parts.clear();
            }
        }
        st.device_bytes = kept_bytes + query_bytes;
        let t = Instant::now();
        let (classes, status) = classify_texels(scene, obs, Some((&current.maps, &current.status[..])), fit);
        let mut maps = current.maps.clone();
        // Stage (a): ρd with the specular terms of the current ρs, α.
        fit_diffuse(scene, obs, &classes, &indirect, &status, &mut maps);
        fill_unmeasured(scene, &mut maps, &status, Fill::Diffuse);
        // Stage (b): ρs and α with the new ρd, warm-started.
        evals += fit_specular(scene, obs, &indirect, &status, &mut maps, fit);
        st.simplex_fits = status.iter().filter(|s| **s == super::Status::Full).count() as u64;
        let (e, found) = materials::fill_specular(scene, obs, &indirect, &status, &mut maps, fit);
        evals += e;
        let rel = residual(scene, obs, &indirect, &status, &maps);
        current = Estimate { maps, status, materials: found };
        if best.as_ref().is_none_or(|b| rel < b.0) {
            best = Some((rel, current.clone(), it));
        }
        st.fit_s = t.elapsed().as_secs_f64();
        st.residual = rel;
        iterations.push(st);
        progress(it + 1, opts.iterations, rel);
    }
    let (_, best, chosen) = best.unwrap_or((0.0, start.clone(), 0));
    Ok(PhotonResult { best, iterations, chosen, evals })
}
