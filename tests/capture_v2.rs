//! capture@2 (capture-format.md, "Version 2: real captures"): both camera forms give the same
//! rays, every image type reads to the same linear values, exposure and masks apply, and every bad
//! value in the new fields is refused with a message naming the file and the field.

mod common;

use glam::{DVec3, Vec3};
use gpu_reflect::capture::image_io::{self, RgbImage};
use gpu_reflect::capture::{Camera, Capture, ImageEncoding};
use gpu_reflect::scene::camera::Frame;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpu-reflect-v2-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A version-1 camera: origin, target, up, fov_y_deg, width, height.
type V1 = (Vec3, Vec3, Vec3, f32, u32, u32);

/// A version-1 camera's rays as capture-format.md writes them, computed here from the text.
fn v1_ray(cam: V1, px: u32, py: u32) -> DVec3 {
    let (origin, target, up, fov_y_deg, w, h) = cam;
    let (o, t, u) = (origin.as_dvec3(), target.as_dvec3(), up.as_dvec3());
    let forward = (t - o).normalize();
    let right = forward.cross(u).normalize();
    let true_up = right.cross(forward);
    let tan = (fov_y_deg as f64).to_radians() * 0.5;
    let tan = tan.tan();
    let x = (2.0 * (px as f64 + 0.5) / w as f64 - 1.0) * tan * w as f64 / h as f64;
    let y = (1.0 - 2.0 * (py as f64 + 0.5) / h as f64) * tan;
    (x * right + y * true_up + forward).normalize()
}

#[test]
fn a_version_1_camera_and_its_version_2_equivalent_give_the_same_rays() {
    let (origin, target, up, fov, w, h) =
        (Vec3::new(0.3, 0.25, 1.1), Vec3::new(-0.02, 0.01, 0.05), Vec3::new(0.1, 1.0, 0.0), 31.0, 96, 64);
    // The equivalent as the format states it: fx = fy = (H/2)/tan(fov/2), cx = W/2, cy = H/2,
    // [R | t] from origin/target/up with camera y down = −true up. Written as capture.json text.
    let (o, f) = (origin.as_dvec3(), (target - origin).as_dvec3().normalize());
    let right = f.cross(up.as_dvec3()).normalize();
    let down = -right.cross(f);
    let t = [-right.dot(o), -down.dot(o), -f.dot(o)];
    let fx = (h as f64 / 2.0) / ((fov as f64).to_radians() * 0.5).tan();
    let row = |r: DVec3, t: f64| format!("[{}, {}, {}, {}]", r.x, r.y, r.z, t);
    let json = |cam: String| {
        format!(
            r#"{{"format": "gpu-reflect/capture@2", "mesh": "mesh.obj", "texture": {{"width": 8, "height": 8}},
                "cameras": {{"c": {cam}}}, "lights": [{{"position": [0, 0, 1], "intensity": [1, 1, 1]}}], "shots": []}}"#
        )
    };
    let v1 = json(format!(
        r#"{{"origin": [{}, {}, {}], "target": [{}, {}, {}], "up": [{}, {}, {}], "fov_y_deg": {fov}, "width": {w}, "height": {h}}}"#,
        origin.x, origin.y, origin.z, target.x, target.y, target.z, up.x, up.y, up.z
    ));
    let v2 = json(format!(
        r#"{{"world_to_camera": [{}, {}, {}], "intrinsics": {{"fx": {fx}, "fy": {fx}, "cx": {}, "cy": {}}}, "width": {w}, "height": {h}}}"#,
        row(right, t[0]),
        row(down, t[1]),
        row(f, t[2]),
        w as f64 / 2.0,
        h as f64 / 2.0
    ));
    let p = Path::new("capture.json");
    let a = Frame::new(&Capture::parse(p, &v1).unwrap().cameras["c"]);
    let b = Frame::new(&Capture::parse(p, &v2).unwrap().cameras["c"]);
    assert!(a.origin.distance(b.origin) < 1e-6, "origins {:?} vs {:?}", a.origin, b.origin);
    let mut worst = 0.0f64;
    for py in 0..h {
        for px in 0..w {
            let spec = v1_ray((origin, target, up, fov, w, h), px, py);
            for frame in [&a, &b] {
                worst = worst.max(frame.ray(px, py).as_dvec3().angle_between(spec));
            }
            let (x, y, _) = b.project(b.origin + b.ray(px, py)).unwrap();
            assert!((x - (px as f32 + 0.5)).abs() < 1e-3 && (y - (py as f32 + 0.5)).abs() < 1e-3);
        }
    }
    // Float precision: a few 1e-7 rad (a pixel here is 8e-3 rad).
    assert!(worst < 2e-6, "rays differ from the format's formula by up to {worst:.2e} rad");
}

#[test]
fn every_image_type_reads_to_the_same_linear_values() {
    let dir = temp_dir("types");
    let (w, h) = (16u32, 16u32);
    // Smooth, so that JPEG's blocks and chroma subsampling change it little.
    let value = |i: u32, c: usize| {
        0.12 + 0.25 * c as f32 + 0.04 * (i % w) as f32 / w as f32 + 0.03 * (i / w) as f32 / h as f32
    };
    let linear = RgbImage {
        width: w,
        height: h,
        pixels: (0..w * h).map(|i| [0, 1, 2].map(|c| value(i, c))).collect(),
    };
    let mut png16 = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::new(w, h);
    let mut tif8 = image::RgbImage::new(w, h);
    let mut tiff_f = image::Rgb32FImage::new(w, h);
    let mut jpg = image::RgbImage::new(w, h);
    for (i, p) in linear.pixels.iter().enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        png16.put_pixel(x, y, image::Rgb(p.map(|v| (v * 65535.0).round() as u16)));
        tif8.put_pixel(x, y, image::Rgb(p.map(|v| (image_io::linear_to_srgb(v) * 255.0).round() as u8)));
        tiff_f.put_pixel(x, y, image::Rgb(*p));
        jpg.put_pixel(x, y, image::Rgb(p.map(|v| (image_io::linear_to_srgb(v) * 255.0).round() as u8)));
    }
    png16.save(dir.join("a.png")).unwrap();
    tif8.save(dir.join("b.tif")).unwrap();
    image::DynamicImage::ImageRgb32F(tiff_f).save(dir.join("c.tiff")).unwrap();
    jpg.save(dir.join("d.jpg")).unwrap();
    let cases: [(&str, ImageEncoding, f32, Option<[f32; 3]>); 4] = [
        ("a.png", ImageEncoding::Linear, 1.0 / 65535.0, Some([1.0; 3])),
        ("b.tif", ImageEncoding::Srgb, 0.01, Some([1.0; 3])),
        ("c.tiff", ImageEncoding::Linear, 0.0, None),
        // JPEG is lossy: a loose bound, on a smooth image.
        ("d.jpg", ImageEncoding::Srgb, 0.03, Some([1.0; 3])),
    ];
    for (name, enc, tol, saturation) in cases {
        let d = image_io::read_decoded(&dir.join(name), enc).unwrap();
        assert_eq!((d.image.width, d.image.height), (w, h), "{name}");
        assert_eq!(d.default_saturation, saturation, "{name}: default saturation");
        let worst = d
            .image
            .pixels
            .iter()
            .zip(&linear.pixels)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst <= tol + 1e-6, "{name}: off by {worst}");
    }
    // JPEG is sRGB unless a shot or the capture says otherwise.
    assert_eq!(ImageEncoding::for_file(None, None, Path::new("x.JPG")), ImageEncoding::Srgb);
    assert_eq!(ImageEncoding::for_file(None, None, Path::new("x.png")), ImageEncoding::Linear);
}

/// The glossy fold's small capture, written once as version 2 with its cameras in the
/// world_to_camera + intrinsics form.
fn base() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let d = temp_dir("base");
        common::write_small_fold(&d);
        let mut cap = Capture::load(&d).unwrap();
        cap.desc.format = gpu_reflect::capture::FORMAT.into();
        for cam in cap.desc.cameras.values_mut() {
            *cam = Camera::from_pinhole(&cam.pinhole());
        }
        Capture::save_desc(&d, &cap.desc).unwrap();
        d
    })
}

/// A fresh copy of the base capture.
fn capture(name: &str) -> PathBuf {
    let d = temp_dir(name);
    for e in walk(base()) {
        let to = d.join(e.strip_prefix(base()).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&e, to).unwrap();
    }
    d
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn edit_json(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("capture.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(args).output().unwrap()
}

/// `plan DIR` on a capture edited by `f` fails cleanly (exit 1, no panic) with every needle.
fn refused(name: &str, f: impl FnOnce(&Path, &mut serde_json::Value), needles: &[&str]) {
    let d = capture(name);
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("capture.json")).unwrap()).unwrap();
    f(&d, &mut v);
    std::fs::write(d.join("capture.json"), serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let out = d.with_extension("out"); // beside the capture: an output is never inside an input
    let o = run(&[
        "estimate",
        d.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--method",
        "local",
        "--lights",
        "all",
    ]);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{name}: expected exit 1, got {:?}: {e}", o.status);
    assert!(!e.contains("panicked"), "{name}: panic: {e}");
    for n in needles {
        assert!(e.contains(n), "{name}: the error lacks {n:?}: {e}");
    }
    assert!(!out.join("report.json").exists(), "{name}: a report was written");
}

fn first_camera(v: &mut serde_json::Value) -> &mut serde_json::Value {
    v["cameras"].as_object_mut().unwrap().values_mut().next().unwrap()
}

#[test]
fn bad_values_in_the_new_fields_name_the_file_and_the_field() {
    refused(
        "rotation",
        |_, v| first_camera(v)["world_to_camera"][0][0] = 1.3.into(),
        &["capture.json", "world_to_camera", "rotation"],
    );
    refused(
        "fx",
        |_, v| first_camera(v)["intrinsics"]["fx"] = 0.0.into(),
        &["capture.json", "intrinsics.fx", "positive"],
    );
    refused(
        "fy",
        |_, v| first_camera(v)["intrinsics"]["fy"] = (-3.0).into(),
        &["capture.json", "intrinsics.fy"],
    );
    refused(
        "both-forms",
        |_, v| first_camera(v)["fov_y_deg"] = 30.0.into(),
        &["capture.json", "fov_y_deg or intrinsics, not both"],
    );
    refused(
        "distortion",
        |_, v| first_camera(v)["distortion"] = serde_json::json!([0.1, 0.0]),
        &["capture.json", "distortion", "image_undistorter"],
    );
    refused(
        "direction",
        |_, v| {
            v["lights"][0] = serde_json::json!({"direction": [0.0, 0.0, 0.0], "irradiance": [1.0, 1.0, 1.0]})
        },
        &["capture.json", "lights[0]", "direction", "non-zero"],
    );
    refused(
        "half-light",
        |_, v| {
            v["lights"][1] = serde_json::json!({"direction": [0.0, 0.0, 1.0], "intensity": [1.0, 1.0, 1.0]})
        },
        &["capture.json", "lights[1]", "direction and irradiance"],
    );
    refused(
        "encoding",
        |_, v| v["shots"][0]["image_encoding"] = "gamma2.2".into(),
        &["capture.json", "shots[0].image_encoding", "gamma2.2"],
    );
    refused(
        "exposure",
        |_, v| v["shots"][1]["exposure"] = 0.0.into(),
        &["capture.json", "shots[1].exposure"],
    );
    refused("saturation", |_, v| v["saturation"] = (-1.0).into(), &["capture.json", "saturation"]);
    refused(
        "mask-size",
        |d, v| {
            image::GrayImage::from_pixel(10, 7, image::Luma([255])).save(d.join("mask.png")).unwrap();
            v["shots"][0]["mask"] = "mask.png".into();
        },
        &["mask.png", "10×7", "shots[0].mask"],
    );
    refused(
        "image-type",
        |d, v| {
            std::fs::write(d.join("shot.gif"), b"GIF89a").unwrap();
            v["shots"][0]["image"] = "shot.gif".into();
        },
        &["shot.gif", "unsupported image type", ".jpg"],
    );
    refused(
        "v1-with-v2",
        |_, v| {
            v["format"] = "gpu-reflect/capture@1".into();
        },
        &["capture.json", "world_to_camera", "version-2 field", "capture@2"],
    );
}

#[test]
fn exposure_scales_and_masks_and_clipping_leave_pixels_out() {
    let d = capture("exposure");
    let cap = Capture::load(&d).unwrap();
    let plain = cap.shot_image(0).unwrap();
    // Half the exposure time: the same radiance from half the decoded value.
    let img = image_io::read_rgb(&cap.path(&cap.desc.shots[0].image), ImageEncoding::Linear).unwrap();
    let halved = RgbImage { pixels: img.pixels.iter().map(|p| p.map(|v| v * 0.5)).collect(), ..img };
    image_io::write_rgb_exr(&d.join("halved.exr"), &halved).unwrap();
    let (w, h) = (halved.width, halved.height);
    let mask = image::GrayImage::from_fn(w, h, |x, _| image::Luma([if x < w / 2 { 0 } else { 255 }]));
    mask.save(d.join("mask.png")).unwrap();
    edit_json(&d, |v| {
        v["shots"][0]["image"] = "halved.exr".into();
        v["shots"][0]["exposure"] = 0.5.into();
        v["shots"][0]["mask"] = "mask.png".into();
    });
    let cap = Capture::load(&d).unwrap();
    let shot = cap.shot_image(0).unwrap();
    let mut masked = 0;
    for (i, (a, b)) in shot.image.pixels.iter().zip(&plain.image.pixels).enumerate() {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-6 * b[c].abs(), "pixel {i}: {a:?} vs {b:?}");
        }
        let left = (i as u32 % w) < w / 2;
        assert_eq!(shot.usable[i], !left && plain.usable[i], "pixel {i}: usable");
        masked += left as usize;
    }
    assert!(shot.masked > 0 && shot.masked <= masked);
    // Clipping: a saturation level below the brightest pixel marks it, in decoded values.
    let max = halved.pixels.iter().flatten().fold(0.0f32, |m, v| m.max(*v));
    edit_json(&d, |v| v["saturation"] = (max * 0.9).into());
    let shot = Capture::load(&d).unwrap().shot_image(0).unwrap();
    assert!(shot.clipped > 0 && shot.saturated.iter().filter(|s| **s).count() == shot.clipped);
    assert!(shot.saturated.iter().zip(&shot.usable).all(|(s, u)| !(*s && *u)), "a clipped pixel is usable");
}

#[test]
fn a_version_2_capture_estimates_as_its_version_1_original() {
    let v2 = capture("same");
    let v1 = capture("same-v1");
    // The original synthetic capture.json, in version 1 form.
    let opts = SynthOptions { plan_only: true, ..common::small_fold_options() };
    synth::write_capture("fold-glossy", &v1.join("desc"), &opts, |_, _| {}).unwrap();
    std::fs::copy(v1.join("desc/capture.json"), v1.join("capture.json")).unwrap();
    let text = std::fs::read_to_string(v1.join("capture.json")).unwrap();
    assert!(text.contains("capture@1") && text.contains("fov_y_deg"));
    let maps = |d: &Path| {
        let out = d.with_extension("out"); // beside the capture: an output is never inside an input
        let o = run(&[
            "estimate",
            d.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--method",
            "radiosity",
            "--lights",
            "all",
            "-q",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        gpu_reflect::model::maps::ParamMaps::load(&out, 16, 16).unwrap()
    };
    let (a, b) = (maps(&v1), maps(&v2));
    let worst = a
        .texels
        .iter()
        .zip(&b.texels)
        .flat_map(|(x, y)| {
            (0..3)
                .map(move |c| (x.rho_d[c] - y.rho_d[c]).abs())
                .chain([(x.rho_s - y.rho_s).abs(), (x.alpha - y.alpha).abs()])
        })
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "version 1 and 2 estimates differ by up to {worst}");
}
