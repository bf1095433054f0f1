//! The incremental frame decoder: bytes in, CoLa A / CoLa B / compact frames out.
//!
//! ```text
//! CoLa A   02 | 's' ... (any bytes but 03) ... | 03
//! CoLa B   02 02 02 02 | LEN u32 BE | PAYLOAD (LEN bytes) | XOR of PAYLOAD (u8)
//! compact  02 02 02 02 | CMD u32 LE 1 | ... header (32 bytes) | modules | CRC-32 u32 LE
//!          02 02 02 02 | CMD u32 LE 2 | IMU data (52 bytes) | CRC-32 u32 LE: 64 bytes
//! ```
//!
//! The decoder is sans-IO: [`FrameDecoder::push`] appends whatever the transport delivered (one byte, a
//! TCP segment, a whole file) and [`FrameDecoder::next_frame`] hands out complete frames and damage
//! reports in stream order. Partial input is a normal state (`None`), not an error.
//!
//! Damage costs only the damaged frame. A bad checksum, an impossible length or a frame start that is
//! followed by another frame start before its end drops **one byte** and resyncs from the next: frames
//! already buffered behind the damage are still found. A resync scan runs only when out of sync, never
//! inside a frame whose length is known, since binary payloads may contain `02 02 02 02`.

use std::fmt;

/// The default cap on one frame's length (payload for CoLa B, whole telegram otherwise): 1 MiB.
///
/// Every real LMDscandata frame seen is 1.2–3.6 KB and a 5-echo LMS5xx frame reaches about 20 KB, so a
/// larger length is garbage that must not make the decoder wait for a megabyte that never comes.
pub const DEFAULT_MAX_FRAME_LEN: usize = 1 << 20;

const STX: u8 = 0x02;
const ETX: u8 = 0x03;
const MAGIC: [u8; 4] = [STX; 4];
/// Compact telegrams are walked module by module; more than this many is not a real telegram.
const MAX_COMPACT_MODULES: usize = 256;
const MAX_COMPACT_LAYERS: u64 = 64;

/// How a frame was framed on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Framing {
    /// CoLa A: `STX … ETX`, ASCII arguments.
    ColaA,
    /// CoLa B: magic, big-endian length, binary payload, XOR checksum.
    ColaB,
    /// picoScan/multiScan compact: magic, little-endian header and modules, CRC-32.
    Compact,
}

impl Framing {
    /// "A", "B" or "compact", the names the dump tool prints.
    pub fn label(self) -> &'static str {
        match self {
            Framing::ColaA => "A",
            Framing::ColaB => "B",
            Framing::Compact => "compact",
        }
    }
}

/// One complete, checksum-verified frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// How it was framed.
    pub framing: Framing,
    /// Stream byte offset of its first byte (the first STX).
    pub offset: u64,
    /// Its length on the wire, framing included.
    pub wire_len: usize,
    /// CoLa A: the bytes between STX and ETX. CoLa B: the payload between length and checksum.
    /// Compact: the whole telegram, magic and CRC included (its field offsets are defined that way).
    pub payload: Vec<u8>,
}

/// What went wrong in the stream at some byte offset. Each costs only the bytes it names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FrameIssue {
    /// A CoLa B frame whose XOR checksum does not match its payload.
    BadChecksum {
        /// Stream byte offset of the frame start.
        offset: u64,
        /// Payload length the frame claimed.
        length: usize,
        /// The checksum byte on the wire.
        found: u8,
        /// The XOR of the payload.
        computed: u8,
    },
    /// A compact telegram whose CRC-32 does not match.
    BadCrc {
        /// Stream byte offset of the telegram start.
        offset: u64,
        /// Telegram length the header and modules claimed.
        length: usize,
        /// The CRC on the wire.
        found: u32,
        /// The CRC computed over the bytes before it.
        computed: u32,
    },
    /// A frame header whose length is zero, larger than the cap, or otherwise impossible.
    ImpossibleLength {
        /// Stream byte offset of the frame start.
        offset: u64,
        /// The length it claimed (for CoLa A: how far it ran without an ETX).
        length: u64,
    },
    /// A frame start whose end never came: another frame started first, or the input ended.
    Truncated {
        /// Stream byte offset of the frame start.
        offset: u64,
        /// How many bytes of it were there.
        length: usize,
    },
    /// Bytes outside any frame (reported once per run, not after another issue).
    Garbage {
        /// Stream byte offset of the first skipped byte.
        offset: u64,
        /// How many bytes were skipped.
        length: usize,
    },
}

impl FrameIssue {
    /// Stream byte offset where the damage starts.
    pub fn offset(&self) -> u64 {
        match *self {
            FrameIssue::BadChecksum { offset, .. }
            | FrameIssue::BadCrc { offset, .. }
            | FrameIssue::ImpossibleLength { offset, .. }
            | FrameIssue::Truncated { offset, .. }
            | FrameIssue::Garbage { offset, .. } => offset,
        }
    }
}

impl fmt::Display for FrameIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FrameIssue::BadChecksum {
                offset,
                length,
                found,
                computed,
            } => write!(
                f,
                "CoLa B frame at byte offset {offset} (payload {length} bytes): checksum {found:#04x} on the wire, \
                 {computed:#04x} computed; frame dropped"
            ),
            FrameIssue::BadCrc {
                offset,
                length,
                found,
                computed,
            } => write!(
                f,
                "compact telegram at byte offset {offset} ({length} bytes): CRC-32 {found:#010x} on the wire, \
                 {computed:#010x} computed; telegram dropped"
            ),
            FrameIssue::ImpossibleLength { offset, length } => write!(
                f,
                "frame start at byte offset {offset} claims an impossible length ({length}); resynchronising"
            ),
            FrameIssue::Truncated { offset, length } => write!(
                f,
                "frame at byte offset {offset} is truncated after {length} bytes; dropped"
            ),
            FrameIssue::Garbage { offset, length } => write!(
                f,
                "{length} bytes outside any frame at byte offset {offset}; skipped"
            ),
        }
    }
}

impl std::error::Error for FrameIssue {}

/// Counters a decoder keeps for its whole life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Complete frames handed out.
    pub frames: u64,
    /// Bytes consumed by those frames.
    pub frame_bytes: u64,
    /// CoLa B checksum and compact CRC failures.
    pub checksum_errors: u64,
    /// Impossible lengths.
    pub length_errors: u64,
    /// Truncated frames.
    pub truncated: u64,
    /// Times the decoder lost sync and searched for the next frame start.
    pub resyncs: u64,
    /// Bytes that ended up in no frame.
    pub dropped_bytes: u64,
}

/// The incremental decoder for all three framings. See the [module docs](self).
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    buf: Vec<u8>,
    /// Bytes before `pos` are consumed.
    pos: usize,
    /// Stream offset of `buf[0]`.
    base: u64,
    max_len: usize,
    eof: bool,
    /// For a CoLa A candidate at `pos`: where the ETX search resumes (no rescans on byte-wise input).
    etx_scan_from: usize,
    /// A run of skipped bytes not yet reported.
    garbage: Option<(u64, usize)>,
    /// Garbage right after an issue is part of that resync and not reported again.
    quiet_garbage: bool,
    /// The transport said no more bytes are coming for now (see [`FrameDecoder::settle`]).
    settled: bool,
    /// A frame or issue found right after a garbage run, handed out after the run's report.
    held: Option<Result<Frame, FrameIssue>>,
    /// Where the last [`FrameDecoder::spare`] slice begins, until it is committed.
    spare_from: Option<usize>,
    stats: FrameStats,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// A decoder with the default 1 MiB frame cap.
    pub fn new() -> Self {
        Self::with_max_len(DEFAULT_MAX_FRAME_LEN)
    }

    /// A decoder with a custom frame cap (at least 16 bytes).
    pub fn with_max_len(max_len: usize) -> Self {
        FrameDecoder {
            buf: Vec::with_capacity(64 * 1024),
            pos: 0,
            base: 0,
            max_len: max_len.max(16),
            eof: false,
            etx_scan_from: 0,
            garbage: None,
            quiet_garbage: false,
            settled: false,
            held: None,
            spare_from: None,
            stats: FrameStats::default(),
        }
    }

    /// Appends bytes as they came from the transport.
    pub fn push(&mut self, bytes: &[u8]) {
        self.compact_consumed();
        self.buf.extend_from_slice(bytes);
        self.eof = false;
        self.settled = false;
    }

    /// `n` writable bytes at the end of the buffer, for a transport to read into directly (no copy
    /// through a buffer of its own); then [`filled`](Self::filled) says how many it wrote. Bytes
    /// not committed are dropped at the next call.
    pub fn spare(&mut self, n: usize) -> &mut [u8] {
        self.compact_consumed();
        let len = self.buf.len();
        self.buf.resize(len + n, 0);
        self.spare_from = Some(len);
        &mut self.buf[len..]
    }

    /// Commits `k` bytes written into the last [`spare`](Self::spare) slice, as [`push`](Self::push)
    /// would append them.
    pub fn filled(&mut self, k: usize) {
        if let Some(from) = self.spare_from.take() {
            self.buf.truncate(from + k.min(self.buf.len() - from));
            self.eof = false;
            self.settled = false;
        }
    }

    fn compact_consumed(&mut self) {
        if let Some(from) = self.spare_from.take() {
            self.buf.truncate(from);
        }
        if self.pos > 0 && (self.pos == self.buf.len() || self.pos >= 64 * 1024) {
            self.buf.drain(..self.pos);
            self.base += self.pos as u64;
            self.etx_scan_from = self.etx_scan_from.saturating_sub(self.pos);
            self.pos = 0;
        }
    }

    /// Tells the decoder that the line is idle for now (a read timed out). A frame whose end looks
    /// like the start of the next one is held until the next bytes show which it is; once the line is
    /// idle there is nothing more to wait for, and it is decided with what is there.
    pub fn settle(&mut self) {
        self.settled = true;
    }

    /// Marks the end of input: what is left is judged now (a partial frame becomes [`FrameIssue::Truncated`]).
    pub fn finish(&mut self) {
        self.eof = true;
    }

    /// Forgets buffered bytes, e.g. after a TCP gap or a reconnect, so no frame is glued across it.
    /// Returns the number of bytes dropped.
    pub fn reset(&mut self, skip_to_offset: Option<u64>) -> usize {
        if let Some(from) = self.spare_from.take() {
            self.buf.truncate(from);
        }
        let dropped = self.buf.len() - self.pos;
        self.base += self.buf.len() as u64;
        if let Some(offset) = skip_to_offset {
            self.base = offset;
        }
        self.buf.clear();
        self.pos = 0;
        self.etx_scan_from = 0;
        self.garbage = None;
        if dropped > 0 {
            self.stats.dropped_bytes += dropped as u64;
            self.stats.resyncs += 1;
        }
        dropped
    }

    /// Bytes buffered but not yet part of a frame.
    pub fn pending(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Stream offset of the next unconsumed byte.
    pub fn stream_offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    /// The counters so far.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// The next frame or damage report, or `None` when more input is needed (or, after
    /// [`finish`](Self::finish), when everything is used up).
    pub fn next_frame(&mut self) -> Option<Result<Frame, FrameIssue>> {
        if let Some(from) = self.spare_from.take() {
            self.buf.truncate(from); // a spare slice never committed holds no input
        }
        if let Some(item) = self.held.take() {
            return Some(item);
        }
        loop {
            let avail = &self.buf[self.pos..];
            if avail.is_empty() {
                return self.take_garbage().map(Err);
            }
            if avail[0] != STX {
                let run = memchr::memchr(STX, avail).unwrap_or(avail.len());
                self.skip_garbage(run);
                continue;
            }
            // At an STX: an STX that begins nothing is more of the garbage run; whatever it does
            // begin comes out after the run's report, so that issues come out in stream order. A
            // run that reaches what may be a start is reported while that waits for its bytes.
            let item = match self.try_frame() {
                Step::NeedMore => return self.take_garbage().map(Err),
                Step::NotAStart => {
                    self.skip_garbage(1);
                    continue;
                }
                Step::Frame(frame) => {
                    self.quiet_garbage = false;
                    self.stats.frames += 1;
                    self.stats.frame_bytes += frame.wire_len as u64;
                    Ok(frame)
                }
                Step::Issue(issue, drop) => {
                    match issue {
                        FrameIssue::BadChecksum { .. } | FrameIssue::BadCrc { .. } => {
                            self.stats.checksum_errors += 1
                        }
                        FrameIssue::ImpossibleLength { .. } => self.stats.length_errors += 1,
                        FrameIssue::Truncated { .. } => self.stats.truncated += 1,
                        FrameIssue::Garbage { .. } => {}
                    }
                    self.stats.resyncs += 1;
                    self.stats.dropped_bytes += drop as u64;
                    self.pos += drop;
                    self.etx_scan_from = 0;
                    self.quiet_garbage = true;
                    Err(issue)
                }
            };
            return match self.take_garbage() {
                Some(run) => {
                    self.held = Some(item);
                    Some(Err(run))
                }
                None => Some(item),
            };
        }
    }

    fn skip_garbage(&mut self, n: usize) {
        let offset = self.stream_offset();
        self.pos += n;
        self.etx_scan_from = 0;
        self.stats.dropped_bytes += n as u64;
        if self.quiet_garbage {
            return;
        }
        match &mut self.garbage {
            Some((_, len)) => *len += n,
            None => {
                self.stats.resyncs += 1;
                self.garbage = Some((offset, n));
            }
        }
    }

    fn take_garbage(&mut self) -> Option<FrameIssue> {
        self.garbage
            .take()
            .map(|(offset, length)| FrameIssue::Garbage { offset, length })
    }

    fn try_frame(&mut self) -> Step {
        let avail = &self.buf[self.pos..];
        let offset = self.stream_offset();
        let Some(&second) = avail.get(1) else {
            return self.need_more_or_truncated(offset, avail.len());
        };
        if second == b's' {
            return self.try_cola_a(offset);
        }
        if second != STX {
            return Step::NotAStart;
        }
        if avail.len() < 8 {
            // Could still be a magic; judge once the header is complete.
            if avail.len() >= 4 && avail[..4] != MAGIC {
                return Step::NotAStart;
            }
            if avail.len() < 4 && avail.iter().any(|&b| b != STX) {
                return Step::NotAStart;
            }
            return self.need_more_or_truncated(offset, avail.len());
        }
        if avail[..4] != MAGIC {
            return Step::NotAStart;
        }
        let le_cmd = u32::from_le_bytes([avail[4], avail[5], avail[6], avail[7]]);
        if le_cmd == 1 || le_cmd == 2 {
            // As CoLa B this would be a length of 16 or 32 MiB: it is a compact telegram.
            return self.try_compact(offset);
        }
        self.try_cola_b(offset)
    }

    fn need_more_or_truncated(&self, offset: u64, have: usize) -> Step {
        if self.eof {
            // Drop one byte only: the rest may hold whole frames (a cut header claims any length).
            Step::Issue(
                FrameIssue::Truncated {
                    offset,
                    length: have,
                },
                1,
            )
        } else {
            Step::NeedMore
        }
    }

    fn try_cola_b(&mut self, offset: u64) -> Step {
        let avail = &self.buf[self.pos..];
        let len = u32::from_be_bytes([avail[4], avail[5], avail[6], avail[7]]) as usize;
        if len < 3 || len > self.max_len {
            return Step::Issue(
                FrameIssue::ImpossibleLength {
                    offset,
                    length: len as u64,
                },
                1,
            );
        }
        // Every payload starts with a command type such as "sSN"; anything else is not a frame, and
        // saying so now beats waiting for `len` bytes that belong to the frames behind it.
        if let Some(head) = avail.get(8..11)
            && !is_command_type(head)
        {
            return Step::NotAStart;
        }
        let total = 8 + len + 1;
        if avail.len() < total {
            if !self.eof {
                // A wrong length on a live stream would hold everything behind it until `len`
                // bytes came (a file ends and recovers at once). A whole valid frame among the
                // bytes already here says this one is broken: drop it now, as a file would.
                let from = self.etx_scan_from.saturating_sub(self.pos).max(8);
                let (inner, resume) = whole_frame_within(avail, from);
                if let Some(i) = inner {
                    return Step::Issue(FrameIssue::Truncated { offset, length: i }, 1);
                }
                self.etx_scan_from = self.pos + resume;
            }
            return self.need_more_or_truncated(offset, avail.len());
        }
        let payload = &avail[8..8 + len];
        let found = avail[8 + len];
        let computed = payload.iter().fold(0u8, |acc, &b| acc ^ b);
        if found != computed {
            return Step::Issue(
                FrameIssue::BadChecksum {
                    offset,
                    length: len,
                    found,
                    computed,
                },
                1,
            );
        }
        // A checksum that matches by chance (1 in 256) over a truncated frame glued to the next one
        // would swallow that next frame. A real frame never holds a frame start that runs past its end.
        // The bytes after the frame are looked at too (when they are there): they tell whether a frame
        // start near the end is real.
        match straddling_start(
            &avail[8..],
            total - 8,
            self.eof || self.settled,
            self.max_len,
        ) {
            Straddle::No => {}
            Straddle::Yes(inner) => {
                return Step::Issue(
                    FrameIssue::Truncated {
                        offset,
                        length: 8 + inner,
                    },
                    1,
                );
            }
            Straddle::Undecided => return Step::NeedMore,
        }
        let frame = Frame {
            framing: Framing::ColaB,
            offset,
            wire_len: total,
            payload: payload.to_vec(),
        };
        self.pos += total;
        Step::Frame(frame)
    }

    fn try_cola_a(&mut self, offset: u64) -> Step {
        let start = self.pos;
        let from = self.etx_scan_from.max(start + 1);
        let mut i = from;
        while i < self.buf.len() {
            let b = self.buf[i];
            if b == ETX {
                let payload = &self.buf[start + 1..i];
                if payload.len() < 3 || !is_command_type(&payload[..3]) {
                    return Step::NotAStart;
                }
                let frame = Frame {
                    framing: Framing::ColaA,
                    offset,
                    wire_len: i + 1 - start,
                    payload: payload.to_vec(),
                };
                self.pos = i + 1;
                self.etx_scan_from = 0;
                return Step::Frame(frame);
            }
            if b == STX {
                match looks_like_frame_start(&self.buf[i..], self.eof) {
                    Some(true) => {
                        // A new frame begins before this one ended: this one is truncated.
                        if !is_command_type(self.buf.get(start + 1..start + 4).unwrap_or(&[])) {
                            return Step::NotAStart;
                        }
                        return Step::Issue(
                            FrameIssue::Truncated {
                                offset,
                                length: i - start,
                            },
                            i - start,
                        );
                    }
                    Some(false) => {}
                    None => {
                        self.etx_scan_from = i;
                        return Step::NeedMore;
                    }
                }
            }
            // The whole telegram, STX and ETX included, is at most `max_len`: with this byte
            // and the ETX still to come it would be longer.
            if i - start + 2 > self.max_len {
                return Step::Issue(
                    FrameIssue::ImpossibleLength {
                        offset,
                        length: (i + 1 - start) as u64,
                    },
                    1,
                );
            }
            i += 1;
        }
        if self.buf.len() - start >= 4 && !is_command_type(&self.buf[start + 1..start + 4]) {
            return Step::NotAStart;
        }
        self.etx_scan_from = self.buf.len();
        let have = self.buf.len() - start;
        if self.eof {
            return Step::Issue(
                FrameIssue::Truncated {
                    offset,
                    length: have,
                },
                have,
            );
        }
        Step::NeedMore
    }

    fn try_compact(&mut self, offset: u64) -> Step {
        let avail = &self.buf[self.pos..];
        let impossible =
            |length: u64| Step::Issue(FrameIssue::ImpossibleLength { offset, length }, 1);
        if read_u32_le(avail, 4) == Some(crate::compact_imu::COMPACT_IMU_COMMAND) {
            // An IMU telegram: 64 bytes, always; no size field to walk.
            return self.compact_of_length(offset, crate::compact_imu::COMPACT_IMU_LEN);
        }
        let Some(first) = read_u32_le(avail, 28) else {
            return self.need_more_or_truncated(offset, avail.len());
        };
        // Walk the module chain: each module's metadata names the size of the next one.
        let mut module_at: usize = 32;
        let mut size = first as usize;
        let mut modules = 0;
        while size > 0 {
            modules += 1;
            if modules > MAX_COMPACT_MODULES || module_at + size + 4 > self.max_len {
                return impossible((module_at + size + 4) as u64);
            }
            let Some(layers) = read_u32_le(avail, module_at + 20) else {
                return self.need_more_or_truncated(offset, avail.len());
            };
            if u64::from(layers) > MAX_COMPACT_LAYERS {
                return impossible(u64::from(layers));
            }
            let meta_len = 32 + 28 * layers as usize + 4 + 8;
            if size < meta_len {
                return impossible(size as u64);
            }
            let Some(next) = read_u32_le(avail, module_at + 32 + 28 * layers as usize + 4) else {
                return self.need_more_or_truncated(offset, avail.len());
            };
            module_at += size;
            size = next as usize;
        }
        self.compact_of_length(offset, module_at + 4)
    }

    /// A compact telegram of `total` bytes at the read position, CRC-32 checked over all but its
    /// last four.
    fn compact_of_length(&mut self, offset: u64, total: usize) -> Step {
        let avail = &self.buf[self.pos..];
        if avail.len() < total {
            return self.need_more_or_truncated(offset, avail.len());
        }
        let computed = crc32fast::hash(&avail[..total - 4]);
        let found = read_u32_le(avail, total - 4).unwrap_or(0);
        if found != computed {
            return Step::Issue(
                FrameIssue::BadCrc {
                    offset,
                    length: total,
                    found,
                    computed,
                },
                1,
            );
        }
        let frame = Frame {
            framing: Framing::Compact,
            offset,
            wire_len: total,
            payload: avail[..total].to_vec(),
        };
        self.pos += total;
        Step::Frame(frame)
    }
}

enum Step {
    NeedMore,
    NotAStart,
    Frame(Frame),
    /// An issue, and how many bytes to drop for it.
    Issue(FrameIssue, usize),
}

fn read_u32_le(b: &[u8], at: usize) -> Option<u32> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// `sRN`, `sAN`, `sSN`, `sFA`…: 's' and two upper-case letters.
fn is_command_type(head: &[u8]) -> bool {
    matches!(head, [b's', a, b] if a.is_ascii_uppercase() && b.is_ascii_uppercase())
}

/// Whether the bytes at an STX inside a CoLa A frame begin a new frame (`None`: can't tell yet).
fn looks_like_frame_start(at: &[u8], eof: bool) -> Option<bool> {
    if at.len() < 5 {
        return if eof { Some(false) } else { None };
    }
    let cola_a = at[1] == b's' && is_command_type(&at[1..4]) && (at[4] == b' ' || at[4] == ETX);
    Some(cola_a || at[..4] == MAGIC)
}

/// Whether a CoLa B frame candidate holds the start of another frame that runs past its end.
enum Straddle {
    No,
    /// Yes, at this offset into the body.
    Yes(usize),
    /// A magic begins in the last bytes and what follows has not arrived yet.
    Undecided,
}

/// Looks for a frame start inside the first `body_len` bytes of `after_header` (payload and checksum)
/// whose frame would end beyond them; `after_header` may extend past the body (lookahead). A CoLa B
/// header claiming more than `max_len` is no frame start (the decoder would refuse it): a payload
/// may well hold a magic, and the bytes after it (the next frame's, say) then look like a header.
fn straddling_start(
    after_header: &[u8],
    body_len: usize,
    no_more: bool,
    max_len: usize,
) -> Straddle {
    let body = &after_header[..body_len.min(after_header.len())];
    // A header that runs past this frame's end, where a frame header begins right at that end, is
    // made of the next frame's bytes: a payload holding a magic is a real frame. (A truncated
    // frame's claimed end lands on a frame start only by a second chance.) A header wholly inside
    // is judged as before, which keeps the judgement the same while the frame's bytes are still
    // coming (`whole_frame_within` sees no further than they do).
    let next_begins = after_header
        .get(body_len..)
        .is_some_and(|next| begins_frame(next, max_len));
    // Whether an ETX follows a position is one comparison with the last ETX, not a search from
    // every STX (payloads hold many 02 bytes: ranges of 512–767 mm, for one).
    let last_etx = memchr::memrchr(ETX, body);
    for i in frame_start_candidates(after_header, body.len()) {
        let rest = &after_header[i..];
        let in_body = body_len - i;
        // CoLa B: a whole header (12 bytes) decides; fewer bytes that still fit one mean "not yet".
        if rest.len() >= 12 {
            if next_begins && in_body < 12 {
                // Its header is the next frame's bytes.
            } else if rest[..4] == MAGIC && is_command_type(&rest[8..11]) && rest[11] == b' ' {
                let len = u32::from_be_bytes([rest[4], rest[5], rest[6], rest[7]]) as usize;
                if len > max_len {
                    // Not a header the decoder would take: no frame starts here.
                } else if 8 + len + 1 > in_body {
                    return Straddle::Yes(i);
                } else {
                    // A whole valid frame inside: the outer one is a truncated frame whose
                    // checksum matched by chance around it.
                    let inner = &rest[8..8 + len];
                    if rest[8 + len] == inner.iter().fold(0u8, |a, &b| a ^ b) {
                        return Straddle::Yes(i);
                    }
                }
            }
        } else if !no_more && could_begin_cola_b_header(rest) {
            // A magic may begin in the last bytes: wait for the header bytes that decide it. The IO
            // shell calls `settle` when the line goes idle, so a frame that merely ends in 02 waits
            // only for the next read or one idle poll.
            return Straddle::Undecided;
        }
        // CoLa A: `STX sXX ` with no ETX before the frame's end.
        if last_etx.is_none_or(|e| e < i) {
            if rest.len() >= 5 {
                let own = !next_begins || in_body >= 5;
                if own && rest[1] == b's' && is_command_type(&rest[1..4]) && rest[4] == b' ' {
                    return Straddle::Yes(i);
                }
            } else if !no_more && could_begin_cola_a_header(rest) {
                return Straddle::Undecided;
            }
        }
    }
    Straddle::No
}

/// Whether `b` begins with a whole frame header: CoLa A `STX sXX ` (or `STX sXX ETX`), CoLa B
/// magic, a length up to `max_len` and `sXX `, or a compact telegram's magic and command id.
fn begins_frame(b: &[u8], max_len: usize) -> bool {
    match b {
        [STX, rest @ ..] if rest.len() >= 4 && is_command_type(&rest[..3]) => {
            rest[3] == b' ' || rest[3] == ETX
        }
        [STX, STX, STX, STX, l0, l1, l2, l3, rest @ ..] => {
            let len = u32::from_be_bytes([*l0, *l1, *l2, *l3]) as usize;
            let le = u32::from_le_bytes([*l0, *l1, *l2, *l3]);
            (le == 1 || le == 2)
                || (len <= max_len
                    && rest.len() >= 4
                    && is_command_type(&rest[..3])
                    && rest[3] == b' ')
        }
        _ => false,
    }
}

/// The first whole, valid CoLa B frame (header, blank after the command type, checksum) that
/// starts at or after `from` in `b`, and where a later search may resume (the first start not yet
/// decidable, or the end). Used while a CoLa B frame waits for its claimed length: real payloads
/// never hold one. It is the same test [`straddling_start`] applies once the frame is whole, so a
/// frame is judged the same whether its bytes come at once or in pieces.
fn whole_frame_within(b: &[u8], from: usize) -> (Option<usize>, usize) {
    let mut at = from;
    while let Some(i) = b.get(at..).and_then(|r| memchr::memchr(STX, r)) {
        let i = at + i;
        let rest = &b[i..];
        if rest.len() < 12 {
            return (None, i);
        }
        if rest[..4] == MAGIC && is_command_type(&rest[8..11]) && rest[11] == b' ' {
            let len = u32::from_be_bytes([rest[4], rest[5], rest[6], rest[7]]) as usize;
            match rest.get(8..9 + len) {
                Some(body) => {
                    let (inner, checksum) = body.split_at(len);
                    if checksum[0] == inner.iter().fold(0u8, |a, &x| a ^ x) {
                        return (Some(i), i);
                    }
                }
                // Its end has not come yet: decide when it has.
                None if len <= DEFAULT_MAX_FRAME_LEN => return (None, i),
                None => {}
            }
        }
        at = i + 1;
    }
    (None, b.len())
}

/// The positions below `body_len` where a frame could start: an STX followed by another STX (a
/// CoLa B magic) or by `s` (CoLa A), or an STX that is the last byte there is. Every other STX
/// is decided "no" by [`straddling_start`]'s tests, so only these are looked at: two SIMD
/// searches for a pair of bytes, instead of a stop at every 02 byte (ranges of 512–767 mm).
fn frame_start_candidates(bytes: &[u8], body_len: usize) -> impl Iterator<Item = usize> + '_ {
    let hay = &bytes[..(body_len + 1).min(bytes.len())];
    let mut magic = stx_pairs(hay).peekable();
    let mut cola_a = memchr::memmem::find_iter(hay, &[STX, b's']).peekable();
    let last = (bytes.len() == body_len && bytes.last() == Some(&STX)).then(|| body_len - 1);
    let mut last = last.into_iter();
    std::iter::from_fn(move || {
        let next = match (magic.peek().copied(), cola_a.peek().copied()) {
            (Some(m), Some(a)) if m <= a => magic.next(),
            (Some(_), Some(_)) => cola_a.next(),
            (Some(_), None) => magic.next(),
            (None, Some(_)) => cola_a.next(),
            (None, None) => last.next(),
        };
        next.filter(|&i| i < body_len)
    })
}

/// Every position where two STX bytes begin, overlapping ones included: in `02 02 02 02 02` a
/// magic can begin at 0 and at 1. (A plain substring search resumes after each match and would
/// skip 1: a whole valid frame starting there went unseen when the bytes came at once, and was
/// found when they came in pieces. The fuzzer found it.)
fn stx_pairs(hay: &[u8]) -> impl Iterator<Item = usize> + '_ {
    let finder = memchr::memmem::Finder::new(&[STX, STX]);
    let mut from = 0;
    // The run of STX being walked: its next pair start and its end.
    let mut run: Option<(usize, usize)> = None;
    std::iter::from_fn(move || {
        loop {
            if let Some((next, end)) = run {
                if next + 1 < end {
                    run = Some((next + 1, end));
                    return Some(next);
                }
                run = None;
            }
            let start = from + finder.find(&hay[from..])?;
            let end = start + 2 + hay[start + 2..].iter().take_while(|&&b| b == STX).count();
            run = Some((start, end));
            from = end;
        }
    })
}

/// Whether fewer than 12 bytes are consistent with the start of a CoLa B header.
fn could_begin_cola_b_header(b: &[u8]) -> bool {
    b.iter().enumerate().all(|(k, &v)| match k {
        0..=3 => v == STX,
        4..=7 => true,
        8 => v == b's',
        9 | 10 => v.is_ascii_uppercase(),
        _ => false, // a twelfth byte: the header is whole, and `straddling_start` decides
    })
}

/// Whether fewer than 5 bytes are consistent with the start of a CoLa A frame.
fn could_begin_cola_a_header(b: &[u8]) -> bool {
    b.iter().enumerate().all(|(k, &v)| match k {
        0 => v == STX,
        1 => v == b's',
        2 | 3 => v.is_ascii_uppercase(),
        _ => false, // a fifth byte: the header is whole, and `straddling_start` decides
    })
}

/// Frames a CoLa B payload: magic, length, payload, XOR.
pub fn encode_cola_b(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 9);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&(payload.len() as u32).to_be_bytes());
    out.extend_from_slice(payload);
    out.push(payload.iter().fold(0u8, |acc, &b| acc ^ b));
    out
}

/// Frames a CoLa A payload: STX, payload, ETX.
pub fn encode_cola_a(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 2);
    out.push(STX);
    out.extend_from_slice(payload);
    out.push(ETX);
    out
}

/// Decodes a complete byte string, end of input included: every frame and every issue, in order.
pub fn decode_all(bytes: &[u8]) -> Vec<Result<Frame, FrameIssue>> {
    let mut decoder = FrameDecoder::new();
    decoder.push(bytes);
    decoder.finish();
    std::iter::from_fn(|| decoder.next_frame()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(items: &[Result<Frame, FrameIssue>]) -> Vec<Vec<u8>> {
        items
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .map(|f| f.payload.clone())
            .collect()
    }

    #[test]
    fn cola_b_frame_decodes_byte_by_byte() {
        let wire = encode_cola_b(b"sEN LMDscandata \x01");
        assert_eq!(
            wire,
            [
                2, 2, 2, 2, 0, 0, 0, 0x11, 0x73, 0x45, 0x4E, 0x20, 0x4C, 0x4D, 0x44, 0x73, 0x63,
                0x61, 0x6E, 0x64, 0x61, 0x74, 0x61, 0x20, 0x01, 0x33
            ]
        );
        let mut sut = FrameDecoder::new();
        let mut got = Vec::new();
        for b in &wire {
            sut.push(std::slice::from_ref(b));
            while let Some(item) = sut.next_frame() {
                got.push(item);
            }
        }
        assert_eq!(frames(&got), vec![b"sEN LMDscandata \x01".to_vec()]);
        assert_eq!(sut.stats().frames, 1);
        assert_eq!(sut.stats().dropped_bytes, 0);
    }

    #[test]
    fn bad_checksum_drops_only_that_frame() {
        let mut wire = encode_cola_b(b"sRA A \x01");
        let mut bad = encode_cola_b(b"sRA B \x02");
        let last = bad.len() - 1;
        bad[last] ^= 0xFF;
        wire.extend_from_slice(&bad);
        wire.extend_from_slice(&encode_cola_b(b"sRA C \x03"));
        let got = decode_all(&wire);
        assert_eq!(
            frames(&got),
            vec![b"sRA A \x01".to_vec(), b"sRA C \x03".to_vec()]
        );
        let issues: Vec<_> = got.iter().filter_map(|r| r.as_ref().err()).collect();
        assert_eq!(issues.len(), 1, "{issues:?}");
        assert!(matches!(
            issues[0],
            FrameIssue::BadChecksum { offset: 16, .. }
        ));
    }

    #[test]
    fn truncated_cola_b_frame_does_not_swallow_the_frames_behind_it() {
        let good = encode_cola_b(b"sSN LMDscandata \x00\x01\x02");
        let mut wire = good[..12].to_vec();
        wire.extend_from_slice(&good);
        wire.extend_from_slice(&good);
        let got = decode_all(&wire);
        assert_eq!(frames(&got).len(), 2);
    }

    #[test]
    fn a_wrong_length_on_a_live_stream_costs_one_frame_not_a_stall() {
        // Regression: a CoLa B frame whose length says 50 000 held every frame behind it until
        // 50 kB had arrived (a watchdog reconnect on a live stream); a file recovered at once.
        let scan = encode_cola_b(b"sSN LMDscandata \x00\x01\x02\x03");
        let mut broken = scan.clone();
        broken[4..8].copy_from_slice(&50_000u32.to_be_bytes());
        let mut d = FrameDecoder::new();
        d.push(&broken);
        assert!(
            d.next_frame().is_none(),
            "nothing to say yet: it may be a long frame"
        );
        // The next frames arrive, byte by byte as a slow link would give them; no finish().
        let mut got = Vec::new();
        for k in 0..3 {
            for b in &encode_cola_b(format!("sSN LMDscandata \x00{k}").as_bytes()) {
                d.push(&[*b]);
                while let Some(item) = d.next_frame() {
                    got.push(item);
                }
            }
        }
        let frames: Vec<_> = got.iter().filter_map(|r| r.as_ref().ok()).collect();
        // The first good frame may wait for the bytes that prove it whole: at least two are out,
        // and the broken one is reported as truncated at offset 0.
        assert!(frames.len() >= 2, "{got:?}");
        assert_eq!(frames[0].payload, b"sSN LMDscandata \x000");
        assert_eq!(frames[0].offset, broken.len() as u64);
        assert!(
            matches!(got[0], Err(FrameIssue::Truncated { offset: 0, length }) if length == broken.len()),
            "{:?}",
            got[0]
        );
        // An idle line settles the last one.
        d.settle();
        while let Some(item) = d.next_frame() {
            got.push(item);
        }
        assert_eq!(got.iter().filter(|r| r.is_ok()).count(), 3, "{got:?}");
        // A real long frame is not cut: its payload holds no whole frame.
        let long = encode_cola_b(&[b"sSN LMDscandata ".as_slice(), &[0x02; 3000]].concat());
        let mut d = FrameDecoder::new();
        for chunk in long.chunks(100) {
            d.push(chunk);
            while let Some(item) = d.next_frame() {
                assert!(item.is_ok(), "{item:?}");
            }
        }
        d.settle();
        assert_eq!(d.next_frame().map(|f| f.unwrap().payload.len()), Some(3016));
    }

    #[test]
    fn reading_into_the_spare_slice_is_the_same_as_pushing() {
        let mut wire = encode_cola_b(b"sRA A \x01");
        wire.extend_from_slice(&encode_cola_b(b"sRA B \x02"));
        let mut d = FrameDecoder::new();
        let mut got = Vec::new();
        for chunk in wire.chunks(5) {
            let spare = d.spare(64);
            spare[..chunk.len()].copy_from_slice(chunk);
            d.filled(chunk.len());
            while let Some(item) = d.next_frame() {
                got.push(item.unwrap().payload);
            }
        }
        assert_eq!(got, [b"sRA A \x01".to_vec(), b"sRA B \x02".to_vec()]);
        // A spare slice never committed is not input.
        let s = d.spare(8);
        s.copy_from_slice(&[2; 8]);
        assert!(d.next_frame().is_none());
        assert_eq!(d.pending(), 0);
        assert_eq!(d.stream_offset(), wire.len() as u64);
    }

    #[test]
    fn impossible_length_resyncs() {
        let mut wire = vec![2, 2, 2, 2, 0xFF, 0xFF, 0xFF, 0xF0];
        wire.extend_from_slice(&encode_cola_b(b"sAN Run \x01"));
        let got = decode_all(&wire);
        assert_eq!(frames(&got), vec![b"sAN Run \x01".to_vec()]);
        assert!(matches!(
            got[0],
            Err(FrameIssue::ImpossibleLength {
                offset: 0,
                length: 0xFFFF_FFF0
            })
        ));
    }

    #[test]
    fn cola_a_frames_and_garbage() {
        let mut wire = b"xx\x02sRA SCdevicestate 1\x03junk".to_vec();
        wire.extend_from_slice(b"\x02sAN Run 1\x03");
        let got = decode_all(&wire);
        assert_eq!(
            frames(&got),
            vec![b"sRA SCdevicestate 1".to_vec(), b"sAN Run 1".to_vec()]
        );
        assert_eq!(
            got[0],
            Err(FrameIssue::Garbage {
                offset: 0,
                length: 2
            })
        );
        assert!(matches!(
            got[2],
            Err(FrameIssue::Garbage {
                offset: 23,
                length: 4
            })
        ));
    }

    #[test]
    fn truncated_cola_a_frame_before_a_new_start_is_dropped() {
        let wire = b"\x02sSN LMDscan\x02sAN Run 1\x03".to_vec();
        let got = decode_all(&wire);
        assert_eq!(frames(&got), vec![b"sAN Run 1".to_vec()]);
        assert_eq!(
            got[0],
            Err(FrameIssue::Truncated {
                offset: 0,
                length: 12
            })
        );
    }

    #[test]
    fn cola_a_may_carry_binary_bytes() {
        let wire = b"\x02sMN mLMPsetscancfg \x00\x00\x13\x88\xff\x02\x01\x03".to_vec();
        let got = decode_all(&wire);
        assert_eq!(
            frames(&got),
            vec![b"sMN mLMPsetscancfg \x00\x00\x13\x88\xff\x02\x01".to_vec()]
        );
        // An STX then four bytes ending in a blank is no frame start unless they are `sXX `.
        let wire = b"\x02sMN x \x02abc \x02sAB\x01 z\x03";
        assert_eq!(
            frames(&decode_all(wire)),
            vec![wire[1..wire.len() - 1].to_vec()]
        );
    }

    #[test]
    fn cola_a_edges_after_another_frame() {
        // A truncated CoLa A frame 6 bytes into the stream: its offset and length are its own.
        let mut wire = b"\x02sAN A\x03".to_vec();
        wire.extend_from_slice(b"\x02sSN LMDscan\x02sAN Run 1\x03");
        let got = decode_all(&wire);
        assert_eq!(
            got[1],
            Err(FrameIssue::Truncated {
                offset: 7,
                length: 12
            })
        );
        // The length cap is on the whole telegram: 14 bytes between STX and ETX make 16 and are
        // taken, 15 are not (named by how far they ran), whatever came before.
        for (body, ok) in [(14, true), (15, false)] {
            let mut wire = b"\x02sAN A\x03".to_vec();
            wire.push(STX);
            wire.extend_from_slice(b"sAN ");
            wire.extend(std::iter::repeat_n(b'x', body - 4));
            wire.push(ETX);
            let mut d = FrameDecoder::with_max_len(16);
            d.push(&wire);
            d.finish();
            let got: Vec<_> = std::iter::from_fn(|| d.next_frame()).collect();
            if ok {
                assert!(matches!(&got[1], Ok(f) if f.wire_len == 16), "{got:?}");
            } else {
                assert_eq!(
                    got[1],
                    Err(FrameIssue::ImpossibleLength {
                        offset: 7,
                        length: 16
                    })
                );
            }
        }
        // Two STX and a letter at the very end: not a start, whatever follows.
        assert_eq!(
            decode_all(b"\x02\x02A"),
            vec![Err(FrameIssue::Garbage {
                offset: 0,
                length: 3
            })]
        );
    }

    #[test]
    fn end_of_input_reports_the_partial_frame() {
        let good = encode_cola_b(b"sAN Run \x01");
        let got = decode_all(&good[..7]);
        assert_eq!(
            got,
            vec![Err(FrameIssue::Truncated {
                offset: 0,
                length: 7
            })]
        );
    }

    #[test]
    fn a_truncated_frame_whose_checksum_matches_by_chance_does_not_swallow_the_next() {
        // "sEN LFErec" cut after 17 bytes, then a login frame: the 12-byte payload the cut header
        // claims ends in the login's magic, and its checksum byte happens to match (02).
        let cut = b"\x02\x02\x02\x02\x00\x00\x00\x0csEN LFEre";
        let login = encode_cola_b(b"sMN SetAccessMode \x03\xf4\x72\x47\x44");
        let mut wire = cut.to_vec();
        wire.extend_from_slice(&login);
        for chunk in [1, 3, wire.len()] {
            let mut d = FrameDecoder::new();
            let mut got = Vec::new();
            for c in wire.chunks(chunk) {
                d.push(c);
                while let Some(item) = d.next_frame() {
                    got.push(item);
                }
            }
            d.finish();
            while let Some(item) = d.next_frame() {
                got.push(item);
            }
            assert_eq!(
                frames(&got),
                vec![login[8..login.len() - 1].to_vec()],
                "chunk {chunk}: {got:?}"
            );
        }
    }

    #[test]
    fn payload_containing_magic_is_not_resynced_inside() {
        let payload = b"sSN LMDscandata \x02\x02\x02\x02\x00\x00\x00\x05".to_vec();
        let wire = encode_cola_b(&payload);
        assert_eq!(frames(&decode_all(&wire)), vec![payload]);
    }
    #[test]
    fn labels_offsets_and_messages_name_what_and_where() {
        assert_eq!(Framing::ColaA.label(), "A");
        assert_eq!(Framing::ColaB.label(), "B");
        assert_eq!(Framing::Compact.label(), "compact");
        let issues = [
            FrameIssue::BadChecksum {
                offset: 11,
                length: 5,
                found: 0x12,
                computed: 0x34,
            },
            FrameIssue::BadCrc {
                offset: 12,
                length: 6,
                found: 0xdead_beef,
                computed: 1,
            },
            FrameIssue::ImpossibleLength {
                offset: 13,
                length: 7,
            },
            FrameIssue::Truncated {
                offset: 14,
                length: 8,
            },
            FrameIssue::Garbage {
                offset: 15,
                length: 9,
            },
        ];
        let offsets: Vec<u64> = issues.iter().map(FrameIssue::offset).collect();
        assert_eq!(offsets, [11, 12, 13, 14, 15]);
        let text: Vec<String> = issues.iter().map(ToString::to_string).collect();
        assert_eq!(
            text[0],
            "CoLa B frame at byte offset 11 (payload 5 bytes): checksum 0x12 on the wire, 0x34 computed; frame dropped"
        );
        assert_eq!(
            text[1],
            "compact telegram at byte offset 12 (6 bytes): CRC-32 0xdeadbeef on the wire, 0x00000001 computed; telegram dropped"
        );
        assert_eq!(
            text[2],
            "frame start at byte offset 13 claims an impossible length (7); resynchronising"
        );
        assert_eq!(
            text[3],
            "frame at byte offset 14 is truncated after 8 bytes; dropped"
        );
        assert_eq!(
            text[4],
            "9 bytes outside any frame at byte offset 15; skipped"
        );
    }

    #[test]
    fn the_buffer_stays_small_however_long_the_stream() {
        let mut payload = b"sSN LMDscandata ".to_vec();
        payload.resize(200, 0x41);
        let frame = encode_cola_b(&payload);
        let mut d = FrameDecoder::new();
        for i in 0..2_000u64 {
            // Half a frame, then the rest: the decoder holds at most what is not yet a frame
            // plus what it may keep before compacting (64 KiB).
            d.push(&frame[..100]);
            assert_eq!(d.next_frame(), None, "frame {i}");
            assert_eq!(d.pending(), 100);
            let spare = d.spare(frame.len());
            spare[..frame.len() - 100].copy_from_slice(&frame[100..]);
            d.filled(frame.len() - 100);
            let f = d.next_frame().unwrap().unwrap();
            assert_eq!(f.offset, i * frame.len() as u64);
            assert_eq!(d.pending(), 0);
            assert_eq!(d.stream_offset(), (i + 1) * frame.len() as u64);
            assert!(
                d.buf.len() <= 64 * 1024 + frame.len(),
                "{} buffered",
                d.buf.len()
            );
        }
        let st = d.stats();
        assert_eq!(
            (st.frames, st.frame_bytes),
            (2_000, 2_000 * frame.len() as u64)
        );
        assert_eq!((st.dropped_bytes, st.resyncs), (0, 0));
    }

    #[test]
    fn filled_commits_what_was_written_and_no_more() {
        let frame = encode_cola_b(b"sRA x");
        let mut d = FrameDecoder::new();
        let spare = d.spare(64);
        spare[..frame.len()].copy_from_slice(&frame);
        d.filled(frame.len());
        assert_eq!(d.pending(), frame.len());
        assert_eq!(d.next_frame().unwrap().unwrap().payload, b"sRA x");
        // More than the slice holds is clamped to it; an uncommitted slice leaves nothing behind.
        let spare = d.spare(4);
        spare.copy_from_slice(b"\x02\x02\x02\x02");
        d.filled(99);
        assert_eq!(d.pending(), 4);
        let _ = d.spare(100);
        assert_eq!(d.next_frame(), None);
        assert_eq!(d.pending(), 4);
        d.push(&frame[4..]);
        let f = d.next_frame().unwrap().unwrap();
        assert_eq!(
            (f.offset, f.payload.as_slice()),
            (frame.len() as u64, &b"sRA x"[..])
        );
    }

    #[test]
    fn reset_drops_what_is_buffered_counts_it_and_moves_the_offsets() {
        let frame = encode_cola_b(b"sSN LMDscandata 1");
        let mut d = FrameDecoder::new();
        d.push(&frame);
        d.push(&frame[..7]);
        assert!(d.next_frame().unwrap().is_ok());
        assert_eq!(d.pending(), 7);
        assert_eq!(d.reset(None), 7);
        assert_eq!(d.pending(), 0);
        let st = d.stats();
        assert_eq!((st.dropped_bytes, st.resyncs), (7, 1));
        // The next bytes continue the stream's offsets.
        d.push(&frame);
        let f = d.next_frame().unwrap().unwrap();
        assert_eq!(f.offset, frame.len() as u64 + 7);
        // Nothing buffered: nothing dropped, no resync counted.
        assert_eq!(d.reset(None), 0);
        assert_eq!(d.stats().resyncs, 1);
        // A gap in a capture: the offsets jump to where the next bytes really are.
        assert_eq!(d.reset(Some(10_000)), 0);
        d.push(&frame);
        assert_eq!(d.next_frame().unwrap().unwrap().offset, 10_000);
        // A reset with an uncommitted spare slice drops the slice, not input.
        d.push(&frame[..3]);
        let _ = d.spare(50);
        assert_eq!(d.reset(None), 3);
    }

    #[test]
    fn stats_count_each_kind_of_damage_once() {
        let good = encode_cola_b(b"sRA FirmwareVersion");
        let mut bad = encode_cola_b(b"sRA SerialNumber");
        let n = bad.len();
        bad[n - 1] ^= 0xFF;
        let mut stream = Vec::new();
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(b"zz"); // garbage after the damage belongs to its resync
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&[0x02, 0x02, 0x02, 0x02, 0xFF, 0xFF, 0xFF, 0xFF]);
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&good[..10]);
        let mut d = FrameDecoder::new();
        d.push(&stream);
        d.finish();
        let items: Vec<_> = std::iter::from_fn(|| d.next_frame()).collect();
        assert_eq!(frames(&items).len(), 3, "{items:?}");
        let st = d.stats();
        assert_eq!(st.frames, 3);
        assert_eq!(st.frame_bytes, 3 * good.len() as u64);
        assert_eq!(st.checksum_errors, 1);
        assert_eq!(st.length_errors, 1);
        assert_eq!(st.truncated, 1);
        assert_eq!(
            st.dropped_bytes,
            (stream.len() - 3 * good.len()) as u64,
            "every byte not in a good frame"
        );
        assert!(st.resyncs >= 3, "{st:?}");
    }
    /// A CoLa B frame of `sRA ` + `tail` + a pad byte chosen so that the checksum is `check`.
    fn cola_b_ending(tail: &[u8], check: u8) -> Vec<u8> {
        let mut payload = [b"sRA ".as_slice(), tail].concat();
        let x = payload.iter().fold(0u8, |a, &b| a ^ b);
        payload.insert(4, x ^ check);
        let wire = encode_cola_b(&payload);
        assert_eq!(*wire.last().unwrap(), check);
        wire
    }

    #[test]
    fn a_frame_ending_in_what_could_begin_a_header_waits_for_the_next_bytes_and_no_other_does() {
        // Could begin a header in the bytes still to come: held until the next read (or settle).
        for (tail, check) in [
            (&b"\x02s"[..], b'A'),   // 02 s A: a CoLa A start so far
            (b"\x02\x02\x02", 0x02), // 02 02 02 02: a magic so far
            (b"\x02\x02\x02\x02\x00\x00\x00", 0x09),
        ] {
            let wire = cola_b_ending(tail, check);
            let mut d = FrameDecoder::new();
            d.push(&wire);
            assert!(d.next_frame().is_none(), "{wire:?} held");
            // The next bytes decide: not a header, so the frame is whole.
            d.push(b"xxxxxxxxxxxx");
            assert!(
                matches!(d.next_frame(), Some(Ok(f)) if f.wire_len == wire.len()),
                "{wire:?}"
            );
            // Or the line goes idle.
            let mut d = FrameDecoder::new();
            d.push(&wire);
            assert!(d.next_frame().is_none());
            d.settle();
            assert!(
                matches!(d.next_frame(), Some(Ok(_))),
                "{wire:?} after settle"
            );
        }
        // Cannot begin one whatever comes: handed out at once.
        for (tail, check) in [
            (&b"\x02sx"[..], b'A'),                      // lower case after `s`
            (b"\x02s", b'a'),                            // …in the checksum byte
            (b"\x02\x02\x41", b'B'),                     // a third byte that is no STX
            (b"\x02\x02\x02\x02\x00\x00\x00\x05", b'x'), // no `s` where the command type goes
        ] {
            let wire = cola_b_ending(tail, check);
            let mut d = FrameDecoder::new();
            d.push(&wire);
            assert!(matches!(d.next_frame(), Some(Ok(_))), "{wire:?} at once");
        }
    }

    #[test]
    fn stx_pairs_overlap() {
        let got: Vec<usize> = stx_pairs(&[2, 2, 2, 2, 2, 0, 2, 2, 9, 2]).collect();
        assert_eq!(got, [0, 1, 2, 3, 6]);
        assert_eq!(stx_pairs(&[2]).count(), 0);
        assert_eq!(stx_pairs(&[]).count(), 0);
    }

    #[test]
    fn a_whole_frame_that_begins_one_byte_into_a_run_of_stx_is_seen_in_one_read() {
        // Regression (fuzzer, stream target): an outer CoLa B frame whose payload holds
        // `02 02 02 02 02` and a whole valid frame starting at the second of them. Fed whole, the
        // inner frame was missed (the pair search skipped overlapping pairs) and the outer one
        // accepted; fed in pieces, the outer was refused. Now both ways give the same frames.
        let inner = encode_cola_b(b"sMN SetAccessMode \x03\xf4\x72\x47\x44");
        let mut payload = b"sMN x".to_vec();
        payload.push(2);
        payload.extend_from_slice(&inner);
        payload.extend_from_slice(b" tail");
        let outer = encode_cola_b(&payload);
        let whole = decode_all(&outer);
        let mut d = FrameDecoder::new();
        let mut pieces = Vec::new();
        for chunk in outer.chunks(3) {
            d.push(chunk);
            while let Some(item) = d.next_frame() {
                pieces.push(item);
            }
        }
        d.finish();
        while let Some(item) = d.next_frame() {
            pieces.push(item);
        }
        // The same frames (garbage is reported per read, so its runs may split differently).
        assert_eq!(frames(&whole), frames(&pieces));
        assert_eq!(
            frames(&whole),
            [inner[8..inner.len() - 1].to_vec()],
            "{whole:?}"
        );
    }
    /// A compact scan telegram of `modules` modules, each with `layers` layers of 3 beams; with
    /// command id 2, an IMU telegram (64 bytes, no modules).
    fn compact(command_id: u32, modules: usize, layers: usize) -> Vec<u8> {
        use crate::compact::{CompactLayer, CompactModule, CompactTelegram};
        if command_id == crate::compact_imu::COMPACT_IMU_COMMAND {
            return crate::CompactImu {
                version: 1,
                acceleration: [0.0, 0.0, 9.81],
                timestamp_transmit_us: (modules * 100 + layers) as u64,
                ..crate::CompactImu::default()
            }
            .encode();
        }
        let layer = CompactLayer {
            distances: vec![vec![1000.0, 2000.0, 3000.0]],
            ..CompactLayer::default()
        };
        let module = CompactModule {
            beam_count: 3,
            echo_count: 1,
            distance_scale: 1.0,
            echo_content: 1,
            layers: vec![layer; layers],
            ..CompactModule::default()
        };
        CompactTelegram {
            command_id,
            telegram_counter: 9,
            version: 4,
            modules: vec![module; modules],
            ..CompactTelegram::default()
        }
        .encode()
        .unwrap()
    }

    /// Every frame and issue of `bytes` fed `chunk` bytes at a time, then finished.
    fn decode_in_chunks(bytes: &[u8], chunk: usize) -> Vec<Result<Frame, FrameIssue>> {
        decoded_in_chunks(bytes, chunk).0
    }

    /// What a decoder fed `bytes` in reads of `chunk`, then finished, gives; and the decoder.
    fn decoded_in_chunks(
        bytes: &[u8],
        chunk: usize,
    ) -> (Vec<Result<Frame, FrameIssue>>, FrameDecoder) {
        let mut d = FrameDecoder::new();
        let mut out = Vec::new();
        for c in bytes.chunks(chunk) {
            d.push(c);
            while let Some(item) = d.next_frame() {
                out.push(item);
            }
        }
        d.finish();
        while let Some(item) = d.next_frame() {
            out.push(item);
        }
        (out, d)
    }

    #[test]
    fn compact_telegrams_frame_by_their_module_chain_in_any_chunks() {
        let b = encode_cola_b(b"sRA A \x01");
        let one = compact(1, 1, 1);
        let three = compact(1, 3, 4);
        let wide = compact(1, 2, 16);
        // An IMU telegram between the scans, as a multiScan interleaves them: 64 bytes.
        let imu = crate::CompactImu {
            version: 1,
            acceleration: [0.1, -0.2, 9.81],
            angular_rate: [0.0, 0.01, 0.5],
            orientation_wxyz: [1.0, 0.0, 0.0, 0.0],
            timestamp_transmit_us: 1_714_564_800_123_456,
        }
        .encode();
        assert_eq!(imu.len(), 64);
        let mut stream = b.clone();
        for t in [&one, &imu, &three, &imu, &wide] {
            stream.extend_from_slice(t);
        }
        stream.extend_from_slice(&b);
        for chunk in [stream.len(), 1, 7, 100] {
            let got = decode_in_chunks(&stream, chunk);
            assert!(got.iter().all(Result::is_ok), "chunks of {chunk}: {got:?}");
            let frames: Vec<Frame> = got.into_iter().map(Result::unwrap).collect();
            assert_eq!(frames.len(), 7);
            let mut at = b.len();
            for (f, t) in frames[1..6].iter().zip([&one, &imu, &three, &imu, &wide]) {
                assert_eq!(f.framing, Framing::Compact);
                assert_eq!(f.offset, at as u64);
                assert_eq!(f.wire_len, t.len());
                assert_eq!(&f.payload, t);
                at += t.len();
            }
            assert_eq!(frames[6].offset, at as u64);
            assert_eq!(frames[6].payload, b"sRA A \x01");
        }
    }

    #[test]
    fn compact_damage_is_named_and_costs_only_its_telegram() {
        let good = compact(1, 2, 2);
        let n = good.len();
        // A bad CRC.
        let mut bad = good.clone();
        bad[40] ^= 1;
        let mut stream = bad.clone();
        stream.extend_from_slice(&good);
        let got = decode_all(&stream);
        assert_eq!(
            got[0],
            Err(FrameIssue::BadCrc {
                offset: 0,
                length: n,
                found: u32::from_le_bytes(good[n - 4..].try_into().unwrap()),
                computed: crc32fast::hash(&bad[..n - 4]),
            })
        );
        assert_eq!(frames(&got), std::slice::from_ref(&good));
        assert_eq!(
            got.iter().find_map(|r| r.as_ref().ok()).unwrap().offset,
            n as u64
        );
        // Cut short at the end of the input.
        let got = decode_all(&good[..n - 1]);
        assert_eq!(
            got[0],
            Err(FrameIssue::Truncated {
                offset: 0,
                length: n - 1
            })
        );
        // Cut inside the module chain, before the next size is there.
        let got = decode_all(&good[..40]);
        assert_eq!(
            got[0],
            Err(FrameIssue::Truncated {
                offset: 0,
                length: 40
            })
        );
        // 65 layers: more than any device has.
        let mut many = good.clone();
        many[32 + 20..32 + 24].copy_from_slice(&65u32.to_le_bytes());
        assert_eq!(
            decode_all(&many)[0],
            Err(FrameIssue::ImpossibleLength {
                offset: 0,
                length: 65
            })
        );
        // A module smaller than its own metadata (2 layers: 32 + 56 + 4 + 8 bytes).
        let mut small = good.clone();
        small[28..32].copy_from_slice(&99u32.to_le_bytes());
        assert_eq!(
            decode_all(&small)[0],
            Err(FrameIssue::ImpossibleLength {
                offset: 0,
                length: 99
            })
        );
        // A module that would run past the frame cap.
        let mut huge = good.clone();
        huge[28..32].copy_from_slice(&(DEFAULT_MAX_FRAME_LEN as u32).to_le_bytes());
        assert_eq!(
            decode_all(&huge)[0],
            Err(FrameIssue::ImpossibleLength {
                offset: 0,
                length: (32 + DEFAULT_MAX_FRAME_LEN + 4) as u64
            })
        );
        // The largest module that fits the cap is waited for, not refused.
        let mut d = FrameDecoder::new();
        let mut fits = compact(1, 1, 2);
        fits[28..32].copy_from_slice(&((DEFAULT_MAX_FRAME_LEN - 36) as u32).to_le_bytes());
        d.push(&fits);
        assert_eq!(d.next_frame(), None);
        // A chain that never ends: every module names another of the same size.
        let mut looped = good[..32].to_vec();
        let m = u32::from_le_bytes(good[28..32].try_into().unwrap()) as usize;
        let mut module = good[32..32 + m].to_vec();
        let next_at = 32 + 28 * 2 + 4;
        module[next_at..next_at + 4].copy_from_slice(&(m as u32).to_le_bytes());
        for _ in 0..300 {
            looped.extend_from_slice(&module);
        }
        assert_eq!(
            decode_all(&looped)[0],
            Err(FrameIssue::ImpossibleLength {
                offset: 0,
                length: (32 + 256 * m + m + 4) as u64
            })
        );
    }

    #[test]
    fn a_payload_ending_in_a_magic_before_the_next_frame_is_one_frame() {
        // Found by the property test below: the magic at the payload's end, two bytes of it and
        // the checksum read as a length, and the next frame's `sRA ` as a command type, made the
        // frame look truncated by a header straddling its end. Whole, it lost the frame.
        for tail in [
            &b"\x02\x02\x02\x02\x02\x02"[..],
            b"\x02\x02\x02\x02\x00\x02",
        ] {
            let first = encode_cola_b(&[b"sRA ".as_slice(), tail].concat());
            let mut stream = first.clone();
            stream.extend_from_slice(&encode_cola_a(b"sRA "));
            for chunk in [stream.len(), 1, 5] {
                let got = decode_in_chunks(&stream, chunk);
                assert_eq!(got.len(), 2, "chunks of {chunk}: {got:?}");
                let f = got[0].as_ref().unwrap();
                assert_eq!(
                    (f.framing, f.offset, f.wire_len),
                    (Framing::ColaB, 0, first.len())
                );
                assert_eq!(got[1].as_ref().unwrap().offset, first.len() as u64);
            }
        }
    }

    #[test]
    fn what_begins_a_frame() {
        let max = 1000;
        assert!(begins_frame(b"\x02sRA ", max));
        assert!(begins_frame(b"\x02sRA\x03", max));
        assert!(!begins_frame(b"\x02sRAx", max));
        assert!(!begins_frame(b"\x02sRa ", max));
        assert!(!begins_frame(b"\x02sRA", max), "too short to tell");
        let b = |len: u32, cmd: &[u8]| [&[STX; 4][..], &len.to_be_bytes(), cmd].concat();
        assert!(begins_frame(&b(1000, b"sRA "), max));
        assert!(!begins_frame(&b(1001, b"sRA "), max), "longer than the cap");
        assert!(!begins_frame(&b(10, b"sRAx"), max));
        assert!(!begins_frame(&b(10, b"sRA"), max));
        // Compact: the command id 1 or 2 (little-endian) where CoLa B has its length.
        for (id, yes) in [(1u32, true), (2, true), (3, false)] {
            let c = [&[STX; 4][..], &id.to_le_bytes()].concat();
            assert_eq!(begins_frame(&c, max), yes, "compact {id}");
        }
    }

    #[test]
    fn a_straddling_start_is_judged_by_its_own_header() {
        // Inside a CoLa B frame, near its end: a header claiming exactly the cap is a real start
        // (the frame is truncated); one claiming more is bytes.
        for (claim, truncated) in [(64u32, true), (65, false)] {
            let mut payload = b"sRA ".to_vec();
            payload.extend_from_slice(&[STX; 4]);
            payload.extend_from_slice(&claim.to_be_bytes());
            payload.extend_from_slice(b"sWN x");
            let mut d = FrameDecoder::with_max_len(64);
            d.push(&encode_cola_b(&payload));
            d.finish();
            let first = d.next_frame().unwrap();
            assert_eq!(
                matches!(
                    first,
                    Err(FrameIssue::Truncated {
                        offset: 0,
                        length: 12
                    })
                ),
                truncated,
                "claim {claim}: {first:?}"
            );
        }
        // A whole inner frame ending exactly where the outer one does, with a checksum that does
        // not match: the outer frame is real.
        let inner_payload = b"sWN abc";
        let mut payload = b"sRA ".to_vec();
        payload.extend_from_slice(&[STX; 4]);
        payload.extend_from_slice(&(inner_payload.len() as u32).to_be_bytes());
        payload.extend_from_slice(inner_payload);
        let outer = encode_cola_b(&payload);
        let inner_xor = inner_payload.iter().fold(0, |a, &b| a ^ b);
        assert_ne!(*outer.last().unwrap(), inner_xor);
        assert_eq!(frames(&decode_all(&outer)), vec![payload]);
        // A CoLa A start (`STX sXX `) with no ETX after it, inside: truncated; `STX sXXy`: bytes.
        for (tail, truncated) in [(&b"\x02sWN x"[..], true), (b"\x02sWNy x", false)] {
            let payload = [b"sRA ".as_slice(), tail].concat();
            let got = decode_all(&encode_cola_b(&payload));
            assert_eq!(
                matches!(got[0], Err(FrameIssue::Truncated { offset: 0, .. })),
                truncated,
                "{got:?}"
            );
        }
    }

    #[test]
    fn straddling_edges() {
        let b = |len: u32| [&[STX; 4][..], &len.to_be_bytes()].concat();
        let truncated_at = |payload: &[u8]| match decode_all(&encode_cola_b(payload))[0] {
            Err(FrameIssue::Truncated { offset: 0, length }) => Some(length),
            _ => None,
        };
        // An inner frame that would end one byte past the outer one: truncated.
        let p = [b"sRA ".as_slice(), &b(6), b"sWN x"].concat();
        assert_eq!(truncated_at(&p), Some(12));
        // A CoLa A start with no ETX after it, though one comes before it: truncated.
        let p = [b"sRA \x03 ".as_slice(), b"\x02sWN x"].concat();
        assert_eq!(truncated_at(&p), Some(14));
        // Two starts: the first in the stream is the one reported, whichever kind comes first.
        let p = [b"sRA ".as_slice(), b"\x02sWN x", &b(100), b"sWN "].concat();
        assert_eq!(truncated_at(&p), Some(12));
        let p = [b"sRA ".as_slice(), &b(100), b"sWN x\x02sWN "].concat();
        assert_eq!(truncated_at(&p), Some(12));
        // A header that begins at the frame's very last byte (its checksum) and runs on.
        let mut wire = cola_b_ending(b"x", STX);
        wire.extend_from_slice(&[STX, STX, STX, 0, 0, 0, 9]);
        wire.extend_from_slice(b"sWN z");
        assert!(matches!(
            decode_all(&wire)[0],
            Err(FrameIssue::Truncated { offset: 0, .. })
        ));
        // Inside a CoLa A frame, `STX sXX ` as the input's last five bytes is a new frame.
        let got = decode_all(b"\x02sSN abc\x02sRA ");
        assert_eq!(
            got[0],
            Err(FrameIssue::Truncated {
                offset: 0,
                length: 8
            })
        );
    }

    #[test]
    fn a_wrong_length_is_found_past_a_header_that_claims_too_much() {
        // Live (no finish): a frame claiming 1000 bytes, then a header claiming 4 GiB (no frame
        // start), then a whole valid frame. The valid one shows the first is broken: no stall.
        let mut wire = [&[STX; 4][..], &1000u32.to_be_bytes(), b"sRA x"].concat();
        wire.extend_from_slice(&[STX; 4]);
        wire.extend_from_slice(&u32::MAX.to_be_bytes());
        wire.extend_from_slice(b"sRA ");
        let good = encode_cola_b(b"sRA ok");
        wire.extend_from_slice(&good);
        let mut d = FrameDecoder::new();
        d.push(&wire);
        assert!(matches!(
            d.next_frame(),
            Some(Err(FrameIssue::Truncated { offset: 0, .. }))
        ));
        let rest: Vec<_> = std::iter::from_fn(|| d.next_frame()).collect();
        assert!(
            rest.iter()
                .any(|r| matches!(r, Ok(f) if f.payload == b"sRA ok")),
            "{rest:?}"
        );
    }

    #[test]
    fn only_the_frames_own_last_bytes_can_hold_it_back() {
        // A lone STX as the very last byte (the checksum): it may begin a header, so wait.
        let wire = cola_b_ending(b"x", STX);
        let mut d = FrameDecoder::new();
        d.push(&wire);
        assert!(d.next_frame().is_none());
        d.settle();
        assert!(matches!(d.next_frame(), Some(Ok(_))));
        // The start of the next frame's magic after it is the next frame's business.
        let wire = cola_b_ending(b"x", b'y');
        let mut d = FrameDecoder::new();
        d.push(&wire);
        d.push(&[STX, STX]);
        assert!(matches!(d.next_frame(), Some(Ok(f)) if f.wire_len == wire.len()));
    }

    #[test]
    fn the_shortest_frames_and_the_longest_are_taken() {
        // A command type alone is a whole payload, in either dialect.
        assert_eq!(frames(&decode_all(b"\x02sAN\x03")), vec![b"sAN".to_vec()]);
        assert_eq!(
            frames(&decode_all(&encode_cola_b(b"sAN"))),
            vec![b"sAN".to_vec()]
        );
        // A CoLa B payload of exactly the cap is taken; one byte more is an impossible length.
        for (extra, ok) in [(0, true), (1, false)] {
            let payload = [b"sRA ".as_slice(), &vec![b'x'; 60 + extra]].concat();
            let mut d = FrameDecoder::with_max_len(64);
            d.push(&encode_cola_b(&payload));
            d.finish();
            let got = d.next_frame().unwrap();
            assert_eq!(got.is_ok(), ok, "{} bytes: {got:?}", payload.len());
        }
    }

    #[test]
    fn compact_limits_are_inclusive() {
        // The cap is on the whole telegram; 64 layers is the most a module may have.
        let t = compact(1, 1, 2);
        for (cap, ok) in [(t.len(), true), (t.len() - 1, false)] {
            let mut d = FrameDecoder::with_max_len(cap);
            d.push(&t);
            d.finish();
            let got = d.next_frame().unwrap();
            assert_eq!(got.is_ok(), ok, "cap {cap}: {got:?}");
        }
        let wide = compact(1, 1, 64);
        assert!(matches!(&decode_all(&wide)[0], Ok(f) if f.wire_len == wide.len()));
    }

    /// A piece of a generated stream.
    #[derive(Debug, Clone)]
    enum Piece {
        ColaA(Vec<u8>),
        ColaB(Vec<u8>),
        Compact(u32, usize, usize),
        Garbage(Vec<u8>),
    }

    fn piece() -> impl proptest::strategy::Strategy<Value = Piece> {
        use proptest::prelude::*;
        prop_oneof![
            // CoLa A: printable text after the command type (no STX or ETX inside).
            proptest::collection::vec(0x20u8..0x7F, 0..40).prop_map(Piece::ColaA),
            // CoLa B: any bytes after the command type, STX, ETX and magic included.
            proptest::collection::vec(prop_oneof![Just(STX), Just(0x03), any::<u8>()], 0..60)
                .prop_map(Piece::ColaB),
            (1u32..=2, 1usize..=2, 1usize..=3).prop_map(|(c, m, l)| Piece::Compact(c, m, l)),
            // Garbage: bytes that cannot begin a frame, STX among them when what follows it
            // cannot either (`02 x`, `02 02 x`).
            proptest::collection::vec(
                prop_oneof![
                    Just(vec![b's']),
                    Just(vec![0x03]),
                    (0x03u8..=0xFF).prop_map(|b| vec![b]),
                    Just(vec![STX, b'x']),
                    Just(vec![STX, STX, b'x']),
                ],
                1..20
            )
            .prop_map(|tokens| Piece::Garbage(tokens.concat())),
        ]
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 300, ..Default::default() })]

        /// Frames of every kind with garbage between them: each frame comes out whole at its
        /// offset, each garbage run is skipped and counted exactly, whatever the chunking (read
        /// whole, one garbage run is one issue; read in pieces, the runs may be split).
        #[test]
        fn frames_and_garbage_come_out_exactly_in_any_chunks(
            pieces in proptest::collection::vec(piece(), 1..12),
            chunk in 1usize..50,
        ) {
            let mut stream = Vec::new();
            let mut want_frames = Vec::new();
            let mut want_garbage = Vec::new();
            let mut last_was_garbage = false;
            for p in &pieces {
                let at = stream.len() as u64;
                let (framing, wire, payload) = match p {
                    Piece::ColaA(text) => {
                        let payload = [b"sRA ".as_slice(), text].concat();
                        (Framing::ColaA, encode_cola_a(&payload), payload)
                    }
                    Piece::ColaB(bytes) => {
                        let payload = [b"sRA ".as_slice(), bytes].concat();
                        (Framing::ColaB, encode_cola_b(&payload), payload)
                    }
                    Piece::Compact(c, m, l) => {
                        let t = compact(*c, *m, *l);
                        (Framing::Compact, t.clone(), t)
                    }
                    Piece::Garbage(g) => {
                        // Two runs in a row are one run.
                        match want_garbage.last_mut() {
                            Some((_, len)) if last_was_garbage => *len += g.len(),
                            _ => want_garbage.push((at, g.len())),
                        }
                        stream.extend_from_slice(g);
                        last_was_garbage = true;
                        continue;
                    }
                };
                last_was_garbage = false;
                want_frames.push((framing, at, wire.len(), payload));
                stream.extend_from_slice(&wire);
            }
            let total_garbage: usize = want_garbage.iter().map(|g| g.1).sum();
            for c in [stream.len(), chunk] {
                let (got, d) = decoded_in_chunks(&stream, c);
                let frames: Vec<_> = got
                    .iter()
                    .filter_map(|g| g.as_ref().ok())
                    .map(|f| (f.framing, f.offset, f.wire_len, f.payload.clone()))
                    .collect();
                proptest::prop_assert_eq!(&frames, &want_frames, "chunks of {}", c);
                let mut garbage = Vec::new();
                for g in &got {
                    match g {
                        Ok(_) => {}
                        Err(FrameIssue::Garbage { offset, length }) => garbage.push((*offset, *length)),
                        Err(other) => proptest::prop_assert!(false, "chunks of {}: {}", c, other),
                    }
                }
                if c == stream.len() {
                    proptest::prop_assert_eq!(&garbage, &want_garbage);
                } else {
                    // Each reported piece lies inside one run, and together they are all of it.
                    for &(o, l) in &garbage {
                        proptest::prop_assert!(
                            want_garbage.iter().any(|&(wo, wl)| o >= wo && o + l as u64 <= wo + wl as u64),
                            "({}, {}) in {:?}", o, l, want_garbage
                        );
                    }
                    proptest::prop_assert_eq!(garbage.iter().map(|g| g.1).sum::<usize>(), total_garbage);
                }
                let stats = d.stats();
                proptest::prop_assert_eq!(stats.dropped_bytes, total_garbage as u64);
                proptest::prop_assert_eq!(stats.resyncs, garbage.len() as u64);
                proptest::prop_assert_eq!(d.pending(), 0);
            }
        }
    }
}
