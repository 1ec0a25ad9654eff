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
    assert!(replay("capture_json", gpu_reflect::studies::fuzzing::capture_json) > 0);
}

#[test]
fn obj_inputs_never_panic() {
    assert!(replay("obj", gpu_reflect::studies::fuzzing::obj) > 0);
}

#[test]
fn image_inputs_never_panic() {
    assert!(replay("image", gpu_reflect::studies::fuzzing::image) > 0);
}

#[test]
fn ply_inputs_never_panic() {
    assert!(replay("ply", gpu_reflect::studies::fuzzing::ply) > 0);
}

#[test]
fn colmap_inputs_never_panic() {
    assert!(replay("colmap", gpu_reflect::studies::fuzzing::colmap) > 0);
}

/// Each seed of every reader, mutated 300 times (bytes flipped, inserted, dropped; truncated),
/// deterministically: a short fuzz run in every test run.
#[test]
fn mutated_seeds_never_panic() {
    type Reader = fn(&[u8]);
    let readers: [(&str, Reader); 5] = [
        ("capture_json", gpu_reflect::studies::fuzzing::capture_json),
        ("obj", gpu_reflect::studies::fuzzing::obj),
        ("image", gpu_reflect::studies::fuzzing::image),
        ("ply", gpu_reflect::studies::fuzzing::ply),
        ("colmap", gpu_reflect::studies::fuzzing::colmap),
    ];
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for (dir, reader) in readers {
        let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(dir);
        for e in std::fs::read_dir(&d).unwrap() {
            let seed = std::fs::read(e.unwrap().path()).unwrap();
            for _ in 0..300 {
                let mut m = seed.clone();
                for _ in 0..1 + next() % 4 {
                    let at = (next() as usize) % m.len().max(1);
                    match next() % 4 {
                        0 if !m.is_empty() => m[at] ^= 1 << (next() % 8),
                        1 => m.insert(at.min(m.len()), next() as u8),
                        2 if !m.is_empty() => {
                            m.remove(at);
                        }
                        _ => m.truncate(at),
                    }
                }
                let r = std::panic::catch_unwind(|| reader(&m));
                assert!(
                    r.is_ok(),
                    "{dir}: a mutated seed panics the reader: {:?}",
                    String::from_utf8_lossy(&m)
                );
            }
        }
    }
}
