//! `gpu-reflect export`: the mesh and its estimated reflectance as a glTF 2.0 binary (`.glb`)
//! with a metallic-roughness material that viewers (Blender, three.js) render with the intended
//! look.
//!
//! The Ward maps become glTF textures:
//! - baseColor = ρd (sRGB-encoded); metallic = 0.
//! - roughness = √α_GGX, where α_GGX is the GGX width whose normal distribution is closest (least
//!   squares over the hemisphere, projected solid angle) to the Beckmann-shaped distribution of
//!   the Ward lobe with α ([`ggx_alpha_for_ward`]); [`lobe_fit_error`] is the relative error left.
//!   Maps in the coated GGX lobe (`maps.json` `ggx`) need no fit: roughness = √α, and F0 = ρs ·
//!   F(0°) of the coat's index.
//! - ρs is the lobe's reflectance at normal incidence, F0. `KHR_materials_ior` sets the IOR whose
//!   F0 is the largest ρs, F0_max, and `KHR_materials_specular`'s texture alpha the share
//!   ρs / F0_max, with specularFactor 1 and specularColorFactor 1. Both readings then give ρs:
//!   the glTF specification (three.js) F0 = min(F0(ior) · specularColor, 1) · specular · A, and
//!   Blender's importer (IOR ← ior, Specular IOR Level ← specularFactor/2 · A, Specular Tint ←
//!   specularColorFactor, F0 = F0(IOR) · 2 · level · tint) alike, with no factor above 1 (a
//!   specularColorFactor of 25 became a Specular Tint of 25 in Blender). glTF adds Fresnel toward
//!   grazing angles, which the Ward model has not.
//! - With a capture, its cameras as glTF cameras and its lights as `KHR_lights_punctual` point or
//!   directional lights (intensity: the capture's radiometric value, its largest channel, with
//!   the channels' ratios as the colour).
//!
//! Texels no triangle covers are filled from their neighbours (a few texels) so that filtering
//! at chart borders does not bleed black in.

use crate::capture::Capture;
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
use crate::model::lobe::Lobe;
use crate::model::maps::ParamMaps;
use crate::scene::Scene;
use serde::Serialize;
use serde_json::json;
use std::f64::consts::PI;
use std::path::Path;

pub mod mitsuba;
pub mod normal_map;
pub mod pbr;

/// Beckmann normal distribution (the Ward lobe's shape) with width `a` at θh (per steradian).
fn beckmann(a: f64, cos: f64) -> f64 {
    let c2 = cos * cos;
    let tan2 = (1.0 - c2) / c2;
    (-tan2 / (a * a)).exp() / (PI * a * a * c2 * c2)
}

/// GGX (Trowbridge–Reitz) normal distribution with width `a` at θh.
fn ggx(a: f64, cos: f64) -> f64 {
    let c2 = cos * cos;
    let d = c2 * (a * a - 1.0) + 1.0;
    a * a / (PI * d * d)
}

/// Squared distance between the two distributions, ∫ (D₁ − D₂)² cos θ dω, and ∫ D₁² cos θ dω.
fn distance(ward: f64, g: f64) -> (f64, f64) {
    let n = 1024;
    let (mut diff, mut norm) = (0.0, 0.0);
    for i in 0..n {
        // θ from 0 to π/2, midpoint rule; dω = 2π sin θ dθ.
        let theta = (i as f64 + 0.5) / n as f64 * PI / 2.0;
        let (s, c) = theta.sin_cos();
        let w = 2.0 * PI * s * c * (PI / 2.0 / n as f64);
        let (b, q) = (beckmann(ward, c), ggx(g, c));
        diff += (b - q).powi(2) * w;
        norm += b * b * w;
    }
    (diff, norm)
}

/// The GGX width that best matches the Ward lobe of roughness `alpha` (golden-section search).
pub fn ggx_alpha_for_ward(alpha: f32) -> f32 {
    let a = alpha.clamp(1e-3, 1.0) as f64;
    let (mut lo, mut hi) = (a * 0.3, (a * 2.0).min(1.5));
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..50 {
        let m1 = hi - r * (hi - lo);
        let m2 = lo + r * (hi - lo);
        if distance(a, m1).0 < distance(a, m2).0 {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    ((lo + hi) / 2.0) as f32
}

/// Relative L2 error √(∫(D_Ward − D_GGX)² / ∫ D_Ward²) of a GGX width `ggx_alpha` against the
/// Ward lobe of roughness `alpha` (both normal distributions, weighted by projected solid angle).
pub fn lobe_fit_error(alpha: f32, ggx_alpha: f32) -> f64 {
    let (d, n) = distance(alpha.clamp(1e-3, 1.0) as f64, ggx_alpha as f64);
    (d / n).sqrt()
}

/// Roughness values where the fit is tabulated (log-spaced), and the table.
pub(crate) struct RoughnessTable {
    alphas: Vec<f32>,
    ggx: Vec<f32>,
    error: Vec<f64>,
}

impl RoughnessTable {
    pub(crate) fn new() -> RoughnessTable {
        let alphas: Vec<f32> = (0..48).map(|i| 0.01 * 100f32.powf(i as f32 / 47.0)).collect();
        let ggx: Vec<f32> = alphas.iter().map(|&a| ggx_alpha_for_ward(a)).collect();
        let error = alphas.iter().zip(&ggx).map(|(&a, &g)| lobe_fit_error(a, g)).collect();
        RoughnessTable { alphas, ggx, error }
    }

    /// The table's interval around a Ward α and the share of the way across it.
    fn at(&self, alpha: f32) -> (usize, f32) {
        let a = alpha.clamp(self.alphas[0], *self.alphas.last().expect("table"));
        let i = self.alphas.partition_point(|&x| x < a).clamp(1, self.alphas.len() - 1);
        let (a0, a1) = (self.alphas[i - 1], self.alphas[i]);
        (i, ((a - a0) / (a1 - a0)).clamp(0.0, 1.0))
    }

    /// glTF roughness (√α_GGX) for a Ward α, interpolated in the table.
    pub(crate) fn roughness(&self, alpha: f32) -> f32 {
        let (i, t) = self.at(alpha);
        let g = self.ggx[i - 1] + (self.ggx[i] - self.ggx[i - 1]) * t;
        g.clamp(0.0, 1.0).sqrt()
    }

    /// The fit's relative lobe error at a Ward α ([`lobe_fit_error`]), interpolated.
    pub(crate) fn fit_error(&self, alpha: f32) -> f64 {
        let (i, t) = self.at(alpha);
        self.error[i - 1] + (self.error[i] - self.error[i - 1]) * t as f64
    }

    /// glTF roughness of texel `p`: fitted to a Ward lobe, or √α of a coated (GGX) one as is.
    pub(crate) fn roughness_of(&self, p: &TexelParams) -> f32 {
        match Lobe::of(p) {
            Lobe::Ward => self.roughness(p.alpha),
            Lobe::Ggx { .. } => p.alpha.clamp(0.0, 1.0).sqrt(),
        }
    }

    /// The relative lobe error of [`RoughnessTable::roughness_of`]: 0 for a GGX lobe.
    pub(crate) fn fit_error_of(&self, p: &TexelParams) -> f64 {
        match Lobe::of(p) {
            Lobe::Ward => self.fit_error(p.alpha),
            Lobe::Ggx { .. } => 0.0,
        }
    }
}

/// Texel `p`'s specular reflectance at normal incidence (F0): a Ward ρs, or the coat's
/// ρs · F(0°).
pub(crate) fn f0_of(p: &TexelParams) -> f32 {
    match Lobe::of(p) {
        Lobe::Ward => p.rho_s,
        Lobe::Ggx { ior } => p.rho_s * crate::model::ggx::fresnel(ior, 1.0),
    }
}

/// What `export` wrote.
#[derive(Debug, Serialize)]
pub struct ExportReport {
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Texture size.
    pub texture: [u32; 2],
    /// Bytes of the `.glb`.
    pub bytes: usize,
    /// (Ward α, GGX α, relative lobe error) at a few roughness values.
    pub roughness_fit: Vec<(f32, f32, f64)>,
}

/// Copies covered texels' values into uncovered neighbours, `rounds` times (8-neighbourhood).
pub(crate) fn dilate<T: Copy>(values: &mut [T], known: &mut [bool], w: usize, h: usize, rounds: usize) {
    for _ in 0..rounds {
        let snapshot = known.to_vec();
        let src = values.to_vec();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if snapshot[i] {
                    continue;
                }
                let neighbour = (-1i64..=1)
                    .flat_map(|dy| (-1i64..=1).map(move |dx| (dx, dy)))
                    .filter_map(|(dx, dy)| {
                        let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                        (nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64)
                            .then(|| ny as usize * w + nx as usize)
                    })
                    .find(|&j| snapshot[j]);
                if let Some(j) = neighbour {
                    values[i] = src[j];
                    known[i] = true;
                }
            }
        }
    }
}

fn png(img: image::DynamicImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::Argument(format!("PNG encoding: {e}")))?;
    Ok(out.into_inner())
}

/// The three textures as PNG files: base colour (sRGB), metallic-roughness, specular (alpha).
fn textures(scene: &Scene, maps: &ParamMaps, table: &RoughnessTable, f0_max: f32) -> Result<[Vec<u8>; 3]> {
    let (w, h) = (maps.width as usize, maps.height as usize);
    let mut texels = maps.texels.clone();
    let mut known: Vec<bool> = scene.atlas.texels.iter().map(Option::is_some).collect();
    dilate(&mut texels, &mut known, w, h, 4);
    let srgb = |v: f32| (crate::capture::image_io::linear_to_srgb(v) * 255.0 + 0.5) as u8;
    let lin = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
    let base: Vec<u8> = texels.iter().flat_map(|t| t.rho_d.map(srgb)).collect();
    let mr: Vec<u8> = texels.iter().flat_map(|t| [255, lin(table.roughness_of(t)), 0]).collect();
    let share = |t: &TexelParams| if f0_max > 0.0 { f0_of(t) / f0_max } else { 0.0 };
    let spec: Vec<u8> = texels.iter().flat_map(|t| [255, 255, 255, lin(share(t))]).collect();
    let rgb = |v: Vec<u8>| image::RgbImage::from_raw(w as u32, h as u32, v).expect("3 bytes per texel");
    let rgba = image::RgbaImage::from_raw(w as u32, h as u32, spec).expect("4 bytes per texel");
    Ok([
        png(image::DynamicImage::ImageRgb8(rgb(base)))?,
        png(image::DynamicImage::ImageRgb8(rgb(mr)))?,
        png(image::DynamicImage::ImageRgba8(rgba))?,
    ])
}

/// Appends `bytes` to `bin` at a 4-byte boundary; returns (offset, length).
fn push(bin: &mut Vec<u8>, bytes: &[u8]) -> (usize, usize) {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let at = bin.len();
    bin.extend_from_slice(bytes);
    (at, bytes.len())
}

/// The IOR whose normal-incidence reflectance is `f0` (0 < f0 < 1).
pub fn ior_for_f0(f0: f32) -> f32 {
    let r = f0.clamp(1e-6, 0.99).sqrt();
    (1.0 + r) / (1.0 - r)
}

/// A glTF node's column-major matrix with columns `x`, `y`, `z` (orthonormal, right-handed) and
/// translation `t`.
fn node_matrix(x: glam::Vec3, y: glam::Vec3, z: glam::Vec3, t: glam::Vec3) -> Vec<f32> {
    [x.extend(0.0), y.extend(0.0), z.extend(0.0), t.extend(1.0)].iter().flat_map(|c| c.to_array()).collect()
}

/// The capture's cameras as glTF camera nodes (glTF cameras look along −z with +y up) and its
/// lights as `KHR_lights_punctual` nodes (directional ones shine along −z): the nodes, cameras
/// and lights.
fn rig(
    capture: &Capture,
    scene: &Scene,
) -> (Vec<serde_json::Value>, Vec<serde_json::Value>, Vec<serde_json::Value>) {
    let (mut nodes, mut cameras, mut lights) = (Vec::new(), Vec::new(), Vec::new());
    for (name, cam) in &capture.desc.cameras {
        let f = crate::scene::camera::Frame::new(cam);
        let (x, y) = (f.x_axis.normalize(), -f.y_axis.normalize());
        let z = x.cross(y).normalize();
        let distance = (scene.center - f.origin).length().max(1e-6);
        cameras.push(json!({"name": name, "type": "perspective", "perspective": {
            "yfov": 2.0 * (0.5 * f.height as f32 / f.fy).atan(),
            "aspectRatio": f.width as f32 / f.height as f32,
            "znear": (0.01 * distance).max(1e-4),
        }}));
        nodes.push(
            json!({"name": name, "camera": cameras.len() - 1, "matrix": node_matrix(x, y, z, f.origin)}),
        );
    }
    for (k, light) in capture.desc.lights.iter().enumerate() {
        let (kind, power, matrix) = match light.emitter() {
            crate::capture::Emitter::Point { position, intensity } => {
                ("point", intensity, node_matrix(glam::Vec3::X, glam::Vec3::Y, glam::Vec3::Z, position))
            }
            crate::capture::Emitter::Directional { direction, irradiance } => {
                let z = direction.normalize();
                let x = z.any_orthonormal_vector();
                let at = scene.center + z * 2.0 * scene.radius;
                ("directional", irradiance, node_matrix(x, z.cross(x), z, at))
            }
        };
        let peak = power.max_element().max(0.0);
        let color = if peak > 0.0 { (power / peak).to_array() } else { [1.0; 3] };
        lights.push(json!({"name": format!("light {k}"), "type": kind, "color": color, "intensity": peak}));
        nodes.push(json!({"name": format!("light {k}"), "matrix": matrix,
            "extensions": {"KHR_lights_punctual": {"light": lights.len() - 1}}}));
    }
    (nodes, cameras, lights)
}

/// The `.glb` bytes of `scene` with `maps`, with the cameras and lights of `capture` where given.
pub fn glb(
    scene: &Scene,
    maps: &ParamMaps,
    name: &str,
    capture: Option<&Capture>,
) -> Result<(Vec<u8>, ExportReport)> {
    let table = RoughnessTable::new();
    let tris = &scene.mesh.triangles;
    let (mut pos, mut nrm, mut uv) = (Vec::new(), Vec::new(), Vec::new());
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for t in tris {
        for k in 0..3 {
            let p = t.p[k].to_array();
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
            pos.extend(p);
            nrm.extend(t.n[k].normalize_or(glam::Vec3::Z).to_array());
            // capture-format.md: v grows upward (row 0 is the top); glTF's v grows downward.
            uv.extend([t.uv[k].x, 1.0 - t.uv[k].y]);
        }
    }
    let count = tris.len() * 3;
    let mut bin = Vec::new();
    let mut views: Vec<(usize, usize)> = vec![
        push(&mut bin, bytemuck::cast_slice(&pos)),
        push(&mut bin, bytemuck::cast_slice(&nrm)),
        push(&mut bin, bytemuck::cast_slice(&uv)),
    ];
    // ρs = F0 = F0(ior) · A with F0(ior) the largest ρs (see the module's note).
    let f0_max = maps.texels.iter().map(f0_of).fold(0.0f32, f32::max).min(0.99);
    let mut pngs = textures(scene, maps, &table, f0_max)?.to_vec();
    // The shading normals as a tangent-space normal map, with the tangents it is in.
    let normal_map = maps.has_normals().then(|| normal_map::tangents(scene));
    if let Some(tangents) = &normal_map {
        let img = normal_map::bake(scene, maps, tangents).expect("the maps hold normals");
        views.push(push(&mut bin, bytemuck::cast_slice(tangents)));
        pngs.push(png(image::DynamicImage::ImageRgb8(img))?);
    }
    let image_views: Vec<(usize, usize)> = pngs.iter().map(|p| push(&mut bin, p)).collect();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut buffer_views: Vec<serde_json::Value> = views
        .iter()
        .map(|&(o, l)| json!({"buffer": 0, "byteOffset": o, "byteLength": l, "target": 34962}))
        .collect();
    buffer_views
        .extend(image_views.iter().map(|&(o, l)| json!({"buffer": 0, "byteOffset": o, "byteLength": l})));
    let (rig_nodes, cameras, lights) = capture.map(|c| rig(c, scene)).unwrap_or_default();
    let mut nodes = vec![json!({"mesh": 0, "name": name})];
    nodes.extend(rig_nodes);
    let mut used = vec!["KHR_materials_specular", "KHR_materials_ior"];
    let material_extensions = json!({
        "KHR_materials_specular": {
            "specularFactor": if f0_max > 0.0 { 1.0 } else { 0.0 },
            "specularTexture": {"index": 2},
            "specularColorFactor": [1.0, 1.0, 1.0]
        },
        "KHR_materials_ior": {"ior": if f0_max > 0.0 { ior_for_f0(f0_max) } else { 1.5 }}
    });
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("gpu-reflect ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [{"name": name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "material": 0,
            "mode": 4
        }]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": count, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": count, "type": "VEC2"}
        ],
        "bufferViews": buffer_views,
        "buffers": [{"byteLength": bin.len()}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}],
        "images": [
            {"bufferView": views.len(), "mimeType": "image/png", "name": "baseColor (rho_d, sRGB)"},
            {"bufferView": views.len() + 1, "mimeType": "image/png", "name": "metallicRoughness (G: sqrt(alpha_GGX))"},
            {"bufferView": views.len() + 2, "mimeType": "image/png", "name": "specular (A: rho_s / F0(ior))"}
        ],
        "textures": [{"sampler": 0, "source": 0}, {"sampler": 0, "source": 1}, {"sampler": 0, "source": 2}],
        "materials": [{
            "name": format!("{name} (Ward, gpu-reflect)"),
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0},
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
                "metallicRoughnessTexture": {"index": 1}
            },
            "extensions": material_extensions
        }]
    });
    if normal_map.is_some() {
        doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = json!(3);
        doc["accessors"]
            .as_array_mut()
            .expect("a list")
            .push(json!({"bufferView": 3, "componentType": 5126, "count": count, "type": "VEC4"}));
        doc["images"].as_array_mut().expect("a list").push(json!({
            "bufferView": views.len() + 3, "mimeType": "image/png",
            "name": "normal (tangent space, MikkTSpace; from normal.exr)"
        }));
        doc["textures"].as_array_mut().expect("a list").push(json!({"sampler": 0, "source": 3}));
        doc["materials"][0]["normalTexture"] = json!({"index": 3});
    }
    if !cameras.is_empty() {
        doc["cameras"] = cameras.into();
    }
    if !lights.is_empty() {
        used.push("KHR_lights_punctual");
        doc["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
    }
    doc["extensionsUsed"] = used.into();
    let mut text = serde_json::to_vec(&doc).expect("glTF JSON serialises");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(0x4654_6C67u32.to_le_bytes()); // "glTF"
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes()); // "JSON"
    out.extend(&text);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes()); // "BIN\0"
    out.extend(&bin);
    let roughness_fit = [0.03f32, 0.05, 0.1, 0.2, 0.3, 0.5]
        .iter()
        .map(|&a| {
            let g = ggx_alpha_for_ward(a);
            (a, g, lobe_fit_error(a, g))
        })
        .collect();
    let report = ExportReport {
        triangles: tris.len(),
        texture: [maps.width, maps.height],
        bytes: out.len(),
        roughness_fit,
    };
    Ok((out, report))
}

/// Exports the capture's mesh with the maps in `estimate_dir` to `out` (`.glb`), atomically.
pub fn export(capture: &Capture, estimate_dir: &Path, out: &Path) -> Result<ExportReport> {
    let scene = crate::scene::load_scene(capture)?;
    let tex = capture.desc.texture;
    let maps = ParamMaps::load(estimate_dir, tex.width, tex.height)?;
    let name = capture.root.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or("object".into());
    let (bytes, report) = glb(&scene, &maps, &name, Some(capture))?;
    crate::util::fsutil::write_atomic(out, &bytes)?;
    Ok(report)
}
