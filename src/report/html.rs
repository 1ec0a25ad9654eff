//! The pieces of the one-page HTML reports beside `report.json` (the page, its style, figures,
//! escaping): `estimate` composes the maps, status, residual curve and measurability
//! (`estimate::html_body`); `demo` adds Table 1, ρd across the fold and relit-vs-measured images
//! with their differences. Images are linked by relative paths, so the folder can be moved or
//! served as it is.

use std::fmt::Write;

const STYLE: &str =
    "body{font:15px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}\
h1{font-size:1.6em}h2{font-size:1.2em;margin-top:2em;border-bottom:1px solid #ddd}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}\
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}\
figure{display:inline-block;margin:6px;text-align:center;vertical-align:top}\
figure img{image-rendering:pixelated}\
figcaption{font-size:.9em;color:#555;max-width:560px}.relit img{width:192px;image-rendering:pixelated}.wide{overflow-x:auto;max-width:100%}\
.holdout img{max-width:100%;image-rendering:pixelated}";

/// `s` with the characters HTML and XML reserve replaced by their entities.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `s` escaped, with its `backticked` spans (as messages write commands and fields) set as
/// code.
pub fn with_code(s: &str) -> String {
    escape(s)
        .split('`')
        .enumerate()
        .map(|(k, part)| if k % 2 == 1 { format!("<code>{part}</code>") } else { part.to_string() })
        .collect()
}

/// Appends an image with its caption.
pub fn figure(html: &mut String, src: &str, caption: &str) {
    let _ = write!(
        html,
        "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
        escape(src),
        escape(caption),
        escape(caption)
    );
}

/// A whole page: the title as its heading, the style, `body`.
pub fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head>\n<body><h1>{}</h1>\n{body}\n</body></html>\n",
        escape(title),
        escape(title)
    )
}

/// Every `src="…"` a page links to, for checking that each exists.
pub fn linked_images(html: &str) -> Vec<String> {
    html.split("src=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .map(|s| s.replace("&amp;", "&"))
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn backticked_spans_become_code() {
        assert_eq!(super::with_code("set `texture` <here>"), "set <code>texture</code> &lt;here&gt;");
        assert_eq!(super::with_code("no code"), "no code");
    }
}
