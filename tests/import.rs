//! From photographs to maps: a COLMAP model written here from a synthetic scene (PINHOLE,
//! fx ≠ fy, principal point off centre) imports to a capture whose estimate equals the native
//! capture's; meshes come as PLY with or without UVs, and `unwrap` builds an atlas; the guide's
//! commands (docs/guide.md) run as written on that fixture.

use glam::{DMat3, DVec3, Vec3};
use gpu_reflect::capture::mesh::{IndexedMesh, Mesh};
use gpu_reflect::capture::Capture;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::Scene;
use gpu_reflect::truth::synth::{self, ImageKind, SynthOptions};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("import-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).current_dir(dir).args(args).output().unwrap()
}

fn ok(o: &Output, what: &str) -> String {
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{what} failed ({:?}): {e}", o.status);
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A rotation matrix's quaternion (Shepperd's method), written out here independently of the
/// importer: COLMAP's QW QX QY QZ of world-to-camera R.
fn quaternion(r: DMat3) -> [f64; 4] {
    let m = |i: usize, j: usize| r.col(j)[i];
    let tr = m(0, 0) + m(1, 1) + m(2, 2);
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [0.25 * s, (m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s, (m(1, 0) - m(0, 1)) / s]
    } else if m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2) {
        let s = (1.0 + m(0, 0) - m(1, 1) - m(2, 2)).sqrt() * 2.0;
        [(m(2, 1) - m(1, 2)) / s, 0.25 * s, (m(0, 1) + m(1, 0)) / s, (m(0, 2) + m(2, 0)) / s]
    } else if m(1, 1) > m(2, 2) {
        let s = (1.0 + m(1, 1) - m(0, 0) - m(2, 2)).sqrt() * 2.0;
        [(m(0, 2) - m(2, 0)) / s, (m(0, 1) + m(1, 0)) / s, 0.25 * s, (m(1, 2) + m(2, 1)) / s]
    } else {
        let s = (1.0 + m(2, 2) - m(0, 0) - m(1, 1)).sqrt() * 2.0;
        [(m(1, 0) - m(0, 1)) / s, (m(0, 2) + m(2, 0)) / s, (m(1, 2) + m(2, 1)) / s, 0.25 * s]
    };
    if q[0] < 0.0 {
        q.map(|v| -v)
    } else {
        q
    }
}

/// The fixture a COLMAP user brings, from a synthetic capture: `sparse/0/{cameras,images}.txt`,
/// `photos/` with the images under COLMAP's NAMEs, `lights.json`, and the mesh as a PLY without
/// texture coordinates (`scan.ply`).
fn write_fixture(cap: &Capture, dir: &Path) {
    let model = dir.join("sparse/0");
    std::fs::create_dir_all(&model).unwrap();
    std::fs::create_dir_all(dir.join("photos")).unwrap();
    let names: Vec<&String> = cap.desc.cameras.keys().collect();
    let mut cams = String::from("# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n# Number of cameras: 1\n");
    for (i, name) in names.iter().enumerate() {
        let c = &cap.desc.cameras[*name];
        let k = c.intrinsics.expect("a calibrated camera");
        assert!(k.fx != k.fy, "the fixture needs fx ≠ fy");
        assert!(
            k.cx != c.width as f64 / 2.0 && k.cy != c.height as f64 / 2.0,
            "the fixture needs an off-centre principal point"
        );
        writeln!(
            cams,
            "{} PINHOLE {} {} {:.17} {:.17} {:.17} {:.17}",
            i + 1,
            c.width,
            c.height,
            k.fx,
            k.fy,
            k.cx,
            k.cy
        )
        .unwrap();
    }
    let mut imgs = String::from("# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
    let mut entries = serde_json::Map::new();
    for (k, s) in cap.desc.shots.iter().enumerate() {
        let c = &cap.desc.cameras[&s.camera];
        let m = c.world_to_camera.expect("a calibrated camera");
        let r = DMat3::from_cols(
            DVec3::new(m[0][0], m[1][0], m[2][0]),
            DVec3::new(m[0][1], m[1][1], m[2][1]),
            DVec3::new(m[0][2], m[1][2], m[2][2]),
        );
        let q = quaternion(r);
        let name = format!("IMG_{:04}.png", k + 1);
        let ci = names.iter().position(|n| **n == s.camera).unwrap() + 1;
        writeln!(
            imgs,
            "{} {:.17} {:.17} {:.17} {:.17} {:.17} {:.17} {:.17} {ci} {name}\n2.5 3.5 -1",
            k + 1,
            q[0],
            q[1],
            q[2],
            q[3],
            m[0][3],
            m[1][3],
            m[2][3]
        )
        .unwrap();
        std::fs::copy(cap.path(&s.image), dir.join("photos").join(&name)).unwrap();
        entries.insert(name, serde_json::json!({ "light": s.light }));
    }
    std::fs::write(model.join("cameras.txt"), cams).unwrap();
    std::fs::write(model.join("images.txt"), imgs).unwrap();
    let lights = serde_json::json!({ "lights": cap.desc.lights, "images": entries });
    std::fs::write(dir.join("lights.json"), serde_json::to_string_pretty(&lights).unwrap()).unwrap();
    // The scan: shared vertices, no texture coordinates, as an ASCII PLY.
    let mesh = Mesh::load(&cap.path(&cap.desc.mesh)).unwrap();
    let indexed = shared_vertices(&mesh);
    write_ply_ascii(&dir.join("scan.ply"), &indexed);
}

/// `mesh` with its corners merged into shared vertices (as a scanner writes them).
fn shared_vertices(mesh: &Mesh) -> IndexedMesh {
    let mut out = IndexedMesh::default();
    let mut index = std::collections::HashMap::new();
    for t in &mesh.triangles {
        let f = [0, 1, 2].map(|k| {
            let key = t.p[k].to_array().map(f32::to_bits);
            *index.entry(key).or_insert_with(|| {
                out.positions.push(t.p[k]);
                out.normals.push(t.n[k]);
                out.positions.len() as u32 - 1
            })
        });
        out.faces.push(f);
    }
    out
}

fn write_ply_ascii(path: &Path, m: &IndexedMesh) {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment a scan\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.positions.len(),
        m.faces.len()
    );
    for (p, n) in m.positions.iter().zip(&m.normals) {
        writeln!(s, "{} {} {} {} {} {}", p.x, p.y, p.z, n.x, n.y, n.z).unwrap();
    }
    for f in &m.faces {
        writeln!(s, "3 {} {} {}", f[0], f[1], f[2]).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

/// The ball look-alike at fixture size: 32² texels, 64² images, 16 of its 64 lights.
fn ball(dir: &Path) -> Capture {
    let opts = SynthOptions {
        size: 32,
        image: 64,
        spp: 4,
        images: ImageKind::Png16,
        lights: Some((0..64).step_by(4).collect()),
        ..Default::default()
    };
    synth::write_capture("ball", dir, &opts, |_, _| {}).unwrap();
    Capture::load(dir).unwrap()
}

fn estimate(dir: &Path, capture: &str, out: &str) -> ParamMaps {
    ok(
        &run_in(
            dir,
            &[
                "estimate",
                capture,
                "--out",
                out,
                "--lights",
                "all",
                "--iterations",
                "2",
                "--photons",
                "20000",
                "-q",
            ],
        ),
        "estimate",
    );
    ParamMaps::load(&dir.join(out), 32, 32).unwrap()
}

#[test]
fn a_colmap_model_imports_to_a_capture_that_estimates_as_the_native_one() {
    let dir = temp_dir("colmap");
    let cap = ball(&dir.join("native"));
    write_fixture(&cap, &dir);
    let o = run_in(
        &dir,
        &[
            "import",
            "colmap",
            "sparse/0",
            "--images",
            "photos",
            "--lights-file",
            "lights.json",
            "--mesh",
            "native/mesh.obj",
            "--out",
            "imported",
            "--size",
            "32",
        ],
    );
    let said = ok(&o, "import");
    assert!(said.contains("1 cameras") && said.contains("16 shots"), "{said}");
    let imported = Capture::load(dir.join("imported")).unwrap();
    // It says how large a texel looks in the photographs, as the scene measures it, and hints
    // at a finer texture when a texel spans more than a pixel.
    let frames: Vec<_> = imported.desc.cameras.values().map(gpu_reflect::scene::camera::Frame::new).collect();
    let f = gpu_reflect::inverse::estimate::load_scene(&imported).unwrap().texel_footprint(&frames).unwrap();
    assert!(said.contains(&format!("texture 32×32: a texel spans {:.2} px", f.median_px)), "{said}");
    assert_eq!(said.contains("hint: "), f.median_px > 1.0, "{said}");
    assert_eq!(imported.desc.format, "gpu-reflect/capture@2");
    let (a, b) = (&cap.desc.cameras["tele"], &imported.desc.cameras["cam1_pose0"]);
    let (pa, pb) = (a.pinhole(), b.pinhole());
    assert!(
        pa.centre().distance(pb.centre()) < 1e-9,
        "camera centres {:?} vs {:?}",
        pa.centre(),
        pb.centre()
    );
    assert_eq!(pa.k, pb.k);
    let native = estimate(&dir, "native", "native-maps");
    let from_colmap = estimate(&dir, "imported", "imported-maps");
    let worst = native
        .texels
        .iter()
        .zip(&from_colmap.texels)
        .flat_map(|(x, y)| {
            (0..3)
                .map(move |c| (x.rho_d[c] - y.rho_d[c]).abs())
                .chain([(x.rho_s - y.rho_s).abs(), (x.alpha - y.alpha).abs()])
        })
        .fold(0.0f32, f32::max);
    assert!(worst <= 1e-5, "the imported capture's maps differ from the native ones by up to {worst}");
    // An existing folder is never overwritten.
    let o = run_in(
        &dir,
        &[
            "import",
            "colmap",
            "sparse/0",
            "--images",
            "photos",
            "--lights-file",
            "lights.json",
            "--mesh",
            "native/mesh.obj",
            "--out",
            "imported",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("exists already"));
}

#[test]
fn unsupported_cameras_and_incomplete_lights_files_are_refused() {
    let dir = temp_dir("colmap-bad");
    let cap = ball(&dir.join("native"));
    write_fixture(&cap, &dir);
    let import = |dir: &Path| {
        run_in(
            dir,
            &[
                "import",
                "colmap",
                "sparse/0",
                "--images",
                "photos",
                "--lights-file",
                "lights.json",
                "--mesh",
                "native/mesh.obj",
                "--out",
                "out",
            ],
        )
    };
    let fails = |o: Output, needles: &[&str]| {
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        for n in needles {
            assert!(e.contains(n), "the error lacks {n:?}: {e}");
        }
    };
    let cams = dir.join("sparse/0/cameras.txt");
    let good = std::fs::read_to_string(&cams).unwrap();
    let k = cap.desc.cameras["tele"].intrinsics.unwrap();
    std::fs::write(&cams, format!("1 OPENCV 64 64 {} {} {} {} 0.01 0.0 0.0 0.0\n", k.fx, k.fy, k.cx, k.cy))
        .unwrap();
    fails(import(&dir), &["cameras.txt", "OPENCV", "colmap image_undistorter"]);
    // SIMPLE_PINHOLE is taken.
    std::fs::write(&cams, format!("1 SIMPLE_PINHOLE 64 64 {} {} {}\n", k.fx, k.cx, k.cy)).unwrap();
    ok(&import(&dir), "SIMPLE_PINHOLE import");
    let cap2 = Capture::load(dir.join("out")).unwrap();
    let k2 = cap2.desc.cameras["cam1_pose0"].intrinsics.unwrap();
    assert_eq!((k2.fx, k2.fy), (k.fx, k.fx));
    std::fs::remove_dir_all(dir.join("out")).unwrap();
    std::fs::write(&cams, good).unwrap();
    // Every image needs an entry in the lights file.
    let lights = dir.join("lights.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&lights).unwrap()).unwrap();
    v["images"].as_object_mut().unwrap().remove("IMG_0003.png");
    std::fs::write(&lights, v.to_string()).unwrap();
    fails(import(&dir), &["lights.json", "IMG_0003.png"]);
    assert!(!dir.join("out").exists(), "a failed import left its folder");
}

#[test]
fn ply_meshes_read_with_or_without_uvs_and_unwrap_builds_an_atlas() {
    let dir = temp_dir("ply");
    // The painted corner (concave, three plates) as a scan: shared vertices, no UVs.
    let (mesh, _) = synth::corner(32);
    let scan = shared_vertices(&mesh);
    write_ply_ascii(&dir.join("scan.ply"), &scan);
    let e = Mesh::load(&dir.join("scan.ply")).unwrap_err().to_string();
    assert!(e.contains("scan.ply") && e.contains("gpu-reflect unwrap"), "{e}");
    let said = ok(&run_in(&dir, &["unwrap", "scan.ply", "--out", "scan_uv.obj", "--size", "64"]), "unwrap");
    assert!(said.contains("charts"), "{said}");
    let unwrapped = Mesh::load(&dir.join("scan_uv.obj")).unwrap();
    assert_eq!(unwrapped.triangles.len(), mesh.triangles.len());
    assert_eq!(unwrapped.uv_outside, 0);
    let area = |m: &Mesh| m.triangles.iter().map(|t| t.area() as f64).sum::<f64>();
    assert!((area(&unwrapped) - area(&mesh)).abs() < 1e-6 * area(&mesh), "the surface changed");
    let scene = Scene::new(unwrapped, 64, 64);
    assert_eq!(scene.atlas.overlapping, 0, "charts overlap in the atlas");
    let covered = scene.atlas.covered();
    assert!(covered > 64 * 64 / 4, "the atlas uses only {covered} of 4096 texels");
    // Every covered texel stands for a point on the corner's plates.
    for t in scene.atlas.texels.iter().flatten() {
        let p = t.pos;
        assert!(
            p.min_element() > -1e-4 && p.max_element() < 0.2 + 1e-4 && p.min_element() < 1e-4,
            "texel at {p:?}"
        );
    }
    // A binary PLY with s, t texture coordinates: one triangle.
    let mut bin = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float s\nproperty float t\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
    for v in [[0.0f32, 0.0, 0.0, 0.1, 0.1], [1.0, 0.0, 0.0, 0.9, 0.1], [0.0, 1.0, 0.0, 0.1, 0.9]] {
        for x in v {
            bin.extend(x.to_le_bytes());
        }
    }
    bin.push(3);
    for i in [0u32, 1, 2] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(dir.join("tri.ply"), &bin).unwrap();
    let tri = Mesh::load(&dir.join("tri.ply")).unwrap();
    assert_eq!(tri.triangles.len(), 1);
    assert_eq!(tri.triangles[0].uv[1], glam::Vec2::new(0.9, 0.1));
    assert_eq!(tri.triangles[0].n[0], Vec3::Z);
    std::fs::write(
        dir.join("bad.ply"),
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
    )
    .unwrap();
    let e = Mesh::load(&dir.join("bad.ply")).unwrap_err().to_string();
    assert!(e.contains("bad.ply"), "{e}");
}

/// The guide (docs/guide.md, "Your own object", which the README's ten lines follow), run as
/// written on the fixture (only Method III's iterations and photons are cut, so the test stays
/// short).
#[test]
fn the_readme_guide_runs_on_the_fixture() {
    let dir = temp_dir("guide");
    let cap = ball(&dir.join("native"));
    write_fixture(&cap, &dir);
    let page = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/guide.md");
    let text = std::fs::read_to_string(&page).unwrap();
    let guide = text
        .split("## Your own object, from photographs to maps")
        .nth(1)
        .expect("docs/guide.md has the guide");
    let guide = guide.split("\n## ").next().unwrap();
    let commands: Vec<&str> =
        guide.lines().map(str::trim).filter(|l| l.starts_with("gpu-reflect ")).collect();
    let names: Vec<&str> = commands.iter().map(|c| c.split_whitespace().nth(1).unwrap()).collect();
    for step in ["unwrap", "import", "plan", "estimate", "export"] {
        assert!(names.contains(&step), "the guide has no `gpu-reflect {step}` command: {commands:?}");
    }
    for c in commands {
        let mut args: Vec<&str> = c.split_whitespace().skip(1).collect();
        if args[0] == "estimate" {
            args.extend(["--iterations", "2", "--photons", "20000"]);
        }
        ok(&run_in(&dir, &args), c);
    }
    // The guide's estimate held lights out: their shots are scored and shown.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ball-maps/report.json")).unwrap()).unwrap();
    let h = &report["holdout"];
    let shots = h["shots"].as_array().expect("report.json has the held-out shots");
    assert!(!shots.is_empty() && !h["lights"].as_array().unwrap().is_empty(), "{h}");
    let pooled = h["pooled"]["rel_rmse"].as_f64().unwrap();
    assert!(pooled > 0.0 && pooled < 0.5, "held-out relit rel. RMSE {pooled}");
    assert!(h["pooled"]["pixels"].as_u64().unwrap() > 100, "{h}");
    let lights: Vec<u64> = report["lights"].as_array().unwrap().iter().map(|l| l.as_u64().unwrap()).collect();
    for l in h["lights"].as_array().unwrap() {
        assert!(!lights.contains(&l.as_u64().unwrap()), "held-out light {l} was fitted: {lights:?}");
    }
    let page = std::fs::read_to_string(dir.join("ball-maps/report.html")).unwrap();
    assert!(page.contains("Validation on held-out lights"));
    for src in gpu_reflect::report::html::linked_images(&page).iter().filter(|s| s.starts_with("holdout/")) {
        assert!(dir.join("ball-maps").join(src).is_file(), "report.html links a missing {src}");
    }
    assert!(dir.join("ball-maps/holdout/difference_scale.png").is_file());
}
