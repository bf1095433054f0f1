//! `--replay FILE`: the scans of any capture telegram-dump reads, with their capture times.

use crate::capture;
use driver_sick::{FrameDecoder, ScanData, ScanOrder, ScanTracker, Telegram};

/// The scans of a capture in order (duplicates dropped), each with its capture time if the format has
/// one. Errors name the file.
pub fn load(path: &str) -> Result<Vec<(Option<f64>, ScanData)>, String> {
    let data = std::fs::read(path).map_err(|e| format!("cannot read {path}: {e}"))?;
    let (_, cap) = capture::read(&data);
    let mut out = Vec::new();
    let mut decoders: Vec<FrameDecoder> = cap.flows.iter().map(|_| FrameDecoder::new()).collect();
    let mut tracker = ScanTracker::new();
    for seg in &cap.segments {
        let Some(d) = decoders.get_mut(seg.flow) else {
            continue;
        };
        d.push(&seg.bytes);
        while let Some(item) = d.next_frame() {
            let Ok(frame) = item else { continue };
            let Ok(t) = Telegram::decode(&frame) else {
                continue;
            };
            if let Some(s) = t.scan() {
                let print = driver_sick::tracker::fingerprint(&frame.payload);
                if tracker.observe(s.scan_counter, print) != ScanOrder::Duplicate {
                    out.push((seg.time_s, s.clone()));
                }
            }
        }
    }
    if out.is_empty() {
        return Err(format!("{path} holds no LMDscandata telegram to replay"));
    }
    Ok(out)
}
