//! Parameter maps (capture-format.md, Parameter maps): ρd (RGB), ρs and α per texel.

use crate::capture::image_io::{self, GreyImage, RgbImage};
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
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

    /// Writes the three maps into `dir` as float32 EXR (`diffuse.exr`, `specular.exr`,
    /// `roughness.exr`); their pictures are `report::map_figures`'.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let (w, h) = (self.width, self.height);
        let diffuse = RgbImage { width: w, height: h, pixels: self.texels.iter().map(|t| t.rho_d).collect() };
        let spec = GreyImage { width: w, height: h, values: self.texels.iter().map(|t| t.rho_s).collect() };
        let rough = GreyImage { width: w, height: h, values: self.texels.iter().map(|t| t.alpha).collect() };
        image_io::write_rgb_exr(&dir.join("diffuse.exr"), &diffuse)?;
        image_io::write_grey_exr(&dir.join("specular.exr"), &spec)?;
        image_io::write_grey_exr(&dir.join("roughness.exr"), &rough)
    }
}
