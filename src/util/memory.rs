//! Host memory: what the process holds now and at its peak (Linux `/proc/self/status`), and the
//! cap `--max-host-mib` sets, which the long stages check between their steps so that a run that
//! outgrows it stops with the figures instead of being killed by the system.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicU64, Ordering};

/// The cap in bytes (0: none).
static CAP: AtomicU64 = AtomicU64::new(0);

/// Sets the cap (`None`: none).
pub fn set_cap(bytes: Option<u64>) {
    CAP.store(bytes.unwrap_or(0), Ordering::Relaxed);
}

fn status_kb(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Resident host memory now, bytes (`None` where the system does not say).
pub fn resident_bytes() -> Option<u64> {
    status_kb("VmRSS:").map(|kb| kb * 1024)
}

/// Peak resident host memory of the process so far, bytes.
pub fn peak_bytes() -> Option<u64> {
    status_kb("VmHWM:").map(|kb| kb * 1024)
}

/// Fails when the process holds more than the cap, naming `stage` and what would need less.
pub fn check(stage: &str) -> Result<()> {
    let cap = CAP.load(Ordering::Relaxed);
    if cap == 0 {
        return Ok(());
    }
    match resident_bytes() {
        Some(held) if held > cap => Err(Error::Limits(format!(
            "host memory: {} MiB in use at {stage}, more than --max-host-mib {}: estimate fewer texels (capture.json \"texture\"), fewer lights (--lights plan) or fewer views, or on a machine with more memory",
            held >> 20,
            cap >> 20
        ))),
        _ => Ok(()),
    }
}

/// One line for `-v`: resident and peak host memory.
pub fn describe() -> String {
    let mib = |b: Option<u64>| b.map_or("?".to_string(), |b| format!("{}", b >> 20));
    format!("host {} MiB (peak {} MiB)", mib(resident_bytes()), mib(peak_bytes()))
}

/// Hands freed heap memory back to the system (glibc's `malloc_trim`): blocks under the mmap
/// threshold stay resident when freed, so a stage that frees many of them as it fills another
/// list would otherwise hold both.
pub fn give_back_freed() {
    #[cfg(all(unix, target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages of the allocator's own heaps.
    unsafe {
        libc::malloc_trim(0);
    }
}
