//! Small line plots written as PNG (residual curves, ρd profiles), with a 3×5 pixel font scaled
//! up for tick labels, the title and a legend. Enough to look at; the numbers are in the JSON.

use crate::error::Result;
use image::{Rgb, RgbImage};
use std::path::Path;

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub color: [u8; 3],
    /// (x, y) points, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// Dashed line (e.g. the truth).
    pub dashed: bool,
}

/// A chart.
#[derive(Clone, Debug, Default)]
pub struct Plot {
    /// Title at the top.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label beside the y axis.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// A ringed point (e.g. the chosen iteration).
    pub marker: Option<(f64, f64)>,
}

/// Distinct line colours.
pub const COLORS: [[u8; 3]; 6] =
    [[214, 39, 40], [31, 119, 180], [44, 160, 44], [255, 127, 14], [148, 103, 189], [0, 0, 0]];

// 3×5 glyphs, rows top to bottom, 3 bits each (MSB left).
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        '%' => [5, 1, 2, 4, 5],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        '/' => [1, 1, 2, 4, 4],
        ':' => [0, 2, 0, 2, 0],
        '=' => [0, 7, 0, 7, 0],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 2],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        _ => [0; 5],
    }
}

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, scale: i64, color: [u8; 3]) {
    for (k, c) in s.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(
                                img,
                                x + (k as i64 * 4 + col) * scale + dx,
                                y + row as i64 * scale + dy,
                                color,
                            );
                        }
                    }
                }
            }
        }
    }
}

fn text_width(s: &str, scale: i64) -> i64 {
    s.chars().count() as i64 * 4 * scale
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), c: [u8; 3], dashed: bool, thick: i64) {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return;
    }
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).clamp(1, 1 << 14);
    for i in 0..=n {
        if dashed && (i / 6) % 2 == 1 {
            continue;
        }
        let t = i as f64 / n as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        for dy in 0..thick {
            for dx in 0..thick {
                put(img, x.round() as i64 + dx - thick / 2, y.round() as i64 + dy - thick / 2, c);
            }
        }
    }
}

/// A tick label: few significant digits.
fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e4).contains(&a) {
        let digits = (3 - a.log10().floor() as i64).clamp(0, 4) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.1e}")
    }
}

/// Roughly five round ticks covering [lo, hi].
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(mag * 10.0);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-9 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    out
}

impl Plot {
    /// Renders the chart into a `w × h` image.
    pub fn render(&self, w: u32, h: u32) -> RgbImage {
        let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
        let pts =
            self.series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y0 = y0.min(p.1);
            y1 = y1.max(p.1);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        let pad = ((y1 - y0) * 0.08).max(y1.abs() * 1e-3).max(1e-12);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let (left, right, top, bottom) = (80i64, w as i64 - 20, 62i64, h as i64 - 50);
        let sx = |x: f64| left as f64 + (x - x0) / (x1 - x0) * (right - left) as f64;
        let sy = |y: f64| bottom as f64 - (y - y0) / (y1 - y0) * (bottom - top) as f64;
        let grey = [200, 200, 200];
        for t in ticks(y0, y1) {
            line(&mut img, (left as f64, sy(t)), (right as f64, sy(t)), grey, false, 1);
            let s = label(t);
            text(&mut img, left - 6 - text_width(&s, 2), sy(t) as i64 - 5, &s, 2, [60, 60, 60]);
        }
        for t in ticks(x0, x1) {
            line(&mut img, (sx(t), top as f64), (sx(t), bottom as f64), grey, false, 1);
            let s = label(t);
            text(&mut img, sx(t) as i64 - text_width(&s, 2) / 2, bottom + 8, &s, 2, [60, 60, 60]);
        }
        let black = [0, 0, 0];
        line(&mut img, (left as f64, bottom as f64), (right as f64, bottom as f64), black, false, 2);
        line(&mut img, (left as f64, top as f64), (left as f64, bottom as f64), black, false, 2);
        for s in &self.series {
            for pair in s.points.windows(2) {
                line(
                    &mut img,
                    (sx(pair[0].0), sy(pair[0].1)),
                    (sx(pair[1].0), sy(pair[1].1)),
                    s.color,
                    s.dashed,
                    2,
                );
            }
            if s.points.len() == 1 {
                let p = s.points[0];
                line(&mut img, (sx(p.0) - 3.0, sy(p.1)), (sx(p.0) + 3.0, sy(p.1)), s.color, false, 3);
            }
        }
        if let Some(m) = self.marker {
            let (cx, cy) = (sx(m.0), sy(m.1));
            for k in 0..64 {
                let a = k as f64 / 64.0 * std::f64::consts::TAU;
                put(
                    &mut img,
                    (cx + 7.0 * a.cos()).round() as i64,
                    (cy + 7.0 * a.sin()).round() as i64,
                    black,
                );
            }
        }
        text(&mut img, left, 12, &self.title, 3, black);
        let xl = text_width(&self.x_label, 2);
        text(&mut img, (left + right) / 2 - xl / 2, h as i64 - 20, &self.x_label, 2, black);
        text(&mut img, 6, top - 20, &self.y_label, 2, black);
        let mut ly = top + 8;
        for s in &self.series {
            let lx = right - text_width(&s.label, 2) - 40;
            line(
                &mut img,
                (lx as f64, (ly + 5) as f64),
                ((lx + 28) as f64, (ly + 5) as f64),
                s.color,
                s.dashed,
                3,
            );
            text(&mut img, lx + 34, ly, &s.label, 2, black);
            ly += 16;
        }
        img
    }

    /// Writes the chart as a PNG.
    pub fn save(&self, path: &Path, w: u32, h: u32) -> Result<()> {
        crate::capture::image_io::write_png(path, image::DynamicImage::ImageRgb8(self.render(w, h)))
    }
}
