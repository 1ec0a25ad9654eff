//! The photon maps of Method III, kept between iterations (the paper's step E traces them
//! anew every iteration).
//!
//! Each light's paths can be kept, in `parts` parts, and re-weighted to each new estimate
//! (`reweight.wgsl`: exact for any parameters, since each photon keeps its path's sampling
//! weights). Only the photons' powers change then, so which photons each observation's gather
//! disc holds is recorded once per part (disc lists) and a gather only sums them. Parts are
//! re-traced as re-weighting gets noisy: at a rate that follows how far the effective sample
//! size of the noisiest part's photon powers, (ΣY)² / (n ΣY²), relative to its value as traced,
//! has fallen toward `retrace_ess` — one part per iteration at it (or, without it, one part
//! every iteration, in turn). A kept map's parts lie in one store
//! (`gpu/store.rs`), re-weighted in one dispatch; where the store or its lists do not fit the
//! memory budget, the parts are kept as maps gathered from their grids, or not kept at all.

use super::PhotonMethodOptions;
use crate::capture::Capture;
use crate::error::Result;
use crate::forward::coverage::disc_coverage;
use crate::gpu::emit::EmissionTable;
use crate::gpu::gather::{GatherJob, Gatherer, MapLists, PreparedGather, SegmentLists};
use crate::gpu::host::{Engine, HostMap};
use crate::gpu::photons::{effective_size_of, relative_ess, PhotonMap, PhotonTracer, PreparedReweight};
use crate::gpu::scene::SceneGpu;
use crate::gpu::store::{PhotonStore, StorePlacer};
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::gpu::GpuScene;
use crate::inverse::observe::Observations;
use crate::model::layout::{GatherQuery, GatherResult, TexelParams};
use crate::scene::Scene;
use crate::util::stats::IterationStats;
use glam::Vec3;
use rayon::prelude::*;
use std::mem::size_of;
use std::time::Instant;

/// One observation's gathered indirect light, corrected for its disc's coverage.
#[derive(Clone, Copy, Debug)]
pub struct Gathered {
    /// Observation index.
    pub obs: usize,
    /// Its texel.
    pub texel: usize,
    /// Indirect irradiance.
    pub e: Vec3,
    /// Indirect radiance through the ρs = 1 lobe toward the camera.
    pub s: Vec3,
}

/// The GPU stages Method III runs on.
#[derive(Clone, Copy)]
pub struct PhotonStages<'a> {
    /// The device.
    pub gpu: &'a GpuContext,
    /// Photon tracing and re-weighting.
    pub tracer: &'a PhotonTracer,
    /// Placing traced parts into photon stores.
    pub placer: &'a StorePlacer,
    /// Gathering.
    pub gatherer: &'a Gatherer,
    /// Ray tracing (disc coverage).
    pub rays: &'a RayTracer,
    /// The scene on the device.
    pub scene_gpu: &'a SceneGpu,
}

/// Every selected light's gather queries and photon map, kept between iterations as far as the
/// memory budget allows.
///
/// The lights' queries take turns in one set of device buffers (sized for the light with the
/// most observations), uploaded from the observations as each light is gathered, and its results
/// are read back before the next light's: every light's held at once took 80 bytes an
/// observation on the device (lavapipe's device memory is the host's).
pub struct PhotonCache<'a> {
    run: CacheRun<'a>,
    per_light: Vec<LightQueries>,
    state: CacheState,
    /// Which light's queries the shared buffers hold.
    uploaded: Option<usize>,
    /// Per texel, its gather disc's coverage (1 where no query is; measured once, when the
    /// first trace has fixed the radius: it depends on the texel's point alone).
    coverage: Option<Vec<f32>>,
}

/// What stays fixed over a run: the stages, the scene, the lights and how their maps are traced.
struct CacheRun<'a> {
    stages: PhotonStages<'a>,
    scene: &'a Scene,
    capture: &'a Capture,
    obs: &'a Observations,
    lights: Vec<usize>,
    opts: PhotonMethodOptions,
    /// The texel parameters the photons are traced and re-weighted with.
    params: wgpu::Buffer,
    parts: u32,
    part_paths: u32,
    /// The paper's way (one part, re-traced every iteration) keeps nothing.
    may_keep: bool,
    query_bytes: u64,
    /// Where the maps are traced and gathered: `Gpu` or `Cpu` (the host, `super::host`).
    engine: Engine,
}

/// What the cache learns as it runs.
struct CacheState {
    /// The gather radius, fixed by the first trace.
    radius: Option<f32>,
    /// Device bytes the kept maps hold.
    kept_bytes: u64,
    /// False once a light's disc lists did not fit, so that later lights (of like size) do not
    /// build them in vain.
    lists_fit: bool,
}

/// One light's pass: the iteration and the seed its paths are traced with.
#[derive(Clone, Copy)]
struct Pass {
    it: usize,
    seed: u32,
}

impl<'a> PhotonCache<'a> {
    /// The queries of every observation of `lights` (geometry: built and uploaded once).
    pub fn new(
        stages: PhotonStages<'a>,
        scene: &'a Scene,
        capture: &'a Capture,
        obs: &'a Observations,
        lights: &[usize],
        opts: &PhotonMethodOptions,
    ) -> Result<PhotonCache<'a>> {
        let gpu = stages.gpu;
        let parts = opts.parts.clamp(1, opts.photons.photons.max(1));
        let may_keep = parts > 1 || opts.retrace_ess.is_some();
        let engine = opts.engine_on(gpu)?;
        let mut per_light = lights
            .iter()
            .map(|&l| LightQueries::new(&stages, scene, capture, obs, l, opts))
            .collect::<Result<Vec<_>>>()?;
        // One set of query and result buffers, which the lights take in turn (none on the
        // host).
        let most = match engine {
            Engine::Cpu => 0,
            _ => per_light.iter().map(|q| q.count).max().unwrap_or(0),
        };
        let mut shared = Vec::new();
        for first in (0..most).step_by(QUERIES_PER_BUFFER) {
            let n = (most - first).min(QUERIES_PER_BUFFER) as u64;
            shared.push((
                gpu.storage_zeroed("gather queries", n * size_of::<GatherQuery>() as u64)?,
                gpu.storage_zeroed("gather results", n * size_of::<GatherResult>() as u64)?,
            ));
        }
        for q in &mut per_light {
            let counts = (0..q.count)
                .step_by(QUERIES_PER_BUFFER)
                .map(|first| (q.count - first).min(QUERIES_PER_BUFFER) as u32);
            q.buffers = shared.iter().zip(counts.clone()).map(|((b, _), n)| (b.clone(), n)).collect();
            q.results = shared.iter().zip(counts).map(|((_, r), _)| r.clone()).collect();
        }
        let params =
            gpu.storage_zeroed("texel params", (scene.atlas.texels.len() * size_of::<TexelParams>()) as u64)?;
        let query_bytes: u64 = shared.iter().map(|(b, r)| b.size() + r.size()).sum();
        let run = CacheRun {
            stages,
            scene,
            capture,
            obs,
            lights: lights.to_vec(),
            opts: opts.clone(),
            params,
            parts,
            part_paths: opts.photons.photons.div_ceil(parts),
            may_keep,
            query_bytes,
            engine,
        };
        let state = CacheState { radius: opts.photons.radius, kept_bytes: 0, lists_fit: true };
        Ok(PhotonCache { run, per_light, state, uploaded: None, coverage: None })
    }

    /// Brings every light's photon map up to the texel parameters `physical` (traced anew,
    /// re-weighted or in part re-traced), gathers it at the light's observations and hands each
    /// observation's coverage-corrected indirect light to `each`, a light at a time.
    pub fn gather(
        &mut self,
        physical: &[TexelParams],
        it: usize,
        st: &mut IterationStats,
        mut each: impl FnMut(Gathered),
    ) -> Result<()> {
        if self.run.engine == Engine::Cpu {
            return self.gather_on_host(physical, it, st, each);
        }
        let run = &self.run;
        let t = Instant::now();
        run.stages.gpu.queue.write_buffer(&run.params, 0, bytemuck::cast_slice(physical));
        st.transfer_s += t.elapsed().as_secs_f64();
        run.reweight_kept(&mut self.per_light, st)?;
        // Each light's observations in query order.
        let turns = run.obs.by_light(&self.per_light.iter().map(|q| q.light).collect::<Vec<_>>());
        for (li, turn) in turns.into_iter().enumerate() {
            crate::util::cancel::check()?;
            crate::util::memory::check("Method III")?;
            if self.uploaded != Some(li) {
                run.upload(&self.per_light[li], &turn, st);
                self.uploaded = Some(li);
            }
            let q = &mut self.per_light[li];
            let seed = run.opts.photons.seed.wrapping_add((it * run.lights.len() + li) as u32 * 7919);
            run.refresh(q, Pass { it, seed }, &mut self.state, st)?;
            if !matches!(q.kept, Kept::Nothing) {
                run.gather_kept(q, st)?;
            }
            if self.coverage.is_none() {
                let r = self.state.radius.expect("a map was traced");
                self.coverage = Some(run.coverage(r, st)?);
            }
            let coverage = self.coverage.as_deref().expect("coverage measured");
            let results = run.read_results(&self.per_light[li], st)?;
            hand_out(&turn, results.iter().flatten(), coverage, st, &mut each);
        }
        st.device_bytes = self.state.kept_bytes + run.query_bytes;
        Ok(())
    }

    /// The engine the maps are traced and gathered on (`Gpu` or `Cpu`).
    pub fn engine(&self) -> Engine {
        self.run.engine
    }

    /// [`Self::gather`] on the host: each light's map traced anew with `physical`, gathered at its
    /// observations and let go, a light at a time.
    fn gather_on_host(
        &mut self,
        physical: &[TexelParams],
        it: usize,
        st: &mut IterationStats,
        mut each: impl FnMut(Gathered),
    ) -> Result<()> {
        let run = &self.run;
        let turns = run.obs.by_light(&self.per_light.iter().map(|q| q.light).collect::<Vec<_>>());
        for ((li, q), turn) in self.per_light.iter().enumerate().zip(turns) {
            crate::util::cancel::check()?;
            crate::util::memory::check("Method III")?;
            let light = run.capture.desc.lights[q.light as usize].emitter();
            let mut popts = run.opts.photons.clone();
            popts.seed = run.opts.photons.seed.wrapping_add((it * run.lights.len() + li) as u32 * 7919);
            popts.radius = self.state.radius;
            let map = HostMap::trace(run.scene, &light, q.emission.as_ref(), physical, &popts);
            self.state.radius = Some(map.radius);
            st.trace_s += map.trace_s;
            st.grid_s += map.grid_s;
            st.paths_traced += map.emitted as u64;
            st.parts_traced += 1;
            st.photons_stored += map.stored();
            let t = Instant::now();
            let queries = viewed_queries(run.scene, run.obs, &turn);
            let results = map.gather(&queries, physical);
            st.gather_s += t.elapsed().as_secs_f64();
            if self.coverage.is_none() {
                self.coverage = Some(run.coverage(map.radius, st)?);
            }
            let coverage = self.coverage.as_deref().expect("coverage measured");
            hand_out(&turn, results.iter(), coverage, st, &mut each);
        }
        st.device_bytes = 0;
        Ok(())
    }
}

/// Corrects each of one light's gather `results` (in the order of its observations `turn`) by
/// its disc's `coverage` and hands it to `each`.
fn hand_out<'r>(
    turn: &[(u32, u32)],
    results: impl Iterator<Item = &'r GatherResult>,
    coverage: &[f32],
    st: &mut IterationStats,
    each: &mut impl FnMut(Gathered),
) {
    st.queries += turn.len() as u64;
    for (&(oi, texel), r) in turn.iter().zip(results) {
        let f = coverage[texel as usize];
        let e = Vec3::new(r.irradiance[0], r.irradiance[1], r.irradiance[2]) / f;
        let s = Vec3::new(r.specular[0], r.specular[1], r.specular[2]) / f;
        each(Gathered { obs: oi as usize, texel: texel as usize, e, s });
    }
}

impl CacheRun<'_> {
    /// Re-weights every kept map to the current parameters, all lights in one submit, and
    /// measures how noisy each part became.
    fn reweight_kept(&self, per_light: &mut [LightQueries], st: &mut IterationStats) -> Result<()> {
        let PhotonStages { gpu, tracer, .. } = self.stages;
        let t = Instant::now();
        let mut prepared: Vec<&PreparedReweight> = Vec::new();
        for q in per_light.iter() {
            match &q.kept {
                Kept::Nothing => {}
                Kept::Store(k) => {
                    prepared.push(&k.reweight);
                    st.photons_reweighted += k.store.parts.iter().map(|p| p.count as u64).sum::<u64>();
                }
                Kept::Parts(parts) => {
                    prepared.extend(parts.iter().map(|p| &p.reweight));
                    st.photons_reweighted += parts.iter().map(|p| p.map.stored).sum::<u64>();
                }
            }
        }
        if !prepared.is_empty() {
            let mut enc = gpu.encoder();
            tracer.record_prepared(gpu, &mut enc, &prepared);
            gpu.submit_wait(enc)?;
            // Every kept map's sums in one read-back.
            let reads: Vec<(&wgpu::Buffer, usize)> = per_light
                .iter()
                .flat_map(|q| match &q.kept {
                    Kept::Nothing => Vec::new(),
                    Kept::Store(k) => vec![k.store.sums_read()],
                    Kept::Parts(parts) => parts.iter().flat_map(|p| p.map.sums_reads()).collect(),
                })
                .collect();
            let mut sums = gpu.read_many::<[f32; 4]>(&reads)?.into_iter();
            for q in per_light.iter_mut() {
                match &mut q.kept {
                    Kept::Nothing => {}
                    Kept::Store(k) => k.ess = k.store.effective_sizes_from(&sums.next().unwrap_or_default()),
                    Kept::Parts(parts) => {
                        for p in parts.iter_mut() {
                            let part: Vec<[f32; 4]> =
                                sums.by_ref().take(p.map.chunks.len()).flatten().collect();
                            p.ess = relative_ess(effective_size_of(&part), p.map.traced_ess);
                        }
                    }
                }
                for e in q.kept.part_ess() {
                    st.effective_size = st.effective_size.min(e.0);
                }
            }
        }
        st.reweight_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Brings light `q`'s map up to date for `pass` (its parts traced, re-traced or kept as
    /// re-weighted), prepares the dispatches that gather it, and gathers a map that is not kept
    /// at once.
    fn refresh(
        &self,
        q: &mut LightQueries,
        pass: Pass,
        state: &mut CacheState,
        st: &mut IterationStats,
    ) -> Result<()> {
        let PhotonStages { gpu, gatherer, .. } = self.stages;
        let fresh = self.parts_to_trace(q);
        let mut traced: Vec<(usize, PhotonMap)> = Vec::new();
        for &p in &fresh {
            traced.push((p, self.trace_part(q, pass, p, &mut state.radius, st)?));
        }
        let once = self.update_kept(q, traced, pass, state, st)?;
        // The dispatches that gather the whole map at this light's observations.
        let t = Instant::now();
        if !fresh.is_empty() || q.gathers.is_empty() {
            q.gathers = self.prepare_gathers(q, &once);
        }
        st.gather_s += t.elapsed().as_secs_f64();
        st.photons_stored += match &q.kept {
            Kept::Store(k) => k.store.parts.iter().map(|p| p.count as u64).sum(),
            Kept::Parts(kept) => kept.iter().map(|p| p.map.stored).sum(),
            Kept::Nothing => once.iter().map(|m| m.stored).sum::<u64>(),
        };
        if matches!(q.kept, Kept::Nothing) {
            // A map traced for this iteration only is gathered at once and let go (lights
            // whose maps are not kept would otherwise all be held together).
            let t = Instant::now();
            let mut enc = gpu.encoder();
            record_gathers(gpu, gatherer, q, &mut enc, st);
            gpu.submit_wait(enc)?;
            q.gathers.clear();
            drop(once);
            st.gather_s += t.elapsed().as_secs_f64();
        }
        Ok(())
    }

    /// Which of light `q`'s parts to trace: all of them at first (or when its map is not kept),
    /// then the one whose re-weighting is noisiest (or the oldest, in turn).
    fn parts_to_trace(&self, q: &mut LightQueries) -> Vec<usize> {
        let state = q.kept.part_ess();
        if state.is_empty() {
            return (0..self.parts as usize).collect();
        }
        let worst = (0..state.len())
            .min_by(|&a, &b| state[a].0.total_cmp(&state[b].0).then(state[a].1.cmp(&state[b].1)));
        let oldest = (0..state.len()).min_by_key(|&p| state[p].1);
        match (self.opts.retrace_ess, worst, oldest) {
            (Some(limit), Some(w), _) => {
                // Re-trace at a rate that follows how far the noisiest part has fallen
                // (sigma-delta): its shortfall, (1 − ESS) / (1 − limit), accumulates, and a part
                // is re-traced whenever a whole one is owed. Work is then a continuous function
                // of the effective sample size: at the limit one part per iteration, halfway to
                // 1 every other iteration. (A plain threshold made it a step: an ESS settling
                // just above or below the limit, as another machine's last bits decide, gave no
                // re-tracing or one part every iteration.)
                if owes_retrace(&mut q.owed, state[w].0, limit) {
                    vec![w]
                } else {
                    Vec::new()
                }
            }
            (None, _, Some(o)) => vec![o],
            _ => Vec::new(),
        }
    }

    /// Traces part `p` of light `q`'s paths with the current parameters; the first trace fixes
    /// the gather radius.
    fn trace_part(
        &self,
        q: &LightQueries,
        pass: Pass,
        p: usize,
        radius: &mut Option<f32>,
        st: &mut IterationStats,
    ) -> Result<PhotonMap> {
        let PhotonStages { gpu, tracer, scene_gpu, .. } = self.stages;
        let light = self.capture.desc.lights[q.light as usize].emitter();
        let mut popts = self.opts.photons.clone();
        popts.seed = pass.seed;
        popts.radius = *radius;
        let first = p as u32 * self.part_paths;
        let map = tracer.trace_paths(
            GpuScene { gpu, scene: self.scene, scene_gpu },
            &self.params,
            (&light, q.emission.as_ref()),
            &popts,
            first..first + self.part_paths,
        )?;
        *radius = Some(map.radius);
        st.trace_s += map.trace_s;
        st.grid_s += map.grid_s;
        st.paths_traced += map.emitted as u64;
        st.parts_traced += 1;
        Ok(map)
    }

    /// Brings light `q`'s kept map up to date with its freshly traced parts, or keeps a new map
    /// within the memory budget; returns the maps not kept, to be gathered from once.
    fn update_kept(
        &self,
        q: &mut LightQueries,
        traced: Vec<(usize, PhotonMap)>,
        pass: Pass,
        state: &mut CacheState,
        st: &mut IterationStats,
    ) -> Result<Vec<PhotonMap>> {
        let PhotonStages { gpu, tracer, .. } = self.stages;
        let t = Instant::now();
        let traced_before = st.trace_s + st.grid_s;
        // `whole`: a new map of all parts, to keep if it fits.
        let whole: Option<Vec<PhotonMap>> = match &mut q.kept {
            Kept::Nothing => Some(traced.into_iter().map(|(_, m)| m).collect()),
            Kept::Parts(kept) => {
                for (p, map) in traced {
                    let reweight = tracer.prepare_reweight(gpu, &map, &self.params);
                    kept[p] = Part { map, reweight, traced_at: pass.it, ess: 1.0 };
                }
                None
            }
            Kept::Store(k) => {
                if k.update(&self.stages, &q.buffers, &traced, &self.params, pass.it)? {
                    None
                } else {
                    // A part outgrew its slots (or its lists a binding): a whole new trace.
                    log::info!("light {}: its photon store is laid out anew", q.light);
                    let mut maps = Vec::with_capacity(self.parts as usize);
                    for p in 0..self.parts as usize {
                        maps.push(self.trace_part(q, pass, p, &mut state.radius, st)?);
                    }
                    Some(maps)
                }
            }
        };
        let mut once: Vec<PhotonMap> = Vec::new();
        if let Some(maps) = whole {
            state.kept_bytes -= q.bytes;
            q.kept = Kept::Nothing;
            once = maps;
            if q.keep && self.may_keep {
                let budget = self.opts.keep_bytes.saturating_sub(state.kept_bytes);
                (q.kept, once) = keep_map(
                    &self.stages,
                    &q.buffers,
                    once,
                    &self.params,
                    pass.it,
                    budget,
                    &mut state.lists_fit,
                )?;
                if matches!(q.kept, Kept::Nothing) {
                    q.keep = false;
                    log::info!(
                        "light {}: its photon map does not fit the {} MiB budget; re-traced every iteration",
                        q.light,
                        self.opts.keep_bytes >> 20
                    );
                }
            }
            q.bytes = q.kept.device_bytes();
            state.kept_bytes += q.bytes;
        }
        // A store laid out anew was traced in here: that time is the tracing's.
        st.lists_s += t.elapsed().as_secs_f64() - (st.trace_s + st.grid_s - traced_before);
        Ok(once)
    }

    /// The dispatches that gather light `q`'s whole map (kept, or `once`) at its observations,
    /// per query buffer.
    fn prepare_gathers(&self, q: &LightQueries, once: &[PhotonMap]) -> Vec<Vec<PreparedGather>> {
        let PhotonStages { gpu, gatherer, .. } = self.stages;
        let params = &self.params;
        q.buffers
            .iter()
            .zip(&q.results)
            .enumerate()
            .map(|(bi, ((buf, count), out))| {
                let job = GatherJob { queries: buf, count: *count, params, results: out };
                match &q.kept {
                    Kept::Store(k) => gatherer.prepare_segments(gpu, &k.store, &k.lists[bi], &job),
                    Kept::Parts(kept) => {
                        let sources: Vec<_> = kept.iter().map(|p| (&p.map, None)).collect();
                        gatherer.prepare(gpu, &sources, &job)
                    }
                    Kept::Nothing => {
                        let sources: Vec<_> = once.iter().map(|m| (m, None)).collect();
                        gatherer.prepare(gpu, &sources, &job)
                    }
                }
            })
            .collect()
    }

    /// Writes light `q`'s gather queries into the shared query buffers, from its observations
    /// `turn`.
    fn upload(&self, q: &LightQueries, turn: &[(u32, u32)], st: &mut IterationStats) {
        let t = Instant::now();
        for ((buf, _), part) in q.buffers.iter().zip(turn.chunks(QUERIES_PER_BUFFER)) {
            let queries = viewed_queries(self.scene, self.obs, part);
            self.stages.gpu.queue.write_buffer(buf, 0, bytemuck::cast_slice(&queries));
        }
        st.transfer_s += t.elapsed().as_secs_f64();
    }

    /// Light `q`'s kept map gathered at its observations.
    fn gather_kept(&self, q: &LightQueries, st: &mut IterationStats) -> Result<()> {
        let PhotonStages { gpu, gatherer, .. } = self.stages;
        let t = Instant::now();
        let mut enc = gpu.encoder();
        record_gathers(gpu, gatherer, q, &mut enc, st);
        gpu.submit_wait(enc)?;
        st.gather_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Per texel, the coverage of its gather disc of `radius`, for every covered texel that an
    /// observation under one of the lights names (1 elsewhere), a batch of texels at a time.
    fn coverage(&self, radius: f32, st: &mut IterationStats) -> Result<Vec<f32>> {
        let PhotonStages { gpu, rays, scene_gpu, .. } = self.stages;
        let t = Instant::now();
        let n = self.scene.atlas.texels.len();
        let lights: Vec<u32> = self.lights.iter().map(|&l| l as u32).collect();
        let texels: Vec<u32> = (0..n as u32)
            .filter(|&t| {
                self.scene.atlas.texels[t as usize].is_some()
                    && self.obs.of(t as usize).iter().any(|o| lights.contains(&o.light))
            })
            .collect();
        let mut coverage = vec![1.0; n];
        for batch in texels.chunks(QUERIES_PER_BUFFER) {
            // The texels' points as queries (only their position and normal matter to the rays).
            let queries: Vec<GatherQuery> = batch.iter().map(|&t| query_at(self.scene, t)).collect();
            let measured = disc_coverage(gpu, rays, self.scene, scene_gpu, &queries, radius)?;
            for (&t, f) in batch.iter().zip(measured) {
                coverage[t as usize] = f;
            }
        }
        st.coverage_s += t.elapsed().as_secs_f64();
        Ok(coverage)
    }

    /// Reads light `q`'s gather results back, per query buffer.
    fn read_results(&self, q: &LightQueries, st: &mut IterationStats) -> Result<Vec<Vec<GatherResult>>> {
        let t = Instant::now();
        let pending: Vec<_> =
            q.results.iter().zip(&q.buffers).map(|(out, (_, n))| (out, *n as usize)).collect();
        let results = self.stages.gpu.read_many::<GatherResult>(&pending)?;
        st.transfer_s += t.elapsed().as_secs_f64();
        Ok(results)
    }
}

/// The re-tracing policy for one light: adds the noisiest part's shortfall, (1 − `ess`) / (1 −
/// `limit`), to `owed`, and says whether a part is re-traced now (a whole one owed; at most one
/// per iteration, and at most one more owed after it).
pub fn owes_retrace(owed: &mut f64, ess: f64, limit: f32) -> bool {
    *owed += ((1.0 - ess) / (1.0 - limit as f64).max(1e-6)).max(0.0);
    if *owed >= 1.0 {
        *owed = (*owed - 1.0).min(1.0);
        return true;
    }
    false
}

/// The gather queries of one light's observations, and its photon map.
struct LightQueries {
    light: u32,
    /// Where its paths start on the surface (`None`: at the lamp).
    emission: Option<EmissionTable>,
    /// Parts of re-tracing owed (see `CacheRun::parts_to_trace`).
    owed: f64,
    /// Its observations: one query each (uploaded from the observations when the light's turn
    /// comes: 48 bytes an observation).
    count: usize,
    /// The shared query buffers, with how many of this light's queries each holds.
    buffers: Vec<(wgpu::Buffer, u32)>,
    /// The photon map as kept between iterations.
    kept: Kept,
    /// Whether the map may be kept (false once it did not fit the memory budget).
    keep: bool,
    /// Device bytes its kept map holds.
    bytes: u64,
    /// Per query buffer: the shared gather results, and the gather's dispatches (bound again
    /// when a part is re-traced).
    results: Vec<wgpu::Buffer>,
    gathers: Vec<Vec<PreparedGather>>,
}

impl LightQueries {
    /// Light `l`'s gather queries, one per observation under it, in buffers of at most
    /// [`QUERIES_PER_BUFFER`] (given by the cache).
    fn new(
        stages: &PhotonStages,
        scene: &Scene,
        capture: &Capture,
        obs: &Observations,
        l: usize,
        opts: &PhotonMethodOptions,
    ) -> Result<LightQueries> {
        let count = obs.of_light(l as u32).count();
        let emission = if opts.from_surface {
            let light = capture.desc.lights[l].emitter();
            EmissionTable::traced(stages.gpu, stages.rays, scene, stages.scene_gpu, &light)?
        } else {
            None
        };
        Ok(LightQueries {
            light: l as u32,
            emission,
            owed: 0.0,
            count,
            buffers: Vec::new(),
            kept: Kept::Nothing,
            keep: true,
            bytes: 0,
            results: Vec::new(),
            gathers: Vec::new(),
        })
    }
}

/// How a light's photon map is kept between iterations.
enum Kept {
    /// Not (before the first trace, or re-traced every iteration).
    Nothing,
    /// In one store, gathered from its parts' disc lists: one dispatch each to re-weight and to
    /// gather.
    Store(Box<KeptStore>),
    /// As separate part maps gathered from their grids (where the store or its lists would not
    /// fit).
    Parts(Vec<Part>),
}

/// A light's map kept in a store.
struct KeptStore {
    store: PhotonStore,
    /// Per query buffer.
    lists: Vec<SegmentLists>,
    reweight: PreparedReweight,
    /// Per part: the iteration it was traced at, and its latest effective sample size.
    traced_at: Vec<usize>,
    ess: Vec<f64>,
}

impl KeptStore {
    fn device_bytes(&self) -> u64 {
        self.store.device_bytes() + self.lists.iter().map(SegmentLists::device_bytes).sum::<u64>()
    }
}

/// One part of a light's photon map, kept on its own.
struct Part {
    map: PhotonMap,
    /// Its re-weighting's dispatches.
    reweight: PreparedReweight,
    /// Iteration it was traced at.
    traced_at: usize,
    /// Effective sample size of its latest re-weighting.
    ess: f64,
}

impl Kept {
    /// Per kept part: its latest effective sample size and the iteration it was traced at
    /// (empty when nothing is kept).
    fn part_ess(&self) -> Vec<(f64, usize)> {
        match self {
            Kept::Nothing => Vec::new(),
            Kept::Store(k) => k.ess.iter().copied().zip(k.traced_at.iter().copied()).collect(),
            Kept::Parts(parts) => parts.iter().map(|p| (p.ess, p.traced_at)).collect(),
        }
    }

    fn device_bytes(&self) -> u64 {
        match self {
            Kept::Nothing => 0,
            Kept::Store(k) => k.device_bytes(),
            Kept::Parts(parts) => parts.iter().map(|p| p.map.device_bytes()).sum(),
        }
    }
}

impl KeptStore {
    /// Puts the re-traced parts `traced` into the store and their disc lists into the lists;
    /// false when a part no longer fits its slots (or the lists a binding).
    fn update(
        &mut self,
        stages: &PhotonStages,
        buffers: &[(wgpu::Buffer, u32)],
        traced: &[(usize, PhotonMap)],
        params: &wgpu::Buffer,
        it: usize,
    ) -> Result<bool> {
        let PhotonStages { gpu, placer, gatherer, .. } = *stages;
        for (p, map) in traced {
            if !self.store.replace(gpu, placer, *p, map)? {
                return Ok(false);
            }
            for (bi, (buf, count)) in buffers.iter().enumerate() {
                let base = Some(self.store.parts[*p].base);
                let fresh = gatherer.build_lists(gpu, map, buf, *count, params, base)?;
                match self.lists[bi].replace(gpu, *p, &fresh)? {
                    Some(l) => self.lists[bi] = l,
                    None => return Ok(false),
                }
            }
            self.traced_at[*p] = it;
            self.ess[*p] = 1.0;
        }
        Ok(true)
    }
}

/// Keeps a light's freshly traced parts `maps` within `budget` device bytes: in a store with
/// disc lists, else (where those do not fit) as part maps gathered from their grids, else not at
/// all; the maps not kept come back, to be gathered from once. `lists_fit` turns false when a
/// light's lists do not fit, so that later lights (of like size) do not build them in vain.
fn keep_map(
    stages: &PhotonStages,
    buffers: &[(wgpu::Buffer, u32)],
    maps: Vec<PhotonMap>,
    params: &wgpu::Buffer,
    it: usize,
    budget: u64,
    lists_fit: &mut bool,
) -> Result<(Kept, Vec<PhotonMap>)> {
    let PhotonStages { gpu, tracer, gatherer, placer, .. } = *stages;
    let store = if *lists_fit { PhotonStore::new(gpu, placer, &maps)? } else { None };
    if let Some(store) = store.filter(|s| s.device_bytes() <= budget) {
        let mut lists = Vec::with_capacity(buffers.len());
        for (buf, count) in buffers {
            let per_part: Vec<MapLists> = maps
                .iter()
                .zip(&store.parts)
                .map(|(m, p)| gatherer.build_lists(gpu, m, buf, *count, params, Some(p.base)))
                .collect::<Result<_>>()?;
            log::debug!(
                "{} disc entries for {count} queries",
                per_part.iter().flatten().flatten().map(|l| l.len).sum::<u64>()
            );
            match SegmentLists::new(gpu, &per_part, *count)? {
                Some(l) => lists.push(l),
                None => break,
            }
        }
        if lists.len() == buffers.len() {
            let reweight = store.prepare_reweight(gpu, tracer, params);
            let n = maps.len();
            let kept = KeptStore { store, lists, reweight, traced_at: vec![it; n], ess: vec![1.0; n] };
            if kept.device_bytes() <= budget {
                return Ok((Kept::Store(Box::new(kept)), Vec::new()));
            }
        }
        *lists_fit = false;
    }
    if maps.iter().map(PhotonMap::device_bytes).sum::<u64>() <= budget {
        let parts = maps
            .into_iter()
            .map(|map| {
                let reweight = tracer.prepare_reweight(gpu, &map, params);
                Part { map, reweight, traced_at: it, ess: 1.0 }
            })
            .collect();
        return Ok((Kept::Parts(parts), Vec::new()));
    }
    Ok((Kept::Nothing, maps))
}

const QUERIES_PER_BUFFER: usize = 1 << 20;

/// The point of texel `t` as a gather query (its position and normal: what disc coverage reads).
fn query_at(scene: &Scene, t: u32) -> GatherQuery {
    let x = scene.atlas.texels[t as usize].expect("a query's texel is covered");
    GatherQuery { pos: x.pos.into(), texel: t, normal: x.normal.into(), ..Default::default() }
}

/// The gather queries of observations `turn` (observation index, texel): each texel's point
/// seen from its observation's camera.
fn viewed_queries(scene: &Scene, obs: &Observations, turn: &[(u32, u32)]) -> Vec<GatherQuery> {
    turn.par_iter()
        .map(|&(oi, t)| GatherQuery { wo: obs.obs[oi as usize].wo.into(), ..query_at(scene, t) })
        .collect()
}

/// Records the gathers of light `q`'s prepared dispatches into `enc`.
fn record_gathers(
    gpu: &GpuContext,
    gatherer: &Gatherer,
    q: &LightQueries,
    enc: &mut wgpu::CommandEncoder,
    st: &mut IterationStats,
) {
    for ((gathers, out), (_, count)) in q.gathers.iter().zip(&q.results).zip(&q.buffers) {
        if gathers.is_empty() {
            enc.clear_buffer(out, 0, None);
        }
        gatherer.record_prepared(gpu, enc, gathers);
        st.list_queries += gathers.iter().all(PreparedGather::from_lists) as u64 * *count as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::owes_retrace;

    fn retraced(ess: f64, iterations: usize) -> usize {
        let mut owed = 0.0;
        (0..iterations).filter(|_| owes_retrace(&mut owed, ess, 0.9)).count()
    }

    #[test]
    fn the_retrace_rate_follows_the_shortfall() {
        assert_eq!(retraced(1.0, 100), 0);
        assert!((99..=100).contains(&retraced(0.9, 100)), "one part per iteration at the limit");
        assert_eq!(retraced(0.5, 100), 100, "at most one part per iteration");
        assert!((49..=51).contains(&retraced(0.95, 100)), "every other iteration halfway to 1");
        // Continuous: an ESS just above or just below the limit does about the same work.
        let (above, below) = (retraced(0.9001, 1000), retraced(0.8999, 1000));
        assert!(above.abs_diff(below) <= 2, "{above} vs {below}");
    }
}
