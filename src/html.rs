//! One-page HTML reports beside `report.json`, for a person with a browser: `estimate` writes
//! the maps, status, residual curve and measurability; `demo` adds Table 1, ρd across the fold
//! and relit-vs-measured images with their differences. Images are linked by relative paths, so
//! the folder can be moved or served as it is.

use crate::demo::DemoReport;
use crate::error::Result;
use crate::estimate::Report;
use std::fmt::Write;
use std::path::Path;

const STYLE: &str =
    "body{font:15px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}\
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:2em;border-bottom:1px solid #ddd}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}\
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}\
figure{display:inline-block;margin:6px;text-align:center;vertical-align:top}\
figure img{image-rendering:pixelated}\
figcaption{font-size:.9em;color:#555;max-width:560px}.relit img{width:144px;image-rendering:pixelated}";

/// `s` with the characters HTML and XML reserve replaced by their entities.
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn figure(html: &mut String, src: &str, caption: &str) {
    let _ = write!(
        html,
        "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
        escape(src),
        escape(caption),
        escape(caption)
    );
}

fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body><h1>{}</h1>\n{body}\n</body></html>\n",
        escape(title),
        escape(title)
    )
}

/// The maps, status, residual curve and measurability of an estimate folder; `prefix` is the
/// folder's path relative to the page.
fn estimate_body(html: &mut String, report: &Report, prefix: &str) {
    let _ = write!(
        html,
        "<p>Method {:?} on adapter {}; lights {:?}; {} observations ({} bad pixels masked). Texels: {} fully estimated, {} with ρs, α interpolated, {} unobserved.</p>",
        report.method,
        escape(&report.adapter),
        report.lights,
        report.observations,
        report.bad_pixels,
        report.status.full,
        report.status.diffuse_only,
        report.status.unobserved
    );
    html.push_str("<h2>Estimated maps</h2><div class=\"maps\">");
    for (file, caption) in [
        ("diffuse.png", "ρd per texel (diffuse.exr)"),
        ("specular.png", "ρs per texel (specular.exr)"),
        ("roughness.png", "α per texel (roughness.exr)"),
        ("status_map.png", "what each texel rests on (status.png holds the values 0, 64, 128, 255)"),
    ] {
        figure(html, &format!("{prefix}{file}"), caption);
    }
    html.push_str("</div>");
    if !report.residuals.is_empty() {
        html.push_str("<h2>Residual per iteration (Fig. 9)</h2><div class=\"plot\">");
        figure(
            html,
            &format!("{prefix}residuals.svg"),
            &format!(
                "kept iteration {} of {}; {}",
                report.chosen_iteration.map(|c| c + 1).unwrap_or(0),
                report.residuals.len(),
                report.stopped.as_ref().map(|s| s.describe()).unwrap_or_default()
            ),
        );
        html.push_str("</div>");
    }
    if let Some(plan) = &report.plan {
        html.push_str("<h2>Measurability (Fig. 4d)</h2><div class=\"maps\">");
        figure(html, &format!("{prefix}measurability.png"), &plan.summary());
        html.push_str("</div>");
        if let Some((head, regions)) = plan.advice_lines().split_first() {
            html.push_str(&format!("<h3>Where the rig runs out</h3><p>{}</p><ul>", escape(head)));
            for r in regions {
                html.push_str(&format!("<li>{}</li>", escape(r.trim())));
            }
            html.push_str("</ul>");
        }
    }
}

/// Writes `OUT/report.html` for an estimate folder.
pub fn write_estimate(out: &Path, report: &Report) -> Result<()> {
    let mut body = String::new();
    estimate_body(&mut body, report, "");
    crate::fsutil::write_atomic(&out.join("report.html"), page("gpu-reflect estimate", &body).as_bytes())
}

/// One row of relit images: the measured shot, each method's relighting and Method III's
/// difference, as paths relative to the demo folder.
pub struct RelitRow {
    /// Shot name.
    pub shot: String,
    /// Measured (path-traced) image.
    pub real: String,
    /// Methods I, II, III.
    pub methods: [String; 3],
    /// Each method's signed difference (relit − measured) on the shared diverging scale.
    pub diffs: [String; 3],
}

/// Writes `OUT/report.html` for a demo folder (its estimate is in `estimate/`).
pub fn write_demo(
    out: &Path,
    demo: &DemoReport,
    estimate: &Report,
    relit: &[RelitRow],
    fold: bool,
) -> Result<()> {
    let mut b = String::new();
    let _ = write!(
        b,
        "<p>{}</p><h2>Table 1: relit vs measured under {} held-out shots</h2>",
        escape(&demo.plan),
        demo.held_out_shots
    );
    b.push_str("<table><tr><th>method</th><th>average diff (8-bit)</th><th>variance (8-bit²)</th><th>relit rel. RMSE</th><th>ρd RMSE</th><th>ρs median rel.</th><th>α median rel.</th>");
    if fold {
        b.push_str("<th>ρd RMSE within 2 cm of the fold</th>");
    }
    b.push_str("</tr>");
    for m in &demo.methods {
        b.push_str("<tr>");
        for cell in m.cells() {
            let _ = write!(b, "<td>{}</td>", escape(&cell));
        }
        if fold {
            let _ = write!(b, "<td>{:.3}</td>", m.fold_band_rmse);
        }
        b.push_str("</tr>");
    }
    b.push_str("</table>");
    let _ = write!(
        b,
        "<p>Parameter errors over the {} texels Method III fully estimated. Time: synthesis {:.0} s, estimation {:.0} s, relighting {:.0} s.</p>",
        demo.methods.last().map(|m| m.params.texels).unwrap_or(0),
        demo.seconds[0],
        demo.seconds[1],
        demo.seconds[2]
    );
    estimate_body(&mut b, estimate, "estimate/");
    if fold {
        b.push_str("<h2>ρd across the fold (Fig. 5/6)</h2>");
        b.push_str("<div class=\"plot\">");
        for ch in ["R", "G", "B"] {
            figure(&mut b, &format!("fold_profile_{ch}.svg"), &format!("mean ρd ({ch}) per texel column"));
        }
        b.push_str("</div>");
    }
    b.push_str("<h2>Relit vs measured (held-out lights)</h2><p>Each method's image relit under a light it was not estimated from, and below it that image minus the measured one, on one scale for all:</p>");
    figure(
        &mut b,
        "relit/difference_scale.png",
        "relit − measured, in Table 1's 8-bit units (saturated beyond the ends)",
    );
    b.push_str("<table class=\"relit\"><tr><th>shot</th><th>measured</th><th>Method I</th><th>Method II</th><th>Method III</th></tr>");
    let cell = |b: &mut String, src: &str| {
        let _ = write!(b, "<td><img src=\"{}\" alt=\"{}\"></td>", escape(src), escape(src));
    };
    for r in relit {
        let _ = write!(b, "<tr><td rowspan=\"2\">{}</td>", escape(&r.shot));
        for src in std::iter::once(&r.real).chain(&r.methods) {
            cell(&mut b, src);
        }
        b.push_str("</tr><tr><td>difference →</td>");
        for src in &r.diffs {
            cell(&mut b, src);
        }
        b.push_str("</tr>");
    }
    b.push_str("</table>");
    crate::fsutil::write_atomic(&out.join("report.html"), page("gpu-reflect demo", &b).as_bytes())
}

/// Every `src="…"` a page links to, for checking that each exists.
pub fn linked_images(html: &str) -> Vec<String> {
    html.split("src=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .map(|s| s.replace("&amp;", "&"))
        .collect()
}
