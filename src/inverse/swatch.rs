//! The materials as a user reads them: a sphere rendered with each material's ρd and lobe, and a
//! map of where each lies on the texture.

use crate::capture::image_io;
use crate::error::{Error, Result};
use crate::inverse::methods::materials::Material;
use crate::inverse::methods::model;
use crate::inverse::methods::Indirect;
use crate::inverse::observe::Observation;
use crate::model::layout::TexelParams;
use crate::report::plot;
use glam::Vec3;
use std::path::Path;

/// A swatch's side in pixels.
pub const SWATCH: u32 = 72;

/// Where the swatches' light comes from (upper left, in front) and its irradiance at normal
/// incidence: a white Lambertian facing it shows 0.8.
const LIGHT: Vec3 = Vec3::new(-0.45, 0.55, 0.70);
const IRRADIANCE: f32 = 0.8 * std::f32::consts::PI;
/// A little light from everywhere, so that the side away from the light is not black.
const AMBIENT: f32 = 0.06;

/// A sphere of `p` seen from the front under one far light, sRGB, on light grey: the material's
/// colour where the light falls flat and its highlight where it mirrors toward the eye, by the
/// same model the fits use.
pub fn sphere(p: &TexelParams) -> image::RgbImage {
    let wi = LIGHT.normalize();
    let wo = Vec3::Z;
    let mut img = image::RgbImage::from_pixel(SWATCH, SWATCH, image::Rgb([236, 236, 236]));
    let r = SWATCH as f32 / 2.0 - 2.0;
    for y in 0..SWATCH {
        for x in 0..SWATCH {
            let (u, v) =
                ((x as f32 + 0.5 - SWATCH as f32 / 2.0) / r, (SWATCH as f32 / 2.0 - y as f32 - 0.5) / r);
            let rr = u * u + v * v;
            if rr > 1.0 {
                continue;
            }
            let n = Vec3::new(u, v, (1.0 - rr).sqrt());
            let cos = n.dot(wi).max(0.0);
            let o = Observation {
                shot: 0,
                light: 0,
                camera: 0,
                radiance: Vec3::ZERO,
                wi,
                wo,
                e_direct: Vec3::splat(IRRADIANCE * cos),
            };
            let lit = if cos > 0.0 { model(p, n, &o, &Indirect::default()) } else { Vec3::ZERO };
            let c = lit + Vec3::from(p.rho_d) * AMBIENT;
            img.put_pixel(
                x,
                y,
                image::Rgb(
                    c.to_array().map(|v| (image_io::linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8),
                ),
            );
        }
    }
    img
}

/// The file of material `k`'s swatch, relative to the estimate folder.
pub fn swatch_file(k: usize) -> String {
    format!("figures/materials/{k:02}.png")
}

/// A colour per material for the map (Tableau 10, in turn).
fn color(k: usize) -> [u8; 3] {
    let c = colorous::TABLEAU10[k % colorous::TABLEAU10.len()];
    [c.r, c.g, c.b]
}

/// Writes `figures/materials/KK.png` (a sphere per material) and `figures/materials.png` (which
/// material each texel took; `material` per texel, `None` where it has none).
pub fn write(
    out: &Path,
    materials: &[Material],
    material: &[Option<usize>],
    (w, h): (u32, u32),
    lobe: crate::model::lobe::Lobe,
) -> Result<()> {
    if materials.is_empty() || material.len() != (w * h) as usize {
        return Ok(());
    }
    let dir = out.join("figures/materials");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    for (k, m) in materials.iter().enumerate() {
        let mut p = TexelParams { rho_d: m.rho_d, rho_s: m.rho_s, alpha: m.alpha, ..Default::default() };
        lobe.stamp(&mut p);
        let path = out.join(swatch_file(k));
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(sphere(&p)), image_io::PngColour::Srgb)?;
    }
    // 0: no material; material k is k + 1 (the figure holds up to 254).
    let classes: Vec<u8> = material.iter().map(|m| m.map_or(0, |k| (k + 1).min(255) as u8)).collect();
    let mut categories: Vec<plot::Category> = materials
        .iter()
        .enumerate()
        .take(254)
        .map(|(k, m)| plot::Category {
            value: (k + 1) as u8,
            color: color(k),
            label: format!("{k}: ρd {:.2}, {:.2}, {:.2}", m.rho_d[0], m.rho_d[1], m.rho_d[2]),
        })
        .collect();
    categories.push(plot::Category { value: 0, color: [236, 236, 236], label: "none (no surface)".into() });
    let path = out.join("figures/materials.png");
    let img = plot::category_figure("Which material each texel took", (w, h), &classes, &categories)
        .map_err(|e| Error::invalid(&path, e.to_string()))?;
    image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_glossy_sphere_has_its_highlight_at_the_mirror_point_and_a_matte_one_none() {
        let matte = TexelParams { rho_d: [0.5; 3], rho_s: 0.0, alpha: 0.2, ..Default::default() };
        let glossy = TexelParams { rho_s: 0.3, alpha: 0.05, ..matte };
        let (a, b) = (sphere(&matte), sphere(&glossy));
        // The half vector between the light and the eye: where the mirror reflection is.
        let hv = (LIGHT.normalize() + Vec3::Z).normalize();
        let r = SWATCH as f32 / 2.0 - 2.0;
        let at = (((hv.x * r) + SWATCH as f32 / 2.0) as u32, (SWATCH as f32 / 2.0 - hv.y * r) as u32);
        let lum = |img: &image::RgbImage, (x, y): (u32, u32)| {
            img.get_pixel(x, y).0.iter().map(|&c| c as u32).sum::<u32>()
        };
        assert!(lum(&b, at) > lum(&a, at) + 150, "highlight {} against {}", lum(&b, at), lum(&a, at));
        // Away from the highlight both show the same diffuse colour.
        let far = (SWATCH / 2 + 18, SWATCH / 2 + 18);
        assert!(lum(&b, far).abs_diff(lum(&a, far)) < 6, "{} {}", lum(&b, far), lum(&a, far));
        // The corners are the background.
        assert_eq!(a.get_pixel(0, 0).0, [236, 236, 236]);
    }
}
