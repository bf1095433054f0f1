//! Requests a driver sends (and that a device, or the dump tool, reads back).

use crate::command::CommandType;
use crate::config_types::{OutputRange, ScanConfig, ScanDataConfig};
use crate::wire::{ArgError, ArgReader, ArgWriter};

/// The default user level for LMS1xx/LMS5xx/TiM5xx/TiM7xx: 3, "authorized client".
pub const DEFAULT_USER_LEVEL: u8 = 3;
/// The "authorized client" password hash of LMS1xx/LMS5xx/TiM5xx/TiM7xx.
pub const HASH_AUTHORIZED_CLIENT: u32 = 0xF472_4744;
/// The "authorized client" hash of the TiM7xxS safety variants.
pub const HASH_AUTHORIZED_CLIENT_SAFETY: u32 = 0x6FD6_2C05;
/// The "maintenance" (level 2) hash.
pub const HASH_MAINTENANCE: u32 = 0xB21A_CE26;
/// The "service" (level 4) hash.
pub const HASH_SERVICE: u32 = 0x81BE_23AA;

/// A request, typed where the driver knows it.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// `sMN SetAccessMode <level u8> <hash u32>`: log in.
    SetAccessMode {
        /// User level (3 = authorized client).
        level: u8,
        /// Password hash.
        password_hash: u32,
    },
    /// `sRN <name>`: read a variable (DeviceIdent, FirmwareVersion, SCdevicestate, LMDscandata…).
    Read(String),
    /// `sMN mLMPsetscancfg`: set frequency and resolution.
    SetScanConfig(ScanConfig),
    /// `sWN LMDscandatacfg`: what each scan carries (the encoder flag lives here).
    WriteScanDataConfig(ScanDataConfig),
    /// `sWN LMPoutputRange`: crop the output window.
    WriteOutputRange(OutputRange),
    /// `sWN FREchoFilter <u8>`: 0 first, 1 all, 2 last echo.
    WriteEchoFilter(u8),
    /// `sWN LICencset <u8>`: encoder mode (0 off, 1 single increment, 2/3 direction).
    WriteEncoderSetting(u8),
    /// `sWN LICencres <f32>`: encoder resolution.
    WriteEncoderResolution(f32),
    /// `sWN LICsrc <u8>`: increment source (0 fixed speed, 1 encoder).
    WriteIncrementSource(u8),
    /// `sMN LMCstartmeas`.
    StartMeasurement,
    /// `sMN LMCstopmeas`.
    StopMeasurement,
    /// `sMN Run`: apply settings and log out.
    Run,
    /// `sEN <event> <u8>`: (un)subscribe an event such as LMDscandata.
    Subscribe {
        /// The event name.
        event: String,
        /// Subscribe (true) or unsubscribe.
        on: bool,
    },
    /// Any other request, kept raw.
    Other {
        /// Its command type.
        kind: CommandType,
        /// Its name.
        name: String,
        /// Its argument bytes, as on the wire.
        args: Vec<u8>,
    },
}

impl Request {
    /// Command type and name.
    pub fn header(&self) -> (CommandType, &str) {
        use CommandType::*;
        match self {
            Request::SetAccessMode { .. } => (Smn, "SetAccessMode"),
            Request::Read(name) => (Srn, name),
            Request::SetScanConfig(_) => (Smn, "mLMPsetscancfg"),
            Request::WriteScanDataConfig(_) => (Swn, "LMDscandatacfg"),
            Request::WriteOutputRange(_) => (Swn, "LMPoutputRange"),
            Request::WriteEchoFilter(_) => (Swn, "FREchoFilter"),
            Request::WriteEncoderSetting(_) => (Swn, "LICencset"),
            Request::WriteEncoderResolution(_) => (Swn, "LICencres"),
            Request::WriteIncrementSource(_) => (Swn, "LICsrc"),
            Request::StartMeasurement => (Smn, "LMCstartmeas"),
            Request::StopMeasurement => (Smn, "LMCstopmeas"),
            Request::Run => (Smn, "Run"),
            Request::Subscribe { event, .. } => (Sen, event),
            Request::Other { kind, name, .. } => (*kind, name),
        }
    }

    /// Writes the arguments.
    pub fn write_args(&self, w: &mut dyn ArgWriter) {
        match self {
            Request::SetAccessMode {
                level,
                password_hash,
            } => {
                w.u8(*level);
                w.u32(*password_hash);
            }
            Request::Read(_)
            | Request::StartMeasurement
            | Request::StopMeasurement
            | Request::Run => {}
            Request::SetScanConfig(c) => c.write(w),
            Request::WriteScanDataConfig(c) => c.write(w),
            Request::WriteOutputRange(r) => r.write(w),
            Request::WriteEchoFilter(v)
            | Request::WriteEncoderSetting(v)
            | Request::WriteIncrementSource(v) => w.u8(*v),
            Request::WriteEncoderResolution(v) => w.f32(*v),
            Request::Subscribe { on, .. } => w.u8(u8::from(*on)),
            Request::Other { args, .. } => {
                if !args.is_empty() {
                    w.raw(args)
                }
            }
        }
    }

    /// Reads a request from its command type, name and arguments. Unknown names become [`Request::Other`].
    pub fn read(kind: CommandType, name: &str, r: &mut dyn ArgReader) -> Result<Self, ArgError> {
        use CommandType::*;
        let read = match (kind, name) {
            (Smn, "SetAccessMode") => Request::SetAccessMode {
                level: r.u8("user level")?,
                password_hash: r.u32("password hash")?,
            },
            (Srn, _) if r.at_end() => Request::Read(name.to_owned()),
            (Smn, "mLMPsetscancfg") => Request::SetScanConfig(ScanConfig::read(r)?),
            (Swn, "LMDscandatacfg") => Request::WriteScanDataConfig(ScanDataConfig::read(r)?),
            (Swn, "LMPoutputRange") => Request::WriteOutputRange(OutputRange::read(r)?),
            (Swn, "FREchoFilter") => Request::WriteEchoFilter(r.u8("echo filter")?),
            (Swn, "LICencset") => Request::WriteEncoderSetting(r.u8("encoder setting")?),
            (Swn, "LICencres") => Request::WriteEncoderResolution(r.f32("encoder resolution")?),
            (Swn, "LICsrc") => Request::WriteIncrementSource(r.u8("increment source")?),
            (Smn, "LMCstartmeas") if r.at_end() => Request::StartMeasurement,
            (Smn, "LMCstopmeas") if r.at_end() => Request::StopMeasurement,
            (Smn, "Run") if r.at_end() => Request::Run,
            (Sen, _) => Request::Subscribe {
                event: name.to_owned(),
                on: r.u8("subscribe flag")? != 0,
            },
            _ => Request::Other {
                kind,
                name: name.to_owned(),
                args: r.rest(),
            },
        };
        crate::wire::all_read(r)?;
        Ok(read)
    }
}
