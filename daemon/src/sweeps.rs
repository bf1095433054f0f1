//! The scorer thread's frame: scan lines in, one candidate set per sweep out.
//!
//! The pile scoring itself comes with the scorer issue; until then each sweep is assembled and
//! published with no candidates and the `NO_SCORER` flag, so subscribers see the sweep cadence and
//! the wire contract is exercised end to end.

use crate::iox;
use pilepose_config::Config;
use shm_types::open;
use shm_types::{AttackCandidates, candidate_flags, monotonic_ns};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Runs until `stop`.
pub fn run(
    cfg: &Config,
    ipc_cfg: &iceoryx2::config::Config,
    stop: &AtomicBool,
) -> Result<(), String> {
    let node = iox::node(ipc_cfg, "pileposed-scorer")?;
    let limits = iox::limits(cfg);
    let lines_svc = iox::retry("the scan-line service", ipc_cfg, || {
        open::scan_lines(&node, limits)
    })?;
    let lines = iox::retry("the scan-line subscriber", ipc_cfg, || {
        lines_svc
            .subscriber_builder()
            .buffer_size(cfg.ipc.subscriber_buffer)
            .create()
    })?;
    let cand_svc = iox::retry("the candidate service", ipc_cfg, || {
        open::candidates(&node, limits)
    })?;
    let candidates = iox::retry("the candidate publisher", ipc_cfg, || {
        cand_svc.publisher_builder().create()
    })?;
    let lines_event = iox::retry("the scan-line event", ipc_cfg, || {
        open::scan_line_event(&node)
    })?;
    let wake = iox::retry("the scan-line listener", ipc_cfg, || {
        lines_event.listener_builder().create()
    })?;
    let mut current: Option<(u64, u32, u64, u64)> = None; // sweep, lines, points, last line ns
    let mut last_sequence: Option<u64> = None;
    let mut missed = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let mut got = false;
        while let Ok(Some(sample)) = lines.receive() {
            got = true;
            let h = *sample.user_header();
            if let Some(prev) = last_sequence
                && h.sequence > prev + 1
            {
                missed += h.sequence - prev - 1;
                log::warn!(
                    "scorer: missed {} scan line(s) (queue full); {missed} in all",
                    h.sequence - prev - 1
                );
            }
            last_sequence = Some(h.sequence);
            let points = sample.payload().iter().filter(|b| b.range_m > 0.0).count() as u64;
            match &mut current {
                Some((id, n, p, end)) if *id == h.sweep_id => {
                    *n += 1;
                    *p += points;
                    *end = h.first_beam_ns;
                }
                _ => {
                    if let Some((id, n, p, end)) = current.take() {
                        log::info!("sweep {id}: {n} lines, {p} points");
                        let set = AttackCandidates {
                            sweep_id: id,
                            sweep_end_ns: end,
                            published_ns: monotonic_ns(),
                            lines: n,
                            count: 0,
                            chosen: -1,
                            flags: candidate_flags::NO_SCORER,
                            candidates: Default::default(),
                        };
                        if let Err(e) = candidates.send_copy(set) {
                            log::debug!("candidates not sent: {e:?}");
                        }
                    }
                    current = Some((h.sweep_id, 1, points, h.first_beam_ns));
                }
            }
        }
        if !got {
            // Sleep until the driver says a line is there (or 100 ms pass, to see the stop flag).
            let _ = wake.timed_wait(|_| {}, Duration::from_millis(100));
        }
    }
    Ok(())
}
