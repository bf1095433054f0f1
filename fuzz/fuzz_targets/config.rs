//! Any bytes as pileposed's TOML configuration: no panic, errors name the file and key paths, and a
//! configuration that loads round-trips (see `pilepose_config::fuzzing`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    pilepose_config::fuzzing::exercise_config(data);
});
