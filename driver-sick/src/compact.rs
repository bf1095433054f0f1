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

struct Le<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Le<'_> {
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
    fn u8(&mut self, f: &'static str) -> Result<u8, CompactError> {
        Ok(self.take::<1>(f)?[0])
    }
    fn u16(&mut self, f: &'static str) -> Result<u16, CompactError> {
        Ok(u16::from_le_bytes(self.take(f)?))
    }
    fn u32(&mut self, f: &'static str) -> Result<u32, CompactError> {
        Ok(u32::from_le_bytes(self.take(f)?))
    }
    fn u64(&mut self, f: &'static str) -> Result<u64, CompactError> {
        Ok(u64::from_le_bytes(self.take(f)?))
    }
    fn f32(&mut self, f: &'static str) -> Result<f32, CompactError> {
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
        let mut t = CompactTelegram {
            command_id: r.u32("command id")?,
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
    let _reserved = r.u8("reserved")?;
    let has_dist = echo_content & 1 != 0;
    let has_rssi = echo_content & 2 != 0;
    let has_props = beam_content & 1 != 0;
    let has_theta = beam_content & 2 != 0;
    let per_beam = echoes * (2 * usize::from(has_dist) + 2 * usize::from(has_rssi))
        + usize::from(has_props)
        + 2 * usize::from(has_theta);
    let need = beams.saturating_mul(layers).saturating_mul(per_beam);
    if need > b.len() - r.pos {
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
