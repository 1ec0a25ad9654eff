//! Result folders swapped in whole, and single files written beside their place first.

use crate::error::{Error, Result};
use crate::util::atomic::temp_name;
pub use crate::util::atomic::{write_atomic, write_atomic_with};
use crate::util::guard::{self, Inputs};
use std::path::{Path, PathBuf};

/// The error for an output place `path` that cannot be written, from the I/O error that said so.
fn unwritable(path: &Path) -> impl Fn(std::io::Error) -> Error + Copy + '_ {
    move |e| Error::invalid(path, format!("cannot be written here: {e}"))
}

/// Fails, naming `path`, where a file cannot be written there (its folder cannot be made, or a
/// file cannot be created in it): checked before the work whose result goes there. Folders it
/// made stay; nothing else is left.
pub fn check_writable(path: &Path) -> Result<()> {
    let unwritable = unwritable(path);
    if path.is_dir() {
        return Err(Error::invalid(path, "is a folder; give a file name"));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(unwritable)?;
    }
    let probe = temp_name(path);
    std::fs::write(&probe, b"").map_err(unwritable)?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A result folder being written: a staging folder beside `OUT` that replaces it whole when
/// everything is written, under a lock that keeps a second writer out.
///
/// - [`ResultDir::begin`] first refuses an output that is, holds or lies inside one of the
///   command's inputs, or an existing folder that gpu-reflect did not make ([`guard`]); then it
///   takes the lock `.OUT.lock` beside the folder (a second run refuses at
///   once, naming the process that holds it; the lock dies with its process, so a killed run's
///   lock is simply taken over), restores a folder a killed swap left as `OUT.previous`, and
///   makes the staging folder `.OUT.staging-PID` — so an output place that cannot be written
///   fails here, before any work.
/// - [`ResultDir::commit`] lists what was written in the staging folder ([`guard::MANIFEST`],
///   what lets a later run replace it), moves the old `OUT` to `OUT.previous`, the staging folder to `OUT`,
///   then removes `OUT.previous`. A failure, Ctrl-C or kill at any moment leaves the old complete
///   folder (as `OUT`, or as `OUT.previous` for the next run to restore) or the new one.
/// - Dropped without a commit, the staging folder is removed and `OUT` is untouched.
#[derive(Debug)]
pub struct ResultDir {
    out: PathBuf,
    stage: PathBuf,
    _lock: std::fs::File,
    committed: bool,
}

fn sibling(out: &Path, prefix: &str, suffix: &str) -> PathBuf {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    out.with_file_name(format!("{prefix}{name}{suffix}"))
}

/// `OUT.previous`: where the old folder waits while the new one moves in.
pub fn previous_of(out: &Path) -> PathBuf {
    sibling(out, "", ".previous")
}

impl ResultDir {
    /// Claims `out`, given as the value of `flag`, for writing a result made from `inputs` (see
    /// the type's documentation).
    pub fn begin(flag: &str, out: &Path, inputs: &Inputs) -> Result<ResultDir> {
        inputs.check(flag, out)?;
        guard::check_replaceable(flag, out)?;
        let out = if out.file_name().is_none() { out.join(".") } else { out.to_path_buf() };
        let out = std::path::absolute(&out).map_err(|e| Error::io(&out, e))?;
        if out.file_name().is_none() {
            return Err(Error::invalid(&out, "the output folder needs a name"));
        }
        if out.exists() && !out.is_dir() {
            return Err(Error::invalid(&out, "exists and is not a folder"));
        }
        let parent = out.parent().map(Path::to_path_buf).unwrap_or_default();
        // Errors name the folder the user asked for, not our lock or staging names beside it.
        let unwritable = unwritable(&out);
        std::fs::create_dir_all(&parent).map_err(unwritable)?;
        let lock_path = sibling(&out, ".", ".lock");
        let mut lock = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(unwritable)?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&lock_path).unwrap_or_default();
                let holder = holder.trim();
                return Err(Error::invalid(
                    &out,
                    format!(
                        "is being written by another gpu-reflect run{}; wait for it to finish or choose another --out",
                        if holder.is_empty() { String::new() } else { format!(" (process {holder})") }
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&lock_path, e)),
        }
        {
            use std::io::{Seek, Write};
            let _ = lock.set_len(0);
            let _ = lock.seek(std::io::SeekFrom::Start(0));
            let _ = write!(lock, "{}", std::process::id());
            let _ = lock.flush();
        }
        // Under the lock no other writer is alive: what a killed run left is ours to mend.
        let previous = previous_of(&out);
        if previous.is_dir() {
            if out.exists() {
                std::fs::remove_dir_all(&previous).map_err(|e| Error::io(&previous, e))?;
            } else {
                log::warn!("{}: restoring the result a killed run left mid-swap", out.display());
                std::fs::rename(&previous, &out).map_err(|e| Error::io(&out, e))?;
            }
        }
        let stale = sibling(&out, ".", ".staging-");
        let stale_name = stale.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if let Ok(entries) = std::fs::read_dir(&parent) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&stale_name) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let stage = sibling(&out, ".", &format!(".staging-{}", std::process::id()));
        std::fs::create_dir_all(&stage).map_err(unwritable)?;
        Ok(ResultDir { out, stage, _lock: lock, committed: false })
    }

    /// The staging folder: write everything here.
    pub fn path(&self) -> &Path {
        &self.stage
    }

    /// The folder the result will replace.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Swaps the staging folder in for `OUT`.
    pub fn commit(mut self) -> Result<()> {
        guard::write_manifest(&self.stage)?;
        let previous = previous_of(&self.out);
        if self.out.exists() {
            if previous.exists() {
                std::fs::remove_dir_all(&previous).map_err(|e| Error::io(&previous, e))?;
            }
            std::fs::rename(&self.out, &previous).map_err(|e| Error::io(&self.out, e))?;
        }
        if let Err(e) = std::fs::rename(&self.stage, &self.out) {
            // Put the old result back before reporting.
            let _ = std::fs::rename(&previous, &self.out);
            return Err(Error::io(&self.out, e));
        }
        self.committed = true;
        if previous.exists() {
            std::fs::remove_dir_all(&previous).map_err(|e| Error::io(&previous, e))?;
        }
        Ok(())
    }
}

impl Drop for ResultDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.stage);
        }
    }
}
