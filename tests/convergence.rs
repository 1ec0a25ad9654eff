//! Method III settles: on the 15-patch open box, the painted corner and the pig (with the
//! lights `estimate` adds for its materials), after the fifth iteration no run of 6 successive
//! residual changes alternates in sign with an amplitude above 3× the photon-noise scale, and no
//! texel's status changes after the first pass.
//!
//! The photon-noise scale is measured, not assumed: at the run's final estimate, fixed, the
//! residual is computed with the indirect light of single photon maps traced with different
//! seeds; its spread is the noise one photon map puts into the residual (each iteration's
//! indirect light averages several maps, so this is the larger scale).

mod common;

use gpu_reflect::capture::Capture;
use gpu_reflect::gpu::gather::Gatherer;
use gpu_reflect::gpu::photons::PhotonTracer;
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, Method};
use gpu_reflect::inverse::methods::indirect::photon::PhotonSource;
use gpu_reflect::inverse::methods::indirect::IndirectSource;
use gpu_reflect::inverse::methods::{self, Indirect, IterationStats};
use gpu_reflect::inverse::observe::{Geometry, Observations};
use gpu_reflect::inverse::photon::PhotonStages;
use gpu_reflect::studies::bench::planned_capture;
use gpu_reflect::truth::synth::SynthOptions;
use std::path::Path;

const ITERATIONS: usize = 16;

fn settles(name: &str, size: u32, max_lights: usize, material_lights: usize) {
    let gpu = common::gpu();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("convergence-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    let sopts = SynthOptions { size, image: 48, spp: 32, noise: 0.005, seed: 3, ..Default::default() };
    let (plan_dir, capture_dir) = (dir.join("plan"), dir.join("capture"));
    let lights =
        planned_capture(&gpu, name, (&plan_dir, &capture_dir), &sopts, (max_lights, material_lights), |_| {})
            .expect("plan and synthesise");
    assert!(
        lights.len() > max_lights || material_lights == 0,
        "{name}: no lights for the materials: {lights:?}"
    );
    let cap = Capture::load(dir.join("capture")).expect("capture");
    let scene = estimate::load_scene(&cap).expect("scene");
    let mut opts = EstimateOptions {
        method: Method::Photon,
        lights: LightChoice::List(lights.clone()),
        ..Default::default()
    };
    opts.photon.iterations = ITERATIONS;
    opts.photon.stop_window = 0;
    opts.photon.photons.photons = 400_000;
    // Seed 2 is the one under which the box oscillated with period 2 before its cause was found.
    opts.photon.photons.seed = 2;
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, |_| {}).expect("estimate");
    let r = &outcome.report;
    let pct = |r: &[f64]| r.iter().map(|v| format!("{:.3}", v * 100.0)).collect::<Vec<_>>().join(" ");
    eprintln!("{name}: residuals {}", pct(&r.residuals));
    assert_eq!(r.residuals.len(), ITERATIONS, "{name}: every iteration ran");
    let changes: Vec<u64> = r.iterations.iter().map(|i| i.status_changes).collect();
    assert!(
        changes.iter().skip(1).all(|c| *c == 0),
        "{name}: statuses changed after the first pass: {changes:?}"
    );

    // The photon-noise scale at the final estimate.
    let last = outcome.photon.as_ref().expect("Method III ran");
    let rays = RayTracer::new(&gpu).unwrap();
    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    let (tracer, gatherer) = (PhotonTracer::new(&gpu).unwrap(), Gatherer::new(&gpu).unwrap());
    let geo = Geometry::build(&gpu, &rays, &scene, &scene_gpu, &cap, &lights).unwrap();
    let obs = Observations::build(&scene, &cap, &geo, &lights).unwrap();
    let placer = gpu_reflect::gpu::store::StorePlacer::new(&gpu).unwrap();
    let stages = PhotonStages {
        gpu: &gpu,
        tracer: &tracer,
        placer: &placer,
        gatherer: &gatherer,
        rays: &rays,
        scene_gpu: &scene_gpu,
    };
    let single: Vec<f64> = (0..5u32)
        .map(|k| {
            let mut p = opts.photon.clone();
            p.photons.seed = 1000 + 77 * k;
            let mut source = PhotonSource::new(stages, &scene, &cap, &obs, &lights, &p).unwrap();
            let mut indirect = vec![Indirect::default(); obs.obs.len()];
            source.update(last, 0, &mut indirect, &mut IterationStats::default()).unwrap();
            methods::residual(&scene, &obs, &indirect, &last.status, &last.maps)
        })
        .collect();
    let mean = single.iter().sum::<f64>() / single.len() as f64;
    let sigma = (single.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (single.len() - 1) as f64).sqrt();
    eprintln!(
        "{name}: residual under single photon maps {}: noise scale {:.4} points",
        pct(&single),
        sigma * 100.0
    );

    let steps: Vec<f64> = r.residuals[5..].windows(2).map(|w| w[1] - w[0]).collect();
    for run in steps.windows(6) {
        let alternates = run.windows(2).all(|p| p[0] * p[1] < 0.0);
        let amplitude = run.iter().map(|c| c.abs()).fold(f64::INFINITY, f64::min);
        assert!(
            !(alternates && amplitude > 3.0 * sigma),
            "{name}: period-2 pattern {:?} (amplitude {:.4} points > 3 × noise {:.4}) in {}",
            run.iter().map(|c| format!("{:+.4}", c * 100.0)).collect::<Vec<_>>(),
            amplitude * 100.0,
            sigma * 100.0,
            pct(&r.residuals)
        );
    }
}

#[test]
fn method_iii_settles_on_the_fifteen_patch_box() {
    settles("box", 48, 8, 0);
}

#[test]
fn method_iii_settles_on_the_painted_corner() {
    settles("corner", 32, 8, 0);
}

/// With the lights `estimate` adds for the pig's materials: the snout's and the ground's few
/// views near the mirror direction made two materials of near ρd, and the texels between them,
/// swap lobes every pass (period 2) until a texel's material was chosen with the ρd each lobe
/// gives it, and kept within the materials' tolerance.
#[test]
fn method_iii_settles_on_the_pig() {
    settles("pig", 48, 8, 8);
}
