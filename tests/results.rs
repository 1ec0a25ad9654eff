//! Lose nothing: a result folder is replaced only by a complete result. Kill -9 at random moments
//! of the write phase, a disk that fills, a read-only output place.
//!
//! The disk tests mount small tmpfs file systems, so they need root (CI runs as root). Elsewhere
//! they say SKIPPED; with `CI` set, not being able to mount fails them.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("results-{name}"));
    let _ = Command::new("umount").arg(d.join("mnt")).output();
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small capture (five shots of the glossy fold), made once.
fn capture() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let d = temp_dir("capture");
        common::write_small_fold(&d);
        d
    })
}

fn estimate_args(out: &Path) -> Vec<String> {
    [
        "estimate",
        capture().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--method",
        "radiosity",
        "--lights",
        "all",
    ]
    .map(String::from)
    .to_vec()
}

fn run(args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(args).output().unwrap()
}

/// Whether `dir` holds a complete estimate: a complete report whose checksums match its maps.
fn complete(dir: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(dir.join("report.json")).map_err(|e| format!("no report: {e}"))?;
    let report: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("report unreadable: {e}"))?;
    if report["complete"] != true {
        return Err("report not complete".into());
    }
    for name in gpu_reflect::inverse::estimate::MAP_FILES {
        let bytes = std::fs::read(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
        let want = report["files"][name].as_str().ok_or(format!("report lists no checksum of {name}"))?;
        let got = format!("crc32:{:08x}", crc32fast::hash(&bytes));
        if got != want {
            return Err(format!("{name}: checksum {got}, report says {want}"));
        }
    }
    Ok(())
}

/// The result at `out` after a kill: `out` complete, or — killed between the two renames of the
/// swap — `out` absent and `out.previous` complete (the next run restores it).
fn old_or_new(out: &Path) -> Result<(), String> {
    if out.exists() {
        complete(out)
    } else {
        complete(&gpu_reflect::util::fsutil::previous_of(out))
            .map_err(|e| format!("no {}, and its previous: {e}", out.display()))
    }
}

#[test]
fn kill_9_at_20_moments_of_the_write_phase_leaves_the_old_or_the_new_result() {
    let d = temp_dir("kill");
    let out = d.join("out");
    let first = run(&estimate_args(&out));
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    complete(&out).unwrap();
    // One run that reports when it starts writing, to time the write phase.
    let start = |args: &[String]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
            .args(args)
            .arg("-v")
            .env("RUST_LOG", "gpu_reflect=info")
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        loop {
            match lines.next() {
                Some(Ok(l)) if l.contains("writing the results") => break,
                Some(_) => {}
                None => panic!("the estimate ended before writing"),
            }
        }
        std::thread::spawn(move || for _ in lines {});
        (child, Instant::now())
    };
    let (mut child, t) = start(&estimate_args(&out));
    assert!(child.wait().unwrap().success());
    let write_phase = t.elapsed();
    complete(&out).unwrap();
    // 20 kills spread over the write phase (and a little past it), at pseudo-random offsets.
    let mut state = 0x9E3779B97F4A7C15u64;
    let mut moments = Vec::new();
    for k in 0..20 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let frac = (k as f64 + (state % 1000) as f64 / 1000.0) / 20.0 * 1.1;
        let at = write_phase.mul_f64(frac);
        let (mut child, t0) = start(&estimate_args(&out));
        let wait = at.saturating_sub(t0.elapsed());
        std::thread::sleep(wait);
        let _ = child.kill();
        let status = child.wait().unwrap();
        moments.push((at, status.success()));
        if let Err(e) = old_or_new(&out) {
            panic!("killed {at:?} into the write phase ({write_phase:?}): {e}");
        }
    }
    eprintln!("write phase {write_phase:?}; kills at {moments:?}");
    // The next run mends whatever the kills left and writes a complete result.
    let last = run(&estimate_args(&out));
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));
    complete(&out).unwrap();
    assert!(!gpu_reflect::util::fsutil::previous_of(&out).exists());
}

/// A tmpfs mounted at `dir`, unmounted on drop.
struct Tmpfs(PathBuf);

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).output();
    }
}

fn mount_tmpfs(dir: &Path, options: &str) -> Option<Tmpfs> {
    std::fs::create_dir_all(dir).unwrap();
    let o = Command::new("mount").args(["-t", "tmpfs", "-o", options, "tmpfs"]).arg(dir).output();
    match o {
        Ok(o) if o.status.success() => Some(Tmpfs(dir.to_path_buf())),
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
                Err(e) => e.to_string(),
            };
            assert!(std::env::var_os("CI").is_none(), "cannot mount a tmpfs in CI (root is needed): {why}");
            eprintln!("SKIPPED: cannot mount a tmpfs ({why}); run as root to test a full disk");
            None
        }
    }
}

#[test]
fn a_full_disk_gives_a_clear_error_and_keeps_the_previous_result() {
    let d = temp_dir("full");
    let Some(_fs) = mount_tmpfs(&d.join("mnt"), "size=2m") else { return };
    let out = d.join("mnt/out");
    let first = run(&estimate_args(&out));
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    complete(&out).unwrap();
    let used: u64 = walk_size(&out);
    // Fill the disk so that a second result no longer fits beside the first.
    let filler = d.join("mnt/filler");
    let free = 2 * 1024 * 1024 - used;
    std::fs::write(&filler, vec![0u8; (free - used / 3) as usize]).ok();
    let o = run(&estimate_args(&out));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "expected a clean failure: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.to_lowercase().contains("no space left"), "the error does not say the disk is full: {e}");
    assert!(e.contains(d.join("mnt").to_str().unwrap()), "the error names no path on the full disk: {e}");
    complete(&out).expect("the previous result is intact");
    let leftovers: Vec<_> =
        std::fs::read_dir(d.join("mnt")).unwrap().flatten().map(|e| e.file_name()).collect();
    assert!(
        leftovers.iter().all(|n| !n.to_string_lossy().contains("staging")),
        "a failed run left its staging folder: {leftovers:?}"
    );
}

fn walk_size(dir: &Path) -> u64 {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| if e.path().is_dir() { walk_size(&e.path()) } else { e.metadata().unwrap().len() })
        .sum()
}

#[test]
fn a_read_only_output_place_is_refused_before_any_gpu_work() {
    let d = temp_dir("ro");
    let mnt = d.join("mnt");
    let Some(_fs) = mount_tmpfs(&mnt, "size=1m") else { return };
    std::fs::create_dir_all(mnt.join("out")).unwrap();
    let remount = Command::new("mount").args(["-o", "remount,ro"]).arg(&mnt).status().unwrap();
    assert!(remount.success(), "cannot remount read-only");
    let t = Instant::now();
    let o = run(&estimate_args(&mnt.join("out")));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("Read-only file system") && e.contains(mnt.to_str().unwrap()), "{e}");
    assert!(
        !e.contains("tracing visibility") && !e.contains("Method"),
        "GPU work started before the refusal: {e}"
    );
    assert!(t.elapsed() < Duration::from_secs(10));
}

/// `--max-device-mib` makes lavapipe behave like a small GPU: under a cap that the run can meet
/// by tracing in smaller chunks and keeping no photon maps, it warns and finishes; under one it
/// cannot meet, it stops with the figures. Never a wgpu panic or validation error.
#[test]
fn a_device_memory_cap_falls_back_or_stops_with_the_figures() {
    let d = temp_dir("cap");
    let args = |out: &Path, mib: &str| -> Vec<String> {
        let mut a = estimate_args(out);
        a[5] = "photon".into();
        a.extend(
            ["--parts", "4", "--iterations", "2", "--photons", "20000", "--max-device-mib", mib]
                .map(String::from),
        );
        a
    };
    let out = d.join("fits");
    let o = run(&args(&out, "4"));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("device-memory cap 4 MiB: photon maps are traced in chunks of"),
        "no fallback warning: {e}"
    );
    assert!(e.contains("kept photon maps are limited to"), "no fallback warning: {e}");
    complete(&out).unwrap();
    let out = d.join("too-small");
    let o = run(&args(&out, "1"));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("beyond the device-memory cap of 1.0 MiB") && e.contains("MiB already in use"), "{e}");
    assert!(!e.contains("panicked") && !e.contains("Validation"), "{e}");
    assert!(!out.exists(), "a stopped run left {}", out.display());
}
