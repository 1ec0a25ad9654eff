//! Linear RGB images and single-channel maps: EXR (half or float), PNG and TIFF (8/16-bit, float
//! TIFF) and JPEG readers, float EXR and sRGB PNG writers; shot images with their unusable pixels.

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

/// The lower-case extension of `path` ("" when it has none).
pub fn extension(path: &Path) -> String {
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

/// The sRGB curve undone: an encoded value in [0, 1] to linear.
pub fn srgb_to_linear(v: f32) -> f32 {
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

/// Image types `read_rgb` accepts, for messages.
pub const ACCEPTED: &str = ".exr, .png, .tif/.tiff, .jpg/.jpeg";

fn format_of(path: &Path) -> Result<image::ImageFormat> {
    match extension(path).as_str() {
        "png" => Ok(image::ImageFormat::Png),
        "tif" | "tiff" => Ok(image::ImageFormat::Tiff),
        "jpg" | "jpeg" => Ok(image::ImageFormat::Jpeg),
        other => Err(Error::invalid(path, format!("unsupported image type \".{other}\": use {ACCEPTED}"))),
    }
}

fn read_raster(path: &Path, bytes: &[u8], format: image::ImageFormat) -> Result<image::DynamicImage> {
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    // Refuse absurd sizes from the header before anything is allocated for the pixels.
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 16);
    limits.max_image_height = Some(1 << 16);
    limits.max_alloc = Some(MAX_PIXELS * 16);
    reader.limits(limits);
    let name = format!("{format:?}").to_uppercase();
    reader.decode().map_err(|e| Error::invalid(path, format!("not a readable {name} image: {e}")))
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// A decoded image before exposure, and the clipping level its format implies (1.0 for integer
/// formats, none for float ones).
pub struct Decoded {
    /// Decoded values (through the transfer curve, scaled to [0, 1] for integer formats).
    pub image: RgbImage,
    /// Default `saturation` of the format.
    pub default_saturation: Option<[f32; 3]>,
}

/// Reads a linear RGB image (EXR, or PNG/TIFF/JPEG with `encoding`).
pub fn read_rgb(path: &Path, encoding: ImageEncoding) -> Result<RgbImage> {
    Ok(read_decoded(path, encoding)?.image)
}

/// Reads an image as [`read_rgb`] does, with its format's default clipping level.
pub fn read_decoded(path: &Path, encoding: ImageEncoding) -> Result<Decoded> {
    if extension(path) != "exr" {
        format_of(path)?;
    }
    decode(path, &read_file(path)?, encoding)
}

/// Decodes the bytes of an image file named `path` (its extension picks the format; the path
/// names it in errors). What `read_rgb` does after reading the file; fuzzed.
pub fn decode_rgb(path: &Path, bytes: &[u8], encoding: ImageEncoding) -> Result<RgbImage> {
    Ok(decode(path, bytes, encoding)?.image)
}

fn decode(path: &Path, bytes: &[u8], encoding: ImageEncoding) -> Result<Decoded> {
    if extension(path) == "exr" {
        let (width, height, mut channels) = read_exr_channels(path, bytes)?;
        let r = take_channel(path, &mut channels, "R")?;
        let g = take_channel(path, &mut channels, "G")?;
        let b = take_channel(path, &mut channels, "B")?;
        let pixels = (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect();
        return Ok(Decoded { image: RgbImage { width, height, pixels }, default_saturation: None });
    }
    let img = read_raster(path, bytes, format_of(path)?)?;
    let decode = |v: f32| if encoding == ImageEncoding::Srgb { srgb_to_linear(v) } else { v };
    let (width, height) = (img.width(), img.height());
    use image::DynamicImage as D;
    let (pixels, default_saturation) = match img {
        D::ImageRgb8(_) | D::ImageRgba8(_) | D::ImageLuma8(_) | D::ImageLumaA8(_) => {
            (img.to_rgb8().pixels().map(|p| p.0.map(|c| decode(c as f32 / 255.0))).collect(), Some([1.0; 3]))
        }
        D::ImageRgb16(_) | D::ImageRgba16(_) | D::ImageLuma16(_) | D::ImageLumaA16(_) => (
            img.to_rgb16().pixels().map(|p| p.0.map(|c| decode(c as f32 / 65535.0))).collect(),
            Some([1.0; 3]),
        ),
        // Float images are linear radiance already; the encoding applies to integer images only.
        D::ImageRgb32F(_) | D::ImageRgba32F(_) => (img.to_rgb32f().pixels().map(|p| p.0).collect(), None),
        other => {
            return Err(Error::invalid(
                path,
                format!(
                    "unsupported pixel kind {:?}: use 8- or 16-bit grey or RGB, or 32-bit float RGB",
                    other.color()
                ),
            ))
        }
    };
    Ok(Decoded { image: RgbImage { width, height, pixels }, default_saturation })
}

/// Reads an image of unit vectors (a normal map) from an OpenEXR file: channels R, G, B, or X,
/// Y, Z as photometric-stereo benchmarks write them.
pub fn read_vectors(path: &Path) -> Result<RgbImage> {
    if extension(path) != "exr" {
        return Err(Error::invalid(
            path,
            "a normal image must be an OpenEXR file (channels R, G, B or X, Y, Z)",
        ));
    }
    let (width, height, mut channels) = read_exr_channels(path, &read_file(path)?)?;
    let names = if channels.iter().any(|c| c.0 == "X") { ["X", "Y", "Z"] } else { ["R", "G", "B"] };
    let x = take_channel(path, &mut channels, names[0])?;
    let y = take_channel(path, &mut channels, names[1])?;
    let z = take_channel(path, &mut channels, names[2])?;
    Ok(RgbImage { width, height, pixels: (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect() })
}

/// Reads a mask PNG (any bit depth; a pixel counts as set where its first channel is non-zero).
pub fn read_mask(path: &Path) -> Result<GreyImage> {
    if extension(path) != "png" {
        return Err(Error::invalid(path, "a mask must be a PNG image"));
    }
    let img = read_raster(path, &read_file(path)?, image::ImageFormat::Png)?;
    let values = img.to_luma32f().pixels().map(|p| p.0[0]).collect();
    Ok(GreyImage { width: img.width(), height: img.height(), values })
}

/// One shot's image as linear radiance, with the pixels that give no observation.
pub struct ShotImage {
    /// Linear radiance (decoded value ÷ exposure).
    pub image: RgbImage,
    /// Per pixel: usable for an observation.
    pub usable: Vec<bool>,
    /// Per pixel: clipped (its true value is unknown, so a sample that would blend it is
    /// dropped rather than made of its neighbours, which would bias a highlight low).
    pub saturated: Vec<bool>,
    /// Pixels with a channel at or above the saturation level.
    pub clipped: usize,
    /// Pixels the mask leaves out.
    pub masked: usize,
    /// Pixels that are NaN, infinite or negative.
    pub bad: usize,
    /// The clipping level in linear radiance (the decoded level ÷ exposure), if there is one.
    pub saturation: Option<[f32; 3]>,
}

impl ShotImage {
    /// Applies the exposure, the clipping level (a pixel with any channel ≥ 0.999 · saturation,
    /// in decoded values, is clipped) and the mask to a decoded image.
    pub fn new(
        mut image: RgbImage,
        exposure: f32,
        saturation: Option<[f32; 3]>,
        mask: Option<&GreyImage>,
    ) -> Self {
        let n = image.pixels.len();
        let (mut clipped, mut masked, mut bad) = (0, 0, 0);
        let mut usable = vec![true; n];
        let mut saturated = vec![false; n];
        for (i, p) in image.pixels.iter_mut().enumerate() {
            if p.iter().any(|v| !v.is_finite() || *v < 0.0) {
                bad += 1;
                usable[i] = false;
            } else if saturation.is_some_and(|s| (0..3).any(|c| p[c] >= s[c] * 0.999)) {
                clipped += 1;
                usable[i] = false;
                saturated[i] = true;
            }
            if mask.is_some_and(|m| m.values[i] <= 0.0) {
                masked += usable[i] as usize;
                usable[i] = false;
            }
            *p = p.map(|v| v / exposure);
        }
        let saturation = saturation.map(|s| s.map(|v| v / exposure));
        ShotImage { image, usable, saturated, clipped, masked, bad, saturation }
    }

    /// The radiance with unusable pixels set to 0, so that comparisons skip them as they skip
    /// pixels that see nothing.
    pub fn masked_radiance(mut self) -> RgbImage {
        for (p, ok) in self.image.pixels.iter_mut().zip(&self.usable) {
            if !ok {
                *p = [0.0; 3];
            }
        }
        self.image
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
    let layer = exr_layer((width, height), channels, exr::prelude::LayerAttributes::named("main"));
    write_exr_image(path, exr::prelude::Image::from_layer(layer))
}

/// One float32 layer of named `channels` with `attributes`.
type ExrLayer = exr::prelude::Layer<exr::prelude::AnyChannels<exr::prelude::FlatSamples>>;

/// [`ExrLayer`] of `channels`, written in a fixed block order.
fn exr_layer(
    (width, height): (u32, u32),
    channels: Vec<(&str, Vec<f32>)>,
    attributes: exr::prelude::LayerAttributes,
) -> ExrLayer {
    use exr::prelude::*;
    let list: smallvec::SmallVec<[AnyChannel<FlatSamples>; 4]> =
        channels.into_iter().map(|(name, v)| AnyChannel::new(name, FlatSamples::F32(v))).collect();
    Layer::new(
        (width as usize, height as usize),
        attributes,
        // Blocks in increasing order, so that the same image is the same file on every run
        // (in any order, the parallel compressor writes them as they finish).
        Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS },
        AnyChannels::sort(list),
    )
}

/// Writes an EXR image atomically.
fn write_exr_image(path: &Path, image: exr::prelude::Image<ExrLayer>) -> Result<()> {
    use exr::prelude::*;
    crate::util::fsutil::write_atomic_with(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| crate::error::Error::invalid(path, format!("could not write EXR: {e}")))
    })
}

/// Writes a float32 EXR of named `channels` (a layer's channels as `layer.channel`), with
/// `comments`, `software` and the text `attributes` in its header.
pub fn write_exr_layers(
    path: &Path,
    (width, height): (u32, u32),
    channels: Vec<(&str, Vec<f32>)>,
    (comments, software): (&str, &str),
    attributes: &[(&str, &str)],
) -> Result<()> {
    use exr::prelude::*;
    let mut layer_attributes = LayerAttributes::named("maps");
    // EXR text is Latin-1; anything else (a path's letters) is written as '?'.
    let text = |v: &str| {
        let ascii: String = v.chars().map(|c| if c.is_ascii() { c } else { '?' }).collect();
        Text::new_or_none(ascii).unwrap_or_default()
    };
    layer_attributes.comments = Some(text(comments));
    layer_attributes.software_name = Some(text(software));
    let mut image = Image::from_layer(exr_layer((width, height), channels, layer_attributes));
    for (name, value) in attributes {
        image.attributes.other.insert(text(name), AttributeValue::Text(text(value)));
    }
    write_exr_image(path, image)
}

/// 16-bit quantisation of a value in [0, 1] (clamped).
fn unit16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16
}

/// Writes linear colours as a 16-bit sRGB-encoded RGB PNG with its `sRGB` chunk (a base-colour
/// texture).
pub fn write_srgb_png16(path: &Path, (w, h): (u32, u32), rgb: impl Iterator<Item = [f32; 3]>) -> Result<()> {
    let values: Vec<u16> = rgb.flat_map(|c| c.map(|v| unit16(linear_to_srgb(v)))).collect();
    let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(w, h, values).expect("3 values a pixel");
    write_png(path, image::DynamicImage::ImageRgb16(img), PngColour::Srgb)
}

/// Writes values in [0, 1] (clamped) as a 16-bit linear grey PNG, `gAMA` 1.0 (a data texture).
pub fn write_linear_png16(path: &Path, (w, h): (u32, u32), values: impl Iterator<Item = f32>) -> Result<()> {
    let values: Vec<u16> = values.map(unit16).collect();
    let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, values).expect("1 value a pixel");
    write_png(path, image::DynamicImage::ImageLuma16(img), PngColour::Linear)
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
    write_png(path, image::DynamicImage::ImageRgb8(buf), PngColour::Srgb)
}

/// What a PNG's values mean, as its colour chunk tells other tools.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngColour {
    /// sRGB-encoded colour (figures, previews, base colour): an `sRGB` chunk, and the `gAMA` of
    /// 1/2.2 that PNG readers without sRGB support take instead.
    Srgb,
    /// Linear values (data maps, linear shots, the status map): `gAMA` 1.0, so that no reader
    /// applies a transfer curve to them.
    Linear,
}

/// Writes a PNG atomically, with the colour chunk of `colour` after its header.
pub fn write_png(path: &Path, img: image::DynamicImage, colour: PngColour) -> Result<()> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| Error::invalid(path, format!("could not write PNG: {e}")))?;
    let bytes = with_colour_chunks(&bytes, colour);
    crate::util::fsutil::write_atomic(path, &bytes)
}

/// `png` (a whole PNG file) with the chunks of `colour` inserted after IHDR, where the PNG
/// specification wants them (before PLTE and IDAT).
fn with_colour_chunks(png: &[u8], colour: PngColour) -> Vec<u8> {
    // The 8-byte signature, then IHDR: length (4), type (4), 13 bytes of data, CRC (4).
    const AFTER_IHDR: usize = 8 + 4 + 4 + 13 + 4;
    let chunk = |kind: &[u8; 4], data: &[u8]| -> Vec<u8> {
        let mut c = Vec::with_capacity(12 + data.len());
        c.extend_from_slice(&(data.len() as u32).to_be_bytes());
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        let mut crc = crc32fast::Hasher::new();
        crc.update(kind);
        crc.update(data);
        c.extend_from_slice(&crc.finalize().to_be_bytes());
        c
    };
    let mut out = png[..AFTER_IHDR].to_vec();
    match colour {
        PngColour::Srgb => {
            // Rendering intent 0 (perceptual); gAMA 45455 is sRGB's substitute (PNG §11.3.3.5).
            out.extend(chunk(b"sRGB", &[0]));
            out.extend(chunk(b"gAMA", &45_455u32.to_be_bytes()));
        }
        PngColour::Linear => out.extend(chunk(b"gAMA", &100_000u32.to_be_bytes())),
    }
    out.extend_from_slice(&png[AFTER_IHDR..]);
    out
}

/// The colour chunks of a PNG file's bytes: `Some(Srgb)` with an `sRGB` chunk, `Some(Linear)`
/// with `gAMA` 1.0 and none, `None` with neither (the reader then guesses).
pub fn png_colour(png: &[u8]) -> Option<PngColour> {
    let (mut at, mut gamma) = (8, None);
    while at + 8 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().ok()?) as usize;
        let kind = &png[at + 4..at + 8];
        let data = png.get(at + 8..at + 8 + len)?;
        match kind {
            b"sRGB" => return Some(PngColour::Srgb),
            b"gAMA" if len == 4 => gamma = Some(u32::from_be_bytes(data.try_into().ok()?)),
            b"IDAT" => break,
            _ => {}
        }
        at += 12 + len;
    }
    (gamma == Some(100_000)).then_some(PngColour::Linear)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_png_carries_its_colour_chunk_and_still_decodes() {
        let img = image::RgbImage::from_fn(5, 3, |x, y| image::Rgb([x as u8 * 40, y as u8 * 80, 7]));
        for colour in [PngColour::Srgb, PngColour::Linear] {
            let mut plain = Vec::new();
            image::DynamicImage::ImageRgb8(img.clone())
                .write_to(&mut std::io::Cursor::new(&mut plain), image::ImageFormat::Png)
                .unwrap();
            assert_eq!(png_colour(&plain), None);
            let tagged = with_colour_chunks(&plain, colour);
            assert_eq!(png_colour(&tagged), Some(colour));
            let back = image::load_from_memory(&tagged).unwrap().to_rgb8();
            assert_eq!(back, img);
        }
    }
}
