//! The telegram-dump engine: frames in, printed telegrams and a summary out.

use crate::capture::{self, Capture};
use crate::render::{self, Meta};
use driver_sick::tracker::fingerprint;
use driver_sick::{
    CompactImu, CompactMessage, CompactTelegram, Frame, FrameDecoder, FrameIssue, FrameStats,
    Framing, ScanOrder, ScanTracker, Telegram,
};
use serde_json::json;
use std::collections::BTreeMap;
use std::io::Write;

/// How to print.
#[derive(Debug, Clone, Copy, Default)]
pub struct Options {
    /// One JSON object per line.
    pub json: bool,
    /// Print only the summary.
    pub summary_only: bool,
    /// Keep byte-identical repeated scans (TCP retransmissions) instead of dropping them.
    pub keep_duplicates: bool,
}

/// Counts over everything dumped.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Telegrams per "type command", e.g. "sSN LMDscandata".
    pub per_command: BTreeMap<String, u64>,
    /// Telegrams printed.
    pub telegrams: u64,
    /// Framing counters, summed over streams.
    pub frames: FrameStats,
    /// Frames that framed but did not decode.
    pub decode_errors: u64,
    /// Scans dropped as byte-identical duplicates.
    pub duplicates: u64,
    /// Scan-counter gaps and the scans they lost.
    pub gaps: u64,
    /// Scans lost in gaps.
    pub scans_lost: u64,
    /// Scan-counter restarts.
    pub counter_restarts: u64,
    /// TCP retransmissions dropped by sequence number.
    pub retransmissions: u64,
    /// TCP gaps (missing segments).
    pub tcp_gaps: u64,
    /// Problems reported (each also printed to stderr).
    pub problems: u64,
}

impl Summary {
    fn add_stats(&mut self, s: FrameStats) {
        let f = &mut self.frames;
        f.frames += s.frames;
        f.frame_bytes += s.frame_bytes;
        f.checksum_errors += s.checksum_errors;
        f.length_errors += s.length_errors;
        f.truncated += s.truncated;
        f.resyncs += s.resyncs;
        f.dropped_bytes += s.dropped_bytes;
    }

    /// The summary as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        json!({
            "summary": true,
            "telegrams": self.telegrams,
            "per_command": self.per_command,
            "frames": self.frames.frames,
            "checksum_errors": self.frames.checksum_errors,
            "length_errors": self.frames.length_errors,
            "truncated": self.frames.truncated,
            "resyncs": self.frames.resyncs,
            "dropped_bytes": self.frames.dropped_bytes,
            "decode_errors": self.decode_errors,
            "duplicates": self.duplicates,
            "scan_counter_gaps": self.gaps,
            "scans_lost": self.scans_lost,
            "scan_counter_restarts": self.counter_restarts,
            "tcp_retransmissions": self.retransmissions,
            "tcp_gaps": self.tcp_gaps,
            "problems": self.problems,
        })
    }

    /// The summary as text.
    pub fn to_text(&self) -> String {
        let mut s = String::from("summary\n");
        for (cmd, n) in &self.per_command {
            s.push_str(&format!("  {n:>7}  {cmd}\n"));
        }
        s.push_str(&format!(
            "  telegrams {}  frames {}  checksum errors {}  length errors {}  truncated {}  resyncs {}  dropped bytes {}\n",
            self.telegrams,
            self.frames.frames,
            self.frames.checksum_errors,
            self.frames.length_errors,
            self.frames.truncated,
            self.frames.resyncs,
            self.frames.dropped_bytes
        ));
        s.push_str(&format!(
            "  decode errors {}  duplicates {}  scan-counter gaps {} ({} scans lost)  counter restarts {}  TCP retransmissions {}  TCP gaps {}",
            self.decode_errors,
            self.duplicates,
            self.gaps,
            self.scans_lost,
            self.counter_restarts,
            self.retransmissions,
            self.tcp_gaps
        ));
        s
    }
}

/// Prints telegrams as they are found; collects the summary and the problems.
pub struct Dumper<'w> {
    opts: Options,
    out: &'w mut dyn Write,
    err: &'w mut dyn Write,
    /// The counts so far.
    pub summary: Summary,
    /// The input's name, for messages.
    pub source: String,
}

impl<'w> Dumper<'w> {
    /// A dumper writing telegrams to `out` and problems to `err`.
    pub fn new(opts: Options, out: &'w mut dyn Write, err: &'w mut dyn Write) -> Self {
        Dumper {
            opts,
            out,
            err,
            summary: Summary::default(),
            source: String::new(),
        }
    }

    /// Reports a problem on stderr, naming the source.
    pub fn problem(&mut self, what: &str) {
        self.summary.problems += 1;
        let _ = writeln!(self.err, "{}: {what}", self.source);
    }

    fn line(&mut self, text: &str) {
        if !self.opts.summary_only {
            let _ = writeln!(self.out, "{text}");
        }
    }

    /// Prints one decoded CoLa telegram, unless it is a duplicate scan; tracks counters.
    pub fn telegram(
        &mut self,
        t: &Telegram,
        payload: &[u8],
        meta: &Meta,
        tracker: &mut ScanTracker,
    ) {
        if let Some(scan) = t.scan() {
            match tracker.observe_timed(
                scan.scan_counter,
                fingerprint(payload),
                scan.time_since_startup_us,
            ) {
                ScanOrder::Duplicate => {
                    self.summary.duplicates += 1;
                    if !self.opts.keep_duplicates {
                        return;
                    }
                }
                ScanOrder::Gap { lost } => {
                    self.summary.gaps += 1;
                    self.summary.scans_lost += u64::from(lost);
                }
                ScanOrder::Restart => self.summary.counter_restarts += 1,
                ScanOrder::First | ScanOrder::Next => {}
            }
        }
        self.summary.telegrams += 1;
        self.count_command(t);
        if self.opts.summary_only {
            return; // nothing rendered that would be thrown away
        }
        let text = if self.opts.json {
            render::telegram_json(t, meta).to_string()
        } else {
            render::telegram_text(t, meta)
        };
        self.line(&text);
    }

    /// Counts a telegram under "type name", allocating the key only the first time it is seen.
    fn count_command(&mut self, t: &Telegram) {
        let kind = t.kind.as_bytes();
        let hit = self
            .summary
            .per_command
            .iter_mut()
            .find(|(k, _)| {
                k.as_bytes().get(..3) == Some(kind.as_slice())
                    && k.get(3..).is_some_and(|rest| rest.trim_start() == t.name)
            })
            .map(|(_, n)| *n += 1)
            .is_some();
        if !hit {
            let key = format!("{} {}", t.kind, t.name).trim_end().to_owned();
            *self.summary.per_command.entry(key).or_default() += 1;
        }
    }

    /// Prints one compact telegram.
    pub fn compact(&mut self, t: &CompactTelegram, meta: &Meta) {
        self.summary.telegrams += 1;
        *self
            .summary
            .per_command
            .entry("compact".into())
            .or_default() += 1;
        if self.opts.summary_only {
            return;
        }
        let text = if self.opts.json {
            render::compact_json(t, meta).to_string()
        } else {
            render::compact_text(t, meta)
        };
        self.line(&text);
    }

    /// Prints one compact IMU telegram.
    pub fn compact_imu(&mut self, i: &CompactImu, meta: &Meta) {
        self.summary.telegrams += 1;
        *self
            .summary
            .per_command
            .entry("compact IMU".into())
            .or_default() += 1;
        if self.opts.summary_only {
            return;
        }
        let text = if self.opts.json {
            render::compact_imu_json(i, meta).to_string()
        } else {
            format!("@{:<9} {i}", meta.offset)
        };
        self.line(&text);
    }

    /// Handles one framed item.
    pub fn item(&mut self, item: Result<Frame, FrameIssue>, meta: Meta, tracker: &mut ScanTracker) {
        match item {
            Ok(frame) => self.frame(&frame, meta, tracker),
            Err(issue) => self.problem(&issue.to_string()),
        }
    }

    /// Decodes and prints one frame.
    pub fn frame(&mut self, frame: &Frame, meta: Meta, tracker: &mut ScanTracker) {
        match frame.framing {
            Framing::Compact => match CompactMessage::decode(&frame.payload) {
                Ok(CompactMessage::Scan(t)) => self.compact(&t, &meta),
                Ok(CompactMessage::Imu(i)) => self.compact_imu(&i, &meta),
                Err(e) => {
                    self.summary.decode_errors += 1;
                    self.problem(&format!(
                        "compact telegram at byte offset {}: {e}",
                        frame.offset
                    ));
                }
            },
            Framing::ColaA | Framing::ColaB => match Telegram::decode(frame) {
                Ok(t) => self.telegram(&t, &frame.payload, &meta, tracker),
                Err(e) => {
                    self.summary.decode_errors += 1;
                    self.problem(&e.to_string());
                }
            },
        }
    }

    /// Dumps a whole capture file.
    pub fn capture(&mut self, cap: &Capture) {
        for p in &cap.problems {
            self.problem(p);
        }
        self.summary.retransmissions += cap.retransmissions;
        let mut decoders: Vec<FrameDecoder> =
            cap.flows.iter().map(|_| FrameDecoder::new()).collect();
        let mut trackers: Vec<ScanTracker> = cap.flows.iter().map(|_| ScanTracker::new()).collect();
        let mut times: Vec<Option<f64>> = vec![None; cap.flows.len()];
        for seg in &cap.segments {
            let Some(decoder) = decoders.get_mut(seg.flow) else {
                continue;
            };
            if seg.gap_before {
                self.summary.tcp_gaps += 1;
                let at = decoder.stream_offset();
                let dropped = decoder.reset(None);
                let flow = cap.flows[seg.flow].clone();
                self.problem(&format!(
                    "[{flow}] TCP segments missing before {} (stream byte offset {at}); {dropped} buffered bytes dropped",
                    seg.origin
                ));
            }
            times[seg.flow] = seg.time_s.or(times[seg.flow]);
            decoder.push(&seg.bytes);
            if cap.datagrams.get(seg.flow).copied().unwrap_or(false) {
                decoder.finish();
            }
            self.drain(
                decoder,
                cap,
                seg.flow,
                times[seg.flow],
                &mut trackers[seg.flow],
                &seg.origin.to_string(),
            );
        }
        for (flow, decoder) in decoders.iter_mut().enumerate() {
            decoder.finish();
            self.drain(
                decoder,
                cap,
                flow,
                times[flow],
                &mut trackers[flow],
                "the end of the capture",
            );
            self.summary.add_stats(decoder.stats());
        }
    }

    /// Prints everything a flow's decoder has ready. Bytes that are not damage (a capture that began
    /// mid-stream, other traffic in a datagram flow) are noted on stderr without counting as problems.
    fn drain(
        &mut self,
        decoder: &mut FrameDecoder,
        cap: &Capture,
        flow: usize,
        time_s: Option<f64>,
        tracker: &mut ScanTracker,
        origin: &str,
    ) {
        let datagram = cap.datagrams.get(flow).copied().unwrap_or(false);
        let mid_stream = cap.mid_stream.get(flow).copied().unwrap_or(false);
        let name = &cap.flows[flow];
        while let Some(item) = decoder.next_frame() {
            match &item {
                Err(FrameIssue::Garbage { .. }) if datagram => {
                    let _ = writeln!(
                        self.err,
                        "{}: [{name}] {origin}: datagram holds no SICK telegram; skipped",
                        self.source
                    );
                    continue;
                }
                Err(FrameIssue::Garbage { offset: 0, length }) if mid_stream => {
                    let _ = writeln!(
                        self.err,
                        "{}: [{name}] capture starts mid-stream: the first {length} bytes finish a frame sent before it began",
                        self.source
                    );
                    continue;
                }
                _ => {}
            }
            let meta = Meta {
                offset: item
                    .as_ref()
                    .map(|f| f.offset)
                    .unwrap_or_else(|i| i.offset()),
                time_s,
                flow: (cap.flows.len() > 1).then(|| name.clone()),
            };
            self.item(item, meta, tracker);
        }
    }

    /// Dumps a raw byte stream read from `r` in chunks, so a long capture is never held whole in
    /// memory (the other formats are containers that are read whole). `first` holds the bytes
    /// already read to detect the format.
    pub fn raw_stream(&mut self, first: &[u8], r: &mut dyn std::io::Read) -> std::io::Result<()> {
        let mut decoder = FrameDecoder::new();
        let mut tracker = ScanTracker::new();
        decoder.push(first);
        loop {
            while let Some(item) = decoder.next_frame() {
                self.raw_item(item, &mut tracker);
            }
            // Straight into the decoder's buffer: one copy from the page cache, no other.
            let n = match r.read(decoder.spare(1 << 20)) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            decoder.filled(n);
        }
        decoder.finish();
        while let Some(item) = decoder.next_frame() {
            self.raw_item(item, &mut tracker);
        }
        self.summary.add_stats(decoder.stats());
        Ok(())
    }

    fn raw_item(&mut self, item: Result<Frame, FrameIssue>, tracker: &mut ScanTracker) {
        let meta = Meta {
            offset: item
                .as_ref()
                .map(|f| f.offset)
                .unwrap_or_else(|i| i.offset()),
            time_s: None,
            flow: None,
        };
        self.item(item, meta, tracker);
    }

    /// Dumps a file's bytes (format detected from content).
    pub fn file_bytes(&mut self, data: &[u8]) -> capture::Format {
        let (format, cap) = capture::read(data);
        self.capture(&cap);
        format
    }

    /// Adds a live decoder's counters to the summary.
    pub fn add_stats(&mut self, s: FrameStats) {
        self.summary.add_stats(s);
    }

    /// Prints the summary.
    pub fn print_summary(&mut self) {
        let text = if self.opts.json {
            self.summary.to_json().to_string()
        } else {
            self.summary.to_text()
        };
        let _ = writeln!(self.out, "{text}");
    }
}
