//! LMDscandata (`sRA` / `sSN LMDscandata`): one struct for both dialects, read by the counts inside.
//!
//! Field order (CoLa B widths; CoLa A carries the same fields as tokens, see `shared/reference`):
//!
//! ```text
//! version u16 | device number u16 | serial u32 | device status 2×u8 | telegram counter u16
//! scan counter u16 | time since start-up u32 µs | time of transmission u32 µs | inputs 2×u8
//! outputs 2×u8 | layer angle i16 (1/100°) | scan frequency u32 (1/100 Hz)
//! measurement frequency u32 (100 Hz) | encoders u16 × {position u32, speed u16}
//! 16-bit channels u16 × {content 5 chars, scale f32, offset f32, start i32 (1/10000°), step u16, n u16, n × u16}
//! 8-bit channels  u16 × {same header, n × u8}
//! position u16 [6 × f32, rotation type u8, transmit name u8] | name u16 [u8 len + chars]
//! comment u16 [u8 len + chars] | time u16 [year u16, month, day, hour, minute, second u8, µs u32]
//! event u16 [type 4 chars, encoder position u32, time u32 µs, angle i32]   (may be absent entirely)
//! ```

use crate::wire::{ArgError, ArgReader, ArgWriter};

/// One encoder block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Encoder {
    /// Position in ticks: a wrapping u32 (counting backwards from 0 gives 4294967295).
    pub position: u32,
    /// Speed as the device reports it ("ticks/mm" in the listing).
    pub speed: u16,
}

/// What a channel holds, from its 5-character content name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ChannelContent {
    /// `DIST1`…`DIST5`: ranges of echo n (1-based), in mm × scale.
    Dist(u8),
    /// `RSSI1`…`RSSI5`: remission of echo n.
    Rssi(u8),
    /// Anything else (`REFL1`, `ANGL1`, `VANG`…), kept as sent.
    Other(Vec<u8>),
}

impl ChannelContent {
    /// Classifies a content name.
    pub fn from_name(name: &[u8]) -> Self {
        match name {
            [b'D', b'I', b'S', b'T', d @ b'1'..=b'5'] => ChannelContent::Dist(d - b'0'),
            [b'R', b'S', b'S', b'I', d @ b'1'..=b'5'] => ChannelContent::Rssi(d - b'0'),
            other => ChannelContent::Other(other.to_vec()),
        }
    }

    /// The name as sent.
    pub fn name(&self) -> Vec<u8> {
        match self {
            ChannelContent::Dist(n) => format!("DIST{n}").into_bytes(),
            ChannelContent::Rssi(n) => format!("RSSI{n}").into_bytes(),
            ChannelContent::Other(raw) => raw.clone(),
        }
    }

    /// The name as text (bytes above 0x7F mapped one to one).
    pub fn label(&self) -> String {
        latin1(&self.name())
    }
}

/// A data channel: a header and one value per beam.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel<T> {
    /// What the values are.
    pub content: ChannelContent,
    /// Scale factor: value × scale + offset gives mm for DIST.
    pub scale: f32,
    /// Scale offset.
    pub offset: f32,
    /// Angle of the first beam, 1/10000° in the device frame (90° is straight ahead).
    pub start_angle: i32,
    /// Angle between beams, 1/10000°.
    pub step: u16,
    /// One value per beam.
    pub values: Vec<T>,
}

impl<T> Channel<T> {
    /// Start angle in degrees.
    pub fn start_angle_deg(&self) -> f64 {
        f64::from(self.start_angle) / 10_000.0
    }
    /// Step in degrees.
    pub fn step_deg(&self) -> f64 {
        f64::from(self.step) / 10_000.0
    }
}

/// The optional position block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionBlock {
    /// X, Y, Z.
    pub xyz: [f32; 3],
    /// Rotations about X, Y, Z.
    pub rotation: [f32; 3],
    /// Rotation type: 0 none, 1 pitch, 2 roll, 3 free.
    pub rotation_type: u8,
    /// Whether the device name is transmitted.
    pub transmit_name: u8,
}

/// The optional time block: the device's real-time clock (1970 unless someone set it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeviceTime {
    /// Year.
    pub year: u16,
    /// Month, 1–12.
    pub month: u8,
    /// Day, 1–31.
    pub day: u8,
    /// Hour.
    pub hour: u8,
    /// Minute.
    pub minute: u8,
    /// Second.
    pub second: u8,
    /// Microsecond.
    pub microsecond: u32,
}

/// The optional event block (fast digital input).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EventInfo {
    /// Event type, e.g. `FDIN`.
    pub kind: Vec<u8>,
    /// Encoder position at the event.
    pub encoder_position: u32,
    /// Device time of the event, µs since power-up.
    pub time_us: u32,
    /// Scan angle at the event, 1/10000°.
    pub angle: i32,
}

/// One LMDscandata telegram, every field.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScanData {
    /// Telegram version (1; the LMS511 sends 0).
    pub version: u16,
    /// Device number set in SOPAS.
    pub device_number: u16,
    /// Serial number.
    pub serial: u32,
    /// Device status, two bytes as sent (LMS1xx/5xx send `01 00` while working normally).
    pub device_status: [u8; 2],
    /// +1 per telegram handed to the interface.
    pub telegram_counter: u16,
    /// +1 per scan made: a gap means a lost scan.
    pub scan_counter: u16,
    /// µs since power-up at the scan's zero index (wraps every 71.6 min).
    pub time_since_startup_us: u32,
    /// µs since power-up when the scan was handed to the output buffer.
    pub time_of_transmission_us: u32,
    /// Digital inputs, low byte (input 1) first.
    pub input_status: [u8; 2],
    /// Digital outputs, low byte first.
    pub output_status: [u8; 2],
    /// Layer angle in 1/100° (MRS); 0 on single-layer devices.
    pub layer_angle: i16,
    /// Scan frequency in 1/100 Hz.
    pub scan_frequency: u32,
    /// Measurement (shot) frequency in 100 Hz units.
    pub measurement_frequency: u32,
    /// Encoder blocks.
    pub encoders: Vec<Encoder>,
    /// 16-bit channels (DIST, 16-bit RSSI, …).
    pub channels_16bit: Vec<Channel<u16>>,
    /// 8-bit channels (8-bit RSSI).
    pub channels_8bit: Vec<Channel<u8>>,
    /// Position block.
    pub position: Option<PositionBlock>,
    /// Device name.
    pub device_name: Option<Vec<u8>>,
    /// Comment.
    pub comment: Option<Vec<u8>>,
    /// Time block.
    pub timestamp: Option<DeviceTime>,
    /// Event block.
    pub event: Option<EventInfo>,
    /// Whether the event flag itself was present (some telegrams end before it).
    pub event_flag_present: bool,
}

impl ScanData {
    /// Scan frequency in Hz.
    pub fn scan_frequency_hz(&self) -> f64 {
        f64::from(self.scan_frequency) / 100.0
    }

    /// Shot rate in Hz, correcting firmware that reports Hz instead of 100 Hz units.
    pub fn shot_rate_hz(&self) -> f64 {
        if self.measurement_frequency > 10_000 {
            f64::from(self.measurement_frequency)
        } else {
            f64::from(self.measurement_frequency) * 100.0
        }
    }

    /// The channel with the first echo's ranges, if any.
    pub fn dist1(&self) -> Option<&Channel<u16>> {
        self.channels_16bit
            .iter()
            .find(|c| c.content == ChannelContent::Dist(1))
    }

    /// Number of beams (of the first channel).
    pub fn beam_count(&self) -> usize {
        self.channels_16bit
            .first()
            .map(|c| c.values.len())
            .or_else(|| self.channels_8bit.first().map(|c| c.values.len()))
            .unwrap_or(0)
    }

    /// Number of echoes (DIST channels).
    pub fn echo_count(&self) -> usize {
        self.channels_16bit
            .iter()
            .filter(|c| matches!(c.content, ChannelContent::Dist(_)))
            .count()
    }

    /// Reads the arguments after `LMDscandata`.
    pub fn read(r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        let mut s = ScanData {
            version: r.u16("version")?,
            device_number: r.u16("device number")?,
            serial: r.u32("serial number")?,
            device_status: [r.u8("device status")?, r.u8("device status")?],
            telegram_counter: r.u16("telegram counter")?,
            scan_counter: r.u16("scan counter")?,
            time_since_startup_us: r.u32("time since start-up")?,
            time_of_transmission_us: r.u32("time of transmission")?,
            input_status: [r.u8("input status")?, r.u8("input status")?],
            output_status: [r.u8("output status")?, r.u8("output status")?],
            layer_angle: r.i16("layer angle")?,
            scan_frequency: r.u32("scan frequency")?,
            measurement_frequency: r.u32("measurement frequency")?,
            ..ScanData::default()
        };
        let n = r.count("number of encoders", 48)?;
        for _ in 0..n {
            s.encoders.push(Encoder {
                position: r.u32("encoder position")?,
                speed: r.u16("encoder speed")?,
            });
        }
        let n = r.count("number of 16-bit channels", 21 * 8)?;
        for _ in 0..n {
            s.channels_16bit.push(read_channel(
                r,
                "number of data (16-bit)",
                16,
                |r, n, out| r.u16_values("16-bit data", n, out),
            )?);
        }
        let n = r.count("number of 8-bit channels", 21 * 8)?;
        for _ in 0..n {
            s.channels_8bit.push(read_channel(
                r,
                "number of data (8-bit)",
                8,
                |r, n, out| r.u8_values("8-bit data", n, out),
            )?);
        }
        if flag(r, "position flag")? {
            s.position = Some(PositionBlock {
                xyz: [
                    r.f32("position x")?,
                    r.f32("position y")?,
                    r.f32("position z")?,
                ],
                rotation: [
                    r.f32("rotation x")?,
                    r.f32("rotation y")?,
                    r.f32("rotation z")?,
                ],
                rotation_type: r.u8("rotation type")?,
                transmit_name: r.u8("transmit name")?,
            });
        }
        if flag(r, "name flag")? {
            s.device_name = Some(r.string("device name", 8)?);
        }
        if flag(r, "comment flag")? {
            s.comment = Some(r.string("comment", 8)?);
        }
        if flag(r, "time flag")? {
            s.timestamp = Some(DeviceTime {
                year: r.u16("year")?,
                month: r.u8("month")?,
                day: r.u8("day")?,
                hour: r.u8("hour")?,
                minute: r.u8("minute")?,
                second: r.u8("second")?,
                microsecond: r.u32("microsecond")?,
            });
        }
        // Some firmware ends the telegram before the event flag.
        if !r.at_end() {
            s.event_flag_present = true;
            if flag(r, "event flag")? {
                s.event = Some(EventInfo {
                    kind: r.fixed("event type", 4)?,
                    encoder_position: r.u32("event encoder position")?,
                    time_us: r.u32("event time")?,
                    angle: r.i32("event angle")?,
                });
            }
        }
        Ok(s)
    }

    /// Writes the arguments after `LMDscandata`, in the order [`read`](Self::read) expects.
    pub fn write(&self, w: &mut dyn ArgWriter) {
        w.u16(self.version);
        w.u16(self.device_number);
        w.u32(self.serial);
        w.u8(self.device_status[0]);
        w.u8(self.device_status[1]);
        w.u16(self.telegram_counter);
        w.u16(self.scan_counter);
        w.u32(self.time_since_startup_us);
        w.u32(self.time_of_transmission_us);
        w.u8(self.input_status[0]);
        w.u8(self.input_status[1]);
        w.u8(self.output_status[0]);
        w.u8(self.output_status[1]);
        w.i16(self.layer_angle);
        w.u32(self.scan_frequency);
        w.u32(self.measurement_frequency);
        w.u16(self.encoders.len() as u16);
        for e in &self.encoders {
            w.u32(e.position);
            w.u16(e.speed);
        }
        w.u16(self.channels_16bit.len() as u16);
        for c in &self.channels_16bit {
            write_channel(w, c, |w, v| w.u16(v));
        }
        w.u16(self.channels_8bit.len() as u16);
        for c in &self.channels_8bit {
            write_channel(w, c, |w, v| w.u8(v));
        }
        w.u16(u16::from(self.position.is_some()));
        if let Some(p) = &self.position {
            for v in p.xyz.iter().chain(&p.rotation) {
                w.f32(*v);
            }
            w.u8(p.rotation_type);
            w.u8(p.transmit_name);
        }
        w.u16(u16::from(self.device_name.is_some()));
        if let Some(n) = &self.device_name {
            w.string(n, 8);
        }
        w.u16(u16::from(self.comment.is_some()));
        if let Some(c) = &self.comment {
            w.string(c, 8);
        }
        w.u16(u16::from(self.timestamp.is_some()));
        if let Some(t) = &self.timestamp {
            w.u16(t.year);
            w.u8(t.month);
            w.u8(t.day);
            w.u8(t.hour);
            w.u8(t.minute);
            w.u8(t.second);
            w.u32(t.microsecond);
        }
        if self.event_flag_present || self.event.is_some() {
            w.u16(u16::from(self.event.is_some()));
            if let Some(e) = &self.event {
                w.fixed(&e.kind);
                w.u32(e.encoder_position);
                w.u32(e.time_us);
                w.i32(e.angle);
            }
        }
    }
}

/// One channel: the 21-byte header, the count, then `count` values read by `values` in one go.
fn read_channel<T>(
    r: &mut dyn ArgReader,
    count_field: &'static str,
    value_bits: u32,
    values: impl Fn(&mut dyn ArgReader, usize, &mut Vec<T>) -> Result<(), ArgError>,
) -> Result<Channel<T>, ArgError> {
    let content = ChannelContent::from_name(&r.fixed("channel content", 5)?);
    let scale = r.f32("scale factor")?;
    let offset = r.f32("scale offset")?;
    let start_angle = r.i32("start angle")?;
    let step = r.u16("angular step")?;
    let count = r.count(count_field, value_bits)?;
    let mut out = Vec::with_capacity(count);
    values(r, count, &mut out)?;
    let values = out;
    Ok(Channel {
        content,
        scale,
        offset,
        start_angle,
        step,
        values,
    })
}

fn write_channel<T: Copy>(
    w: &mut dyn ArgWriter,
    c: &Channel<T>,
    value: impl Fn(&mut dyn ArgWriter, T),
) {
    w.fixed(&c.content.name());
    w.f32(c.scale);
    w.f32(c.offset);
    w.i32(c.start_angle);
    w.u16(c.step);
    w.u16(c.values.len() as u16);
    for &v in &c.values {
        value(w, v);
    }
}

fn flag(r: &mut dyn ArgReader, field: &'static str) -> Result<bool, ArgError> {
    Ok(r.u16(field)? != 0)
}

/// Bytes as text, each byte one char (lossless for the Latin-1 names SICK devices send).
pub fn latin1(bytes: &[u8]) -> String {
    bytes.iter().map(|&b| b as char).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel<T: Clone>(values: Vec<T>) -> Channel<T> {
        Channel {
            content: ChannelContent::Dist(1),
            scale: 1.0,
            offset: 0.0,
            start_angle: -450_000,
            step: 5000,
            values,
        }
    }

    #[test]
    fn channels_by_name_first_echo_and_echo_count() {
        let named = |content: ChannelContent| Channel {
            content,
            ..channel(vec![0u16; 3])
        };
        assert_eq!(ChannelContent::Dist(2).label(), "DIST2");
        assert_eq!(ChannelContent::Rssi(1).label(), "RSSI1");
        assert_eq!(
            ChannelContent::Other(b"ANGL\xb01".to_vec()).label(),
            "ANGL°1"
        );
        let mut s = ScanData::default();
        assert!(s.dist1().is_none());
        assert_eq!(s.echo_count(), 0);
        s.channels_16bit = vec![
            named(ChannelContent::Rssi(1)),
            named(ChannelContent::Dist(2)),
            named(ChannelContent::Dist(1)),
            named(ChannelContent::Other(b"ANGL1".to_vec())),
        ];
        assert_eq!(
            s.dist1().map(|c| &c.content),
            Some(&ChannelContent::Dist(1))
        );
        assert_eq!(s.echo_count(), 2);
    }

    #[test]
    fn channel_counts_are_checked_against_the_bytes_left_in_cola_b() {
        use crate::wire::{ArgErrorKind, BinReader, BinWriter};
        let bytes = |s: &ScanData| {
            let mut w = BinWriter::default();
            s.write(&mut w);
            w.out
        };
        let none = bytes(&ScanData::default());
        for eight in [false, true] {
            // Where the count is: the first byte in which a scan with one (empty) channel differs.
            let mut one = ScanData::default();
            if eight {
                one.channels_8bit.push(channel(Vec::new()));
            } else {
                one.channels_16bit.push(channel(Vec::new()));
            }
            let with = bytes(&one);
            let at = none.iter().zip(&with).position(|(a, b)| a != b).unwrap();
            // Two channels claimed, 30 bytes left: each takes at least 21 (content 5, scale 4,
            // offset 4, start 4, step 2, count 2), so the count itself is wrong.
            let mut forged = with[..=at].to_vec();
            forged[at] = 2;
            forged.extend_from_slice(&[0u8; 30]);
            let err = ScanData::read(&mut BinReader::new(&forged)).unwrap_err();
            assert_eq!(
                err.kind,
                ArgErrorKind::CountTooLarge(2),
                "8-bit: {eight}: {err:?}"
            );
            assert_eq!(err.offset, at - 1);
        }
    }

    #[test]
    fn angles_rates_and_counts_in_their_units() {
        let c = channel(vec![0u16; 541]);
        assert_eq!(c.start_angle_deg(), -45.0);
        assert_eq!(c.step_deg(), 0.5);
        let mut s = ScanData {
            scan_frequency: 5000,
            measurement_frequency: 270,
            ..ScanData::default()
        };
        assert_eq!(s.scan_frequency_hz(), 50.0);
        // In 100 Hz units up to 10 000 (1 MHz); above, firmware that sends Hz.
        assert_eq!(s.shot_rate_hz(), 27_000.0);
        s.measurement_frequency = 10_000;
        assert_eq!(s.shot_rate_hz(), 1_000_000.0);
        s.measurement_frequency = 27_001;
        assert_eq!(s.shot_rate_hz(), 27_001.0);
        // Beams: the first 16-bit channel, else the first 8-bit one, else none.
        assert_eq!(s.beam_count(), 0);
        s.channels_8bit.push(channel(vec![0u8; 7]));
        assert_eq!(s.beam_count(), 7);
        s.channels_16bit.push(c);
        assert_eq!(s.beam_count(), 541);
    }
}
