//! Any bytes with the compact magic and a correct CRC-32: the module walk must not panic or over-allocate, and what decodes encodes stably. (See `driver_sick::fuzzing`.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_compact(data);
});
