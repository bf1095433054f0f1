//! Entry points shared by the fuzz targets (`driver-sick/fuzz/`) and the corpus replay in `cargo test`.
//!
//! Each checks an invariant, not only "no panic": these functions panic on purpose when an invariant
//! breaks, which is how a fuzzer or a test learns of it. Nothing else calls them.
#![allow(clippy::panic)]

use crate::compact::CompactTelegram;
use crate::frame::{Frame, FrameDecoder, Framing};
use crate::telegram::Telegram;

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

/// Decodes one frame; if it is a telegram, checks the encode → decode round trip.
pub fn exercise_frame(frame: &Frame) {
    match frame.framing {
        Framing::Compact => {
            let _ = CompactTelegram::decode(&frame.payload);
        }
        Framing::ColaA | Framing::ColaB => {
            if let Ok(t) = Telegram::decode(frame) {
                let payload = t.encode_payload();
                // CoLa A has no escaping: a string holding STX or ETX cannot be framed again, on any
                // device. Such telegrams are decoded (checked above) but not round-tripped.
                if t.dialect == crate::Dialect::A && payload.iter().any(|&b| b == 0x02 || b == 0x03)
                {
                    return;
                }
                let again = crate::frame::decode_all(&t.encode());
                let Some(Ok(f2)) = again.first() else {
                    panic!("re-encoded telegram does not frame: {t:?}")
                };
                let t2 = Telegram::decode(f2);
                // NaN floats never compare equal; compare their encodings instead.
                match t2 {
                    Ok(t2) => assert_eq!(t2.encode(), t.encode(), "round trip changed {t:?}"),
                    Err(e) => panic!("re-encoded telegram does not decode: {e} ({t:?})"),
                }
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
