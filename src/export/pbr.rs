//! `export --pbr DIR`: the maps as a metallic-roughness texture set for glTF, Blender's
//! Principled BSDF and Substance, each texture in the convention its slot expects, with a README
//! of what each one is and how far the GGX lobe is from the Ward lobe it stands for.
//!
//! - `basecolor.png`: ρd, sRGB-encoded (`sRGB` chunk), 16-bit.
//! - `roughness.png`: the perceptual roughness √α_GGX of the GGX lobe closest to the Ward lobe of
//!   α (the fit of [`super::ggx_alpha_for_ward`]), 16-bit linear (`gAMA` 1.0).
//! - `roughness_fit_error.exr`: per texel, the relative L2 distance left between the two normal
//!   distributions ([`super::lobe_fit_error`]).
//! - `specular_f0.png`: F0 = ρs, the lobe's reflectance at normal incidence, 16-bit linear.
//! - `specular_level.png`: F0 / 0.08, the "Specular IOR Level" of Blender's Principled BSDF and
//!   the "specular level" of Substance (0.5 is F0 = 0.04), clamped to 1, 16-bit linear.
//! - `metallic.png`: 0 everywhere (a dielectric), 8-bit linear.
//!
//! Texels no triangle covers are filled from their neighbours (a few texels), as in the glb.

use super::{dilate, RoughnessTable};
use crate::capture::image_io::{self, PngColour};
use crate::capture::Capture;
use crate::error::Result;
use crate::model::maps::ParamMaps;
use serde::Serialize;
use std::path::Path;

/// F0 per unit of "specular level" (Blender's Specular IOR Level, Substance's specular level:
/// 0.5 ↔ F0 = 0.04).
pub const F0_PER_LEVEL: f32 = 0.08;

/// What `export --pbr` wrote.
#[derive(Debug, Serialize)]
pub struct PbrReport {
    /// The files, in the folder.
    pub files: Vec<&'static str>,
    /// Texture size.
    pub texture: [u32; 2],
    /// Over the covered texels: the mean and largest relative lobe error of the GGX roughness.
    pub roughness_fit_error: [f64; 2],
    /// Covered texels whose F0 / 0.08 exceeds 1, so that `specular_level.png` is clamped there.
    pub level_clamped: usize,
}

/// The files of a texture set, with what each one is (the README's table).
pub const FILES: [(&str, &str); 6] = [
    ("basecolor.png", "Base Color: rho_d, sRGB-encoded (sRGB chunk), 16-bit. Colour slot, sRGB."),
    (
        "roughness.png",
        "Roughness: perceptual GGX roughness sqrt(alpha_GGX) of the GGX lobe closest to the Ward lobe, 16-bit linear (gAMA 1.0). Non-Color.",
    ),
    (
        "roughness_fit_error.exr",
        "per texel, the relative L2 distance between the GGX and the Ward normal distributions (0.05 = 5%); channel Y, float.",
    ),
    (
        "specular_f0.png",
        "F0 = rho_s, the reflectance at normal incidence, 16-bit linear. glTF KHR_materials_specular: specularColorFactor F0/0.04 with specularFactor 1.",
    ),
    (
        "specular_level.png",
        "Specular level = F0 / 0.08 (0.5 = F0 0.04): Blender Principled BSDF \"Specular IOR Level\", Substance \"specular level\"; clamped to 1, 16-bit linear. Non-Color.",
    ),
    ("metallic.png", "Metallic: 0 everywhere (a dielectric), 8-bit linear. Non-Color."),
];

/// Writes the texture set of the maps in `estimate_dir` for `capture` into `out` (an existing
/// folder that the caller replaces whole once complete).
pub fn write(capture: &Capture, estimate_dir: &Path, out: &Path) -> Result<PbrReport> {
    let scene = crate::scene::load_scene(capture)?;
    let tex = capture.desc.texture;
    let maps = ParamMaps::load(estimate_dir, tex.width, tex.height)?;
    let covered: Vec<bool> = scene.atlas.texels.iter().map(Option::is_some).collect();
    let normal = super::normal_map::bake(&scene, &maps, &super::normal_map::tangents(&scene));
    write_maps(&maps, &covered, normal.as_ref(), out)
}

/// The normal map's entry in the README's table, where the maps hold normals.
const NORMAL_FILE: (&str, &str) = (
    "normal.png",
    "Normal: the shading normals of normal.exr in tangent space (MikkTSpace tangents of the mesh, +Y up: OpenGL's and glTF's convention), 8-bit linear. Non-Color, through a Normal Map node.",
);

/// [`write()`] from the maps, which texels have surface and the tangent-space normal map (where
/// the maps hold normals).
pub fn write_maps(
    maps: &ParamMaps,
    covered: &[bool],
    normal: Option<&image::RgbImage>,
    out: &Path,
) -> Result<PbrReport> {
    let (w, h) = (maps.width, maps.height);
    let table = RoughnessTable::new();
    let (mut texels, mut known) = (maps.texels.clone(), covered.to_vec());
    dilate(&mut texels, &mut known, w as usize, h as usize, 4);
    let size = (w, h);
    image_io::write_srgb_png16(&out.join("basecolor.png"), size, texels.iter().map(|t| t.rho_d))?;
    image_io::write_linear_png16(
        &out.join("roughness.png"),
        size,
        texels.iter().map(|t| table.roughness_of(t)),
    )?;
    let errors: Vec<f32> = texels.iter().map(|t| table.fit_error_of(t) as f32).collect();
    let error_img = image_io::GreyImage { width: w, height: h, values: errors.clone() };
    image_io::write_grey_exr(&out.join("roughness_fit_error.exr"), &error_img)?;
    image_io::write_linear_png16(&out.join("specular_f0.png"), size, texels.iter().map(super::f0_of))?;
    let level = texels.iter().map(|t| super::f0_of(t) / F0_PER_LEVEL);
    image_io::write_linear_png16(&out.join("specular_level.png"), size, level)?;
    let metallic = image::GrayImage::from_raw(w, h, vec![0; (w * h) as usize]).expect("one byte per texel");
    image_io::write_png(
        &out.join("metallic.png"),
        image::DynamicImage::ImageLuma8(metallic),
        PngColour::Linear,
    )?;
    if let Some(img) = normal {
        image_io::write_png(
            &out.join(NORMAL_FILE.0),
            image::DynamicImage::ImageRgb8(img.clone()),
            PngColour::Linear,
        )?;
    }
    let on: Vec<usize> = (0..texels.len()).filter(|&i| covered.get(i).copied().unwrap_or(false)).collect();
    let mean = on.iter().map(|&i| errors[i] as f64).sum::<f64>() / on.len().max(1) as f64;
    let most = on.iter().map(|&i| errors[i] as f64).fold(0.0, f64::max);
    let level_clamped = on.iter().filter(|&&i| super::f0_of(&texels[i]) / F0_PER_LEVEL > 1.0).count();
    let report = PbrReport {
        files: FILES
            .iter()
            .chain(normal.map(|_| &NORMAL_FILE))
            .map(|(f, _)| *f)
            .chain(["README.md"])
            .collect(),
        texture: [w, h],
        roughness_fit_error: [mean, most],
        level_clamped,
    };
    crate::util::fsutil::write_atomic(&out.join("README.md"), readme(&report).as_bytes())?;
    Ok(report)
}

/// The README of a texture set.
fn readme(r: &PbrReport) -> String {
    let mut s = String::from(
        "# PBR texture set (gpu-reflect export --pbr)\n\n\
         The estimate's isotropic Ward maps, in the metallic-roughness convention of glTF 2.0,\n\
         Blender's Principled BSDF and Substance. The Ward lobe has no Fresnel term and a\n\
         Beckmann-shaped distribution; these textures give the GGX lobe nearest to it (a\n\
         least-squares fit of the normal distributions) and its reflectance at normal incidence.\n\
         A renderer adds Fresnel toward grazing angles, which the Ward fit has not. Maps in the\n\
         coated GGX lobe (`maps.json` says `ggx`) are that lobe already: roughness is √α with no\n\
         fit (its error 0), F0 is ρs · F(0°) of the coat's index.\n\n\
         | file | what it is |\n| --- | --- |\n",
    );
    for (file, what) in FILES.iter().chain(r.files.contains(&NORMAL_FILE.0).then_some(&NORMAL_FILE)) {
        s.push_str(&format!("| `{file}` | {what} |\n"));
    }
    s.push_str(&format!(
        "\nTexture size {}x{}. The GGX fit's relative error over the covered texels: mean {:.1}%, at most {:.1}%.\n",
        r.texture[0],
        r.texture[1],
        100.0 * r.roughness_fit_error[0],
        100.0 * r.roughness_fit_error[1]
    ));
    if r.level_clamped > 0 {
        s.push_str(&format!(
            "{} texels have F0 above 0.08, so their specular level is clamped to 1; `specular_f0.png` holds them whole.\n",
            r.level_clamped
        ));
    }
    s.push_str(
        "\nBlender: Base Color <- basecolor.png (sRGB); Roughness <- roughness.png, Specular IOR Level\n\
         <- specular_level.png, Metallic <- metallic.png (all three Non-Color).\n",
    );
    s
}
