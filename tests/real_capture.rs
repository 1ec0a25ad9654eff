//! Real captures: the look-alike of the first real photo set (a glossy ball's scanned front half,
//! a long lens 10 m away with fx ≠ fy and an off-centre principal point, 64 lights 1 km away or
//! directional, 16-bit PNGs whose highlights clip) runs end to end, and the version-2 fields
//! behave as capture-format.md says.

mod common;

use glam::Vec3;
use gpu_reflect::capture::{Camera, Capture, Light, ShotList};
use gpu_reflect::forward::render::{Light as Mode, Renderer};
use gpu_reflect::gpu::photons::{photon_params, PhotonOptions, PhotonTracer};
use gpu_reflect::gpu::scene::SceneGpu;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, Method};
use gpu_reflect::model::layout::Photon;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::camera::Frame;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::compare;
use gpu_reflect::truth::pathtrace::{self, PathOptions};
use gpu_reflect::truth::synth::{self, ImageKind, SynthOptions};
use std::path::Path;

/// The ball look-alike at test size: 64² texels, 128² images, with 2% sensor noise per pixel as
/// photographs have. The truth maps' own re-render error is then that noise: the floor that an
/// estimate is measured against, as the real capture's truth was (without noise the truth maps
/// re-render their own path-traced images to 0.01%, which no estimate from pixels can reach).
fn ball_capture(scene: &str, dir: &Path) -> Capture {
    let sopts = SynthOptions {
        size: 64,
        image: 128,
        spp: 8,
        seed: 3,
        noise: 0.02,
        images: ImageKind::Png16,
        ..Default::default()
    };
    synth::write_capture(scene, dir, &sopts, |_, _| {}).expect("synthesise the ball");
    Capture::load(dir).expect("load the ball")
}

/// Every 8th light is held out for relighting.
fn split(cap: &Capture) -> (Vec<usize>, ShotList) {
    let used = (0..cap.desc.lights.len()).filter(|l| l % 8 != 3).collect();
    let mut held = cap.shot_list();
    held.shots.retain(|s| s.light % 8 == 3);
    (used, held)
}

#[test]
fn the_real_capture_lookalike_runs_method_iii_and_relights_without_holes() {
    let gpu = common::gpu();
    let dir = common::fresh_dir("real-ball");
    let cap = ball_capture("ball", &dir.join("capture"));
    // The look-alike is what the real capture was: clipped highlights in its shots.
    let clipped: usize = (0..cap.desc.shots.len()).map(|i| cap.shot_image(i).unwrap().clipped).sum();
    assert!(clipped > 0, "the look-alike has no clipped pixel");
    let scene = estimate::load_scene(&cap).unwrap();
    let (used, held) = split(&cap);
    let mut opts =
        EstimateOptions { method: Method::Photon, lights: LightChoice::List(used), ..Default::default() };
    opts.photon.iterations = 3;
    opts.photon.photons.photons = 100_000;
    // Method III's photon pass used to fail here: a convex object stores no photon. Made to run
    // (no stopping rule), its one pass gathers nothing.
    let forced = EstimateOptions {
        photon: gpu_reflect::inverse::photon::PhotonMethodOptions {
            iterations: 1,
            stop_window: 0,
            ..opts.photon.clone()
        },
        ..opts.clone()
    };
    let one = estimate::run(&gpu, &cap, &scene, &forced, |l| eprintln!("{l}")).expect("Method III runs");
    assert_eq!(one.report.residuals.len(), 1);
    // At the defaults a convex ball, which sends no light back onto itself, does not run Method
    // III at all (no hemisphere ray of Method II's links comes back) and keeps Method II's maps.
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, |l| eprintln!("{l}")).expect("the estimate runs");
    let stopped = outcome.report.stopped.clone();
    assert!(
        matches!(stopped, Some(gpu_reflect::inverse::methods::Stop::Convex { hit_share }) if hit_share <= gpu_reflect::inverse::methods::CONVEX_HITS),
        "{stopped:?}"
    );
    assert_eq!(outcome.report.residuals.len(), 1);
    let (ours, method_ii) = (&outcome.final_estimate().maps, &outcome.radiosity.as_ref().unwrap().maps);
    assert!(ours
        .texels
        .iter()
        .zip(&method_ii.texels)
        .all(|(a, b)| a.rho_d == b.rho_d && a.rho_s == b.rho_s && a.alpha == b.alpha));
    let est_dir = dir.join("estimate");
    estimate::write(&est_dir, &outcome, &cap, &scene).unwrap();
    let est = ParamMaps::load(&est_dir, 64, 64).unwrap();

    // No holes: every pixel that sees the lit surface in the independent render of the truth is
    // lit in ours, direct-only and photon-mapped alike.
    let truth = ParamMaps::load(&dir.join("capture/truth"), 64, 64).unwrap();
    let renderer = Renderer::new(&gpu).unwrap();
    let popts = PhotonOptions { photons: 200_000, seed: 5, ..Default::default() };
    for mode in [Mode::Direct, Mode::Global] {
        let ours = renderer.render_shots(&gpu, &scene, &est, &held, mode, &popts, |_, _| {}).expect("render");
        for (shot, img) in held.shots.iter().zip(&ours) {
            let frame = Frame::new(&held.cameras[&shot.camera]);
            let light = held.lights[shot.light].emitter();
            let want = pathtrace::render_parts(
                &scene,
                &truth,
                &frame,
                &light,
                &PathOptions { spp: 2, ..Default::default() },
                true,
            );
            let (mut seen, mut holes) = (0, 0);
            for (a, b) in img.pixels.iter().zip(&want.pixels) {
                if b.iter().any(|v| *v > 1e-6) {
                    seen += 1;
                    holes += a.iter().all(|v| *v <= 0.0) as usize;
                }
            }
            if holes > 0 {
                common::dump("real-ball-holes", img, &want);
            }
            assert!(seen > 5000, "only {seen} pixels see the lit ball");
            assert_eq!(
                holes, 0,
                "{mode:?}: {holes} of {seen} pixels that see the ball are black ({})",
                shot.image
            );
        }
    }

    // Relit under the held-out lights: within 2× the truth maps' own re-render error.
    let relit = compare::compare(&gpu, &cap, &est_dir, Some(held.clone()), &popts).unwrap();
    let own = compare::compare(&gpu, &cap, &dir.join("capture/truth"), Some(held), &popts).unwrap();
    eprintln!(
        "relit rel. RMSE: estimate {:.4}, truth maps {:.4}",
        relit.images.rel_rmse, own.images.rel_rmse
    );
    assert!(
        relit.images.rel_rmse <= 2.0 * own.images.rel_rmse,
        "relit rel. RMSE {:.4} against the truth maps' own {:.4}",
        relit.images.rel_rmse,
        own.images.rel_rmse
    );
    // The highlight is recovered, not widened by clipped pixels or far lights.
    let m = outcome.report.materials.iter().map(|m| m.alpha).fold(0.0f32, f32::max);
    assert!((m - 0.08).abs() <= 0.02, "pooled α {m} for truth 0.08");
}

#[test]
fn directional_lights_estimate_like_their_far_point_twins() {
    let gpu = common::gpu();
    let dir = common::fresh_dir("real-ball-directional");
    let cap = ball_capture("ball-directional", &dir.join("capture"));
    let scene = estimate::load_scene(&cap).unwrap();
    let (used, held) = split(&cap);
    let mut opts =
        EstimateOptions { method: Method::Photon, lights: LightChoice::List(used), ..Default::default() };
    opts.photon.iterations = 2;
    opts.photon.photons.photons = 50_000;
    let outcome =
        estimate::run(&gpu, &cap, &scene, &opts, |_| {}).expect("estimate under directional lights");
    let est_dir = dir.join("estimate");
    estimate::write(&est_dir, &outcome, &cap, &scene).unwrap();
    let popts = PhotonOptions { photons: 100_000, seed: 5, ..Default::default() };
    let relit = compare::compare(&gpu, &cap, &est_dir, Some(held.clone()), &popts).unwrap();
    let own = compare::compare(&gpu, &cap, &dir.join("capture/truth"), Some(held), &popts).unwrap();
    eprintln!("directional: relit {:.4}, truth maps {:.4}", relit.images.rel_rmse, own.images.rel_rmse);
    assert!(relit.images.rel_rmse <= 2.0 * own.images.rel_rmse);
}

/// A directional light's photons leave the bounding sphere's disc with power E·πr²/N: on the
/// glossy fold the photon-mapped render matches the independent path tracer, and the GPU's
/// photons are the CPU reference's.
#[test]
fn directional_photon_emission_matches_the_path_tracer_and_the_cpu_reference() {
    let gpu = common::gpu();
    let scene = Scene::new(synth::fold(0.2, 8, 32), 32, 32);
    let maps = ParamMaps::uniform(32, 32, [0.75, 0.6, 0.45], 0.2, 0.18);
    let cam = Camera::look_at(Vec3::new(0.05, 0.08, 0.45), Vec3::new(0.0, 0.0, 0.06), Vec3::Y, 38.0, 48, 48);
    let light = Light::directional(Vec3::new(0.4, 0.25, 0.9), Vec3::splat(0.6));
    let list = ShotList {
        cameras: [("cam".to_string(), cam.clone())].into(),
        lights: vec![light.clone()],
        shots: vec![gpu_reflect::capture::Shot::new("cam", 0, "x.exr")],
    };
    let renderer = Renderer::new(&gpu).unwrap();
    let opts = PhotonOptions { photons: 2_000_000, seed: 3, target_count: 200.0, ..Default::default() };
    let ours =
        renderer.render_shots(&gpu, &scene, &maps, &list, Mode::Global, &opts, |_, _| {}).unwrap().remove(0);
    let frame = Frame::new(&cam);
    let truth = pathtrace::render(
        &scene,
        &maps,
        &frame,
        &light.emitter(),
        &PathOptions { spp: 512, ..Default::default() },
    );
    let e = common::rel_rmse(&ours.pixels, &truth.pixels, |i| truth.pixels[i].iter().any(|&v| v > 0.0));
    if e > 0.05 {
        common::dump("directional_fold", &ours, &truth);
    }
    assert!(e <= 0.05, "photon-mapped render vs path tracer under a directional light: {:.2}%", e * 100.0);

    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    let params = gpu.storage("params", &maps.texels).unwrap();
    let tracer = PhotonTracer::new(&gpu).unwrap();
    let popts = PhotonOptions { photons: 60_000, seed: 9, ..Default::default() };
    let emitter = light.emitter();
    let p = photon_params(&scene, &emitter, None, &popts, 0, popts.photons, 400_000);
    let (cpu, _) = gpu_reflect::cpu::trace_photons::trace_photons(&scene.bvh, &maps.texels, &p, &[]);
    let map = tracer.trace(&gpu, &scene, &scene_gpu, &params, &emitter, &popts).unwrap();
    let gpu_photons: Vec<Photon> =
        map.chunks.iter().flat_map(|c| gpu.read::<Photon>(&c.photons, c.count as usize).unwrap()).collect();
    assert!(cpu.len() > 2000, "{} photons", cpu.len());
    let by_key: std::collections::HashMap<u32, &Photon> = gpu_photons.iter().map(|p| (p.key, p)).collect();
    let matched = cpu
        .iter()
        .filter(|c| by_key.get(&c.key).is_some_and(|g| Vec3::from(g.pos).distance(Vec3::from(c.pos)) < 1e-4))
        .count();
    assert!(matched as f64 >= 0.98 * cpu.len() as f64, "{matched} of {} CPU photons matched", cpu.len());
}

/// Far point lights and directional lights agree: a point light 1 km away and the directional
/// light with the same direction and irradiance give the same direct-light render.
#[test]
fn a_far_point_light_renders_as_its_directional_twin() {
    let gpu = common::gpu();
    let dir = Vec3::new(0.3, -0.2, 0.93).normalize();
    let scene = Scene::new(synth::hemisphere(0.05, 32, 32), 64, 64);
    let maps = ParamMaps::uniform(64, 64, [0.6, 0.4, 0.3], 0.2, 0.1);
    let cam = Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 0.78, 96, 96);
    let list = ShotList {
        cameras: [("cam".to_string(), cam)].into(),
        lights: vec![Light::point(dir * 1000.0, Vec3::splat(1.0e6)), Light::directional(dir, Vec3::ONE)],
        shots: vec![
            gpu_reflect::capture::Shot::new("cam", 0, "a.exr"),
            gpu_reflect::capture::Shot::new("cam", 1, "b.exr"),
        ],
    };
    let renderer = Renderer::new(&gpu).unwrap();
    let imgs = renderer
        .render_shots(&gpu, &scene, &maps, &list, Mode::Direct, &PhotonOptions::default(), |_, _| {})
        .unwrap();
    let e = common::rel_rmse(&imgs[0].pixels, &imgs[1].pixels, |_| true);
    // 1/d² varies by ±2r/d = 10⁻⁴ over the ball.
    assert!(e < 1e-3, "far point vs directional: {e}");
    let lit = imgs[1].pixels.iter().filter(|p| p[0] > 0.0).count();
    assert!(lit > 3000, "{lit} lit pixels");
}

/// Median of `values`.
fn median(mut values: Vec<f32>) -> f32 {
    values.sort_by(f32::total_cmp);
    values[values.len() / 2]
}

/// The median ρs and α over the texels with a highlight of their own (status 255).
fn lobe_of(cap: &Capture, lights: &[usize]) -> (f32, f32) {
    let gpu = common::gpu();
    let scene = estimate::load_scene(cap).unwrap();
    let opts = EstimateOptions {
        method: Method::Radiosity,
        lights: LightChoice::List(lights.to_vec()),
        ..Default::default()
    };
    let est = estimate::run(&gpu, cap, &scene, &opts, |_| {}).unwrap();
    let e = est.final_estimate();
    let full: Vec<usize> =
        (0..e.status.len()).filter(|&t| e.status[t] == gpu_reflect::inverse::methods::Status::Full).collect();
    assert!(full.len() > 100, "{} fully estimated texels", full.len());
    (
        median(full.iter().map(|&t| e.maps.texels[t].rho_s).collect()),
        median(full.iter().map(|&t| e.maps.texels[t].alpha).collect()),
    )
}

/// Highlights clipped at a level (as a camera's sensor clips them) and declared as `saturation`:
/// ρs and α within 10% of the estimate from the same capture unclipped. Without the exclusion
/// the clipped pixels pull the lobe down.
#[test]
fn clipped_highlights_are_left_out_of_the_fit() {
    use gpu_reflect::capture::image_io;
    use gpu_reflect::capture::Saturation;
    let dir = common::fresh_dir("real-ball-saturation");
    let sopts = SynthOptions { size: 64, image: 128, spp: 8, seed: 4, ..Default::default() };
    synth::write_capture("ball", &dir.join("float"), &sopts, |_, _| {}).unwrap();
    let float = Capture::load(dir.join("float")).unwrap();
    let lights: Vec<usize> = (0..float.desc.lights.len()).collect();
    // The level: the 99.5th percentile of every channel value, so each highlight's core clips.
    let images: Vec<_> = float
        .desc
        .shots
        .iter()
        .map(|s| image_io::read_rgb(&float.path(&s.image), Default::default()).unwrap())
        .collect();
    let mut all: Vec<f32> =
        images.iter().flat_map(|i| i.pixels.iter().flatten().copied()).filter(|v| *v > 0.0).collect();
    all.sort_by(f32::total_cmp);
    let level = all[all.len() * 995 / 1000];
    let clip = |name: &str, saturation: Option<Saturation>| -> Capture {
        let out = dir.join(name);
        std::fs::create_dir_all(out.join("images")).unwrap();
        std::fs::copy(float.path("mesh.obj"), out.join("mesh.obj")).unwrap();
        let mut clipped = 0;
        for (s, img) in float.desc.shots.iter().zip(&images) {
            let mut img = img.clone();
            for p in &mut img.pixels {
                clipped += p.iter().any(|v| *v >= level) as usize;
                *p = p.map(|v| v.min(level));
            }
            image_io::write_rgb_exr(&out.join(&s.image), &img).unwrap();
        }
        assert!(clipped > 100, "{clipped} clipped pixels");
        let mut desc = float.desc.clone();
        desc.truth = None;
        desc.saturation = saturation;
        Capture::save_desc(&out, &desc).unwrap();
        Capture::load(&out).unwrap()
    };
    let (rs, ra) = lobe_of(&float, &lights);
    let (cs, ca) = lobe_of(&clip("clipped", Some(Saturation::All(level))), &lights);
    let (ns, na) = lobe_of(&clip("clipped-undeclared", None), &lights);
    eprintln!(
        "unclipped ρs {rs:.4} α {ra:.4}; clipped, excluded: ρs {cs:.4} α {ca:.4} ({:+.1}%, {:+.1}%); clipped, not excluded: ρs {ns:.4} α {na:.4} ({:+.1}%, {:+.1}%)",
        (cs / rs - 1.0) * 100.0,
        (ca / ra - 1.0) * 100.0,
        (ns / rs - 1.0) * 100.0,
        (na / ra - 1.0) * 100.0
    );
    assert!((cs - rs).abs() <= 0.1 * rs, "ρs {cs} with saturation vs {rs} unclipped");
    assert!((ca - ra).abs() <= 0.1 * ra, "α {ca} with saturation vs {ra} unclipped");
}

/// An observation is what its pixel saw, taken with the geometry of the point that pixel sees.
/// The ball, rendered without noise at 48² pixels (its highlight a pixel or two across) is
/// convex, so nothing lights it but the lamp: the forward model at the truth maps must then give
/// every observation's radiance, peaks of highlights included (measured: 4·10⁻⁵ relative at the
/// 95th percentile of 41 highlight observations). Interpolating between pixels at the texel's
/// centre, as the sampling did before, lowers and widens the peaks: 11% off at the median of
/// the highlight observations, 32% at the 95th percentile.
#[test]
fn an_observation_is_its_pixel_at_that_pixels_geometry() {
    use gpu_reflect::gpu::trace_rays::RayTracer;
    use gpu_reflect::inverse::methods::model::{self, Indirect};
    use gpu_reflect::inverse::observe::{Geometry, Observations};
    let gpu = common::gpu();
    let dir = common::fresh_dir("ball-pixel-geometry");
    let sopts = SynthOptions {
        size: 32,
        image: 48,
        spp: 2,
        lights: Some(vec![0, 9, 27, 36, 54, 63]),
        ..Default::default()
    };
    synth::write_capture("ball", &dir, &sopts, |_, _| {}).expect("synthesise the ball");
    let cap = Capture::load(&dir).expect("load the ball");
    let scene = estimate::load_scene(&cap).unwrap();
    let truth =
        gpu_reflect::ParamMaps::truth_of(&cap).expect("truth maps").expect("synthetic captures carry truth");
    let lights: Vec<usize> = sopts.lights.clone().unwrap();
    let tracer = RayTracer::new(&gpu).unwrap();
    let scene_gpu = SceneGpu::new(&gpu, &scene).unwrap();
    let geo = Geometry::build(&gpu, &tracer, &scene, &scene_gpu, &cap, &lights).unwrap();
    let obs = Observations::build(&scene, &cap, &geo, &lights).unwrap();
    // Texels inside one band of paint (the renderer takes the nearest texel's parameters, so a
    // pixel near a band's edge may show the other paint).
    let (w, h) = (cap.desc.texture.width as usize, cap.desc.texture.height as usize);
    let inside = |t: usize| {
        let (i, j) = (t % w, t / w);
        (1..w - 1).contains(&i)
            && (1..h - 1).contains(&j)
            && (0..9)
                .all(|k| truth.texels[(j + k / 3 - 1) * w + i + k % 3 - 1].rho_d == truth.texels[t].rho_d)
    };
    let mut highlight = Vec::new();
    let mut all = Vec::new();
    for t in (0..obs.texels()).filter(|&t| inside(t)) {
        let Some(texel) = scene.atlas.texels[t] else { continue };
        let p = truth.texels[t];
        let diffuse_only = gpu_reflect::model::layout::TexelParams { rho_s: 0.0, ..p };
        for o in obs.of(t) {
            let m = model::model(&p, texel.normal, o, &Indirect::default());
            let d = model::model(&diffuse_only, texel.normal, o, &Indirect::default());
            let err = ((o.radiance - m).abs() / m.max(Vec3::splat(1e-6))).max_element();
            all.push(err);
            if (m - d).max_element() > d.max_element() {
                highlight.push(err);
            }
        }
    }
    assert!(all.len() > 1000, "{} observations", all.len());
    assert!(highlight.len() > 30, "{} highlight observations", highlight.len());
    let (hi, every) = (median(highlight.clone()), median(all.clone()));
    highlight.sort_by(f32::total_cmp);
    let worst = highlight[highlight.len() * 95 / 100];
    assert!(every < 1e-3, "median relative error {every} over {} observations", all.len());
    assert!(
        worst < 0.01,
        "highlight observations: median relative error {hi}, 95th percentile {worst} ({} observations)",
        highlight.len()
    );
}

/// The look-alike whose truth is not the estimator's model (`synth plastic-ball`): a coated
/// rough plastic (GGX under Fresnel, the base weighted by the coat's transmission), highlights
/// clipped at a declared `saturation`, silhouette pixels that mix ball and background, and
/// sensor noise. The capture is what it says; the estimate, validated on held-out lights, keeps
/// no lobe that its own peak limit forbids, and relights the held-out shots (measured 8.2% at
/// this size, against the per-pixel Ward fit's 6.5% and Lambert's 24% at 192² in the real rig,
/// docs/real-photographs.md).
#[test]
fn the_plastic_lookalike_is_photograph_like_and_estimates_within_its_limits() {
    let gpu = common::gpu();
    let dir = common::fresh_dir("plastic-ball");
    let sopts = SynthOptions { size: 64, image: 128, spp: 2, seed: 5, ..Default::default() };
    synth::write_capture("plastic-ball", &dir, &sopts, |_, _| {}).expect("synthesise the plastic ball");
    let cap = Capture::load(&dir).expect("load it");
    // Not the estimator's model: no truth in its terms, a note on what the maps under truth/ are.
    assert!(cap.desc.truth.is_none(), "the coated ball declares Ward truth");
    assert!(dir.join("truth/README.md").is_file());
    // Clipped highlights, declared.
    let level = cap.desc.saturation.expect("saturation declared").levels()[0];
    let images: Vec<_> = (0..cap.desc.shots.len()).map(|i| cap.shot_image(i).unwrap()).collect();
    let clipping = images.iter().filter(|i| i.clipped > 0).count();
    assert!(2 * clipping >= images.len(), "only {clipping} of {} shots clip", images.len());
    // Mixed pixels: lit pixels whose centre ray misses the ball.
    let scene = estimate::load_scene(&cap).unwrap();
    let frame = Frame::new(&cap.desc.cameras["tele"]);
    let img = &images[27].image;
    let mixed = (0..img.width * img.height)
        .filter(|&i| {
            let hit =
                scene.bvh.trace_closest(frame.origin, frame.ray(i % img.width, i / img.width), f32::MAX);
            hit.tri == gpu_reflect::model::layout::NONE && img.pixels[i as usize].iter().any(|v| *v > 0.0)
        })
        .count();
    assert!(mixed > 50, "{mixed} silhouette pixels mix ball and background");
    assert!(img.pixels.iter().flatten().all(|v| *v <= level), "a pixel above the sensor's level");

    let opts = EstimateOptions { method: Method::Radiosity, holdout: Some(0.25), ..Default::default() };
    let outcome = estimate::run(&gpu, &cap, &scene, &opts, |l| eprintln!("{l}")).expect("estimate");
    let h = outcome.report.holdout.as_ref().expect("held-out scores");
    eprintln!("held out {:?}: relit rel. RMSE {:.4} pooled", h.lights, h.pooled.rel_rmse);
    assert!(h.pooled.rel_rmse.is_finite() && h.pooled.rel_rmse < 0.12, "relit {:.4}", h.pooled.rel_rmse);
    // One coat: the materials' lobes agree (the ball's colours and rims are materials of ρd,
    // not of finish), within a tenth.
    let e = outcome.final_estimate();
    let lobes: Vec<(f32, f32)> =
        e.materials.iter().filter(|m| m.rho_s > 0.0).map(|m| (m.rho_s, m.alpha)).collect();
    eprintln!("materials' lobes {lobes:?}");
    let (first, rest) = lobes.split_first().expect("a material with a lobe");
    for l in rest {
        assert!(
            (l.0 / first.0 - 1.0).abs() < 0.1 && (l.1 / first.1 - 1.0).abs() < 0.1,
            "lobes {lobes:?} disagree"
        );
    }
    // No texel keeps a lobe whose peak ρs/(4πα²) is over 3× its material's.
    let peak = |rs: f32, a: f32| rs / (4.0 * std::f32::consts::PI * a * a);
    for t in (0..e.own_lobe.len()).filter(|&t| e.own_lobe[t]) {
        let Some(m) = e.material[t].map(|m| &e.materials[m]) else { continue };
        let p = &e.maps.texels[t];
        assert!(
            peak(p.rho_s, p.alpha) <= 3.0 * peak(m.rho_s, m.alpha).max(1e-6),
            "texel {t}: own lobe ({}, {}) against its material's ({}, {})",
            p.rho_s,
            p.alpha,
            m.rho_s,
            m.alpha
        );
    }
}
