//! Replays the fuzz seed corpus through the fuzz target's entry point, so CI checks it on stable.

#[test]
fn seed_corpus_passes_the_fuzz_invariants() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/stream");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("corpus folder") {
        let data = std::fs::read(entry.expect("entry").path()).expect("read seed");
        driver_sick::fuzzing::exercise_stream(&data);
        n += 1;
    }
    assert!(n >= 4, "the corpus has {n} seeds");
}

#[test]
fn seeds_decode_to_the_telegrams_they_were_written_as() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/stream");
    let scan = std::fs::read(dir.join("cola_a_scan")).expect("seed");
    let frames = driver_sick::frame::decode_all(&scan);
    let t = driver_sick::Telegram::decode(frames[0].as_ref().expect("frame")).expect("telegram");
    let s = t.scan().expect("a scan");
    assert_eq!(s.encoders[0].position, 0x12340);
    assert_eq!(s.channels_16bit[0].values, [0x5D, 0x50, 0x56]);
    let login = std::fs::read(dir.join("cola_b_login_sfa")).expect("seed");
    let items = driver_sick::frame::decode_all(&login);
    assert_eq!(items.iter().filter(|i| i.is_ok()).count(), 2, "{items:?}");
}
