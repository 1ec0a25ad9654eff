//! Cooperative cancellation: Ctrl-C (SIGINT or SIGTERM) sets a flag that long loops check
//! between GPU submissions, so a run stops within one step and writes nothing that looks
//! finished. A second Ctrl-C exits at once.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicBool, Ordering};

static CANCELLED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once per process; later calls do nothing).
pub fn install_handler() {
    let _ = ctrlc::set_handler(|| {
        if CANCELLED.swap(true, Ordering::SeqCst) {
            eprintln!("interrupted again: exiting now");
            std::process::exit(130);
        }
        eprintln!("interrupted: stopping after the current step (Ctrl-C again to exit now)");
    });
}

/// Asks running work to stop (what the handler does; for embedding and tests).
pub fn request() {
    CANCELLED.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    CANCELLED.load(Ordering::SeqCst)
}

/// `Err(Error::Interrupted)` once a stop was asked for.
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}
