//! `gpu-reflect demo`: the main job on a built-in capture. It synthesises the glossy fold (the
//! paper's Object A) with the independent path tracer, reads it back through the capture reader,
//! re-renders every shot on the GPU from the truth maps — once with direct light only (a local
//! model, as inverse local rendering assumes) and once with photon-mapped interreflection — and
//! reports the real-vs-synthetic differences in the paper's Table-1 terms.

use crate::capture::image_io::{self, RgbImage};
use crate::capture::mesh::Mesh;
use crate::capture::Capture;
use crate::error::{Error, Result};
use crate::gpu::photons::PhotonOptions;
use crate::gpu::GpuContext;
use crate::maps::ParamMaps;
use crate::render::{Light, Renderer};
use crate::scene::Scene;
use crate::synth::{self, SynthOptions};
use serde::Serialize;
use std::path::Path;

/// Real-vs-synthetic differences over the lit pixels of a set of shots.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Differences {
    /// Mean of (synthetic − real) in 8-bit units of the real image's exposure.
    pub average: f64,
    /// Variance of those differences.
    pub variance: f64,
    /// Relative RMSE in linear radiance.
    pub rel_rmse: f64,
}

/// Table-1 figures of `synthetic` against `real` images; 8-bit units use each real image's
/// preview exposure.
pub fn differences(real: &[RgbImage], synthetic: &[RgbImage]) -> Differences {
    let (mut n, mut sum, mut sum2, mut num, mut den) = (0f64, 0f64, 0f64, 0f64, 0f64);
    for (r, s) in real.iter().zip(synthetic) {
        let scale = image_io::auto_exposure(r) as f64 * 255.0;
        for (a, b) in r.pixels.iter().zip(&s.pixels) {
            if a.iter().all(|&v| v <= 0.0) {
                continue;
            }
            for c in 0..3 {
                let d = (b[c] - a[c]) as f64;
                n += 1.0;
                sum += d * scale;
                sum2 += (d * scale).powi(2);
                num += d * d;
                den += (a[c] as f64).powi(2);
            }
        }
    }
    let average = sum / n.max(1.0);
    Differences {
        average,
        variance: sum2 / n.max(1.0) - average * average,
        rel_rmse: (num / den.max(1e-30)).sqrt(),
    }
}

/// What the demo measured.
#[derive(Debug, Serialize)]
pub struct DemoReport {
    /// Adapter used.
    pub adapter: String,
    /// Shots compared.
    pub shots: usize,
    /// Direct light only (a local model) vs the path-traced capture.
    pub local: Differences,
    /// Direct + photon-mapped interreflection vs the path-traced capture.
    pub global: Differences,
    /// Seconds: synthesis (CPU path tracer), GPU rendering.
    pub seconds: [f64; 2],
}

/// Runs the demo into `out`.
pub fn run(gpu: &GpuContext, out: &Path, quick: bool) -> Result<DemoReport> {
    let capture_dir = out.join("capture");
    let opts = SynthOptions {
        size: 64,
        image: if quick { 48 } else { 64 },
        spp: if quick { 32 } else { 64 },
        noise: 0.005,
        seed: 1,
    };
    let t0 = std::time::Instant::now();
    eprintln!("synthesising fold-glossy with the CPU path tracer → {}", capture_dir.display());
    synth::write_capture("fold-glossy", &capture_dir, &opts, |d, n| eprint!("\r  shot {d}/{n}"))?;
    eprintln!();
    let synth_s = t0.elapsed().as_secs_f64();

    let cap = Capture::load(&capture_dir)?;
    let tex = cap.desc.texture;
    let scene = Scene::new(Mesh::load_obj(&cap.path(&cap.desc.mesh))?, tex.width, tex.height);
    let truth =
        cap.desc.truth.as_ref().ok_or_else(|| Error::invalid(&capture_dir, "demo capture lacks truth"))?;
    let maps = ParamMaps::load_files(
        &cap.path(&truth.diffuse),
        &cap.path(&truth.specular),
        &cap.path(&truth.roughness),
        tex.width,
        tex.height,
    )?;
    let real: Vec<RgbImage> = cap
        .desc
        .shots
        .iter()
        .map(|s| image_io::read_rgb(&cap.path(&s.image), cap.desc.image_encoding))
        .collect::<Result<_>>()?;

    let t1 = std::time::Instant::now();
    let renderer = Renderer::new(gpu)?;
    let list = cap.shot_list();
    let popts = PhotonOptions {
        photons: if quick { 300_000 } else { 1_000_000 },
        seed: 2,
        target_count: 150.0,
        ..Default::default()
    };
    eprintln!("rendering {} shots on {}", list.shots.len(), gpu.info.name);
    let local = renderer.render_shots(gpu, &scene, &maps, &list, Light::Direct, &popts, |_, _| {})?;
    let global = renderer
        .render_shots(gpu, &scene, &maps, &list, Light::Global, &popts, |d, n| eprint!("\r  shot {d}/{n}"))?;
    eprintln!();
    let render_s = t1.elapsed().as_secs_f64();

    let relit = out.join("relit");
    for (k, (shot, img)) in list.shots.iter().zip(&global).enumerate() {
        if k % 10 != 0 {
            continue;
        }
        let stem =
            Path::new(&shot.image).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let scale = image_io::auto_exposure(&real[k]);
        image_io::write_srgb_png(&relit.join(format!("{stem}_real.png")), &real[k], scale)?;
        image_io::write_srgb_png(&relit.join(format!("{stem}_global.png")), img, scale)?;
        image_io::write_srgb_png(&relit.join(format!("{stem}_local.png")), &local[k], scale)?;
    }
    let report = DemoReport {
        adapter: gpu.describe(),
        shots: real.len(),
        local: differences(&real, &local),
        global: differences(&real, &global),
        seconds: [synth_s, render_s],
    };
    let json = serde_json::to_string_pretty(&report).expect("report serialises");
    crate::fsutil::write_atomic(&out.join("report.json"), json.as_bytes())?;
    Ok(report)
}
