#![allow(dead_code)]
//! Helpers shared by the integration tests.

use gpu_reflect::gpu::{AdapterChoice, GpuContext};

/// A GPU context; fails the test loudly when there is no adapter (CI must have lavapipe).
pub fn gpu() -> GpuContext {
    match GpuContext::new(&AdapterChoice::default()) {
        Ok(g) => g,
        Err(e) => panic!("no GPU adapter for the tests: {e}"),
    }
}

/// An empty folder `name` under the test's target tmp dir (what an earlier run left is removed).
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Copies the folder `from` to `to`, recursively.
pub fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// Relative RMSE of `a` against `b` over the pixels where `mask` holds.
pub fn rel_rmse(a: &[[f32; 3]], b: &[[f32; 3]], mask: impl Fn(usize) -> bool) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..a.len() {
        if !mask(i) {
            continue;
        }
        for c in 0..3 {
            num += ((a[i][c] - b[i][c]) as f64).powi(2);
            den += (b[i][c] as f64).powi(2);
        }
    }
    (num / den.max(1e-30)).sqrt()
}

/// Writes `actual` and `expected` previews under target/test-output/NAME for a failed image test.
pub fn dump(
    name: &str,
    actual: &gpu_reflect::capture::image_io::RgbImage,
    expected: &gpu_reflect::capture::image_io::RgbImage,
) {
    use gpu_reflect::capture::image_io::{auto_exposure, write_srgb_png, RgbImage};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-output").join(name);
    let s = auto_exposure(expected);
    let _ = write_srgb_png(&dir.join("actual.png"), actual, s);
    let _ = write_srgb_png(&dir.join("expected.png"), expected, s);
    let diff = RgbImage {
        width: actual.width,
        height: actual.height,
        pixels: actual
            .pixels
            .iter()
            .zip(&expected.pixels)
            .map(|(a, b)| [0, 1, 2].map(|c| (a[c] - b[c]).abs()))
            .collect(),
    };
    let _ = write_srgb_png(&dir.join("diff.png"), &diff, s * 4.0);
}

/// The small valid capture several tests share: five shots of the glossy fold at 16² texels,
/// 24² images, 4 paths per pixel.
pub fn small_fold_options() -> gpu_reflect::truth::synth::SynthOptions {
    gpu_reflect::truth::synth::SynthOptions {
        size: 16,
        image: 24,
        spp: 4,
        lights: Some(vec![0, 7, 60, 67, 120]),
        ..Default::default()
    }
}

/// Writes the [`small_fold_options`] capture into `dir`.
pub fn write_small_fold(dir: &std::path::Path) {
    gpu_reflect::truth::synth::write_capture("fold-glossy", dir, &small_fold_options(), |_, _| {}).unwrap();
}

/// The headless Chromium to render pages with: Debian's `chromium` in CI. `None` elsewhere (the
/// caller skips, loudly), unless GPU_REFLECT_REQUIRE_CHROMIUM is set, when it fails.
pub fn chromium() -> Option<&'static str> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| std::process::Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()));
    if found.is_none() {
        assert!(
            std::env::var_os("GPU_REFLECT_REQUIRE_CHROMIUM").is_none(),
            "chromium is required but missing"
        );
        eprintln!("SKIPPED: no chromium to render the page");
    }
    found
}

/// A headless Chromium command with its flags for tests: no sandbox, no network chatter, WebGL
/// on Chromium's software rasteriser, one device pixel per CSS pixel, a profile of its own.
pub fn headless(chromium: &str, profile: &std::path::Path) -> std::process::Command {
    let mut c = std::process::Command::new(chromium);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// A screenshot of `url` in a `width × height` headless window, written to `shot`.
pub fn screenshot(
    chromium: &str,
    url: &str,
    (width, height): (u32, u32),
    shot: &std::path::Path,
) -> image::RgbImage {
    let profile = shot.with_extension("profile");
    let out = headless(chromium, &profile)
        .arg(format!("--window-size={width},{height}"))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(url)
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&profile);
    image::open(shot).expect("a screenshot").to_rgb8()
}
