//! Forward rendering: direct light against the analytic Ward value on a plane, and the GPU
//! photon-mapping renderer against the independent CPU path tracer on a concave glossy scene.

mod common;

use glam::Vec3;
use gpu_reflect::capture::{Camera, Light as CaptureLight, Shot, ShotList};
use gpu_reflect::forward::render::{Light, Renderer};
use gpu_reflect::gpu::photons::PhotonOptions;
use gpu_reflect::model::lobe::Lobe;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::camera::Frame;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::pathtrace::{self, PathOptions};
use gpu_reflect::truth::synth;
use std::collections::BTreeMap;

fn shot_list(cam: Camera, light: CaptureLight) -> ShotList {
    ShotList {
        cameras: BTreeMap::from([("cam".to_string(), cam)]),
        lights: vec![light],
        shots: vec![Shot::new("cam", 0, "cam_l0.exr")],
    }
}

/// A `side`² view into the fold's concave side and a light beside the camera.
fn fold_view(side: u32) -> (Camera, CaptureLight) {
    let cam = Camera::look_at(
        glam::Vec3::from([0.05, 0.08, 0.45]),
        glam::Vec3::from([0.0, 0.0, 0.06]),
        glam::Vec3::from([0.0, 1.0, 0.0]),
        38.0,
        side,
        side,
    );
    (cam, CaptureLight::point(glam::Vec3::from([0.16, 0.1, 0.3]), glam::Vec3::from([0.05, 0.05, 0.05])))
}

#[test]
fn plane_direct_light_equals_the_analytic_ward_value() {
    plane_direct_light_equals_the_analytic_value(Lobe::Ward, 0.25, None);
}

/// The same for the coated lobe (shade_direct.wgsl's `brdf` against `model::lobe`).
#[test]
fn plane_direct_light_equals_the_analytic_coated_value() {
    plane_direct_light_equals_the_analytic_value(Lobe::Ggx { ior: 1.5 }, 1.0, None);
}

/// The same with a normal map tilted 10° off the plane's normal: the light shades as on a
/// plane facing that way (capture-format.md, normal.exr), the geometry stays the plane's.
#[test]
fn plane_direct_light_follows_a_tilted_normal_map() {
    let n = glam::Quat::from_rotation_x(10f32.to_radians()) * Vec3::Z;
    plane_direct_light_equals_the_analytic_value(Lobe::Ward, 0.25, Some(n));
}

fn plane_direct_light_equals_the_analytic_value(lobe: Lobe, rho_s: f32, normal: Option<Vec3>) {
    let gpu = common::gpu();
    let scene = Scene::new(synth::plane(1.0, 4), 16, 16);
    let mut maps = ParamMaps::uniform(16, 16, [0.5, 0.4, 0.3], rho_s, 0.12).with_lobe(lobe);
    maps.texels.iter_mut().for_each(|t| t.set_normal(normal));
    let cam = Camera::look_at(
        glam::Vec3::from([0.2, 0.3, 1.5]),
        glam::Vec3::from([0.0, 0.0, 0.0]),
        glam::Vec3::from([0.0, 1.0, 0.0]),
        40.0,
        96,
        80,
    );
    let light = CaptureLight::point(glam::Vec3::from([-0.25, 0.3, 0.9]), glam::Vec3::from([1.0, 0.8, 1.2]));
    let list = shot_list(cam.clone(), light.clone());
    let renderer = Renderer::new(&gpu).unwrap();
    let img = renderer
        .render_shots(&gpu, &scene, &maps, &list, Light::Direct, &PhotonOptions::default(), |_, _| {})
        .unwrap();
    let frame = Frame::new(&cam);
    let n = normal.unwrap_or(Vec3::Z);
    let gpu_reflect::capture::Emitter::Point { position: lp, intensity: li } = light.emitter() else {
        unreachable!()
    };
    let mut checked = 0;
    let mut specular_seen = 0.0f32;
    for py in 0..cam.height {
        for px in 0..cam.width {
            let d = frame.ray(px, py);
            let t = -frame.origin.z / d.z;
            let p = frame.origin + d * t;
            let got = Vec3::from(img[0].pixels[(py * cam.width + px) as usize]);
            if t <= 0.0 || p.x.abs() > 0.499 || p.y.abs() > 0.499 {
                if p.x.abs() > 0.501 || p.y.abs() > 0.501 || t <= 0.0 {
                    assert_eq!(got, Vec3::ZERO, "pixel ({px}, {py}) sees no surface but is not 0");
                }
                continue;
            }
            let to = lp - p;
            let wl = to.normalize();
            let e = li * n.dot(wl).max(0.0) / to.length_squared();
            let want = lobe.brdf(&maps.texels[0], n, wl, -d) * e;
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() <= 1e-3 * want[c],
                    "pixel ({px}, {py}) channel {c}: {} vs analytic {}",
                    got[c],
                    want[c]
                );
            }
            specular_seen = specular_seen.max(maps.texels[0].rho_s * lobe.at(n, wl, -d, 0.12) * e.x);
            checked += 1;
        }
    }
    assert!(checked > 3000, "only {checked} pixels on the plane");
    assert!(specular_seen > 0.1, "the view never sees the highlight; the test would not check the lobe");
}

#[test]
fn gpu_render_matches_the_independent_path_tracer_on_a_glossy_fold() {
    let gpu = common::gpu();
    let scene = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let maps = ParamMaps::uniform(32, 32, [0.75, 0.6, 0.45], 0.2, 0.18);
    let (cam, light) = fold_view(48);
    let list = shot_list(cam.clone(), light.clone());
    let renderer = Renderer::new(&gpu).unwrap();
    let opts = PhotonOptions { photons: 2_000_000, seed: 3, target_count: 200.0, ..Default::default() };
    let ours =
        renderer.render_shots(&gpu, &scene, &maps, &list, Light::Global, &opts, |_, _| {}).unwrap().remove(0);
    let direct =
        renderer.render_shots(&gpu, &scene, &maps, &list, Light::Direct, &opts, |_, _| {}).unwrap().remove(0);
    let frame = Frame::new(&cam);
    let truth = pathtrace::render(
        &scene,
        &maps,
        &frame,
        &light.emitter(),
        &PathOptions { spp: 512, ..Default::default() },
    );
    let lit = |i: usize| truth.pixels[i].iter().any(|&v| v > 0.0);
    let indirect_share = {
        let (mut ind, mut tot) = (0.0, 0.0);
        for i in 0..truth.pixels.len() {
            ind += (ours.pixels[i][1] - direct.pixels[i][1]) as f64;
            tot += truth.pixels[i][1] as f64;
        }
        ind / tot
    };
    let e = common::rel_rmse(&ours.pixels, &truth.pixels, lit);
    if e > 0.05 {
        common::dump("glossy_fold", &ours, &truth);
    }
    assert!(
        indirect_share > 0.1,
        "indirect light is only {:.1}% of the image; the scene tests too little",
        indirect_share * 100.0
    );
    assert!(
        e <= 0.05,
        "relative RMSE {:.2}% over lit pixels (indirect share {:.0}%)",
        e * 100.0,
        indirect_share * 100.0
    );
    eprintln!("relative RMSE {:.2}%, indirect share {:.0}%", e * 100.0, indirect_share * 100.0);
}

#[test]
fn gpu_direct_shading_matches_the_cpu_reference() {
    gpu_direct_shading_matches_the_cpu_reference_with(false);
}

/// The same with a normal map (every texel's normal turned off the mesh's by a pattern).
#[test]
fn gpu_direct_shading_with_a_normal_map_matches_the_cpu_reference() {
    gpu_direct_shading_matches_the_cpu_reference_with(true);
}

fn gpu_direct_shading_matches_the_cpu_reference_with(normal_map: bool) {
    use gpu_reflect::gpu::scene::SceneGpu;
    use gpu_reflect::gpu::shade::{shade_params, DirectShader};
    use gpu_reflect::model::layout::GatherQuery;
    let gpu = common::gpu();
    let scene = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let mut maps = ParamMaps::uniform(32, 32, [0.6, 0.5, 0.4], 0.3, 0.1);
    if normal_map {
        for (t, p) in maps.texels.iter_mut().enumerate() {
            if let Some(x) = scene.atlas.texels[t] {
                let turn = glam::Quat::from_rotation_y(0.2 * (t as f32 * 0.7).sin());
                p.set_normal(Some(turn * x.normal));
            }
        }
    }
    let cam = Camera::look_at(
        glam::Vec3::from([0.03, 0.1, 0.45]),
        glam::Vec3::from([0.0, 0.0, 0.06]),
        glam::Vec3::from([0.0, 1.0, 0.0]),
        40.0,
        40,
        36,
    );
    let frame = Frame::new(&cam);
    let light = gpu_reflect::capture::Emitter::Point {
        position: Vec3::new(0.14, 0.12, 0.3),
        intensity: Vec3::new(0.05, 0.04, 0.06),
    };
    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    let params = gpu.storage("params", &maps.texels).unwrap();
    let shader = DirectShader::new(&gpu).unwrap();
    let mut enc = gpu.encoder();
    let on = gpu_reflect::gpu::GpuScene { gpu: &gpu, scene: &scene, scene_gpu: &scene_gpu };
    let view = shader.record(on, &mut enc, &params, &frame, &light).unwrap();
    gpu.submit_wait(enc).unwrap();
    let direct: Vec<[f32; 4]> = gpu.read(&view.direct, view.count as usize).unwrap();
    let queries: Vec<GatherQuery> = gpu.read(&view.queries, view.count as usize).unwrap();
    let (cpu_direct, cpu_queries) = gpu_reflect::cpu::shade_direct::shade_direct(
        &scene.bvh,
        &maps.texels,
        &shade_params(&scene, &frame, &light),
    );
    let mut lit = 0;
    for i in 0..direct.len() {
        assert_eq!(queries[i].texel, cpu_queries[i].texel, "pixel {i}: texel");
        for c in 0..3 {
            let (g, r) = (direct[i][c], cpu_direct[i][c]);
            // Same formula in f32; FMA contraction on the GPU changes the last bits only.
            assert!((g - r).abs() <= 1e-4 * r.abs() + 1e-7, "pixel {i} channel {c}: GPU {g} vs CPU {r}");
        }
        lit += (cpu_direct[i][0] > 0.0) as usize;
    }
    assert!(lit > 500, "only {lit} lit pixels");
}

/// Several estimates rendered from one photon map per light (traced with the last, re-weighted to
/// the others): the last is exactly what it gives rendered alone, and another matches its own
/// separately traced render within photon noise; both agree with the path tracer.
#[test]
fn estimates_rendered_together_match_each_rendered_alone() {
    let gpu = common::gpu();
    let scene = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let dull = ParamMaps::uniform(32, 32, [0.9, 0.8, 0.7], 0.05, 0.3);
    let glossy = ParamMaps::uniform(32, 32, [0.6, 0.5, 0.4], 0.25, 0.12);
    let (cam, light) = fold_view(40);
    let list = shot_list(cam.clone(), light.clone());
    // Re-weighting is the adapter's: this renderer keeps every map there.
    let renderer = Renderer::on(&gpu, gpu_reflect::gpu::Engine::Gpu).unwrap();
    let opts = PhotonOptions { photons: 1_000_000, seed: 5, target_count: 128.0, ..Default::default() };
    let together = renderer
        .render_shots_each(&gpu, &scene, &[&dull, &glossy], &list, Light::Global, &opts, |_, _| {})
        .unwrap();
    let alone = |maps: &ParamMaps| {
        renderer.render_shots(&gpu, &scene, maps, &list, Light::Global, &opts, |_, _| {}).unwrap().remove(0)
    };
    assert_eq!(together[1][0].pixels, alone(&glossy).pixels, "the traced estimate is rendered as alone");
    let lit = |i: usize| together[0][0].pixels[i].iter().any(|&v| v > 0.0);
    let reweighted = common::rel_rmse(&together[0][0].pixels, &alone(&dull).pixels, lit);
    let frame = Frame::new(&cam);
    let truth = pathtrace::render(
        &scene,
        &dull,
        &frame,
        &light.emitter(),
        &PathOptions { spp: 256, ..Default::default() },
    );
    let against_truth = common::rel_rmse(&together[0][0].pixels, &truth.pixels, lit);
    eprintln!("re-weighted vs traced alone {reweighted:.4}, vs path tracer {against_truth:.4}");
    assert!(reweighted < 0.03, "re-weighted render differs from its own trace by {reweighted}");
    assert!(against_truth < 0.06, "re-weighted render differs from the path tracer by {against_truth}");
    // One estimate on the host (its photons traced and gathered by the CPU twins): the same
    // image but where float rounding flips a photon path's branch.
    let host = Renderer::on(&gpu, gpu_reflect::gpu::Engine::Cpu).unwrap();
    let on_host =
        host.render_shots(&gpu, &scene, &glossy, &list, Light::Global, &opts, |_, _| {}).unwrap().remove(0);
    let lit = |i: usize| together[1][0].pixels[i].iter().any(|&v| v > 0.0);
    let engines = common::rel_rmse(&on_host.pixels, &together[1][0].pixels, lit);
    eprintln!("host vs adapter {engines:e}");
    assert!(engines < 0.005, "the host's render differs from the adapter's by {engines}");
}
