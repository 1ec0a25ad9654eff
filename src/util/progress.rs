//! Terminal progress: bars on stderr that draw only when stderr is a terminal (logs and CI output
//! stay readable) and not at all under `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// Silences every progress bar and line (`--quiet`).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::SeqCst);
}

/// Whether `--quiet` is in force.
pub fn quiet() -> bool {
    QUIET.load(Ordering::SeqCst)
}

/// A bar of `total` steps labelled `label` (hidden under `--quiet` or without a terminal).
pub fn bar(label: &str, total: usize) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
    if quiet() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({elapsed}, ETA {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    bar
}

/// A bar for `done/total` steps labelled `label`; returns the callback the long stages take.
pub fn counter(label: &str) -> impl FnMut(usize, usize) {
    let bar = bar(label, 0);
    move |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if done >= total {
            bar.finish_and_clear();
        }
    }
}

/// A stage line (`estimate`'s progress): printed to stderr unless `--quiet`.
pub fn line(text: &str) {
    if !quiet() {
        eprintln!("{text}");
    }
}
