//! The code's layers stay a ladder: no circle of imports among the files of `src/`, nor among
//! its top-level folders (test modules aside). An import is any `crate::…`, `super::…` or
//! `self::…` path in a file, `use` trees included, resolved to the file of the longest module
//! path that names one.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A file's module path, from its path under the sources (`a/b.rs` and `a/b/mod.rs`: a::b;
/// `lib.rs`: the crate).
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> =
        rel.with_extension("").iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    if parts == ["lib"] || parts == ["main"] {
        parts.clear();
    }
    parts
}

/// Identifier characters.
fn ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The paths an import names from `at` in `text`: `a::b::{c, d::{e}}` gives a::b::c, a::b::d::e
/// (a `{` that is not closed ends the tree).
fn expand(prefix: &[String], text: &str, out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    let mut rest = text;
    loop {
        let name: String = rest.chars().take_while(|c| ident(*c)).collect();
        if name.is_empty() {
            if let Some(inner) = rest.strip_prefix('{') {
                // Split the group at its top-level commas.
                let (mut depth, mut start) = (0, 0);
                for (i, c) in inner.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' if depth == 0 => {
                            expand(&path, inner[start..i].trim(), out);
                            return;
                        }
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            expand(&path, inner[start..i].trim(), out);
                            start = i + 1;
                        }
                        _ => {}
                    }
                }
            }
            out.push(path);
            return;
        }
        if name != "self" {
            path.push(name.clone());
        }
        rest = &rest[name.len()..];
        match rest.strip_prefix("::") {
            Some(r) => rest = r,
            None => {
                out.push(path);
                return;
            }
        }
    }
}

/// The module paths `text` (the file of module `me`) reaches, test modules left out.
fn imports(me: &[String], is_mod_rs: bool, text: &str) -> Vec<Vec<String>> {
    let text = text.find("#[cfg(test)]").map_or(text, |i| &text[..i]);
    let mut out = Vec::new();
    for (root, base) in [
        ("crate::", Vec::new()),
        ("super::", me[..me.len().saturating_sub(1)].to_vec()),
        ("self::", if is_mod_rs { me.to_vec() } else { me[..me.len().saturating_sub(1)].to_vec() }),
    ] {
        let mut from = 0;
        while let Some(k) = text[from..].find(root) {
            let start = from + k;
            from = start + root.len();
            if text[..start].chars().next_back().is_some_and(|c| ident(c) || c == ':') {
                continue;
            }
            expand(&base, &text[from..], &mut out);
        }
    }
    out
}

/// The strongly connected components of more than one node (Tarjan).
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on.insert(v);
        for w in s.edges.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                let l = s.low[v].min(s.low[w]);
                s.low.insert(v, l);
            } else if s.on.contains(w) {
                let l = s.low[v].min(s.index[w]);
                s.low.insert(v, l);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// Each file's imports among the files of `src/`, by path relative to it.
fn file_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let modules: BTreeMap<Vec<String>, String> = files
        .iter()
        .map(|f| {
            let rel = f.strip_prefix(src).unwrap();
            (module_of(rel), rel.to_string_lossy().into_owned())
        })
        .collect();
    let resolve =
        |path: &[String]| -> Option<&String> { (1..=path.len()).rev().find_map(|k| modules.get(&path[..k])) };
    let mut edges = BTreeMap::new();
    for f in &files {
        let rel = f.strip_prefix(src).unwrap();
        let me = module_of(rel);
        let name = rel.to_string_lossy().into_owned();
        let text = std::fs::read_to_string(f).unwrap();
        let is_mod = rel.file_name().is_some_and(|n| n == "mod.rs");
        let deps: BTreeSet<String> = imports(&me, is_mod, &text)
            .iter()
            .filter_map(|p| resolve(p))
            .filter(|d| **d != name)
            .cloned()
            .collect();
        edges.insert(name, deps);
    }
    edges
}

#[test]
fn no_circle_of_imports_among_files_or_folders() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let files = file_graph(&src);
    let reached: usize = files.values().map(|d| d.len()).sum();
    assert!(
        files.len() > 50 && reached > 200,
        "{} files, {reached} imports: the scan is broken",
        files.len()
    );
    let found = circles(&files);
    assert!(found.is_empty(), "import circles among files: {found:?}");
    // Top-level folders (a file at the top is its own node; lib.rs and main.rs face everything).
    let folder = |f: &str| f.split('/').next().unwrap_or(f).to_string();
    let mut folders: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (f, deps) in files.iter().filter(|(f, _)| *f != "lib.rs" && *f != "main.rs") {
        let entry = folders.entry(folder(f)).or_default();
        entry.extend(deps.iter().map(|d| folder(d)).filter(|d| *d != folder(f)));
    }
    let found = circles(&folders);
    assert!(found.is_empty(), "import circles among folders: {found:?}");
}

#[test]
fn the_scan_reads_use_trees_and_finds_a_circle() {
    let mut out = Vec::new();
    expand(&[], "a::{b, c::{d, e}, self}; x", &mut out);
    let joined: Vec<String> = out.iter().map(|p| p.join("::")).collect();
    assert_eq!(joined, vec!["a::b", "a::c::d", "a::c::e", "a"]);
    let me = vec!["gpu".to_string(), "emit".to_string()];
    let found =
        imports(&me, false, "use super::photons::Emission; crate::scene::Scene; #[cfg(test)] crate::x");
    assert_eq!(
        found,
        vec![
            vec!["scene".to_string(), "Scene".to_string()],
            vec!["gpu".into(), "photons".into(), "Emission".into()]
        ]
    );
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.insert("a".into(), ["b".into()].into());
    g.insert("b".into(), ["c".into()].into());
    g.insert("c".into(), ["a".into()].into());
    g.insert("d".into(), ["a".into()].into());
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".into(), "c".into()]]);
}
