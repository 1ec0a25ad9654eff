//! The data contract: capture sets as described in `docs/capture-format.md`.

pub mod image_io;
pub mod import;
pub mod mesh;
pub mod simplify;
pub mod unwrap;

use crate::error::{Error, Result};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The newest capture format version this build reads and writes.
pub const FORMAT: &str = "gpu-reflect/capture@2";

/// Version 1 of the format, still read unchanged.
pub const FORMAT_V1: &str = "gpu-reflect/capture@1";

/// Size of the texel grid shared by all parameter maps.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct TextureSize {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// Pinhole intrinsics in pixels, COLMAP's pixel convention (capture-format.md, version 2).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x (the top-left pixel's centre is at 0.5).
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

/// An ideal pinhole camera (capture-format.md, Conventions and Version 2: Cameras). The pose is
/// either `origin`/`target`/`up` or `world_to_camera`; the projection either `fov_y_deg` or
/// `intrinsics`. [`Camera::pinhole`] resolves either form.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Camera {
    /// Centre of projection (version 1 pose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f32; 3]>,
    /// A point the camera looks at (version 1 pose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<[f32; 3]>,
    /// Fixes the roll (version 1 pose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<[f32; 3]>,
    /// Full vertical field of view in degrees (version 1 projection).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov_y_deg: Option<f32>,
    /// [R | t], x_c = R X + t, OpenCV/COLMAP axes (version 2 pose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_to_camera: Option<[[f64; 4]; 3]>,
    /// Pixel intrinsics (version 2 projection).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<Intrinsics>,
    /// Lens distortion: not modelled, so refused when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<serde_json::Value>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// A camera resolved to one form: world-to-camera rotation rows and translation (OpenCV axes),
/// and pixel intrinsics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Rows of R: camera x (right), y (down) and z (forward) in world coordinates.
    pub rows: [glam::DVec3; 3],
    /// Translation t.
    pub t: glam::DVec3,
    /// Intrinsics.
    pub k: Intrinsics,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
}

impl Pinhole {
    /// The camera centre, −Rᵀt.
    pub fn centre(&self) -> glam::DVec3 {
        -(self.rows[0] * self.t.x + self.rows[1] * self.t.y + self.rows[2] * self.t.z)
    }
}

impl Camera {
    /// A version-1 camera at `origin` looking at `target`.
    pub fn look_at(origin: Vec3, target: Vec3, up: Vec3, fov_y_deg: f32, width: u32, height: u32) -> Camera {
        Camera {
            origin: Some(origin.into()),
            target: Some(target.into()),
            up: Some(up.into()),
            fov_y_deg: Some(fov_y_deg),
            width,
            height,
            ..Default::default()
        }
    }

    /// A version-2 camera from [R | t] and intrinsics.
    pub fn from_pinhole(p: &Pinhole) -> Camera {
        let row = |r: glam::DVec3, t: f64| [r.x, r.y, r.z, t];
        Camera {
            world_to_camera: Some([row(p.rows[0], p.t.x), row(p.rows[1], p.t.y), row(p.rows[2], p.t.z)]),
            intrinsics: Some(p.k),
            width: p.width,
            height: p.height,
            ..Default::default()
        }
    }

    /// The camera in the one form every stage uses (version 1 converted as the format says). Call
    /// on checked cameras only (`Capture::parse` checks them).
    pub fn pinhole(&self) -> Pinhole {
        let (w, h) = (self.width, self.height);
        let rows_t = match self.world_to_camera {
            Some(m) => {
                let r = |i: usize| glam::DVec3::new(m[i][0], m[i][1], m[i][2]);
                ([r(0), r(1), r(2)], glam::DVec3::new(m[0][3], m[1][3], m[2][3]))
            }
            None => {
                let o = Vec3::from(self.origin.unwrap_or_default()).as_dvec3();
                let f = (Vec3::from(self.target.unwrap_or([0.0, 0.0, 1.0])).as_dvec3() - o).normalize();
                let right = f.cross(Vec3::from(self.up.unwrap_or([0.0, 1.0, 0.0])).as_dvec3()).normalize();
                let true_up = right.cross(f);
                let rows = [right, -true_up, f];
                (rows, -glam::DVec3::new(rows[0].dot(o), rows[1].dot(o), rows[2].dot(o)))
            }
        };
        let k = self.intrinsics.unwrap_or_else(|| {
            let f = (h as f64 / 2.0) / ((self.fov_y_deg.unwrap_or(45.0) as f64).to_radians() * 0.5).tan();
            Intrinsics { fx: f, fy: f, cx: w as f64 / 2.0, cy: h as f64 / 2.0 }
        });
        Pinhole { rows: rows_t.0, t: rows_t.1, k, width: w, height: h }
    }

    /// A short description of the pose for messages.
    pub fn describe(&self) -> String {
        let p = self.pinhole();
        let c = p.centre();
        format!(
            "centre ({:.3}, {:.3}, {:.3}), looking along ({:.3}, {:.3}, {:.3}), fx {:.1} px",
            c.x, c.y, c.z, p.rows[2].x, p.rows[2].y, p.rows[2].z, p.k.fx
        )
    }
}

/// A light of the rig: an isotropic point light (`position`, `intensity`) or a directional one
/// (`direction` toward the light, `irradiance`). [`Light::emitter`] resolves either.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Light {
    /// Position in metres (point light).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f32; 3]>,
    /// Radiant intensity per RGB channel (point light).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intensity: Option<[f32; 3]>,
    /// Direction from the object toward the light (directional light; normalised on read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f32; 3]>,
    /// Irradiance per RGB channel on a surface facing the light, W/m² (directional light).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irradiance: Option<[f32; 3]>,
}

/// A light resolved to its kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Emitter {
    /// Isotropic point light.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity.
        intensity: Vec3,
    },
    /// Directional light.
    Directional {
        /// Unit direction toward the light.
        direction: Vec3,
        /// Irradiance at normal incidence.
        irradiance: Vec3,
    },
}

impl Light {
    /// A point light.
    pub fn point(position: Vec3, intensity: Vec3) -> Light {
        Light { position: Some(position.into()), intensity: Some(intensity.into()), ..Default::default() }
    }

    /// A directional light (`direction` toward the light).
    pub fn directional(direction: Vec3, irradiance: Vec3) -> Light {
        Light { direction: Some(direction.into()), irradiance: Some(irradiance.into()), ..Default::default() }
    }

    /// The light as a point or directional emitter. Call on checked lights only.
    pub fn emitter(&self) -> Emitter {
        match (self.position, self.direction) {
            (Some(p), _) => {
                Emitter::Point { position: p.into(), intensity: self.intensity.unwrap_or_default().into() }
            }
            (None, d) => Emitter::Directional {
                direction: Vec3::from(d.unwrap_or([0.0, 0.0, 1.0])).normalize_or_zero(),
                irradiance: self.irradiance.unwrap_or_default().into(),
            },
        }
    }

    /// The light with its power scaled by `s` (intensity or irradiance).
    pub fn scaled(&self, s: f32) -> Light {
        let mul = |v: Option<[f32; 3]>| v.map(|v| v.map(|c| c * s));
        Light { intensity: mul(self.intensity), irradiance: mul(self.irradiance), ..self.clone() }
    }
}

impl Emitter {
    /// Unit direction toward the light from `p`, the distance to it (infinite for a directional
    /// light) and the irradiance a surface facing it receives there.
    pub fn incident(&self, p: Vec3) -> (Vec3, f32, Vec3) {
        match *self {
            Emitter::Point { position, intensity } => {
                let to = position - p;
                let d2 = to.length_squared();
                let d = d2.sqrt();
                (to / d, d, intensity / d2)
            }
            Emitter::Directional { direction, irradiance } => (direction, f32::INFINITY, irradiance),
        }
    }

    /// The light as the shaders take it: (position, 1) or (direction, 0), and its intensity or
    /// irradiance.
    pub fn gpu(&self) -> ([f32; 4], [f32; 4]) {
        match *self {
            Emitter::Point { position, intensity } => {
                (position.extend(1.0).into(), intensity.extend(0.0).into())
            }
            Emitter::Directional { direction, irradiance } => {
                (direction.extend(0.0).into(), irradiance.extend(0.0).into())
            }
        }
    }

    /// A point from which a shadow ray toward the light starts outside the sphere (`center`,
    /// `radius`) that bounds the object: the light itself, or for a light beyond it (a
    /// directional one included) the point where the ray from `p` leaves the bounds.
    pub fn shadow_target(&self, p: Vec3, center: Vec3, radius: f32) -> Vec3 {
        let (wl, dist, _) = self.incident(p);
        let exit = (p - center).length() + 2.0 * radius;
        match *self {
            Emitter::Point { position, .. } if dist <= exit => position,
            _ => p + wl * exit,
        }
    }

    /// A short description for messages.
    pub fn describe(&self) -> String {
        match self {
            Emitter::Point { position: p, .. } => format!("at ({:.3}, {:.3}, {:.3})", p.x, p.y, p.z),
            Emitter::Directional { direction: d, .. } => {
                format!("directional toward ({:.3}, {:.3}, {:.3})", d.x, d.y, d.z)
            }
        }
    }
}

/// One photograph: a camera, a light and the image file.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Shot {
    /// Key into `cameras`.
    pub camera: String,
    /// Index into `lights`.
    pub light: usize,
    /// Image path relative to the capture folder.
    pub image: String,
    /// Linear radiance = decoded value ÷ exposure (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exposure: Option<f32>,
    /// Optional PNG of the image's size: pixels where it is 0 are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// Overrides the capture's `image_encoding` for this shot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_encoding: Option<ImageEncoding>,
}

impl Shot {
    /// A shot with no version-2 fields.
    pub fn new(camera: impl Into<String>, light: usize, image: impl Into<String>) -> Shot {
        Shot { camera: camera.into(), light, image: image.into(), ..Default::default() }
    }
}

/// The clipping level of decoded pixel values: one for all channels or one per channel.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Saturation {
    /// The same level for R, G and B.
    All(f32),
    /// Per channel.
    PerChannel([f32; 3]),
}

impl Saturation {
    /// Per-channel levels.
    pub fn levels(&self) -> [f32; 3] {
        match *self {
            Saturation::All(v) => [v; 3],
            Saturation::PerChannel(v) => v,
        }
    }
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

/// How integer images (PNG, TIFF, JPEG) are encoded.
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
    /// [`FORMAT`] or [`FORMAT_V1`].
    pub format: String,
    /// OBJ or PLY path.
    pub mesh: String,
    /// Texel grid size.
    pub texture: TextureSize,
    /// Cameras by name.
    pub cameras: BTreeMap<String, Camera>,
    /// Candidate lights of the rig.
    pub lights: Vec<Light>,
    /// Photographs.
    pub shots: Vec<Shot>,
    /// Encoding of integer images (PNG; JPEG is sRGB unless a shot or this says otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_encoding: Option<ImageEncoding>,
    /// Clipping level of decoded pixel values (version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<Saturation>,
    /// Optional truth maps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<Truth>,
}

impl ImageEncoding {
    /// The encoding of the image `file`: the shot's own, else the capture's, else sRGB for JPEG
    /// and linear otherwise (capture-format.md, Images).
    pub fn for_file(
        shot: Option<ImageEncoding>,
        capture: Option<ImageEncoding>,
        file: &Path,
    ) -> ImageEncoding {
        let jpeg = matches!(image_io::extension(file).as_str(), "jpg" | "jpeg");
        shot.or(capture).unwrap_or(if jpeg { ImageEncoding::Srgb } else { ImageEncoding::Linear })
    }
}

impl CaptureDesc {
    /// The encoding of shot `shot`'s image ([`ImageEncoding::for_file`]).
    pub fn encoding_of(&self, shot: &Shot) -> ImageEncoding {
        ImageEncoding::for_file(shot.image_encoding, self.image_encoding, Path::new(&shot.image))
    }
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

/// Deserialises `value`, naming the field where it fails (`shots[2].image_encoding: …`).
fn from_value<T: serde::de::DeserializeOwned>(
    path: &Path,
    value: serde_json::Value,
    what: &str,
) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        let field = if field == "." { String::new() } else { format!("{field}: ") };
        Error::invalid(path, format!("does not match {what}: {field}{}", e.into_inner()))
    })
}

/// Parses JSON text (`path` names it in errors), giving the line and column where it is malformed.
fn json_value(path: &Path, text: &str) -> Result<serde_json::Value> {
    serde_json::from_str(text).map_err(|e| {
        Error::invalid(path, format!("malformed JSON at line {}, column {}: {e}", e.line(), e.column()))
    })
}

/// Reads a JSON file as `T` (`what` names the kind of file in errors).
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    from_value(path, json_value(path, &text)?, what)
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Least sine of the angle between a camera's view and its `up` (0.01°): below it the roll is
/// decided by rounding.
const MIN_UP_SINE: f64 = 1.7e-4;

/// Checks one camera's fields (`field` is how messages name it).
fn check_camera(path: &Path, field: &str, c: &Camera) -> Result<()> {
    let bad = |msg: String| Err(Error::invalid(path, format!("{field}: {msg}")));
    if c.width == 0 || c.height == 0 {
        return bad("width and height must be positive".into());
    }
    if c.distortion.is_some() {
        return bad("\"distortion\" is not modelled: undistort the images first (for COLMAP, `colmap image_undistorter` gives PINHOLE cameras) and drop the field".into());
    }
    match (&c.world_to_camera, c.origin.is_some() || c.target.is_some() || c.up.is_some()) {
        (Some(_), true) => {
            return bad("give the pose either as origin/target/up or as world_to_camera, not both".into())
        }
        (Some(m), false) => {
            if m.iter().flatten().any(|v| !v.is_finite()) {
                return bad("world_to_camera must be finite".into());
            }
            let r = |i: usize| glam::DVec3::new(m[i][0], m[i][1], m[i][2]);
            let rot = glam::DMat3::from_cols(r(0), r(1), r(2)).transpose();
            let err = (rot * rot.transpose() - glam::DMat3::IDENTITY)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()));
            if err > 1e-4 || (rot.determinant() - 1.0).abs() > 1e-4 {
                return bad(format!(
                    "world_to_camera: R (the left 3×3) must be a rotation, orthonormal with determinant 1 (R·Rᵀ is off the identity by {err:.2e}, det R = {:.4})",
                    rot.determinant()
                ));
            }
        }
        (None, _) => {
            let (Some(o), Some(t), Some(u)) = (c.origin, c.target, c.up) else {
                return bad("needs a pose: origin, target and up, or world_to_camera".into());
            };
            if !finite(&o) || !finite(&t) || !finite(&u) {
                return bad("origin, target and up must be finite".into());
            }
            // In f64, relative to the vectors' lengths: an `up` parallel to the view to rounding
            // (a cross product of 1e-9, not 0) leaves the camera's roll to that rounding.
            let (f, u) = ((Vec3::from(t) - Vec3::from(o)).as_dvec3(), Vec3::from(u).as_dvec3());
            if f.length_squared() == 0.0 || u.length_squared() == 0.0 {
                return bad("target must differ from origin and up must not be zero".into());
            }
            let sin = f.cross(u).length() / (f.length() * u.length());
            if sin < MIN_UP_SINE {
                return bad(format!(
                    "up must not be parallel to the view (they are {:.2e}° apart; at least {:.2}° is needed)",
                    sin.asin().to_degrees(),
                    MIN_UP_SINE.asin().to_degrees()
                ));
            }
        }
    }
    match (&c.intrinsics, c.fov_y_deg) {
        (Some(_), Some(_)) => return bad("give either fov_y_deg or intrinsics, not both".into()),
        (Some(k), None) => {
            if !(k.fx.is_finite() && k.fx > 0.0) {
                return bad(format!("intrinsics.fx must be positive (got {})", k.fx));
            }
            if !(k.fy.is_finite() && k.fy > 0.0) {
                return bad(format!("intrinsics.fy must be positive (got {})", k.fy));
            }
            if !k.cx.is_finite() || !k.cy.is_finite() {
                return bad("intrinsics.cx and cy must be finite".into());
            }
        }
        (None, Some(f)) => {
            if !(f > 0.0 && f < 180.0) {
                return bad("fov_y_deg must be in (0, 180)".into());
            }
        }
        (None, None) => return bad("needs a projection: fov_y_deg or intrinsics".into()),
    }
    Ok(())
}

/// Checks one light's fields.
fn check_light(path: &Path, i: usize, l: &Light) -> Result<()> {
    let bad = |msg: &str| Err(Error::invalid(path, format!("lights[{i}]: {msg}")));
    let power = match (l.position, l.intensity, l.direction, l.irradiance) {
        (Some(p), Some(e), None, None) => {
            if !finite(&p) {
                return bad("position must be finite");
            }
            e
        }
        (None, None, Some(d), Some(e)) => {
            if !finite(&d) || Vec3::from(d).length_squared() < 1e-20 {
                return bad("direction must be a finite, non-zero vector (it points from the object toward the light)");
            }
            e
        }
        _ => return bad("a light is a point light (position and intensity) or a directional light (direction and irradiance)"),
    };
    if !finite(&power) || power.iter().any(|&v| v < 0.0) {
        return bad("intensity and irradiance must be finite and ≥ 0");
    }
    Ok(())
}

/// Checks that every camera and light is well formed and every shot names a known camera and
/// light; `path` names the file for errors.
fn check_shots(
    path: &Path,
    cameras: &BTreeMap<String, Camera>,
    lights: &[Light],
    shots: &[Shot],
) -> Result<()> {
    for (name, c) in cameras {
        check_camera(path, &format!("cameras.{name}"), c)?;
    }
    for (i, l) in lights.iter().enumerate() {
        check_light(path, i, l)?;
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
        if let Some(e) = s.exposure {
            if !(e.is_finite() && e > 0.0) {
                return Err(Error::invalid(path, format!("shots[{i}].exposure must be positive (got {e})")));
            }
        }
    }
    Ok(())
}

/// Version-2 fields, by where they sit: (top level, camera, light, shot).
const V2_FIELDS: [(&str, &[&str]); 4] = [
    ("", &["saturation"]),
    ("cameras.NAME", &["world_to_camera", "intrinsics", "distortion"]),
    ("lights[i]", &["direction", "irradiance"]),
    ("shots[i]", &["exposure", "mask", "image_encoding"]),
];

/// In a version-1 file, the first version-2 field used, with where it sits.
fn first_v2_field(value: &serde_json::Value) -> Option<String> {
    fn has(v: &serde_json::Value, keys: &[&'static str]) -> Option<&'static str> {
        keys.iter().find(|k| v.get(**k).is_some()).copied()
    }
    if let Some(k) = has(value, V2_FIELDS[0].1) {
        return Some(k.to_string());
    }
    if let Some(cams) = value.get("cameras").and_then(|c| c.as_object()) {
        for (name, c) in cams {
            if let Some(k) = has(c, V2_FIELDS[1].1) {
                return Some(format!("cameras.{name}.{k}"));
            }
        }
    }
    for (list, keys) in [("lights", V2_FIELDS[2].1), ("shots", V2_FIELDS[3].1)] {
        if let Some(items) = value.get(list).and_then(|l| l.as_array()) {
            for (i, item) in items.iter().enumerate() {
                if let Some(k) = has(item, keys) {
                    return Some(format!("{list}[{i}].{k}"));
                }
            }
        }
    }
    None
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
        let value = json_value(&json, text)?;
        let version = match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => 2,
            Some(FORMAT_V1) => 1,
            Some(other) => {
                return Err(Error::invalid(
                    &json,
                    format!("unknown format \"{other}\": this build reads \"{FORMAT_V1}\" and \"{FORMAT}\""),
                ))
            }
            None => return Err(Error::invalid(&json, format!("missing \"format\": expected \"{FORMAT}\""))),
        };
        if version == 1 {
            if let Some(field) = first_v2_field(&value) {
                return Err(Error::invalid(
                    &json,
                    format!("{field} is a version-2 field: set \"format\" to \"{FORMAT}\" to use it"),
                ));
            }
        }
        let desc: CaptureDesc = from_value(&json, value, &format!("capture format {version}"))?;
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
        if let Some(s) = desc.saturation {
            if s.levels().iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(Error::invalid(
                    &json,
                    "saturation must be positive (one value or one per channel)",
                ));
            }
        }
        check_shots(&json, &desc.cameras, &desc.lights, &desc.shots)?;
        Ok(desc)
    }

    /// What reading this capture reads, for outputs to keep clear of ([`Inputs`]): its folder
    /// and every file it names (mesh, photographs, masks, truth maps), which may lie outside it.
    ///
    /// [`Inputs`]: crate::util::guard::Inputs
    pub fn inputs(&self) -> crate::util::guard::Inputs {
        let root = if self.root.as_os_str().is_empty() { Path::new(".") } else { &self.root };
        let mut inputs = crate::util::guard::Inputs::new();
        inputs.add(root, "the capture");
        // Every named file, inside the folder or not: a symlink in it may point elsewhere.
        let mut named = |rel: &str, what: String| {
            inputs.add(self.path(rel), what);
        };
        named(&self.desc.mesh, "the capture's mesh".into());
        for (i, shot) in self.desc.shots.iter().enumerate() {
            named(&shot.image, format!("the photograph of shots[{i}]"));
            if let Some(m) = &shot.mask {
                named(m, format!("the mask of shots[{i}]"));
            }
        }
        if let Some(t) = &self.desc.truth {
            for (rel, what) in [(&t.diffuse, "ρd"), (&t.specular, "ρs"), (&t.roughness, "α")] {
                named(rel, format!("the capture's truth {what} map"));
            }
        }
        inputs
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

    /// Reads shot `index`'s image as linear radiance, with the pixels that give no observation
    /// (masked, clipped, not finite or negative) marked unusable.
    pub fn shot_image(&self, index: usize) -> Result<image_io::ShotImage> {
        self.read_shot(&self.desc.shots[index], &format!("shots[{index}]"))
    }

    /// Reads `shot`'s image (a shot of this capture or of a list over its cameras, `field`
    /// naming it in messages) as [`Capture::shot_image`] does.
    pub fn read_shot(&self, shot: &Shot, field: &str) -> Result<image_io::ShotImage> {
        let cam = self.desc.cameras.get(&shot.camera).ok_or_else(|| {
            Error::invalid(self.path("capture.json"), format!("{field}: unknown camera \"{}\"", shot.camera))
        })?;
        let path = self.path(&shot.image);
        let decoded = image_io::read_decoded(&path, self.desc.encoding_of(shot))?;
        if (decoded.image.width, decoded.image.height) != (cam.width, cam.height) {
            return Err(Error::invalid(
                &path,
                format!(
                    "image is {}×{} but camera \"{}\" is {}×{}",
                    decoded.image.width, decoded.image.height, shot.camera, cam.width, cam.height
                ),
            ));
        }
        let mask = match &shot.mask {
            Some(m) => {
                let mpath = self.path(m);
                let mask = image_io::read_mask(&mpath)?;
                if (mask.width, mask.height) != (cam.width, cam.height) {
                    return Err(Error::invalid(
                        &mpath,
                        format!(
                            "mask is {}×{} but {field}'s image is {}×{} (capture.json {field}.mask)",
                            mask.width, mask.height, cam.width, cam.height
                        ),
                    ));
                }
                Some(mask)
            }
            None => None,
        };
        let saturation = self.desc.saturation.map(|s| s.levels()).or(decoded.default_saturation);
        Ok(image_io::ShotImage::new(decoded.image, shot.exposure.unwrap_or(1.0), saturation, mask.as_ref()))
    }

    /// Writes `capture.json` into `root` (creating the folder).
    pub fn save_desc(root: &Path, desc: &CaptureDesc) -> Result<()> {
        std::fs::create_dir_all(root).map_err(|e| Error::io(root, e))?;
        let path = root.join("capture.json");
        let text = serde_json::to_string_pretty(desc).expect("capture description serialises");
        crate::util::fsutil::write_atomic(&path, text.as_bytes())
    }
}

impl ShotList {
    /// Reads and checks a shot list JSON file.
    pub fn load(path: &Path) -> Result<ShotList> {
        let list: ShotList = read_json(path, "a shot list")?;
        check_shots(path, &list.cameras, &list.lights, &list.shots)?;
        Ok(list)
    }
}
