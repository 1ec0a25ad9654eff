//! OBJ meshes, with the atlas and BVH built from what parses.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    gpu_reflect::studies::fuzzing::obj(data);
});
