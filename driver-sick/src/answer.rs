//! Answers a driver needs, typed; every other answer is kept raw.

use crate::command::CommandType;
use crate::config_types::{OutputRange, ScanConfig, ScanDataConfig};
use crate::wire::{ArgError, ArgReader, ArgWriter};

/// `SCdevicestate` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceState {
    /// 0: busy (seen during start-up).
    Busy,
    /// 1: ready.
    Ready,
    /// 2: error.
    Error,
    /// Anything else.
    Other(u8),
}

impl From<u8> for DeviceState {
    fn from(v: u8) -> Self {
        match v {
            0 => DeviceState::Busy,
            1 => DeviceState::Ready,
            2 => DeviceState::Error,
            other => DeviceState::Other(other),
        }
    }
}

impl DeviceState {
    /// The wire value.
    pub fn code(self) -> u8 {
        match self {
            DeviceState::Busy => 0,
            DeviceState::Ready => 1,
            DeviceState::Error => 2,
            DeviceState::Other(v) => v,
        }
    }
}

/// `STlms`: the LMS status block. The CoLa B widths are not confirmed on hardware (no recording has
/// one): status u16, temperature flag u8, time and date as u16-length strings, three LED words u16.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LmsStatus {
    /// 0 undefined, 1 init, 2 config, 3 idle, 4 rotating, 5 in preparation, 6 ready, 7 measurement.
    pub status: u16,
    /// Temperature out of range.
    pub temperature_out_of_range: bool,
    /// Device time, "HH:MM:SS".
    pub time: Vec<u8>,
    /// Device date, "DD.MM.YY".
    pub date: Vec<u8>,
    /// The three LED states.
    pub leds: [u16; 3],
}

/// An answer, typed where the driver needs it.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// `sAN SetAccessMode <u8>`: 1 granted, 0 refused.
    AccessMode {
        /// Whether the login worked.
        granted: bool,
    },
    /// `sRA DeviceIdent <string> <string>` (also the legacy `sRA 0` answer to `sRI 0`).
    DeviceIdent {
        /// Device type, e.g. "LMS1xx".
        name: Vec<u8>,
        /// Its version string.
        version: Vec<u8>,
    },
    /// `sRA FirmwareVersion <string>`.
    FirmwareVersion(Vec<u8>),
    /// `sRA SerialNumber <string>`.
    SerialNumber(Vec<u8>),
    /// `sRA LocationName <string>`.
    LocationName(Vec<u8>),
    /// `sRA SCdevicestate <u8>`.
    DeviceState(DeviceState),
    /// `sRA STlms …`.
    LmsStatus(LmsStatus),
    /// `sRA ODoprh <u32>`: operating hours in 1/10 h.
    OperatingHours(u32),
    /// `sRA ODpwrc <u32>`: power-on count.
    PowerOnCount(u32),
    /// `sRA LMPscancfg`.
    ScanConfig(ScanConfig),
    /// `sAN mLMPsetscancfg <status u8> <config>`: status 0 is OK.
    SetScanConfig {
        /// 0 OK, 1 frequency, 2 resolution, 3 resolution and area, 4 area, 5 other error.
        status: u8,
        /// What the device now uses.
        config: ScanConfig,
    },
    /// `sRA LMDscandatacfg`.
    ScanDataConfig(ScanDataConfig),
    /// `sRA LMPoutputRange`.
    OutputRange(OutputRange),
    /// `sAN LMCstartmeas <u8>`: 0 OK, 1 not allowed.
    StartMeasurement {
        /// The status byte.
        status: u8,
    },
    /// `sAN LMCstopmeas <u8>`.
    StopMeasurement {
        /// The status byte.
        status: u8,
    },
    /// `sAN Run <u8>`: 1 OK.
    Run {
        /// Whether the settings were applied.
        ok: bool,
    },
    /// `sEA <event> <u8>`: subscription state.
    EventSubscription {
        /// The event.
        event: String,
        /// Whether it is now on.
        on: bool,
    },
    /// `sWA <name>`: write acknowledged.
    WriteAck(String),
    /// `sFA <code>` (CoLa A) or `sFA` + u16 (CoLa B).
    Error {
        /// The SOPAS error code; [`crate::sopas_error_name`] names it.
        code: u16,
    },
    /// Any other answer, kept raw.
    Other {
        /// Its command type.
        kind: CommandType,
        /// Its name.
        name: String,
        /// Its argument bytes, as on the wire.
        args: Vec<u8>,
    },
}

impl Answer {
    /// Command type and name (`sFA` has no name).
    pub fn header(&self) -> (CommandType, &str) {
        use CommandType::*;
        match self {
            Answer::AccessMode { .. } => (San, "SetAccessMode"),
            Answer::DeviceIdent { .. } => (Sra, "DeviceIdent"),
            Answer::FirmwareVersion(_) => (Sra, "FirmwareVersion"),
            Answer::SerialNumber(_) => (Sra, "SerialNumber"),
            Answer::LocationName(_) => (Sra, "LocationName"),
            Answer::DeviceState(_) => (Sra, "SCdevicestate"),
            Answer::LmsStatus(_) => (Sra, "STlms"),
            Answer::OperatingHours(_) => (Sra, "ODoprh"),
            Answer::PowerOnCount(_) => (Sra, "ODpwrc"),
            Answer::ScanConfig(_) => (Sra, "LMPscancfg"),
            Answer::SetScanConfig { .. } => (San, "mLMPsetscancfg"),
            Answer::ScanDataConfig(_) => (Sra, "LMDscandatacfg"),
            Answer::OutputRange(_) => (Sra, "LMPoutputRange"),
            Answer::StartMeasurement { .. } => (San, "LMCstartmeas"),
            Answer::StopMeasurement { .. } => (San, "LMCstopmeas"),
            Answer::Run { .. } => (San, "Run"),
            Answer::EventSubscription { event, .. } => (Sea, event),
            Answer::WriteAck(name) => (Swa, name),
            Answer::Error { .. } => (Sfa, ""),
            Answer::Other { kind, name, .. } => (*kind, name),
        }
    }

    /// Reads an answer. Unknown names become [`Answer::Other`]; a known name with bad arguments is an error.
    pub fn read(kind: CommandType, name: &str, r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        use CommandType::*;
        let read = match (kind, name) {
            (Sfa, _) => Answer::Error {
                code: r.u16("error code")?,
            },
            (San | Sma, "SetAccessMode") => Answer::AccessMode {
                granted: r.u8("access granted")? != 0,
            },
            (Sra, "DeviceIdent" | "0") => Answer::DeviceIdent {
                name: r.string("device name", 16)?,
                version: r.string("device version", 16)?,
            },
            (Sra, "FirmwareVersion") => Answer::FirmwareVersion(r.string("firmware version", 16)?),
            (Sra, "SerialNumber") => Answer::SerialNumber(r.string("serial number", 16)?),
            (Sra, "LocationName") => Answer::LocationName(r.string("location name", 16)?),
            (Sra, "SCdevicestate") => Answer::DeviceState(r.u8("device state")?.into()),
            (Sra, "STlms") => Answer::LmsStatus(LmsStatus {
                status: r.u16("status")?,
                temperature_out_of_range: r.u8("temperature flag")? != 0,
                time: r.string("time", 16)?,
                date: r.string("date", 16)?,
                leds: [r.u16("LED 1")?, r.u16("LED 2")?, r.u16("LED 3")?],
            }),
            (Sra, "ODoprh") => Answer::OperatingHours(r.u32("operating hours")?),
            (Sra, "ODpwrc") => Answer::PowerOnCount(r.u32("power-on count")?),
            (Sra, "LMPscancfg") => Answer::ScanConfig(ScanConfig::read(r)?),
            (San | Sma, "mLMPsetscancfg") => Answer::SetScanConfig {
                status: r.u8("status code")?,
                config: ScanConfig::read(r)?,
            },
            (Sra, "LMDscandatacfg") => Answer::ScanDataConfig(ScanDataConfig::read(r)?),
            (Sra, "LMPoutputRange") => Answer::OutputRange(OutputRange::read(r)?),
            (San, "LMCstartmeas") => Answer::StartMeasurement {
                status: r.u8("status")?,
            },
            (San, "LMCstopmeas") => Answer::StopMeasurement {
                status: r.u8("status")?,
            },
            (San, "Run") => Answer::Run {
                ok: r.u8("run status")? != 0,
            },
            (Sea, _) if !r.at_end() => Answer::EventSubscription {
                event: name.to_owned(),
                on: r.u8("subscription state")? != 0,
            },
            (Swa, _) if r.at_end() => Answer::WriteAck(name.to_owned()),
            _ => Answer::Other {
                kind,
                name: name.to_owned(),
                args: r.rest(),
            },
        };
        crate::wire::all_read(r)?;
        Ok(read)
    }

    /// Writes the arguments.
    pub fn write_args(&self, w: &mut dyn ArgWriter) {
        match self {
            Answer::AccessMode { granted } => w.u8(u8::from(*granted)),
            Answer::DeviceIdent { name, version } => {
                w.string(name, 16);
                w.string(version, 16);
            }
            Answer::FirmwareVersion(s) | Answer::SerialNumber(s) | Answer::LocationName(s) => {
                w.string(s, 16)
            }
            Answer::DeviceState(s) => w.u8(s.code()),
            Answer::LmsStatus(s) => {
                w.u16(s.status);
                w.u8(u8::from(s.temperature_out_of_range));
                w.string(&s.time, 16);
                w.string(&s.date, 16);
                for led in s.leds {
                    w.u16(led);
                }
            }
            Answer::OperatingHours(v) | Answer::PowerOnCount(v) => w.u32(*v),
            Answer::ScanConfig(c) => c.write(w),
            Answer::SetScanConfig { status, config } => {
                w.u8(*status);
                config.write(w);
            }
            Answer::ScanDataConfig(c) => c.write(w),
            Answer::OutputRange(r) => r.write(w),
            Answer::StartMeasurement { status } | Answer::StopMeasurement { status } => {
                w.u8(*status)
            }
            Answer::Run { ok } => w.u8(u8::from(*ok)),
            Answer::EventSubscription { on, .. } => w.u8(u8::from(*on)),
            Answer::WriteAck(_) => {}
            Answer::Error { code } => w.u16(*code),
            Answer::Other { args, .. } => {
                if !args.is_empty() {
                    w.raw(args)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::frame::decode_all;
    use crate::telegram::{Body, Telegram};

    fn answer(cola_a: &[u8]) -> Answer {
        let mut wire = vec![2];
        wire.extend_from_slice(cola_a);
        wire.push(3);
        let frame = decode_all(&wire).remove(0).unwrap();
        let t = Telegram::decode(&frame).unwrap();
        assert_eq!(t.encode(), wire, "writes back to its bytes");
        match t.body {
            Body::Answer(a) => a,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn documented_answers_read_as_their_types() {
        // The LMS500 manual's status answer: measuring, temperature fine, LEDs off.
        assert_eq!(
            answer(b"sRA STlms 7 0 8 00:00:00 8 01.01.06 0 0 0"),
            Answer::LmsStatus(LmsStatus {
                status: 7,
                temperature_out_of_range: false,
                time: b"00:00:00".to_vec(),
                date: b"01.01.06".to_vec(),
                leds: [0, 0, 0],
            })
        );
        let Answer::LmsStatus(hot) = answer(b"sRA STlms 3 1 8 12:00:00 8 01.01.06 1 0 2") else {
            panic!()
        };
        assert!(hot.temperature_out_of_range);
        assert_eq!(hot.leds, [1, 0, 2]);
        // 50 Hz, one sector, 0.5° from −45° to 225°.
        let Answer::ScanConfig(c) = answer(b"sRA LMPscancfg 1388 1 1388 FFF92230 225510") else {
            panic!()
        };
        assert_eq!(c.frequency, 5000);
        assert_eq!(c.sectors.len(), 1);
        assert_eq!(
            (
                c.sectors[0].resolution,
                c.sectors[0].start,
                c.sectors[0].stop
            ),
            (5000, -450_000, 2_250_000)
        );
        assert_eq!(
            answer(b"sAN LMCstopmeas 0"),
            Answer::StopMeasurement { status: 0 }
        );
        assert_eq!(
            answer(b"sAN LMCstartmeas 1"),
            Answer::StartMeasurement { status: 1 }
        );
        assert_eq!(answer(b"sAN Run 0"), Answer::Run { ok: false });
        assert_eq!(
            answer(b"sAN SetAccessMode 0"),
            Answer::AccessMode { granted: false }
        );
        assert_eq!(
            answer(b"sRA FirmwareVersion 5 V3.13"),
            Answer::FirmwareVersion(b"V3.13".to_vec())
        );
        assert_eq!(
            answer(b"sEA LMDscandata 0"),
            Answer::EventSubscription {
                event: "LMDscandata".into(),
                on: false
            }
        );
    }

    #[test]
    fn acks_and_subscriptions_of_an_unexpected_shape_are_kept_raw() {
        // A write acknowledgement carries nothing; one with arguments is something else.
        assert_eq!(
            answer(b"sWA EIHstCola "),
            Answer::WriteAck("EIHstCola".into())
        );
        assert!(matches!(
            answer(b"sWA EIHstCola 1"),
            Answer::Other {
                kind: CommandType::Swa,
                ..
            }
        ));
        // A subscription answer says on or off; one without is something else.
        assert!(matches!(
            answer(b"sEA LMDscandata "),
            Answer::Other {
                kind: CommandType::Sea,
                ..
            }
        ));
    }

    #[test]
    fn device_states_keep_their_wire_values() {
        assert_eq!(DeviceState::from(0), DeviceState::Busy);
        assert_eq!(DeviceState::from(1), DeviceState::Ready);
        assert_eq!(DeviceState::from(2), DeviceState::Error);
        assert_eq!(DeviceState::from(7), DeviceState::Other(7));
        for v in 0..=u8::MAX {
            assert_eq!(DeviceState::from(v).code(), v);
        }
    }
}
