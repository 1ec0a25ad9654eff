//! COLMAP text models: cameras.txt and images.txt.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    gpu_reflect::studies::fuzzing::colmap(data);
});
