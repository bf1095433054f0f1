//! Telegrams: a frame's payload split into command type, name and typed arguments, in either dialect.

use crate::answer::Answer;
pub use crate::command::{CommandType, Dialect, Direction};
use crate::frame::{Frame, Framing, encode_cola_a, encode_cola_b};
use crate::request::Request;
use crate::scan::{ScanData, latin1};
use crate::wire::{
    ArgError, ArgReader, ArgWriter, AsciiReader, AsciiWriter, BinReader, BinWriter, SignedStyle,
};

/// What a telegram carries.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// `sSN LMDscandata` / `sRA LMDscandata`.
    Scan(Box<ScanData>),
    /// A request.
    Request(Request),
    /// An answer or another event.
    Answer(Answer),
}

/// One decoded telegram.
#[derive(Debug, Clone, PartialEq)]
pub struct Telegram {
    /// Its dialect.
    pub dialect: Dialect,
    /// Its command type.
    pub kind: CommandType,
    /// Its command name (empty for `sFA`).
    pub name: String,
    /// Its contents.
    pub body: Body,
    /// Whether a blank separates the name from empty arguments (or, in `sFA`, the type from the
    /// code), where a device departs from its dialect's rule; `None` follows the rule (CoLa B
    /// answers and events carry the blank, CoLa B requests and everything in CoLa A do not, `sFA`
    /// never).
    /// Seen: an MRS1104 answers `sWA SetActiveApplications` with no blank; some firmware sends
    /// `sFA 00 03`. Kept so that a telegram encodes back to the bytes it was decoded from.
    pub blank_after_name: Option<bool>,
}

/// Why a frame's payload is not a telegram the driver can read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TelegramError {
    /// The frame is a compact telegram, not CoLa.
    #[error("frame at byte offset {offset} is a compact telegram, not CoLa")]
    NotCola {
        /// Stream offset of the frame.
        offset: u64,
    },
    /// The payload does not start with `sXX` and a blank.
    #[error("telegram at byte offset {offset} has no valid command header")]
    BadHeader {
        /// Stream offset of the frame.
        offset: u64,
    },
    /// A known telegram with an argument that cannot be read.
    #[error("{kind} {name} at byte offset {frame_offset}: {source} (byte offset {offset})")]
    BadArgument {
        /// Its command type.
        kind: CommandType,
        /// Its name.
        name: String,
        /// Stream offset of the frame.
        frame_offset: u64,
        /// Stream offset of the bad field.
        offset: u64,
        /// The field and what was wrong.
        source: ArgError,
    },
}

/// The parts of a payload.
struct Parts<'a> {
    kind: CommandType,
    name: &'a [u8],
    args: &'a [u8],
    args_at: usize,
}

fn split(payload: &[u8], dialect: Dialect) -> Option<Parts<'_>> {
    let head: [u8; 3] = payload.get(..3)?.try_into().ok()?;
    let kind = CommandType::from_bytes(head);
    if kind == CommandType::Sfa {
        // `sFA <hex>` in CoLa A; `sFA` + u16 (no blank) in CoLa B, but some firmware puts a blank.
        let skip = match dialect {
            Dialect::A => 3,
            Dialect::B if payload.len() == 6 && payload[3] == b' ' => 4,
            Dialect::B => 3,
        };
        return Some(Parts {
            kind,
            name: b"",
            args: &payload[skip.min(payload.len())..],
            args_at: skip,
        });
    }
    if payload.len() == 3 {
        return Some(Parts {
            kind,
            name: b"",
            args: b"",
            args_at: 3,
        });
    }
    if payload[3] != b' ' {
        return None;
    }
    let rest = &payload[4..];
    let name_len = rest.iter().position(|&b| b == b' ').unwrap_or(rest.len());
    let name = &rest[..name_len];
    if name.is_empty() || !name.iter().all(|b| b.is_ascii_graphic()) {
        return None;
    }
    let args_at = (4 + name_len + 1).min(payload.len());
    Some(Parts {
        kind,
        name,
        args: &payload[args_at..],
        args_at,
    })
}

/// Whether the dialect's rule puts a blank after a name with no arguments (or, in `sFA`, before
/// the code).
fn default_blank(dialect: Dialect, kind: CommandType) -> bool {
    dialect == Dialect::B && kind != CommandType::Sfa && kind.direction() != Direction::Request
}

impl Telegram {
    /// Decodes a CoLa A or CoLa B frame.
    pub fn decode(frame: &Frame) -> Result<Self, TelegramError> {
        let (dialect, header_len) = match frame.framing {
            Framing::ColaA => (Dialect::A, 1),
            Framing::ColaB => (Dialect::B, 8),
            Framing::Compact => {
                return Err(TelegramError::NotCola {
                    offset: frame.offset,
                });
            }
        };
        Self::decode_payload(&frame.payload, dialect).map_err(|e| e.at(frame, header_len))
    }

    /// Decodes a CoLa A frame whose arguments are raw binary, as some drivers send `mLMPsetscancfg`
    /// in CoLa A. The result is a CoLa A telegram (answers go back in CoLa A).
    pub fn decode_cola_a_binary_args(frame: &Frame) -> Result<Self, TelegramError> {
        if frame.framing != Framing::ColaA {
            return Err(TelegramError::NotCola {
                offset: frame.offset,
            });
        }
        let mut t = Self::decode_payload_as(&frame.payload, Dialect::A, Dialect::B)
            .map_err(|e| e.at(frame, 1))?;
        t.dialect = Dialect::A;
        Ok(t)
    }

    fn decode_payload(payload: &[u8], dialect: Dialect) -> Result<Self, PayloadError> {
        Self::decode_payload_as(payload, dialect, dialect)
    }

    fn decode_payload_as(
        payload: &[u8],
        dialect: Dialect,
        args: Dialect,
    ) -> Result<Self, PayloadError> {
        let parts = split(payload, dialect).ok_or(PayloadError::BadHeader)?;
        let name = latin1(parts.name);
        let mut bin;
        let mut ascii;
        let reader: &mut dyn ArgReader = match args {
            Dialect::A => {
                ascii = AsciiReader::new(parts.args);
                &mut ascii
            }
            Dialect::B => {
                bin = BinReader::new(parts.args);
                &mut bin
            }
        };
        let body = if name == "LMDscandata"
            && matches!(parts.kind, CommandType::Ssn | CommandType::Sra)
            && !reader.at_end()
        {
            ScanData::read(reader).map(|s| Body::Scan(Box::new(s)))
        } else if parts.kind.direction() == Direction::Request {
            Request::read(parts.kind, &name, reader).map(Body::Request)
        } else {
            Answer::read(parts.kind, &name, reader).map(Body::Answer)
        };
        let body = body.map_err(|source| PayloadError::Arg {
            kind: parts.kind,
            name: name.clone(),
            args_at: parts.args_at,
            source,
        })?;
        // Only a telegram with nothing after its name can leave the blank out or put it in.
        let blank = payload.get(parts.args_at.wrapping_sub(1)) == Some(&b' ');
        let blank_after_name = (parts.args.is_empty() || parts.kind == CommandType::Sfa)
            .then(|| blank != default_blank(dialect, parts.kind))
            .and_then(|differs| differs.then_some(blank))
            .filter(|_| payload.len() > 3);
        Ok(Telegram {
            dialect,
            kind: parts.kind,
            name,
            body,
            blank_after_name,
        })
    }

    /// Wraps a request.
    pub fn request(dialect: Dialect, request: Request) -> Self {
        let (kind, name) = request.header();
        Telegram {
            dialect,
            kind,
            name: name.to_owned(),
            body: Body::Request(request),
            blank_after_name: None,
        }
    }

    /// Wraps an answer.
    pub fn answer(dialect: Dialect, answer: Answer) -> Self {
        let (kind, name) = answer.header();
        Telegram {
            dialect,
            kind,
            name: name.to_owned(),
            body: Body::Answer(answer),
            blank_after_name: None,
        }
    }

    /// Wraps a scan as `sSN LMDscandata`.
    pub fn scan_event(dialect: Dialect, scan: ScanData) -> Self {
        Telegram {
            dialect,
            kind: CommandType::Ssn,
            name: "LMDscandata".to_owned(),
            body: Body::Scan(Box::new(scan)),
            blank_after_name: None,
        }
    }

    /// Which way it goes.
    pub fn direction(&self) -> Direction {
        self.kind.direction()
    }

    /// The scan, if this is one.
    pub fn scan(&self) -> Option<&ScanData> {
        match &self.body {
            Body::Scan(s) => Some(s),
            _ => None,
        }
    }

    /// The payload as it goes between the framing bytes.
    pub fn encode_payload(&self) -> Vec<u8> {
        let mut out = self.kind.as_bytes().to_vec();
        let is_request = self.direction() == Direction::Request;
        let args = match self.dialect {
            Dialect::B => {
                let mut w = BinWriter::default();
                self.write_args(&mut w);
                w.out
            }
            Dialect::A => {
                // Drivers send signed values as `+`/`-` decimal; devices answer in two's complement hex.
                let style = if is_request {
                    SignedStyle::Decimal
                } else {
                    SignedStyle::Hex
                };
                let mut w = AsciiWriter::new(style);
                self.write_args(&mut w);
                w.out
            }
        };
        if self.kind == CommandType::Sfa {
            if self.blank_after_name == Some(true) {
                out.push(b' ');
            }
            out.extend_from_slice(&args);
            return out;
        }
        if !self.name.is_empty() {
            out.push(b' ');
            out.extend_from_slice(self.name.as_bytes());
        }
        match self.dialect {
            // CoLa A arguments each bring their own leading blank.
            Dialect::A => {
                if args.is_empty() && self.blank_after_name == Some(true) && !self.name.is_empty() {
                    out.push(b' ');
                }
                out.extend_from_slice(&args);
            }
            Dialect::B => {
                // CoLa B puts the blank before arguments; with none, answers still carry it and
                // requests do not, unless this device did otherwise. A bare command type ("sXX",
                // no name) has nothing to separate.
                let blank = if args.is_empty() {
                    self.blank_after_name
                        .unwrap_or_else(|| default_blank(self.dialect, self.kind))
                } else {
                    true
                };
                if blank && !self.name.is_empty() {
                    out.push(b' ');
                }
                out.extend_from_slice(&args);
            }
        }
        out
    }

    /// The telegram framed for the wire.
    pub fn encode(&self) -> Vec<u8> {
        let payload = self.encode_payload();
        match self.dialect {
            Dialect::A => encode_cola_a(&payload),
            Dialect::B => encode_cola_b(&payload),
        }
    }

    fn write_args(&self, w: &mut dyn ArgWriter) {
        match &self.body {
            Body::Scan(s) => s.write(w),
            Body::Request(r) => r.write_args(w),
            Body::Answer(a) => a.write_args(w),
        }
    }
}

enum PayloadError {
    BadHeader,
    Arg {
        kind: CommandType,
        name: String,
        args_at: usize,
        source: ArgError,
    },
}

impl PayloadError {
    /// Places the error in the stream: `header_len` bytes of framing precede the payload.
    fn at(self, frame: &Frame, header_len: u64) -> TelegramError {
        match self {
            PayloadError::BadHeader => TelegramError::BadHeader {
                offset: frame.offset,
            },
            PayloadError::Arg {
                kind,
                name,
                args_at,
                source,
            } => TelegramError::BadArgument {
                kind,
                name,
                frame_offset: frame.offset,
                offset: frame.offset + header_len + (args_at + source.offset) as u64,
                source,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::decode_all;

    fn decode_wire(wire: &[u8]) -> Telegram {
        let frames = decode_all(wire);
        let frame = frames[0].as_ref().unwrap();
        Telegram::decode(frame).unwrap()
    }

    #[test]
    fn command_types_their_bytes_directions_and_labels() {
        use CommandType::*;
        let all = [
            (Srn, b"sRN", Direction::Request),
            (Swn, b"sWN", Direction::Request),
            (Smn, b"sMN", Direction::Request),
            (Sen, b"sEN", Direction::Request),
            (Sri, b"sRI", Direction::Request),
            (Sra, b"sRA", Direction::Answer),
            (Swa, b"sWA", Direction::Answer),
            (San, b"sAN", Direction::Answer),
            (Sma, b"sMA", Direction::Answer),
            (Sea, b"sEA", Direction::Answer),
            (Ssn, b"sSN", Direction::Event),
            (Sfa, b"sFA", Direction::Answer),
        ];
        for (kind, bytes, direction) in all {
            assert_eq!(CommandType::from_bytes(*bytes), kind);
            assert_eq!(kind.as_bytes(), *bytes);
            assert_eq!(kind.direction(), direction, "{kind:?}");
        }
        // Unknown types keep their bytes; their direction follows SICK's naming.
        assert_eq!(CommandType::from_bytes(*b"sXN"), Other(*b"sXN"));
        assert_eq!(Other(*b"sRI").direction(), Direction::Request);
        assert_eq!(Other(*b"sWX").direction(), Direction::Answer);
        assert_eq!(Other(*b"sXA").as_bytes(), *b"sXA");
        assert_eq!(Dialect::A.label(), "A");
        assert_eq!(Dialect::B.label(), "B");
        assert_eq!(Direction::Request.label(), "request");
        assert_eq!(Direction::Answer.label(), "answer");
        assert_eq!(Direction::Event.label(), "event");
    }

    #[test]
    fn login_request_matches_the_documented_bytes() {
        let t = Telegram::request(
            Dialect::B,
            Request::SetAccessMode {
                level: 3,
                password_hash: 0xF472_4744,
            },
        );
        let wire = t.encode();
        assert_eq!(
            wire,
            [
                0x02, 0x02, 0x02, 0x02, 0x00, 0x00, 0x00, 0x17, 0x73, 0x4D, 0x4E, 0x20, 0x53, 0x65,
                0x74, 0x41, 0x63, 0x63, 0x65, 0x73, 0x73, 0x4D, 0x6F, 0x64, 0x65, 0x20, 0x03, 0xF4,
                0x72, 0x47, 0x44, 0xB3
            ]
        );
        assert_eq!(decode_wire(&wire), t);
        let a = Telegram::request(
            Dialect::A,
            Request::SetAccessMode {
                level: 3,
                password_hash: 0xF472_4744,
            },
        );
        assert_eq!(a.encode(), b"\x02sMN SetAccessMode 3 F4724744\x03");
    }

    #[test]
    fn requests_without_arguments_have_no_trailing_blank() {
        let t = Telegram::request(Dialect::B, Request::Read("FirmwareVersion".into()));
        assert_eq!(t.encode_payload(), b"sRN FirmwareVersion");
        let ack = Telegram::answer(Dialect::B, Answer::WriteAck("EIHstCola".into()));
        assert_eq!(ack.encode_payload(), b"sWA EIHstCola ");
        assert_eq!(decode_wire(&ack.encode()), ack);
    }

    #[test]
    fn every_typed_request_round_trips_in_both_dialects() {
        let requests = [
            Request::WriteOutputRange(crate::OutputRange {
                sectors: vec![crate::Sector {
                    resolution: 2500,
                    start: -450_000,
                    stop: 2_250_000,
                }],
            }),
            Request::WriteEchoFilter(2),
            Request::WriteEncoderSetting(1),
            Request::WriteEncoderResolution(0.5),
            Request::WriteIncrementSource(1),
            Request::StartMeasurement,
            Request::StopMeasurement,
            Request::Run,
            Request::Read("LMPscancfg".into()),
            Request::Subscribe {
                event: "LMDscandata".into(),
                on: true,
            },
            Request::Other {
                kind: CommandType::Smn,
                name: "mSCreboot".into(),
                args: Vec::new(),
            },
        ];
        for dialect in [Dialect::A, Dialect::B] {
            for r in &requests {
                let t = Telegram::request(dialect, r.clone());
                assert_eq!(
                    decode_wire(&t.encode()).body,
                    Body::Request(r.clone()),
                    "{dialect:?}"
                );
            }
        }
        // An unknown method's arguments are written as they came and read back the same.
        let other = Request::Other {
            kind: CommandType::Smn,
            name: "mSCunknown".into(),
            args: b"1 2".to_vec(),
        };
        let t = Telegram::request(Dialect::A, other.clone());
        assert_eq!(t.encode_payload(), b"sMN mSCunknown 1 2");
        assert_eq!(decode_wire(&t.encode()).body, Body::Request(other));
    }

    #[test]
    fn commands_without_arguments_take_none() {
        // A read, a start, a stop or a Run with arguments is not the typed request: kept as Other.
        for wire in [
            &b"\x02sRN LMPscancfg 1\x03"[..],
            b"\x02sMN LMCstartmeas 1\x03",
            b"\x02sMN LMCstopmeas 1\x03",
            b"\x02sMN Run 1\x03",
        ] {
            let t = decode_wire(wire);
            assert!(
                matches!(&t.body, Body::Request(Request::Other { args, .. }) if args == b"1"),
                "{t:?}"
            );
        }
        // A typed write with an argument too many is an error, not a guess.
        let frames = decode_all(b"\x02sWN FREchoFilter 1 2\x03");
        assert!(Telegram::decode(frames[0].as_ref().unwrap()).is_err());
        let frames = decode_all(b"\x02sWN LICsrc 1 2\x03");
        assert!(Telegram::decode(frames[0].as_ref().unwrap()).is_err());
    }

    #[test]
    fn sfa_in_both_forms() {
        let b = decode_wire(&encode_cola_b(b"sFA\x00\x03"));
        assert_eq!(b.body, Body::Answer(Answer::Error { code: 3 }));
        let a = decode_wire(b"\x02sFA 0F\x03");
        assert_eq!(a.body, Body::Answer(Answer::Error { code: 0x0F }));
        assert_eq!(
            Telegram::answer(Dialect::B, Answer::Error { code: 3 }).encode_payload(),
            b"sFA\x00\x03"
        );
    }

    #[test]
    fn command_types_print_as_on_the_wire_and_edge_forms_decode() {
        assert_eq!(CommandType::Sra.to_string(), "sRA");
        assert_eq!(CommandType::Sfa.to_string(), "sFA");
        // CoLa B sFA: a code whose high byte is 0x20 (a blank) is still the code, not a blank.
        let b = decode_wire(&encode_cola_b(b"sFA\x20\x05"));
        assert_eq!(b.body, Body::Answer(Answer::Error { code: 0x2005 }));
        // A command type alone: nothing about a blank to remember, and it encodes back the same.
        let t = decode_wire(b"\x02sAN\x03");
        assert_eq!(t.blank_after_name, None);
        assert_eq!(t.encode(), b"\x02sAN\x03");
        for kind in [&b"sWA"[..], b"sAN", b"sRN"] {
            assert_eq!(decode_wire(&encode_cola_b(kind)).blank_after_name, None);
        }
    }

    #[test]
    fn cola_a_strings_may_contain_blanks() {
        let t = decode_wire(b"\x02sRA DeviceIdent 6 TiM561 E V2.51-21.08.15\x03");
        assert_eq!(
            t.body,
            Body::Answer(Answer::DeviceIdent {
                name: b"TiM561".to_vec(),
                version: b"V2.51-21.08.15".to_vec()
            })
        );
        let loc = decode_wire(b"\x02sRA LocationName B not defined\x03");
        assert_eq!(
            loc.body,
            Body::Answer(Answer::LocationName(b"not defined".to_vec()))
        );
    }

    #[test]
    fn set_scan_config_answer_reads_status_and_config() {
        let t = decode_wire(b"\x02sAN mLMPsetscancfg 0 9C4 1 9C4 FFFF3CB0 1C3A90\x03");
        let Body::Answer(Answer::SetScanConfig { status, config }) = t.body else {
            panic!("{t:?}")
        };
        assert_eq!(status, 0);
        assert_eq!(config.frequency, 2500);
        assert_eq!(config.sectors[0].start, -50_000);
        assert_eq!(config.sectors[0].stop, 1_850_000);
    }

    #[test]
    fn cola_a_frame_with_binary_arguments() {
        let wire = b"\x02sMN mLMPsetscancfg \x00\x00\x13\x88\x00\x01\x00\x00\x13\x88\xff\xf9\x22\x30\x00\x22\x55\x10\x03";
        let frames = decode_all(wire);
        let frame = frames[0].as_ref().unwrap();
        assert!(Telegram::decode(frame).is_err(), "not ASCII arguments");
        let t = Telegram::decode_cola_a_binary_args(frame).unwrap();
        assert_eq!(t.dialect, Dialect::A);
        let Body::Request(Request::SetScanConfig(c)) = t.body else {
            panic!("{t:?}")
        };
        assert_eq!(
            (c.frequency, c.sectors[0].start, c.sectors[0].stop),
            (5000, -450_000, 2_250_000)
        );
    }

    #[test]
    fn unknown_telegrams_are_kept_raw() {
        let t = decode_wire(&encode_cola_b(b"sRA field023 \x00\x33"));
        assert_eq!(
            t.body,
            Body::Answer(Answer::Other {
                kind: CommandType::Sra,
                name: "field023".into(),
                args: vec![0, 0x33]
            })
        );
        assert_eq!(decode_wire(&t.encode()), t);
    }

    #[test]
    fn bad_argument_names_field_and_stream_offset() {
        let frames = decode_all(b"\x02sRA SCdevicestate XYZ\x03");
        let err = Telegram::decode(frames[0].as_ref().unwrap()).unwrap_err();
        let TelegramError::BadArgument { offset, source, .. } = err else {
            panic!("{err:?}")
        };
        assert_eq!(source.field, "device state");
        assert_eq!(offset, 19);
    }

    #[test]
    fn a_blank_where_the_dialect_has_none_or_none_where_it_has_one_survives_a_round_trip() {
        // CoLa B answers carry a blank after a name with no arguments: no deviation to keep.
        let usual = decode_wire(&encode_cola_b(b"sWA EIHstCola "));
        assert_eq!(usual.blank_after_name, None);
        assert_eq!(usual.encode_payload(), b"sWA EIHstCola ");
        // An MRS1104 leaves it out; the telegram remembers, and encodes the device's bytes.
        let mrs = decode_wire(&encode_cola_b(b"sWA SetActiveApplications"));
        assert_eq!(mrs.blank_after_name, Some(false));
        assert_eq!(
            mrs.body,
            Body::Answer(Answer::WriteAck("SetActiveApplications".into()))
        );
        assert_eq!(mrs.encode_payload(), b"sWA SetActiveApplications");
        // Some firmware puts a blank between sFA and its code.
        let sfa = decode_wire(&encode_cola_b(b"sFA \x00\x03"));
        assert_eq!(
            (sfa.body.clone(), sfa.blank_after_name),
            (Body::Answer(Answer::Error { code: 3 }), Some(true))
        );
        assert_eq!(sfa.encode_payload(), b"sFA \x00\x03");
        // A CoLa B request with a trailing blank, and a CoLa A answer with one.
        let req = decode_wire(&encode_cola_b(b"sRN FirmwareVersion "));
        assert_eq!(req.blank_after_name, Some(true));
        assert_eq!(req.encode_payload(), b"sRN FirmwareVersion ");
        let a = decode_wire(b"\x02sWA LMPoutputRange \x03");
        assert_eq!(a.blank_after_name, Some(true));
        assert_eq!(a.encode(), b"\x02sWA LMPoutputRange \x03");
        assert_eq!(
            decode_wire(b"\x02sWA LMPoutputRange\x03").blank_after_name,
            None
        );
    }

    #[test]
    fn arguments_past_a_commands_last_field_are_rejected_with_their_offset() {
        // SetAccessMode answers with one byte; a second is not something this driver understands.
        let frames = decode_all(&encode_cola_b(b"sAN SetAccessMode \x01\x07"));
        let err = Telegram::decode(frames[0].as_ref().unwrap()).unwrap_err();
        let TelegramError::BadArgument {
            offset,
            source,
            name,
            ..
        } = err
        else {
            panic!("{err:?}")
        };
        assert_eq!(name, "SetAccessMode");
        assert_eq!(source.kind, crate::wire::ArgErrorKind::LeftOver(1));
        // 8 framing bytes, "sAN SetAccessMode " (18), then the byte read: the extra one at 27.
        assert_eq!(offset, 8 + 18 + 1);
        // In CoLa A: an extra token on a login request.
        let frames = decode_all(b"\x02sMN SetAccessMode 3 F4724744 9\x03");
        let err = Telegram::decode(frames[0].as_ref().unwrap()).unwrap_err();
        assert!(
            matches!(&err, TelegramError::BadArgument { source, .. } if source.kind == crate::wire::ArgErrorKind::LeftOver(2)),
            "{err:?}"
        );
        // Blanks after the last field are not arguments.
        assert!(
            Telegram::decode(
                decode_all(b"\x02sMN SetAccessMode 3 F4724744 \x03")[0]
                    .as_ref()
                    .unwrap()
            )
            .is_ok()
        );
        // Unknown commands keep whatever they carry.
        assert!(
            Telegram::decode(
                decode_all(&encode_cola_b(b"sAN Whatever \x01\x07"))[0]
                    .as_ref()
                    .unwrap()
            )
            .is_ok()
        );
    }
}
