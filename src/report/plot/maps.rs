//! Parameter maps as a person reads them: each map enlarged (nearest texel, no blur) with a title,
//! scalar maps through a perceptual colour map with a colour bar and their value range, class maps
//! with a legend, and relit differences as signed, diverging images with a scale.

use super::{label, text_style, ticks};
use crate::error::{Error, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A colour map for values in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gradient {
    /// Perceptually uniform, dark to bright (viridis), for ρs and α.
    Viridis,
    /// Blue through white to red, for signed differences (negative blue).
    Diverging,
}

impl Gradient {
    /// The colour at `t` ∈ [0, 1] (clamped).
    pub fn at(self, t: f64) -> [u8; 3] {
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.5 };
        let c = match self {
            Gradient::Viridis => colorous::VIRIDIS.eval_continuous(t),
            Gradient::Diverging => colorous::RED_BLUE.eval_continuous(1.0 - t),
        };
        [c.r, c.g, c.b]
    }
}

/// The colour of texels without surface.
const NO_SURFACE: [u8; 3] = [236, 236, 236];
/// Grey text.
const INK: RGBColor = RGBColor(70, 70, 70);

/// A class of a class map: its byte value, colour and legend text.
#[derive(Clone, Debug)]
pub struct Category {
    /// The value in the map.
    pub value: u8,
    /// Its colour in the figure.
    pub color: [u8; 3],
    /// Legend text.
    pub label: String,
}

/// Integer enlargement so the longer side is about 320 px.
fn zoom(w: u32, h: u32) -> u32 {
    (320 / w.max(h).max(1)).max(1)
}

/// A white canvas with the texel grid `colors` (row-major, `w × h`) enlarged at (`x`, `y`).
struct Canvas {
    buf: Vec<u8>,
    size: (u32, u32),
}

impl Canvas {
    fn new(width: u32, height: u32) -> Canvas {
        Canvas { buf: vec![255; width as usize * height as usize * 3], size: (width, height) }
    }

    fn blit(&mut self, at: (u32, u32), w: u32, h: u32, k: u32, colors: impl Fn(usize) -> [u8; 3]) {
        for y in 0..h * k {
            for x in 0..w * k {
                let c = colors(((y / k) * w + x / k) as usize);
                let o = (((at.1 + y) * self.size.0 + at.0 + x) * 3) as usize;
                self.buf[o..o + 3].copy_from_slice(&c);
            }
        }
    }

    /// Pale diagonal stripes over the texels `on` picks, of a map blitted at `at`, zoomed `k`.
    fn hatch(&mut self, at: (u32, u32), w: u32, h: u32, k: u32, on: impl Fn(usize) -> bool) {
        for y in 0..h * k {
            for x in 0..w * k {
                if (x + y) % HATCH_PERIOD >= HATCH_WIDTH || !on(((y / k) * w + x / k) as usize) {
                    continue;
                }
                let o = (((at.1 + y) * self.size.0 + at.0 + x) * 3) as usize;
                for c in &mut self.buf[o..o + 3] {
                    *c = ((*c as u32 + 255) / 2) as u8;
                }
            }
        }
    }

    /// Draws on top with plotters (text, frames, bars), then gives the image back.
    fn finish(
        mut self,
        title: &str,
        draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> DrawResult,
    ) -> Result<image::RgbImage> {
        {
            let root = BitMapBackend::with_buffer(&mut self.buf, self.size).into_drawing_area();
            draw(&root)
                .and_then(|()| root.present())
                .map_err(|e| Error::Argument(format!("drawing '{title}': {e}")))?;
        }
        Ok(image::RgbImage::from_raw(self.size.0, self.size.1, self.buf).expect("w × h pixels"))
    }
}

type DrawResult =
    std::result::Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

fn frame(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    at: (i32, i32),
    size: (i32, i32),
) -> DrawResult {
    root.draw(&Rectangle::new(
        [(at.0 - 1, at.1 - 1), (at.0 + size.0, at.1 + size.1)],
        RGBColor(150, 150, 150),
    ))
}

/// Hatching: a stripe `HATCH_WIDTH` pixels wide every `HATCH_PERIOD` along each diagonal.
const HATCH_PERIOD: u32 = 4;
const HATCH_WIDTH: u32 = 1;

const TOP: u32 = 34;
const LEFT: u32 = 12;

/// A scalar map (`None`: no surface) through `gradient` over `range`, with a colour bar, its
/// ticks and a note under the map (e.g. the values' range); texels where `hatched` is true
/// (e.g. interpolated, not measured) are crossed by pale diagonal stripes.
#[expect(clippy::too_many_arguments, reason = "a figure's title, data, scale, marks and note")]
pub fn scalar_figure(
    title: &str,
    (w, h): (u32, u32),
    values: &[Option<f32>],
    range: (f64, f64),
    gradient: Gradient,
    note: &str,
    mark: Option<f64>,
    hatched: Option<&[bool]>,
) -> Result<image::RgbImage> {
    let k = zoom(w, h);
    let (mw, mh) = (w * k, h * k);
    let bar_x = LEFT + mw + 18;
    let lines: Vec<&str> = note.lines().collect();
    let mut canvas = Canvas::new(bar_x + 20 + 64, TOP + mh + 40 + 15 * lines.len().saturating_sub(1) as u32);
    let t = |v: f32| (v as f64 - range.0) / (range.1 - range.0).max(1e-12);
    canvas.blit((LEFT, TOP), w, h, k, |i| values[i].map_or(NO_SURFACE, |v| gradient.at(t(v))));
    if let Some(hatched) = hatched {
        canvas
            .hatch((LEFT, TOP), w, h, k, |i| hatched.get(i).copied().unwrap_or(false) && values[i].is_some());
    }
    for y in 0..mh {
        let c = gradient.at(1.0 - (y as f64 + 0.5) / mh as f64);
        for x in 0..20 {
            let o = (((TOP + y) * canvas.size.0 + bar_x + x) * 3) as usize;
            canvas.buf[o..o + 3].copy_from_slice(&c);
        }
    }
    canvas.finish(title, |root| {
        root.draw(&Text::new(title.to_string(), (LEFT as i32, 8), text_style(16.0, BLACK)))?;
        frame(root, (LEFT as i32, TOP as i32), (mw as i32, mh as i32))?;
        frame(root, (bar_x as i32, TOP as i32), (20, mh as i32))?;
        let tick_style = text_style(12.0, INK).pos(Pos::new(HPos::Left, VPos::Center));
        for v in ticks(range.0, range.1) {
            let y = TOP as i32 + ((1.0 - (v - range.0) / (range.1 - range.0).max(1e-12)) * mh as f64) as i32;
            let x = bar_x as i32 + 20;
            root.draw(&PathElement::new(vec![(x, y), (x + 4, y)], INK))?;
            root.draw(&Text::new(label(v), (x + 7, y), tick_style.clone()))?;
        }
        if let Some(v) = mark {
            // A marker left of the bar at the value (the truth's), pointing at it.
            let y = TOP as i32 + ((1.0 - (v - range.0) / (range.1 - range.0).max(1e-12)) * mh as f64) as i32;
            let x = bar_x as i32;
            root.draw(&Polygon::new(vec![(x - 9, y - 5), (x - 9, y + 5), (x - 1, y)], RED.filled()))?;
            root.draw(&PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)))?;
        }
        for (k, line) in lines.iter().enumerate() {
            let y = (TOP + mh + 10) as i32 + 15 * k as i32;
            root.draw(&Text::new(line.to_string(), (LEFT as i32, y), text_style(12.0, INK)))?;
        }
        Ok(())
    })
}

/// A colour map (linear RGB per texel, shown in sRGB; `None`: no surface) with a title and a note.
pub fn colour_figure(
    title: &str,
    (w, h): (u32, u32),
    values: &[Option<[f32; 3]>],
    note: &str,
) -> Result<image::RgbImage> {
    let k = zoom(w, h);
    let (mw, mh) = (w * k, h * k);
    let mut canvas = Canvas::new(LEFT + mw + 102, TOP + mh + 40);
    let srgb = |v: [f32; 3]| v.map(|c| (crate::capture::image_io::linear_to_srgb(c) * 255.0 + 0.5) as u8);
    canvas.blit((LEFT, TOP), w, h, k, |i| values[i].map_or(NO_SURFACE, srgb));
    canvas.finish(title, |root| {
        root.draw(&Text::new(title.to_string(), (LEFT as i32, 8), text_style(16.0, BLACK)))?;
        frame(root, (LEFT as i32, TOP as i32), (mw as i32, mh as i32))?;
        root.draw(&Text::new(note.to_string(), (LEFT as i32, (TOP + mh + 10) as i32), text_style(12.0, INK)))
    })
}

/// A class map (`classes` holds one of the categories' values per texel) with a legend that
/// gives each class's texel count.
pub fn category_figure(
    title: &str,
    (w, h): (u32, u32),
    classes: &[u8],
    categories: &[Category],
) -> Result<image::RgbImage> {
    let k = zoom(w, h);
    let (mw, mh) = (w * k, h * k);
    let entries: Vec<String> = categories
        .iter()
        .map(|c| format!("{} ({})", c.label, classes.iter().filter(|&&v| v == c.value).count()))
        .collect();
    // DejaVu Sans at 13 px averages under 7 px a character.
    let legend_w = entries.iter().map(|e| e.chars().count() as u32 * 7).max().unwrap_or(0) + 30;
    let legend_h = categories.len() as u32 * 22;
    let mut canvas = Canvas::new(LEFT + mw + 18 + legend_w, TOP + mh.max(legend_h) + 16);
    let color = |v: u8| categories.iter().find(|c| c.value == v).map_or([255, 0, 255], |c| c.color);
    canvas.blit((LEFT, TOP), w, h, k, |i| color(classes[i]));
    canvas.finish(title, |root| {
        root.draw(&Text::new(title.to_string(), (LEFT as i32, 8), text_style(16.0, BLACK)))?;
        frame(root, (LEFT as i32, TOP as i32), (mw as i32, mh as i32))?;
        let x = (LEFT + mw + 18) as i32;
        for (j, (c, entry)) in categories.iter().zip(&entries).enumerate() {
            let y = TOP as i32 + j as i32 * 22;
            let [r, g, b] = c.color;
            root.draw(&Rectangle::new([(x, y), (x + 16, y + 16)], RGBColor(r, g, b).filled()))?;
            root.draw(&Rectangle::new([(x, y), (x + 16, y + 16)], RGBColor(120, 120, 120)))?;
            let style = text_style(13.0, BLACK).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(entry.clone(), (x + 24, y + 8), style))?;
        }
        Ok(())
    })
}

/// The signed difference `synthetic − real` of one pixel: the mean of its channels, times `scale`.
pub fn signed_difference(real: [f32; 3], synthetic: [f32; 3], scale: f32) -> f32 {
    (0..3).map(|c| synthetic[c] - real[c]).sum::<f32>() / 3.0 * scale
}

/// [`signed_difference`] per pixel as a diverging image over ±`limit`; pixels dark in both are
/// background (light grey).
pub fn signed_image(
    real: &crate::capture::image_io::RgbImage,
    synthetic: &crate::capture::image_io::RgbImage,
    scale: f32,
    limit: f32,
) -> image::RgbImage {
    let mut img = image::RgbImage::new(real.width, real.height);
    for ((dst, r), s) in img.pixels_mut().zip(&real.pixels).zip(&synthetic.pixels) {
        dst.0 = if r.iter().chain(s).all(|&v| v <= 0.0) {
            NO_SURFACE
        } else {
            let d = signed_difference(*r, *s, scale);
            Gradient::Diverging.at(0.5 + (d / (2.0 * limit.max(1e-12))) as f64)
        };
    }
    img
}

/// The scale of `signed_image`: a horizontal diverging bar over ±`limit` with ticks and a caption.
pub fn diverging_bar(limit: f64, caption: &str) -> Result<image::RgbImage> {
    let (bw, bh) = (360u32, 16u32);
    let mut canvas = Canvas::new(bw + 2 * LEFT + 24, 78);
    for x in 0..bw {
        let c = Gradient::Diverging.at((x as f64 + 0.5) / bw as f64);
        for y in 0..bh {
            let o = (((30 + y) * canvas.size.0 + LEFT + x) * 3) as usize;
            canvas.buf[o..o + 3].copy_from_slice(&c);
        }
    }
    canvas.finish(caption, |root| {
        root.draw(&Text::new(caption.to_string(), (LEFT as i32, 6), text_style(13.0, BLACK)))?;
        frame(root, (LEFT as i32, 30), (bw as i32, bh as i32))?;
        let style = text_style(12.0, INK).pos(Pos::new(HPos::Center, VPos::Top));
        for v in ticks(-limit, limit) {
            let x = LEFT as i32 + ((v + limit) / (2.0 * limit).max(1e-12) * bw as f64) as i32;
            root.draw(&PathElement::new(vec![(x, 30 + bh as i32), (x, 34 + bh as i32)], INK))?;
            let text = if v > 0.0 { format!("+{}", label(v)) } else { label(v) };
            root.draw(&Text::new(text, (x, 36 + bh as i32), style.clone()))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradients_run_their_ends() {
        let v0 = Gradient::Viridis.at(0.0);
        let v1 = Gradient::Viridis.at(1.0);
        assert!(v0.iter().map(|&c| c as u32).sum::<u32>() < v1.iter().map(|&c| c as u32).sum::<u32>());
        let (neg, zero, pos) =
            (Gradient::Diverging.at(0.0), Gradient::Diverging.at(0.5), Gradient::Diverging.at(1.0));
        assert!(neg[2] > neg[0], "negative is blue: {neg:?}");
        assert!(pos[0] > pos[2], "positive is red: {pos:?}");
        assert!(zero.iter().all(|&c| c > 230), "zero is near white: {zero:?}");
    }

    #[test]
    fn a_scalar_map_keeps_its_values_order_in_colour() {
        let values: Vec<Option<f32>> =
            (0..16).map(|i| if i == 0 { None } else { Some(i as f32 / 15.0) }).collect();
        let img =
            scalar_figure("ρs", (4, 4), &values, (0.0, 1.0), Gradient::Viridis, "range", Some(0.5), None)
                .unwrap();
        let k = zoom(4, 4);
        let at = |i: u32| img.get_pixel(LEFT + (i % 4) * k + k / 2, TOP + (i / 4) * k + k / 2).0;
        assert_eq!(at(0), NO_SURFACE);
        assert_eq!(at(1), Gradient::Viridis.at(1.0 / 15.0));
        assert_eq!(at(15), Gradient::Viridis.at(1.0));
    }

    #[test]
    fn hatched_texels_are_striped_and_the_others_untouched() {
        let values: Vec<Option<f32>> = (0..16).map(|_| Some(0.3)).collect();
        let hatched: Vec<bool> = (0..16).map(|i| i % 2 == 1).collect();
        let figure = |h: Option<&[bool]>| {
            scalar_figure("α", (4, 4), &values, (0.0, 1.0), Gradient::Viridis, "a\nb", None, h).unwrap()
        };
        let (plain, striped) = (figure(None), figure(Some(&hatched)));
        assert_eq!(striped.height(), plain.height(), "the same lines");
        let k = zoom(4, 4);
        for i in 0..16u32 {
            let (x0, y0) = (LEFT + (i % 4) * k, TOP + (i / 4) * k);
            let changed = (0..k * k)
                .filter(|p| {
                    striped.get_pixel(x0 + p % k, y0 + p / k) != plain.get_pixel(x0 + p % k, y0 + p / k)
                })
                .count() as u32;
            if hatched[i as usize] {
                // One diagonal in HATCH_PERIOD, paler than the colour.
                assert!(
                    changed * HATCH_PERIOD >= k * k * 3 / 4 && changed * HATCH_PERIOD <= k * k * 5 / 4,
                    "{i}: {changed}"
                );
            } else {
                assert_eq!(changed, 0, "texel {i} is not hatched");
            }
        }
        // A note of two lines takes one line more than a note of one.
        let one =
            scalar_figure("α", (4, 4), &values, (0.0, 1.0), Gradient::Viridis, "a", None, None).unwrap();
        assert_eq!(plain.height(), one.height() + 15);
    }

    #[test]
    fn signed_differences_are_blue_below_and_red_above() {
        use crate::capture::image_io::RgbImage;
        let real = RgbImage { width: 3, height: 1, pixels: vec![[0.5; 3], [0.5; 3], [0.0; 3]] };
        let synth = RgbImage { width: 3, height: 1, pixels: vec![[0.4; 3], [0.6; 3], [0.0; 3]] };
        let img = signed_image(&real, &synth, 1.0, 0.1);
        assert_eq!(img.get_pixel(0, 0).0, Gradient::Diverging.at(0.0));
        assert_eq!(img.get_pixel(1, 0).0, Gradient::Diverging.at(1.0));
        assert_eq!(img.get_pixel(2, 0).0, NO_SURFACE);
    }
}
