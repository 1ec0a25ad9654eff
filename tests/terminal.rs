//! A good run says nothing that reads like an error.

mod common;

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
        ("--photons", "0", "use 1 to"),
        ("--lights", "1,x", "not a light index"),
    ] {
        let err = refused(flag, value);
        assert!(err.contains(range), "{flag} {value}: {err}");
    }
}

/// `synth --lights` renders only those lights' shots, and a light outside the rig is refused
/// with the rig's range, leaving no output folder behind.
#[test]
fn synth_renders_only_the_lights_asked_for() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("synth-lights");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let synth = |out: &str, lights: &str| {
        Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
            .args([
                "-q",
                "synth",
                "fold-glossy",
                "--size",
                "8",
                "--image",
                "8",
                "--spp",
                "1",
                "--lights",
                lights,
            ])
            .arg("--out")
            .arg(dir.join(out))
            .output()
            .unwrap()
    };
    let o = synth("two", "0,61");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("two/capture.json")).unwrap()).unwrap();
    let shots: Vec<(String, u64)> = desc["shots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| (s["camera"].as_str().unwrap().to_string(), s["light"].as_u64().unwrap()))
        .collect();
    assert_eq!(shots, [("mid".to_string(), 0), ("a".to_string(), 61)]);
    assert_eq!(desc["lights"].as_array().unwrap().len(), 180, "every light of the rig stays");
    let images = std::fs::read_dir(dir.join("two/images")).unwrap().count();
    assert_eq!(images, 2, "only the two shots are rendered");
    let o = synth("bad", "0,180");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("180 is not in the fold-glossy rig (its lights are 0 to 179)"), "{err}");
    assert!(!dir.join("bad").exists(), "a refused run leaves no folder");
}

/// A bad value of a command's argument is a bad command line too: exit 2, naming it.
#[test]
fn an_unknown_scene_is_a_bad_command_line() {
    for args in [&["synth", "no-such-scene", "--out", "x"][..], &["bench", "--scene", "no-such-scene"]] {
        let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("'no-such-scene'") && err.contains("fold-glossy"), "{args:?}: {err}");
    }
}

/// Output into a closed pipe (`gpu-reflect completions bash | head -1`) is an error message
/// naming standard output and exit 1 (or success, where the script fit in the pipe before it
/// closed), never a panic.
#[test]
fn a_closed_pipe_is_an_error_not_a_panic() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["completions", "bash"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the program writes its first line.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked") && o.status.code() != Some(101), "{:?}: {err}", o.status);
    match o.status.code() {
        Some(0) => {}
        Some(1) => assert!(err.contains("error: standard output: "), "{err}"),
        other => panic!("{other:?}: {err}"),
    }
}

/// Standard output on a full device (`> /dev/full`) is an error message and exit 1, never a
/// panic, for every command that prints.
#[cfg(target_os = "linux")]
#[test]
fn a_full_device_is_an_error_not_a_panic() {
    let dir = common::fresh_dir("terminal-full");
    for args in [&["completions", "bash"][..], &["--version"], &["info"], &["synth", "fold-glossy", "--out"]]
    {
        let mut args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        if args.last().map(String::as_str) == Some("--out") {
            args.extend([
                "x".into(),
                "--size".into(),
                "8".into(),
                "--image".into(),
                "8".into(),
                "--spp".into(),
                "1".into(),
            ]);
            args.extend(["--lights".into(), "0".into()]);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
            .current_dir(std::fs::create_dir_all(&dir).map(|()| &dir).unwrap())
            .args(&args)
            .stdout(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if args[0] == "--version" {
            // clap prints the version itself and ends the process: no panic is all it promises.
            assert!(!err.contains("panicked"), "{args:?}: {err}");
            continue;
        }
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("error: standard output: No space left on device"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// An output place that cannot be written fails at once, naming the user's path (not a lock or
/// staging name beside it).
#[test]
fn an_unwritable_output_names_the_users_path() {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["demo", "--quick", "--out", "/proc/gpu-reflect-no/out"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("/proc/gpu-reflect-no/out: cannot be written here"), "{err}");
    assert!(!err.contains(".lock") && !err.contains("staging"), "{err}");
}

/// Help that reads: required arguments shown as required, one example per line.
#[test]
fn help_shows_what_is_required_and_one_example_per_line() {
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect")).args(["export", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    let usage = help.lines().find(|l| l.starts_with("Usage:")).expect("a usage line");
    assert!(usage.contains("<CAPTURE>") && !usage.contains("[CAPTURE]"), "{usage}");
    assert!(usage.contains("--gltf") && usage.contains("--mitsuba") && usage.contains("--pbr"), "{usage}");
    assert!(help.lines().all(|l| l.matches("Example").count() <= 1), "{help}");
    assert_eq!(help.matches("Example").count(), 3, "{help}");
}

/// `--max-host-mib` below what a run holds stops it between its stages with the figures and the
/// flag named (exit 1), and leaves no result folder looking complete.
#[test]
fn a_run_over_the_host_memory_cap_stops_with_the_figures() {
    let dir = std::env::temp_dir().join(format!("gpu-reflect-host-cap-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let capture = dir.join("capture");
    gpu_reflect::truth::synth::write_capture(
        "fold-glossy",
        &capture,
        &gpu_reflect::truth::synth::SynthOptions {
            size: 16,
            image: 24,
            spp: 4,
            lights: Some(vec![0, 7, 60]),
            ..Default::default()
        },
        |_, _| {},
    )
    .unwrap();
    let out = dir.join("estimate");
    let o = Command::new(env!("CARGO_BIN_EXE_gpu-reflect"))
        .args(["--max-host-mib", "1", "estimate"])
        .arg(&capture)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("--max-host-mib 1") && err.contains("MiB in use at"), "{err}");
    assert!(!out.join("report.json").exists(), "a stopped run left a report");
    let _ = std::fs::remove_dir_all(&dir);
}
