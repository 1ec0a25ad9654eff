//! The planner's advice where the rig runs out: on the glossy fold without its middle station,
//! the plates' texels lack diffuse-only views; the plan names those regions and proposes a
//! station for each (visibility on the CPU BVH), and adding that station with its rig to the
//! capture makes them measurable when the plan is run again on the GPU's visibility.

mod common;

use gpu_reflect::capture::{Camera, Capture, Shot};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::gpu::trace_rays::RayTracer;
use gpu_reflect::inverse::estimate;
use gpu_reflect::inverse::observe::Geometry;
use gpu_reflect::inverse::plan::{self, Plan, PlanOptions};
use gpu_reflect::truth::synth::{self, SynthOptions};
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

/// On the duck the texel plan leaves the paints few views near their mirror direction; the
/// lights for the materials (found here on the true ρd, where `estimate` uses Method I's) add
/// the views a material still needs, counted as the plan counts them: the second body stripe's
/// views, summed here over its texels from the plan's per-light counts, are what the choice
/// reports, before and after.
#[test]
fn lights_for_materials_add_the_views_a_small_paint_needs() {
    use gpu_reflect::inverse::plan::materials::{for_materials, MATERIAL_VIEWS};
    let gpu = common::gpu();
    let dir = plan_only("duck", "material-lights");
    let (plan, _) = plan_of(&gpu, &dir);
    let truth =
        gpu_reflect::ParamMaps::truth_of(&Capture::load(&dir).unwrap()).unwrap().expect("synthetic truth");
    let rho_d: Vec<Option<[f32; 3]>> =
        plan.seen.iter().zip(&truth.texels).map(|(seen, t)| seen.then_some(t.rho_d)).collect();
    let chosen = for_materials(&plan, &rho_d, 8);
    assert!(!chosen.lights.is_empty() && chosen.lights.len() <= 8, "{:?}", chosen.summary());
    for (k, l) in chosen.lights.iter().enumerate() {
        assert!(!plan.lights.contains(l) && !chosen.lights[..k].contains(l), "light {l}: {chosen:?}");
    }
    let need = |views: usize| views.min(MATERIAL_VIEWS);
    let before: usize = chosen.materials.iter().map(|m| need(m.views_planned)).sum();
    let after: usize = chosen.materials.iter().map(|m| need(m.views)).sum();
    assert!(after > before, "{:?}", chosen.summary());
    // The second stripe (ρd 0.75, 0.35, 0.18), counted over its texels light by light.
    let stripe = [0.75f32, 0.35, 0.18];
    let near = |a: [f32; 3]| a.iter().zip(&stripe).all(|(x, y)| (x - y).abs() < 0.01);
    let m = chosen.materials.iter().find(|m| near(m.rho_d)).expect("the stripe is a material");
    let views = |lights: &[usize]| -> usize {
        plan.candidate_counts
            .iter()
            .filter(|(l, _)| lights.contains(l))
            .flat_map(|(_, c)| {
                c.iter().zip(&rho_d).filter(|(_, r)| r.is_some_and(near)).map(|(c, _)| c.1 as usize)
            })
            .sum()
    };
    let all: Vec<usize> = plan.lights.iter().chain(&chosen.lights).copied().collect();
    assert_eq!((m.views_planned, m.views), (views(&plan.lights), views(&all)), "{m:?}");
    assert!(m.views_planned < MATERIAL_VIEWS && m.views > m.views_planned, "{m:?}");
    // A smaller cap takes the same first lights; none adds none.
    assert_eq!(for_materials(&plan, &rho_d, 3).lights, chosen.lights[..3.min(chosen.lights.len())]);
    assert!(for_materials(&plan, &rho_d, 0).lights.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
