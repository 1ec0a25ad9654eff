//! Bad input and faults: every case gets a clear error naming the file and the problem (or a
//! documented, visible repair), never a panic; interrupted runs leave nothing that looks
//! finished; a lost or missing GPU is an error naming the adapter.

mod common;

use gpu_reflect::capture::image_io::{self, GreyImage, RgbImage};
use gpu_reflect::capture::mesh::Mesh;
use gpu_reflect::truth::synth;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gpu-reflect-robust-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    // Its outputs go beside it (an output is never inside an input).
    let _ = std::fs::remove_dir_all(d.with_extension("out"));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small valid capture (five shots of the glossy fold), made once.
fn base() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let d = temp_dir("base");
        common::write_small_fold(&d);
        d
    })
}

/// A fresh copy of the base capture.
fn capture(name: &str) -> PathBuf {
    let d = temp_dir(name);
    common::copy_dir(base(), &d);
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `args`, expects a clean failure (exit 1, no panic) whose message contains every needle.
fn fails_with(args: &[&str], needles: &[&str]) -> String {
    let o = run(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "expected exit 1 for {args:?}, got {:?}: {e}", o.status);
    assert!(!e.contains("panicked"), "panic for {args:?}: {e}");
    for n in needles {
        assert!(e.contains(n), "error for {args:?} lacks {n:?}: {e}");
    }
    e
}

fn plan(dir: &Path) -> Vec<String> {
    vec!["plan".into(), dir.display().to_string()]
}

fn estimate_local(dir: &Path, out: &Path) -> Vec<String> {
    [
        "estimate",
        &dir.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--method",
        "local",
        "--lights",
        "all",
    ]
    .map(String::from)
    .to_vec()
}

fn args(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn edit_json(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("capture.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

fn first_image(dir: &Path) -> PathBuf {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("capture.json")).unwrap()).unwrap();
    dir.join(v["shots"][0]["image"].as_str().unwrap())
}

#[test]
fn missing_files_are_named() {
    let empty = temp_dir("empty");
    fails_with(&args(&plan(&empty)), &["capture.json", "No such file"]);
    let d = capture("nomesh");
    std::fs::remove_file(d.join("mesh.obj")).unwrap();
    fails_with(&args(&plan(&d)), &["mesh.obj", "not found"]);
    let d = capture("noimage");
    let img = first_image(&d);
    std::fs::remove_file(&img).unwrap();
    let out = d.with_extension("out");
    fails_with(
        &args(&estimate_local(&d, &out)),
        &[img.file_name().unwrap().to_str().unwrap(), "No such file"],
    );
    assert!(!out.join("report.json").exists());
}

#[test]
fn malformed_json_and_unknown_format() {
    let d = capture("json");
    let p = d.join("capture.json");
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, &text[..text.len() / 2]).unwrap();
    fails_with(&args(&plan(&d)), &["capture.json", "malformed JSON at line"]);
    std::fs::write(&p, &text).unwrap();
    edit_json(&d, |v| v["format"] = "gpu-reflect/capture@7".into());
    fails_with(&args(&plan(&d)), &["capture.json", "unknown format \"gpu-reflect/capture@7\""]);
    edit_json(&d, |v| {
        v.as_object_mut().unwrap().remove("format");
    });
    fails_with(&args(&plan(&d)), &["capture.json", "missing \"format\""]);
}

#[test]
fn shots_naming_unknown_cameras_or_lights() {
    let d = capture("shots");
    edit_json(&d, |v| v["shots"][1]["camera"] = "nowhere".into());
    fails_with(&args(&plan(&d)), &["capture.json", "shots[1]", "camera \"nowhere\""]);
    let d = capture("shots2");
    edit_json(&d, |v| v["shots"][2]["light"] = 4096.into());
    fails_with(&args(&plan(&d)), &["capture.json", "shots[2]", "light index 4096 is out of range"]);
}

#[test]
fn obj_problems() {
    let d = capture("novt");
    std::fs::write(d.join("mesh.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    fails_with(&args(&plan(&d)), &["mesh.obj", "texture coordinates"]);
    let d = capture("range");
    std::fs::write(d.join("mesh.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 9/3\n")
        .unwrap();
    let e = fails_with(&args(&plan(&d)), &["mesh.obj"]);
    assert!(e.contains("out of range") || e.contains("index"), "{e}");
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let d = capture("degenerate");
    let mut obj = std::fs::read_to_string(d.join("mesh.obj")).unwrap();
    // Two zero-area faces (a repeated corner) on existing vertices, and one with a NaN vertex.
    obj.push_str("v nan 0 0\nf 1/1 1/1 2/2\nf 3/3 3/3 3/3\nf 1/1 2/2 -1/3\n");
    std::fs::write(d.join("mesh.obj"), obj).unwrap();
    let mesh = Mesh::load_obj(&d.join("mesh.obj")).unwrap();
    assert_eq!(mesh.skipped_degenerate, 3);
    let o = run(&args(&plan(&d)));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("skipped 3 degenerate triangles"), "{}", stderr(&o));
}

#[test]
fn uvs_outside_the_unit_square_and_overlapping_charts_are_reported_with_their_share() {
    let d = capture("uv");
    let obj = std::fs::read_to_string(d.join("mesh.obj")).unwrap();
    // A displaced copy of the whole surface on the same UVs: the charts overlap completely.
    let nv = obj.lines().filter(|l| l.starts_with("v ")).count() as i64;
    let mut extra = String::new();
    for l in obj.lines() {
        if let Some(rest) = l.strip_prefix("v ") {
            let p: Vec<f32> = rest.split_whitespace().map(|x| x.parse().unwrap()).collect();
            extra += &format!("v {} {} {}\n", p[0], p[1], p[2] + 1.0);
        }
    }
    for l in obj.lines().filter(|l| l.starts_with("f ")) {
        let corners: Vec<String> = l[2..]
            .split_whitespace()
            .map(|c| {
                let mut parts: Vec<String> = c.split('/').map(String::from).collect();
                parts[0] = (parts[0].parse::<i64>().unwrap() + nv).to_string();
                parts.join("/")
            })
            .collect();
        extra += &format!("f {}\n", corners.join(" "));
    }
    std::fs::write(d.join("mesh.obj"), format!("{obj}{extra}")).unwrap();
    let o = run(&args(&plan(&d)));
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("overlapping UV charts") && e.contains('%'), "{e}");
    let d = capture("uv2");
    let obj = std::fs::read_to_string(d.join("mesh.obj")).unwrap();
    let shifted: String = obj
        .lines()
        .map(|l| match l.strip_prefix("vt ") {
            Some(rest) => {
                let v: Vec<f32> = rest.split_whitespace().map(|x| x.parse().unwrap()).collect();
                format!("vt {} {}\n", v[0] * 1.5, v[1])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(d.join("mesh.obj"), shifted).unwrap();
    let o = run(&args(&plan(&d)));
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("outside [0, 1]") && e.contains('%'), "{e}");
}

#[test]
fn bad_pixels_are_masked_and_counted() {
    let d = capture("pixels");
    let img = first_image(&d);
    let mut rgb = image_io::read_rgb(&img, Default::default()).unwrap();
    let n = rgb.pixels.len();
    for (i, p) in rgb.pixels.iter_mut().enumerate().take(30) {
        p[i % 3] = [f32::NAN, f32::INFINITY, -1.0][i % 3];
    }
    image_io::write_rgb_exr(&img, &rgb).unwrap();
    let out = d.with_extension("out");
    let o = run(&args(&estimate_local(&d, &out)));
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains(img.file_name().unwrap().to_str().unwrap()) && e.contains(&format!("30 of {n} pixels")),
        "{e}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["bad_pixels"], 30);
}

#[test]
fn images_that_do_not_fit_their_camera_or_format() {
    let d = capture("size");
    let img = first_image(&d);
    image_io::write_rgb_exr(&img, &RgbImage::new(10, 7)).unwrap();
    fails_with(
        &args(&estimate_local(&d, &d.with_extension("out"))),
        &[img.file_name().unwrap().to_str().unwrap(), "10×7"],
    );
    let d = capture("channels");
    let img = first_image(&d);
    image_io::write_grey_exr(&img, &GreyImage { width: 24, height: 24, values: vec![0.5; 576] }).unwrap();
    fails_with(&args(&estimate_local(&d, &d.with_extension("out"))), &["EXR channel \"R\" is missing"]);
    let d = capture("png");
    let img = first_image(&d);
    let png = img.with_extension("png");
    std::fs::write(&png, b"this is not a PNG file").unwrap();
    edit_json(&d, |v| v["shots"][0]["image"] = png.strip_prefix(&d).unwrap().to_str().unwrap().into());
    fails_with(
        &args(&estimate_local(&d, &d.with_extension("out"))),
        &[png.file_name().unwrap().to_str().unwrap(), "PNG"],
    );
    let d = capture("jpg");
    edit_json(&d, |v| v["shots"][0]["image"] = "images/shot.jpg".into());
    std::fs::write(d.join("images/shot.jpg"), b"\xff\xd8\xff").unwrap();
    fails_with(&args(&estimate_local(&d, &d.with_extension("out"))), &["shot.jpg", "not a readable JPEG"]);
    let d = capture("bmp");
    edit_json(&d, |v| v["shots"][0]["image"] = "images/shot.bmp".into());
    std::fs::write(d.join("images/shot.bmp"), b"BM").unwrap();
    fails_with(
        &args(&estimate_local(&d, &d.with_extension("out"))),
        &["shot.bmp", "unsupported image type", ".tiff"],
    );
}

#[test]
fn sizes_beyond_the_device_are_refused_up_front() {
    let d = capture("huge");
    edit_json(&d, |v| v["texture"] = serde_json::json!({"width": 100000, "height": 100000}));
    fails_with(&args(&plan(&d)), &["capture.json", "100000×100000"]);
    let d = capture("big");
    edit_json(&d, |v| v["texture"] = serde_json::json!({"width": 16384, "height": 16384}));
    fails_with(&args(&plan(&d)), &["capture.json", "16384×16384", "MiB", "binds at most"]);
    // A photon count beyond any device is a bad command line (exit 2), naming the flag.
    let d = capture("photons");
    let out = d.with_extension("out");
    let mut a = estimate_local(&d, &out);
    a.extend(["--photons".into(), "4000000000".into()]);
    let o = run(&args(&a));
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("'4000000000' for '--photons") && e.contains("GiB"), "{e}");
}

/// A camera whose `up` is parallel to its view to rounding (a cross product of 1e-9, not 0) is
/// refused by name, as an exactly parallel one is.
#[test]
fn a_camera_up_parallel_to_the_view_to_rounding_is_refused() {
    for up in [[0.0, 0.0, 1.0], [1e-9, 0.0, 1.0]] {
        let d = capture("parallel-up");
        edit_json(&d, |v| {
            let cam = v["cameras"].as_object_mut().unwrap().values_mut().next().unwrap();
            cam["origin"] = serde_json::json!([0.0, 0.0, 2.0]);
            cam["target"] = serde_json::json!([0.0, 0.0, 0.0]);
            cam["up"] = serde_json::json!(up);
        });
        fails_with(&args(&plan(&d)), &["capture.json", "up must not be parallel to the view"]);
    }
}

/// A closed sphere with outward faces, a camera outside and a light at `light`.
fn sphere_capture(name: &str, light: [f32; 3], target: [f32; 3]) -> PathBuf {
    let d = temp_dir(name);
    let mut tris = synth::sphere_inside(0.1, 16, 32).triangles;
    for t in &mut tris {
        t.p.swap(1, 2);
        t.n.swap(1, 2);
        t.uv.swap(1, 2);
        t.n = t.n.map(|n| -n);
    }
    Mesh::from_triangles(tris).save_obj(&d.join("mesh.obj")).unwrap();
    let json = serde_json::json!({
        "format": "gpu-reflect/capture@1",
        "mesh": "mesh.obj",
        "texture": {"width": 32, "height": 16},
        "cameras": {"cam": {"origin": [0.0, 0.0, 0.5], "target": target, "up": [0.0, 1.0, 0.0], "fov_y_deg": 30.0, "width": 16, "height": 16}},
        "lights": [{"position": [0.0, 0.2, 0.5], "intensity": [1.0, 1.0, 1.0]}, {"position": light, "intensity": [1.0, 1.0, 1.0]}],
        "shots": [{"camera": "cam", "light": 0, "image": "images/a.exr"}, {"camera": "cam", "light": 1, "image": "images/b.exr"}]
    });
    std::fs::write(d.join("capture.json"), json.to_string()).unwrap();
    d
}

#[test]
fn a_light_inside_the_object_is_refused() {
    let d = sphere_capture("inside", [0.01, 0.0, 0.0], [0.0, 0.0, 0.0]);
    fails_with(&args(&plan(&d)), &["capture.json", "lights[1]", "inside the object"]);
    let d = sphere_capture("outside", [0.0, 0.0, 0.4], [0.0, 0.0, 0.0]);
    let o = run(&args(&plan(&d)));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_camera_that_sees_nothing_is_refused() {
    let d = sphere_capture("blind", [0.0, 0.0, 0.4], [0.0, 0.0, 1.0]);
    fails_with(&args(&plan(&d)), &["capture.json", "camera \"cam\"", "sees no texel"]);
}

/// Starts a Method III estimate, waits until it is iterating, and returns the child.
fn start_long_estimate(d: &Path, out: &Path) -> std::process::Child {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["estimate", d.to_str().unwrap(), "--out", out.to_str().unwrap(), "--lights", "all"])
        .args(["--iterations", "100000", "--photons", "20000"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    loop {
        let line = lines.next().expect("estimate ended before iterating").unwrap();
        if line.contains("iteration 1/") {
            break;
        }
    }
    // Keep draining stderr so the child never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    child
}

/// Staging folders beside `out` (`.out.staging-PID`).
fn staging_dirs(out: &Path) -> Vec<PathBuf> {
    let name = format!(".{}.staging-", out.file_name().unwrap().to_string_lossy());
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&name))
        .map(|e| e.path())
        .collect()
}

#[test]
fn a_killed_or_interrupted_estimate_keeps_the_earlier_result() {
    let d = capture("kill");
    let out = d.with_extension("out");
    // A finished earlier run, then a new run into the same folder that is killed.
    let o = run(&args(&estimate_local(&d, &out)));
    assert!(o.status.success(), "{}", stderr(&o));
    let earlier = std::fs::read(out.join("report.json")).unwrap();
    let mut child = start_long_estimate(&d, &out);
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read(out.join("report.json")).unwrap(),
        earlier,
        "a killed run touched the earlier result"
    );
    // Ctrl-C (SIGINT): stops promptly with exit code 130, the earlier result intact and its own
    // staging folder gone (the killed run's is removed by the next run).
    let mut child = start_long_estimate(&d, &out);
    assert!(staging_dirs(&out).len() == 1, "the killed run's staging folder was not taken over");
    let t = std::time::Instant::now();
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(130), "an interrupted run must exit with 130");
    assert!(t.elapsed().as_secs_f64() < 20.0, "took {:?} to stop", t.elapsed());
    assert_eq!(
        std::fs::read(out.join("report.json")).unwrap(),
        earlier,
        "an interrupted run touched the earlier result"
    );
    assert!(staging_dirs(&out).is_empty(), "an interrupted run left {:?}", staging_dirs(&out));
    // A re-run replaces it cleanly.
    let o = run(&args(&estimate_local(&d, &out)));
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["complete"], true);
    assert!(!gpu_reflect::util::fsutil::previous_of(&out).exists());
}

/// A second run into a folder that another run is writing refuses at once, naming its process.
#[test]
fn one_writer_per_folder() {
    let d = capture("lock");
    let out = d.with_extension("out");
    let mut child = start_long_estimate(&d, &out);
    let t = std::time::Instant::now();
    let e = fails_with(
        &args(&estimate_local(&d, &out)),
        &["out", "being written by another gpu-reflect run", &child.id().to_string()],
    );
    assert!(t.elapsed().as_secs_f64() < 5.0, "refusing took {:?}: {e}", t.elapsed());
    child.kill().unwrap();
    child.wait().unwrap();
    // The killed run's lock is taken over.
    let o = run(&args(&estimate_local(&d, &out)));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_missing_adapter_is_an_error_naming_it() {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .arg("info")
        .env("GPU_REFLECT_ADAPTER", "no-such-gpu-9000")
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("no-such-gpu-9000") && e.contains("available"), "{e}");
}

#[test]
fn a_lost_device_is_an_error_naming_the_adapter() {
    let gpu = common::gpu();
    let scene = gpu_reflect::scene::Scene::new(synth::fold(0.2, 2, 8), 8, 8);
    let scene_gpu = gpu_reflect::gpu::scene::SceneGpu::new(&gpu, &scene).unwrap();
    let tracer = gpu_reflect::gpu::trace_rays::RayTracer::new(&gpu).unwrap();
    gpu.device.destroy();
    let rays =
        vec![
            gpu_reflect::model::layout::GpuRay { dir: [0.0, 0.0, -1.0], tmax: 1e9, ..Default::default() };
            8
        ];
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tracer.trace_on_adapter(&gpu, &scene_gpu, &rays)
    }));
    let e = match r {
        Ok(Err(e)) => e.to_string(),
        Ok(Ok(_)) => panic!("tracing on a destroyed device succeeded"),
        Err(_) => panic!("tracing on a destroyed device panicked"),
    };
    assert!(e.contains(&gpu.info.name), "{e}");
}

/// `plan --out` that cannot be written fails before the plan's work, naming the path: nothing
/// of the plan is printed.
#[test]
fn a_plan_that_cannot_be_written_fails_before_its_work() {
    let d = capture("plan-out");
    let o = run(&["plan", d.to_str().unwrap(), "--out", "/proc/gpu-reflect-no/plan.json"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("/proc/gpu-reflect-no/plan.json: cannot be written here"), "{e}");
    assert!(o.stdout.is_empty(), "printed {}", String::from_utf8_lossy(&o.stdout));
}

/// Every JSON a command prints or writes says what it is and which run made it: its `format`,
/// and the tool, version, commit and command line (and the adapter where one ran).
#[test]
fn every_json_output_has_its_format_and_provenance() {
    let d = capture("provenance");
    // Outputs beside the capture, never inside it.
    let o = d.with_extension("out");
    let (est, plan_file) = (o.join("est"), o.join("plan.json"));
    let s = |p: &Path| p.display().to_string();
    let runs: Vec<(Vec<String>, &str)> = vec![
        (vec!["info".into(), "--json".into()], "gpu-reflect/info@1"),
        (vec!["plan".into(), s(&d), "--json".into(), "--out".into(), s(&plan_file)], "gpu-reflect/plan@1"),
        ([estimate_local(&d, &est), vec!["--json".into()]].concat(), "gpu-reflect/estimate-report@1"),
        (
            vec![
                "export".into(),
                s(&d),
                "--estimate".into(),
                s(&est),
                "--gltf".into(),
                s(&o.join("m.glb")),
                "--json".into(),
            ],
            "gpu-reflect/export@1",
        ),
        (
            vec![
                "compare".into(),
                s(&d),
                "--estimate".into(),
                s(&est),
                "--photons".into(),
                "20000".into(),
                "--json".into(),
            ],
            "gpu-reflect/compare@1",
        ),
        (
            vec![
                "unwrap".into(),
                s(&d.join("mesh.obj")),
                "--out".into(),
                s(&o.join("u.obj")),
                "--size".into(),
                "16".into(),
                "--json".into(),
            ],
            "gpu-reflect/unwrap@1",
        ),
    ];
    let check = |v: &serde_json::Value, format: &str, command: &str, what: &str| {
        assert_eq!(v["format"], format, "{what}");
        let p = &v["provenance"];
        assert_eq!(p["tool"], "gpu-reflect", "{what}");
        assert_eq!(p["version"], env!("CARGO_PKG_VERSION"), "{what}");
        assert!(p["commit"].as_str().is_some_and(|c| !c.is_empty()), "{what}");
        let line: Vec<&str> =
            p["command_line"].as_array().unwrap().iter().map(|a| a.as_str().unwrap()).collect();
        assert_eq!(line.get(1), Some(&command), "{what}: {line:?}");
    };
    for (a, format) in &runs {
        let o = run(&args(a));
        assert!(o.status.success(), "{a:?}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{a:?}: {e}"));
        check(&v, format, &a[0], &format!("{a:?}"));
    }
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    check(&read(&plan_file), "gpu-reflect/plan@1", "plan", "plan --out");
    let report = read(&est.join("report.json"));
    check(&report, "gpu-reflect/estimate-report@1", "estimate", "report.json");
    assert!(report["provenance"]["seed"].is_u64() && report["provenance"]["adapter"].is_string());
}
