//! Any bytes as a PLY, PCD or XYZ cloud for pile-eval: no panic, no allocation the bytes cannot
//! back, finite points only (see `pilepose_tools::fuzzing`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    pilepose_tools::fuzzing::exercise_cloud(data);
});
