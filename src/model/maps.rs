//! Parameter maps (capture-format.md, Parameter maps): ρd (RGB), ρs and α per texel.

use crate::capture::image_io::{self, GreyImage, RgbImage};
use crate::error::{Error, Result};
use crate::model::layout::TexelParams;
use crate::model::lobe::Lobe;
use std::path::Path;

/// Reflectance parameters for every texel of the atlas, in one lobe model (each texel carries
/// it: [`ParamMaps::lobe`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ParamMaps {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major from the top row.
    pub texels: Vec<TexelParams>,
}

/// `maps.json`'s format tag (capture-format.md, Parameter maps).
pub const MAPS_FORMAT: &str = "gpu-reflect/maps@2";

/// The reflectance model Ward maps parameterise (`maps.exr`'s `model` attribute).
pub const MODEL: &str = "isotropic Ward (1992) with the sqrt(cos_i cos_o) normalisation: \
f = rho_d/pi + rho_s exp(-tan^2(h)/alpha^2) / (4 pi alpha^2 sqrt(cos_i cos_o))";

/// What the layers' values are (`maps.exr`'s `units` attribute).
pub const UNITS: &str = "rho_d, rho_s: albedo (unitless, linear, 0-1); alpha: Ward roughness \
(RMS slope, unitless); status: 0 uncovered, 64 unobserved, 128 rho_d measured with rho_s and \
alpha interpolated, 255 fully estimated";

/// `maps.exr`'s `comments`.
const LAYERS_NOTE: &str = "gpu-reflect parameter maps in the texel layout of the capture's \
mesh UVs (row 0 at the top, v = 1); texels no triangle covers hold 0";

/// The shading-normal map's file (capture-format.md, Parameter maps): written where the maps hold
/// normals of their own, read wherever it lies beside `diffuse.exr`.
pub const NORMAL_MAP: &str = "normal.exr";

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

    /// The lobe the maps hold (Ward for none).
    pub fn lobe(&self) -> Lobe {
        self.texels.first().map_or(Lobe::Ward, Lobe::of)
    }

    /// The same maps in `lobe` (every texel's parameters unchanged).
    pub fn with_lobe(mut self, lobe: Lobe) -> ParamMaps {
        self.texels.iter_mut().for_each(|t| lobe.stamp(t));
        self
    }

    /// The same parameters everywhere.
    pub fn uniform(width: u32, height: u32, rho_d: [f32; 3], rho_s: f32, alpha: f32) -> ParamMaps {
        let t = TexelParams { rho_d, rho_s, alpha: alpha.max(MIN_ALPHA), ..Default::default() };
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
    /// `rho_d.B`, `rho_s`, `alpha`, `normal.X/Y/Z` where the maps hold normals, and `status` where given: 0, 64, 128 or 255, as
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
        if self.has_normals() {
            let n = |k: usize| move |t: &TexelParams| t.own_normal().map_or(0.0, |n| n[k]);
            channels.push(("normal.X", ch(&n(0))));
            channels.push(("normal.Y", ch(&n(1))));
            channels.push(("normal.Z", ch(&n(2))));
        }
        if let Some(s) = status {
            channels.push(("status", s.iter().map(|&v| v as f32).collect()));
        }
        let (model, units) = match self.lobe() {
            Lobe::Ward => (MODEL.to_string(), UNITS.to_string()),
            Lobe::Ggx { ior } => (
                format!(
                    "a dielectric coat of index {ior} over a diffuse base: f = rho_d/pi T(i) T(o) + rho_s \
                     F(i.h) D(h) G1(i) G1(o) / (4 cos_i cos_o), GGX D, separable Smith G1, exact Fresnel F, \
                     T = (1 - F) / (1 - F(0))"
                ),
                UNITS.replace(
                    "alpha: Ward roughness (RMS slope, unitless)",
                    "alpha: GGX alpha (glTF roughness squared)",
                ),
            ),
        };
        let attributes = [("model", model.as_str()), ("units", units.as_str())];
        image_io::write_exr_layers(
            path,
            (self.width, self.height),
            channels,
            (LAYERS_NOTE, software),
            &attributes,
        )
    }

    /// Reads `diffuse.exr`, `specular.exr` and `roughness.exr` from `dir`, checking their size,
    /// in the lobe `maps.json` beside them names (Ward without one).
    pub fn load(dir: &Path, width: u32, height: u32) -> Result<ParamMaps> {
        Self::load_files(
            &dir.join("diffuse.exr"),
            &dir.join("specular.exr"),
            &dir.join("roughness.exr"),
            width,
            height,
        )
    }

    /// Reads three named map files, in the lobe that `maps.json` beside the diffuse map names,
    /// with the shading normals of a `normal.exr` beside it.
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
            texels.push(TexelParams { rho_d: rd, rho_s: rs, alpha: a.max(MIN_ALPHA), ..Default::default() });
        }
        let dir = diffuse.parent().unwrap_or(Path::new("."));
        let lobe = read_lobe(&dir.join("maps.json"))?;
        let mut maps = ParamMaps { width, height, texels }.with_lobe(lobe);
        maps.read_normals(&dir.join(NORMAL_MAP))?;
        Ok(maps)
    }

    /// Whether any texel holds a shading normal of its own (`normal.exr` is written).
    pub fn has_normals(&self) -> bool {
        self.texels.iter().any(|t| t.normal != 0)
    }

    /// Reads `normal.exr` at `path` into the texels' shading normals, where there is one: 0
    /// (uncovered) leaves a texel on the mesh's normal; any other value must be a unit vector.
    fn read_normals(&mut self, path: &Path) -> Result<()> {
        if !path.exists() {
            return Ok(());
        }
        let img = image_io::read_rgb(path, Default::default())?;
        if (img.width, img.height) != (self.width, self.height) {
            return Err(Error::invalid(
                path,
                format!(
                    "normal map is {}×{} but the other maps are {}×{}",
                    img.width, img.height, self.width, self.height
                ),
            ));
        }
        for (i, (t, n)) in self.texels.iter_mut().zip(&img.pixels).enumerate() {
            let n = glam::Vec3::from(*n);
            if n == glam::Vec3::ZERO {
                continue;
            }
            if !n.is_finite() || (n.length() - 1.0).abs() > 1e-2 {
                let (x, y) = (i as u32 % self.width, i as u32 / self.width);
                return Err(Error::invalid(
                    path,
                    format!("texel ({x}, {y}) holds ({:.4}, {:.4}, {:.4}): a shading normal must be a unit vector, or 0 where uncovered", n.x, n.y, n.z),
                ));
            }
            t.set_normal(Some(n));
        }
        Ok(())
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
        image_io::write_grey_exr(&dir.join("roughness.exr"), &rough)?;
        if self.has_normals() {
            let normal = |t: &TexelParams| t.own_normal().map_or([0.0; 3], Into::into);
            let normals = RgbImage { width: w, height: h, pixels: self.texels.iter().map(normal).collect() };
            image_io::write_rgb_exr(&dir.join(NORMAL_MAP), &normals)?;
        }
        write_lobe(&dir.join("maps.json"), self.lobe())
    }
}

/// Writes `maps.json`: which lobe the maps hold.
fn write_lobe(path: &Path, lobe: Lobe) -> Result<()> {
    let mut v = serde_json::json!({ "format": MAPS_FORMAT, "lobe": lobe.name() });
    if let Lobe::Ggx { ior } = lobe {
        v["ior"] = serde_json::json!(ior);
    }
    let text = serde_json::to_string_pretty(&v).expect("a JSON value serialises") + "\n";
    crate::util::atomic::write_atomic(path, text.as_bytes())
}

/// The lobe `maps.json` at `path` names: Ward where there is no such file; an error naming the
/// file for an unknown lobe or a bad index (never Ward by default).
pub fn read_lobe(path: &Path) -> Result<Lobe> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Lobe::Ward),
        Err(e) => return Err(Error::io(path, e)),
    };
    let bad = |what: String| Error::invalid(path, what);
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    match v.get("format").and_then(|f| f.as_str()) {
        Some(MAPS_FORMAT) => {}
        other => return Err(bad(format!("format is {other:?}, expected \"{MAPS_FORMAT}\""))),
    }
    match v.get("lobe").and_then(|l| l.as_str()) {
        Some("ward") => Ok(Lobe::Ward),
        Some("ggx") => {
            let ior = v
                .get("ior")
                .and_then(|i| i.as_f64())
                .ok_or_else(|| bad("lobe \"ggx\" needs \"ior\", a number".into()))?
                as f32;
            if !(ior.is_finite() && ior > 1.0 && ior < 4.0) {
                return Err(bad(format!("ior {ior} is not a dielectric's index (1 < ior < 4)")));
            }
            Ok(Lobe::Ggx { ior })
        }
        other => Err(bad(format!("lobe {other:?} is not one this version reads (\"ward\", \"ggx\")"))),
    }
}
