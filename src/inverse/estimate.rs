//! `gpu-reflect estimate`: capture → geometry (GPU) → light plan → observations → Method I →
//! Method II → Method III → maps, status, plots and `report.json`.

use crate::capture::image_io;
use crate::capture::Capture;
use crate::error::{Error, Result};
use crate::gpu::gather::Gatherer;
use crate::gpu::photons::{PhotonOptions, PhotonTracer};
use crate::gpu::scene::SceneGpu;
use crate::gpu::store::StorePlacer;
use crate::gpu::trace_rays::RayTracer;
use crate::gpu::Engine;
use crate::gpu::GpuContext;
use crate::inverse::methods::indirect::photon::PhotonMethodOptions;
use crate::inverse::methods::indirect::radiosity::{Links, RadiosityOptions};
use crate::inverse::methods::materials::{Material, SpecularFill};
use crate::inverse::methods::normals::{NormalChoice, NormalReport};
use crate::inverse::methods::validate::Validation;
use crate::inverse::methods::Measured;
use crate::inverse::methods::{self, Estimate, FitOptions, IterationStats, Status};
use crate::inverse::observe::{Geometry, Observations};
use crate::inverse::photon::PhotonStages;
use crate::inverse::plan::{self, Plan, PlanOptions};
use crate::model::layout::TexelParams;
use crate::model::lobe::Lobe;
use crate::model::maps::ParamMaps;
use crate::report::html;
use crate::report::plot::{self, Band, Marker, Plot, Reference, Series, COLORS};
use crate::report::viewer::{self, ViewerInput};
use crate::scene::Scene;
use crate::truth::compare::{self, HeldOutImages, Holdout};
use crate::util::provenance::Provenance;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// The inverse method whose result is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Method I: inverse local rendering.
    Local,
    /// Method II: inverse radiosity.
    Radiosity,
    /// Method III: inverse photon mapping.
    Photon,
}

/// Which lobe the maps are fitted in (`--lobe`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LobeChoice {
    /// Ward's (the paper's).
    Ward,
    /// The coated GGX lobe ([`crate::model::ggx`]).
    Ggx,
    /// Both fitted by Methods I and II and scored on lights held out of a refit; the better
    /// goes on.
    Auto,
}

/// `report.json` `lobe`: the lobe the maps hold, how it was chosen, and with `auto` both
/// lobes' held-out scores.
#[derive(Clone, Debug, Serialize)]
pub struct LobeReport {
    /// `ward` or `ggx` (as `maps.json`).
    pub model: &'static str,
    /// The coat's index (`ggx` only).
    pub ior: Option<f32>,
    /// What was asked.
    pub choice: LobeChoice,
    /// With `auto`: each lobe's prediction of the lights held out of its refit, relative RMSE,
    /// and the seconds the checks took.
    pub scores: Option<LobeScores>,
}

impl LobeReport {
    /// The report of maps in `lobe`, chosen as asked by `choice`.
    fn new(lobe: Lobe, choice: LobeChoice, scores: Option<LobeScores>) -> LobeReport {
        let ior = match lobe {
            Lobe::Ggx { ior } => Some(ior),
            Lobe::Ward => None,
        };
        LobeReport { model: lobe.name(), ior, choice, scores }
    }

    /// The lobe the maps hold.
    fn lobe(&self) -> Lobe {
        self.ior.map_or(Lobe::Ward, |ior| Lobe::Ggx { ior })
    }
}

/// The held-out scores `auto` chose by.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LobeScores {
    /// Ward's.
    pub ward: f64,
    /// The coated lobe's.
    pub ggx: f64,
    /// The lights held out of both fits.
    pub held_out_lights: usize,
    /// Seconds both checks took.
    pub seconds: f64,
}

/// Which lights' shots to estimate from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LightChoice {
    /// The planner's choice among the lights that have shots, as the paper estimates from the
    /// lights it planned.
    Plan,
    /// Every light that has a shot (the default: more views fit better; on the real ball
    /// 48 lights relight held-out ones at 7.15% where the plan's 14 give 7.62%).
    All,
    /// These light indices.
    List(Vec<usize>),
}

/// Everything `estimate` can be told.
#[derive(Clone, Debug)]
pub struct EstimateOptions {
    /// Method whose result is final.
    pub method: Method,
    /// Lights used.
    pub lights: LightChoice,
    /// Planner settings.
    pub plan: PlanOptions,
    /// Fitting settings.
    pub fit: FitOptions,
    /// Method II settings.
    pub radiosity: RadiosityOptions,
    /// Method III settings.
    pub photon: PhotonMethodOptions,
    /// With planned lights: most lights added for the materials the plan leaves short of
    /// near-mirror views (`plan::materials`); 0 adds none.
    pub material_lights: usize,
    /// `--holdout`: the share of the lights kept out of every fit and relit with the final maps
    /// to score them ([`crate::truth::compare::holdout_lights`]); `None` fits every light.
    pub holdout: Option<f32>,
    /// `--validate`: the share of the fitted lights held out of a one-pass refit whose
    /// prediction of them is scored ([`methods::validate`]): every Method III pass under the
    /// pass-gain rule (which keeps and stops by it), else the final estimate once; 0 turns it
    /// off. With `--holdout` it holds out a share of the lights that are left.
    pub validate: f32,
    /// The lobe (`--lobe`); the library's default is Ward, the command line's `auto`.
    pub lobe: LobeChoice,
    /// The coat's refractive index for the coated lobe (`--ior`).
    pub ior: f32,
    /// Shading normals (`--normals`); the library's default is off.
    pub normals: NormalChoice,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            method: Method::Photon,
            lights: LightChoice::All,
            plan: PlanOptions::default(),
            fit: FitOptions::default(),
            radiosity: RadiosityOptions::default(),
            photon: PhotonMethodOptions::default(),
            material_lights: MATERIAL_LIGHTS,
            holdout: None,
            validate: methods::validate::SHARE,
            lobe: LobeChoice::Ward,
            ior: crate::model::ggx::DEFAULT_IOR,
            normals: NormalChoice::Off,
        }
    }
}

/// Most lights `estimate` adds for the materials by default.
pub const MATERIAL_LIGHTS: usize = 8;

/// Texels per status.
#[derive(Clone, Debug, Serialize)]
pub struct StatusCounts {
    /// No triangle.
    pub uncovered: usize,
    /// No diffuse-only observation.
    pub unobserved: usize,
    /// Specular interpolated.
    pub diffuse_only: usize,
    /// Everything measured.
    pub full: usize,
}

/// `report.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Always `gpu-reflect/estimate-report@1`.
    pub format: &'static str,
    /// The run that wrote it: tool, version, commit, command line, photon seed, adapter.
    pub provenance: Provenance,
    /// Written last: a report exists only for a finished run.
    pub complete: bool,
    /// The capture folder, as the command was given it.
    pub capture: String,
    /// When the run finished (UTC, RFC 3339, to the second).
    pub finished: String,
    /// Method of the written maps.
    pub method: Method,
    /// Adapter.
    pub adapter: String,
    /// Light indices used.
    pub lights: Vec<usize>,
    /// The plan (when lights were planned).
    pub plan: Option<Plan>,
    /// Observations used.
    pub observations: usize,
    /// Pixels masked for NaN, infinite or negative values.
    pub bad_pixels: usize,
    /// Relative residual of Method I and Method II.
    pub residual_local: f64,
    /// Relative residual of Method II.
    pub residual_radiosity: Option<f64>,
    /// Method III: relative residual per iteration (Fig. 9).
    pub residuals: Vec<f64>,
    /// Method III: the iteration kept (least residual), an index into `residuals`. In
    /// report.json it is counted from 1, as the log and the page count iterations ("kept
    /// iteration 13 of 13" is `"chosen_iteration": 13`, `residuals[12]`).
    #[serde(serialize_with = "counted_from_one")]
    pub chosen_iteration: Option<usize>,
    /// Method III: why its loop ended (converged, or the iteration limit).
    pub stopped: Option<methods::Stop>,
    /// Method III: per-iteration details.
    pub iterations: Vec<IterationStats>,
    /// Method III: where its photon maps were traced and gathered (`gpu`: the adapter; `cpu`:
    /// the host, which `--backend auto` picks where the adapter is itself a CPU).
    pub photon_engine: Option<Engine>,
    /// Seconds per stage.
    pub timings: BTreeMap<String, f64>,
    /// Texels per status.
    pub status: StatusCounts,
    /// How large a texel looks in the photographs, and the texture that would resolve them.
    pub texel_footprint: Option<crate::scene::TexelFootprint>,
    /// Simplex objective evaluations.
    pub simplex_evals: u64,
    /// How texels without a specular measurement of their own got ρs and α.
    pub specular_fill: SpecularFill,
    /// The materials (clusters of like ρd) and their pooled lobes, for `specular_fill` materials.
    pub materials: Vec<Material>,
    /// With `--holdout`: the held-out lights and how the final maps relight their shots.
    pub holdout: Option<Holdout>,
    /// The default validation (a one-pass refit without a share of the lights, predicting
    /// them; Method III's kept pass's); `None` with `--validate 0`.
    pub validation: Option<Validation>,
    /// The lobe the maps hold and how it was chosen.
    pub lobe: LobeReport,
    /// Whether the maps hold fitted shading normals and how that was decided (`None` where no
    /// Method II ran or `--normals off`).
    pub normals: Option<NormalReport>,
}

/// All methods' results of one run.
pub struct Outcome {
    /// Method I.
    pub local: Estimate,
    /// Method II (when run).
    pub radiosity: Option<Estimate>,
    /// Method III (when run).
    pub photon: Option<Estimate>,
    /// The report.
    pub report: Report,
    /// With `--holdout`: each held-out shot's pictures.
    pub holdout_images: Vec<HeldOutImages>,
    /// The capture's truth maps, where it declares them (a synthetic capture): marked on the
    /// figures' colour bars, never used by the estimate.
    pub truth: Option<ParamMaps>,
}

impl Outcome {
    /// The estimate of the requested method.
    pub fn final_estimate(&self) -> &Estimate {
        self.photon.as_ref().or(self.radiosity.as_ref()).unwrap_or(&self.local)
    }
}

pub use crate::scene::load_scene;

/// Refuses, before anything is allocated, a capture whose texel maps cannot be bound on `gpu`
/// (one `TexelParams` per texel in one storage binding).
pub fn check_texture_fits(gpu: &GpuContext, capture: &Capture) -> Result<()> {
    let tex = capture.desc.texture;
    let bytes = tex.width as u64 * tex.height as u64 * std::mem::size_of::<TexelParams>() as u64;
    let max = gpu.max_binding();
    if bytes > max {
        let side = ((max / std::mem::size_of::<TexelParams>() as u64) as f64).sqrt() as u64;
        return Err(Error::invalid(
            capture.root.join("capture.json"),
            format!(
                "texture {}×{} needs {:.0} MiB of texel parameters in one GPU binding, but adapter \"{}\" binds at most {:.0} MiB: use at most about {side}×{side} texels",
                tex.width,
                tex.height,
                bytes as f64 / 1048576.0,
                gpu.info.name,
                max as f64 / 1048576.0
            ),
        ));
    }
    Ok(())
}

/// Lights that have at least one shot, ascending.
pub fn shot_lights(capture: &Capture) -> Vec<usize> {
    let mut l: Vec<usize> = capture.desc.shots.iter().map(|s| s.light).collect();
    l.sort_unstable();
    l.dedup();
    l
}

/// Indices, in any order, as ranges: "0–3, 7, 9–12".
pub fn index_ranges(indices: &[usize]) -> String {
    let mut sorted = indices.to_vec();
    sorted.sort_unstable();
    let mut parts: Vec<String> = Vec::new();
    let mut k = 0;
    while k < sorted.len() {
        let start = k;
        while k + 1 < sorted.len() && sorted[k + 1] == sorted[k] + 1 {
            k += 1;
        }
        parts.push(if k > start {
            format!("{}–{}", sorted[start], sorted[k])
        } else {
            sorted[k].to_string()
        });
        k += 1;
    }
    parts.join(", ")
}

/// Runs the pipeline up to `opts.method`; `progress` gets one line per stage.
pub fn run(
    gpu: &GpuContext,
    capture: &Capture,
    scene: &Scene,
    opts: &EstimateOptions,
    progress: impl FnMut(&str),
) -> Result<Outcome> {
    let outcome = run_stages(gpu, capture, scene, opts, progress);
    // What the stages left on the device is freed at a submit; a run on the host may make none.
    gpu.settle()?;
    outcome
}

fn run_stages(
    gpu: &GpuContext,
    capture: &Capture,
    scene: &Scene,
    opts: &EstimateOptions,
    mut progress: impl FnMut(&str),
) -> Result<Outcome> {
    let mut timings = BTreeMap::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut BTreeMap<String, f64>| -> Result<()> {
        let seconds = clock.elapsed().as_secs_f64();
        let device = gpu.device_bytes().map_or("?".to_string(), |b| format!("{}", b >> 20));
        log::info!(
            "{name}: {seconds:.1} s, {}, device {device} MiB allocated",
            crate::util::memory::describe()
        );
        timings.insert(name.to_string(), seconds);
        clock = Instant::now();
        crate::util::cancel::check()?;
        crate::util::memory::check(name)
    };
    let json = capture.root.join("capture.json");
    let Lights { candidates, traced, held } = split_lights(capture, scene, opts, &mut progress)?;
    // Rays on the host where the adapter is a CPU (the kept-map restriction is the photons').
    let tracer = RayTracer::on(gpu, opts.photon.engine.resolve(gpu, false)?)?;
    let scene_gpu = SceneGpu::new(gpu, scene)?;
    progress(&format!(
        "tracing visibility of {} texels for {} cameras and {} lights",
        scene.atlas.covered(),
        capture.desc.cameras.len(),
        traced.len()
    ));
    let geo = Geometry::build(gpu, &tracer, scene, &scene_gpu, capture, &traced)?;
    if geo.cameras.iter().all(|c| !c.visible.iter().any(|v| *v)) {
        return Err(Error::invalid(&json, "no camera sees any texel of the object"));
    }
    lap("visibility", &mut timings)?;
    let (mut lights, mut plan) =
        choose_lights(scene, capture, &geo, (&candidates, &traced), opts, &mut progress);
    if let Some(head) = plan.as_ref().and_then(|p| p.advice_lines().first().cloned()) {
        progress(&format!(
            "{head}; the regions, and stations that would measure them, are listed at the end"
        ));
    }
    lap("plan", &mut timings)?;
    progress(&format!("reading the shots of lights {lights:?}"));
    let mut obs = Observations::build(scene, capture, &geo, &lights)?;
    lap("observations", &mut timings)?;
    progress(&format!("{} observations; Method I (inverse local rendering)", obs.obs.len()));
    let mut fit = FitOptions {
        lobe: match opts.lobe {
            LobeChoice::Ggx => Lobe::Ggx { ior: opts.ior },
            LobeChoice::Ward | LobeChoice::Auto => Lobe::Ward,
        },
        ..opts.fit
    };
    let mut local = methods::local(scene, &obs, &fit)?;
    lap("method_local", &mut timings)?;
    // The texel plan leaves a small paint few highlights; lights for the materials that
    // Method I's ρd shows (plan::materials), then Method I again with them.
    let for_materials = opts.lights == LightChoice::Plan
        && opts.material_lights > 0
        && opts.fit.specular_fill == SpecularFill::Materials;
    if let Some(p) = plan.as_mut().filter(|_| for_materials) {
        let rho_d: Vec<Option<[f32; 3]>> = local
            .estimate
            .status
            .iter()
            .zip(&local.estimate.maps.texels)
            .map(|(s, t)| matches!(s, Status::DiffuseOnly | Status::Full).then_some(t.rho_d))
            .collect();
        p.for_materials = plan::materials::for_materials(p, &rho_d, opts.material_lights);
        if let Some(line) = p.for_materials.summary() {
            progress(&line);
        }
        if !p.for_materials.lights.is_empty() {
            lights.extend(&p.for_materials.lights);
            // The first observations let go before the second are made: both held at once
            // would double the largest thing the estimate holds.
            drop(obs);
            obs = Observations::build(scene, capture, &geo, &lights)?;
            progress(&format!("{} observations; Method I again, with the added lights", obs.obs.len()));
            local = methods::local(scene, &obs, &fit)?;
        }
        lap("plan_materials", &mut timings)?;
    }
    if let Some(p) = plan.as_mut() {
        // Per candidate light, 2 bytes a texel: the planning is done with them.
        p.candidate_counts = Vec::new();
    }
    // `--lobe auto`: Method I in the coated lobe too; both are scored on held-out lights once
    // Method II has gathered the interreflected light (on a concave object, before it, the
    // light that neither fit explains decides), or here when Method I is the last.
    let mut scores = None;
    let mut coat = None;
    // The chosen lobe's check: the final estimate's own where Method III does not follow.
    let mut lobe_validation = None;
    if opts.lobe == LobeChoice::Auto {
        progress("choosing the lobe: Method I in the coated (GGX) lobe too");
        let coat_fit = FitOptions { lobe: Lobe::Ggx { ior: opts.ior }, ..fit };
        coat = Some((methods::local(scene, &obs, &coat_fit)?, coat_fit));
        if opts.method == Method::Local {
            let measured = Measured { scene, capture, geo: &geo, obs: &obs, lights: &lights };
            let (c, f) = coat.take().expect("fitted above");
            let verdict =
                score_lobes(measured, (&local.estimate, &[]), (&c.estimate, &[]), opts, &mut progress);
            if verdict.as_ref().is_some_and(|v| v.coat_wins) {
                (local, fit) = (c, f);
            }
            (scores, lobe_validation) = verdict.map(|v| (v.scores, v.check)).unzip();
        }
        lap("lobe_method_local", &mut timings)?;
    }
    let (mut evals, mut residual_local, mut local) = (local.evals, local.residual, local.estimate);
    let mut radiosity = None;
    let mut residual_radiosity = None;
    let mut photon = None;
    let mut photon_engine = None;
    let (mut residuals, mut chosen, mut iterations, mut stopped) = (Vec::new(), None, Vec::new(), None);
    // Whether any light the object reflects can come back to it (false: a convex object).
    let mut interreflects = true;
    // Every observation's indirect light behind the final estimate, and Method III's check of it.
    let mut indirect = Vec::new();
    let mut validation = None;
    if opts.method != Method::Local {
        progress("Method II (inverse radiosity)");
        let links = Links::build(gpu, &tracer, scene, &scene_gpu, opts.radiosity.rays)?;
        let covered = scene.atlas.texels.iter().filter(|t| t.is_some()).count();
        let hit_share = links.hit_share(covered);
        log::info!("{:.3}% of the hemisphere rays from the texels hit the object again", hit_share * 100.0);
        // With a stopping rule, a convex object skips Method III: it has no light of its own
        // to take out (with --stop-window 0 every iteration runs, as asked).
        if hit_share <= methods::CONVEX_HITS && opts.photon.stop_window > 0 {
            interreflects = false;
            stopped = Some(methods::Stop::Convex { hit_share });
        }
        let measured = Measured { scene, capture, geo: &geo, obs: &obs, lights: &lights };
        let mut r = methods::radiosity(measured, &links, &local, &fit, &opts.radiosity)?;
        lap("method_radiosity", &mut timings)?;
        if let Some((c, coat_fit)) = coat.take() {
            // Each lobe's Method II, scored with the interreflected light it gathered (before it,
            // on a concave object, the light that neither fit explains decides).
            progress("Method II (inverse radiosity) in the coated lobe, to choose the lobe");
            let rc = methods::radiosity(measured, &links, &c.estimate, &coat_fit, &opts.radiosity)?;
            let verdict = score_lobes(
                measured,
                (&r.estimate, &r.indirect),
                (&rc.estimate, &rc.indirect),
                opts,
                &mut progress,
            );
            evals += c.evals + rc.evals;
            if verdict.as_ref().is_some_and(|v| v.coat_wins) {
                (r, residual_local, local, fit) = (rc, c.residual, c.estimate, coat_fit);
            }
            (scores, lobe_validation) = verdict.map(|v| (v.scores, v.check)).unzip();
            lap("lobe_choice", &mut timings)?;
        }
        evals += r.evals;
        indirect = r.indirect;
        residual_radiosity = Some(r.residual);
        radiosity = Some(r.estimate);
    }
    let lobe_report = LobeReport::new(fit.lobe, opts.lobe, scores);
    // `--normals`: shading normals fitted from Method II's estimate and its interreflected
    // light; where they are kept, every later fit sees the observations turned to them.
    let mut normals_report = None;
    let mut normals = None;
    if let (Some(start), true) = (radiosity.as_ref(), opts.normals != NormalChoice::Off) {
        let measured = Measured { scene, capture, geo: &geo, obs: &obs, lights: &lights };
        let share = if opts.validate > 0.0 { opts.validate } else { methods::validate::SHARE };
        let mesh_score = lobe_validation.as_ref().map(|v| v.rel_rmse);
        let refined = methods::normals::refine(
            measured,
            (start, &indirect),
            opts.normals,
            &fit,
            (share, mesh_score),
            &mut progress,
        );
        normals_report = Some(refined.report);
        if let Some((turned, estimate, n)) = refined.kept {
            obs = turned;
            radiosity = Some(estimate);
            // The lobe choice's check was of the mesh's normals.
            lobe_validation = None;
            normals = Some(n);
        }
        lap("normals", &mut timings)?;
    }
    if let (Method::Photon, false, Some(start)) = (opts.method, interreflects, radiosity.as_ref()) {
        progress(&format!("Method III {}", stopped.as_ref().map(|s| s.describe()).unwrap_or_default()));
        let r = residual_radiosity.unwrap_or(f64::NAN);
        residuals = vec![r];
        chosen = Some(0);
        iterations = vec![IterationStats { residual: r, ..Default::default() }];
        photon = Some(start.clone());
    } else if opts.method == Method::Photon {
        let popts = opts.photon.for_lights(lights.len());
        let engine = popts.engine_on(gpu)?;
        progress(&format!(
            "Method III (inverse photon mapping): at most {} iterations, {} photon paths per light{}, traced {}",
            popts.iterations,
            popts.photons.photons,
            match popts.budget {
                Some(b) if popts.photons.photons < opts.photon.photons.photons => format!(
                    " ({} lights share {:.0} M paths a pass: --photons N sets the paths per light)",
                    lights.len(),
                    b as f64 / 1e6
                ),
                _ => String::new(),
            },
            match (engine, popts.engine) {
                (Engine::Cpu, Engine::Auto) => format!(
                    "on the host's {} threads: the adapter is a CPU, where Rust outruns WGSL (--backend gpu uses it)",
                    rayon::current_num_threads()
                ),
                (Engine::Cpu, _) => format!("on the host's {} threads", rayon::current_num_threads()),
                _ => "on the adapter".to_string(),
            }
        ));
        photon_engine = Some(engine);
        let photons = PhotonTracer::new(gpu)?;
        let gatherer = Gatherer::new(gpu)?;
        let placer = StorePlacer::new(gpu)?;
        let start = radiosity.as_ref().expect("Method II ran");
        let stages = PhotonStages {
            gpu,
            tracer: &photons,
            placer: &placer,
            gatherer: &gatherer,
            rays: &tracer,
            scene_gpu: &scene_gpu,
        };
        let measured = Measured { scene, capture, geo: &geo, obs: &obs, lights: &lights };
        // With the pass-gain rule, each pass is scored on lights held out of a refit, and the
        // loop keeps and stops by that (the windowed rule alone, the paper's, keeps the residual).
        let checked = opts.validate > 0.0 && popts.pass_gain > 0.0 && popts.stop_window > 0;
        let check = checked.then(|| methods::validate::Check::new(measured, opts.validate)).flatten();
        let r = methods::photon(stages, measured, start, &popts, &fit, check.as_ref(), |done, total, st| {
            let held = st
                .held_out
                .map_or(String::new(), |h| format!(", held-out lights predicted at {:.3}%", h * 100.0));
            progress(&format!("  iteration {done}/{total}: residual {:.4}%{held}", st.residual * 100.0))
        })?;
        drop(check);
        evals += r.evals;
        indirect = r.indirect;
        validation = r.validation;
        residuals = r.iterations.iter().map(|i| i.residual).collect();
        chosen = Some(r.chosen);
        iterations = r.iterations;
        progress(&format!("Method III {}", r.stop.describe()));
        stopped = Some(r.stop);
        photon = Some(r.estimate);
        lap("method_photon", &mut timings)?;
    }
    if let (Some(n), Some(p)) = (&normals, photon.as_mut()) {
        methods::normals::stamp(scene, &mut p.maps, n);
    }
    // Whether Method III's photon loop ran (not on a convex object, nor below --method photon).
    let traced = photon_engine.is_some();
    let mut outcome = Outcome {
        local,
        radiosity,
        photon,
        truth: ParamMaps::truth_of(capture).ok().flatten(),
        report: Report {
            format: "gpu-reflect/estimate-report@1",
            provenance: Provenance::of_this_run(Some(opts.photon.photons.seed), Some(gpu.describe())),
            complete: true,
            capture: capture.root.display().to_string(),
            finished: String::new(),
            method: opts.method,
            adapter: gpu.describe(),
            lights,
            plan,
            observations: obs.obs.len(),
            bad_pixels: obs.bad_pixels,
            residual_local,
            residual_radiosity,
            residuals,
            chosen_iteration: chosen,
            stopped,
            iterations,
            photon_engine,
            timings,
            status: StatusCounts { uncovered: 0, unobserved: 0, diffuse_only: 0, full: 0 },
            texel_footprint: scene.texel_footprint(
                &capture.desc.cameras.values().map(crate::scene::camera::Frame::new).collect::<Vec<_>>(),
            ),
            simplex_evals: evals,
            specular_fill: fit.specular_fill,
            lobe: lobe_report,
            normals: normals_report,
            materials: Vec::new(),
            holdout: None,
            validation: None,
        },
        holdout_images: Vec::new(),
    };
    for e in
        [Some(&mut outcome.local), outcome.radiosity.as_mut(), outcome.photon.as_mut()].into_iter().flatten()
    {
        clear_uncovered(e);
    }
    outcome.report.materials = outcome.final_estimate().materials.clone();
    if validation.is_some() {
        outcome.report.validation = validation;
    } else if let Some(v) = lobe_validation.filter(|_| opts.validate > 0.0 && !traced) {
        // Without Method III the final maps are the ones the lobe choice checked: the same
        // split, the same refit (its seconds are the choice's).
        outcome.report.validation = Some(v);
    } else if opts.validate > 0.0 {
        let measured = Measured { scene, capture, geo: &geo, obs: &obs, lights: &outcome.report.lights };
        let v =
            check_final(measured, &indirect, outcome.final_estimate(), opts.validate, &fit, &mut progress);
        if let Some(v) = &v {
            outcome.report.timings.insert("validation".to_string(), v.seconds);
        }
        outcome.report.validation = v;
    }
    drop(indirect);
    if let Some(share) = opts.holdout {
        let clock = Instant::now();
        progress(&format!("relighting the shots of the {} held-out lights with the final maps", held.len()));
        let popts = PhotonOptions { seed: opts.photon.photons.seed ^ 0x5C0E, ..opts.photon.photons.clone() };
        // A convex object sends none of its light back: its held-out shots are direct light.
        let light = interreflects.then_some(&popts);
        let maps = &outcome.final_estimate().maps;
        let (h, images) =
            compare::validate(gpu, capture, scene, maps, &held, share, light, opts.photon.engine)?;
        progress(&format!(
            "held-out lights: relit rel. RMSE {:.2}% pooled over {} shots (8-bit |diff| mean {:.2}, variance {:.1})",
            h.pooled.rel_rmse * 100.0,
            h.shots.len(),
            h.pooled.abs8_mean,
            h.pooled.abs8_var
        ));
        outcome.report.holdout = Some(h);
        outcome.holdout_images = images;
        outcome.report.timings.insert("holdout".to_string(), clock.elapsed().as_secs_f64());
    }
    // A truth with normals (a relief look-alike) scores the final normals, as the figures
    // mark the truth's means: never used by the estimate.
    if let (Some(t), true) = (outcome.truth.as_ref(), outcome.report.normals.is_some()) {
        let e = outcome.final_estimate();
        let errors = compare::texel_normal_errors(scene, &e.maps, t, |i| measured(e, i));
        outcome.report.normals.as_mut().expect("checked above").truth = errors;
    }
    let c = outcome.final_estimate().status_counts();
    outcome.report.status =
        StatusCounts { uncovered: c[0], unobserved: c[1], diffuse_only: c[2], full: c[3] };
    outcome.report.finished = format!("{:.0}", jiff::Timestamp::now());
    Ok(outcome)
}

/// The lights of an estimate, before any is chosen: those with a shot (`candidates`, the
/// planner's choice), those traced for visibility (`traced`: the candidates, or `--lights`'s
/// list), both without the held-out lights (`held`).
struct Lights {
    candidates: Vec<usize>,
    traced: Vec<usize>,
    held: Vec<usize>,
}

/// What lobe the maps hold, in words, and with `auto` what it was chosen by.
fn lobe_paragraph(out: &mut String, l: &LobeReport) {
    let model = match l.ior {
        Some(ior) => format!(
            "a <b>coated GGX lobe</b>: a dielectric coat of index {ior} (GGX microfacets, Smith shadowing, Fresnel) over a diffuse base whose light passes the coat in and out; α is GGX's α (glTF's roughness squared)"
        ),
        None => "the <b>isotropic Ward lobe</b> (the paper's): ρd/π plus a Gaussian-like highlight of width α".to_string(),
    };
    let _ = write!(out, "<p>Reflectance model: {model}.");
    if let Some(s) = l.scores {
        let _ = write!(
            out,
            " Chosen by <code>--lobe auto</code>: Method I was fitted in both lobes and each predicted the {} lights held out of its fit at relative RMSE <b>Ward {:.2}%</b> and <b>coated {:.2}%</b> ({:.1} s); the better went on. <code>--lobe ward</code> or <code>--lobe ggx</code> skips the choice.",
            s.held_out_lights,
            s.ward * 100.0,
            s.ggx * 100.0,
            s.seconds
        );
    }
    out.push_str("</p>");
}

/// `figures/normal_error.png`: per measured texel, the angle between the estimate's shading
/// normal and the truth's.
fn normal_error_figure(out: &Path, scene: &Scene, e: &Estimate, truth: &ParamMaps) -> Result<()> {
    let values: Vec<Option<f32>> = compare::texel_normal_angles(scene, &e.maps, truth, |i| measured(e, i))
        .into_iter()
        .map(|a| a.map(|(est, _)| est as f32))
        .collect();
    let n = values.iter().flatten().count();
    let mean = values.iter().flatten().map(|&v| v as f64).sum::<f64>() / n.max(1) as f64;
    let hi = values.iter().flatten().fold(1.0f32, |m, &v| m.max(v)) as f64;
    let path = out.join("figures/normal_error.png");
    let note = format!("mean {mean:.2}° over {n} measured texels\ngrey: no surface or not measured");
    let img = plot::scalar_figure(
        "angle to the truth's normal (°)",
        (e.maps.width, e.maps.height),
        &values,
        (0.0, hi),
        plot::Gradient::Viridis,
        &note,
        None,
        None,
    )
    .map_err(|err| Error::invalid(&path, err.to_string()))?;
    image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)
}

/// Whether texel `i` of `e` has ρd measured (status diffuse-only or full): the texels the
/// normals are scored over.
fn measured(e: &Estimate, i: usize) -> bool {
    matches!(e.status[i], Status::DiffuseOnly | Status::Full)
}

/// What `--normals` did, in words.
fn normals_paragraph(out: &mut String, n: &NormalReport) {
    let _ = write!(out, "<h2>Shading normals</h2><p>");
    if n.refined {
        let _ = write!(
            out,
            "The maps hold a <b>shading normal per texel</b> (normal.exr, world frame): {} texels have one fitted to their own views with the reflectance, {:.2}° from the mesh's normal on average; the others keep the mesh's. Rendering shades with them; light transport keeps the mesh's geometry.",
            n.texels, n.mean_turn_deg
        );
    } else {
        out.push_str("The maps shade with the <b>mesh's normals</b>.");
    }
    if let Some(t) = n.truth {
        let _ = write!(
            out,
            " Against the capture's truth normals (normal.exr of its truth maps), over {} measured texels: <b>{:.2}°</b> on average, where the mesh's are {:.2}° off (figures/normal_error.png).",
            t.texels, t.mean_deg, t.mesh_mean_deg
        );
    }
    if let Some(s) = n.held_out {
        let _ = write!(
            out,
            " Decided by <code>--normals auto</code> on {} lights held out of the fit: predicted at <b>{:.2}%</b> with the mesh's normals and <b>{:.2}%</b> with normals fitted on the other lights ({:.1} s). <code>--normals on</code> or <code>off</code> skips the check.",
            s.lights,
            s.mesh * 100.0,
            s.fitted * 100.0,
            n.seconds
        );
    }
    out.push_str("</p>");
}

/// `--lobe auto`'s scores: Ward's and the coat's estimate, each refitted once without the same
/// held-out lights against the interreflected light it gathered (none before Method II), and
/// how well each refit predicts them ([`methods::validate::Check`]). `None` where nothing can
/// be held out (Ward goes on).
fn score_lobes(
    m: Measured,
    (ward, ward_indirect): (&Estimate, &[methods::Indirect]),
    (coat, coat_indirect): (&Estimate, &[methods::Indirect]),
    opts: &EstimateOptions,
    progress: &mut impl FnMut(&str),
) -> Option<LobeVerdict> {
    let clock = Instant::now();
    let share = if opts.validate > 0.0 { opts.validate } else { methods::validate::SHARE };
    let check = methods::validate::Check::new(m, share)?;
    let fit_of = |lobe: Lobe| FitOptions { lobe, ..opts.fit };
    let w = check.score(m.scene, m.obs, ward_indirect, ward, &fit_of(Lobe::Ward))?;
    let g = check.score(m.scene, m.obs, coat_indirect, coat, &fit_of(Lobe::Ggx { ior: opts.ior }))?;
    let s = LobeScores {
        ward: w.rel_rmse,
        ggx: g.rel_rmse,
        held_out_lights: w.lights.len(),
        seconds: clock.elapsed().as_secs_f64(),
    };
    let coat_wins = s.ggx < s.ward;
    progress(&format!(
        "lobe: Ward predicts the held-out lights at {:.2}%, the coated lobe at {:.2}%: {}",
        s.ward * 100.0,
        s.ggx * 100.0,
        if coat_wins { "the coated lobe goes on" } else { "Ward goes on" }
    ));
    Some(LobeVerdict { scores: s, check: if coat_wins { g } else { w }, coat_wins })
}

/// What `--lobe auto` decided: both scores, whether the coat goes on, and its lobe's check.
struct LobeVerdict {
    scores: LobeScores,
    check: Validation,
    coat_wins: bool,
}

/// The default validation of the final estimate ([`methods::validate`]): a share of its lights
/// out of a one-pass refit, and the refit's prediction of them (the summary prints it).
fn check_final(
    m: Measured,
    indirect: &[methods::Indirect],
    estimate: &Estimate,
    share: f32,
    fit: &FitOptions,
    progress: &mut impl FnMut(&str),
) -> Option<Validation> {
    progress(&format!(
        "validation: refitting without {:.0}% of the {} lights to predict them",
        share * 100.0,
        m.lights.len()
    ));
    methods::validate::validate(m, indirect, estimate, share, fit)
}

/// Checks the capture can be estimated at all, and splits its lights ([`Lights`]).
fn split_lights(
    capture: &Capture,
    scene: &Scene,
    opts: &EstimateOptions,
    progress: &mut impl FnMut(&str),
) -> Result<Lights> {
    let json = capture.root.join("capture.json");
    let mut candidates = shot_lights(capture);
    if candidates.is_empty() {
        return Err(Error::invalid(&json, "the capture has no shots"));
    }
    if scene.atlas.covered() == 0 {
        return Err(Error::invalid(
            capture.path(&capture.desc.mesh),
            "no triangle covers any texel of the atlas",
        ));
    }
    let traced: Vec<usize> = match &opts.lights {
        LightChoice::List(l) => {
            for &i in l {
                if !candidates.contains(&i) {
                    return Err(Error::Argument(format!(
                        "--lights: light {i} has no shot in {} (lights with shots: {})",
                        json.display(),
                        index_ranges(&candidates)
                    )));
                }
            }
            l.clone()
        }
        _ => candidates.clone(),
    };
    // Held-out lights leave every list the fit draws from: the planner's candidates and the
    // traced lights.
    let held = match opts.holdout {
        Some(share) => {
            let held = compare::holdout_lights(&capture.desc.lights, &traced, share, scene.center);
            if held.is_empty() {
                return Err(Error::Argument(format!(
                    "--holdout: {} light(s) to estimate from leave none to hold out",
                    traced.len()
                )));
            }
            progress(&format!(
                "holding out {} of {} lights for validation: {}",
                held.len(),
                traced.len(),
                index_ranges(&held)
            ));
            held
        }
        None => Vec::new(),
    };
    let traced: Vec<usize> = traced.into_iter().filter(|l| !held.contains(l)).collect();
    candidates.retain(|l| !held.contains(l));
    Ok(Lights { candidates, traced, held })
}

/// The lights the estimate fits, with the plan (or the measurability of every light) that
/// chose them: the planner's choice among `candidates`, every candidate, or the `traced` list.
fn choose_lights(
    scene: &Scene,
    capture: &Capture,
    geo: &Geometry,
    (candidates, traced): (&[usize], &[usize]),
    opts: &EstimateOptions,
    progress: &mut impl FnMut(&str),
) -> (Vec<usize>, Option<Plan>) {
    match &opts.lights {
        LightChoice::Plan => {
            let p = plan::plan(scene, capture, geo, candidates, &opts.plan);
            progress(&p.summary());
            (p.lights.clone(), Some(p))
        }
        LightChoice::All => {
            let p = plan::every_light(scene, capture, geo, candidates, &opts.plan);
            progress(&format!(
                "every light with a shot: {} lights; measurability: diffuse {:.1}%, specular {:.1}% of {} visible texels",
                p.lights.len(),
                p.measurable_diffuse,
                p.measurable_specular,
                p.visible
            ));
            (candidates.to_vec(), Some(p))
        }
        LightChoice::List(_) => (traced.to_vec(), None),
    }
}

/// An iteration index as people count iterations, from 1 (`chosen_iteration` in report.json).
pub fn counted_from_one<S: serde::Serializer>(
    i: &Option<usize>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match i {
        Some(i) => s.serialize_some(&(i + 1)),
        None => s.serialize_none(),
    }
}

/// Uncovered texels hold 0 (capture-format.md).
fn clear_uncovered(e: &mut Estimate) {
    for (p, s) in e.maps.texels.iter_mut().zip(&e.status) {
        if *s == Status::Uncovered {
            // The lobe stays: the maps hold one (maps.json).
            *p = TexelParams { lobe: p.lobe, ior: p.ior, ..Default::default() };
        }
    }
}

/// Writes the maps of `e` into `out` (no report): the contract's EXRs and `status.png`, the
/// same as textures (`diffuse.png`, `specular.png`, `roughness.png`) and as one layered
/// `maps.exr`, and the figures in `figures/`.
pub fn write_maps(out: &Path, e: &Estimate, truth: Option<&ParamMaps>) -> Result<()> {
    let covered: Vec<bool> = e.status.iter().map(|s| *s != Status::Uncovered).collect();
    // A texel's lobe is its own where its own views decided it; else its material's or
    // interpolated.
    let measured: Vec<bool> = if e.own_lobe.len() == e.status.len() {
        e.own_lobe.clone()
    } else {
        e.status.iter().map(|s| *s == Status::Full).collect()
    };
    e.maps.save(out)?;
    crate::report::map_figures::save(&e.maps, &out.join("figures"), &covered, Some(&measured), truth)?;
    e.maps.save_textures(out)?;
    let (w, h) = (e.maps.width, e.maps.height);
    let bytes = e.status_bytes();
    let software = format!("gpu-reflect {} ({})", env!("CARGO_PKG_VERSION"), crate::util::provenance::COMMIT);
    e.maps.save_layers(&out.join("maps.exr"), Some(&bytes), &software)?;
    let status = image::GrayImage::from_raw(w, h, bytes.clone()).expect("status has one byte per texel");
    image_io::write_png(
        &out.join("status.png"),
        image::DynamicImage::ImageLuma8(status),
        image_io::PngColour::Linear,
    )?;
    let path = out.join("figures/status.png");
    let img =
        plot::category_figure("What each texel's parameters rest on", (w, h), &bytes, &status_categories())
            .map_err(|err| Error::invalid(&path, err.to_string()))?;
    image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)
}

/// The legend of `status.png`'s values (colour-blind safe, Dark2).
pub fn status_categories() -> [plot::Category; 4] {
    let c =
        |value: Status, color, label: &str| plot::Category { value: value as u8, color, label: label.into() };
    [
        c(Status::Full, [27, 158, 119], "255 fully estimated: ρd, ρs, α measured"),
        c(Status::DiffuseOnly, [117, 112, 179], "128 ρd measured; ρs, α interpolated"),
        c(Status::Unobserved, [217, 95, 2], "64 unobserved: all interpolated"),
        c(Status::Uncovered, [236, 236, 236], "0 uncovered: no surface"),
    ]
}

/// The legend of the plan's measurability map (Fig. 4d).
pub fn measurability_categories() -> [plot::Category; 4] {
    let c = |value, color, label: &str| plot::Category { value, color, label: label.into() };
    [
        c(255, [27, 158, 119], "diffuse and specular measurable"),
        c(160, [117, 112, 179], "diffuse only"),
        c(80, [217, 95, 2], "visible, not measurable"),
        c(0, [236, 236, 236], "not visible, or no surface"),
    ]
}

/// The Fig. 9 plot: relative residual per iteration on Method III's own scale, Methods I and II
/// as reference lines, the kept iteration ringed.
pub fn residual_plot(report: &Report) -> Plot {
    let points: Vec<(f64, f64)> =
        report.residuals.iter().enumerate().map(|(i, r)| ((i + 1) as f64, r * 100.0)).collect();
    let took = |stage: &str| report.timings.get(stage).map_or(String::new(), |s| format!(" in {s:.0} s"));
    let mut series = vec![Series {
        label: format!("Method III (photon mapping){}", took("method_photon")),
        color: COLORS[2],
        points,
        dashed: false,
    }];
    // Each pass's prediction of the lights held out of its check: what the loop kept and
    // stopped by.
    let held: Vec<(f64, f64)> = report
        .iterations
        .iter()
        .enumerate()
        .filter_map(|(i, it)| it.held_out.map(|h| ((i + 1) as f64, h * 100.0)))
        .collect();
    if !held.is_empty() {
        series.push(Series {
            label: "Method III on the lights held out of its check (kept and stopped by)".into(),
            color: COLORS[3],
            points: held,
            dashed: false,
        });
    }
    let references = [
        ("Method I (local)", Some(report.residual_local), COLORS[0], "method_local"),
        ("Method II (radiosity)", report.residual_radiosity, COLORS[1], "method_radiosity"),
    ]
    .into_iter()
    .filter_map(|(name, v, color, stage)| {
        v.map(|v| Reference {
            label: format!("{name}: {:.2}%{}", v * 100.0, took(stage)),
            value: v * 100.0,
            color,
        })
    })
    .collect();
    // The passes' own noise around the kept one: what a difference smaller than it means.
    let band = report.chosen_iteration.zip(methods::noise_scale(&report.residuals, 5)).map(|(c, sigma)| {
        let r = report.residuals[c] * 100.0;
        Band {
            label: format!("kept ± pass-to-pass noise ({:.3} points)", sigma * 100.0),
            range: (r - sigma * 100.0, r + sigma * 100.0),
            color: COLORS[2],
        }
    });
    Plot {
        title: "Residual on the fitted photographs, per iteration (Fig. 9)".into(),
        x_label: "Method III iteration".into(),
        y_label: "relative residual (%)".into(),
        marker: report.chosen_iteration.map(|c| Marker {
            label: format!("kept: iteration {} ({:.3}%)", c + 1, report.residuals[c] * 100.0),
            at: ((c + 1) as f64, report.residuals[c] * 100.0),
        }),
        series,
        references,
        all_references: true,
        band,
        y_from_zero: false,
    }
}

/// Writes everything `estimate` promises into `out` for the estimate of `capture` on `scene`;
/// `report.json` goes last, so a folder with a report is complete.
pub fn write(out: &Path, outcome: &Outcome, capture: &Capture, scene: &Scene) -> Result<()> {
    let report_path = out.join("report.json");
    // A re-run must never leave the previous report beside half-written maps.
    if report_path.exists() {
        std::fs::remove_file(&report_path).map_err(|e| Error::io(&report_path, e))?;
    }
    let truth = outcome.truth.as_ref();
    write_maps(out, outcome.final_estimate(), truth)?;
    // The earlier methods' maps, for comparison.
    let fin = outcome.report.method;
    if fin != Method::Local {
        write_maps(&out.join("methods/local"), &outcome.local, truth)?;
    }
    if let (Some(r), Method::Photon) = (&outcome.radiosity, fin) {
        write_maps(&out.join("methods/radiosity"), r, truth)?;
    }
    if !outcome.report.residuals.is_empty() {
        residual_plot(&outcome.report).save(&out.join("figures/residuals.png"), 720, 420)?;
    }
    if let Some(v) = &outcome.report.validation {
        validation_plot(v).save(&out.join("figures/validation.png"), 720, 360)?;
    }
    if let Some(p) = &outcome.report.plan {
        let (w, h) = (outcome.local.maps.width, outcome.local.maps.height);
        let path = out.join("figures/measurability.png");
        let img = plot::category_figure(
            "Measurability under the chosen lights (Fig. 4d)",
            (w, h),
            &p.measurability_map(),
            &measurability_categories(),
        )
        .map_err(|err| Error::invalid(&path, err.to_string()))?;
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)?;
    }
    if let Some(h) = &outcome.report.holdout {
        write_holdout_images(out, h, &outcome.holdout_images)?;
    }
    if let (Some(t), true) = (truth, outcome.report.normals.as_ref().is_some_and(|n| n.truth.is_some())) {
        normal_error_figure(out, scene, outcome.final_estimate(), t)?;
    }
    let last = outcome.final_estimate();
    crate::inverse::swatch::write(
        out,
        &last.materials,
        &last.material,
        (last.maps.width, last.maps.height),
        last.maps.lobe(),
    )?;
    let holdout: Vec<_> = outcome
        .report
        .holdout
        .iter()
        .flat_map(|h| {
            h.shots
                .iter()
                .enumerate()
                .map(|(k, s)| ((s.image.clone(), s.camera.clone(), s.light), holdout_file(k, s)))
        })
        .collect();
    viewer::write(
        out,
        &ViewerInput {
            capture,
            scene,
            maps: &last.maps,
            status: &last.status_bytes(),
            categories: &status_categories(),
            holdout: &holdout,
        },
    )?;
    write_html(out, &outcome.report)?;
    // The maps' checksums, so that a reader (or a test) can tell the report and its maps belong
    // together.
    let mut files = serde_json::Map::new();
    for name in MAP_FILES {
        let path = out.join(name);
        let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
        files.insert(name.to_string(), format!("crc32:{:08x}", crc32fast::hash(&bytes)).into());
    }
    let mut value = serde_json::to_value(&outcome.report).expect("report serialises");
    value["files"] = files.into();
    let json = serde_json::to_string_pretty(&value).expect("report serialises");
    crate::util::fsutil::write_atomic(&report_path, json.as_bytes())
}

/// The files of an estimate whose checksums `report.json` lists under `files`.
pub const MAP_FILES: [&str; 4] = ["diffuse.exr", "specular.exr", "roughness.exr", "status.png"];

/// The maps, status, residual curve and measurability of an estimate folder; `prefix` is the
/// folder's path relative to the page.
pub fn html_body(out: &mut String, report: &Report, prefix: &str) {
    let _ = write!(
        out,
        "<p>{} on adapter {}{}{}; lights {} ({} of them); {} observations ({} bad pixels masked). Texels: {} fully estimated, {} with ρs, α interpolated, {} unobserved.</p>",
        match report.method {
            Method::Local => "Method I (inverse local rendering)",
            Method::Radiosity => "Method II (inverse radiosity)",
            Method::Photon => "Method III (inverse photon mapping)",
        },
        html::escape(&report.adapter),
        if report.adapter.contains(", Cpu,") {
            " (a software driver on the CPU standing in for a GPU: no GPU was found or chosen, so the GPU stages ran on the processor)"
        } else {
            ""
        },
        match report.photon_engine {
            Some(Engine::Cpu) => ", its rays and photon maps on the host's cores (--backend)",
            _ => "",
        },
        html::escape(&index_ranges(&report.lights)),
        report.lights.len(),
        report.observations,
        report.bad_pixels,
        report.status.full,
        report.status.diffuse_only,
        report.status.unobserved
    );
    if let Some(f) = &report.texel_footprint {
        let _ =
            write!(out, "<p>Resolution: {} (each texel in the view that shows it largest).", f.describe());
        if let Some(hint) = f.hint() {
            let _ = write!(out, " <b>Hint:</b> {}.", html::with_code(&hint));
        }
        out.push_str("</p>");
    }
    let lobe = report.lobe.lobe();
    lobe_paragraph(out, &report.lobe);
    out.push_str(&viewer::section(prefix, lobe));
    materials_table(out, &report.materials, prefix);
    let st = &report.status;
    let _ = write!(
        out,
        "<h2>Estimated maps</h2><p>{} Of the {} texels on the surface, {} have ρd, ρs and α measured from their own views, {} have ρd measured but ρs and α from their material or interpolated, and {} were seen in no diffuse-only view, so everything there is interpolated. On the ρs and α maps the hatched texels are the ones whose lobe is not their own fit.</p><div class=\"maps\">",
        match lobe {
            Lobe::Ward => "ρd and ρs are albedos (0–1, unitless), α the Ward lobe's width (the RMS slope of the microfacets, unitless).",
            Lobe::Ggx { .. } => "ρd is the base's albedo seen head-on (0–1, unitless), ρs the coat's strength (0–1: 1 a clear coat, 0 none), α GGX's roughness α (glTF's roughness squared, unitless).",
        },
        st.full + st.diffuse_only + st.unobserved,
        st.full,
        st.diffuse_only,
        st.unobserved
    );
    for (file, caption) in [
        ("figures/diffuse.png", "ρd per texel (diffuse.exr)"),
        ("figures/specular.png", "ρs per texel (specular.exr); hatched: not its own fit"),
        ("figures/roughness.png", "α per texel (roughness.exr); hatched: not its own fit"),
        ("figures/status.png", "what each texel rests on (status.png holds the values 0, 64, 128, 255)"),
    ] {
        html::figure(out, &format!("{prefix}{file}"), caption);
    }
    if report.normals.as_ref().is_some_and(|n| n.refined) {
        html::figure(
            out,
            &format!("{prefix}figures/normals.png"),
            "the shading normal per texel (normal.exr)",
        );
    }
    if report.normals.as_ref().is_some_and(|n| n.truth.is_some()) {
        html::figure(
            out,
            &format!("{prefix}figures/normal_error.png"),
            "angle to the truth's normal per texel",
        );
    }
    out.push_str("</div>");
    if let Some(n) = &report.normals {
        normals_paragraph(out, n);
    }
    if !report.residuals.is_empty() {
        out.push_str("<h2>Residual on the fitted photographs, per iteration (the paper's Fig. 9)</h2><p>How far the maps, rendered under the lights they were fitted to, are from those photographs: √(Σ(model − photo)² / Σ photo²) over every observation, in percent. Methods I and II are the dashed lines, each method's time is in the legend, and the band is the pass-to-pass noise around the kept iteration: a difference inside it is noise. This is not a prediction for new lights (the validation on held-out lights is).</p><div class=\"plot\">");
        html::figure(
            out,
            &format!("{prefix}figures/residuals.svg"),
            &match &report.stopped {
                Some(s) => format!(
                    "{}; {}",
                    s.kept(report.chosen_iteration.unwrap_or(0), report.residuals.len()),
                    s.describe()
                ),
                None => format!(
                    "kept iteration {} of {}",
                    report.chosen_iteration.map(|c| c + 1).unwrap_or(0),
                    report.residuals.len()
                ),
            },
        );
        out.push_str("</div>");
    }
    if let Some(plan) = &report.plan {
        out.push_str("<h2>Measurability (Fig. 4d)</h2><div class=\"maps\">");
        html::figure(out, &format!("{prefix}figures/measurability.png"), &plan.summary());
        out.push_str("</div>");
        out.push_str("<p>Predicted from the geometry alone, under the roughness guess, before any fit; the texel counts and materials above are the estimate's own.</p>");
        if let Some(line) = plan.for_materials.summary() {
            let _ = write!(
                out,
                "<p>From Method I's ρd clusters (not the final materials): {}</p>",
                html::escape(&line)
            );
        }
        if let Some((head, regions)) = plan.advice_lines().split_first() {
            let _ = write!(out, "<h3>Where the rig runs out</h3><p>{}</p><ul>", html::escape(head));
            for r in regions {
                let _ = write!(out, "<li>{}</li>", html::escape(r.trim()));
            }
            out.push_str("</ul>");
        }
    }
}

/// A stage's name as people read it (`method_photon`: "Method III").
pub fn stage_name(key: &str) -> String {
    match key {
        "method_photon" => "Method III".to_string(),
        "method_radiosity" => "Method II".to_string(),
        "method_local" => "Method I".to_string(),
        "lobe_method_local" => "Method I in the coated lobe".to_string(),
        "lobe_choice" => "lobe choice".to_string(),
        "normals" => "shading normals".to_string(),
        other => other.replace('_', " "),
    }
}

/// The stages in the order they run (any other after them).
const STAGE_ORDER: [&str; 11] = [
    "plan",
    "visibility",
    "observations",
    "method_local",
    "lobe_method_local",
    "method_radiosity",
    "lobe_choice",
    "normals",
    "method_photon",
    "validation",
    "holdout",
];

/// Where the time went: each stage's seconds and share in the order they ran, then Method III
/// pass by pass.
fn timings_html(out: &mut String, report: &Report) {
    let total: f64 = report.timings.values().sum();
    let mut stages: Vec<(&String, &f64)> = report.timings.iter().collect();
    stages.sort_by_key(|(k, _)| STAGE_ORDER.iter().position(|s| s == k).unwrap_or(STAGE_ORDER.len()));
    out.push_str("<h2>Where the time went</h2><table><tr><th>stage</th><th>time (s)</th><th>share of the run</th></tr>");
    for (k, s) in stages {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{s:.1}</td><td>{:.0}%</td></tr>",
            html::escape(&stage_name(k)),
            100.0 * s / total.max(1e-9)
        );
    }
    let _ = write!(out, "<tr><td><b>total</b></td><td><b>{total:.1}</b></td><td>100%</td></tr></table>");
    if report.iterations.is_empty() {
        return;
    }
    let on = match report.photon_engine {
        Some(Engine::Cpu) => "on the host's cores",
        _ => "on the adapter",
    };
    let _ = write!(
        out,
        "<p>Method III pass by pass (photon maps traced and gathered {on}; <code>--pass-gain</code> stops it sooner, <code>--photons N</code> sets the paths per light):</p><table><tr><th>pass</th><th>residual (%)</th><th>photon paths (M)</th><th>photons stored (M)</th><th>tracing (s)</th><th>gathering (s)</th><th>fitting (s)</th><th>held-out check (%, s)</th></tr>"
    );
    for (i, it) in report.iterations.iter().enumerate() {
        let kept = if report.chosen_iteration == Some(i) { " (kept)" } else { "" };
        let _ = write!(
            out,
            "<tr><td>{}{kept}</td><td>{:.3}</td><td>{:.2}</td><td>{:.2}</td><td>{:.1}</td><td>{:.1}</td><td>{:.1}</td><td>{}</td></tr>",
            i + 1,
            it.residual * 100.0,
            it.paths_traced as f64 / 1e6,
            it.photons_stored as f64 / 1e6,
            it.trace_s + it.grid_s + it.reweight_s + it.lists_s,
            it.gather_s + it.coverage_s + it.transfer_s,
            it.fit_s,
            it.held_out.map_or("—".to_string(), |h| format!("{:.3}, {:.1}", h * 100.0, it.check_s))
        );
    }
    out.push_str("</table>");
}

/// The final estimate's materials as a table: the same list as report.json `materials`.
fn materials_table(out: &mut String, materials: &[Material], prefix: &str) {
    if materials.is_empty() {
        return;
    }
    let _ = write!(
        out,
        "<h2>Materials</h2><p>{} material{} (report.json <code>materials</code>): the texels are grouped by their ρd, and the texels of one material share its lobe (ρs, α) unless their own highlights call for another. Each swatch is a sphere of the material under one light from the upper left, by the same model as the fit; the map below shows where each material lies.</p><table><tr><th>#</th><th>swatch</th><th>ρd (R, G, B)</th><th>ρs</th><th>α</th><th>texels</th><th>where its lobe comes from</th></tr>",
        materials.len(),
        if materials.len() == 1 { "" } else { "s" }
    );
    for (k, m) in materials.iter().enumerate() {
        let lobe = m.lobe_note().unwrap_or_else(|| "its own highlights".to_string());
        let _ = write!(
            out,
            "<tr><td>{k}</td><td><img class=\"swatch\" src=\"{}\" alt=\"material {k}\" width=\"48\" height=\"48\"></td><td>{:.3}, {:.3}, {:.3}</td><td>{:.4}</td><td>{:.4}</td><td>{}</td><td>{}</td></tr>",
            html::escape(&format!("{prefix}{}", crate::inverse::swatch::swatch_file(k))),
            m.rho_d[0], m.rho_d[1], m.rho_d[2], m.rho_s, m.alpha, m.texels, html::escape(&lobe)
        );
    }
    out.push_str("</table>");
    html::figure(
        out,
        &format!("{prefix}figures/materials.png"),
        "which material each texel took (the colours tell materials apart; the swatches show them)",
    );
}

/// The file of held-out shot `k`'s side-by-side picture (photo | relit | signed difference).
fn holdout_file(k: usize, s: &compare::ShotScore) -> String {
    let stem = Path::new(&s.image).file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default();
    let safe: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect();
    format!("holdout/{k:03}_{safe}.png")
}

/// `OUT/holdout/`: per held-out shot, the photograph, the relit image (both at the photo's
/// preview exposure) and their signed difference (relit − photo, on the pooled ±limit scale),
/// side by side; and the scale.
fn write_holdout_images(out: &Path, h: &Holdout, images: &[HeldOutImages]) -> Result<()> {
    const GAP: u32 = 4;
    for (k, (s, HeldOutImages { photo, relit, exposure: e })) in h.shots.iter().zip(images).enumerate() {
        let (w, ht) = (photo.width, photo.height);
        let mut canvas = image::RgbImage::from_pixel(3 * w + 2 * GAP, ht, image::Rgb([255, 255, 255]));
        let srgb =
            |p: &[f32; 3]| image::Rgb(p.map(|v| (image_io::linear_to_srgb(v * e) * 255.0 + 0.5) as u8));
        let diff = plot::signed_image(photo, relit, e * 255.0, h.difference_limit as f32);
        for y in 0..ht {
            for x in 0..w {
                let i = (y * w + x) as usize;
                canvas.put_pixel(x, y, srgb(&photo.pixels[i]));
                canvas.put_pixel(w + GAP + x, y, srgb(&relit.pixels[i]));
                canvas.put_pixel(2 * (w + GAP) + x, y, *diff.get_pixel(x, y));
            }
        }
        image_io::write_png(
            &out.join(holdout_file(k, s)),
            image::DynamicImage::ImageRgb8(canvas),
            image_io::PngColour::Srgb,
        )?;
    }
    let path = out.join("holdout/difference_scale.png");
    let bar = plot::diverging_bar(h.difference_limit, "relit − photo, 8-bit units at the photo's exposure")
        .map_err(|err| Error::invalid(&path, err.to_string()))?;
    image_io::write_png(&path, image::DynamicImage::ImageRgb8(bar), image_io::PngColour::Srgb)
}

/// The held-out validation's section of `report.html`.
fn holdout_html(out: &mut String, h: &Holdout, prefix: &str) {
    let p = &h.pooled;
    let _ = write!(
        out,
        "<h2>Validation on held-out lights</h2><p>{} of the lights ({}) were kept out of every fit; their {} shots are relit with the final maps and compared with the photographs, over the pixels a photo recorded (inside the mask, not clipped). Pooled: <b>relative RMSE {:.2}%</b> in linear radiance ({:.2}% with the relit image clipped at the sensor's level); 8-bit |relit − photo| mean {:.2}, variance {:.1}; mean signed difference {:+.2} (positive: relit too bright). This is the error to expect when the maps relight the object under lights they were not fitted to.</p>",
        h.lights.len(),
        html::escape(&index_ranges(&h.lights)),
        h.shots.len(),
        p.rel_rmse * 100.0,
        p.rel_rmse_clipped * 100.0,
        p.abs8_mean,
        p.abs8_var,
        p.signed8_mean
    );
    out.push_str("<table><tr><th>shot</th><th>light</th><th>pixels</th><th>rel. RMSE</th><th>clipped at the sensor</th><th>8-bit |diff| mean</th><th>variance</th><th>signed mean</th></tr>");
    for s in &h.shots {
        let c = &s.score;
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}%</td><td>{:.2}%</td><td>{:.2}</td><td>{:.1}</td><td>{:+.2}</td></tr>",
            html::escape(&s.image),
            s.light,
            c.pixels,
            c.rel_rmse * 100.0,
            c.rel_rmse_clipped * 100.0,
            c.abs8_mean,
            c.abs8_var,
            c.signed8_mean
        );
    }
    out.push_str("</table><p>Each row below: the photograph, the relit image (both at the photo's preview exposure) and relit − photo on the scale under them.</p><div class=\"holdout\">");
    for (k, s) in h.shots.iter().enumerate() {
        html::figure(
            out,
            &format!("{prefix}{}", holdout_file(k, s)),
            &format!("{} (light {}): rel. RMSE {:.2}%", s.image, s.light, s.score.rel_rmse * 100.0),
        );
    }
    html::figure(out, &format!("{prefix}holdout/difference_scale.png"), "difference scale");
    out.push_str("</div>");
}

/// The default validation per held-out shot: the refit's prediction and the final maps' fit.
pub fn validation_plot(v: &Validation) -> Plot {
    let at = |f: fn(&methods::validate::ShotCheck) -> f64| -> Vec<(f64, f64)> {
        v.shots.iter().enumerate().map(|(k, s)| ((k + 1) as f64, f(s) * 100.0)).collect()
    };
    Plot {
        title: "Held-out lights: predicted by maps refitted without them".into(),
        x_label: "held-out shot (in the capture's order)".into(),
        y_label: "relative RMSE (%)".into(),
        series: vec![
            Series {
                label: "refitted without the shot's light (predicted)".into(),
                color: COLORS[2],
                points: at(|s| s.rel_rmse),
                dashed: false,
            },
            Series {
                label: "the final maps (fitted to it)".into(),
                color: COLORS[1],
                points: at(|s| s.fitted_rel_rmse),
                dashed: true,
            },
        ],
        references: vec![Reference {
            label: format!("pooled prediction: {:.2}%", v.rel_rmse * 100.0),
            value: v.rel_rmse * 100.0,
            color: COLORS[0],
        }],
        all_references: true,
        y_from_zero: true,
        ..Default::default()
    }
}

/// The default validation's section: what was held out, the pooled prediction, its figure and
/// the per-shot table.
fn validation_html(out: &mut String, v: &Validation, lights: usize, run_s: f64, prefix: &str) {
    let _ = write!(
        out,
        "<h2>How well the maps predict light they were not fitted to</h2><p>{} of the {} lights ({}) were held out of a refit of every texel (one pass of the fits, against the interreflected light the kept pass gathered); the refitted maps predict those lights' {} observations at <b>relative RMSE {:.2}%</b> (√(Σ(model − photo)² / Σ photo²) in linear radiance, over the texels the maps measured, at each texel's nearest pixel). The final maps, which were fitted to these photographs as well, explain them at {:.2}%: the gap is how much a fit flatters itself. The written maps rest on every light. The check took {:.1} s, {:.1}% of the run (<code>--validate 0</code> turns it off; <code>--holdout 0.25</code> keeps lights out of every step and relights whole images).</p><div class=\"plot\">",
        v.lights.len(),
        lights,
        html::escape(&index_ranges(&v.lights)),
        v.observations,
        v.rel_rmse * 100.0,
        v.fitted_rel_rmse * 100.0,
        v.seconds,
        100.0 * v.seconds / run_s.max(1e-9)
    );
    html::figure(
        out,
        &format!("{prefix}figures/validation.svg"),
        &format!("per held-out shot, relative RMSE in %: pooled prediction {:.2}%", v.rel_rmse * 100.0),
    );
    out.push_str("</div><details><summary>Per held-out shot</summary><table><tr><th>shot</th><th>camera</th><th>light</th><th>observations</th><th>predicted (%)</th><th>fitted (%)</th></tr>");
    for s in &v.shots {
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td></tr>",
            html::escape(&s.image),
            html::escape(&s.camera),
            s.light,
            s.observations,
            s.rel_rmse * 100.0,
            s.fitted_rel_rmse * 100.0
        );
    }
    out.push_str("</table></details>");
}

/// Writes `OUT/report.html` for an estimate folder.
fn write_html(out: &Path, report: &Report) -> Result<()> {
    let mut body = String::new();
    let _ = write!(
        body,
        "<p class=\"context\">Capture <code>{}</code>; finished {}; gpu-reflect {} ({}).</p>",
        html::escape(&report.capture),
        html::escape(&report.finished),
        html::escape(&report.provenance.version),
        html::escape(&report.provenance.commit)
    );
    // How well the maps predict light they were not fitted to comes first.
    if let Some(h) = &report.holdout {
        holdout_html(&mut body, h, "");
    }
    if let Some(v) = &report.validation {
        validation_html(&mut body, v, report.lights.len(), report.timings.values().sum(), "");
    }
    html_body(&mut body, report, "");
    timings_html(&mut body, report);
    crate::util::fsutil::write_atomic(
        &out.join("report.html"),
        html::page("gpu-reflect estimate", &body).as_bytes(),
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn indices_read_as_ranges() {
        assert_eq!(super::index_ranges(&[0, 1, 2, 3, 7, 9, 10, 11, 12]), "0–3, 7, 9–12");
        assert_eq!(super::index_ranges(&[5]), "5");
        assert_eq!(super::index_ranges(&[9, 1, 0, 2]), "0–2, 9");
        assert_eq!(super::index_ranges(&[]), "");
    }
}
