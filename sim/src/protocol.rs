//! The simulated device's SOPAS behaviour, sans-IO: a request in, the answers a real device gives out.
//!
//! Rules, as on the real devices:
//! - reading needs no login; every `sWN` needs user level 3 (else `sFA 0A`, write access denied), and so
//!   do the configuring methods (else `sFA 01`, method access denied);
//! - a wrong password hash is answered `sAN SetAccessMode 0` and changes nothing;
//! - configuration written (`mLMPsetscancfg`, `LMDscandatacfg`, `LMPoutputRange`) is read back at once
//!   but only used for scans after `sMN Run`, which also logs out;
//! - an unknown variable gets `sFA 03`, an unknown method `sFA 02`, an unknown event `sFA 0F`;
//! - a request that cannot be read gets an `sFA` too, never silence (see [`refusal`]): arguments
//!   that end early `sFA 08` (buffer underflow, as an LMS answers a malformed `mLMPsetscancfg`), too
//!   many `sFA 07`, a CoLa A token that is not a number `sFA 11`, one too large for its field
//!   `sFA 10`, a value out of range `sFA 04`, and a payload with no command header `sFA 0C`;
//! - the start-up reads of SICK's own driver that pilepose does not model (`field000`…,
//!   `LIDinputstate`) get the bytes the recorded device of that type answered (see [`recorded`]).
//!
//! Answers go back in the dialect the request came in.
//!
//! [`recorded`]: crate::recorded

use crate::device::{DeviceKind, DeviceModel};
use crate::recorded;
use crate::scanner::ScanSettings;
use driver_sick::sopas_error::codes;
use driver_sick::{
    Answer, Body, CommandType, DeviceState as SopasState, Dialect, Frame, Framing, LmsStatus,
    OutputRange, Request, ScanConfig, Sector, Telegram, TelegramError,
};

/// The answer a device gives to a frame that is not a request it can read: an `sFA` with the
/// code for what was wrong, in the frame's dialect. `None` for what is not a CoLa request at all
/// (a compact telegram, or something a client sends that looks like an answer).
pub fn refusal(frame: &Frame, error: &TelegramError) -> Option<Telegram> {
    use driver_sick::wire::ArgErrorKind as K;
    let dialect = match frame.framing {
        Framing::ColaA => Dialect::A,
        Framing::ColaB => Dialect::B,
        Framing::Compact => return None,
    };
    let code = match error {
        TelegramError::NotCola { .. } => return None,
        TelegramError::BadHeader { .. } => codes::UNKNOWN_COLA_COMMAND,
        TelegramError::BadArgument { kind, source, .. } => {
            if kind.direction() != driver_sick::Direction::Request {
                return None;
            }
            match (source.kind, dialect) {
                (K::UnexpectedEnd | K::CountTooLarge(_), _) => codes::BUFFER_UNDERFLOW,
                (K::LeftOver(_), _) => codes::BUFFER_OVERFLOW,
                (K::NotANumber, Dialect::A) => codes::COLA_A_INVALID_CHARACTER,
                (K::OutOfRange, Dialect::A) => codes::COLA_A_VALUE_OVERFLOW,
                (K::NotANumber | K::OutOfRange | K::InvalidValue, _) => {
                    codes::LOCAL_CONDITION_FAILED
                }
            }
        }
    };
    Some(Telegram::answer(dialect, Answer::Error { code }))
}

/// Device state shared by every connection.
#[derive(Debug, Clone)]
pub struct DeviceState {
    /// The model.
    pub model: DeviceModel,
    /// Settings scans use now.
    pub active: ScanSettings,
    /// Settings written but not yet applied by `Run`.
    pub pending: ScanSettings,
    /// Whether the device measures (LMCstartmeas / LMCstopmeas).
    pub measuring: bool,
    /// `LICencset`.
    pub encoder_setting: u8,
    /// `LICencres`.
    pub encoder_resolution: f32,
    /// `LICsrc`.
    pub increment_source: u8,
    /// `FREchoFilter`.
    pub echo_filter: u8,
    /// `EIHstCola` (stored; the simulator answers in the dialect it is addressed in).
    pub host_cola: u8,
}

impl DeviceState {
    /// A device just powered on.
    pub fn new(model: DeviceModel) -> Self {
        let s = ScanSettings::defaults(&model);
        DeviceState {
            model,
            active: s,
            pending: s,
            measuring: true,
            encoder_setting: 0,
            encoder_resolution: 1.0,
            increment_source: 0,
            echo_filter: 2,
            host_cola: 1,
        }
    }
}

/// What the connection must do for a request.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Send this telegram.
    Send(Telegram),
    /// Send one scan as `sRA LMDscandata` (a poll).
    PollScan,
}

/// Per-connection protocol state.
#[derive(Debug, Clone, Default)]
pub struct Responder {
    /// Current user level.
    pub level: u8,
    /// `sEN LMDscandata 1` is on.
    pub streaming: bool,
    /// Other events subscribed (LFErec, LIDoutputstate, LIDinputstate).
    pub events: Vec<String>,
}

/// The recorded `sRN` answers of a device type.
pub fn recorded_reads(kind: DeviceKind) -> &'static [(&'static str, &'static str)] {
    match kind {
        DeviceKind::Lms111 => recorded::LMS111_READS,
        DeviceKind::Lms511 => recorded::LMS511_READS,
        DeviceKind::Tim781 => recorded::TIM781_READS,
    }
}

/// The recorded I/O events of a device type.
pub fn recorded_events(kind: DeviceKind) -> &'static [(&'static str, &'static str)] {
    match kind {
        DeviceKind::Lms111 => recorded::LMS111_EVENTS,
        DeviceKind::Lms511 => recorded::LMS511_EVENTS,
        DeviceKind::Tim781 => recorded::TIM781_EVENTS,
    }
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .filter_map(|i| u8::from_str_radix(s.get(2 * i..2 * i + 2)?, 16).ok())
        .collect()
}

/// Raw recorded CoLa B arguments as a telegram in `dialect`. CoLa A has no byte-exact form for
/// structures pilepose does not model, so each byte becomes one hex token there.
pub fn raw_answer(dialect: Dialect, kind: CommandType, name: &str, hex: &str) -> Telegram {
    let bytes = unhex(hex);
    let args = match dialect {
        Dialect::B => bytes,
        Dialect::A => bytes
            .iter()
            .map(|b| format!("{b:X}"))
            .collect::<Vec<_>>()
            .join(" ")
            .into_bytes(),
    };
    Telegram::answer(
        dialect,
        Answer::Other {
            kind,
            name: name.to_owned(),
            args,
        },
    )
}

fn sector(s: &ScanSettings) -> Sector {
    Sector {
        resolution: s.resolution,
        start: s.start,
        stop: s.stop,
    }
}

impl Responder {
    /// A connection that has not logged in.
    pub fn new() -> Self {
        Self::default()
    }

    /// The answers to one request.
    pub fn handle(&mut self, dev: &mut DeviceState, t: &Telegram) -> Vec<Reply> {
        let d = t.dialect;
        let send = |a: Answer| vec![Reply::Send(Telegram::answer(d, a))];
        let err = |code: u16| send(Answer::Error { code });
        let Body::Request(req) = &t.body else {
            return Vec::new();
        };
        let logged_in = self.level >= 3;
        let m = dev.model.clone();
        match req {
            Request::SetAccessMode {
                level,
                password_hash,
            } => {
                let granted = m.accepts_login(*level, *password_hash);
                if granted {
                    self.level = *level;
                }
                send(Answer::AccessMode { granted })
            }
            Request::Read(name) => match name.as_str() {
                "DeviceIdent" => send(Answer::DeviceIdent {
                    name: m.ident.0.into(),
                    version: m.ident.1.into(),
                }),
                "FirmwareVersion" => send(Answer::FirmwareVersion(m.firmware.into())),
                "SerialNumber" => send(Answer::SerialNumber(m.serial.to_string().into_bytes())),
                "SCdevicestate" => send(Answer::DeviceState(if dev.measuring {
                    SopasState::Ready
                } else {
                    SopasState::Busy
                })),
                "STlms" => send(Answer::LmsStatus(LmsStatus {
                    status: if dev.measuring { 7 } else { 3 },
                    temperature_out_of_range: false,
                    time: b"00:00:00".to_vec(),
                    date: b"01.01.70".to_vec(),
                    leds: [0, 0, 0],
                })),
                "ODoprh" => send(Answer::OperatingHours(m.hours_tenths)),
                "ODpwrc" => send(Answer::PowerOnCount(m.power_ons)),
                "LocationName" => send(Answer::LocationName(m.location.into())),
                "LMPoutputRange" => send(Answer::OutputRange(OutputRange {
                    sectors: vec![sector(&dev.pending)],
                })),
                "LMPscancfg" => send(Answer::ScanConfig(ScanConfig {
                    frequency: dev.pending.frequency,
                    sectors: vec![Sector {
                        resolution: dev.pending.resolution,
                        start: m.fov.0,
                        stop: m.fov.1,
                    }],
                })),
                "LMDscandatacfg" => send(Answer::ScanDataConfig(dev.pending.content)),
                "LMDscandata" if dev.measuring => vec![Reply::PollScan],
                "EIHstCola" => send(Answer::Other {
                    kind: CommandType::Sra,
                    name: "EIHstCola".into(),
                    args: match d {
                        Dialect::B => vec![dev.host_cola],
                        Dialect::A => dev.host_cola.to_string().into_bytes(),
                    },
                }),
                other => match recorded_reads(m.kind).iter().find(|(n, _)| *n == other) {
                    Some((n, hex)) => vec![Reply::Send(raw_answer(d, CommandType::Sra, n, hex))],
                    None => err(codes::VARIABLE_UNKNOWN_INDEX),
                },
            },
            Request::WriteScanDataConfig(_)
            | Request::WriteOutputRange(_)
            | Request::WriteEchoFilter(_)
            | Request::WriteEncoderSetting(_)
            | Request::WriteEncoderResolution(_)
            | Request::WriteIncrementSource(_)
                if !logged_in =>
            {
                err(codes::VARIABLE_WRITE_ACCESS_DENIED)
            }
            Request::WriteScanDataConfig(c) => {
                let mut c = *c;
                if m.rssi_16bit_only {
                    c.resolution = 1;
                }
                if m.rssi_8bit_only {
                    c.resolution = 0;
                }
                dev.pending.content = c;
                send(Answer::WriteAck("LMDscandatacfg".into()))
            }
            Request::WriteOutputRange(r) => {
                let ok = r.sectors.len() == 1
                    && r.sectors[0].start < r.sectors[0].stop
                    && r.sectors[0].start >= m.fov.0 - 10
                    && r.sectors[0].stop <= m.fov.1 + 10
                    && r.sectors[0].resolution == dev.pending.resolution;
                if !ok {
                    return err(codes::LOCAL_CONDITION_FAILED);
                }
                dev.pending.start = r.sectors[0].start;
                dev.pending.stop = r.sectors[0].stop;
                send(Answer::WriteAck("LMPoutputRange".into()))
            }
            Request::WriteEchoFilter(v) => {
                if m.max_echoes < 2 {
                    return err(codes::VARIABLE_UNKNOWN_INDEX);
                }
                if *v > 2 {
                    return err(codes::LOCAL_CONDITION_FAILED);
                }
                dev.echo_filter = *v;
                send(Answer::WriteAck("FREchoFilter".into()))
            }
            Request::WriteEncoderSetting(v) | Request::WriteIncrementSource(v)
                if !m.has_encoder =>
            {
                let _ = v;
                err(codes::VARIABLE_UNKNOWN_INDEX)
            }
            Request::WriteEncoderResolution(_) if !m.has_encoder => {
                err(codes::VARIABLE_UNKNOWN_INDEX)
            }
            Request::WriteEncoderSetting(v) => {
                if *v > 3 {
                    return err(codes::LOCAL_CONDITION_FAILED);
                }
                dev.encoder_setting = *v;
                send(Answer::WriteAck("LICencset".into()))
            }
            Request::WriteEncoderResolution(v) => {
                dev.encoder_resolution = *v;
                send(Answer::WriteAck("LICencres".into()))
            }
            Request::WriteIncrementSource(v) => {
                dev.increment_source = *v;
                send(Answer::WriteAck("LICsrc".into()))
            }
            Request::SetScanConfig(_) | Request::StartMeasurement | Request::StopMeasurement
                if !logged_in =>
            {
                err(codes::METHOD_ACCESS_DENIED)
            }
            Request::SetScanConfig(c) => {
                let (res, start, stop) = c
                    .sectors
                    .first()
                    .map(|s| (s.resolution, s.start, s.stop))
                    .unwrap_or((dev.pending.resolution, 0, 0));
                let status = m.check_mode(c.frequency, res, start, stop);
                if status == 0 {
                    dev.pending.frequency = c.frequency;
                    dev.pending.resolution = res;
                    dev.pending.start = m.fov.0;
                    dev.pending.stop = m.fov.1;
                }
                send(Answer::SetScanConfig {
                    status,
                    config: ScanConfig {
                        frequency: dev.pending.frequency,
                        sectors: vec![Sector {
                            resolution: dev.pending.resolution,
                            start: m.fov.0,
                            stop: m.fov.1,
                        }],
                    },
                })
            }
            Request::StartMeasurement => {
                dev.measuring = true;
                send(Answer::StartMeasurement { status: 0 })
            }
            Request::StopMeasurement => {
                dev.measuring = false;
                send(Answer::StopMeasurement { status: 0 })
            }
            Request::Run => {
                dev.active = dev.pending;
                self.level = 0;
                send(Answer::Run { ok: true })
            }
            Request::Subscribe { event, on } => {
                if event == "LMDscandata" {
                    self.streaming = *on;
                } else if ["LFErec", "LIDoutputstate", "LIDinputstate"].contains(&event.as_str()) {
                    self.events.retain(|e| e != event);
                    if *on {
                        self.events.push(event.clone());
                    }
                } else {
                    return err(codes::EVENT_UNKNOWN_INDEX);
                }
                send(Answer::EventSubscription {
                    event: event.clone(),
                    on: *on,
                })
            }
            Request::Other { kind, name, args } => match (kind, name.as_str()) {
                (CommandType::Swn, _) if !logged_in => err(codes::VARIABLE_WRITE_ACCESS_DENIED),
                (CommandType::Swn, "EIHstCola") => {
                    dev.host_cola = args
                        .last()
                        .map(|&b| if b == b'0' || b == 0 { 0 } else { 1 })
                        .unwrap_or(1);
                    send(Answer::WriteAck("EIHstCola".into()))
                }
                (CommandType::Swn, _) => err(codes::VARIABLE_UNKNOWN_INDEX),
                (CommandType::Smn, _) => err(codes::METHOD_UNKNOWN_INDEX),
                (CommandType::Srn, n) => match recorded_reads(m.kind).iter().find(|(r, _)| *r == n)
                {
                    Some((r, hex)) => vec![Reply::Send(raw_answer(d, CommandType::Sra, r, hex))],
                    None => err(codes::VARIABLE_UNKNOWN_INDEX),
                },
                (CommandType::Sen, _) => err(codes::EVENT_UNKNOWN_INDEX),
                _ => err(0x0C),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceKind;

    fn ask(r: &mut Responder, dev: &mut DeviceState, req: Request) -> Answer {
        match r.handle(dev, &Telegram::request(Dialect::B, req)).pop() {
            Some(Reply::Send(Telegram {
                body: Body::Answer(a),
                ..
            })) => a,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn writes_need_a_login_and_apply_after_run() {
        let mut dev = DeviceState::new(DeviceModel::new(DeviceKind::Lms111));
        let mut r = Responder::new();
        let cfg = ScanConfig {
            frequency: 2500,
            sectors: vec![Sector {
                resolution: 2500,
                start: -450_000,
                stop: 2_250_000,
            }],
        };
        assert_eq!(
            ask(&mut r, &mut dev, Request::SetScanConfig(cfg.clone())),
            Answer::Error { code: 1 }
        );
        assert_eq!(
            ask(
                &mut r,
                &mut dev,
                Request::SetAccessMode {
                    level: 3,
                    password_hash: 0x1234
                }
            ),
            Answer::AccessMode { granted: false }
        );
        assert_eq!(
            ask(
                &mut r,
                &mut dev,
                Request::SetAccessMode {
                    level: 3,
                    password_hash: 0xF472_4744
                }
            ),
            Answer::AccessMode { granted: true }
        );
        let Answer::SetScanConfig { status: 0, .. } =
            ask(&mut r, &mut dev, Request::SetScanConfig(cfg))
        else {
            panic!()
        };
        assert_eq!(dev.active.frequency, 5000, "not before Run");
        assert_eq!(
            ask(&mut r, &mut dev, Request::Run),
            Answer::Run { ok: true }
        );
        assert_eq!(
            (
                dev.active.frequency,
                dev.active.resolution,
                dev.active.beam_count()
            ),
            (2500, 2500, 1081)
        );
        assert_eq!(r.level, 0, "Run logs out");
    }

    #[test]
    fn variable_writes_without_login_are_denied_and_polls_get_a_scan() {
        let mut dev = DeviceState::new(DeviceModel::new(DeviceKind::Lms111));
        let mut r = Responder::new();
        let w = Request::WriteScanDataConfig(driver_sick::ScanDataConfig::default());
        assert_eq!(ask(&mut r, &mut dev, w), Answer::Error { code: 0x0A });
        assert_eq!(
            ask(&mut r, &mut dev, Request::WriteEncoderSetting(1)),
            Answer::Error { code: 0x0A }
        );
        let poll = r.handle(
            &mut dev,
            &Telegram::request(Dialect::A, Request::Read("LMDscandata".into())),
        );
        assert_eq!(poll, vec![Reply::PollScan]);
        // The TiM has no encoder inputs: its encoder variables do not exist.
        let mut tim = DeviceState::new(DeviceModel::new(DeviceKind::Tim781));
        let mut r = Responder {
            level: 3,
            ..Responder::new()
        };
        assert_eq!(
            ask(&mut r, &mut tim, Request::WriteEncoderSetting(1)),
            Answer::Error { code: 3 }
        );
    }

    #[test]
    fn unsupported_modes_get_the_real_status_codes() {
        let mut dev = DeviceState::new(DeviceModel::new(DeviceKind::Lms111));
        let mut r = Responder {
            level: 3,
            ..Responder::new()
        };
        let try_mode = |r: &mut Responder, dev: &mut DeviceState, f: u32, res: u32, start: i32| {
            let c = ScanConfig {
                frequency: f,
                sectors: vec![Sector {
                    resolution: res,
                    start,
                    stop: 2_250_000,
                }],
            };
            match ask(r, dev, Request::SetScanConfig(c)) {
                Answer::SetScanConfig { status, .. } => status,
                a => panic!("{a:?}"),
            }
        };
        assert_eq!(
            try_mode(&mut r, &mut dev, 7500, 5000, -450_000),
            1,
            "frequency"
        );
        assert_eq!(
            try_mode(&mut r, &mut dev, 5000, 1667, -450_000),
            2,
            "resolution"
        );
        assert_eq!(
            try_mode(&mut r, &mut dev, 5000, 1667, -50_000),
            3,
            "resolution and area"
        );
        assert_eq!(try_mode(&mut r, &mut dev, 5000, 5000, -50_000), 4, "area");
    }

    #[test]
    fn unknown_names_and_recorded_reads() {
        let mut dev = DeviceState::new(DeviceModel::new(DeviceKind::Lms511));
        let mut r = Responder::new();
        assert_eq!(
            ask(&mut r, &mut dev, Request::Read("NoSuchThing".into())),
            Answer::Error { code: 3 }
        );
        let Answer::Other { args, .. } = ask(&mut r, &mut dev, Request::Read("field003".into()))
        else {
            panic!()
        };
        assert_eq!(&args[..4], [0x40, 0, 0, 0]);
        let sub = Request::Subscribe {
            event: "Nope".into(),
            on: true,
        };
        assert_eq!(ask(&mut r, &mut dev, sub), Answer::Error { code: 0x0F });
        let m = Request::Other {
            kind: CommandType::Smn,
            name: "mNope".into(),
            args: vec![],
        };
        assert_eq!(ask(&mut r, &mut dev, m), Answer::Error { code: 2 });
    }
}
