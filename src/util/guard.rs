//! The one rule every command that writes follows: an output never is, holds or lies inside
//! anything the command reads, and it replaces only what gpu-reflect wrote.
//!
//! - [`Inputs`] lists what a command reads (a capture folder and every file it names, a maps
//!   folder, a shot list, an import's sources); [`Inputs::check`] refuses an output place that
//!   is one of them, lies inside one or holds one, comparing paths with symlinks and `..`
//!   resolved (and, for files that exist, by device and inode, so that a hard link is caught).
//! - A result folder carries [`MANIFEST`], the list of everything gpu-reflect wrote into it;
//!   [`check_replaceable`] lets an existing folder be replaced only when it is empty or holds
//!   nothing that list does not name.
//! - A single output file ([`check_file_output`]) replaces only an empty file or one that
//!   gpu-reflect wrote (a plan's or report's JSON, a glb, a mesh), never a file of the user's.
//!
//! Every refusal is [`Error::Refused`] (exit 2), names the paths as the user gave them, comes
//! before any work, and leaves everything as it was.

use crate::error::{Error, Result};
use std::path::{Component, Path, PathBuf};

/// The file in every result folder that lists what gpu-reflect wrote there.
pub const MANIFEST: &str = ".gpu-reflect-output.json";

/// The manifest's format tag.
const MANIFEST_FORMAT: &str = "gpu-reflect/output@1";

/// One path a command reads.
#[derive(Clone, Debug)]
struct Input {
    /// As the user (or the capture) gave it.
    given: PathBuf,
    /// What it names: its absolute path with every symlink and `..` resolved.
    resolved: PathBuf,
    /// What it is (a short phrase: "the capture", "the photograph of shots[3]").
    what: String,
}

/// Everything a command reads: the places its outputs must keep clear of.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    items: Vec<Input>,
}

impl Inputs {
    /// No inputs.
    pub fn new() -> Inputs {
        Inputs::default()
    }

    /// Adds `path` (a file or folder the command reads), described as `what`.
    pub fn add(&mut self, path: impl AsRef<Path>, what: impl Into<String>) -> &mut Inputs {
        let given = path.as_ref().to_path_buf();
        let resolved = resolve(&given);
        self.items.push(Input { given, resolved, what: what.into() });
        self
    }

    /// `self` with `path` added ([`Inputs::add`]).
    pub fn with(mut self, path: impl AsRef<Path>, what: impl Into<String>) -> Inputs {
        self.add(path, what);
        self
    }

    /// `self` with the inputs of `other` added.
    pub fn and(mut self, other: Inputs) -> Inputs {
        self.items.extend(other.items);
        self
    }

    /// Refuses `out` (given as the value of `flag`) where it is one of the inputs, lies inside
    /// one or holds one.
    pub fn check(&self, flag: &str, out: &Path) -> Result<()> {
        let target = resolve(out);
        for input in &self.items {
            let relation = if target == input.resolved || same_file(out, &input.given) {
                "is"
            } else if target.starts_with(&input.resolved) {
                "lies inside"
            } else if input.resolved.starts_with(&target) {
                "holds"
            } else {
                continue;
            };
            let advice = match relation {
                "holds" => "writing there would replace it with the result",
                "is" => "writing there would replace it",
                _ => "writing there would mix the result into what this command reads",
            };
            return Err(Error::Refused(format!(
                "{flag} {}: {relation} {} {} ({advice}); nothing was written or changed. Choose an output outside every input, e.g. {flag} {}",
                out.display(),
                input.what,
                input.given.display(),
                suggestion(out, &self.items)
            )));
        }
        Ok(())
    }
}

/// `path` as an absolute path with every symlink and `..` resolved: the longest part of it that
/// exists is canonicalised, the rest (not yet made, so holding no links) joined lexically.
pub fn resolve(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut head = absolute.clone();
    let mut tail: Vec<std::ffi::OsString> = Vec::new();
    loop {
        if let Ok(real) = head.canonicalize() {
            let mut out = real;
            for part in tail.iter().rev() {
                match Path::new(part).components().next() {
                    Some(Component::ParentDir) => {
                        out.pop();
                    }
                    Some(Component::CurDir) | None => {}
                    _ => out.push(part),
                }
            }
            return out;
        }
        match (head.file_name().map(|n| n.to_os_string()), head.parent()) {
            (Some(name), Some(parent)) => {
                tail.push(name);
                head = parent.to_path_buf();
            }
            _ => {
                // A trailing `..` or `.` has no file name: keep it for the lexical pass.
                match head.components().next_back() {
                    Some(c @ (Component::ParentDir | Component::CurDir)) => {
                        tail.push(c.as_os_str().to_os_string());
                        head.pop();
                        if head.as_os_str().is_empty() {
                            return absolute;
                        }
                    }
                    _ => return absolute,
                }
            }
        }
    }
}

/// Whether `a` and `b` both exist and are the same file (a hard link, a bind mount).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (a, b);
        false
    }
}

/// A path beside `out` that neither exists nor touches an input: what to give instead.
fn suggestion(out: &Path, inputs: &[Input]) -> String {
    let base = resolve(out);
    let name = base.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "result".into());
    // Beside the outermost input that the output touches, so the suggestion is clear of all.
    let mut anchor = base.clone();
    for input in inputs {
        let touches = anchor.starts_with(&input.resolved) || input.resolved.starts_with(&anchor);
        if touches && input.resolved.components().count() <= anchor.components().count() {
            anchor = input.resolved.clone();
        }
    }
    let parent = anchor.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."));
    let stem = anchor.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or(name.clone());
    let stem = if stem == name { format!("{stem}-result") } else { format!("{stem}-{name}") };
    (1..)
        .map(|i| if i == 1 { parent.join(&stem) } else { parent.join(format!("{stem}-{i}")) })
        .find(|p| {
            !p.exists() && !inputs.iter().any(|x| x.resolved.starts_with(p) || p.starts_with(&x.resolved))
        })
        .map(|p| shown(&p))
        .unwrap_or_default()
}

/// `path` relative to the working folder where it lies inside it (as a user would type it).
fn shown(path: &Path) -> String {
    let here = resolve(Path::new("."));
    match path.strip_prefix(&here) {
        Ok(rel) if !rel.as_os_str().is_empty() => rel.display().to_string(),
        _ => path.display().to_string(),
    }
}

/// The manifest a result folder carries: the relative paths of everything written into it.
#[derive(serde::Serialize, serde::Deserialize)]
struct Manifest {
    format: String,
    provenance: crate::util::provenance::Provenance,
    /// Every file and folder gpu-reflect wrote, relative, `/`-separated, sorted.
    files: Vec<String>,
}

/// Every file and folder under `dir`, relative and `/`-separated, sorted (symlinks listed,
/// not followed).
fn listing(dir: &Path) -> Result<Vec<String>> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<String>) -> Result<()> {
        for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
            let entry = entry.map_err(|e| Error::io(dir, e))?;
            let path = entry.path();
            let rel = path.strip_prefix(root).unwrap_or(&path);
            let rel = rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
            out.push(rel);
            let kind = entry.file_type().map_err(|e| Error::io(&path, e))?;
            if kind.is_dir() {
                walk(root, &path, out)?;
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out)?;
    out.sort();
    Ok(out)
}

/// Writes [`MANIFEST`] into the finished folder `dir`, naming everything in it.
pub fn write_manifest(dir: &Path) -> Result<()> {
    let mut files = listing(dir)?;
    files.retain(|f| f != MANIFEST);
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        provenance: crate::util::provenance::Provenance::of_this_run(None, None),
        files,
    };
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::invalid(dir.join(MANIFEST), e.to_string()))?;
    crate::util::atomic::write_atomic(&dir.join(MANIFEST), text.as_bytes())
}

/// Refuses to let a result replace the existing folder `out` (given as `flag`'s value) unless it
/// is empty or gpu-reflect wrote everything in it (its [`MANIFEST`] names every entry).
pub fn check_replaceable(flag: &str, out: &Path) -> Result<()> {
    if !out.is_dir() {
        return Ok(());
    }
    let entries = listing(out)?;
    if entries.is_empty() {
        return Ok(());
    }
    let refuse = |why: String| {
        Error::Refused(format!(
            "{flag} {}: {why}, so gpu-reflect will not replace it; nothing was written or changed. Give a folder that does not exist yet (e.g. {flag} {}), or move this one away yourself",
            out.display(),
            suggestion(out, &[])
        ))
    };
    let manifest_path = out.join(MANIFEST);
    let Ok(text) = std::fs::read_to_string(&manifest_path) else {
        let shown: Vec<&str> =
            entries.iter().filter(|e| !e.contains('/')).take(3).map(String::as_str).collect();
        return Err(refuse(format!(
            "is a folder gpu-reflect did not make (it holds {}{})",
            shown.join(", "),
            if entries.iter().filter(|e| !e.contains('/')).count() > 3 { ", …" } else { "" }
        )));
    };
    let manifest = match serde_json::from_str::<Manifest>(&text) {
        Ok(m) if m.format == MANIFEST_FORMAT => m,
        _ => return Err(refuse(format!("its {MANIFEST} is not one gpu-reflect wrote"))),
    };
    let ours: std::collections::BTreeSet<&str> = manifest.files.iter().map(String::as_str).collect();
    let foreign: Vec<&str> =
        entries.iter().map(String::as_str).filter(|e| *e != MANIFEST && !ours.contains(e)).collect();
    if let Some(first) = foreign.first() {
        return Err(refuse(format!(
            "holds {} gpu-reflect did not write ({first}{})",
            if foreign.len() == 1 { "a file".to_string() } else { format!("{} entries", foreign.len()) },
            if foreign.len() > 1 { ", …" } else { "" }
        )));
    }
    Ok(())
}

/// Whether the file at `path` is one gpu-reflect wrote: JSON with our provenance, a glb that
/// names us as its generator, or a mesh with our header.
fn written_by_us(path: &Path) -> bool {
    use std::io::Read;
    let mut head = Vec::new();
    let Ok(file) = std::fs::File::open(path) else { return false };
    if file.take(1 << 16).read_to_end(&mut head).is_err() {
        return false;
    }
    let text = String::from_utf8_lossy(&head);
    text.starts_with("# gpu-reflect mesh\n")
        || (head.starts_with(b"glTF") && text.contains("\"generator\":\"gpu-reflect "))
        || (text.trim_start().starts_with('{') && text.contains("\"tool\": \"gpu-reflect\""))
}

/// Refuses the output file `out` (given as `flag`'s value) where it is or lies inside an input,
/// or exists, holds something and was not written by gpu-reflect.
pub fn check_file_output(flag: &str, out: &Path, inputs: &Inputs) -> Result<()> {
    inputs.check(flag, out)?;
    if out.is_file() {
        let empty = std::fs::metadata(out).map(|m| m.len() == 0).unwrap_or(false);
        if !empty && !written_by_us(out) {
            return Err(Error::Refused(format!(
                "{flag} {}: exists and is not a file gpu-reflect wrote, so it will not be replaced; nothing was written or changed. Give a name that does not exist yet (e.g. {flag} {}), or move this file away yourself",
                out.display(),
                free_file_name(out)
            )));
        }
    }
    Ok(())
}

/// `out` with `-2`, `-3`, … before its extension: the first that does not exist.
fn free_file_name(out: &Path) -> String {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let ext = out.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    (2..)
        .map(|i| out.with_file_name(format!("{stem}-{i}{ext}")))
        .find(|p| !p.exists())
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("gpu-reflect-guard-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("cap/images")).unwrap();
        std::fs::write(dir.join("cap/capture.json"), "{}").unwrap();
        std::fs::write(dir.join("cap/images/a.png"), "png").unwrap();
        dir
    }

    #[test]
    fn resolve_follows_dots_and_links_and_paths_not_yet_made() {
        let dir = tmp("resolve");
        let cap = dir.join("cap").canonicalize().unwrap();
        assert_eq!(resolve(&dir.join("cap/../cap")), cap);
        assert_eq!(resolve(&dir.join("cap/./images/..")), cap);
        assert_eq!(resolve(&dir.join("cap/new/deeper")), cap.join("new/deeper"));
        assert_eq!(resolve(&dir.join("cap/new/..")), cap);
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&cap, dir.join("link")).unwrap();
            assert_eq!(resolve(&dir.join("link")), cap);
            assert_eq!(resolve(&dir.join("link/images/x")), cap.join("images/x"));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_output_over_around_or_inside_an_input_is_refused() {
        let dir = tmp("check");
        let inputs = Inputs::new().with(dir.join("cap"), "the capture");
        for (out, relation) in [
            (dir.join("cap"), "is"),
            (dir.join("cap/../cap"), "is"),
            (dir.join("cap/images"), "lies inside"),
            (dir.join("cap/new"), "lies inside"),
            (dir.clone(), "holds"),
        ] {
            match inputs.check("--out", &out) {
                Err(Error::Refused(m)) => {
                    assert!(m.contains(&format!(": {relation} the capture")), "{m}");
                    assert!(m.contains(&out.display().to_string()), "{m}");
                    assert!(m.contains(&dir.join("cap").display().to_string()), "{m}");
                }
                other => panic!("{}: {other:?}", out.display()),
            }
        }
        // Siblings and names that share a prefix are fine.
        inputs.check("--out", &dir.join("cap-est")).unwrap();
        inputs.check("--out", &dir.join("capture")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_hard_link_to_an_input_is_the_input() {
        let dir = tmp("hard");
        std::fs::hard_link(dir.join("cap/images/a.png"), dir.join("copy.png")).unwrap();
        let inputs = Inputs::new().with(dir.join("cap/images/a.png"), "a photograph");
        assert!(matches!(check_file_output("--out", &dir.join("copy.png"), &inputs), Err(Error::Refused(_))));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_an_empty_folder_or_one_we_wrote_is_replaceable() {
        let dir = tmp("ours");
        let out = dir.join("out");
        check_replaceable("--out", &out).unwrap(); // not there
        std::fs::create_dir_all(&out).unwrap();
        check_replaceable("--out", &out).unwrap(); // empty
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = check_replaceable("--out", &out).unwrap_err().to_string();
        assert!(e.contains("did not make") && e.contains("notes.txt"), "{e}");
        std::fs::remove_file(out.join("notes.txt")).unwrap();
        std::fs::create_dir_all(out.join("figures")).unwrap();
        std::fs::write(out.join("figures/a.png"), "png").unwrap();
        write_manifest(&out).unwrap();
        check_replaceable("--out", &out).unwrap();
        std::fs::write(out.join("figures/mine.txt"), "mine").unwrap();
        let e = check_replaceable("--out", &out).unwrap_err().to_string();
        assert!(e.contains("figures/mine.txt"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_an_empty_file_or_one_we_wrote_is_replaced() {
        let dir = tmp("file");
        let f = dir.join("plan.json");
        let none = Inputs::new();
        check_file_output("--out", &f, &none).unwrap();
        std::fs::write(&f, "").unwrap();
        check_file_output("--out", &f, &none).unwrap();
        std::fs::write(&f, "my notes").unwrap();
        let e = check_file_output("--out", &f, &none).unwrap_err().to_string();
        assert!(e.contains("not a file gpu-reflect wrote") && e.contains("plan-2.json"), "{e}");
        std::fs::write(&f, "{\n  \"format\": \"gpu-reflect/plan@1\",\n  \"provenance\": {\n    \"tool\": \"gpu-reflect\"\n  }\n}")
            .unwrap();
        check_file_output("--out", &f, &none).unwrap();
        std::fs::write(&f, "# gpu-reflect mesh\nv 0 0 0\n").unwrap();
        check_file_output("--out", &f, &none).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
