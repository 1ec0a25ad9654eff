//! `gpu-reflect import colmap`: a capture@2 folder from a COLMAP text model of undistorted
//! images (`cameras.txt`, `images.txt`) and a lights file (capture-format.md, "Importing from
//! COLMAP"). Images of one COLMAP camera taken from one pose become one capture camera; each image
//! becomes a shot of it.

use crate::capture::{
    Camera, Capture, CaptureDesc, ImageEncoding, Intrinsics, Light, Pinhole, Shot, TextureSize, FORMAT,
};
use crate::error::{Error, Result};
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A COLMAP camera (`cameras.txt`): its id, intrinsics and image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColmapCamera {
    /// CAMERA_ID.
    pub id: u32,
    /// fx, fy, cx, cy in pixels (COLMAP's convention is the format's).
    pub k: Intrinsics,
    /// WIDTH.
    pub width: u32,
    /// HEIGHT.
    pub height: u32,
}

/// A COLMAP image (`images.txt`): its pose and camera.
#[derive(Clone, Debug, PartialEq)]
pub struct ColmapImage {
    /// QW, QX, QY, QZ: world-to-camera rotation.
    pub q: [f64; 4],
    /// TX, TY, TZ: world-to-camera translation.
    pub t: [f64; 3],
    /// CAMERA_ID.
    pub camera: u32,
    /// NAME, relative to the images folder.
    pub name: String,
}

/// One image's entry in the lights file.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct ImageLight {
    /// Index into `lights`.
    pub light: usize,
    /// Exposure of the image (default 1).
    #[serde(default)]
    pub exposure: Option<f32>,
    /// Optional mask, relative to the images folder.
    #[serde(default)]
    pub mask: Option<String>,
    /// Encoding of the image, when it differs from its type's default.
    #[serde(default)]
    pub image_encoding: Option<ImageEncoding>,
}

/// The lights file: the rig and which light lit each image.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct LightsFile {
    /// Point or directional lights, in the model's frame and units.
    pub lights: Vec<Light>,
    /// By COLMAP image NAME.
    pub images: BTreeMap<String, ImageLight>,
}

/// Where `import colmap` reads and writes.
#[derive(Clone, Debug)]
pub struct ColmapImport {
    /// Folder with cameras.txt and images.txt.
    pub model: PathBuf,
    /// Folder the image NAMEs are relative to.
    pub images: PathBuf,
    /// The lights file.
    pub lights: PathBuf,
    /// Mesh (OBJ or PLY) with texture coordinates.
    pub mesh: PathBuf,
    /// Capture folder to write.
    pub out: PathBuf,
    /// Texels per side of the parameter maps.
    pub texture: u32,
}

/// What an import wrote.
#[derive(Clone, Debug, Serialize)]
pub struct ImportReport {
    /// Capture cameras (distinct COLMAP camera and pose).
    pub cameras: usize,
    /// Shots (COLMAP images).
    pub shots: usize,
    /// Lights.
    pub lights: usize,
    /// Images hard-linked (the rest were copied).
    pub linked: usize,
}

const UNDISTORT: &str = "undistort the images first: `colmap image_undistorter --image_path IMAGES --input_path MODEL --output_path UNDISTORTED --output_type TXT` writes PINHOLE cameras";

/// The data lines of a COLMAP text file (comments and blank lines dropped), with line numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

fn number<T: std::str::FromStr>(path: &Path, line: usize, what: &str, s: Option<&str>) -> Result<T> {
    s.and_then(|s| s.parse().ok())
        .ok_or_else(|| Error::invalid(path, format!("line {line}: {what} is missing or not a number")))
}

/// Parses `cameras.txt` (`path` names it in errors). Only PINHOLE and SIMPLE_PINHOLE are taken.
pub fn parse_cameras(path: &Path, text: &str) -> Result<BTreeMap<u32, ColmapCamera>> {
    let mut out = BTreeMap::new();
    for (line, l) in data_lines(text) {
        let mut f = l.split_whitespace();
        let id: u32 = number(path, line, "CAMERA_ID", f.next())?;
        let model = f.next().unwrap_or("");
        let width: u32 = number(path, line, "WIDTH", f.next())?;
        let height: u32 = number(path, line, "HEIGHT", f.next())?;
        let params: Vec<f64> = f
            .map(|p| p.parse())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| Error::invalid(path, format!("line {line}: camera {id}: PARAMS must be numbers")))?;
        let k = match (model, params.as_slice()) {
            ("PINHOLE", [fx, fy, cx, cy]) => Intrinsics { fx: *fx, fy: *fy, cx: *cx, cy: *cy },
            ("SIMPLE_PINHOLE", [f, cx, cy]) => Intrinsics { fx: *f, fy: *f, cx: *cx, cy: *cy },
            ("PINHOLE" | "SIMPLE_PINHOLE", p) => {
                return Err(Error::invalid(
                    path,
                    format!("line {line}: camera {id}: {model} takes {} PARAMS, not {}", if model == "PINHOLE" { 4 } else { 3 }, p.len()),
                ))
            }
            (other, _) => {
                return Err(Error::invalid(
                    path,
                    format!("line {line}: camera {id} uses the {other} model, which models lens distortion; gpu-reflect takes PINHOLE and SIMPLE_PINHOLE cameras only: {UNDISTORT}"),
                ))
            }
        };
        out.insert(id, ColmapCamera { id, k, width, height });
    }
    if out.is_empty() {
        return Err(Error::invalid(path, "no camera: the file has no data line"));
    }
    Ok(out)
}

/// Parses `images.txt`: two lines per image, the pose line and the (possibly empty) 2-D
/// points line, which is not needed.
pub fn parse_images(path: &Path, text: &str) -> Result<Vec<ColmapImage>> {
    let mut out = Vec::new();
    let mut lines =
        text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).skip_while(|(_, l)| l.starts_with('#'));
    while let Some((line, l)) = lines.next() {
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < 10 {
            return Err(Error::invalid(
                path,
                format!("line {line}: an image line needs IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME"),
            ));
        }
        let n = |i: usize, what: &str| number::<f64>(path, line, what, Some(f[i]));
        let q = [n(1, "QW")?, n(2, "QX")?, n(3, "QY")?, n(4, "QZ")?];
        let t = [n(5, "TX")?, n(6, "TY")?, n(7, "TZ")?];
        let camera: u32 = number(path, line, "CAMERA_ID", Some(f[8]))?;
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 1e-9) || t.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                path,
                format!("line {line}: the pose must be finite with a non-zero quaternion"),
            ));
        }
        out.push(ColmapImage { q, t, camera, name: f[9..].join(" ") });
        // The POINTS2D line that follows belongs to this image.
        lines.next();
    }
    if out.is_empty() {
        return Err(Error::invalid(path, "no image: the file has no data line"));
    }
    Ok(out)
}

/// The world-to-camera rotation rows of a COLMAP quaternion (QW, QX, QY, QZ).
pub fn rotation_rows(q: [f64; 4]) -> [DVec3; 3] {
    let m = glam::DMat3::from_quat(DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize()).transpose();
    [m.x_axis, m.y_axis, m.z_axis]
}

fn same_pose(a: &ColmapImage, b: &ColmapImage) -> bool {
    // q and −q are the same rotation.
    let dot: f64 = a.q.iter().zip(&b.q).map(|(x, y)| x * y).sum();
    let s = if dot < 0.0 { -1.0 } else { 1.0 };
    a.camera == b.camera
        && a.q.iter().zip(&b.q).all(|(x, y)| (x - s * y).abs() <= 1e-6)
        && a.t.iter().zip(&b.t).all(|(x, y)| (x - y).abs() <= 1e-6)
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Links `from` to `to` (a hard link where the file system allows, a copy otherwise); whether it
/// linked.
fn link_or_copy(from: &Path, to: &Path) -> Result<bool> {
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    if std::fs::hard_link(from, to).is_ok() {
        return Ok(true);
    }
    std::fs::copy(from, to).map_err(|e| Error::io(from, e))?;
    Ok(false)
}

/// Imports a COLMAP model into a capture folder; the folder appears complete or not at all.
pub fn import_colmap(opts: &ColmapImport) -> Result<ImportReport> {
    // The output is checked against what is read before anything is read.
    let inputs = crate::util::guard::Inputs::new()
        .with(&opts.model, "the COLMAP model")
        .with(&opts.images, "the photographs (--images)")
        .with(&opts.lights, "the lights file (--lights-file)")
        .with(&opts.mesh, "the mesh (--mesh)");
    inputs.check("--out", &opts.out)?;
    crate::util::guard::check_replaceable("--out", &opts.out)?;
    let cam_path = opts.model.join("cameras.txt");
    let img_path = opts.model.join("images.txt");
    let cams = parse_cameras(&cam_path, &read_text(&cam_path)?)?;
    let images = parse_images(&img_path, &read_text(&img_path)?)?;
    let lights: LightsFile = crate::capture::read_json(&opts.lights, "the lights file")?;
    let missing: Vec<&str> =
        images.iter().filter(|i| !lights.images.contains_key(&i.name)).map(|i| i.name.as_str()).collect();
    if !missing.is_empty() {
        return Err(Error::invalid(
            &opts.lights,
            format!(
                "\"images\" has no entry for {} of the model's images: {}",
                missing.len(),
                missing.join(", ")
            ),
        ));
    }
    if opts.out.exists() {
        return Err(Error::invalid(
            &opts.out,
            "exists already: choose a new --out folder (import never overwrites)",
        ));
    }
    // Group images by camera and pose, in the model's order.
    let mut groups: Vec<(String, &ColmapImage)> = Vec::new();
    let mut cameras = BTreeMap::new();
    let mut shots = Vec::new();
    for img in &images {
        let cam = cams.get(&img.camera).ok_or_else(|| {
            Error::invalid(
                &img_path,
                format!("image {} names camera {}, which cameras.txt lacks", img.name, img.camera),
            )
        })?;
        let name = match groups.iter().find(|(_, g)| same_pose(g, img)) {
            Some((name, _)) => name.clone(),
            None => {
                let k = groups.iter().filter(|(_, g)| g.camera == img.camera).count();
                let name = format!("cam{}_pose{k}", img.camera);
                let p = Pinhole {
                    rows: rotation_rows(img.q),
                    t: DVec3::from(img.t),
                    k: cam.k,
                    width: cam.width,
                    height: cam.height,
                };
                cameras.insert(name.clone(), Camera::from_pinhole(&p));
                groups.push((name.clone(), img));
                name
            }
        };
        let entry = &lights.images[&img.name];
        if entry.light >= lights.lights.len() {
            return Err(Error::invalid(
                &opts.lights,
                format!(
                    "images.{}: light {} is out of range (the file has {} lights)",
                    img.name,
                    entry.light,
                    lights.lights.len()
                ),
            ));
        }
        shots.push(Shot {
            camera: name,
            light: entry.light,
            image: format!("images/{}", img.name),
            exposure: entry.exposure,
            mask: entry.mask.as_ref().map(|m| format!("images/{m}")),
            image_encoding: entry.image_encoding,
        });
    }
    let mesh_name = format!("mesh.{}", crate::capture::image_io::extension(&opts.mesh));
    let desc = CaptureDesc {
        format: FORMAT.into(),
        mesh: mesh_name.clone(),
        texture: TextureSize { width: opts.texture, height: opts.texture },
        cameras,
        lights: lights.lights,
        shots,
        image_encoding: None,
        saturation: None,
        truth: None,
    };
    // Stage beside the output, validate everything, then move it into place.
    let staged = crate::util::fsutil::ResultDir::begin("--out", &opts.out, &inputs)?;
    let stage = staged.path().to_path_buf();
    let result = (|| -> Result<ImportReport> {
        if !opts.mesh.is_file() {
            return Err(Error::invalid(&opts.mesh, "mesh file not found (--mesh)"));
        }
        link_or_copy(&opts.mesh, &stage.join(&mesh_name))?;
        let mut linked = 0;
        let mut files: Vec<&str> = images.iter().map(|i| i.name.as_str()).collect();
        files.extend(lights.images.values().filter_map(|e| e.mask.as_deref()));
        for f in files {
            let from = opts.images.join(f);
            if !from.is_file() {
                return Err(Error::invalid(&from, "image not found (--images folder + its COLMAP NAME)"));
            }
            linked += link_or_copy(&from, &stage.join("images").join(f))? as usize;
        }
        Capture::save_desc(&stage, &desc)?;
        // Everything written is read back as estimation will read it.
        let cap = Capture::load(&stage)?;
        crate::capture::mesh::Mesh::load(&cap.path(&cap.desc.mesh))?;
        for i in 0..cap.desc.shots.len() {
            crate::util::cancel::check()?;
            cap.shot_image(i)?;
        }
        Ok(ImportReport {
            cameras: cap.desc.cameras.len(),
            shots: cap.desc.shots.len(),
            lights: cap.desc.lights.len(),
            linked,
        })
    })();
    let report = result?;
    staged.commit()?;
    Ok(report)
}
