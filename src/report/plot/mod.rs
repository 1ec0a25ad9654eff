//! Figures for people: line plots (the residual per iteration, ρd across the fold) and
//! parameter-map figures (`maps.rs`), drawn with `plotters` in the built-in DejaVu Sans
//! (`assets/fonts`), so ρ, α and % read as themselves on every machine. Plots are written as PNG
//! for the folder and as SVG for the HTML report; the numbers behind them are in the JSON.

mod maps;

pub use maps::{
    category_figure, colour_figure, diverging_bar, scalar_figure, signed_difference, signed_image, Category,
    Gradient,
};

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::path::Path;

/// The family name the built-in font is registered under.
const FAMILY: &str = "sans-serif";

/// Registers the built-in font with plotters once.
fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    static DEJAVU: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
    ONCE.call_once(|| {
        let registered = plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU).is_ok();
        debug_assert!(registered, "the built-in font parses");
    });
}

/// Text of `px` pixels in the built-in font.
fn text_style(px: f64, color: RGBColor) -> TextStyle<'static> {
    font();
    TextStyle { font: (FAMILY, px).into_font(), color: color.to_backend_color(), pos: Default::default() }
}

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

/// A horizontal reference line (e.g. another method's residual). One far outside the curves'
/// range is not allowed to squeeze them: it is named in the legend with its value instead.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Legend text.
    pub label: String,
    /// Its y value.
    pub value: f64,
    /// Line colour.
    pub color: [u8; 3],
}

/// A ringed point (e.g. the kept iteration), with its own legend entry.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Legend text.
    pub label: String,
    /// Where.
    pub at: (f64, f64),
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
    /// Horizontal reference lines.
    pub references: Vec<Reference>,
    /// A ringed point.
    pub marker: Option<Marker>,
    /// Every reference on the axis, however far from the curves (by default a reference joins
    /// the axis only while the curves keep a third of it).
    pub all_references: bool,
    /// A shaded horizontal band (e.g. a curve's noise), with its legend entry.
    pub band: Option<Band>,
    /// The y axis starts at 0 (for errors, whose size is read against nothing).
    pub y_from_zero: bool,
}

/// A shaded horizontal band across the chart.
#[derive(Clone, Debug)]
pub struct Band {
    /// Legend text.
    pub label: String,
    /// Its lower and upper edge.
    pub range: (f64, f64),
    /// Colour.
    pub color: [u8; 3],
}

/// Distinct line colours (Methods I, II, III, then others; black for the truth).
pub const COLORS: [[u8; 3]; 6] =
    [[214, 39, 40], [31, 119, 180], [44, 160, 44], [255, 127, 14], [148, 103, 189], [0, 0, 0]];

/// A tick label: few significant digits, no trailing zeros.
pub fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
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
pub fn ticks(lo: f64, hi: f64) -> Vec<f64> {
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

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The span of finite values, or `None`.
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

impl Plot {
    /// The axes' ranges and which references lie on them. The curves decide the y range; a
    /// reference joins it only while the curves keep at least a third of the axis.
    fn ranges(&self) -> ((f64, f64), (f64, f64), Vec<bool>) {
        let points = || self.series.iter().flat_map(|s| s.points.iter());
        let (x0, mut x1) = span(points().map(|p| p.0)).unwrap_or((0.0, 1.0));
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        let (c0, c1) = span(points().map(|p| p.1)).unwrap_or((0.0, 1.0));
        let curves = (c1 - c0).max(c1.abs() * 1e-3).max(1e-12);
        let (mut y0, mut y1) = (c0, c1);
        let mut order: Vec<usize> = (0..self.references.len()).collect();
        let distance = |v: f64| (c0 - v).max(v - c1).max(0.0);
        order.sort_by(|&a, &b| {
            distance(self.references[a].value).total_cmp(&distance(self.references[b].value))
        });
        let mut shown = vec![false; self.references.len()];
        for k in order {
            let v = self.references[k].value;
            let (n0, n1) = (y0.min(v), y1.max(v));
            if v.is_finite() && (self.all_references || curves * 3.0 >= n1 - n0) {
                (y0, y1, shown[k]) = (n0, n1, true);
            }
        }
        if let Some(b) = &self.band {
            (y0, y1) = (y0.min(b.range.0), y1.max(b.range.1));
        }
        if self.y_from_zero {
            y0 = y0.min(0.0);
        }
        let pad = ((y1 - y0) * 0.08).max(y1.abs() * 1e-3).max(1e-12);
        let low = if self.y_from_zero && y0 == 0.0 { 0.0 } else { y0 - pad };
        ((x0, x1), (low, y1 + pad), shown)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let ((x0, x1), (y0, y1), shown) = self.ranges();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, text_style(19.0, BLACK))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(text_style(14.0, RGBColor(60, 60, 60)))
            .axis_desc_style(text_style(15.0, BLACK))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(RGBColor(245, 245, 245))
            .x_labels(7)
            .y_labels(7)
            .x_label_formatter(&|v| label(*v))
            .y_label_formatter(&|v| label(*v))
            .draw()?;
        let dash = |points: Vec<(f64, f64)>, style: ShapeStyle| DashedLineSeries::new(points, 8, 5, style);
        if let Some(b) = &self.band {
            let fill = rgb(b.color).mix(0.18).filled();
            chart
                .draw_series(std::iter::once(Rectangle::new([(x0, b.range.0), (x1, b.range.1)], fill)))?
                .label(&b.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 24, y + 5)], fill));
        }
        for (r, shown) in self.references.iter().zip(&shown) {
            let style = rgb(r.color).stroke_width(2);
            let anno = if *shown {
                chart.draw_series(dash(vec![(x0, r.value), (x1, r.value)], style))?
            } else {
                chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            };
            let arrow = if *shown {
                ""
            } else if r.value > y1 {
                " (above the axis)"
            } else {
                " (below the axis)"
            };
            anno.label(format!("{}{arrow}", r.label))
                .legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 24, y)], 6, 3, style));
        }
        for s in &self.series {
            let style = rgb(s.color).stroke_width(2);
            let anno = if s.dashed {
                chart.draw_series(dash(s.points.clone(), style))?
            } else if s.points.len() == 1 {
                chart.draw_series(s.points.iter().map(|p| Circle::new(*p, 3, style.filled())))?
            } else {
                chart.draw_series(LineSeries::new(s.points.clone(), style))?
            };
            if s.dashed {
                anno.label(&s.label)
                    .legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 24, y)], 6, 3, style));
            } else {
                anno.label(&s.label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
            }
        }
        if let Some(m) = &self.marker {
            let ring = BLACK.stroke_width(2);
            chart
                .draw_series(std::iter::once(Circle::new(m.at, 8, ring)))?
                .label(&m.label)
                .legend(move |(x, y)| Circle::new((x + 12, y), 6, ring));
        }
        chart
            .configure_series_labels()
            .label_font(text_style(14.0, BLACK))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        root.present()
    }

    /// Renders the chart into a `w × h` image.
    pub fn render(&self, w: u32, h: u32) -> Result<image::RgbImage> {
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|e| Error::Argument(format!("drawing '{}': {e}", self.title)))?;
        }
        Ok(image::RgbImage::from_raw(w, h, buf).expect("the buffer holds w × h pixels"))
    }

    /// The chart as an SVG document of `w × h` pixels (text stays text).
    pub fn svg(&self, w: u32, h: u32) -> Result<String> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|e| Error::Argument(format!("drawing '{}': {e}", self.title)))?;
        }
        Ok(svg)
    }

    /// Writes the chart as `path` (PNG) and beside it as SVG (same stem).
    pub fn save(&self, path: &Path, w: u32, h: u32) -> Result<()> {
        let img = self.render(w, h).map_err(|e| Error::invalid(path, e.to_string()))?;
        crate::capture::image_io::write_png(
            path,
            image::DynamicImage::ImageRgb8(img),
            crate::capture::image_io::PngColour::Srgb,
        )?;
        let svg_path = path.with_extension("svg");
        let svg = self.svg(w, h).map_err(|e| Error::invalid(&svg_path, e.to_string()))?;
        crate::util::fsutil::write_atomic(&svg_path, svg.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(values: &[f64]) -> Series {
        Series {
            label: "Method III".into(),
            color: COLORS[2],
            points: values.iter().enumerate().map(|(i, v)| ((i + 1) as f64, *v)).collect(),
            dashed: false,
        }
    }

    #[test]
    fn a_far_reference_does_not_squeeze_the_curve() {
        let reference = |value| Reference { label: "Method I".into(), value, color: COLORS[0] };
        let plot = Plot {
            series: vec![curve(&[2.3, 1.9, 1.7, 1.65])],
            references: vec![reference(10.0), reference(2.4)],
            ..Default::default()
        };
        let (_, (y0, y1), shown) = plot.ranges();
        assert_eq!(shown, [false, true]);
        assert!(y0 < 1.65 && y1 > 2.4 && y1 < 3.0, "{y0}..{y1}");
    }

    #[test]
    fn every_reference_and_the_band_can_be_on_the_axis() {
        let reference = |value| Reference { label: "Method I".into(), value, color: COLORS[0] };
        let plot = Plot {
            series: vec![curve(&[2.3, 1.9, 1.7, 1.65])],
            references: vec![reference(10.0), reference(2.4)],
            all_references: true,
            band: Some(Band { label: "noise".into(), range: (1.0, 1.7), color: COLORS[2] }),
            ..Default::default()
        };
        let (_, (y0, y1), shown) = plot.ranges();
        assert_eq!(shown, [true, true]);
        assert!(y0 < 1.0 && y1 > 10.0, "{y0}..{y1}");
        assert!(plot.render(320, 200).is_ok());
    }

    #[test]
    fn plots_draw_text_in_the_built_in_font() {
        let plot = Plot {
            title: "ρd across the fold (α, %)".into(),
            series: vec![curve(&[1.0, 2.0])],
            marker: Some(Marker { label: "kept".into(), at: (2.0, 2.0) }),
            ..Default::default()
        };
        let img = plot.render(320, 200).unwrap();
        // The title's glyphs are drawn: some dark pixels in the caption band.
        let dark = (0..320)
            .flat_map(|x| (0..24).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0[0] < 100);
        assert!(dark.count() > 50);
        let svg = plot.svg(320, 200).unwrap();
        assert!(svg.contains("ρd across the fold (α, %)"), "the SVG keeps the text as text");
    }
}
