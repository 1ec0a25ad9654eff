//! Shot images: the first byte picks EXR or PNG, the rest is the file.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    gpu_reflect::studies::fuzzing::image(data);
});
