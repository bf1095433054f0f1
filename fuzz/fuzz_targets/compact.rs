//! Any bytes with the compact magic and a correct CRC-32: the module walk must not panic or over-allocate, what decodes encodes stably, and an IMU telegram (command id 2) round-trips exactly. (See `driver_sick::fuzzing`.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_compact(data);
});
