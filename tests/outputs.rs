//! Nothing a user points us at is ever lost: every command that writes refuses an output that
//! is, holds or lies inside one of its inputs, and an existing folder or file it did not write,
//! with exit 2 before any work; every input is byte-identical afterwards. Run on a copy of the
//! shared real ball.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BALL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/real/diligent-ball");

/// `gpu-reflect ARGS` run in `cwd`.
fn run(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).current_dir(cwd).args(args).output().unwrap()
}

/// Every file, folder and link under `dir` with its bytes (a link: its target; a folder: empty).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let (path, kind) = (e.path(), e.file_type().unwrap());
            if kind.is_symlink() {
                out.insert(
                    path.clone(),
                    std::fs::read_link(&path).unwrap().into_os_string().into_encoded_bytes(),
                );
            } else if kind.is_dir() {
                out.insert(path.clone(), Vec::new());
                walk(&path, out);
            } else {
                out.insert(path.clone(), std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, &mut out);
    out
}

/// The entries of `before` that are gone or changed in `after`.
fn changed(before: &BTreeMap<PathBuf, Vec<u8>>, after: &BTreeMap<PathBuf, Vec<u8>>) -> Vec<PathBuf> {
    before.iter().filter(|(p, bytes)| after.get(*p) != Some(bytes)).map(|(p, _)| p.clone()).collect()
}

/// A work folder holding `ball/` (a copy of the shared real capture) and `docs/` (a user's own
/// folder with two files).
fn work(name: &str) -> PathBuf {
    let dir = common::fresh_dir(name);
    common::copy_dir(Path::new(BALL), &dir.join("ball"));
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    std::fs::write(dir.join("docs/thesis.tex"), "my thesis").unwrap();
    std::fs::write(dir.join("docs/notes.txt"), "my notes").unwrap();
    dir
}

/// Writes `est/`, a Method I estimate of `dir/ball`.
fn estimate_local(dir: &Path) {
    let o = run(dir, &["-q", "estimate", "ball", "--out", "est", "--method", "local"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Asserts that `args` (run in `cwd`) is refused with exit 2, its message holding every one of
/// `says`, and that nothing under `tree` changed.
fn assert_refused(tree: &Path, cwd: &Path, args: &[&str], says: &[&str]) {
    let before = snapshot(tree);
    let o = run(cwd, args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?} must be refused with exit 2: {err}");
    for s in says {
        assert!(err.contains(s), "{args:?}: the message should say {s:?}: {err}");
    }
    assert!(err.contains("nothing was written or changed"), "{args:?}: {err}");
    let after = snapshot(tree);
    assert_eq!(changed(&before, &after), Vec::<PathBuf>::new(), "{args:?} changed what it read");
    let added: Vec<_> = after.keys().filter(|p| !before.contains_key(*p)).collect();
    assert!(added.is_empty(), "{args:?} left {added:?}");
}

/// The rows: an estimate whose --out is the capture, inside it, the capture by another
/// spelling or a link, or the folder that holds it.
#[test]
fn an_estimate_never_writes_over_around_or_inside_its_capture() {
    let dir = work("outputs-estimate");
    #[cfg(unix)]
    std::os::unix::fs::symlink("ball", dir.join("ball-link")).unwrap();
    let parent = dir.display().to_string();
    for (out, relation) in [
        ("ball", "is the capture ball"),
        ("ball/images", "lies inside the capture ball"),
        ("ball/../ball", "is the capture ball"),
        ("./ball/", "is the capture ball"),
        ("ball-link", "is the capture ball"),
        ("ball/images/new", "lies inside the capture ball"),
        (".", "holds the capture ball"),
        (parent.as_str(), "holds the capture ball"),
    ] {
        assert_refused(
            &dir,
            &dir,
            &["estimate", "ball", "--out", out],
            &[&format!("--out {out}: {relation}")],
        );
    }
    // A photograph named from outside the capture is an input too.
    let desc = dir.join("ball/capture.json");
    let text = std::fs::read_to_string(&desc).unwrap();
    let first = serde_json::from_str::<serde_json::Value>(&text).unwrap()["shots"][0]["image"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::create_dir_all(dir.join("photos")).unwrap();
    std::fs::rename(dir.join("ball").join(&first), dir.join("photos/first.png")).unwrap();
    std::fs::write(&desc, text.replacen(&format!("\"{first}\""), "\"../photos/first.png\"", 1)).unwrap();
    assert_refused(
        &dir,
        &dir,
        &["estimate", "ball", "--out", "photos"],
        &["holds the photograph of shots[0]"],
    );
}

/// Every command with an output, pointed at its inputs or at a user's folder, is refused and
/// changes nothing; pointed at a new place it writes there, and again over its own result.
#[test]
fn every_command_with_an_output_refuses_its_inputs_and_folders_it_did_not_make() {
    let dir = work("outputs-commands");
    estimate_local(&dir);
    std::fs::write(dir.join("shots.json"), std::fs::read(dir.join("ball/capture.json")).unwrap()).unwrap();
    std::fs::create_dir_all(dir.join("sparse")).unwrap();
    let refused: &[(&[&str], &[&str])] = &[
        (
            &["estimate", "ball", "--out", "docs"],
            &["--out docs: is a folder gpu-reflect did not make", "notes.txt"],
        ),
        (
            &["render", "ball", "--params", "est", "--out", "est"],
            &["--out est: is the parameter maps (--params) est"],
        ),
        (
            &["render", "ball", "--params", "est", "--shots", "shots.json", "--out", "docs"],
            &["--out docs: is a folder gpu-reflect did not make"],
        ),
        (&["render", "ball", "--params", "est", "--out", "ball/images"], &["lies inside the capture ball"]),
        (
            &["render", "ball", "--params", "est", "--shots", "shots.json", "--out", "shots.json"],
            &["is the shot list (--shots) shots.json"],
        ),
        (
            &["plan", "ball", "--out", "ball/capture.json"],
            &["--out ball/capture.json: lies inside the capture ball"],
        ),
        (
            &["plan", "ball", "--out", "docs/notes.txt"],
            &["--out docs/notes.txt: exists and is not a file gpu-reflect wrote"],
        ),
        (
            &["export", "ball", "--estimate", "est", "--gltf", "ball/mesh.obj"],
            &["--gltf ball/mesh.obj: lies inside the capture ball"],
        ),
        (
            &["export", "ball", "--estimate", "est", "--gltf", "est/diffuse.exr"],
            &["lies inside the estimate's maps (--estimate) est"],
        ),
        (
            &["export", "ball", "--estimate", "est", "--gltf", "docs/thesis.tex"],
            &["exists and is not a file gpu-reflect wrote"],
        ),
        (
            &["export", "ball", "--estimate", "est", "--mitsuba", "est"],
            &["--mitsuba est: is the estimate's maps"],
        ),
        (&["export", "ball", "--estimate", "est", "--pbr", "."], &["--pbr .: holds the capture ball"]),
        (
            &["export", "ball", "--estimate", "est", "--pbr", "docs"],
            &["--pbr docs: is a folder gpu-reflect did not make"],
        ),
        (
            &["export", "ball", "--estimate", "est", "--pbr", "set", "--gltf", "set/model.glb"],
            &["--gltf set/model.glb: lies inside the --pbr output set"],
        ),
        (&["synth", "ball", "--rig", "ball", "--out", "ball"], &["--out ball: is the capture ball"]),
        (&["synth", "ball", "--out", "docs"], &["--out docs: is a folder gpu-reflect did not make"]),
        (
            &[
                "import",
                "colmap",
                "sparse",
                "--images",
                "ball/images",
                "--lights-file",
                "ball/capture.json",
                "--mesh",
                "ball/mesh.obj",
                "--out",
                "ball",
            ],
            &["--out ball: holds the photographs (--images) ball/images"],
        ),
        (
            &[
                "import",
                "colmap",
                "sparse",
                "--images",
                "ball/images",
                "--lights-file",
                "shots.json",
                "--mesh",
                "ball/mesh.obj",
                "--out",
                "sparse/cap",
            ],
            &["--out sparse/cap: lies inside the COLMAP model sparse"],
        ),
        (
            &["unwrap", "ball/mesh.obj", "--out", "ball/mesh.obj"],
            &["--out ball/mesh.obj: is the mesh ball/mesh.obj"],
        ),
        (
            &["simplify", "ball/mesh.obj", "--triangles", "100", "--out", "ball/mesh.obj"],
            &["is the mesh ball/mesh.obj"],
        ),
        (
            &["simplify", "ball/mesh.obj", "--triangles", "100", "--out", "docs/notes.txt"],
            &["not a file gpu-reflect wrote"],
        ),
        (&["demo", "--quick", "--out", "docs"], &["--out docs: is a folder gpu-reflect did not make"]),
        (
            &["reproduce", "--scenes", "fold-glossy", "--out", "docs"],
            &["--out docs: is a folder gpu-reflect did not make"],
        ),
    ];
    for (args, says) in refused {
        assert_refused(&dir, &dir, args, says);
    }
    // A new place is written, and written again over gpu-reflect's own result; a file of the
    // user's dropped into it makes it the user's.
    let before = snapshot(&dir.join("ball"));
    for _ in 0..2 {
        let o =
            run(&dir, &["-q", "export", "ball", "--estimate", "est", "--pbr", "set", "--gltf", "model.glb"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = run(&dir, &["-q", "plan", "ball", "--out", "plan.json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(dir.join("set/basecolor.png").is_file() && dir.join("model.glb").is_file());
    std::fs::write(dir.join("set/mine.txt"), "mine").unwrap();
    assert_refused(
        &dir,
        &dir,
        &["export", "ball", "--estimate", "est", "--pbr", "set"],
        &["--pbr set: holds a file gpu-reflect did not write (mine.txt)"],
    );
    assert_eq!(changed(&before, &snapshot(&dir.join("ball"))), Vec::<PathBuf>::new());
}

/// Output paths drawn from the inputs' own tree — the inputs, their parents, children, siblings,
/// other spellings and links to them — given to a folder output (`export --pbr`) and a file
/// output (`export --gltf`): each is refused exactly when it touches an input, and whatever the
/// outcome nothing that was read changes.
#[test]
fn output_paths_drawn_from_the_inputs_tree_never_change_an_input() {
    let dir = work("outputs-drawn");
    estimate_local(&dir);
    #[cfg(unix)]
    for (link, to) in
        [("to-ball", "ball"), ("to-est", "est"), ("to-mesh", "ball/mesh.obj"), ("to-images", "ball/images")]
    {
        std::os::unix::fs::symlink(to, dir.join(link)).unwrap();
    }
    let first_image =
        std::fs::read_dir(dir.join("ball/images")).unwrap().next().unwrap().unwrap().file_name();
    let first_image = format!("ball/images/{}", first_image.to_string_lossy());
    let touching = [
        "ball",
        "est",
        "ball/images",
        "ball/mesh.obj",
        "ball/capture.json",
        &first_image,
        "est/figures",
        "est/diffuse.exr",
        ".",
        "ball/new",
        "est/new/deeper",
        "ball/../ball",
        "./est/",
        "ball/images/..",
        "docs/../ball",
        "to-ball",
        "to-est",
        "to-mesh",
        "to-images",
        "to-images/new",
        "to-ball/..",
    ];
    let clear = ["ball-2", "est2", "docs/new", "new/deeper", "ball/../elsewhere", "to-ball/../fresh"];
    let mut n = 0;
    for (i, out) in touching.iter().chain(&clear).enumerate() {
        let is_clear = clear.contains(out);
        for flag in ["--pbr", "--gltf"] {
            // A fresh name per clear case, so that every clear case writes anew.
            let out = if is_clear {
                format!("{out}-{i}{}", if flag == "--gltf" { ".glb" } else { "" })
            } else {
                out.to_string()
            };
            let inputs_before: BTreeMap<_, _> = snapshot(&dir)
                .into_iter()
                .filter(|(p, _)| p.starts_with(dir.join("ball")) || p.starts_with(dir.join("est")))
                .collect();
            let o = run(&dir, &["-q", "export", "ball", "--estimate", "est", flag, &out]);
            let err = String::from_utf8_lossy(&o.stderr);
            if is_clear {
                assert!(o.status.success(), "{flag} {out} is clear of the inputs: {err}");
            } else {
                assert_eq!(o.status.code(), Some(2), "{flag} {out} touches an input: {err}");
                assert!(err.contains(&format!("{flag} {out}: ")), "{err}");
            }
            let after = snapshot(&dir);
            assert_eq!(
                changed(&inputs_before, &after),
                Vec::<PathBuf>::new(),
                "{flag} {out} changed an input"
            );
            n += 1;
        }
    }
    assert_eq!(n, 2 * (touching.len() + clear.len()));
}
