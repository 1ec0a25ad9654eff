//! glTF export: the file passes the Khronos glTF validator with zero errors, its textures hold
//! the documented conversions of the Ward maps, and the roughness mapping is checked on lobes.

use gpu_reflect::capture::image_io::linear_to_srgb;
use gpu_reflect::capture::Capture;
use gpu_reflect::export::{ggx_alpha_for_ward, glb, lobe_fit_error};
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A tiny capture whose truth maps vary per texel, exported with the truth as the estimate.
fn exported(name: &str) -> (PathBuf, PathBuf, ParamMaps) {
    let d = std::env::temp_dir().join(format!("gpu-reflect-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let opts = SynthOptions { size: 32, plan_only: true, ..Default::default() };
    synth::write_capture("pig", &d, &opts, |_, _| {}).unwrap();
    let truth = ParamMaps::load(&d.join("truth"), 32, 32).unwrap();
    // Beside the capture: an output is never inside an input.
    let glb_path = d.with_extension("glb");
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["export", d.to_str().unwrap(), "--estimate"])
        .arg(d.join("truth"))
        .arg("--gltf")
        .arg(&glb_path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (d, glb_path, truth)
}

/// `export CAP --estimate CAP/truth FLAG OUT --json`: the capture's truth exported as `FLAG`
/// (`--mitsuba`, `--pbr`) into `out`; its JSON report.
fn export_truth(cap: &Path, flag: &str, out: &Path) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .arg("export")
        .arg(cap)
        .arg("--estimate")
        .arg(cap.join("truth"))
        .arg(flag)
        .arg(out)
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Runs the Khronos validator (npm gltf-validator), installing it under target/npm when missing.
fn validate(glb: &Path) -> Option<serde_json::Value> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    if Command::new("node").arg("--version").output().is_err() {
        assert!(
            std::env::var_os("GPU_REFLECT_REQUIRE_NODE").is_none(),
            "node is required (GPU_REFLECT_REQUIRE_NODE is set) but not installed"
        );
        eprintln!("SKIPPED: the glTF validator needs Node.js (apt-get install nodejs npm)");
        return None;
    }
    let modules = root.join("target/npm/node_modules");
    if !modules.join("gltf-validator").exists() {
        let ok = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund", "--prefix"])
            .arg(root.join("target/npm"))
            .arg("gltf-validator@2.0.0-dev.3.10")
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "npm install gltf-validator failed");
    }
    let o = Command::new("node")
        .arg(root.join("tests/tools/validate_gltf.js"))
        .arg(glb)
        .env("NODE_PATH", &modules)
        .output()
        .unwrap();
    assert!(o.status.success(), "validator: {}", String::from_utf8_lossy(&o.stderr));
    Some(serde_json::from_slice(&o.stdout).unwrap())
}

#[test]
fn the_export_passes_the_khronos_validator() {
    let (_, glb_path, _) = exported("validate");
    if let Some(report) = validate(&glb_path) {
        assert_eq!(report["errors"], 0, "validator: {report}");
        assert_eq!(report["warnings"], 0, "validator: {report}");
    }
}

/// The material's F0_max = F0(ior) (KHR_materials_ior; 1.5 without it).
fn f0_max(json: &serde_json::Value) -> f32 {
    let ior = json["materials"][0]["extensions"]["KHR_materials_ior"]["ior"].as_f64().unwrap_or(1.5) as f32;
    ((ior - 1.0) / (ior + 1.0)).powi(2)
}

/// F0 as the glTF specification (and three.js, which follows it) computes a dielectric's:
/// min(F0(ior) · specularColorFactor, 1) · specularFactor · specularTexture.A.
fn three_js_f0(json: &serde_json::Value, a: f32) -> f32 {
    let m = &json["materials"][0]["extensions"]["KHR_materials_specular"];
    let factor = m["specularFactor"].as_f64().unwrap_or(1.0) as f32;
    let color = m["specularColorFactor"][0].as_f64().unwrap_or(1.0) as f32;
    (f0_max(json) * color).min(1.0) * factor * a
}

/// F0 as Blender's glTF importer builds it (io_import gltf2_blender_pbrMetallicRoughness,
/// `specular`, Blender 4): IOR ← ior, Specular IOR Level ← specularFactor / 2 · A, Specular Tint
/// ← specularColorFactor; the Principled BSDF's F0 = F0(IOR) · 2 · level · tint (level 0.5 is
/// the IOR's own reflectance).
fn blender_f0(json: &serde_json::Value, a: f32) -> f32 {
    let m = &json["materials"][0]["extensions"]["KHR_materials_specular"];
    let level = m["specularFactor"].as_f64().unwrap_or(1.0) as f32 / 2.0 * a;
    let tint = m["specularColorFactor"][0].as_f64().unwrap_or(1.0) as f32;
    f0_max(json) * 2.0 * level * tint
}

fn glb_parts(bytes: &[u8]) -> (serde_json::Value, &[u8]) {
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(8), bytes.len());
    let json_len = u32_at(12);
    let json = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    (json, &bytes[bin_at + 8..bin_at + 8 + u32_at(bin_at)])
}

#[test]
fn textures_hold_the_converted_maps() {
    let (d, glb_path, truth) = exported("textures");
    let bytes = std::fs::read(&glb_path).unwrap();
    let (json, bin) = glb_parts(&bytes);
    let image = |i: usize| {
        let view = &json["bufferViews"][json["images"][i]["bufferView"].as_u64().unwrap() as usize];
        let (o, l) =
            (view["byteOffset"].as_u64().unwrap() as usize, view["byteLength"].as_u64().unwrap() as usize);
        image::load_from_memory(&bin[o..o + l]).unwrap().to_rgba8()
    };
    let (base, mr, spec) = (image(0), image(1), image(2));
    let cap = Capture::load(&d).unwrap();
    let scene = gpu_reflect::inverse::estimate::load_scene(&cap).unwrap();
    let mut checked = 0;
    for (i, t) in truth.texels.iter().enumerate() {
        if scene.atlas.texels[i].is_none() {
            continue;
        }
        let (x, y) = ((i % 32) as u32, (i / 32) as u32);
        let q = |v: f32| (v * 255.0 + 0.5) as i32;
        for c in 0..3 {
            assert!((base.get_pixel(x, y)[c] as i32 - q(linear_to_srgb(t.rho_d[c]))).abs() <= 1);
        }
        let r = ggx_alpha_for_ward(t.alpha).sqrt();
        assert!((mr.get_pixel(x, y)[1] as i32 - q(r)).abs() <= 2, "roughness at {i}");
        assert_eq!(mr.get_pixel(x, y)[2], 0, "metallic at {i}");
        // ρs as F0, read as each importer documents it, within the 8-bit texture's step.
        let a = spec.get_pixel(x, y)[3] as f32 / 255.0;
        let (three, blender) = (three_js_f0(&json, a), blender_f0(&json, a));
        let step = 0.6 / 255.0 * f0_max(&json);
        assert!((three - t.rho_s).abs() <= step, "texel {i}: three.js reads F0 {three}, ρs {}", t.rho_s);
        assert!((blender - t.rho_s).abs() <= step, "texel {i}: Blender reads F0 {blender}, ρs {}", t.rho_s);
        checked += 1;
    }
    assert!(checked > 100);
    // No factor outside what each reader takes: Blender's Specular Tint and Specular IOR Level
    // stay in [0, 1] (a specularColorFactor of 25 became a tint of 25).
    let m = &json["materials"][0]["extensions"]["KHR_materials_specular"];
    let tint = m["specularColorFactor"].as_array().unwrap();
    assert!(tint.iter().all(|c| (0.0..=1.0).contains(&c.as_f64().unwrap())), "{m}");
    assert!((0.0..=1.0).contains(&m["specularFactor"].as_f64().unwrap()));
    // The capture's cameras and lights travel with the mesh.
    let cameras = cap.desc.cameras.len();
    assert_eq!(json["cameras"].as_array().map_or(0, Vec::len), cameras);
    let lights = json["extensions"]["KHR_lights_punctual"]["lights"].as_array().unwrap();
    assert_eq!(lights.len(), cap.desc.lights.len());
    for (k, l) in cap.desc.lights.iter().enumerate() {
        let node =
            json["nodes"].as_array().unwrap().iter().find(|n| n["name"] == format!("light {k}")).unwrap();
        let m: Vec<f32> =
            node["matrix"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
        if let Some(p) = l.position {
            assert_eq!([m[12], m[13], m[14]], p, "light {k}'s node sits at its position");
        }
    }
    // A camera node looks along −z (glTF's convention) at what the capture's camera looks at.
    for (name, c) in &cap.desc.cameras {
        let f = gpu_reflect::scene::camera::Frame::new(c);
        let node = json["nodes"].as_array().unwrap().iter().find(|n| n["name"] == name.as_str()).unwrap();
        let m: Vec<f32> =
            node["matrix"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
        let look = -glam::Vec3::new(m[8], m[9], m[10]);
        assert!(look.dot(f.forward) > 0.9999, "camera {name}: looks {look}, the capture {}", f.forward);
        let up = glam::Vec3::new(m[4], m[5], m[6]);
        assert!(up.dot(f.up()) > 0.9999, "camera {name}: up {up}");
    }
    assert_eq!(json["accessors"][0]["count"].as_u64().unwrap() as usize, scene.mesh.triangles.len() * 3);
}

#[test]
fn the_roughness_mapping_matches_ward_lobes() {
    for a in [0.03f32, 0.1, 0.2, 0.4] {
        let g = ggx_alpha_for_ward(a);
        let (fit, naive) = (lobe_fit_error(a, g), lobe_fit_error(a, a));
        // GGX has longer tails than the Ward (Beckmann-shaped) lobe: about 21% of the lobe's L2
        // norm stays different whatever the width; the fit must beat the identity mapping and
        // sit at the least-squares optimum.
        assert!(fit < naive, "α {a}: fit {fit} vs naive {naive}");
        assert!(fit < 0.27, "α {a}: lobe error {fit}");
        for s in [0.97f32, 1.03] {
            assert!(lobe_fit_error(a, g * s) > fit, "α {a}: {g} is not the least-squares width");
        }
        assert!((0.85..0.97).contains(&(g / a)), "α {a}: GGX {g}");
    }
    // The conversion is also exact for a uniform surface: export of uniform maps.
    let scene = gpu_reflect::scene::Scene::new(synth::fold(0.2, 2, 8), 8, 8);
    let maps = ParamMaps::uniform(8, 8, [0.5, 0.25, 0.125], 0.3, 0.2);
    let (bytes, report) = glb(&scene, &maps, "fold", None).unwrap();
    assert_eq!(report.bytes, bytes.len());
    assert!(report.roughness_fit.iter().all(|(_, _, e)| *e < 0.27));
}

/// `export --mitsuba`: a complete Mitsuba 3 scene (one sensor per camera, one emitter include per
/// light, the maps, the mesh, the shot list) and the plugin and loader compile as Python. That it
/// renders what `render` does is the benchmark `benches/mitsuba/check_export.sh` (it needs
/// Mitsuba from pip).
#[test]
fn the_mitsuba_export_is_a_complete_scene() {
    let d = std::env::temp_dir().join(format!("gpu-reflect-export-mitsuba-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let opts = SynthOptions { size: 16, plan_only: true, ..Default::default() };
    synth::write_capture("fold-glossy", &d.join("cap--a"), &opts, |_, _| {}).unwrap();
    let out = d.join("mitsuba");
    let report = export_truth(&d.join("cap--a"), "--mitsuba", &out);
    let cap: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("cap--a/capture.json")).unwrap()).unwrap();
    let (cameras, lights) =
        (cap["cameras"].as_object().unwrap().len(), cap["lights"].as_array().unwrap().len());
    assert_eq!(report["mitsuba"]["sensors"], cameras);
    let xml = std::fs::read_to_string(out.join("scene.xml")).unwrap();
    assert_eq!(xml.matches("<sensor type=\"perspective\"").count(), cameras);
    assert!(xml.contains("<bsdf type=\"ward_texel\"") && xml.contains("lights/light$light.xml"));
    for k in 0..lights {
        let light = std::fs::read_to_string(out.join(format!("lights/light{k}.xml"))).unwrap();
        assert!(light.contains("<emitter type=\"point\""), "{light}");
    }
    for f in [
        "mesh.obj",
        "textures/diffuse.exr",
        "textures/specular.exr",
        "textures/roughness.exr",
        "ward.py",
        "render.py",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let shots: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("shots.json")).unwrap()).unwrap();
    assert_eq!(shots.as_array().unwrap().len(), cap["shots"].as_array().unwrap().len());
    match Command::new("python3")
        .arg("-m")
        .arg("py_compile")
        .arg(out.join("ward.py"))
        .arg(out.join("render.py"))
        .output()
    {
        Ok(o) => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr)),
        Err(_) => eprintln!("SKIPPED: no python3 to compile the plugin"),
    }
    // The XML is well-formed to a strict parser (Python's), with a capture path that holds `--`
    // (which an XML comment may not).
    let strict = "import sys, xml.etree.ElementTree as E\nfor f in sys.argv[1:]: E.parse(f)";
    let mut xml_files = vec![out.join("scene.xml")];
    xml_files.extend((0..lights).map(|k| out.join(format!("lights/light{k}.xml"))));
    match Command::new("python3").arg("-c").arg(strict).args(&xml_files).output() {
        Ok(o) => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr)),
        Err(_) => eprintln!("SKIPPED: no python3 to parse the XML strictly"),
    }
    // A missing map fails before the folder appears.
    std::fs::create_dir_all(d.join("no-maps")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .arg("export")
        .arg(d.join("cap--a"))
        .arg("--estimate")
        .arg(d.join("no-maps"))
        .arg("--mitsuba")
        .arg(d.join("bad"))
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("diffuse.exr"));
    assert!(!d.join("bad").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_pbr_texture_set_holds_each_map_in_its_slots_convention() {
    let d = std::env::temp_dir().join(format!("gpu-reflect-export-pbr-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let opts = SynthOptions { size: 32, plan_only: true, ..Default::default() };
    synth::write_capture("pig", &d.join("cap"), &opts, |_, _| {}).unwrap();
    let truth = ParamMaps::load(&d.join("cap/truth"), 32, 32).unwrap();
    let out = d.join("pbr");
    let report = export_truth(&d.join("cap"), "--pbr", &out);
    assert_eq!(report["format"], "gpu-reflect/export@1");
    use gpu_reflect::capture::image_io::{png_colour, PngColour};
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    for (file, colour) in [
        ("basecolor.png", Some(PngColour::Srgb)),
        ("roughness.png", Some(PngColour::Linear)),
        ("specular_f0.png", Some(PngColour::Linear)),
        ("specular_level.png", Some(PngColour::Linear)),
        ("metallic.png", Some(PngColour::Linear)),
        ("roughness_fit_error.exr", None),
    ] {
        assert!(readme.contains(&format!("`{file}`")), "the README does not say what {file} is");
        let bytes = std::fs::read(out.join(file)).unwrap();
        if let Some(c) = colour {
            assert_eq!(png_colour(&bytes), Some(c), "{file}");
        }
    }
    let base = image::open(out.join("basecolor.png")).unwrap().to_rgb16();
    let rough = image::open(out.join("roughness.png")).unwrap().to_luma16();
    let f0 = image::open(out.join("specular_f0.png")).unwrap().to_luma16();
    let level = image::open(out.join("specular_level.png")).unwrap().to_luma16();
    let error = gpu_reflect::capture::image_io::read_grey(&out.join("roughness_fit_error.exr")).unwrap();
    let scene = gpu_reflect::scene::load_scene(&Capture::load(d.join("cap")).unwrap()).unwrap();
    let mut checked = 0;
    for (i, t) in truth.texels.iter().enumerate() {
        if scene.atlas.texels[i].is_none() {
            continue;
        }
        let (x, y) = (i as u32 % 32, i as u32 / 32);
        let v = |p: u16| p as f32 / 65535.0;
        assert!(
            (v(base.get_pixel(x, y)[1]) - linear_to_srgb(t.rho_d[1])).abs() < 1e-4,
            "texel {i}: base colour"
        );
        // The perceptual roughness of the GGX lobe fitted to this texel's Ward lobe.
        let g = ggx_alpha_for_ward(t.alpha);
        assert!(
            (v(rough.get_pixel(x, y)[0]) - g.sqrt()).abs() < 0.01,
            "texel {i}: α {} → √α_GGX {}",
            t.alpha,
            g.sqrt()
        );
        let e = lobe_fit_error(t.alpha, g) as f32;
        assert!(
            (error.values[i] - e).abs() < 0.01 + 0.05 * e,
            "texel {i}: fit error {} vs {e}",
            error.values[i]
        );
        assert!((v(f0.get_pixel(x, y)[0]) - t.rho_s).abs() < 1e-4, "texel {i}: F0 = ρs");
        let want = (t.rho_s / gpu_reflect::export::pbr::F0_PER_LEVEL).min(1.0);
        assert!((v(level.get_pixel(x, y)[0]) - want).abs() < 1e-4, "texel {i}: specular level");
        checked += 1;
    }
    assert!(checked > 100, "{checked} texels checked");
}

/// Maps with shading normals: the glb carries MikkTSpace tangents and a tangent-space
/// `normalTexture`, which read back by glTF's rule (n = T x + B y + N z, B = (N × T)·w, from the
/// file's own tangents and normals) give the maps' normals; the validator passes it.
#[test]
fn the_export_carries_the_normal_map_in_tangent_space() {
    let d = std::env::temp_dir().join(format!("gpu-reflect-export-normals-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let opts = SynthOptions { size: 32, plan_only: true, ..Default::default() };
    synth::write_capture("pig", &d, &opts, |_, _| {}).unwrap();
    let cap = Capture::load(&d).unwrap();
    let scene = gpu_reflect::scene::load_scene(&cap).unwrap();
    let mut maps = ParamMaps::load(&d.join("truth"), 32, 32).unwrap();
    for (i, p) in maps.texels.iter_mut().enumerate() {
        if let Some(x) = scene.atlas.texels[i] {
            let turn = glam::Quat::from_rotation_x(0.25 * (i as f32 * 0.7).sin());
            p.set_normal(Some(turn * x.normal));
        }
    }
    let (bytes, _) = glb(&scene, &maps, "pig", Some(&cap)).unwrap();
    let (json, bin) = glb_parts(&bytes);
    let prim = &json["meshes"][0]["primitives"][0];
    let tangent_accessor = prim["attributes"]["TANGENT"].as_u64().expect("a TANGENT attribute") as usize;
    let texture = json["materials"][0]["normalTexture"]["index"].as_u64().expect("a normalTexture") as usize;
    let view = |accessor: usize| {
        let v = &json["bufferViews"][json["accessors"][accessor]["bufferView"].as_u64().unwrap() as usize];
        let (o, l) = (v["byteOffset"].as_u64().unwrap() as usize, v["byteLength"].as_u64().unwrap() as usize);
        bytemuck::pod_collect_to_vec::<u8, f32>(&bin[o..o + l])
    };
    let tangents: Vec<[f32; 4]> =
        view(tangent_accessor).chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    assert_eq!(tangents.len(), 3 * scene.mesh.triangles.len());
    let image = &json["images"][json["textures"][texture]["source"].as_u64().unwrap() as usize];
    let v = &json["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
    let (o, l) = (v["byteOffset"].as_u64().unwrap() as usize, v["byteLength"].as_u64().unwrap() as usize);
    let png = image::load_from_memory(&bin[o..o + l]).unwrap().to_rgb8();
    let mut checked = 0;
    for (i, x) in scene.atlas.texels.iter().enumerate() {
        let Some(x) = x else { continue };
        let c = png.get_pixel(i as u32 % 32, i as u32 / 32).0.map(|v| v as f32 / 255.0 * 2.0 - 1.0);
        let (t, b, n) = gpu_reflect::export::normal_map::frame_at(&scene, &tangents, x.tri as usize, x.pos);
        let back = (t * c[0] + b * c[1] + n * c[2]).normalize();
        let want = maps.texels[i].shading_normal(x.normal);
        let err = back.dot(want).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(err < 1.0, "texel {i}: {err:.2}° off");
        checked += 1;
    }
    assert!(checked > 100, "only {checked} texels");
    let path = d.with_extension("normals.glb");
    std::fs::write(&path, &bytes).unwrap();
    if let Some(report) = validate(&path) {
        assert_eq!(report["errors"], 0, "validator: {report}");
        assert_eq!(report["warnings"], 0, "validator: {report}");
    }
}
