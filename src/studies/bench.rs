//! `gpu-reflect bench`: the kernels (ray throughput on a ≥50k-triangle mesh, one photon pass on
//! the glossy fold) and the paper-scale workload (Method III on a concave, non-uniform scene),
//! with a breakdown per stage, timed on the adapter in use.

use crate::capture::Capture;
use crate::cpu::common::{pcg, rand};
use crate::error::{Error, Result};
use crate::gpu::emit::EmissionTable;
use crate::gpu::gather::Gatherer;
use crate::gpu::photons::{PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::GpuContext;
use crate::gpu::GpuScene;
use crate::inverse::estimate::{self, EstimateOptions, LightChoice};
use crate::inverse::methods::indirect::photon::PhotonMethodOptions;
use crate::inverse::methods::IterationStats;
use crate::inverse::methods::Status;
use crate::inverse::observe::Geometry;
use crate::inverse::plan::{self, PlanOptions};
use crate::model::layout::GpuRay;
use crate::model::maps::ParamMaps;
use crate::scene::Scene;
use crate::truth::compare::{param_errors, ParamErrors};
use crate::truth::synth::{self, SynthOptions};
use glam::Vec3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::path::PathBuf;
use std::time::Instant;

/// Measured kernel figures.
#[derive(Debug, Serialize)]
pub struct KernelReport {
    /// Adapter description.
    pub adapter: String,
    /// Triangles of the ray-test mesh.
    pub triangles: usize,
    /// Rays traced.
    pub rays: u32,
    /// Incoherent closest-hit rays per second (upload, trace, read-back included).
    pub rays_per_s: f64,
    /// Photon paths emitted in the photon pass.
    pub photons: u32,
    /// Photons stored.
    pub stored: u64,
    /// Chunks the pass was traced in.
    pub chunks: usize,
    /// Seconds to trace the photons and build their grids.
    pub trace_and_grid_s: f64,
    /// Seconds to gather at every texel.
    pub gather_s: f64,
    /// Texels gathered.
    pub texels: usize,
    /// Photon paths per second over the whole pass.
    pub photons_per_s: f64,
    /// The same rays through the same BVH on the CPU (`Bvh::trace_rays`, rayon on every core):
    /// the machine's own yardstick, so that a ratio means the same on every machine.
    pub cpu_rays_per_s: f64,
    /// Rays whose closest triangle differs between the adapter and the CPU reference.
    pub rays_disagreeing: usize,
    /// The same photon paths traced on the CPU (`cpu::trace_photons`, rayon on every core),
    /// without the grid.
    pub cpu_photons_per_s: f64,
    /// Photons the CPU reference stored (the adapter's count is `stored`).
    pub cpu_stored: u64,
    /// Photon paths per second of the adapter's tracing alone (the pass above without its grids).
    pub trace_photons_per_s: f64,
    /// The same light's paths started on the surface (`gpu::emit`): the adapter's tracing
    /// alone, in lamp paths per second (the surface paths that stand for `photons` lamp paths,
    /// each carrying a lamp path's power, over the time to trace them).
    pub surface_photons_per_s: f64,
    /// Surface paths traced for the `photons` lamp paths.
    pub surface_paths: u32,
    /// Photons they stored.
    pub surface_stored: u64,
    /// The same surface-started paths on the CPU reference: paths per second.
    pub cpu_surface_photons_per_s: f64,
    /// Photons the CPU reference stored from them.
    pub cpu_surface_stored: u64,
    /// Seconds to build the light's emission table (its texels' shadow rays included).
    pub emission_table_s: f64,
    /// Threads the CPU references ran on.
    pub cpu_threads: usize,
}

impl std::fmt::Display for KernelReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(
            f,
            "rays:    {:.2} M incoherent rays/s ({} rays, {} triangles)",
            self.rays_per_s / 1e6,
            self.rays,
            self.triangles
        )?;
        writeln!(
            f,
            "photons: {} paths → {} stored in {} chunks; trace + grid {:.2} s, gather at {} texels {:.2} s; {:.2} M paths/s",
            self.photons,
            self.stored,
            self.chunks,
            self.trace_and_grid_s,
            self.texels,
            self.gather_s,
            self.photons_per_s / 1e6
        )?;
        writeln!(
            f,
            "CPU reference on {} threads (rayon, the same BVH and rays): {:.2} M rays/s, so the adapter runs at {:.2}× it; {} of {} closest hits differ",
            self.cpu_threads,
            self.cpu_rays_per_s / 1e6,
            self.rays_per_s / self.cpu_rays_per_s,
            self.rays_disagreeing,
            self.rays
        )?;
        writeln!(
            f,
            "CPU reference, the same photon paths: {:.2} M paths/s ({} stored); the adapter's tracing alone {:.2} M paths/s, {:.2}× it",
            self.cpu_photons_per_s / 1e6,
            self.cpu_stored,
            self.trace_photons_per_s / 1e6,
            self.trace_photons_per_s / self.cpu_photons_per_s
        )?;
        writeln!(
            f,
            "the same light's paths started on the surface ({} surface paths carry the power of the {} lamp paths; emission table {:.2} s): {:.2} M lamp paths/s ({} stored), CPU reference {:.2} M lamp paths/s ({} stored), {:.2}× it; {:.2}× the paths from the lamp",
            self.surface_paths,
            self.photons,
            self.emission_table_s,
            self.surface_photons_per_s / 1e6,
            self.surface_stored,
            self.cpu_surface_photons_per_s / 1e6,
            self.cpu_surface_stored,
            self.surface_photons_per_s / self.cpu_surface_photons_per_s,
            self.surface_photons_per_s / self.trace_photons_per_s
        )
    }
}

/// Runs the kernel benchmark.
pub fn kernels(gpu: &GpuContext, photons: u32, rays: u32) -> Result<KernelReport> {
    // Rays: random chords through a 51k-triangle closed sphere (incoherent by construction).
    let sphere = Scene::new(synth::sphere_inside(0.5, 160, 160), 64, 64);
    let sphere_gpu = SceneGpu::new(gpu, &sphere)?;
    let mut s = pcg(1);
    let mut pt = || Vec3::new(rand(&mut s), rand(&mut s), rand(&mut s)) * 0.8 - 0.4;
    let batch: Vec<GpuRay> = (0..rays)
        .map(|_| {
            let (o, t) = (pt(), pt());
            GpuRay { origin: o.into(), tmax: 1e30, dir: (t - o).normalize().into(), _pad: 0 }
        })
        .collect();
    let tracer = RayTracer::new(gpu)?;
    tracer.trace_on_adapter(gpu, &sphere_gpu, &batch[..batch.len().min(1000)])?; // warm-up
    let t = Instant::now();
    let hits = tracer.trace_on_adapter(gpu, &sphere_gpu, &batch)?;
    let rays_per_s = rays as f64 / t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cpu_hits = sphere.bvh.trace_rays(&batch);
    let cpu_rays_per_s = rays as f64 / t.elapsed().as_secs_f64();
    let rays_disagreeing = hits.iter().zip(&cpu_hits).filter(|(a, b)| a.tri != b.tri).count();

    // Photons: the glossy fold at 256×256 texels.
    let fold = Scene::new(synth::fold(0.2, 32, 256), 256, 256);
    let fold_gpu = SceneGpu::new(gpu, &fold)?;
    let maps = ParamMaps::uniform(256, 256, [0.7, 0.6, 0.5], 0.15, 0.15);
    let params = gpu.storage("params", &maps.texels)?;
    let photon_tracer = PhotonTracer::new(gpu)?;
    let gatherer = Gatherer::new(gpu)?;
    let opts = PhotonOptions { photons, seed: 1, ..Default::default() };
    let light = crate::capture::Emitter::Point { position: Vec3::new(0.15, 0.1, 0.35), intensity: Vec3::ONE };
    let t = Instant::now();
    let map = photon_tracer.trace(gpu, &fold, &fold_gpu, &params, &light, &opts)?;
    let trace_and_grid_s = t.elapsed().as_secs_f64();
    let queries = fold.texel_queries();
    let qbuf = gpu.storage("queries", &queries)?;
    let t = Instant::now();
    gatherer.gather(gpu, &map, &qbuf, queries.len() as u32, &params)?;
    let gather_s = t.elapsed().as_secs_f64();
    let trace_photons_per_s = photons as f64 / map.trace_s;
    let (cpu_photons_per_s, cpu_stored) = cpu_photon_pass(&fold, &maps, &light, None, &opts);
    let t = Instant::now();
    let emission = EmissionTable::traced(gpu, &tracer, &fold, &fold_gpu, &light)?
        .ok_or_else(|| Error::Gpu("the benchmark light reaches no surface".into()))?;
    let emission_table_s = t.elapsed().as_secs_f64();
    let surface = photon_tracer.trace_paths(
        GpuScene { gpu, scene: &fold, scene_gpu: &fold_gpu },
        &params,
        (&light, Some(&emission)),
        &opts,
        0..photons,
    )?;
    let (cpu_surface_photons_per_s, cpu_surface_stored) =
        cpu_photon_pass(&fold, &maps, &light, Some(&emission), &opts);
    Ok(KernelReport {
        adapter: gpu.describe(),
        triangles: sphere.mesh.triangles.len(),
        rays,
        rays_per_s,
        photons,
        stored: map.stored,
        chunks: map.chunks.len(),
        trace_and_grid_s,
        gather_s,
        texels: fold.atlas.covered(),
        photons_per_s: photons as f64 / (trace_and_grid_s + gather_s),
        cpu_rays_per_s,
        rays_disagreeing,
        cpu_photons_per_s,
        cpu_stored,
        trace_photons_per_s,
        surface_photons_per_s: photons as f64 / surface.trace_s,
        surface_paths: surface.emitted,
        surface_stored: surface.stored,
        cpu_surface_photons_per_s,
        cpu_surface_stored,
        emission_table_s,
        cpu_threads: rayon::current_num_threads(),
    })
}

/// The photon pass of [`kernels`] on the CPU reference, in blocks of paths traced in parallel
/// (a path's random numbers depend only on its index, so the paths are the adapter's): lamp
/// paths (or the surface paths that stand for them) per second, and photons stored.
fn cpu_photon_pass(
    scene: &Scene,
    maps: &ParamMaps,
    light: &crate::capture::Emitter,
    emission: Option<&EmissionTable>,
    opts: &PhotonOptions,
) -> (f64, u64) {
    let words = emission.map_or(&[][..], |e| &e.words);
    let lamp_paths = opts.photons;
    // From the surface: the paths that stand for the lamp's (`EmissionTable::paths`).
    let opts =
        &PhotonOptions { photons: emission.map_or(opts.photons, |e| e.paths(opts.photons)), ..opts.clone() };
    use rayon::prelude::*;
    const BLOCK: u32 = 4096;
    let t = Instant::now();
    let stored: usize = (0..opts.photons.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let first = b * BLOCK;
            let count = BLOCK.min(opts.photons - first);
            let p = crate::gpu::photons::photon_params(scene, light, emission, opts, first, count, u32::MAX);
            crate::cpu::trace_photons::trace_photons(&scene.bvh, &maps.texels, &p, words).0.len()
        })
        .sum();
    (lamp_paths as f64 / t.elapsed().as_secs_f64(), stored as u64)
}

/// The workload of `bench` (defaults: the paper's scale).
#[derive(Clone, Debug)]
pub struct WorkloadOptions {
    /// Built-in scene (concave and non-uniform: `pig` or `duck`).
    pub scene: String,
    /// Texels per side.
    pub size: u32,
    /// Lights selected by the planner.
    pub lights: usize,
    /// Photon paths per light and pass.
    pub photons: u32,
    /// Method III iterations.
    pub iterations: usize,
    /// Parts of each light's photon map (1: re-trace everything every iteration).
    pub parts: u32,
    /// Re-trace a part when its re-weighting's effective sample size is below this (`None`: one
    /// part every iteration).
    pub retrace_ess: Option<f32>,
    /// Least weight of a new gather in the running average of the optimised run.
    pub min_weight: f32,
    /// Also run the unoptimised path (`parts` = 1, latest map only) on the same capture.
    pub baseline: bool,
    /// Image side in pixels and path-tracing samples of the synthetic capture.
    pub image: u32,
    /// Samples per pixel of the synthetic capture.
    pub spp: u32,
    /// Seed of the synthetic capture's noise (another seed draws the images' Monte Carlo noise
    /// anew).
    pub synth_seed: u64,
    /// Seed of the ±1-ulp nudges of every pixel (0: none; [`SynthOptions::perturb`]).
    pub perturb: u64,
    /// Method III's stopping window (0: all iterations).
    pub stop_window: usize,
    /// Start the optimised run's photon paths on the surface (the baseline's start at the
    /// lamp).
    pub from_surface: bool,
}

impl Default for WorkloadOptions {
    fn default() -> Self {
        WorkloadOptions {
            scene: "pig".into(),
            size: 256,
            lights: 10,
            photons: 2_000_000,
            iterations: 50,
            parts: 8,
            retrace_ess: Some(0.9),
            min_weight: PhotonMethodOptions::default().min_weight,
            baseline: false,
            image: 256,
            spp: 16,
            synth_seed: 11,
            perturb: 0,
            stop_window: PhotonMethodOptions::default().stop_window,
            from_surface: true,
        }
    }
}

/// How a run re-traces its photon maps, in words.
fn retrace_label(parts: u32, retrace_ess: Option<f32>) -> String {
    match (parts, retrace_ess) {
        (1, None) => "every iteration".into(),
        (_, None) => "one part per iteration".into(),
        (_, Some(e)) => format!("when the effective sample size is below {e}"),
    }
}

/// Plans `max_lights` of the built-in `scene`'s candidate lights on its geometry alone (at 64²
/// texels, in `plan_dir`), adds up to `material_lights` lights for its materials (chosen as
/// `estimate` chooses them, from the true ρd where `estimate` has Method I's), then synthesises
/// only their shots into `dir` with `synth`; returns the lights, the planned ones first. (A
/// capture of every candidate would path-trace hundreds of shots the estimate never reads.)
pub fn planned_capture(
    gpu: &GpuContext,
    scene: &str,
    (plan_dir, dir): (&Path, &Path),
    synth: &SynthOptions,
    (max_lights, material_lights): (usize, usize),
    mut progress: impl FnMut(&str),
) -> Result<Vec<usize>> {
    std::fs::create_dir_all(plan_dir).map_err(|e| Error::io(plan_dir, e))?;
    let plan_synth = SynthOptions { size: 64, plan_only: true, ..Default::default() };
    synth::write_capture(scene, plan_dir, &plan_synth, |_, _| {})?;
    let capture = Capture::load(plan_dir)?;
    let geometry = estimate::load_scene(&capture)?;
    let candidates = estimate::shot_lights(&capture);
    progress(&format!("planning {max_lights} of {} candidate lights on the geometry", candidates.len()));
    let tracer = RayTracer::new(gpu)?;
    let scene_gpu = SceneGpu::new(gpu, &geometry)?;
    let geo = Geometry::build(gpu, &tracer, &geometry, &scene_gpu, &capture, &candidates)?;
    let popts = PlanOptions { max_lights, min_gain: 0.0, ..Default::default() };
    let plan = plan::plan(&geometry, &capture, &geo, &candidates, &popts);
    let mut lights = plan.lights.clone();
    if material_lights > 0 {
        let truth = crate::model::maps::ParamMaps::truth_of(&capture)?
            .ok_or_else(|| Error::invalid(plan_dir, "the plan-only capture has no truth maps"))?;
        let rho_d: Vec<Option<[f32; 3]>> =
            plan.seen.iter().zip(&truth.texels).map(|(seen, t)| seen.then_some(t.rho_d)).collect();
        lights.extend(plan::materials::for_materials(&plan, &rho_d, material_lights).lights);
    }
    drop((geo, scene_gpu, geometry));
    // The capture: only the planned lights' shots are photographed.
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    progress(&format!(
        "synthesising {} lights' shots at {}² texels ({} px, {} spp)",
        lights.len(),
        synth.size,
        synth.image,
        synth.spp
    ));
    let synth = SynthOptions { lights: Some(lights.clone()), ..synth.clone() };
    synth::write_capture(scene, dir, &synth, |_, _| {})?;
    Ok(lights)
}

/// One timed run of the estimate.
#[derive(Debug, Serialize)]
pub struct WorkloadRun {
    /// Parts per photon map (1: every path re-traced every iteration).
    pub parts: u32,
    /// Effective sample size below which a part is re-traced (`None`: one part per iteration).
    pub retrace_ess: Option<f32>,
    /// Least weight of a new gather in the running average (1: the latest map only, as the
    /// paper).
    pub min_weight: f32,
    /// Seconds per stage: visibility, observations, Methods I and II, and within Method III
    /// photon tracing, grid build, re-weighting, gathering, transfers, coverage, host fitting.
    pub stages: BTreeMap<String, f64>,
    /// Wall time of the whole estimate, seconds.
    pub total_s: f64,
    /// Photon paths traced, all iterations and lights.
    pub paths_traced: u64,
    /// Traced photon paths per second of tracing.
    pub paths_per_s: f64,
    /// Photons re-weighted per second of re-weighting.
    pub reweighted_per_s: f64,
    /// Gather queries per second of gathering.
    pub queries_per_s: f64,
    /// Stage-(b) simplex fits per second of host fitting (which also holds stage (a), the
    /// fills and the residual).
    pub fits_per_s: f64,
    /// Most device bytes held by kept photon maps and gather queries.
    pub device_bytes: u64,
    /// Errors against the truth over the texels every run fully estimated.
    pub errors: ParamErrors,
    /// Errors against the truth over the texels every run measured ρd at (fully estimated or
    /// diffuse only; ρs and α there are partly the materials').
    pub errors_measured: ParamErrors,
    /// Residual of the kept iteration.
    pub residual: f64,
    /// Why Method III stopped.
    pub stopped: Option<crate::inverse::methods::Stop>,
    /// The decisions it took, per iteration.
    pub decisions: Decisions,
}

/// Decisions by threshold that Method III took, per iteration: a run that takes other
/// decisions on another machine does other work.
#[derive(Debug, Default, Serialize)]
pub struct Decisions {
    /// Photon-map parts re-traced (over all lights).
    pub parts_retraced: Vec<u64>,
    /// Fully estimated texels that kept their own lobe against their material's.
    pub own_lobes: Vec<u64>,
    /// Materials that borrowed another's lobe.
    pub borrowing_materials: Vec<u64>,
    /// Texels whose status changed.
    pub status_changes: Vec<u64>,
}

/// What the workload benchmark measured.
#[derive(Debug, Serialize)]
pub struct WorkloadReport {
    /// Adapter.
    pub adapter: String,
    /// Scene, texels, lights, photons and iterations as run.
    pub scene: String,
    /// Texels per side.
    pub size: u32,
    /// Lights used (chosen by the planner).
    pub lights: Vec<usize>,
    /// Photon paths per light and pass.
    pub photons: u32,
    /// Iterations.
    pub iterations: usize,
    /// Observations.
    pub observations: usize,
    /// Seconds to plan and synthesise the capture (not part of the estimate).
    pub setup_s: f64,
    /// The optimised run, then the baseline when asked for.
    pub runs: Vec<WorkloadRun>,
    /// Peak resident memory of the process (bytes), when the OS reports it.
    pub host_peak_bytes: Option<u64>,
}

impl std::fmt::Display for WorkloadReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(
            f,
            "workload: {}, {}² texels, lights {:?}, {} photon paths per light and pass, {} iterations, {} observations",
            self.scene, self.size, self.lights, self.photons, self.iterations, self.observations
        )?;
        for r in &self.runs {
            let label = match (r.parts, r.retrace_ess, r.min_weight) {
                (1, None, w) if w >= 1.0 => "baseline, the paper's brute force (every path from the lamp, re-traced every iteration, latest map only)".to_string(),
                (p, e, w) => format!("{p} part(s) per map, re-traced {}, running average ≥ {w}", retrace_label(p, e)),
            };
            writeln!(f, "{label}: {:.1} s", r.total_s)?;
            for (k, v) in &r.stages {
                writeln!(f, "  {k:<24} {v:>8.2} s")?;
            }
            writeln!(
                f,
                "  {:.2} M paths/s traced ({} paths), {:.1} M photons/s re-weighted, {:.2} M queries/s gathered, {:.0} fits/s",
                r.paths_per_s / 1e6,
                r.paths_traced,
                r.reweighted_per_s / 1e6,
                r.queries_per_s / 1e6,
                r.fits_per_s
            )?;
            writeln!(
                f,
                "  device memory (photon maps + queries): {:.0} MiB; residual {:.3}%",
                r.device_bytes as f64 / (1 << 20) as f64,
                r.residual * 100.0
            )?;
            if let Some(s) = &r.stopped {
                writeln!(f, "  {}", s.describe())?;
            }
            let d = &r.decisions;
            writeln!(
                f,
                "  decisions per iteration: parts re-traced {:?}; texels keeping their own lobe {:?}; materials borrowing {:?}; status changes {:?}",
                d.parts_retraced, d.own_lobes, d.borrowing_materials, d.status_changes
            )?;
            writeln!(
                f,
                "  errors over {} texels: ρd RMSE {:.4}, ρs median rel {:.1}%, α median rel {:.1}%",
                r.errors.texels,
                r.errors.diffuse.rmse,
                r.errors.specular.median_rel * 100.0,
                r.errors.roughness.median_rel * 100.0
            )?;
            writeln!(
                f,
                "  errors over {} texels with ρd measured: ρd RMSE {:.4}, ρs MAE {:.4}, α MAE {:.4}",
                r.errors_measured.texels,
                r.errors_measured.diffuse.rmse,
                r.errors_measured.specular.mae,
                r.errors_measured.roughness.mae
            )?;
        }
        if let Some(b) = self.host_peak_bytes {
            writeln!(f, "host peak resident memory: {:.0} MiB", b as f64 / (1 << 20) as f64)?;
        }
        Ok(())
    }
}

/// A scratch folder removed when dropped.
struct ScratchDir(PathBuf);

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Plans `opts.lights` lights on the scene's geometry, synthesises their shots, and times the
/// estimate (and the baseline when asked). `progress` gets one line per step.
pub fn workload(
    gpu: &GpuContext,
    opts: &WorkloadOptions,
    mut progress: impl FnMut(&str),
) -> Result<WorkloadReport> {
    let t0 = Instant::now();
    let root = ScratchDir(std::env::temp_dir().join(format!("gpu-reflect-bench-{}", std::process::id())));
    let _ = std::fs::remove_dir_all(&root.0);
    let dir = root.0.join("capture");
    let synth_opts = SynthOptions {
        size: opts.size,
        image: opts.image,
        spp: opts.spp,
        noise: 0.005,
        seed: opts.synth_seed,
        perturb: opts.perturb,
        ..Default::default()
    };
    let plan_dir = root.0.join("plan");
    let lights =
        planned_capture(gpu, &opts.scene, (&plan_dir, &dir), &synth_opts, (opts.lights, 0), &mut progress)?;
    let capture = Capture::load(&dir)?;
    let scene = estimate::load_scene(&capture)?;
    let truth = ParamMaps::load(&dir.join("truth"), opts.size, opts.size)?;
    let setup_s = t0.elapsed().as_secs_f64();
    // The optimised path, then the paper's brute force: every path traced from the lamp and
    // re-traced every iteration, only the latest map used.
    let mut variants = vec![(opts.parts.max(1), opts.retrace_ess, opts.min_weight)];
    if opts.baseline {
        variants.push((1, None, 1.0));
    }
    let brute_force =
        |(parts, retrace, w): (u32, Option<f32>, f32)| parts == 1 && retrace.is_none() && w >= 1.0;
    let mut outcomes = Vec::new();
    for &(parts, retrace_ess, min_weight) in &variants {
        progress(&format!(
            "estimating with {parts} part(s) per photon map, re-traced {}, running-average weight ≥ {min_weight}",
            retrace_label(parts, retrace_ess)
        ));
        let mut eopts = EstimateOptions { lights: LightChoice::List(lights.clone()), ..Default::default() };
        eopts.photon.iterations = opts.iterations;
        eopts.photon.stop_window = opts.stop_window;
        eopts.photon.photons.photons = opts.photons;
        // The workload is defined by its paths per light, whatever the budget.
        eopts.photon.budget = None;
        eopts.photon.parts = parts;
        eopts.photon.retrace_ess = retrace_ess;
        eopts.photon.min_weight = min_weight;
        eopts.photon.from_surface = opts.from_surface && !brute_force((parts, retrace_ess, min_weight));
        let t = Instant::now();
        let outcome = estimate::run(gpu, &capture, &scene, &eopts, |line| log::info!("{line}"))?;
        outcomes.push(((parts, retrace_ess, min_weight), t.elapsed().as_secs_f64(), outcome));
    }
    // Errors over the texels every run estimated fully.
    let full =
        |i: usize| outcomes.iter().all(|(_, _, o)| o.final_estimate().status.get(i) == Some(&Status::Full));
    let measured = |i: usize| {
        outcomes.iter().all(|(_, _, o)| {
            matches!(o.final_estimate().status.get(i), Some(Status::Full | Status::DiffuseOnly))
        })
    };
    let observations = outcomes[0].2.report.observations;
    let runs = outcomes
        .iter()
        .map(|((parts, retrace_ess, min_weight), total_s, o)| {
            let r = &o.report;
            let sum = |f: fn(&IterationStats) -> f64| r.iterations.iter().map(f).sum::<f64>();
            let mut stages: BTreeMap<String, f64> = r
                .timings
                .iter()
                .filter(|(k, _)| k.as_str() != "method_photon")
                .map(|(k, v)| (k.clone(), *v))
                .collect();
            let inner = [
                ("photon_trace", sum(|i| i.trace_s)),
                ("photon_grid", sum(|i| i.grid_s)),
                ("photon_reweight", sum(|i| i.reweight_s)),
                ("photon_lists", sum(|i| i.lists_s)),
                ("photon_gather", sum(|i| i.gather_s)),
                ("photon_transfers", sum(|i| i.transfer_s)),
                ("photon_coverage", sum(|i| i.coverage_s)),
                ("host_fit", sum(|i| i.fit_s)),
            ];
            let photon_total = r.timings.get("method_photon").copied().unwrap_or(0.0);
            let accounted: f64 = inner.iter().map(|(_, v)| v).sum();
            for (k, v) in inner {
                stages.insert(k.into(), v);
            }
            stages.insert("photon_other".into(), (photon_total - accounted).max(0.0));
            let (trace, reweight, gather, fit) =
                (sum(|i| i.trace_s), sum(|i| i.reweight_s), sum(|i| i.gather_s), sum(|i| i.fit_s));
            let paths_traced = r.iterations.iter().map(|i| i.paths_traced).sum::<u64>();
            let rate = |n: f64, s: f64| if s > 0.0 { n / s } else { 0.0 };
            WorkloadRun {
                parts: *parts,
                retrace_ess: *retrace_ess,
                min_weight: *min_weight,
                stages,
                total_s: *total_s,
                paths_traced,
                paths_per_s: rate(paths_traced as f64, trace),
                reweighted_per_s: rate(sum(|i| i.photons_reweighted as f64), reweight),
                queries_per_s: rate(sum(|i| i.queries as f64), gather),
                fits_per_s: rate(sum(|i| i.simplex_fits as f64), fit),
                device_bytes: r.iterations.iter().map(|i| i.device_bytes).max().unwrap_or(0),
                errors: param_errors(&o.final_estimate().maps, &truth, full),
                errors_measured: param_errors(&o.final_estimate().maps, &truth, measured),
                residual: r.chosen_iteration.map(|c| r.residuals[c]).unwrap_or(f64::NAN),
                stopped: r.stopped.clone(),
                decisions: Decisions {
                    parts_retraced: r.iterations.iter().map(|i| i.parts_traced).collect(),
                    own_lobes: r.iterations.iter().map(|i| i.own_lobes).collect(),
                    borrowing_materials: r.iterations.iter().map(|i| i.borrowing_materials).collect(),
                    status_changes: r.iterations.iter().map(|i| i.status_changes).collect(),
                },
            }
        })
        .collect();
    Ok(WorkloadReport {
        adapter: gpu.describe(),
        scene: opts.scene.clone(),
        size: opts.size,
        lights,
        photons: opts.photons,
        iterations: opts.iterations,
        observations,
        setup_s,
        runs,
        host_peak_bytes: crate::util::memory::peak_bytes(),
    })
}
