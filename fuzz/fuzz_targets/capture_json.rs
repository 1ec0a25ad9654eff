//! capture.json: any text must parse or give an error, never panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    gpu_reflect::studies::fuzzing::capture_json(data);
});
