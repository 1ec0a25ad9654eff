//! The capture reader, the texel atlas and the CLI end to end on a tiny synthetic capture.

use gpu_reflect::capture::image_io;
use gpu_reflect::capture::mesh::Mesh;
use gpu_reflect::capture::Capture;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpu-reflect-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn plane_atlas_maps_every_texel_to_its_surface_point() {
    let scene = Scene::new(synth::plane(1.0, 3), 20, 10);
    assert_eq!(scene.atlas.covered(), 200);
    for j in 0..10 {
        for i in 0..20 {
            let t = scene.atlas.texels[j * 20 + i].expect("covered");
            // Texel centre u = (i+0.5)/W, v = 1 − (j+0.5)/H; the plane maps uv to (u − ½, v − ½, 0).
            let (u, v) = ((i as f32 + 0.5) / 20.0, 1.0 - (j as f32 + 0.5) / 10.0);
            assert!(
                (t.pos.x - (u - 0.5)).abs() < 1e-5 && (t.pos.y - (v - 0.5)).abs() < 1e-5,
                "texel ({i}, {j}) at {:?}",
                t.pos
            );
            assert!(t.centre_inside);
        }
    }
}

#[test]
fn fold_atlas_keeps_charts_apart_and_loses_no_touched_texel() {
    let mesh = synth::fold(0.2, 4, 32);
    let scene = Scene::new(mesh, 32, 32);
    assert_eq!(scene.atlas.overlapping, 0);
    // Every texel whose square a triangle overlaps is covered (conservative rasterisation).
    for t in &scene.mesh.triangles {
        let c = (t.uv[0] + t.uv[1] + t.uv[2]) / 3.0;
        let k = gpu_reflect::cpu::trace_rays::texel_of(c, 32, 32) as usize;
        assert!(scene.atlas.texels[k].is_some(), "texel under a triangle centroid is uncovered");
    }
    // Each texel stands for the plate of its own chart: plate A (first half of the triangles)
    // left of u = 0.5, plate B right of it, also for the border texels claimed by touch.
    let half = scene.mesh.triangles.len() as u32 / 2;
    for (k, t) in scene.atlas.texels.iter().enumerate() {
        if let Some(t) = t {
            assert_eq!(t.tri < half, k % 32 < 16, "texel {k} belongs to the other plate");
        }
    }
}

#[test]
fn obj_round_trip_and_clear_errors() {
    let dir = temp_dir("obj");
    let mesh = synth::fold(0.2, 2, 16);
    mesh.save_obj(&dir.join("m.obj")).unwrap();
    let back = Mesh::load_obj(&dir.join("m.obj")).unwrap();
    assert_eq!(back.triangles.len(), mesh.triangles.len());
    std::fs::write(dir.join("novt.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = Mesh::load_obj(&dir.join("novt.obj")).unwrap_err().to_string();
    assert!(e.contains("novt.obj") && e.contains("vt"), "{e}");
    std::fs::write(dir.join("capture.json"), r#"{"format": "gpu-reflect/capture@9"}"#).unwrap();
    let e = Capture::load(&dir).unwrap_err().to_string();
    assert!(e.contains("capture.json") && e.contains("unknown format"), "{e}");
    std::fs::write(dir.join("capture.json"), "{ not json").unwrap();
    let e = Capture::load(&dir).unwrap_err().to_string();
    assert!(e.contains("capture.json") && e.contains("malformed JSON"), "{e}");
}

fn run(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(args).output().unwrap()
}

/// An estimate folder's report.json.
fn report_of(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

#[test]
fn synth_then_render_end_to_end() {
    let dir = temp_dir("e2e");
    let cap_dir = dir.join("cap");
    let opts = SynthOptions { size: 16, image: 24, spp: 4, noise: 0.0, seed: 1, ..Default::default() };
    synth::write_capture("fold-glossy", &cap_dir, &opts, |_, _| {}).unwrap();
    let cap = Capture::load(&cap_dir).unwrap();
    // Three camera stations, each shot under every light of its own 60-light rig.
    assert_eq!(cap.desc.cameras.len(), 3);
    assert_eq!(cap.desc.lights.len(), 180);
    assert_eq!(cap.desc.shots.len(), 180);
    // Render the first three shots from the truth maps through the CLI.
    let mut list = cap.shot_list();
    list.shots.truncate(3);
    let shots = dir.join("shots.json");
    std::fs::write(&shots, serde_json::to_string(&list).unwrap()).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "render",
        cap_dir.to_str().unwrap(),
        "--params",
        cap_dir.join("truth").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shots",
        shots.to_str().unwrap(),
        "--photons",
        "50000",
    ]);
    assert!(o.status.success(), "render failed: {}", String::from_utf8_lossy(&o.stderr));
    for s in &list.shots {
        let name = Path::new(&s.image).file_name().unwrap();
        let img = image_io::read_rgb(&out.join(name), Default::default()).unwrap();
        assert_eq!((img.width, img.height), (24, 24));
        assert!(img.pixels.iter().any(|p| p[0] > 0.0), "rendered image is black");
        assert!(out.join(name).with_extension("png").is_file());
    }
    // A bad parameter folder is refused with the file named (here with the capture given the way
    // earlier releases spelled it, which still works and says it is deprecated).
    let no_maps = dir.join("no-maps");
    std::fs::create_dir_all(&no_maps).unwrap();
    let o = run(&[
        "render",
        "--capture",
        cap_dir.to_str().unwrap(),
        "--params",
        no_maps.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("diffuse.exr"), "{err}");
    assert!(err.contains("`--capture DIR` is deprecated"), "{err}");
}

#[test]
fn plan_and_estimate_through_the_cli() {
    let dir = temp_dir("cli-estimate");
    let cap_dir = dir.join("cap");
    let opts = SynthOptions { size: 16, image: 24, spp: 8, noise: 0.0, seed: 2, ..Default::default() };
    synth::write_capture("fold-glossy", &cap_dir, &opts, |_, _| {}).unwrap();
    let plan = dir.join("plan.json");
    let o = run(&["plan", cap_dir.to_str().unwrap(), "--out", plan.to_str().unwrap()]);
    assert!(o.status.success(), "plan failed: {}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("lights selected"));
    let p: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    assert!(!p["lights"].as_array().unwrap().is_empty());
    let out = dir.join("est");
    let o = run(&[
        "estimate",
        cap_dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--iterations",
        "2",
        "--photons",
        "20000",
    ]);
    assert!(o.status.success(), "estimate failed: {}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "diffuse.exr",
        "specular.exr",
        "roughness.exr",
        "status.png",
        "diffuse.png",
        "specular.png",
        "roughness.png",
        "maps.exr",
        "figures/diffuse.png",
        "figures/status.png",
        "figures/residuals.png",
        "figures/measurability.png",
        "figures/validation.png",
        "figures/validation.svg",
        "report.json",
        "methods/local/diffuse.exr",
        "methods/radiosity/diffuse.exr",
    ] {
        assert!(out.join(f).is_file(), "estimate did not write {f}");
    }
    let r = report_of(&out);
    assert_eq!(r["complete"], true);
    assert_eq!(r["method"], "photon");
    let residuals: Vec<f64> =
        r["residuals"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(residuals.len(), 2);
    // The kept iteration is counted from 1, as the log ("kept iteration k of n") counts it: the
    // one that predicts the lights held out of its check best.
    let kept = r["chosen_iteration"].as_u64().expect("chosen_iteration") as usize;
    let held: Vec<f64> =
        r["iterations"].as_array().unwrap().iter().map(|i| i["held_out"].as_f64().unwrap()).collect();
    let least = held.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    assert_eq!(kept, least + 1, "{held:?}");
    assert_eq!(
        r["validation"]["rel_rmse"].as_f64(),
        Some(held[least]),
        "the report gives the kept pass's check"
    );
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains(&format!("iteration {kept} of 2")), "{said}");
    // Every PNG says what its values are: the data textures and the status map linear (gAMA
    // 1.0), the base colour, figures and previews sRGB; so that Blender or Substance read each
    // as meant.
    use gpu_reflect::capture::image_io::{png_colour, PngColour};
    let mut pngs = 0;
    for entry in walk(&out) {
        let name = entry.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".png") {
            continue;
        }
        pngs += 1;
        let in_figures = entry.parent().is_some_and(|p| p.ends_with("figures"));
        let data = ["specular.png", "roughness.png", "status.png"].contains(&name.as_str());
        let want = if data && !in_figures { PngColour::Linear } else { PngColour::Srgb };
        assert_eq!(png_colour(&std::fs::read(&entry).unwrap()), Some(want), "{}", entry.display());
    }
    assert!(pngs >= 8, "{pngs} PNGs");
    // The textures hold the maps: ρd sRGB-encoded, ρs and α linear, 16 bits each.
    let maps = gpu_reflect::model::maps::ParamMaps::load(&out, 16, 16).unwrap();
    let base = image::open(out.join("diffuse.png")).unwrap().to_rgb16();
    let spec = image::open(out.join("specular.png")).unwrap().to_luma16();
    let rough = image::open(out.join("roughness.png")).unwrap().to_luma16();
    for (i, t) in maps.texels.iter().enumerate() {
        let (x, y) = (i as u32 % 16, i as u32 / 16);
        let srgb = gpu_reflect::capture::image_io::linear_to_srgb(t.rho_d[0].clamp(0.0, 1.0));
        assert!((base.get_pixel(x, y)[0] as f32 / 65535.0 - srgb).abs() < 1e-4, "texel {i}: base colour");
        assert!((spec.get_pixel(x, y)[0] as f32 / 65535.0 - t.rho_s.clamp(0.0, 1.0)).abs() < 1e-4);
        assert!((rough.get_pixel(x, y)[0] as f32 / 65535.0 - t.alpha.clamp(0.0, 1.0)).abs() < 1e-4);
    }
    // maps.exr: every map as a named layer, and what they are in its header.
    let layered = exr::prelude::read_all_flat_layers_from_file(out.join("maps.exr")).unwrap();
    let layer = &layered.layer_data[0];
    let names: Vec<String> = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
    for want in ["rho_d.R", "rho_d.G", "rho_d.B", "rho_s", "alpha", "status"] {
        assert!(names.iter().any(|n| n == want), "maps.exr channels {names:?}");
    }
    let channel = |name: &str| -> Vec<f32> {
        let c = layer.channel_data.list.iter().find(|c| c.name.to_string() == name).unwrap();
        c.sample_data.values_as_f32().collect()
    };
    let alpha: Vec<f32> = maps.texels.iter().map(|t| t.alpha).collect();
    assert_eq!(channel("alpha"), alpha, "maps.exr alpha = roughness.exr");
    let status_values: Vec<f32> = status_of(&out).iter().map(|&v| v as f32).collect();
    assert_eq!(channel("status"), status_values);
    let header = |name: &str| -> String {
        let name = exr::prelude::Text::from(name);
        match layered.attributes.other.get(&name).or(layer.attributes.other.get(&name)) {
            Some(exr::prelude::AttributeValue::Text(t)) => t.to_string(),
            other => panic!("maps.exr attribute {name}: {other:?}"),
        }
    };
    assert!(header("model").contains("Ward"), "{}", header("model"));
    assert!(header("units").contains("alpha"));
    let software = layer.attributes.software_name.as_ref().map(|t| t.to_string()).unwrap_or_default();
    assert!(software.starts_with("gpu-reflect "), "{software}");
    // The page lists the materials report.json lists.
    let materials = r["materials"].as_array().unwrap().len();
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    let n = if materials == 1 { "1 material (".to_string() } else { format!("{materials} materials (") };
    assert!(materials > 0 && page.contains(&n), "report.json lists {materials} materials; the page: {page}");
    // Each material's swatch, and the map of where each lies, on the page.
    for k in 0..materials {
        let swatch = format!("figures/materials/{k:02}.png");
        assert!(out.join(&swatch).is_file() && page.contains(&swatch), "{swatch}");
    }
    assert!(out.join("figures/materials.png").is_file() && page.contains("figures/materials.png"));
    // Which capture, when and by which version; where the time went, in seconds, stage by stage.
    let finished = r["finished"].as_str().unwrap();
    assert!(finished.len() == 20 && finished.ends_with('Z') && finished.as_bytes()[10] == b'T', "{finished}");
    assert!(page.contains(&format!("finished {finished}")) && page.contains("Capture <code>"), "{page}");
    assert!(page.contains("Where the time went") && page.contains("<th>time (s)</th>"), "{page}");
    // The default validation: a quarter of the lights out of a one-pass refit, each held-out
    // shot scored, first on the page, and said in the summary.
    let v = &r["validation"];
    let lights = r["lights"].as_array().unwrap().len();
    let held = v["lights"].as_array().expect("report.json validation").len();
    assert_eq!(held, (0.25 * lights as f64).round().max(1.0) as usize, "{v}");
    let shots = v["shots"].as_array().unwrap();
    assert!(!shots.is_empty() && shots.iter().all(|s| s["observations"].as_u64().unwrap() > 0), "{v}");
    let per_shot: u64 = shots.iter().map(|s| s["observations"].as_u64().unwrap()).sum();
    assert_eq!(v["observations"].as_u64(), Some(per_shot));
    let (predicted, fitted) = (v["rel_rmse"].as_f64().unwrap(), v["fitted_rel_rmse"].as_f64().unwrap());
    assert!(predicted > 0.0 && predicted < 0.5 && fitted > 0.0 && fitted < 0.5, "{v}");
    let first =
        page.find("How well the maps predict light they were not fitted to").expect("the validation section");
    assert!(first < page.find("Residual on the fitted photographs").unwrap(), "the validation comes first");
    assert!(page.contains(&format!("relative RMSE {:.2}%", predicted * 100.0)), "{page}");
    assert!(said.contains("validation: refitted without lights"), "{said}");
    for stage in r["timings"].as_object().unwrap().keys() {
        let name = gpu_reflect::inverse::estimate::stage_name(stage);
        assert!(page.contains(&format!("<td>{name}</td>")), "the page's timings lack {name}");
    }
    // --validate 0 leaves it out.
    let off = dir.join("est-off");
    let o = run(&[
        "estimate",
        cap_dir.to_str().unwrap(),
        "--out",
        off.to_str().unwrap(),
        "--method",
        "local",
        "--validate",
        "0",
    ]);
    assert!(o.status.success(), "estimate failed: {}", String::from_utf8_lossy(&o.stderr));
    let r_off = report_of(&off);
    assert!(r_off["validation"].is_null() && !off.join("figures/validation.png").exists());
    let status = image::open(out.join("status.png")).unwrap().to_luma8();
    assert_eq!(status.dimensions(), (16, 16));
    assert!(status.as_raw().iter().all(|v| [0u8, 64, 128, 255].contains(v)));
    // A light without a shot is refused by name.
    let o = run(&["estimate", cap_dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--lights", "999"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("light 999"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn synth_png_captures_match_the_exr_capture() {
    let dir = temp_dir("png");
    let base = SynthOptions { size: 16, image: 20, spp: 4, noise: 0.0, seed: 5, ..Default::default() };
    let exr_dir = dir.join("exr");
    synth::write_capture("fold-glossy", &exr_dir, &base, |_, _| {}).unwrap();
    let exr = Capture::load(&exr_dir).unwrap();
    for (kind, tol) in [(synth::ImageKind::Png16, 2e-4f32), (synth::ImageKind::Png8, 0.03)] {
        let d = dir.join(format!("{kind:?}"));
        synth::write_capture("fold-glossy", &d, &SynthOptions { images: kind, ..base.clone() }, |_, _| {})
            .unwrap();
        let png = Capture::load(&d).unwrap();
        // The lights were scaled so the images fit; the radiance scaled with them.
        let scale = png.desc.lights[0].intensity.unwrap()[0] / exr.desc.lights[0].intensity.unwrap()[0];
        assert!(scale > 0.0 && scale <= 1.0, "{kind:?}: scale {scale}");
        for (a, b) in exr.desc.shots.iter().zip(&png.desc.shots).step_by(37) {
            assert!(b.image.ends_with(".png"));
            let x = image_io::read_rgb(&exr.path(&a.image), exr.desc.encoding_of(a)).unwrap();
            let y = image_io::read_rgb(&png.path(&b.image), png.desc.encoding_of(b)).unwrap();
            for (p, q) in x.pixels.iter().zip(&y.pixels) {
                for c in 0..3 {
                    let want = p[c] * scale;
                    assert!(
                        (q[c] - want).abs() <= tol * want.max(0.05),
                        "{kind:?} {}: {} vs {want}",
                        b.image,
                        q[c]
                    );
                }
            }
        }
    }
}

/// Every file under `dir`, recursively.
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The values of an estimate's `status.png`.
fn status_of(out: &std::path::Path) -> Vec<u8> {
    image::open(out.join("status.png")).unwrap().to_luma8().into_raw()
}

#[test]
fn the_default_validation_predicts_lights_its_refit_did_not_see() {
    // The held-out lights really are out of the refit: brighten every held-out light's
    // photographs by half and the refit, which never saw them, predicts them a third off
    // (0.5 / 1.5), while the final maps, fitted to them as well, bend toward them.
    let dir = temp_dir("validation");
    let cap_dir = dir.join("cap");
    let opts = SynthOptions { size: 16, image: 24, spp: 8, noise: 0.0, seed: 3, ..Default::default() };
    synth::write_capture("fold-diffuse", &cap_dir, &opts, |_, _| {}).unwrap();
    let estimate = |out: &Path| -> serde_json::Value {
        let args =
            ["estimate", cap_dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--method", "radiosity"];
        let o = run(&args);
        assert!(o.status.success(), "estimate failed: {}", String::from_utf8_lossy(&o.stderr));
        report_of(out)["validation"].clone()
    };
    let before = estimate(&dir.join("before"));
    let pooled =
        |v: &serde_json::Value| (v["rel_rmse"].as_f64().unwrap(), v["fitted_rel_rmse"].as_f64().unwrap());
    let (was, was_fitted) = pooled(&before);
    // 8 samples a pixel: the photographs' own noise, some 6%.
    assert!(was < 0.12 && (was - was_fitted).abs() < 0.01, "the clean capture: {before}");
    let held: Vec<u64> = before["lights"].as_array().unwrap().iter().map(|l| l.as_u64().unwrap()).collect();
    let desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cap_dir.join("capture.json")).unwrap()).unwrap();
    for shot in
        desc["shots"].as_array().unwrap().iter().filter(|s| held.contains(&s["light"].as_u64().unwrap()))
    {
        let path = cap_dir.join(shot["image"].as_str().unwrap());
        let mut img = image_io::read_rgb(&path, Default::default()).unwrap();
        for p in &mut img.pixels {
            *p = p.map(|v| v * 1.5);
        }
        image_io::write_rgb_exr(&path, &img).unwrap();
    }
    let after = estimate(&dir.join("after"));
    assert_eq!(after["lights"], before["lights"], "the same lights are held out");
    let (predicted, fitted) = pooled(&after);
    assert!(predicted > 0.3, "the brightened shots predicted at {predicted} (clean: {was})");
    assert!(
        fitted < predicted - 0.03,
        "the fit that saw them: {fitted}, the refit that did not: {predicted}"
    );
}
