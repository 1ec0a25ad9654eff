//! The planner's advice where the rig runs out: on the glossy fold without its middle station,
//! the plates' texels lack diffuse-only views; the plan names those regions and proposes a
//! station for each (visibility on the CPU BVH), and adding that station with its rig to the
//! capture makes them measurable when the plan is run again on the GPU's visibility.

mod common;

use gpu_reflect::capture::{Camera, Capture, Shot};
use gpu_reflect::estimate;
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::observe::Geometry;
use gpu_reflect::plan::{self, Plan, PlanOptions};
use gpu_reflect::synth::{self, SynthOptions};
use std::path::Path;

fn plan_of(gpu: &gpu_reflect::gpu::GpuContext, dir: &Path) -> (Plan, gpu_reflect::scene::Scene) {
    plan_with(gpu, dir, &PlanOptions::default())
}

fn plan_with(
    gpu: &gpu_reflect::gpu::GpuContext,
    dir: &Path,
    opts: &PlanOptions,
) -> (Plan, gpu_reflect::scene::Scene) {
    let capture = Capture::load(dir).unwrap();
    let scene = estimate::load_scene(&capture).unwrap();
    let tracer = RayTracer::new(gpu).unwrap();
    let scene_gpu = SceneGpu::new(gpu, &scene).unwrap();
    let candidates = estimate::shot_lights(&capture);
    let geo = Geometry::build(gpu, &tracer, &scene, &scene_gpu, &capture, &candidates).unwrap();
    (plan::plan(&scene, &capture, &geo, &candidates, opts), scene)
}

/// The built-in `scene` at 32² texels, without images (planning needs geometry only), in a
/// fresh folder named by `tag`.
fn plan_only(scene: &str, tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gpu-reflect-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = SynthOptions { size: 32, plan_only: true, ..Default::default() };
    synth::write_capture(scene, &dir, &opts, |_, _| {}).unwrap();
    dir
}

fn edit(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let path = dir.join("capture.json");
    let mut desc: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    f(&mut desc);
    std::fs::write(&path, serde_json::to_vec_pretty(&desc).unwrap()).unwrap();
}

#[test]
fn plan_names_what_the_rig_cannot_measure_and_a_station_that_would() {
    let gpu = common::gpu();
    let dir = plan_only("fold-glossy", "advice");
    // Without the station on the bisector, the two plate stations see each plate 8° off its
    // normal: highlights, but no diffuse-only view of most texels.
    edit(&dir, |d| {
        d["cameras"].as_object_mut().unwrap().remove("mid");
        let shots = d["shots"].as_array_mut().unwrap();
        shots.retain(|s| s["camera"] != "mid");
    });
    let (before, scene) = plan_of(&gpu, &dir);
    let covered = scene.atlas.covered();
    let listed: usize = before.unmeasurable.iter().map(|r| r.texels).sum();
    assert!(
        listed * 10 >= covered * 3,
        "only {listed} of {covered} texels listed: {:?}",
        before.unmeasurable
    );
    let region = &before.unmeasurable[0];
    assert!(region.no_diffuse * 2 > region.texels, "{region:?}");
    assert!(
        region.station.measurable * 2 > region.texels,
        "the proposed station helps too little: {region:?}"
    );
    let lines = before.advice_lines();
    assert!(lines.len() == before.unmeasurable.len() + 1 && lines[1].contains("a station at"), "{lines:?}");

    // Add that station and its rig, and plan again: the GPU's visibility must agree.
    let s = &region.station;
    let camera = Camera::look_at(s.position.into(), s.look_at.into(), glam::Vec3::Y, s.fov_y_deg, 256, 256);
    edit(&dir, |d| {
        let first = d["lights"].as_array().unwrap().len();
        let rig = synth::rig(&camera, 1.0);
        d["cameras"]["advised"] = serde_json::to_value(&camera).unwrap();
        for (k, light) in rig.iter().enumerate() {
            d["lights"].as_array_mut().unwrap().push(serde_json::to_value(light).unwrap());
            let shot = Shot {
                camera: "advised".into(),
                light: first + k,
                image: format!("images/advised_{k}.exr"),
                ..Default::default()
            };
            d["shots"].as_array_mut().unwrap().push(serde_json::to_value(&shot).unwrap());
        }
    });
    let (after, _) = plan_of(&gpu, &dir);
    let gained = (after.measurable_all[1] - before.measurable_all[1]) / 100.0 * before.visible as f64;
    assert!(
        gained >= 0.8 * s.measurable as f64,
        "the advised station made {gained:.0} texels measurable, the advice promised {}",
        s.measurable
    );
    assert!(after.unmeasurable.iter().map(|r| r.texels).sum::<usize>() < listed);
    let _ = std::fs::remove_dir_all(&dir);
}

/// On the duck the default plan stops at 16 lights, well short of the highlights every
/// candidate light gives; it says how many lights give them all, and a plan with that many and
/// no least gain does.
#[test]
fn plan_says_how_many_lights_give_all_the_candidates_measure() {
    let gpu = common::gpu();
    let dir = plan_only("duck", "lights-for-all");
    let (short, _) = plan_of(&gpu, &dir);
    assert!(short.lights_for_all > short.lights.len(), "{short:?}");
    assert!(short.measurable_all[1] > short.measurable_specular + 1.0, "{}", short.summary());
    let hint = format!("--max-lights {} --min-gain 0", short.lights_for_all);
    assert!(short.summary().contains(&hint), "{}", short.summary());
    let every = PlanOptions { max_lights: short.lights_for_all, min_gain: 0.0, ..Default::default() };
    let (full, _) = plan_with(&gpu, &dir, &every);
    assert_eq!(full.lights.len(), short.lights_for_all);
    assert!((full.measurable_specular - short.measurable_all[1]).abs() < 1e-9, "{}", full.summary());
    assert!(!full.summary().contains("--min-gain 0"), "{}", full.summary());
    let _ = std::fs::remove_dir_all(&dir);
}
