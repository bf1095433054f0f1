//! Configuration records that appear both in requests and in answers.

use crate::wire::{ArgError, ArgErrorKind, ArgReader, ArgWriter};

/// Most sectors a scan or output range has (XD: "always 4 sectors are transmitted" on some devices).
const MAX_SECTORS: usize = 16;

/// One angular sector: resolution and window, all in 1/10000°.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sector {
    /// Angular resolution, 1/10000° (5000 = 0.5°).
    pub resolution: u32,
    /// Start angle, 1/10000° in the device frame (−450000 = −45°).
    pub start: i32,
    /// Stop angle, 1/10000°.
    pub stop: i32,
}

fn read_sectors(r: &mut dyn ArgReader) -> Result<Vec<Sector>, ArgError> {
    let offset = r.offset();
    let n = r.count("number of sectors", 96)?;
    if n > MAX_SECTORS {
        return Err(ArgError {
            field: "number of sectors",
            offset,
            kind: ArgErrorKind::CountTooLarge(n as u32),
        });
    }
    (0..n)
        .map(|_| {
            Ok(Sector {
                resolution: r.u32("angular resolution")?,
                start: r.i32("start angle")?,
                stop: r.i32("stop angle")?,
            })
        })
        .collect()
}

fn write_sectors(w: &mut dyn ArgWriter, sectors: &[Sector]) {
    w.u16(sectors.len() as u16);
    for s in sectors {
        w.u32(s.resolution);
        w.i32(s.start);
        w.i32(s.stop);
    }
}

/// Scan frequency and sectors (`LMPscancfg`, `mLMPsetscancfg`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ScanConfig {
    /// Scan frequency, 1/100 Hz (5000 = 50 Hz).
    pub frequency: u32,
    /// The sectors (usually one).
    pub sectors: Vec<Sector>,
}

impl ScanConfig {
    /// Reads frequency, sector count, sectors.
    pub fn read(r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        Ok(ScanConfig {
            frequency: r.u32("scan frequency")?,
            sectors: read_sectors(r)?,
        })
    }
    /// Writes frequency, sector count, sectors.
    pub fn write(&self, w: &mut dyn ArgWriter) {
        w.u32(self.frequency);
        write_sectors(w, &self.sectors);
    }
}

/// The output angle window (`LMPoutputRange`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct OutputRange {
    /// The sectors (usually one).
    pub sectors: Vec<Sector>,
}

impl OutputRange {
    /// Reads sector count and sectors.
    pub fn read(r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        Ok(OutputRange {
            sectors: read_sectors(r)?,
        })
    }
    /// Writes sector count and sectors.
    pub fn write(&self, w: &mut dyn ArgWriter) {
        write_sectors(w, &self.sectors);
    }
}

/// What LMDscandata carries (`LMDscandatacfg`, 13 bytes in CoLa B).
///
/// The two "2-byte" fields (data channel, encoder) are two separate bytes, low byte first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanDataConfig {
    /// Output channel bits (echo bitmask): `[low, high]`, e.g. `[0x01, 0]` for echo 1.
    pub data_channel: [u8; 2],
    /// Remission (RSSI) output on.
    pub remission: bool,
    /// Remission resolution: 0 = 8 bit, 1 = 16 bit.
    pub resolution: u8,
    /// Unit of remission (0 = digits).
    pub unit: u8,
    /// Encoder output bits: `[0x01, 0]` puts the encoder block into every scan.
    pub encoder: [u8; 2],
    /// Position block on.
    pub position: bool,
    /// Device name on.
    pub device_name: bool,
    /// Comment on.
    pub comment: bool,
    /// Time block on.
    pub time: bool,
    /// Output every n-th scan.
    pub output_interval: u16,
}

impl Default for ScanDataConfig {
    fn default() -> Self {
        ScanDataConfig {
            data_channel: [0x01, 0],
            remission: false,
            resolution: 0,
            unit: 0,
            encoder: [0, 0],
            position: false,
            device_name: false,
            comment: false,
            time: true,
            output_interval: 1,
        }
    }
}

impl ScanDataConfig {
    /// Whether the encoder block is on.
    pub fn encoder_enabled(&self) -> bool {
        self.encoder != [0, 0]
    }

    /// Reads the 12 fields.
    pub fn read(r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        Ok(ScanDataConfig {
            data_channel: [r.u8("data channel")?, r.u8("data channel")?],
            remission: r.u8("remission")? != 0,
            resolution: r.u8("resolution")?,
            unit: r.u8("unit")?,
            encoder: [r.u8("encoder")?, r.u8("encoder")?],
            position: r.u8("position")? != 0,
            device_name: r.u8("device name")? != 0,
            comment: r.u8("comment")? != 0,
            time: r.u8("time")? != 0,
            output_interval: r.u16("output interval")?,
        })
    }

    /// Writes the 12 fields.
    pub fn write(&self, w: &mut dyn ArgWriter) {
        w.u8(self.data_channel[0]);
        w.u8(self.data_channel[1]);
        w.u8(u8::from(self.remission));
        w.u8(self.resolution);
        w.u8(self.unit);
        w.u8(self.encoder[0]);
        w.u8(self.encoder[1]);
        w.u8(u8::from(self.position));
        w.u8(u8::from(self.device_name));
        w.u8(u8::from(self.comment));
        w.u8(u8::from(self.time));
        w.u16(self.output_interval);
    }
}

/// `mLMPsetscancfg` status codes.
pub fn set_scan_config_status_name(status: u8) -> &'static str {
    match status {
        0 => "ok",
        1 => "frequency error",
        2 => "resolution error",
        3 => "resolution and scan area error",
        4 => "scan area error",
        5 => "other error",
        _ => "unknown status",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::answer::Answer;
    use crate::frame::{decode_all, encode_cola_a};
    use crate::telegram::{Body, Telegram};

    fn wire(sectors: usize) -> Vec<u8> {
        let mut text = format!("sRA LMPoutputRange {sectors:X}");
        for _ in 0..sectors {
            text.push_str(" 1388 FFF92230 225510");
        }
        encode_cola_a(text.as_bytes())
    }

    fn output_range(sectors: usize) -> Result<Telegram, crate::TelegramError> {
        let frame = decode_all(&wire(sectors)).remove(0).unwrap();
        Telegram::decode(&frame)
    }

    #[test]
    fn up_to_16_sectors_are_read_and_written_back() {
        for n in [0, 1, 4, 16] {
            let t = output_range(n).unwrap();
            let Body::Answer(Answer::OutputRange(r)) = &t.body else {
                panic!("{t:?}")
            };
            assert_eq!(r.sectors.len(), n);
            assert!(r.sectors.iter().all(|s| *s
                == Sector {
                    resolution: 5000,
                    start: -450_000,
                    stop: 2_250_000
                }));
            assert_eq!(t.encode(), wire(n), "written back to its bytes");
        }
        let e = output_range(17).unwrap_err().to_string();
        assert!(e.contains("number of sectors"), "{e}");
        assert!(e.contains("17"), "{e}");
    }

    #[test]
    fn the_encoder_block_is_on_when_either_byte_is_set() {
        let mut c = ScanDataConfig::default();
        assert!(!c.encoder_enabled());
        c.encoder = [1, 0];
        assert!(c.encoder_enabled());
        c.encoder = [0, 1];
        assert!(c.encoder_enabled());
    }

    #[test]
    fn set_scan_config_statuses_have_their_names() {
        let names: Vec<&str> = (0..=6).map(set_scan_config_status_name).collect();
        assert_eq!(
            names,
            [
                "ok",
                "frequency error",
                "resolution error",
                "resolution and scan area error",
                "scan area error",
                "other error",
                "unknown status"
            ]
        );
    }
}
