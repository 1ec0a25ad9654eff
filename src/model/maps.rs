//! Parameter maps (capture-format.md, Parameter maps): ρd (RGB), ρs and α per texel.

use crate::capture::image_io::{self, GreyImage, RgbImage};
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
use crate::report::plot;
use std::path::Path;

/// Ward parameters for every texel of the atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamMaps {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major from the top row.
    pub texels: Vec<TexelParams>,
}

/// The reflectance model the maps parameterise (`maps.exr`'s `model` attribute).
pub const MODEL: &str = "isotropic Ward (1992) with the sqrt(cos_i cos_o) normalisation: \
f = rho_d/pi + rho_s exp(-tan^2(h)/alpha^2) / (4 pi alpha^2 sqrt(cos_i cos_o))";

/// What the layers' values are (`maps.exr`'s `units` attribute).
pub const UNITS: &str = "rho_d, rho_s: albedo (unitless, linear, 0-1); alpha: Ward roughness \
(RMS slope, unitless); status: 0 uncovered, 64 unobserved, 128 rho_d measured with rho_s and \
alpha interpolated, 255 fully estimated";

/// `maps.exr`'s `comments`.
const LAYERS_NOTE: &str = "gpu-reflect parameter maps in the texel layout of the capture's \
mesh UVs (row 0 at the top, v = 1); texels no triangle covers hold 0";

/// Smallest roughness accepted: below it the Ward lobe is a spike no texel can resolve.
pub const MIN_ALPHA: f32 = 0.01;

impl ParamMaps {
    /// The truth maps a synthetic capture carries (`None` for a real one).
    pub fn truth_of(capture: &crate::capture::Capture) -> Result<Option<ParamMaps>> {
        let Some(t) = &capture.desc.truth else { return Ok(None) };
        let tex = capture.desc.texture;
        ParamMaps::load_files(
            &capture.path(&t.diffuse),
            &capture.path(&t.specular),
            &capture.path(&t.roughness),
            tex.width,
            tex.height,
        )
        .map(Some)
    }

    /// The same parameters everywhere.
    pub fn uniform(width: u32, height: u32, rho_d: [f32; 3], rho_s: f32, alpha: f32) -> ParamMaps {
        let t = TexelParams { rho_d, rho_s, alpha: alpha.max(MIN_ALPHA), _pad: [0.0; 3] };
        ParamMaps { width, height, texels: vec![t; (width * height) as usize] }
    }

    /// Writes the maps as textures for other tools: `diffuse.png`, the base colour, 16-bit
    /// sRGB-encoded with its `sRGB` chunk; `specular.png` (ρs) and `roughness.png` (Ward's α)
    /// 16-bit linear (value × 65535, clamped to [0, 1]) with `gAMA` 1.0, so that no reader applies
    /// a transfer curve to them.
    pub fn save_textures(&self, dir: &Path) -> Result<()> {
        let size = (self.width, self.height);
        image_io::write_srgb_png16(&dir.join("diffuse.png"), size, self.texels.iter().map(|t| t.rho_d))?;
        image_io::write_linear_png16(&dir.join("specular.png"), size, self.texels.iter().map(|t| t.rho_s))?;
        image_io::write_linear_png16(&dir.join("roughness.png"), size, self.texels.iter().map(|t| t.alpha))
    }

    /// Writes `maps.exr`: one float32 EXR with every map as a named layer (`rho_d.R`, `rho_d.G`,
    /// `rho_d.B`, `rho_s`, `alpha`, and `status` where given: 0, 64, 128 or 255, as
    /// `status.png`), and what they mean in its header (`comments`, and the attributes `model`,
    /// `units`, `software`).
    pub fn save_layers(&self, path: &Path, status: Option<&[u8]>, software: &str) -> Result<()> {
        let ch = |f: &dyn Fn(&TexelParams) -> f32| self.texels.iter().map(f).collect::<Vec<f32>>();
        let mut channels = vec![
            ("rho_d.R", ch(&|t| t.rho_d[0])),
            ("rho_d.G", ch(&|t| t.rho_d[1])),
            ("rho_d.B", ch(&|t| t.rho_d[2])),
            ("rho_s", ch(&|t| t.rho_s)),
            ("alpha", ch(&|t| t.alpha)),
        ];
        if let Some(s) = status {
            channels.push(("status", s.iter().map(|&v| v as f32).collect()));
        }
        let attributes = [("model", MODEL), ("units", UNITS)];
        image_io::write_exr_layers(
            path,
            (self.width, self.height),
            channels,
            (LAYERS_NOTE, software),
            &attributes,
        )
    }

    /// Reads `diffuse.exr`, `specular.exr` and `roughness.exr` from `dir`, checking their size.
    pub fn load(dir: &Path, width: u32, height: u32) -> Result<ParamMaps> {
        Self::load_files(
            &dir.join("diffuse.exr"),
            &dir.join("specular.exr"),
            &dir.join("roughness.exr"),
            width,
            height,
        )
    }

    /// Reads three named map files.
    pub fn load_files(
        diffuse: &Path,
        specular: &Path,
        roughness: &Path,
        width: u32,
        height: u32,
    ) -> Result<ParamMaps> {
        let d = image_io::read_rgb(diffuse, Default::default())?;
        let s = image_io::read_grey(specular)?;
        let r = image_io::read_grey(roughness)?;
        for (path, (w, h)) in [
            (diffuse, (d.width, d.height)),
            (specular, (s.width, s.height)),
            (roughness, (r.width, r.height)),
        ] {
            if (w, h) != (width, height) {
                return Err(Error::invalid(
                    path,
                    format!("map is {w}×{h} but the capture's texture is {width}×{height}"),
                ));
            }
        }
        let bad = |p: &Path, what: &str| Error::invalid(p, format!("{what} values must be finite and ≥ 0"));
        let mut texels = Vec::with_capacity((width * height) as usize);
        for i in 0..(width * height) as usize {
            let (rd, rs, a) = (d.pixels[i], s.values[i], r.values[i]);
            if rd.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(bad(diffuse, "diffuse"));
            }
            if !rs.is_finite() || rs < 0.0 {
                return Err(bad(specular, "specular"));
            }
            if !a.is_finite() || a < 0.0 {
                return Err(bad(roughness, "roughness"));
            }
            texels.push(TexelParams { rho_d: rd, rho_s: rs, alpha: a.max(MIN_ALPHA), _pad: [0.0; 3] });
        }
        Ok(ParamMaps { width, height, texels })
    }

    /// Writes the three maps into `dir` (float32 EXR) with their figures in `dir/figures`
    /// (`diffuse.png` in colour, `specular.png` and `roughness.png` through viridis with a colour
    /// bar and their range; the truth's mean marked where `truth` is given); `covered` marks the
    /// texels with surface, `measured` (where given) those whose ρs and α are their own fit, the
    /// others (a material's lobe, or interpolated) hatched on those two figures.
    pub fn save(
        &self,
        dir: &Path,
        covered: &[bool],
        measured: Option<&[bool]>,
        truth: Option<&ParamMaps>,
    ) -> Result<()> {
        let (w, h) = (self.width, self.height);
        let diffuse = RgbImage { width: w, height: h, pixels: self.texels.iter().map(|t| t.rho_d).collect() };
        let spec = GreyImage { width: w, height: h, values: self.texels.iter().map(|t| t.rho_s).collect() };
        let rough = GreyImage { width: w, height: h, values: self.texels.iter().map(|t| t.alpha).collect() };
        image_io::write_rgb_exr(&dir.join("diffuse.exr"), &diffuse)?;
        image_io::write_grey_exr(&dir.join("specular.exr"), &spec)?;
        image_io::write_grey_exr(&dir.join("roughness.exr"), &rough)?;
        let figures = dir.join("figures");
        std::fs::create_dir_all(&figures).map_err(|e| Error::io(&figures, e))?;
        self.save_figures(&figures, covered, measured, truth)
    }

    /// The maps' figures (see `save`), into `dir`.
    pub fn save_figures(
        &self,
        dir: &Path,
        covered: &[bool],
        measured: Option<&[bool]>,
        truth: Option<&ParamMaps>,
    ) -> Result<()> {
        let size = (self.width, self.height);
        let n = covered.iter().filter(|&&c| c).count();
        let on = |i: usize| covered.get(i).copied().unwrap_or(false);
        let rgb: Vec<Option<[f32; 3]>> =
            self.texels.iter().enumerate().map(|(i, t)| on(i).then_some(t.rho_d)).collect();
        let mean = rgb.iter().flatten().fold([0f64; 3], |a, v| [0, 1, 2].map(|c| a[c] + v[c] as f64));
        let mean = mean.map(|v| v / n.max(1) as f64);
        let note = format!(
            "mean ρd ({:.3}, {:.3}, {:.3}) over {n} texels; grey: no surface",
            mean[0], mean[1], mean[2]
        );
        let path = dir.join("diffuse.png");
        let img = plot::colour_figure("ρd (diffuse albedo, shown in sRGB)", size, &rgb, &note)
            .map_err(|e| Error::invalid(&path, e.to_string()))?;
        image_io::write_png(&path, image::DynamicImage::ImageRgb8(img), image_io::PngColour::Srgb)?;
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
                self.texels.iter().enumerate().map(|(i, t)| on(i).then(|| get(t))).collect();
            let (lo, hi) =
                values.iter().flatten().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            let (lo, hi) = if lo > hi { (0.0, 1.0) } else { (lo as f64, hi as f64) };
            // The truth's mean over the covered texels, where known.
            let truth_mean = truth.filter(|t| t.texels.len() == self.texels.len()).map(|t| {
                let on_truth: Vec<f64> =
                    t.texels.iter().enumerate().filter(|(i, _)| on(*i)).map(|(_, p)| get(p) as f64).collect();
                on_truth.iter().sum::<f64>() / on_truth.len().max(1) as f64
            });
            let mut note = format!(
                "{symbol} {} – {} over {n} texels; grey: no surface",
                plot::label(lo),
                plot::label(hi)
            );
            if let Some(m) = truth_mean {
                note.push_str(&format!("; ▶ truth mean {}", plot::label(m)));
            }
            // Which texels' lobes were measured and which were filled in.
            let guessed: Option<Vec<bool>> = measured.map(|m| {
                (0..self.texels.len()).map(|i| on(i) && !m.get(i).copied().unwrap_or(false)).collect()
            });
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
