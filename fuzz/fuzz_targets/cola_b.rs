//! Any payload, framed with the right length and checksum so the telegram decoder is reached: no panic, and what decodes round-trips. (See `driver_sick::fuzzing`.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_cola_b(data);
});
