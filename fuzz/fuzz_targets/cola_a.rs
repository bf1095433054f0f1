//! Any text between STX and ETX: the telegram decoder must not panic, and what decodes round-trips. (See `driver_sick::fuzzing`.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_cola_a(data);
});
