//! Every file path that a comment or a doc names exists: `src/…`, `shaders/…`, `tests/…`,
//! `docs/…`, `benches/…`, `assets/…` and `.ci/…` in the sources, shaders, docs, README and
//! CHANGELOG (paths in history, CHANGELOG's, are checked too: they must say where the file is now).

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if p
            .extension()
            .is_some_and(|x| ["rs", "wgsl", "md", "sh", "js", "py", "toml"].iter().any(|k| x == *k))
        {
            out.push(p);
        }
    }
}

/// The repository paths in `text`: a root folder, then path characters, ending in a known
/// extension.
fn named_paths(text: &str) -> Vec<String> {
    const ROOTS: [&str; 7] = ["src/", "shaders/", "tests/", "docs/", "benches/", "assets/", ".ci/"];
    const EXTS: [&str; 13] =
        ["rs", "wgsl", "md", "sh", "js", "py", "json", "toml", "png", "svg", "html", "exr", "obj"];
    let bytes = text.as_bytes();
    let path_char = |c: u8| c.is_ascii_alphanumeric() || b"_./-".contains(&c);
    let mut out = Vec::new();
    for root in ROOTS {
        let mut from = 0;
        while let Some(k) = text[from..].find(root) {
            let start = from + k;
            from = start + root.len();
            // A root at the start of a token only (not `…/src/…` or `mysrc/`).
            if start > 0 && path_char(bytes[start - 1]) {
                continue;
            }
            let mut end = start;
            while end < bytes.len() && path_char(bytes[end]) {
                end += 1;
            }
            let token = text[start..end].trim_end_matches(['.', '/', '-']);
            if token.contains('*') || token.contains("..") {
                continue;
            }
            if let Some(ext) = Path::new(token).extension().and_then(|e| e.to_str()) {
                if EXTS.contains(&ext) {
                    out.push(token.to_string());
                }
            }
        }
    }
    out
}

#[test]
fn every_path_a_comment_or_doc_names_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = Vec::new();
    for dir in ["src", "shaders", "tests", "docs", "benches", "assets", ".ci"] {
        files(&root.join(dir), &mut all);
    }
    all.extend(["README.md", "CHANGELOG.md"].iter().map(|f| root.join(f)));
    let mut missing = Vec::new();
    let mut checked = 0;
    for file in &all {
        let Ok(text) = std::fs::read_to_string(file) else { continue };
        for p in named_paths(&text) {
            checked += 1;
            if !root.join(&p).exists() {
                missing.push(format!("{}: {p}", file.strip_prefix(root).unwrap_or(file).display()));
            }
        }
    }
    assert!(checked > 100, "only {checked} paths found: the scan is broken");
    assert!(missing.is_empty(), "paths that do not exist:\n{}", missing.join("\n"));
}

#[test]
fn the_scan_finds_paths_and_only_paths() {
    let found = named_paths(
        "see `src/gpu/host.rs`, shaders/bvh.wgsl. Not target/src/x.rs, nor src/ alone, nor docs/*.md",
    );
    assert_eq!(found, vec!["src/gpu/host.rs".to_string(), "shaders/bvh.wgsl".to_string()]);
}
