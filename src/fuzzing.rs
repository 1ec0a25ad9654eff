//! Entry points for the fuzzers (`fuzz/`, `cargo fuzz run TARGET`) and for the regression tests
//! that replay what they found (`tests/fuzz_regressions.rs`): each reader must turn any bytes
//! into a value or an error, never a panic, a hang or an unbounded allocation.

use crate::capture::image_io::decode_rgb;
use crate::capture::mesh::Mesh;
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

/// An image: the first byte picks the format (even: EXR, odd: PNG with the sRGB curve).
pub fn image(data: &[u8]) {
    let Some((&kind, bytes)) = data.split_first() else { return };
    let (name, encoding) =
        if kind % 2 == 0 { ("shot.exr", ImageEncoding::Linear) } else { ("shot.png", ImageEncoding::Srgb) };
    let _ = decode_rgb(Path::new(name), bytes, encoding);
}
