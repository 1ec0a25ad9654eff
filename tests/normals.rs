//! Shading normals (`normal.exr`, `estimate --normals`): the map written and read back, refused
//! when it is not unit, and recovered from photographs where the mesh's normals are wrong: the
//! look-alike's images are path-traced with the true sphere, and the estimate gets a mesh whose
//! normals carry a relief the object does not have (two amplitudes).

mod common;

use glam::{Quat, Vec3};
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

/// The relief: a smooth pattern of tilts of up to `amplitude` radians over the sphere.
fn relief(p: Vec3, n: Vec3, amplitude: f32) -> Vec3 {
    let axis = Vec3::new((40.0 * p.y).sin(), (40.0 * p.z).sin(), (40.0 * p.x).sin());
    let axis = (axis - n * axis.dot(n)).normalize_or_zero();
    if axis == Vec3::ZERO {
        return n;
    }
    (Quat::from_axis_angle(axis, amplitude) * n).normalize()
}

/// `capture` with its mesh's vertex normals turned by [`relief`].
fn with_relief(capture: &Path, out: &Path, amplitude: f32) {
    common::copy_dir(capture, out);
    let text = std::fs::read_to_string(capture.join("mesh.obj")).unwrap();
    let verts: Vec<Vec3> = text
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
            Vec3::new(v[0], v[1], v[2])
        })
        .collect();
    // The look-alike's vertices are not shared: vn k belongs to v k.
    let mut k = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if !l.starts_with("vn ") {
                return l.to_string();
            }
            let v: Vec<f32> = l.split_whitespace().skip(1).map(|x| x.parse().unwrap()).collect();
            let n = relief(verts[k], Vec3::new(v[0], v[1], v[2]).normalize(), amplitude);
            k += 1;
            format!("vn {} {} {}", n.x, n.y, n.z)
        })
        .collect();
    assert_eq!(k, verts.len(), "one normal per vertex");
    std::fs::write(out.join("mesh.obj"), lines.join("\n") + "\n").unwrap();
}

/// Mean angle (degrees), over the texels the estimate measured, between the true sphere's
/// normals and `normals` (texel → normal).
fn mean_angle(
    truth: &gpu_reflect::scene::Scene,
    normals: impl Fn(usize) -> Option<Vec3>,
    status: &[u8],
) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for (t, x) in truth.atlas.texels.iter().enumerate() {
        let (Some(x), Some(m)) = (x, normals(t)) else { continue };
        if status[t] >= 128 {
            sum += (x.normal.dot(m).clamp(-1.0, 1.0) as f64).acos().to_degrees();
            n += 1;
        }
    }
    assert!(n > 200, "only {n} texels scored");
    sum / n as f64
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
fn normals_recover_the_shape_the_mesh_gets_wrong() {
    let dir = common::fresh_dir("normals-relief");
    let opts = SynthOptions { size: 32, image: 64, spp: 16, ..Default::default() };
    synth::write_capture("ball", &dir.join("capture"), &opts, |_, _| {}).unwrap();
    let truth = load_scene(&Capture::load(dir.join("capture")).unwrap()).unwrap();
    for amplitude_deg in [6.0f32, 12.0] {
        let bumpy = dir.join(format!("bumpy-{amplitude_deg}"));
        with_relief(&dir.join("capture"), &bumpy, amplitude_deg.to_radians());
        let off = estimate(&bumpy, &dir.join(format!("off-{amplitude_deg}")), "off");
        let auto_out = dir.join(format!("auto-{amplitude_deg}"));
        let auto = estimate(&bumpy, &auto_out, "auto");
        assert_eq!(auto["normals"]["refined"], true, "{amplitude_deg}°: {}", auto["normals"]);
        let scores = &auto["normals"]["held_out"];
        assert!(scores["fitted"].as_f64() < scores["mesh"].as_f64(), "{scores}");
        // The estimate's normals lie much nearer the true sphere's than the mesh's do.
        let mesh = load_scene(&Capture::load(&bumpy).unwrap()).unwrap();
        let status = gpu_reflect::capture::image_io::read_mask(&auto_out.join("status.png")).unwrap();
        let status: Vec<u8> = status.values.iter().map(|v| (v * 255.0).round() as u8).collect();
        let maps = ParamMaps::load(&auto_out, truth.tex_w(), truth.tex_h()).unwrap();
        assert!(maps.has_normals());
        let given = mean_angle(&truth, |t| mesh.atlas.texels[t].map(|x| x.normal), &status);
        let fitted = mean_angle(
            &truth,
            |t| (maps.texels[t].normal != 0).then(|| maps.texels[t].shading_normal(Vec3::Z)),
            &status,
        );
        eprintln!(
            "{amplitude_deg}°: the mesh's normals {given:.2}° from the truth, the fitted ones {fitted:.2}°"
        );
        assert!(given > 0.5 * amplitude_deg as f64, "the relief is too weak to test: {given:.2}°");
        assert!(fitted < 0.4 * given, "{amplitude_deg}°: fitted {fitted:.2}° against the mesh's {given:.2}°");
        // And relit under lights held out of everything, the maps with normals do better. (Not
        // by much here: the texels under the sharp highlight keep normals 2° off, since their
        // few diffuse-only views fix them less well, and the lobe fitted there is off with them.)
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
