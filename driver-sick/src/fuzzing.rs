//! Entry points shared by the fuzz targets (`driver-sick/fuzz/`) and the corpus replay in `cargo test`.
//!
//! Each checks an invariant, not only "no panic": these functions panic on purpose when an invariant
//! breaks, which is how a fuzzer or a test learns of it. Nothing else calls them.
#![allow(clippy::panic, clippy::expect_used)]

use crate::compact::CompactTelegram;
use crate::compact_imu::{COMPACT_IMU_LEN, CompactMessage};
use crate::encoder_datagram::{ENCODER_DATAGRAM_LEN, EncoderDatagram};
use crate::frame::{Frame, FrameDecoder, Framing, decode_all, encode_cola_a, encode_cola_b};
use crate::telegram::Telegram;

/// CoLa B: `data` becomes the payload of a frame with the right length and checksum, so every
/// input reaches the telegram decoder (a mutated checksum would stop almost all of them at the
/// framing). The frame must come out whole and the telegram, if it decodes, round-trips.
pub fn exercise_cola_b(data: &[u8]) {
    if data.len() < 3 || data.len() > 1 << 16 {
        return;
    }
    let wire = encode_cola_b(data);
    exercise_whole_frame(&wire, Framing::ColaB, data);
}

/// CoLa A: `data` without STX and ETX becomes the text between them.
pub fn exercise_cola_a(data: &[u8]) {
    let payload: Vec<u8> = data
        .iter()
        .copied()
        .filter(|&b| b != 0x02 && b != 0x03)
        .collect();
    if payload.len() < 3 || payload.len() > 1 << 16 {
        return;
    }
    let wire = encode_cola_a(&payload);
    exercise_whole_frame(&wire, Framing::ColaA, &payload);
}

fn exercise_whole_frame(wire: &[u8], framing: Framing, payload: &[u8]) {
    let items = decode_all(wire);
    // A payload that does not begin with a command type is not a frame; anything that does is
    // one whole frame (its own bytes may not be split or glued).
    let frames: Vec<&Frame> = items.iter().filter_map(|i| i.as_ref().ok()).collect();
    if let [frame] = frames.as_slice()
        && frame.offset == 0
        && frame.wire_len == wire.len()
    {
        assert_eq!(frame.framing, framing);
        assert_eq!(frame.payload, payload);
        exercise_frame(frame);
    }
}

/// Compact: `data` gets the magic and a correct CRC-32, so the module walk (or, with command id
/// 2, the IMU fields) is what is tested. A scan that decodes encodes, and one round later encodes
/// the same again; an IMU telegram (every 64 bytes with the magic, id 2 and their CRC is one)
/// decodes and encodes to exactly its bytes.
pub fn exercise_compact(data: &[u8]) {
    if data.len() < 36 || data.len() > 1 << 20 {
        return;
    }
    let mut b = data.to_vec();
    b[..4].copy_from_slice(&[2, 2, 2, 2]);
    let imu = b[4..8] == [2, 0, 0, 0];
    if imu {
        b.resize(COMPACT_IMU_LEN, 0);
    }
    let n = b.len() - 4;
    let crc = crc32fast::hash(&b[..n]);
    b[n..].copy_from_slice(&crc.to_le_bytes());
    match CompactMessage::decode(&b) {
        Ok(CompactMessage::Imu(i)) => {
            assert_eq!(i.encode(), b, "an IMU telegram does not round-trip")
        }
        Ok(CompactMessage::Scan(t)) => {
            let Ok(once) = t.encode() else {
                panic!("a decoded compact telegram does not encode: {t:?}")
            };
            let again = CompactTelegram::decode(&once).expect("its own encoding decodes");
            assert_eq!(
                again.encode().expect("encodes"),
                once,
                "encoding is not stable"
            );
        }
        Err(e) => assert!(
            !imu,
            "a whole IMU telegram with its CRC does not decode: {e}"
        ),
    }
}

/// Encoder datagrams: 20 bytes of fields get a correct CRC (and half the time the magic and
/// version), and a datagram that decodes encodes to exactly its bytes.
pub fn exercise_encoder_datagram(data: &[u8]) {
    if data.len() < 20 {
        let _ = EncoderDatagram::decode(data);
        return;
    }
    let mut b = [0u8; ENCODER_DATAGRAM_LEN];
    b[..20].copy_from_slice(&data[..20]);
    if data.len().is_multiple_of(2) {
        b[..5].copy_from_slice(b"TENC\x01");
    }
    let crc = crc32fast::hash(&b[..20]);
    b[20..].copy_from_slice(&crc.to_be_bytes());
    if let Ok(d) = EncoderDatagram::decode(&b) {
        assert_eq!(d.encode(), b, "an encoder datagram does not round-trip");
    }
}

/// Feeds `data` to a decoder in chunks chosen by the data itself, decodes every frame, and checks:
/// - the same frames come out as when it is fed whole (chunking never changes the result);
/// - every telegram that decodes re-encodes and decodes to itself.
pub fn exercise_stream(data: &[u8]) {
    let whole = frames_of(data, &[data.len().max(1)]);
    let split = data.first().map(|&b| usize::from(b % 17) + 1).unwrap_or(1);
    let chunked = frames_of(data, &[split, 1, 3]);
    assert_eq!(whole, chunked, "chunking changed the decoded frames");
    for frame in &whole {
        exercise_frame(frame);
    }
}

/// Decodes one frame; if it is a telegram, checks the encode → decode round trip: its payload
/// decodes to a telegram that encodes the same, and, where nothing in it can look like a frame
/// start, the framed bytes come back as exactly one frame. (A payload may spell a CoLa B header
/// that runs past its own end; the decoder's safety check then refuses the frame, by design, so
/// such re-encodings are checked at the payload level only.)
pub fn exercise_frame(frame: &Frame) {
    match frame.framing {
        Framing::Compact => {
            let _ = CompactMessage::decode(&frame.payload);
        }
        Framing::ColaA | Framing::ColaB => {
            let Ok(t) = Telegram::decode(frame) else {
                return;
            };
            let payload = t.encode_payload();
            // CoLa A has no escaping: a string holding STX or ETX cannot be framed again, on any
            // device. Such telegrams are decoded (checked above) but not round-tripped.
            if t.dialect == crate::Dialect::A && payload.iter().any(|&b| b == 0x02 || b == 0x03) {
                return;
            }
            let again = Frame {
                framing: frame.framing,
                offset: 0,
                wire_len: payload.len(),
                payload: payload.clone(),
            };
            match Telegram::decode(&again) {
                // NaN floats never compare equal; compare their encodings instead.
                Ok(t2) => assert_eq!(t2.encode(), t.encode(), "round trip changed {t:?}"),
                Err(e) => panic!("a re-encoded telegram does not decode: {e} ({t:?})"),
            }
            if !payload.contains(&0x02) {
                let framed = decode_all(&t.encode());
                let frames: Vec<&Frame> = framed.iter().filter_map(|f| f.as_ref().ok()).collect();
                assert!(
                    frames.len() == 1 && frames[0].payload == payload,
                    "a re-encoded telegram does not frame: {t:?}"
                );
            }
        }
    }
}

fn frames_of(data: &[u8], chunks: &[usize]) -> Vec<Frame> {
    let mut d = FrameDecoder::new();
    let mut out = Vec::new();
    let mut at = 0;
    let mut k = 0;
    while at < data.len() {
        let n = chunks[k % chunks.len()].min(data.len() - at);
        d.push(&data[at..at + n]);
        at += n;
        k += 1;
        while let Some(item) = d.next_frame() {
            if let Ok(f) = item {
                out.push(f);
            }
        }
    }
    d.finish();
    while let Some(item) = d.next_frame() {
        if let Ok(f) = item {
            out.push(f);
        }
    }
    out
}
