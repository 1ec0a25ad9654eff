//! The relighting viewer of `report.html` (assets/viewer/viewer.js), in headless Chromium: a
//! screenshot of a fixed view and light matches the CPU renderer's direct-light image of the same
//! view (`cpu::shade_direct`) within a few percent, under a point light on the concave fold (cast
//! shadows) and under a directional light on the real ball's look-alike (its long lens, fx ≠ fy
//! and off-centre principal point).

mod common;

use gpu_reflect::capture::image_io::{self, RgbImage};
use gpu_reflect::capture::Capture;
use gpu_reflect::inverse::estimate::{self, EstimateOptions, LightChoice, LobeChoice, Method};
use gpu_reflect::model::layout::NONE;
use gpu_reflect::model::maps::ParamMaps;
use gpu_reflect::scene::camera::Frame;
use gpu_reflect::truth::synth::{self, SynthOptions};
use std::path::{Path, PathBuf};

/// Synthesises `scene`, estimates it with Method I and writes the estimate folder (with its
/// viewer); returns the capture and the folder.
fn estimate_of(scene: &str, name: &str, opts: &SynthOptions) -> (Capture, PathBuf) {
    estimate_in(scene, name, opts, LobeChoice::Ward)
}

/// [`estimate_of`] with the maps in `lobe`.
fn estimate_in(scene: &str, name: &str, opts: &SynthOptions, lobe: LobeChoice) -> (Capture, PathBuf) {
    let dir = common::fresh_dir(name);
    synth::write_capture(scene, &dir.join("capture"), opts, |_, _| {}).expect("synthesise");
    let cap = Capture::load(dir.join("capture")).expect("load");
    let gpu = common::gpu();
    let s = estimate::load_scene(&cap).unwrap();
    let eopts =
        EstimateOptions { method: Method::Local, lights: LightChoice::All, lobe, ..Default::default() };
    let outcome = estimate::run(&gpu, &cap, &s, &eopts, |_| {}).expect("estimate");
    let est = dir.join("estimate");
    estimate::write(&est, &outcome, &cap, &s).expect("write the estimate");
    (cap, est)
}

/// How the viewer's screenshot of one view and light compares with the CPU renderer's image.
#[derive(Debug)]
struct Agreement {
    /// Pixels inside the silhouette and off creases (their 3×3 neighbourhood all sees a front
    /// surface turned the same way).
    pixels: usize,
    /// Of them, the share where the viewer reads the same texel as the CPU renderer.
    same_texel: f64,
    /// The share that reads a texel neither the CPU renderer's nor its neighbour (one column or
    /// row away).
    far: f64,
    /// Relative RMSE where the texel is the same, off shadows' edges.
    rel_rmse: f64,
    /// Share of those pixels off by more than 3% plus one 8-bit step.
    off: f64,
    /// Relative RMSE over every pixel inside.
    rel_rmse_all: f64,
}

/// The viewer's screenshots of `camera` under `light` (shaded, and the texel under each pixel)
/// against the CPU renderer's direct light with the estimate's maps.
fn compare(cap: &Capture, est: &Path, camera: &str, light: usize) -> Option<Agreement> {
    let chromium = common::chromium()?;
    let scene = estimate::load_scene(cap).unwrap();
    let tex = cap.desc.texture;
    let maps = ParamMaps::load(est, tex.width, tex.height).unwrap();
    let frame = Frame::new(&cap.desc.cameras[camera]);
    let params = gpu_reflect::gpu::shade::shade_params(&scene, &frame, &cap.desc.lights[light].emitter());
    let (direct, queries) = gpu_reflect::cpu::shade_direct::shade_direct(&scene.bvh, &maps.texels, &params);
    let (w, h) = (frame.width, frame.height);
    let peak =
        direct.iter().flat_map(|p| p[..3].iter().copied()).filter(|v| v.is_finite()).fold(0.0f32, f32::max);
    assert!(peak > 0.0, "the view is dark under light {light}");
    // Nothing clips: the brightest pixel at 0.8 before the sRGB curve.
    let exposure = 0.8 / peak;
    let page = est.join("report.html");
    let shot = |mode: &str| {
        let url = format!(
            "file://{}#solo&camera={camera}&light={light}&exposure={exposure}&mode={mode}",
            page.display()
        );
        common::screenshot(
            chromium,
            &url,
            (w.max(256), h.max(256)),
            &est.with_file_name(format!("viewer-{mode}.png")),
        )
    };
    let (img, ids) = (shot("shaded"), shot("texel"));
    let ours = RgbImage {
        width: w,
        height: h,
        pixels: (0..w * h)
            .map(|i| {
                img.get_pixel(i % w, i / w).0.map(|v| image_io::srgb_to_linear(v as f32 / 255.0) / exposure)
            })
            .collect(),
    };
    // The texel mode's colour: red the column's low byte, blue the row's, green their high bits.
    let texel_at = |i: usize| {
        let p = ids.get_pixel(i as u32 % w, i as u32 / w).0.map(u32::from);
        (p != [255; 3]).then(|| (p[0] + 256 * (p[1] & 15), p[2] + 256 * (p[1] >> 4)))
    };
    let want = RgbImage { width: w, height: h, pixels: direct.iter().map(|p| [p[0], p[1], p[2]]).collect() };
    // A pixel on a silhouette or a crease shows one side or the other depending on where its
    // centre falls, to rounding: only pixels whose 3×3 neighbourhood all sees a front surface
    // turned the same way (normals within 10°) are compared.
    let normal = |i: usize| glam::Vec3::from(queries[i].normal);
    let inside = |i: usize| {
        let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                let (u, v) = (x + dx, y + dy);
                let j = (v * w as i64 + u) as usize;
                u >= 0
                    && v >= 0
                    && u < w as i64
                    && v < h as i64
                    && queries[j].texel != NONE
                    && normal(j).dot(normal(i)) > 10f32.to_radians().cos()
            })
        }) && want.pixels[i].iter().all(|c| c.is_finite())
    };
    let inside_px: Vec<usize> = (0..want.pixels.len()).filter(|&i| inside(i)).collect();
    assert!(inside_px.len() > (w * h / 8) as usize, "only {} pixels inside the silhouette", inside_px.len());
    let cpu_texel = |i: usize| (queries[i].texel % tex.width, queries[i].texel / tex.width);
    let same = |i: usize| texel_at(i) == Some(cpu_texel(i));
    let near = |a: (u32, u32), b: (u32, u32)| a.0.abs_diff(b.0) <= 1 && a.1.abs_diff(b.1) <= 1;
    let far = inside_px.iter().filter(|&&i| !texel_at(i).is_some_and(|a| near(a, cpu_texel(i)))).count();
    // Likewise a pixel on a shadow's edge (lit where a neighbour is not, or the reverse): the
    // shadow map places the edge to within its own texel, not to a ray's rounding.
    let lit = |i: usize| want.pixels[i].iter().any(|c| *c > 0.0);
    let shadow_edge = |i: usize| {
        let (x, y) = ((i as u32 % w) as i64, (i as u32 / w) as i64);
        (-1..=1).any(|dy| (-1..=1).any(|dx| lit(((y + dy) * w as i64 + x + dx) as usize) != lit(i)))
    };
    let same_px: Vec<usize> = inside_px.iter().copied().filter(|&i| same(i)).collect();
    let step = 1.0 / 255.0 / exposure;
    let off = same_px
        .iter()
        .filter(|&&i| {
            (0..3).any(|c| (ours.pixels[i][c] - want.pixels[i][c]).abs() > 0.03 * want.pixels[i][c] + step)
        })
        .count();
    let a = Agreement {
        pixels: inside_px.len(),
        same_texel: same_px.len() as f64 / inside_px.len() as f64,
        far: far as f64 / inside_px.len() as f64,
        rel_rmse: common::rel_rmse(&ours.pixels, &want.pixels, |i| inside(i) && same(i) && !shadow_edge(i)),
        off: off as f64 / same_px.len() as f64,
        rel_rmse_all: common::rel_rmse(&ours.pixels, &want.pixels, inside),
    };
    eprintln!("camera {camera}, light {light}: {a:?}");
    if a.rel_rmse > 0.01 || a.off > 0.005 {
        common::dump(&format!("viewer-{camera}-{light}"), &ours, &want);
    }
    Some(a)
}

/// The bounds every view must keep. Rasterisers snap vertices to a sub-pixel grid (1/16 to
/// 1/256 of a pixel), so a pixel centre within that of a texel's edge may read its neighbour;
/// where the texels agree, what is left is the half-float maps and the shadow map's edges.
fn check(a: &Agreement, what: &str) {
    assert!(a.pixels > 1000, "{what}: only {} pixels compared", a.pixels);
    assert!(
        a.same_texel > 0.97,
        "{what}: the viewer reads the CPU renderer's texel at only {:.1}% of pixels",
        a.same_texel * 100.0
    );
    assert!(
        a.far < 0.001,
        "{what}: {:.2}% of pixels read a texel that is not the CPU renderer's nor its neighbour",
        a.far * 100.0
    );
    assert!(a.rel_rmse < 0.01, "{what}: the viewer is {:.2}% off the CPU renderer", a.rel_rmse * 100.0);
    assert!(a.off < 0.005, "{what}: {:.2}% of pixels off by more than 3%", a.off * 100.0);
    assert!(a.rel_rmse_all < 0.08, "{what}: {:.2}% off over all pixels", a.rel_rmse_all * 100.0);
}

/// The fold at 32² texels under five of its lights, seen at 96² pixels.
fn fold_views() -> SynthOptions {
    SynthOptions { size: 32, image: 96, spp: 4, lights: Some(vec![0, 21, 47, 60, 130]), ..Default::default() }
}

#[test]
fn viewer_matches_the_cpu_renderer_under_a_point_light_with_cast_shadows() {
    let opts = fold_views();
    let (cap, est) = estimate_of("fold-glossy", "viewer-fold", &opts);
    for (camera, light) in [("a", 0), ("mid", 47), ("b", 130)] {
        let Some(a) = compare(&cap, &est, camera, light) else { return };
        check(&a, &format!("fold, camera {camera}, light {light}"));
    }
}

/// Maps in the coated lobe: the viewer's GLSL coat against the CPU twin of the shaders.
#[test]
fn viewer_matches_the_cpu_renderer_in_the_coated_lobe() {
    let opts = fold_views();
    let (cap, est) = estimate_in("fold-plastic", "viewer-coat", &opts, LobeChoice::Ggx);
    let maps = ParamMaps::load(&est, cap.desc.texture.width, cap.desc.texture.height).unwrap();
    assert!(matches!(maps.lobe(), gpu_reflect::model::lobe::Lobe::Ggx { .. }), "maps.json lost the lobe");
    for (camera, light) in [("a", 0), ("mid", 47)] {
        let Some(a) = compare(&cap, &est, camera, light) else { return };
        check(&a, &format!("coated fold, camera {camera}, light {light}"));
    }
}

/// Maps with a normal map (every texel's normal turned off the mesh's by a pattern that changes
/// from texel to texel): the viewer's bilinear normal against the CPU twin of shade_direct.
#[test]
fn viewer_matches_the_cpu_renderer_with_a_normal_map() {
    let opts = fold_views();
    let dir = common::fresh_dir("viewer-normals");
    synth::write_capture("fold-glossy", &dir.join("capture"), &opts, |_, _| {}).expect("synthesise");
    let cap = Capture::load(dir.join("capture")).expect("load");
    let gpu = common::gpu();
    let s = estimate::load_scene(&cap).unwrap();
    let eopts = EstimateOptions { method: Method::Local, lights: LightChoice::All, ..Default::default() };
    let mut outcome = estimate::run(&gpu, &cap, &s, &eopts, |_| {}).expect("estimate");
    for (t, p) in outcome.local.maps.texels.iter_mut().enumerate() {
        if let Some(x) = s.atlas.texels[t] {
            let turn = glam::Quat::from_rotation_y(0.15 * (t as f32 * 0.37).sin());
            p.set_normal(Some(turn * x.normal));
        }
    }
    let est = dir.join("estimate");
    estimate::write(&est, &outcome, &cap, &s).expect("write the estimate");
    let maps = ParamMaps::load(&est, cap.desc.texture.width, cap.desc.texture.height).unwrap();
    assert!(maps.has_normals(), "normal.exr was not written");
    for (camera, light) in [("a", 0), ("mid", 47)] {
        let Some(a) = compare(&cap, &est, camera, light) else { return };
        check(&a, &format!("fold with a normal map, camera {camera}, light {light}"));
    }
}

#[test]
fn viewer_matches_the_cpu_renderer_under_a_directional_light_through_a_long_lens() {
    // Sixteen lights, so that the highlight is measured (two specular conditions per texel).
    let opts = SynthOptions {
        size: 64,
        image: 128,
        spp: 4,
        lights: Some((0..64).step_by(4).collect()),
        ..Default::default()
    };
    let (cap, est) = estimate_of("ball-directional", "viewer-ball", &opts);
    let camera = cap.desc.cameras.keys().next().unwrap().clone();
    for light in [4, 36] {
        let Some(a) = compare(&cap, &est, &camera, light) else { return };
        check(&a, &format!("ball, light {light}"));
    }
}

/// The page's controls, driven the way a user drives them (pointer drags, the wheel, the mode
/// buttons, the reset), in a harness page beside the estimate that loads the viewer as
/// report.html does and reports what each action changed.
#[test]
fn viewer_controls_orbit_the_view_turn_the_light_and_read_a_texel() {
    let opts = SynthOptions {
        size: 16,
        image: 48,
        spp: 2,
        lights: Some(vec![0, 21, 47, 60, 130]),
        ..Default::default()
    };
    let (cap, est) = estimate_of("fold-glossy", "viewer-controls", &opts);
    let Some(chromium) = common::chromium() else { return };
    let harness = est.join("harness.html");
    std::fs::write(&harness, HARNESS).unwrap();
    let out = common::headless(chromium, &est.join("harness-profile"))
        .arg("--virtual-time-budget=20000")
        .arg("--dump-dom")
        .arg(format!("file://{}", harness.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let json = dom.split("<pre id=\"result\">").nth(1).and_then(|s| s.split("</pre>").next());
    let Some(json) = json else {
        panic!("the harness wrote no result: {dom}\n{}", String::from_utf8_lossy(&out.stderr))
    };
    let r: serde_json::Value =
        serde_json::from_str(&json.replace("&quot;", "\"")).expect("the harness's JSON");
    eprintln!("{r}");
    assert_eq!(r["error"], serde_json::Value::Null, "{r}");
    // Orbiting moves the silhouette; turning the light changes the shading but not the silhouette.
    assert!(r["orbit_changed"].as_bool().unwrap() && r["orbit_moved_silhouette"].as_bool().unwrap(), "{r}");
    assert!(r["light_changed"].as_bool().unwrap() && !r["light_moved_silhouette"].as_bool().unwrap(), "{r}");
    assert!(r["zoom_changed"].as_bool().unwrap(), "{r}");
    assert!(r["reset_restored"].as_bool().unwrap(), "{r}");
    assert!(r["modes_differ"].as_bool().unwrap(), "{r}");
    // The readout names a texel and its values as the maps hold them (to the half floats and
    // the three decimals shown).
    let readout = r["readout"].as_str().unwrap();
    let numbers: Vec<f32> = readout
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|t| t.parse().ok())
        .collect();
    assert!(readout.starts_with("texel (") && numbers.len() >= 7, "{readout}");
    let tex = cap.desc.texture;
    let maps = ParamMaps::load(&est, tex.width, tex.height).unwrap();
    let p = &maps.texels[(numbers[1] as u32 * tex.width + numbers[0] as u32) as usize];
    for (shown, held) in numbers[2..7].iter().zip([p.rho_d[0], p.rho_d[1], p.rho_d[2], p.rho_s, p.alpha]) {
        assert!((shown - held).abs() <= 0.0015 + held.abs() * 1e-3, "{readout}: {held} in the maps");
    }
    assert!(r["photo"].as_str().unwrap().ends_with(".png") && r["shots"].as_u64().unwrap() == 5, "{r}");
    // The photograph's caption and the light readout say when the light has left the shot's.
    let text = |k: &str| r[k].as_str().unwrap_or_default().to_string();
    assert!(text("caption_at_shot").contains("the same camera, light and exposure"), "{r}");
    assert!(text("caption_moved").contains("has moved since"), "{r}");
    assert!(
        text("legend_at_shot").contains("light toward (") && text("legend_at_shot").contains("the shot's"),
        "{r}"
    );
    assert!(
        text("legend_moved").contains(", moved") && text("legend_moved") != text("legend_at_shot"),
        "{r}"
    );
}

const HARNESS: &str = r#"<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>
<div id="gr-viewer" data-prefix=""></div>
<script src="viewer/data.js"></script><script src="viewer/viewer.js"></script>
<pre id="result"></pre>
<script>
(async () => {
  const out = {};
  try {
    const frame = () => new Promise((r) => setTimeout(r, 50));
    const root = document.getElementById('gr-viewer');
    const canvas = root.querySelector('canvas');
    const copy = document.createElement('canvas');
    copy.width = canvas.width; copy.height = canvas.height;
    const snap = () => {
      const c = copy.getContext('2d');
      c.drawImage(canvas, 0, 0);
      return c.getImageData(0, 0, copy.width, copy.height).data;
    };
    const differs = (a, b) => a.some((v, i) => Math.abs(v - b[i]) > 2);
    // Background pixels keep the clear colour (20, 20, 23).
    const silhouette = (a) => { const s = []; for (let i = 0; i < a.length; i += 4) s.push(a[i] === 20 && a[i + 1] === 20 && a[i + 2] === 23); return s; };
    const moved = (a, b) => silhouette(a).some((v, i) => v !== silhouette(b)[i]);
    const r = canvas.getBoundingClientRect();
    const at = (fx, fy) => ({ clientX: r.left + r.width * fx, clientY: r.top + r.height * fy, bubbles: true, pointerId: 7, button: 0 });
    const drag = async (extra) => {
      canvas.dispatchEvent(new PointerEvent('pointerdown', { ...at(0.5, 0.5), ...extra }));
      canvas.dispatchEvent(new PointerEvent('pointermove', { ...at(0.62, 0.55), ...extra, buttons: 1 }));
      canvas.dispatchEvent(new PointerEvent('pointerup', { ...at(0.62, 0.55), ...extra }));
      await frame();
    };
    await frame();
    const a = snap();
    const caption = () => root.querySelectorAll('.gr-pane')[1].textContent;
    const legendText = () => root.querySelector('.gr-legend').textContent;
    out.caption_at_shot = caption();
    out.legend_at_shot = legendText();
    await drag({});
    const b = snap();
    out.orbit_changed = differs(a, b);
    out.orbit_moved_silhouette = moved(a, b);
    root.querySelector('button').click();
    await frame();
    out.reset_restored = !differs(a, snap());
    await drag({ shiftKey: true });
    const d = snap();
    out.caption_moved = caption();
    out.legend_moved = legendText();
    out.light_changed = differs(a, d);
    out.light_moved_silhouette = moved(a, d);
    root.querySelector('button').click();
    await frame();
    canvas.dispatchEvent(new WheelEvent('wheel', { ...at(0.5, 0.5), deltaY: 300, cancelable: true }));
    await frame();
    out.zoom_changed = differs(a, snap());
    root.querySelector('button').click();
    await frame();
    const radios = root.querySelectorAll('input[name=gr-mode]');
    const seen = [];
    for (const input of radios) { input.click(); await frame(); seen.push(snap()); }
    out.modes_differ = seen.every((s, i) => seen.every((t, j) => i === j || differs(s, t)));
    radios[0].click();
    await frame();
    canvas.dispatchEvent(new PointerEvent('pointermove', at(0.5, 0.6)));
    out.readout = root.querySelector('.gr-readout').textContent;
    out.photo = root.querySelector('img').getAttribute('src');
    out.shots = root.querySelectorAll('select option').length;
  } catch (e) {
    out.error = String(e && e.stack || e);
  }
  document.getElementById('result').textContent = JSON.stringify(out);
})();
</script></body></html>
"#;

/// report.html as a browser builds it: the validation comes first with its figure, the ρs and α
/// maps say which texels are guessed, the reflectance model is named, and the viewer starts.
#[test]
fn report_page_shows_the_validation_first_and_marks_guessed_maps() {
    let opts = SynthOptions {
        size: 16,
        image: 48,
        spp: 2,
        lights: Some(vec![0, 21, 47, 60, 130, 7, 67, 120]),
        ..Default::default()
    };
    let (_, est) = estimate_of("fold-glossy", "report-page", &opts);
    let Some(chromium) = common::chromium() else { return };
    let out = common::headless(chromium, &est.join("page-profile"))
        .arg("--virtual-time-budget=10000")
        .arg("--dump-dom")
        .arg(format!("file://{}", est.join("report.html").display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && dom.contains("</html>"), "{}", String::from_utf8_lossy(&out.stderr));
    let at = |needle: &str| dom.find(needle).unwrap_or_else(|| panic!("report.html lacks {needle:?}"));
    let validation = at("How well the maps predict light they were not fitted to");
    assert!(validation < at("<h2>Relight</h2>") && validation < at("<h2>Estimated maps</h2>"));
    for figure in ["figures/validation.svg", "figures/specular.png", "figures/roughness.png"] {
        at(&format!("src=\"{figure}\""));
        assert!(est.join(figure).is_file(), "{figure} is named but not written");
    }
    assert!(est.join("figures/validation.png").is_file(), "the validation figure's PNG");
    at("ρs per texel (specular.exr); hatched: not its own fit");
    at("α per texel (roughness.exr); hatched: not its own fit");
    at("Reflectance model: the <b>isotropic Ward lobe</b>");
    // The viewer's script ran: it put its canvas in the page.
    let viewer = at("id=\"gr-viewer\"");
    assert!(dom[viewer..].contains("<canvas"), "the viewer did not start");
}
