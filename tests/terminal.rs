//! A good run says nothing that reads like an error.

use std::process::Command;

/// On a headless machine Mesa's device-select layer used to make libwayland print
/// "error: XDG_RUNTIME_DIR is invalid …" twice per command; no line of a good run starts with
/// "error:".
#[test]
fn a_headless_run_prints_no_error_lines() {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .arg("info")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY")
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let bad: Vec<&str> = err.lines().filter(|l| l.trim_start().starts_with("error")).collect();
    assert!(bad.is_empty(), "a good run printed {bad:?}");
}

/// `estimate … FLAG VALUE` refused on the command line (exit 2) as a bad value of FLAG: its
/// message.
fn refused(flag: &str, value: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["estimate", "no-such-capture", "--out", "no-such-out", flag, value])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("invalid value '{value}' for '{flag}")), "{flag} {value}: {err}");
    err
}

/// A bad value names its flag: a negative number is read as the flag's value (and refused as
/// such), not as an unknown argument.
#[test]
fn a_bad_number_names_its_flag() {
    for (flag, value) in [("--iterations", "-3"), ("--photons", "-5"), ("--stop-window", "x")] {
        refused(flag, value);
    }
}

/// Values out of their range are refused before any work, naming the flag and the range.
#[test]
fn an_out_of_range_value_names_its_flag_and_range() {
    for (flag, value, range) in [
        ("--retrace-ess", "2", "between 0 and 1"),
        ("--min-weight", "0", "at most 1"),
        ("--min-weight", "1.5", "at most 1"),
        ("--iterations", "0", "1 or more"),
        ("--parts", "0", "not in 1.."),
    ] {
        let err = refused(flag, value);
        assert!(err.contains(range), "{flag} {value}: {err}");
    }
}
