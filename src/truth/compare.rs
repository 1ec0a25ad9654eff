//! Errors of an estimate against truth maps: per map RMSE, MAE and median relative error, over a
//! chosen set of texels.

use crate::capture::image_io::{self, RgbImage};
use crate::model::maps::ParamMaps;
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
    /// The lobes of the estimate and of the truth (`maps.json`) where they differ: ρs and α then
    /// measure different things and their errors say nothing (ρd is the base's head-on albedo in
    /// both).
    pub lobes_differ: Option<(&'static str, &'static str)>,
    /// Where the truth holds shading normals (`synth --relief`): the mean angle (degrees) of the
    /// estimate's shading normals and of the mesh's to them, over the covered texels.
    pub normals: Option<TexelNormalErrors>,
}

/// The mean angle of the estimate's shading normals (its normal map's, else the mesh's) and of
/// the mesh's own to the truth's, per texel.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TexelNormalErrors {
    /// Texels compared.
    pub texels: usize,
    /// The estimate's, degrees.
    pub mean_deg: f64,
    /// The mesh's, degrees.
    pub mesh_mean_deg: f64,
}

/// Per texel of `scene` that `mask` picks and where `truth` holds a normal: the angles (degrees)
/// of `est`'s shading normal and of the mesh's to it; `None` elsewhere (and everywhere where the
/// maps' sizes differ).
pub fn texel_normal_angles(
    scene: &crate::scene::Scene,
    est: &ParamMaps,
    truth: &ParamMaps,
    mask: impl Fn(usize) -> bool,
) -> Vec<Option<(f64, f64)>> {
    let angle = |a: glam::Vec3, b: glam::Vec3| (a.dot(b).clamp(-1.0, 1.0) as f64).acos().to_degrees();
    let same = truth.texels.len() == est.texels.len();
    (0..scene.atlas.texels.len())
        .map(|i| {
            let x = scene.atlas.texels[i].filter(|_| same && mask(i))?;
            let t = truth.texels[i].own_normal()?;
            Some((angle(est.texels[i].shading_normal(x.normal), t), angle(x.normal, t)))
        })
        .collect()
}

/// [`TexelNormalErrors`] of `est` against `truth` on `scene` over the texels `mask` picks
/// ([`texel_normal_angles`]); `None` where the truth holds no normals or no texel is compared.
pub fn texel_normal_errors(
    scene: &crate::scene::Scene,
    est: &ParamMaps,
    truth: &ParamMaps,
    mask: impl Fn(usize) -> bool,
) -> Option<TexelNormalErrors> {
    let angles: Vec<(f64, f64)> =
        texel_normal_angles(scene, est, truth, mask).into_iter().flatten().collect();
    let n = angles.len();
    let mean = |f: fn(&(f64, f64)) -> f64| angles.iter().map(f).sum::<f64>() / n as f64;
    (n > 0).then(|| TexelNormalErrors { texels: n, mean_deg: mean(|a| a.0), mesh_mean_deg: mean(|a| a.1) })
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
    let truth = ParamMaps::truth_of(capture)?;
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
    let renderer = crate::forward::render::Renderer::new(gpu)?;
    let images = renderer.render_shots(
        gpu,
        &scene,
        &est,
        &list,
        crate::forward::render::Light::Global,
        photons,
        crate::util::progress::counter("rendering shot"),
    )?;
    for (r, (s, i)) in real.iter().zip(list.shots.iter().zip(&images)) {
        if (r.width, r.height) != (i.width, i.height) {
            return Err(crate::Error::invalid(
                capture.path(&s.image),
                "image size does not match its camera",
            ));
        }
    }
    let lobes_differ =
        truth.as_ref().filter(|t| t.lobe() != est.lobe()).map(|t| (est.lobe().name(), t.lobe().name()));
    let normals = truth.as_ref().and_then(|t| texel_normal_errors(&scene, &est, t, covered));
    Ok(CompareReport {
        normals,
        lobes_differ,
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

/// Lights kept out of every fit by `estimate --holdout`: `share` of `lights` (at least one, and
/// at least one left to fit), spread over the rig by farthest-point sampling of their directions
/// from `centre`, starting from the light nearest the rig's mean direction. Whole lights, so
/// every station's shot under a held-out light is held out with it. Returns them ascending.
pub fn holdout_lights(
    lights: &[crate::capture::Light],
    candidates: &[usize],
    share: f32,
    centre: glam::Vec3,
) -> Vec<usize> {
    if candidates.len() < 2 || share <= 0.0 {
        return Vec::new();
    }
    let count = ((share * candidates.len() as f32).round() as usize).clamp(1, candidates.len() - 1);
    let dirs: Vec<glam::Vec3> = candidates.iter().map(|&l| lights[l].emitter().incident(centre).0).collect();
    let mean = dirs.iter().copied().sum::<glam::Vec3>().normalize_or_zero();
    let first = (0..dirs.len()).max_by(|&a, &b| dirs[a].dot(mean).total_cmp(&dirs[b].dot(mean))).unwrap_or(0);
    let mut picked = vec![first];
    let mut gap: Vec<f32> = dirs.iter().map(|d| 1.0 - d.dot(dirs[first])).collect();
    while picked.len() < count {
        // Ties go to the lower index: the choice is deterministic.
        let next = (0..dirs.len())
            .filter(|i| !picked.contains(i))
            .max_by(|&a, &b| gap[a].total_cmp(&gap[b]).then(b.cmp(&a)))
            .expect("fewer picked than candidates");
        picked.push(next);
        for (g, d) in gap.iter_mut().zip(&dirs) {
            *g = g.min(1.0 - d.dot(dirs[next]));
        }
    }
    let mut held: Vec<usize> = picked.into_iter().map(|i| candidates[i]).collect();
    held.sort_unstable();
    held
}

/// How well relit images match photographs over their scored pixels (photo pixels that are
/// usable: inside the mask, finite and not clipped).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Score {
    /// Scored pixels.
    pub pixels: usize,
    /// Relative RMSE in linear radiance: √(Σ(relit − photo)² / Σ photo²) over pixels and
    /// channels.
    pub rel_rmse: f64,
    /// The same with the relit image clipped at the sensor's level first (as the camera would
    /// have recorded it); equal to `rel_rmse` without a declared `saturation`.
    pub rel_rmse_clipped: f64,
    /// Table 1's figures in 8-bit units: both images at the photo's preview exposure,
    /// sRGB-encoded and rounded; the mean of |relit − photo| over pixels and channels.
    pub abs8_mean: f64,
    /// The variance of |relit − photo| in those units.
    pub abs8_var: f64,
    /// The mean of (relit − photo) in those units (positive: the relit image is too bright).
    pub signed8_mean: f64,
}

/// Sums behind a [`Score`], pooled over shots.
#[derive(Clone, Copy, Debug, Default)]
pub struct ScoreSums {
    n: f64,
    num: f64,
    num_clipped: f64,
    den: f64,
    abs: f64,
    abs2: f64,
    signed: f64,
}

impl ScoreSums {
    /// Adds `relit` against `photo` (clipped at the photo's sensor level for `rel_rmse_clipped`),
    /// 8-bit figures at `exposure`.
    pub fn add(&mut self, photo: &crate::capture::image_io::ShotImage, relit: &RgbImage, exposure: f32) {
        let saturation = photo.saturation;
        let eight =
            |v: f32| (image_io::linear_to_srgb((v * exposure).clamp(0.0, 1.0)) * 255.0).round() as f64;
        for ((p, ok), r) in photo.image.pixels.iter().zip(&photo.usable).zip(&relit.pixels) {
            if !ok || p.iter().all(|v| *v <= 0.0) {
                continue;
            }
            self.n += 1.0;
            for c in 0..3 {
                let d = (r[c] - p[c]) as f64;
                let clipped = saturation.map_or(r[c], |s| r[c].min(s[c]));
                self.num += d * d;
                self.num_clipped += ((clipped - p[c]) as f64).powi(2);
                self.den += (p[c] as f64).powi(2);
                let d8 = eight(r[c]) - eight(p[c]);
                self.abs += d8.abs();
                self.abs2 += d8 * d8;
                self.signed += d8;
            }
        }
    }

    /// Pools another's sums into these.
    pub fn merge(&mut self, o: &ScoreSums) {
        self.n += o.n;
        self.num += o.num;
        self.num_clipped += o.num_clipped;
        self.den += o.den;
        self.abs += o.abs;
        self.abs2 += o.abs2;
        self.signed += o.signed;
    }

    /// The figures.
    pub fn score(&self) -> Score {
        let values = (3.0 * self.n).max(1.0);
        let abs8_mean = self.abs / values;
        Score {
            pixels: self.n as usize,
            rel_rmse: (self.num / self.den.max(1e-30)).sqrt(),
            rel_rmse_clipped: (self.num_clipped / self.den.max(1e-30)).sqrt(),
            abs8_mean,
            abs8_var: (self.abs2 / values - abs8_mean * abs8_mean).max(0.0),
            signed8_mean: self.signed / values,
        }
    }
}

/// One held-out shot's score.
#[derive(Clone, Debug, Serialize)]
pub struct ShotScore {
    /// Its image, relative to the capture.
    pub image: String,
    /// Its camera.
    pub camera: String,
    /// Its light (an index into the capture's lights).
    pub light: usize,
    /// How the relit image matches it.
    #[serde(flatten)]
    pub score: Score,
}

/// `estimate --holdout`: the lights no fit saw, and how the final maps relight their shots.
#[derive(Clone, Debug, Serialize)]
pub struct Holdout {
    /// The share of the lights asked for.
    pub share: f32,
    /// The lights held out (indices into the capture's lights).
    pub lights: Vec<usize>,
    /// Pooled over every held-out shot.
    pub pooled: Score,
    /// Per shot.
    pub shots: Vec<ShotScore>,
    /// The diverging scale of the difference images (8-bit units at each photo's exposure):
    /// the 99th percentile of |relit − photo| over the scored pixels.
    pub difference_limit: f64,
}

/// One held-out shot's pictures: the photograph (unscored pixels 0), the relit image, and the
/// preview exposure its 8-bit figures and the difference scale were taken at.
pub struct HeldOutImages {
    /// The photograph.
    pub photo: RgbImage,
    /// The relit image.
    pub relit: RgbImage,
    /// Preview exposure (the photo's 99th percentile at 0.9).
    pub exposure: f32,
}

/// Relights the shots of `held` lights with `maps` (direct light and, with `photons`,
/// photon-mapped interreflection, as `render` does; `None`: direct light only, for an object
/// that sends none of its light back) and scores them against their photographs, with rays and
/// photons on `engine`. Returns the figures and each shot's pictures.
#[expect(
    clippy::too_many_arguments,
    reason = "the capture, its maps, the held-out lights and how to relight"
)]
pub fn validate(
    gpu: &crate::gpu::GpuContext,
    capture: &crate::capture::Capture,
    scene: &crate::scene::Scene,
    maps: &ParamMaps,
    held: &[usize],
    share: f32,
    photons: Option<&crate::gpu::photons::PhotonOptions>,
    engine: crate::gpu::Engine,
) -> crate::Result<(Holdout, Vec<HeldOutImages>)> {
    use crate::forward::render::Light;
    let direct = crate::gpu::photons::PhotonOptions::default();
    let (mode, photons) = match photons {
        Some(p) => (Light::Global, p),
        None => (Light::Direct, &direct),
    };
    let mut list = capture.shot_list();
    list.shots.retain(|s| held.contains(&s.light));
    let photos: Vec<crate::capture::image_io::ShotImage> = list
        .shots
        .iter()
        .enumerate()
        .map(|(i, s)| capture.read_shot(s, &format!("held-out shot {i}")))
        .collect::<crate::Result<_>>()?;
    let renderer = crate::forward::render::Renderer::on(gpu, engine)?;
    let relit = renderer.render_shots(
        gpu,
        scene,
        maps,
        &list,
        mode,
        photons,
        crate::util::progress::counter("relighting held-out shot"),
    )?;
    let mut pooled = ScoreSums::default();
    let mut shots = Vec::new();
    let mut diffs = Vec::new();
    let exposures: Vec<f32> = photos.iter().map(|p| image_io::auto_exposure(&p.image)).collect();
    for (((s, photo), r), &exposure) in list.shots.iter().zip(&photos).zip(&relit).zip(&exposures) {
        let mut sums = ScoreSums::default();
        sums.add(photo, r, exposure);
        pooled.merge(&sums);
        shots.push(ShotScore {
            image: s.image.clone(),
            camera: s.camera.clone(),
            light: s.light,
            score: sums.score(),
        });
        for ((p, ok), q) in photo.image.pixels.iter().zip(&photo.usable).zip(&r.pixels) {
            if *ok && p.iter().any(|v| *v > 0.0) {
                diffs.push(crate::report::plot::signed_difference(*p, *q, exposure * 255.0).abs());
            }
        }
    }
    diffs.sort_by(f32::total_cmp);
    let difference_limit =
        diffs.get(diffs.len().saturating_sub(1) * 99 / 100).map_or(1.0, |v| (*v as f64).max(1.0));
    let images = photos
        .into_iter()
        .zip(relit)
        .zip(exposures)
        .map(|((p, relit), exposure)| HeldOutImages { photo: p.masked_radiance(), relit, exposure })
        .collect();
    Ok((Holdout { share, lights: held.to_vec(), pooled: pooled.score(), shots, difference_limit }, images))
}

#[cfg(test)]
mod tests {
    use super::holdout_lights;
    use crate::capture::Light;
    use glam::Vec3;

    #[test]
    fn held_out_lights_are_a_share_spread_over_the_rig() {
        // An 8 × 8 grid of far lights over the hemisphere above the object.
        let lights: Vec<Light> = (0..64)
            .map(|i| {
                let (x, y) = ((i % 8) as f32 / 7.0 - 0.5, (i / 8) as f32 / 7.0 - 0.5);
                Light::point(Vec3::new(x, y, 1.0).normalize() * 1000.0, Vec3::ONE)
            })
            .collect();
        let all: Vec<usize> = (0..64).collect();
        let held = holdout_lights(&lights, &all, 0.25, Vec3::ZERO);
        assert_eq!(held.len(), 16);
        assert_eq!(held, holdout_lights(&lights, &all, 0.25, Vec3::ZERO), "deterministic");
        // Spread: every quadrant of the grid loses lights, none all of its own.
        for q in 0..4 {
            let in_q = |l: usize| ((l % 8 >= 4) as usize) + 2 * ((l / 8 >= 4) as usize) == q;
            let n = held.iter().filter(|&&l| in_q(l)).count();
            assert!((2..=6).contains(&n), "quadrant {q}: {n} of 16 held out ({held:?})");
        }
        // At least one to fit, at least one held out; only from the candidates.
        assert_eq!(holdout_lights(&lights, &[3, 9], 0.99, Vec3::ZERO).len(), 1);
        assert_eq!(holdout_lights(&lights, &[3, 9], 0.01, Vec3::ZERO).len(), 1);
        assert!(holdout_lights(&lights, &[5], 0.5, Vec3::ZERO).is_empty());
        assert!(holdout_lights(&lights, &[3, 9, 40], 0.5, Vec3::ZERO).iter().all(|l| [3, 9, 40].contains(l)));
    }
}

/// How far a normal map lies from a camera's ground-truth normal image (a photometric-stereo
/// benchmark's, as `reference/normal_gt.exr` of the DiLiGenT captures).
#[derive(Clone, Debug, Serialize)]
pub struct NormalErrors {
    /// Pixels scored: inside the mask, with a truth normal, seeing the mesh.
    pub pixels: usize,
    /// Mean angle of the shading normals (the maps' where they hold them, else the mesh's) to
    /// the truth, degrees.
    pub mean_deg: f64,
    /// Their median angle, degrees.
    pub median_deg: f64,
    /// The mesh's own normals' mean angle to the truth, degrees.
    pub mesh_mean_deg: f64,
    /// The mesh's median, degrees.
    pub mesh_median_deg: f64,
}

/// Scores the shading normals of `maps` on `scene` against `truth` (per pixel of `frame`, world
/// frame, unit; 0 where unknown), inside `mask` where given: each pixel's camera ray meets the
/// mesh, and the normal there is the one rendering shades with (the normal map bilinear between
/// texel centres, `cpu::shade_direct::shading_normal_at`). `None` where no
/// pixel is scored.
pub fn normal_errors(
    scene: &crate::scene::Scene,
    frame: &crate::scene::camera::Frame,
    maps: &ParamMaps,
    truth: &RgbImage,
    mask: Option<&image_io::GreyImage>,
) -> Option<NormalErrors> {
    use glam::Vec3;
    let angle = |a: Vec3, b: Vec3| (a.dot(b).clamp(-1.0, 1.0) as f64).acos().to_degrees();
    let (mut shaded, mut mesh) = (Vec::new(), Vec::new());
    for i in 0..(frame.width * frame.height) as usize {
        let (px, py) = (i as u32 % frame.width, i as u32 / frame.width);
        if mask.is_some_and(|m| m.values.get(i).is_none_or(|v| *v <= 0.0)) {
            continue;
        }
        let Some(t) = truth.pixels.get(i).map(|p| Vec3::from(*p)).filter(|t| t.length() > 0.5) else {
            continue;
        };
        let d = frame.ray(px, py);
        let hit = scene.bvh.trace_closest(frame.origin, d, 3.0e38);
        if hit.tri == crate::model::layout::NONE {
            continue;
        }
        let s = scene.bvh.surface_at(frame.origin, d, &hit);
        let n = crate::cpu::shade_direct::shading_normal_at(
            &maps.texels,
            s.uv,
            (maps.width, maps.height),
            s.normal,
        );
        shaded.push(angle(n, t.normalize()));
        mesh.push(angle(s.normal, t.normalize()));
    }
    if shaded.is_empty() {
        return None;
    }
    let stats = |v: &mut Vec<f64>| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.sort_by(f64::total_cmp);
        (mean, v[v.len() / 2])
    };
    let pixels = shaded.len();
    let (mean_deg, median_deg) = stats(&mut shaded);
    let (mesh_mean_deg, mesh_median_deg) = stats(&mut mesh);
    Some(NormalErrors { pixels, mean_deg, median_deg, mesh_mean_deg, mesh_median_deg })
}
