//! The concave, non-uniform round trip: the painted box corner (three glossy plates at right
//! angles, five materials) → independent CPU path tracer (512 paths per pixel, 0.5% sensor
//! noise) → planned lights → Methods I–III → relit under lights the plan did not use, against
//! the path-traced images of those lights.

mod common;

use gpu_reflect::capture::Capture;
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, Method};
use gpu_reflect::truth::compare;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::Path;

#[test]
fn photon_mapping_relights_the_painted_corner_under_held_out_lights() {
    let gpu = common::gpu();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("inverse-corner");
    let _ = std::fs::remove_dir_all(&dir);
    let capture_dir = dir.join("capture");
    // Two image pixels per texel: a texel's observation is its own surface, not a blend with
    // its neighbour's material.
    let sopts = SynthOptions { size: 32, image: 64, spp: 512, noise: 0.005, seed: 5, ..Default::default() };
    synth::write_capture("corner", &capture_dir, &sopts, |_, _| {}).expect("synthesise the corner");
    let cap = Capture::load(&capture_dir).expect("capture");
    let scene = estimate::load_scene(&cap).expect("scene");

    let mut opts =
        EstimateOptions { method: Method::Photon, lights: LightChoice::Plan, ..Default::default() };
    opts.photon.iterations = 10;
    opts.photon.photons.photons = 200_000;
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, |l| eprintln!("{l}")).expect("estimate");
    let est_dir = dir.join("estimate");
    estimate::write(&est_dir, &outcome, &cap, &scene).expect("write the estimate");

    // The five painted materials come back as materials with their own lobes.
    let truth = [
        ([0.7, 0.2, 0.15], 0.15, 0.08),
        ([0.8, 0.75, 0.6], 0.08, 0.15),
        ([0.2, 0.3, 0.7], 0.1, 0.1),
        ([0.25, 0.6, 0.3], 0.12, 0.12),
        ([0.55, 0.55, 0.55], 0.05, 0.2),
    ];
    let found = &outcome.report.materials;
    for (rho_d, rho_s, alpha) in truth {
        let d = |m: &gpu_reflect::inverse::methods::materials::Material| {
            (0..3).map(|c| (m.rho_d[c] - rho_d[c]).powi(2)).sum::<f32>()
        };
        let m = found.iter().min_by(|a, b| d(a).total_cmp(&d(b))).expect("materials were found");
        eprintln!("truth {rho_d:?} ρs {rho_s} α {alpha}: material {m:?}");
        assert!(d(m).sqrt() < 0.05, "no material near ρd {rho_d:?}: {found:?}");
        assert!((m.rho_s - rho_s).abs() <= 0.2 * rho_s, "ρs {} for truth {rho_s}", m.rho_s);
        assert!((m.alpha - alpha).abs() <= 0.15 * alpha, "α {} for truth {alpha}", m.alpha);
    }

    // Relight under every 24th shot whose light the plan did not use.
    let used = &outcome.report.lights;
    let mut list = cap.shot_list();
    list.shots = list.shots.into_iter().filter(|s| !used.contains(&s.light)).skip(3).step_by(24).collect();
    let held_out = list.shots.len();
    assert!(held_out >= 8, "{held_out} held-out shots");
    // A relighting fine enough that its own photon noise stays well below the criterion.
    let popts = PhotonOptions { photons: 4_000_000, target_count: 256.0, seed: 99, ..Default::default() };
    let photon = compare::compare(&gpu, &cap, &est_dir, Some(list.clone()), &popts).expect("relight III");
    let radiosity = compare::compare(&gpu, &cap, &est_dir.join("methods/radiosity"), Some(list), &popts)
        .expect("relight II");
    eprintln!("{held_out} held-out shots: III {:?}; II {:?}", photon.images, radiosity.images);
    assert!(photon.images.rel_rmse <= 0.03, "Method III relit rel. RMSE {:.4}", photon.images.rel_rmse);
    assert!(
        radiosity.images.variance >= 10.0 * photon.images.variance,
        "variance of differences: II {:.1}, III {:.1}",
        radiosity.images.variance,
        photon.images.variance
    );
}
