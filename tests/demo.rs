//! The demo's claim, at its quick settings: Method III beats Methods I and II on both Table-1
//! figures (relit vs path-traced images under held-out lights).

mod common;

#[test]
fn demo_method_three_beats_one_and_two_on_both_table1_figures() {
    let gpu = common::gpu();
    let out = std::env::temp_dir().join(format!("gpu-reflect-demo-{}", std::process::id()));
    let r = gpu_reflect::demo::run(&gpu, &out, &gpu_reflect::demo::DemoOptions::new(true)).unwrap();
    for f in [
        "report.json",
        "capture/capture.json",
        "estimate/report.json",
        "estimate/residuals.png",
        "fold_profile_R.png",
        "report.html",
        "estimate/report.html",
    ] {
        assert!(out.join(f).is_file(), "demo did not write {f}");
    }
    // Every image the HTML reports link to exists, and the page has the table and the maps.
    for page in ["report.html", "estimate/report.html"] {
        let html = std::fs::read_to_string(out.join(page)).unwrap();
        let dir = out.join(page).parent().unwrap().to_path_buf();
        let links = gpu_reflect::html::linked_images(&html);
        assert!(links.len() >= 6, "{page} links only {links:?}");
        for l in &links {
            assert!(dir.join(l).is_file(), "{page} links {l}, which does not exist");
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for needle in ["Table 1", "III (photon)", "diffuse.png", "residuals.png", "_diff.png"] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
    screenshot(&out.join("report.html"));
    assert_eq!(r.methods.len(), 3);
    let (one, two, three) = (&r.methods[0].relit, &r.methods[1].relit, &r.methods[2].relit);
    eprintln!("Table 1: I {one:?}\n II {two:?}\n III {three:?}");
    for (name, other) in [("I", one), ("II", two)] {
        assert!(
            three.average.abs() < other.average.abs(),
            "average: III {} vs {name} {}",
            three.average,
            other.average
        );
        assert!(
            three.variance < other.variance,
            "variance: III {} vs {name} {}",
            three.variance,
            other.variance
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Renders `page` in headless Chromium and checks the screenshot (CI installs Debian's
/// `chromium`; elsewhere the check is skipped, loudly, unless GPU_REFLECT_REQUIRE_CHROMIUM is set).
fn screenshot(page: &std::path::Path) {
    let Some(chromium) = ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| std::process::Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()))
    else {
        assert!(
            std::env::var_os("GPU_REFLECT_REQUIRE_CHROMIUM").is_none(),
            "chromium is required but missing"
        );
        eprintln!("SKIPPED: no chromium to render the HTML report");
        return;
    };
    let shot = page.with_file_name("report-screenshot.png");
    let profile = page.with_file_name("chromium-profile");
    let status = std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--window-size=1200,2400",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(status.status.success(), "chromium failed: {}", String::from_utf8_lossy(&status.stderr));
    let img = image::open(&shot).expect("a screenshot").to_rgb8();
    assert_eq!(img.dimensions(), (1200, 2400));
    // Not a blank page: many distinct colours (images, table lines, text).
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 200, "the screenshot looks blank ({} colours)", distinct.len());
    if let Ok(keep) = std::env::var("GPU_REFLECT_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
}
