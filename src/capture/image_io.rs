//! Linear RGB images and single-channel maps: EXR (half or float) and PNG (8/16-bit) readers,
//! float EXR and sRGB PNG writers.

use super::ImageEncoding;
use crate::error::{Error, Result};
use std::path::Path;

/// A linear RGB float image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height` pixels.
    pub pixels: Vec<[f32; 3]>,
}

/// A single-channel float image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct GreyImage {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width * height` values.
    pub values: Vec<f32>,
}

impl RgbImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        RgbImage { width, height, pixels: vec![[0.0; 3]; (width * height) as usize] }
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// Named float channels of an image.
type Channels = Vec<(String, Vec<f32>)>;

/// Most pixels an input image may have (checked from its header, before decoding).
pub const MAX_PIXELS: u64 = 1 << 28;

/// The channels of an EXR file's first valid layer, by name (`path` names it in errors).
fn read_exr_channels(path: &Path, bytes: &[u8]) -> Result<(u32, u32, Channels)> {
    use exr::prelude::*;
    let unreadable = |e: exr::error::Error| {
        crate::error::Error::invalid(path, format!("not a readable OpenEXR file: {e}"))
    };
    // Refuse absurd sizes from the header before anything is allocated for the pixels.
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).map_err(unreadable)?;
    for h in &meta.headers {
        let (w, hgt) = (h.layer_size.width() as u64, h.layer_size.height() as u64);
        if w * hgt > MAX_PIXELS {
            return Err(crate::error::Error::invalid(
                path,
                format!("EXR layer of {w}×{hgt} pixels is larger than gpu-reflect reads"),
            ));
        }
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(unreadable)?;
    let size = image.layer_data.size;
    let channels = image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
        .collect();
    Ok((size.0 as u32, size.1 as u32, channels))
}

fn take_channel(path: &Path, channels: &mut Channels, name: &str) -> Result<Vec<f32>> {
    let names: Vec<String> = channels.iter().map(|c| c.0.clone()).collect();
    let at = channels.iter().position(|c| c.0 == name).ok_or_else(|| {
        Error::invalid(path, format!("EXR channel \"{name}\" is missing (the file has {names:?})"))
    })?;
    Ok(channels.swap_remove(at).1)
}

fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer curve (linear → encoded).
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.0031308 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

fn read_png(path: &Path, bytes: &[u8]) -> Result<image::DynamicImage> {
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    // Refuse absurd sizes from the header before anything is allocated for the pixels.
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 16);
    limits.max_image_height = Some(1 << 16);
    limits.max_alloc = Some(MAX_PIXELS * 8);
    reader.limits(limits);
    reader.decode().map_err(|e| Error::invalid(path, format!("not a readable PNG image: {e}")))
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Reads a linear RGB image (EXR, or PNG with `encoding`).
pub fn read_rgb(path: &Path, encoding: ImageEncoding) -> Result<RgbImage> {
    let ext = extension(path);
    if ext != "exr" && ext != "png" {
        return Err(Error::invalid(path, format!("unsupported image type \".{ext}\": use .exr or .png")));
    }
    decode_rgb(path, &read_file(path)?, encoding)
}

/// Decodes the bytes of an image file named `path` (its extension picks the format; the path
/// names it in errors). What `read_rgb` does after reading the file; fuzzed.
pub fn decode_rgb(path: &Path, bytes: &[u8], encoding: ImageEncoding) -> Result<RgbImage> {
    match extension(path).as_str() {
        "exr" => {
            let (width, height, mut channels) = read_exr_channels(path, bytes)?;
            let r = take_channel(path, &mut channels, "R")?;
            let g = take_channel(path, &mut channels, "G")?;
            let b = take_channel(path, &mut channels, "B")?;
            let pixels = (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect();
            Ok(RgbImage { width, height, pixels })
        }
        "png" => {
            let img = read_png(path, bytes)?;
            let decode = |v: f32| if encoding == ImageEncoding::Srgb { srgb_to_linear(v) } else { v };
            let (width, height) = (img.width(), img.height());
            let pixels = match img {
                image::DynamicImage::ImageRgb8(_)
                | image::DynamicImage::ImageRgba8(_)
                | image::DynamicImage::ImageLuma8(_)
                | image::DynamicImage::ImageLumaA8(_) => {
                    img.to_rgb8().pixels().map(|p| p.0.map(|c| decode(c as f32 / 255.0))).collect()
                }
                image::DynamicImage::ImageRgb16(_)
                | image::DynamicImage::ImageRgba16(_)
                | image::DynamicImage::ImageLuma16(_)
                | image::DynamicImage::ImageLumaA16(_) => {
                    img.to_rgb16().pixels().map(|p| p.0.map(|c| decode(c as f32 / 65535.0))).collect()
                }
                other => {
                    return Err(Error::invalid(
                        path,
                        format!("unsupported PNG kind {:?}: use 8- or 16-bit grey or RGB", other.color()),
                    ))
                }
            };
            Ok(RgbImage { width, height, pixels })
        }
        other => Err(Error::invalid(path, format!("unsupported image type \".{other}\": use .exr or .png"))),
    }
}

/// Reads a one-value-per-texel map: EXR channel `Y`, else `R`.
pub fn read_grey(path: &Path) -> Result<GreyImage> {
    if extension(path) != "exr" {
        return Err(Error::invalid(path, "parameter maps must be OpenEXR (.exr)"));
    }
    let (width, height, mut channels) = read_exr_channels(path, &read_file(path)?)?;
    let values = if channels.iter().any(|c| c.0 == "Y") {
        take_channel(path, &mut channels, "Y")?
    } else {
        take_channel(path, &mut channels, "R").map_err(|_| {
            Error::invalid(
                path,
                "EXR has neither a \"Y\" nor an \"R\" channel: a parameter map needs one of them",
            )
        })?
    };
    Ok(GreyImage { width, height, values })
}

fn write_exr_channels(path: &Path, width: u32, height: u32, channels: Vec<(&str, Vec<f32>)>) -> Result<()> {
    use exr::prelude::*;
    let list: smallvec::SmallVec<[AnyChannel<FlatSamples>; 4]> =
        channels.into_iter().map(|(name, v)| AnyChannel::new(name, FlatSamples::F32(v))).collect();
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("main"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(list),
    );
    crate::fsutil::write_atomic_with(path, |tmp| {
        Image::from_layer(layer)
            .write()
            .to_file(tmp)
            .map_err(|e| crate::error::Error::invalid(path, format!("could not write EXR: {e}")))
    })
}

/// Writes a float32 RGB EXR.
pub fn write_rgb_exr(path: &Path, img: &RgbImage) -> Result<()> {
    let ch = |k: usize| img.pixels.iter().map(|p| p[k]).collect::<Vec<f32>>();
    write_exr_channels(path, img.width, img.height, vec![("R", ch(0)), ("G", ch(1)), ("B", ch(2))])
}

/// Writes a float32 single-channel (`Y`) EXR.
pub fn write_grey_exr(path: &Path, img: &GreyImage) -> Result<()> {
    write_exr_channels(path, img.width, img.height, vec![("Y", img.values.clone())])
}

/// Writes an 8-bit sRGB PNG preview of linear values times `scale`.
pub fn write_srgb_png(path: &Path, img: &RgbImage, scale: f32) -> Result<()> {
    let mut buf = image::RgbImage::new(img.width, img.height);
    for (dst, src) in buf.pixels_mut().zip(&img.pixels) {
        dst.0 = src.map(|v| (linear_to_srgb(v * scale) * 255.0 + 0.5) as u8);
    }
    write_png(path, image::DynamicImage::ImageRgb8(buf))
}

/// Writes a PNG atomically.
pub fn write_png(path: &Path, img: image::DynamicImage) -> Result<()> {
    crate::fsutil::write_atomic_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| Error::invalid(path, format!("could not write PNG: {e}")))
    })
}

/// A preview scale that maps the 99th percentile of `img` to 0.9.
pub fn auto_exposure(img: &RgbImage) -> f32 {
    let mut lum: Vec<f32> =
        img.pixels.iter().map(|p| p[0].max(p[1]).max(p[2])).filter(|v| v.is_finite() && *v > 0.0).collect();
    if lum.is_empty() {
        return 1.0;
    }
    lum.sort_by(f32::total_cmp);
    0.9 / lum[(lum.len() - 1) * 99 / 100]
}
