//! `gpu-reflect estimate`: Estimate ρd, ρs and α per texel (Method III by default, after Methods I
//! and II).

use super::{
    fraction, fraction_or_zero, light_choice, positive_count, weight, MethodArg, PathsFrom, PlanLimits,
};
use anyhow::Result;
use gpu_reflect::capture::Capture;
use gpu_reflect::gpu::Engine;
use gpu_reflect::gpu::{AdapterChoice, GpuContext};
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, LobeChoice, Method};
use gpu_reflect::inverse::methods::materials::SpecularFill;
use gpu_reflect::inverse::methods::normals::NormalChoice;
use gpu_reflect::inverse::photon::PhotonMethodOptions;
use gpu_reflect::util::fsutil::ResultDir;
use std::path::PathBuf;

/// Its flags.
#[derive(clap::Args)]
pub struct Args {
    /// Capture folder.
    pub capture: PathBuf,
    /// Output folder (maps, status.png, textures, maps.exr, figures/, report.json). It must not be, hold or lie inside an input. An existing folder is replaced only if gpu-reflect made it (or it is empty), and only once the new result is complete (a failed or killed run leaves it untouched); a second run into the same folder is refused.
    #[arg(long)]
    pub out: PathBuf,
    /// local (Method I), radiosity (Method II) or photon (Method III).
    #[arg(long, value_enum, default_value_t = MethodArg::Photon)]
    pub method: MethodArg,
    /// all (every light with a shot), plan (the planner's choice among them, as the paper
    /// estimates: fewer lights, faster, less accurate), or a comma-separated list of light
    /// indices.
    #[arg(long, default_value = "all", value_parser = light_choice)]
    pub lights: LightChoice,
    #[command(flatten)]
    pub plan: PlanLimits,
    /// Most Method III iterations (th): it stops earlier once a pass gains too little
    /// (--pass-gain) or the residual has settled (--stop-window).
    #[arg(long, default_value_t = 50, value_parser = positive_count)]
    pub iterations: usize,
    /// Stop Method III once this many iterations in a row have not lowered its least
    /// residual by more than the residual's noise scale; 0 runs all --iterations (no early
    /// stop of any kind).
    #[arg(long, default_value_t = 5)]
    pub stop_window: usize,
    /// From the second Method III iteration on, stop at the first that lowers the least
    /// error by less than this share of it (0.01: 1%; Method II's rounds follow the same rule
    /// on their residual): the error on the lights held out of the
    /// check (--validate), or with --validate 0 the residual on the fitted photographs; 0
    /// leaves the stop to --stop-window.
    #[arg(long, default_value_t = PhotonMethodOptions::default().pass_gain, value_parser = super::share_or_zero)]
    pub pass_gain: f64,
    /// Photon paths per light (the size of each light's photon map). By default 1 000 000,
    /// or with more than 8 lights their share of --photon-budget (at least 125 000 each), the
    /// gather's blur kept as at a million.
    #[arg(long, value_parser = super::photon_count)]
    pub photons: Option<u32>,
    /// Photon paths a Method III pass traces over all its lights, shared by more lights than
    /// it holds a million for (each light at most --photons, at least 125 000).
    #[arg(long, default_value_t = gpu_reflect::inverse::photon::PHOTON_BUDGET, value_parser = clap::value_parser!(u64).range(1..))]
    pub photon_budget: u64,
    /// Where Method III's photon paths start: on the surface, where the light falls (the same
    /// maps as from the lamp, without the rays that only find the first hit or miss the
    /// object), or at the lamp.
    #[arg(long, value_enum, default_value_t = PathsFrom::Surface)]
    pub paths_from: PathsFrom,
    /// Where Method III traces and gathers its photon maps: auto (the host's cores where the
    /// adapter is itself a CPU, such as llvmpipe, on which the same paths in Rust run faster
    /// than in WGSL; the adapter otherwise), gpu (the adapter) or cpu (the host). Kept maps
    /// (--parts above 1, --retrace-ess) are re-weighted on the adapter only.
    #[arg(long, value_enum, default_value_t = Engine::Auto)]
    pub backend: Engine,
    /// Parts per photon map: kept between iterations and re-weighted to the new estimate;
    /// one part is re-traced per iteration (or, with --retrace-ess, only when re-weighting
    /// gets noisy). 1 (the default) without --retrace-ess re-traces every path every
    /// iteration, which at equal time averages out more photon noise (docs/benchmarks.md).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub parts: u32,
    /// Keep the photon maps and re-trace a part only when its re-weighting's effective
    /// sample size falls below this fraction of its photons (e.g. 0.9).
    #[arg(long, value_parser = fraction)]
    pub retrace_ess: Option<f32>,
    /// Least weight of each new gather in the running average of indirect light (1: the
    /// latest map only).
    #[arg(long, default_value_t = 0.2, value_parser = weight)]
    pub min_weight: f32,
    /// How texels without ≥ 2 specular observations of their own get ρs and α: materials
    /// (the lobe fitted to all texels of like diffuse colour) or rows (interpolated along
    /// texel rows and columns of the chart, the paper's way).
    #[arg(long, value_enum, default_value_t = SpecularFill::Materials)]
    pub specular_fill: SpecularFill,
    /// With --lights plan: most lights added, once Method I has measured ρd, for the
    /// materials (paints of like ρd) that the plan leaves with too few views near the mirror
    /// direction to decide a lobe of their own; 0 adds none.
    #[arg(long, default_value_t = estimate::MATERIAL_LIGHTS)]
    pub material_lights: usize,
    /// Keep this share of the lights (whole lights, spread over the rig) out of every fit,
    /// relight their shots with the final maps and report how well they match the photographs
    /// (report.json `holdout`, report.html, holdout/*.png): the error to expect under new lights.
    #[arg(long, value_parser = fraction)]
    pub holdout: Option<f32>,
    /// Check the maps on this share of their lights at little cost: the texels are refitted
    /// once without those lights, against the interreflected light already gathered, and the
    /// refit predicts their observations (report.json `validation`, report.html first); Method
    /// III checks every pass so and keeps and stops by it. The written maps still use every
    /// light. 0 turns it off (Method III then keeps and stops by its residual).
    #[arg(long, value_parser = fraction_or_zero, default_value_t = gpu_reflect::inverse::methods::validate::SHARE)]
    pub validate: f32,
    /// The specular lobe the maps hold: ward (the paper's), ggx (a dielectric coat over a
    /// diffuse base: GGX with Smith shadowing and Fresnel, as paints, plastics and varnishes are,
    /// and as glTF and Blender speak), or auto: Method I fits both and the one that better
    /// predicts lights held out of its fit goes on (report.json `lobe` gives both scores).
    #[arg(long, value_enum, default_value_t = LobeArg::Auto)]
    pub lobe: LobeArg,
    /// The coat's refractive index for --lobe ggx or auto (F0 = ((η − 1)/(η + 1))²: 1.5 gives
    /// 0.04, most paints, plastics and varnishes); ρs, 0 to 1, is the coat's strength.
    #[arg(long, default_value_t = gpu_reflect::model::ggx::DEFAULT_IOR, value_parser = ior)]
    pub ior: f32,
    /// Shading normals per texel (normal.exr), for the fine shape a smooth mesh lacks: off (the
    /// mesh's), on (fitted wherever a texel's views allow, near the mesh's), or auto: fitted
    /// without a share of the lights and kept only if they predict those lights better than
    /// the mesh's normals (report.json `normals` gives both scores).
    #[arg(long, value_enum, default_value_t = NormalChoice::Auto)]
    pub normals: NormalChoice,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u32,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs it and prints its output.
pub fn run(args: Args, choice: &AdapterChoice) -> Result<()> {
    let Args {
        capture,
        out,
        method,
        lights,
        plan: PlanLimits { max_lights, min_gain },
        iterations,
        stop_window,
        pass_gain,
        photons,
        photon_budget,
        paths_from,
        backend,
        parts,
        retrace_ess,
        min_weight,
        specular_fill,
        material_lights,
        holdout,
        validate,
        lobe,
        ior,
        normals,
        seed,
        json,
    } = args;
    let cap = Capture::load(&capture)?;
    // The result is written beside --out and replaces it whole only when complete.
    let result = ResultDir::begin("--out", &out, &cap.inputs())?;
    let gpu = GpuContext::new(choice)?;
    estimate::check_texture_fits(&gpu, &cap)?;
    let scene = estimate::load_scene(&cap)?;
    let mut opts = EstimateOptions {
        method: match method {
            MethodArg::Local => Method::Local,
            MethodArg::Radiosity => Method::Radiosity,
            MethodArg::Photon => Method::Photon,
        },
        lights,
        ..Default::default()
    };
    opts.plan.max_lights = max_lights;
    opts.plan.min_gain = min_gain;
    opts.photon.iterations = iterations;
    opts.photon.stop_window = stop_window;
    opts.photon.pass_gain = pass_gain;
    // One rule for both loops; --stop-window 0 runs every pass of both.
    opts.radiosity.pass_gain = if stop_window > 0 { pass_gain } else { 0.0 };
    opts.photon.budget = Some(photon_budget);
    if let Some(photons) = photons {
        opts.photon.photons.photons = photons;
        opts.photon.budget = None;
    }
    opts.photon.parts = parts;
    opts.photon.engine = backend;
    opts.photon.from_surface = paths_from == PathsFrom::Surface;
    opts.photon.retrace_ess = retrace_ess;
    opts.photon.min_weight = min_weight;
    opts.photon.photons.seed = seed;
    opts.photon.photons = opts.photon.photons.clone().within(gpu.max_device_bytes);
    if let Some(cap) = gpu.max_device_bytes {
        if opts.photon.keep_bytes > cap / 4 {
            log::warn!(
                    "device-memory cap {} MiB: kept photon maps are limited to {} MiB (the rest are re-traced every iteration)",
                    cap >> 20,
                    (cap / 4) >> 20
                );
            opts.photon.keep_bytes = cap / 4;
        }
    }
    opts.fit.specular_fill = specular_fill;
    opts.material_lights = material_lights;
    opts.holdout = holdout;
    opts.validate = validate;
    opts.lobe = match lobe {
        LobeArg::Ward => LobeChoice::Ward,
        LobeArg::Ggx => LobeChoice::Ggx,
        LobeArg::Auto => LobeChoice::Auto,
    };
    opts.ior = ior;
    opts.normals = normals;
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, gpu_reflect::util::progress::line)?;
    log::info!("writing the results");
    estimate::write(result.path(), &outcome, &cap, &scene)?;
    result.commit()?;
    if json {
        say!("{}", serde_json::to_string_pretty(&outcome.report)?);
    } else {
        let r = &outcome.report;
        say!("lights used: {:?}", r.lights);
        let l = &r.lobe;
        say!(
            "lobe: {}{}{}",
            if l.model == "ggx" { "coated GGX" } else { "Ward" },
            l.ior.map(|i| format!(" (coat index {i})")).unwrap_or_default(),
            l.scores
                .map(|s| format!(
                    "; chosen on {} held-out lights: Ward {:.2}%, coated {:.2}% ({:.1} s)",
                    s.held_out_lights,
                    s.ward * 100.0,
                    s.ggx * 100.0,
                    s.seconds
                ))
                .unwrap_or_default()
        );
        if let Some(n) = &r.normals {
            let scores = n.held_out.map_or(String::new(), |s| {
                format!(
                    "; held-out lights: mesh's {:.2}%, fitted {:.2}% ({:.1} s)",
                    s.mesh * 100.0,
                    s.fitted * 100.0,
                    n.seconds
                )
            });
            match n.refined {
                true => say!(
                    "normals: fitted for {} texels, {:.2}° from the mesh's on average{scores}",
                    n.texels,
                    n.mean_turn_deg
                ),
                false => say!("normals: the mesh's{scores}"),
            }
        }
        say!(
            "residual: Method I {:.3}%{}",
            r.residual_local * 100.0,
            r.residual_radiosity.map(|v| format!(", Method II {:.3}%", v * 100.0)).unwrap_or_default()
        );
        if let (Some(c), Some(stop)) = (r.chosen_iteration, &r.stopped) {
            say!(
                "Method III: {} (residual {:.3}%); {}",
                stop.kept(c, r.residuals.len()),
                r.residuals[c] * 100.0,
                stop.describe()
            );
        }
        let s = &r.status;
        say!(
            "texels: {} fully estimated, {} specular interpolated, {} unobserved, {} uncovered",
            s.full,
            s.diffuse_only,
            s.unobserved,
            s.uncovered
        );
        if let Some(f) = &r.texel_footprint {
            if let Some(hint) = f.hint() {
                say!("hint: {}, so {hint}", f.describe());
            }
        }
        if let Some(p) = &r.plan {
            if let Some(line) = p.for_materials.summary() {
                say!("{line}");
            }
            for l in p.advice_lines() {
                say!("{l}");
            }
        }
        if !r.materials.is_empty() {
            say!("materials (ρd → ρs, α; texels):");
            for (k, m) in r.materials.iter().enumerate() {
                let [r0, g0, b0] = m.rho_d;
                let from = m.lobe_note().map_or(String::new(), |n| format!(" ({n})"));
                say!(
                    "  {k}: ({r0:.3}, {g0:.3}, {b0:.3}) → {:.3}, {:.3}; {}{from}",
                    m.rho_s,
                    m.alpha,
                    m.texels
                );
            }
        }
        if let Some(h) = &r.holdout {
            say!(
                "held-out lights {}: relit rel. RMSE {:.2}% pooled over {} shots ({:.2}% clipped at the sensor); 8-bit |diff| mean {:.2}, variance {:.1}",
                estimate::index_ranges(&h.lights),
                h.pooled.rel_rmse * 100.0,
                h.shots.len(),
                h.pooled.rel_rmse_clipped * 100.0,
                h.pooled.abs8_mean,
                h.pooled.abs8_var
            );
        }
        if let Some(v) = &r.validation {
            say!(
                "validation: refitted without lights {}, the maps predict them at rel. RMSE {:.2}% over {} observations ({:.2}% fitted to them); {:.1} s",
                estimate::index_ranges(&v.lights),
                v.rel_rmse * 100.0,
                v.observations,
                v.fitted_rel_rmse * 100.0,
                v.seconds
            );
        }
        say!("{}", time_line(r));
        say!("wrote {}", out.display());
    }
    Ok(())
}

/// Where the time went, largest stage first, and the flags that trade Method III's share.
fn time_line(r: &estimate::Report) -> String {
    let total: f64 = r.timings.values().sum();
    let mut stages: Vec<(&String, &f64)> = r.timings.iter().collect();
    stages.sort_by(|a, b| b.1.total_cmp(a.1));
    let name = estimate::stage_name;
    let parts: Vec<String> = stages
        .iter()
        .take(4)
        .map(|(k, s)| {
            let mut part = format!("{} {:.0} s", name(k), s);
            if k.as_str() == "method_photon" && !r.iterations.is_empty() {
                let sum = |f: fn(&gpu_reflect::inverse::methods::IterationStats) -> f64| -> f64 {
                    r.iterations.iter().map(f).sum()
                };
                let on = match r.photon_engine {
                    Some(Engine::Cpu) => " on the host",
                    _ => " on the adapter",
                };
                let checks = sum(|i| i.check_s);
                let checks =
                    if checks > 0.0 { format!(", held-out checks {checks:.0} s") } else { String::new() };
                part += &format!(
                    " ({} iterations: photons {:.0} s{on}, gathering {:.0} s, fitting {:.0} s{checks})",
                    r.iterations.len(),
                    sum(|i| i.trace_s + i.grid_s + i.reweight_s + i.lists_s),
                    sum(|i| i.gather_s + i.coverage_s + i.transfer_s),
                    sum(|i| i.fit_s)
                );
            }
            part
        })
        .collect();
    let mut line = format!("time: {:.0} s: {}", total, parts.join(", "));
    if r.timings.get("method_photon").is_some_and(|s| *s > 0.5 * total) {
        line += "; Method III's share follows its iterations and photons: --pass-gain 0.05 stops it sooner, --photons N sets the paths per light, --method radiosity leaves it out";
    }
    line
}

/// `--lobe`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LobeArg {
    /// Isotropic Ward.
    Ward,
    /// The coated GGX lobe.
    Ggx,
    /// The better of both on held-out lights.
    Auto,
}

/// A dielectric's refractive index.
fn ior(s: &str) -> std::result::Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("\"{s}\" is not a number"))?;
    if v.is_finite() && v > 1.0 && v < 4.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not a dielectric's refractive index (1 < ior < 4)"))
    }
}
