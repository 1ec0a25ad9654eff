//! Errors of an estimate against truth maps: per map RMSE, MAE and median relative error, over a
//! chosen set of texels.

use crate::capture::image_io::{self, RgbImage};
use crate::maps::ParamMaps;
use serde::Serialize;

/// Errors of one map.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct MapErrors {
    /// Root mean square error (over texels and channels).
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// Median of |estimate − truth| / truth over texels whose truth is > 0 (NaN if none).
    pub median_rel: f64,
}

/// Errors of the three maps over `texels` texels.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct ParamErrors {
    /// Texels compared.
    pub texels: usize,
    /// ρd (RGB).
    pub diffuse: MapErrors,
    /// ρs.
    pub specular: MapErrors,
    /// α.
    pub roughness: MapErrors,
}

fn errors(pairs: impl Iterator<Item = (f64, f64)>) -> MapErrors {
    let (mut n, mut s2, mut s1) = (0f64, 0f64, 0f64);
    let mut rel = Vec::new();
    for (e, t) in pairs {
        let d = e - t;
        n += 1.0;
        s2 += d * d;
        s1 += d.abs();
        if t > 0.0 {
            rel.push(d.abs() / t);
        }
    }
    rel.sort_by(f64::total_cmp);
    MapErrors {
        rmse: (s2 / n.max(1.0)).sqrt(),
        mae: s1 / n.max(1.0),
        median_rel: if rel.is_empty() { f64::NAN } else { rel[rel.len() / 2] },
    }
}

/// Errors of `est` against `truth` over the texels where `mask` holds.
pub fn param_errors(est: &ParamMaps, truth: &ParamMaps, mask: impl Fn(usize) -> bool) -> ParamErrors {
    let idx: Vec<usize> = (0..est.texels.len().min(truth.texels.len())).filter(|&i| mask(i)).collect();
    let diffuse = errors(idx.iter().flat_map(|&i| {
        (0..3).map(move |c| (est.texels[i].rho_d[c] as f64, truth.texels[i].rho_d[c] as f64))
    }));
    let specular = errors(idx.iter().map(|&i| (est.texels[i].rho_s as f64, truth.texels[i].rho_s as f64)));
    let roughness = errors(idx.iter().map(|&i| (est.texels[i].alpha as f64, truth.texels[i].alpha as f64)));
    ParamErrors { texels: idx.len(), diffuse, specular, roughness }
}

/// `gpu-reflect compare`: the estimate's parameter errors (when the capture has truth) and its
/// relit-vs-real image differences.
#[derive(Clone, Debug, Serialize)]
pub struct CompareReport {
    /// Parameter errors over all covered texels (`None` without truth maps).
    pub params_all: Option<ParamErrors>,
    /// Parameter errors over the texels of each `status.png` value (fully estimated, specular
    /// interpolated, unobserved), when the estimate has a status map.
    pub params_by_status: Vec<(String, ParamErrors)>,
    /// Shots re-rendered.
    pub shots: usize,
    /// Table-1 figures and relative RMSE of the re-rendered shots against their images.
    pub images: Differences,
}

/// Compares the estimate in `estimate_dir` with `capture`: its truth maps and, for `shots`
/// (the capture's own by default), re-rendered images against the real ones.
pub fn compare(
    gpu: &crate::gpu::GpuContext,
    capture: &crate::capture::Capture,
    estimate_dir: &std::path::Path,
    shots: Option<crate::capture::ShotList>,
    photons: &crate::gpu::photons::PhotonOptions,
) -> crate::Result<CompareReport> {
    let tex = capture.desc.texture;
    let scene = crate::scene::load_scene(capture)?;
    let est = ParamMaps::load(estimate_dir, tex.width, tex.height)?;
    let status_path = estimate_dir.join("status.png");
    let status: Option<Vec<u8>> = if status_path.is_file() {
        let g = image::open(&status_path)
            .map_err(|e| crate::Error::invalid(&status_path, format!("cannot read the status map: {e}")))?
            .to_luma8();
        if (g.width(), g.height()) != (tex.width, tex.height) {
            return Err(crate::Error::invalid(
                &status_path,
                format!(
                    "status map is {}×{}, texture is {}×{}",
                    g.width(),
                    g.height(),
                    tex.width,
                    tex.height
                ),
            ));
        }
        Some(g.into_raw())
    } else {
        None
    };
    let truth = capture.truth_maps()?;
    let covered = |i: usize| scene.atlas.texels[i].is_some();
    let params_all = truth.as_ref().map(|t| param_errors(&est, t, covered));
    let mut params_by_status = Vec::new();
    if let (Some(t), Some(s)) = (&truth, &status) {
        for (name, v) in [("full", 255u8), ("diffuse_only", 128), ("unobserved", 64)] {
            params_by_status.push((name.to_string(), param_errors(&est, t, |i| covered(i) && s[i] == v)));
        }
    }
    let list = shots.unwrap_or_else(|| capture.shot_list());
    let real: Vec<crate::capture::image_io::RgbImage> = list
        .shots
        .iter()
        .enumerate()
        .map(|(i, s)| Ok(capture.read_shot(s, &format!("shots[{i}]"))?.masked_radiance()))
        .collect::<crate::Result<_>>()?;
    let renderer = crate::render::Renderer::new(gpu)?;
    let images = renderer.render_shots(
        gpu,
        &scene,
        &est,
        &list,
        crate::render::Light::Global,
        photons,
        crate::progress::counter("rendering shot"),
    )?;
    for (r, (s, i)) in real.iter().zip(list.shots.iter().zip(&images)) {
        if (r.width, r.height) != (i.width, i.height) {
            return Err(crate::Error::invalid(
                capture.path(&s.image),
                "image size does not match its camera",
            ));
        }
    }
    Ok(CompareReport {
        params_all,
        params_by_status,
        shots: list.shots.len(),
        images: differences(&real, &images),
    })
}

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
