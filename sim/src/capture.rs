//! Capture files as byte streams: pcap and pcapng (TCP reassembled, retransmissions dropped by
//! sequence number), sick_scan_xd JSON, hex lines and raw CoLa byte streams, detected from content.

use std::collections::BTreeMap;
use std::fmt;

/// One piece of a stream, in capture order.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Which stream (index into [`Capture::flows`]).
    pub flow: usize,
    /// Its bytes, contiguous with the stream's previous segment unless `gap_before`.
    pub bytes: Vec<u8>,
    /// Capture time in seconds, where the format has one.
    pub time_s: Option<f64>,
    /// Bytes are missing before this segment (a TCP segment that was never captured).
    pub gap_before: bool,
    /// Where it came from in the file: "byte offset N" or "element N".
    pub origin: Origin,
}

/// Where a segment came from in its file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// A byte offset in the file (raw streams: the stream offset is the file offset).
    FileOffset(u64),
    /// Packet number n (1-based) of a pcap/pcapng, at this file offset.
    Packet(u64, u64),
    /// Element n (0-based) of a JSON array.
    Element(usize),
    /// Line n (1-based) of a hex file.
    Line(usize),
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::FileOffset(o) => write!(f, "byte offset {o}"),
            Origin::Packet(n, o) => write!(f, "packet {n} at file byte offset {o}"),
            Origin::Element(n) => write!(f, "JSON element {n}"),
            Origin::Line(n) => write!(f, "line {n}"),
        }
    }
}

/// What the file turned out to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Classic libpcap.
    Pcap,
    /// pcapng.
    Pcapng,
    /// sick_scan_xd's pcap_json_converter output (one frame per element).
    SickScanJson,
    /// A JSON list of `[time, "hex"]` UDP payloads (sick_scan_xd's compact UDP recordings).
    UdpJson,
    /// One hex-encoded frame (or chunk) per line.
    HexLines,
    /// Raw bytes as they came off the wire.
    Raw,
}

impl Format {
    /// A short name for messages.
    pub fn label(self) -> &'static str {
        match self {
            Format::Pcap => "pcap",
            Format::Pcapng => "pcapng",
            Format::SickScanJson => "sick_scan_xd JSON",
            Format::UdpJson => "UDP payload JSON",
            Format::HexLines => "hex lines",
            Format::Raw => "raw byte stream",
        }
    }
}

/// A file read into streams.
#[derive(Debug, Clone, Default)]
pub struct Capture {
    /// Stream names ("192.168.0.1:2112 → 192.168.0.100:57104", or "stream").
    pub flows: Vec<String>,
    /// The segments in capture order.
    pub segments: Vec<Segment>,
    /// TCP segments dropped as retransmissions.
    pub retransmissions: u64,
    /// Problems in the container itself (the frames inside are judged later), with where.
    pub problems: Vec<String>,
    /// Per flow: the capture began inside the TCP stream (no SYN seen), so the bytes before the
    /// first frame start are the tail of a frame sent before capturing began, not damage.
    pub mid_stream: Vec<bool>,
    /// Per flow: UDP, so every segment is one datagram framed on its own, and a datagram that holds
    /// no SICK telegram (mDNS, DHCP…) is someone else's traffic, not damage.
    pub datagrams: Vec<bool>,
}

/// Detects the format of a file from its first bytes.
pub fn detect(data: &[u8]) -> Format {
    match data.get(..4) {
        Some([0x0A, 0x0D, 0x0D, 0x0A]) => return Format::Pcapng,
        Some(
            [0xD4, 0xC3, 0xB2, 0xA1]
            | [0xA1, 0xB2, 0xC3, 0xD4]
            | [0x4D, 0x3C, 0xB2, 0xA1]
            | [0xA1, 0xB2, 0x3C, 0x4D],
        ) => {
            return Format::Pcap;
        }
        _ => {}
    }
    let first = data.iter().find(|b| !b.is_ascii_whitespace());
    if matches!(first, Some(b'[' | b'{')) {
        // `[[` + a number is the UDP list; anything else JSON-shaped is sick_scan_xd's layout.
        let rest = data
            .iter()
            .filter(|b| !b.is_ascii_whitespace())
            .take(3)
            .copied()
            .collect::<Vec<u8>>();
        if rest.len() == 3
            && rest[0] == b'['
            && rest[1] == b'['
            && (rest[2].is_ascii_digit() || rest[2] == b'-')
        {
            return Format::UdpJson;
        }
        return Format::SickScanJson;
    }
    let hexish = data
        .iter()
        .all(|b| b.is_ascii_hexdigit() || b.is_ascii_whitespace() || *b == b':');
    if hexish && data.iter().any(u8::is_ascii_hexdigit) {
        return Format::HexLines;
    }
    Format::Raw
}

/// Reads a file's bytes into a capture. Never fails: what cannot be read is listed in `problems`.
pub fn read(data: &[u8]) -> (Format, Capture) {
    let format = detect(data);
    let capture = match format {
        Format::Pcap | Format::Pcapng => read_packets(data, format),
        Format::SickScanJson | Format::UdpJson => read_json(data),
        Format::HexLines => read_hex_lines(data),
        Format::Raw => Capture {
            flows: vec!["stream".into()],
            segments: vec![Segment {
                flow: 0,
                bytes: data.to_vec(),
                time_s: None,
                gap_before: false,
                origin: Origin::FileOffset(0),
            }],
            ..Capture::default()
        },
    };
    (format, capture)
}

fn parse_hex(s: &str) -> Option<Vec<u8>> {
    let digits: Vec<u8> = s
        .bytes()
        .filter(|b| *b != b':' && !b.is_ascii_whitespace())
        .collect();
    if !digits.len().is_multiple_of(2) {
        return None;
    }
    digits
        .chunks(2)
        .map(|p| {
            let hi = (p[0] as char).to_digit(16)?;
            let lo = (p[1] as char).to_digit(16)?;
            Some((hi * 16 + lo) as u8)
        })
        .collect()
}

fn read_hex_lines(data: &[u8]) -> Capture {
    let text = String::from_utf8_lossy(data);
    let mut cap = Capture {
        flows: vec!["stream".into()],
        ..Capture::default()
    };
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match parse_hex(line) {
            Some(bytes) => cap.segments.push(Segment {
                flow: 0,
                bytes,
                time_s: None,
                gap_before: false,
                origin: Origin::Line(i + 1),
            }),
            None => cap.problems.push(format!(
                "line {}: odd number of hex digits; line skipped",
                i + 1
            )),
        }
    }
    cap
}

fn read_json(data: &[u8]) -> Capture {
    let mut cap = Capture {
        flows: vec!["stream".into()],
        ..Capture::default()
    };
    let value: serde_json::Value = match serde_json::from_slice(data) {
        Ok(v) => v,
        Err(e) => {
            cap.problems.push(format!(
                "not valid JSON at line {} column {}: {e}",
                e.line(),
                e.column()
            ));
            return cap;
        }
    };
    let Some(items) = value.as_array() else {
        cap.problems.push("JSON top level is not an array".into());
        return cap;
    };
    for (i, item) in items.iter().enumerate() {
        let (time_s, hex) = match item {
            // [unix time, "hex payload"]
            serde_json::Value::Array(pair) => (
                pair.first().and_then(|t| t.as_f64()),
                pair.get(1).and_then(|h| h.as_str()),
            ),
            serde_json::Value::Object(_) => {
                let layers = item.pointer("/_source/layers");
                let layer = layers.and_then(|l| l.get("tcp").or_else(|| l.get("udp")));
                let hex = layer.and_then(|l| {
                    l.get("tcp.payload")
                        .or_else(|| l.get("udp.payload"))
                        .and_then(|p| p.as_str())
                });
                let time = layer
                    .and_then(|l| l.pointer("/Timestamps/tcp.time_relative"))
                    .and_then(|t| {
                        t.as_str()
                            .and_then(|s| s.parse::<f64>().ok())
                            .or_else(|| t.as_f64())
                    });
                (time, hex)
            }
            _ => (None, None),
        };
        let Some(hex) = hex else {
            cap.problems.push(format!(
                "JSON element {i}: no payload found; element skipped"
            ));
            continue;
        };
        match parse_hex(hex) {
            Some(bytes) => cap.segments.push(Segment {
                flow: 0,
                bytes,
                time_s,
                gap_before: false,
                origin: Origin::Element(i),
            }),
            None => cap.problems.push(format!(
                "JSON element {i}: payload is not hex; element skipped"
            )),
        }
    }
    cap
}

/// One link-layer packet from a pcap or pcapng.
struct Packet<'a> {
    number: u64,
    file_offset: u64,
    time_s: f64,
    link_type: u32,
    data: &'a [u8],
}

fn u16_at(b: &[u8], at: usize, le: bool) -> Option<u16> {
    let s: [u8; 2] = b.get(at..at + 2)?.try_into().ok()?;
    Some(if le {
        u16::from_le_bytes(s)
    } else {
        u16::from_be_bytes(s)
    })
}

fn u32_at(b: &[u8], at: usize, le: bool) -> Option<u32> {
    let s: [u8; 4] = b.get(at..at + 4)?.try_into().ok()?;
    Some(if le {
        u32::from_le_bytes(s)
    } else {
        u32::from_be_bytes(s)
    })
}

fn pcap_packets<'a>(data: &'a [u8], problems: &mut Vec<String>) -> Vec<Packet<'a>> {
    let mut out = Vec::new();
    let le = matches!(
        data.get(..4),
        Some([0xD4, 0xC3, 0xB2, 0xA1] | [0x4D, 0x3C, 0xB2, 0xA1])
    );
    let nanos = matches!(
        data.get(..4),
        Some([0x4D, 0x3C, 0xB2, 0xA1] | [0xA1, 0xB2, 0x3C, 0x4D])
    );
    let Some(link_type) = u32_at(data, 20, le) else {
        problems.push("pcap header truncated at byte offset 0".into());
        return out;
    };
    let mut at = 24usize;
    let mut number = 0;
    while at < data.len() {
        let (Some(sec), Some(frac), Some(caplen)) = (
            u32_at(data, at, le),
            u32_at(data, at + 4, le),
            u32_at(data, at + 8, le),
        ) else {
            problems.push(format!("pcap record header truncated at byte offset {at}"));
            break;
        };
        let start = at + 16;
        let Some(pkt) = data.get(start..start + caplen as usize) else {
            problems.push(format!(
                "pcap packet {} truncated at byte offset {at}",
                number + 1
            ));
            break;
        };
        number += 1;
        let time_s = f64::from(sec) + f64::from(frac) * if nanos { 1e-9 } else { 1e-6 };
        out.push(Packet {
            number,
            file_offset: at as u64,
            time_s,
            link_type,
            data: pkt,
        });
        at = start + caplen as usize;
    }
    out
}

fn pcapng_packets<'a>(data: &'a [u8], problems: &mut Vec<String>) -> Vec<Packet<'a>> {
    let mut out = Vec::new();
    let mut le = true;
    let mut interfaces: Vec<(u32, f64)> = Vec::new();
    let mut at = 0usize;
    let mut number = 0;
    while at < data.len() {
        let Some(raw_type) = u32_at(data, at, true) else {
            problems.push(format!("pcapng block header truncated at byte offset {at}"));
            break;
        };
        if raw_type == 0x0A0D_0D0A {
            match data.get(at + 8..at + 12) {
                Some([0x4D, 0x3C, 0x2B, 0x1A]) => le = true,
                Some([0x1A, 0x2B, 0x3C, 0x4D]) => le = false,
                _ => {
                    problems.push(format!(
                        "pcapng section header at byte offset {at} has no byte-order magic"
                    ));
                    break;
                }
            }
            interfaces.clear();
        }
        let (Some(block_type), Some(len)) = (u32_at(data, at, le), u32_at(data, at + 4, le)) else {
            problems.push(format!("pcapng block header truncated at byte offset {at}"));
            break;
        };
        let len = len as usize;
        if len < 12 || !len.is_multiple_of(4) || at + len > data.len() {
            problems.push(format!(
                "pcapng block at byte offset {at} has an impossible length {len}"
            ));
            break;
        }
        let body = &data[at + 8..at + len - 4];
        match block_type {
            1 => {
                let link = u32::from(u16_at(body, 0, le).unwrap_or(0));
                interfaces.push((link, if_tsresol(body, le)));
            }
            6 => {
                let (Some(iface), Some(th), Some(tl), Some(caplen)) = (
                    u32_at(body, 0, le),
                    u32_at(body, 4, le),
                    u32_at(body, 8, le),
                    u32_at(body, 12, le),
                ) else {
                    problems.push(format!(
                        "pcapng packet block at byte offset {at} is truncated"
                    ));
                    at += len;
                    continue;
                };
                let (link_type, unit) =
                    interfaces.get(iface as usize).copied().unwrap_or((1, 1e-6));
                number += 1;
                match body.get(20..20 + caplen as usize) {
                    Some(pkt) => out.push(Packet {
                        number,
                        file_offset: at as u64,
                        time_s: ((u64::from(th) << 32) | u64::from(tl)) as f64 * unit,
                        link_type,
                        data: pkt,
                    }),
                    None => problems.push(format!("pcapng packet {number} at byte offset {at}: captured length runs past the block")),
                }
            }
            3 => {
                // Simple packet block: no timestamp, interface 0.
                let (link_type, _) = interfaces.first().copied().unwrap_or((1, 1e-6));
                number += 1;
                out.push(Packet {
                    number,
                    file_offset: at as u64,
                    time_s: 0.0,
                    link_type,
                    data: body.get(4..).unwrap_or(&[]),
                });
            }
            _ => {}
        }
        at += len;
    }
    out
}

/// The interface's timestamp unit from its `if_tsresol` option (default µs).
fn if_tsresol(body: &[u8], le: bool) -> f64 {
    let mut at = 8;
    while let (Some(code), Some(len)) = (u16_at(body, at, le), u16_at(body, at + 2, le)) {
        if code == 0 {
            break;
        }
        if code == 9
            && let Some(&v) = body.get(at + 4)
        {
            let exp = i32::from(v & 0x7F);
            return if v & 0x80 == 0 {
                10f64.powi(-exp)
            } else {
                2f64.powi(-exp)
            };
        }
        at += 4 + usize::from(len).div_ceil(4) * 4;
    }
    1e-6
}

/// IPv4 TCP/UDP in a link-layer packet: (protocol, src, sport, dst, dport, seq, syn, payload).
struct L4<'a> {
    tcp: bool,
    key: String,
    seq: u32,
    syn: bool,
    payload: &'a [u8],
}

fn l4<'a>(p: &Packet<'a>) -> Option<L4<'a>> {
    let d = p.data;
    let ip_at = match p.link_type {
        1 => {
            let mut et = u16_at(d, 12, false)?;
            let mut at = 14;
            if et == 0x8100 {
                et = u16_at(d, 16, false)?;
                at = 18;
            }
            if et != 0x0800 {
                return None;
            }
            at
        }
        101 | 228 => 0,
        113 => 16,
        0 | 108 => 4,
        _ => return None,
    };
    let ip = d.get(ip_at..)?;
    if ip.first()? >> 4 != 4 {
        return None;
    }
    let ihl = usize::from(ip[0] & 0x0F) * 4;
    let total = usize::from(u16_at(ip, 2, false)?).min(ip.len());
    let proto = *ip.get(9)?;
    let src = ip.get(12..16)?;
    let dst = ip.get(16..20)?;
    let seg = ip.get(ihl..total)?;
    let addr = |a: &[u8]| format!("{}.{}.{}.{}", a[0], a[1], a[2], a[3]);
    let sport = u16_at(seg, 0, false)?;
    let dport = u16_at(seg, 2, false)?;
    let key = format!("{}:{sport} → {}:{dport}", addr(src), addr(dst));
    match proto {
        6 => {
            let seq = u32_at(seg, 4, false)?;
            let off = usize::from(seg.get(12)? >> 4) * 4;
            let flags = *seg.get(13)?;
            Some(L4 {
                tcp: true,
                key: format!("tcp {key}"),
                seq,
                syn: flags & 0x02 != 0,
                payload: seg.get(off..)?,
            })
        }
        17 => Some(L4 {
            tcp: false,
            key: format!("udp {key}"),
            seq: 0,
            syn: false,
            payload: seg.get(8..)?,
        }),
        _ => None,
    }
}

/// A segment held until the bytes before it arrive: payload, capture time, origin.
type HeldSegment = (Vec<u8>, f64, Origin);

/// Per-flow TCP reassembly state.
#[derive(Default)]
struct TcpFlow {
    /// Next expected sequence number, once known.
    next: Option<u32>,
    /// Segments that came early, by sequence number (relative to `next`).
    early: BTreeMap<u32, HeldSegment>,
}

/// Early segments held before the flow is declared to have a gap.
const MAX_EARLY_SEGMENTS: usize = 64;

fn read_packets(data: &[u8], format: Format) -> Capture {
    let mut cap = Capture::default();
    let packets = match format {
        Format::Pcap => pcap_packets(data, &mut cap.problems),
        _ => pcapng_packets(data, &mut cap.problems),
    };
    let mut flow_ids: BTreeMap<String, usize> = BTreeMap::new();
    let mut tcp: Vec<TcpFlow> = Vec::new();
    for p in &packets {
        let Some(seg) = l4(p) else { continue };
        let flow = *flow_ids.entry(seg.key.clone()).or_insert_with(|| {
            cap.flows.push(seg.key.clone());
            cap.mid_stream.push(seg.tcp && !seg.syn);
            cap.datagrams.push(!seg.tcp);
            tcp.push(TcpFlow::default());
            cap.flows.len() - 1
        });
        let origin = Origin::Packet(p.number, p.file_offset);
        if !seg.tcp {
            if !seg.payload.is_empty() {
                // Each datagram stands alone: a gap marker keeps datagrams from being glued together.
                cap.segments.push(Segment {
                    flow,
                    bytes: seg.payload.to_vec(),
                    time_s: Some(p.time_s),
                    gap_before: false,
                    origin,
                });
            }
            continue;
        }
        let state = &mut tcp[flow];
        if seg.syn {
            state.next = Some(seg.seq.wrapping_add(1));
            continue;
        }
        if seg.payload.is_empty() {
            continue;
        }
        let next = *state.next.get_or_insert(seg.seq);
        let rel = seg.seq.wrapping_sub(next);
        let len = seg.payload.len() as u32;
        if rel >= 1 << 31 {
            // Starts before what we have: a retransmission, perhaps with some new bytes at its end.
            let behind = next.wrapping_sub(seg.seq);
            if behind >= len {
                cap.retransmissions += 1;
                continue;
            }
            push_tcp(
                &mut cap,
                state,
                flow,
                &seg.payload[behind as usize..],
                p.time_s,
                origin,
                false,
            );
        } else if rel == 0 {
            push_tcp(&mut cap, state, flow, seg.payload, p.time_s, origin, false);
        } else {
            if state.early.contains_key(&seg.seq) {
                cap.retransmissions += 1;
            }
            state
                .early
                .insert(seg.seq, (seg.payload.to_vec(), p.time_s, origin));
            if state.early.len() > MAX_EARLY_SEGMENTS {
                // The missing segment is not coming: jump to the earliest held one.
                let first = nearest_early(state);
                if let Some((seq, (bytes, t, o))) = first {
                    state.early.remove(&seq);
                    state.next = Some(seq);
                    push_tcp(&mut cap, state, flow, &bytes, t, o, true);
                }
            }
        }
    }
    // Whatever is still held comes after a gap.
    for (flow, state) in tcp.iter_mut().enumerate() {
        while let Some((seq, (bytes, t, o))) = nearest_early(state) {
            state.early.remove(&seq);
            state.next = Some(seq);
            push_tcp(&mut cap, state, flow, &bytes, t, o, true);
        }
    }
    cap
}

fn nearest_early(state: &TcpFlow) -> Option<(u32, HeldSegment)> {
    let next = state.next.unwrap_or(0);
    state
        .early
        .iter()
        .min_by_key(|(seq, _)| seq.wrapping_sub(next))
        .map(|(s, v)| (*s, v.clone()))
}

fn push_tcp(
    cap: &mut Capture,
    state: &mut TcpFlow,
    flow: usize,
    bytes: &[u8],
    time_s: f64,
    origin: Origin,
    gap: bool,
) {
    let next = state.next.unwrap_or(0);
    state.next = Some(next.wrapping_add(bytes.len() as u32));
    cap.segments.push(Segment {
        flow,
        bytes: bytes.to_vec(),
        time_s: Some(time_s),
        gap_before: gap,
        origin,
    });
    // Early segments that are now in order.
    loop {
        let next = state.next.unwrap_or(0);
        let ready: Vec<u32> = state
            .early
            .keys()
            .copied()
            .filter(|&s| next.wrapping_sub(s) < 1 << 31)
            .collect();
        if ready.is_empty() {
            break;
        }
        for seq in ready {
            if let Some((b, t, o)) = state.early.remove(&seq) {
                let next_now = state.next.unwrap_or(0);
                let behind_now = next_now.wrapping_sub(seq) as usize;
                if behind_now < b.len() {
                    let fresh = &b[behind_now..];
                    state.next = Some(next_now.wrapping_add(fresh.len() as u32));
                    cap.segments.push(Segment {
                        flow,
                        bytes: fresh.to_vec(),
                        time_s: Some(t),
                        gap_before: false,
                        origin: o,
                    });
                } else {
                    cap.retransmissions += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_formats_from_content() {
        assert_eq!(detect(&[0x0A, 0x0D, 0x0D, 0x0A, 0, 0]), Format::Pcapng);
        assert_eq!(detect(&[0xD4, 0xC3, 0xB2, 0xA1]), Format::Pcap);
        assert_eq!(detect(b" [\n {\"_source\": {}}]"), Format::SickScanJson);
        assert_eq!(
            detect(b"[\n  [\n 1694442673.39, \"0202\"]]"),
            Format::UdpJson
        );
        assert_eq!(detect(b"02020202000000\n0a0b\n"), Format::HexLines);
        assert_eq!(detect(b"\x02sRN SCdevicestate\x03"), Format::Raw);
    }

    /// A classic pcap of Ethernet/IPv4/TCP packets carrying `(seq, payload)` from 10.0.0.1:2112.
    fn pcap(segments: &[(u32, &[u8])]) -> Vec<u8> {
        let mut out = vec![
            0xD4, 0xC3, 0xB2, 0xA1, 2, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xFF, 0xFF, 0, 0, 1, 0, 0,
            0,
        ];
        for (i, (seq, payload)) in segments.iter().enumerate() {
            let mut pkt = vec![0u8; 12];
            pkt.extend_from_slice(&[0x08, 0x00]);
            let total = (20 + 20 + payload.len()) as u16;
            pkt.extend_from_slice(&[
                0x45,
                0,
                (total >> 8) as u8,
                total as u8,
                0,
                0,
                0,
                0,
                64,
                6,
                0,
                0,
                10,
                0,
                0,
                1,
                10,
                0,
                0,
                2,
            ]);
            pkt.extend_from_slice(&2112u16.to_be_bytes());
            pkt.extend_from_slice(&50000u16.to_be_bytes());
            pkt.extend_from_slice(&seq.to_be_bytes());
            pkt.extend_from_slice(&[0, 0, 0, 0, 0x50, 0x18, 0xFF, 0xFF, 0, 0, 0, 0]);
            pkt.extend_from_slice(payload);
            out.extend_from_slice(&(i as u32).to_le_bytes());
            out.extend_from_slice(&0u32.to_le_bytes());
            out.extend_from_slice(&(pkt.len() as u32).to_le_bytes());
            out.extend_from_slice(&(pkt.len() as u32).to_le_bytes());
            out.extend_from_slice(&pkt);
        }
        out
    }

    #[test]
    fn tcp_reassembly_orders_segments_and_drops_retransmissions() {
        let data: Vec<u8> = (0u8..40).collect();
        // Near the u32 wrap, out of order, one exact retransmission and one partial overlap.
        let base = u32::MAX - 15;
        let file = pcap(&[
            (base, &data[0..10]),
            (base.wrapping_add(20), &data[20..30]),
            (base.wrapping_add(10), &data[10..20]),
            (base.wrapping_add(10), &data[10..20]),
            (base.wrapping_add(25), &data[25..40]),
        ]);
        let (format, cap) = read(&file);
        assert_eq!(format, Format::Pcap);
        assert!(cap.problems.is_empty(), "{:?}", cap.problems);
        let stream: Vec<u8> = cap.segments.iter().flat_map(|s| s.bytes.clone()).collect();
        assert_eq!(stream, data);
        assert!(cap.segments.iter().all(|s| !s.gap_before));
        assert_eq!(cap.retransmissions, 1);
        assert_eq!(cap.flows, ["tcp 10.0.0.1:2112 → 10.0.0.2:50000"]);
        assert_eq!(cap.mid_stream, [true]);
    }

    #[test]
    fn a_missing_tcp_segment_is_a_gap() {
        let data: Vec<u8> = (0u8..30).collect();
        let mut segs: Vec<(u32, &[u8])> = vec![(100, &data[0..10])];
        // 70 segments after a hole: more than are held waiting for it.
        let tail: Vec<Vec<u8>> = (0..70).map(|i| vec![i as u8; 4]).collect();
        for (i, t) in tail.iter().enumerate() {
            segs.push((120 + 4 * i as u32, t));
        }
        let (_, cap) = read(&pcap(&segs));
        let gaps = cap.segments.iter().filter(|s| s.gap_before).count();
        assert_eq!(gaps, 1);
        let total: usize = cap.segments.iter().map(|s| s.bytes.len()).sum();
        assert_eq!(total, 10 + 70 * 4);
    }

    #[test]
    fn bad_json_names_line_and_column() {
        let (_, cap) = read(b"[\n {\"a\": }\n]");
        assert!(
            cap.problems[0].contains("line 2 column"),
            "{:?}",
            cap.problems
        );
    }
}
