//! Terminal progress: a counter redrawn in place on a terminal, silent otherwise (logs and CI
//! output stay readable).

use std::io::{IsTerminal, Write};

/// A `done/total` counter on stderr, shown only when stderr is a terminal.
pub fn counter(label: &str) -> impl FnMut(usize, usize) + '_ {
    let tty = std::io::stderr().is_terminal();
    move |done, total| {
        if tty {
            eprint!("\r{label} {done}/{total}");
            if done == total {
                eprintln!();
            }
            let _ = std::io::stderr().flush();
        }
    }
}
