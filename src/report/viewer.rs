//! The relighting viewer of `report.html`: the estimate's maps on the mesh under the Ward model,
//! drawn in WebGL2 by `assets/viewer/viewer.js` (no library, no network). This module writes
//! what it reads into `OUT/viewer/`: the script, `data.js` (mesh, maps as half floats, the
//! capture's cameras, lights and shots) and a preview of each listed shot's photograph at the
//! exposure the viewer opens it with, and the page section that holds it.
//!
//! The data travel as a script (`window.GPU_REFLECT_VIEWER = {…}`) because a page opened from
//! disk may load scripts beside it but may not read files or hand images to WebGL.

use crate::capture::{image_io, Capture};
use crate::error::{Error, Result};
use crate::model::maps::ParamMaps;
use crate::report::plot::Category;
use crate::scene::camera::Frame;
use crate::scene::Scene;
use crate::util::provenance::Provenance;
use base64::Engine;
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// The viewer's code, copied beside its data.
pub const SCRIPT: &str = include_str!("../../assets/viewer/viewer.js");
/// `data.js`'s `format`.
pub const FORMAT: &str = "gpu-reflect/viewer@1";
/// Most triangles the viewer is written for (its data grow by about 40 bytes per triangle).
pub const MAX_TRIANGLES: usize = 1_000_000;
/// Maps above this many texels are averaged 2×2 until they fit (12 bytes per texel).
pub const MAX_TEXELS: usize = 1 << 20;
/// Most shots listed, each with a photograph preview; spread evenly over the capture's.
pub const MAX_SHOTS: usize = 64;
/// Longest side of a photograph preview, in pixels.
const PREVIEW_SIDE: u32 = 768;

/// What the viewer shows: the final maps and the scene they belong to.
pub struct ViewerInput<'a> {
    /// The capture (cameras, lights, shots, photographs).
    pub capture: &'a Capture,
    /// Its mesh.
    pub scene: &'a Scene,
    /// The final maps.
    pub maps: &'a ParamMaps,
    /// `status.png`'s value per texel.
    pub status: &'a [u8],
    /// Its legend.
    pub categories: &'a [Category],
    /// Held-out shots' figures by shot image: (image, camera, light) → path in the folder.
    pub holdout: &'a [((String, String, usize), String)],
}

#[derive(Serialize)]
struct Data {
    format: &'static str,
    provenance: Provenance,
    mesh: MeshData,
    maps: MapData,
    bounds: Bounds,
    cameras: Vec<CameraData>,
    lights: Vec<LightData>,
    shots: Vec<ShotData>,
    status: Vec<StatusData>,
    /// The exposure of the first camera's view when no shot is listed.
    exposure: f32,
}

#[derive(Serialize)]
struct MeshData {
    vertices: usize,
    triangles: usize,
    position: String,
    normal: String,
    uv: String,
    index: String,
}

#[derive(Serialize)]
struct MapData {
    width: u32,
    height: u32,
    /// The estimate's own size, where the viewer's maps are averaged down from it.
    source: [u32; 2],
    params: String,
    extra: String,
    rho_s_max: f32,
    alpha_max: f32,
    /// The coat's index of the coated lobe; 0 for Ward.
    ior: f32,
    /// Where the maps hold shading normals: x, y, z, 0 per texel (half floats; 0 where none).
    normals: Option<String>,
}

#[derive(Serialize)]
struct Bounds {
    center: [f32; 3],
    radius: f32,
}

#[derive(Serialize)]
struct CameraData {
    name: String,
    origin: [f32; 3],
    x_axis: [f32; 3],
    y_axis: [f32; 3],
    forward: [f32; 3],
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width: u32,
    height: u32,
}

#[derive(Serialize)]
struct LightData {
    /// Position with w = 1, or direction toward the light with w = 0 (`Emitter::gpu`).
    vec: [f32; 4],
    /// Intensity (point) or irradiance (directional) per RGB channel.
    power: [f32; 3],
}

#[derive(Serialize)]
struct ShotData {
    image: String,
    camera: usize,
    light: usize,
    exposure: f32,
    photo: String,
    holdout: Option<String>,
}

#[derive(Serialize)]
struct StatusData {
    value: u8,
    color: [u8; 3],
    label: String,
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn halves(values: impl Iterator<Item = f32>) -> String {
    let bits: Vec<u16> = values.map(|v| half::f16::from_f32(v).to_bits()).collect();
    b64(bytemuck::cast_slice(&bits))
}

/// The mesh as indexed vertices: corners equal in position, normal and uv become one.
fn indexed(scene: &Scene) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>) {
    let (mut pos, mut nrm, mut uv, mut index) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut seen: HashMap<[u32; 8], u32> = HashMap::new();
    for t in &scene.mesh.triangles {
        for k in 0..3 {
            let (p, n, w) = (t.p[k], t.n[k].normalize_or(glam::Vec3::Z), t.uv[k]);
            let key = [p.x, p.y, p.z, n.x, n.y, n.z, w.x, w.y].map(f32::to_bits);
            let next = seen.len() as u32;
            let i = *seen.entry(key).or_insert_with(|| {
                pos.extend(p.to_array());
                nrm.extend(n.to_array());
                uv.extend(w.to_array());
                next
            });
            index.push(i);
        }
    }
    (pos, nrm, uv, index)
}

/// The maps at most [`MAX_TEXELS`] large: per texel ρd, ρs, α, status, and the shading normal
/// (0 where the texel holds none). Averaging 2×2 keeps covered texels only; the status kept is
/// the least of the four, the normal their mean (renormalised).
fn fitted(maps: &ParamMaps, status: &[u8]) -> (u32, u32, Vec<[f32; 9]>) {
    let (mut w, mut h) = (maps.width, maps.height);
    let mut t: Vec<[f32; 9]> = maps
        .texels
        .iter()
        .zip(status)
        .map(|(p, s)| {
            let n = p.own_normal().map_or([0.0; 3], |n| n.to_array());
            [p.rho_d[0], p.rho_d[1], p.rho_d[2], p.rho_s, p.alpha, *s as f32, n[0], n[1], n[2]]
        })
        .collect();
    while (w as usize * h as usize) > MAX_TEXELS {
        let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
        let mut next = vec![[0.0f32; 9]; nw as usize * nh as usize];
        for (k, out) in next.iter_mut().enumerate() {
            let (i, j) = (k as u32 % nw, k as u32 / nw);
            let (mut sum, mut n, mut least) = ([0.0f32; 9], 0.0f32, f32::MAX);
            for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (x, y) = (2 * i + di, 2 * j + dj);
                if x >= w || y >= h {
                    continue;
                }
                let v = &t[(y * w + x) as usize];
                if v[5] > 0.0 {
                    (0..9).for_each(|c| sum[c] += v[c]);
                    n += 1.0;
                    least = least.min(v[5]);
                }
            }
            if n > 0.0 {
                let m = glam::Vec3::new(sum[6], sum[7], sum[8]).normalize_or_zero();
                *out = [sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n, sum[4] / n, least, m.x, m.y, m.z];
            }
        }
        (w, h, t) = (nw, nh, next);
    }
    (w, h, t)
}

/// The shots listed: all, or [`MAX_SHOTS`] spread evenly.
fn listed(total: usize) -> Vec<usize> {
    let n = total.min(MAX_SHOTS);
    (0..n).map(|k| k * total / n).collect()
}

/// Writes `out/viewer/` (script, data, photograph previews) for `input`.
pub fn write(out: &Path, input: &ViewerInput) -> Result<()> {
    let dir = out.join("viewer");
    let data_path = dir.join("data.js");
    crate::util::fsutil::write_atomic(&dir.join("viewer.js"), SCRIPT.as_bytes())?;
    let triangles = input.scene.mesh.triangles.len();
    if triangles > MAX_TRIANGLES {
        let skipped = serde_json::json!({
            "format": FORMAT,
            "skipped": format!(
                "The mesh has {triangles} triangles; the viewer is written for at most {MAX_TRIANGLES}. Simplify it for viewing (gpu-reflect simplify) and estimate again, or open model.glb in another tool."
            ),
        });
        return crate::util::fsutil::write_atomic(
            &data_path,
            format!("window.GPU_REFLECT_VIEWER = {skipped};\n").as_bytes(),
        );
    }
    let (pos, nrm, uv, index) = indexed(input.scene);
    let (w, h, texels) = fitted(input.maps, input.status);
    let desc = &input.capture.desc;
    let names: Vec<&String> = desc.cameras.keys().collect();
    let cameras = desc
        .cameras
        .iter()
        .map(|(name, cam)| {
            let f = Frame::new(cam);
            CameraData {
                name: name.clone(),
                origin: f.origin.into(),
                x_axis: f.x_axis.into(),
                y_axis: f.y_axis.into(),
                forward: f.forward.into(),
                fx: f.fx,
                fy: f.fy,
                cx: f.cx,
                cy: f.cy,
                width: f.width,
                height: f.height,
            }
        })
        .collect();
    let lights = desc
        .lights
        .iter()
        .map(|l| {
            let (vec, power) = l.emitter().gpu();
            LightData { vec, power: [power[0], power[1], power[2]] }
        })
        .collect();
    let mut shots = Vec::new();
    for (k, i) in listed(desc.shots.len()).into_iter().enumerate() {
        let s = &desc.shots[i];
        let photo = input.capture.shot_image(i)?.image;
        let exposure = image_io::auto_exposure(&photo);
        let file = format!("viewer/photos/{k:03}.png");
        image_io::write_srgb_png(&out.join(&file), &preview(&photo), exposure)?;
        let key = (s.image.clone(), s.camera.clone(), s.light);
        shots.push(ShotData {
            image: s.image.clone(),
            camera: names.iter().position(|n| **n == s.camera).unwrap_or(0),
            light: s.light,
            exposure,
            photo: file,
            holdout: input.holdout.iter().find(|(k, _)| *k == key).map(|(_, f)| f.clone()),
        });
    }
    let exposure = shots.first().map_or(1.0, |s| s.exposure);
    let data = Data {
        format: FORMAT,
        provenance: Provenance::of_this_run(None, None),
        mesh: MeshData {
            vertices: pos.len() / 3,
            triangles,
            position: b64(bytemuck::cast_slice(&pos)),
            normal: b64(bytemuck::cast_slice(&nrm)),
            uv: b64(bytemuck::cast_slice(&uv)),
            index: b64(bytemuck::cast_slice(&index)),
        },
        maps: MapData {
            width: w,
            height: h,
            source: [input.maps.width, input.maps.height],
            params: halves(texels.iter().flat_map(|t| [t[0], t[1], t[2], t[3]])),
            extra: halves(texels.iter().flat_map(|t| [t[4], t[5]])),
            rho_s_max: max_of(texels.iter().filter(|t| t[5] > 0.0).map(|t| t[3])),
            alpha_max: max_of(texels.iter().filter(|t| t[5] > 0.0).map(|t| t[4])),
            ior: match input.maps.lobe() {
                crate::model::lobe::Lobe::Ggx { ior } => ior,
                crate::model::lobe::Lobe::Ward => 0.0,
            },
            normals: input
                .maps
                .has_normals()
                .then(|| halves(texels.iter().flat_map(|t| [t[6], t[7], t[8], 0.0]))),
        },
        bounds: Bounds { center: input.scene.center.into(), radius: input.scene.radius },
        cameras,
        lights,
        shots,
        status: input
            .categories
            .iter()
            .map(|c| StatusData { value: c.value, color: c.color, label: c.label.clone() })
            .collect(),
        exposure,
    };
    let json = serde_json::to_string(&data).map_err(|e| Error::invalid(&data_path, e.to_string()))?;
    crate::util::fsutil::write_atomic(&data_path, format!("window.GPU_REFLECT_VIEWER = {json};\n").as_bytes())
}

/// The largest finite value, or 1 where there is none.
fn max_of(values: impl Iterator<Item = f32>) -> f32 {
    let m = values.filter(|v| v.is_finite()).fold(0.0f32, f32::max);
    if m > 0.0 {
        m
    } else {
        1.0
    }
}

/// `img` averaged down by a whole factor until its longest side is at most [`PREVIEW_SIDE`].
fn preview(img: &image_io::RgbImage) -> image_io::RgbImage {
    let f = img.width.max(img.height).div_ceil(PREVIEW_SIDE).max(1);
    if f == 1 {
        return img.clone();
    }
    let (w, h) = (img.width.div_ceil(f), img.height.div_ceil(f));
    let mut pixels = vec![[0.0f32; 3]; (w * h) as usize];
    for (k, p) in pixels.iter_mut().enumerate() {
        let (i, j) = (k as u32 % w, k as u32 / w);
        let mut n = 0.0;
        for y in j * f..((j + 1) * f).min(img.height) {
            for x in i * f..((i + 1) * f).min(img.width) {
                let q = img.pixels[(y * img.width + x) as usize];
                (0..3).for_each(|c| p[c] += q[c]);
                n += 1.0;
            }
        }
        p.iter_mut().for_each(|v| *v /= n);
    }
    image_io::RgbImage { width: w, height: h, pixels }
}

/// The page section that holds the viewer; `prefix` is the estimate folder's path from the page,
/// `lobe` the one the maps hold.
pub fn section(prefix: &str, lobe: crate::model::lobe::Lobe) -> String {
    let p = crate::report::html::escape(prefix);
    let model = match lobe {
        crate::model::lobe::Lobe::Ward => "the isotropic Ward model".to_string(),
        crate::model::lobe::Lobe::Ggx { ior } => format!("the coated GGX lobe, coat index {ior}"),
    };
    format!(
        "<h2>Relight</h2><p>The mesh under the estimated maps, lit by one light (direct light with cast shadows, {model}; interreflections are left out here). Drag to orbit, scroll to zoom; shift-drag, a right-drag or <i>drag turns the light</i> moves the light. Pick a shot to see its photograph beside the same camera and light; switch to ρd, ρs, α or status to see the maps on the surface, and point at it to read a texel. The viewer runs in the browser from <code>{p}viewer/</code>, with no network.</p>\
<div id=\"gr-viewer\" data-prefix=\"{p}\"><noscript>The relighting viewer needs JavaScript and WebGL2.</noscript></div>\
<script src=\"{p}viewer/data.js\"></script><script src=\"{p}viewer/viewer.js\"></script>"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::layout::TexelParams;

    #[test]
    fn large_maps_average_down_over_covered_texels() {
        let side = 2048u32;
        let n = (side * side) as usize;
        let maps = ParamMaps {
            width: side,
            height: side,
            texels: (0..n)
                .map(|k| TexelParams {
                    rho_d: [(k % 2) as f32, 0.5, 0.25],
                    rho_s: 0.1,
                    alpha: 0.2,
                    ..Default::default()
                })
                .collect(),
        };
        // Every second column uncovered.
        let status: Vec<u8> = (0..n).map(|k| if k % 2 == 0 { 0 } else { 255 }).collect();
        let (w, h, t) = fitted(&maps, &status);
        assert_eq!((w, h), (1024, 1024));
        // Only the covered texels (ρd R = 1) enter the average.
        assert!(t.iter().all(|v| v[0] == 1.0 && v[1] == 0.5 && v[5] == 255.0), "{:?}", t[0]);
    }

    #[test]
    fn shots_spread_evenly() {
        assert_eq!(listed(3), vec![0, 1, 2]);
        let l = listed(640);
        assert_eq!((l.len(), l[0], l[1], *l.last().unwrap()), (64, 0, 10, 630));
    }
}
