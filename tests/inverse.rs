//! Round trips of the inverse methods: truth maps → independent CPU path tracer → capture →
//! estimate → maps back, on the paper's Object A (uniform glossy fold, Setup 2).

mod common;

use gpu_reflect::capture::Capture;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, Method, Outcome};
use gpu_reflect::inverse::methods::Status;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::compare::{param_errors, ParamErrors};
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The glossy fold at 64² texels, 48² images, 512 paths per pixel (≈1–2% noise) plus 0.5%
/// sensor noise; synthesised once per test run.
fn fold_capture() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("inverse-fold-glossy");
        let _ = std::fs::remove_dir_all(&dir);
        let opts =
            SynthOptions { size: 64, image: 48, spp: 512, noise: 0.005, seed: 3, ..Default::default() };
        synth::write_capture("fold-glossy", &dir, &opts, |_, _| {}).expect("synthesise the fold");
        dir
    })
}

struct Run {
    scene: Scene,
    truth: ParamMaps,
    outcome: Outcome,
}

fn truth_of(cap: &Capture) -> ParamMaps {
    gpu_reflect::ParamMaps::truth_of(cap).expect("truth maps").expect("synthetic captures carry truth")
}

fn estimate_fold(lights: LightChoice, iterations: usize) -> Run {
    let gpu = common::gpu();
    let cap = Capture::load(fold_capture()).expect("capture");
    let scene = estimate::load_scene(&cap).expect("scene");
    let mut opts = EstimateOptions { method: Method::Photon, lights, ..Default::default() };
    opts.photon.iterations = iterations;
    opts.photon.photons.photons = 200_000;
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, |l| eprintln!("{l}")).expect("estimate");
    Run { truth: truth_of(&cap), scene, outcome }
}

fn planned() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| estimate_fold(LightChoice::Plan, 10))
}

fn errors(run: &Run, maps: &ParamMaps, status: &[Status], band: Option<f32>) -> ParamErrors {
    param_errors(maps, &run.truth, |i| {
        let near = match (band, run.scene.atlas.texels[i]) {
            (Some(d), Some(t)) => glam::Vec2::new(t.pos.x, t.pos.z).length() <= d,
            (Some(_), None) => false,
            (None, _) => true,
        };
        status[i] == Status::Full && near
    })
}

#[test]
fn photon_mapping_recovers_the_glossy_fold() {
    let run = planned();
    let est = run.outcome.photon.as_ref().expect("Method III ran");
    let e = errors(run, &est.maps, &est.status, None);
    eprintln!("Method III over {} fully estimated texels: {e:?}", e.texels);
    let covered = run.scene.atlas.covered();
    assert!(e.texels * 2 > covered, "only {} of {covered} texels fully estimated", e.texels);
    assert!(e.diffuse.rmse <= 0.02, "ρd RMSE {:.4} > 0.02", e.diffuse.rmse);
    assert!(e.specular.median_rel <= 0.20, "ρs median relative error {:.3} > 20%", e.specular.median_rel);
    assert!(e.roughness.median_rel <= 0.15, "α median relative error {:.3} > 15%", e.roughness.median_rel);
    // The fold is one material: its texels share the material's lobe. A texel keeps a lobe of its
    // own only where its observations reject the shared one, which noise alone should seldom
    // make them do (with the RGB channels of an observation counted as three degrees of
    // freedom, a third of the texels did, and ρs and α followed their noise).
    let own = est.own_lobe.iter().filter(|&&o| o).count();
    eprintln!("{own} of {} fully estimated texels keep their own lobe", e.texels);
    assert!(own * 10 <= e.texels, "{own} of {} fully estimated texels keep their own lobe", e.texels);
}

#[test]
fn interreflection_bias_near_the_fold_is_removed() {
    let run = planned();
    let photon = run.outcome.photon.as_ref().expect("Method III ran");
    let radiosity = run.outcome.radiosity.as_ref().expect("Method II ran");
    // The same texels for all three methods: those whose ρd Method III measured, within 2 cm.
    let bias = |maps: &ParamMaps| {
        let (mut sum, mut sum2, mut n) = (0f64, 0f64, 0f64);
        for (i, t) in run.scene.atlas.texels.iter().enumerate() {
            let Some(t) = t else { continue };
            let measured = matches!(photon.status[i], Status::Full | Status::DiffuseOnly);
            if !measured || glam::Vec2::new(t.pos.x, t.pos.z).length() > 0.02 {
                continue;
            }
            for c in 0..3 {
                let d = (maps.texels[i].rho_d[c] - run.truth.texels[i].rho_d[c]) as f64;
                sum += d;
                sum2 += d * d;
                n += 1.0;
            }
        }
        assert!(n >= 60.0, "only {} texel channels in the band", n);
        (sum / n, (sum2 / n).sqrt())
    };
    let (b1, r1) = bias(&run.outcome.local.maps);
    let (b2, r2) = bias(&radiosity.maps);
    let (b3, r3) = bias(&photon.maps);
    eprintln!("ρd within 2 cm of the fold: mean error / RMSE  I {b1:.4}/{r1:.4}  II {b2:.4}/{r2:.4}  III {b3:.4}/{r3:.4}");
    assert!(b1 > 0.02 && b2 > 0.01, "Methods I and II should overestimate near the fold: {b1:.4}, {b2:.4}");
    assert!(r3 <= r2 / 3.0, "Method III RMSE {r3:.4} > 1/3 of Method II's {r2:.4}");
    assert!(r3 <= r1 / 5.0, "Method III RMSE {r3:.4} > 1/5 of Method I's {r1:.4}");
}

#[test]
fn the_kept_iteration_has_the_least_residual_and_residuals_fall() {
    let r = &planned().outcome.report;
    let res = &r.residuals;
    // Ten passes at most; fewer only where the stopping rule found the residual settled.
    match r.stopped {
        Some(gpu_reflect::inverse::methods::Stop::Schedule { passes }) => {
            assert_eq!((passes, res.len()), (10, 10))
        }
        Some(gpu_reflect::inverse::methods::Stop::Converged { passes, .. }) => {
            assert!(passes == res.len() && (5..=10).contains(&passes), "{res:?}")
        }
        Some(
            gpu_reflect::inverse::methods::Stop::SmallGain { passes, gain, pass_gain }
            | gpu_reflect::inverse::methods::Stop::HeldOutGain { passes, gain, pass_gain },
        ) => {
            assert!(passes == res.len() && passes >= 2 && gain < pass_gain, "{res:?}")
        }
        // The fold is concave: its interreflected light is most of what Method III takes out.
        Some(
            ref s @ (gpu_reflect::inverse::methods::Stop::NoIndirect { .. }
            | gpu_reflect::inverse::methods::Stop::Convex { .. }),
        ) => {
            panic!("the fold {}", s.describe())
        }
        None => panic!("Method III did not say why it stopped"),
    }
    let chosen = r.chosen_iteration.expect("Method III chose an iteration");
    let min = res.iter().cloned().fold(f64::INFINITY, f64::min);
    // With the check on held-out lights (the default rule) the kept pass is the one that
    // predicts them best; without it, the one of least residual.
    let held: Vec<f64> = r.iterations.iter().filter_map(|i| i.held_out).collect();
    if held.len() == res.len() {
        let best = held.iter().cloned().fold(f64::INFINITY, f64::min);
        assert_eq!(held[chosen], best, "kept iteration {chosen} of {held:?} held out");
        assert!(
            r.validation.as_ref().is_some_and(|v| v.rel_rmse == best),
            "the report gives the kept pass's check"
        );
    } else {
        assert!(held.is_empty(), "a check on some passes only: {held:?}");
        assert_eq!(res[chosen], min, "kept iteration {chosen} of {res:?}");
    }
    let radiosity = r.residual_radiosity.expect("Method II residual");
    assert!(radiosity < r.residual_local, "Method II {radiosity} ≥ Method I {}", r.residual_local);
    // Below Method II's by a margin; not by more than the images' noise allows: the residual is
    // measured on the observations fitted, so a bound much lower would reward lobes fitted to
    // noise (at 0.8 it held only while a third of the texels did; the held-out relighting of
    // tests/demo.rs and tests/corner.rs is where Method III must win).
    assert!(
        min < radiosity * 0.9,
        "Method III's best residual {min} is not clearly below Method II's {radiosity}"
    );
    let late = res[res.len() / 2..].iter().sum::<f64>() / (res.len() - res.len() / 2) as f64;
    assert!(late < res[0], "residuals do not fall: {res:?}");
}

#[test]
fn plan_makes_nearly_every_texel_measurable() {
    let p = planned().outcome.report.plan.as_ref().expect("lights were planned");
    eprintln!("{}", p.summary());
    assert!(p.measurable_diffuse >= 99.0, "{}", p.summary());
    assert!(p.measurable_specular >= 85.0, "{}", p.summary());
    assert!(p.diffuse_lights <= p.lights.len() && p.lights.len() <= 16, "{}", p.summary());
}

#[test]
fn unobservable_highlights_are_interpolated_not_fitted() {
    // Only the bisector station (all diffuse-only) and plate A's station: plate B never shows a
    // highlight, so its texels must come out as "specular interpolated".
    let cap = Capture::load(fold_capture()).expect("capture");
    let light_of =
        |cam: &str, k: usize| cap.desc.shots.iter().filter(|s| s.camera == cam).nth(k).unwrap().light;
    let lights: Vec<usize> = (0..60)
        .step_by(7)
        .map(|k| light_of("mid", k))
        .chain((0..60).step_by(3).map(|k| light_of("a", k)))
        .collect();
    let run = estimate_fold(LightChoice::List(lights), 2);
    let est = run.outcome.photon.as_ref().expect("Method III ran");
    let (mut b_observed, mut b_interpolated, mut a_full) = (0, 0, 0);
    for (i, t) in run.scene.atlas.texels.iter().enumerate() {
        let Some(t) = t else { continue };
        let on_b = t.pos.x > 0.005;
        match (on_b, est.status[i]) {
            (true, Status::DiffuseOnly) => {
                b_observed += 1;
                b_interpolated += 1;
                let p = &est.maps.texels[i];
                assert!((p.rho_s - 0.12).abs() <= 0.12 * 0.25, "interpolated ρs {} at texel {i}", p.rho_s);
                assert!((p.alpha - 0.12).abs() <= 0.12 * 0.25, "interpolated α {} at texel {i}", p.alpha);
            }
            (true, Status::Full) => b_observed += 1,
            (false, Status::Full) => a_full += 1,
            _ => {}
        }
    }
    eprintln!("plate B: {b_interpolated} of {b_observed} observed texels interpolated; plate A: {a_full} fully estimated");
    assert!(b_observed > 1000 && b_interpolated * 100 >= b_observed * 98, "{b_interpolated} of {b_observed}");
    assert!(a_full > 1000, "plate A has only {a_full} fully estimated texels");
}

#[test]
fn compare_truth_as_estimate_has_zero_map_errors_and_noise_floor_images() {
    let gpu = common::gpu();
    let cap = Capture::load(fold_capture()).expect("capture");
    let mut list = cap.shot_list();
    list.shots = list.shots.into_iter().step_by(15).collect();
    let popts = gpu_reflect::gpu::photons::PhotonOptions { photons: 400_000, ..Default::default() };
    let truth_dir = cap.path("truth");
    let r =
        gpu_reflect::truth::compare::compare(&gpu, &cap, &truth_dir, Some(list), &popts).expect("compare");
    let all = r.params_all.expect("the capture has truth");
    assert_eq!(all.texels, estimate::load_scene(&cap).unwrap().atlas.covered());
    for e in [all.diffuse, all.specular, all.roughness] {
        assert_eq!((e.rmse, e.mae), (0.0, 0.0), "{all:?}");
    }
    // Truth re-rendered by the photon mapper vs the path tracer: only the two renderers' noise.
    eprintln!("{} shots: {:?}", r.shots, r.images);
    assert_eq!(r.shots, 12);
    assert!(r.images.rel_rmse < 0.05 && r.images.average.abs() < 1.0, "{:?}", r.images);
}

#[test]
fn the_adapter_and_the_host_give_the_same_estimate() {
    // `--backend gpu` and `--backend cpu`: the same paths, rays and gathers in WGSL and in Rust,
    // so the same loop but for the last bits of floating point.
    use gpu_reflect::gpu::Engine;
    let gpu = common::gpu();
    let cap = Capture::load(fold_capture()).expect("capture");
    let scene = estimate::load_scene(&cap).expect("scene");
    let run = |engine: Engine| {
        let mut opts =
            EstimateOptions { method: Method::Photon, lights: LightChoice::Plan, ..Default::default() };
        opts.photon.iterations = 3;
        opts.photon.stop_window = 0;
        opts.photon.photons.photons = 200_000;
        opts.photon.engine = engine;
        estimate::run(&gpu, &cap, &scene, &opts, |_| {}).expect("estimate")
    };
    let (device, host) = (run(Engine::Gpu), run(Engine::Cpu));
    assert_eq!(device.report.photon_engine, Some(Engine::Gpu));
    assert_eq!(host.report.photon_engine, Some(Engine::Cpu));
    let (a, b) = (device.report.residual_radiosity.unwrap(), host.report.residual_radiosity.unwrap());
    assert!((a / b - 1.0).abs() < 1e-3, "Method II residuals: adapter {a} vs host {b}");
    assert_eq!(device.report.residuals.len(), 3);
    for (a, b) in device.report.residuals.iter().zip(&host.report.residuals) {
        assert!((a / b - 1.0).abs() < 2e-3, "Method III residuals: adapter {a} vs host {b}");
    }
    let (a, b) = (&device.final_estimate().maps, &host.final_estimate().maps);
    let covered: Vec<usize> = (0..a.texels.len()).filter(|&i| scene.atlas.texels[i].is_some()).collect();
    let rms = (covered
        .iter()
        .map(|&i| {
            (0..3).map(|c| (a.texels[i].rho_d[c] - b.texels[i].rho_d[c]).powi(2) as f64).sum::<f64>() / 3.0
        })
        .sum::<f64>()
        / covered.len() as f64)
        .sqrt();
    assert!(rms < 2e-3, "ρd differs by {rms} RMS between the engines");
}
