//! Any bytes, fed in chunks the input chooses: the decoder must not panic, chunking must not change the
//! frames, and every telegram that decodes must round-trip (see `driver_sick::fuzzing`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_stream(data);
});
