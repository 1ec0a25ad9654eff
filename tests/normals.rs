//! Shading normals (`normal.exr`, `estimate --normals`): the map written and read back, refused
//! when it is not unit, and recovered from photographs of a relief the mesh lacks: the
//! look-alike's images are path-traced with bumps in its shading normals (`synth --relief`, two
//! amplitudes), the estimate gets the smooth mesh, and the truth's normal.exr scores it.

mod common;

use glam::Vec3;
use gpu_reflect::capture::Capture;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::load_scene;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::Path;
use std::process::Command;

#[test]
fn normal_exr_round_trips_and_refuses_what_is_not_a_unit_normal() {
    let dir = common::fresh_dir("normals-map-file");
    std::fs::create_dir_all(&dir).unwrap();
    let mut maps = ParamMaps::uniform(4, 4, [0.5, 0.4, 0.3], 0.1, 0.2);
    for (t, p) in maps.texels.iter_mut().enumerate() {
        // Texel 0 stays on the mesh's normal (written as 0, as an uncovered texel).
        if t > 0 {
            p.set_normal(Some(Vec3::new(0.1 * t as f32, -0.2, 1.0).normalize()));
        }
    }
    maps.save(&dir).unwrap();
    assert!(dir.join("normal.exr").exists());
    let back = ParamMaps::load(&dir, 4, 4).unwrap();
    assert_eq!(back, maps);
    // Maps without normals of their own write none.
    let plain = common::fresh_dir("normals-map-plain");
    std::fs::create_dir_all(&plain).unwrap();
    ParamMaps::uniform(4, 4, [0.5; 3], 0.1, 0.2).save(&plain).unwrap();
    assert!(!plain.join("normal.exr").exists());
    // A normal that is not unit: refused, naming the file and the texel.
    let img =
        gpu_reflect::capture::image_io::RgbImage { width: 4, height: 4, pixels: vec![[0.0, 0.0, 0.5]; 16] };
    gpu_reflect::capture::image_io::write_rgb_exr(&dir.join("normal.exr"), &img).unwrap();
    let e = ParamMaps::load(&dir, 4, 4).unwrap_err().to_string();
    assert!(e.contains("normal.exr") && e.contains("unit"), "{e}");
    // Of another size: refused.
    let img =
        gpu_reflect::capture::image_io::RgbImage { width: 2, height: 2, pixels: vec![[0.0, 0.0, 1.0]; 4] };
    gpu_reflect::capture::image_io::write_rgb_exr(&dir.join("normal.exr"), &img).unwrap();
    let e = ParamMaps::load(&dir, 4, 4).unwrap_err().to_string();
    assert!(e.contains("normal.exr") && e.contains("2×2"), "{e}");
}

/// Runs `estimate --normals <mode> --holdout 0.25` on `capture`: report.json.
fn estimate(capture: &Path, out: &Path, mode: &str) -> serde_json::Value {
    let run = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["estimate", "--method", "radiosity", "--lobe", "ward", "--holdout", "0.25", "--normals", mode])
        .arg("--out")
        .arg(out)
        .arg(capture)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

#[test]
fn normals_recover_the_relief_the_mesh_lacks() {
    let dir = common::fresh_dir("normals-relief");
    for amplitude_deg in [6.0f32, 12.0] {
        // The images are path-traced with the relief; the mesh the estimate gets is smooth.
        let capture = dir.join(format!("capture-{amplitude_deg}"));
        let opts = SynthOptions {
            size: 32,
            image: 64,
            spp: 16,
            relief: amplitude_deg.to_radians(),
            ..Default::default()
        };
        synth::write_capture("ball", &capture, &opts, |_, _| {}).unwrap();
        let off = estimate(&capture, &dir.join(format!("off-{amplitude_deg}")), "off");
        let auto_out = dir.join(format!("auto-{amplitude_deg}"));
        let auto = estimate(&capture, &auto_out, "auto");
        assert_eq!(auto["normals"]["refined"], true, "{amplitude_deg}°: {}", auto["normals"]);
        let scores = &auto["normals"]["held_out"];
        assert!(scores["fitted"].as_f64() < scores["mesh"].as_f64(), "{scores}");
        // The estimate's normals lie much nearer the truth's than the smooth mesh's do, over the
        // texels it measured.
        let cap = Capture::load(&capture).unwrap();
        let scene = load_scene(&cap).unwrap();
        let truth = ParamMaps::truth_of(&cap).unwrap().expect("truth maps");
        assert!(truth.has_normals(), "the truth lost its normal.exr");
        let maps = ParamMaps::load(&auto_out, scene.tex_w(), scene.tex_h()).unwrap();
        let status = gpu_reflect::capture::image_io::read_mask(&auto_out.join("status.png")).unwrap();
        let measured = |t: usize| status.values[t] >= 0.5;
        let e = gpu_reflect::truth::compare::texel_normal_errors(&scene, &maps, &truth, measured).unwrap();
        eprintln!(
            "{amplitude_deg}°: over {} texels the mesh's normals {:.2}° from the truth, the fitted ones {:.2}°",
            e.texels, e.mesh_mean_deg, e.mean_deg
        );
        assert!(e.texels > 300, "only {} texels", e.texels);
        assert!(e.mesh_mean_deg > 0.4 * amplitude_deg as f64, "the relief is too weak to test: {e:?}");
        assert!(e.mean_deg < 0.4 * e.mesh_mean_deg, "{amplitude_deg}°: {e:?}");
        // report.json says the same, and report.html shows the error map.
        let t = &auto["normals"]["truth"];
        assert!((t["mean_deg"].as_f64().unwrap() - e.mean_deg).abs() < 1e-6, "{t} against {e:?}");
        assert!(auto_out.join("figures/normal_error.png").exists());
        // And relit under lights held out of everything, the maps with normals do better. (Not
        // by much here: the texels under the sharp highlight keep normals further off, since
        // their few diffuse views fix them less well, and the lobe fitted there is off with them.)
        let relit = |r: &serde_json::Value| r["holdout"]["pooled"]["rel_rmse"].as_f64().unwrap();
        eprintln!("relit {:.2}% with normals, {:.2}% without", relit(&auto) * 100.0, relit(&off) * 100.0);
        assert!(
            relit(&auto) < relit(&off),
            "relit {} with normals against {} without",
            relit(&auto),
            relit(&off)
        );
    }
}
