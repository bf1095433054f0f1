//! Property tests on real telegrams: random bytes, truncations, bit flips and garbage never panic, and
//! every frame the damage did not touch is still decoded, in order.

use driver_sick::fuzzing::exercise_stream;
use driver_sick::{FrameDecoder, Telegram};
use pilepose_tests::recording;
use pilepose_tools::capture;
use proptest::prelude::*;
use std::sync::OnceLock;

/// Real frames (wire bytes) from an LMS511 dialog (CoLa B) and the synthetic CoLa A stream.
fn real_frames() -> &'static [Vec<u8>] {
    static FRAMES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let mut out = Vec::new();
        for name in [
            "sick_scan_xd__20210302_lms511.pcapng.json",
            "SYNTHETIC_lms111_encoder_colaa.stream",
        ] {
            let Some(p) = recording(name) else {
                return Vec::new();
            };
            let (_, cap) = capture::read(&std::fs::read(p).expect("read"));
            let bytes: Vec<u8> = cap.segments.iter().flat_map(|s| s.bytes.clone()).collect();
            let frames = driver_sick::frame::decode_all(&bytes);
            out.extend(frames.into_iter().filter_map(Result::ok).map(|f| {
                let (start, end) = (f.offset as usize, f.offset as usize + f.wire_len);
                bytes[start..end].to_vec()
            }));
        }
        assert!(
            out.len() > 250,
            "expected the LMS511 dialog and 5 CoLa A scans, got {} frames",
            out.len()
        );
        out
    })
}

#[derive(Debug, Clone)]
enum Damage {
    None,
    FlipPayloadByte(usize, u8),
    Truncate(usize),
    GarbageAfter(Vec<u8>),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => Just(Damage::None),
        2 => (any::<usize>(), 1u8..=255).prop_map(|(i, x)| Damage::FlipPayloadByte(i, x)),
        1 => any::<usize>().prop_map(Damage::Truncate),
        1 => proptest::collection::vec(any::<u8>(), 1..40).prop_map(Damage::GarbageAfter),
    ]
}

fn decode_payloads(stream: &[u8], chunk: usize) -> Vec<Vec<u8>> {
    let mut d = FrameDecoder::new();
    let mut out = Vec::new();
    for c in stream.chunks(chunk.max(1)) {
        d.push(c);
        while let Some(item) = d.next_frame() {
            if let Ok(f) = item {
                let _ = Telegram::decode(&f); // must not panic, may fail on damaged CoLa A
                out.push(f.payload);
            }
        }
    }
    d.finish();
    while let Some(item) = d.next_frame() {
        if let Ok(f) = item {
            out.push(f.payload);
        }
    }
    out
}

fn payload_of(wire: &[u8]) -> Vec<u8> {
    if wire.starts_with(&[2, 2, 2, 2]) {
        wire[8..wire.len() - 1].to_vec()
    } else {
        wire[1..wire.len() - 1].to_vec()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn untouched_frames_survive_damage(
        picks in proptest::collection::vec((any::<prop::sample::Index>(), damage()), 2..24),
        chunk in 1usize..4000,
    ) {
        let frames = real_frames();
        if frames.is_empty() {
            return Ok(());
        }
        let mut stream = Vec::new();
        let mut expected = Vec::new();
        for (idx, dmg) in &picks {
            let f = &frames[idx.index(frames.len())];
            let binary = f.starts_with(&[2, 2, 2, 2]);
            match dmg {
                Damage::None => {
                    stream.extend_from_slice(f);
                    expected.push(payload_of(f));
                }
                Damage::FlipPayloadByte(i, x) => {
                    let mut g = f.clone();
                    let (lo, hi) = if binary { (8, g.len() - 1) } else { (1, g.len() - 1) };
                    let at = lo + i % (hi - lo);
                    g[at] ^= x;
                    stream.extend_from_slice(&g);
                    // CoLa A has no checksum: a flipped byte may still frame (as another telegram).
                    let _ = binary;
                }
                Damage::Truncate(i) => {
                    stream.extend_from_slice(&f[..1 + i % (f.len() - 1)]);
                }
                Damage::GarbageAfter(g) => {
                    stream.extend_from_slice(f);
                    expected.push(payload_of(f));
                    // Garbage without STX, as a line glitch gives; an STX in it could start a frame.
                    stream.extend(g.iter().map(|&b| if b == 2 { 0x20 } else { b }));
                }
            }
        }
        let got = decode_payloads(&stream, chunk);
        // Every expected frame appears, in order (damaged CoLa A frames may add extra ones).
        let mut it = got.iter();
        for e in &expected {
            prop_assert!(it.any(|g| g == e), "an untouched frame was lost");
        }
    }

    #[test]
    fn random_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..2048)) {
        exercise_stream(&data);
    }

    #[test]
    fn bit_flips_of_real_frames_never_panic(idx in any::<prop::sample::Index>(), flips in proptest::collection::vec((any::<usize>(), 0u8..8), 1..8)) {
        let frames = real_frames();
        if frames.is_empty() {
            return Ok(());
        }
        let mut f = frames[idx.index(frames.len())].clone();
        for (i, bit) in flips {
            let n = f.len();
            f[i % n] ^= 1 << bit;
        }
        exercise_stream(&f);
    }
}
