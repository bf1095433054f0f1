//! Encoder datagram fields with a correct CRC: what decodes encodes to its own bytes. (See `driver_sick::fuzzing`.)
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    driver_sick::fuzzing::exercise_encoder_datagram(data);
});
