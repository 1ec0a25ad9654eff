//! The README's main command, at its quick settings, as a user runs it: `gpu-reflect -q demo
//! --quick`. Method III beats Methods I and II on both Table-1 figures (relit vs path-traced
//! images under held-out lights); the report, its figures and the model are written; `-q`
//! leaves only the results on the terminal.

mod common;

use std::process::Command;

#[test]
fn demo_method_three_beats_one_and_two_on_both_table1_figures() {
    let out = std::env::temp_dir().join(format!("gpu-reflect-demo-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["-q", "demo", "--quick", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "demo failed: {stderr}");
    assert!(stderr.trim().is_empty(), "-q printed on stderr: {stderr}");
    let last: Vec<&str> = stdout.lines().rev().take(2).collect();
    assert!(last[1].starts_with("report: ") && last[1].contains("report.html"), "{stdout}");
    assert!(last[0].starts_with("next: gpu-reflect export"), "{stdout}");
    for f in [
        "report.json",
        "capture/capture.json",
        "estimate/report.json",
        "estimate/figures/residuals.png",
        "estimate/figures/residuals.svg",
        "fold_profile_R.png",
        "report.html",
        "estimate/report.html",
        "model.glb",
        "estimate/viewer/data.js",
        "estimate/viewer/viewer.js",
    ] {
        assert!(out.join(f).is_file(), "demo did not write {f}");
    }
    assert_eq!(&std::fs::read(out.join("model.glb")).unwrap()[..4], b"glTF");
    // Every image the HTML reports link to exists, and the page has the table and the maps.
    for page in ["report.html", "estimate/report.html"] {
        let html = std::fs::read_to_string(out.join(page)).unwrap();
        let dir = out.join(page).parent().unwrap().to_path_buf();
        let links = gpu_reflect::report::html::linked_images(&html);
        assert!(links.len() >= 6, "{page} links only {links:?}");
        for l in &links {
            assert!(dir.join(l).is_file(), "{page} links {l}, which does not exist");
            // Plots are shown at their own size, so their text is as large as drawn: ≥ 11 px.
            if l.ends_with(".svg") {
                let svg = std::fs::read_to_string(dir.join(l)).unwrap();
                let sizes: Vec<f64> = svg
                    .split("font-size=\"")
                    .skip(1)
                    .map(|s| s.split('"').next().unwrap().parse().unwrap())
                    .collect();
                assert!(!sizes.is_empty() && sizes.iter().all(|&px| px >= 11.0), "{l}: font sizes {sizes:?}");
            }
        }
        assert!(
            !html.contains("width:340px") && !html.contains(".plot img{width"),
            "{page} shrinks its plots"
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for needle in [
        "Table 1",
        "III (photon)",
        "figures/diffuse.png",
        "figures/status.png",
        "figures/residuals.svg",
        "href=\"model.glb\"",
        // The relighting viewer (tests/viewer.rs checks what it draws).
        "id=\"gr-viewer\"",
        "local_diff.png",
        "radiosity_diff.png",
        "photon_diff.png",
        // A difference scale per method, so that Methods I and II are not solid red on Method
        // III's.
        "difference_scale_local.png",
        "difference_scale_radiosity.png",
        "difference_scale_photon.png",
    ] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
    let fold = std::fs::read_to_string(out.join("fold_profile_R.svg")).unwrap();
    assert!(fold.contains("ρd (R)") && fold.contains("Method III (photon)"), "the plot's text is real text");
    screenshot(&out.join("report.html"));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["format"], "gpu-reflect/demo-report@1");
    assert_eq!(r["provenance"]["tool"], "gpu-reflect");
    assert!(
        r["provenance"]["seed"].is_u64() && r["provenance"]["command_line"].is_array(),
        "{}",
        r["provenance"]
    );
    let methods = r["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 3);
    let figure = |k: usize, f: &str| methods[k]["relit"][f].as_f64().unwrap();
    eprintln!("Table 1: {}", serde_json::to_string(&r["methods"]).unwrap());
    for (name, k) in [("I", 0), ("II", 1)] {
        assert!(
            figure(2, "average").abs() < figure(k, "average").abs(),
            "average: III {} vs {name} {}",
            figure(2, "average"),
            figure(k, "average")
        );
        assert!(
            figure(2, "variance") < figure(k, "variance"),
            "variance: III {} vs {name} {}",
            figure(2, "variance"),
            figure(k, "variance")
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Renders `page` in headless Chromium and checks the screenshot (CI installs Debian's
/// `chromium`; elsewhere the check is skipped, loudly, unless GPU_REFLECT_REQUIRE_CHROMIUM is set).
fn screenshot(page: &std::path::Path) {
    let Some(chromium) = common::chromium() else { return };
    let shot = page.with_file_name("report-screenshot.png");
    let img = common::screenshot(chromium, &format!("file://{}", page.display()), (1200, 2400), &shot);
    assert_eq!(img.dimensions(), (1200, 2400));
    // Not a blank page: many distinct colours (images, table lines, text).
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 200, "the screenshot looks blank ({} colours)", distinct.len());
    if let Ok(keep) = std::env::var("GPU_REFLECT_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
}
