//! picoScan/multiScan "compact" scan telegrams (UDP 2115), little-endian, CRC-32 protected.
//!
//! ```text
//! 0   02 02 02 02
//! 4   command id u32 (1 scan, 2 IMU)     8  telegram counter u64     16 transmit time u64 µs (since 1970)
//! 24  version u32                        28 size of module 0 u32
//! 32  modules, each: segment counter u64, frame number u64, sender id u32, layers L u32, beams u32,
//!     echoes u32, start time u64 × L, stop time u64 × L, phi f32 × L, theta start f32 × L,
//!     theta stop f32 × L, distance scale f32, next module size u32, availability u8,
//!     echo content u8 (bit 0 distance, bit 1 RSSI), beam content u8 (bit 0 properties, bit 1 theta),
//!     reserved u8; then per beam, per layer: echoes × (distance u16 [, RSSI u16]) [, property u8] [, theta u16]
//! end CRC-32 (zlib) over every byte before it, u32 LE
//! ```
//!
//! IMU telegrams (command id 2) share the magic and the CRC but nothing else: see
//! [`crate::compact_imu`].

use std::fmt;

/// One layer's beams in a module.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompactLayer {
    /// Start of the layer's scan, µs (sensor clock).
    pub timestamp_start_us: u64,
    /// End of the layer's scan, µs.
    pub timestamp_stop_us: u64,
    /// Elevation of the layer, rad.
    pub phi: f32,
    /// Azimuth of the first beam, rad.
    pub theta_start: f32,
    /// Azimuth of the last beam, rad.
    pub theta_stop: f32,
    /// `distances[echo][beam]` in mm (already multiplied by the scale).
    pub distances: Vec<Vec<f32>>,
    /// `rssi[echo][beam]`, empty when not sent.
    pub rssi: Vec<Vec<u16>>,
    /// Per-beam azimuth, rad, empty when not sent.
    pub theta: Vec<f32>,
    /// Per-beam property bits, empty when not sent.
    pub properties: Vec<u8>,
}

/// One module (a group of layers).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompactModule {
    /// Segment counter.
    pub segment_counter: u64,
    /// Frame (full turn) number.
    pub frame_number: u64,
    /// Sender id.
    pub sender_id: u32,
    /// Beams per layer.
    pub beam_count: u32,
    /// Echoes per beam.
    pub echo_count: u32,
    /// Distance scaling factor.
    pub distance_scale: f32,
    /// Availability byte.
    pub availability: u8,
    /// Echo content bits: 1 distances, 2 RSSI.
    pub echo_content: u8,
    /// Beam content bits: 1 properties, 2 per-beam azimuth.
    pub beam_content: u8,
    /// The reserved byte after them, as sent.
    pub reserved: u8,
    /// The layers.
    pub layers: Vec<CompactLayer>,
}

/// A compact scan telegram.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompactTelegram {
    /// 1 scan data, 2 IMU.
    pub command_id: u32,
    /// Telegram counter.
    pub telegram_counter: u64,
    /// Transmit time, µs since 1970 (sensor clock).
    pub timestamp_transmit_us: u64,
    /// Format version (3 or 4).
    pub version: u32,
    /// The modules.
    pub modules: Vec<CompactModule>,
}

impl CompactTelegram {
    /// Total beams over all modules, layers and echoes.
    pub fn beam_count(&self) -> usize {
        self.modules
            .iter()
            .flat_map(|m| &m.layers)
            .map(|l| l.distances.iter().map(Vec::len).sum::<usize>())
            .sum()
    }
}

/// Why a compact telegram cannot be written.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompactEncodeError {
    /// A layer's vectors do not match the module's counts and content bits.
    #[error(
        "compact module {module} layer {layer}: `{field}` holds {found} values where the module's counts and content bits say {expected}"
    )]
    Shape {
        /// Module index.
        module: usize,
        /// Layer index.
        layer: usize,
        /// Which vector.
        field: &'static str,
        /// How many it holds.
        found: usize,
        /// How many it should.
        expected: usize,
    },
    /// A module too large for its u32 size field, or more layers than a device sends.
    #[error("compact module {module} is too large to encode")]
    TooLarge {
        /// Module index.
        module: usize,
    },
}

impl CompactTelegram {
    /// Encodes the telegram as a device sends it, CRC included: the inverse of [`Self::decode`]
    /// (distances are divided by the module's scale and rounded to the u16 on the wire, per-beam
    /// azimuths turned back into SICK's `value = rad · 5215 + 16384`).
    pub fn encode(&self) -> Result<Vec<u8>, CompactEncodeError> {
        let modules = self
            .modules
            .iter()
            .enumerate()
            .map(|(i, m)| encode_module(m, i))
            .collect::<Result<Vec<_>, _>>()?;
        // Each module's size as a u32 (checked in `encode_module`), and 0 after the last.
        let sizes: Vec<u32> = modules.iter().map(|m| m.len() as u32).collect();
        let size = |i: usize| Ok::<u32, CompactEncodeError>(sizes.get(i).copied().unwrap_or(0));
        let mut out = Vec::with_capacity(36 + modules.iter().map(Vec::len).sum::<usize>());
        out.extend_from_slice(&[2, 2, 2, 2]);
        out.extend_from_slice(&self.command_id.to_le_bytes());
        out.extend_from_slice(&self.telegram_counter.to_le_bytes());
        out.extend_from_slice(&self.timestamp_transmit_us.to_le_bytes());
        out.extend_from_slice(&self.version.to_le_bytes());
        out.extend_from_slice(&size(0)?.to_le_bytes());
        for (i, mut m) in modules.into_iter().enumerate() {
            // Each module names the size of the next; it sits at a fixed place in its header.
            let at = NEXT_SIZE_AT + LAYER_FIELDS_BYTES * self.modules[i].layers.len();
            m[at..at + 4].copy_from_slice(&size(i + 1)?.to_le_bytes());
            out.extend_from_slice(&m);
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }
}

/// Where a module's "next module size" sits, before the per-layer fields are counted: segment
/// counter, frame number, sender id, layers, beams, echoes, then (per layer) two u64 and three f32,
/// then the distance scale.
const NEXT_SIZE_AT: usize = 8 + 8 + 4 + 4 + 4 + 4 + 4;
const LAYER_FIELDS_BYTES: usize = 8 + 8 + 4 + 4 + 4;

fn encode_module(m: &CompactModule, index: usize) -> Result<Vec<u8>, CompactEncodeError> {
    let has_dist = m.echo_content & 1 != 0;
    let has_rssi = m.echo_content & 2 != 0;
    let has_props = m.beam_content & 1 != 0;
    let has_theta = m.beam_content & 2 != 0;
    let beams = m.beam_count as usize;
    let echoes = m.echo_count as usize;
    if m.layers.len() > 64 || echoes > 16 {
        return Err(CompactEncodeError::TooLarge { module: index });
    }
    for (li, l) in m.layers.iter().enumerate() {
        let shape = |field, found: usize, expected: usize| {
            if found == expected {
                Ok(())
            } else {
                Err(CompactEncodeError::Shape {
                    module: index,
                    layer: li,
                    field,
                    found,
                    expected,
                })
            }
        };
        shape(
            "distances",
            l.distances.len(),
            if has_dist { echoes } else { 0 },
        )?;
        for d in &l.distances {
            shape("distances[echo]", d.len(), beams)?;
        }
        shape("rssi", l.rssi.len(), if has_rssi { echoes } else { 0 })?;
        for r in &l.rssi {
            shape("rssi[echo]", r.len(), beams)?;
        }
        shape(
            "properties",
            l.properties.len(),
            if has_props { beams } else { 0 },
        )?;
        shape("theta", l.theta.len(), if has_theta { beams } else { 0 })?;
    }
    let mut out = Vec::new();
    out.extend_from_slice(&m.segment_counter.to_le_bytes());
    out.extend_from_slice(&m.frame_number.to_le_bytes());
    out.extend_from_slice(&m.sender_id.to_le_bytes());
    out.extend_from_slice(&(m.layers.len() as u32).to_le_bytes());
    out.extend_from_slice(&m.beam_count.to_le_bytes());
    out.extend_from_slice(&m.echo_count.to_le_bytes());
    for l in &m.layers {
        out.extend_from_slice(&l.timestamp_start_us.to_le_bytes());
    }
    for l in &m.layers {
        out.extend_from_slice(&l.timestamp_stop_us.to_le_bytes());
    }
    for l in &m.layers {
        out.extend_from_slice(&l.phi.to_le_bytes());
    }
    for l in &m.layers {
        out.extend_from_slice(&l.theta_start.to_le_bytes());
    }
    for l in &m.layers {
        out.extend_from_slice(&l.theta_stop.to_le_bytes());
    }
    out.extend_from_slice(&m.distance_scale.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // the next module's size, filled in by the caller
    out.extend_from_slice(&[m.availability, m.echo_content, m.beam_content, m.reserved]);
    let raw_distance = |d: f32| {
        let raw = if m.distance_scale != 0.0 && m.distance_scale.is_finite() {
            (d / m.distance_scale).round()
        } else {
            0.0
        };
        // `as` saturates; a distance that was decoded from a u16 always fits.
        raw as u16
    };
    for b in 0..beams {
        for l in &m.layers {
            for e in 0..echoes {
                if has_dist {
                    out.extend_from_slice(&raw_distance(l.distances[e][b]).to_le_bytes());
                }
                if has_rssi {
                    out.extend_from_slice(&l.rssi[e][b].to_le_bytes());
                }
            }
            if has_props {
                out.push(l.properties[b]);
            }
            if has_theta {
                let v = (l.theta[b] * 5215.0 + 16384.0).round() as u16;
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    if u32::try_from(out.len()).is_err() {
        return Err(CompactEncodeError::TooLarge { module: index });
    }
    Ok(out)
}

/// Why a compact telegram cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompactError {
    /// Shorter than a header, or a field runs past the end.
    #[error("compact telegram ends inside `{field}` at byte {offset}")]
    Truncated {
        /// The field being read.
        field: &'static str,
        /// Byte offset in the telegram.
        offset: usize,
    },
    /// Does not start with `02 02 02 02`.
    #[error("compact telegram does not start with 02 02 02 02")]
    NoMagic,
    /// The CRC does not match.
    #[error("compact telegram CRC-32 {found:#010x} on the wire, {computed:#010x} computed")]
    BadCrc {
        /// On the wire.
        found: u32,
        /// Computed.
        computed: u32,
    },
    /// A count that cannot be right.
    #[error("compact telegram field `{field}` at byte {offset} has an impossible value {value}")]
    Impossible {
        /// The field.
        field: &'static str,
        /// Byte offset.
        offset: usize,
        /// Its value.
        value: u64,
    },
}

/// A little-endian reader over a telegram that names the field and offset it stops at.
pub(crate) struct Le<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Le<'a> {
    /// Reads `b` from byte `pos`.
    pub(crate) fn new(b: &'a [u8], pos: usize) -> Self {
        Le { b, pos }
    }

    fn take<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], CompactError> {
        let s = self
            .b
            .get(self.pos..self.pos + N)
            .ok_or(CompactError::Truncated {
                field,
                offset: self.pos,
            })?;
        self.pos += N;
        let mut out = [0u8; N];
        out.copy_from_slice(s);
        Ok(out)
    }
    pub(crate) fn u8(&mut self, f: &'static str) -> Result<u8, CompactError> {
        Ok(self.take::<1>(f)?[0])
    }
    pub(crate) fn u16(&mut self, f: &'static str) -> Result<u16, CompactError> {
        Ok(u16::from_le_bytes(self.take(f)?))
    }
    pub(crate) fn u32(&mut self, f: &'static str) -> Result<u32, CompactError> {
        Ok(u32::from_le_bytes(self.take(f)?))
    }
    pub(crate) fn u64(&mut self, f: &'static str) -> Result<u64, CompactError> {
        Ok(u64::from_le_bytes(self.take(f)?))
    }
    pub(crate) fn f32(&mut self, f: &'static str) -> Result<f32, CompactError> {
        Ok(f32::from_le_bytes(self.take(f)?))
    }
}

impl CompactTelegram {
    /// Decodes one whole telegram (a UDP datagram, or a [`crate::Frame`] payload), CRC checked.
    pub fn decode(bytes: &[u8]) -> Result<Self, CompactError> {
        if bytes.len() < 36 {
            return Err(CompactError::Truncated {
                field: "header",
                offset: bytes.len(),
            });
        }
        if bytes[..4] != [2, 2, 2, 2] {
            return Err(CompactError::NoMagic);
        }
        let body = &bytes[..bytes.len() - 4];
        let mut crc = [0u8; 4];
        crc.copy_from_slice(&bytes[bytes.len() - 4..]);
        let found = u32::from_le_bytes(crc);
        let computed = crc32fast::hash(body);
        if found != computed {
            return Err(CompactError::BadCrc { found, computed });
        }
        let mut r = Le { b: body, pos: 4 };
        let command_id = r.u32("command id")?;
        if command_id == crate::compact_imu::COMPACT_IMU_COMMAND {
            // 64 bytes of IMU data, not a module chain: see `CompactImu` (or `CompactMessage`).
            return Err(CompactError::Impossible {
                field: "command id (2 is an IMU telegram)",
                offset: 4,
                value: u64::from(command_id),
            });
        }
        let mut t = CompactTelegram {
            command_id,
            telegram_counter: r.u64("telegram counter")?,
            timestamp_transmit_us: r.u64("transmit timestamp")?,
            version: r.u32("version")?,
            modules: Vec::new(),
        };
        let mut size = r.u32("module size")? as usize;
        let mut at = 32usize;
        while size > 0 {
            if at + size > body.len() {
                return Err(CompactError::Impossible {
                    field: "module size",
                    offset: at,
                    value: size as u64,
                });
            }
            let (module, next) = decode_module(&body[at..at + size], at)?;
            t.modules.push(module);
            at += size;
            size = next as usize;
        }
        Ok(t)
    }
}

fn decode_module(b: &[u8], base: usize) -> Result<(CompactModule, u32), CompactError> {
    let mut r = Le { b, pos: 0 };
    let segment_counter = r.u64("segment counter")?;
    let frame_number = r.u64("frame number")?;
    let sender_id = r.u32("sender id")?;
    let layers = r.u32("number of layers")? as usize;
    let beams = r.u32("number of beams")? as usize;
    let echoes = r.u32("number of echoes")? as usize;
    let impossible = |field, offset, value: usize| CompactError::Impossible {
        field,
        offset: base + offset,
        value: value as u64,
    };
    if layers > 64 {
        return Err(impossible("number of layers", 20, layers));
    }
    if echoes > 16 {
        return Err(impossible("number of echoes", 28, echoes));
    }
    let mut ls: Vec<CompactLayer> = (0..layers).map(|_| CompactLayer::default()).collect();
    for l in &mut ls {
        l.timestamp_start_us = r.u64("start timestamp")?;
    }
    for l in &mut ls {
        l.timestamp_stop_us = r.u64("stop timestamp")?;
    }
    for l in &mut ls {
        l.phi = r.f32("phi")?;
    }
    for l in &mut ls {
        l.theta_start = r.f32("theta start")?;
    }
    for l in &mut ls {
        l.theta_stop = r.f32("theta stop")?;
    }
    let distance_scale = r.f32("distance scaling factor")?;
    let next = r.u32("next module size")?;
    let availability = r.u8("availability")?;
    let echo_content = r.u8("echo content")?;
    let beam_content = r.u8("beam content")?;
    let reserved = r.u8("reserved")?;
    let has_dist = echo_content & 1 != 0;
    let has_rssi = echo_content & 2 != 0;
    let has_props = beam_content & 1 != 0;
    let has_theta = beam_content & 2 != 0;
    let per_beam = echoes * (2 * usize::from(has_dist) + 2 * usize::from(has_rssi))
        + usize::from(has_props)
        + 2 * usize::from(has_theta);
    // Every beam must take bytes: a beam count with no layers, no echoes or no content would
    // otherwise pass the size check below at any value and make the loop run 4·10⁹ times.
    let need = beams.saturating_mul(layers).saturating_mul(per_beam);
    if (beams > 0 && need == 0) || need > b.len() - r.pos {
        return Err(impossible("number of beams", 24, beams));
    }
    for l in &mut ls {
        if has_dist {
            l.distances = vec![Vec::with_capacity(beams); echoes];
        }
        if has_rssi {
            l.rssi = vec![Vec::with_capacity(beams); echoes];
        }
    }
    for _ in 0..beams {
        for l in &mut ls {
            for e in 0..echoes {
                if has_dist {
                    let d = r.u16("distance")?;
                    l.distances[e].push(f32::from(d) * distance_scale);
                }
                if has_rssi {
                    let v = r.u16("rssi")?;
                    l.rssi[e].push(v);
                }
            }
            if has_props {
                l.properties.push(r.u8("property")?);
            }
            if has_theta {
                // angle = (value − 16384) / 5215 rad, per SICK's reference parser.
                let v = r.u16("theta")?;
                l.theta.push((f32::from(v) - 16384.0) / 5215.0);
            }
        }
    }
    Ok((
        CompactModule {
            segment_counter,
            frame_number,
            sender_id,
            beam_count: beams as u32,
            echo_count: echoes as u32,
            distance_scale,
            availability,
            echo_content,
            beam_content,
            reserved,
            layers: ls,
        },
        next,
    ))
}

impl fmt::Display for CompactTelegram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "compact cmd={} tel={} t={}µs v{} modules={} beams={}",
            self.command_id,
            self.telegram_counter,
            self.timestamp_transmit_us,
            self.version,
            self.modules.len(),
            self.beam_count()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A module with every field distinct, so a swapped or dropped field shows.
    fn module(echo_content: u8, beam_content: u8, layers: usize, beams: usize) -> CompactModule {
        let echoes = 2;
        let scale = 0.25f32;
        CompactModule {
            segment_counter: 0x0102_0304_0506_0708,
            frame_number: 77,
            sender_id: 0xdead_beef,
            beam_count: beams as u32,
            echo_count: echoes,
            distance_scale: scale,
            availability: 1,
            echo_content,
            beam_content,
            reserved: 0,
            layers: (0..layers)
                .map(|l| CompactLayer {
                    timestamp_start_us: 1_000 + l as u64,
                    timestamp_stop_us: 2_000 + l as u64,
                    phi: -0.1 * l as f32,
                    theta_start: -1.5,
                    theta_stop: 1.5,
                    distances: if echo_content & 1 != 0 {
                        (0..echoes)
                            .map(|e| {
                                (0..beams)
                                    .map(|b| (1000 + 10 * b + e as usize + l) as f32 * scale)
                                    .collect()
                            })
                            .collect()
                    } else {
                        Vec::new()
                    },
                    rssi: if echo_content & 2 != 0 {
                        (0..echoes)
                            .map(|e| (0..beams).map(|b| (b * 3 + e as usize) as u16).collect())
                            .collect()
                    } else {
                        Vec::new()
                    },
                    theta: if beam_content & 2 != 0 {
                        // Values on the wire's grid: (v − 16384) / 5215.
                        (0..beams)
                            .map(|b| ((16384 + 100 * b) as f32 - 16384.0) / 5215.0)
                            .collect()
                    } else {
                        Vec::new()
                    },
                    properties: if beam_content & 1 != 0 {
                        (0..beams).map(|b| b as u8).collect()
                    } else {
                        Vec::new()
                    },
                })
                .collect(),
        }
    }

    fn telegram(modules: Vec<CompactModule>) -> CompactTelegram {
        CompactTelegram {
            command_id: 1,
            telegram_counter: 123_456,
            timestamp_transmit_us: 1_700_000_000_000_000,
            version: 4,
            modules,
        }
    }

    /// Recomputes the CRC after a test changed bytes, so the decoder reads the change.
    fn fix_crc(b: &mut [u8]) {
        let n = b.len() - 4;
        let crc = crc32fast::hash(&b[..n]);
        b[n..].copy_from_slice(&crc.to_le_bytes());
    }

    #[test]
    fn every_content_combination_encodes_and_decodes_to_itself() {
        for echo_content in 0..4u8 {
            for beam_content in 0..4u8 {
                if echo_content == 0 && beam_content == 0 {
                    continue; // beams with no content: rejected, see below
                }
                let t = telegram(vec![module(echo_content, beam_content, 3, 5)]);
                let bytes = t.encode().unwrap();
                assert_eq!(CompactTelegram::decode(&bytes), Ok(t.clone()));
                // Size by hand: header 32, module header 36 + 28 per layer + 8, data, CRC 4.
                let per_beam = 2
                    * (2 * usize::from(echo_content & 1) + 2 * usize::from(echo_content >> 1))
                    + usize::from(beam_content & 1)
                    + 2 * usize::from(beam_content >> 1);
                assert_eq!(bytes.len(), 32 + 36 + 28 * 3 + 8 + 5 * 3 * per_beam + 4);
            }
        }
    }

    #[test]
    fn the_header_is_laid_out_as_the_device_sends_it() {
        let t = telegram(vec![module(1, 0, 1, 2)]);
        let b = t.encode().unwrap();
        assert_eq!(&b[..4], &[2, 2, 2, 2]);
        assert_eq!(u32::from_le_bytes(b[4..8].try_into().unwrap()), 1);
        assert_eq!(u64::from_le_bytes(b[8..16].try_into().unwrap()), 123_456);
        assert_eq!(
            u64::from_le_bytes(b[16..24].try_into().unwrap()),
            1_700_000_000_000_000
        );
        assert_eq!(u32::from_le_bytes(b[24..28].try_into().unwrap()), 4);
        let module_size = u32::from_le_bytes(b[28..32].try_into().unwrap()) as usize;
        assert_eq!(32 + module_size + 4, b.len());
        // The first distance: 1000 · 0.25 mm on the wire as 1000, after the 36 + 28 + 8 header.
        let d = 32 + 36 + 28 + 8;
        assert_eq!(u16::from_le_bytes(b[d..d + 2].try_into().unwrap()), 1000);
        let decoded = CompactTelegram::decode(&b).unwrap();
        assert_eq!(decoded.modules[0].layers[0].distances[0][0], 250.0);
        assert_eq!(decoded.beam_count(), 4, "2 beams × 2 echoes × 1 layer");
    }

    #[test]
    fn modules_chain_through_their_next_size_fields() {
        let t = telegram(vec![
            module(3, 3, 2, 4),
            module(1, 0, 1, 7),
            module(2, 1, 4, 1),
        ]);
        let b = t.encode().unwrap();
        let back = CompactTelegram::decode(&b).unwrap();
        assert_eq!(back.modules.len(), 3);
        assert_eq!(back, t);
        // Distances only count: 2 layers × 4 beams × 2 echoes, 7 beams × 2 echoes, none in the third.
        assert_eq!(back.beam_count(), 2 * 4 * 2 + 7 * 2);
    }

    #[test]
    fn a_cut_short_telegram_is_an_error_never_a_panic() {
        let mut b = telegram(vec![module(3, 3, 2, 4)]).encode().unwrap();
        let whole = b.len();
        for cut in (0..whole - 4).rev() {
            b.truncate(cut + 4);
            if b.len() >= 36 {
                fix_crc(&mut b);
            }
            let e = CompactTelegram::decode(&b).unwrap_err();
            match e {
                CompactError::Truncated { offset, .. } => assert!(offset <= b.len(), "{e}"),
                CompactError::Impossible { .. } | CompactError::NoMagic => {}
                CompactError::BadCrc { .. } => panic!("CRC fixed, yet {e}"),
            }
        }
    }

    #[test]
    fn magic_and_crc_are_checked() {
        let t = telegram(vec![module(1, 0, 1, 3)]);
        let mut b = t.encode().unwrap();
        b[40] ^= 0x10;
        assert!(matches!(
            CompactTelegram::decode(&b),
            Err(CompactError::BadCrc { .. })
        ));
        fix_crc(&mut b);
        assert!(CompactTelegram::decode(&b).is_ok());
        b[0] = 3;
        fix_crc(&mut b);
        assert_eq!(CompactTelegram::decode(&b), Err(CompactError::NoMagic));
        assert!(matches!(
            CompactTelegram::decode(&[2, 2, 2, 2]),
            Err(CompactError::Truncated {
                field: "header",
                offset: 4
            })
        ));
    }

    /// Builds a one-module telegram by hand with the given counts, so the counts can be ones the
    /// encoder would refuse.
    fn raw(layers: u32, beams: u32, echoes: u32, echo_content: u8, beam_content: u8) -> Vec<u8> {
        let mut m = Vec::new();
        m.extend_from_slice(&[0u8; 20]);
        m.extend_from_slice(&layers.to_le_bytes());
        m.extend_from_slice(&beams.to_le_bytes());
        m.extend_from_slice(&echoes.to_le_bytes());
        m.extend(std::iter::repeat_n(0u8, 28 * layers.min(64) as usize));
        m.extend_from_slice(&1f32.to_le_bytes());
        m.extend_from_slice(&0u32.to_le_bytes());
        m.extend_from_slice(&[0, echo_content, beam_content, 0]);
        let mut b = vec![2, 2, 2, 2];
        b.extend_from_slice(&[0u8; 24]);
        b.extend_from_slice(&(m.len() as u32).to_le_bytes());
        b.extend_from_slice(&m);
        b.extend_from_slice(&[0u8; 4]);
        fix_crc(&mut b);
        b
    }

    #[test]
    fn beams_that_take_no_bytes_are_rejected_at_once() {
        // Regression: with 0 echoes (or 0 layers, or no content) every beam takes 0 bytes, so the
        // size check passed for any beam count: a 108-byte telegram reserved up to 16 GiB and
        // looped 4·10⁹ times.
        let zero_echoes = raw(1, u32::MAX, 0, 1, 0);
        assert_eq!(zero_echoes.len(), 108);
        let impossible_beams = Err(CompactError::Impossible {
            field: "number of beams",
            offset: 32 + 24,
            value: u64::from(u32::MAX),
        });
        assert_eq!(CompactTelegram::decode(&zero_echoes), impossible_beams);
        assert_eq!(
            CompactTelegram::decode(&raw(0, u32::MAX, 1, 1, 0)),
            impossible_beams
        );
        assert_eq!(
            CompactTelegram::decode(&raw(1, u32::MAX, 1, 0, 0)),
            impossible_beams
        );
        // Zero beams are fine: an empty module.
        let empty = CompactTelegram::decode(&raw(1, 0, 0, 1, 0)).unwrap();
        assert_eq!(empty.modules[0].beam_count, 0);
        // More beams than the bytes hold.
        assert_eq!(
            CompactTelegram::decode(&raw(1, 2, 1, 1, 0)),
            Err(CompactError::Impossible {
                field: "number of beams",
                offset: 56,
                value: 2
            })
        );
        // Counts past what any device sends.
        assert_eq!(
            CompactTelegram::decode(&raw(65, 0, 1, 1, 0)),
            Err(CompactError::Impossible {
                field: "number of layers",
                offset: 52,
                value: 65
            })
        );
        assert_eq!(
            CompactTelegram::decode(&raw(1, 0, 17, 1, 0)),
            Err(CompactError::Impossible {
                field: "number of echoes",
                offset: 60,
                value: 17
            })
        );
    }

    #[test]
    fn a_module_size_past_the_end_is_named() {
        let mut b = telegram(vec![module(1, 0, 1, 3)]).encode().unwrap();
        let n = b.len();
        b[28..32].copy_from_slice(&((n - 32 - 4 + 1) as u32).to_le_bytes());
        fix_crc(&mut b);
        assert_eq!(
            CompactTelegram::decode(&b),
            Err(CompactError::Impossible {
                field: "module size",
                offset: 32,
                value: (n - 32 - 3) as u64
            })
        );
    }

    #[test]
    fn the_largest_counts_a_device_sends_pass_and_one_more_is_refused() {
        // 64 layers and 16 echoes are the limits, both ways.
        let mut m = module(1, 0, 64, 1);
        m.echo_count = 16;
        for l in &mut m.layers {
            l.distances = vec![vec![250.0]; 16];
        }
        let at_limit = telegram(vec![m.clone()]);
        let bytes = at_limit.encode().unwrap();
        assert_eq!(CompactTelegram::decode(&bytes), Ok(at_limit));
        let mut more_echoes = m.clone();
        more_echoes.echo_count = 17;
        for l in &mut more_echoes.layers {
            l.distances.push(vec![250.0]);
        }
        assert_eq!(
            telegram(vec![more_echoes]).encode(),
            Err(CompactEncodeError::TooLarge { module: 0 })
        );
        let mut more_layers = m;
        more_layers.layers.push(more_layers.layers[0].clone());
        assert_eq!(
            telegram(vec![more_layers]).encode(),
            Err(CompactEncodeError::TooLarge { module: 0 })
        );
        // The decoder's side of the same limits: exactly 64 layers, exactly 16 echoes.
        assert!(CompactTelegram::decode(&raw(64, 0, 1, 1, 0)).is_ok());
        assert!(CompactTelegram::decode(&raw(1, 0, 16, 1, 0)).is_ok());
    }

    #[test]
    fn a_telegram_of_only_a_header_has_no_modules() {
        let t = telegram(Vec::new());
        let b = t.encode().unwrap();
        assert_eq!(b.len(), 36, "32 header bytes, module size 0, CRC");
        assert_eq!(CompactTelegram::decode(&b), Ok(t));
        assert_eq!(
            CompactTelegram::decode(&b[..35]),
            Err(CompactError::Truncated {
                field: "header",
                offset: 35
            })
        );
    }

    #[test]
    fn a_zero_or_broken_scale_encodes_distances_as_zero() {
        for scale in [0.0, f32::NAN, f32::INFINITY] {
            let mut m = module(1, 0, 1, 2);
            m.distance_scale = scale;
            let b = telegram(vec![m]).encode().unwrap();
            let d = 32 + 36 + 28 + 8;
            assert_eq!(&b[d..d + 8], &[0; 8], "scale {scale}");
        }
    }

    #[test]
    fn display_names_the_counters_and_the_beams() {
        let t = telegram(vec![module(1, 0, 1, 2)]);
        assert_eq!(
            t.to_string(),
            "compact cmd=1 tel=123456 t=1700000000000000µs v4 modules=1 beams=4"
        );
    }

    #[test]
    fn the_encoder_refuses_layers_that_do_not_match_the_counts() {
        let mut m = module(1, 0, 2, 3);
        m.layers[1].distances[0].pop();
        assert_eq!(
            telegram(vec![m]).encode(),
            Err(CompactEncodeError::Shape {
                module: 0,
                layer: 1,
                field: "distances[echo]",
                found: 2,
                expected: 3
            })
        );
        let mut m = module(1, 1, 1, 3);
        m.layers[0].properties.clear();
        assert!(matches!(
            telegram(vec![m]).encode(),
            Err(CompactEncodeError::Shape {
                field: "properties",
                ..
            })
        ));
    }
}
