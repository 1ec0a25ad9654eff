//! Entry points for the fuzzers (`fuzz/`, `cargo fuzz run TARGET`) and for the regression tests
//! that replay what they found (`tests/fuzz_regressions.rs`): each reader must turn any bytes
//! into a value or an error, never a panic, a hang or an unbounded allocation.

use crate::capture::image_io::decode_rgb;
use crate::capture::mesh::{IndexedMesh, Mesh};
use crate::capture::{Capture, ImageEncoding};
use crate::scene::Scene;
use std::path::Path;

/// `capture.json` text.
pub fn capture_json(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = Capture::parse(Path::new("capture.json"), text);
    }
}

/// An OBJ mesh; what parses is also rasterised into a small atlas and given a BVH.
pub fn obj(data: &[u8]) {
    if let Ok(mesh) = Mesh::parse_obj(Path::new("mesh.obj"), data) {
        let _ = Scene::new(mesh, 16, 16);
    }
}

/// An image: the first byte picks the format (0 mod 4: EXR, 1: PNG with the sRGB curve, 2:
/// TIFF, 3: JPEG).
pub fn image(data: &[u8]) {
    let Some((&kind, bytes)) = data.split_first() else { return };
    let (name, encoding) = match kind % 4 {
        0 => ("shot.exr", ImageEncoding::Linear),
        1 => ("shot.png", ImageEncoding::Srgb),
        2 => ("shot.tif", ImageEncoding::Linear),
        _ => ("shot.jpg", ImageEncoding::Srgb),
    };
    let _ = decode_rgb(Path::new(name), bytes, encoding);
}

/// A PLY mesh; what parses with texture coordinates is also rasterised and given a BVH.
pub fn ply(data: &[u8]) {
    if let Ok(mesh) = IndexedMesh::parse_ply(Path::new("mesh.ply"), data) {
        if let Ok(mesh) = mesh.into_mesh(Path::new("mesh.ply")) {
            let _ = Scene::new(mesh, 16, 16);
        }
    }
}

/// COLMAP text: the same bytes as `cameras.txt` and as `images.txt`.
pub fn colmap(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::capture::import::parse_cameras(Path::new("cameras.txt"), text);
        let _ = crate::capture::import::parse_images(Path::new("images.txt"), text);
    }
}
