//! The parameter maps as pictures: ρd in colour, ρs and α on a colour bar, the texels whose lobe
//! is not their own hatched.

use crate::capture::image_io;
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
use crate::model::maps::ParamMaps;
use crate::report::plot;
use std::path::Path;

/// The maps' figures into `dir` (made if needed): `diffuse.png` in colour, `specular.png` and
/// `roughness.png` through viridis with a colour bar and their range, the truth's mean marked
/// where `truth` is given; `covered` marks the texels with surface, `measured` (where given)
/// those whose ρs and α are their own fit, the others (a material's lobe, or interpolated)
/// hatched on those two figures.
pub fn save(
    maps: &ParamMaps,
    dir: &Path,
    covered: &[bool],
    measured: Option<&[bool]>,
    truth: Option<&ParamMaps>,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let size = (maps.width, maps.height);
    let n = covered.iter().filter(|&&c| c).count();
    let on = |i: usize| covered.get(i).copied().unwrap_or(false);
    let rgb: Vec<Option<[f32; 3]>> =
        maps.texels.iter().enumerate().map(|(i, t)| on(i).then_some(t.rho_d)).collect();
    let mean = rgb.iter().flatten().fold([0f64; 3], |a, v| [0, 1, 2].map(|c| a[c] + v[c] as f64));
    let mean = mean.map(|v| v / n.max(1) as f64);
    let note =
        format!("mean ρd ({:.3}, {:.3}, {:.3}) over {n} texels; grey: no surface", mean[0], mean[1], mean[2]);
    let path = dir.join("diffuse.png");
    let img = plot::colour_figure("ρd (diffuse albedo, shown in sRGB)", size, &rgb, &note)
        .map_err(|e| Error::invalid(&path, e.to_string()))?;
    image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)?;
    if maps.has_normals() {
        // The usual picture of a normal map: (n + 1) / 2 as the displayed colour (x red, y
        // green, z blue), so the figure's sRGB encoding is undone first.
        let shown: Vec<Option<[f32; 3]>> = maps
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let n = t.own_normal().filter(|_| on(i))?;
                Some(n.to_array().map(|c| image_io::srgb_to_linear(0.5 * (c + 1.0))))
            })
            .collect();
        let path = dir.join("normals.png");
        let note = "(n + 1) / 2 as RGB, world frame\ngrey: no surface";
        let img = plot::colour_figure("shading normal (normal.exr)", size, &shown, note)
            .map_err(|e| Error::invalid(&path, e.to_string()))?;
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)?;
    }
    for (file, title, symbol, get) in [
        (
            "specular.png",
            "ρs (specular albedo)",
            "ρs",
            (|t: &TexelParams| t.rho_s) as fn(&TexelParams) -> f32,
        ),
        ("roughness.png", "α (Ward roughness)", "α", |t| t.alpha),
    ] {
        let values: Vec<Option<f32>> =
            maps.texels.iter().enumerate().map(|(i, t)| on(i).then(|| get(t))).collect();
        let (lo, hi) = values.iter().flatten().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo > hi { (0.0, 1.0) } else { (lo as f64, hi as f64) };
        // The truth's mean over the covered texels, where known.
        let truth_mean = truth.filter(|t| t.texels.len() == maps.texels.len()).map(|t| {
            let on_truth: Vec<f64> =
                t.texels.iter().enumerate().filter(|(i, _)| on(*i)).map(|(_, p)| get(p) as f64).collect();
            on_truth.iter().sum::<f64>() / on_truth.len().max(1) as f64
        });
        let mut note =
            format!("{symbol} {} – {} over {n} texels; grey: no surface", plot::label(lo), plot::label(hi));
        if let Some(m) = truth_mean {
            note.push_str(&format!("; ▶ truth mean {}", plot::label(m)));
        }
        // Which texels' lobes were measured and which were filled in.
        let guessed: Option<Vec<bool>> = measured
            .map(|m| (0..maps.texels.len()).map(|i| on(i) && !m.get(i).copied().unwrap_or(false)).collect());
        if let Some(g) = &guessed {
            let count = g.iter().filter(|&&x| x).count();
            note.push_str(&format!("\nhatched: {count} whose lobe is not their own fit"));
        }
        let path = dir.join(file);
        let img = plot::scalar_figure(
            title,
            size,
            &values,
            bar_range(lo, hi, truth_mean),
            plot::Gradient::Viridis,
            &note,
            truth_mean,
            guessed.as_deref(),
        )
        .map_err(|e| Error::invalid(&path, e.to_string()))?;
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)?;
    }
    Ok(())
}

/// The colour bar's range for values from `lo` to `hi` (and the truth's mean, where known): at
/// least half their midpoint wide, and 0.02, so that a map whose values differ only by noise
/// (α 0.113–0.128) is not spread over the whole gradient as if it varied; never below 0.
pub fn bar_range(lo: f64, hi: f64, truth: Option<f64>) -> (f64, f64) {
    let (lo, hi) = truth.map_or((lo, hi), |t| (lo.min(t), hi.max(t)));
    let mid = 0.5 * (lo + hi);
    let span = (hi - lo).max(0.5 * mid.abs()).max(0.02);
    let lo = (mid - 0.5 * span).max(0.0);
    (lo, lo + span.max(hi - lo))
}

#[cfg(test)]
mod tests {
    use super::bar_range;

    #[test]
    fn the_colour_bar_is_not_narrower_than_the_noise_and_holds_the_truth() {
        // α 0.113–0.128: noise around 0.12 spans at least half of it, not the whole gradient.
        let (lo, hi) = bar_range(0.1128, 0.128, None);
        assert!(hi - lo >= 0.06 - 1e-9 && lo <= 0.1128 && hi >= 0.128, "{lo}–{hi}");
        // A uniform map gets a readable bar around its value, never below 0.
        let (lo, hi) = bar_range(0.014, 0.014, None);
        assert!((0.0..0.014).contains(&lo) && hi > 0.014 && hi - lo >= 0.02 - 1e-9, "{lo}–{hi}");
        // The truth, where known, lies on the bar.
        let (lo, hi) = bar_range(0.10, 0.12, Some(0.2));
        assert!(lo <= 0.10 + 1e-9 && hi >= 0.2 - 1e-9, "{lo}–{hi}");
        // A map that does vary keeps its own range.
        let (lo, hi) = bar_range(0.1, 0.9, None);
        assert!((lo - 0.1).abs() < 1e-9 && (hi - 0.9).abs() < 1e-9, "{lo}–{hi}");
    }
}
