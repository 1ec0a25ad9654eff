//! Replays the fuzzers' seeds and every input they ever crashed on (`tests/fuzz-regressions/`,
//! `fuzz/corpus/`) through the readers: each must end in a value or an error, never a panic.

use std::path::Path;

fn replay(dir: &str, reader: fn(&[u8])) -> usize {
    let mut n = 0;
    for base in ["tests/fuzz-regressions", "fuzz/corpus"] {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join(base).join(dir);
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries {
            let path = e.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            let r = std::panic::catch_unwind(|| reader(&bytes));
            assert!(r.is_ok(), "{} panics the reader", path.display());
            n += 1;
        }
    }
    n
}

#[test]
fn capture_json_inputs_never_panic() {
    assert!(replay("capture_json", gpu_reflect::fuzzing::capture_json) > 0);
}

#[test]
fn obj_inputs_never_panic() {
    assert!(replay("obj", gpu_reflect::fuzzing::obj) > 0);
}

#[test]
fn image_inputs_never_panic() {
    assert!(replay("image", gpu_reflect::fuzzing::image) > 0);
}
