//! What every telegram starts with: its dialect and its command type (`sRN`, `sAN`, `sSN`…), and
//! which way that makes it go. Its own module so that the requests, the answers and the telegram
//! that carries them all use it without one of them owning it.

use crate::scan::latin1;
use std::fmt;

/// The CoLa dialect of a telegram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dialect {
    /// CoLa A (ASCII).
    A,
    /// CoLa B (binary).
    B,
}

impl Dialect {
    /// "A" or "B".
    pub fn label(self) -> &'static str {
        match self {
            Dialect::A => "A",
            Dialect::B => "B",
        }
    }
}

/// The 3-character command type at the start of every payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CommandType {
    /// `sRN`: read variable.
    Srn,
    /// `sWN`: write variable.
    Swn,
    /// `sMN`: call method.
    Smn,
    /// `sEN`: (un)subscribe event.
    Sen,
    /// `sRI`: legacy read by index.
    Sri,
    /// `sRA`: read answer.
    Sra,
    /// `sWA`: write answer.
    Swa,
    /// `sAN`: method answer.
    San,
    /// `sMA`: method answer (alternative form).
    Sma,
    /// `sEA`: event subscription answer.
    Sea,
    /// `sSN`: event telegram.
    Ssn,
    /// `sFA`: error.
    Sfa,
    /// Anything else of the form `sXX`.
    Other([u8; 3]),
}

/// Which way a telegram goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Host to device.
    Request,
    /// Device to host, answering a request.
    Answer,
    /// Device to host, unsolicited (`sSN`).
    Event,
}

impl Direction {
    /// "request", "answer" or "event".
    pub fn label(self) -> &'static str {
        match self {
            Direction::Request => "request",
            Direction::Answer => "answer",
            Direction::Event => "event",
        }
    }
}

impl CommandType {
    /// From the 3 bytes on the wire.
    pub fn from_bytes(b: [u8; 3]) -> Self {
        match &b {
            b"sRN" => CommandType::Srn,
            b"sWN" => CommandType::Swn,
            b"sMN" => CommandType::Smn,
            b"sEN" => CommandType::Sen,
            b"sRI" => CommandType::Sri,
            b"sRA" => CommandType::Sra,
            b"sWA" => CommandType::Swa,
            b"sAN" => CommandType::San,
            b"sMA" => CommandType::Sma,
            b"sEA" => CommandType::Sea,
            b"sSN" => CommandType::Ssn,
            b"sFA" => CommandType::Sfa,
            _ => CommandType::Other(b),
        }
    }

    /// The 3 bytes on the wire.
    pub fn as_bytes(self) -> [u8; 3] {
        match self {
            CommandType::Srn => *b"sRN",
            CommandType::Swn => *b"sWN",
            CommandType::Smn => *b"sMN",
            CommandType::Sen => *b"sEN",
            CommandType::Sri => *b"sRI",
            CommandType::Sra => *b"sRA",
            CommandType::Swa => *b"sWA",
            CommandType::San => *b"sAN",
            CommandType::Sma => *b"sMA",
            CommandType::Sea => *b"sEA",
            CommandType::Ssn => *b"sSN",
            CommandType::Sfa => *b"sFA",
            CommandType::Other(b) => b,
        }
    }

    /// Which way it goes: `sRN/sWN/sMN/sEN/sRI` are requests, `sSN` events, the rest answers.
    pub fn direction(self) -> Direction {
        match self {
            CommandType::Srn
            | CommandType::Swn
            | CommandType::Smn
            | CommandType::Sen
            | CommandType::Sri => Direction::Request,
            CommandType::Ssn => Direction::Event,
            CommandType::Other([_, b'R' | b'W' | b'M' | b'E', b'N' | b'I']) => Direction::Request,
            _ => Direction::Answer,
        }
    }
}

impl fmt::Display for CommandType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&latin1(&self.as_bytes()))
    }
}
