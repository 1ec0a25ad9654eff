//! `gpu-reflect demo`: the main job on a built-in capture. It synthesises the glossy fold (the
//! paper's Object A, Setup 2) with the independent CPU path tracer, plans the lights, estimates
//! with Methods I, II and III, relights each estimate under lights that were *not* used for
//! estimation and compares with the path-traced images (the paper's Table 1), and writes the
//! figures: ρd across the fold (Fig. 5/6), the residual per iteration (Fig. 9) and the
//! measurability (Fig. 4d).

use crate::capture::image_io::{self, RgbImage};
use crate::capture::{Capture, ShotList};
use crate::error::{Error, Result};
use crate::forward::render::{Light, Renderer};
use crate::gpu::photons::PhotonOptions;
use crate::gpu::GpuContext;
use crate::inverse::estimate::{self, EstimateOptions, LightChoice, Method, Report};
use crate::inverse::methods::Status;
use crate::model::maps::ParamMaps;
use crate::report::html;
use crate::report::plot::{self, Plot, Series, COLORS};
use crate::scene::Scene;
use crate::truth::compare::{differences, param_errors, Differences, ParamErrors};
use crate::truth::synth::{self, SynthOptions};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

/// One method's row of the demo's tables.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    /// "I (local)", "II (radiosity)", "III (photon)".
    pub method: String,
    /// Relit vs real under the held-out lights.
    pub relit: Differences,
    /// Parameter errors over the texels Method III fully estimated.
    pub params: ParamErrors,
    /// ρd RMSE within 2 cm of the fold over texels with measured ρd (0 for scenes without a fold).
    pub fold_band_rmse: f64,
}

impl MethodRow {
    /// Table 1's cells: method, average, variance, relit rel. RMSE, ρd RMSE, ρs and α median
    /// relative errors (the Markdown table and the HTML report share them).
    pub fn cells(&self) -> [String; 7] {
        [
            self.method.clone(),
            format!("{:.2}", self.relit.average),
            format!("{:.1}", self.relit.variance),
            format!("{:.2}%", self.relit.rel_rmse * 100.0),
            format!("{:.4}", self.params.diffuse.rmse),
            format!("{:.1}%", self.params.specular.median_rel * 100.0),
            format!("{:.1}%", self.params.roughness.median_rel * 100.0),
        ]
    }
}

/// What the demo measured.
#[derive(Debug, Serialize)]
pub struct DemoReport {
    /// Always `gpu-reflect/demo-report@1`.
    pub format: &'static str,
    /// The run that wrote it: tool, version, commit, command line, photon seed, adapter.
    pub provenance: crate::util::provenance::Provenance,
    /// Adapter used.
    pub adapter: String,
    /// Lights chosen by the plan.
    pub lights: Vec<usize>,
    /// Fig. 4(d) line.
    pub plan: String,
    /// Held-out shots relit.
    pub held_out_shots: usize,
    /// Methods I, II, III.
    pub methods: Vec<MethodRow>,
    /// Method III residual per iteration.
    pub residuals: Vec<f64>,
    /// Kept iteration: an index into `residuals`; in report.json counted from 1, as the page
    /// counts iterations.
    #[serde(serialize_with = "crate::inverse::estimate::counted_from_one")]
    pub chosen_iteration: Option<usize>,
    /// Seconds: synthesis (CPU path tracer), estimation, relighting.
    pub seconds: [f64; 3],
}

/// Settings of one demo run.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// Built-in scene (`synth::SCENES`).
    pub scene: String,
    /// Synthetic capture.
    pub synth: SynthOptions,
    /// Method III iterations.
    pub iterations: usize,
    /// Photon paths per light and iteration.
    pub photons: u32,
    /// Every `held_out_stride`-th unused light of each station is relit.
    pub held_out_stride: usize,
}

impl DemoOptions {
    /// The default demo (a few minutes on lavapipe with two cores) or a quick smoke run.
    pub fn new(quick: bool) -> DemoOptions {
        DemoOptions {
            scene: "fold-glossy".into(),
            synth: SynthOptions {
                size: if quick { 48 } else { 64 },
                image: 48,
                spp: if quick { 96 } else { 256 },
                noise: 0.005,
                seed: 1,
                images: synth::ImageKind::Exr,
                ..Default::default()
            },
            iterations: if quick { 4 } else { 20 },
            photons: if quick { 100_000 } else { 300_000 },
            held_out_stride: if quick { 12 } else { 6 },
        }
    }
}

/// Mean ρd per texel column across the fold: (signed distance from the crease, RGB).
fn fold_profile(scene: &Scene, maps: &ParamMaps, measured: &[bool]) -> Vec<(f64, [f64; 3])> {
    let (w, h) = (scene.tex_w() as usize, scene.tex_h() as usize);
    let mut out = Vec::new();
    for x in 0..w {
        let (mut s, mut sum, mut n) = (0f64, [0f64; 3], 0f64);
        for y in 0..h {
            let i = y * w + x;
            let Some(t) = scene.atlas.texels[i] else { continue };
            if !measured[i] {
                continue;
            }
            let d = glam::Vec2::new(t.pos.x, t.pos.z).length() as f64;
            s += if t.pos.x < 0.0 { -d } else { d };
            for (acc, v) in sum.iter_mut().zip(maps.texels[i].rho_d) {
                *acc += v as f64;
            }
            n += 1.0;
        }
        if n > 0.0 {
            out.push((s / n, sum.map(|v| v / n)));
        }
    }
    out
}

/// Runs the demo into `out`.
pub fn run(gpu: &GpuContext, out: &Path, opts: &DemoOptions) -> Result<DemoReport> {
    let capture_dir = out.join("capture");
    let t0 = Instant::now();
    crate::util::progress::line(&format!("synthesising {} with the CPU path tracer", opts.scene));
    synth::write_capture(&opts.scene, &capture_dir, &opts.synth, crate::util::progress::counter("  shot"))?;
    let is_fold = opts.scene.starts_with("fold");
    let synth_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let cap = Capture::load(&capture_dir)?;
    let scene = estimate::load_scene(&cap)?;
    let tex = cap.desc.texture;
    let truth_desc =
        cap.desc.truth.as_ref().ok_or_else(|| Error::invalid(&capture_dir, "demo capture lacks truth"))?;
    let truth = ParamMaps::load_files(
        &cap.path(&truth_desc.diffuse),
        &cap.path(&truth_desc.specular),
        &cap.path(&truth_desc.roughness),
        tex.width,
        tex.height,
    )?;
    let mut eopts =
        EstimateOptions { method: Method::Photon, lights: LightChoice::Plan, ..Default::default() };
    eopts.photon.iterations = opts.iterations;
    eopts.photon.photons.photons = opts.photons;
    // The paper's study: its iterations run until the residual settles (the windowed rule), not
    // until a pass gains less than `pass_gain`, which on this fold stops at iteration 7 with ρd
    // within 2 cm of the fold at 0.0185 RMSE instead of 0.0158 (relit 2.43% against 2.40%).
    eopts.photon.pass_gain = 0.0;
    eopts.radiosity.pass_gain = 0.0;
    let outcome = estimate::run(gpu, &cap, &scene, &eopts, crate::util::progress::line)?;
    estimate::write(&out.join("estimate"), &outcome, &cap, &scene)?;
    let estimate_s = t1.elapsed().as_secs_f64();

    // Relight under held-out lights: every n-th light of each station that the plan did not use.
    let t2 = Instant::now();
    let used = &outcome.report.lights;
    let mut held = Vec::new();
    for cam in cap.desc.cameras.keys() {
        let unused: Vec<_> =
            cap.desc.shots.iter().filter(|s| &s.camera == cam && !used.contains(&s.light)).collect();
        held.extend(unused.into_iter().step_by(opts.held_out_stride.max(1)).cloned());
    }
    let list = ShotList { cameras: cap.desc.cameras.clone(), lights: cap.desc.lights.clone(), shots: held };
    let real: Vec<RgbImage> = list
        .shots
        .iter()
        .enumerate()
        .map(|(i, s)| Ok(cap.read_shot(s, &format!("held-out shot {i}"))?.masked_radiance()))
        .collect::<Result<_>>()?;
    let renderer = Renderer::new(gpu)?;
    // Relit finer than the estimate traces (more photons per disc): the relit images' own photon
    // noise stays well below the differences they measure.
    let popts = PhotonOptions {
        photons: (opts.photons * 4).max(1_000_000),
        target_count: 256.0,
        seed: 99,
        ..Default::default()
    };
    let photon = outcome.photon.as_ref().expect("Method III ran");
    let radiosity = outcome.radiosity.as_ref().expect("Method II ran");
    let methods = [("I (local)", &outcome.local), ("II (radiosity)", radiosity), ("III (photon)", photon)];
    let full: Vec<bool> = photon.status.iter().map(|s| *s == Status::Full).collect();
    let measured: Vec<bool> =
        photon.status.iter().map(|s| matches!(s, Status::Full | Status::DiffuseOnly)).collect();
    // One photon map per held-out light serves all three estimates (traced with Method III's,
    // re-weighted to the others'), so the methods differ by their parameters, not by noise.
    crate::util::progress::line(&format!(
        "relighting Methods I, II and III under {} held-out shots",
        list.shots.len()
    ));
    let bar = crate::util::progress::bar("relighting", list.shots.len() * methods.len());
    let all_maps: Vec<&ParamMaps> = methods.iter().map(|(_, est)| &est.maps).collect();
    let relit =
        renderer.render_shots_each(gpu, &scene, &all_maps, &list, Light::Global, &popts, |done, _| {
            bar.set_position(done as u64)
        })?;
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for ((name, est), images) in methods.iter().zip(&relit) {
        let band = param_errors(&est.maps, &truth, |i| {
            measured[i]
                && scene.atlas.texels[i].is_some_and(|t| glam::Vec2::new(t.pos.x, t.pos.z).length() <= 0.02)
        });
        rows.push(MethodRow {
            method: name.to_string(),
            relit: differences(&real, images),
            params: param_errors(&est.maps, &truth, |i| full[i]),
            fold_band_rmse: band.diffuse.rmse,
        });
    }
    let relit_rows = write_relit(&out.join("relit"), &list, &real, &relit)?;
    let relight_s = t2.elapsed().as_secs_f64();

    // Fig. 5/6: ρd across the fold, per channel.
    for (c, ch) in ["R", "G", "B"].iter().enumerate().filter(|_| is_fold) {
        let mut series: Vec<Series> = methods
            .iter()
            .enumerate()
            .map(|(k, (name, est))| Series {
                label: format!("Method {name}"),
                color: COLORS[k],
                points: fold_profile(&scene, &est.maps, &measured)
                    .iter()
                    .map(|(s, v)| (s * 100.0, v[c]))
                    .collect(),
                dashed: false,
            })
            .collect();
        series.push(Series {
            label: "truth".into(),
            color: COLORS[5],
            points: fold_profile(&scene, &truth, &measured).iter().map(|(s, v)| (s * 100.0, v[c])).collect(),
            dashed: true,
        });
        let plot = Plot {
            title: format!("ρd ({ch}) across the fold (Fig. 5/6)"),
            x_label: "distance from the fold (cm)".into(),
            y_label: format!("ρd ({ch})"),
            series,
            ..Default::default()
        };
        plot.save(&out.join(format!("fold_profile_{ch}.png")), 560, 360)?;
    }
    let report = DemoReport {
        format: "gpu-reflect/demo-report@1",
        provenance: crate::util::provenance::Provenance::of_this_run(
            Some(eopts.photon.photons.seed),
            Some(gpu.describe()),
        ),
        adapter: gpu.describe(),
        lights: outcome.report.lights.clone(),
        plan: outcome.report.plan.as_ref().map(|p| p.summary()).unwrap_or_default(),
        held_out_shots: list.shots.len(),
        methods: rows,
        residuals: outcome.report.residuals.clone(),
        chosen_iteration: outcome.report.chosen_iteration,
        seconds: [synth_s, estimate_s, relight_s],
    };
    // The result as a glTF model, as `export` writes it.
    let (glb, _) = crate::export::glb(&scene, &photon.maps, &opts.scene, Some(&cap))?;
    crate::util::fsutil::write_atomic(&out.join("model.glb"), &glb)?;
    write_html(out, &report, &outcome.report, &relit_rows, is_fold)?;
    let json = serde_json::to_string_pretty(&report).expect("report serialises");
    crate::util::fsutil::write_atomic(&out.join("report.json"), json.as_bytes())?;
    Ok(report)
}

/// The methods' names in the relit images' files: Methods I, II and III.
const RELIT_TAGS: [&str; 3] = ["local", "radiosity", "photon"];

/// Every 4th held-out shot as pictures: the measured image, each method's relighting, and each
/// method's signed difference (relit − measured, in Table 1's 8-bit units) on a diverging scale
/// of its own, set by that method's 99th-percentile difference over the shown shots so that each
/// image uses its whole scale; `relit/difference_scale_{local,radiosity,photon}.png` are the
/// scales.
fn write_relit(
    dir: &Path,
    list: &ShotList,
    real: &[RgbImage],
    relit: &[Vec<RgbImage>],
) -> Result<Vec<RelitRow>> {
    let shown: Vec<usize> = (0..list.shots.len()).step_by(4).collect();
    // Each shown shot's preview exposure, once (it sorts the image's pixels).
    let exposure: Vec<f32> = shown.iter().map(|&j| image_io::auto_exposure(&real[j])).collect();
    // One scale per method, set by its own 99th-percentile difference (one scale for all, set
    // by Method III's, turned Methods I and II solid red).
    let mut limits = [1.0f64; 3];
    for (k, tag) in RELIT_TAGS.iter().enumerate() {
        let mut d: Vec<f32> = Vec::new();
        for (&j, e) in shown.iter().zip(&exposure) {
            for (r, s) in real[j].pixels.iter().zip(&relit[k][j].pixels) {
                if r.iter().any(|&v| v > 0.0) {
                    d.push(plot::signed_difference(*r, *s, e * 255.0).abs());
                }
            }
        }
        d.sort_by(f32::total_cmp);
        let p99 = d.get(d.len().saturating_sub(1) * 99 / 100).copied().unwrap_or(1.0);
        limits[k] = plot::ticks(0.0, p99 as f64 * 1.05)
            .into_iter()
            .find(|&t| t >= p99 as f64)
            .unwrap_or(p99 as f64)
            .max(1.0);
        let path = dir.join(format!("difference_scale_{tag}.png"));
        let bar = plot::diverging_bar(limits[k], "relit − measured (8-bit units): blue darker, red brighter")
            .map_err(|e| Error::invalid(&path, e.to_string()))?;
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(bar), image_io::PngColour::Srgb)?;
    }
    let mut rows = Vec::new();
    for (&j, &exposure) in shown.iter().zip(&exposure) {
        let stem = Path::new(&list.shots[j].image)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        image_io::write_srgb_png(&dir.join(format!("{stem}_real.png")), &real[j], exposure)?;
        for (k, tag) in RELIT_TAGS.iter().enumerate() {
            image_io::write_srgb_png(&dir.join(format!("{stem}_{tag}.png")), &relit[k][j], exposure)?;
            let diff = plot::signed_image(&real[j], &relit[k][j], exposure * 255.0, limits[k] as f32);
            image_io::write_png(
                &dir.join(format!("{stem}_{tag}_diff.png")),
                image::DynamicImage::ImageRgb8(diff),
                image_io::PngColour::Srgb,
            )?;
        }
        rows.push(RelitRow {
            shot: stem.clone(),
            real: format!("relit/{stem}_real.png"),
            methods: RELIT_TAGS.map(|t| format!("relit/{stem}_{t}.png")),
            diffs: RELIT_TAGS.map(|t| format!("relit/{stem}_{t}_diff.png")),
        });
    }
    Ok(rows)
}

/// Table 1 of several scenes as Markdown.
pub fn table_markdown(reports: &[(String, DemoReport)]) -> String {
    let mut md = String::from(
        "| scene | method | average diff (8-bit) | variance | relit rel. RMSE | ρd RMSE | ρs median rel. | α median rel. |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for (scene, r) in reports {
        for m in &r.methods {
            md += &format!("| {scene} | {} |\n", m.cells().join(" | "));
        }
    }
    md
}

/// One row of relit images: the measured shot, each method's relighting and Method III's
/// difference, as paths relative to the demo folder.
pub struct RelitRow {
    /// Shot name.
    pub shot: String,
    /// Measured (path-traced) image.
    pub real: String,
    /// Methods I, II, III.
    pub methods: [String; 3],
    /// Each method's signed difference (relit − measured) on the shared diverging scale.
    pub diffs: [String; 3],
}

/// Writes `OUT/report.html` for a demo folder (its estimate is in `estimate/`).
fn write_html(
    out: &Path,
    demo: &DemoReport,
    estimate: &Report,
    relit: &[RelitRow],
    fold: bool,
) -> Result<()> {
    let mut b = String::new();
    let _ = write!(
        b,
        "<p>The result: <a href=\"model.glb\">model.glb</a> (the mesh with Method III's maps, glTF 2.0, with the capture's cameras and lights: Blender, three.js) and <a href=\"estimate/maps.exr\">estimate/maps.exr</a> (every map as a named layer); the maps as textures (<code>diffuse.png</code>, <code>specular.png</code>, <code>roughness.png</code>) in <code>estimate/</code>.</p><p>{}</p><h2>Table 1: relit vs measured under {} held-out shots</h2>",
        html::escape(&demo.plan),
        demo.held_out_shots
    );
    b.push_str("<table><tr><th>method</th><th>average diff (8-bit)</th><th>variance (8-bit²)</th><th>relit rel. RMSE</th><th>ρd RMSE</th><th>ρs median rel.</th><th>α median rel.</th>");
    if fold {
        b.push_str("<th>ρd RMSE within 2 cm of the fold</th>");
    }
    b.push_str("</tr>");
    for m in &demo.methods {
        b.push_str("<tr>");
        for cell in m.cells() {
            let _ = write!(b, "<td>{}</td>", html::escape(&cell));
        }
        if fold {
            let _ = write!(b, "<td>{:.3}</td>", m.fold_band_rmse);
        }
        b.push_str("</tr>");
    }
    b.push_str("</table>");
    let _ = write!(
        b,
        "<p>Parameter errors over the {} texels Method III fully estimated. Time: synthesis {:.0} s, estimation {:.0} s, relighting {:.0} s.</p>",
        demo.methods.last().map(|m| m.params.texels).unwrap_or(0),
        demo.seconds[0],
        demo.seconds[1],
        demo.seconds[2]
    );
    crate::inverse::estimate::html_body(&mut b, estimate, "estimate/");
    if fold {
        b.push_str("<h2>ρd across the fold (Fig. 5/6)</h2>");
        b.push_str("<div class=\"plot\">");
        for ch in ["R", "G", "B"] {
            html::figure(
                &mut b,
                &format!("fold_profile_{ch}.svg"),
                &format!("mean ρd ({ch}) per texel column"),
            );
        }
        b.push_str("</div>");
    }
    b.push_str("<h2>Relit vs measured (held-out lights)</h2><p>Each method's image relit under a light it was not estimated from, and below it that image minus the measured one, on a scale of its own (set by that method's 99th-percentile difference; saturated beyond its ends):</p><div class=\"maps\">");
    for (tag, name) in RELIT_TAGS.iter().zip(["Method I", "Method II", "Method III"]) {
        html::figure(
            &mut b,
            &format!("relit/difference_scale_{tag}.png"),
            &format!("{name}: relit − measured, in Table 1's 8-bit units"),
        );
    }
    b.push_str("</div><div class=\"wide\"><table class=\"relit\"><tr><th>shot</th><th>measured</th><th>Method I</th><th>Method II</th><th>Method III</th></tr>");
    let cell = |b: &mut String, src: &str| {
        let _ = write!(b, "<td><img src=\"{}\" alt=\"{}\"></td>", html::escape(src), html::escape(src));
    };
    for r in relit {
        let _ = write!(b, "<tr><td rowspan=\"2\">{}</td>", html::escape(&r.shot));
        for src in std::iter::once(&r.real).chain(&r.methods) {
            cell(&mut b, src);
        }
        b.push_str("</tr><tr><td>difference →</td>");
        for src in &r.diffs {
            cell(&mut b, src);
        }
        b.push_str("</tr>");
    }
    b.push_str("</table></div>");
    crate::util::fsutil::write_atomic(&out.join("report.html"), html::page("gpu-reflect demo", &b).as_bytes())
}
