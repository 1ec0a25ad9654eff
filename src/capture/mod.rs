//! The data contract: capture sets as described in `docs/capture-format.md`.

pub mod image_io;
pub mod mesh;

use crate::error::{Error, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The only capture format version this build reads.
pub const FORMAT: &str = "gpu-reflect/capture@1";

/// Size of the texel grid shared by all parameter maps.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct TextureSize {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// An ideal pinhole camera (capture-format.md, Conventions).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Camera {
    /// Centre of projection.
    pub origin: [f32; 3],
    /// A point the camera looks at.
    pub target: [f32; 3],
    /// Fixes the roll.
    pub up: [f32; 3],
    /// Full vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// An isotropic point light.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Light {
    /// Position in metres.
    pub position: [f32; 3],
    /// Radiant intensity per RGB channel.
    pub intensity: [f32; 3],
}

/// One photograph: a camera, a light and the image file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Shot {
    /// Key into `cameras`.
    pub camera: String,
    /// Index into `lights`.
    pub light: usize,
    /// Image path relative to the capture folder.
    pub image: String,
}

/// Paths of the optional truth maps.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Truth {
    /// ρd map.
    pub diffuse: String,
    /// ρs map.
    pub specular: String,
    /// α map.
    pub roughness: String,
}

/// How PNG images are encoded.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ImageEncoding {
    /// Linear values scaled to [0, 1].
    #[default]
    Linear,
    /// The sRGB transfer curve.
    Srgb,
}

/// `capture.json` as written on disk.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CaptureDesc {
    /// Must be [`FORMAT`].
    pub format: String,
    /// OBJ path.
    pub mesh: String,
    /// Texel grid size.
    pub texture: TextureSize,
    /// Cameras by name.
    pub cameras: BTreeMap<String, Camera>,
    /// Candidate lights of the rig.
    pub lights: Vec<Light>,
    /// Photographs.
    pub shots: Vec<Shot>,
    /// Encoding of PNG images.
    #[serde(default)]
    pub image_encoding: ImageEncoding,
    /// Optional truth maps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<Truth>,
}

/// A set of shots to render: cameras, lights and shots in the capture format.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ShotList {
    /// Cameras by name.
    pub cameras: BTreeMap<String, Camera>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Shots.
    pub shots: Vec<Shot>,
}

/// A loaded capture set: its description and the folder it lives in.
#[derive(Clone, Debug)]
pub struct Capture {
    /// The folder holding `capture.json`.
    pub root: PathBuf,
    /// The parsed description.
    pub desc: CaptureDesc,
}

/// Largest texture side a capture may ask for (the GPU's binding limit may allow less; see
/// `estimate::check_texture_fits`).
pub const MAX_TEXTURE_SIDE: u32 = 16384;

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::invalid(path, format!("malformed JSON at line {}, column {}: {e}", e.line(), e.column()))
    })
}

/// Checks that every shot names a known camera and light; `path` names the file for errors.
fn check_shots(
    path: &Path,
    cameras: &BTreeMap<String, Camera>,
    lights: &[Light],
    shots: &[Shot],
) -> Result<()> {
    for (name, c) in cameras {
        if c.width == 0 || c.height == 0 {
            return Err(Error::invalid(
                path,
                format!("camera \"{name}\": width and height must be positive"),
            ));
        }
        if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
            return Err(Error::invalid(path, format!("camera \"{name}\": fov_y_deg must be in (0, 180)")));
        }
        let f = Vec3::from(c.target) - Vec3::from(c.origin);
        if f.length_squared() == 0.0 || f.cross(Vec3::from(c.up)).length_squared() == 0.0 {
            return Err(Error::invalid(
                path,
                format!("camera \"{name}\": target must differ from origin and up must not be parallel to the view"),
            ));
        }
    }
    for (i, l) in lights.iter().enumerate() {
        if l.position.iter().chain(&l.intensity).any(|v| !v.is_finite())
            || l.intensity.iter().any(|&v| v < 0.0)
        {
            return Err(Error::invalid(
                path,
                format!("lights[{i}]: position and intensity must be finite, intensity ≥ 0"),
            ));
        }
    }
    for (i, s) in shots.iter().enumerate() {
        if !cameras.contains_key(&s.camera) {
            return Err(Error::invalid(
                path,
                format!(
                    "shots[{i}]: camera \"{}\" is not in \"cameras\" (known: {:?})",
                    s.camera,
                    cameras.keys()
                ),
            ));
        }
        if s.light >= lights.len() {
            return Err(Error::invalid(
                path,
                format!(
                    "shots[{i}]: light index {} is out of range (the capture has {} lights)",
                    s.light,
                    lights.len()
                ),
            ));
        }
    }
    Ok(())
}

impl Capture {
    /// Reads and checks `DIR/capture.json` (or a path to the JSON itself).
    pub fn load(path: impl AsRef<Path>) -> Result<Capture> {
        let path = path.as_ref();
        let json = if path.is_dir() { path.join("capture.json") } else { path.to_path_buf() };
        let root = json.parent().map(Path::to_path_buf).unwrap_or_default();
        let text = std::fs::read_to_string(&json).map_err(|e| Error::io(&json, e))?;
        Ok(Capture { root, desc: Capture::parse(&json, &text)? })
    }

    /// Parses and checks the text of a `capture.json` (`json` names it in errors). What `load`
    /// does after reading the file; fuzzed.
    pub fn parse(json: &Path, text: &str) -> Result<CaptureDesc> {
        let json = json.to_path_buf();
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            Error::invalid(&json, format!("malformed JSON at line {}, column {}: {e}", e.line(), e.column()))
        })?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(Error::invalid(
                    &json,
                    format!("unknown format \"{other}\": this build reads \"{FORMAT}\" only"),
                ))
            }
            None => return Err(Error::invalid(&json, format!("missing \"format\": expected \"{FORMAT}\""))),
        }
        let desc: CaptureDesc = serde_json::from_value(value)
            .map_err(|e| Error::invalid(&json, format!("does not match capture format 1: {e}")))?;
        if desc.texture.width == 0 || desc.texture.height == 0 {
            return Err(Error::invalid(&json, "texture: width and height must be positive"));
        }
        if desc.texture.width > MAX_TEXTURE_SIDE || desc.texture.height > MAX_TEXTURE_SIDE {
            return Err(Error::invalid(
                &json,
                format!(
                    "texture: {}×{} texels is larger than gpu-reflect handles (at most {MAX_TEXTURE_SIDE} per side)",
                    desc.texture.width, desc.texture.height
                ),
            ));
        }
        check_shots(&json, &desc.cameras, &desc.lights, &desc.shots)?;
        Ok(desc)
    }

    /// Path of a file named relative to the capture folder.
    pub fn path(&self, rel: &str) -> PathBuf {
        self.root.join(rel)
    }

    /// The shots of this capture as a [`ShotList`].
    pub fn shot_list(&self) -> ShotList {
        ShotList {
            cameras: self.desc.cameras.clone(),
            lights: self.desc.lights.clone(),
            shots: self.desc.shots.clone(),
        }
    }

    /// Writes `capture.json` into `root` (creating the folder).
    pub fn save_desc(root: &Path, desc: &CaptureDesc) -> Result<()> {
        std::fs::create_dir_all(root).map_err(|e| Error::io(root, e))?;
        let path = root.join("capture.json");
        let text = serde_json::to_string_pretty(desc).expect("capture description serialises");
        crate::fsutil::write_atomic(&path, text.as_bytes())
    }
}

impl ShotList {
    /// Reads and checks a shot list JSON file.
    pub fn load(path: &Path) -> Result<ShotList> {
        let list: ShotList = read_json(path)?;
        check_shots(path, &list.cameras, &list.lights, &list.shots)?;
        Ok(list)
    }
}
